"""Terrain: the geometry is where its description says, and the env stands on it."""

import math
import os

import mujoco
import numpy as np
import pytest

from sb3_gaits.envs.terrain import (
    PATH_LENGTH,
    TERRAINS,
    bumps,
    crowned_road,
    curb,
    make_terrain,
    stairs_down,
)

needs_model = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)
RADIUS = 0.03


def _drop_ball(terrain, x: float, y: float) -> float:
    """Height of the bottom of a ball dropped from 0.3 m above the ground at (x, y), after it
    settled, in a bare scene with a floor and the terrain."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.1], contype=0, conaffinity=15
    )
    terrain.add_to(spec)
    ball = spec.worldbody.add_body(pos=[x, y, terrain.height_at(x, y) + 0.3])
    ball.add_freejoint()
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[RADIUS, 0, 0], mass=0.5)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(1500):  # 3 s at the default 2 ms
        mujoco.mj_step(model, data)
    assert abs(data.qvel[:3]).max() < 0.05, "the ball has not settled"
    return float(data.qpos[2] - RADIUS)


@pytest.mark.parametrize(
    "terrain, x, y, height",
    [
        (curb(0.10, up=True), 3.0, 0.0, 0.10),
        (curb(0.10, up=True), 1.0, 0.0, 0.0),  # before the curb
        (curb(0.05, up=False), 0.0, 0.5, 0.05),
        (stairs_down(0.15), 0.5, 0.0, 0.75),  # the landing
        (stairs_down(0.15), 1.5 + 0.4 * 2.5, 0.0, 0.30),  # the third step
        (stairs_down(0.15), 5.0, 0.0, 0.0),  # past the last one
        (make_terrain("curb-edge-5cm"), 4.0, 0.2, 0.05),
        (make_terrain("curb-edge-5cm"), 4.0, -0.2, 0.0),
    ],
)
def test_a_ball_dropped_on_a_step_lands_at_the_step_height(terrain, x, y, height):
    assert terrain.height_at(x, y) == pytest.approx(height)
    assert _drop_ball(terrain, x, y) == pytest.approx(height, abs=2e-3)


def test_a_crowned_road_falls_from_its_crown_at_its_slope():
    road = crowned_road(5.0, "left")
    crown = road.height_at(2.0, -0.5)  # the crown is 0.5 m to the robot's right
    assert crown == pytest.approx(3.0 * math.tan(math.radians(5.0)))
    for dy in (0.5, 1.0, 2.0):
        expected = crown - dy * math.tan(math.radians(5.0))
        assert road.height_at(2.0, -0.5 + dy) == pytest.approx(expected)
        assert road.height_at(2.0, -0.5 - dy) == pytest.approx(expected)
    # A ball on the slope rolls off it, so drop one on the crown itself.
    assert _drop_ball(road, 2.0, -0.5) == pytest.approx(crown, abs=3e-3)


def test_bumps_are_spread_along_the_whole_path_and_repeat_under_a_seed():
    layout = bumps(0.04)
    xs = sorted(box.center[0] for box in layout.boxes)
    assert xs[0] < 1.0 and xs[-1] > PATH_LENGTH - 0.5
    assert max(np.diff(xs)) <= 0.4 + 1e-9
    assert all(abs(box.center[1]) <= 0.35 for box in layout.boxes)
    assert bumps(0.04) == layout and bumps(0.04, seed=1) != layout


def test_every_named_terrain_parses_to_itself():
    for name in TERRAINS:
        assert make_terrain(name).name == name


@pytest.mark.parametrize(
    "name, message",
    [
        ("stairs", "unknown terrain 'stairs'; valid terrains are curb-up-<h>cm"),
        ("bumps-0cm", r"bump height must be in \(0, 0.2\] m, got 0.0"),
        ("curb-up-80cm", r"curb height must be in \(0, 0.5\] m, got 0.8"),
        ("crowned-road-30deg-left", r"cross slope must be in \(0, 15\] deg"),
    ],
)
def test_bad_terrains_are_named(name, message):
    with pytest.raises(ValueError, match=message):
        make_terrain(name)


def test_negative_sizes_and_unknown_sides_are_refused():
    with pytest.raises(ValueError, match="riser must be in"):
        stairs_down(-0.1)
    with pytest.raises(ValueError, match="unknown road side 'middle'; valid sides are left, right"):
        crowned_road(3.0, "middle")


@needs_model
@pytest.mark.parametrize("name", TERRAINS)
def test_the_env_ground_height_is_the_geometry_it_simulates(name):
    """Rays cast down onto the env's own scene hit the ground where ``ground_height_below``
    says, and the robot starts standing on the ground under its start."""
    from sb3_gaits.envs.cassie import CassieEnv

    env = CassieEnv(terrain=name)
    level = CassieEnv()
    env.reset(seed=0)
    level.reset(seed=0)
    m, d = env.model, env.data
    static_group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)  # the floor's; robot: 2, 3
    rng = np.random.default_rng(0)
    xs, ys = rng.uniform(-0.9, PATH_LENGTH - 0.1, 200), rng.uniform(-1.5, 1.5, 200)
    points = np.column_stack([xs, ys])
    down, geom = np.array([0.0, 0.0, -1.0]), np.zeros(1, dtype=np.int32)
    for x, y in points:
        distance = mujoco.mj_ray(m, d, np.array([x, y, 3.0]), down, static_group, 1, -1, geom)
        assert 3.0 - distance == pytest.approx(env.ground_height_below(x, y), abs=1e-9)
    start = env.ground_height_below(0.0, 0.0)
    assert d.qpos[2] - start == pytest.approx(level.data.qpos[2] - level.ground_height_below(0, 0))
    env.close()
    level.close()


@needs_model
def test_the_terrain_takes_the_floors_friction_and_keeps_the_floor_level():
    from sb3_gaits.envs.cassie import CassieEnv

    env = CassieEnv(terrain="stairs-down-10cm")
    names = [env.model.geom(i).name for i in range(env.model.ngeom)]
    terrain_geoms = [i for i, name in enumerate(names) if name.startswith("terrain-")]
    assert len(terrain_geoms) == 5
    for seed in range(3):
        _, info = env.reset(seed=seed)
        assert info["dynamics"]["slope_roll"] == info["dynamics"]["slope_pitch"] == 0.0
        floor = env.model.geom_friction[env.model.geom("floor").id, 0]
        assert np.all(env.model.geom_friction[terrain_geoms, 0] == floor)
    env.reset(seed=0, options={"friction": 0.2})
    assert np.all(env.model.geom_friction[terrain_geoms, 0] == 0.2)
    with pytest.raises(ValueError, match="floor_tilt needs a level floor under terrain 'stairs"):
        env.reset(seed=0, options={"floor_tilt": (0.0, 0.1)})
    with pytest.raises(ValueError, match="unknown terrain 'moon'"):
        CassieEnv(terrain="moon")
    env.close()
