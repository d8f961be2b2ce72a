"""What :class:`~sb3_gaits.envs.cassie.CassieEnv` measured in one policy step, for the gait
layer's reward and for evaluation: ``info["step_record"]``."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray


@dataclass(slots=True, eq=False)
class StepRecord:
    """One step's measurements (world frame unless said; after ``reset``, the start state
    with zero acceleration and ``dt`` 0). Read-only by convention: not frozen, since a frozen
    dataclass costs six times as much to build, once per step.

    :ivar foot_force: (2, 3) contact force on each foot (left, right), N.
    :ivar foot_velocity: (2, 3) linear velocity of each foot body's center of mass, m/s.
    :ivar pelvis_velocity: (3,) m/s.
    :ivar pelvis_orientation: (4,) quaternion (w, x, y, z).
    :ivar target_orientation: (4,) the orientation the reward asks for (straight ahead).
    :ivar pelvis_angular_velocity: (3,) rad/s.
    :ivar pelvis_acceleration: (3,) finite difference over the step, m/s^2 (no gravity).
    :ivar motor_torque: (10,) motor-side torque, N*m.
    :ivar action: the step's action (after checking), and ``previous_action`` the one before.
    :ivar command: (2,) the commanded (vx, vy), m/s.
    :ivar dt: the simulated seconds of the step.
    :ivar pelvis_height: the pelvis's height above the ground below it, m (the fall height's
        measure).
    :ivar foot_position: (2, 3) each foot relative to the pelvis in the heading frame, m (only
        with ``CassieEnv(measure_foot_position=True)``, else None).
    """

    foot_force: NDArray[np.float64]
    foot_velocity: NDArray[np.float64]
    pelvis_velocity: NDArray[np.float64]
    pelvis_orientation: NDArray[np.float64]
    target_orientation: NDArray[np.float64]
    pelvis_angular_velocity: NDArray[np.float64]
    pelvis_acceleration: NDArray[np.float64]
    motor_torque: NDArray[np.float64]
    action: NDArray[np.float64]
    previous_action: NDArray[np.float64]
    command: NDArray[np.float64]
    dt: float
    pelvis_height: float
    foot_position: NDArray[np.float64] | None = None

    def __eq__(self, other: object) -> bool:
        """Field by field, arrays by value (the env checker compares reset infos)."""
        if not isinstance(other, StepRecord):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self)
        )

    __hash__ = None  # holds arrays
