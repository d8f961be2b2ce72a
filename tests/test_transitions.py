"""Transition measures on synthetic stretches (no simulator)."""

import math

import pytest

from sb3_gaits.transitions import Stretch, Timeline, TransitionResult, gait_diagram_figure


def stretch(source, target, agreement, start=3.0, dt=0.025, fell=False):
    times = [start + dt * (k + 1) for k in range(len(agreement))]
    return Stretch(source, target, start, times, list(agreement), fell)


def test_agreement_counts_from_the_settling_time_on():
    s = stretch("walk", "hop", [0.0] * 39 + [1.0] * 81)  # misses until 1 s after, then right
    assert s.measured_agreement(settle_after=1.0) == pytest.approx(1.0)
    assert s.measured_agreement(settle_after=0.0) == pytest.approx(81 / 120)


def test_settling_time_is_when_one_cycle_first_reaches_the_threshold():
    s = stretch("walk", "hop", [0.5] * 20 + [1.0] * 60)
    # A 24-step cycle reaches 0.85 once 0.5 is at most 7 of its 24 steps: window 13 on.
    assert s.settling_time(0.85, cycle_steps=24) == pytest.approx(0.025 * 14)
    assert math.isnan(stretch("walk", "hop", [0.5] * 60).settling_time(0.85, 24))


def test_table_and_bar():
    result = TransitionResult(
        [
            stretch("walk", "hop", [1.0] * 80),
            stretch("walk", "hop", [0.9] * 80),
            stretch("hop", "run", [0.9] * 80, fell=True),
        ],
        settle_after=1.0,
        threshold=0.85,
        cycle_steps={"hop": 24, "run": 24},
    )
    table = result.table()
    assert table["walk"]["hop"]["count"] == 2
    assert table["walk"]["hop"]["agreement"] == pytest.approx(0.95)
    assert table["hop"]["run"]["falls"] == 1
    assert result.falls() == 1 and not result.met()
    assert "3 transitions, 1 falls" in result.text()
    # The fall is named by its transition and its time after the switch (80 steps: 2.00 s).
    assert "fell: hop -> run, 2.00 s after the switch" in result.text().splitlines()


def test_a_timelines_transitions_carry_the_commands_on_either_side_of_the_switch():
    timeline = Timeline()
    for k in range(80):  # 1 s of walk at 1.2 m/s, then stand (commanded zero) until a fall
        gait, command = ("walk", 1.2) if k < 40 else ("stand", 0.0)
        stance = (k % 24 < 14, (k + 12) % 24 < 14)
        timeline.add(
            0.025 * (k + 1), gait, {"foot_contact": stance, "expected_stance": stance}, command
        )
    timeline.fell = True
    (fall,) = timeline.stretches()
    assert (fall.source_command, fall.target_command) == (1.2, 0.0)
    assert fall.describe_fall() == "walk at 1.20 m/s -> stand at 0.00 m/s, 1.00 s after the switch"


def test_the_gait_diagram_labels_each_gait_and_marks_each_switch():
    timeline = Timeline()
    for k in range(120):  # 1.5 s of walk, then 1.5 s of hop
        gait = "walk" if k < 60 else "hop"
        stance = (k % 24 < 14, (k + 12) % 24 < 14) if gait == "walk" else (k % 24 < 12,) * 2
        info = {"foot_contact": stance, "expected_stance": stance}
        timeline.add(0.025 * (k + 1), gait, info)
    fig = gait_diagram_figure(timeline, "test")
    axis = fig.axes[0]
    assert [t.get_text() for t in axis.texts] == ["walk", "hop"]
    switches = [line.get_xdata()[0] for line in axis.lines]
    assert switches == [pytest.approx(1.5)]
    assert [label.get_text() for label in axis.get_yticklabels()] == ["left foot", "right foot"]
    with pytest.raises(ValueError, match="no steps"):
        gait_diagram_figure(Timeline())


def test_a_timeline_cuts_into_one_stretch_per_switch():
    timeline = Timeline()
    for k, gait in enumerate(["walk"] * 3 + ["hop"] * 2 + ["run"] * 2):
        contact = (True, k % 2 == 0)
        timeline.add(
            0.025 * (k + 1), gait, {"foot_contact": contact, "expected_stance": (True,) * 2}
        )
    timeline.fell = True
    first, second = timeline.stretches()
    assert (first.source, first.target, second.source, second.target) == (
        "walk",
        "hop",
        "hop",
        "run",
    )
    assert first.start == pytest.approx(0.075) and second.start == pytest.approx(0.125)
    assert first.agreement == [0.5, 1.0] and second.agreement == [0.5, 1.0]
    assert not first.fell and second.fell  # the fall ended the last stretch


def test_drawn_sequences_fill_the_episode_without_repeating_a_gait():
    import numpy as np

    from sb3_gaits.transitions import COMMAND_RANGES, draw_sequence

    sequence = draw_sequence(np.random.default_rng(0), 20.0, (3.0, 4.0))
    assert sum(s.seconds for s in sequence) == pytest.approx(20.0)
    assert all(3.0 <= s.seconds <= 4.0 for s in sequence[:-1])
    assert all(a.gait != b.gait for a, b in zip(sequence[:-1], sequence[1:], strict=True))
    assert all(COMMAND_RANGES[s.gait][0] <= s.vx <= COMMAND_RANGES[s.gait][1] for s in sequence)


def test_sequences_drawn_with_visit_counts_fill_every_cell_of_the_table():
    from collections import Counter

    import numpy as np

    from sb3_gaits.envs.multi_gait import MULTI_GAIT_NAMES
    from sb3_gaits.transitions import draw_sequence

    rng, visits, seen = np.random.default_rng(3), Counter(), Counter()
    for _ in range(20):
        sequence = draw_sequence(rng, 20.0, (3.0, 4.0), visits)
        assert all(a.gait != b.gait for a, b in zip(sequence[:-1], sequence[1:], strict=True))
        seen.update((a.gait, b.gait) for a, b in zip(sequence[:-1], sequence[1:], strict=True))
    assert seen == visits  # the counts are of the transitions the sequences hold
    cells = [seen[(a, b)] for a in MULTI_GAIT_NAMES for b in MULTI_GAIT_NAMES if a != b]
    assert min(cells) >= 4 and max(cells) - min(cells) <= 2, cells


def test_a_pair_sequence_is_its_source_then_its_target_to_the_end():
    import numpy as np

    from sb3_gaits.transitions import COMMAND_RANGES, draw_pair_sequence

    source, target = draw_pair_sequence(np.random.default_rng(0), ("run", "stand"), 8.0, (3.0, 4.0))
    assert (source.gait, target.gait) == ("run", "stand")
    assert 3.0 <= source.seconds <= 4.0
    assert source.seconds + target.seconds == pytest.approx(8.0)
    assert COMMAND_RANGES["run"][0] <= source.vx <= COMMAND_RANGES["run"][1]
    assert target.vx == 0.0


@pytest.mark.parametrize("pair", [("walk", "walk"), ("walk", "skip"), ("walk",), ("a", "b", "c")])
def test_a_transition_must_be_two_different_multi_gait_names(pair):
    from sb3_gaits.transitions import check_pairs

    assert check_pairs([("walk", "stand"), ("hop", "run")]) == (("walk", "stand"), ("hop", "run"))
    with pytest.raises(ValueError, match="two different gaits .* of stand, walk, run, hop, gallop"):
        check_pairs([("hop", "run"), pair])
    with pytest.raises(ValueError, match="names no transition"):
        check_pairs([])


def test_a_selection_is_judged_by_the_bars_criteria_and_says_so():
    result = TransitionResult(
        [stretch("walk", "stand", [1.0] * 80)],
        settle_after=1.0,
        threshold=0.85,
        cycle_steps={"stand": 32},
        only=(("walk", "stand"),),
    )
    assert result.met()
    assert result.text().endswith("the bar's criteria on walk -> stand met")
    assert '"only": [\n    [\n      "walk",' in result.to_json()
