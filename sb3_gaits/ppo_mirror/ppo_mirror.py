"""Recurrent PPO with the mirror loss and whole-trajectory minibatches (paper Sec. IV)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib import RecurrentPPO
from sb3_contrib.common.recurrent.buffers import RecurrentRolloutBuffer
from sb3_contrib.common.recurrent.type_aliases import RNNStates
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import explained_variance, obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv, VecNormalize
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence

from sb3_gaits.actor_workers import ActorWorkerVecEnv, ObservationNormalizer
from sb3_gaits.envs.mirror import SignedPermutation, mirror_normalized
from sb3_gaits.policies import PDGainLstmPolicy, sample_gaussian


@dataclass(frozen=True)
class TrajectoryIndex:
    """Where each trajectory of a rollout buffer lies: column ``env``, rows
    ``start .. start + length - 1``; ``starts_episode`` when its first step begins an episode."""

    env: np.ndarray
    start: np.ndarray
    length: np.ndarray
    starts_episode: np.ndarray

    def __len__(self) -> int:
        return len(self.env)


def split_trajectories(episode_starts: np.ndarray, max_length: int) -> TrajectoryIndex:
    """Cut each env's column of a (n_steps, n_envs) rollout at episode starts and every
    ``max_length`` steps.

    A piece cut only by ``max_length`` (or the first piece of a column, continuing an episode
    from the previous rollout) starts from the LSTM state stored during the rollout.
    """
    n_steps, n_envs = episode_starts.shape
    envs, starts, lengths, fresh = [], [], [], []
    for env in range(n_envs):
        cuts = np.union1d([0], np.flatnonzero(episode_starts[:, env] > 0))
        ends = np.append(cuts[1:], n_steps)
        for begin, end in zip(cuts, ends, strict=True):
            for piece in range(begin, end, max_length):
                envs.append(env)
                starts.append(piece)
                lengths.append(min(max_length, end - piece))
                fresh.append(piece == begin and episode_starts[begin, env] > 0)
    return TrajectoryIndex(np.array(envs), np.array(starts), np.array(lengths), np.array(fresh))


class MirrorRecurrentPPO(RecurrentPPO):
    """RecurrentPPO trained on whole trajectories, with the paper's mirror loss.

    Differences from sb3-contrib's RecurrentPPO, everything else (rollouts, GAE, clipped
    surrogate, value loss, gradient clipping, KL early stop) being stock:

    - **Whole-trajectory minibatches** (the paper: 32 trajectories of up to 300 steps). The
      rollout is cut at episode starts (and every ``max_trajectory_length`` steps); each
      minibatch is ``trajectories_per_batch`` of those pieces, padded, and each LSTM runs once
      over it (:meth:`PDGainLstmPolicy.evaluate_trajectories`). Stock RecurrentPPO instead
      falls back to a Python loop over time steps whenever a minibatch holds an episode start.
    - **Mirror loss** [2019-MIG-symmetry]: ``mirror_coef * mean((mu(s) - M_a(mu(M_s(s))))^2)``
      over each minibatch, logged as ``train/mirror_loss``. ``M_s`` and ``M_a`` are the env's
      ``observation_mirror`` and ``action_mirror``; with ``VecNormalize``, observations are
      mirrored in raw units and normalized again. The mirrored sequence runs the actor LSTM
      from a zero state, so the loss covers only trajectories that start an episode, where
      the unmirrored branch starts from zero too (a piece continuing an episode from the last
      rollout would otherwise compare two different memories). Gradients flow through both
      branches, or (``mirror_gradient=False``) through the unmirrored one only.

    :param policy: ``"PDGainLstmPolicy"`` or that class (or a subclass): the rollouts step its
        actor alone and the update runs its LSTMs over whole trajectories.
    :param env: the environment (a VecEnv or an env id).
    :param learning_rate: learning rate or schedule (paper: 1e-4).
    :param n_steps: rollout steps per env per update (paper: 50,000 samples in all).
    :param batch_size: kept for compatibility with RecurrentPPO configs; minibatches are
        ``trajectories_per_batch`` trajectories.
    :param n_epochs: epochs per update (paper: 4).
    :param gamma: discount factor.
    :param gae_lambda: GAE lambda.
    :param clip_range: PPO clip range.
    :param clip_range_vf: value clip range, or None.
    :param normalize_advantage: normalize advantages per minibatch.
    :param ent_coef: entropy coefficient (no effect with the fixed std of PDGainLstmPolicy).
    :param vf_coef: value loss coefficient.
    :param max_grad_norm: gradient clipping norm.
    :param target_kl: KL early-stop threshold, or None.
    :param mirror_coef: weight of the mirror loss; 0 turns it off.
    :param mirror_gradient: let gradients flow through both branches of the mirror loss (the
        symmetry loss as its reference defines it); False makes the mirrored branch a fixed
        target, run forward only (the authors' later code; a cheaper update).
    :param trajectories_per_batch: trajectories per minibatch (paper: 32).
    :param max_trajectory_length: longest trajectory piece, in steps (paper: 300).
    :param stats_window_size: episodes in the rollout statistics.
    :param tensorboard_log: TensorBoard folder, or None.
    :param policy_kwargs: policy arguments.
    :param verbose: verbosity.
    :param seed: random seed.
    :param device: torch device.
    :param _init_setup_model: build the networks now.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"PDGainLstmPolicy": PDGainLstmPolicy}

    def __init__(
        self,
        policy: str | type[PDGainLstmPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-4,
        n_steps: int = 2048,
        batch_size: int = 128,
        n_epochs: int = 4,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        clip_range: float | Schedule = 0.2,
        clip_range_vf: None | float | Schedule = None,
        normalize_advantage: bool = True,
        ent_coef: float = 0.0,
        vf_coef: float = 0.5,
        max_grad_norm: float = 0.5,
        target_kl: float | None = None,
        mirror_coef: float = 0.4,
        mirror_gradient: bool = True,
        trajectories_per_batch: int = 32,
        max_trajectory_length: int = 300,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        if mirror_coef < 0:
            raise ValueError(f"mirror_coef must be >= 0, got {mirror_coef}")
        policy_class = (
            self.policy_aliases.get(policy, policy) if isinstance(policy, str) else policy
        )
        if not (isinstance(policy_class, type) and issubclass(policy_class, PDGainLstmPolicy)):
            raise ValueError(
                f"MirrorRecurrentPPO trains PDGainLstmPolicy (or a subclass), got {policy!r}; "
                "valid aliases: " + ", ".join(self.policy_aliases)
            )
        if trajectories_per_batch < 1 or max_trajectory_length < 1:
            raise ValueError("trajectories_per_batch and max_trajectory_length must be >= 1")
        self.mirror_coef = float(mirror_coef)
        self.mirror_gradient = bool(mirror_gradient)
        self.trajectories_per_batch = int(trajectories_per_batch)
        self.max_trajectory_length = int(max_trajectory_length)
        self._mirror_maps_cache: tuple[SignedPermutation, th.Tensor, th.Tensor] | None = None
        self.continue_sample_count = False
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            batch_size=batch_size,
            n_epochs=n_epochs,
            gamma=gamma,
            gae_lambda=gae_lambda,
            clip_range=clip_range,
            clip_range_vf=clip_range_vf,
            normalize_advantage=normalize_advantage,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            max_grad_norm=max_grad_norm,
            target_kl=target_kl,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )

    def learn(
        self,
        total_timesteps: int,
        callback=None,
        log_interval: int = 1,
        tb_log_name: str = "MirrorRecurrentPPO",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ):
        """Stock ``learn``; with ``continue_sample_count`` set (resuming from a checkpoint) the
        sample count carries on instead of restarting at 0."""
        return super().learn(
            total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps and not self.continue_sample_count,
            progress_bar=progress_bar,
        )

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_mirror_maps_cache", "continue_sample_count"]

    # --- mirror maps -----------------------------------------------------------------------------
    def _mirror_maps(self) -> tuple[SignedPermutation, th.Tensor, th.Tensor]:
        """(observation map, action perm, action sign) from the env, fetched once."""
        if self._mirror_maps_cache is None:
            try:
                obs_map = self.env.get_attr("observation_mirror", [0])[0]
                act_map = self.env.get_attr("action_mirror", [0])[0]
            except AttributeError as err:
                raise ValueError(
                    "mirror_coef > 0 needs an env with observation_mirror and action_mirror "
                    "maps (the sb3_gaits Cassie envs have them); set mirror_coef=0 for "
                    "other envs"
                ) from err
            self._mirror_maps_cache = (
                obs_map,
                th.as_tensor(act_map.perm, device=self.device),
                th.as_tensor(act_map.sign.astype(np.float32), device=self.device),
            )
        return self._mirror_maps_cache

    def _mirrored_observations(self, observations: np.ndarray) -> np.ndarray:
        """Mirror a (n_steps, n_envs, obs_dim) buffer of normalized observations."""
        obs_map, _, _ = self._mirror_maps()
        return mirror_normalized(obs_map, observations, self.get_vec_normalize_env())

    # --- rollouts --------------------------------------------------------------------------------
    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: RecurrentRolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        """Collect a rollout, stepping only the actor per time step.

        Stock RecurrentPPO runs the actor and the critic LSTM at every step. Here each step
        runs the actor alone (:meth:`PDGainLstmPolicy.actor_step`); the critic then evaluates
        the whole rollout in a few batched passes over its trajectories
        (:meth:`_evaluate_critic`), which gives the same values (tests check it) for a fraction
        of the per-step cost. Timeouts are bootstrapped with the value of the terminal
        observation, as in stock SB3.
        """
        workers, vec_normalize = self._actor_workers(env)
        if workers is not None:
            return self._collect_in_workers(
                workers, vec_normalize, callback, rollout_buffer, n_rollout_steps
            )
        # A step's math is a few small matrix products: waking torch's intra-op threads costs
        # more than it saves (measured: 125 against 600 us per LSTM cell call on 2 cores), and
        # the env workers need the cores. The update uses all threads again.
        threads = th.get_num_threads()
        th.set_num_threads(1)
        try:
            return self._collect(env, callback, rollout_buffer, n_rollout_steps)
        finally:
            th.set_num_threads(threads)

    def _collect(self, env, callback, rollout_buffer, n_rollout_steps) -> bool:
        policy, buffer = self.policy, rollout_buffer
        policy.set_training_mode(False)
        buffer.reset()
        callback.on_rollout_start()
        actor_state = self._last_lstm_states.pi
        low, high = self.action_space.low, self.action_space.high
        truncations: list[tuple[int, int, np.ndarray]] = []

        for step in range(n_rollout_steps):
            starts = self._last_episode_starts
            # Stored as stock does: the state before the reset an episode start applies.
            buffer.hidden_states_pi[step] = actor_state[0].cpu().numpy()
            buffer.cell_states_pi[step] = actor_state[1].cpu().numpy()
            keep = th.as_tensor(1.0 - starts, dtype=th.float32, device=self.device).view(1, -1, 1)
            with th.no_grad():
                obs = obs_as_tensor(self._last_obs, self.device)
                mean, actor_state = policy.actor_step(
                    obs, (actor_state[0] * keep, actor_state[1] * keep)
                )
                actions, log_prob = sample_gaussian(mean, policy.log_std)
            actions = actions.cpu().numpy()
            new_obs, rewards, dones, infos = env.step(np.clip(actions, low, high))
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            for i, done in enumerate(dones):
                if done and infos[i].get("TimeLimit.truncated", False):
                    truncations.append((step, i, infos[i]["terminal_observation"]))
            buffer.observations[step] = self._last_obs
            buffer.actions[step] = actions
            buffer.rewards[step] = rewards
            buffer.episode_starts[step] = starts
            buffer.log_probs[step] = log_prob.cpu().numpy()
            self._last_obs, self._last_episode_starts = new_obs, dones
        self._finish_rollout(buffer, actor_state, truncations, callback)
        return True

    def _finish_rollout(self, buffer, actor_state, truncations, callback) -> None:
        """Value the collected rollout with the critic, compute GAE, and carry the LSTM states
        into the next rollout."""
        buffer.pos, buffer.full = buffer.buffer_size, True
        with th.no_grad():
            last_values, critic_state = self._evaluate_critic(
                buffer, self._last_lstm_states.vf, truncations
            )
        buffer.compute_returns_and_advantage(
            last_values=last_values, dones=self._last_episode_starts
        )
        self._last_lstm_states = RNNStates(actor_state, critic_state)
        callback.update_locals(locals())
        callback.on_rollout_end()

    @staticmethod
    def _actor_workers(env: VecEnv) -> tuple[ActorWorkerVecEnv | None, VecNormalize | None]:
        """The ``ActorWorkerVecEnv`` under ``env`` (directly or inside one ``VecNormalize``),
        or None when the rollout must step the env from here."""
        vec_normalize = env if isinstance(env, VecNormalize) else None
        base = env.venv if vec_normalize is not None else env
        if isinstance(base, ActorWorkerVecEnv):
            return base, vec_normalize
        return None, None

    def _collect_in_workers(
        self,
        workers: ActorWorkerVecEnv,
        vec_normalize: VecNormalize | None,
        callback: BaseCallback,
        buffer: RecurrentRolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        """Collect a rollout with the actor stepped inside the env workers
        (:mod:`sb3_gaits.actor_workers`), then replay its steps to the callbacks.

        Observation statistics stay fixed during the rollout and take in all of its
        observations afterwards; reward normalization, if on, runs step by step here as
        ``VecNormalize`` would.
        """
        self.policy.set_training_mode(False)
        buffer.reset()
        callback.on_rollout_start()
        normalizer = (
            ObservationNormalizer.from_running_stats(
                vec_normalize.obs_rms, vec_normalize.clip_obs, vec_normalize.epsilon
            )
            if vec_normalize is not None and vec_normalize.norm_obs
            else None
        )
        actor_state = tuple(x.cpu().numpy() for x in self._last_lstm_states.pi)
        seeds = np.random.randint(0, 2**31 - 1, size=workers.num_envs)  # noqa: NPY002
        segments = workers.collect_segments(
            self.policy.actor_copy(),
            normalizer,
            n_rollout_steps,
            actor_state,
            self._last_episode_starts,
            seeds,
            self.max_trajectory_length,
        )

        n_envs = workers.num_envs
        for i, segment in enumerate(segments):
            buffer.observations[:, i] = segment.observations
            buffer.actions[:, i] = segment.actions
            buffer.log_probs[:, i] = segment.log_probs
            buffer.episode_starts[:, i] = segment.episode_starts
            buffer.hidden_states_pi[segment.state_steps, :, i] = segment.state_h
            buffer.cell_states_pi[segment.state_steps, :, i] = segment.state_c
        rewards = np.stack([s.rewards for s in segments], axis=1)
        dones = np.stack([s.dones for s in segments], axis=1)
        next_obs = np.stack([s.raw_next_observations for s in segments], axis=1)
        if normalizer is not None:
            if vec_normalize.training:
                vec_normalize.obs_rms.update(next_obs.reshape(-1, next_obs.shape[-1]))
            next_obs = normalizer(next_obs)
        truncations: list[tuple[int, int, np.ndarray]] = []
        infos_by_env = [segment.infos.unpack() for segment in segments]
        for step in range(n_rollout_steps):
            infos = [env_infos[step] for env_infos in infos_by_env]
            step_dones = dones[step]
            for i in np.flatnonzero(step_dones):
                if normalizer is not None:  # as VecNormalize hands them to callbacks
                    infos[i]["terminal_observation"] = normalizer(infos[i]["terminal_observation"])
                if infos[i].get("TimeLimit.truncated", False):
                    truncations.append((step, i, infos[i]["terminal_observation"]))
            step_rewards = rewards[step]
            if vec_normalize is not None:
                if vec_normalize.training:
                    vec_normalize._update_reward(step_rewards)
                step_rewards = vec_normalize.normalize_reward(step_rewards)
                vec_normalize.returns[step_dones] = 0
            buffer.rewards[step] = step_rewards
            self.num_timesteps += n_envs
            callback.update_locals(
                {
                    "infos": infos,
                    "dones": step_dones,
                    "rewards": step_rewards,
                    "new_obs": next_obs[step],
                }
            )
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, step_dones)

        final = np.stack([s.final_raw_observation for s in segments])
        self._last_obs = normalizer(final) if normalizer is not None else final
        self._last_episode_starts = dones[-1].copy()
        actor_state = tuple(
            th.as_tensor(np.stack([s.final_state[k] for s in segments], axis=1), device=self.device)
            for k in (0, 1)
        )
        self._finish_rollout(buffer, actor_state, truncations, callback)
        return True

    def _critic_run(self, obs: th.Tensor, lengths: np.ndarray, state):
        """Critic over padded sequences (T, K, obs_dim) of the given lengths: values (T, K) and
        the LSTM state at each sequence's true end."""
        policy = self.policy
        steps, n_seq = obs.shape[:2]
        features = policy.extract_features(obs.reshape(steps * n_seq, -1)).view(steps, n_seq, -1)
        packed = pack_padded_sequence(features, th.as_tensor(lengths), enforce_sorted=False)
        output, final = policy.lstm_critic(packed, state)
        output, _ = pad_packed_sequence(output, total_length=steps)
        latent = policy.mlp_extractor.forward_critic(output.reshape(steps * n_seq, -1))
        return policy.value_net(latent).view(steps, n_seq), final

    def _evaluate_critic(self, buffer, initial_state, truncations):
        """Values of every step of the rollout in ``buffer`` (written into it), with the LSTM
        states the training trajectories start from, the timeout bootstraps, and the values of
        the observations after the last step.

        The rollout is cut as :meth:`train` cuts it; pieces run in waves, each wave one packed
        LSTM call, a piece running in the wave after the one its predecessor (the piece before
        it in the same episode) ran in.
        """
        index = split_trajectories(buffer.episode_starts, self.max_trajectory_length)
        n_envs = buffer.n_envs
        layers, _, hidden = initial_state[0].shape
        observations = th.as_tensor(buffer.observations, dtype=th.float32, device=self.device)
        h0 = th.zeros(layers, len(index), hidden, device=self.device)
        c0 = th.zeros_like(h0)
        h_end, c_end = th.zeros_like(h0), th.zeros_like(h0)
        predecessor = np.full(len(index), -1)
        wave = np.zeros(len(index), dtype=int)
        last_piece = np.full(n_envs, -1)
        for j in np.lexsort((index.start, index.env)):
            env = index.env[j]
            if not index.starts_episode[j] and last_piece[env] >= 0:
                predecessor[j] = last_piece[env]
                wave[j] = wave[predecessor[j]] + 1
            elif not index.starts_episode[j]:  # continues an episode of the last rollout
                h0[:, j], c0[:, j] = initial_state[0][:, env], initial_state[1][:, env]
            last_piece[env] = j
        for w in range(wave.max() + 1):
            pieces = np.flatnonzero(wave == w)
            for j in pieces[predecessor[pieces] >= 0]:
                h0[:, j], c0[:, j] = h_end[:, predecessor[j]], c_end[:, predecessor[j]]
            lengths = index.length[pieces]
            offsets = np.arange(lengths.max())[:, None]
            rows = np.minimum(index.start[pieces][None, :] + offsets, buffer.buffer_size - 1)
            cols = np.repeat(index.env[pieces][None, :], len(offsets), axis=0)
            state = (h0[:, pieces].contiguous(), c0[:, pieces].contiguous())
            values, (h_n, c_n) = self._critic_run(observations[rows, cols], lengths, state)
            valid = offsets < lengths[None, :]
            buffer.values[rows[valid], cols[valid]] = values.cpu().numpy()[valid]
            h_end[:, pieces], c_end[:, pieces] = h_n, c_n
        # train() starts each piece from these: (K, layers, hidden) at (start row, env column).
        buffer.hidden_states_vf[index.start, :, index.env] = h0.cpu().numpy().swapaxes(0, 1)
        buffer.cell_states_vf[index.start, :, index.env] = c0.cpu().numpy().swapaxes(0, 1)

        def one_step_values(obs: np.ndarray, pieces: np.ndarray, keep: np.ndarray):
            state = (h_end[:, pieces] * keep, c_end[:, pieces] * keep)
            obs_t = th.as_tensor(obs, dtype=th.float32, device=self.device)[None]
            return self._critic_run(obs_t, np.ones(len(pieces), dtype=np.int64), state)

        ends = index.start + index.length - 1
        if truncations:
            # A timeout: add gamma * V(terminal observation), the episode's memory continued.
            pieces = np.array(
                [np.flatnonzero((index.env == e) & (ends == t))[0] for t, e, _ in truncations]
            )
            terminal = np.stack([obs for _, _, obs in truncations])
            values, _ = one_step_values(terminal, pieces, th.ones(1, len(pieces), 1))
            for (t, e, _), value in zip(truncations, values[0].cpu().numpy(), strict=True):
                buffer.rewards[t, e] += self.gamma * value
        keep = th.as_tensor(1.0 - self._last_episode_starts, dtype=th.float32).view(1, -1, 1)
        # Each env's final piece ends at the last step; its end state is carried into the next
        # rollout, and one more step gives the values of the observations after it.
        last_values, _ = one_step_values(self._last_obs, last_piece, keep)
        return last_values[0], (
            h_end[:, last_piece].contiguous(),
            c_end[:, last_piece].contiguous(),
        )

    # --- update ----------------------------------------------------------------------------------
    def train(self) -> None:
        if not isinstance(self.action_space, spaces.Box):
            raise ValueError("MirrorRecurrentPPO needs a Box action space")
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)
        clip_range_vf = (
            self.clip_range_vf(self._current_progress_remaining) if self.clip_range_vf else None
        )

        buffer = self.rollout_buffer
        index = split_trajectories(buffer.episode_starts, self.max_trajectory_length)
        device = self.device

        def tensor(x: np.ndarray) -> th.Tensor:
            return th.as_tensor(x, device=device)

        observations = tensor(buffer.observations.astype(np.float32))
        data = {
            "actions": tensor(buffer.actions.astype(np.float32)),
            "old_values": tensor(buffer.values.astype(np.float32)),
            "old_log_prob": tensor(buffer.log_probs.astype(np.float32)),
            "advantages": tensor(buffer.advantages.astype(np.float32)),
            "returns": tensor(buffer.returns.astype(np.float32)),
        }
        # (n_steps, layers, n_envs, hidden) -> per trajectory (layers, K, hidden), zeroed where
        # the trajectory starts an episode (the rollout stored the pre-reset state there).
        keep = tensor((1.0 - buffer.episode_starts[index.start, index.env]).astype(np.float32))
        keep = keep.view(1, -1, 1)

        def initial(states: np.ndarray) -> th.Tensor:
            return tensor(states[index.start, :, index.env].swapaxes(0, 1)) * keep

        initial_pi = (initial(buffer.hidden_states_pi), initial(buffer.cell_states_pi))
        initial_vf = (initial(buffer.hidden_states_vf), initial(buffer.cell_states_vf))
        use_mirror = self.mirror_coef > 0
        if use_mirror:
            mirrored_obs = tensor(self._mirrored_observations(buffer.observations))
            _, act_perm, act_sign = self._mirror_maps()
        fresh = tensor(index.starts_episode.astype(np.float32))

        logs: dict[str, list[float]] = {
            k: [] for k in ("pg", "value", "entropy", "clip", "kl", "mirror")
        }
        continue_training = True
        for epoch in range(self.n_epochs):
            # The global RNG, which SB3 seeds (set_random_seed), as its own buffers use.
            order = np.random.permutation(len(index))  # noqa: NPY002
            for begin in range(0, len(order), self.trajectories_per_batch):
                chosen = order[begin : begin + self.trajectories_per_batch]
                steps = int(index.length[chosen].max())
                offsets = np.arange(steps)[:, None]
                rows = np.minimum(index.start[chosen][None, :] + offsets, buffer.buffer_size - 1)
                cols = np.repeat(index.env[chosen][None, :], steps, axis=0)
                mask = tensor(offsets < index.length[chosen][None, :])
                rows_t, cols_t = tensor(rows), tensor(cols)
                chosen_t = tensor(chosen)
                batch = {k: v[rows_t, cols_t] for k, v in data.items()}
                states = RNNStates(
                    (initial_pi[0][:, chosen_t], initial_pi[1][:, chosen_t]),
                    (initial_vf[0][:, chosen_t], initial_vf[1][:, chosen_t]),
                )
                values, log_prob, mean, mirrored_mean = self.policy.evaluate_trajectories(
                    observations[rows_t, cols_t],
                    batch["actions"],
                    states,
                    mirrored_obs[rows_t, cols_t] if use_mirror else None,
                    mirror_gradient=self.mirror_gradient,
                )

                advantages = batch["advantages"]
                valid = advantages[mask]
                # A minibatch can hold a single valid step (a one-step piece at a rollout's
                # end); the std of one value is NaN, so it is left unnormalized, as SB3 does.
                if self.normalize_advantage and valid.numel() > 1:
                    advantages = (advantages - valid.mean()) / (valid.std() + 1e-8)
                ratio = th.exp(log_prob - batch["old_log_prob"])
                surrogate = th.min(
                    advantages * ratio,
                    advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range),
                )
                policy_loss = -surrogate[mask].mean()
                if clip_range_vf is None:
                    values_pred = values
                else:
                    values_pred = batch["old_values"] + th.clamp(
                        values - batch["old_values"], -clip_range_vf, clip_range_vf
                    )
                value_loss = ((batch["returns"] - values_pred) ** 2)[mask].mean()
                entropy_loss = -(-log_prob[mask]).mean()  # log-prob estimate (fixed std)
                loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss

                if use_mirror:
                    mirror_mask = mask & (fresh[chosen_t][None, :] > 0)
                    remapped = mirrored_mean[..., act_perm] * act_sign
                    if mirror_mask.any():
                        mirror_loss = ((mean - remapped) ** 2).mean(dim=-1)[mirror_mask].mean()
                    else:
                        mirror_loss = th.zeros((), device=device)
                    loss = loss + self.mirror_coef * mirror_loss
                    logs["mirror"].append(mirror_loss.item())

                with th.no_grad():
                    log_ratio = log_prob - batch["old_log_prob"]
                    approx_kl = ((th.exp(log_ratio) - 1) - log_ratio)[mask].mean().item()
                logs["pg"].append(policy_loss.item())
                logs["value"].append(value_loss.item())
                logs["entropy"].append(entropy_loss.item())
                logs["clip"].append(((ratio - 1).abs() > clip_range).float()[mask].mean().item())
                logs["kl"].append(approx_kl)
                if self.target_kl is not None and approx_kl > 1.5 * self.target_kl:
                    continue_training = False
                    if self.verbose >= 1:
                        print(f"Early stopping at epoch {epoch}: approx KL {approx_kl:.3f}")
                    break

                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
            self._n_updates += 1
            if not continue_training:
                break

        self.logger.record("train/entropy_loss", float(np.mean(logs["entropy"])))
        self.logger.record("train/policy_gradient_loss", float(np.mean(logs["pg"])))
        self.logger.record("train/value_loss", float(np.mean(logs["value"])))
        self.logger.record("train/approx_kl", float(np.mean(logs["kl"])))
        self.logger.record("train/clip_fraction", float(np.mean(logs["clip"])))
        self.logger.record("train/loss", loss.item())
        if use_mirror:
            self.logger.record("train/mirror_loss", float(np.mean(logs["mirror"])))
        self.logger.record(
            "train/explained_variance",
            explained_variance(buffer.values.flatten(), buffer.returns.flatten()),
        )
        self.logger.record("train/std", float(th.exp(self.policy.log_std).mean()))
        self.logger.record("train/trajectories", len(index))
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        if clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)
