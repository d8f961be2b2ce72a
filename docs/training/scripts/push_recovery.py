"""Can a walk policy handle forward momentum? A diagnostic for the walk run's stall.

Runs the deterministic policy from rest and from a start with the whole robot moving forward
at ``--push`` m/s (added to the pelvis velocity after the reset), at each ``--commands`` vx,
for ``--seeds`` episodes of ``--steps`` steps (randomization on), and prints per episode the
steps it lasted, its mean forward speed and whether it fell.

Run: ``MENAGERIE_ROOT=../shared/menagerie python docs/training/scripts/push_recovery.py CHECKPOINT``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import sb3_gaits  # noqa: F401  (registers the envs)
from sb3_gaits.evaluation import make_eval_env, replay_env_kwargs
from sb3_gaits.ppo_mirror import MirrorRecurrentPPO
from sb3_gaits.run_folder import find_vecnormalize


def run_episode(model, env, seed: int, push: float, steps: int) -> tuple[int, float, bool]:
    env.seed(seed)
    obs = env.reset()
    if push:
        base = env.venv.envs[0].unwrapped
        base.data.qvel[0] += push  # the observation has no pelvis velocity: nothing to redo
    state, start, vx = None, np.ones(1, dtype=bool), []
    info = {}
    for _ in range(steps):
        action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
        obs, _, start, infos = env.step(action)
        info = infos[0]
        vx.append(info["pelvis_velocity"][0])
        if start[0]:
            break
    return len(vx), float(np.mean(vx)), bool(info.get("fell"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--env", default="CassieWalk-v0")
    parser.add_argument("--push", type=float, default=0.6, help="forward start speed, m/s")
    parser.add_argument("--commands", type=float, nargs="+", default=[0.0, 1.0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()

    model = MirrorRecurrentPPO.load(args.checkpoint, device="cpu")
    stats = find_vecnormalize(args.checkpoint, args.env)
    # From rest but for the explicit push: the run's own moving starts would blur it.
    trained_with = replay_env_kwargs(args.checkpoint, args.env)
    for command in args.commands:
        for push in (0.0, args.push):
            kwargs = dict(trained_with, command=(command, 0.0), max_episode_steps=args.steps)
            env = make_eval_env(args.env, kwargs, stats)
            episodes = [run_episode(model, env, s, push, args.steps) for s in range(args.seeds)]
            env.close()
            shown = ", ".join(
                f"{n} steps vx {v:+.2f}{' fell' if f else ''}" for n, v, f in episodes
            )
            print(f"command {command:.1f} m/s, start {push:.1f} m/s: {shown}", flush=True)


if __name__ == "__main__":
    main()
