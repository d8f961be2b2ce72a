"""Interrupting a sweep leaves no Ray or worker processes behind (its own local Ray)."""

import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import TINY_TRAINING, ray_and_child_processes

pytest.importorskip("ray")
psutil = pytest.importorskip("psutil")

pytestmark = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)


def _sigint_as_in_a_terminal():
    # A shell starts background jobs (`cmd &`, as a CI script or `nohup` may) with SIGINT
    # ignored, the child inherits that, and Python then never installs its KeyboardInterrupt
    # handler: the sweep would not see Ctrl-C at all. A foreground process in a terminal has
    # the default, so the sweep starts with it here whatever this test inherited.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupted_sweep_leaves_no_processes(tmp_path):
    before = ray_and_child_processes(os.getpid())
    cmd = [
        sys.executable,
        "-m",
        "sb3_gaits",
        "sweep",
        "--gaits",
        "walk",
        "--seeds",
        "0",
        "1",
        "-o",
        str(tmp_path),
        "-n",
        "100000",
        "--cpus-per-run",
        "1",
        "--",
        *TINY_TRAINING,
    ]
    log = tmp_path / "sweep.log"
    with log.open("wb") as sink:
        sweep = subprocess.Popen(
            cmd, stdout=sink, stderr=subprocess.STDOUT, preexec_fn=_sigint_as_in_a_terminal
        )
    deadline = time.time() + 180
    while time.time() < deadline and not list(tmp_path.glob("runs/*/ppo_lstm")):
        time.sleep(1)  # wait until the runs are training
    assert list(tmp_path.glob("runs/*/ppo_lstm")), log.read_text()[-3000:]
    time.sleep(3)
    sweep.send_signal(signal.SIGINT)
    try:
        sweep.wait(timeout=300)  # Ray can take over 120 s to stop its workers on a loaded machine
    except subprocess.TimeoutExpired:
        sweep.kill()
        sweep.wait()
    output = log.read_text()
    assert sweep.returncode == 130, output[-3000:]
    assert "stopping 2 unfinished runs" in output
    time.sleep(5)
    left = ray_and_child_processes(os.getpid()) - before
    alive = [p for p in left if psutil.pid_exists(p)]
    assert not alive, [psutil.Process(p).cmdline() for p in alive if psutil.pid_exists(p)]
    assert not list(tmp_path.glob("runs/*/DONE"))
