"""Does a run's reward prefer one agent's gait to another's? Score both by the same reward.

Runs each agent in ``CassieMultiGait-v0`` with the env keyword arguments a multi-gait
checkpoint was trained with at its sample count (its reward weights, force scale and exponent,
speed kernel, physics rate), a fixed gait and command, randomization on, each episode from
rest, and prints each ``reward_<name>`` component's mean per step and the total. Each agent
acts on its own normalization statistics, so a single-gait agent whose gait has two phases
(its observation is laid out as the multi-gait env's) can be scored by the multi-gait reward.

A policy that earns less than another agent's gait under its own reward sits in a local optimum
the reward does not hold it in; one that earns more is held there by the reward.

``--env-kwargs`` changes some of those keywords, to ask how a changed reward would score the
same gaits, e.g. ``weights:"{'cmd': 1.0, 'bipedal': 1.5}"``, a stage not yet trained. They
apply as a schedule stage's do: a nested mapping merges key by key, so
``multi_gait_kwargs:"{'family_weights': {'walk': {'cmd': 4.5}}}"`` keeps the checkpoint's other
multi-gait keywords and families.

Run: ``MENAGERIE_ROOT=../shared/menagerie python docs/training/scripts/reward_of_gait.py
MULTI_CHECKPOINT AGENT [AGENT ...] --gait hop --vx 0 [--env-kwargs KEY:VALUE ...]``
"""

from __future__ import annotations

import argparse

import numpy as np
from rl_zoo3.utils import StoreDict

import sb3_gaits  # noqa: F401  (registers the envs)
from sb3_gaits.evaluation import make_eval_env, replay_env_kwargs
from sb3_gaits.run_folder import find_vecnormalize, resolve_agent
from sb3_gaits.schedule import merged
from sb3_gaits.zoo import load_model

ENV_ID = "CassieMultiGait-v0"


def mean_reward_components(
    agent, env_kwargs: dict, episodes: int, steps: int
) -> tuple[dict[str, float], int]:
    """Mean of each ``reward_<name>`` and of the total over every step of ``episodes``
    deterministic episodes (seeds 0, 1, ...); also the number of episodes that fell."""
    agent, env_id = resolve_agent(agent, None)
    model = load_model(agent, "agent")
    env = make_eval_env(
        ENV_ID, dict(env_kwargs, max_episode_steps=steps), find_vecnormalize(agent, env_id)
    )
    sums: dict[str, float] = {}
    count, falls = 0, 0
    for seed in range(episodes):
        env.seed(seed)
        obs, state, start = env.reset(), None, np.ones(1, dtype=bool)
        for _ in range(steps):
            action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
            obs, reward, done, infos = env.step(action)
            start = done
            for name, value in infos[0].items():
                if name.startswith("reward_"):
                    sums[name] = sums.get(name, 0.0) + float(value)
            sums["total"] = sums.get("total", 0.0) + float(reward[0])
            count += 1
            if done[0]:
                # a fall as GaitRecord and the bar count one, not the time limit
                falls += bool(infos[0].get("fell") or infos[0].get("physics_error"))
                break
    env.close()
    return {name: total / count for name, total in sums.items()}, falls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("multi_checkpoint", help="the multi-gait checkpoint whose reward scores")
    parser.add_argument("agents", nargs="+", help="agents to score (model .zip or run folder)")
    parser.add_argument("--gait", default="hop", help="the gait commanded (default: hop)")
    parser.add_argument("--vx", type=float, default=0.0, help="commanded vx, m/s (default: 0)")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--steps", type=int, default=400, help="policy steps per episode")
    parser.add_argument(
        "--env-kwargs",
        nargs="+",
        action=StoreDict,
        default={},
        help="env keywords changing the checkpoint's own, as a schedule stage does (KEY:VALUE)",
    )
    args = parser.parse_args()

    scored_by = replay_env_kwargs(resolve_agent(args.multi_checkpoint, ENV_ID)[0], ENV_ID)
    env_kwargs = {
        **merged(scored_by, args.env_kwargs),
        "gait": args.gait,
        "command": (args.vx, 0.0),
        "dynamics_randomization": True,
    }
    results = {
        agent: mean_reward_components(agent, env_kwargs, args.episodes, args.steps)
        for agent in args.agents
    }
    names = sorted({name for means, _ in results.values() for name in means})
    changed = f", with {args.env_kwargs}" if args.env_kwargs else ""
    print(f"{args.gait} at vx {args.vx} m/s, scored by {args.multi_checkpoint}'s reward{changed}")
    for agent, (means, falls) in results.items():
        print(f"\n{agent} ({falls} of {args.episodes} episodes fell)")
        for name in names:
            print(f"  {name:26s} {means.get(name, float('nan')):8.4f}")


if __name__ == "__main__":
    main()
