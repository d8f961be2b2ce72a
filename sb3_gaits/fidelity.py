"""How faithfully a rollout performs its commanded gait. Pure numpy, no simulator.

From per-step records of cycle time, measured foot contact and the commanded schedule:

- **contact agreement** per foot: the share of steps where measured contact matches the
  commanded stance (or swing);
- **duty factor** per foot: the share of steps in contact, against the commanded one;
- **forward speed**: the mean pelvis vx, next to the mean commanded vx (their difference
  shows whether a robot that misses its speed moves at all, which ``vx_error`` alone does not);
- **horizontal speed**: the mean of |(vx, vy)| of the pelvis (how still a standing robot is);
- **pelvis height**: the mean height of the pelvis above the ground below it, m (the posture:
  how deep a gait crouches; Cassie's neutral pose holds it at about 1.0 m, the fall height is
  0.55 m);
- **left-right phase offset**: when the right foot touches down relative to the left, in
  cycles, against the commanded (theta_left - theta_right) mod 1: each foot's touchdown cycle
  times are averaged on the circle and subtracted;
- **flight share**: the share of complete cycles with at least one step where neither foot
  is down;
- **touchdowns per cycle** per foot: the mean number of touchdowns in a complete cycle, and
  the share of complete cycles with exactly the commanded number (skip: two per foot); each
  foot's cycles are cut in the middle of its longest commanded swing
  (:func:`touchdown_cycles`), so a touchdown a step early or late counts with its stance;
- **contact in the swing's first / second half** per foot: the share of steps in contact over
  the first half of each whole commanded swing, and over its second half. They say where a
  swing's contact error lies: a foot that lifts late shows in the first half, one that lands
  early in the second (contact agreement counts both the same);
- **force in swing / in stance**: the mean contact force on a foot (N) over the steps its
  schedule says swing, and over those it says stance. Contact agreement only moves once a
  foot leaves the ground; these show the weight shift that comes before (a standing robot
  carries the same load in both).

Used by the TensorBoard callback on training episodes and by ``sb3-gaits evaluate``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

#: A foot is in contact when its contact force exceeds this, N.
CONTACT_FORCE_THRESHOLD = 20.0


def circular_mean(phases: NDArray) -> float:
    """Mean of cycle times on the circle, in [0, 1); NaN for none."""
    if len(phases) == 0:
        return float("nan")
    angle = np.angle(np.mean(np.exp(2j * np.pi * np.asarray(phases))))
    return float((angle / (2 * np.pi)) % 1.0)


def circular_distance(a: float, b: float) -> float:
    """Distance between two cycle times on the circle, in [0, 0.5]."""
    d = (a - b) % 1.0
    return float(min(d, 1.0 - d))


def touchdown_phases(phi: NDArray, contact: NDArray) -> NDArray:
    """Cycle times at which a foot's contact goes from off to on."""
    contact = np.asarray(contact, dtype=bool)
    touchdown = np.flatnonzero(contact[1:] & ~contact[:-1]) + 1
    return np.asarray(phi)[touchdown]


def complete_cycles(phi: NDArray) -> list[slice]:
    """Step ranges of the whole cycles in a record (between two wraps of phi)."""
    wraps = np.flatnonzero(np.diff(np.asarray(phi)) < 0) + 1
    return [slice(a, b) for a, b in zip(wraps[:-1], wraps[1:], strict=True)]


def true_runs(mask: NDArray) -> NDArray:
    """(start, stop) of each run of True steps in ``mask``, one row a run, in order."""
    padded = np.concatenate([[0], np.asarray(mask, dtype=np.int8), [0]])
    return np.flatnonzero(np.diff(padded)).reshape(-1, 2)


def touchdown_cycles(phi: NDArray, expected_stance: NDArray) -> list[slice]:
    """Step ranges of one foot's whole cycles for counting its touchdowns: cycles as long as
    the clock's, but cut in the middle of the foot's longest commanded swing, where no
    touchdown belongs (cut at phi = 0 instead, a stance commanded to start there and landing a
    step early counts to the cycle before, which then holds one touchdown too many and the
    next one too few). The cut is taken from the record's first whole cycle; a foot without
    a swing there is cut at phi = 0."""
    phi = np.asarray(phi, dtype=float)
    whole = complete_cycles(phi)
    if not whole:
        return []
    first = whole[0]
    swing = ~np.asarray(expected_stance, dtype=bool)[first]
    if not swing.any() or swing.all():
        return whole
    # Runs of swing steps around the cycle, starting the walk at a stance step so that a
    # swing across the cycle's end counts as one run.
    start = int(np.flatnonzero(~swing)[0])
    order = np.roll(np.arange(swing.size), -start)
    rolled = swing[order]
    runs = true_runs(rolled)
    longest = runs[np.argmax(runs[:, 1] - runs[:, 0])]
    middle = order[(longest[0] + longest[1] - 1) // 2]
    cut = phi[first][middle]
    return complete_cycles((phi - cut) % 1.0)


def cycle_touchdowns(
    phi: NDArray, contact: NDArray, expected_stance: NDArray
) -> list[tuple[slice, int]]:
    """One foot's counted cycles (:func:`touchdown_cycles`), each with the touchdowns in it: a
    touchdown belongs to the cycle of the step whose contact it starts (the record's first
    step starts none). Given the commanded stance as ``contact``, the commanded count."""
    contact = np.asarray(contact, dtype=bool)
    touchdown = np.zeros_like(contact)
    touchdown[1:] = contact[1:] & ~contact[:-1]
    return [(c, int(touchdown[c].sum())) for c in touchdown_cycles(phi, expected_stance)]


def whole_swings(expected_stance: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """The steps of one foot's whole commanded swings (runs of swing steps with stance on
    both sides; the swings cut by the record's start or end are left out), each step's index
    within its swing and its swing's length, as three flat arrays in step order."""
    swing = ~np.asarray(expected_stance, dtype=bool)
    runs = true_runs(swing)
    runs = runs[(runs[:, 0] > 0) & (runs[:, 1] < swing.size)]
    starts, lengths = runs[:, 0], runs[:, 1] - runs[:, 0]
    # Each swing step's index within its swing, from one flat range over all swings.
    within = np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    return np.repeat(starts, lengths) + within, within, np.repeat(lengths, lengths)


def swing_halves(contact: NDArray, expected_stance: NDArray) -> tuple[NDArray, NDArray]:
    """One foot's measured contact over the first and over the second half of each whole
    commanded swing (:func:`whole_swings`; a cut swing's halves are unknown). The middle step
    of an odd swing belongs to neither half."""
    contact = np.asarray(contact, dtype=bool)
    steps, within, length = whole_swings(expected_stance)
    return contact[steps[2 * within + 1 < length]], contact[steps[2 * within + 1 > length]]


@dataclass
class GaitRecord:
    """Per-step records of one episode (append with :meth:`add`)."""

    phi: list[float] = field(default_factory=list)
    contact: list[tuple[bool, bool]] = field(default_factory=list)
    expected_stance: list[tuple[bool, bool]] = field(default_factory=list)
    velocity: list[tuple[float, float]] = field(default_factory=list)
    command: list[tuple[float, float]] = field(default_factory=list)
    foot_force: list[tuple[float, float]] = field(default_factory=list)
    pelvis_height: list[float] = field(default_factory=list)
    fell: bool = False

    def add(self, info: dict) -> None:
        """Record one step from a gait env's ``info``."""
        # Through .tolist() and math: the training callback records every step, and per-element
        # numpy calls cost several times more than the values they produce.
        self.phi.append(float(info["phi"]))
        self.contact.append(tuple(np.asarray(info["foot_contact"], dtype=bool).tolist()))
        self.expected_stance.append(tuple(np.asarray(info["expected_stance"], dtype=bool).tolist()))
        step = info["step_record"]
        self.velocity.append(tuple(np.asarray(step.pelvis_velocity, dtype=float)[:2].tolist()))
        self.command.append(tuple(np.asarray(step.command, dtype=float)[:2].tolist()))
        left, right = np.asarray(step.foot_force, dtype=float).tolist()
        self.foot_force.append((math.hypot(*left), math.hypot(*right)))
        self.pelvis_height.append(float(step.pelvis_height))
        self.fell = self.fell or bool(info.get("fell") or info.get("physics_error"))

    def __len__(self) -> int:
        return len(self.phi)


def gait_fidelity(
    record: GaitRecord,
    commanded_offset: float,
    commanded_duty: NDArray,
    commanded_touchdowns: NDArray | None = None,
) -> dict[str, float]:
    """Fidelity metrics of one episode (see the module docstring).

    :param record: the episode.
    :param commanded_offset: (theta_left - theta_right) mod 1 of the commanded gait.
    :param commanded_duty: commanded duty factor of the (left, right) foot.
    :param commanded_touchdowns: commanded touchdowns per cycle of each foot
        (:meth:`GaitSpec.touchdowns_per_cycle`); default one each.
    """
    phi = np.asarray(record.phi)
    contact = np.asarray(record.contact, dtype=bool).reshape(-1, 2)
    expected = np.asarray(record.expected_stance, dtype=bool).reshape(-1, 2)
    velocity = np.asarray(record.velocity).reshape(-1, 2)
    command = np.asarray(record.command).reshape(-1, 2)
    agreement = (contact == expected).mean(axis=0)
    duty = contact.mean(axis=0)
    offset = (
        circular_mean(touchdown_phases(phi, contact[:, 1]))
        - circular_mean(touchdown_phases(phi, contact[:, 0]))
    ) % 1.0
    force = np.asarray(record.foot_force, dtype=np.float64).reshape(-1, 2)
    cycles = complete_cycles(phi)
    flight = [bool(np.any(~contact[c].any(axis=1))) for c in cycles]
    counts = [
        np.array([n for _, n in cycle_touchdowns(phi, contact[:, foot], expected[:, foot])])
        for foot in range(2)
    ]
    wanted = np.ones(2) if commanded_touchdowns is None else np.asarray(commanded_touchdowns)
    halves = [swing_halves(contact[:, foot], expected[:, foot]) for foot in range(2)]
    return {
        "steps": float(len(phi)),
        "fell": float(record.fell),
        "vx_error": float(np.mean(np.abs(velocity[:, 0] - command[:, 0]))),
        "vy_error": float(np.mean(np.abs(velocity[:, 1] - command[:, 1]))),
        "forward_speed": float(np.mean(velocity[:, 0])),
        "horizontal_speed": float(np.mean(np.hypot(velocity[:, 0], velocity[:, 1]))),
        "commanded_forward_speed": float(np.mean(command[:, 0])),
        "pelvis_height": float(np.mean(record.pelvis_height)),
        "contact_agreement_left": float(agreement[0]),
        "contact_agreement_right": float(agreement[1]),
        "duty_factor_left": float(duty[0]),
        "duty_factor_right": float(duty[1]),
        "duty_factor_error": float(np.max(np.abs(duty - np.asarray(commanded_duty)))),
        "phase_offset": float(offset),
        "phase_offset_error": (
            circular_distance(offset, commanded_offset) if np.isfinite(offset) else float("nan")
        ),
        "flight_share": float(np.mean(flight)) if flight else float("nan"),
        "touchdowns_left": _mean_or_nan(counts[0]),
        "touchdowns_right": _mean_or_nan(counts[1]),
        "touchdown_match_left": _mean_or_nan(counts[0] == wanted[0]),
        "touchdown_match_right": _mean_or_nan(counts[1] == wanted[1]),
        "swing_contact_first_half_left": _mean_or_nan(halves[0][0]),
        "swing_contact_first_half_right": _mean_or_nan(halves[1][0]),
        "swing_contact_second_half_left": _mean_or_nan(halves[0][1]),
        "swing_contact_second_half_right": _mean_or_nan(halves[1][1]),
        "force_in_swing": _mean_or_nan(force[~expected]),
        "force_in_stance": _mean_or_nan(force[expected]),
    }


def contact_strips(record: GaitRecord, cycles: int = 3) -> str:
    """Each foot's commanded stance and measured contact over the last ``cycles`` whole cycles
    of ``record``, one character a step (``#`` stance or contact, ``.`` swing or none), the
    cycles one under another: where a foot leaves its schedule reads at a glance, as an
    extra stance inside a swing, a late lift-off or an early touchdown. Empty without a whole
    cycle."""
    if cycles < 1:
        raise ValueError(f"cycles must be a whole number >= 1, got {cycles!r}")
    contact = np.asarray(record.contact, dtype=bool).reshape(-1, 2)
    expected = np.asarray(record.expected_stance, dtype=bool).reshape(-1, 2)
    whole = complete_cycles(np.asarray(record.phi))
    lines = []
    for number, steps in list(enumerate(whole, start=1))[-cycles:]:
        for foot, name in enumerate("LR"):
            for label, row in (("cmd", expected[steps, foot]), ("got", contact[steps, foot])):
                head = f"cycle {number}" if (foot, label) == (0, "cmd") else ""
                steps_drawn = "".join("#" if x else "." for x in row)
                lines.append(f"{head:>9}  {name} {label}  {steps_drawn}")
    return "\n".join(lines)


def _mean_or_nan(x: NDArray) -> float:
    # A schedule without swing (standing) has no swing steps to average.
    return float(np.mean(x)) if x.size else float("nan")
