"""The run-folder layouts: which files describe a model, in runs, snapshots and agents."""

from pathlib import Path

import pytest
import yaml

from sb3_gaits.run_folder import (
    checkpoint_name,
    checkpoint_sample_count,
    checkpoint_stats_path,
    find_vecnormalize,
    meta_folder,
    model_sample_count,
    newest_checkpoint,
    resolve_agent,
    trained_agent_folder,
    trained_agent_model,
    training_env_id,
)


def _touch(path: Path, text: str = "") -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _run_folder(root: Path, env_id: str = "CassieWalk-v0") -> Path:
    """rl-zoo's layout: checkpoints with their statistics, and the env subfolder."""
    run = root / "ppo_lstm" / f"{env_id}_1"
    for samples in (500, 2000, 10000):
        _touch(run / checkpoint_name(samples))
        _touch(checkpoint_stats_path(run / checkpoint_name(samples)))
    _touch(run / env_id / "args.yml", yaml.dump({"env": env_id}))
    _touch(run / env_id / "config.yml", yaml.dump({"env_kwargs": {"period": 0.6}}))
    _touch(run / env_id / "vecnormalize.pkl")
    return run


def test_checkpoint_names_round_trip():
    assert checkpoint_name(2_500_000) == "rl_model_2500000_steps.zip"
    assert checkpoint_sample_count("logs/rl_model_2500000_steps.zip") == 2_500_000
    assert checkpoint_sample_count("CassieWalk-v0.zip") is None
    assert checkpoint_sample_count("rl_model_vecnormalize_5_steps.pkl") is None
    assert checkpoint_stats_path("a/rl_model_7_steps.zip") == Path(
        "a/rl_model_vecnormalize_7_steps.pkl"
    )


def test_the_newest_checkpoint_is_the_largest_count_not_the_last_name(tmp_path):
    run = _run_folder(tmp_path)
    assert newest_checkpoint(run) == (run / "rl_model_10000_steps.zip", 10000)
    with pytest.raises(ValueError, match="no rl_model_<N>_steps.zip checkpoint in"):
        newest_checkpoint(tmp_path)


def test_a_checkpoint_has_its_own_statistics_and_the_runs_description(tmp_path):
    run = _run_folder(tmp_path)
    checkpoint = run / "rl_model_2000_steps.zip"
    assert find_vecnormalize(checkpoint, "CassieWalk-v0") == checkpoint_stats_path(checkpoint)
    final = _touch(run / "CassieWalk-v0.zip")
    assert find_vecnormalize(final, "CassieWalk-v0") == run / "CassieWalk-v0" / "vecnormalize.pkl"
    assert (
        meta_folder(checkpoint) == meta_folder(checkpoint, "CassieWalk-v0") == run / "CassieWalk-v0"
    )
    assert training_env_id(checkpoint) == "CassieWalk-v0"
    assert resolve_agent(run, None) == (final, "CassieWalk-v0")
    final.unlink()
    assert resolve_agent(run, None) == (run / "rl_model_10000_steps.zip", "CassieWalk-v0")


def test_a_snapshot_keeps_its_description_beside_the_checkpoint(tmp_path):
    snap = tmp_path / "training_runs" / "multi"
    checkpoint = _touch(snap / checkpoint_name(3_000_000))
    assert meta_folder(checkpoint) is None
    with pytest.raises(ValueError, match="cannot tell which env rl_model_3000000_steps.zip"):
        training_env_id(checkpoint)
    with pytest.raises(ValueError, match="pass --env"):
        resolve_agent(snap, None)
    _touch(snap / "args.yml", yaml.dump({"env": "CassieMultiGait-v0"}))
    assert meta_folder(checkpoint) == snap
    assert resolve_agent(snap, None) == (checkpoint, "CassieMultiGait-v0")
    assert find_vecnormalize(checkpoint, "CassieMultiGait-v0") is None


def test_a_trained_agent_folder_is_experiment_one_of_its_env(tmp_path):
    assert (
        trained_agent_folder("CassieHop-v0", tmp_path) == tmp_path / "ppo_lstm" / "CassieHop-v0_1"
    )
    model = trained_agent_model("CassieHop-v0", tmp_path)
    _touch(model)
    _touch(model.parent / "CassieHop-v0" / "vecnormalize.pkl")
    assert resolve_agent(model.parent, None) == (model, "CassieHop-v0")
    assert (
        find_vecnormalize(model, "CassieHop-v0")
        == model.parent / "CassieHop-v0" / "vecnormalize.pkl"
    )
    with pytest.raises(ValueError, match="no agent in"):
        resolve_agent(tmp_path, None)


def test_a_models_sample_count_comes_from_its_name_or_from_the_zip(tmp_path):
    import json
    import zipfile

    shipped = tmp_path / "CassieWalk-v0.zip"
    with zipfile.ZipFile(shipped, "w") as archive:
        archive.writestr("data", json.dumps({"num_timesteps": 108_000_000}))
    assert model_sample_count(shipped) == 108_000_000
    assert model_sample_count(tmp_path / checkpoint_name(250)) == 250  # the name suffices
    assert model_sample_count(_touch(tmp_path / "broken.zip", "not a zip")) is None
