"""The phase reward measurements q_i of the paper's Appendix table, and the multi-gait terms.

Every measurement uses the kernel 1 - exp(-k * x) with x >= 0, so it lies in [0, 1): a cost
that saturates. Coefficients (the sign and the phase) are applied in
:mod:`sb3_gaits.rewards.composition`, not here. Pure numpy: inputs may be batched on leading
axes; vector quantities (forces, actions, torques) reduce over the last axis.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def _norm(x: ArrayLike) -> Array:
    return np.linalg.norm(np.asarray(x, dtype=np.float64), axis=-1)


def omega(swing_ratio: ArrayLike) -> Array:
    """Locomotion weight omega = 1 / (1 + exp(-50 (r_swing - 0.15))) (paper Appendix).

    Close to 1 for swing ratios in [0.35, 0.7], close to 0 in the standing region r_swing ~ 0.
    """
    return 1.0 / (1.0 + np.exp(-50.0 * (np.asarray(swing_ratio, dtype=np.float64) - 0.15)))


def q_foot_force(force: ArrayLike, omega: ArrayLike = 1.0) -> Array:
    """q_frc = 1 - exp(-omega * ||raw_foot_frc||^2 / 100) (Appendix table), force in N.

    :param force: contact force vector(s) of one foot, shape (..., 3).
    :param omega: locomotion weight, see :func:`omega`.
    """
    return 1.0 - np.exp(-np.asarray(omega) * _norm(force) ** 2 / 100.0)


def q_foot_speed(velocity: ArrayLike, omega: ArrayLike = 1.0) -> Array:
    """q_spd = 1 - exp(-2 * omega * ||raw_foot_spd||^2) (Appendix table), velocity in m/s.

    :param velocity: linear velocity vector(s) of one foot, shape (..., 3).
    :param omega: locomotion weight, see :func:`omega`.
    """
    return 1.0 - np.exp(-2.0 * np.asarray(omega) * _norm(velocity) ** 2)


def q_speed_error(desired: ArrayLike, actual: ArrayLike, omega: ArrayLike = 1.0) -> Array:
    """q_xdot / q_ydot = 1 - exp(-2 * omega * |desired - actual|) (Appendix table), in m/s."""
    error = np.abs(np.asarray(desired, dtype=np.float64) - np.asarray(actual, dtype=np.float64))
    return 1.0 - np.exp(-2.0 * np.asarray(omega) * error)


def q_orientation(quat: ArrayLike, quat_desired: ArrayLike) -> Array:
    """q_orientation = 1 - exp(-3 * (1 - (quat_actual . quat_des)^2)) (Appendix table).

    The squared dot product makes q and -q (the same rotation) equally good.

    :param quat: unit quaternion(s) (w, x, y, z), shape (..., 4).
    :param quat_desired: desired unit quaternion(s), shape (..., 4).
    """
    dot = np.sum(np.asarray(quat, dtype=np.float64) * np.asarray(quat_desired), axis=-1)
    return 1.0 - np.exp(-3.0 * (1.0 - dot**2))


def q_action_diff(action: ArrayLike, previous_action: ArrayLike) -> Array:
    """q_action_diff = 1 - exp(-5 * ||a_t - a_{t-1}||) (Appendix table)."""
    diff = np.asarray(action, dtype=np.float64) - np.asarray(previous_action, dtype=np.float64)
    return 1.0 - np.exp(-5.0 * _norm(diff))


def q_torque(torque: ArrayLike) -> Array:
    """q_torque = 1 - exp(-0.05 * ||tau||) (Appendix table), joint torques in N*m."""
    return 1.0 - np.exp(-0.05 * _norm(torque))


def q_pelvis_acc(angular_velocity: ArrayLike, linear_acceleration: ArrayLike) -> Array:
    """q_pelvis_acc = 1 - exp(-0.1 * (||pelvis_rot|| + ||pelvis_acc||)) (Appendix table).

    :param angular_velocity: pelvis rotational velocity, rad/s, shape (..., 3).
    :param linear_acceleration: pelvis translational acceleration without gravity, m/s^2.
    """
    return 1.0 - np.exp(-0.1 * (_norm(angular_velocity) + _norm(linear_acceleration)))


def q_hop_symmetry(err_sym: ArrayLike, theta_left: ArrayLike, theta_right: ArrayLike) -> Array:
    """q_hop_sym = 1 - exp(-err_sym * exp(-5 |sin(2 pi (theta_left - theta_right))|)) (Appendix).

    Active only when the offsets nearly match (hopping); ``err_sym`` is the distance between the
    feet in the sagittal and transverse planes, in m.
    """
    gate = np.exp(
        -5.0 * np.abs(np.sin(2.0 * np.pi * (np.asarray(theta_left) - np.asarray(theta_right))))
    )
    return 1.0 - np.exp(-np.asarray(err_sym, dtype=np.float64) * gate)


def q_standing_cost(err_sym: ArrayLike, action_diff: ArrayLike) -> Array:
    """q_standing_cost = 1 - exp(-(err_sym + 20 * q_action_diff)) (Appendix).

    :param err_sym: foot distance in the sagittal and transverse planes, m.
    :param action_diff: the measurement :func:`q_action_diff` of this step.
    """
    return 1.0 - np.exp(-(np.asarray(err_sym, dtype=np.float64) + 20.0 * np.asarray(action_diff)))
