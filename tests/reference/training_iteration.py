"""A fixed-seed training iteration of MirrorRecurrentPPO, and its recorded result.

``tests/test_training_iteration.py`` runs :func:`train_one_iteration` and compares the
parameters and normalization statistics with ``training_iteration.npz``, recorded by running
this file with the algorithm as it stood before its split into buffer, collectors and
``train()`` (commit 140d65e). Re-record only for a change that is meant to alter training:

    MENAGERIE_ROOT=../shared/menagerie python tests/reference/training_iteration.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import sb3_gaits  # noqa: F401  (registers the envs)
from sb3_gaits.actor_workers import ActorWorkerVecEnv
from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

RECORD = Path(__file__).with_suffix(".npz")
VEC_ENVS = {"dummy": DummyVecEnv, "actor-workers": ActorWorkerVecEnv}


def train_one_iteration(vec_env: str) -> dict[str, np.ndarray]:
    """One rollout and one update (2 envs x 128 steps, falls, timeouts, reward normalization and
    the mirror loss on) from seed 0: the policy's parameters and VecNormalize's statistics."""
    th.set_num_threads(1)  # the same arithmetic however many cores the machine has
    venv = make_vec_env(
        "CassieWalk-v0",
        n_envs=2,
        seed=0,
        env_kwargs={"max_episode_steps": 40},
        vec_env_cls=VEC_ENVS[vec_env],
    )
    venv = VecNormalize(venv, norm_reward=True)
    model = MirrorRecurrentPPO(
        "PDGainLstmPolicy",
        venv,
        n_steps=128,
        trajectories_per_batch=4,
        max_trajectory_length=50,
        n_epochs=2,
        learning_rate=1e-3,
        seed=0,
        policy_kwargs=dict(lstm_hidden_size=16, n_lstm_layers=2),
    )
    try:
        model.learn(256)
    finally:
        venv.close()
    result = {f"{vec_env}/{k}": v.cpu().numpy() for k, v in model.policy.state_dict().items()}
    for name, rms in (("obs_rms", venv.obs_rms), ("ret_rms", venv.ret_rms)):
        result[f"{vec_env}/{name}.mean"] = np.asarray(rms.mean)
        result[f"{vec_env}/{name}.var"] = np.asarray(rms.var)
    result[f"{vec_env}/num_timesteps"] = np.asarray(model.num_timesteps)
    return result


if __name__ == "__main__":
    record: dict[str, np.ndarray] = {}
    for name in VEC_ENVS:
        record.update(train_one_iteration(name))
    np.savez_compressed(RECORD, **record)
    print(f"wrote {len(record)} arrays to {RECORD}")
