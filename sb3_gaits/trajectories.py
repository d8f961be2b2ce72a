"""Cutting a rollout into the trajectories the recurrent update trains on (pure numpy).

Shared by the trainer (:mod:`sb3_gaits.ppo_mirror`) and the rollout workers
(:mod:`sb3_gaits.actor_workers`), which send back only the LSTM states where a trajectory
begins.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrajectoryIndex:
    """Where each trajectory of a rollout lies: column ``env``, rows
    ``start .. start + length - 1``; ``starts_episode`` when its first step begins an episode."""

    env: np.ndarray
    start: np.ndarray
    length: np.ndarray
    starts_episode: np.ndarray

    def __len__(self) -> int:
        return len(self.env)

    def padded_rows(self, pieces: np.ndarray, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
        """(rows, columns), each (T, len(pieces)), that gather ``pieces`` time-first from an
        (n_steps, n_envs, ...) array, T being the longest piece; rows past a piece's end repeat
        a valid row (mask them with :meth:`valid`)."""
        offsets = np.arange(self.length[pieces].max())[:, None]
        rows = np.minimum(self.start[pieces][None, :] + offsets, n_steps - 1)
        cols = np.repeat(self.env[pieces][None, :], len(offsets), axis=0)
        return rows, cols

    def valid(self, pieces: np.ndarray) -> np.ndarray:
        """(T, len(pieces)) mask of the steps :meth:`padded_rows` gathers that lie in a piece."""
        lengths = self.length[pieces]
        return np.arange(lengths.max())[:, None] < lengths[None, :]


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
