"""What a step's ``info`` costs to send from an actor worker to the trainer.

Run: ``MENAGERIE_ROOT=../shared/menagerie python benchmarks/info_transfer.py``

An actor worker (``ActorWorkerVecEnv``) sends its 25,000 steps' infos back as one
``PackedInfos``: a column per key, so that pickling costs a few microseconds a step. A key the
packer cannot make a column of stays in every step's dict, and a step record that does not
pack field by field is pickled whole each step. This steps each env (zero actions, resets at
episode ends), then times, in alternating rounds of one run, the trip of the same infos two
ways, pack (or not), pickle, unpickle and unpack (or not):

- ``columns``: ``PackedInfos`` of the infos as the env gives them;
- ``per step``: the list of info dicts pickled as it is, what every key that does not pack
  costs (the actor workers' fallback for it);

and prints which keys stayed per step.
"""

from __future__ import annotations

import argparse
import pickle
import time

import gymnasium as gym
import numpy as np

import sb3_gaits  # noqa: F401  (registers the envs)
from sb3_gaits.actor_workers import PackedInfos

ENVS = {
    "CassieWalk-v0": {},
    "CassieMultiGait-v0": {},
    "CassieGait-v0 (skip)": {"gait": "skip"},
}


def step_infos(env_id: str, env_kwargs: dict, n_steps: int) -> list[dict]:
    env = gym.make(env_id.split(" ")[0], **env_kwargs)
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape)
    infos = []
    for _ in range(n_steps):
        *_, terminated, truncated, info = env.step(zero)
        infos.append(info)
        if terminated or truncated:
            env.reset()
    env.close()
    return infos


def trip_columns(infos: list[dict]) -> float:
    start = time.perf_counter()
    pickle.loads(pickle.dumps(PackedInfos.pack(infos))).unpack()
    return time.perf_counter() - start


def trip_per_step(infos: list[dict]) -> float:
    start = time.perf_counter()
    pickle.loads(pickle.dumps(infos))
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=2000, help="steps of each env")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    print(f"per step, median of {args.rounds} rounds of {args.steps} steps:")
    for env_id, env_kwargs in ENVS.items():
        infos = step_infos(env_id, env_kwargs, args.steps)
        packed = PackedInfos.pack(infos)
        left = sorted({key for rest in packed.extras.values() for key in rest})
        columns, per_step = [], []
        for _ in range(args.rounds):
            columns.append(trip_columns(infos) / len(infos))
            per_step.append(trip_per_step(infos) / len(infos))
        c, p = float(np.median(columns)) * 1e6, float(np.median(per_step)) * 1e6
        print(
            f"  {env_id:22s} columns {c:6.1f} us   per step {p:6.1f} us   ({p / c:.1f}x)   "
            f"{len(pickle.dumps(packed)) / len(infos):.0f} bytes a step packed; "
            f"left per step: {', '.join(left) or 'nothing'}"
        )


if __name__ == "__main__":
    main()
