"""Loading MuJoCo Menagerie's ``agility_cassie`` through the ``mujoco-menagerie`` package.

With internet, the package downloads and checksums the model on first use. Offline, point
``MENAGERIE_ROOT`` at a folder holding ``agility_cassie/`` (one sub-folder per robot); the test
suite and CI use ``../shared/menagerie`` that way. The model files are never part of sb3-gaits.
"""

from __future__ import annotations

import os

import mujoco

CASSIE = "agility_cassie"


class CassieModelUnavailable(RuntimeError):
    """The Cassie model could be had neither from ``MENAGERIE_ROOT`` nor by download."""


def load_cassie_spec(entry: str = "scene") -> mujoco.MjSpec:
    """Parse Menagerie's Cassie into an editable ``MjSpec`` (to add sensors, say).

    :param entry: ``"scene"`` (default) for the robot with the scene's floor and lights, or
        ``"cassie"`` for the robot alone.
    :raises CassieModelUnavailable: when the model is neither under ``MENAGERIE_ROOT`` nor
        downloadable; the message says which and how to fix it.
    """
    import mujoco_menagerie

    robot = mujoco_menagerie.get(CASSIE)
    # Checked here, before the package fetches anything: offline, a typo would otherwise
    # surface as a failed download.
    if entry not in robot.entry_names:
        raise ValueError(
            f"unknown Cassie entry point {entry!r}; choose from {', '.join(robot.entry_names)}"
        )
    try:
        return robot.spec(entry)
    except mujoco_menagerie.MenagerieError as err:
        root = os.environ.get("MENAGERIE_ROOT")
        where = (
            f"MENAGERIE_ROOT={root} has no usable {CASSIE}/ folder"
            if root
            else "MENAGERIE_ROOT is not set and the download failed"
        )
        raise CassieModelUnavailable(
            f"cannot load the Cassie model: {where} ({err}). Connect to the internet so "
            f"mujoco-menagerie can download it, or set MENAGERIE_ROOT to a folder that holds "
            f"{CASSIE}/cassie.xml and scene.xml."
        ) from err


def load_cassie_model(entry: str = "scene") -> mujoco.MjModel:
    """Compile Menagerie's Cassie and return the ``MjModel``.

    :param entry: ``"scene"`` (default) for the robot with the scene's floor and lights, or
        ``"cassie"`` for the robot alone.
    :raises CassieModelUnavailable: as :func:`load_cassie_spec`.
    """
    return load_cassie_spec(entry).compile()
