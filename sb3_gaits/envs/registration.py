"""Gymnasium registration of the Cassie gait environments."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from sb3_gaits.envs.cassie import CassieEnv
from sb3_gaits.envs.gait_wrapper import PeriodicGaitWrapper
from sb3_gaits.envs.multi_gait import MultiGaitWrapper
from sb3_gaits.rewards import GAITS, GaitSpec, RewardWeights, make_gait

#: The paper's trajectory length, in policy steps.
MAX_EPISODE_STEPS = 300


def make_cassie_gait_env(
    gait: str | GaitSpec = "walk",
    weights: RewardWeights | None = None,
    random_start_phase: bool = True,
    **cassie_kwargs: Any,
) -> PeriodicGaitWrapper:
    """:class:`CassieEnv` under :class:`PeriodicGaitWrapper` (``CassieGait-v0``).

    :param gait: preset name or :class:`GaitSpec`.
    :param weights: reward group weights.
    :param random_start_phase: start episodes at a random cycle time.
    :param cassie_kwargs: :class:`CassieEnv` arguments (``dynamics_randomization``,
        ``command``, ``reset_noise_scale``, ``render_mode``, ``physics_dt``, ...).
    """
    spec = make_gait(gait)
    if spec.swing_ratio == 0.0 and cassie_kwargs.get("command") is None:
        cassie_kwargs["command"] = (0.0, 0.0)  # a standing gait is commanded to stay put
    return PeriodicGaitWrapper(CassieEnv(**cassie_kwargs), spec, weights, random_start_phase)


def make_cassie_multi_gait_env(
    weights: RewardWeights | None = None,
    multi_gait_kwargs: dict[str, Any] | None = None,
    **cassie_kwargs: Any,
) -> MultiGaitWrapper:
    """:class:`CassieEnv` under :class:`MultiGaitWrapper` (``CassieMultiGait-v0``).

    :param weights: reward group weights.
    :param multi_gait_kwargs: :class:`MultiGaitWrapper` arguments (sampling ranges, ...).
    :param cassie_kwargs: :class:`CassieEnv` arguments.
    """
    return MultiGaitWrapper(CassieEnv(**cassie_kwargs), weights, **(multi_gait_kwargs or {}))


def _per_gait_id(name: str) -> str:
    return f"Cassie{name.capitalize()}-v0"


#: Every registered id: the two main ones, then one per gait preset (one rl-zoo entry each).
ENV_IDS: list[str] = ["CassieGait-v0", "CassieMultiGait-v0", *map(_per_gait_id, GAITS)]


def register_envs() -> None:
    """Register every id in :data:`ENV_IDS` (idempotent)."""
    module = __name__
    specs = {
        "CassieGait-v0": (f"{module}:make_cassie_gait_env", {}),
        "CassieMultiGait-v0": (f"{module}:make_cassie_multi_gait_env", {}),
    }
    for name in GAITS:
        specs[_per_gait_id(name)] = (f"{module}:make_cassie_gait_env", {"gait": name})
    for env_id, (entry_point, kwargs) in specs.items():
        if env_id not in gym.registry:
            gym.register(
                env_id, entry_point=entry_point, kwargs=kwargs, max_episode_steps=MAX_EPISODE_STEPS
            )
