"""The phase reward measurements q_i of the paper's Appendix table, and the multi-gait terms.

Every measurement uses the kernel 1 - exp(-k * x) with x >= 0, so it lies in [0, 1): a cost
that saturates. Coefficients (the sign and the phase) are applied in
:mod:`sb3_gaits.rewards.composition`, not here. Pure numpy: inputs may be batched on leading
axes; vector quantities (forces, actions, torques) reduce over the last axis.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

# Rates k of the kernels 1 - exp(-k x), Appendix table. One place, shared by the per-term
# functions below and by the one-call :func:`step_measurements` the environments use.
# Foot force, times omega, as a scale: the Appendix's ||f||^2 / 100 is (||f|| / 10 N)^2. At
# Cassie's weight (~330 N; 100-200 N on a loaded foot) that kernel is flat (q_frc = 1 - e^-100),
# so only a fully unloaded foot changes the reward; the training configs use a larger scale
# (docs/training/walk.md, "Foot-force scale").
PAPER_FOOT_FORCE_SCALE = 10.0  # N
SPEED_RATE = 2.0  # times omega, on ||v||^2
# Speed error, times omega, as a scale: the Appendix's rate 2 on |v_des - v| is |v_des - v| /
# 0.5 m/s. A larger scale keeps a large error (a start from rest) from saturating the kernel.
PAPER_SPEED_ERROR_SCALE = 0.5  # m/s
ORIENTATION_RATE = 3.0  # on 1 - (q . q_des)^2
ACTION_DIFF_RATE = 5.0  # on ||a_t - a_{t-1}||
TORQUE_RATE = 0.05  # on ||tau||
PELVIS_ACC_RATE = 0.10  # on ||pelvis_rot|| + ||pelvis_acc||


def _norm(x: ArrayLike) -> Array:
    return np.linalg.norm(np.asarray(x, dtype=np.float64), axis=-1)


def omega(swing_ratio: ArrayLike) -> Array:
    """Locomotion weight omega = 1 / (1 + exp(-50 (r_swing - 0.15))) (paper Appendix).

    Close to 1 for swing ratios in [0.35, 0.7], close to 0 in the standing region r_swing ~ 0.
    """
    return 1.0 / (1.0 + np.exp(-50.0 * (np.asarray(swing_ratio, dtype=np.float64) - 0.15)))


def q_foot_force(
    force: ArrayLike, omega: ArrayLike = 1.0, scale: float = PAPER_FOOT_FORCE_SCALE
) -> Array:
    """q_frc = 1 - exp(-omega * (||raw_foot_frc|| / scale)^2), force in N.

    The default scale, 10 N, is the Appendix table's ||raw_foot_frc||^2 / 100.

    :param force: contact force vector(s) of one foot, shape (..., 3).
    :param omega: locomotion weight, see :func:`omega`.
    :param scale: force (N) at which q_frc reaches 1 - 1/e.
    """
    return 1.0 - np.exp(-np.asarray(omega) * (_norm(force) / scale) ** 2)


def q_foot_speed(velocity: ArrayLike, omega: ArrayLike = 1.0) -> Array:
    """q_spd = 1 - exp(-2 * omega * ||raw_foot_spd||^2) (Appendix table), velocity in m/s.

    :param velocity: linear velocity vector(s) of one foot, shape (..., 3).
    :param omega: locomotion weight, see :func:`omega`.
    """
    return 1.0 - np.exp(-SPEED_RATE * np.asarray(omega) * _norm(velocity) ** 2)


def q_speed_error(
    desired: ArrayLike,
    actual: ArrayLike,
    omega: ArrayLike = 1.0,
    scale: float = PAPER_SPEED_ERROR_SCALE,
) -> Array:
    """q_xdot / q_ydot = 1 - exp(-omega * |desired - actual| / scale), in m/s.

    The default scale, 0.5 m/s, is the Appendix table's 1 - exp(-2 * omega * |error|).

    :param scale: speed error (m/s, at omega = 1) at which q reaches 1 - 1/e.
    """
    error = np.abs(np.asarray(desired, dtype=np.float64) - np.asarray(actual, dtype=np.float64))
    return 1.0 - np.exp(-np.asarray(omega) * error / scale)


def q_orientation(quat: ArrayLike, quat_desired: ArrayLike) -> Array:
    """q_orientation = 1 - exp(-3 * (1 - (quat_actual . quat_des)^2)) (Appendix table).

    The squared dot product makes q and -q (the same rotation) equally good.

    :param quat: unit quaternion(s) (w, x, y, z), shape (..., 4).
    :param quat_desired: desired unit quaternion(s), shape (..., 4).
    """
    dot = np.sum(np.asarray(quat, dtype=np.float64) * np.asarray(quat_desired), axis=-1)
    return 1.0 - np.exp(-ORIENTATION_RATE * (1.0 - dot**2))


def q_action_diff(action: ArrayLike, previous_action: ArrayLike) -> Array:
    """q_action_diff = 1 - exp(-5 * ||a_t - a_{t-1}||) (Appendix table)."""
    diff = np.asarray(action, dtype=np.float64) - np.asarray(previous_action, dtype=np.float64)
    return 1.0 - np.exp(-ACTION_DIFF_RATE * _norm(diff))


def q_torque(torque: ArrayLike) -> Array:
    """q_torque = 1 - exp(-0.05 * ||tau||) (Appendix table), joint torques in N*m."""
    return 1.0 - np.exp(-TORQUE_RATE * _norm(torque))


def q_pelvis_acc(angular_velocity: ArrayLike, linear_acceleration: ArrayLike) -> Array:
    """q_pelvis_acc = 1 - exp(-0.1 * (||pelvis_rot|| + ||pelvis_acc||)) (Appendix table).

    :param angular_velocity: pelvis rotational velocity, rad/s, shape (..., 3).
    :param linear_acceleration: pelvis translational acceleration without gravity, m/s^2.
    """
    return 1.0 - np.exp(-PELVIS_ACC_RATE * (_norm(angular_velocity) + _norm(linear_acceleration)))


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


def step_measurements(
    foot_force: NDArray,
    foot_velocity: NDArray,
    command: NDArray,
    pelvis_velocity: NDArray,
    pelvis_orientation: NDArray,
    target_orientation: NDArray,
    action: NDArray,
    previous_action: NDArray,
    torque: NDArray,
    angular_velocity: NDArray,
    linear_acceleration: NDArray,
    omega: float = 1.0,
    foot_force_scale: float = PAPER_FOOT_FORCE_SCALE,
    speed_error_scale: float = PAPER_SPEED_ERROR_SCALE,
) -> Array:
    """All Appendix measurements of one step, for one robot (not batched).

    The same numbers as the per-term functions above (tests check it) in plain Python floats:
    environments evaluate it every step on a handful of 2- and 3-vectors, where each numpy
    call costs more than the arithmetic (measured: 9.5 against 20 us a call).

    :param foot_force: (2, 3) contact force of the left and right foot, N.
    :param foot_velocity: (2, 3) linear velocity of each foot, m/s.
    :param command: desired (vx, vy), m/s.
    :param pelvis_velocity: pelvis linear velocity (vx, vy, ...), m/s.
    :param pelvis_orientation: pelvis quaternion (w, x, y, z).
    :param target_orientation: desired quaternion.
    :param action: this step's action; ``previous_action`` the last one.
    :param torque: joint or motor torques, N*m.
    :param angular_velocity: pelvis rotational velocity, rad/s.
    :param linear_acceleration: pelvis translational acceleration without gravity, m/s^2.
    :param omega: locomotion weight, see :func:`omega`.
    :param foot_force_scale: force scale of q_frc, N (see :func:`q_foot_force`).
    :param speed_error_scale: speed error scale of q_xdot and q_ydot, m/s (see
        :func:`q_speed_error`).
    :return: array of 10 q values: force left, force right, speed left, speed right, x speed,
        y speed, orientation, action difference, torque, pelvis acceleration.
    """
    (f0, f1, f2), (g0, g1, g2) = np.asarray(foot_force).tolist()
    (u0, u1, u2), (v0, v1, v2) = np.asarray(foot_velocity).tolist()
    q0, q1, q2, q3 = np.asarray(pelvis_orientation).tolist()
    t0, t1, t2, t3 = np.asarray(target_orientation).tolist()
    dot = q0 * t0 + q1 * t1 + q2 * t2 + q3 * t3
    diff = np.subtract(action, previous_action)
    torque = np.asarray(torque, dtype=np.float64)
    w0, w1, w2 = np.asarray(angular_velocity).tolist()
    a0, a1, a2 = np.asarray(linear_acceleration).tolist()
    x = (
        f0 * f0 + f1 * f1 + f2 * f2,
        g0 * g0 + g1 * g1 + g2 * g2,
        u0 * u0 + u1 * u1 + u2 * u2,
        v0 * v0 + v1 * v1 + v2 * v2,
        abs(command[0] - pelvis_velocity[0]),
        abs(command[1] - pelvis_velocity[1]),
        1.0 - dot * dot,
        math.sqrt(float(diff @ diff)),
        math.sqrt(float(torque @ torque)),
        math.sqrt(w0 * w0 + w1 * w1 + w2 * w2) + math.sqrt(a0 * a0 + a1 * a1 + a2 * a2),
    )
    exp = math.exp
    return np.array(
        [
            1.0 - exp(-k * v)
            for k, v in zip(
                _rates(float(omega), float(foot_force_scale), float(speed_error_scale)),
                x,
                strict=True,
            )
        ]
    )


@functools.lru_cache(maxsize=256)
def _rates(omega: float, foot_force_scale: float, speed_error_scale: float) -> tuple[float, ...]:
    force_rate = omega / foot_force_scale**2
    speed_error_rate = omega / speed_error_scale
    return (
        force_rate,
        force_rate,
        SPEED_RATE * omega,
        SPEED_RATE * omega,
        speed_error_rate,
        speed_error_rate,
        ORIENTATION_RATE,
        ACTION_DIFF_RATE,
        TORQUE_RATE,
        PELVIS_ACC_RATE,
    )
