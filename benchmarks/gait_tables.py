"""What a drawn gait's coefficient table costs (issue: multi-gait training speed).

Run: ``python benchmarks/gait_tables.py`` (no simulator needed)

A multi-gait env builds a lookup table (``GaitSpec.coefficient_table``, 4,097 points of the
expected phase coefficients) for every gait it draws, several times an episode. This times,
in alternating rounds of one run, building the tables of the same drawn gaits two ways:

- ``scipy``: the table sampled from scipy's Von Mises CDF (``exact_expected_coefficients`` on
  the grid), the way the tables were built before 2026-12-21;
- ``grid``: the table as built now, the CDF's sine series summed by one inverse FFT
  (``expected_indicator_grid``);

and prints the largest difference between the two tables.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sb3_gaits.rewards.gait import TABLE_SIZE, two_beat_gait


def drawn_gaits(n: int, seed: int = 0) -> list:
    """Two-beat gaits drawn as the multi-gait env draws them: swing ratio, right offset
    (0, 0.5 or between) and period."""
    rng = np.random.default_rng(seed)
    gaits = []
    for _ in range(n):
        offset = (0.0, 0.5, rng.uniform(0.0, 0.5))[rng.integers(3)]
        gaits.append(
            two_beat_gait(rng.uniform(0.05, 0.75), 0.0, offset, period=rng.uniform(0.6, 1.0))
        )
    return gaits


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--gaits", type=int, default=50, help="gaits per round")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    grid = np.arange(TABLE_SIZE + 1) / TABLE_SIZE
    times: dict[str, list[float]] = {"scipy": [], "grid": []}
    worst = 0.0
    for r in range(args.rounds):
        gaits = drawn_gaits(args.gaits, seed=r)
        start = time.perf_counter()
        old = [g.exact_expected_coefficients(grid) for g in gaits]
        times["scipy"].append((time.perf_counter() - start) / len(gaits))
        gaits = drawn_gaits(args.gaits, seed=r)  # fresh specs: nothing cached
        start = time.perf_counter()
        new = [g.coefficient_table for g in gaits]
        times["grid"].append((time.perf_counter() - start) / len(gaits))
        worst = max(worst, max(float(np.abs(a - b).max()) for a, b in zip(old, new, strict=True)))
    print(
        f"coefficient table of a drawn gait ({TABLE_SIZE + 1} points), per gait, "
        f"{args.rounds} rounds:"
    )
    for name, values in times.items():
        listed = ", ".join(f"{1e3 * v:.2f}" for v in values)
        print(f"  {name:6s} median {1e3 * np.median(values):6.2f} ms   rounds: {listed}")
    ratios = np.array(times["scipy"]) / np.array(times["grid"])
    print(f"  ratio scipy / grid per round: {', '.join(f'{x:.1f}' for x in ratios)}")
    print(f"  largest difference between the tables: {worst:.1e}")


if __name__ == "__main__":
    main()
