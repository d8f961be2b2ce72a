"""The multi-gait layer: a new two-beat gait every episode (and sometimes mid-episode), or
one commanded gait, with the Appendix's transition penalties and R_multi."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from sb3_gaits.envs.gait_wrapper import PeriodicGaitWrapper
from sb3_gaits.rewards import (
    MEASUREMENT_NAMES,
    TRANSITION_NAMES,
    GaitSpec,
    RewardWeights,
    make_gait,
    q_hop_symmetry,
    q_standing_cost,
    two_beat_gait,
)
from sb3_gaits.rewards.composition import RewardBreakdown, multi_gait_reward
from sb3_gaits.rewards.gait import DEFAULT_KAPPA
from sb3_gaits.rewards.terms import (
    OMEGA_SCALED_TERMS,
    PAPER_FOOT_FORCE_EXPONENT,
    PAPER_FOOT_FORCE_SCALE,
    PAPER_SPEED_ERROR_SCALE,
)

#: The gaits ``CassieMultiGait-v0`` takes by name: the two-beat presets, and standing as a
#: two-beat gait in the standing region (the single-gait ``stand`` preset has one phase per
#: foot, which this env's observation cannot carry).
MULTI_GAIT_NAMES = ("stand", "walk", "run", "hop", "gallop")
STAND = two_beat_gait(0.05, 0.0, 0.0, period=0.6, name="stand")
#: A swing ratio below this is the standing region (omega < 0.5: the robot is told to stand).
STANDING_SWING = 0.1
#: Commanded forward speed (m/s) of each family while gaits are sampled: wide enough to hold
#: each gait's bar speeds (walk 0.5-1.5, run 1.5-2.0, hop 0-0.5, gallop 0.5-1.0).
FAMILY_FORWARD_SPEEDS = {
    "stand": (0.0, 0.0),
    "walk": (0.0, 2.0),
    "run": (1.0, 2.25),
    "hop": (0.0, 1.0),
    "gallop": (0.0, 1.5),
}


def _as_pair(value: Any) -> tuple[float, float]:
    """``value`` as two floats, or (NaN, NaN) if it is not a pair of numbers (so that every
    range check fails on it)."""
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError):
        return math.nan, math.nan
    return low, high


#: The families a per-family option of the moving gaits may name: all but standing.
MOVING_FAMILIES = tuple(name for name in FAMILY_FORWARD_SPEEDS if name != "stand")


def _check_family(
    option: str, family: str, families: Sequence[str], instead: str, what: str = "ranges"
) -> None:
    """``ValueError`` naming ``family`` if ``option`` cannot take one for it."""
    if family not in families:
        raise ValueError(
            f"{option} takes {what} for {', '.join(families)} ({instead}), got {family!r}"
        )


def _family_pairs(
    option: str, ranges: Mapping[str, Any], families: Sequence[str], instead: str
) -> list[tuple[str, Any, float, float]]:
    """(family, value, low, high) for each entry of ``ranges`` (NaN for a value that is not a
    pair of numbers), or ``ValueError`` naming a family not in ``families``."""
    pairs = []
    for family, value in ranges.items():
        _check_family(option, family, families, instead)
        pairs.append((family, value, *_as_pair(value)))
    return pairs


def _forward_speeds(ranges: Mapping[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    """:data:`FAMILY_FORWARD_SPEEDS` with ``ranges`` replacing some families' ranges, or
    ``ValueError`` naming a family that cannot take one or a range that is not low <= high."""
    speeds = dict(FAMILY_FORWARD_SPEEDS)
    for family, value, low, high in _family_pairs(
        "forward_speeds", ranges, MOVING_FAMILIES, "standing is commanded zero"
    ):
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ValueError(
                f"forward_speeds[{family!r}] must be (low, high) in m/s with low <= high, "
                f"got {value!r}"
            )
        speeds[family] = (low, high)
    return speeds


#: The swing ratios each locomotion family may be given (``swing_ranges``), bounds exclusive
#: but run's 0.5: walk and run are told apart by the swing ratio alone (below 0.5: walk), so
#: each keeps its side of 0.5; hop and gallop are told apart by their offsets.
FAMILY_SWING_LIMITS = {
    "walk": (STANDING_SWING, 0.5),
    "run": (0.5, 1.0),
    "hop": (STANDING_SWING, 1.0),
    "gallop": (STANDING_SWING, 1.0),
}


def _swing_ranges(ranges: Mapping[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    """``ranges`` as (low, high) floats, or ``ValueError`` naming a family that cannot take one
    or a range outside :data:`FAMILY_SWING_LIMITS`."""
    checked = {}
    for family, value, low, high in _family_pairs(
        "swing_ranges", ranges, list(FAMILY_SWING_LIMITS), "standing has stand_swing_range"
    ):
        lowest, highest = FAMILY_SWING_LIMITS[family]
        # run may start at 0.5 itself (gait_family counts 0.5 as a run), the rest strictly.
        low_ok = lowest <= low if family == "run" else lowest < low
        if not (low_ok and low <= high < highest):
            raise ValueError(
                f"swing_ranges[{family!r}] must be (low, high) with {lowest:g} "
                f"{'<=' if family == 'run' else '<'} low <= high < {highest:g}, got {value!r}"
            )
        checked[family] = (low, high)
    return checked


def _zero_command_probs(probs: Mapping[str, float]) -> dict[str, float]:
    """``probs`` as floats, or ``ValueError`` naming a family that cannot take one or a share
    outside [0, 1]."""
    checked = {}
    for family, value in probs.items():
        _check_family(
            "zero_command_probs",
            family,
            MOVING_FAMILIES,
            "standing is always commanded zero",
            what="shares",
        )
        try:
            share = float(value)
        except (TypeError, ValueError):
            share = math.nan
        if not 0.0 <= share <= 1.0:
            raise ValueError(
                f"zero_command_probs[{family!r}] must be a probability in [0, 1], got {value!r}"
            )
        checked[family] = share
    return checked


def _family_weights(
    weights: RewardWeights, overrides: Mapping[str, Mapping[str, float]]
) -> dict[str, RewardWeights]:
    """``weights`` with each family's ``overrides`` in place, or ``ValueError`` naming a family
    that is not one or a weight that is not a :class:`RewardWeights` field."""
    checked = {}
    for family, changes in overrides.items():
        _check_family(
            "family_weights", family, tuple(FAMILY_FORWARD_SPEEDS), "every family", "weights"
        )
        if not isinstance(changes, Mapping):
            raise ValueError(
                f"family_weights[{family!r}] must map reward weight names to numbers, "
                f"e.g. {{'cmd': 1.0}}, got {changes!r}"
            )
        try:
            checked[family] = RewardWeights.coerce({**dataclasses.asdict(weights), **changes})
        except ValueError as error:
            raise ValueError(f"family_weights[{family!r}]: {error}") from None
    return checked


def _drawn_swings(swing_range: tuple[float, float], family: str) -> tuple[float, float]:
    """The part of ``swing_range`` a locomotion family's swings are drawn from: walk's below
    0.5, run's from 0.5 on, all of it for hop and gallop."""
    low, high = swing_range
    return {"walk": (low, min(high, 0.5)), "run": (max(low, 0.5), high)}.get(family, swing_range)


def gait_family(gait: GaitSpec, tolerance: float = 0.05) -> str:
    """Which of :data:`MULTI_GAIT_NAMES` a two-phase gait belongs to: standing below
    :data:`STANDING_SWING`, else by the feet's offset (0: hop, 0.5: walk with swing < 0.5, run
    with swing >= 0.5, in between: gallop), within ``tolerance`` of a cycle."""
    if gait.swing_ratio < STANDING_SWING:
        return "stand"
    offset = gait.phase_offset % 1.0
    distance_to_hop = min(offset, 1.0 - offset)
    if distance_to_hop <= tolerance:
        return "hop"
    if abs(offset - 0.5) <= tolerance:
        return "walk" if gait.swing_ratio < 0.5 else "run"
    return "gallop"


def multi_gait_spec(gait: str | GaitSpec) -> GaitSpec:
    """The two-phase :class:`GaitSpec` of a name in :data:`MULTI_GAIT_NAMES` (``stand`` is
    :data:`STAND`), or ``gait`` itself if it is a two-phase spec; ``ValueError`` otherwise."""
    if isinstance(gait, str):
        if gait not in MULTI_GAIT_NAMES:
            raise ValueError(
                f"CassieMultiGait-v0 does not take gait {gait!r}: choose one of "
                f"{', '.join(MULTI_GAIT_NAMES)} (or a two-phase GaitSpec; skip has four phases "
                "per foot: use CassieGait-v0 / CassieSkip-v0)"
            )
        return STAND if gait == "stand" else make_gait(gait)
    if isinstance(gait, GaitSpec):
        if gait.ratios.shape[1] != 2:
            raise ValueError(
                f"CassieMultiGait-v0 takes two-phase gaits (swing, then stance); {gait.name!r} "
                f"has {gait.ratios.shape[1]} phases per foot"
            )
        return gait
    raise ValueError(f"gait must be a gait name or a GaitSpec, got {type(gait).__name__}")


def foot_symmetry_error(foot_position: NDArray) -> float:
    """err_sym: distance between the feet in the sagittal plane (forward and vertical), m.

    The lateral separation is left out: the feet stand a hip width apart even in a perfect hop.
    """
    delta = foot_position[0] - foot_position[1]
    return float(np.hypot(delta[0], delta[2]))


class MultiGaitWrapper(PeriodicGaitWrapper):
    """Two-beat gaits on one policy, and E[R_multi] (paper Appendix).

    ## Gaits

    With ``gait=None`` (training) a gait is drawn at every reset, and with probability
    ``switch_prob`` per step a new one mid-episode, so that transitions are trained:

    | parameter | distribution |
    | --- | --- |
    | swing ratio | U(``stand_swing_range``) with ``stand_prob``, else U(``swing_range``) (*) |
    | offsets | theta_left 0; theta_right 0, 0.5 or U(``gallop_offset_range``) (**) |
    | period | U(``period_range``) s |
    | command | vx ~ U(``forward_speeds`` of :func:`gait_family`), vy as the inner env (***) |

    (*) then moved into the family's ``swing_ranges``, for a family that has one.
    (**) by ``offset_probs``.
    (***) or zero: always when standing, else with the family's ``zero_command_probs`` share
    (the inner env's ``zero_command_prob`` for a family without one); an inner env built with
    a fixed ``command=`` keeps it.

    Every preset of :data:`MULTI_GAIT_NAMES` lies inside these ranges. With ``gait=`` (a name
    of :data:`MULTI_GAIT_NAMES` or a two-phase :class:`GaitSpec`) that gait is kept: no draws,
    no switches, the inner env's commands. :meth:`set_gait` switches the gait at any step; the
    cycle time phi carries on, so the clock only moves by the change of offsets.

    ``info`` carries ``reward_standing_cost`` and ``reward_hop_symmetry`` besides the
    single-gait components, and ``gait_family``.

    :param env: the biped env (its step record with ``foot_position``, the reset option
        ``command``, and ``set_command`` (returning the refreshed observation),
        ``fixed_command``, ``zero_command_prob`` and ``command_range`` as
        :class:`~sb3_gaits.envs.cassie.CassieEnv` offers them).
    :param weights: reward group weights and bias (:class:`RewardWeights`, or a mapping
        of some of its fields, e.g. ``{"cmd": 0.5}``, the rest staying at their defaults).
    :param gait: the one gait to command (see above); None draws gaits.
    :param swing_range: swing ratios of locomotion.
    :param stand_swing_range: swing ratios of the standing region.
    :param stand_prob: share of gaits drawn from the standing region.
    :param switch_prob: per-step probability of drawing a new gait mid-episode.
    :param period_range: cycle periods drawn, s (every preset, standing included, uses 0.6 s).
    :param forward_speeds: commanded forward speed ranges (m/s, ``(low, high)``) of some of
        the families walk, run, hop and gallop, replacing theirs in
        :data:`FAMILY_FORWARD_SPEEDS` (e.g. ``{"hop": (-0.5, 1.0)}``, backwards as well).
    :param swing_ranges: swing ratio ranges of some of the families walk, run, hop and gallop
        (within :data:`FAMILY_SWING_LIMITS`). A swing drawn from ``swing_range`` that falls in
        such a family is moved linearly from the family's part of ``swing_range`` (walk's
        below 0.5, run's from 0.5 on, all of it for hop and gallop) into its range, so the
        families keep their shares, the other families' draws stay number for number, and a
        run asked for more flight is e.g. ``{"run": (0.6, 0.75)}``.
    :param zero_command_probs: the share of commands that are zero (the gait in place) for
        some of the families walk, run, hop and gallop, replacing the inner env's
        ``zero_command_prob`` for them, e.g. ``{"hop": 0.5}``: the single-gait hop learned to
        hop in place once half of its episodes were commanded zero (docs/training/hop.md).
    :param offset_probs: probabilities of theta_right 0 (hop), 0.5 (walk, run) and
        U(``gallop_offset_range``) (gallop and the gaits between), summing to 1; None draws
        each a third of the time (the draws of earlier versions, number for number).
    :param gallop_offset_range: theta_right of the third offset kind, U(low, high) with
        0 <= low <= high <= 0.5 (a draw within 0.05 of 0 or 0.5 counts as a hop, walk or
        run); e.g. ``(0.15, 0.35)`` gathers the gallops around the preset's 0.25. The same
        random numbers are used whatever the range.
    :param family_weights: reward weights of some of the families stand, walk, run, hop and
        gallop, each a mapping of :class:`RewardWeights` fields replacing those of ``weights``
        for the steps taken under that family's gait, e.g. ``{"hop": {"cmd": 1.0}}``: the
        single-gait hop trained with R_cmd at 1.0 where the multi-gait run holds 3.0. A
        step's family is that of the gait commanded at it (``info["gait_family"]``).
    :param period: the cycle period of the commanded gaits, s, replacing theirs (the one given
        as ``gait=`` and those :meth:`set_gait` commands): the same gaits at another cadence,
        e.g. ``period=0.7``; None keeps each gait's own. Only with ``gait=``: drawn gaits take
        their periods from ``period_range``.
    :param kappa: Von Mises concentration.
    :param random_start_phase: start each episode at a random cycle time.
    :param foot_force_scale: force scale of q_frc, N (see :class:`PeriodicGaitWrapper`).
    :param speed_error_scale: speed error scale of q_xdot and q_ydot, m/s (see
        :class:`PeriodicGaitWrapper`).
    :param omega_scaled: the measurements omega scales (see :class:`PeriodicGaitWrapper`).
    :param foot_force_exponent: the power of ||f|| / scale in q_frc (see
        :class:`PeriodicGaitWrapper`).
    """

    def __init__(
        self,
        env: gym.Env,
        weights: RewardWeights | Mapping[str, float] | None = None,
        gait: str | GaitSpec | None = None,
        swing_range: tuple[float, float] = (0.35, 0.7),
        stand_swing_range: tuple[float, float] = (0.02, 0.08),
        stand_prob: float = 0.15,
        switch_prob: float = 1.0 / 200.0,
        period_range: tuple[float, float] = (0.6, 0.8),
        offset_probs: tuple[float, float, float] | None = None,
        gallop_offset_range: tuple[float, float] = (0.0, 0.5),
        forward_speeds: Mapping[str, tuple[float, float]] | None = None,
        swing_ranges: Mapping[str, tuple[float, float]] | None = None,
        zero_command_probs: Mapping[str, float] | None = None,
        family_weights: Mapping[str, Mapping[str, float]] | None = None,
        period: float | None = None,
        kappa: float = DEFAULT_KAPPA,
        random_start_phase: bool = True,
        foot_force_scale: float = PAPER_FOOT_FORCE_SCALE,
        speed_error_scale: float = PAPER_SPEED_ERROR_SCALE,
        omega_scaled: Sequence[str] = OMEGA_SCALED_TERMS,
        foot_force_exponent: float = PAPER_FOOT_FORCE_EXPONENT,
    ):
        for name, (low, high), lowest, highest in (
            ("swing_range", swing_range, STANDING_SWING, 1.0),
            ("stand_swing_range", stand_swing_range, 0.0, STANDING_SWING),
            ("period_range", period_range, 0.0, float("inf")),
        ):
            if not lowest < low <= high < highest:
                raise ValueError(
                    f"{name} must be (low, high) with {lowest:g} < low <= high < {highest:g}, "
                    f"got {(low, high)}"
                )
        low, high = _as_pair(gallop_offset_range)
        if not 0.0 <= low <= high <= 0.5:
            raise ValueError(
                "gallop_offset_range must be (low, high) with 0 <= low <= high <= 0.5 "
                f"(theta_right, cycles), got {gallop_offset_range!r}"
            )
        self.gallop_offset_range = (low, high)
        if offset_probs is not None:
            offset_probs = tuple(float(p) for p in offset_probs)
            if len(offset_probs) != 3 or min(offset_probs) < 0 or abs(sum(offset_probs) - 1) > 1e-6:
                raise ValueError(
                    "offset_probs must be 3 probabilities (theta_right 0, 0.5, U(0, 0.5)) "
                    f"summing to 1, got {offset_probs!r}"
                )
        self.offset_probs = offset_probs
        self.forward_speeds = _forward_speeds(forward_speeds or {})
        self.swing_ranges = _swing_ranges(swing_ranges or {})
        self.zero_command_probs = _zero_command_probs(zero_command_probs or {})
        weights = RewardWeights.coerce(weights)
        self.family_weights = _family_weights(weights, family_weights or {})
        if period is not None and gait is None:
            raise ValueError(
                f"period={period!r} sets the cadence of a commanded gait: give gait= as well "
                f"(drawn gaits take their periods from period_range={period_range!r})"
            )
        self.commanded_period = None if period is None else float(period)
        self.fixed_gait = None if gait is None else self._commanded(gait)
        self.swing_range = swing_range
        self.stand_swing_range = stand_swing_range
        self.stand_prob = float(stand_prob)
        self.switch_prob = float(switch_prob)
        self.period_range = period_range
        self.kappa = float(kappa)
        super().__init__(
            env,
            self.fixed_gait or two_beat_gait(0.4, 0.0, 0.5, kappa=kappa, period=period_range[0]),
            weights,
            random_start_phase,
            foot_force_scale=foot_force_scale,
            speed_error_scale=speed_error_scale,
            omega_scaled=omega_scaled,
            foot_force_exponent=foot_force_exponent,
        )

    def set_gait(self, gait: str | GaitSpec) -> None:
        """Command ``gait`` (a name of :data:`MULTI_GAIT_NAMES` or a two-phase spec, at the
        ``period=`` the env was built with, if any) from the next step on; the cycle time
        carries on (standing also commands zero speed)."""
        super().set_gait(self._commanded(gait))
        if self.family == "stand":
            self.env.unwrapped.set_command((0.0, 0.0))

    def _commanded(self, gait: str | GaitSpec) -> GaitSpec:
        """The two-phase spec of ``gait``, at ``period=`` when one was given."""
        spec = multi_gait_spec(gait)
        if self.commanded_period is None:
            return spec
        # GaitSpec validates the period, so a bad one fails here with its message.
        return dataclasses.replace(spec, period=self.commanded_period)

    def _use_gait(self, gait: GaitSpec) -> None:
        super()._use_gait(gait)
        self.family = gait_family(gait)

    def sample_gait(self, rng: np.random.Generator) -> GaitSpec:
        """One draw of the training distribution (see the class docstring)."""
        standing = rng.random() < self.stand_prob
        swing = rng.uniform(*(self.stand_swing_range if standing else self.swing_range))
        kind = rng.integers(3) if self.offset_probs is None else rng.choice(3, p=self.offset_probs)
        theta_right = (0.0, 0.5, rng.uniform(*self.gallop_offset_range))[kind]
        period = rng.uniform(*self.period_range)

        def gait(swing: float) -> GaitSpec:
            return two_beat_gait(
                swing, 0.0, float(theta_right), kappa=self.kappa, period=period, name="sampled"
            )

        drawn = gait(swing)
        family = gait_family(drawn)
        if family not in self.swing_ranges:  # standing never is
            return drawn
        low, high = _drawn_swings(self.swing_range, family)
        new_low, new_high = self.swing_ranges[family]
        share = (swing - low) / (high - low) if high > low else 0.0
        return gait(new_low + share * (new_high - new_low))

    def sample_command(self, rng: np.random.Generator, gait: GaitSpec) -> NDArray[np.float64]:
        """A command for ``gait`` from its family's range (see the class docstring)."""
        inner = self.env.unwrapped
        family = gait_family(gait)
        zero_prob = self.zero_command_probs.get(family, inner.zero_command_prob)
        if family == "stand" or rng.random() < zero_prob:
            return np.zeros(2)
        vx = rng.uniform(*self.forward_speeds[family])
        return np.array([vx, rng.uniform(*inner.command_range[1])])

    def _draw(self) -> NDArray[np.float64] | None:
        """Draw the next gait; the command it needs, or None to keep the inner env's."""
        gait = self.sample_gait(self.np_random)
        super().set_gait(gait)
        if self.family == "stand":
            return np.zeros(2)  # standing is standing still, whatever was fixed
        if self.env.unwrapped.fixed_command is None:
            return self.sample_command(self.np_random, gait)
        return None

    draws_before_reset = True

    def _reset_options(self, options: dict[str, Any]) -> dict[str, Any]:
        command = self._draw() if self.fixed_gait is None else None
        if self.fixed_gait is not None and self.family == "stand":
            command = np.zeros(2)
        if command is not None and "command" not in options:  # a caller's command wins
            options["command"] = command
        return options

    def _on_reset(self, info: dict) -> None:
        info["gait_swing_ratio"] = self.gait.swing_ratio
        info["gait_offsets"] = self.gait.offsets
        info["gait_family"] = self.family

    def _after_step(self, info: dict, obs: NDArray) -> NDArray:
        info["gait_family"] = self.family  # the gait this step was taken under
        if self.fixed_gait is None and self.np_random.random() < self.switch_prob:
            command = self._draw()
            if command is not None:
                obs = self.env.unwrapped.set_command(command)
        return obs

    term_names = MEASUREMENT_NAMES + TRANSITION_NAMES

    def reward(self, info: dict) -> RewardBreakdown:
        """E[R_multi] of this step (:func:`~sb3_gaits.rewards.composition.multi_gait_reward`)."""
        foot_position = info["step_record"].foot_position
        if foot_position is None:
            raise ValueError(
                "MultiGaitWrapper needs the inner env to measure the feet's positions "
                "(CassieEnv(measure_foot_position=True))"
            )
        q = self.measurements(info)
        err_sym = foot_symmetry_error(foot_position)
        transition = [
            q_standing_cost(float(err_sym), float(q[MEASUREMENT_NAMES.index("action_diff")])),
            q_hop_symmetry(float(err_sym), *self.gait.offsets),
        ]
        coefficients = self.gait.expected_coefficients(self.phi)
        weights = self.family_weights.get(self.family, self.weights)
        return multi_gait_reward(
            coefficients, np.concatenate([q, transition]), self._omega, weights
        )
