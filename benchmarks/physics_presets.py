"""Physics rates against each other: cost, stability and contact forces.

The named presets (``PHYSICS_PRESETS``) and coarser candidates (:data:`CANDIDATES`, chosen
with ``--presets``).

Run: ``MENAGERIE_ROOT=../shared/menagerie python benchmarks/physics_presets.py``

1. **Cost and stability under random actions.** Per preset, ``--random-episodes`` episodes of
   ``CassieWalk-v0``'s robot (``CassieEnv``, full dynamics randomization) under uniform random
   actions in [-1, 1] until a fall or 200 steps; prints the mean env step time and the
   number of steps that reported ``physics_error``.
2. **Stability with the shipped agents.** Per preset, ``--agent-episodes`` episodes of 400
   steps of each shipped agent (its own env settings, randomization on, commands drawn from
   its bar's speeds, deterministic actions); prints physics errors and falls.
3. **Contact forces on the same states.** The walk agent runs ``--force-episodes`` episodes
   at 1 kHz on the nominal dynamics; every policy step's start state, PD targets and gains
   are recorded, and each step is replayed from that state with the same controls at every
   preset. Per foot and policy step: the mean vertical force over the step (stance steps:
   mean above the 20 N contact threshold at 1 kHz) and the peak in steps where the foot
   touches down (under 20 N at the step's start, over it later). Prints each preset's mean
   stance force and mean impact peak, and their differences from 1 kHz.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

import sb3_gaits  # noqa: F401  (registers the envs)
from sb3_gaits.bar import get_bar
from sb3_gaits.envs.cassie import PHYSICS_PRESETS, CassieEnv, PhysicsPreset
from sb3_gaits.evaluation import make_eval_env, replay_env_kwargs
from sb3_gaits.run_folder import find_vecnormalize
from sb3_gaits.zoo import TRAINED_AGENTS, load_model

#: The named presets and the coarser candidates measured against them.
CANDIDATES = {
    **PHYSICS_PRESETS,
    "500Hz-if": PhysicsPreset(0.002, "implicitfast"),  # 12.5 steps per 25 ms: rounds to 12
    "400Hz-if": PhysicsPreset(0.0025, "implicitfast"),
    "400Hz-implicit": PhysicsPreset(0.0025, "implicit"),
}
CONTACT_N = 20.0
POLICY_DT = 0.025
STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def random_action_stability(preset: str, episodes: int) -> tuple[float, int, int]:
    """(mean env step time in us, steps, steps with physics_error)."""
    env = CassieEnv(physics_dt=CANDIDATES[preset])
    rng = np.random.default_rng(0)
    steps = errors = 0
    elapsed = 0.0
    for episode in range(episodes):
        env.reset(seed=episode)
        for _ in range(200):
            action = rng.uniform(-1.0, 1.0, 30)
            start = time.perf_counter()
            _, _, terminated, _, info = env.step(action)
            elapsed += time.perf_counter() - start
            steps += 1
            errors += info["physics_error"]
            if terminated:
                break
    return 1e6 * elapsed / steps, steps, errors


def agent_stability(gait: str, preset: str, episodes: int) -> tuple[int, int, int]:
    """(steps, steps with physics_error, falls) of the shipped ``gait`` agent at ``preset``."""
    env_id = f"Cassie{gait.capitalize()}-v0"
    agent = TRAINED_AGENTS / "ppo_lstm" / f"{env_id}_1" / f"{env_id}.zip"
    model = load_model(agent, "agent")
    stats = find_vecnormalize(agent, env_id)
    speeds = get_bar(gait).speeds
    steps = errors = falls = 0
    for episode in range(episodes):
        kwargs = dict(
            replay_env_kwargs(agent, env_id),
            physics_dt=CANDIDATES[preset],
            command=(float(speeds[episode % len(speeds)]), 0.0),
            max_episode_steps=400,
        )
        env = make_eval_env(env_id, kwargs, stats)
        env.seed(episode)
        obs, state, start = env.reset(), None, np.ones(1, dtype=bool)
        while True:
            action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
            obs, _, done, infos = env.step(action)
            start = done
            steps += 1
            errors += infos[0]["physics_error"]
            if done[0]:
                falls += infos[0]["fell"]
                break
        env.close()
    return steps, errors, falls


def record_walk_steps(episodes: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(state, gains) at the start of every policy step of the walk agent at 1 kHz."""
    env_id = "CassieWalk-v0"
    agent = TRAINED_AGENTS / "ppo_lstm" / f"{env_id}_1" / f"{env_id}.zip"
    model = load_model(agent, "agent")
    stats = find_vecnormalize(agent, env_id)
    recorded = []
    for episode in range(episodes):
        kwargs = dict(
            replay_env_kwargs(agent, env_id),
            physics_dt="1kHz",
            dynamics_randomization=False,
            command=(0.5 + 0.5 * (episode % 3), 0.0),
            max_episode_steps=200,
        )
        env = make_eval_env(env_id, kwargs, stats)
        cassie = env.venv.envs[0].unwrapped
        simulate = cassie._simulate

        def recording(nstep, cassie=cassie, simulate=simulate):
            m, d = cassie.model, cassie.data
            state = np.empty(mujoco.mj_stateSize(m, STATE))
            mujoco.mj_getState(m, d, state, STATE)
            gains = np.stack(
                [m.actuator_gainprm[:, 0], m.actuator_biasprm[:, 1], m.actuator_biasprm[:, 2]]
            ).copy()
            recorded.append((state, gains))
            simulate(nstep)

        cassie._simulate = recording
        env.seed(100 + episode)
        obs, state, start = env.reset(), None, np.ones(1, dtype=bool)
        while True:
            action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
            obs, _, done, _ = env.step(action)
            start = done
            if done[0]:
                break
        env.close()
    return recorded


def replay_forces(preset: str, recorded) -> list[np.ndarray]:
    """Vertical foot force after every physics step of each replayed policy step: a list of
    (n_substeps, 2) arrays."""
    env = CassieEnv(physics_dt=CANDIDATES[preset], dynamics_randomization=False)
    env.reset(seed=0)
    m, d = env.model, env.data
    n_sub = round(POLICY_DT / m.opt.timestep)
    out = []
    for state, gains in recorded:
        mujoco.mj_setState(m, d, state, STATE)
        m.actuator_gainprm[:, 0], m.actuator_biasprm[:, 1], m.actuator_biasprm[:, 2] = gains
        forces = np.empty((n_sub, 2))
        for k in range(n_sub):
            mujoco.mj_step(m, d)  # its sensors: the contacts it stepped from, as the env reads
            forces[k] = env.foot_forces()[:, 2]
        out.append(forces)
    return out


def force_summary(reference, forces) -> tuple[float, float, int, int]:
    """(mean stance force, mean touchdown peak, their counts) over the foot-steps chosen on
    ``reference``."""
    stance, peaks = [], []
    for ref, f in zip(reference, forces, strict=True):
        for foot in (0, 1):
            if ref[:, foot].mean() > CONTACT_N:
                stance.append(f[:, foot].mean())
            if ref[0, foot] < CONTACT_N < ref[:, foot].max():
                peaks.append(f[:, foot].max())
    return float(np.mean(stance)), float(np.mean(peaks)), len(stance), len(peaks)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--random-episodes", type=int, default=200)
    parser.add_argument("--agent-episodes", type=int, default=50, help="0 skips part 2")
    parser.add_argument("--force-episodes", type=int, default=3, help="0 skips part 3")
    parser.add_argument(
        "--presets", nargs="+", default=["2kHz", "1kHz", "520Hz"], choices=list(CANDIDATES)
    )
    args = parser.parse_args()
    described = (
        f"{n} = {CANDIDATES[n].timestep * 1e3:g} ms {CANDIDATES[n].integrator}"
        for n in args.presets
    )
    print(f"mujoco {mujoco.__version__}; " + ", ".join(described))

    print(f"\n1. random actions, {args.random_episodes} episodes each, randomization on")
    for preset in args.presets:
        us, steps, errors = random_action_stability(preset, args.random_episodes)
        print(f"  {preset:6s} env step {us:7.1f} us   {steps:6d} steps   physics_error {errors}")

    if args.agent_episodes > 0:
        agent_part(args)
    if args.force_episodes > 0:
        force_part(args)


def agent_part(args) -> None:
    print(f"\n2. shipped agents, {args.agent_episodes} episodes of 400 steps each")
    for gait in ("walk", "hop"):
        for preset in args.presets:
            steps, errors, falls = agent_stability(gait, preset, args.agent_episodes)
            print(
                f"  {gait:5s} {preset:6s} {steps:6d} steps   physics_error {errors}   falls {falls}"
            )


def force_part(args) -> None:
    print(f"\n3. contact forces, walk agent states at 1 kHz ({args.force_episodes} episodes)")
    recorded = record_walk_steps(args.force_episodes)
    reference = replay_forces("1kHz", recorded)  # the rate the recorded states come from
    ref_stance, ref_peak, n_stance, n_peak = force_summary(reference, reference)
    print(f"  {len(recorded)} policy steps; {n_stance} stance foot-steps, {n_peak} touchdowns")
    for preset in args.presets:
        stance, peak, _, _ = force_summary(reference, replay_forces(preset, recorded))
        print(
            f"  {preset:6s} mean stance force {stance:6.1f} N ({stance - ref_stance:+5.1f},"
            f" {100 * (stance / ref_stance - 1):+5.1f}%)   mean touchdown peak {peak:6.1f} N"
            f" ({peak - ref_peak:+6.1f}, {100 * (peak / ref_peak - 1):+5.1f}%)"
        )


if __name__ == "__main__":
    main()
