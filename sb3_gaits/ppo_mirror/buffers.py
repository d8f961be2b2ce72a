"""The rollout buffer of :class:`~sb3_gaits.ppo_mirror.MirrorRecurrentPPO`: trajectories, the
critic's batched pass over them, and padded, masked minibatches of whole trajectories."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.recurrent.buffers import RecurrentRolloutBuffer
from sb3_contrib.common.recurrent.type_aliases import RNNStates

from sb3_gaits.trajectories import TrajectoryIndex, split_trajectories

LstmState = tuple[th.Tensor, th.Tensor]
#: ``critic(obs (T, K, obs_dim), lengths (K,), state) -> (values (T, K), state at each end)``,
#: as :meth:`sb3_gaits.policies.PDGainLstmPolicy.critic_values` computes it.
Critic = Callable[[th.Tensor, np.ndarray, LstmState], tuple[th.Tensor, LstmState]]


@dataclass(frozen=True)
class Timeout:
    """An episode that ended by its time limit at ``step`` of env ``env``: its return is
    bootstrapped with the value of ``terminal_observation`` (normalized as the rollout's)."""

    step: int
    env: int
    terminal_observation: np.ndarray


@dataclass(frozen=True)
class TrajectoryBatch:
    """A minibatch of K whole trajectories, padded to the longest (T steps), time first."""

    observations: th.Tensor  # (T, K, obs_dim)
    mirrored_observations: th.Tensor | None  # (T, K, obs_dim), their mirror images
    actions: th.Tensor  # (T, K, act_dim)
    old_values: th.Tensor  # (T, K)
    old_log_prob: th.Tensor  # (T, K)
    advantages: th.Tensor  # (T, K)
    returns: th.Tensor  # (T, K)
    mask: th.Tensor  # (T, K) bool: the step lies in its trajectory (not padding)
    starts_episode: th.Tensor  # (K,) bool: the trajectory's first step begins an episode
    lstm_states: RNNStates  # initial actor and critic states, each (layers, K, hidden)


class TrajectoryRolloutBuffer(RecurrentRolloutBuffer):
    """sb3-contrib's recurrent rollout buffer, used trajectory by trajectory.

    The collector writes each step's observation, action, log-probability, reward and
    episode start, the actor's LSTM state wherever a trajectory can begin, and the
    :class:`Timeout` of each truncated episode. :meth:`finish` then cuts the rollout into
    trajectories (at episode starts and every ``max_trajectory_length`` steps), values every
    step with the critic in a few batched passes, bootstraps the timeouts and computes GAE;
    :meth:`minibatches` serves the trajectories in random order.

    :param buffer_size: steps per env.
    :param observation_space: the observation space.
    :param action_space: the action space.
    :param hidden_state_shape: (buffer_size, layers, n_envs, hidden) of the stored LSTM states.
    :param device: torch device of the minibatches.
    :param gae_lambda: GAE lambda.
    :param gamma: discount factor.
    :param n_envs: envs stepped in parallel.
    :param max_trajectory_length: longest trajectory, in steps.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        hidden_state_shape: tuple[int, int, int, int],
        device: th.device | str = "auto",
        gae_lambda: float = 1.0,
        gamma: float = 0.99,
        n_envs: int = 1,
        max_trajectory_length: int = 300,
    ):
        self.max_trajectory_length = int(max_trajectory_length)
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            hidden_state_shape,
            device,
            gae_lambda=gae_lambda,
            gamma=gamma,
            n_envs=n_envs,
        )

    def reset(self) -> None:
        super().reset()
        self.timeouts: list[Timeout] = []
        self._trajectories: TrajectoryIndex | None = None
        self._tensors: dict[str, th.Tensor] | None = None

    @property
    def trajectories(self) -> TrajectoryIndex:
        """The rollout cut into trajectories (after :meth:`finish`)."""
        if self._trajectories is None:
            raise RuntimeError("the rollout is not finished: call finish() first")
        return self._trajectories

    # --- after the rollout ------------------------------------------------------------------------
    def finish(
        self,
        critic: Critic,
        initial_state: LstmState,
        last_observations: np.ndarray,
        last_episode_starts: np.ndarray,
    ) -> LstmState:
        """Value the full rollout, bootstrap its timeouts and compute returns and advantages.

        :param critic: the critic over padded trajectories (see :data:`Critic`).
        :param initial_state: the critic's LSTM state at the rollout's start, per env.
        :param last_observations: the observations after the last step.
        :param last_episode_starts: whether each of those begins an episode.
        :return: the critic's LSTM state after the last step, to carry into the next rollout.
        """
        self.pos, self.full = self.buffer_size, True
        self._trajectories = split_trajectories(self.episode_starts, self.max_trajectory_length)
        with th.no_grad():
            h_end, c_end, last_piece = self._value_trajectories(critic, initial_state)
            self._bootstrap_timeouts(critic, h_end, c_end)
            # Each env's final piece ends at the last step: one more critic step from its end
            # state gives the values of the observations after it.
            keep = th.as_tensor(1.0 - last_episode_starts, dtype=th.float32).view(1, -1, 1)
            state = (h_end[:, last_piece] * keep, c_end[:, last_piece] * keep)
            last_values, _ = self._one_step(critic, last_observations, state)
        self.compute_returns_and_advantage(last_values=last_values[0], dones=last_episode_starts)
        return h_end[:, last_piece].contiguous(), c_end[:, last_piece].contiguous()

    def _value_trajectories(self, critic: Critic, initial_state: LstmState):
        """Write every step's value and each trajectory's initial critic state.

        Pieces run in waves, each wave one packed LSTM call; a piece runs in the wave after its
        predecessor (the piece before it in the same episode), from that one's end state.
        :return: every piece's end state (h, c), and each env's last piece.
        """
        index = self._trajectories
        layers, _, hidden = initial_state[0].shape
        observations = th.as_tensor(self.observations, dtype=th.float32, device=self.device)
        h0 = th.zeros(layers, len(index), hidden, device=self.device)
        c0 = th.zeros_like(h0)
        h_end, c_end = th.zeros_like(h0), th.zeros_like(h0)
        predecessor = np.full(len(index), -1)
        wave = np.zeros(len(index), dtype=int)
        last_piece = np.full(self.n_envs, -1)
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
            rows, cols = index.padded_rows(pieces, self.buffer_size)
            state = (h0[:, pieces].contiguous(), c0[:, pieces].contiguous())
            values, (h_n, c_n) = critic(observations[rows, cols], index.length[pieces], state)
            valid = index.valid(pieces)
            self.values[rows[valid], cols[valid]] = values.cpu().numpy()[valid]
            h_end[:, pieces], c_end[:, pieces] = h_n, c_n
        # Training starts each piece from these: (K, layers, hidden) at (start row, env column).
        self.hidden_states_vf[index.start, :, index.env] = h0.cpu().numpy().swapaxes(0, 1)
        self.cell_states_vf[index.start, :, index.env] = c0.cpu().numpy().swapaxes(0, 1)
        return h_end, c_end, last_piece

    def _bootstrap_timeouts(self, critic: Critic, h_end: th.Tensor, c_end: th.Tensor) -> None:
        """Add gamma * V(terminal observation) to the reward of each timeout, the episode's
        memory continued (stock SB3 bootstraps timeouts the same way)."""
        if not self.timeouts:
            return
        index = self._trajectories
        ends = index.start + index.length - 1
        pieces = np.array(
            [np.flatnonzero((index.env == t.env) & (ends == t.step))[0] for t in self.timeouts]
        )
        terminal = np.stack([t.terminal_observation for t in self.timeouts])
        values, _ = self._one_step(critic, terminal, (h_end[:, pieces], c_end[:, pieces]))
        for timeout, value in zip(self.timeouts, values[0].cpu().numpy(), strict=True):
            self.rewards[timeout.step, timeout.env] += self.gamma * value

    def _tensor(self, array: np.ndarray) -> th.Tensor:
        return self.to_torch(array, copy=False)

    def _one_step(self, critic: Critic, obs: np.ndarray, state: LstmState):
        obs_t = th.as_tensor(obs, dtype=th.float32, device=self.device)[None]
        return critic(obs_t, np.ones(len(obs), dtype=np.int64), state)

    # --- training ---------------------------------------------------------------------------------
    def minibatches(
        self, trajectories_per_batch: int, mirrored_observations: np.ndarray | None = None
    ) -> Iterator[TrajectoryBatch]:
        """One epoch: every trajectory once, in random order, ``trajectories_per_batch`` at a
        time.

        :param mirrored_observations: the mirror images of the rollout's observations
            (n_steps, n_envs, obs_dim), to pair each batch with; or None.
        """
        index, data = self.trajectories, self._training_tensors()
        mirrored = None if mirrored_observations is None else self._tensor(mirrored_observations)
        # The global RNG, which SB3 seeds (set_random_seed), as its own buffers use.
        order = np.random.permutation(len(index))  # noqa: NPY002
        for begin in range(0, len(order), trajectories_per_batch):
            chosen = order[begin : begin + trajectories_per_batch]
            rows, cols = (self._tensor(x) for x in index.padded_rows(chosen, self.buffer_size))
            chosen_t = self._tensor(chosen)
            initial = {k: data[k][:, chosen_t] for k in ("h_pi", "c_pi", "h_vf", "c_vf")}
            yield TrajectoryBatch(
                observations=data["observations"][rows, cols],
                mirrored_observations=None if mirrored is None else mirrored[rows, cols],
                actions=data["actions"][rows, cols],
                old_values=data["values"][rows, cols],
                old_log_prob=data["log_probs"][rows, cols],
                advantages=data["advantages"][rows, cols],
                returns=data["returns"][rows, cols],
                mask=self._tensor(index.valid(chosen)),
                starts_episode=self._tensor(index.starts_episode[chosen]),
                lstm_states=RNNStates(
                    (initial["h_pi"], initial["c_pi"]), (initial["h_vf"], initial["c_vf"])
                ),
            )

    def _training_tensors(self) -> dict[str, th.Tensor]:
        """The rollout as float32 tensors, once per rollout; LSTM states per trajectory
        (layers, K, hidden), zeroed where it starts an episode (the rollout stored the state
        before the reset there)."""
        if self._tensors is None:
            index = self.trajectories
            tensors = {
                name: self._tensor(getattr(self, name).astype(np.float32))
                for name in ("observations", "actions", "values", "log_probs")
                + ("advantages", "returns")
            }
            keep = 1.0 - self.episode_starts[index.start, index.env].astype(np.float32)
            keep_t = self._tensor(keep).view(1, -1, 1)
            for key, name in (
                ("h_pi", "hidden_states_pi"),
                ("c_pi", "cell_states_pi"),
                ("h_vf", "hidden_states_vf"),
                ("c_vf", "cell_states_vf"),
            ):
                states = getattr(self, name)[index.start, :, index.env].swapaxes(0, 1)
                tensors[key] = self._tensor(states) * keep_t
            self._tensors = tensors
        return self._tensors
