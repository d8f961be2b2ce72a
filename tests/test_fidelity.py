"""Gait-fidelity metrics on synthetic episodes (no simulator)."""

from types import SimpleNamespace

import numpy as np
import pytest

from sb3_gaits.fidelity import GaitRecord, complete_cycles, contact_strips, gait_fidelity
from sb3_gaits.rewards import make_gait


def synthetic_record(
    gait, contact_of, force_of, steps=400, dt=0.025, vx=1.0, commanded_vx=None, height_of=None
):
    """An episode of ``gait`` where ``contact_of(stance)`` and ``force_of(stance)`` give the
    measured contact and force norm of both feet from the commanded stance; the pelvis moves
    at ``vx`` under a command of ``commanded_vx`` (default: ``vx``), at ``height_of(step)``
    above the ground (default 1.0 m)."""
    commanded_vx = vx if commanded_vx is None else commanded_vx
    record = GaitRecord()
    for step in range(steps):
        phi = (step * dt / gait.period) % 1.0
        stance = gait.expected_stance(phi)
        force = np.zeros((2, 3))
        force[:, 2] = force_of(stance)
        record.add(
            {
                "phi": phi,
                "foot_contact": contact_of(stance),
                "expected_stance": stance,
                "step_record": SimpleNamespace(
                    pelvis_velocity=np.array([vx, 0.0, 0.0]),
                    command=np.array([commanded_vx, 0.0]),
                    foot_force=force,
                    pelvis_height=1.0 if height_of is None else height_of(step),
                ),
                "fell": False,
            }
        )
    return record


def metrics_of(gait, contact_of, force_of):
    record = synthetic_record(gait, contact_of, force_of)
    return gait_fidelity(record, gait.phase_offset, gait.duty_factor())


def test_a_walk_on_schedule_scores_perfectly():
    walk = make_gait("walk")
    m = metrics_of(walk, lambda s: s, lambda s: np.where(s, 160.0, 0.0))
    assert m["contact_agreement_left"] == m["contact_agreement_right"] == 1.0
    assert m["duty_factor_error"] < 0.03  # 32 steps a cycle: the schedule is sampled
    assert m["phase_offset_error"] < 0.03
    assert m["flight_share"] == 0.0  # a walk always has a foot down
    assert m["force_in_swing"] == 0.0 and m["force_in_stance"] == 160.0
    assert m["vx_error"] == 0.0
    assert m["forward_speed"] == m["commanded_forward_speed"] == 1.0


def test_stepping_in_place_shows_in_forward_speed():
    walk = make_gait("walk")
    record = synthetic_record(
        walk, lambda s: s, lambda s: np.where(s, 160.0, 0.0), vx=0.0, commanded_vx=1.5
    )
    m = gait_fidelity(record, walk.phase_offset, walk.duty_factor())
    assert m["forward_speed"] == 0.0 and m["commanded_forward_speed"] == 1.5
    assert m["vx_error"] == 1.5
    # Walking backwards at the same speed has the same error but not the same forward speed.
    back = synthetic_record(
        walk, lambda s: s, lambda s: np.where(s, 160.0, 0.0), vx=-0.5, commanded_vx=1.0
    )
    mb = gait_fidelity(back, walk.phase_offset, walk.duty_factor())
    assert mb["vx_error"] == 1.5 and mb["forward_speed"] == -0.5


def test_a_crouched_gait_shows_in_the_pelvis_height_not_in_the_agreement():
    walk = make_gait("walk")
    on_schedule = (lambda s: s, lambda s: np.where(s, 160.0, 0.0))
    upright = gait_fidelity(synthetic_record(walk, *on_schedule), 0.5, walk.duty_factor())
    # Sinking from 1.0 m to 0.6 m over the episode: the mean is the midpoint.
    sinking = synthetic_record(walk, *on_schedule, steps=401, height_of=lambda t: 1.0 - 0.001 * t)
    crouched = gait_fidelity(sinking, 0.5, walk.duty_factor())
    assert upright["pelvis_height"] == 1.0
    assert crouched["pelvis_height"] == pytest.approx(0.8)
    assert crouched["contact_agreement_left"] == upright["contact_agreement_left"] == 1.0


def test_standing_through_a_walk_schedule_shows_in_agreement_and_load():
    walk = make_gait("walk")
    both_down = np.array([True, True])
    m = metrics_of(walk, lambda s: both_down, lambda s: np.full(2, 165.0))
    assert m["contact_agreement_left"] == pytest.approx(0.6, abs=0.03)  # right only in stance
    assert m["duty_factor_left"] == m["duty_factor_right"] == 1.0
    assert m["force_in_swing"] == m["force_in_stance"] == 165.0
    # Shifting weight to the stance foot, still without lifting: agreement stays, load moves.
    shifted = metrics_of(walk, lambda s: both_down, lambda s: np.where(s, 220.0, 110.0))
    assert shifted["contact_agreement_left"] == m["contact_agreement_left"]
    assert shifted["force_in_swing"] < shifted["force_in_stance"]


def test_a_hop_in_phase_with_flight_every_cycle():
    hop = make_gait("hop")
    m = metrics_of(hop, lambda s: s, lambda s: np.where(s, 300.0, 0.0))
    assert m["phase_offset_error"] < 0.03 and hop.phase_offset == 0.0
    assert m["flight_share"] == 1.0


def test_a_schedule_without_swing_has_no_swing_load():
    stand = make_gait("stand")
    m = metrics_of(stand, lambda s: s, lambda s: np.full(2, 165.0))
    assert np.isnan(m["force_in_swing"]) and m["force_in_stance"] == 165.0


def test_touchdowns_per_cycle_of_the_presets():
    expected = {"stand": 0, "walk": 1, "run": 1, "hop": 1, "gallop": 1, "skip": 2}
    for name, touchdowns in expected.items():
        assert make_gait(name).touchdowns_per_cycle().tolist() == [touchdowns, touchdowns], name


def test_a_skip_on_schedule_touches_down_twice_a_cycle_and_a_walk_pattern_once():
    skip = make_gait("skip")
    on_schedule = metrics_of_touchdowns(skip, lambda s: s)
    assert on_schedule["touchdowns_left"] == on_schedule["touchdowns_right"] == 2.0
    assert on_schedule["touchdown_match_left"] == on_schedule["touchdown_match_right"] == 1.0
    assert on_schedule["phase_offset_error"] < 0.03
    # Feet that walk at the skip's cadence step once a cycle: never a match.
    walk = make_gait("walk")
    once = metrics_of_touchdowns(skip, lambda s, phi: walk.expected_stance(phi))
    assert once["touchdowns_left"] == once["touchdowns_right"] == 1.0
    assert once["touchdown_match_left"] == once["touchdown_match_right"] == 0.0


def test_a_stance_landing_a_step_early_now_and_then_still_touches_down_twice():
    """The skip's left foot is commanded to land at phi = 0: landing a step early in every
    other cycle puts that touchdown in the clock's cycle before, but not in the foot's own
    cycles, which are cut in the middle of its long swing."""
    from sb3_gaits.fidelity import complete_cycles, touchdown_cycles

    skip, dt = make_gait("skip"), 0.025
    early = dt / skip.period
    clock = {"cycle": 0, "phi": 0.0}

    def early_now_and_then(stance, phi):
        clock["cycle"] += phi < clock["phi"]
        clock["phi"] = phi
        left = stance[0] or (clock["cycle"] % 2 == 0 and phi > 1 - early - 1e-9)
        return np.array([left, stance[1]])

    m = metrics_of_touchdowns(skip, early_now_and_then)
    assert m["touchdowns_left"] == 2.0 and m["touchdown_match_left"] == 1.0
    assert m["touchdown_match_right"] == 1.0
    # Counted in the clock's cycles instead, every cycle would hold one or three.
    phi = (np.arange(400) * dt / skip.period) % 1.0
    clock.update(cycle=0, phi=0.0)
    contact = np.array([early_now_and_then(skip.expected_stance(x), x)[0] for x in phi])
    touchdown = np.r_[False, contact[1:] & ~contact[:-1]]
    by_clock = np.array([touchdown[c].sum() for c in complete_cycles(phi)])
    assert set(by_clock) == {1, 3} and by_clock.mean() == 2.0
    # The left foot's cycles are cut at 0.4 (its long swing, 0.2 to 0.6), the right's at 0.9.
    stance = np.array([skip.expected_stance(x) for x in phi])
    for foot, cut in ((0, 0.4), (1, 0.9)):
        starts = [phi[c.start] for c in touchdown_cycles(phi, stance[:, foot])]
        assert np.allclose(starts, cut, atol=dt / skip.period)


def test_a_tap_in_the_middle_of_the_long_swing_is_still_a_third_touchdown():
    skip = make_gait("skip")
    m = metrics_of_touchdowns(skip, lambda s, phi: np.array([s[0] or 0.38 < phi < 0.42, s[1]]))
    assert m["touchdowns_left"] == 3.0 and m["touchdown_match_left"] == 0.0
    assert m["touchdown_match_right"] == 1.0


def test_cycle_touchdowns_names_the_cycle_that_holds_a_tap():
    """Per cycle, the count the bar's share is made of: a tap in the third cycle's flight only
    gives that cycle three touchdowns, and the commanded stance counts two in every cycle."""
    from sb3_gaits.fidelity import cycle_touchdowns

    skip, dt = make_gait("skip"), 0.025
    phi = (np.arange(400) * dt / skip.period) % 1.0
    stance = np.array([skip.expected_stance(x) for x in phi])[:, 0]
    cycles = [c for c, _ in cycle_touchdowns(phi, stance, stance)]
    third = cycles[2]
    tap = np.zeros(400, dtype=bool)
    tap[third.start + 1] = True  # a step after the cut, in the middle of the long swing
    counted = cycle_touchdowns(phi, stance | tap, stance)
    assert [c for c, _ in counted] == cycles
    assert [n for _, n in counted] == [2, 2, 3] + [2] * (len(cycles) - 3)
    assert {n for _, n in cycle_touchdowns(phi, stance, stance)} == {2}
    # The first step of a record starts no touchdown, whatever its contact.
    assert cycle_touchdowns(phi, np.ones(400, dtype=bool), stance) == [(c, 0) for c in cycles]


def test_touchdown_cycles_of_a_foot_without_swing_are_the_clocks():
    from sb3_gaits.fidelity import complete_cycles, touchdown_cycles

    phi = (np.arange(100) * 0.025 / 0.8) % 1.0
    assert touchdown_cycles(phi, np.ones(100, bool)) == complete_cycles(phi)
    assert touchdown_cycles(phi[:20], np.ones(20, bool)) == []


def metrics_of_touchdowns(gait, contact_of, steps=400, dt=0.025):
    """Metrics of an episode whose contacts are ``contact_of(stance[, phi])``."""
    record = GaitRecord()
    for step in range(steps):
        phi = (step * dt / gait.period) % 1.0
        stance = gait.expected_stance(phi)
        try:
            contact = contact_of(stance, phi)
        except TypeError:
            contact = contact_of(stance)
        record.add(
            {
                "phi": phi,
                "foot_contact": contact,
                "expected_stance": stance,
                "step_record": SimpleNamespace(
                    pelvis_velocity=np.zeros(3),
                    command=np.zeros(2),
                    foot_force=np.zeros((2, 3)),
                    pelvis_height=1.0,
                ),
            }
        )
    return gait_fidelity(record, gait.phase_offset, gait.duty_factor(), gait.touchdowns_per_cycle())


def test_the_training_monitor_logs_the_touchdown_match_against_the_commanded_count():
    from sb3_gaits.callbacks import _fidelity_scalars

    skip = make_gait("skip")
    record = GaitRecord()
    for step in range(400):
        phi = (step * 0.025 / skip.period) % 1.0
        stance = skip.expected_stance(phi)
        record.add(
            {
                "phi": phi,
                "foot_contact": stance,
                "expected_stance": stance,
                "step_record": SimpleNamespace(
                    pelvis_velocity=np.zeros(3),
                    command=np.zeros(2),
                    foot_force=np.zeros((2, 3)),
                    pelvis_height=1.0,
                ),
            }
        )
    info = {"commanded_offset": skip.phase_offset, "commanded_duty": skip.duty_factor()}
    with_count = _fidelity_scalars(
        record, {**info, "commanded_touchdowns": skip.touchdowns_per_cycle()}, "gait/"
    )
    assert with_count["gait/touchdown_match"] == 1.0
    assert _fidelity_scalars(record, info, "gait/")["gait/touchdown_match"] == 0.0  # one each


def test_the_training_monitor_logs_the_flight_share():
    # A run on its schedule flies in every cycle (its swing is longer than half a cycle); the
    # same schedule walked with a foot always down never does.
    from sb3_gaits.callbacks import _fidelity_scalars

    run = make_gait("run")
    info = {"commanded_offset": run.phase_offset, "commanded_duty": run.duty_factor()}
    on_schedule = synthetic_record(run, lambda s: s, lambda s: np.where(s, 300.0, 0.0))
    assert _fidelity_scalars(on_schedule, info, "gait/")["gait/flight_share"] == 1.0
    never_flying = synthetic_record(run, lambda s: s | ~s.any(), lambda s: np.where(s, 300.0, 0.0))
    assert _fidelity_scalars(never_flying, info, "")["flight_share"] == 0.0


def test_whole_swings_index_each_step_within_its_swing():
    from sb3_gaits.fidelity import whole_swings

    # Commanded: stance, a 4-step swing, stance, a 3-step swing, stance, a swing cut by the end.
    stance = np.array([1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 0, 1, 0, 0], dtype=bool)
    steps, within, length = whole_swings(stance)
    assert steps.tolist() == [2, 3, 4, 5, 8, 9, 10]
    assert within.tolist() == [0, 1, 2, 3, 0, 1, 2]
    assert length.tolist() == [4, 4, 4, 4, 3, 3, 3]
    # A record that starts inside a swing leaves that swing out.
    assert whole_swings(stance[3:])[0].tolist() == [5, 6, 7]
    assert all(a.size == 0 for a in whole_swings(np.zeros(14, dtype=bool)))


def test_swing_halves_take_whole_swings_only():
    from sb3_gaits.fidelity import swing_halves

    # Commanded: stance, a 4-step swing, stance, a 3-step swing, stance, a swing cut by the end.
    stance = np.array([1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 0, 1, 0, 0], dtype=bool)
    contact = np.array([1, 1, 1, 0, 0, 1, 1, 1, 0, 1, 0, 1, 1, 1], dtype=bool)
    first, second = swing_halves(contact, stance)
    # Steps 2, 3 and 8 (the 3-step swing's middle step 9 in neither half); 4, 5 and 10.
    assert first.tolist() == [True, False, False]
    assert second.tolist() == [False, True, False]
    # A record that starts inside a swing leaves that swing out as well.
    assert [h.tolist() for h in swing_halves(contact[3:], stance[3:])] == [[False], [False]]
    for schedule in (np.ones(14, dtype=bool), np.zeros(14, dtype=bool)):
        assert all(h.size == 0 for h in swing_halves(contact, schedule))


@pytest.mark.parametrize(("shift", "loaded_half"), [(3, "first"), (-3, "second")])
def test_a_late_lift_and_an_early_landing_show_in_their_half_of_the_swing(shift, loaded_half):
    # The hop's contact 3 steps behind its schedule (a late lift-off) or ahead of it (an early
    # touchdown): the same agreement, the error in opposite halves of the swing.
    from sb3_gaits.callbacks import _fidelity_scalars

    hop = make_gait("hop")
    info = {"commanded_offset": hop.phase_offset, "commanded_duty": hop.duty_factor()}
    record = synthetic_record(hop, lambda s: s, lambda s: np.where(s, 300.0, 0.0))
    on_schedule = _fidelity_scalars(record, info, "")
    assert on_schedule["swing_contact_first_half"] == on_schedule["swing_contact_second_half"] == 0
    shifted = np.roll(np.asarray(record.expected_stance), shift, axis=0)
    record.contact = [tuple(row) for row in shifted.tolist()]
    m = _fidelity_scalars(record, info, "gait/")
    other = {"first": "second", "second": "first"}[loaded_half]
    assert m[f"gait/swing_contact_{loaded_half}_half"] > 0.3
    assert m[f"gait/swing_contact_{other}_half"] == 0.0
    assert m["gait/contact_agreement"] < 0.9


def test_swing_halves_are_measured_per_foot():
    # A gallop whose left foot lifts late and whose right foot lands early: each foot's error
    # in its own half, where the pooled agreement would not say which foot.
    gallop = make_gait("gallop")
    record = synthetic_record(gallop, lambda s: s, lambda s: np.where(s, 300.0, 0.0))
    stance = np.asarray(record.expected_stance)
    contact = np.stack([np.roll(stance[:, 0], 3), np.roll(stance[:, 1], -3)], axis=1)
    record.contact = [tuple(row) for row in contact.tolist()]
    m = gait_fidelity(record, gallop.phase_offset, gallop.duty_factor())
    assert m["swing_contact_first_half_left"] > 0.3 and m["swing_contact_second_half_left"] == 0
    assert m["swing_contact_second_half_right"] > 0.3 and m["swing_contact_first_half_right"] == 0


def test_contact_strips_draw_the_last_whole_cycles_step_by_step():
    skip = make_gait("skip")

    def contact_of(stance):
        return stance

    # On schedule, but the left foot puts down an extra stance in the middle of a long swing.
    record = synthetic_record(skip, contact_of, lambda s: 300.0 * s, steps=170)
    extra = 92  # steps 92-94: inside the left foot's long swing (0.2-0.6) of whole cycle 2
    record.contact = [
        (True, right) if step in range(extra, extra + 3) else (left, right)
        for step, (left, right) in enumerate(record.contact)
    ]
    cycles = complete_cycles(np.asarray(record.phi))
    assert len(cycles) == 3  # 170 steps of 25 ms hold three whole 1.0 s cycles
    strips = contact_strips(record, cycles=2).splitlines()
    assert len(strips) == 2 * 4  # two cycles, (cmd, got) for each foot
    assert strips[0].startswith("  cycle 2  L cmd  ")
    assert strips[4].startswith("  cycle 3  L cmd  ")
    for line, (cycle, foot, source) in zip(
        strips, [(c, f, s) for c in cycles[1:] for f in (0, 1) for s in ("cmd", "got")], strict=True
    ):
        row = np.asarray(record.expected_stance if source == "cmd" else record.contact)[cycle, foot]
        assert line.split()[-1] == "".join("#" if x else "." for x in row)
    # The extra stance lies in cycle 2 alone, in the left foot's measured strip.
    cmd, got = strips[0].split()[-1], strips[1].split()[-1]
    offset = extra - cycles[1].start
    assert cmd[offset : offset + 3] == "..." and got[offset : offset + 3] == "###"
    assert strips[5].split()[-1] == strips[4].split()[-1]  # cycle 3: the left foot on schedule
    assert contact_strips(record, cycles=10).count("cycle") == 3  # as many as there are
    assert contact_strips(synthetic_record(skip, contact_of, lambda s: s, steps=30)) == ""
    with pytest.raises(ValueError, match="cycles must be a whole number >= 1"):
        contact_strips(record, cycles=0)


def test_true_runs_are_the_start_and_stop_of_each_run():
    from sb3_gaits.fidelity import true_runs

    mask = np.array([1, 1, 0, 0, 1, 0, 1, 1, 1], dtype=bool)
    assert true_runs(mask).tolist() == [[0, 2], [4, 5], [6, 9]]
    assert true_runs(np.zeros(4, dtype=bool)).shape == (0, 2)
