"""The base Cassie environment: simulation, PD action, robot observation, commands,
dynamics randomization and episode end. It knows nothing of gaits: the periodic reward and the
clock inputs are added by :class:`sb3_gaits.envs.gait_wrapper.PeriodicGaitWrapper`, which reads
the foot forces and velocities this env measures from ``info``."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from sb3_gaits.envs.cassie_model import load_cassie_spec
from sb3_gaits.envs.layout import ObservationLayout
from sb3_gaits.envs.mirror import SignedPermutation
from sb3_gaits.envs.randomization import DynamicsRandomizer, RandomizationRanges
from sb3_gaits.envs.step_record import StepRecord
from sb3_gaits.envs.terrain import Terrain, make_terrain

LEG_JOINTS = ("hip-roll", "hip-yaw", "hip-pitch", "knee", "foot")
MOTOR_JOINTS = tuple(f"{side}-{j}" for side in ("left", "right") for j in LEG_JOINTS)
PASSIVE_JOINTS = ("left-shin", "left-tarsus", "right-shin", "right-tarsus")
FOOT_BODIES = ("left-foot", "right-foot")

#: Neutral standing pose of the motors (rad), left leg then right; the model's ``home``
#: keyframe holds the same pose. Hip roll is mirrored between the legs.
NEUTRAL_POSE = np.array(
    [0.0045, 0.0, 0.4973, -1.1997, -1.5968, -0.0045, 0.0, 0.4973, -1.1997, -1.5968]
)
#: Neutral joint-side PD gains per leg (N*m/rad, N*m*s/rad) of the authors' learn-gains policies.
NEUTRAL_P_GAIN = np.tile([100.0, 100.0, 88.0, 96.0, 50.0], 2)
NEUTRAL_D_GAIN = np.tile([10.0, 10.0, 8.0, 9.6, 5.0], 2)
#: Normalized action 1 moves a target this far from the neutral pose (rad), per leg: hip roll,
#: hip yaw, hip pitch, knee, foot. Hip roll and yaw need less range than the sagittal joints.
#: The default of the ``target_scale`` argument.
LEG_TARGET_SCALE = (0.4, 0.4, 1.0, 1.0, 1.0)
TARGET_SCALE = np.tile(LEG_TARGET_SCALE, 2)


def leg_target_scale(target_scale: Sequence[float]) -> NDArray[np.float64]:
    """``target_scale`` as an array of one leg's five ranges, or ``ValueError`` naming the
    problem."""
    leg_scale = np.asarray(target_scale, dtype=np.float64)
    if leg_scale.shape != (5,) or not np.all(np.isfinite(leg_scale) & (leg_scale > 0)):
        raise ValueError(
            "target_scale must be 5 finite positive ranges in rad, one per leg joint "
            f"(hip roll, hip yaw, hip pitch, knee, foot), got {target_scale!r}"
        )
    return leg_scale


#: Normalized action +-1 scales a gain by 1 +- GAIN_SCALE: gains stay in [0.5, 1.5] x neutral.
GAIN_SCALE = 0.5
#: The heading target: upright, facing +x (quaternion w, x, y, z).
UPRIGHT = np.array([1.0, 0.0, 0.0, 0.0])

# Left-right mirroring: legs swap, and the lateral joints (hip roll, hip yaw) flip sign. The
# neutral pose is itself mirror-symmetric, so the same map holds for targets and their deltas.
_LEG_SWAP = np.r_[5:10, 0:5]
_MOTOR_SIGN = np.tile([-1.0, -1.0, 1.0, 1.0, 1.0], 2)
MOTOR_MIRROR = SignedPermutation(_LEG_SWAP, _MOTOR_SIGN)
#: Mirror of the 30-dim action: targets as the motors; P and D gains swap legs, never flip.
ACTION_MIRROR = SignedPermutation.concatenate(
    [
        MOTOR_MIRROR,
        SignedPermutation(_LEG_SWAP, np.ones(10)),
        SignedPermutation(_LEG_SWAP, np.ones(10)),
    ]
)
PASSIVE_MIRROR = SignedPermutation([2, 3, 0, 1], np.ones(4))

ROBOT_LAYOUT = ObservationLayout(
    [
        ("pelvis_orientation", 4),  # quaternion (w, x, y, z), world frame
        ("pelvis_angular_velocity", 3),  # rad/s, pelvis frame
        ("motor_position", 10),  # rad, MOTOR_JOINTS order, with encoder offsets
        ("motor_velocity", 10),  # rad/s
        ("passive_position", 4),  # rad, PASSIVE_JOINTS order, with encoder offsets
        ("passive_velocity", 4),  # rad/s
        ("command", 2),  # desired (vx, vy), m/s, heading frame = world x
    ]
)

#: Mirror of the robot observation (``ROBOT_LAYOUT`` order): the pelvis quaternion (w, x, y, z)
#: becomes (w, -x, y, -z), its angular velocity (-wx, wy, -wz), joints as the motors, vy flips.
ROBOT_OBSERVATION_MIRROR = SignedPermutation.concatenate(
    [
        SignedPermutation(np.arange(4), [1, -1, 1, -1]),
        SignedPermutation(np.arange(3), [-1, 1, -1]),
        MOTOR_MIRROR,
        MOTOR_MIRROR,
        PASSIVE_MIRROR,
        PASSIVE_MIRROR,
        SignedPermutation(np.arange(2), [1, -1]),
    ]
)


@dataclass(frozen=True)
class PhysicsPreset:
    """A physics rate: MuJoCo's timestep, integrator and constraint-solver settings.

    :param timestep: seconds per physics step (PD control runs at the same rate).
    :param integrator: a ``mujoco.mjtIntegrator`` name without its prefix (``"euler"``,
        ``"implicitfast"``, ...). ``implicitfast`` integrates the PD servos' damping
        implicitly, which keeps coarser steps stable.
    :param iterations: most constraint-solver iterations per step; None keeps the model's.
    :param tolerance: the solver's stopping tolerance; None keeps the model's.
    """

    timestep: float
    integrator: str = "euler"
    iterations: int | None = None
    tolerance: float | None = None

    def __post_init__(self):
        if not (math.isfinite(self.timestep) and self.timestep > 0):
            raise ValueError(f"timestep must be a positive number of seconds, got {self.timestep}")
        names = [n[len("mjINT_") :].lower() for n in mujoco.mjtIntegrator.__members__]
        if self.integrator not in names:
            raise ValueError(
                f"unknown integrator {self.integrator!r}; valid integrators are {', '.join(names)}"
            )

    def apply(self, opt: mujoco.MjOption) -> None:
        opt.timestep = self.timestep
        opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{self.integrator.upper()}")
        if self.iterations is not None:
            opt.iterations = self.iterations
        if self.tolerance is not None:
            opt.tolerance = self.tolerance


#: ``reset(options=...)`` keys: test conditions for one episode (``sb3_gaits.robustness``).
#: ``friction``: the ground's sliding friction; ``floor_tilt``: (roll, pitch) of the floor, rad
#: (a positive pitch is downhill ahead); ``payload``: kg added at the pelvis.
RESET_OPTIONS = ("friction", "floor_tilt", "payload", "command")

#: Named physics rates for ``physics_dt=``. ``2kHz`` is the paper's; ``1kHz`` is what the
#: shipped agents were trained at. ``520Hz`` (1/520 s, MuJoCo's ``implicitfast`` integrator,
#: which treats the PD servos' damping implicitly) is 13 physics steps per 40 Hz action, about
#: half the cost of ``1kHz``; the shipped agents meet their bars at it unchanged, with no physics
#: error in 50 episodes each (BENCHMARKS.md, "Physics presets"). Coarser steps are not offered:
#: at 2.5 ms the hop agent's landings blew up in 3 of 50 episodes, and 2 ms does not divide the
#: 25 ms action (12.5 steps). ``physics_dt=PhysicsPreset(...)`` tries any other.
PHYSICS_PRESETS = {
    "2kHz": PhysicsPreset(0.0005),
    "1kHz": PhysicsPreset(0.001),
    "520Hz": PhysicsPreset(0.025 / 13, "implicitfast"),
}


def physics_preset(physics_dt: float | str | PhysicsPreset) -> PhysicsPreset:
    """The :class:`PhysicsPreset` of a preset name, a timestep in seconds (Euler, the model's
    solver settings) or a preset itself."""
    if isinstance(physics_dt, PhysicsPreset):
        return physics_dt
    if isinstance(physics_dt, str):
        if physics_dt not in PHYSICS_PRESETS:
            raise ValueError(
                f"unknown physics preset {physics_dt!r}; valid presets are "
                f"{', '.join(PHYSICS_PRESETS)} or a timestep in seconds"
            )
        return PHYSICS_PRESETS[physics_dt]
    return PhysicsPreset(float(physics_dt))


def _with_foot_sensors(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Add, per foot, a contact sensor (net force of all the foot's contacts, world frame) and
    a velocity sensor (its center of mass, world frame): MuJoCo computes both in C, where a
    Python pass over the contacts after every step cost ~65 us."""
    for body in FOOT_BODIES:
        force = spec.add_sensor(
            name=f"{body}-contact-force",
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            objname=body,
        )
        # intprm: data fields (the force only), reduction (3: net force), one output.
        force.intprm[0] = 1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE)
        force.intprm[1] = 3
        force.intprm[2] = 1
        spec.add_sensor(
            name=f"{body}-velocity",
            type=mujoco.mjtSensor.mjSENS_FRAMELINVEL,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            objname=body,
        )
    return spec


_SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def checked_command(command: Sequence[float]) -> NDArray[np.float64]:
    """``command`` as a (vx, vy) array, or ValueError saying what a command is."""
    message = f"command must be a finite (vx, vy) pair in m/s, got {command!r}"
    try:
        array = np.asarray(command, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(message) from None
    if array.shape != (2,) or not np.all(np.isfinite(array)):
        raise ValueError(message)
    return array.copy()


class CassieEnv(gym.Env):
    """Menagerie's Cassie with PD control at the physics rate and a policy at 40 Hz.

    ## Action space

    ``Box(-1, 1, (30,))`` (``(10,)`` with ``learn_gains=False``), clipped:

    | index | meaning | scaling |
    | --- | --- | --- |
    | 0-9 | motor position targets, ``MOTOR_JOINTS`` order | ``NEUTRAL_POSE + target_scale * a`` |
    | 10-19 | P-gain deltas | ``NEUTRAL_P_GAIN * (1 + GAIN_SCALE * a)`` |
    | 20-29 | D-gain deltas | ``NEUTRAL_D_GAIN * (1 + GAIN_SCALE * a)`` |

    A zero action holds the neutral pose with neutral gains. PD runs inside MuJoCo at the
    physics rate (general actuators whose gain and bias are set once per policy step), so a
    step is ``frame_skip`` physics steps in two ``mj_step`` calls (sensors only in the last,
    see ``_simulate``); joint torque is
    ``P (target - q) - D qdot``, clipped at each motor's torque limit through its gear ratio.
    A non-finite action or one of the wrong shape raises ``ValueError`` before anything is
    simulated.

    ## Observation space

    ``Box(-inf, inf, (37,), float32)``, laid out by ``ROBOT_LAYOUT``: pelvis orientation
    (4), pelvis angular velocity (3), motor positions (10) and velocities (10), passive shin and
    tarsus positions (4) and velocities (4), the commanded (vx, vy) (2).

    ## Reward

    Zero: the reward is composed by the gait wrapper from what the env measured in the step,
    ``info["step_record"]`` (a :class:`~sb3_gaits.envs.step_record.StepRecord`): foot forces
    and foot velocities (from a contact sensor and a velocity sensor per foot that this env
    adds to the model, read at the last physics step's forward pass, as contacts are), the
    pelvis's velocity, orientation, angular velocity and acceleration (finite difference over
    the step), the motor torques, the action and the previous one, the command, ``dt`` (the
    simulated seconds of the step, also ``env.unwrapped.dt`` as in Gymnasium's MuJoCo envs:
    ``frame_skip`` physics steps, the policy rate being jittered per episode under
    randomization), the pelvis's height above the ground below it (:meth:`pelvis_height`, what
    the fall height is measured on) and, with ``measure_foot_position``, the feet relative to
    the pelvis.

    ## Test conditions

    ``reset(options=...)`` takes ``friction`` (the ground's), ``floor_tilt`` ((roll, pitch),
    rad), ``payload`` (kg at the pelvis) and ``command`` ((vx, vy), m/s, also what a moving
    start moves at) for that episode, on top of the randomization's draw;
    :meth:`apply_impulse` pushes the pelvis during the next step. ``terrain=`` adds curbs,
    bumps, stairs or a crowned road to the scene (:mod:`sb3_gaits.envs.terrain`): the floor
    then stays level (no slope is drawn), the boxes take the floor's friction, episodes
    start on the ground under the start, and the fall height is measured from the ground
    under the pelvis. ``sb3-gaits robustness`` uses them.

    ## Episode end

    Terminated when the pelvis is less than ``min_pelvis_height`` above the ground, tilts more
    than ``max_tilt`` from upright (``info["fell"] = True``), or the physics misbehaves: a
    MuJoCo warning or a non-finite state (``info["physics_error"] = True``; the observation is
    then the last finite one). Truncation (300 steps by default) is the registered
    ``TimeLimit``'s.

    ## Arguments

    | argument | default | meaning |
    | --- | --- | --- |
    | ``learn_gains`` | True | 30-dim actions with PD-gain deltas, else 10-dim targets |
    | ``dynamics_randomization`` | True | Table I ranges, redrawn every reset |
    | ``command`` | None | fixed (vx, vy) in m/s; None samples one per episode |
    | ``command_range`` | ((0.0, 2.0), (-0.3, 0.3)) | uniform ranges of vx and vy |
    | ``zero_command_prob`` | 0.1 | share of episodes commanded to stand still |
    | ``moving_start_prob`` | 0.0 | share of episodes that start with the pelvis moving (below) |
    | ``reset_noise_scale`` | 0.02 | uniform noise on motor joints (rad) and velocities |
    | ``physics_dt`` | 0.0005 | timestep (s), ``"2kHz"``, ``"1kHz"``, ``"520Hz"`` or a preset |
    | ``policy_rate`` | 40.0 | policy steps per second; ``frame_skip = 1 / (rate * dt)`` |
    | ``min_pelvis_height`` | 0.55 | fall height above the ground, m |
    | ``max_tilt`` | 0.35 | fall tilt of the pelvis from upright, rad (20 deg) |
    | ``render_mode`` | None | ``"rgb_array"`` or ``"human"`` |
    | ``width``, ``height`` | 480, 360 | ``rgb_array`` frame size |
    | ``measure_foot_position`` | False | also record ``foot_position`` (multi-gait) |
    | ``target_scale`` | ``LEG_TARGET_SCALE`` | target range (rad) of each leg's five motors |
    | ``terrain`` | None | a terrain name (``"stairs-down-10cm"``) or ``Terrain`` |

    ``target_scale`` (hip roll, hip yaw, hip pitch, knee, foot; default 0.4, 0.4, 1, 1, 1 rad)
    is the same for both legs, so that the action mirror stays exact; a policy trained under
    one scale moves to another with ``sb3-gaits rescale-targets``.

    With ``moving_start_prob`` > 0, that share of episodes starts with the whole robot moving
    at U[0, 1] times the commanded (vx, vy) (not in the paper). A policy that only ever starts
    from rest may never meet forward momentum it can handle: every attempt to move forward ends
    in a fall, so it learns to step in place (see ``docs/training/notebook.md``).

    A 1 kHz physics step (``physics_dt="1kHz"``) halves the cost of a policy step; PD then
    runs at 1 kHz, which the model stays stable at, but contacts and the PD loop are coarser
    than the paper's 2 kHz. A :class:`PhysicsPreset` also sets the integrator and solver (see
    :data:`PHYSICS_PRESETS` for why no coarser preset is named).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 40}

    def __init__(
        self,
        learn_gains: bool = True,
        dynamics_randomization: bool = True,
        command: tuple[float, float] | None = None,
        command_range: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 2.0), (-0.3, 0.3)),
        zero_command_prob: float = 0.1,
        moving_start_prob: float = 0.0,
        reset_noise_scale: float = 0.02,
        physics_dt: float | str = 0.0005,
        policy_rate: float = 40.0,
        min_pelvis_height: float = 0.55,
        max_tilt: float = 0.35,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        measure_foot_position: bool = False,
        target_scale: Sequence[float] = LEG_TARGET_SCALE,
        terrain: str | Terrain | None = None,
    ):
        physics = physics_preset(physics_dt)
        physics_dt = physics.timestep
        if not (physics_dt > 0 and policy_rate > 0):
            raise ValueError("physics_dt and policy_rate must be positive")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"unknown render_mode {render_mode!r}; valid modes are "
                f"{', '.join(self.metadata['render_modes'])} or None"
            )
        if command is not None:
            command = checked_command(command)

        if not 0.0 <= moving_start_prob <= 1.0:
            raise ValueError(f"moving_start_prob must be in [0, 1], got {moving_start_prob!r}")
        leg_scale = leg_target_scale(target_scale)

        self.learn_gains = bool(learn_gains)
        self.fixed_command = command
        self.command_range = np.asarray(command_range, dtype=np.float64)
        self.zero_command_prob = float(zero_command_prob)
        self.moving_start_prob = float(moving_start_prob)
        self.reset_noise_scale = float(reset_noise_scale)
        self.min_pelvis_height = float(min_pelvis_height)
        self.max_tilt = float(max_tilt)
        self.measure_foot_position = bool(measure_foot_position)
        self.target_scale = np.tile(leg_scale, 2)
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)

        self.terrain = None if terrain is None else make_terrain(terrain)
        spec = _with_foot_sensors(load_cassie_spec())
        if self.terrain is not None:
            self.terrain.add_to(spec)
        self.model = spec.compile()
        physics.apply(self.model.opt)
        self._gear = self.model.actuator_gear[:, 0].copy()
        g = self._gear
        # Motor force = P/g * target - P/g^2 * (g q) - D/g^2 * (g qdot), so that the joint
        # torque g * force = P (target - q) - D qdot. The neutral gain and bias parameters:
        self._neutral_gain = NEUTRAL_P_GAIN / g
        self._neutral_p_bias = -NEUTRAL_P_GAIN / g**2
        self._neutral_d_bias = -NEUTRAL_D_GAIN / g**2
        # Views into the model, written in place every step.
        self._gain_view = self.model.actuator_gainprm[:, 0]
        self._p_bias_view = self.model.actuator_biasprm[:, 1]
        self._d_bias_view = self.model.actuator_biasprm[:, 2]
        self._make_pd_actuators()
        self.data = mujoco.MjData(self.model)
        self._warnings = self.data.warning.number  # a view: cleared before every step
        self.nominal_frame_skip = max(1, round(1.0 / (policy_rate * physics_dt)))
        self.frame_skip = self.nominal_frame_skip
        self.metadata = {**self.metadata, "render_fps": policy_rate}
        ranges = RandomizationRanges()
        if self.terrain is not None:
            # The boxes stand on a level floor; a tilted one would bury or lift their edges.
            ranges = dataclasses.replace(ranges, slope=(0.0, 0.0))
        self.randomizer = DynamicsRandomizer(
            self.model, enabled=dynamics_randomization, ranges=ranges, ground_prefix="terrain-"
        )

        m = self.model
        self._motor_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in MOTOR_JOINTS])
        self._motor_qvel = np.array([m.jnt_dofadr[m.joint(n).id] for n in MOTOR_JOINTS])
        self._passive_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in PASSIVE_JOINTS])
        self._passive_qvel = np.array([m.jnt_dofadr[m.joint(n).id] for n in PASSIVE_JOINTS])
        self._foot_body = np.array([m.body(n).id for n in FOOT_BODIES])
        # sensordata entries of the foot sensors: (force, velocity) x (left, right) x xyz.
        self._foot_sensor_index = np.concatenate(
            [
                m.sensor_adr[m.sensor(f"{body}-{kind}").id] + np.arange(3)
                for kind in ("contact-force", "velocity")
                for body in FOOT_BODIES
            ]
        )
        self._pelvis = m.body("cassie-pelvis").id
        self._pending_impulse: NDArray[np.float64] | None = None
        self._floor = m.geom("floor").id
        self._home_qpos = m.key_qpos[m.key("home").id].copy()
        self._build_state_mirror()
        nq = m.nq
        self._state_index = np.concatenate(
            [
                np.arange(3, 7),  # pelvis quaternion
                nq + np.arange(3, 6),  # pelvis angular velocity (pelvis frame)
                self._motor_qpos,
                nq + self._motor_qvel,
                self._passive_qpos,
                nq + self._passive_qvel,
            ]
        )
        self._obs_offset = np.zeros(len(self._state_index))

        n_act = 30 if self.learn_gains else 10
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), dtype=np.float32)
        self.observation_layout = ROBOT_LAYOUT
        self.robot_observation_mirror = ROBOT_OBSERVATION_MIRROR
        self.action_mirror = ACTION_MIRROR if self.learn_gains else MOTOR_MIRROR
        self.observation_space = spaces.Box(-np.inf, np.inf, (ROBOT_LAYOUT.size,), dtype=np.float32)
        self.command = np.zeros(2)
        self.encoder_offset = np.zeros(14)
        self._neutral_ctrl = NEUTRAL_POSE.copy()
        self._action = np.zeros(n_act)
        self._last_obs = np.zeros(ROBOT_LAYOUT.size, dtype=np.float32)
        self._renderer: mujoco.Renderer | None = None
        self._viewer = None
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self._camera.trackbodyid = self._pelvis
        self._camera.distance, self._camera.elevation, self._camera.azimuth = 3.0, -15.0, 120.0

    # --- model setup ---------------------------------------------------------------------------
    def _make_pd_actuators(self) -> None:
        """Turn the motors into PD servos whose gains the action sets (see class docstring)."""
        m = self.model
        torque_limit = m.actuator_ctrlrange.copy()  # motor-side torque, N*m
        m.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
        m.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
        m.actuator_ctrllimited[:] = 0
        m.actuator_forcelimited[:] = 1
        m.actuator_forcerange[:] = torque_limit
        self._set_gains()

    def _set_gains(self, p_scale: NDArray | float = 1.0, d_scale: NDArray | float = 1.0) -> None:
        """Set the servos to ``p_scale`` x neutral P and ``d_scale`` x neutral D gains."""
        np.multiply(self._neutral_gain, p_scale, out=self._gain_view)
        np.multiply(self._neutral_p_bias, p_scale, out=self._p_bias_view)
        np.multiply(self._neutral_d_bias, d_scale, out=self._d_bias_view)

    # --- gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        command = checked_command(options["command"]) if "command" in options else None
        rng = self.np_random
        sample = self.randomizer.sample(rng)
        self._apply_reset_options(options)
        self.frame_skip = max(1, round(self.nominal_frame_skip / sample.rate_factor))
        self.encoder_offset = sample.encoder_offset
        layout = ROBOT_LAYOUT
        self._obs_offset[:] = 0.0
        self._obs_offset[layout["motor_position"]] = self.encoder_offset[:10]
        self._obs_offset[layout["passive_position"]] = self.encoder_offset[10:]

        d = self.data
        # Derived constants (subtree masses, inverse weights) must follow the drawn masses;
        # mj_setConst works at qpos0 in d, so it runs before the state is set.
        mujoco.mj_setConst(self.model, d)
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = self._home_qpos
        noise = self.reset_noise_scale
        d.qpos[self._motor_qpos] += rng.uniform(-noise, noise, 10)
        d.qvel[:] = rng.uniform(-noise, noise, self.model.nv)
        d.qpos[2] += self.ground_height_below(d.qpos[0], d.qpos[1])
        mujoco.mj_forward(self.model, d)

        # Drawn even when the options set it, so that the episode's other draws stay the same.
        self.command = self._sample_command(rng)
        if command is not None:
            self.command = command
        # Drawn only when enabled, so that the default episodes stay those of earlier versions.
        if self.moving_start_prob > 0 and rng.random() < self.moving_start_prob:
            d.qvel[0:2] += rng.uniform(0.0, 1.0) * self.command
            mujoco.mj_forward(self.model, d)
        self._action = np.zeros(self.action_space.shape[0])
        self._pending_impulse = None
        self._set_gains()
        # The robot's PD acts on encoder readings: an offset encoder shifts where it holds.
        self._neutral_ctrl = NEUTRAL_POSE - self.encoder_offset[:10]
        d.ctrl[:] = self._neutral_ctrl
        self._pelvis_velocity = d.qvel[0:3].copy()
        self._last_obs = self._observe()
        info = self._info(np.zeros(3), self._action, 0.0, fell=False, physics_error=False)
        info["dynamics"] = sample.describe()
        if self.render_mode == "human":
            self.render()
        return self._last_obs.copy(), info

    def _apply_reset_options(self, options: dict[str, Any]) -> None:
        """The ``reset`` options that set up a test condition for one episode, on top of the
        randomization's draw (which the next reset draws afresh)."""
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(
                f"unknown reset option {unknown[0]!r}; valid options are {', '.join(RESET_OPTIONS)}"
            )
        if "friction" in options:
            friction = float(options["friction"])
            if not (math.isfinite(friction) and friction > 0):
                raise ValueError(f"friction must be a number > 0, got {options['friction']!r}")
            self.randomizer.set_friction(friction)
        if "floor_tilt" in options:
            if self.terrain is not None:
                raise ValueError(
                    f"floor_tilt needs a level floor under terrain {self.terrain.name!r}; "
                    "build a slope without a terrain"
                )
            roll, pitch = (float(a) for a in options["floor_tilt"])
            if not (abs(roll) < 0.5 and abs(pitch) < 0.5):
                raise ValueError(
                    "floor_tilt must be (roll, pitch) within +-0.5 rad, got "
                    f"{options['floor_tilt']!r}"
                )
            self.randomizer.tilt_floor(roll, pitch)
        if "payload" in options:
            payload = float(options["payload"])
            if not (math.isfinite(payload) and payload >= 0):
                raise ValueError(f"payload must be a mass >= 0 kg, got {options['payload']!r}")
            # A point mass at the pelvis's centre of mass: its inertia about that point is nil.
            self.model.body_mass[self._pelvis] += payload

    def apply_impulse(self, impulse: Sequence[float]) -> None:
        """Push the pelvis with ``impulse`` (x, y, z world, N*s) during the next step: a
        constant force ``impulse / dt`` over its physics steps (a 1.0 m/s change of velocity
        of the whole robot takes about its mass, 37 kg, in N*s)."""
        impulse = np.asarray(impulse, dtype=np.float64)
        if impulse.shape != (3,) or not np.all(np.isfinite(impulse)):
            raise ValueError(f"impulse must be a finite (x, y, z) in N*s, got {impulse!r}")
        self._pending_impulse = impulse.copy()

    def set_command(self, command: Sequence[float]) -> NDArray[np.float32]:
        """Command (vx, vy) in m/s from the next step on (a gait layer that switches gaits
        mid-episode, or a user steering the robot; the next reset draws again unless
        ``command=`` fixed it). ``reset(options={"command": ...})`` sets an episode's.

        :return: the current observation, which shows the new command.
        """
        self.command = checked_command(command)
        self._last_obs[ROBOT_LAYOUT["command"]] = self.command
        return self._last_obs.copy()

    def _sample_command(self, rng: np.random.Generator) -> NDArray[np.float64]:
        if self.fixed_command is not None:
            return self.fixed_command.copy()
        if rng.random() < self.zero_command_prob:
            return np.zeros(2)
        return rng.uniform(self.command_range[:, 0], self.command_range[:, 1])

    def step(self, action):
        action = self._check_action(action)
        previous_action = self._action
        self._action = action

        # Few numpy calls, in place where possible: per step they cost more than the math.
        d = self.data
        d.ctrl[:] = self._neutral_ctrl + self.target_scale * action[:10]
        if self.learn_gains:
            scale = 1.0 + GAIN_SCALE * action[10:30]
            self._set_gains(scale[:10], scale[10:])
        self._warnings[:] = 0
        push = self._pending_impulse
        if push is not None:
            d.xfrc_applied[self._pelvis, :3] = push / self.dt
        self._simulate(self.frame_skip)
        if push is not None:
            d.xfrc_applied[self._pelvis, :3] = 0.0
            self._pending_impulse = None

        # MuJoCo warns (and resets the state) on non-finite or huge (> 1e10) values, so the
        # squared norms are finite unless something slipped past it.
        qpos, qvel = d.qpos, d.qvel
        physics_error = bool(self._warnings.sum()) or not math.isfinite(qpos @ qpos + qvel @ qvel)
        dt = self.dt
        if physics_error:
            acceleration = np.zeros(3)
            fell = False
        else:
            velocity = qvel[0:3].copy()
            acceleration = (velocity - self._pelvis_velocity) / dt
            self._pelvis_velocity = velocity
            self._last_obs = self._observe()
            fell = self._has_fallen()
        info = self._info(acceleration, previous_action, dt, fell=fell, physics_error=physics_error)
        if self.render_mode == "human":
            self.render()
        return self._last_obs.copy(), 0.0, fell or physics_error, False, info

    @property
    def dt(self) -> float:
        """Simulated seconds of the current policy step (``frame_skip`` physics steps)."""
        return self.frame_skip * self.model.opt.timestep

    def _simulate(self, nstep: int) -> None:
        """``mj_step(nstep)``, with MuJoCo's sensors evaluated only in the last physics step.

        Only the last step's sensors are read (the foot sensors; the observation gathers qpos
        and qvel). Evaluating all of them in every physics step costs 5-10% of the physics
        (the model's pelvis accelerometer runs ``mj_rnePostConstraint`` each time), and
        sensors never feed back into the dynamics, so the trajectory is the same bit for bit
        (tested against plain ``mj_step``).
        """
        m, d = self.model, self.data
        if nstep > 1:
            opt = m.opt
            flags = opt.disableflags
            opt.disableflags = flags | _SENSORS_OFF
            try:
                mujoco.mj_step(m, d, nstep=nstep - 1)
            finally:
                opt.disableflags = flags
        mujoco.mj_step(m, d)

    def _check_action(self, action) -> NDArray[np.float64]:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action has shape {action.shape}, expected {self.action_space.shape} "
                f"({'targets and PD gains' if self.learn_gains else 'targets only'})"
            )
        if not np.isfinite(action).all():
            raise ValueError(
                f"action has non-finite entries at {np.flatnonzero(~np.isfinite(action))}"
            )
        return np.minimum(np.maximum(action, -1.0), 1.0)  # np.clip's wrapper costs more

    # --- measurements ---------------------------------------------------------------------------
    def _observe(self) -> NDArray[np.float32]:
        d = self.data
        obs = np.empty(ROBOT_LAYOUT.size, dtype=np.float32)
        # Everything but the command is a gather from (qpos, qvel), plus the encoder offsets.
        obs[:-2] = np.concatenate([d.qpos, d.qvel])[self._state_index] + self._obs_offset
        obs[-2:] = self.command
        return obs

    def pelvis_height(self) -> float:
        """Height of the pelvis above the ground below it, m: what the fall height is measured
        on (the pelvis's world height is not: a tilted floor lies lower far from its pivot)."""
        px, py, pz = self.data.qpos[0:3].tolist()
        # float(): the floor's height is a numpy scalar, and a numpy scalar in the step record
        # would make the actor workers pickle every record whole instead of as columns.
        return float(pz - self.ground_height_below(px, py))

    def _has_fallen(self) -> bool:
        w, x, y, z = self.data.qpos[3:7].tolist()
        cos_tilt = 1.0 - 2.0 * (x * x + y * y)  # pelvis z axis . world z
        too_low = self.pelvis_height() < self.min_pelvis_height
        return bool(too_low or cos_tilt < math.cos(self.max_tilt))

    def ground_height_below(self, x: float, y: float) -> float:
        """Height of the ground at (x, y): the terrain's, else the (tilted) floor's."""
        if self.terrain is not None:
            return self.terrain.height_at(x, y)
        return self.randomizer.floor_height_below(x, y)

    def foot_forces(self) -> NDArray[np.float64]:
        """Summed contact force on each foot (N, world frame), shape (2, 3).

        From a MuJoCo contact sensor per foot (net force of all its contacts), which reports
        the force the foot exerts; the force on the foot is its negative.
        """
        return -self.data.sensordata[self._foot_sensor_index[:6]].reshape(2, 3)

    def foot_velocities(self) -> NDArray[np.float64]:
        """Linear velocity of each foot body's center of mass (m/s, world frame), shape (2, 3)."""
        return self.data.sensordata[self._foot_sensor_index[6:]].reshape(2, 3)

    def _foot_positions(self) -> NDArray[np.float64]:
        """Feet relative to the pelvis, in the pelvis heading (yaw-only) frame, shape (2, 3).

        The feet are where the last physics substep began (MuJoCo's body positions), the pelvis
        where it ended: one substep apart (1/520 s at the default rate), left so rather than
        paying for a kinematics pass per step."""
        # In Python floats: every step of the multi-gait env measures them, and a dozen numpy
        # operations on (2, 3) arrays cost several times the arithmetic.
        d = self.data
        px, py, pz, w, x, y, z = d.qpos[0:7].tolist()
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        c, s = math.cos(yaw), math.sin(yaw)
        feet = []
        for fx, fy, fz in d.xpos[self._foot_body].tolist():
            dx, dy = fx - px, fy - py
            feet.append((c * dx + s * dy, c * dy - s * dx, fz - pz))
        return np.array(feet)

    def _info(
        self, acceleration, previous_action, dt: float, *, fell: bool, physics_error: bool
    ) -> dict:
        d = self.data
        qpos, qvel = d.qpos, d.qvel
        record = StepRecord(
            foot_force=self.foot_forces(),
            foot_velocity=self.foot_velocities(),
            pelvis_velocity=qvel[0:3].copy(),
            pelvis_orientation=qpos[3:7].copy(),
            target_orientation=UPRIGHT.copy(),
            pelvis_angular_velocity=qvel[3:6].copy(),
            pelvis_acceleration=acceleration,
            motor_torque=d.actuator_force.copy(),
            action=self._action.copy(),
            previous_action=previous_action.copy(),
            command=self.command.copy(),
            dt=dt,
            pelvis_height=self.pelvis_height(),
            foot_position=self._foot_positions() if self.measure_foot_position else None,
        )
        return {"step_record": record, "fell": fell, "physics_error": physics_error}

    # --- mirroring -------------------------------------------------------------------------------
    def _build_state_mirror(self) -> None:
        """Index maps and signs of the full-state mirror (see :meth:`mirror_state`)."""
        m = self.model
        qpos_perm, qpos_sign = np.arange(m.nq), np.ones(m.nq)
        qvel_perm, qvel_sign = np.arange(m.nv), np.ones(m.nv)
        qpos_sign[[1, 4, 6]] = -1  # pelvis y; quaternion x and z
        qvel_sign[[1, 3, 5]] = -1  # pelvis vy; angular velocity x and z
        for j in range(m.njnt):
            name = m.joint(j).name
            if not name.startswith(("left-", "right-")):
                continue
            side, other = ("left-", "right-") if name.startswith("left-") else ("right-", "left-")
            k = m.joint(other + name[len(side) :]).id
            pa, pb, va, vb = m.jnt_qposadr[j], m.jnt_qposadr[k], m.jnt_dofadr[j], m.jnt_dofadr[k]
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
                qpos_perm[pa : pa + 4] = np.arange(pb, pb + 4)
                qpos_sign[pa : pa + 4] = [1, -1, -1, 1]
                qvel_perm[va : va + 3] = np.arange(vb, vb + 3)
                qvel_sign[va : va + 3] = [-1, -1, 1]
            else:
                flip = -1.0 if name.endswith(("hip-roll", "hip-yaw")) else 1.0
                qpos_perm[pa], qpos_sign[pa] = pb, flip
                qvel_perm[va], qvel_sign[va] = vb, flip
        self._state_mirror = (qpos_perm, qpos_sign, qvel_perm, qvel_sign)

    def mirror_state(self, qpos: NDArray, qvel: NDArray) -> tuple[NDArray, NDArray]:
        """Mirror image of a full MuJoCo state across the pelvis sagittal plane.

        Legs swap; hip roll and yaw flip sign; the Achilles ball joints map (w, x, y, z) to
        (w, -x, -y, z). Found by matching forward kinematics of mirrored poses; exact up to the
        model's own left-right asymmetry (about 0.2 mm in body positions).
        """
        qpos_perm, qpos_sign, qvel_perm, qvel_sign = self._state_mirror
        return np.asarray(qpos)[qpos_perm] * qpos_sign, np.asarray(qvel)[qvel_perm] * qvel_sign

    def mirror_action(self, action: NDArray) -> NDArray:
        """Left-right mirror image of (batched) normalized actions (:data:`ACTION_MIRROR`)."""
        return self.action_mirror(action)

    # --- rendering -------------------------------------------------------------------------------
    def render(self):
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            self._renderer.update_scene(self.data, camera=self._camera)
            return self._renderer.render()
        if self.render_mode == "human":
            if self._viewer is None:
                from mujoco import viewer

                self._viewer = viewer.launch_passive(self.model, self.data)
            self._viewer.sync()
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
