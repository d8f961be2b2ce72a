"""Where does a walk policy's speed error come from: the speed-up from rest, or the steady gait?

Runs the bar's evaluation episodes (``sb3_gaits.evaluation.evaluate_agent``: deterministic,
randomization on, each episode from rest) at one commanded vx and prints, per episode, the
mean forward speed of each second, the whole-episode mean |vx - command| (the bar's figure)
and the same mean without the first ``--settle`` seconds. The bar keeps the whole-episode
figure; this only shows how much of it the start costs.

Run: ``MENAGERIE_ROOT=../shared/menagerie python training_runs/speed_trace.py CHECKPOINT``
"""

from __future__ import annotations

import argparse

import numpy as np

from sb3_gaits.evaluation import evaluate_agent

POLICY_RATE = 40  # policy steps per second of the Cassie envs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", help="model .zip (its VecNormalize stats beside it)")
    parser.add_argument("--env", default="CassieWalk-v0", help="env id the agent was trained on")
    parser.add_argument("--vx", type=float, default=1.5, help="commanded forward speed, m/s")
    parser.add_argument("--episodes", type=int, default=5, help="episodes (seeds 0, 1, ...)")
    parser.add_argument("--settle", type=float, default=2.0, help="seconds left out, second figure")
    args = parser.parse_args()

    result = evaluate_agent(
        args.checkpoint, env_id=args.env, speeds=(args.vx,), episodes=args.episodes
    )
    skip = int(args.settle * POLICY_RATE)
    print(f"commanded vx {args.vx} m/s; mean vx of each second, then mean |vx err|")
    for seed, record in enumerate(result.records[args.vx]):
        vx = np.array(record.velocity)[:, 0]
        seconds = " ".join(
            f"{vx[i : i + POLICY_RATE].mean():.2f}" for i in range(0, len(vx), POLICY_RATE)
        )
        error = np.abs(vx - args.vx)
        late = f"{error[skip:].mean():.3f}" if len(vx) > skip else "-"
        fell = " (fell)" if record.fell else ""
        settled = f"after {args.settle:g} s {late}"
        print(f"seed {seed}: {seconds} | whole {error.mean():.3f} | {settled}{fell}")


if __name__ == "__main__":
    main()
