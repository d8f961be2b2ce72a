"""``sb3-gaits evaluate``: how faithfully a trained agent performs its commanded gait.

Runs N episodes per commanded speed (dynamics randomization on or off), records every step's
contacts, schedule, speed and foot forces, and reduces them with :mod:`sb3_gaits.fidelity`.
Also draws the paper's Fig. 5 for the agent: the mean measured ground reaction force of each
foot over the cycle beside E[C_frc].
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from sb3_gaits.envs.mirror import mirror_normalized
from sb3_gaits.fidelity import GaitRecord, circular_mean, gait_fidelity
from sb3_gaits.rewards import GaitSpec
from sb3_gaits.run_folder import (
    META_FILES,
    find_vecnormalize,
    meta_folder,
    model_sample_count,
    read_zoo_yaml,
    resolve_agent,
)

#: Columns of the printed table: (key, header, format).
TABLE_COLUMNS = [
    ("gait", "gait", "{}"),
    ("vx", "vx cmd", "{:.2f}"),
    ("forward_speed", "vx", "{:.2f}"),
    ("episodes", "eps", "{:d}"),
    ("fall_rate", "falls", "{:.2f}"),
    ("vx_error", "|vx err|", "{:.3f}"),
    ("contact_agreement_left", "agree L", "{:.3f}"),
    ("contact_agreement_right", "agree R", "{:.3f}"),
    ("duty_factor_left", "duty L", "{:.3f}"),
    ("duty_factor_right", "duty R", "{:.3f}"),
    ("commanded_duty", "duty cmd", "{:.3f}"),
    ("phase_offset", "offset", "{:.3f}"),
    ("commanded_offset", "offset cmd", "{:.3f}"),
    ("flight_share", "flight", "{:.2f}"),
    ("touchdowns_left", "TD/cyc L", "{:.2f}"),
    ("touchdowns_right", "TD/cyc R", "{:.2f}"),
    ("swing_contact_first_half_left", "sw1 L", "{:.2f}"),
    ("swing_contact_first_half_right", "sw1 R", "{:.2f}"),
    ("swing_contact_second_half_left", "sw2 L", "{:.2f}"),
    ("swing_contact_second_half_right", "sw2 R", "{:.2f}"),
    ("force_in_swing", "F swing N", "{:.0f}"),
    ("force_in_stance", "F stance N", "{:.0f}"),
    ("pelvis_height", "height m", "{:.2f}"),
]
#: Shown when ``evaluate_agent(..., mirror=True)`` measured it.
MIRROR_COLUMN = ("mirror_error", "mirror err", "{:.4f}")


@dataclass
class EvaluationResult:
    """One row per commanded speed, and every episode's records behind it."""

    rows: list[dict]
    records: dict[float, list[GaitRecord]]
    gait: GaitSpec

    def table(self) -> str:
        """The rows as an aligned text table."""
        columns = TABLE_COLUMNS + [MIRROR_COLUMN] * all("mirror_error" in r for r in self.rows)
        header = [h for _, h, _ in columns]
        lines = [[fmt.format(row[k]) for k, _, fmt in columns] for row in self.rows]
        widths = [max(len(x) for x in col) for col in zip(header, *lines, strict=True)]
        out = ["  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True))]
        out += ["  ".join(x.rjust(w) for x, w in zip(line, widths, strict=True)) for line in lines]
        return "\n".join(out)


def training_env_kwargs(agent: Path, env_id: str) -> dict:
    """The env keyword arguments ``agent`` was trained with, from the rl-zoo files beside it
    (``config.yml``'s ``env_kwargs``, then ``args.yml``'s ``--env-kwargs`` on top, then the
    ``schedule``'s stages up to the model's sample count, or all of them when it is not
    known); ``{}`` when there are none."""
    from sb3_gaits.schedule import Schedule

    kwargs: dict = {}
    schedule = None
    folder = meta_folder(agent, env_id)
    for name in META_FILES if folder else ():
        if (folder / name).is_file():
            saved = read_zoo_yaml(folder / name)
            kwargs.update(saved.get("env_kwargs") or {})
            if saved.get("schedule"):
                schedule = Schedule.from_config(saved["schedule"])
    if schedule is not None:
        # A model runs with the stage it was saved in (a checkpoint's or a shipped agent's
        # sample count); one whose count is unknown with the last.
        samples = model_sample_count(agent)
        if samples is not None:
            kwargs = schedule.values_at(samples, kwargs, {})[0]
        else:
            kwargs = schedule.final_env_kwargs(kwargs)
    return kwargs


TRAINING_ONLY_ENV_KWARGS = ("max_episode_steps",)


def replay_env_kwargs(agent: Path, env_id: str) -> dict:
    """:func:`training_env_kwargs` without the training-only devices: every episode of an
    evaluation, a test or a video starts at rest (``moving_start_prob=0``) and runs to the
    registered length or the caller's, not to a shorter one that training used to see more
    starts (``max_episode_steps``, a ``gymnasium.make`` argument)."""
    kwargs = training_env_kwargs(agent, env_id)
    for name in TRAINING_ONLY_ENV_KWARGS:
        kwargs.pop(name, None)
    return dict(kwargs, moving_start_prob=0.0)


def evaluate_agent(
    agent: str | Path,
    env_id: str | None = None,
    gait: str | GaitSpec | None = None,
    speeds: Sequence[float] = (0.5, 1.0, 1.5),
    episodes: int = 5,
    steps: int = 400,
    dynamics_randomization: bool = True,
    seed: int = 0,
    deterministic: bool = True,
    mirror: bool = False,
    env_kwargs: dict | None = None,
    progress=None,
) -> EvaluationResult:
    """Run ``episodes`` episodes of ``steps`` steps at each commanded forward speed.

    :param agent: model ``.zip`` (or an rl-zoo run folder holding one).
    :param env_id: env id; default: the zip's name (rl-zoo names agents after their env).
    :param gait: override the gait (for ``CassieGait-v0`` agents); by default the env keyword
        arguments the agent was trained with (rl-zoo's ``config.yml`` / ``args.yml`` beside
        it) apply, the gait among them.
    :param speeds: commanded vx values, m/s (vy = 0).
    :param episodes: episodes per speed.
    :param steps: episode length in policy steps (400 = 10 s at 40 Hz).
    :param dynamics_randomization: randomize the dynamics as in training.
    :param seed: seed of the first episode (each episode adds one).
    :param deterministic: act with the policy mean.
    :param mirror: also measure the policy's asymmetry along each whole episode: a second copy
        of the policy, with its own LSTM state from the episode start, acts on the mirrored
        observations, and ``mirror_error`` is the mean over steps and action entries of
        (a - M_a(a_mirrored))^2 (normalized action units; 0 for a perfectly symmetric policy).
        The training loss ``train/mirror_loss`` is the same quantity on the stochastic
        training pieces.
    :param progress: called with each speed's row as soon as it is measured, if given.
    :param env_kwargs: env keywords that replace the agent's own, for example
        ``{"physics_dt": "2kHz"}`` to run it at another physics rate than it was trained at.
    """
    import sb3_gaits  # noqa: F401  (registers the envs)
    from sb3_gaits.zoo import load_model

    if mirror and not deterministic:
        raise ValueError("mirror=True compares policy means: it needs deterministic=True")
    agent, env_id = resolve_agent(agent, env_id)
    model = load_model(agent, "agent")
    stats = find_vecnormalize(agent, env_id)
    trained_with = {**replay_env_kwargs(agent, env_id), **(env_kwargs or {})}
    rows, records = [], {}
    spec = None
    for vx in speeds:
        kwargs = dict(
            trained_with,  # its gait, physics rate, reward settings; the rest is ours
            command=(float(vx), 0.0),
            dynamics_randomization=dynamics_randomization,
            max_episode_steps=steps,
        )
        if gait is not None:
            kwargs["gait"] = gait
        env = make_eval_env(env_id, kwargs, stats)
        spec = env.get_attr("gait")[0]
        speed_records, mirror_errors = [], []
        for episode in range(episodes):
            record, mirror_error = _run_episode(model, env, seed + episode, deterministic, mirror)
            speed_records.append(record)
            mirror_errors.append(mirror_error)
        env.close()
        records[float(vx)] = speed_records
        rows.append(_summarize(spec, float(vx), speed_records))
        if mirror:
            rows[-1]["mirror_error"] = float(np.mean(mirror_errors))
        if progress is not None:
            progress(rows[-1])
    return EvaluationResult(rows, records, spec)


def make_eval_env(env_id: str, kwargs: dict, stats: Path | None):
    """One ``env_id`` env built with ``kwargs`` in a DummyVecEnv, normalized with the frozen
    ``VecNormalize`` statistics ``stats`` (a path) when given."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    env = DummyVecEnv([lambda: gym.make(env_id, **kwargs)])
    if stats is not None:
        env = VecNormalize.load(str(stats), env)
        env.training = False
        env.norm_reward = False
    return env


def _run_episode(
    model, env, seed: int, deterministic: bool, mirror: bool = False
) -> tuple[GaitRecord, float]:
    """One episode; returns its record and, with ``mirror``, its mirror error (else NaN)."""
    from stable_baselines3.common.vec_env import VecNormalize

    if mirror:
        mirror_obs = env.get_attr("observation_mirror", [0])[0]
        mirror_act = env.get_attr("action_mirror", [0])[0]
        normalizer = env if isinstance(env, VecNormalize) else None
    env.seed(seed)
    obs = env.reset()
    record = GaitRecord()
    state, start = None, np.ones(1, dtype=bool)
    mirror_state, squared = None, []
    while True:
        if mirror:
            mirrored = mirror_normalized(mirror_obs, obs, normalizer)
            mirrored_action, mirror_state = model.predict(
                mirrored, state=mirror_state, episode_start=start, deterministic=True
            )
        action, state = model.predict(
            obs, state=state, episode_start=start, deterministic=deterministic
        )
        if mirror:
            squared.append(float(np.mean((action - mirror_act(mirrored_action)) ** 2)))
        obs, _, done, infos = env.step(action)
        record.add(infos[0])
        start = done
        if done[0]:
            return record, float(np.mean(squared)) if squared else float("nan")


def _summarize(spec: GaitSpec, vx: float, records: list[GaitRecord]) -> dict:
    offset = spec.phase_offset
    duty = spec.duty_factor()
    touchdowns = spec.touchdowns_per_cycle()
    metrics = [gait_fidelity(r, offset, duty, touchdowns) for r in records]
    row = {"gait": spec.name, "vx": vx, "episodes": len(records)}
    for key in metrics[0]:
        values = [m[key] for m in metrics if np.isfinite(m[key])]
        # Offsets live on the circle: episodes at 0.98 and 0.02 average to 0, not 0.5.
        mean = circular_mean if key == "phase_offset" else np.mean
        row[key] = float(mean(values)) if values else float("nan")
    row["fall_rate"] = row.pop("fell")
    row["commanded_offset"] = float(offset)
    row["commanded_duty"] = float(np.mean(duty))
    row["commanded_touchdowns"] = float(np.mean(touchdowns))
    return row


def mean_force_profile(records: Sequence[GaitRecord], bins: int = 50):
    """Mean contact-force norm of each foot in ``bins`` bins of the cycle: (centers, (bins, 2))."""
    phi = np.concatenate([r.phi for r in records])
    force = np.concatenate([np.asarray(r.foot_force).reshape(-1, 2) for r in records])
    which = np.minimum((phi * bins).astype(int), bins - 1)
    profile = np.full((bins, 2), np.nan)
    for b in range(bins):
        if np.any(which == b):
            profile[b] = force[which == b].mean(axis=0)
    return (np.arange(bins) + 0.5) / bins, profile


def save_force_figure(result: EvaluationResult, path: str | Path) -> Path:
    """The paper's Fig. 5 for this agent: mean measured GRF per foot over the cycle (all
    speeds) beside E[C_frc] of the commanded gait."""
    from sb3_gaits.plotting import plt, save_figure

    records = [r for rs in result.records.values() for r in rs]
    centers, profile = mean_force_profile(records)
    phi = np.linspace(0, 1, 400)
    coef = result.gait.expected_coefficients(phi)
    fig, axes = plt.subplots(2, 1, figsize=(7, 4.5), sharex=True, layout="constrained")
    for foot, (ax, name) in enumerate(zip(axes, ("left", "right"), strict=True)):
        ax.bar(
            centers,
            profile[:, foot],
            width=1 / len(centers),
            color="#7a9cc6",
            label="mean measured GRF",
        )
        ax.set_ylabel(f"{name} foot GRF (N)")
        twin = ax.twinx()
        twin.plot(phi, coef[:, foot, 0], color="#d9534f", label=r"E[$C_{frc}$]")
        twin.set_ylim(-1.1, 0.1)
        twin.set_ylabel(r"E[$C_{frc}$]")
        if foot == 0:
            ax.set_title(f"{result.gait.name}: ground reaction force against E[C_frc]")
            handles = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
            ax.legend(
                handles, ["mean measured GRF", r"E[$C_{frc}$]"], loc="upper right", fontsize=8
            )
    axes[-1].set_xlabel(r"cycle time $\phi$")
    return save_figure(fig, path)


def save_gait_force_figure(result: EvaluationResult, path: str | Path, agent: str = "") -> Path:
    """The commanded gait's phase plot and expected coefficients (paper Figs. 3 and 4) with the
    agent's measured mean GRF per foot over the cycle (all speeds) beside them.

    :param agent: the agent's name, for the measured panels' title.
    """
    from sb3_gaits.plotting import save_gait_figure

    records = [r for rs in result.records.values() for r in rs]
    speeds = ", ".join(f"{vx:g}" for vx in result.records)
    who = f"{agent}: " if agent else ""
    return save_gait_figure(
        result.gait,
        path,
        measured_force=mean_force_profile(records),
        measured_title=f"{who}measured mean GRF ({len(records)} episodes, vx {speeds} m/s)",
    )


def result_json(result: EvaluationResult) -> str:
    """The rows as strict JSON (undefined metrics, such as the offset of an agent that never
    lifts a foot, are null)."""
    rows = [
        {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in row.items()}
        for row in result.rows
    ]
    return json.dumps(rows, indent=2)
