"""The gait-fidelity bar a shipped agent must meet, checked on an evaluation's rows.

Per gait: the commanded speeds it is evaluated at and the limits on the rows that
:func:`sb3_gaits.evaluation.evaluate_agent` returns (dynamics randomization on, five 10-second
episodes per speed). ``sb3-gaits evaluate --bar walk`` prints the verdict of each criterion.

| criterion | walk | hop | run | gallop | stand | skip |
| --- | --- | --- | --- | --- | --- | --- |
| commanded vx (m/s) | 0.5, 1.0, 1.5 | 0.0, 0.5 | 1.5, 2.0 | 0.5, 1.0 | 0.0 | 0.5, 1.0 |
| falls | none | none | none | none | none | none |
| mean abs(vx - command) | <= 0.15 m/s | <= 0.15 m/s | <= 0.2 m/s | <= 0.15 m/s | | <= 0.15 m/s |
| contact agreement, each foot | >= 0.9 | >= 0.9 | >= 0.9 | >= 0.85 | | >= 0.9 |
| left-right phase offset | 0.5 +- 0.1 | 0.0 +- 0.1 | 0.5 +- 0.1 | 0.75 +- 0.1 | | 0.5 +- 0.1 |
| duty factor, each foot | within 0.1 of commanded | same | same | same | >= 0.98 | same |
| cycles with a flight phase | | every cycle | >= 90% | | | |
| mean horizontal pelvis speed | | | | | <= 0.05 m/s | |
| cycles with the commanded touchdowns, each foot | | | | | | >= 90% (two) |

Offsets are (theta_left - theta_right) mod 1, as ``info["commanded_offset"]``: the gallop
preset's theta_right of 0.25 is an offset of 0.75. A criterion set to None is not checked.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sb3_gaits.fidelity import circular_distance


@dataclass(frozen=True)
class FidelityBar:
    """Limits on an evaluation's rows (see the module table); None skips a criterion.

    :param gait: the gait the bar is for.
    :param speeds: commanded vx values the agent is evaluated at, m/s.
    :param offset: required left-right phase offset, cycles.
    :param offset_tolerance: allowed circular distance from ``offset``.
    :param max_vx_error: largest mean abs(vx - command), m/s.
    :param min_contact_agreement: smallest per-foot contact agreement.
    :param duty_tolerance: largest per-foot distance of the measured duty factor from the
        commanded one.
    :param min_flight_share: smallest share of complete cycles with a flight phase (1.0:
        every cycle).
    :param min_duty: smallest per-foot share of steps in contact.
    :param max_horizontal_speed: largest mean horizontal pelvis speed, m/s.
    :param min_touchdown_match: smallest per-foot share of complete cycles with exactly the
        commanded number of touchdowns (:meth:`GaitSpec.touchdowns_per_cycle`).
    """

    gait: str
    speeds: tuple[float, ...]
    offset: float | None
    offset_tolerance: float = 0.1
    max_vx_error: float | None = 0.15
    min_contact_agreement: float | None = 0.9
    duty_tolerance: float | None = 0.1
    min_flight_share: float | None = None
    min_duty: float | None = None
    max_horizontal_speed: float | None = None
    min_touchdown_match: float | None = None

    def check(self, rows: Sequence[dict]) -> list[tuple[str, bool, str]]:
        """(criterion, passed, measured) for every criterion and commanded speed in ``rows``;
        a commanded speed of the bar missing from ``rows`` fails."""
        by_speed = {round(row["vx"], 6): row for row in rows}
        verdicts = []
        for vx in self.speeds:
            row = by_speed.get(round(vx, 6))
            if row is None:
                verdicts.append((f"vx {vx:.2f}: evaluated", False, "missing"))
            else:
                verdicts += [(f"vx {vx:.2f}: {name}", *rest) for name, *rest in self._row(row)]
        return verdicts

    def _row(self, row: dict) -> list[tuple[str, bool, str]]:
        checks = [("no falls", row["fall_rate"], row["fall_rate"] == 0, "{:.2f}")]
        if self.max_vx_error is not None:
            error = row["vx_error"]
            checks.append(
                (f"|vx err| <= {self.max_vx_error}", error, error <= self.max_vx_error, "{:.3f}")
            )
        for foot in ("left", "right"):
            agreement, duty = row[f"contact_agreement_{foot}"], row[f"duty_factor_{foot}"]
            if self.min_contact_agreement is not None:
                low = self.min_contact_agreement
                checks.append(
                    (f"contact agreement {foot} >= {low}", agreement, agreement >= low, "{:.3f}")
                )
            if self.duty_tolerance is not None:
                tolerance, commanded = self.duty_tolerance, row["commanded_duty"]
                checks.append(
                    (
                        f"duty {foot} within {tolerance} of {commanded:.2f}",
                        duty,
                        abs(duty - commanded) <= tolerance,
                        "{:.3f}",
                    )
                )
            if self.min_duty is not None:
                checks.append(
                    (f"in contact {foot} >= {self.min_duty}", duty, duty >= self.min_duty, "{:.3f}")
                )
            if self.min_touchdown_match is not None:
                match, low = row[f"touchdown_match_{foot}"], self.min_touchdown_match
                wanted = row["commanded_touchdowns"]
                checks.append(
                    (
                        f"{wanted:g} touchdowns {foot} in >= {low:.0%} of cycles",
                        match,
                        match >= low,
                        "{:.2f}",
                    )
                )
        if self.offset is not None:
            offset = row["phase_offset"]
            distance = circular_distance(offset, self.offset) if np.isfinite(offset) else np.nan
            checks.append(
                (
                    f"offset {self.offset} +- {self.offset_tolerance}",
                    offset,
                    distance <= self.offset_tolerance,
                    "{:.3f}",
                )
            )
        if self.min_flight_share is not None:
            flight, low = row["flight_share"], self.min_flight_share
            name = "flight every cycle" if low == 1.0 else f"flight in >= {low:.0%} of cycles"
            checks.append((name, flight, flight >= low, "{:.2f}"))
        if self.max_horizontal_speed is not None:
            speed, high = row["horizontal_speed"], self.max_horizontal_speed
            checks.append((f"horizontal speed <= {high}", speed, speed <= high, "{:.3f}"))
        # An undefined measurement (NaN: no touchdowns, say) never passes.
        return [
            (
                name,
                bool(passed and np.isfinite(value)),
                fmt.format(value) if np.isfinite(value) else "undefined",
            )
            for name, value, passed, fmt in checks
        ]

    def met(self, rows: Sequence[dict]) -> bool:
        """Whether every criterion passes."""
        return all_passed(self.check(rows))


BARS: dict[str, FidelityBar] = {
    "walk": FidelityBar("walk", speeds=(0.5, 1.0, 1.5), offset=0.5),
    "hop": FidelityBar("hop", speeds=(0.0, 0.5), offset=0.0, min_flight_share=1.0),
    "run": FidelityBar(
        "run", speeds=(1.5, 2.0), offset=0.5, max_vx_error=0.2, min_flight_share=0.9
    ),
    "gallop": FidelityBar("gallop", speeds=(0.5, 1.0), offset=0.75, min_contact_agreement=0.85),
    "stand": FidelityBar(
        "stand",
        speeds=(0.0,),
        offset=None,
        max_vx_error=None,
        min_contact_agreement=None,
        duty_tolerance=None,
        min_duty=0.98,
        max_horizontal_speed=0.05,
    ),
    "skip": FidelityBar("skip", speeds=(0.5, 1.0), offset=0.5, min_touchdown_match=0.9),
}


def get_bar(gait: str) -> FidelityBar:
    """The bar of a gait preset; a ValueError names the gaits that have one."""
    try:
        return BARS[gait]
    except KeyError:
        raise ValueError(f"no fidelity bar for {gait!r}; bars exist for {sorted(BARS)}") from None


def all_passed(verdicts: Sequence[tuple[str, bool, str]]) -> bool:
    """Whether every verdict of :meth:`FidelityBar.check` is a pass."""
    return all(passed for _, passed, _ in verdicts)


def verdict_table(verdicts: Sequence[tuple[str, bool, str]]) -> str:
    """The verdicts as aligned text lines, ending with the overall result."""
    width = max(len(name) for name, _, _ in verdicts)
    lines = [
        f"{name.ljust(width)}  {shown:>9s}  {'pass' if ok else 'FAIL'}"
        for name, ok, shown in verdicts
    ]
    lines.append("bar met" if all_passed(verdicts) else "bar NOT met")
    return "\n".join(lines)
