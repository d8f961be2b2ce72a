"""``ActorWorkerVecEnv``: subprocess envs that also step a copy of the actor during rollouts.

With ``SubprocVecEnv`` every time step is a round trip: the main process computes the
actions, sends them, and waits for the slowest env before the next step. On a 2-core machine
two Cassie envs stepped that way gave about 750 samples/s in total, where the same two envs
stepped independently in two processes gave about 1,280 (both measured in one session): the
lock step, the pipe and the main process's turn each step eat the rest.

Here each worker process holds its env and, for the length of a rollout, a copy of the actor
(:class:`sb3_gaits.policies.LstmActor`) and the observation-normalization statistics. The
main process sends them once, each worker collects its whole share of the rollout on its own
(normalize, actor step, sample, step the env, reset at episode ends), and sends back arrays.
:class:`sb3_gaits.ppo_mirror.MirrorRecurrentPPO` uses this path whenever its env is an
``ActorWorkerVecEnv``, possibly inside a ``VecNormalize``; everything else (``step``,
``reset``, ``env_method``, evaluation, rendering) is the ``SubprocVecEnv`` it derives from.

What differs from stepping through ``VecNormalize`` one step at a time: the normalization
statistics stay fixed during a rollout and are updated afterwards with all of its
observations; callbacks see the rollout's steps replayed after it was collected.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, fields, is_dataclass
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import SubprocVecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sb3_gaits.policies import LstmActor
from sb3_gaits.trajectories import split_trajectories

#: Seconds a worker is given to exit after SIGTERM when the env closes mid-collection.
WORKER_EXIT_TIMEOUT = 10.0


@dataclass(frozen=True)
class ObservationNormalizer:
    """Fixed observation normalization, as ``VecNormalize.normalize_obs`` applies it."""

    mean: np.ndarray
    var: np.ndarray
    clip: float
    epsilon: float

    @classmethod
    def from_running_stats(cls, rms: RunningMeanStd, clip: float, epsilon: float):
        return cls(rms.mean.copy(), rms.var.copy(), float(clip), float(epsilon))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        scaled = (obs - self.mean) / np.sqrt(self.var + self.epsilon)
        return np.clip(scaled, -self.clip, self.clip).astype(np.float32)


@dataclass
class PackedInfos:
    """A segment's per-step ``info`` dicts, sent as one column per key.

    Pickling 25,000 dicts of small arrays took about 400 us per step between the two
    processes, more than a quarter of a sample's cost; columns take a few. Keys found in every
    step with the same kind (arrays of one shape and dtype, numpy or Python scalars or strings
    of one type, or dataclasses of one type such as the env's
    :class:`~sb3_gaits.envs.step_record.StepRecord`, packed field by field) are columns; the
    rest (``terminal_observation``, ``episode``, ...) stay per step in ``extras``.
    :meth:`unpack` gives the dicts back (arrays as views of their column).
    """

    n_steps: int
    arrays: dict[str, np.ndarray]
    scalars: dict[str, list]
    extras: dict[int, dict[str, Any]]
    #: key -> (the dataclass, one column per field, in field order)
    records: dict[str, tuple[type, list[np.ndarray | list]]] = field(default_factory=dict)

    @classmethod
    def pack(cls, infos: Sequence[dict[str, Any]]) -> PackedInfos:
        arrays: dict[str, np.ndarray] = {}
        scalars: dict[str, list] = {}
        records: dict[str, tuple[type, list[np.ndarray | list]]] = {}
        first = infos[0] if infos else {}
        for key, value in first.items():
            column = [info.get(key, _MISSING) for info in infos]
            packed = _packed_column(column)
            if isinstance(packed, np.ndarray):
                arrays[key] = packed
            elif packed is not None:
                scalars[key] = packed
            elif is_dataclass(value) and all(type(v) is type(value) for v in column):
                fields_packed = [
                    _packed_column([getattr(v, f.name) for v in column]) for f in fields(value)
                ]
                if all(p is not None for p in fields_packed):
                    records[key] = (type(value), fields_packed)
        columns = arrays.keys() | scalars.keys() | records.keys()
        extras = {}
        for t, info in enumerate(infos):
            rest = {k: v for k, v in info.items() if k not in columns}
            if rest:
                extras[t] = rest
        return cls(len(infos), arrays, scalars, extras, records)

    def unpack(self) -> list[dict[str, Any]]:
        infos = [{} for _ in range(self.n_steps)]
        for key, column in (*self.arrays.items(), *self.scalars.items()):
            for info, value in zip(infos, column, strict=True):
                info[key] = value
        for key, (record_type, columns) in self.records.items():
            for info, values in zip(infos, zip(*columns, strict=True), strict=True):
                info[key] = record_type(*values)
        for t, rest in self.extras.items():
            infos[t].update(rest)
        return infos


def _packed_column(column: list) -> np.ndarray | list | None:
    """Arrays of one shape and dtype stacked, numpy scalars of one type as an array (its
    elements come back as the same scalars), Python scalars or strings of one type (or all
    None) as a list, or None for a column of any other kind."""
    value = column[0]
    if isinstance(value, np.ndarray) and all(
        isinstance(v, np.ndarray) and v.shape == value.shape and v.dtype == value.dtype
        for v in column
    ):
        return np.stack(column)
    if isinstance(value, np.generic) and all(type(v) is type(value) for v in column):
        return np.array(column, dtype=value.dtype)
    if type(value) in (bool, int, float, str, type(None)) and all(
        type(v) is type(value) for v in column
    ):
        return column
    return None


_MISSING = object()


@dataclass
class RolloutSegment:
    """One worker's share of a rollout, in time order (``n`` steps).

    ``observations`` are what the actor saw (normalized when a normalizer was given);
    ``raw_next_observations`` the unnormalized observations after each step (the reset
    observation after an episode end), for the normalization statistics. ``actions`` are the
    unclipped samples, as SB3 stores them. ``state_steps`` are the steps where a training
    trajectory may start, with the actor state before that step (before any episode-start
    reset) in ``state_h``/``state_c`` (k, layers, hidden).
    """

    observations: np.ndarray
    raw_next_observations: np.ndarray
    actions: np.ndarray
    log_probs: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    episode_starts: np.ndarray
    infos: PackedInfos
    state_steps: np.ndarray
    state_h: np.ndarray
    state_c: np.ndarray
    final_raw_observation: np.ndarray
    final_state: tuple[np.ndarray, np.ndarray]


class ActorRolloutWrapper(gym.Wrapper):
    """Worker side: remembers the observation the env last returned, and collects rollout
    segments with a given actor (:meth:`collect_segment`). Otherwise transparent."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._obs = obs
        return obs, reward, terminated, truncated, info

    def collect_segment(
        self,
        actor: LstmActor,
        normalizer: ObservationNormalizer | None,
        n_steps: int,
        state: tuple[np.ndarray, np.ndarray],
        episode_start: bool,
        seed: int,
        max_trajectory_length: int,
        trainer_pid: int | None = None,
    ) -> RolloutSegment:
        """Step the env ``n_steps`` times with ``actor``, continuing its current episode.

        :param actor: the actor to act with (its weights stay fixed).
        :param normalizer: observation normalization, or None.
        :param n_steps: steps to collect.
        :param state: the actor's (h, c) for this env, each (layers, hidden).
        :param episode_start: whether the current observation starts an episode (the state is
            then reset before the first step).
        :param seed: seed of the action noise of this segment.
        :param max_trajectory_length: the trainer's trajectory cut, to know which steps'
            actor states it needs.
        :param trainer_pid: the training process; the segment is abandoned (and this worker
            exits) when it is gone, rather than running on for minutes after a kill.
        """
        if self._obs is None:
            raise RuntimeError("collect_segment before the env was reset")
        rng = np.random.default_rng(int(seed))
        low, high = self.action_space.low, self.action_space.high
        h = np.array(state[0], dtype=np.float32)
        c = np.array(state[1], dtype=np.float32)
        zero = np.zeros_like(h)
        obs_dim = int(np.prod(self.observation_space.shape))
        observations = np.zeros((n_steps, obs_dim), dtype=np.float32)
        raw_next = np.zeros((n_steps, obs_dim), dtype=np.float32)
        actions = np.zeros((n_steps, *self.action_space.shape), dtype=np.float32)
        log_probs, rewards = np.zeros(n_steps, np.float32), np.zeros(n_steps, np.float32)
        dones, starts = np.zeros(n_steps, bool), np.zeros(n_steps, bool)
        states_h, states_c = np.zeros((2, n_steps, *h.shape), dtype=np.float32)
        infos: list[dict[str, Any]] = []
        obs, start = self._obs, bool(episode_start)
        for t in range(n_steps):
            if trainer_pid is not None and t % 1000 == 999 and not _process_alive(trainer_pid):
                raise SystemExit(f"the training process {trainer_pid} is gone")
            seen = normalizer(obs) if normalizer is not None else np.asarray(obs, np.float32)
            states_h[t], states_c[t] = h, c
            mean, (h, c) = actor.step(seen, (zero, zero) if start else (h, c))
            action, log_probs[t] = actor.sample(mean, rng)
            obs, reward, terminated, truncated, info = self.step(np.clip(action, low, high))
            done = terminated or truncated
            # The VecEnv conventions SubprocVecEnv's workers follow.
            info["TimeLimit.truncated"] = truncated and not terminated
            if done:
                info["terminal_observation"] = obs
                obs, _ = self.reset()
            observations[t], actions[t] = seen, action
            rewards[t], dones[t], starts[t] = reward, done, start
            raw_next[t] = obs
            infos.append(info)
            start = done
        # Only the states where a training trajectory can begin travel back.
        index = split_trajectories(starts[:, None].astype(np.float32), max_trajectory_length)
        return RolloutSegment(
            observations=observations,
            raw_next_observations=raw_next,
            actions=actions,
            log_probs=log_probs,
            rewards=rewards,
            dones=dones,
            episode_starts=starts,
            infos=PackedInfos.pack(infos),
            state_steps=index.start,
            state_h=states_h[index.start],
            state_c=states_c[index.start],
            final_raw_observation=np.asarray(obs, np.float32),
            final_state=(h, c),
        )


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, owned by someone else
        return True
    return True


def _wrapped(env_fn: Callable[[], gym.Env]) -> gym.Env:
    return ActorRolloutWrapper(env_fn())


class ActorWorkerVecEnv(SubprocVecEnv):
    """``SubprocVecEnv`` whose workers can also collect whole rollout segments with a copy of
    the actor (:meth:`collect_segments`), one segment per env, all in parallel.

    :param env_fns: environment constructors, one per worker process.
    :param start_method: multiprocessing start method (``SubprocVecEnv``'s default if None).
    """

    def __init__(self, env_fns: list[Callable[[], gym.Env]], start_method: str | None = None):
        super().__init__([partial(_wrapped, fn) for fn in env_fns], start_method=start_method)
        self._replay: Iterator[VecEnvStepReturn] | None = None
        # Whether workers still owe segments of a collection (set while one is under way).
        self._collecting = False

    @contextmanager
    def replaying(
        self, segments: Sequence[RolloutSegment]
    ) -> Iterator[list[dict[int, np.ndarray]]]:
        """While open, each ``step`` returns the next recorded step of ``segments`` (raw next
        observations, rewards, dones, infos) instead of stepping the envs.

        This lets the wrappers above (``VecNormalize``) do their own per-step bookkeeping for a
        rollout the workers collected on their own. Yields, per step, the raw terminal
        observation of each env whose episode ended there (wrappers may rewrite the infos').
        """
        next_obs = np.stack([s.raw_next_observations for s in segments], axis=1)
        rewards = np.stack([s.rewards for s in segments], axis=1)
        dones = np.stack([s.dones for s in segments], axis=1)
        infos_by_env = [s.infos.unpack() for s in segments]
        self._replay = (
            (next_obs[t], rewards[t], dones[t], [infos[t] for infos in infos_by_env])
            for t in range(len(rewards))
        )
        terminal = [
            {
                i: infos[t]["terminal_observation"]
                for i, infos in enumerate(infos_by_env)
                if dones[t, i]
            }
            for t in range(len(rewards))
        ]
        try:
            yield terminal
        finally:
            self._replay = None

    def step_async(self, actions: np.ndarray) -> None:
        if self._replay is None:
            super().step_async(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._replay is None:
            return super().step_wait()
        try:
            return next(self._replay)
        except StopIteration:
            raise RuntimeError("stepped past the end of the replayed rollout") from None

    def collect_segments(
        self,
        actor: LstmActor,
        normalizer: ObservationNormalizer | None,
        n_steps: int,
        states: tuple[np.ndarray, np.ndarray],
        episode_starts: Sequence[bool],
        seeds: Sequence[int],
        max_trajectory_length: int,
    ) -> list[RolloutSegment]:
        """Every worker collects ``n_steps`` steps at once; one :class:`RolloutSegment` per env.

        :param states: the actor's (h, c), each (layers, n_envs, hidden).
        :param episode_starts: per env, whether its current observation starts an episode.
        :param seeds: per env, the seed of its action noise.
        """
        for i, remote in enumerate(self.remotes):
            args = (
                actor,
                normalizer,
                n_steps,
                (states[0][:, i], states[1][:, i]),
                bool(episode_starts[i]),
                int(seeds[i]),
                max_trajectory_length,
                os.getpid(),
            )
            self._collecting = True  # from the first request on, a worker may owe a segment
            remote.send(("env_method", ("collect_segment", args, {})))
        segments = []
        for i, remote in enumerate(self.remotes):
            try:
                segments.append(remote.recv())
            except EOFError:
                raise RuntimeError(
                    f"env worker {i} died while collecting a rollout segment (its traceback "
                    "is printed above)"
                ) from None
        self._collecting = False
        return segments

    def close(self) -> None:
        """Close the workers; during a collection (an interrupted ``learn``, Ctrl-C) stop them
        instead: a worker blocked sending its segment would never read the close request."""
        if self.closed or not self._collecting:
            super().close()
            return
        for process in self.processes:
            process.terminate()
        for i, process in enumerate(self.processes):
            process.join(timeout=WORKER_EXIT_TIMEOUT)
            if process.is_alive():
                raise RuntimeError(
                    f"env worker {i} (pid {process.pid}) did not stop within "
                    f"{WORKER_EXIT_TIMEOUT:g} s of SIGTERM while closing mid-collection"
                )
        for remote in self.remotes:
            remote.close()
        self._collecting, self.closed = False, True
