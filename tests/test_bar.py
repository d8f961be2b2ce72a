"""The gait-fidelity bar on synthetic evaluation rows."""

import math

import pytest

from sb3_gaits.bar import BARS, get_bar, verdict_table


def row(vx, **changes):
    base = {
        "vx": vx,
        "fall_rate": 0.0,
        "vx_error": 0.1,
        "contact_agreement_left": 0.93,
        "contact_agreement_right": 0.91,
        "duty_factor_left": 0.62,
        "duty_factor_right": 0.58,
        "commanded_duty": 0.6,
        "phase_offset": 0.52,
        "flight_share": 0.0,
    }
    return {**base, **changes}


def walk_rows(**changes):
    return [row(vx, **changes) for vx in (0.5, 1.0, 1.5)]


def test_a_faithful_walk_meets_the_bar():
    verdicts = BARS["walk"].check(walk_rows())
    assert len(verdicts) == 3 * 7 and all(ok for _, ok, _ in verdicts)
    assert verdict_table(verdicts).endswith("bar met")


@pytest.mark.parametrize(
    "changes",
    [
        {"fall_rate": 0.2},
        {"vx_error": 0.16},
        {"contact_agreement_right": 0.89},
        {"duty_factor_left": 0.75},
        {"phase_offset": 0.37},
        {"phase_offset": math.nan},  # no touchdowns: undefined, never a pass
    ],
)
def test_each_walk_criterion_can_fail(changes):
    verdicts = BARS["walk"].check(walk_rows(**changes))
    failed = [name for name, ok, _ in verdicts if not ok]
    assert len(failed) == 3  # the one criterion, at each of the three speeds
    assert verdict_table(verdicts).endswith("bar NOT met")


def test_a_missing_speed_fails():
    assert not BARS["walk"].met(walk_rows()[:2])


def test_hop_offset_is_measured_on_the_circle_and_needs_flight():
    hop = BARS["hop"]
    rows = [row(vx, phase_offset=0.97, flight_share=1.0) for vx in (0.0, 0.5)]
    assert hop.met(rows)  # 0.97 is 0.03 from 0
    assert not hop.met([{**r, "phase_offset": 0.5} for r in rows])
    assert not hop.met([{**r, "flight_share": 0.9} for r in rows])


def test_unknown_bar_names_the_choices():
    with pytest.raises(
        ValueError,
        match=r"no fidelity bar for 'trot'.*\['gallop', 'hop', 'run', 'skip', 'stand', 'walk'\]",
    ):
        get_bar("trot")


def test_run_needs_flight_in_nine_cycles_of_ten_and_allows_a_larger_speed_error():
    run = BARS["run"]
    rows = [
        row(
            vx,
            vx_error=0.18,
            flight_share=0.9,
            commanded_duty=0.4,
            duty_factor_left=0.42,
            duty_factor_right=0.38,
        )
        for vx in (1.5, 2.0)
    ]
    assert run.met(rows)
    assert not run.met([{**r, "flight_share": 0.85} for r in rows])
    assert not run.met([{**r, "vx_error": 0.21} for r in rows])
    names = [name for name, _, _ in run.check(rows)]
    assert "flight in >= 90% of cycles" in names[-1]


def test_gallop_offset_and_its_lower_agreement():
    gallop = BARS["gallop"]
    rows = [
        row(
            vx,
            phase_offset=0.7,
            contact_agreement_left=0.86,
            commanded_duty=0.5,
            duty_factor_left=0.5,
            duty_factor_right=0.5,
        )
        for vx in (0.5, 1.0)
    ]
    assert gallop.met(rows)
    assert not gallop.met([{**r, "phase_offset": 0.5} for r in rows])
    assert not gallop.met([{**r, "contact_agreement_left": 0.84} for r in rows])


def test_stand_checks_contact_and_stillness_only():
    stand = BARS["stand"]
    still = row(
        0.0,
        duty_factor_left=0.99,
        duty_factor_right=0.985,
        horizontal_speed=0.03,
        phase_offset=math.nan,
        contact_agreement_left=0.1,
        vx_error=0.5,
    )
    verdicts = stand.check([still])
    assert stand.met([still]) and len(verdicts) == 4  # falls, two feet in contact, speed
    assert not stand.met([{**still, "duty_factor_right": 0.97}])
    assert not stand.met([{**still, "horizontal_speed": 0.06}])
    assert not stand.met([{**still, "fall_rate": 0.2}])


def test_skip_needs_two_touchdowns_per_foot_in_nine_cycles_of_ten():
    skip = get_bar("skip")
    rows = [
        row(vx, phase_offset=0.5, touchdown_match_left=0.95, touchdown_match_right=0.9)
        | {"commanded_touchdowns": 2.0}
        for vx in (0.5, 1.0)
    ]
    verdicts = skip.check(rows)
    assert skip.met(rows) and any(
        "2 touchdowns left in >= 90% of cycles" in n for n, _, _ in verdicts
    )
    assert not skip.met([{**r, "touchdown_match_right": 0.85} for r in rows])
    assert not skip.met([{**r, "touchdown_match_left": math.nan} for r in rows])
