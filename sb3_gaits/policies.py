"""The paper's policy: LSTM actor and critic, a linear PD-target/PD-gain head, fixed std."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from sb3_contrib.common.recurrent.type_aliases import RNNStates
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.type_aliases import Schedule
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence

#: The paper's exploration noise: a fixed standard deviation of e^-1.
FIXED_LOG_STD = -1.0


def lstm_cell_step(
    lstm: nn.LSTM, layer_input: th.Tensor, state: tuple[th.Tensor, th.Tensor]
) -> tuple[th.Tensor, tuple[th.Tensor, th.Tensor]]:
    """One time step of a (batch, input) through every layer of ``lstm`` with the LSTM cell
    kernel: the top layer's output and the next (h, c), each (layers, batch, hidden).

    Equal to ``lstm`` on a length-1 sequence, at about half the cost per call.
    """
    hs, cs = [], []
    for k in range(lstm.num_layers):
        h, c = th.lstm_cell(
            layer_input,
            (state[0][k], state[1][k]),
            getattr(lstm, f"weight_ih_l{k}"),
            getattr(lstm, f"weight_hh_l{k}"),
            getattr(lstm, f"bias_ih_l{k}"),
            getattr(lstm, f"bias_hh_l{k}"),
        )
        hs.append(h)
        cs.append(c)
        layer_input = h
    return layer_input, (th.stack(hs), th.stack(cs))


def sample_gaussian(
    mean: th.Tensor, log_std: th.Tensor, generator: th.Generator | None = None
) -> tuple[th.Tensor, th.Tensor]:
    """Actions drawn around ``mean`` with a diagonal std ``exp(log_std)``, and their
    log-probabilities (summed over the action dimensions)."""
    std = th.exp(log_std)
    noise = th.randn(mean.shape, generator=generator, dtype=mean.dtype, device=mean.device)
    actions = mean + std * noise
    log_prob = -(0.5 * noise**2 + log_std + 0.5 * math.log(2 * math.pi)).sum(dim=-1)
    return actions, log_prob


class PDGainLstmPolicy(RecurrentActorCriticPolicy):
    """Recurrent actor-critic of the paper (Sec. IV): two LSTM layers of 128 for the actor, a
    separate critic LSTM of the same size, and linear output projections (30 PD targets and
    gains, or 10 targets, for the actor; one value for the critic).

    The head is initialised to zero, so the untrained policy's mean action is exactly zero:
    the neutral pose with neutral gains. The action std is fixed at exp(-1): ``log_std`` is not
    trained (it is left out of the optimizer and stays put through save and load).

    Trajectory batches: :meth:`evaluate_trajectories` runs each LSTM once over a padded batch
    of whole trajectories (sequence axis first), which is what
    :class:`sb3_gaits.ppo_mirror.MirrorRecurrentPPO` trains with. The single-call LSTM path is
    also used by :meth:`_process_sequence` whenever episodes start only at the first step of
    each sequence, so stock RecurrentPPO avoids its per-timestep Python loop too.

    :param observation_space: observation space.
    :param action_space: action space (Box).
    :param lr_schedule: learning rate schedule.
    :param net_arch: layers between the LSTM and the linear heads; ``None`` (the paper) gives
        none: the heads project straight from the LSTM output.
    :param activation_fn: activation of any ``net_arch`` layers.
    :param lstm_hidden_size: LSTM width (paper: 128).
    :param n_lstm_layers: LSTM depth (paper: 2).
    :param log_std_init: the fixed log std (paper: -1).
    :param optimizer_class: optimizer.
    :param optimizer_kwargs: optimizer arguments (the authors used Adam with eps 1e-6).
    :param ortho_init: orthogonal initialisation of the LSTM-side layers.
    :param kwargs: further :class:`RecurrentActorCriticPolicy` arguments.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        lstm_hidden_size: int = 128,
        n_lstm_layers: int = 2,
        log_std_init: float = FIXED_LOG_STD,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        ortho_init: bool = True,
        **kwargs: Any,
    ):
        if not isinstance(action_space, spaces.Box):
            raise ValueError(f"PDGainLstmPolicy needs a Box action space, got {action_space}")
        for name, fixed in (
            ("shared_lstm", False),
            ("enable_critic_lstm", True),
            ("use_sde", False),
        ):
            if kwargs.pop(name, fixed) != fixed:
                raise ValueError(
                    f"PDGainLstmPolicy fixes {name}={fixed} (a separate critic LSTM, no SDE)"
                )
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch=net_arch if net_arch is not None else dict(pi=[], vf=[]),
            activation_fn=activation_fn,
            ortho_init=ortho_init,
            log_std_init=log_std_init,
            lstm_hidden_size=lstm_hidden_size,
            n_lstm_layers=n_lstm_layers,
            shared_lstm=False,
            enable_critic_lstm=True,
            use_sde=False,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            **kwargs,
        )
        # Neutral start: a zero head outputs the neutral pose and gains for any input.
        nn.init.zeros_(self.action_net.weight)
        nn.init.zeros_(self.action_net.bias)
        # Fixed exploration noise: not a parameter the optimizer sees.
        self.log_std.requires_grad_(False)
        self.optimizer = self.optimizer_class(
            [p for p in self.parameters() if p.requires_grad],
            lr=lr_schedule(1),
            **self.optimizer_kwargs,
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(lstm_hidden_size=self.lstm_output_dim, n_lstm_layers=self.lstm_actor.num_layers)
        return data

    @staticmethod
    def _process_sequence(
        features: th.Tensor,
        lstm_states: tuple[th.Tensor, th.Tensor],
        episode_starts: th.Tensor,
        lstm: nn.LSTM,
    ) -> tuple[th.Tensor, tuple[th.Tensor, th.Tensor]]:
        n_seq = lstm_states[0].shape[1]
        sequence = features.reshape((n_seq, -1, lstm.input_size)).swapaxes(0, 1)
        starts = episode_starts.reshape((n_seq, -1)).swapaxes(0, 1)
        if sequence.shape[0] > 1 and th.any(starts[1:] > 0):
            # Resets inside a sequence: the stock per-step path is the exact one.
            return RecurrentActorCriticPolicy._process_sequence(
                features, lstm_states, episode_starts, lstm
            )
        keep = (1.0 - starts[0]).view(1, n_seq, 1)
        output, states = lstm(sequence, (lstm_states[0] * keep, lstm_states[1] * keep))
        return th.flatten(output.transpose(0, 1), start_dim=0, end_dim=1), states

    # --- whole-trajectory batches ----------------------------------------------------------------
    def _run_lstm(self, lstm: nn.LSTM, obs: th.Tensor, states: tuple[th.Tensor, th.Tensor]):
        steps, n_seq = obs.shape[:2]
        features = self.extract_features(obs.reshape(steps * n_seq, *obs.shape[2:]))
        output, _ = lstm(features.reshape(steps, n_seq, -1), states)
        return output.reshape(steps * n_seq, -1)

    def evaluate_trajectories(
        self,
        obs: th.Tensor,
        actions: th.Tensor,
        lstm_states: RNNStates,
        mirrored_obs: th.Tensor | None = None,
        mirror_gradient: bool = True,
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor, th.Tensor | None]:
        """Values, log-probabilities and mean actions of a padded batch of trajectories.

        :param obs: (T, N, obs_dim), time first.
        :param actions: (T, N, act_dim).
        :param lstm_states: initial actor and critic states, each (layers, N, hidden); zero them
            for trajectories that start an episode.
        :param mirrored_obs: optionally the mirror images of ``obs``; the actor then also runs
            on them, from a zero state, in the same LSTM call (the batch doubles rather than
            the number of calls).
        :param mirror_gradient: whether gradients flow through the actor on ``mirrored_obs``;
            without, it runs forward only, outside autograd (a cheaper, fixed mirror target).
        :return: values (T, N), log_prob (T, N), mean actions (T, N, act_dim), and the mean
            actions on ``mirrored_obs`` (T, N, act_dim) or None.
        """
        steps, n_seq = obs.shape[:2]
        actor_obs, actor_state = obs, lstm_states.pi
        in_batch, detached_mirror = mirrored_obs is not None and mirror_gradient, None
        if mirrored_obs is not None and not mirror_gradient:
            zero = th.zeros_like(actor_state[0])
            with th.no_grad():
                detached_mirror = self.mean_actions(mirrored_obs, (zero, zero))
        if in_batch:
            zero = th.zeros_like(actor_state[0])
            actor_obs = th.cat([obs, mirrored_obs], dim=1)
            actor_state = (th.cat([actor_state[0], zero], 1), th.cat([actor_state[1], zero], 1))
        latent_pi = self.mlp_extractor.forward_actor(
            self._run_lstm(self.lstm_actor, actor_obs, actor_state)
        )
        latent_vf = self.mlp_extractor.forward_critic(
            self._run_lstm(self.lstm_critic, obs, lstm_states.vf)
        )
        mean_all = self.action_net(latent_pi).view(steps, actor_obs.shape[1], -1)
        mean = mean_all[:, :n_seq]
        distribution = self.action_dist.proba_distribution(
            mean.reshape(steps * n_seq, -1), self.log_std
        )
        log_prob = distribution.log_prob(actions.reshape(steps * n_seq, -1))
        values = self.value_net(latent_vf)
        mirrored_mean = mean_all[:, n_seq:] if in_batch else detached_mirror
        return values.view(steps, n_seq), log_prob.view(steps, n_seq), mean, mirrored_mean

    def critic_values(
        self, obs: th.Tensor, lengths: np.ndarray, lstm_state: tuple[th.Tensor, th.Tensor]
    ) -> tuple[th.Tensor, tuple[th.Tensor, th.Tensor]]:
        """Values of padded trajectories in one packed critic LSTM call.

        :param obs: (T, K, obs_dim), time first.
        :param lengths: (K,) the true length of each trajectory.
        :param lstm_state: the critic's initial (h, c), each (layers, K, hidden).
        :return: values (T, K) (undefined past each length) and the critic's state at each
            trajectory's end.
        """
        steps, n_seq = obs.shape[:2]
        features = self.extract_features(obs.reshape(steps * n_seq, -1)).view(steps, n_seq, -1)
        packed = pack_padded_sequence(features, th.as_tensor(lengths), enforce_sorted=False)
        output, final = self.lstm_critic(packed, lstm_state)
        output, _ = pad_packed_sequence(output, total_length=steps)
        latent = self.mlp_extractor.forward_critic(output.reshape(steps * n_seq, -1))
        return self.value_net(latent).view(steps, n_seq), final

    def mean_actions(self, obs: th.Tensor, lstm_states: tuple[th.Tensor, th.Tensor]) -> th.Tensor:
        """Mean actions (T, N, act_dim) of the actor over padded trajectories (T, N, obs_dim)."""
        steps, n_seq = obs.shape[:2]
        latent_pi = self.mlp_extractor.forward_actor(
            self._run_lstm(self.lstm_actor, obs, lstm_states)
        )
        return self.action_net(latent_pi).view(steps, n_seq, -1)

    def actor_step(
        self, obs: th.Tensor, lstm_state: tuple[th.Tensor, th.Tensor]
    ) -> tuple[th.Tensor, tuple[th.Tensor, th.Tensor]]:
        """One time step of the actor for a batch of envs: mean actions and the next state.

        Equal to the actor LSTM on a length-1 sequence, through the per-layer LSTM cell kernel,
        which costs about half as much per call (rollouts make one call per step).

        :param obs: (n_envs, obs_dim).
        :param lstm_state: actor (h, c), each (layers, n_envs, hidden).
        """
        output, state = lstm_cell_step(self.lstm_actor, self.extract_features(obs), lstm_state)
        return self.action_net(self.mlp_extractor.forward_actor(output)), state

    def actor_copy(self) -> LstmActor:
        """A detached copy of the actor alone (no critic, no optimizer), small enough to send
        to the processes that step it during rollouts (:mod:`sb3_gaits.actor_workers`)."""
        return LstmActor(self)

    @property
    def action_std(self) -> float:
        """The (fixed) standard deviation of the action noise."""
        return math.exp(float(self.log_std.detach().mean()))


#: Activations a copied actor's ``net_arch`` layers may use, as numpy functions.
_NUMPY_ACTIVATIONS = {nn.Tanh: np.tanh, nn.ReLU: lambda x: np.maximum(x, 0.0), nn.Identity: None}


class LstmActor:
    """The actor half of a :class:`PDGainLstmPolicy`, copied into numpy (float32): LSTM, head
    and the fixed log std. Rollout workers step it next to their env, one observation at a
    time.

    Why numpy: a step is two LSTM cells of width 128 and a linear head, a few microseconds of
    arithmetic; torch's per-call overhead made it cost about 430 us per step on one thread,
    these dozen numpy calls about 60 (BENCHMARKS.md, "Where a sample's time goes"). The
    results equal the torch actor's to float32 rounding (tested).

    :param policy: the policy whose actor is copied (its weights at this moment).
    """

    def __init__(self, policy: PDGainLstmPolicy):
        if not isinstance(policy.pi_features_extractor, FlattenExtractor):
            raise ValueError(
                "LstmActor copies actors with the flatten features extractor only, got "
                f"{type(policy.pi_features_extractor).__name__}"
            )
        lstm = policy.lstm_actor
        self.hidden_size, self.num_layers = lstm.hidden_size, lstm.num_layers

        def array(t: th.Tensor) -> np.ndarray:  # a copy: .numpy() shares the tensor's memory
            return np.array(t.detach().cpu().numpy(), dtype=np.float32, order="C", copy=True)

        # Per layer one matrix over [input, h] (gates i, f, g, o as torch orders them) and
        # one bias, so a cell is one matrix-vector product.
        self.layers = [
            (
                array(
                    th.cat(
                        [getattr(lstm, f"weight_ih_l{k}"), getattr(lstm, f"weight_hh_l{k}")], 1
                    ).T
                ),
                array(getattr(lstm, f"bias_ih_l{k}") + getattr(lstm, f"bias_hh_l{k}")),
            )
            for k in range(lstm.num_layers)
        ]
        # tanh(scale * z) * scale + scale gives sigmoid(z) where scale is 0.5 (i, f, o) and
        # tanh(z) where it is 1 and the offset 0 (g): one tanh for all four gates.
        n = self.hidden_size
        self._gate_scale = np.full(4 * n, 0.5, dtype=np.float32)
        self._gate_scale[2 * n : 3 * n] = 1.0
        self._gate_offset = np.full(4 * n, 0.5, dtype=np.float32)
        self._gate_offset[2 * n : 3 * n] = 0.0
        self.policy_net = []
        for module in policy.mlp_extractor.policy_net:
            if isinstance(module, nn.Linear):
                self.policy_net.append((array(module.weight.T), array(module.bias)))
            elif type(module) in _NUMPY_ACTIVATIONS:
                if _NUMPY_ACTIVATIONS[type(module)] is not None:
                    self.policy_net.append(_NUMPY_ACTIVATIONS[type(module)])
            else:
                raise ValueError(
                    f"LstmActor cannot copy a {type(module).__name__} layer of net_arch "
                    f"(it copies Linear, {', '.join(a.__name__ for a in _NUMPY_ACTIVATIONS)})"
                )
        self.head = (array(policy.action_net.weight.T), array(policy.action_net.bias))
        self.log_std = array(policy.log_std)
        self._std = np.exp(self.log_std)
        self._log_norm = float(np.sum(self.log_std) + 0.5 * np.log(2 * np.pi) * self.log_std.size)

    def step(
        self, obs: np.ndarray, state: tuple[np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """Mean action (act_dim,) and the next (h, c), each (layers, hidden), for one
        observation (obs_dim,)."""
        n = self.hidden_size
        x = np.asarray(obs, dtype=np.float32).ravel()
        h_next = np.empty((self.num_layers, n), dtype=np.float32)
        c_next = np.empty_like(h_next)
        for k, (weight, bias) in enumerate(self.layers):
            gates = np.concatenate([x, state[0][k]]) @ weight
            gates += bias
            gates *= self._gate_scale
            np.tanh(gates, out=gates)
            gates *= self._gate_scale
            gates += self._gate_offset
            c = gates[n : 2 * n] * state[1][k]
            c += gates[:n] * gates[2 * n : 3 * n]
            h_next[k] = gates[3 * n :] * np.tanh(c)
            c_next[k] = c
            x = h_next[k]
        for layer in self.policy_net:
            x = layer(x) if callable(layer) else x @ layer[0] + layer[1]
        return x @ self.head[0] + self.head[1], (h_next, c_next)

    def sample(self, mean: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, float]:
        """An action drawn around ``mean`` with the fixed std, and its log-probability."""
        noise = rng.standard_normal(mean.shape, dtype=np.float32)
        return mean + self._std * noise, -(0.5 * float(noise @ noise) + self._log_norm)
