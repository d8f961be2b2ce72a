"""Test setup: headless rendering and the offline Cassie model.

``MUJOCO_GL`` is read when mujoco is imported, so it is set here before any test module
imports it. ``MENAGERIE_ROOT`` points at ``../shared/menagerie`` (the offline copy of the
model beside the repository) when it exists and the caller has not set it.
"""

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

_SHARED_MENAGERIE = Path(__file__).resolve().parents[1].parent / "shared" / "menagerie"
if "MENAGERIE_ROOT" not in os.environ and (_SHARED_MENAGERIE / "agility_cassie").is_dir():
    os.environ["MENAGERIE_ROOT"] = str(_SHARED_MENAGERIE)


#: rl-zoo overrides for training runs that take seconds (tests only).
TINY_TRAINING = [
    "--hyperparams",
    "n_steps:64",
    "trajectories_per_batch:4",
    "policy_kwargs:dict(lstm_hidden_size=16)",
]


def tiny_train_args(env_id: str, n_samples: int, folder, *extra: str) -> list[str]:
    """``sb3-gaits train`` arguments of a seconds-long run of ``env_id`` into ``folder``."""
    return [
        "train",
        "--env",
        env_id,
        "-n",
        str(n_samples),
        "-f",
        str(folder),
        *extra,
        *TINY_TRAINING,
    ]


def tiny_sweep_args(out, gaits: list[str], seeds: list[int]) -> list[str]:
    """``sb3-gaits sweep`` arguments of seconds-long runs of ``gaits`` x ``seeds`` into ``out``,
    each evaluated with one 30-step episode at 0.5 m/s."""
    return [
        "sweep",
        "--gaits",
        *gaits,
        "--seeds",
        *map(str, seeds),
        "-o",
        str(out),
        "-n",
        "128",
        "--speeds",
        "0.5",
        "--episodes",
        "1",
        "--steps",
        "30",
        "--cpus-per-run",
        "1",
        "--",
        *TINY_TRAINING,
    ]


def ray_and_child_processes(root_pid: int) -> set[int]:
    """The pids of every Ray process on this machine and of ``root_pid``'s descendants."""
    import psutil

    procs = set()
    for p in psutil.process_iter(["pid", "cmdline"]):
        cmd = " ".join(p.info["cmdline"] or [])
        if "raylet" in cmd or "gcs_server" in cmd or "ray::" in cmd or "default_worker" in cmd:
            procs.add(p.info["pid"])
    try:
        procs |= {c.pid for c in psutil.Process(root_pid).children(recursive=True)}
    except psutil.NoSuchProcess:
        pass
    return procs


#: Modules whose tests train, start processes or Ray, or run the entry points: the suite's
#: "slow" part. ``pytest -m "not slow"`` runs the rest, for everyday work.
SLOW_MODULES = {
    "test_actor_workers",
    "test_actor_workers_exit",
    "test_entry_points",
    "test_ray_entry_points",
    "test_ray_vec_env",
    "test_sweep_interrupt",
    "test_trained_agents",
    "test_training",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.module.__name__.rsplit(".", 1)[-1] in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
