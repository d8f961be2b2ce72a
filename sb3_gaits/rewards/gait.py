"""Gait specifications: phases per foot, cycle offsets, and the expected phase coefficients.

A gait (paper Sec. III-B) is, for each foot, a sequence of phases that tiles the cycle. Each
phase carries a coefficient for the foot-force measurement and one for the foot-speed
measurement: a swing phase penalizes force (c_frc = -1, c_spd = 0), a stance phase penalizes
speed (c_frc = 0, c_spd = -1). The cycle offsets theta_left and theta_right shift the feet
against each other: the left foot at cycle time phi is in the state its phase sequence has at
phi + theta_left.

``GaitSpec.expected_coefficients(phi)`` evaluates E[C_frc] and E[C_spd] for both feet from a
precomputed table (microseconds a call); ``exact_expected_coefficients`` is the same quantity
from the Von Mises CDFs, used to build and test the table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_gaits.rewards.indicator import (
    check_kappa,
    expected_indicator,
    expected_indicator_grid,
    lift_phase,
)

FOOT_NAMES = ("left", "right")
QUANTITY_NAMES = ("force", "speed")

#: Default Von Mises concentration: std 0.2 rad of the 2*pi cycle (about 0.03 of a cycle),
#: as in the authors' code. The +-1 transition then spans about +-0.05 of a cycle.
DEFAULT_KAPPA = 25.0

#: Samples per cycle of the lookup table. Linear interpolation on 4096 points keeps the table
#: within 1e-4 of the exact expectation up to kappa = 100 (tests/test_gait.py checks it).
TABLE_SIZE = 4096

_TILING_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Phase:
    """One phase of a foot's cycle.

    :param start: nominal start, in cycle units [0, 1).
    :param end: nominal end, in cycle units; ``end <= start`` or ``end > 1`` wraps past 1.
    :param force_coef: coefficient c_frc of the foot-force measurement while the phase is on
        (-1 penalizes force: swing).
    :param speed_coef: coefficient c_spd of the foot-speed measurement while the phase is on
        (-1 penalizes speed: stance).
    :param name: a label for figures (``"swing"``, ``"stance"``).
    """

    start: float
    end: float
    force_coef: float
    speed_coef: float
    name: str = ""

    def __post_init__(self) -> None:
        lifted_start, lifted_end = lift_phase(self.start, self.end)
        if not 0.0 <= lifted_start < 1.0:
            raise ValueError(f"phase start must lie in [0, 1), got {self.start}")
        for label, value in (("force_coef", self.force_coef), ("speed_coef", self.speed_coef)):
            if not math.isfinite(value):
                raise ValueError(f"phase {label} must be finite, got {value}")
        object.__setattr__(self, "end", lifted_end)

    @property
    def length(self) -> float:
        """Fraction of the cycle the phase lasts: its ratio."""
        return self.end - self.start

    @property
    def is_swing(self) -> bool:
        """A phase that penalizes foot force is a swing phase."""
        return self.force_coef < 0.0

    @classmethod
    def swing(cls, start: float, end: float) -> Phase:
        """The paper's swing phase: penalize foot force, ignore foot speed."""
        return cls(start, end, force_coef=-1.0, speed_coef=0.0, name="swing")

    @classmethod
    def stance(cls, start: float, end: float) -> Phase:
        """The paper's stance phase: penalize foot speed, ignore foot force."""
        return cls(start, end, force_coef=0.0, speed_coef=-1.0, name="stance")


def _check_tiling(phases: Sequence[Phase], foot: str) -> None:
    if len(phases) == 0:
        raise ValueError(f"the {foot} foot has no phases; give at least one")
    total = sum(p.length for p in phases)
    if abs(total - 1.0) > 1e-6:
        raise ValueError(
            f"the {foot} foot's phases do not tile the cycle: their lengths sum to {total:.6f}, "
            "not 1"
        )
    for i, (a, b) in enumerate(zip(phases, [*phases[1:], phases[0]], strict=True)):
        gap = (b.start - a.end) % 1.0
        if min(gap, 1.0 - gap) > _TILING_TOLERANCE:
            raise ValueError(
                f"the {foot} foot's phases do not tile the cycle: phase {i} ends at "
                f"{a.end % 1.0:.6f} but the next one starts at {b.start:.6f}"
            )


@dataclass(frozen=True)
class GaitSpec:
    """A periodic gait: per-foot phase sequences, cycle offsets, smoothing and period.

    :param phases: ``(left_phases, right_phases)``, each a sequence of :class:`Phase` that tiles
        the cycle in order. Both feet must have the same number of phases (the policy observes
        the ratios of both feet side by side, and mirroring swaps them).
    :param theta_left: cycle offset of the left foot, in cycle units.
    :param theta_right: cycle offset of the right foot, in cycle units.
    :param kappa: Von Mises concentration of every phase boundary, > 0.
    :param period: cycle period in seconds, > 0.
    :param name: label used in figures and logs.
    """

    phases: tuple[tuple[Phase, ...], tuple[Phase, ...]]
    theta_left: float = 0.0
    theta_right: float = 0.5
    kappa: float = DEFAULT_KAPPA
    period: float = 0.8
    name: str = "custom"

    def __post_init__(self) -> None:
        if len(self.phases) != 2:
            raise ValueError(
                f"phases must be a pair (left_phases, right_phases), got {len(self.phases)} "
                "sequences"
            )
        phases = (tuple(self.phases[0]), tuple(self.phases[1]))
        for foot, seq in zip(FOOT_NAMES, phases, strict=True):
            for p in seq:
                if not isinstance(p, Phase):
                    raise ValueError(f"the {foot} foot's phases must be Phase objects, got {p!r}")
            _check_tiling(seq, foot)
        if len(phases[0]) != len(phases[1]):
            raise ValueError(
                f"both feet need the same number of phases, got {len(phases[0])} (left) and "
                f"{len(phases[1])} (right)"
            )
        for label in ("theta_left", "theta_right"):
            if not math.isfinite(getattr(self, label)):
                raise ValueError(f"{label} must be finite, got {getattr(self, label)}")
        if not (math.isfinite(self.period) and self.period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {self.period}")
        object.__setattr__(self, "phases", phases)
        object.__setattr__(self, "kappa", check_kappa(self.kappa))

    # --- what the policy observes -----------------------------------------------------------
    @cached_property
    def ratios(self) -> NDArray[np.float64]:
        """Phase ratios, shape (2, n_phases): row 0 the left foot, row 1 the right foot."""
        return np.array([[p.length for p in seq] for seq in self.phases])

    @property
    def offsets(self) -> NDArray[np.float64]:
        """Cycle offsets (theta_left, theta_right)."""
        return np.array([self.theta_left, self.theta_right])

    @property
    def phase_offset(self) -> float:
        """(theta_left - theta_right) mod 1: how far the left foot's cycle leads the right's."""
        return (self.theta_left - self.theta_right) % 1.0

    def clock(self, phi: ArrayLike) -> NDArray[np.float64]:
        """The paper's clock inputs sin(2*pi*(phi + theta_foot)), shape (..., 2)."""
        phi = np.asarray(phi, dtype=np.float64)[..., None]
        return np.sin(2.0 * np.pi * (phi + self.offsets))

    @cached_property
    def swing_ratio(self) -> float:
        """Share of the cycle in swing phases, averaged over the feet (0 for standing)."""
        return float(np.mean([sum(p.length for p in seq if p.is_swing) for seq in self.phases]))

    # --- expected phase coefficients --------------------------------------------------------
    def exact_expected_coefficients(self, phi: ArrayLike) -> NDArray[np.float64]:
        """E[C_frc], E[C_spd] of both feet from the Von Mises CDFs, shape (..., 2, 2).

        Axis -2 is the foot (left, right), axis -1 the quantity (force, speed). Slow (scipy);
        the environments use :meth:`expected_coefficients`.
        """
        phi = np.asarray(phi, dtype=np.float64)
        out = np.zeros((*phi.shape, 2, 2))
        for foot, (seq, theta) in enumerate(zip(self.phases, self.offsets, strict=True)):
            for p in seq:
                indicator = expected_indicator(phi + theta, p.start, p.end, self.kappa)
                out[..., foot, 0] += p.force_coef * indicator
                out[..., foot, 1] += p.speed_coef * indicator
        return out

    @cached_property
    def coefficient_table(self) -> NDArray[np.float64]:
        """(TABLE_SIZE + 1, 2, 2) samples of the exact coefficients on [0, 1], built once per
        gait by one inverse FFT (:func:`~sb3_gaits.rewards.indicator.expected_indicator_grid`):
        a multi-gait env builds one for every gait it draws."""
        starts, ends, weights = [], [], []
        for foot, (seq, theta) in enumerate(zip(self.phases, self.offsets, strict=True)):
            for p in seq:
                # The foot's phase at phi + theta is the phase shifted back by theta at phi.
                starts.append(p.start - theta)
                ends.append(p.end - theta)
                weight = np.zeros((2, 2))
                weight[foot] = p.force_coef, p.speed_coef
                weights.append(weight.ravel())
        grid = expected_indicator_grid(starts, ends, weights, self.kappa, TABLE_SIZE)
        return grid.reshape(TABLE_SIZE + 1, 2, 2)

    def expected_coefficients(self, phi: ArrayLike) -> NDArray[np.float64]:
        """E[C_frc], E[C_spd] of both feet at cycle time ``phi``, shape (..., 2, 2).

        Axis -2 is the foot (left, right), axis -1 the quantity (force, speed). Linear
        interpolation in a precomputed table; ``phi`` may be any real (period 1).
        """
        if isinstance(phi, float):  # the per-step path of the environments: plain floats
            position = (phi % 1.0) * TABLE_SIZE
            index = min(int(position), TABLE_SIZE - 1)
            frac = position - index
            a, b = self.coefficient_table[index : index + 2].reshape(2, 4).tolist()
            return np.array([x + (y - x) * frac for x, y in zip(a, b, strict=True)]).reshape(2, 2)
        table = self.coefficient_table
        position = np.mod(np.asarray(phi, dtype=np.float64), 1.0) * TABLE_SIZE
        index = np.minimum(position.astype(np.intp), TABLE_SIZE - 1)
        frac = (position - index)[..., None, None]
        return table[index] * (1.0 - frac) + table[index + 1] * frac

    # --- schedule -----------------------------------------------------------------------------
    def expected_stance(self, phi: ArrayLike) -> NDArray[np.bool_]:
        """Hard schedule: True where each foot is nominally in a non-swing phase, shape (..., 2)."""
        if isinstance(phi, float):  # the per-step path of the environments
            stance = [True, True]
            for foot, start, length in self._swing_intervals:
                if (phi - start) % 1.0 < length:
                    stance[foot] = False
            return np.array(stance)
        phi = np.asarray(phi, dtype=np.float64)
        out = np.ones((*phi.shape, 2), dtype=bool)
        for foot, (seq, theta) in enumerate(zip(self.phases, self.offsets, strict=True)):
            local = np.mod(phi + theta, 1.0)
            for p in seq:
                if p.is_swing:
                    inside = np.mod(local - p.start, 1.0) < p.length
                    out[..., foot] &= ~inside
        return out

    @cached_property
    def _swing_intervals(self) -> list[tuple[int, float, float]]:
        """(foot, global start, length) of every swing phase, for the scalar schedule."""
        return [
            (foot, float(p.start - theta), float(p.length))
            for foot, (seq, theta) in enumerate(zip(self.phases, self.offsets, strict=True))
            for p in seq
            if p.is_swing
        ]

    def duty_factor(self) -> NDArray[np.float64]:
        """Commanded share of the cycle in stance, per foot, shape (2,)."""
        return 1.0 - np.array([sum(p.length for p in seq if p.is_swing) for seq in self.phases])

    def touchdowns_per_cycle(self) -> NDArray[np.int64]:
        """Commanded touchdowns of each foot per cycle, shape (2,): its stance phases that
        follow a swing (walk 1, skip 2, stand 0)."""
        return np.array(
            [
                sum(p.is_swing and not seq[(i + 1) % len(seq)].is_swing for i, p in enumerate(seq))
                for seq in self.phases
            ]
        )

    def mirrored(self) -> GaitSpec:
        """The left-right mirror image: the feet swap their phases and offsets."""
        return GaitSpec(
            (self.phases[1], self.phases[0]),
            self.theta_right,
            self.theta_left,
            self.kappa,
            self.period,
            f"{self.name}_mirrored",
        )


def symmetric_gait(
    phases: Sequence[Phase],
    theta_left: float,
    theta_right: float,
    *,
    kappa: float = DEFAULT_KAPPA,
    period: float = 0.8,
    name: str = "custom",
) -> GaitSpec:
    """A gait whose feet run the same phase sequence, shifted by their cycle offsets."""
    phases = tuple(phases)
    return GaitSpec((phases, phases), theta_left, theta_right, kappa, period, name)


def two_beat_gait(
    swing_ratio: float,
    theta_left: float,
    theta_right: float,
    *,
    kappa: float = DEFAULT_KAPPA,
    period: float = 0.8,
    name: str = "two_beat",
) -> GaitSpec:
    """The two-phase family: swing for ``swing_ratio`` of the cycle, then stance.

    Equal offsets give hopping, offsets half a cycle apart give walking (swing < 0.5: double
    support) or running (swing > 0.5: flight), offsets in between give galloping.

    :param swing_ratio: share of the cycle in swing, in (0, 1).
    :param theta_left: left-foot cycle offset.
    :param theta_right: right-foot cycle offset.
    :param kappa: Von Mises concentration, > 0.
    :param period: cycle period in seconds.
    :param name: label.
    """
    swing_ratio = float(swing_ratio)
    if not 0.0 < swing_ratio < 1.0:
        raise ValueError(f"swing_ratio must lie in (0, 1), got {swing_ratio}")
    phases = (Phase.swing(0.0, swing_ratio), Phase.stance(swing_ratio, 1.0))
    return symmetric_gait(phases, theta_left, theta_right, kappa=kappa, period=period, name=name)


def _presets() -> dict[str, GaitSpec]:
    return {
        # One stance phase over the whole cycle: both feet planted, no swing at all.
        "stand": symmetric_gait([Phase.stance(0.0, 1.0)], 0.0, 0.0, period=0.8, name="stand"),
        # Swing 0.4 < 0.5 with the feet half a cycle apart: double support twice a cycle.
        # 0.6 s, the cadence the shipped walk agent was trained at (0.8 s in versions <= 0.1).
        "walk": two_beat_gait(0.4, 0.0, 0.5, period=0.6, name="walk"),
        # Swing 0.6 > 0.5, half a cycle apart: a flight phase of 0.1 cycle twice a cycle.
        "run": two_beat_gait(0.6, 0.0, 0.5, period=0.6, name="run"),
        # Equal offsets: both feet swing together, one flight phase per cycle.
        "hop": two_beat_gait(0.5, 0.0, 0.0, period=0.6, name="hop"),
        # Offsets a quarter cycle apart, between hopping (0) and running (0.5): one flight
        # phase and one double support per cycle, the left foot leading.
        "gallop": two_beat_gait(0.5, 0.0, 0.25, period=0.6, name="gallop"),
        # Four phases per foot (paper Fig. 4): stance 0.2, swing 0.4, stance 0.2, swing 0.2,
        # the feet half a cycle apart. Footfalls go L, R, R, L, L, R, ...: two steps per foot.
        "skip": symmetric_gait(
            [
                Phase.stance(0.0, 0.2),
                Phase.swing(0.2, 0.6),
                Phase.stance(0.6, 0.8),
                Phase.swing(0.8, 1.0),
            ],
            0.0,
            0.5,
            period=1.0,
            name="skip",
        ),
    }


#: The paper's gait presets by name.
GAITS: Mapping[str, GaitSpec] = MappingProxyType(_presets())


def make_gait(gait: str | GaitSpec) -> GaitSpec:
    """Return the preset named ``gait``, or ``gait`` itself if it is already a :class:`GaitSpec`.

    :raises ValueError: for an unknown name (the message lists the presets) or another type.
    """
    if isinstance(gait, GaitSpec):
        return gait
    if isinstance(gait, str):
        try:
            return GAITS[gait]
        except KeyError:
            raise ValueError(
                f"unknown gait {gait!r}; valid gaits are {', '.join(sorted(GAITS))}, or pass a "
                "GaitSpec"
            ) from None
    raise ValueError(f"gait must be a preset name or a GaitSpec, got {type(gait).__name__}")
