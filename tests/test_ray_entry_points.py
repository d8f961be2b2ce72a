"""The real entry points on a local Ray of their own, under a hard time limit.

Each test runs ``python -m sb3_gaits.train --vec-env ray`` or ``python -m sb3_gaits sweep`` in
a subprocess with no ``RAY_ADDRESS``, so the command starts (and must stop) its own local Ray,
bound to loopback, exactly as a user's first try does. A command still running at its limit
fails the test, with its output, instead of hanging the suite.
"""

import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import TINY_TRAINING, ray_and_child_processes, tiny_sweep_args

pytest.importorskip("ray")
psutil = pytest.importorskip("psutil")

pytestmark = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)

#: The most a tiny run may take, Ray's start and stop included (seconds).
LIMIT_S = 300


def run_limited(cmd: list[str], cwd) -> str:
    """Run ``cmd`` to its end within LIMIT_S; fail the test on time-out or a non-zero exit."""
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    proc = subprocess.Popen(
        cmd,
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        out, _ = proc.communicate(timeout=LIMIT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        pytest.fail(f"{' '.join(cmd[:4])} ran past {LIMIT_S} s:\n{out[-4000:]}")
    assert proc.returncode == 0, out[-4000:]
    assert "Traceback" not in out, out[-4000:]
    return out


def assert_no_ray_processes_left(before: set[int]) -> None:
    deadline = time.time() + 30  # Ray's processes take a moment to exit after shutdown
    while True:
        alive = [p for p in ray_and_child_processes(os.getpid()) - before if psutil.pid_exists(p)]
        if not alive or time.time() > deadline:
            break
        time.sleep(1)
    assert not alive, [psutil.Process(p).cmdline() for p in alive if psutil.pid_exists(p)]


def test_train_on_a_local_ray_saves_a_model_that_loads(tmp_path):
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    before = ray_and_child_processes(os.getpid())
    # The config's two training envs plus rl-zoo's eval env: the eval env once held one of
    # a 2-CPU machine's Ray CPUs and the second training actor waited for ever.
    out = run_limited(
        [
            sys.executable,
            "-m",
            "sb3_gaits.train",
            "--algo",
            "ppo_lstm",
            "--env",
            "CassieWalk-v0",
            "--vec-env",
            "ray",
            "-n",
            "128",
            "-f",
            str(tmp_path / "logs"),
            "--seed",
            "2",
            "--ray-startup-timeout",
            "120",
            *TINY_TRAINING,
        ],
        cwd=tmp_path,
    )
    assert "Started a local Ray instance" in out
    saved = tmp_path / "logs" / "ppo_lstm" / "CassieWalk-v0_1" / "CassieWalk-v0.zip"
    model = MirrorRecurrentPPO.load(saved, device="cpu")
    assert model.num_timesteps >= 128
    assert model.observation_space.shape == (43,)
    assert_no_ray_processes_left(before)


def test_sweep_of_two_tiny_runs_on_a_local_ray(tmp_path):
    import json

    before = ray_and_child_processes(os.getpid())
    out = run_limited(
        [sys.executable, "-m", "sb3_gaits", *tiny_sweep_args(tmp_path / "sweep", ["walk"], [0, 1])],
        cwd=tmp_path,
    )
    assert "finished walk seed 0" in out and "finished walk seed 1" in out
    for seed in (0, 1):
        assert (tmp_path / "sweep" / "runs" / f"walk_seed{seed}" / "DONE").is_file()
    rows = json.loads((tmp_path / "sweep" / "summary.json").read_text())
    assert sorted(r["seed"] for r in rows) == [0, 1]
    assert_no_ray_processes_left(before)
