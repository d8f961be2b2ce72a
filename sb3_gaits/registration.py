"""Gymnasium registration of the Cassie gait environments.

Kept free of MuJoCo imports, so that ``import sb3_gaits`` registers the ids without loading
the simulator (and ``MUJOCO_GL`` can still be chosen after it).
"""

from __future__ import annotations

import gymnasium as gym

from sb3_gaits.rewards import GAITS

#: The paper's trajectory length, in policy steps.
MAX_EPISODE_STEPS = 300
_FACTORY = "sb3_gaits.envs.factory"


def _per_gait_id(name: str) -> str:
    return f"Cassie{name.capitalize()}-v0"


#: Every registered id: the two main ones, then one per gait preset (one rl-zoo entry each).
ENV_IDS: list[str] = ["CassieGait-v0", "CassieMultiGait-v0", *map(_per_gait_id, GAITS)]


def register_envs() -> None:
    """Register every id in :data:`ENV_IDS` (idempotent)."""
    specs = {
        "CassieGait-v0": (f"{_FACTORY}:make_cassie_gait_env", {}),
        "CassieMultiGait-v0": (f"{_FACTORY}:make_cassie_multi_gait_env", {}),
    }
    for name in GAITS:
        specs[_per_gait_id(name)] = (f"{_FACTORY}:make_cassie_gait_env", {"gait": name})
    for env_id, (entry_point, kwargs) in specs.items():
        if env_id not in gym.registry:
            gym.register(
                env_id, entry_point=entry_point, kwargs=kwargs, max_episode_steps=MAX_EPISODE_STEPS
            )
