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

Falls are switched off in these envs (pelvis height and tilt limits out of reach) so that
episodes run to the 300-step limit, as a trained policy's do; with a random policy's
30-step episodes the stock per-step loop would look cheaper than it is in real training.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch as th
from sb3_contrib import RecurrentPPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize

import sb3_gaits  # noqa: F401
from sb3_gaits.actor_workers import ActorWorkerVecEnv
from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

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


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n-steps", type=int, default=2500, help="rollout steps per env")
    parser.add_argument("--iterations", type=int, default=2)
    parser.add_argument("--update-only", action="store_true", help="skip the end-to-end part")
    parser.add_argument(
        "--compare-physics",
        nargs="+",
        metavar="PRESET",
        help="only compare end-to-end training speed at these physics presets (e.g. 1kHz 520Hz)",
    )
    parser.add_argument("--repeats", type=int, default=3, help="runs per preset")
    args = parser.parse_args()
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
