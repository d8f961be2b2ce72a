"""Where does a policy's speed error come from: the speed-up from rest, or the steady gait?

Runs the bar's evaluation episodes (``sb3_gaits.evaluation.evaluate_agent``: deterministic,
randomization on, each episode from rest) at one commanded vx and prints, per episode, the
mean forward speed of each second, the whole-episode mean |vx - command| (the bar's figure),
and that figure split in three: what the first ``--settle`` seconds add to it ("start"), and,
after them, the offset of the settled mean speed from the command ("bias") and the speed's
swing about its own mean within each stride ("in-stride", mean |vx - settled mean|). With a
perfect mean speed the bar's figure is still start + (1 - settle share) x in-stride. The bar
keeps the whole-episode figure; this only shows where it comes from.

Run: ``MENAGERIE_ROOT=../shared/menagerie python docs/training/scripts/speed_trace.py CHECKPOINT``
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import sb3_gaits  # noqa: F401  (registers the envs)
from sb3_gaits.evaluation import evaluate_agent, replay_env_kwargs
from sb3_gaits.run_folder import resolve_agent


def policy_steps_per_second(agent, env_id: str) -> int:
    """The policy rate the agent runs at: its env's ``render_fps`` under the keyword arguments
    it was trained with (a ``policy_rate`` among them, if any)."""
    agent, env_id = resolve_agent(agent, env_id)
    env = gym.make(env_id, **replay_env_kwargs(agent, env_id))
    rate = round(env.unwrapped.metadata["render_fps"])
    env.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", help="model .zip (its VecNormalize stats beside it)")
    parser.add_argument("--env", default="CassieWalk-v0", help="env id the agent was trained on")
    parser.add_argument(
        "--gait",
        default=None,
        help="commanded gait (a multi-gait agent's, e.g. run); default: its own",
    )
    parser.add_argument("--vx", type=float, default=1.5, help="commanded forward speed, m/s")
    parser.add_argument("--episodes", type=int, default=5, help="episodes (seeds S, S + 1, ...)")
    parser.add_argument("--seed", type=int, default=0, help="first episode's seed")
    parser.add_argument("--settle", type=float, default=2.0, help="seconds left out, second figure")
    args = parser.parse_args()

    result = evaluate_agent(
        args.checkpoint,
        env_id=args.env,
        gait=args.gait,
        speeds=(args.vx,),
        episodes=args.episodes,
        seed=args.seed,
    )
    rate = policy_steps_per_second(args.checkpoint, args.env)
    skip = int(args.settle * rate)
    print(
        f"{args.gait or 'its gait'} at commanded vx {args.vx} m/s; "
        "mean vx of each second, then mean |vx err|"
    )
    for seed, record in enumerate(result.records[args.vx], start=args.seed):
        vx = np.array(record.velocity)[:, 0]
        seconds = " ".join(f"{vx[i : i + rate].mean():.2f}" for i in range(0, len(vx), rate))
        error = np.abs(vx - args.vx)
        fell = " (fell)" if record.fell else ""
        if len(vx) <= skip:
            print(f"seed {seed}: {seconds} | whole {error.mean():.3f}{fell}")
            continue
        settled = vx[skip:]
        split = (
            f"start {error[:skip].sum() / len(vx):.3f}, "
            f"bias {abs(settled.mean() - args.vx):.3f}, "
            f"in-stride {np.abs(settled - settled.mean()).mean():.3f}"
        )
        late = f"after {args.settle:g} s {error[skip:].mean():.3f}"
        print(f"seed {seed}: {seconds} | whole {error.mean():.3f} | {late} | {split}{fell}")


if __name__ == "__main__":
    main()
