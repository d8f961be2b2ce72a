"""``sb3-gaits snapshot RUN DEST``: the resumable state of a training run, small enough to commit.

Copies the newest checkpoint of an rl-zoo run folder (``rl_model_<N>_steps.zip`` and the
``VecNormalize`` statistics saved beside it, see :mod:`sb3_gaits.zoo`), its ``args.yml`` and
``config.yml``, and writes ``learning_curve.csv``: per 50,000 samples, the mean episode reward
and length from the Monitor files and, when TensorBoard logs are given, the mean of the gait
scalars logged in that span (drawn in ``learning_curve.png``).
``python -m sb3_gaits.train ... -i DEST/rl_model_<N>_steps.zip`` resumes from it.

A run resumed from an earlier snapshot is snapshotted with ``--offset N`` (the samples before
it): the curve already in ``DEST`` keeps its rows up to N, and the new run's rows follow, so
one CSV spans every interruption. The curve ends at the copied checkpoint: what the run
logged after it is left out, since a resumed run trains that span again; for the same reason,
in a TensorBoard folder that several resumes appended to, each event file's values give way
to a later file's from the step that file starts at.
"""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np

from sb3_gaits.run_folder import checkpoint_stats_path, copy_meta_files, newest_checkpoint

CURVE_BIN = 50_000
TB_TAGS = (
    "gait/contact_agreement",
    "gait/fall_rate",
    "gait/vx_error",
    "gait/forward_speed",
    "gait/commanded_forward_speed",
    "gait/duty_factor_left",
    "gait/duty_factor_right",
    "gait/force_in_swing",
    "gait/force_in_stance",
    "rollout/ep_rew_mean",
)


def monitor_episodes(run: Path) -> np.ndarray:
    """(n, 3) array of (end time, reward, length) of every finished episode, by end time."""
    rows = []
    for monitor in run.glob("*.monitor.csv"):
        with monitor.open() as f:
            lines = [line for line in f if not line.startswith("#")]
        for row in csv.DictReader(lines):
            rows.append((float(row["t"]), float(row["r"]), float(row["l"])))
    rows.sort()
    return np.array(rows).reshape(-1, 3)


def tensorboard_scalars(tb_dir: Path | None) -> dict[str, list[tuple[int, float]]]:
    """The gait scalars (``TB_TAGS``) logged under ``tb_dir``, as (step, value) per tag.

    A resumed run appends a new event file to the same folder; where it logs steps that an
    earlier file logged too (the earlier process ran past the checkpoint the run resumed
    from), the earlier values are the abandoned span's, so a later file (by the wall time of
    its first event) supersedes every earlier one from its own first step on.
    """
    if tb_dir is None or not tb_dir.exists():
        return {}
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = []
    for events in tb_dir.rglob("events.out.tfevents.*"):
        accumulator = EventAccumulator(str(events), size_guidance={"scalars": 0}).Reload()
        tags = [tag for tag in accumulator.Tags()["scalars"] if tag in TB_TAGS]
        logged = {tag: values for tag in tags if (values := accumulator.Scalars(tag))}
        if logged:
            started = min(e.wall_time for values in logged.values() for e in values)
            first_step = min(e.step for values in logged.values() for e in values)
            files.append((started, first_step, logged))
    scalars: dict[str, list[tuple[int, float]]] = {}
    for _, first_step, logged in sorted(files, key=lambda f: f[0]):
        scalars = {
            tag: [(s, v) for s, v in values if s < first_step] for tag, values in scalars.items()
        }
        for tag, values in logged.items():
            scalars.setdefault(tag, []).extend((e.step, e.value) for e in values)
    return scalars


def learning_curve(
    run: Path, tb_dir: Path | None, offset: int = 0, until: int | None = None
) -> list[dict]:
    """Rows of the learning curve: samples, mean episode reward and length, gait scalars.

    :param offset: samples trained before this run folder began (a resumed run).
    :param until: leave out what was logged after this many samples (the checkpoint the
        snapshot keeps: training past it is lost when the run resumes from it).
    """
    episodes = monitor_episodes(run)
    samples = offset + np.cumsum(episodes[:, 2]) if len(episodes) else np.zeros(0)
    scalars = tensorboard_scalars(tb_dir)
    if until is not None:
        kept = samples <= until
        episodes, samples = episodes[kept], samples[kept]
        scalars = {
            tag: [(s, v) for s, v in values if s <= until] for tag, values in scalars.items()
        }
    top = max(
        [
            int(samples[-1]) if len(samples) else 0,
            *[s for values in scalars.values() for s, _ in values],
        ],
        default=0,
    )
    rows = []
    for end in range(CURVE_BIN, top + CURVE_BIN, CURVE_BIN):
        row: dict = {"samples": end}
        inside = (samples > end - CURVE_BIN) & (samples <= end)
        row["episode_reward_mean"] = float(episodes[inside, 1].mean()) if inside.any() else ""
        row["episode_length_mean"] = float(episodes[inside, 2].mean()) if inside.any() else ""
        for tag in TB_TAGS:
            values = [v for s, v in scalars.get(tag, []) if end - CURVE_BIN < s <= end]
            row[tag.split("/")[-1]] = float(np.mean(values)) if values else ""
        rows.append(row)
    return rows


def snapshot(
    run: str | Path, dest: str | Path, tb_dir: str | Path | None = None, offset: int = 0
) -> Path:
    """Copy the resumable state of ``run`` into ``dest`` (replacing an older snapshot)."""
    run, dest = Path(run), Path(dest)
    checkpoint, steps = newest_checkpoint(run)
    stats = checkpoint_stats_path(checkpoint)
    dest.mkdir(parents=True, exist_ok=True)
    for old in [*dest.glob("rl_model_*_steps.zip"), *dest.glob("rl_model_vecnormalize_*.pkl")]:
        old.unlink()
    shutil.copy2(checkpoint, dest / checkpoint.name)
    if stats.is_file():
        shutil.copy2(stats, dest / stats.name)
    copy_meta_files(checkpoint, dest)
    rows = learning_curve(run, Path(tb_dir) if tb_dir else None, offset, until=steps)
    curve = dest / "learning_curve.csv"
    if offset > 0 and curve.is_file():
        with curve.open(newline="") as f:
            earlier = [row for row in csv.DictReader(f) if int(row["samples"]) <= offset]
        rows = earlier + [row for row in rows if row["samples"] > offset]
    with curve.open("w", newline="") as f:
        fields = list(dict.fromkeys(key for row in rows for key in row)) or ["samples"]
        writer = csv.DictWriter(f, fieldnames=fields, restval="")
        writer.writeheader()
        writer.writerows(rows)
    from sb3_gaits.plotting import save_learning_curve

    save_learning_curve(curve, dest / "learning_curve.png")
    return dest / checkpoint.name
