"""Composing the reward: R = beta + sum_i c_i * E[I_i(phi)] * q_i(s) (paper Sec. III-A).

The periodic part is E[R_bipedal] (Eq. 2): each foot's force and speed measurements times the
expected phase coefficients E[C_frc](phi + theta) and E[C_spd](phi + theta) of its gait. The
command and smoothness parts (Sec. IV) are the special case of a single phase covering the
whole cycle with coefficient -1. Group weights follow the Appendix's R_multi:

    E[R_multi] = 0.4 E[R_bipedal] + 0.3 R_cmd + 0.1 R_smooth
                 + 0.1 (omega - 1) q_standing_cost - 0.1 q_hop_sym + 1

A single-gait reward is the same sum without the two transition penalties.

Group normalization: the Appendix says the 1 - exp(-x) kernels were chosen so that the reward
is bounded by 0 and 1, and its weights (with beta = 1) sum to 1. That bound holds only if each
group lies in [-1, 0], so each group is the *mean* of its terms: E[R_bipedal] is averaged over
the two feet (per foot E[C_frc] + E[C_spd] >= -1), R_cmd and R_smooth over their three
measurements. The reward of every step then lies in [0, 1], which also means that ending an
episode early (falling) can never pay.

Every function returns a :class:`RewardBreakdown` whose named components (already weighted, the
bias among them) sum to the total, so an environment can log each one.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_gaits.rewards.gait import FOOT_NAMES


@dataclass(frozen=True)
class RewardWeights:
    """Group weights of the composed reward (paper Appendix, E[R_multi]).

    :param bipedal: weight of E[R_bipedal], the periodic foot force and speed terms.
    :param cmd: weight of R_cmd (x speed, y speed, orientation).
    :param smooth: weight of R_smooth (action difference, torque, pelvis acceleration).
    :param standing: weight of the standing cost (multi-gait only).
    :param hop_symmetry: weight of the hop-symmetry cost (multi-gait only).
    :param beta: constant bias beta.

    A step's reward lies in [beta - (bipedal + cmd + smooth [+ standing + hop_symmetry]), beta].
    Weights that sum to more than beta allow negative rewards, and with them episodes whose
    end pays; the walk run does this from 37.0M and the hop run from 25.0M
    (``docs/training/notebook.md`` says how often a walk step went below 0).
    """

    bipedal: float = 0.4
    cmd: float = 0.3
    smooth: float = 0.1
    standing: float = 0.1
    hop_symmetry: float = 0.1
    beta: float = 1.0

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, numbers.Real) and math.isfinite(value) and value >= 0):
                raise ValueError(
                    f"reward weight {f.name} must be a finite number >= 0, got {value!r}"
                )

    @classmethod
    def coerce(cls, weights: RewardWeights | Mapping[str, float] | None) -> RewardWeights:
        """``weights`` as :class:`RewardWeights`: None gives the defaults, a mapping overrides
        some of them (``{"cmd": 0.5}``, the form an rl-zoo config or ``--env-kwargs`` can
        write)."""
        if weights is None:
            return cls()
        if isinstance(weights, cls):
            return weights
        if isinstance(weights, Mapping):
            names = [f.name for f in fields(cls)]
            unknown = sorted(set(weights) - set(names))
            if unknown:
                raise ValueError(f"unknown reward weight(s) {unknown}; valid names: {names}")
            return cls(**weights)
        raise ValueError(
            f"weights must be a RewardWeights, a mapping of weight names or None, got {weights!r}"
        )


@dataclass(frozen=True)
class Measurements:
    """The q_i of one step (see :mod:`sb3_gaits.rewards.terms`), each in [0, 1).

    :param foot_force: q_frc of the (left, right) foot.
    :param foot_speed: q_spd of the (left, right) foot.
    :param x_speed: q_xdot.
    :param y_speed: q_ydot.
    :param orientation: q_orientation.
    :param action_diff: q_action_diff.
    :param torque: q_torque.
    :param pelvis_acc: q_pelvis_acc.
    :param hop_symmetry: q_hop_sym (multi-gait only).
    :param standing_cost: q_standing_cost (multi-gait only).
    """

    foot_force: tuple[float, float]
    foot_speed: tuple[float, float]
    x_speed: float
    y_speed: float
    orientation: float
    action_diff: float
    torque: float
    pelvis_acc: float
    hop_symmetry: float = 0.0
    standing_cost: float = 0.0

    def as_array(self) -> NDArray[np.float64]:
        """The 10 measurements in ``MEASUREMENT_NAMES`` order, then the two penalties."""
        return np.array(
            [
                *self.foot_force,
                *self.foot_speed,
                self.x_speed,
                self.y_speed,
                self.orientation,
                self.action_diff,
                self.torque,
                self.pelvis_acc,
                self.standing_cost,
                self.hop_symmetry,
            ]
        )

    @classmethod
    def from_array(
        cls, q: NDArray, hop_symmetry: float = 0.0, standing_cost: float = 0.0
    ) -> Measurements:
        """From the 10 values of :func:`sb3_gaits.rewards.terms.step_measurements`."""
        q = q.tolist()
        return cls((q[0], q[1]), (q[2], q[3]), *q[4:10], hop_symmetry, standing_cost)


@dataclass(frozen=True)
class RewardBreakdown:
    """A composed reward: ``total == sum(components.values())``.

    :param total: the reward.
    :param components: weighted contribution of each named term, including ``"bias"``.
    """

    total: float
    components: dict[str, float] = field(default_factory=dict)


def compose_reward(beta: float, terms: Iterable[tuple[str, float, float]]) -> RewardBreakdown:
    """R = beta + sum_i w_i * q_i, where each w_i = c_i * E[I_i(phi)] (times any group weight).

    :param beta: the bias.
    :param terms: ``(name, w_i, q_i)`` triples; names must be unique.
    :raises ValueError: on a repeated name.
    """
    terms = list(terms)
    seen = {"bias"}
    for name, _, _ in terms:
        if name in seen:
            raise ValueError(f"reward component {name!r} appears twice")
        seen.add(name)
    names = tuple(name for name, _, _ in terms)
    weights = np.array([w for _, w, _ in terms], dtype=np.float64)
    measurements = np.array([q for _, _, q in terms], dtype=np.float64)
    return _weighted_sum(beta, names, weights * measurements)


#: Order of the Appendix measurements, as :func:`sb3_gaits.rewards.terms.step_measurements`
#: returns them and :func:`component_weights` weighs them.
MEASUREMENT_NAMES = (
    "foot_force_left",
    "foot_force_right",
    "foot_speed_left",
    "foot_speed_right",
    "x_speed",
    "y_speed",
    "orientation",
    "action_diff",
    "torque",
    "pelvis_acc",
)
#: The multi-gait transition penalties, after the measurements.
TRANSITION_NAMES = ("standing_cost", "hop_symmetry")


def component_weights(
    coefficients: ArrayLike,
    weights: RewardWeights | Mapping[str, float] | None = None,
    locomotion_weight: float | None = None,
) -> NDArray[np.float64]:
    """The w_i of R = beta + sum_i w_i q_i, in ``MEASUREMENT_NAMES`` order.

    - foot terms (Eq. 2): w = w_bipedal / 2 * E[C] of that foot and quantity (the mean over
      the feet, see the module docstring on group normalization);
    - R_cmd and R_smooth: w = -w_group / 3 (the mean of the three, coefficient -1 over the
      whole cycle);
    - with ``locomotion_weight`` (omega), the multi-gait penalties follow in
      ``TRANSITION_NAMES`` order: w_standing (omega - 1) and -w_hop_symmetry.

    :param coefficients: E[C] of both feet at this step, shape (2, 2): (foot, force/speed),
        from :meth:`GaitSpec.expected_coefficients`.
    :param weights: group weights.
    :param locomotion_weight: omega of the commanded swing ratio, for R_multi; None for the
        single-gait reward.
    """
    weights = RewardWeights.coerce(weights)
    # Plain floats: environments call this every step with one (2, 2) array.
    (force_left, speed_left), (force_right, speed_right) = np.asarray(
        coefficients, dtype=np.float64
    ).tolist()
    foot = weights.bipedal / len(FOOT_NAMES)
    w = [
        force_left * foot,
        force_right * foot,
        speed_left * foot,
        speed_right * foot,
        *[-weights.cmd / 3.0] * 3,
        *[-weights.smooth / 3.0] * 3,
    ]
    if locomotion_weight is not None:
        w += [weights.standing * (locomotion_weight - 1.0), -weights.hop_symmetry]
    return np.array(w)


def single_gait_reward(
    coefficients: ArrayLike,
    measurements: Measurements | ArrayLike,
    weights: RewardWeights | Mapping[str, float] | None = None,
) -> RewardBreakdown:
    """E[R] = w_b E[R_bipedal] + w_c R_cmd + w_s R_smooth + beta (Sec. IV, Appendix weights).

    :param coefficients: E[C] of both feet at this step, shape (2, 2), from
        :meth:`GaitSpec.expected_coefficients`.
    :param measurements: the q_i of this step: :class:`Measurements`, or the 10 values of
        :func:`sb3_gaits.rewards.terms.step_measurements`.
    :param weights: group weights and bias.
    """
    weights = RewardWeights.coerce(weights)
    w = component_weights(coefficients, weights)
    q = _measurement_array(measurements)[: len(MEASUREMENT_NAMES)]
    return _weighted_sum(weights.beta, MEASUREMENT_NAMES, w * q)


def multi_gait_reward(
    coefficients: ArrayLike,
    measurements: Measurements | ArrayLike,
    locomotion_weight: float,
    weights: RewardWeights | Mapping[str, float] | None = None,
) -> RewardBreakdown:
    """E[R_multi] of the Appendix: the single-gait sum plus the transition penalties.

    :param coefficients: E[C] of both feet, shape (2, 2).
    :param measurements: the q_i of this step with ``standing_cost`` and ``hop_symmetry``:
        :class:`Measurements`, or 12 values in ``MEASUREMENT_NAMES + TRANSITION_NAMES`` order.
    :param locomotion_weight: omega of the commanded swing ratio (:func:`terms.omega`).
    :param weights: group weights and bias.
    """
    weights = RewardWeights.coerce(weights)
    w = component_weights(coefficients, weights, locomotion_weight)
    q = _measurement_array(measurements)
    return _weighted_sum(weights.beta, MEASUREMENT_NAMES + TRANSITION_NAMES, w * q)


def _measurement_array(measurements: Measurements | ArrayLike) -> NDArray[np.float64]:
    if isinstance(measurements, Measurements):
        return measurements.as_array()
    return np.asarray(measurements, dtype=np.float64)


def _weighted_sum(beta: float, names: tuple[str, ...], values: NDArray) -> RewardBreakdown:
    """The breakdown of beta + sum(values) under unique ``names`` (:func:`compose_reward`
    checks names it is given; the reward functions' own are fixed)."""
    components = dict(zip(names, values.tolist(), strict=True))
    components["bias"] = float(beta)
    return RewardBreakdown(total=float(sum(components.values())), components=components)


def no_reward(names: tuple[str, ...]) -> RewardBreakdown:
    """The breakdown of a step that earns nothing (a fall): every component and the bias 0."""
    return RewardBreakdown(total=0.0, components=dict.fromkeys((*names, "bias"), 0.0))
