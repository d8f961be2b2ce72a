"""Dynamics randomization (paper Table I), redrawn from the nominal model at every reset."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class RandomizationRanges:
    """Uniform ranges of the per-episode dynamics (paper Table I unless noted).

    :param damping_scale: factor on each joint's damping (not the free joint or the undamped
        passive rods).
    :param mass_scale: factor on each body's mass (its inertia scales with it).
    :param friction: ground sliding friction.
    :param slope: ground roll and pitch, rad.
    :param encoder_offset: constant offset of each joint encoder, rad (in the observation; the
        PD loop holds the offset reading, as on the robot).
    :param rate_jitter: relative jitter of the policy execution rate: 0.1 draws 40 Hz x [0.9,
        1.1] = [36, 44] Hz (the range in the paper's source, commented out of Table I).
    """

    damping_scale: tuple[float, float] = (0.3, 4.0)
    mass_scale: tuple[float, float] = (0.5, 1.5)
    friction: tuple[float, float] = (0.35, 1.1)
    slope: tuple[float, float] = (-0.03, 0.03)
    encoder_offset: tuple[float, float] = (-0.05, 0.05)
    rate_jitter: float = 0.1


@dataclass(frozen=True)
class DynamicsSample:
    """What one reset drew."""

    friction: float
    slope: tuple[float, float]
    rate_factor: float
    encoder_offset: NDArray[np.float64]
    mass_scale: NDArray[np.float64]
    damping_scale: NDArray[np.float64]

    def describe(self) -> dict[str, float]:
        return {
            "friction": self.friction,
            "slope_roll": self.slope[0],
            "slope_pitch": self.slope[1],
            "rate_factor": self.rate_factor,
            "mass_scale_mean": float(self.mass_scale.mean()),
            "damping_scale_mean": float(self.damping_scale.mean()),
        }


class DynamicsRandomizer:
    """Applies :class:`RandomizationRanges` to a model, always starting from its nominal values.

    :param model: the model to randomize in place.
    :param enabled: with False, every reset restores the nominal model and draws nothing.
    :param ranges: the ranges.
    :param n_encoders: number of observed joint encoders.
    :param ground_prefix: geoms whose names start with it are ground too (terrain): they take
        the floor's friction and its contact priority.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        enabled: bool = True,
        ranges: RandomizationRanges | None = None,
        n_encoders: int = 14,
        ground_prefix: str | None = None,
    ):
        self.model = model
        self.enabled = bool(enabled)
        self.ranges = ranges or RandomizationRanges()
        self.n_encoders = n_encoders
        self._floor = model.geom("floor").id
        names = (model.geom(i).name for i in range(model.ngeom))
        self._ground = np.array(
            [self._floor]
            + [i for i, n in enumerate(names) if ground_prefix and n.startswith(ground_prefix)]
        )
        # The ground's friction must win the contact: MuJoCo takes the max of the two geoms'
        # frictions unless one geom has a higher priority.
        model.geom_priority[self._ground] = 1
        free_dofs = {
            model.jnt_dofadr[j] + k
            for j in range(model.njnt)
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
            for k in range(6)
        }
        self._damped = np.array(
            [i for i in range(model.nv) if i not in free_dofs and model.dof_damping[i] > 0]
        )
        self._bodies = np.arange(1, model.nbody)
        self._nominal = {
            "dof_damping": model.dof_damping.copy(),
            "body_mass": model.body_mass.copy(),
            "body_inertia": model.body_inertia.copy(),
            "geom_friction": model.geom_friction.copy(),
            "geom_quat": model.geom_quat.copy(),
        }
        self._plane_normal = np.array([0.0, 0.0, 1.0])

    def restore(self) -> None:
        """Put every randomized parameter back to its nominal value."""
        for name, value in self._nominal.items():
            getattr(self.model, name)[:] = value

    def sample(self, rng: np.random.Generator) -> DynamicsSample:
        """Restore the nominal model, then draw and apply a new sample (if enabled)."""
        self.restore()
        m, r = self.model, self.ranges
        if not self.enabled:
            self._plane_normal = np.array([0.0, 0.0, 1.0])
            return DynamicsSample(
                float(m.geom_friction[self._floor, 0]),
                (0.0, 0.0),
                1.0,
                np.zeros(self.n_encoders),
                np.ones(len(self._bodies)),
                np.ones(len(self._damped)),
            )
        damping = rng.uniform(*r.damping_scale, len(self._damped))
        m.dof_damping[self._damped] *= damping
        mass = rng.uniform(*r.mass_scale, len(self._bodies))
        m.body_mass[self._bodies] *= mass
        m.body_inertia[self._bodies] *= mass[:, None]
        friction = rng.uniform(*r.friction)
        self.set_friction(friction)
        roll, pitch = rng.uniform(*r.slope, 2)
        self.tilt_floor(roll, pitch)
        rate = rng.uniform(1.0 - r.rate_jitter, 1.0 + r.rate_jitter)
        offset = rng.uniform(*r.encoder_offset, self.n_encoders)
        return DynamicsSample(
            float(friction), (float(roll), float(pitch)), float(rate), offset, mass, damping
        )

    def set_friction(self, friction: float) -> None:
        """Set the ground's sliding friction (until the next :meth:`sample`)."""
        self.model.geom_friction[self._ground, 0] = friction

    def tilt_floor(self, roll: float, pitch: float) -> None:
        """Tilt the floor plane about the origin by ``roll`` (about x) and ``pitch`` (about y),
        rad (until the next :meth:`sample`): a positive pitch lowers the floor ahead (+x)."""
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.array([roll, pitch, 0.0]), "xyz")
        self.model.geom_quat[self._floor] = quat
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        self._plane_normal = rot.reshape(3, 3)[:, 2].copy()

    def floor_height_below(self, x: float, y: float) -> float:
        """Height of the (tilted) floor plane, which passes through the origin, at (x, y)."""
        n = self._plane_normal
        return -(n[0] * x + n[1] * y) / n[2] if not math.isclose(n[2], 1.0) else 0.0
