"""Terrain: boxes added to Cassie's scene through ``mujoco.MjSpec`` (the Menagerie files are
never edited), and the height of the ground they make at any (x, y).

The robot starts at the origin heading +x; a terrain is laid out in that frame, over the
first :data:`PATH_LENGTH` metres of the path (enough for 8 s at 2 m/s). Every box is static
geometry of the world body, collides with the robot as the floor does, and is named
``terrain-<i>`` so that the env can give it the floor's (randomized) friction.

- ``curb-up-<h>cm``: a step up of h onto a raised walk, 1.5 m ahead;
- ``curb-down-<h>cm``: the robot starts on a raised walk whose edge is 1.5 m ahead;
- ``curb-edge-<h>cm``: a curb along the path from 0.6 m on, its edge under the pelvis, so
  that the left foot walks on it and the right one beside it;
- ``bumps-<h>cm``: 0.2 x 0.2 m blocks of height h scattered over the path from 0.8 m on;
- ``stairs-down-<h>cm``: the robot starts on a landing 5 risers of h up; 5 steps down of
  0.4 m treads begin 1.5 m ahead;
- ``crowned-road-<d>deg-<side>``: a road whose crown runs along the path 0.5 m to the robot's
  right (side ``left``: it walks the left half) or left (``right``), each half falling d
  degrees to its edge.

:func:`make_terrain` builds any of these (or other sizes) by name; :data:`TERRAINS` lists the
named ones the robustness suite uses.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import mujoco
import numpy as np

#: Metres of path every terrain covers, from the robot's start at x = 0.
PATH_LENGTH = 20.0
#: Where curbs and stairs begin, m ahead of the start.
EDGE_AT = 1.5
#: Tread of a stair, m.
STAIR_TREAD = 0.4
#: Number of stair risers.
STAIR_STEPS = 5
_GREY = (0.55, 0.55, 0.52, 1.0)


@dataclass(frozen=True)
class TerrainBox:
    """A box of the terrain, rolled (about x) by ``roll`` rad.

    :param center: (x, y, z) of its centre, m.
    :param half_size: half extents along its own axes, m.
    :param roll: rotation about the x axis, rad (a positive roll raises its +y side).
    """

    center: tuple[float, float, float]
    half_size: tuple[float, float, float]
    roll: float = 0.0

    def top_height_at(self, x: float, y: float) -> float | None:
        """Height of the top face above (x, y), or None when (x, y) is not under it."""
        cx, cy, cz = self.center
        hx, hy, hz = self.half_size
        if abs(x - cx) > hx:
            return None
        c, s = math.cos(self.roll), math.sin(self.roll)
        # The top face's two long edges in the (y, z) plane: centre + R (+-hy, hz).
        (y0, z0), (y1, z1) = ((cy + u * c - hz * s, cz + u * s + hz * c) for u in (-hy, hy))
        if not min(y0, y1) <= y <= max(y0, y1):
            return None
        return z0 + (z1 - z0) * (y - y0) / (y1 - y0)


@dataclass(frozen=True)
class Terrain:
    """Named static geometry on a level floor (see the module table).

    :param name: its name (as :func:`make_terrain` takes it).
    :param boxes: its boxes.
    """

    name: str
    boxes: tuple[TerrainBox, ...]

    def add_to(self, spec: mujoco.MjSpec) -> None:
        """Add the boxes to ``spec``'s world body, colliding with the robot as its floor does."""
        floor = spec.geom("floor")
        for i, box in enumerate(self.boxes):
            spec.worldbody.add_geom(
                name=f"terrain-{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=list(box.half_size),
                pos=list(box.center),
                quat=[math.cos(box.roll / 2), math.sin(box.roll / 2), 0.0, 0.0],
                contype=floor.contype,
                conaffinity=floor.conaffinity,
                condim=floor.condim,
                friction=list(floor.friction),
                rgba=list(_GREY),
            )

    def height_at(self, x: float, y: float) -> float:
        """Height of the ground at (x, y): the highest top face above it, else the floor (0)."""
        tops = (box.top_height_at(x, y) for box in self.boxes)
        return max((t for t in tops if t is not None), default=0.0)


def _platform(x0: float, x1: float, top: float, y_half: float = 2.0, y0: float = 0.0) -> TerrainBox:
    """A box from x0 to x1 whose top is at ``top`` and whose bottom is the floor."""
    return TerrainBox(((x0 + x1) / 2, y0, top / 2), ((x1 - x0) / 2, y_half, top / 2))


def curb(height: float, up: bool) -> Terrain:
    """A raised walk ``height`` m high, ahead of the robot (``up``) or under its start."""
    _check_size("curb height", height, 0.5)
    name = f"curb-{'up' if up else 'down'}-{_cm(height)}cm"
    x0, x1 = (EDGE_AT, PATH_LENGTH) if up else (-1.0, EDGE_AT)
    return Terrain(name, (_platform(x0, x1, height),))


def curb_edge(height: float) -> Terrain:
    """A curb along the path, its edge at y = 0 and its top on the robot's left."""
    _check_size("curb height", height, 0.5)
    return Terrain(f"curb-edge-{_cm(height)}cm", (_platform(0.6, PATH_LENGTH, height, 1.0, 1.0),))


def bumps(height: float, seed: int = 0) -> Terrain:
    """0.2 x 0.2 m blocks ``height`` m high, about every 0.3 m along the path and within 0.35 m
    of its centre line (the same layout for a given ``seed``)."""
    _check_size("bump height", height, 0.2)
    rng = np.random.default_rng(seed)
    boxes, x = [], 0.8
    while x < PATH_LENGTH:
        y = float(rng.uniform(-0.35, 0.35))
        boxes.append(TerrainBox((x, y, height / 2), (0.1, 0.1, height / 2)))
        x += float(rng.uniform(0.2, 0.4))
    return Terrain(f"bumps-{_cm(height)}cm", tuple(boxes))


def stairs_down(riser: float, steps: int = STAIR_STEPS, tread: float = STAIR_TREAD) -> Terrain:
    """A landing ``steps`` risers high under the start, then ``steps`` steps down."""
    _check_size("riser", riser, 0.3)
    if steps < 1 or not tread > 0:
        raise ValueError(f"stairs need steps >= 1 and a tread > 0 m, got {steps}, {tread}")
    boxes = [_platform(-1.0, EDGE_AT, steps * riser)]
    for i in range(1, steps):
        x0 = EDGE_AT + (i - 1) * tread
        boxes.append(_platform(x0, x0 + tread, (steps - i) * riser))
    return Terrain(f"stairs-down-{_cm(riser)}cm", tuple(boxes))


def crowned_road(
    degrees: float, side: str, half_width: float = 3.0, offset: float = 0.5
) -> Terrain:
    """A road along the path whose two halves fall ``degrees`` from the crown to its edges,
    the crown ``offset`` m to the robot's right (``side="left"``: it walks the left half) or
    left (``"right"``)."""
    if side not in ("left", "right"):
        raise ValueError(f"unknown road side {side!r}; valid sides are left, right")
    _check_size("cross slope", degrees, 15.0, unit="deg")
    theta = math.radians(degrees)
    crown_y = -offset if side == "left" else offset
    crown_z = half_width * math.tan(theta)
    thickness = crown_z + 0.1  # reaches below the floor everywhere
    hy, hz = half_width / (2 * math.cos(theta)), thickness / 2
    x0, x1 = -1.0, PATH_LENGTH
    boxes = []
    for sign in (1.0, -1.0):  # the half on the crown's +y side, then its -y side
        roll = -sign * theta
        y_mid = crown_y + sign * half_width / 2
        z_mid = crown_z - half_width / 2 * math.tan(theta)
        center = (
            (x0 + x1) / 2,
            y_mid + hz * math.sin(roll),
            z_mid - hz * math.cos(roll),
        )
        boxes.append(TerrainBox(center, ((x1 - x0) / 2, hy, hz), roll))
    return Terrain(f"crowned-road-{degrees:g}deg-{side}", tuple(boxes))


_PATTERNS = {
    r"curb-up-(?P<size>[\d.]+)cm": lambda s: curb(s / 100, up=True),
    r"curb-down-(?P<size>[\d.]+)cm": lambda s: curb(s / 100, up=False),
    r"curb-edge-(?P<size>[\d.]+)cm": lambda s: curb_edge(s / 100),
    r"bumps-(?P<size>[\d.]+)cm": lambda s: bumps(s / 100),
    r"stairs-down-(?P<size>[\d.]+)cm": lambda s: stairs_down(s / 100),
    r"crowned-road-(?P<size>[\d.]+)deg-left": lambda s: crowned_road(s, "left"),
    r"crowned-road-(?P<size>[\d.]+)deg-right": lambda s: crowned_road(s, "right"),
}
_FORMS = (
    "curb-up-<h>cm, curb-down-<h>cm, curb-edge-<h>cm, bumps-<h>cm, stairs-down-<h>cm, "
    "crowned-road-<d>deg-left|right"
)

#: The terrains of the robustness suite, by name.
TERRAINS = (
    "curb-up-5cm",
    "curb-up-10cm",
    "curb-down-5cm",
    "curb-down-10cm",
    "curb-edge-5cm",
    "bumps-2cm",
    "bumps-4cm",
    "stairs-down-10cm",
    "stairs-down-15cm",
    "crowned-road-2deg-left",
    "crowned-road-2deg-right",
    "crowned-road-5deg-left",
    "crowned-road-5deg-right",
)


def make_terrain(terrain: str | Terrain) -> Terrain:
    """The :class:`Terrain` of a name such as ``"stairs-down-15cm"`` (see the module table), or
    the terrain itself; ``ValueError`` naming the valid forms for anything else."""
    if isinstance(terrain, Terrain):
        return terrain
    if isinstance(terrain, str):
        for pattern, build in _PATTERNS.items():
            match = re.fullmatch(pattern, terrain)
            if match:
                return build(float(match["size"]))
    raise ValueError(
        f"unknown terrain {terrain!r}; valid terrains are {_FORMS} (e.g. {TERRAINS[0]})"
    )


def _check_size(what: str, value: float, largest: float, unit: str = "m") -> None:
    if not (math.isfinite(value) and 0 < value <= largest):
        raise ValueError(f"{what} must be in (0, {largest:g}] {unit}, got {value!r}")


def _cm(metres: float) -> str:
    return f"{metres * 100:g}"
