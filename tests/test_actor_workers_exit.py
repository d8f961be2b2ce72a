"""Workers of an ActorWorkerVecEnv stop collecting when the training process dies."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)

TRAINER = textwrap.dedent(
    """
    import numpy as np
    from stable_baselines3.common.env_util import make_vec_env
    from sb3_gaits.actor_workers import ActorWorkerVecEnv
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    venv = make_vec_env("CassieWalk-v0", n_envs=2, vec_env_cls=ActorWorkerVecEnv)
    model = MirrorRecurrentPPO("PDGainLstmPolicy", venv, n_steps=8,
                               policy_kwargs=dict(lstm_hidden_size=8))
    venv.reset()
    print(*[p.pid for p in venv.processes], flush=True)
    zero = np.zeros((2, 2, 8), np.float32)
    venv.collect_segments(model.policy.actor_copy(), None, 10**7, (zero, zero),
                          [True, True], [0, 1], 300)
    """
)


def alive(pid: int) -> bool:
    # A zombie is gone for our purposes. A reaped process has no /proc entry: opening it fails
    # with ENOENT, or with ESRCH when the process is reaped while it is being opened.
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except (ProcessLookupError, FileNotFoundError):
        return False


def test_workers_exit_when_the_trainer_is_killed():
    trainer = subprocess.Popen([sys.executable, "-c", TRAINER], stdout=subprocess.PIPE, text=True)
    try:
        workers = [int(pid) for pid in trainer.stdout.readline().split()]
        assert len(workers) == 2 and all(alive(pid) for pid in workers)
        time.sleep(2.0)  # well inside the ten-million-step segment
        trainer.send_signal(signal.SIGKILL)
        trainer.wait()
        deadline = time.monotonic() + 30.0
        while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not any(alive(pid) for pid in workers), "workers still running"
    finally:
        trainer.kill()
