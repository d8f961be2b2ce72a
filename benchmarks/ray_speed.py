"""RayVecEnv against SubprocVecEnv on this machine (issue: scale out).

Run: ``MENAGERIE_ROOT=../shared/menagerie python benchmarks/ray_speed.py``

Steps ``CassieWalk-v0`` under small random actions and prints samples per second for 2 envs
in SubprocVecEnv, in RayVecEnv with 1 actor holding both, and with 2 actors of one env each
(local Ray on loopback, 2 logical CPUs).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import ray
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv

import sb3_gaits  # noqa: F401
from sb3_gaits.ray_vec_env import RayVecEnv


def rate(venv, n_steps: int) -> float:
    rng = np.random.default_rng(0)
    venv.reset()
    for _ in range(20):  # warm-up
        venv.step(rng.uniform(-0.1, 0.1, (venv.num_envs, 30)))
    start = time.perf_counter()
    for _ in range(n_steps):
        venv.step(rng.uniform(-0.1, 0.1, (venv.num_envs, 30)))
    elapsed = time.perf_counter() - start
    venv.close()
    return n_steps * venv.num_envs / elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=1500)
    args = parser.parse_args()
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    cases = [
        (
            "SubprocVecEnv, 2 envs",
            lambda: make_vec_env("CassieWalk-v0", 2, seed=0, vec_env_cls=SubprocVecEnv),
        ),
        (
            "RayVecEnv, 2 envs in 1 actor",
            lambda: make_vec_env(
                "CassieWalk-v0",
                2,
                seed=0,
                vec_env_cls=RayVecEnv,
                vec_env_kwargs={"envs_per_actor": 2},
            ),
        ),
        (
            "RayVecEnv, 2 actors of 1 env",
            lambda: make_vec_env(
                "CassieWalk-v0",
                2,
                seed=0,
                vec_env_cls=RayVecEnv,
                vec_env_kwargs={"envs_per_actor": 1},
            ),
        ),
    ]
    for label, build in cases:
        print(f"{label:30s} {rate(build(), args.steps):7.1f} samples/s")
    ray.shutdown()


if __name__ == "__main__":
    main()
