"""The robustness suite: scenarios, their statistics, and runs with a shipped agent."""

import os
from pathlib import Path

import pytest

from sb3_gaits.robustness import (
    PUSH_DIRECTIONS,
    PUSH_IMPULSES,
    SCENARIOS,
    get_scenarios,
    run_robustness,
    wilson_interval,
)

WALK = Path(__file__).resolve().parents[1] / "trained_agents" / "ppo_lstm" / "CassieWalk-v0_1"
needs_model = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)


def test_the_library_covers_every_push_direction_and_size():
    pushes = {s.push for s in SCENARIOS.values() if s.group == "push"}
    assert pushes == {(d, i) for d in PUSH_DIRECTIONS for i in PUSH_IMPULSES}
    assert {s.group for s in SCENARIOS.values()} == {
        "nominal",
        "push",
        "terrain",
        "ground",
        "slope",
        "payload",
    }


def test_the_library_holds_every_named_terrain():
    from sb3_gaits.envs.terrain import TERRAINS

    assert [s.terrain for s in SCENARIOS.values() if s.group == "terrain"] == list(TERRAINS)


def test_an_unknown_scenario_names_the_valid_ones():
    with pytest.raises(
        ValueError, match="unknown scenario 'stairs'; valid scenarios are the groups nominal, push"
    ):
        get_scenarios(["nominal", "stairs"])


def test_a_group_name_stands_for_its_scenarios_in_library_order():
    chosen = get_scenarios(["payload-5kg", "terrain", "nominal"])
    assert chosen[0].name == "nominal" and chosen[-1].name == "payload-5kg"
    assert [s.group for s in chosen[1:-1]] == ["terrain"] * (len(chosen) - 2)


def test_wilson_interval():
    low, high = wilson_interval(10, 10)
    assert low == pytest.approx(0.7225, abs=1e-3) and high == 1.0
    low, high = wilson_interval(5, 10)
    assert low == pytest.approx(0.2366, abs=1e-3) and high == pytest.approx(0.7634, abs=1e-3)


@needs_model
@pytest.mark.slow
def test_every_scenario_runs_with_the_walk_agent_and_repeats_under_a_seed():
    first = run_robustness(WALK, episodes=1, seconds=4.0, speed=0.5)
    assert [r["scenario"] for r in first.rows] == list(SCENARIOS)
    for row in first.rows:
        assert row["episodes"] == 1 and 0.0 <= row["survival"] <= 1.0
        low, high = row["survival_interval"]
        assert 0.0 <= low <= row["survival"] <= high <= 1.0
        if row["group"] == "push" and row["survival"] == 1.0:
            assert row["pushed_episodes"] == 1  # it stood through a push that came
    nominal = first.rows[0]
    assert nominal["survival"] == 1.0 and nominal["contact_agreement"] > 0.8
    again = run_robustness(
        WALK,
        scenarios=["push-left-37Ns", "friction-0.2", "bumps-4cm"],
        episodes=1,
        seconds=4.0,
        speed=0.5,
    )
    by_name = {r["scenario"]: r for r in first.rows}
    for row in again.rows:
        assert row == by_name[row["scenario"]]
    assert set(first.largest_push_survived) == set(PUSH_DIRECTIONS)


@needs_model
@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"episodes": 0}, "episodes must be at least 1"),
        ({"seconds": 2.0}, "seconds must exceed the 3 s before a push"),
        ({"speed": -1.0}, "speed must be a forward speed >= 0"),
        ({"scenarios": ["push-up-9Ns"]}, "unknown scenario 'push-up-9Ns'"),
    ],
)
def test_bad_arguments_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        run_robustness(WALK, **kwargs)


@needs_model
def test_the_command_reports_bad_input_in_one_line(capsys):
    from sb3_gaits.cli import main

    assert main(["robustness", str(WALK), "--scenarios", "stairs"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sb3-gaits robustness: unknown scenario 'stairs'")


@pytest.mark.parametrize(
    "groups, titles",
    [
        (("push", "terrain", "payload"), ["pushes", "terrain, payload"]),
        (("terrain",), ["terrain"]),
        (("push",), ["pushes"]),
    ],
)
def test_the_figure_draws_a_panel_per_kind_of_scenario_it_has(tmp_path, groups, titles):
    from sb3_gaits.robustness import RobustnessResult, robustness_figure, save_robustness_figure

    rows = [
        {
            "scenario": s.name,
            "group": s.group,
            "push_direction": s.push[0] if s.push else None,
            "push_impulse": s.push[1] if s.push else None,
            "survival": 0.5,
            "survival_interval": [0.2, 0.8],
        }
        for s in get_scenarios(list(groups))
    ]
    result = RobustnessResult("agent.zip", 1.0, 2, rows, {})
    assert [axis.get_title() for axis in robustness_figure(result).axes] == titles
    assert save_robustness_figure(result, tmp_path / "robustness.png").stat().st_size > 0
