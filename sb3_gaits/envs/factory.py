"""Building the registered Cassie gait environments from their two layers."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

from sb3_gaits.envs.cassie import CassieEnv
from sb3_gaits.envs.gait_wrapper import PeriodicGaitWrapper
from sb3_gaits.envs.multi_gait import MultiGaitWrapper, multi_gait_spec
from sb3_gaits.rewards import GaitSpec, RewardWeights, make_gait
from sb3_gaits.rewards.terms import (
    OMEGA_SCALED_TERMS,
    PAPER_FOOT_FORCE_EXPONENT,
    PAPER_FOOT_FORCE_SCALE,
    PAPER_SPEED_ERROR_SCALE,
)


def make_cassie_gait_env(
    gait: str | GaitSpec = "walk",
    weights: RewardWeights | Mapping[str, float] | None = None,
    random_start_phase: bool = True,
    foot_force_scale: float = PAPER_FOOT_FORCE_SCALE,
    period: float | None = None,
    speed_error_scale: float = PAPER_SPEED_ERROR_SCALE,
    omega_scaled: Sequence[str] = OMEGA_SCALED_TERMS,
    foot_force_exponent: float = PAPER_FOOT_FORCE_EXPONENT,
    **cassie_kwargs: Any,
) -> PeriodicGaitWrapper:
    """:class:`CassieEnv` under :class:`PeriodicGaitWrapper` (``CassieGait-v0``).

    :param gait: preset name or :class:`GaitSpec`.
    :param weights: reward group weights (:class:`RewardWeights` or a mapping of some of
        its fields).
    :param random_start_phase: start episodes at a random cycle time.
    :param foot_force_scale: force scale of q_frc, N (see :class:`PeriodicGaitWrapper`).
    :param period: cycle period in seconds, replacing the gait's own (``None`` keeps it): the
        same phases at another cadence, e.g. ``period=0.6`` for a quicker walk.
    :param speed_error_scale: speed error scale of q_xdot and q_ydot, m/s (see
        :class:`PeriodicGaitWrapper`).
    :param omega_scaled: the measurements omega scales (see :class:`PeriodicGaitWrapper`).
    :param foot_force_exponent: the power of ||f|| / scale in q_frc (see
        :class:`PeriodicGaitWrapper`).
    :param cassie_kwargs: :class:`CassieEnv` arguments (``dynamics_randomization``,
        ``command``, ``reset_noise_scale``, ``render_mode``, ``physics_dt``, ...).
    """
    spec = make_gait(gait)
    if period is not None:
        # GaitSpec validates the period, so a bad one fails here with its message.
        spec = dataclasses.replace(spec, period=period)
    if spec.swing_ratio == 0.0 and cassie_kwargs.get("command") is None:
        cassie_kwargs["command"] = (0.0, 0.0)  # a standing gait is commanded to stay put
    return PeriodicGaitWrapper(
        CassieEnv(**cassie_kwargs),
        spec,
        weights,
        random_start_phase,
        foot_force_scale=foot_force_scale,
        speed_error_scale=speed_error_scale,
        omega_scaled=omega_scaled,
        foot_force_exponent=foot_force_exponent,
    )


def make_cassie_multi_gait_env(
    gait: str | GaitSpec | None = None,
    weights: RewardWeights | Mapping[str, float] | None = None,
    multi_gait_kwargs: dict[str, Any] | None = None,
    period: float | None = None,
    foot_force_scale: float = PAPER_FOOT_FORCE_SCALE,
    speed_error_scale: float = PAPER_SPEED_ERROR_SCALE,
    omega_scaled: Sequence[str] = OMEGA_SCALED_TERMS,
    foot_force_exponent: float = PAPER_FOOT_FORCE_EXPONENT,
    **cassie_kwargs: Any,
) -> MultiGaitWrapper:
    """:class:`CassieEnv` under :class:`MultiGaitWrapper` (``CassieMultiGait-v0``).

    :param gait: None draws gaits per episode and switches them mid-episode (training); a
        name of ``MULTI_GAIT_NAMES`` (stand, walk, run, hop, gallop) or a two-phase
        :class:`GaitSpec` commands that gait alone.
    :param weights: reward group weights (:class:`RewardWeights` or a mapping of some of
        its fields).
    :param multi_gait_kwargs: :class:`MultiGaitWrapper` arguments (sampling ranges, ...).
    :param period: cycle period in seconds of the commanded gait (``gait=``, and those
        ``set_gait`` commands), replacing its own (``None`` keeps it), as for
        ``CassieGait-v0``: e.g. ``period=0.7`` to judge an agent at another cadence.
    :param foot_force_scale: force scale of q_frc, N (see :class:`PeriodicGaitWrapper`).
    :param speed_error_scale: speed error scale of q_xdot and q_ydot, m/s (see
        :class:`PeriodicGaitWrapper`).
    :param omega_scaled: the measurements omega scales (see :class:`PeriodicGaitWrapper`).
    :param foot_force_exponent: the power of ||f|| / scale in q_frc (see
        :class:`PeriodicGaitWrapper`).
    :param cassie_kwargs: :class:`CassieEnv` arguments.
    """
    # The transition penalties measure the distance between the feet.
    cassie_kwargs.setdefault("measure_foot_position", True)
    if gait is not None:
        multi_gait_spec(gait)  # a gait this env cannot take fails before the model loads
    if period is not None:
        multi_gait_kwargs = {**(multi_gait_kwargs or {}), "period": period}
    return MultiGaitWrapper(
        CassieEnv(**cassie_kwargs),
        weights,
        gait,
        foot_force_scale=foot_force_scale,
        speed_error_scale=speed_error_scale,
        omega_scaled=omega_scaled,
        foot_force_exponent=foot_force_exponent,
        **(multi_gait_kwargs or {}),
    )
