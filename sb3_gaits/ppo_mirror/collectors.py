"""Rollout collection for :class:`~sb3_gaits.ppo_mirror.MirrorRecurrentPPO`.

A collector fills the :class:`~sb3_gaits.ppo_mirror.buffers.TrajectoryRolloutBuffer` with one
rollout, steps through the model's VecEnv (so that ``VecNormalize`` does its own bookkeeping),
feeds the callbacks every step, and leaves the model ready for the next rollout. Two kinds:

- :class:`InProcessCollector` steps the actor here, one time step of all envs at a time;
- :class:`ActorWorkerCollector` lets the workers of an
  :class:`~sb3_gaits.actor_workers.ActorWorkerVecEnv` step a copy of the actor on their own,
  then replays the recorded steps through the VecEnv stack.

Both run the actor alone per step; the critic values the whole rollout afterwards in a few
batched passes (:meth:`TrajectoryRolloutBuffer.finish`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from sb3_contrib.common.recurrent.type_aliases import RNNStates
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_gaits.actor_workers import ActorWorkerVecEnv, ObservationNormalizer, RolloutSegment
from sb3_gaits.policies import sample_gaussian
from sb3_gaits.ppo_mirror.buffers import Timeout, TrajectoryRolloutBuffer

if TYPE_CHECKING:
    from sb3_gaits.ppo_mirror.ppo_mirror import MirrorRecurrentPPO


def _actor_workers(env: VecEnv) -> ActorWorkerVecEnv | None:
    """The ``ActorWorkerVecEnv`` of ``env``, bare or inside one ``VecNormalize``, or None."""
    base = env.venv if isinstance(env, VecNormalize) else env
    return base if isinstance(base, ActorWorkerVecEnv) else None


@contextmanager
def _observations_as_seen(env: VecEnv) -> Iterator[None]:
    """While open, a ``VecNormalize`` at the top of ``env`` leaves observations and their
    statistics alone (rewards it still tracks and normalizes). Keep it open around
    ``env.step`` alone: whatever saves the VecNormalize meanwhile saves ``norm_obs=False``."""
    if not isinstance(env, VecNormalize) or not env.norm_obs:
        yield
        return
    env.norm_obs = False
    try:
        yield
    finally:
        env.norm_obs = True


class RolloutCollector(ABC):
    """Collects one rollout of ``n_steps`` per env into a trajectory rollout buffer."""

    @abstractmethod
    def collect(
        self,
        model: MirrorRecurrentPPO,
        env: VecEnv,
        callback: BaseCallback,
        buffer: TrajectoryRolloutBuffer,
        n_steps: int,
    ) -> bool:
        """Fill ``buffer`` and finish it; False when a callback stopped training."""

    @staticmethod
    def for_env(env: VecEnv) -> RolloutCollector:
        """The collector for ``env``: the worker one for an ``ActorWorkerVecEnv``, bare or
        inside one ``VecNormalize``; else the in-process one."""
        return ActorWorkerCollector() if _actor_workers(env) is not None else InProcessCollector()

    @staticmethod
    def after_step(
        model: MirrorRecurrentPPO,
        callback: BaseCallback,
        buffer: TrajectoryRolloutBuffer,
        step: int,
        rewards: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
        new_obs: np.ndarray,
    ) -> bool:
        """What every env step adds, whoever chose the actions: the sample count, the callbacks,
        the episode statistics, the reward and the timeouts; False when a callback stops."""
        model.num_timesteps += len(dones)
        callback.update_locals(
            {"infos": infos, "dones": dones, "rewards": rewards, "new_obs": new_obs}
        )
        if not callback.on_step():
            return False
        model._update_info_buffer(infos, dones)
        for i in np.flatnonzero(dones):
            if infos[i].get("TimeLimit.truncated", False):
                buffer.timeouts.append(Timeout(step, int(i), infos[i]["terminal_observation"]))
        buffer.rewards[step] = rewards
        return True

    @staticmethod
    def finish(
        model: MirrorRecurrentPPO,
        callback: BaseCallback,
        buffer: TrajectoryRolloutBuffer,
        actor_state: tuple[th.Tensor, th.Tensor],
    ) -> None:
        """Value the rollout and carry the LSTM states into the next one."""
        critic_state = buffer.finish(
            model.policy.critic_values,
            model._last_lstm_states.vf,
            model._last_obs,
            model._last_episode_starts,
        )
        model._last_lstm_states = RNNStates(actor_state, critic_state)
        callback.update_locals({"rollout_buffer": buffer})
        callback.on_rollout_end()


class InProcessCollector(RolloutCollector):
    """Steps the actor in this process and all envs in lock step, as stock SB3 does."""

    def collect(self, model, env, callback, buffer, n_steps) -> bool:
        # A step's math is a few small matrix products: waking torch's intra-op threads costs
        # more than it saves (measured: 125 against 600 us per LSTM cell call on 2 cores), and
        # the env workers need the cores. The update uses all threads again.
        threads = th.get_num_threads()
        th.set_num_threads(1)
        try:
            return self._collect(model, env, callback, buffer, n_steps)
        finally:
            th.set_num_threads(threads)

    def _collect(self, model, env, callback, buffer, n_steps) -> bool:
        policy = model.policy
        policy.set_training_mode(False)
        buffer.reset()
        callback.on_rollout_start()
        actor_state = model._last_lstm_states.pi
        low, high = model.action_space.low, model.action_space.high
        for step in range(n_steps):
            starts = model._last_episode_starts
            # Stored as stock does: the state before the reset an episode start applies.
            buffer.hidden_states_pi[step] = actor_state[0].cpu().numpy()
            buffer.cell_states_pi[step] = actor_state[1].cpu().numpy()
            keep = th.as_tensor(1.0 - starts, dtype=th.float32, device=model.device).view(1, -1, 1)
            with th.no_grad():
                obs = obs_as_tensor(model._last_obs, model.device)
                mean, actor_state = policy.actor_step(
                    obs, (actor_state[0] * keep, actor_state[1] * keep)
                )
                actions, log_prob = sample_gaussian(mean, policy.log_std)
            actions = actions.cpu().numpy()
            buffer.observations[step] = model._last_obs
            buffer.actions[step] = actions
            buffer.episode_starts[step] = starts
            buffer.log_probs[step] = log_prob.cpu().numpy()
            new_obs, rewards, dones, infos = env.step(np.clip(actions, low, high))
            if not self.after_step(model, callback, buffer, step, rewards, dones, infos, new_obs):
                return False
            model._last_obs, model._last_episode_starts = new_obs, dones
        self.finish(model, callback, buffer, actor_state)
        return True


class ActorWorkerCollector(RolloutCollector):
    """Each env worker collects its share of the rollout with a copy of the actor
    (:meth:`ActorWorkerVecEnv.collect_segments`); the steps are then replayed through the
    VecEnv stack, so ``VecNormalize`` updates its statistics and normalizes rewards step by
    step as if it had stepped them.

    The actor saw observations normalized with the statistics of the rollout's start; the
    observations the rollout keeps (terminal observations of timeouts, the last observation)
    and hands to the callbacks are normalized the same way, so the critic values them as the
    actor saw them. The observation statistics then take in all of the rollout's observations
    in one update, before the replay; the replay leaves them alone (it runs with
    ``VecNormalize.norm_obs`` off, which also spares it a per-step update whose cost showed in
    the training rate, ``BENCHMARKS.md``).
    """

    def collect(self, model, env, callback, buffer, n_steps) -> bool:
        vec_normalize = env if isinstance(env, VecNormalize) else None
        workers = _actor_workers(env)
        model.policy.set_training_mode(False)
        buffer.reset()
        callback.on_rollout_start()
        normalizer = None
        if vec_normalize is not None and vec_normalize.norm_obs:
            normalizer = ObservationNormalizer.from_running_stats(
                vec_normalize.obs_rms, vec_normalize.clip_obs, vec_normalize.epsilon
            )
        segments = self._collect_segments(model, workers, normalizer, buffer, n_steps)

        def as_seen(obs: np.ndarray) -> np.ndarray:
            return normalizer(obs) if normalizer is not None else obs

        next_obs = np.stack([s.raw_next_observations for s in segments], axis=1)
        if normalizer is not None and vec_normalize.training:
            vec_normalize.obs_rms.update(next_obs.reshape(-1, next_obs.shape[-1]))
        if not self._replay(
            model, env, workers, callback, buffer, segments, as_seen, as_seen(next_obs)
        ):
            return False
        model._last_obs = as_seen(np.stack([s.final_raw_observation for s in segments]))
        model._last_episode_starts = np.stack([s.dones[-1] for s in segments])
        actor_state = tuple(
            th.as_tensor(
                np.stack([s.final_state[k] for s in segments], axis=1), device=model.device
            )
            for k in (0, 1)
        )
        self.finish(model, callback, buffer, actor_state)
        return True

    @staticmethod
    def _collect_segments(model, workers, normalizer, buffer, n_steps) -> list[RolloutSegment]:
        """The workers' segments, their steps written into the buffer."""
        segments = workers.collect_segments(
            model.policy.actor_copy(),
            normalizer,
            n_steps,
            tuple(x.cpu().numpy() for x in model._last_lstm_states.pi),
            model._last_episode_starts,
            np.random.randint(0, 2**31 - 1, size=workers.num_envs),  # noqa: NPY002
            buffer.max_trajectory_length,
        )
        for i, segment in enumerate(segments):
            buffer.observations[:, i] = segment.observations
            buffer.actions[:, i] = segment.actions
            buffer.log_probs[:, i] = segment.log_probs
            buffer.episode_starts[:, i] = segment.episode_starts
            buffer.hidden_states_pi[segment.state_steps, :, i] = segment.state_h
            buffer.cell_states_pi[segment.state_steps, :, i] = segment.state_c
        return segments

    def _replay(self, model, env, workers, callback, buffer, segments, as_seen, next_obs) -> bool:
        """Step the recorded rollout through the VecEnv stack (``env``, over ``workers``) and
        the per-step bookkeeping; False when a callback stopped training."""
        with workers.replaying(segments) as terminal_observations:
            for step in range(len(next_obs)):
                # Only the step itself skips the observations: the callbacks that follow see
                # VecNormalize as configured, so a checkpoint saved from one (SB3's
                # CheckpointCallback) keeps norm_obs on.
                with _observations_as_seen(env):
                    _, rewards, dones, infos = env.step(buffer.actions[step])
                for i, obs in terminal_observations[step].items():
                    infos[i]["terminal_observation"] = as_seen(obs)
                if not self.after_step(
                    model, callback, buffer, step, rewards, dones, infos, next_obs[step]
                ):
                    return False
        return True
