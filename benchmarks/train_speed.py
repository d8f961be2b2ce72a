"""Training speed (issue: training stack): end-to-end samples per second against env-only
stepping, and the update time of MirrorRecurrentPPO against stock RecurrentPPO.

Run: ``MENAGERIE_ROOT=../shared/menagerie python benchmarks/train_speed.py``; with
``--compare-physics 1kHz 520Hz 2kHz`` it compares end-to-end training at those physics presets
instead (``ActorWorkerVecEnv``, the presets in turn, median of ``--repeats``).

- End to end: ``MirrorRecurrentPPO`` (paper architecture, mirror loss on) learning on 2
  ``CassieWalk-v0`` envs in subprocesses, samples per wall-clock second over whole
  rollout+update iterations, against the same 2 subprocess envs stepped with random actions;
  once with ``SubprocVecEnv`` (the actor steps in the main process) and once with
  ``ActorWorkerVecEnv`` (each worker steps a copy of the actor beside its env).
- Update: one rollout of the same envs, then ``train()`` of our algorithm (whole-trajectory
  minibatches of 32, with and without the mirror loss) and of stock sb3-contrib RecurrentPPO
  with the same LSTM sizes and the same samples per minibatch (9,600 time steps = 32 x 300),
  on the very same buffer contents; and stock with its default batch_size of 128 time steps,
  the regime of sb3-contrib issue #113.

With ``--profile`` it instead takes one training iteration at the zoo config
(``zoo_configs/ppo_lstm.yml``, ``CassieWalk-v0``: its rollout size, hyperparameters, env kwargs,
physics preset and callbacks, ``ActorWorkerVecEnv``) apart: the wall-clock time per training
sample of each part, and the core time per sample inside the env workers (physics, the env's
Python, the actor), timed where they run.

Falls are switched off in these envs (pelvis height and tilt limits out of reach) so that
episodes run to the 300-step limit, as a trained policy's do; with a random policy's
30-step episodes the stock per-step loop would look cheaper than it is in real training.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from functools import partial

import gymnasium as gym
import numpy as np
import torch as th
from sb3_contrib import RecurrentPPO
from sb3_contrib.common.recurrent.buffers import RecurrentRolloutBuffer
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize

import sb3_gaits  # noqa: F401
from sb3_gaits.actor_workers import ActorRolloutWrapper, ActorWorkerVecEnv
from sb3_gaits.policies import LstmActor
from sb3_gaits.ppo_mirror import MirrorRecurrentPPO
from sb3_gaits.run_folder import read_zoo_yaml
from sb3_gaits.zoo import CONF_FILE

ENV_KWARGS = {"min_pelvis_height": -10.0, "max_tilt": 10.0}


def make_envs(n_envs: int = 2, vec_env_cls=SubprocVecEnv, physics_dt="2kHz"):
    venv = make_vec_env(
        "CassieWalk-v0",
        n_envs=n_envs,
        seed=0,
        vec_env_cls=vec_env_cls,
        env_kwargs={**ENV_KWARGS, "physics_dt": physics_dt},
    )
    return VecNormalize(venv, norm_reward=False)


def env_only_rate(n_samples: int) -> float:
    venv = make_envs()
    venv.reset()
    rng = np.random.default_rng(0)
    steps = n_samples // venv.num_envs
    start = time.perf_counter()
    for _ in range(steps):
        venv.step(rng.uniform(-0.1, 0.1, (venv.num_envs, 30)))
    elapsed = time.perf_counter() - start
    venv.close()
    return steps * venv.num_envs / elapsed


def end_to_end_rate(
    n_steps: int, iterations: int, vec_env_cls=SubprocVecEnv, physics_dt="2kHz"
) -> float:
    venv = make_envs(vec_env_cls=vec_env_cls, physics_dt=physics_dt)
    model = MirrorRecurrentPPO("PDGainLstmPolicy", venv, n_steps=n_steps, seed=0)
    model.learn(n_steps * venv.num_envs)  # warm-up iteration (allocations, first compile)
    start = time.perf_counter()
    model.learn(n_steps * venv.num_envs * iterations, reset_num_timesteps=False)
    elapsed = time.perf_counter() - start
    venv.close()
    return n_steps * venv.num_envs * iterations / elapsed


def update_times(n_steps: int) -> dict[str, float]:
    venv = make_envs()
    ours = MirrorRecurrentPPO("PDGainLstmPolicy", venv, n_steps=n_steps, seed=0)
    ours.learn(n_steps * venv.num_envs)  # fills the buffer (and trains once)
    buffer = ours.rollout_buffer
    times = {}
    for coef, gradient in ((0.4, True), (0.4, False), (0.0, True)):
        ours.mirror_coef, ours.mirror_gradient = coef, gradient
        start = time.perf_counter()
        ours.train()
        label = f"mirror_coef={coef}" + ("" if coef == 0 else f", mirror_gradient={gradient}")
        times[f"ours ({label})"] = time.perf_counter() - start
    for batch_size in (9600, 128):
        stock = RecurrentPPO(
            "MlpLstmPolicy",
            venv,
            n_steps=n_steps,
            batch_size=batch_size,
            n_epochs=4,
            seed=0,
            policy_kwargs=dict(lstm_hidden_size=128, n_lstm_layers=2, net_arch=dict(pi=[], vf=[])),
        )
        stock._setup_learn(n_steps, None)
        for name in (
            "observations",
            "actions",
            "rewards",
            "returns",
            "episode_starts",
            "values",
            "log_probs",
            "advantages",
            "hidden_states_pi",
            "cell_states_pi",
            "hidden_states_vf",
            "cell_states_vf",
        ):
            getattr(stock.rollout_buffer, name)[:] = getattr(buffer, name)
        stock.rollout_buffer.full = True
        start = time.perf_counter()
        stock.train()
        label = "stock RecurrentPPO" if batch_size == 9600 else "stock, its default batch_size=128"
        times[label] = time.perf_counter() - start
    episode_starts = buffer.episode_starts.sum()
    venv.close()
    return times, int(episode_starts)


def compare_physics(presets: list[str], n_steps: int, iterations: int, repeats: int) -> None:
    """End-to-end samples/s with ActorWorkerVecEnv at each physics preset, the presets taken
    in turn ``repeats`` times (so a slow spell of the machine hits them alike); medians and
    their ratios to the first preset."""
    rates: dict[str, list[float]] = {p: [] for p in presets}
    for _ in range(repeats):
        for preset in presets:
            rates[preset].append(end_to_end_rate(n_steps, iterations, ActorWorkerVecEnv, preset))
    base = float(np.median(rates[presets[0]]))
    print(f"end to end, ActorWorkerVecEnv, median of {repeats} (ratio to {presets[0]}):")
    for preset, values in rates.items():
        median = float(np.median(values))
        runs = ", ".join(f"{v:.0f}" for v in values)
        print(f"  {preset:6s} {median:7.1f} samples/s  ({median / base:.2f}x)   runs: {runs}")


class TimedEnv(gym.Wrapper):
    """Accumulates, in the process that steps it, the seconds of ``step`` and of the physics
    inside it (``CassieEnv._simulate``, the ``mj_step`` calls)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.seconds = dict.fromkeys(("env_step", "physics", "segment", "actor", "steps"), 0.0)
        base = env.unwrapped
        simulate = base._simulate

        def timed_simulate(nstep: int) -> None:
            start = time.perf_counter()
            simulate(nstep)
            self.seconds["physics"] += time.perf_counter() - start

        base._simulate = timed_simulate

    def step(self, action):
        start = time.perf_counter()
        out = self.env.step(action)
        self.seconds["env_step"] += time.perf_counter() - start
        self.seconds["steps"] += 1
        return out

    def take_seconds(self) -> dict:
        taken, self.seconds = (
            self.seconds,
            dict.fromkeys(("env_step", "physics", "segment", "actor", "steps"), 0.0),
        )
        return taken


def _timed(fn, key: str):
    """``fn``, adding its seconds to the worker's ``TimedEnv`` under ``key``."""

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            ActorRolloutWrapper.timed_env.seconds[key] += time.perf_counter() - start

    return timed


def _timed_env(env_id: str, env_kwargs: dict, seed: int) -> gym.Env:
    env = TimedEnv(gym.make(env_id, **env_kwargs))
    env.reset(seed=seed)
    # In this worker process only: also time the whole segment collection and the actor.
    if not hasattr(ActorRolloutWrapper, "timed_env"):
        ActorRolloutWrapper.timed_env = env
        ActorRolloutWrapper.collect_segment = _timed(ActorRolloutWrapper.collect_segment, "segment")
        LstmActor.step = _timed(LstmActor.step, "actor")
        LstmActor.sample = _timed(LstmActor.sample, "actor")
    return env


class PartTimer:
    """Seconds spent in wrapped callables, by name."""

    def __init__(self):
        self.seconds: dict[str, float] = defaultdict(float)

    def wrap(self, name: str, fn):
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[name] += time.perf_counter() - start

        return timed


def zoo_setup(env_id: str) -> tuple[dict, dict, list]:
    """(algorithm kwargs, env kwargs, callback classes) of ``env_id`` in the zoo config."""
    import importlib

    config = dict(read_zoo_yaml(CONF_FILE)[env_id])
    env_kwargs = dict(config.get("env_kwargs", {}))
    if "schedule" in config:  # a recipe: its first stage's settings
        from sb3_gaits.schedule import read_schedule

        schedule = read_schedule(config)
        env_kwargs, config = schedule.values_at(0, env_kwargs, config)
    hyper = {
        k: v
        for k, v in config.items()
        if k not in ("n_timesteps", "n_envs", "normalize", "env_kwargs", "callback")
    }
    hyper["policy_kwargs"] = eval(hyper.get("policy_kwargs", "{}"))  # noqa: S307 (our own yml)
    callbacks = []
    for path in config.get("callback", []):
        module, name = path.rsplit(".", 1)
        callbacks.append(getattr(importlib.import_module(module), name))
    return hyper, env_kwargs, callbacks


def profile_iteration(env_id: str, n_steps: int | None, physics_dt: str | None) -> None:
    """Take one training iteration at the zoo config apart (the second of two: the first
    allocates) and print where a sample's time goes."""
    hyper, env_kwargs, callback_classes = zoo_setup(env_id)
    if n_steps is not None:
        hyper["n_steps"] = n_steps
    if physics_dt is not None:
        env_kwargs["physics_dt"] = physics_dt
    env_kwargs.update(ENV_KWARGS)
    n_envs = 2
    fns = [partial(_timed_env, env_id, env_kwargs, seed) for seed in range(n_envs)]
    venv = VecNormalize(ActorWorkerVecEnv(fns), norm_reward=False)
    model = MirrorRecurrentPPO(env=venv, seed=0, **hyper)
    samples = model.n_steps * n_envs
    timer = PartTimer()
    workers = venv.venv
    workers.collect_segments = timer.wrap("rollout in the workers", workers.collect_segments)
    model.policy.critic_values = timer.wrap("critic pass", model.policy.critic_values)
    model.train = timer.wrap("update (train)", model.train)
    model.collect_rollouts = timer.wrap("rollout total", model.collect_rollouts)
    gae = RecurrentRolloutBuffer.compute_returns_and_advantage
    RecurrentRolloutBuffer.compute_returns_and_advantage = timer.wrap("GAE", gae)
    callbacks = CallbackList([cls() for cls in callback_classes])
    callbacks.on_step = timer.wrap("callbacks (on_step)", callbacks.on_step)
    try:
        model.learn(samples, callback=callbacks)  # first iteration: allocations
        timer.seconds.clear()
        workers.env_method("take_seconds")
        start = time.perf_counter()
        model.learn(samples, callback=callbacks, reset_num_timesteps=False)
        total = time.perf_counter() - start
        in_workers = workers.env_method("take_seconds")
    finally:
        RecurrentRolloutBuffer.compute_returns_and_advantage = gae
        venv.close()

    t = timer.seconds
    steps = sum(w["steps"] for w in in_workers)
    physics = sum(w["physics"] for w in in_workers) / steps
    env_python = sum(w["env_step"] - w["physics"] for w in in_workers) / steps
    in_rollout = t["rollout in the workers"]
    rest_of_rollout = (
        t["rollout total"] - in_rollout - t["critic pass"] - t["GAE"] - t["callbacks (on_step)"]
    )
    other = total - t["rollout total"] - t["update (train)"]
    us = 1e6 / samples

    print(
        f"{env_id} at the zoo config: {n_envs} envs x {model.n_steps} steps = {samples} samples, "
        f"physics {env_kwargs['physics_dt']}, mirror_coef {model.mirror_coef}; "
        f"torch {th.get_num_threads()} threads; one iteration {total:.1f} s = "
        f"{samples / total:.0f} samples/s"
    )
    print("\nwall-clock time per training sample (the iteration's parts, in turn):")
    rows = [
        ("rollout in the env workers (both at once)", in_rollout),
        ("replay to the callbacks, VecNormalize, buffer", rest_of_rollout),
        ("  callbacks' on_step", t["callbacks (on_step)"]),
        ("critic pass (batched)", t["critic pass"]),
        ("GAE", t["GAE"]),
        ("update (train)", t["update (train)"]),
        ("other (learn loop, logging)", other),
    ]
    for name, seconds in rows:
        print(f"  {name:48s} {seconds * us:8.1f} us  ({100 * seconds / total:4.1f}%)")
    print(f"  {'total':48s} {total * us:8.1f} us")
    worker_total = in_rollout * n_envs / steps
    segment = sum(w["segment"] for w in in_workers) / steps
    actor_seconds = sum(w["actor"] for w in in_workers) / steps
    rows = [
        ("physics (mj_step)", physics),
        ("env Python (wrappers, reward, info)", env_python),
        ("actor inference and sampling", actor_seconds),
        (
            "rest of the rollout loop, packing the segment",
            segment - physics - env_python - actor_seconds,
        ),
        ("sending it, waiting for the other worker", worker_total - segment),
    ]
    print("\ncore time per sample in an env worker (each worker's own samples):")
    for name, seconds in rows:
        print(f"  {name:48s} {seconds * 1e6:8.1f} us  ({100 * seconds / worker_total:4.1f}%)")
    print(f"  {'total (rollout wall x workers / samples)':48s} {worker_total * 1e6:8.1f} us")


def zoo_rate(env_id: str, physics_dt: str, n_steps: int | None = None) -> float:
    """Samples/s of one training iteration (rollout and update) at the zoo config, timed from
    the start of ``learn`` to its end, after the env workers have stepped a few times. Uses
    only what the package has had since the zoo config and ``ActorWorkerVecEnv`` came in, so
    that it also runs against older trees."""
    hyper, env_kwargs, callback_classes = zoo_setup(env_id)
    env_kwargs.update(ENV_KWARGS, physics_dt=physics_dt)
    if n_steps is not None:
        hyper["n_steps"] = n_steps
    venv = VecNormalize(
        make_vec_env(
            env_id, n_envs=2, seed=0, vec_env_cls=ActorWorkerVecEnv, env_kwargs=env_kwargs
        ),
        norm_reward=False,
    )
    model = MirrorRecurrentPPO(env=venv, seed=0, **hyper)
    samples = model.n_steps * venv.num_envs
    callbacks = CallbackList([cls() for cls in callback_classes])
    # A few steps in the workers first: their first segment imports the training stack there
    # (seconds), which a long run pays once.
    venv.reset()
    layers, hidden = model.policy.lstm_actor.num_layers, model.policy.lstm_actor.hidden_size
    zero = np.zeros((layers, venv.num_envs, hidden), np.float32)
    venv.venv.collect_segments(
        model.policy.actor_copy(), None, 10, (zero, zero), [True] * venv.num_envs, [0, 1], 300
    )
    start = time.perf_counter()
    model.learn(samples, callback=callbacks)
    elapsed = time.perf_counter() - start
    venv.close()
    return samples / elapsed


def against_tree(
    tree: str,
    env_id: str,
    presets: list[str],
    repeats: int,
    n_steps: int | None = None,
    base_preset: str = "1kHz",
) -> None:
    """Zoo-config samples/s of the package in ``tree`` at ``base_preset`` (the baseline) and of
    this one at each of ``presets``, each in its own process, taken in turn ``repeats`` times."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).resolve().parents[1])
    runs = [(f"{Path(tree).name} {base_preset}", tree, base_preset)]
    runs += [(f"this tree {preset}", here, preset) for preset in presets]
    rates: dict[str, list[float]] = {name: [] for name, _, _ in runs}
    for _ in range(repeats):
        for name, root, preset in runs:
            env = {**os.environ, "PYTHONPATH": root}
            command = [sys.executable, __file__, "--zoo-rate", "--env", env_id]
            command += ["--physics-dt", preset] + (["--n-steps", str(n_steps)] if n_steps else [])
            out = subprocess.run(
                command,
                env=env,
                cwd=root,
                capture_output=True,
                text=True,
                check=True,
            ).stdout
            rates[name].append(float(out.strip().splitlines()[-1].split()[-2]))
            print(f"  {name}: {rates[name][-1]:.1f} samples/s", flush=True)
    base = float(np.median(rates[runs[0][0]]))
    print(f"{env_id} at the zoo config, one iteration each (warm workers), median of {repeats}:")
    for name, values in rates.items():
        median = float(np.median(values))
        listed = ", ".join(f"{v:.0f}" for v in values)
        print(f"  {name:28s} {median:7.1f} samples/s  ({median / base:.2f}x)   runs: {listed}")


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--n-steps",
        type=int,
        default=None,
        help="rollout steps per env (default 2500; with --profile the zoo config's)",
    )
    parser.add_argument("--iterations", type=int, default=2)
    parser.add_argument("--update-only", action="store_true", help="skip the end-to-end part")
    parser.add_argument(
        "--compare-physics",
        nargs="+",
        metavar="PRESET",
        help="only compare end-to-end training speed at these physics presets (e.g. 1kHz 520Hz)",
    )
    parser.add_argument("--repeats", type=int, default=3, help="runs per preset")
    parser.add_argument(
        "--profile", action="store_true", help="take one zoo-config training iteration apart"
    )
    parser.add_argument("--env", default="CassieWalk-v0", help="env id of --profile")
    parser.add_argument("--physics-dt", default=None, help="physics preset of --profile")
    parser.add_argument(
        "--against",
        metavar="TREE",
        help="compare zoo-config training speed with the package in TREE (an older checkout) "
        "at --base-physics; this tree runs at --compare-physics presets (default 520Hz 1kHz "
        "2kHz)",
    )
    parser.add_argument(
        "--base-physics", default="1kHz", help="physics preset of the --against tree"
    )
    parser.add_argument("--zoo-rate", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.zoo_rate:
        rate = zoo_rate(args.env, args.physics_dt or "1kHz", args.n_steps)
        print(f"zoo rate {rate:.1f} samples/s")
        return
    if args.against:
        presets = args.compare_physics or ["520Hz", "1kHz", "2kHz"]
        against_tree(args.against, args.env, presets, args.repeats, args.n_steps, args.base_physics)
        return
    if args.profile:
        profile_iteration(args.env, args.n_steps, args.physics_dt)
        return
    if args.n_steps is None:
        args.n_steps = 2500
    if args.compare_physics:
        compare_physics(args.compare_physics, args.n_steps, args.iterations, args.repeats)
        return
    print(
        f"torch {th.__version__}, {th.get_num_threads()} threads; 2 envs in subprocesses; "
        f"{args.n_steps * 2} samples per rollout"
    )
    if not args.update_only:
        env_rate = env_only_rate(args.n_steps * 2)
        train_rate = end_to_end_rate(args.n_steps, args.iterations)
        workers_rate = end_to_end_rate(args.n_steps, args.iterations, ActorWorkerVecEnv)
        print(f"env-only stepping: {env_rate:7.1f} samples/s")
        for name, rate in (("SubprocVecEnv", train_rate), ("ActorWorkerVecEnv", workers_rate)):
            print(
                f"training end to end, {name:17s}: {rate:7.1f} samples/s  "
                f"(ratio to env-only {rate / env_rate:.3f})"
            )
    times, starts = update_times(args.n_steps)
    stock = times["stock RecurrentPPO"]
    print(f"update on one rollout ({args.n_steps * 2} samples, {starts} episode starts, 4 epochs):")
    for name, seconds in times.items():
        print(f"  {name:44s} {seconds:7.2f} s  (stock / this = {stock / seconds:.1f}x)")


if __name__ == "__main__":
    main()
