"""Which rl-zoo files belong to an agent (no simulator)."""

from pathlib import Path

from sb3_gaits.evaluation import find_vecnormalize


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
