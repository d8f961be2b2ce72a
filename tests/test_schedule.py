"""Training schedules: parsing, values at a sample count, and stages applied in every env."""

import io
import os
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import HumanOutputFormat, KVWriter, Logger
from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize

import sb3_gaits  # noqa: F401
from sb3_gaits.actor_workers import ActorWorkerVecEnv
from sb3_gaits.schedule import RebuildableEnv, Schedule, ScheduleCallback, merged

needs_model = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)

STAGES = [
    {"from": 0, "hyperparams": {"learning_rate": 1.0e-3}},
    {"from": 128, "env_kwargs": {"foot_force_scale": 50.0}, "hyperparams": {"mirror_coef": 0.1}},
    {"from": 256, "until": 384, "why": "a ramp", "hyperparams": {"learning_rate": 1.0e-4}},
]


@pytest.mark.parametrize(
    "raw, message",
    [
        ({"from": 0}, "must be a list of stages"),
        ([{"from": 0, "lr": 1.0}], "stage 0: unknown key 'lr'; valid keys are from, until"),
        ([{"from": -5}], "stage 0: 'from' must be a sample count >= 0"),
        ([{"from": 10}, {"from": 10}], r"stage 1 \(from 10\): sample counts must increase"),
        ([{"from": 0, "until": 0}], r"'until' must be a sample count > 0"),
        ([{"from": 0, "until": 100}, {"from": 50}], "starts inside the ramp of the stage before"),
        ([{"from": 0, "hyperparams": {"gamma": 0.9}}], "unknown hyperparameter 'gamma'"),
        (
            [{"from": 0, "hyperparams": {"learning_rate": "1e-4"}}],
            "learning_rate must be a number > 0, got '1e-4' .YAML reads 1e-4 as a string",
        ),
        ([{"from": 0, "hyperparams": {"n_epochs": 0}}], "n_epochs must be a whole number >= 1"),
        ([{"from": 0, "env_kwargs": [1]}], "env_kwargs must be a mapping"),
    ],
)
def test_bad_schedules_are_rejected_with_the_stage_and_key(raw, message):
    with pytest.raises(ValueError, match=message):
        Schedule.from_config(raw)


def test_values_at_a_sample_count_accumulate_and_ramp():
    schedule = Schedule.from_config(STAGES)
    base_env, base_hyper = {"foot_force_scale": 100.0, "period": 0.8}, {"learning_rate": 3e-4}
    assert schedule.stage_at(0) == 0 and schedule.stage_at(127) == 0
    assert schedule.stage_at(128) == 1 and schedule.stage_at(10**9) == 2
    env, hyper = schedule.values_at(127, base_env, base_hyper)
    assert env == base_env and hyper == {"learning_rate": 1e-3}
    env, hyper = schedule.values_at(200, base_env, base_hyper)
    assert env == {"foot_force_scale": 50.0, "period": 0.8}
    assert hyper == {"learning_rate": 1e-3, "mirror_coef": 0.1}
    _, hyper = schedule.values_at(320, base_env, base_hyper)  # half way down the ramp
    assert hyper["learning_rate"] == pytest.approx(0.5 * (1e-3 + 1e-4))
    _, hyper = schedule.values_at(384, base_env, base_hyper)
    assert hyper["learning_rate"] == pytest.approx(1e-4)
    assert schedule.final_env_kwargs(base_env) == {"foot_force_scale": 50.0, "period": 0.8}


def test_nested_mappings_merge_key_by_key_in_a_ramp_and_after_it():
    schedule = Schedule.from_config(
        [
            {
                "from": 0,
                "env_kwargs": {
                    "weights": {"cmd": 1.0, "bipedal": 1.5},
                    "multi_gait_kwargs": {
                        "offset_probs": [0.4, 0.3, 0.3],
                        "family_weights": {"hop": {"cmd": 3.0}},
                    },
                },
            },
            {"from": 100, "until": 200, "env_kwargs": {"weights": {"cmd": 3.0}}},
            {
                "from": 300,
                "env_kwargs": {
                    "multi_gait_kwargs": {
                        "offset_probs": [0.5, 0.5],
                        "family_weights": {"walk": {"cmd": 4.5}},
                    }
                },
            },
        ]
    )
    assert schedule.values_at(150, {}, {})[0]["weights"] == {"cmd": 2.0, "bipedal": 1.5}
    # bipedal stays once the ramp is over, as it did inside it
    assert schedule.values_at(200, {}, {})[0]["weights"] == {"cmd": 3.0, "bipedal": 1.5}
    multi = schedule.values_at(300, {}, {})[0]["multi_gait_kwargs"]
    assert multi == {  # a list replaces the one before; the hop's weights stay beside the walk's
        "offset_probs": [0.5, 0.5],
        "family_weights": {"hop": {"cmd": 3.0}, "walk": {"cmd": 4.5}},
    }
    assert schedule.stages[0].env_kwargs["multi_gait_kwargs"]["family_weights"] == {
        "hop": {"cmd": 3.0}
    }  # merging leaves the stages as written


def test_merged_changes_values_as_a_stage_does_and_leaves_them_as_they_were():
    values = {"foot_force_scale": 150.0, "multi_gait_kwargs": {"period_range": [0.5, 0.7]}}
    changes = {"foot_force_scale": 100.0, "multi_gait_kwargs": {"family_weights": {"walk": {}}}}
    assert merged(values, changes) == {
        "foot_force_scale": 100.0,
        "multi_gait_kwargs": {"period_range": [0.5, 0.7], "family_weights": {"walk": {}}},
    }
    assert values == {"foot_force_scale": 150.0, "multi_gait_kwargs": {"period_range": [0.5, 0.7]}}


def test_the_multi_gait_recipe_resolves_to_the_settings_of_the_committed_run():
    """The zoo config's recipe names only each stage's change; the committed run's
    ``config.yml`` wrote its stages whole. Up to the run's snapshot they must agree."""
    from sb3_gaits.run_folder import read_zoo_yaml
    from sb3_gaits.zoo import CONF_FILE, REPO_ROOT

    recipe = read_zoo_yaml(CONF_FILE)["CassieMultiGait-v0"]
    folder = REPO_ROOT / "training_runs" / "multi"
    run = read_zoo_yaml(folder / "config.yml")
    (snapshot,) = folder.glob("rl_model_[0-9]*_steps.zip")
    trained_to = int(snapshot.name.split("_")[2])
    ran, replayed = (Schedule.from_config(c["schedule"]) for c in (run, recipe))
    counts = {s.start + d for s in ran.stages for d in (-1, 0, 1)}
    counts |= {s.until + d for s in ran.stages if s.until for d in (-1, 0, 1)}
    counts |= {(s.start + s.until) // 2 for s in ran.stages if s.until}
    for samples in sorted(c for c in counts if 0 <= c <= trained_to) + [trained_to]:
        assert replayed.values_at(samples, recipe.get("env_kwargs") or {}, {}) == ran.values_at(
            samples, run["env_kwargs"], {}
        ), samples


def test_a_rejected_env_value_names_its_stage_and_key():
    def make_env(kwargs):
        if kwargs.get("period", 1.0) <= 0:
            raise ValueError("period must be positive")

    schedule = Schedule.from_config(
        [{"from": 0}, {"from": 500, "env_kwargs": {"foot_force_scale": 1.0, "period": -1.0}}]
    )
    with pytest.raises(ValueError, match=r"stage 1 \(from 500\): env_kwargs period=-1.0 is rej"):
        schedule.check_env_kwargs({"period": 0.8}, make_env)


@pytest.mark.parametrize(
    "ramped, message",
    [
        ({"foot_force_exponent": 1.0}, "ramps env_kwargs foot_force_exponent from a value"),
        ({"multi_gait_kwargs": {"stand_prob": 0.2}}, "ramps env_kwargs multi_gait_kwargs.stand_p"),
    ],
)
def test_a_ramp_from_a_value_nothing_set_is_refused(ramped, message):
    # It would switch at 'from' instead of ramping: the user asked for a ramp.
    ramp = {"from": 500, "until": 900, "env_kwargs": ramped}
    schedule = Schedule.from_config([{"from": 0}, ramp])
    with pytest.raises(ValueError, match=r"stage 1 \(from 500\): " + message):
        schedule.check_env_kwargs({"multi_gait_kwargs": {}}, lambda kwargs: None)
    started = {"foot_force_exponent": 2.0, "multi_gait_kwargs": {"stand_prob": 0.15}}
    schedule.check_env_kwargs(started, lambda kwargs: None)  # a start to ramp from: accepted
    switch = Schedule.from_config([{"from": 0}, {"from": 500, "env_kwargs": ramped}])
    switch.check_env_kwargs({"multi_gait_kwargs": {}}, lambda kwargs: None)  # no ramp asked


@needs_model
@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"foot_force_scale": -1.0}, "env_kwargs foot_force_scale=-1.0 is rejected by the env"),
        ({"foot_force_exponent": 0.0}, "foot_force_exponent=0.0 is rejected.*positive power"),
        ({"foot_force": 1.0}, "env_kwargs foot_force=1.0 is rejected.*unexpected keyword"),
    ],
)
def test_the_real_env_rejects_bad_stage_values(kwargs, message):
    schedule = Schedule.from_config([{"from": 64, "env_kwargs": kwargs}])
    with pytest.raises(ValueError, match=message):
        schedule.check_env_kwargs({}, lambda kw: gym.make("CassieWalk-v0", **kw).close())


class Rows(KVWriter):
    """The logger's rows, kept in memory."""

    def __init__(self):
        self.rows = []
        self.excluded = []  # per row, the formats each key is kept from

    def write(self, key_values, key_excluded, step=0):
        self.rows.append(dict(key_values))
        self.excluded.append({k: tuple(v or ()) for k, v in key_excluded.items()})


class RecordAtRolloutStart(BaseCallback):
    """What the envs and the model hold at each rollout start (after the schedule applied)."""

    def __init__(self):
        super().__init__()
        self.seen = []

    def _on_rollout_start(self) -> None:
        self.seen.append(
            (
                self.num_timesteps,
                self.training_env.get_attr("foot_force_scale"),
                float(self.model.lr_schedule(1.0)),
                self.model.mirror_coef,
            )
        )

    def _on_step(self) -> bool:
        return True


def test_nested_scheduled_values_reach_tensorboard_without_breaking_the_console():
    # The multi-gait run's stage 16: two keys alike in their first 36 characters, which SB3's
    # console table cuts them to (it raises on the collision).
    weights = {"family_weights": {"hop": {"cmd": 3.0, "bipedal": 3.0}}}
    schedule = Schedule.from_config([{"from": 0, "env_kwargs": {"multi_gait_kwargs": weights}}])
    callback = ScheduleCallback(
        schedule, {}, built_with={"multi_gait_kwargs": weights}, verbose=0
    )  # built with the stage's kwargs: nothing to rebuild, so no env is needed
    console, rows = io.StringIO(), Rows()
    callback.model = SimpleNamespace(
        num_timesteps=0, logger=Logger(None, [HumanOutputFormat(console), rows])
    )
    callback._apply()
    callback.logger.dump()
    for leaf in ("cmd", "bipedal"):
        key = f"schedule/multi_gait_kwargs.family_weights.hop.{leaf}"
        assert rows.rows[0][key] == 3.0
        assert "tensorboard" not in rows.excluded[0][key]
    assert "stage" in console.getvalue() and "family_weig" not in console.getvalue()


@needs_model
@pytest.mark.slow
@pytest.mark.parametrize("vec_env_cls", [SubprocVecEnv, ActorWorkerVecEnv])
def test_stages_apply_at_their_sample_counts_in_every_env(vec_env_cls):
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    venv = VecNormalize(
        make_vec_env(
            "CassieWalk-v0",
            n_envs=2,
            seed=0,
            wrapper_class=RebuildableEnv,
            vec_env_cls=vec_env_cls,
            env_kwargs={"max_episode_steps": 40},
        ),
        norm_reward=False,
    )
    model = MirrorRecurrentPPO(
        "PDGainLstmPolicy",
        venv,
        n_steps=32,
        trajectories_per_batch=4,
        seed=0,
        policy_kwargs=dict(lstm_hidden_size=16),
    )
    # A list-valued env kwarg beside the numbers (it changes nothing for a walk: omega ~ 1).
    stages = [dict(stage) for stage in STAGES]
    stages[1]["env_kwargs"] = {**stages[1]["env_kwargs"], "omega_scaled": ["foot_force"]}
    schedule = ScheduleCallback(
        Schedule.from_config(stages), {"max_episode_steps": 40}, seed=0, verbose=0
    )
    record = RecordAtRolloutStart()
    logged = Rows()
    model.set_logger(Logger(None, [logged]))
    try:
        model.learn(448, callback=CallbackList([schedule, record]))
        lr_at_320 = record.seen[5][2]
        counts = [s[0] for s in record.seen]
        assert counts == [0, 64, 128, 192, 256, 320, 384]
        for samples, scales, lr, mirror in record.seen:
            assert (
                scales == [10.0 if samples < 128 else 50.0] * 2
            )  # the env default, then the stage
            assert mirror == (0.4 if samples < 128 else 0.1)
            if samples < 256:
                assert lr == pytest.approx(1e-3)
        assert lr_at_320 == pytest.approx(5.5e-4)
        assert record.seen[-1][2] == pytest.approx(1e-4)
        # The update ran with the stage's learning rate.
        assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)
        stages = [row["schedule/stage"] for row in logged.rows if "schedule/stage" in row]
        assert stages == [0, 0, 1, 1, 2, 2, 2]
        assert logged.rows[-1]["schedule/foot_force_scale"] == 50.0
        # A value no scalar can show is logged as text where each stage begins, once it is set.
        texts = [row.get("schedule/omega_scaled") for row in logged.rows]
        assert texts == [None, None, '["foot_force"]', None, '["foot_force"]', None, None]
    finally:
        venv.close()


@needs_model
@pytest.mark.slow
def test_train_saves_the_schedule_and_a_resumed_run_continues_it(tmp_path, capsys):
    import yaml
    from conftest import tiny_train_args

    from sb3_gaits.cli import main as cli_main
    from sb3_gaits.evaluation import training_env_kwargs
    from sb3_gaits.run_folder import read_zoo_yaml
    from sb3_gaits.zoo import CONF_FILE

    entry = read_zoo_yaml(CONF_FILE)["CassieWalk-v0"]
    entry["schedule"] = [
        {"from": 0, "why": "first", "hyperparams": {"mirror_coef": 0.2}},
        {"from": 256, "why": "second", "env_kwargs": {"foot_force_scale": 60.0}},
    ]
    conf = tmp_path / "conf.yml"
    conf.write_text(yaml.safe_dump({"CassieWalk-v0": entry}))
    common = ["--conf-file", str(conf), "--save-freq", "128", "--seed", "1"]
    cli_main(tiny_train_args("CassieWalk-v0", 256, tmp_path / "logs", *common))
    run = tmp_path / "logs" / "ppo_lstm" / "CassieWalk-v0_1"
    config = read_zoo_yaml(run / "CassieWalk-v0" / "config.yml")
    assert [s["from"] for s in config["schedule"]] == [0, 256]
    assert "schedule: stage 0 (from 0) in force at 0 samples: first" in capsys.readouterr().out
    checkpoint = run / "rl_model_256_steps.zip"
    # A checkpoint runs with the env kwargs in force at its sample count.
    assert (
        training_env_kwargs(run / "rl_model_128_steps.zip", "CassieWalk-v0")["foot_force_scale"]
        == 100.0
    )
    assert training_env_kwargs(checkpoint, "CassieWalk-v0")["foot_force_scale"] == 60.0

    cli_main(
        tiny_train_args("CassieWalk-v0", 128, tmp_path / "logs", *common, "-i", str(checkpoint))
    )
    out = capsys.readouterr().out
    assert "schedule: stage 1 (from 256) in force at 256 samples: second" in out
    assert "stage 0" not in out


def test_train_rejects_a_bad_schedule_before_training(tmp_path, capsys):
    import yaml
    from conftest import tiny_train_args

    from sb3_gaits.cli import main as cli_main
    from sb3_gaits.run_folder import read_zoo_yaml
    from sb3_gaits.zoo import CONF_FILE

    entry = read_zoo_yaml(CONF_FILE)["CassieWalk-v0"]
    entry["schedule"] = [{"from": 100}, {"from": 50, "hyperparams": {"learning_rate": 1.0e-4}}]
    conf = tmp_path / "conf.yml"
    conf.write_text(yaml.safe_dump({"CassieWalk-v0": entry}))
    with pytest.raises(SystemExit) as exit_info:
        cli_main(tiny_train_args("CassieWalk-v0", 64, tmp_path / "logs", "--conf-file", str(conf)))
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "schedule stage 1 (from 50): sample counts must increase" in err
    assert not (tmp_path / "logs" / "ppo_lstm").exists() or not any(
        (tmp_path / "logs" / "ppo_lstm").rglob("*.zip")
    )


@pytest.mark.parametrize(
    "history, env_id, samples",
    [
        ("walk_history.yml", "CassieWalk-v0", 108_000_000),
        ("hop_history.yml", "CassieHop-v0", 60_750_000),
    ],
)
def test_a_shipped_agents_history_ends_in_the_settings_it_shipped_with(history, env_id, samples):
    from sb3_gaits.run_folder import read_zoo_yaml
    from sb3_gaits.zoo import REPO_ROOT, ZOO_CONFIGS

    entry = read_zoo_yaml(ZOO_CONFIGS / history)[env_id]
    schedule = Schedule.from_config(entry["schedule"])
    env_kwargs, hyper = schedule.values_at(samples, entry.get("env_kwargs") or {}, {})
    shipped = read_zoo_yaml(
        REPO_ROOT / "trained_agents" / "ppo_lstm" / f"{env_id}_1" / env_id / "config.yml"
    )
    expected = shipped["env_kwargs"]
    assert env_kwargs.keys() == expected.keys()
    for key, value in expected.items():
        np.testing.assert_equal(
            np.asarray(env_kwargs[key], dtype=object), np.asarray(value, dtype=object), key
        )
    assert hyper["learning_rate"] == shipped["learning_rate"]
    if os.environ.get("MENAGERIE_ROOT"):  # every stage builds
        schedule.check_env_kwargs({}, lambda kwargs: gym.make(env_id, **kwargs).close())


def test_every_recipe_in_the_zoo_config_is_a_valid_schedule_whose_stages_build():
    """The recommended recipes: each parses, says why at every stage, and (with the model)
    every stage's env kwargs build the env."""
    from sb3_gaits.run_folder import read_zoo_yaml
    from sb3_gaits.zoo import CONF_FILE

    config = read_zoo_yaml(CONF_FILE)
    recipes = {env_id: entry for env_id, entry in config.items() if entry.get("schedule")}
    assert {"CassieWalk-v0", "CassieHop-v0", "CassieMultiGait-v0"} <= recipes.keys()
    for env_id, entry in recipes.items():
        schedule = Schedule.from_config(entry["schedule"])
        assert all(stage.why for stage in schedule.stages), env_id
        if os.environ.get("MENAGERIE_ROOT"):
            schedule.check_env_kwargs(
                entry.get("env_kwargs") or {},
                lambda kwargs, env_id=env_id: gym.make(env_id, **kwargs).close(),
            )
