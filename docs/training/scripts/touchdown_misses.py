"""Where in an episode does a policy miss its touchdowns per cycle: the start from rest, or later?

Runs the bar's evaluation episodes (``sb3_gaits.evaluation.evaluate_agent``: deterministic,
randomization on, each episode from rest) at each commanded vx and counts each foot's
touchdowns in every cycle the way the bar does (``sb3_gaits.fidelity.cycle_touchdowns``:
cycles cut in the middle of the foot's longest commanded swing, a touchdown counted in the
cycle of the step whose contact it starts). Per speed and foot it prints the share of cycles
with the commanded count (the bar's figure: each episode's share, averaged over the episodes)
and the cycles off it, pooled over the episodes, by their number from the episode's start;
with ``--list`` also each such cycle's contact runs (the step they start at within the cycle,
their length in steps, their peak force in N) under its commanded stance and measured
contact, one character a step. The bar keeps its figure; this only shows where
the misses lie.

Run: ``MENAGERIE_ROOT=../shared/menagerie python docs/training/scripts/touchdown_misses.py
CHECKPOINT --env CassieSkip-v0 --seed 2000``
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

import sb3_gaits  # noqa: F401  (registers the envs)
from sb3_gaits.evaluation import evaluate_agent
from sb3_gaits.fidelity import cycle_touchdowns, true_runs


def contact_runs(contact: np.ndarray, force: np.ndarray) -> list[tuple[int, int, int]]:
    """(first step, length, peak force in N) of each run of contact steps."""
    return [(int(a), int(b - a), round(float(force[a:b].max()))) for a, b in true_runs(contact)]


def strip(row: np.ndarray) -> str:
    return "".join("#" if x else "." for x in row)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", help="model .zip (its VecNormalize stats beside it)")
    parser.add_argument("--env", default="CassieSkip-v0", help="env id the agent was trained on")
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.5, 1.0], help="vx, m/s")
    parser.add_argument("--episodes", type=int, default=5, help="episodes per speed")
    parser.add_argument("--seed", type=int, default=0, help="first episode's seed")
    parser.add_argument("--list", action="store_true", help="also draw each cycle off the count")
    args = parser.parse_args()

    result = evaluate_agent(
        args.checkpoint,
        env_id=args.env,
        speeds=args.speeds,
        episodes=args.episodes,
        seed=args.seed,
    )
    for row, vx in zip(result.rows, args.speeds, strict=True):
        for foot, name in enumerate(("left", "right")):
            total, off, by_number = 0, 0, Counter()
            for episode, record in enumerate(result.records[vx]):
                phi = np.asarray(record.phi)
                force = np.asarray(record.foot_force)[:, foot]
                contact = np.asarray(record.contact, dtype=bool)[:, foot]
                expected = np.asarray(record.expected_stance, dtype=bool)[:, foot]
                # The commanded count is the commanded stance's own, cycle by cycle.
                measured = cycle_touchdowns(phi, contact, expected)
                commanded = cycle_touchdowns(phi, expected, expected)
                for number, ((steps, count), (_, want)) in enumerate(
                    zip(measured, commanded, strict=True), start=1
                ):
                    total += 1
                    if count == want:
                        continue
                    off += 1
                    by_number[number] += 1
                    if args.list:
                        runs = contact_runs(contact[steps], force[steps])
                        print(
                            f"vx {vx} {name} episode {episode} cycle {number} (step "
                            f"{steps.start}): {count} touchdowns of {want}, runs {runs}"
                        )
                        print(f"    cmd {strip(expected[steps])}")
                        print(f"    got {strip(contact[steps])}")
            numbers = ", ".join(f"cycle {k}: {v}" for k, v in sorted(by_number.items()))
            print(
                f"vx {vx} {name}: the commanded touchdowns in {row[f'touchdown_match_{name}']:.0%}"
                f" of cycles (the bar's figure); {off} of {total} cycles off the count: "
                f"{numbers or 'none'}"
            )


if __name__ == "__main__":
    main()
