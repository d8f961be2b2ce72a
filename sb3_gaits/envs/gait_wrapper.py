"""The gait layer: clock and phase-ratio observations and the periodic reward, for any biped.

:class:`PeriodicGaitWrapper` sees feet, not joints: it reads the measurements its inner env
reports as ``info["step_record"]`` (a :class:`~sb3_gaits.envs.step_record.StepRecord`: foot
forces and velocities, pelvis state, torques, actions, command, dt) and ``info["fell"]`` /
``info["physics_error"]``, and it uses the inner env's ``observation_layout``,
``robot_observation_mirror`` and ``action_mirror`` (:class:`SignedPermutation` maps); the
multi-gait layer also sets commands (``reset(options={"command": ...})``, ``set_command``).
Another biped that offers the same serves as well.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from sb3_gaits.envs.layout import ObservationLayout
from sb3_gaits.envs.mirror import SignedPermutation, swap_halves
from sb3_gaits.fidelity import CONTACT_FORCE_THRESHOLD
from sb3_gaits.rewards import (
    MEASUREMENT_NAMES,
    GaitSpec,
    RewardWeights,
    make_gait,
    step_measurements,
)
from sb3_gaits.rewards import omega as locomotion_weight
from sb3_gaits.rewards.composition import RewardBreakdown, no_reward, single_gait_reward
from sb3_gaits.rewards.terms import (
    OMEGA_SCALED_TERMS,
    PAPER_FOOT_FORCE_EXPONENT,
    PAPER_FOOT_FORCE_SCALE,
    PAPER_SPEED_ERROR_SCALE,
    check_omega_scaled,
)


def _positive_scale(name: str, value: float, what: str) -> float:
    """``value`` as a float, or ``ValueError`` naming ``name`` unless it is finite and > 0."""
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive {what}, got {value!r}")
    return float(value)


class PeriodicGaitWrapper(gym.Wrapper):
    """Adds the paper's gait inputs and E[R] to a biped env that measures its feet.

    ## Observation

    The inner observation, then ``ratios`` (2 * n_phases: the left foot's phase ratios, then
    the right foot's) and ``clock`` (2: sin(2 pi (phi + theta_left)), sin(2 pi (phi +
    theta_right))). ``observation_layout`` names every slice.

    ## Reward

    ``E[R] = beta + w_bipedal E[R_bipedal] + w_cmd R_cmd + w_smooth R_smooth`` (paper Sec. IV,
    Appendix weights; see :mod:`sb3_gaits.rewards.composition`), in [0, 1] every step with
    the default weights. Each weighted component is in ``info`` as ``reward_<name>`` and they
    sum to the reward. The measurements use omega of the gait's swing ratio (about 1 for
    locomotion, 0 for standing). When the inner env reports a fall or a physics error, the
    reward is 0.

    ``info`` also reports ``phi`` (the cycle time the step was taken at), ``foot_contact``
    (measured, per foot), ``expected_stance`` (commanded, per foot), ``commanded_offset``
    ((theta_left - theta_right) mod 1), ``commanded_duty`` and ``commanded_touchdowns`` (per
    foot: touchdowns per cycle, skip's 2).

    ## Cycle time

    phi starts at 0 (or uniformly at random with ``random_start_phase``) and advances by the
    simulated seconds of each step (``info["step_record"].dt``) over the gait period, so
    execution-rate jitter is seen by the clock.

    :param env: the biped env.
    :param gait: a preset name (``sb3_gaits.GAITS``) or a :class:`GaitSpec`.
    :param weights: reward group weights and bias (:class:`RewardWeights`, or a mapping
        of some of its fields, e.g. ``{"cmd": 0.5}``, the rest staying at their defaults).
    :param random_start_phase: start each episode at a random cycle time.
    :param contact_threshold: contact force (N) above which ``info["foot_contact"]`` reports a
        foot as down (for the gait-fidelity metrics; the reward uses the force itself).
    :param foot_force_scale: force (N) at which q_frc = 1 - exp(-(||f|| / scale)^2) reaches
        1 - 1/e. The default, 10 N, is the Appendix's ||f||^2 / 100; the training configs use
        100 N, because at 10 N a foot carrying any share of the robot's weight scores the same
        (docs/training/walk.md, "Foot-force scale").
    :param foot_force_exponent: the power of ||f|| / scale in q_frc. The default, 2, is the
        Appendix's squared norm, under which a light load costs little (at a 150 N scale a
        foot touching down with 50 N in its swing costs 0.11, the 20 N that counts as contact
        0.02); 1 (the kernel of the authors' later code) charges them 0.28 and 0.12.
    :param speed_error_scale: speed error (m/s) at which q_xdot = 1 - exp(-|error| / scale)
        reaches 1 - 1/e (times omega). The default, 0.5 m/s, is the Appendix's rate 2; a larger
        scale keeps the kernel from saturating at the large errors of a start from rest.
    :param omega_scaled: the measurements omega scales, from ``"foot_force"``,
        ``"foot_speed"``, ``"x_speed"`` and ``"y_speed"`` (default: all four, the Appendix's).
        A term left out keeps its full weight in the standing region: without ``"x_speed"``
        and ``"y_speed"`` a standing robot is held to its command (zero when standing),
        without ``"foot_speed"`` it is asked to keep its feet still (the short swing of a
        standing gait leaves the speed coefficient below zero all cycle). Keep
        ``"foot_force"``: that swing would otherwise ask a foot to lift.
    """

    def __init__(
        self,
        env: gym.Env,
        gait: str | GaitSpec = "walk",
        weights: RewardWeights | Mapping[str, float] | None = None,
        random_start_phase: bool = True,
        contact_threshold: float = CONTACT_FORCE_THRESHOLD,
        foot_force_scale: float = PAPER_FOOT_FORCE_SCALE,
        speed_error_scale: float = PAPER_SPEED_ERROR_SCALE,
        omega_scaled: Sequence[str] = OMEGA_SCALED_TERMS,
        foot_force_exponent: float = PAPER_FOOT_FORCE_EXPONENT,
    ):
        super().__init__(env)
        self.contact_threshold = float(contact_threshold)
        self.foot_force_scale = _positive_scale(
            "foot_force_scale", foot_force_scale, "number of newtons"
        )
        self.foot_force_exponent = _positive_scale(
            "foot_force_exponent", foot_force_exponent, "power (2: the Appendix's; 1: linear)"
        )
        self.speed_error_scale = _positive_scale(
            "speed_error_scale", speed_error_scale, "speed in m/s"
        )
        self.omega_scaled = check_omega_scaled(omega_scaled)
        self._reward_keys = [f"reward_{name}" for name in (*self.term_names, "bias")]
        self._no_reward = no_reward(self.term_names)
        self._use_gait(make_gait(gait))
        self.weights = RewardWeights.coerce(weights)
        self.random_start_phase = bool(random_start_phase)
        self.phi = 0.0
        self._n_phases = self.gait.ratios.shape[1]
        inner_layout: ObservationLayout = env.get_wrapper_attr("observation_layout")
        self.observation_layout = inner_layout.extended(
            [("ratios", 2 * self._n_phases), ("clock", 2)]
        )
        self.observation_space = spaces.Box(
            -np.inf, np.inf, (self.observation_layout.size,), dtype=np.float32
        )
        self._build_mirrors()

    # --- gait state ------------------------------------------------------------------------------
    def set_gait(self, gait: str | GaitSpec) -> None:
        """Switch the commanded gait (same number of phases per foot, so the layout holds)."""
        gait = make_gait(gait)
        if gait.ratios.shape[1] != self._n_phases:
            raise ValueError(
                f"this env observes {self._n_phases} phases per foot; gait {gait.name!r} has "
                f"{gait.ratios.shape[1]}"
            )
        self._use_gait(gait)

    def _use_gait(self, gait: GaitSpec) -> None:
        self.gait = gait
        self._omega = float(locomotion_weight(gait.swing_ratio))
        self._duty = gait.duty_factor()
        self._touchdowns = gait.touchdowns_per_cycle()
        self._ratios = gait.ratios.ravel().astype(np.float32)

    def _full_observation(self, robot_obs: NDArray) -> NDArray[np.float32]:
        obs = np.empty(self.observation_layout.size, dtype=np.float32)
        robot = len(robot_obs)
        obs[:robot] = robot_obs
        obs[self.observation_layout["ratios"]] = self._ratios
        phi, gait = self.phi, self.gait
        obs[-2] = math.sin(2.0 * math.pi * (phi + gait.theta_left))
        obs[-1] = math.sin(2.0 * math.pi * (phi + gait.theta_right))
        return obs

    # --- gymnasium API ----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None and self.draws_before_reset:
            # The draws made before the inner reset (a subclass's gait and command) come from
            # the inner env's generator: seed it first, so that the seed fixes them too.
            gym.Env.reset(self.env.unwrapped, seed=seed)
            seed = None
        obs, info = self.env.reset(seed=seed, options=self._reset_options(dict(options or {})))
        self.phi = float(self.np_random.random()) if self.random_start_phase else 0.0
        self._on_reset(info)
        info["phi"] = self.phi
        return self._full_observation(obs), info

    #: whether :meth:`_reset_options` draws from the generator (then seeded before it runs).
    draws_before_reset: bool = False

    def _reset_options(self, options: dict[str, Any]) -> dict[str, Any]:
        """Hook: the inner env's reset options (a subclass that draws a gait per episode adds
        the episode's command)."""
        return options

    def _on_reset(self, info: dict) -> None:
        """Hook: what a subclass adds to the reset's ``info``."""

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        record = info["step_record"]
        earned = self._no_reward if info["fell"] or info["physics_error"] else self.reward(info)
        info.update(zip(self._reward_keys, earned.components.values(), strict=True))
        reward = earned.total
        info["phi"] = self.phi
        # For gait-fidelity metrics: measured contact against the commanded schedule.
        threshold = self.contact_threshold**2
        info["foot_contact"] = np.array(
            [x * x + y * y + z * z > threshold for x, y, z in record.foot_force.tolist()]
        )
        info["expected_stance"] = self.gait.expected_stance(self.phi)
        info["commanded_offset"] = self.gait.phase_offset
        info["commanded_duty"] = self._duty.copy()
        info["commanded_touchdowns"] = self._touchdowns.copy()
        # The reward is for the cycle time the step was taken at; then the clock moves on.
        self.phi = (self.phi + record.dt / self.gait.period) % 1.0
        obs = self._after_step(info, obs)
        return self._full_observation(obs), reward, terminated, truncated, info

    def _after_step(self, info: dict, obs: NDArray) -> NDArray:
        """Hook for subclasses that switch gaits mid-episode: the inner observation to build
        the next observation from (the inner env's, refreshed when the command changed)."""
        return obs

    # --- reward -----------------------------------------------------------------------------------
    #: Names of the weighted terms, in the order of :meth:`reward`'s components.
    term_names: tuple[str, ...] = MEASUREMENT_NAMES

    def measurements(self, info: dict) -> NDArray[np.float64]:
        """The Appendix q_i of one step from the inner env's ``info["step_record"]``,
        ``MEASUREMENT_NAMES`` order."""
        record = info["step_record"]
        return step_measurements(
            record.foot_force,
            record.foot_velocity,
            record.command,
            record.pelvis_velocity,
            record.pelvis_orientation,
            record.target_orientation,
            record.action,
            record.previous_action,
            record.motor_torque,
            record.pelvis_angular_velocity,
            record.pelvis_acceleration,
            self._omega,
            self.foot_force_scale,
            self.speed_error_scale,
            self.omega_scaled,
            self.foot_force_exponent,
        )

    def reward(self, info: dict) -> RewardBreakdown:
        """E[R] of this step (:func:`~sb3_gaits.rewards.composition.single_gait_reward`)."""
        coefficients = self.gait.expected_coefficients(self.phi)
        return single_gait_reward(coefficients, self.measurements(info), self.weights)

    # --- mirroring -------------------------------------------------------------------------------
    def _build_mirrors(self) -> None:
        # The robot block mirrors as the inner env says; the feet swap their ratios and clocks.
        self.observation_mirror = SignedPermutation.concatenate(
            [
                self.env.get_wrapper_attr("robot_observation_mirror"),
                swap_halves(2 * self._n_phases),
                swap_halves(2),
            ]
        )
        self.action_mirror = self.env.get_wrapper_attr("action_mirror")

    def mirror_observation(self, obs: NDArray) -> NDArray:
        """Left-right mirror image of (batched) observations (:attr:`observation_mirror`)."""
        return self.observation_mirror(obs)

    def mirror_action(self, action: NDArray) -> NDArray:
        """Left-right mirror image of (batched) actions (:attr:`action_mirror`)."""
        return self.action_mirror(action)
