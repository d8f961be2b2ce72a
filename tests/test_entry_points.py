"""Tiny runs through every entry point: train (and resume), enjoy, record-video, evaluate."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from conftest import tiny_train_args

from sb3_gaits.cli import main as cli_main
from sb3_gaits.fidelity import circular_mean, touchdown_phases

pytestmark = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    cli_main(
        tiny_train_args(
            "CassieWalk-v0",
            256,
            str(folder),
            "--seed",
            "3",
            "--save-freq",
            "128",
            "-tb",
            str(folder / "tb"),
        )
    )
    run = folder / "ppo_lstm" / "CassieWalk-v0_1"
    return folder, run


def test_train_writes_the_zoo_layout_and_tensorboard(trained):
    folder, run = trained
    assert (run / "CassieWalk-v0.zip").is_file()
    assert (run / "CassieWalk-v0" / "vecnormalize.pkl").is_file()
    assert (run / "CassieWalk-v0" / "args.yml").is_file()
    assert (run / "rl_model_128_steps.zip").is_file()
    assert (run / "rl_model_vecnormalize_128_steps.pkl").is_file()
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = next((folder / "tb").rglob("events.out.tfevents.*"))
    tags = EventAccumulator(str(events)).Reload().Tags()["scalars"]
    for tag in (
        "train/mirror_loss",
        "gait/fall_rate",
        "gait/reward_foot_force_left",
        "gait/contact_agreement",
        "gait/force_in_swing",
        "gait/force_in_stance",
        "gait/pelvis_height",
        "gait/samples_per_second",
        "train/std",
    ):
        assert tag in tags, tags


def test_resume_continues_the_sample_count(trained, tmp_path):
    _, run = trained
    cli_main(
        tiny_train_args(
            "CassieWalk-v0",
            128,
            str(tmp_path),
            "--save-freq",
            "128",
            "-i",
            str(run / "rl_model_128_steps.zip"),
        )
    )
    resumed = tmp_path / "ppo_lstm" / "CassieWalk-v0_1"
    assert (resumed / "rl_model_256_steps.zip").is_file()  # 128 loaded + 128 more
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    model = MirrorRecurrentPPO.load(resumed / "CassieWalk-v0.zip")
    assert model.num_timesteps == 256
    assert model.policy.action_std == pytest.approx(np.exp(-1.0))


def test_resume_from_a_corrupt_checkpoint_says_so(trained, tmp_path):
    _, run = trained
    corrupt = tmp_path / "rl_model_128_steps.zip"
    corrupt.write_bytes((run / "rl_model_128_steps.zip").read_bytes()[:3000])
    with pytest.raises(ValueError, match="cannot resume from"):
        cli_main(tiny_train_args("CassieWalk-v0", 64, str(tmp_path / "logs"), "-i", str(corrupt)))


@pytest.mark.parametrize("vec_env", ["subproc", "actor-workers"])
def test_train_with_gait_kwargs_and_subprocesses(tmp_path, vec_env):
    cli_main(
        tiny_train_args(
            "CassieGait-v0", 128, str(tmp_path), "--env-kwargs", "gait:'skip'", "--vec-env", vec_env
        )
    )
    run = tmp_path / "ppo_lstm" / "CassieGait-v0_1"
    assert (run / "CassieGait-v0.zip").is_file()
    # --env-kwargs added to the conf file's env_kwargs instead of replacing them.
    config = dict(yaml.unsafe_load((run / "CassieGait-v0" / "config.yml").read_text()))
    assert config["env_kwargs"] == {
        "foot_force_scale": 100.0,
        "physics_dt": "520Hz",
        "gait": "skip",
    }
    # Evaluation runs the agent in the env it was trained in: the skip gait, not the default.
    from sb3_gaits.evaluation import evaluate_agent

    result = evaluate_agent(run / "CassieGait-v0.zip", speeds=(0.5,), episodes=1, steps=5)
    assert result.gait.name == "skip" and result.rows[0]["gait"] == "skip"
    # The workers' Monitor files recorded the finished training episodes.
    episodes = [line for f in run.glob("*.monitor.csv") for line in f.read_text().splitlines()[2:]]
    assert episodes


def test_enjoy_replays_the_env_the_model_was_trained_in(trained):
    """rl-zoo's enjoy builds its env from args.yml alone; ours puts the zoo config's and the
    schedule's env kwargs at the model's sample count first, the user's own after them."""
    from sb3_gaits.evaluation import replay_env_kwargs
    from sb3_gaits.zoo import with_replay_env_kwargs

    folder, run = trained
    argv = ["--algo", "ppo_lstm", "--env", "CassieWalk-v0", "-f", str(folder)]
    expected = replay_env_kwargs(run / "CassieWalk-v0.zip", "CassieWalk-v0")
    assert expected["period"] == 0.6 and expected["moving_start_prob"] == 0.0  # the recipe
    out = with_replay_env_kwargs(argv)
    pairs = out[out.index("--env-kwargs") + 1 :]
    assert pairs == [f"{k}:{v!r}" for k, v in expected.items()]
    assert {k: eval(v) for k, v in (p.split(":", 1) for p in pairs)} == expected
    user = with_replay_env_kwargs([*argv, "--env-kwargs", "period:0.8", "--no-render"])
    at = user.index("--env-kwargs")
    assert user[at + 1 : at + 1 + len(pairs)] == pairs and user[-2:] == [
        "period:0.8",
        "--no-render",
    ]
    checkpoint = with_replay_env_kwargs([*argv, "--load-checkpoint", "128"])
    assert checkpoint[checkpoint.index("--env-kwargs") + 1 :] == [
        f"{k}:{v!r}"
        for k, v in replay_env_kwargs(run / "rl_model_128_steps.zip", "CassieWalk-v0").items()
    ]
    missing = [*argv[:-1], str(folder / "nowhere")]
    assert with_replay_env_kwargs(missing) == missing


def test_enjoy_and_stock_enjoy_load_the_agent(trained):
    folder, _ = trained
    cli_main(["enjoy", "--gait", "walk", "-f", str(folder), "-n", "30", "--no-render"])
    env = {**os.environ, "MUJOCO_GL": "egl"}
    subprocess.run(
        [
            sys.executable,
            "-m",
            "rl_zoo3.enjoy",
            "--algo",
            "ppo_lstm",
            "--gym-packages",
            "sb3_gaits",
            "--env",
            "CassieWalk-v0",
            "-f",
            str(folder),
            "-n",
            "30",
            "--no-render",
        ],
        check=True,
        env=env,
        capture_output=True,
        timeout=300,
    )


def test_record_video(trained, tmp_path):
    folder, _ = trained
    cli_main(
        [
            "record-video",
            "--env",
            "CassieWalk-v0",
            "-f",
            str(folder),
            "-n",
            "20",
            "-o",
            str(tmp_path),
        ]
    )
    assert list(Path(tmp_path).rglob("*.mp4"))


def test_record_video_writes_to_the_current_folder_by_default(trained, tmp_path):
    folder, run = trained
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "sb3_gaits",
            "record-video",
            "--env",
            "CassieWalk-v0",
            "-f",
            str(folder),
            "-n",
            "10",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert list((tmp_path / "videos").rglob("*.mp4"))
    assert not (run / "videos").exists()


def test_evaluate_numbers_match_the_recorded_contacts(trained, tmp_path):
    from sb3_gaits.evaluation import evaluate_agent

    _, run = trained
    result = evaluate_agent(run, speeds=[0.5], episodes=2, steps=60)
    row, records = result.rows[0], result.records[0.5]
    assert row["episodes"] == 2 and len(records) == 2
    # Recompute the table's numbers from the per-step records.
    agreement, duty, falls = [], [], []
    for r in records:
        contact, expected = np.array(r.contact), np.array(r.expected_stance)
        agreement.append((contact == expected).mean(axis=0))
        duty.append(contact.mean(axis=0))
        falls.append(r.fell)
    assert row["contact_agreement_left"] == pytest.approx(np.mean(agreement, axis=0)[0])
    assert row["contact_agreement_right"] == pytest.approx(np.mean(agreement, axis=0)[1])
    assert row["duty_factor_left"] == pytest.approx(np.mean(duty, axis=0)[0])
    assert row["fall_rate"] == pytest.approx(np.mean(falls))
    velocity = np.concatenate([np.array(r.velocity)[:, 0] for r in records])
    assert np.isfinite(velocity).all()
    # Episodes from rest start at the neutral pose's height and end above the fall height.
    heights = [np.mean(r.pelvis_height) for r in records]
    assert row["pelvis_height"] == pytest.approx(np.mean(heights)) and 0.55 < heights[0] < 1.1
    assert row["commanded_offset"] == 0.5 and row["commanded_duty"] == pytest.approx(0.6)
    # And through the command line, as JSON, with the figure.
    figure = tmp_path / "fig5.png"
    code = cli_main(
        [
            "evaluate",
            str(run),
            "--speeds",
            "0.5",
            "--episodes",
            "1",
            "--steps",
            "40",
            "--json",
            "--figure",
            str(figure),
            "--gait-figure",
            str(tmp_path / "gait"),
        ]
    )
    assert code == 0 and figure.stat().st_size > 10_000
    # The phase plot and coefficients with the measured profile beside them: a third column.
    import matplotlib.image

    from sb3_gaits.plotting import save_gait_figure
    from sb3_gaits.rewards import GAITS

    wide = matplotlib.image.imread(tmp_path / "gait.png").shape[1]
    assert wide > matplotlib.image.imread(save_gait_figure(GAITS["walk"], tmp_path / "p")).shape[1]


def test_evaluate_mirror_error_of_a_constant_policy(trained, tmp_path, capsys):
    """A policy whose mean is a constant b has mirror error mean((b - M_a(b))^2), and none
    when b is its own mirror image."""
    import shutil

    import gymnasium as gym
    import torch as th

    from sb3_gaits.evaluation import evaluate_agent
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    _, run = trained
    mirror_action = gym.make("CassieWalk-v0").get_wrapper_attr("mirror_action")
    rng = np.random.default_rng(0)
    b = rng.uniform(-0.8, 0.8, size=30).astype(np.float32)
    for bias, expected in ((b, np.mean((b - mirror_action(b)) ** 2)), (b + mirror_action(b), 0)):
        agent = tmp_path / f"{expected:.3f}" / "CassieWalk-v0.zip"
        shutil.copytree(run / "CassieWalk-v0", agent.parent / "CassieWalk-v0")
        model = MirrorRecurrentPPO.load(run / "CassieWalk-v0.zip", device="cpu")
        with th.no_grad():
            model.policy.action_net.weight.zero_()
            model.policy.action_net.bias.copy_(th.as_tensor(bias / 2 if expected == 0 else bias))
        model.save(agent)
        row = evaluate_agent(agent, speeds=[0.5], episodes=1, steps=15, mirror=True).rows[0]
        assert row["mirror_error"] == pytest.approx(expected, abs=1e-6)
    assert expected == 0 and np.mean((b - mirror_action(b)) ** 2) > 0.1
    assert cli_main(["evaluate", str(agent), "--steps", "5", "--episodes", "1", "--mirror"]) == 0
    assert "mirror err" in capsys.readouterr().out
    with pytest.raises(ValueError, match="deterministic"):
        evaluate_agent(agent, mirror=True, deterministic=False)


def test_evaluate_starts_at_rest_even_after_moving_start_training(trained, tmp_path):
    from sb3_gaits.evaluation import evaluate_agent

    _, run = trained
    agent = tmp_path / "CassieWalk-v0.zip"
    shutil.copy(run / "CassieWalk-v0.zip", agent)
    shutil.copytree(run / "CassieWalk-v0", tmp_path / "CassieWalk-v0")
    config = tmp_path / "CassieWalk-v0" / "config.yml"
    saved = dict(yaml.load(config.read_text(), Loader=yaml.UnsafeLoader))
    saved["env_kwargs"] = dict(
        saved.get("env_kwargs") or {}, moving_start_prob=1.0, max_episode_steps=1
    )
    config.write_text(yaml.dump(saved))
    result = evaluate_agent(agent, speeds=[1.0], episodes=3, steps=2)
    # A moving start would give the pelvis U[0, 1] m/s: three starts at rest are no accident.
    assert all(abs(r.velocity[0][0]) < 0.1 for r in result.records[1.0])
    # Training's shorter episodes do not cut the evaluation's short.
    assert all(len(r.velocity) == 2 for r in result.records[1.0])


def test_evaluate_with_the_bar_reports_a_tiny_agent_as_failing(trained, capsys):
    _, run = trained
    code = cli_main(["evaluate", str(run), "--bar", "walk", "--episodes", "1", "--steps", "30"])
    captured = capsys.readouterr()
    out = captured.out
    # A line per speed as it is measured, on stderr (stdout stays the table or JSON).
    assert [line.split(":")[0] for line in captured.err.splitlines() if line.startswith("vx ")] == [
        "vx 0.50",
        "vx 1.00",
        "vx 1.50",
    ]
    # The bar's three speeds were evaluated, and an untrained agent falls.
    assert code == 1 and out.rstrip().endswith("bar NOT met")
    assert "vx 1.50: no falls" in out and "FAIL" in out


def test_evaluate_prints_the_contact_strips_of_each_speeds_first_episode(trained, capsys):
    from sb3_gaits.evaluation import evaluate_agent
    from sb3_gaits.fidelity import contact_strips

    _, run = trained
    record = evaluate_agent(run, speeds=[0.5], episodes=1, steps=60).records[0.5][0]
    args = ["evaluate", str(run), "--speeds", "0.5", "--episodes", "1", "--steps", "60"]
    assert cli_main([*args, "--contacts", "2"]) == 0
    out = capsys.readouterr().out
    assert "vx 0.50, episode 1 (seed 0): commanded stance (cmd) and measured contact" in out
    assert (contact_strips(record, 2) or "no whole cycle") in out
    # With --json the strips go to stderr, so stdout stays JSON.
    assert cli_main([*args, "--contacts", "2", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)[0]["vx"] == 0.5 and "measured contact" in captured.err


def test_evaluate_json_is_strict(trained, capsys):
    _, run = trained
    cli_main(
        ["evaluate", str(run), "--speeds", "0.5", "--episodes", "1", "--steps", "30", "--json"]
    )
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]["gait"] == "walk" and set(rows[0]) >= {
        "fall_rate",
        "vx_error",
        "phase_offset",
        "duty_factor_left",
        "forward_speed",
    }


def test_evaluate_bad_agent(tmp_path, capsys):
    assert cli_main(["evaluate", str(tmp_path / "nope.zip")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_evaluate_corrupt_agent(trained, tmp_path, capsys):
    _, run = trained
    corrupt = tmp_path / "CassieWalk-v0.zip"
    corrupt.write_bytes((run / "CassieWalk-v0.zip").read_bytes()[:5000])
    assert cli_main(["evaluate", str(corrupt)]) == 2
    assert "cannot load agent" in capsys.readouterr().err


def test_phase_offset_of_a_synthetic_walk():
    # Left touches down at phi = 0.1, right half a cycle later: offset 0.5.
    phi = np.arange(400) % 40 / 40
    left = ((phi - 0.1) % 1.0) < 0.6
    right = ((phi - 0.6) % 1.0) < 0.6
    offset = (
        circular_mean(touchdown_phases(phi, right)) - circular_mean(touchdown_phases(phi, left))
    ) % 1.0
    assert offset == pytest.approx(0.5, abs=1e-9)


def test_snapshot_is_resumable(trained, tmp_path):
    import csv

    folder, run = trained
    dest = tmp_path / "snap"
    assert cli_main(["snapshot", str(run), str(dest), "--tensorboard", str(folder / "tb")]) == 0
    assert (dest / "rl_model_256_steps.zip").is_file()
    assert (dest / "rl_model_vecnormalize_256_steps.pkl").is_file()
    assert (dest / "args.yml").is_file() and (dest / "config.yml").is_file()
    rows = list(csv.DictReader((dest / "learning_curve.csv").open()))
    assert rows and rows[0]["samples"] == "50000" and rows[0]["episode_length_mean"]
    assert (dest / "learning_curve.png").stat().st_size > 5_000
    cli_main(
        tiny_train_args(
            "CassieWalk-v0", 128, str(tmp_path / "logs"), "-i", str(dest / "rl_model_256_steps.zip")
        )
    )
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    resumed = MirrorRecurrentPPO.load(tmp_path / "logs/ppo_lstm/CassieWalk-v0_1/CassieWalk-v0.zip")
    assert resumed.num_timesteps == 384


def test_snapshot_of_a_resumed_run_extends_the_curve(trained, tmp_path):
    import csv

    folder, run = trained
    dest = tmp_path / "snap"
    dest.mkdir()
    earlier = [{"samples": s, "episode_length_mean": f"{s / 1e4:.0f}"} for s in (50000, 100000)]
    earlier.append({"samples": 150000, "episode_length_mean": "dropped"})  # after the offset
    with (dest / "learning_curve.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["samples", "episode_length_mean"])
        writer.writeheader()
        writer.writerows(earlier)
    # A run resumed at 100,000 samples names its checkpoints by the total count.
    resumed = tmp_path / "resumed"
    shutil.copytree(run, resumed)
    for name in ("rl_model_{}_steps.zip", "rl_model_vecnormalize_{}_steps.pkl"):
        (resumed / name.format(256)).rename(resumed / name.format(100256))
    (resumed / "rl_model_128_steps.zip").unlink()
    assert cli_main(["snapshot", str(resumed), str(dest), "--offset", "100000"]) == 0
    assert (dest / "rl_model_100256_steps.zip").is_file()
    rows = list(csv.DictReader((dest / "learning_curve.csv").open()))
    assert [r["samples"] for r in rows] == ["50000", "100000", "150000"]
    assert [r["episode_length_mean"] for r in rows[:2]] == ["5", "10"]
    # The resumed run's 256 samples fall into the bin after the offset.
    assert rows[2]["episode_length_mean"] not in ("", "dropped")


def test_snapshot_without_checkpoint(tmp_path, capsys):
    assert cli_main(["snapshot", str(tmp_path), str(tmp_path / "d")]) == 2
    assert "no rl_model" in capsys.readouterr().err


def test_ship_refuses_an_agent_below_the_bar_and_forced_writes_the_layout(
    trained, tmp_path, capsys
):
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO
    from sb3_gaits.schedule import Schedule

    _, trained_run = trained
    # Trained with episodes that start moving: the shipped agent replays from rest.
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    args_path = run / "CassieWalk-v0" / "args.yml"
    args = yaml.load(args_path.read_text(), Loader=yaml.UnsafeLoader)
    args["env_kwargs"] = {"moving_start_prob": 0.5, "physics_dt": "1kHz", "max_episode_steps": 9}
    args_path.write_text(yaml.dump(args))
    checkpoint = run / "rl_model_256_steps.zip"
    dest, docs = tmp_path / "agents", tmp_path / "docs"
    common = ["--dest", str(dest), "--docs", str(docs), "--episodes", "1", "--steps", "30"]
    assert cli_main(["ship", str(checkpoint), "--gait", "hop", *common]) == 2
    assert "trained on CassieWalk-v0: ship it as that env's gait" in capsys.readouterr().err
    assert cli_main(["ship", str(checkpoint), "--gait", "walk", *common]) == 2
    assert not dest.exists() and not docs.exists()  # nothing written below the bar
    assert cli_main(["ship", str(checkpoint), "--gait", "walk", "--force", *common]) == 0
    agent = dest / "ppo_lstm" / "CassieWalk-v0_1" / "CassieWalk-v0.zip"
    meta = agent.parent / "CassieWalk-v0"
    assert (meta / "vecnormalize.pkl").is_file() and (meta / "config.yml").is_file()
    shipped_args = yaml.load((meta / "args.yml").read_text(), Loader=yaml.UnsafeLoader)
    # What rl-zoo's enjoy builds the env from: config.yml's env_kwargs, args.yml's, the
    # schedule's stage at the checkpoint's 256 samples, from rest.
    config = dict(yaml.load((meta / "config.yml").read_text(), Loader=yaml.UnsafeLoader))
    stage = Schedule.from_config(config["schedule"]).values_at(256, {}, {})[0]
    assert shipped_args["env_kwargs"] == {
        **config["env_kwargs"],
        "physics_dt": "1kHz",
        **stage,
        "moving_start_prob": 0.0,
    }
    assert shipped_args["env"] == "CassieWalk-v0"
    assert agent.stat().st_size < 0.8 * checkpoint.stat().st_size  # no optimizer state
    loaded = MirrorRecurrentPPO.load(agent)
    original = MirrorRecurrentPPO.load(checkpoint)
    for a, b in zip(loaded.policy.parameters(), original.policy.parameters(), strict=True):
        assert th_equal(a, b)
    report = (docs / "walk" / "evaluation.txt").read_text()
    assert "bar NOT met" in report
    for name in ("fig5.png", "gait_and_force.png", "walk.gif", "evaluation.json"):
        assert (docs / "walk" / name).stat().st_size > 100
    # Stock rl-zoo finds it in the trained-agents layout.
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "rl_zoo3.enjoy",
            "--algo",
            "ppo_lstm",
            "--env",
            "CassieWalk-v0",
            "--gym-packages",
            "sb3_gaits",
            "-f",
            str(dest),
            "-n",
            "20",
            "--no-render",
        ],
        env={**os.environ, "MUJOCO_GL": "egl"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]


class _MetByTheFirstSetOnly:
    """A bar that the first episode set it judges meets and no later one does."""

    speeds = (0.5,)

    def __init__(self):
        self.judged = []

    def check(self, rows):
        self.judged.append(rows)
        return [("vx 0.50: first set", len(self.judged) == 1, "-")]


def test_ship_holds_the_agent_to_its_bar_on_held_out_episodes(
    trained, tmp_path, capsys, monkeypatch
):
    import sb3_gaits.shipping

    _, run = trained
    checkpoint = str(run / "rl_model_256_steps.zip")
    dest, docs = tmp_path / "agents", tmp_path / "docs"
    common = ["--gait", "walk", "--dest", str(dest), "--docs", str(docs), "--steps", "30"]
    # Held-out episodes that share seeds with the bar's, or with each other's, are refused
    # before anything runs.
    assert cli_main(["ship", checkpoint, *common, "--held-out-seeds", "1"]) == 2
    assert "held-out seed 1 shares episodes with the bar's episodes" in capsys.readouterr().err
    assert cli_main(["ship", checkpoint, *common, "--held-out-seeds", "-7"]) == 2
    assert "held-out seed -7 is negative" in capsys.readouterr().err
    held_out = ["--held-out-seeds", "10", "14"]
    assert cli_main(["ship", checkpoint, *common, "--episodes", "5", *held_out]) == 2
    err = capsys.readouterr().err
    assert "held-out seed 14 shares episodes with the held-out episodes from seed 10" in err
    bar = _MetByTheFirstSetOnly()
    monkeypatch.setattr(sb3_gaits.shipping, "get_bar", lambda gait: bar)
    common += ["--episodes", "1", "--held-out-seeds", "1000"]
    assert cli_main(["ship", checkpoint, *common]) == 2
    assert "held-out episodes, seeds from 1000:" in capsys.readouterr().err
    assert not dest.exists() and not docs.exists()  # met on the bar's episodes alone
    first, second = bar.judged
    assert first[0]["vx_error"] != second[0]["vx_error"]  # other episodes, not the same again
    bar.judged.clear()
    assert cli_main(["ship", checkpoint, *common, "--force"]) == 0
    evaluation = json.loads((docs / "walk" / "evaluation.json").read_text())
    assert (evaluation["seed"], evaluation["bar_met"]) == (0, True)
    assert [(h["seed"], h["bar_met"]) for h in evaluation["held_out"]] == [(1000, False)]
    assert evaluation["held_out"][0]["rows"][0]["vx_error"] == second[0]["vx_error"]
    assert "held-out episodes, seeds from 1000:" in (docs / "walk" / "evaluation.txt").read_text()


@pytest.fixture(scope="module")
def trained_multi(tmp_path_factory):
    """A seconds-long multi-gait run whose files say it trained under the 7.0M stage's
    multi-gait draws (kwargs that the single-gait envs do not take)."""
    folder = tmp_path_factory.mktemp("multi_logs")
    cli_main(
        tiny_train_args("CassieMultiGait-v0", 256, str(folder), "--seed", "1", "--save-freq", "128")
    )
    run = folder / "ppo_lstm" / "CassieMultiGait-v0_1"
    args_path = run / "CassieMultiGait-v0" / "args.yml"
    args = yaml.load(args_path.read_text(), Loader=yaml.UnsafeLoader)
    args["env_kwargs"] = {"multi_gait_kwargs": {"offset_probs": [0.45, 0.35, 0.2]}}
    args_path.write_text(yaml.dump(args))
    return run / "rl_model_256_steps.zip"


SHIP_QUICKLY = ["--episodes", "1", "--steps", "30", "--transition-episodes", "1"]


def test_ship_multi_writes_every_gaits_evidence_and_only_the_bars_met(trained_multi, tmp_path):
    from sb3_gaits.envs.multi_gait import MULTI_GAIT_NAMES

    dest, docs = tmp_path / "agents", tmp_path / "docs"
    common = [str(trained_multi), "--gait", "multi", "--dest", str(dest), "--docs", str(docs)]
    assert cli_main(["ship", *common, *SHIP_QUICKLY]) == 2
    assert not dest.exists() and not docs.exists()  # nothing written below the bars
    assert cli_main(["ship", *common, *SHIP_QUICKLY, "--force"]) == 0
    agent = dest / "ppo_lstm" / "CassieMultiGait-v0_1" / "CassieMultiGait-v0.zip"
    assert agent.is_file()
    evidence = docs / "multi-gait"
    evaluation = json.loads((evidence / "evaluation.json").read_text())
    assert sorted(evaluation) == sorted(MULTI_GAIT_NAMES)
    assert {g: e["bar_met"] for g, e in evaluation.items()} == dict.fromkeys(
        MULTI_GAIT_NAMES, False
    )
    assert "## gallop" in (evidence / "evaluation.txt").read_text()
    transitions = json.loads((evidence / "transitions.json").read_text())
    assert transitions["bar_met"] is False
    names = [f"fig5_{g}.png" for g in MULTI_GAIT_NAMES]
    names += [f"gait_and_force_{g}.png" for g in MULTI_GAIT_NAMES]
    names += ["multi-gait.gif", "gait_diagram.png"]
    for name in names:
        assert (evidence / name).stat().st_size > 1000, name
    # No single-gait agent for a gait whose bar was missed, forced or not.
    assert sorted(p.name for p in (dest / "ppo_lstm").iterdir()) == ["CassieMultiGait-v0_1"]


def test_a_multi_gait_checkpoint_ships_one_gait_as_its_single_gait_agent(
    trained_multi, tmp_path, capsys
):
    from sb3_gaits.evaluation import evaluate_agent, training_env_kwargs

    dest, docs = tmp_path / "agents", tmp_path / "docs"
    common = ["--dest", str(dest), "--docs", str(docs), *SHIP_QUICKLY]
    assert cli_main(["ship", str(trained_multi), "--gait", "stand", *common]) == 2
    assert "the multi-gait agent serves standing" in capsys.readouterr().err
    assert cli_main(["ship", str(trained_multi), "--gait", "run", "--force", *common]) == 0
    agent = dest / "ppo_lstm" / "CassieRun-v0_1" / "CassieRun-v0.zip"
    meta = agent.parent / "CassieRun-v0"
    shipped_args = yaml.load((meta / "args.yml").read_text(), Loader=yaml.UnsafeLoader)
    config = dict(yaml.load((meta / "config.yml").read_text(), Loader=yaml.UnsafeLoader))
    assert shipped_args["env"] == "CassieRun-v0"
    assert "multi_gait_kwargs" not in shipped_args["env_kwargs"]
    assert "schedule" not in config and config["trained_on"] == "CassieMultiGait-v0"
    assert training_env_kwargs(agent, "CassieRun-v0") == shipped_args["env_kwargs"]
    # The run agent in CassieRun-v0 does step for step what the checkpoint does in the
    # multi-gait env with the gait fixed to run.
    speeds = dict(speeds=(1.5,), episodes=1, steps=40)
    shipped = evaluate_agent(agent, **speeds).rows
    multi = evaluate_agent(trained_multi, env_id="CassieMultiGait-v0", gait="run", **speeds).rows
    np.testing.assert_equal(shipped[0], {**multi[0], "gait": shipped[0]["gait"]})  # NaN == NaN
    assert (docs / "run" / "run.gif").stat().st_size > 1000
    out = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.enjoy", "--algo", "ppo_lstm", "--env", "CassieRun-v0"]
        + ["--gym-packages", "sb3_gaits", "-f", str(dest), "-n", "20", "--no-render"],
        env={**os.environ, "MUJOCO_GL": "egl"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]


def th_equal(a, b) -> bool:
    import torch as th

    return bool(th.equal(a.detach(), b.detach()))


def test_a_minibatch_of_one_valid_step_does_not_turn_the_policy_nan(tmp_path):
    # Seed 1 of the tiny configuration meets a minibatch with a single valid step at 25,856
    # samples; normalizing its advantages by the std of one value made every parameter NaN.
    args = tiny_train_args("CassieWalk-v0", 26_500, tmp_path, "--seed", "1", "--eval-freq", "-1")
    assert cli_main(args) == 0
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    model = MirrorRecurrentPPO.load(tmp_path / "ppo_lstm/CassieWalk-v0_1/CassieWalk-v0.zip")
    assert all(np.isfinite(p.detach().numpy()).all() for p in model.policy.parameters())


def test_learning_curve_ends_at_the_snapshot_checkpoint(tmp_path):
    from sb3_gaits.snapshot import learning_curve

    # Four episodes of 30,000 samples; training stopped (and resumes) at 60,000.
    lines = ['#{"t_start": 0}', "r,l,t", *(f"{r},30000,{r}" for r in (1, 2, 3, 4))]
    (tmp_path / "0.monitor.csv").write_text("\n".join(lines) + "\n")
    full = learning_curve(tmp_path, None)
    assert [row["samples"] for row in full] == [50000, 100000, 150000]
    kept = learning_curve(tmp_path, None, until=60000)
    assert [row["samples"] for row in kept] == [50000, 100000]
    assert kept[1]["episode_reward_mean"] == 2.0  # the episode at 90,000 samples is left out


def test_a_resumed_runs_tensorboard_file_supersedes_the_abandoned_span(tmp_path):
    """Two processes logged into one folder: the first ran to 100k, the run resumed at 60k."""
    from torch.utils.tensorboard import SummaryWriter

    from sb3_gaits.snapshot import tensorboard_scalars

    # The resumed process's file sorts first by name: the order must come from the wall times.
    for suffix, value, steps, start in (
        ("b", 1.0, range(10_000, 110_000, 10_000), 1000.0),
        ("a", 2.0, range(70_000, 130_000, 10_000), 5000.0),
    ):
        writer = SummaryWriter(str(tmp_path), filename_suffix=suffix)
        for i, step in enumerate(steps):
            writer.add_scalar("gait/contact_agreement", value, step, walltime=start + i)
            writer.add_scalar("gait/not_a_curve_tag", value, step, walltime=start + i)
        writer.close()
    (values,) = tensorboard_scalars(tmp_path).values()
    assert sorted(values) == [(s, 1.0) for s in range(10_000, 70_000, 10_000)] + [
        (s, 2.0) for s in range(70_000, 130_000, 10_000)
    ]


def _normalized_reset(env_id: str, stats: Path):
    """The first observation of ``env_id`` under frozen ``stats``, and the env's layout."""
    from sb3_gaits.evaluation import make_eval_env

    venv = make_eval_env(env_id, {}, stats)
    venv.seed(0)
    obs = venv.reset()[0]
    layout = venv.venv.envs[0].get_wrapper_attr("observation_layout")
    venv.close()
    return obs, layout


def test_warm_start_moves_a_walk_checkpoint_to_hop(trained, tmp_path):
    import torch

    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    _, run = trained
    source = run / "rl_model_256_steps.zip"
    dest = tmp_path / "hop"
    assert cli_main(["warm-start", str(source), str(dest), "--gait", "hop"]) == 0
    new = dest / "rl_model_0_steps.zip"
    walk, layout = _normalized_reset("CassieWalk-v0", run / "rl_model_vecnormalize_256_steps.pkl")
    hop, _ = _normalized_reset("CassieHop-v0", dest / "rl_model_vecnormalize_0_steps.pkl")
    # Hop's ratios (0.5, 0.5) reach the policy as walk's (0.4, 0.6) did under the old statistics.
    np.testing.assert_allclose(hop[layout["ratios"]], walk[layout["ratios"]], atol=1e-4)
    unshifted, _ = _normalized_reset("CassieHop-v0", run / "rl_model_vecnormalize_256_steps.pkl")
    assert np.abs(unshifted[layout["ratios"]] - walk[layout["ratios"]]).max() > 0.05
    # Same weights, sample count back to 0, and hop training resumes from it counting from 0.
    model, original = MirrorRecurrentPPO.load(new), MirrorRecurrentPPO.load(source)
    assert model.num_timesteps == 0 and original.num_timesteps == 256
    for name, tensor in original.policy.state_dict().items():
        assert torch.equal(model.policy.state_dict()[name], tensor), name
    logs = tmp_path / "logs"
    cli_main(tiny_train_args("CassieHop-v0", 128, str(logs), "--save-freq", "128", "-i", str(new)))
    assert (logs / "ppo_lstm" / "CassieHop-v0_1" / "rl_model_128_steps.zip").is_file()


def _first_value(model, normalized_obs) -> float:
    """The critic's value of an episode's first observation."""
    import torch

    lstm = model.policy.lstm_critic
    zeros = torch.zeros(lstm.num_layers, 1, lstm.hidden_size)
    with torch.no_grad():
        obs = torch.as_tensor(normalized_obs, dtype=torch.float32)
        return model.policy.predict_values(obs, (zeros, zeros), torch.ones(1)).item()


def test_warm_start_widens_a_walk_checkpoint_to_skip(trained, tmp_path):
    """Skip observes 4 phase ratios per foot (47 entries) against walk's 2 (43): the new
    ratio inputs start at zero weight, so on the same robot states and clocks the skip policy
    acts, and values, exactly as the walk did; its optimizer state is mapped column by column."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    _, run = trained
    source = run / "rl_model_256_steps.zip"
    dest = tmp_path / "skip"
    assert cli_main(["warm-start", str(source), str(dest), "--gait", "skip"]) == 0
    walk_model = MirrorRecurrentPPO.load(source)
    skip_model = MirrorRecurrentPPO.load(dest / "rl_model_0_steps.zip")
    assert skip_model.observation_space.shape == (47,) and skip_model.num_timesteps == 0
    walk_env = gym.make("CassieWalk-v0", dynamics_randomization=False)
    skip_env = gym.make("CassieSkip-v0", dynamics_randomization=False)
    walk_layout = walk_env.get_wrapper_attr("observation_layout")
    skip_layout = skip_env.get_wrapper_attr("observation_layout")
    holder = DummyVecEnv([lambda: gym.make("CassieWalk-v0")])
    walk_stats = VecNormalize.load(str(run / "rl_model_vecnormalize_256_steps.pkl"), holder)
    skip_holder = DummyVecEnv([lambda: gym.make("CassieSkip-v0")])
    skip_stats = VecNormalize.load(str(dest / "rl_model_vecnormalize_0_steps.pkl"), skip_holder)
    skip_ratios = skip_env.get_wrapper_attr("gait").ratios.ravel()
    np.testing.assert_allclose(skip_stats.obs_rms.mean[skip_layout["ratios"]], skip_ratios)
    for name in ("pelvis_orientation", "motor_position", "command", "clock"):
        np.testing.assert_array_equal(
            skip_stats.obs_rms.var[skip_layout[name]], walk_stats.obs_rms.var[walk_layout[name]]
        )
    # The first observations share the robot block and the clocks (offsets 0 and 0.5 both).
    walk_obs, _ = walk_env.reset(seed=2)
    skip_obs, _ = skip_env.reset(seed=2)
    shared = slice(0, walk_layout["ratios"].start)
    np.testing.assert_array_equal(walk_obs[shared], skip_obs[shared])
    np.testing.assert_array_equal(walk_obs[walk_layout["clock"]], skip_obs[skip_layout["clock"]])
    walk_state = skip_state = None
    start = np.ones(1, dtype=bool)
    for _ in range(15):  # the walk's states, each also seen as a skip observation
        skip_obs = np.concatenate([walk_obs[shared], skip_ratios, walk_obs[walk_layout["clock"]]])
        walk_norm = walk_stats.normalize_obs(walk_obs[None])
        skip_norm = skip_stats.normalize_obs(skip_obs[None].astype(np.float32))
        walk_action, walk_state = walk_model.predict(walk_norm, walk_state, start, True)
        skip_action, skip_state = skip_model.predict(skip_norm, skip_state, start, True)
        np.testing.assert_allclose(skip_action, walk_action, atol=5e-5)
        if start[0]:  # and the critic values the first state alike
            values = [
                _first_value(m, o) for m, o in ((walk_model, walk_norm), (skip_model, skip_norm))
            ]
            assert values[0] == pytest.approx(values[1], abs=1e-4)
        walk_obs, _, terminated, truncated, _ = walk_env.step(walk_action[0])
        start = np.zeros(1, dtype=bool)
        assert not (terminated or truncated)
    # Adam's moments: the shared columns kept, the new ratio columns zero.
    for lstm in ("lstm_actor", "lstm_critic"):
        old = getattr(walk_model.policy, lstm).weight_ih_l0
        new = getattr(skip_model.policy, lstm).weight_ih_l0
        assert torch.equal(new[:, skip_layout["ratios"]], torch.zeros_like(new[:, :8]))
        old_state = walk_model.policy.optimizer.state[old]
        new_state = skip_model.policy.optimizer.state[new]
        for moment in ("exp_avg", "exp_avg_sq"):
            assert torch.equal(new_state[moment][:, shared], old_state[moment][:, shared])
            assert not new_state[moment][:, skip_layout["ratios"]].any()
    # And skip training goes on from it.
    logs = tmp_path / "logs"
    new_ckpt = dest / "rl_model_0_steps.zip"
    cli_main(
        tiny_train_args("CassieSkip-v0", 128, str(logs), "--save-freq", "128", "-i", str(new_ckpt))
    )
    assert (logs / "ppo_lstm" / "CassieSkip-v0_1" / "rl_model_128_steps.zip").is_file()


def test_warm_start_takes_a_shipped_agent(tmp_path):
    """A shipped agent keeps its statistics in ``<env id>/vecnormalize.pkl``, not beside it."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from sb3_gaits.run_folder import TRAINED_AGENTS, trained_agent_model

    walk = trained_agent_model("CassieWalk-v0", TRAINED_AGENTS)
    assert cli_main(["warm-start", str(walk), str(tmp_path), "--gait", "skip"]) == 0
    holder = DummyVecEnv([lambda: gym.make("CassieSkip-v0")])
    stats = VecNormalize.load(str(tmp_path / "rl_model_vecnormalize_0_steps.pkl"), holder)
    shipped = VecNormalize.load(
        str(walk.parent / "CassieWalk-v0" / "vecnormalize.pkl"),
        DummyVecEnv([lambda: gym.make("CassieWalk-v0")]),
    )
    np.testing.assert_array_equal(stats.obs_rms.mean[:37], shipped.obs_rms.mean[:37])


def test_warm_start_refuses_what_it_cannot_move(trained, tmp_path, capsys):
    from sb3_gaits.warm_start import warm_start

    _, run = trained
    source = run / "rl_model_256_steps.zip"
    assert cli_main(["warm-start", str(source), str(tmp_path), "--gait", "hopp"]) == 2
    assert "unknown gait 'hopp'" in capsys.readouterr().err
    lone = tmp_path / "lone" / "rl_model_256_steps.zip"
    lone.parent.mkdir()
    shutil.copy(source, lone)
    assert cli_main(["warm-start", str(lone), str(tmp_path), "--gait", "hop"]) == 2
    assert "rl_model_vecnormalize_256_steps.pkl does not exist" in capsys.readouterr().err
    multi = tmp_path / "multi"
    warm_start(source, "CassieMultiGait-v0", multi)
    with pytest.raises(ValueError, match="a multi-gait checkpoint goes on training with -i"):
        warm_start(
            multi / "rl_model_0_steps.zip", "CassieHop-v0", tmp_path / "back", "CassieMultiGait-v0"
        )
    assert not (tmp_path / "back").exists()


def test_warm_start_to_multi_gait_acts_as_the_walk_did(trained, tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from sb3_gaits.envs.multi_gait import MultiGaitWrapper
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    _, run = trained
    env = gym.make("CassieWalk-v0", dynamics_randomization=False)
    layout = env.get_wrapper_attr("observation_layout")
    ratios = layout["ratios"]
    holder = DummyVecEnv([lambda: gym.make("CassieWalk-v0")])
    # A long walk run's statistics: the ratio means a hair off the constants, the variances
    # ~1e-8, so the walk's ratios reach the policy as about +-1 (the shipped walk: +-0.9).
    source = tmp_path / "walk" / "rl_model_256_steps.zip"
    source.parent.mkdir()
    shutil.copy(run / "rl_model_256_steps.zip", source)
    walk_stats = VecNormalize.load(str(run / "rl_model_vecnormalize_256_steps.pkl"), holder)
    walk_stats.obs_rms.mean[ratios] = [0.4002, 0.5997, 0.4002, 0.5997]
    walk_stats.obs_rms.var[ratios] = 5e-8
    walk_stats.save(str(tmp_path / "walk" / "rl_model_vecnormalize_256_steps.pkl"))
    dest = tmp_path / "multi"
    assert (
        cli_main(
            ["warm-start", str(source), str(dest), "--gait", "multi", "--from-env", "CassieWalk-v0"]
        )
        == 0
    )
    walk_model = MirrorRecurrentPPO.load(source)
    multi_model = MirrorRecurrentPPO.load(dest / "rl_model_0_steps.zip")
    multi_stats = VecNormalize.load(str(dest / "rl_model_vecnormalize_0_steps.pkl"), holder)
    assert np.abs(walk_stats.normalize_obs(env.reset(seed=0)[0])[ratios]).min() > 0.5
    # The ratio statistics follow the multi-gait draws, not the walk's constants.
    sampler = MultiGaitWrapper(env.unwrapped)
    draws = np.stack(
        [sampler.sample_gait(np.random.default_rng(k)).ratios.ravel() for k in range(2000)]
    )
    np.testing.assert_allclose(multi_stats.obs_rms.mean[ratios], draws.mean(0), atol=0.01)
    np.testing.assert_allclose(multi_stats.obs_rms.var[ratios], draws.var(0), rtol=0.1)
    # On the walk gait, step by step from the same states, the same actions.
    obs, _ = env.reset(seed=4)
    walk_state = multi_state = None
    start = np.ones(1, dtype=bool)
    for _ in range(20):
        raw = obs[None]
        walk_action, walk_state = walk_model.predict(
            walk_stats.normalize_obs(raw), walk_state, start, deterministic=True
        )
        multi_action, multi_state = multi_model.predict(
            multi_stats.normalize_obs(raw), multi_state, start, deterministic=True
        )
        np.testing.assert_allclose(multi_action, walk_action, atol=1e-5)
        obs, _, terminated, truncated, _ = env.step(walk_action[0])
        start = np.zeros(1, dtype=bool)
        assert not (terminated or truncated)  # half a second of the barely trained policy
    # Only the ratio inputs changed, and those are zero.
    for name in ("lstm_actor.weight_ih_l0", "lstm_critic.weight_ih_l0"):
        weight = multi_model.policy.state_dict()[name]
        assert weight[:, ratios].abs().max() == 0.0
        assert weight[:, ratios.stop :].equal(
            walk_model.policy.state_dict()[name][:, ratios.stop :]
        )


def test_rescale_targets_keeps_the_commanded_targets(trained, tmp_path):

    from sb3_gaits.envs.cassie import TARGET_SCALE
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    _, run = trained
    source = run / "rl_model_256_steps.zip"
    dest = tmp_path / "wide_knee"
    leg_scale = (0.4, 0.4, 1.0, 1.5, 1.0)
    argv = ["rescale-targets", str(source), str(dest), "--target-scale", *map(str, leg_scale)]
    assert cli_main(argv) == 0
    new_path = dest / "rl_model_256_steps.zip"
    assert (dest / "rl_model_vecnormalize_256_steps.pkl").is_file()
    old, new = MirrorRecurrentPPO.load(source), MirrorRecurrentPPO.load(new_path)
    assert new.num_timesteps == old.num_timesteps == 256
    # The same mean targets and target noise in rad, under each one's own scale.
    new_scale = np.tile(leg_scale, 2)
    obs = np.random.default_rng(0).normal(size=(20, *old.observation_space.shape))
    old_mean, _ = old.predict(obs.astype(np.float32), deterministic=True)
    new_mean, _ = new.predict(obs.astype(np.float32), deterministic=True)
    assert np.abs(old_mean[:, :10]).max() < 1  # nothing clipped, so all of it must agree
    np.testing.assert_allclose(
        new_mean[:, :10] * new_scale, old_mean[:, :10] * TARGET_SCALE, atol=1e-6
    )
    np.testing.assert_allclose(new_mean[:, 10:], old_mean[:, 10:], atol=1e-6)
    old_std, new_std = (m.policy.log_std.detach().exp().numpy() for m in (old, new))
    np.testing.assert_allclose(new_std[:10] * new_scale, old_std[:10] * TARGET_SCALE, rtol=1e-6)
    # Adam's first moment of the knee rows is divided by old / new scale = 2 / 3.
    old_avg, new_avg = (
        m.policy.optimizer.state[m.policy.action_net.bias]["exp_avg"].numpy() for m in (old, new)
    )
    np.testing.assert_allclose(new_avg[[3, 8]], old_avg[[3, 8]] * 1.5, rtol=1e-6)
    # Training goes on from it under the new scale, counting on from 256.
    logs = tmp_path / "logs"
    kwargs = f"target_scale:{leg_scale!r}".replace(" ", "")
    cli_main(
        tiny_train_args(
            "CassieWalk-v0",
            128,
            str(logs),
            "--save-freq",
            "128",
            "-i",
            str(new_path),
            "--env-kwargs",
            kwargs,
        )
    )
    assert (logs / "ppo_lstm" / "CassieWalk-v0_1" / "rl_model_384_steps.zip").is_file()


def test_rescale_targets_refuses_bad_input(trained, tmp_path, capsys):
    from sb3_gaits.warm_start import rescale_targets

    _, run = trained
    source = run / "rl_model_256_steps.zip"
    scale = ["0.4", "0.4", "1", "-1", "1"]
    assert cli_main(["rescale-targets", str(source), str(tmp_path), "--target-scale", *scale]) == 2
    assert "target_scale must be 5 finite positive ranges" in capsys.readouterr().err
    with pytest.raises(ValueError, match="own folder"):
        rescale_targets(source, run, (0.4, 0.4, 1.0, 1.5, 1.0))
    lone = tmp_path / "lone" / "rl_model_256_steps.zip"
    lone.parent.mkdir()
    shutil.copy(source, lone)
    with pytest.raises(ValueError, match="rl_model_vecnormalize_256_steps.pkl does not exist"):
        rescale_targets(lone, tmp_path / "out", (0.4, 0.4, 1.0, 1.5, 1.0))
    assert not (tmp_path / "out").exists()


def test_transitions_command_measures_every_switch(trained, capsys, tmp_path):
    _, run = trained
    code = cli_main(
        [
            "transitions",
            str(run / "rl_model_256_steps.zip"),
            "--episodes",
            "2",
            "--seconds",
            "1.5",
            "--switch-every",
            "0.3",
            "0.4",
            "--json",
            "--diagram",
            str(tmp_path / "diagram.png"),
        ]
    )
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert (tmp_path / "diagram.png").stat().st_size > 1000
    assert code == (0 if out["bar_met"] else 1)
    assert "episode 2/2" in captured.err
    assert captured.err.count("s after the switch") == out["falls"]  # each fall is located
    assert out["transitions"] >= 2
    cells = [cell for row in out["table"].values() for cell in row.values()]
    assert sum(c["count"] for c in cells) == out["transitions"]
    assert all(source != target for source, row in out["table"].items() for target in row)
    assert cli_main(["transitions", str(run), "--episodes", "0"]) == 2
    assert "episodes must be >= 1" in capsys.readouterr().err
    only = ["--only", "walk:stand", "--only", "hop:run", "--json"]
    args = ["--episodes", "2", "--seconds", "1.0", "--switch-every", "0.3", "0.4"]
    cli_main(["transitions", str(run / "rl_model_256_steps.zip"), *args, *only])
    out = json.loads(capsys.readouterr().out)
    assert out["only"] == [["walk", "stand"], ["hop", "run"]]
    measured = {(source, target) for source, row in out["table"].items() for target in row}
    assert measured <= {("walk", "stand"), ("hop", "run")}  # the episodes hold these alone
    assert cli_main(["transitions", str(run), "--only", "walk:stand", "--seconds", "3"]) == 2
    assert "seconds (3) must exceed switch_every's high (4)" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "--gait", "skipping"], "unknown gait 'skipping'; valid gaits are gallop, hop"),
        (["enjoy", "--gait", "skipping"], "unknown gait 'skipping'"),
        (["transitions", "a.zip", "--only", "walk:skip"], "'walk:skip': a transition is two"),
        (["train", "--env", "CassieFoo-v0"], "unknown env 'CassieFoo-v0'; the sb3-gaits envs"),
        (["enjoy", "--env", "CassieFoo-v0"], "unknown env 'CassieFoo-v0'"),
        (["train", "--gait", "hop", "-i", "nope/rl_model_5_steps.zip"], "no such checkpoint"),
        (["train", "--gait", "walk", "--envs-per-actor", "two"], "takes a whole number"),
        (
            ["enjoy", "--gait", "gallop", "--no-render"],
            "no trained ppo_lstm agent for CassieGallop-v0 in ",
        ),
        (
            ["record-video", "--gait", "run", "-n", "10"],
            "python -m sb3_gaits.train --gait run",
        ),
        (
            ["train", "--gait", "walk", "-n", "64", "--env-kwargs", "gaitt:'skip'"],
            "unexpected keyword argument 'gaitt'",
        ),
    ],
)
def test_user_mistakes_are_one_line_and_exit_2(argv, message):
    done = subprocess.run(
        [sys.executable, "-m", "sb3_gaits", *argv], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2, done.stderr[-2000:]
    assert message in done.stderr and "Traceback" not in done.stderr + done.stdout
    if "no trained" in message:
        from sb3_gaits.zoo import ALGO, TRAINED_AGENTS

        shipped = sorted(
            p.parent.name.rsplit("_", 1)[0] for p in TRAINED_AGENTS.glob(f"{ALGO}/*_1/*.zip")
        )
        assert ", ".join(shipped) in done.stderr  # the agents that ship, named


@pytest.mark.parametrize("command", ["train", "enjoy", "record-video"])
def test_help_shows_the_package_flags_before_rl_zoos(command):
    done = subprocess.run(
        [sys.executable, "-m", "sb3_gaits", command, "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    ours, _, zoo = done.stdout.partition("rl-zoo3's own options follow.")
    assert "--gait NAME" in ours and "--algo ppo_lstm" in ours
    assert "usage:" in zoo and "usage:" not in ours
    if command == "train":
        assert "actor-workers" in ours and "--envs-per-actor" in ours


def test_every_subcommand_help_shows_its_defaults(capsys):
    from sb3_gaits.cli import build_parser

    commands = build_parser()._subparsers._group_actions[0].choices
    for name, parser in commands.items():
        text = " ".join(parser.format_help().split())
        with_defaults = [
            a
            for a in parser._actions
            if a.help and a.default not in (None, False, [], {}) and a.default != "==SUPPRESS=="
        ]
        assert text.count("(default:") >= len(with_defaults), name
    evaluate = " ".join(commands["evaluate"].format_help().split())
    assert "episodes per speed (default: 5)" in evaluate and "(default: 400" in evaluate
