"""Does a recipe reproduce: a run's learning curve against the shipped run's, at equal samples.

Reads the shipped run's ``learning_curve.csv`` (``sb3-gaits snapshot``'s, per 50,000 samples)
and the replay's: its own ``learning_curve.csv`` (a snapshot's, chained over resumes), or one
built straight from its rl-zoo run folder and ``--replay-tb`` TensorBoard folder
(``sb3_gaits.snapshot.learning_curve``, for a replay not yet resumed), then prints,
every ``--every`` samples, each run's mean episode length, contact agreement and mean
|vx - command| over the window ending there, and draws the three curves of both runs, one
panel each, to ``--out``.

Run: ``python docs/training/scripts/compare_curves.py training_runs/walk/learning_curve.csv
logs/ppo_lstm/CassieWalk-v0_1 --replay-tb logs/tb/CassieWalk-v0/MirrorRecurrentPPO_1
--until 20000000 --out docs/training/figures/walk_recipe_replay.png``
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from sb3_gaits.snapshot import learning_curve

#: (column, panel label) of what is compared.
METRICS = (
    ("episode_length_mean", "mean episode length (steps)"),
    ("contact_agreement", "contact agreement"),
    ("vx_error", "mean |vx - command| (m/s)"),
)


def read_curve(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def series(rows: list[dict], column: str, until: int) -> tuple[np.ndarray, np.ndarray]:
    """(samples, values) of one column, rows past ``until`` and empty cells left out."""
    kept = [
        (int(r["samples"]), float(r[column]))
        for r in rows
        if int(r["samples"]) <= until and r.get(column, "") not in ("", None)
    ]
    if not kept:
        return np.zeros(0), np.zeros(0)
    samples, values = zip(*kept, strict=True)
    return np.asarray(samples), np.asarray(values)


def window_mean(samples: np.ndarray, values: np.ndarray, end: int, width: int) -> float:
    inside = (samples > end - width) & (samples <= end)
    return float(values[inside].mean()) if inside.any() else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("shipped", type=Path, help="the shipped run's learning_curve.csv")
    parser.add_argument("replay", type=Path, help="the replay's learning_curve.csv or run folder")
    parser.add_argument("--replay-tb", type=Path, help="the replay run folder's TensorBoard")
    parser.add_argument("--until", type=int, default=20_000_000, help="samples compared")
    parser.add_argument("--every", type=int, default=2_500_000, help="table rows, samples")
    parser.add_argument("--window", type=int, default=500_000, help="samples averaged a row")
    parser.add_argument("--out", type=Path, help="write the figure here")
    args = parser.parse_args()

    runs = {
        "shipped": read_curve(args.shipped),
        "replay": (
            read_curve(args.replay)
            if args.replay.suffix == ".csv"
            else learning_curve(args.replay, args.replay_tb)
        ),
    }
    # Compare only where the replay has got to.
    until = min(args.until, max((int(r["samples"]) for r in runs["replay"]), default=0))
    curves = {
        (run, column): series(rows, column, until)
        for run, rows in runs.items()
        for column, _ in METRICS
    }
    head = " ".join(f"{column[:14]:>14} shipped/replay" for column, _ in METRICS)
    print(f"{'samples':>11} {head}")
    for end in range(args.every, until + 1, args.every):
        cells = []
        for column, _ in METRICS:
            a, b = (window_mean(*curves[(run, column)], end, args.window) for run in runs)
            cells.append(f"{a:14.3f} / {b:<12.3f}")
        print(f"{end:>11,} " + " ".join(cells))

    if args.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(len(METRICS), 1, figsize=(7, 8), sharex=True)
        for axis, (column, label) in zip(axes, METRICS, strict=True):
            for run, colour in (("shipped", "tab:grey"), ("replay", "tab:blue")):
                samples, values = curves[(run, column)]
                axis.plot(samples / 1e6, values, color=colour, label=f"{run} run", lw=1)
            axis.set_ylabel(label)
        axes[0].legend()
        axes[-1].set_xlabel("samples (millions)")
        fig.tight_layout()
        args.out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.out, dpi=110)
        print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
