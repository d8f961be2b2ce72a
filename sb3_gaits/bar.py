"""The gait-fidelity bar a shipped agent must meet, checked on an evaluation's rows.

Per gait: the commanded speeds it is evaluated at and the limits on the rows that
:func:`sb3_gaits.evaluation.evaluate_agent` returns (dynamics randomization on, five 10-second
episodes per speed). ``sb3-gaits evaluate --bar walk`` prints the verdict of each criterion.

| criterion | walk | hop |
| --- | --- | --- |
| commanded vx (m/s) | 0.5, 1.0, 1.5 | 0.0, 0.5 |
| falls | none | none |
| mean abs(vx - command) | <= 0.15 m/s | <= 0.15 m/s |
| contact agreement, each foot | >= 0.9 | >= 0.9 |
| left-right phase offset | 0.5 +- 0.1 cycles | 0.0 +- 0.1 cycles |
| duty factor, each foot | within 0.1 of commanded | within 0.1 of commanded |
| cycles with a flight phase | (not required) | every cycle |
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sb3_gaits.fidelity import circular_distance


@dataclass(frozen=True)
class FidelityBar:
    """Limits on an evaluation's rows (see the module table).

    :param gait: the gait preset the bar is for.
    :param speeds: commanded vx values the agent is evaluated at, m/s.
    :param offset: required left-right phase offset, cycles.
    :param offset_tolerance: allowed circular distance from ``offset``.
    :param max_vx_error: largest mean abs(vx - command), m/s.
    :param min_contact_agreement: smallest per-foot contact agreement.
    :param duty_tolerance: largest per-foot distance of the measured duty factor from the
        commanded one.
    :param flight_every_cycle: require a flight phase in every complete cycle.
    """

    gait: str
    speeds: tuple[float, ...]
    offset: float
    offset_tolerance: float = 0.1
    max_vx_error: float = 0.15
    min_contact_agreement: float = 0.9
    duty_tolerance: float = 0.1
    flight_every_cycle: bool = False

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
        checks = [
            ("no falls", row["fall_rate"], row["fall_rate"] == 0, "{:.2f}"),
            (
                f"|vx err| <= {self.max_vx_error}",
                row["vx_error"],
                row["vx_error"] <= self.max_vx_error,
                "{:.3f}",
            ),
        ]
        for foot in ("left", "right"):
            agreement, duty = row[f"contact_agreement_{foot}"], row[f"duty_factor_{foot}"]
            checks.append(
                (
                    f"contact agreement {foot} >= {self.min_contact_agreement}",
                    agreement,
                    agreement >= self.min_contact_agreement,
                    "{:.3f}",
                )
            )
            checks.append(
                (
                    f"duty {foot} within {self.duty_tolerance} of {row['commanded_duty']:.2f}",
                    duty,
                    abs(duty - row["commanded_duty"]) <= self.duty_tolerance,
                    "{:.3f}",
                )
            )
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
        if self.flight_every_cycle:
            flight = row["flight_share"]
            checks.append(("flight every cycle", flight, flight == 1.0, "{:.2f}"))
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
    "hop": FidelityBar("hop", speeds=(0.0, 0.5), offset=0.0, flight_every_cycle=True),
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
