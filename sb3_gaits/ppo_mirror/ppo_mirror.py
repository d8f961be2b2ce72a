"""Recurrent PPO with the mirror loss and whole-trajectory minibatches (paper Sec. IV)."""

from __future__ import annotations

from collections import defaultdict
from typing import Any, ClassVar

import numpy as np
import torch as th
from sb3_contrib import RecurrentPPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import explained_variance
from stable_baselines3.common.vec_env import VecEnv

from sb3_gaits.envs.mirror import SignedPermutation, mirror_normalized
from sb3_gaits.policies import PDGainLstmPolicy
from sb3_gaits.ppo_mirror.buffers import TrajectoryBatch, TrajectoryRolloutBuffer
from sb3_gaits.ppo_mirror.collectors import RolloutCollector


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
        """Stock ``learn``, logging under ``MirrorRecurrentPPO_<n>`` by default, as SB3's
        algorithms each name their TensorBoard runs (the inherited default would file these
        runs as ``RecurrentPPO_<n>``)."""
        return super().learn(
            total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_mirror_maps_cache"]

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

    def _setup_model(self) -> None:
        super()._setup_model()
        # The stock buffer, exchanged for one that also cuts and serves whole trajectories.
        stock = self.rollout_buffer
        self.rollout_buffer = TrajectoryRolloutBuffer(
            self.n_steps,
            self.observation_space,
            self.action_space,
            stock.hidden_states_pi.shape,
            self.device,
            gae_lambda=self.gae_lambda,
            gamma=self.gamma,
            n_envs=self.n_envs,
            max_trajectory_length=self.max_trajectory_length,
        )

    # --- rollouts --------------------------------------------------------------------------------
    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: TrajectoryRolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        """Collect a rollout with the collector that suits ``env``
        (:mod:`sb3_gaits.ppo_mirror.collectors`).

        Stock RecurrentPPO runs the actor and the critic LSTM at every step. Here each step runs
        the actor alone; the critic then values the whole rollout in a few batched passes over
        its trajectories, which gives the same values (tests check it) for a fraction of the
        per-step cost. Timeouts are bootstrapped with the value of the terminal observation,
        as in stock SB3.
        """
        collector = RolloutCollector.for_env(env)
        return collector.collect(self, env, callback, rollout_buffer, n_rollout_steps)

    # --- update ----------------------------------------------------------------------------------
    def train(self) -> None:
        """PPO's clipped loss, plus the mirror loss, over minibatches of whole trajectories."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)
        clip_range_vf = (
            self.clip_range_vf(self._current_progress_remaining) if self.clip_range_vf else None
        )
        buffer = self.rollout_buffer
        mirrored = (
            self._mirrored_observations(buffer.observations) if self.mirror_coef > 0 else None
        )
        logs: dict[str, list[float]] = defaultdict(list)
        continue_training = True
        for epoch in range(self.n_epochs):
            for batch in buffer.minibatches(self.trajectories_per_batch, mirrored):
                # One call runs the actor on the batch and on its mirror images.
                values, log_prob, mean, mirrored_mean = self.policy.evaluate_trajectories(
                    batch.observations,
                    batch.actions,
                    batch.lstm_states,
                    batch.mirrored_observations,
                    mirror_gradient=self.mirror_gradient,
                )
                loss, approx_kl = self.ppo_loss(
                    batch, values, log_prob, clip_range, clip_range_vf, logs
                )
                if mirrored is not None:
                    mirror_loss = self.mirror_loss(batch, mean, mirrored_mean)
                    loss = loss + self.mirror_coef * mirror_loss
                    logs["mirror"].append(mirror_loss.item())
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
        self._record_training(logs, loss, clip_range, clip_range_vf)

    def ppo_loss(
        self,
        batch: TrajectoryBatch,
        values: th.Tensor,
        log_prob: th.Tensor,
        clip_range: float,
        clip_range_vf: float | None,
        logs: dict[str, list[float]],
    ) -> tuple[th.Tensor, float]:
        """PPO's loss over the valid steps of ``batch`` (clipped surrogate, value loss and
        entropy term) given the policy's ``values`` and ``log_prob`` (T, K) on it, and the
        approximate KL; the terms go into ``logs``."""
        mask, advantages = batch.mask, batch.advantages
        valid = advantages[mask]
        # A minibatch can hold a single valid step (a one-step piece at a rollout's end); the
        # std of one value is NaN, so it is left unnormalized, as SB3 does.
        if self.normalize_advantage and valid.numel() > 1:
            advantages = (advantages - valid.mean()) / (valid.std() + 1e-8)
        ratio = th.exp(log_prob - batch.old_log_prob)
        surrogate = th.min(
            advantages * ratio, advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)
        )
        policy_loss = -surrogate[mask].mean()
        values_pred = values
        if clip_range_vf is not None:
            values_pred = batch.old_values + th.clamp(
                values - batch.old_values, -clip_range_vf, clip_range_vf
            )
        value_loss = ((batch.returns - values_pred) ** 2)[mask].mean()
        entropy_loss = -(-log_prob[mask]).mean()  # log-prob estimate (fixed std)
        with th.no_grad():
            log_ratio = log_prob - batch.old_log_prob
            approx_kl = ((th.exp(log_ratio) - 1) - log_ratio)[mask].mean().item()
        logs["pg"].append(policy_loss.item())
        logs["value"].append(value_loss.item())
        logs["entropy"].append(entropy_loss.item())
        logs["clip"].append(((ratio - 1).abs() > clip_range).float()[mask].mean().item())
        logs["kl"].append(approx_kl)
        return policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss, approx_kl

    def mirror_loss(
        self, batch: TrajectoryBatch, mean: th.Tensor, mirrored_mean: th.Tensor
    ) -> th.Tensor:
        """``mean((mu(s) - M_a(mu(M_s(s))))^2)`` over the valid steps of the batch's
        trajectories that start an episode (the mirrored branch runs from a zero state), given
        the mean actions (T, K, act_dim) on the batch and on its mirror images."""
        _, act_perm, act_sign = self._mirror_maps()
        mirror_mask = batch.mask & batch.starts_episode[None, :]
        if not mirror_mask.any():
            return th.zeros((), device=self.device)
        remapped = mirrored_mean[..., act_perm] * act_sign
        return ((mean - remapped) ** 2).mean(dim=-1)[mirror_mask].mean()

    def _record_training(self, logs, loss, clip_range, clip_range_vf) -> None:
        buffer = self.rollout_buffer
        self.logger.record("train/entropy_loss", float(np.mean(logs["entropy"])))
        self.logger.record("train/policy_gradient_loss", float(np.mean(logs["pg"])))
        self.logger.record("train/value_loss", float(np.mean(logs["value"])))
        self.logger.record("train/approx_kl", float(np.mean(logs["kl"])))
        self.logger.record("train/clip_fraction", float(np.mean(logs["clip"])))
        self.logger.record("train/loss", loss.item())
        if "mirror" in logs:
            self.logger.record("train/mirror_loss", float(np.mean(logs["mirror"])))
        self.logger.record(
            "train/explained_variance",
            explained_variance(buffer.values.flatten(), buffer.returns.flatten()),
        )
        self.logger.record("train/std", float(th.exp(self.policy.log_std).mean()))
        self.logger.record("train/trajectories", len(buffer.trajectories))
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        if clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)
