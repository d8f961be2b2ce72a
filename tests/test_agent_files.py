"""Which rl-zoo files belong to an agent (no simulator)."""

from pathlib import Path

from sb3_gaits.run_folder import find_vecnormalize


def _touch(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"")
    return path


def test_a_checkpoint_in_a_run_folder_gets_its_own_statistics(tmp_path):
    # rl-zoo's run folder: the final model's statistics under <env_id>/, and each checkpoint's
    # beside it; a checkpoint must not be evaluated with the final model's normalization.
    final_stats = _touch(tmp_path / "CassieWalk-v0" / "vecnormalize.pkl")
    own_stats = _touch(tmp_path / "rl_model_vecnormalize_128_steps.pkl")
    checkpoint = _touch(tmp_path / "rl_model_128_steps.zip")
    final = _touch(tmp_path / "CassieWalk-v0.zip")
    assert find_vecnormalize(checkpoint, "CassieWalk-v0") == own_stats
    assert find_vecnormalize(final, "CassieWalk-v0") == final_stats


def test_statistics_are_found_in_the_shipped_and_bare_layouts(tmp_path):
    shipped = _touch(tmp_path / "ship" / "CassieWalk-v0.zip")
    shipped_stats = _touch(tmp_path / "ship" / "CassieWalk-v0" / "vecnormalize.pkl")
    assert find_vecnormalize(shipped, "CassieWalk-v0") == shipped_stats
    bare = _touch(tmp_path / "bare" / "model.zip")
    assert find_vecnormalize(bare, "CassieWalk-v0") is None
    bare_stats = _touch(tmp_path / "bare" / "vecnormalize.pkl")
    assert find_vecnormalize(bare, "CassieWalk-v0") == bare_stats


def test_a_run_still_training_resolves_to_its_newest_checkpoint_and_its_env(tmp_path):
    import pytest

    import sb3_gaits  # noqa: F401  (registers the env ids)
    from sb3_gaits.run_folder import resolve_agent

    run = tmp_path / "CassieMultiGait-v0_1"
    (run / "CassieMultiGait-v0").mkdir(parents=True)
    (run / "CassieMultiGait-v0" / "args.yml").write_text("env: CassieMultiGait-v0\n")
    for n in (250000, 1000000, 500000):
        _touch(run / f"rl_model_{n}_steps.zip")
    newest = run / "rl_model_1000000_steps.zip"
    assert resolve_agent(run, None) == (newest, "CassieMultiGait-v0")
    assert resolve_agent(run / "rl_model_250000_steps.zip", None)[1] == "CassieMultiGait-v0"
    best = _touch(run / "best_model.zip")
    assert resolve_agent(run, None) == (best, "CassieMultiGait-v0")
    final = _touch(run / "CassieMultiGait-v0.zip")
    assert resolve_agent(run, None) == (final, "CassieMultiGait-v0")
    lone = _touch(tmp_path / "lone" / "model.zip")
    with pytest.raises(ValueError, match="no args.yml beside it"):
        resolve_agent(lone, None)
    with pytest.raises(ValueError, match="holds no Cassie"):
        resolve_agent(tmp_path / "lone", None)
