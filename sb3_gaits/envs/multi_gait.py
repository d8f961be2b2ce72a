"""The multi-gait layer: a new two-beat gait every episode (and sometimes mid-episode), with
the Appendix's transition penalties and R_multi."""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from sb3_gaits.envs.gait_wrapper import PeriodicGaitWrapper
from sb3_gaits.rewards import (
    MEASUREMENT_NAMES,
    TRANSITION_NAMES,
    RewardWeights,
    component_weights,
    q_hop_symmetry,
    q_standing_cost,
    two_beat_gait,
)
from sb3_gaits.rewards import omega as locomotion_weight
from sb3_gaits.rewards.gait import DEFAULT_KAPPA
from sb3_gaits.rewards.terms import PAPER_FOOT_FORCE_SCALE, PAPER_SPEED_ERROR_SCALE


def foot_symmetry_error(foot_position: NDArray) -> float:
    """err_sym: distance between the feet in the sagittal plane (forward and vertical), m.

    The lateral separation is left out: the feet stand a hip width apart even in a perfect hop.
    """
    delta = foot_position[0] - foot_position[1]
    return float(np.hypot(delta[0], delta[2]))


class MultiGaitWrapper(PeriodicGaitWrapper):
    """Samples two-beat gait parameters per episode and rewards E[R_multi] (paper Appendix).

    Swing ratio: with probability ``stand_prob`` from ``stand_swing_range`` (the standing
    region, where omega ~ 0 and the commanded speed is zero), else from ``swing_range``.
    Offsets: theta_left = 0 and theta_right from {0 (hop), 0.5 (walk/run)} or uniformly between
    (galloping), a third each. With probability ``switch_prob`` per step a new gait is drawn
    mid-episode, so that transitions are trained. The policy sees the sampled parameters
    through the ratio and clock inputs.

    ``info`` carries ``reward_standing_cost`` and ``reward_hop_symmetry`` besides the
    single-gait components.

    :param env: the biped env (measuring ``foot_position`` besides the single-gait keys).
    :param weights: reward group weights and bias (:class:`RewardWeights`, or a mapping
        of some of its fields, e.g. ``{"cmd": 0.5}``, the rest staying at their defaults).
    :param swing_range: swing ratios of locomotion.
    :param stand_swing_range: swing ratios of the standing region.
    :param stand_prob: share of gaits drawn from the standing region.
    :param switch_prob: per-step probability of drawing a new gait mid-episode.
    :param period: cycle period, s.
    :param kappa: Von Mises concentration.
    :param random_start_phase: start each episode at a random cycle time.
    :param foot_force_scale: force scale of q_frc, N (see :class:`PeriodicGaitWrapper`).
    :param speed_error_scale: speed error scale of q_xdot and q_ydot, m/s (see
        :class:`PeriodicGaitWrapper`).
    """

    def __init__(
        self,
        env: gym.Env,
        weights: RewardWeights | Mapping[str, float] | None = None,
        swing_range: tuple[float, float] = (0.35, 0.7),
        stand_swing_range: tuple[float, float] = (0.02, 0.08),
        stand_prob: float = 0.15,
        switch_prob: float = 1.0 / 200.0,
        period: float = 0.8,
        kappa: float = DEFAULT_KAPPA,
        random_start_phase: bool = True,
        foot_force_scale: float = PAPER_FOOT_FORCE_SCALE,
        speed_error_scale: float = PAPER_SPEED_ERROR_SCALE,
    ):
        self.swing_range = swing_range
        self.stand_swing_range = stand_swing_range
        self.stand_prob = float(stand_prob)
        self.switch_prob = float(switch_prob)
        self.period = float(period)
        self.kappa = float(kappa)
        super().__init__(
            env,
            two_beat_gait(0.4, 0.0, 0.5, kappa=kappa, period=period),
            weights,
            random_start_phase,
            foot_force_scale=foot_force_scale,
            speed_error_scale=speed_error_scale,
        )

    def sample_gait(self, rng: np.random.Generator):
        standing = rng.random() < self.stand_prob
        swing = rng.uniform(*(self.stand_swing_range if standing else self.swing_range))
        kind = rng.integers(3)
        theta_right = (0.0, 0.5, rng.uniform(0.0, 0.5))[kind]
        return two_beat_gait(
            swing, 0.0, float(theta_right), kappa=self.kappa, period=self.period, name="sampled"
        )

    def _on_reset(self, info: dict) -> None:
        self.set_gait(self.sample_gait(self.np_random))
        self._sync_command()
        info["gait_swing_ratio"] = self.gait.swing_ratio
        info["gait_offsets"] = self.gait.offsets

    def _after_step(self, info: dict) -> None:
        if self.np_random.random() < self.switch_prob:
            self.set_gait(self.sample_gait(self.np_random))
            self._sync_command()

    def _sync_command(self) -> None:
        # In the standing region the robot is commanded to stay put.
        if locomotion_weight(self.gait.swing_ratio) < 0.5:
            self.env.unwrapped.command = np.zeros(2)

    term_names = MEASUREMENT_NAMES + TRANSITION_NAMES

    def weighted_terms(self, info: dict) -> tuple[NDArray, NDArray]:
        if "foot_position" not in info:
            raise ValueError(
                "MultiGaitWrapper needs the inner env to report info['foot_position'] "
                "(CassieEnv(measure_foot_position=True))"
            )
        q = self.measurements(info)
        err_sym = foot_symmetry_error(info["foot_position"])
        transition = [
            float(q_standing_cost(err_sym, q[MEASUREMENT_NAMES.index("action_diff")])),
            float(q_hop_symmetry(err_sym, *self.gait.offsets)),
        ]
        w = component_weights(self.gait.expected_coefficients(self.phi), self.weights, self._omega)
        return w, np.concatenate([q, transition])
