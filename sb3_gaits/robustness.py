"""Robustness in simulation: how an agent holds up to pushes, terrain, and ground, slope and
payload conditions, including ones outside its training ranges (``sb3-gaits robustness``).

Every episode runs the agent as ``sb3-gaits evaluate`` does (its own env kwargs and
``VecNormalize`` statistics, the dynamics randomization on, deterministic actions, starting at
rest) under one forward command, for ``seconds``. A scenario builds the scene with a terrain
(``CassieEnv(terrain=...)``, boxes added through ``mujoco.MjSpec``), sets the episode's
conditions through ``CassieEnv.reset(options=...)``, or pushes the pelvis once
(``CassieEnv.apply_impulse``):

| group | scenarios |
| --- | --- |
| push | 4 directions x :data:`PUSH_IMPULSES`, one push per episode (below) |
| terrain | :data:`sb3_gaits.envs.terrain.TERRAINS` (below) |
| ground | sliding friction 0.2, 0.35, 1.1, 1.5 (training draws 0.35-1.1) |
| slope | up- and downhill, 5 and 10 deg; a 3 deg cross slope each way (a tilted floor) |
| payload | +5 and +10 kg at the pelvis |
| nominal | the training conditions, for reference |

The terrains: curbs up and down of 5 and 10 cm, one foot on a 5 cm curb, bumps of 2 and
4 cm, 5 stairs down with 10 and 15 cm risers, a crowned road of 2 and 5 deg on either side.
A push (N*s; 9 to 56 is about 0.25 to 1.5 m/s of velocity change of the 37 kg robot) comes
once per episode, after :data:`PUSH_AFTER_S`, at the first step past one of
:data:`PUSH_PHASES` of the gait cycle (the episodes take the four in turn). Curbs and stairs
begin 1.5 m ahead of the start, so a slow gait meets them late in the episode or not at all
(8 s at 0.5 m/s is about 4 m).

Each scenario reports the share of episodes without a fall with its 95% Wilson interval, the
mean |vx error| and the mean contact agreement with the commanded gait; pushes also give, per
direction, the largest impulse survived in every episode.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sb3_gaits.envs.terrain import TERRAINS
from sb3_gaits.fidelity import GaitRecord, gait_fidelity

#: Push directions in the world frame (the robot heads +x).
PUSH_DIRECTIONS = {
    "forward": (1.0, 0.0, 0.0),
    "backward": (-1.0, 0.0, 0.0),
    "left": (0.0, 1.0, 0.0),
    "right": (0.0, -1.0, 0.0),
}
#: Push sizes, N*s: about 0.25, 0.5, 1.0 and 1.5 m/s of velocity change of the 37 kg robot.
PUSH_IMPULSES = (9.0, 19.0, 37.0, 56.0)
#: Cycle phases a push lands at; episode i takes ``PUSH_PHASES[i % 4]``.
PUSH_PHASES = (0.0, 0.25, 0.5, 0.75)
#: Seconds of walking before the push (the gait has settled by then).
PUSH_AFTER_S = 3.0


@dataclass(frozen=True)
class Scenario:
    """One test condition.

    :param name: its name on the command line and in the tables.
    :param group: ``push``, ``terrain``, ``ground``, ``slope``, ``payload`` or ``nominal``.
    :param reset_options: ``CassieEnv.reset`` options of every episode.
    :param push: (direction name, impulse in N*s) of the episode's one push, or None.
    :param terrain: ``CassieEnv``'s ``terrain`` (a name of ``TERRAINS``), or None.
    """

    name: str
    group: str
    reset_options: dict = field(default_factory=dict)
    push: tuple[str, float] | None = None
    terrain: str | None = None


def _library() -> dict[str, Scenario]:
    scenarios = [Scenario("nominal", "nominal")]
    for direction in PUSH_DIRECTIONS:
        for impulse in PUSH_IMPULSES:
            scenarios.append(
                Scenario(f"push-{direction}-{impulse:g}Ns", "push", push=(direction, impulse))
            )
    for terrain in TERRAINS:
        scenarios.append(Scenario(terrain, "terrain", terrain=terrain))
    for friction in (0.2, 0.35, 1.1, 1.5):
        scenarios.append(Scenario(f"friction-{friction:g}", "ground", {"friction": friction}))
    for degrees in (5, 10):
        pitch = math.radians(degrees)
        # A positive floor pitch lowers the floor ahead: downhill for a robot heading +x.
        scenarios.append(Scenario(f"uphill-{degrees}deg", "slope", {"floor_tilt": (0.0, -pitch)}))
        scenarios.append(Scenario(f"downhill-{degrees}deg", "slope", {"floor_tilt": (0.0, pitch)}))
    for side, sign in (("left", 1.0), ("right", -1.0)):
        # One side of a crowned road as a tilted floor (the crowned-road terrains build both).
        roll = sign * math.radians(3)
        scenarios.append(Scenario(f"cross-slope-{side}-3deg", "slope", {"floor_tilt": (roll, 0.0)}))
    for kg in (5, 10):
        scenarios.append(Scenario(f"payload-{kg}kg", "payload", {"payload": float(kg)}))
    return {s.name: s for s in scenarios}


#: Every scenario, by name.
SCENARIOS: dict[str, Scenario] = _library()


#: Scenario groups, which ``get_scenarios`` (and ``--scenarios``) also take as names.
GROUPS = ("nominal", "push", "terrain", "ground", "slope", "payload")


def get_scenarios(names: Sequence[str] | None) -> list[Scenario]:
    """The named scenarios, a group name standing for all of its scenarios (all when None),
    in library order; ``ValueError`` naming an unknown one and the valid choices."""
    if names is None:
        return list(SCENARIOS.values())
    unknown = [n for n in names if n not in SCENARIOS and n not in GROUPS]
    if unknown:
        raise ValueError(
            f"unknown scenario {unknown[0]!r}; valid scenarios are the groups "
            f"{', '.join(GROUPS)} or the names {', '.join(SCENARIOS)}"
        )
    wanted = set(names)
    return [s for s in SCENARIOS.values() if s.name in wanted or s.group in wanted]


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a success share."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass
class RobustnessResult:
    """Rows per scenario (``rows``) and per push direction the largest impulse survived in
    every episode (``largest_push_survived``, N*s; 0 when even the smallest was not)."""

    agent: str
    speed: float
    episodes: int
    rows: list[dict]
    largest_push_survived: dict[str, float]

    def table(self) -> str:
        lines = [
            f"{self.agent}: {self.episodes} episodes per scenario at vx {self.speed:g} m/s",
            f"{'scenario':24s} {'no fall':>8s} {'95% interval':>14s} {'|vx err|':>9s} "
            f"{'agreement':>9s}",
        ]
        for row in self.rows:
            low, high = row["survival_interval"]
            lines.append(
                f"{row['scenario']:24s} {row['survival']:8.2f} {f'{low:.2f}-{high:.2f}':>14s} "
                f"{row['vx_error']:9.3f} {row['contact_agreement']:9.3f}"
            )
        pushes = ", ".join(f"{d} {v:g}" for d, v in self.largest_push_survived.items())
        if pushes:
            lines.append(f"largest push survived in every episode (N*s): {pushes}")
        return "\n".join(lines)

    def to_json(self) -> str:
        return json.dumps(
            {
                "agent": self.agent,
                "speed": self.speed,
                "episodes": self.episodes,
                "rows": self.rows,
                "largest_push_survived": self.largest_push_survived,
            },
            indent=2,
            allow_nan=False,
            default=_finite_or_none,
        )


def _finite_or_none(value):
    return None if isinstance(value, float) and not math.isfinite(value) else value


def run_robustness(
    agent: str | Path,
    env_id: str | None = None,
    gait: str | None = None,
    scenarios: Sequence[str] | None = None,
    episodes: int = 8,
    speed: float | None = None,
    seconds: float = 8.0,
    seed: int = 0,
    env_kwargs: dict | None = None,
    progress: Callable[[dict], None] | None = None,
) -> RobustnessResult:
    """Run every scenario ``episodes`` times (seeds ``seed``, ``seed + 1``, ...).

    :param agent: model ``.zip`` or rl-zoo run folder (as ``sb3-gaits evaluate``).
    :param env_id: env id; default the agent's.
    :param gait: the gait to command (multi-gait agents), else the agent's own.
    :param scenarios: scenario names (default: all of :data:`SCENARIOS`).
    :param episodes: episodes per scenario (a multiple of 4 spreads pushes evenly over the
        cycle phases).
    :param speed: commanded vx, m/s; default the largest of the gait's bar speeds up to
        1 m/s (walk 1.0, hop 0.5), else its smallest.
    :param seconds: episode length, simulated seconds (more than :data:`PUSH_AFTER_S`).
    :param env_kwargs: env keywords replacing the agent's own.
    :param progress: called with each scenario's row as it is measured.
    """
    from sb3_gaits.evaluation import make_eval_env, replay_env_kwargs
    from sb3_gaits.run_folder import find_vecnormalize, resolve_agent
    from sb3_gaits.zoo import load_model

    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if not seconds > PUSH_AFTER_S:
        raise ValueError(f"seconds must exceed the {PUSH_AFTER_S:g} s before a push, got {seconds}")
    chosen = get_scenarios(scenarios)
    agent, env_id = resolve_agent(agent, env_id)
    model = load_model(agent, "agent")
    stats = find_vecnormalize(agent, env_id)
    kwargs = {**replay_env_kwargs(agent, env_id), **(env_kwargs or {})}
    if gait is not None:
        kwargs["gait"] = gait
    steps = int(round(seconds * 40))
    probe = make_eval_env(env_id, dict(kwargs, max_episode_steps=steps), stats)
    spec = probe.get_attr("gait")[0]
    probe.close()
    if speed is None:
        speed = default_speed(spec.name)
    if not (math.isfinite(speed) and speed >= 0):
        raise ValueError(f"speed must be a forward speed >= 0 m/s, got {speed}")
    kwargs.update(command=(float(speed), 0.0), dynamics_randomization=True)
    rows = []
    for scenario in chosen:
        scene = {"terrain": scenario.terrain} if scenario.terrain else {}
        env = make_eval_env(env_id, dict(kwargs, max_episode_steps=steps, **scene), stats)
        outcomes = [_run_episode(model, env, scenario, seed + i, i) for i in range(episodes)]
        env.close()
        rows.append(_summarize(scenario, [r for r, _ in outcomes], spec))
        rows[-1]["pushed_episodes"] = sum(pushed for _, pushed in outcomes)
        if progress is not None:
            progress(rows[-1])
    return RobustnessResult(str(agent), float(speed), episodes, rows, _largest_pushes(rows))


def default_speed(gait_name: str) -> float:
    from sb3_gaits.bar import BARS

    speeds = BARS[gait_name].speeds if gait_name in BARS else (0.5,)
    slow = [s for s in speeds if s <= 1.0]
    return float(max(slow) if slow else min(speeds))


def _run_episode(model, env, scenario: Scenario, seed: int, index: int) -> tuple[GaitRecord, bool]:
    """One episode; its record and whether its push (if any) was delivered (an episode that
    falls before its push comes is not pushed)."""
    env.seed(seed)
    env.set_options(scenario.reset_options)
    obs = env.reset()
    record, state, start = GaitRecord(), None, np.ones(1, dtype=bool)
    push_phase = PUSH_PHASES[index % len(PUSH_PHASES)]
    pushed, elapsed, phi = scenario.push is None, 0.0, None
    while True:
        action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
        obs, _, done, infos = env.step(action)
        info = infos[0]
        record.add(info)
        elapsed += info["step_record"].dt
        if not pushed and elapsed >= PUSH_AFTER_S and phi is not None:
            # The first step whose cycle time passed the push phase (wrapping at 1).
            if (info["phi"] - push_phase) % 1.0 < (info["phi"] - phi) % 1.0:
                direction, impulse = scenario.push
                env.env_method(
                    "apply_impulse", impulse * np.asarray(PUSH_DIRECTIONS[direction]), indices=[0]
                )
                pushed = True
        phi = info["phi"]
        start = done
        if done[0]:
            return record, pushed and scenario.push is not None


def _summarize(scenario: Scenario, records: list[GaitRecord], spec) -> dict:
    survived = sum(not r.fell for r in records)
    metrics = [gait_fidelity(r, spec.phase_offset, spec.duty_factor()) for r in records]
    agreement = [
        0.5 * (m["contact_agreement_left"] + m["contact_agreement_right"]) for m in metrics
    ]
    return {
        "scenario": scenario.name,
        "group": scenario.group,
        "push_direction": scenario.push[0] if scenario.push else None,
        "push_impulse": scenario.push[1] if scenario.push else None,
        "episodes": len(records),
        "survival": survived / len(records),
        "survival_interval": list(wilson_interval(survived, len(records))),
        "vx_error": float(np.mean([m["vx_error"] for m in metrics])),
        "contact_agreement": float(np.mean(agreement)),
    }


def _largest_pushes(rows: list[dict]) -> dict[str, float]:
    largest: dict[str, float] = {}
    for row in rows:
        direction = row["push_direction"]
        if direction is None:
            continue
        largest.setdefault(direction, 0.0)
        if row["survival"] == 1.0:
            largest[direction] = max(largest[direction], row["push_impulse"])
    return largest


def save_robustness_figure(result: RobustnessResult, path: str | Path) -> Path:
    """Write :func:`robustness_figure` to ``path``."""
    from sb3_gaits.plotting import save_figure

    return save_figure(robustness_figure(result), path)


def robustness_figure(result: RobustnessResult):
    """Survival against push size per direction, and survival per other scenario (with the
    95% intervals): a panel for each of the two that ``result`` has."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pushes = [r for r in result.rows if r["group"] == "push"]
    others = [r for r in result.rows if r["group"] != "push"]
    panels = [p for p, rows in (("push", pushes), ("other", others)) if rows]
    widths = {"push": 1.0, "other": max(1.0, 2.4 * len(others) / 25)}
    fig, axes = plt.subplots(
        1,
        len(panels),
        figsize=(4 + 4 * sum(widths[p] for p in panels), 4.5),
        width_ratios=[widths[p] for p in panels],
        squeeze=False,
    )
    axis = dict(zip(panels, axes[0], strict=True))
    if pushes:
        left = axis["push"]
        for direction in PUSH_DIRECTIONS:
            rows = sorted((r for r in pushes if r["push_direction"] == direction), key=_impulse)
            if rows:
                left.plot(
                    [r["push_impulse"] for r in rows],
                    [r["survival"] for r in rows],
                    "o-",
                    label=direction,
                )
        left.set(
            xlabel="push impulse on the pelvis (N*s)",
            ylabel="episodes without a fall",
            ylim=(-0.05, 1.05),
            title="pushes",
        )
        left.legend()
    if others:
        right = axis["other"]
        x = np.arange(len(others))
        survival = np.array([r["survival"] for r in others])
        low = survival - np.array([r["survival_interval"][0] for r in others])
        high = np.array([r["survival_interval"][1] for r in others]) - survival
        right.bar(x, survival, yerr=[low, high], capsize=3, color="tab:blue")
        right.set_xticks(x, [r["scenario"] for r in others], rotation=45, ha="right")
        groups = ", ".join(g for g in GROUPS if any(r["group"] == g for r in others))
        right.set(ylabel="episodes without a fall", ylim=(0, 1.05), title=groups)
    fig.suptitle(
        f"{Path(result.agent).name}: {result.episodes} episodes each, vx {result.speed:g} m/s"
    )
    fig.tight_layout()
    return fig


def _impulse(row: dict) -> float:
    return row["push_impulse"]
