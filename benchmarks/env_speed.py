"""Env speed against the physics limit, and SubprocVecEnv scaling (issue: CassieGait-v0 speed).

Run: ``MENAGERIE_ROOT=../shared/menagerie python benchmarks/env_speed.py``

Prints, from one run on this machine:
- env steps per second of ``gymnasium.make("CassieGait-v0")`` under small random actions
  (resets included), dynamics randomization on;
- the physics limit measured in the same run: the raw ``mj_step(nstep=frame_skip)`` rate of the
  same model replaying the very states the env visited, i.e. mj_step's rate divided by the
  physics steps per action, and the same from a standing pose;
- the ratio of the two, measured two ways: in alternating blocks (up to 100 env steps in a hot
  loop, then their replays in a hot loop: the target's measurement, as training runs the env)
  and step by step (each env step followed by its replays: the same machine conditions to the
  millisecond, but each env step then follows two replays and an ``mj_forward`` in another
  MjData, while each replay starts warm right after its ``mj_forward``, so this ratio reads low);
- the env's own physics on the same states (sensors only in the last physics step of an
  action, as the env runs them), to split the gap into physics saved and Python spent;
- DummyVecEnv with one env, and SubprocVecEnv totals with 1, 2 and 4 workers.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import mujoco
import numpy as np

import sb3_gaits  # noqa: F401  (registers the ids)


def _start(env_id: str, n_steps: int, seed: int, **kwargs):
    """The env (reset), its base, a second MjData for the replays, and the random actions."""
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-0.1, 0.1, (n_steps, env.action_space.shape[0]))
    env.reset(seed=seed)
    return env, env.unwrapped, mujoco.MjData(env.unwrapped.model), actions


def _timed_physics(base, data, own: bool) -> float:
    """Seconds of one action's physics on ``data``: the env's own, or plain ``mj_step``."""
    start = time.perf_counter()
    if own:
        simulate(base, data)
    else:
        mujoco.mj_step(base.model, data, nstep=base.frame_skip)
    return time.perf_counter() - start


def env_and_limit_rates(env_id: str, n_steps: int, seed: int = 0, **kwargs):
    """Env steps per second, and the physics limit on the very states the env visits.

    Each env step is followed by two replays of the state it started from (all of MjData,
    the solver's warm start included) in a second MjData of the same model, each timed:
    plain ``mj_step(nstep=frame_skip)`` (the physics limit), and the env's own physics
    (sensors in the last physics step only). Interleaving them makes all three see the same
    machine conditions (these machines drift by tens of percent between runs a minute apart).

    :return: env steps/s, limit actions/s, own-physics actions/s, and the env's base.
    """
    env, base, replay, actions = _start(env_id, n_steps, seed, **kwargs)
    m = base.model
    env_time = physics_time = own_physics_time = 0.0
    start_state = mujoco.MjData(m)
    for a in actions:
        d = base.data
        mujoco.mj_copyData(start_state, m, d)
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(a)
        env_time += time.perf_counter() - start
        for own in (False, True):
            mujoco.mj_copyData(replay, m, start_state)
            replay.ctrl[:] = d.ctrl  # the targets this step used; the gains are in the model
            mujoco.mj_forward(m, replay)
            elapsed = _timed_physics(base, replay, own)
            if own:
                own_physics_time += elapsed
            else:
                physics_time += elapsed
        if terminated or truncated:
            start = time.perf_counter()
            env.reset()
            env_time += time.perf_counter() - start
    return n_steps / env_time, n_steps / physics_time, n_steps / own_physics_time, base


_STATE = mujoco.mjtState.mjSTATE_INTEGRATION  # qpos, qvel, act, ctrl, warm start, ...


def env_and_limit_rates_in_blocks(
    env_id: str, n_steps: int, block: int = 100, seed: int = 0, **kwargs
):
    """Env steps per second and the physics limit, timed in alternating hot loops.

    Up to ``block`` env steps run back to back (their start states, PD targets and gains
    recorded outside the timer), then each recorded step is replayed twice in a second
    MjData, plain ``mj_step(nstep=frame_skip)`` (the limit) and the env's own physics, each
    in its own loop.
    A block ends with its episode, and is replayed before the reset re-randomizes the model,
    so every replay runs on the model its step ran on. Resets count as env time.

    :return: env steps/s, limit actions/s, own-physics actions/s.
    """
    env, base, replay, actions = _start(env_id, n_steps, seed, **kwargs)
    m = base.model
    states = np.empty((block, mujoco.mj_stateSize(m, _STATE)))
    gains = np.empty((block, *m.actuator_gainprm.shape))
    biases = np.empty((block, *m.actuator_biasprm.shape))
    targets = np.empty((block, m.nu))
    env_time = physics_time = own_physics_time = 0.0
    done = 0
    while done < n_steps:
        k, episode_over = 0, False
        while k < block and done < n_steps and not episode_over:
            mujoco.mj_getState(m, base.data, states[k], _STATE)
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(actions[done])
            env_time += time.perf_counter() - start
            # The step set its targets and gains before its physics: replay with those.
            targets[k], gains[k], biases[k] = base.data.ctrl, m.actuator_gainprm, m.actuator_biasprm
            k, done, episode_over = k + 1, done + 1, terminated or truncated
        gain, bias = m.actuator_gainprm.copy(), m.actuator_biasprm.copy()
        for own in (False, True):
            elapsed = 0.0
            for j in range(k):
                mujoco.mj_setState(m, replay, states[j], _STATE)
                replay.ctrl[:] = targets[j]
                m.actuator_gainprm[:], m.actuator_biasprm[:] = gains[j], biases[j]
                elapsed += _timed_physics(base, replay, own)
            if own:
                own_physics_time += elapsed
            else:
                physics_time += elapsed
        m.actuator_gainprm[:], m.actuator_biasprm[:] = gain, bias
        if episode_over:
            start = time.perf_counter()
            env.reset()
            env_time += time.perf_counter() - start
    env.close()
    return n_steps / env_time, n_steps / physics_time, n_steps / own_physics_time


def simulate(base, data) -> None:
    """The env's own physics of one action (``CassieEnv._simulate``) on another MjData."""
    own = base.data
    base.data = data
    try:
        base._simulate(base.frame_skip)
    finally:
        base.data = own


def standing_rate(base, seconds: float = 3.0):
    m, d = base.model, base.data
    steps, total = 0, 0.0
    while total < seconds:
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        t = time.perf_counter()
        mujoco.mj_step(m, d, nstep=1000)
        total += time.perf_counter() - t
        steps += 1000
    return steps / total


def vec_env_rate(n_envs: int, n_steps: int, subproc: bool = True):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    cls = SubprocVecEnv if subproc else DummyVecEnv
    venv = make_vec_env("CassieGait-v0", n_envs=n_envs, seed=0, vec_env_cls=cls)
    rng = np.random.default_rng(0)
    venv.reset()
    actions = rng.uniform(-0.1, 0.1, (n_steps, n_envs, 30))
    start = time.perf_counter()
    for a in actions:
        venv.step(a)
    elapsed = time.perf_counter() - start
    venv.close()
    return n_steps * n_envs / elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--subproc-steps", type=int, default=1500)
    args = parser.parse_args()
    print(f"cores: {os.cpu_count()}, mujoco {mujoco.__version__}")
    for label, kwargs in [
        ("2 kHz physics (default)", {}),
        ("1 kHz physics", {"physics_dt": "1kHz"}),
    ]:
        rate, limit, own = env_and_limit_rates_in_blocks("CassieGait-v0", args.steps, **kwargs)
        print(
            f"{label}, in blocks: env {rate:7.1f} steps/s | physics limit on the same states "
            f"{limit:7.1f} actions/s (ratio {rate / limit:.3f}) | the env's own physics "
            f"{own:7.1f} actions/s (env/own {rate / own:.3f}, own/limit {own / limit:.3f})"
        )
        rate, limit, own, base = env_and_limit_rates("CassieGait-v0", args.steps, **kwargs)
        stand = standing_rate(base) / base.nominal_frame_skip
        print(
            f"{label}, step by step: env {rate:7.1f} steps/s | physics limit on the same states "
            f"{limit:7.1f} actions/s (ratio {rate / limit:.3f}) | the env's own physics "
            f"{own:7.1f} actions/s (env/own {rate / own:.3f}, own/limit {own / limit:.3f}) | "
            f"standing-pose limit {stand:7.1f} actions/s (ratio {rate / stand:.3f})"
        )
    print(f"DummyVecEnv x1:   {vec_env_rate(1, args.subproc_steps, False):7.1f} steps/s")
    for n in (1, 2, 4):
        print(f"SubprocVecEnv x{n}: {vec_env_rate(n, args.subproc_steps):7.1f} steps/s in total")


if __name__ == "__main__":
    main()
