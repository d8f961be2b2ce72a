"""The phase reward measurements q_i of the paper's Appendix table, and the multi-gait terms.

Every measurement uses the kernel 1 - exp(-k * x) with x >= 0, so it lies in [0, 1): a cost
that saturates. Coefficients (the sign and the phase) are applied in
:mod:`sb3_gaits.rewards.composition`, not here. Each term is one function of one step's
values (sequences of floats or 1-d arrays), the one implementation the environments use
(through :func:`step_measurements`) and the tests check; map it over rows for logged arrays.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

# Rates k of the kernels 1 - exp(-k x), Appendix table.
# Foot force, times omega, as a scale: the Appendix's ||f||^2 / 100 is (||f|| / 10 N)^2. At
# Cassie's weight (~330 N; 100-200 N on a loaded foot) that kernel is flat (q_frc = 1 - e^-100),
# so only a fully unloaded foot changes the reward; the training configs use a larger scale
# (docs/training/walk.md, "Foot-force scale").
PAPER_FOOT_FORCE_SCALE = 10.0  # N
# The power of ||f|| / scale in q_frc: 2 is the Appendix's squared norm. Squared, a light load
# costs next to nothing (at a 150 N scale, 50 N costs 0.11); 1, the kernel of the authors'
# later code (exp of the force norm), charges a light load from the first newton on.
PAPER_FOOT_FORCE_EXPONENT = 2.0
SPEED_RATE = 2.0  # times omega, on ||v||^2
# Speed error, times omega, as a scale: the Appendix's rate 2 on |v_des - v| is |v_des - v| /
# 0.5 m/s. A larger scale keeps a large error (a start from rest) from saturating the kernel.
PAPER_SPEED_ERROR_SCALE = 0.5  # m/s
ORIENTATION_RATE = 3.0  # on 1 - (q . q_des)^2
ACTION_DIFF_RATE = 5.0  # on ||a_t - a_{t-1}||
TORQUE_RATE = 0.05  # on ||tau||
PELVIS_ACC_RATE = 0.10  # on ||pelvis_rot|| + ||pelvis_acc||

#: The measurements the Appendix table scales by omega: in the standing region (omega ~ 0) the
#: feet and the pelvis speed go unmeasured. The gait envs' ``omega_scaled`` may leave some out.
OMEGA_SCALED_TERMS = ("foot_force", "foot_speed", "x_speed", "y_speed")


def check_omega_scaled(names: Collection[str]) -> tuple[str, ...]:
    """``names`` as a tuple, or ``ValueError`` unless each is one of :data:`OMEGA_SCALED_TERMS`
    (each at most once)."""
    if (
        not isinstance(names, Collection)
        or isinstance(names, str)
        or not all(isinstance(n, str) for n in names)
    ):
        raise ValueError(
            f"omega_scaled must be a list of term names from {list(OMEGA_SCALED_TERMS)}, "
            f"got {names!r}"
        )
    names = tuple(names)
    unknown = [n for n in names if n not in OMEGA_SCALED_TERMS]
    if unknown or len(set(names)) != len(names):
        raise ValueError(
            f"omega_scaled takes each of {list(OMEGA_SCALED_TERMS)} at most once, got "
            f"{list(names)}" + (f" ({unknown[0]!r} is not one of them)" if unknown else "")
        )
    return names


def _kernel(rate: float, x: float) -> float:
    return 1.0 - math.exp(-rate * x)


def _squared_norm(vector: Sequence[float]) -> float:
    x, y, z = vector
    return x * x + y * y + z * z


def omega(swing_ratio: ArrayLike) -> Array:
    """Locomotion weight omega = 1 / (1 + exp(-50 (r_swing - 0.15))) (paper Appendix).

    Close to 1 for swing ratios in [0.35, 0.7], close to 0 in the standing region r_swing ~ 0.
    """
    return 1.0 / (1.0 + np.exp(-50.0 * (np.asarray(swing_ratio, dtype=np.float64) - 0.15)))


def q_foot_force(
    force: Sequence[float],
    omega: float = 1.0,
    scale: float = PAPER_FOOT_FORCE_SCALE,
    exponent: float = PAPER_FOOT_FORCE_EXPONENT,
) -> float:
    """q_frc = 1 - exp(-omega * (||raw_foot_frc|| / scale)^exponent), force in N.

    The defaults, a 10 N scale squared, are the Appendix table's ||raw_foot_frc||^2 / 100.

    :param force: contact force (x, y, z) of one foot.
    :param omega: locomotion weight, see :func:`omega`.
    :param scale: force (N) at which q_frc reaches 1 - 1/e.
    :param exponent: the power of ||f|| / scale (see :data:`PAPER_FOOT_FORCE_EXPONENT`).
    """
    if exponent == 2.0:  # no square root: the Appendix's kernel as it always was
        return _kernel(omega / (scale * scale), _squared_norm(force))
    return _kernel(omega, (math.sqrt(_squared_norm(force)) / scale) ** exponent)


def q_foot_speed(velocity: Sequence[float], omega: float = 1.0) -> float:
    """q_spd = 1 - exp(-2 * omega * ||raw_foot_spd||^2) (Appendix table), velocity in m/s.

    :param velocity: linear velocity (x, y, z) of one foot.
    :param omega: locomotion weight, see :func:`omega`.
    """
    return _kernel(SPEED_RATE * omega, _squared_norm(velocity))


def q_speed_error(
    desired: float,
    actual: float,
    omega: float = 1.0,
    scale: float = PAPER_SPEED_ERROR_SCALE,
) -> float:
    """q_xdot / q_ydot = 1 - exp(-omega * |desired - actual| / scale), in m/s.

    The default scale, 0.5 m/s, is the Appendix table's 1 - exp(-2 * omega * |error|).

    :param scale: speed error (m/s, at omega = 1) at which q reaches 1 - 1/e.
    """
    return _kernel(omega / scale, abs(desired - actual))


def q_orientation(quat: Sequence[float], quat_desired: Sequence[float]) -> float:
    """q_orientation = 1 - exp(-3 * (1 - (quat_actual . quat_des)^2)) (Appendix table).

    The squared dot product makes q and -q (the same rotation) equally good.

    :param quat: unit quaternion (w, x, y, z).
    :param quat_desired: desired unit quaternion.
    """
    (w, x, y, z), (a, b, c, d) = quat, quat_desired
    dot = w * a + x * b + y * c + z * d
    return _kernel(ORIENTATION_RATE, 1.0 - dot * dot)


def q_action_diff(action: Sequence[float], previous_action: Sequence[float]) -> float:
    """q_action_diff = 1 - exp(-5 * ||a_t - a_{t-1}||) (Appendix table)."""
    return _kernel(ACTION_DIFF_RATE, math.dist(action, previous_action))


def q_torque(torque: Sequence[float]) -> float:
    """q_torque = 1 - exp(-0.05 * ||tau||) (Appendix table), joint torques in N*m."""
    return _kernel(TORQUE_RATE, math.hypot(*torque))


def q_pelvis_acc(angular_velocity: Sequence[float], linear_acceleration: Sequence[float]) -> float:
    """q_pelvis_acc = 1 - exp(-0.1 * (||pelvis_rot|| + ||pelvis_acc||)) (Appendix table).

    :param angular_velocity: pelvis rotational velocity, rad/s, (3,).
    :param linear_acceleration: pelvis translational acceleration without gravity, m/s^2.
    """
    norms = math.hypot(*angular_velocity) + math.hypot(*linear_acceleration)
    return _kernel(PELVIS_ACC_RATE, norms)


def q_hop_symmetry(err_sym: float, theta_left: float, theta_right: float) -> float:
    """q_hop_sym = 1 - exp(-err_sym * exp(-5 |sin(2 pi (theta_left - theta_right))|)) (Appendix).

    Active only when the offsets nearly match (hopping); ``err_sym`` is the distance between the
    feet in the sagittal and transverse planes, in m.
    """
    gate = math.exp(-5.0 * abs(math.sin(2.0 * math.pi * (theta_left - theta_right))))
    return _kernel(gate, err_sym)


def q_standing_cost(err_sym: float, action_diff: float) -> float:
    """q_standing_cost = 1 - exp(-(err_sym + 20 * q_action_diff)) (Appendix).

    :param err_sym: foot distance in the sagittal and transverse planes, m.
    :param action_diff: the measurement :func:`q_action_diff` of this step.
    """
    return _kernel(1.0, err_sym + 20.0 * action_diff)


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
    omega_scaled: Collection[str] = OMEGA_SCALED_TERMS,
    foot_force_exponent: float = PAPER_FOOT_FORCE_EXPONENT,
) -> Array:
    """All Appendix measurements of one step, for one robot, through the per-term functions.

    The arrays become Python floats once, here: each term is a few operations on 2- to
    30-vectors, where per-element numpy calls would cost more than the arithmetic.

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
    :param omega_scaled: the measurements ``omega`` scales (names of
        :data:`OMEGA_SCALED_TERMS`, the Appendix's all four); the others use omega 1.
    :param foot_force_exponent: the power of ||f|| / scale in q_frc (see :func:`q_foot_force`).
    :return: array of 10 q values: force left, force right, speed left, speed right, x speed,
        y speed, orientation, action difference, torque, pelvis acceleration.
    """
    omega = float(omega)
    w_force, w_foot_speed, w_x, w_y = (
        omega if term in omega_scaled else 1.0 for term in OMEGA_SCALED_TERMS
    )
    force_left, force_right = np.asarray(foot_force).tolist()
    speed_left, speed_right = np.asarray(foot_velocity).tolist()
    (cx, cy), (vx, vy) = np.asarray(command)[:2].tolist(), np.asarray(pelvis_velocity)[:2].tolist()
    return np.array(
        [
            q_foot_force(force_left, w_force, foot_force_scale, foot_force_exponent),
            q_foot_force(force_right, w_force, foot_force_scale, foot_force_exponent),
            q_foot_speed(speed_left, w_foot_speed),
            q_foot_speed(speed_right, w_foot_speed),
            q_speed_error(cx, vx, w_x, speed_error_scale),
            q_speed_error(cy, vy, w_y, speed_error_scale),
            q_orientation(
                np.asarray(pelvis_orientation).tolist(), np.asarray(target_orientation).tolist()
            ),
            q_action_diff(np.asarray(action).tolist(), np.asarray(previous_action).tolist()),
            q_torque(np.asarray(torque).tolist()),
            q_pelvis_acc(
                np.asarray(angular_velocity).tolist(), np.asarray(linear_acceleration).tolist()
            ),
        ]
    )
