"""``sb3-gaits transitions AGENT``: how a multi-gait agent moves from one gait to another.

Each episode (dynamics randomization on, from rest) starts in a random gait of
:data:`~sb3_gaits.envs.multi_gait.MULTI_GAIT_NAMES` and switches every ``switch_every`` seconds
(drawn per switch) to another one, in random order, each with a forward command drawn inside
its bar's speeds (:data:`COMMAND_RANGES`); the order favours the transitions measured least so
far, so that the episodes fill the 5 x 5 table evenly. Every stretch between two switches is one
transition ``from -> to``; of it are measured:

- **agreement**: the mean over steps and feet of measured contact == the new gait's commanded
  stance, from ``settle_after`` seconds after the switch to the next switch (or the episode's
  end);
- **settling time**: seconds from the switch until the agreement over one cycle of the new
  gait first reaches ``threshold``; NaN if it never does;
- **falls**: whether the episode ended in a fall during the stretch.

The bar: no falls, and a mean agreement >= ``threshold`` (0.85) over all stretches.

To look at a few transitions alone (say every fall was into standing), ``only`` names them:
each episode is then one of them in turn, its source gait for U(``switch_every``) seconds and
its target to the episode's end, and the same criteria are applied to those stretches.
"""

from __future__ import annotations

import json
import math
from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sb3_gaits.envs.multi_gait import MULTI_GAIT_NAMES, multi_gait_spec

#: Forward command (m/s) of each gait during a transition run: its bar's speeds.
COMMAND_RANGES = {
    "stand": (0.0, 0.0),
    "walk": (0.5, 1.5),
    "run": (1.5, 2.0),
    "hop": (0.0, 0.5),
    "gallop": (0.5, 1.0),
}
ENV_ID = "CassieMultiGait-v0"


@dataclass
class Stretch:
    """One transition: the gaits, when it began, and per step the agreement and time."""

    source: str
    target: str
    start: float
    times: list[float] = field(default_factory=list)
    agreement: list[float] = field(default_factory=list)
    fell: bool = False
    #: the forward commands (m/s) before and after the switch, NaN where not known.
    source_command: float = math.nan
    target_command: float = math.nan

    def measured_agreement(self, settle_after: float) -> float:
        t = np.asarray(self.times)
        a = np.asarray(self.agreement)
        keep = t >= self.start + settle_after
        return float(a[keep].mean()) if keep.any() else float("nan")

    def describe_fall(self) -> str:
        """Where this stretch fell, e.g. ``hop at 0.30 m/s -> run at 1.80 m/s, 2.30 s after
        the switch`` (the commands where known: a fall may depend on the speeds)."""

        def gait(name: str, command: float) -> str:
            return f"{name} at {command:.2f} m/s" if math.isfinite(command) else name

        after = (self.times[-1] if self.times else self.start) - self.start
        return (
            f"{gait(self.source, self.source_command)} -> "
            f"{gait(self.target, self.target_command)}, {after:.2f} s after the switch"
        )

    def settling_time(self, threshold: float, cycle_steps: int) -> float:
        a = np.asarray(self.agreement)
        if len(a) < cycle_steps:
            return float("nan")
        window = np.convolve(a, np.ones(cycle_steps) / cycle_steps, mode="valid")
        reached = np.flatnonzero(window >= threshold)
        return float(self.times[reached[0]] - self.start) if reached.size else float("nan")


@dataclass(frozen=True)
class GaitSegment:
    """A stretch of a commanded gait sequence: ``gait`` at forward command ``vx`` (m/s) for
    ``seconds``."""

    gait: str
    vx: float
    seconds: float


@dataclass
class Timeline:
    """Every step of one episode: time (s, at the step's end), the gait and forward command
    (m/s) in force, each foot's measured contact and commanded stance, and whether it ended in
    a fall; what :func:`gait_diagram_figure` draws and :meth:`stretches` cuts into
    transitions."""

    times: list[float] = field(default_factory=list)
    gaits: list[str] = field(default_factory=list)
    contact: list[tuple[bool, bool]] = field(default_factory=list)
    expected_stance: list[tuple[bool, bool]] = field(default_factory=list)
    commands: list[float] = field(default_factory=list)
    fell: bool = False

    def add(self, t: float, gait: str, info: dict, command: float = math.nan) -> None:
        """Record one step: its end time, gait, forward command (m/s) and ``info``'s contacts."""
        self.times.append(t)
        self.gaits.append(gait)
        self.commands.append(float(command))
        self.contact.append(tuple(np.asarray(info["foot_contact"], dtype=bool).tolist()))
        self.expected_stance.append(tuple(np.asarray(info["expected_stance"], dtype=bool).tolist()))

    def stretches(self) -> list[Stretch]:
        """One :class:`Stretch` per gait change (the first gait's own stretch is not a
        transition), each starting at the end of the last step of the gait before; a fall
        belongs to the stretch it ended."""
        agreement = np.mean(
            np.asarray(self.contact, bool) == np.asarray(self.expected_stance, bool), axis=1
        )
        out: list[Stretch] = []
        for i in range(1, len(self.gaits)):
            if self.gaits[i] != self.gaits[i - 1]:
                out.append(
                    Stretch(
                        self.gaits[i - 1],
                        self.gaits[i],
                        self.times[i - 1],
                        source_command=self.commands[i - 1],
                        target_command=self.commands[i],
                    )
                )
            if out:
                out[-1].times.append(self.times[i])
                out[-1].agreement.append(float(agreement[i]))
        if out and self.fell:
            out[-1].fell = True
        return out


@dataclass
class TransitionResult:
    """Every stretch of every episode, and the 5 x 5 summary; ``timelines`` holds every
    episode step by step, ``only`` the transitions measured alone (None: all of them)."""

    stretches: list[Stretch]
    settle_after: float
    threshold: float
    cycle_steps: dict[str, int]
    timelines: list[Timeline] = field(default_factory=list)
    only: tuple[tuple[str, str], ...] | None = None

    def table(self) -> dict[str, dict[str, dict[str, float]]]:
        """``table[from][to]`` = {"agreement", "settling_time", "count", "falls"}."""
        cells: defaultdict[tuple[str, str], list[Stretch]] = defaultdict(list)
        for s in self.stretches:
            cells[(s.source, s.target)].append(s)
        out: dict[str, dict[str, dict[str, float]]] = {}
        for (source, target), group in sorted(cells.items()):
            agreements = [s.measured_agreement(self.settle_after) for s in group]
            settles = [s.settling_time(self.threshold, self.cycle_steps[target]) for s in group]
            out.setdefault(source, {})[target] = {
                "agreement": _nanmean(agreements),
                "settling_time": _nanmean(settles),
                "count": len(group),
                "falls": sum(s.fell for s in group),
            }
        return out

    def mean_agreement(self) -> float:
        return _nanmean([s.measured_agreement(self.settle_after) for s in self.stretches])

    def falls(self) -> int:
        return sum(s.fell for s in self.stretches)

    def met(self) -> bool:
        agreement = self.mean_agreement()
        return self.falls() == 0 and bool(np.isfinite(agreement) and agreement >= self.threshold)

    def text(self) -> str:
        """The two 5 x 5 tables (agreement, settling time in s), where each fall happened, and
        the verdict."""
        table = self.table()
        lines = []
        for key, title, fmt in (
            ("agreement", f"agreement from {self.settle_after:g} s after the switch", "{:.3f}"),
            ("settling_time", f"seconds until the agreement reaches {self.threshold}", "{:.2f}"),
        ):
            lines.append(f"{title} (rows: from, columns: to)")
            lines.append("from \\ to".ljust(10) + "".join(g.rjust(9) for g in MULTI_GAIT_NAMES))
            for source in MULTI_GAIT_NAMES:
                cells = []
                for target in MULTI_GAIT_NAMES:
                    cell = table.get(source, {}).get(target)
                    value = cell[key] if cell else float("nan")
                    cells.append((fmt.format(value) if np.isfinite(value) else "-").rjust(9))
                lines.append(source.ljust(10) + "".join(cells))
            lines.append("")
        lines += [f"fell: {s.describe_fall()}" for s in self.stretches if s.fell]
        judged = "bar" if self.only is None else f"the bar's criteria on {_pair_names(self.only)}"
        lines.append(
            f"{len(self.stretches)} transitions, {self.falls()} falls, mean agreement "
            f"{self.mean_agreement():.3f}: {judged} {'met' if self.met() else 'NOT met'}"
        )
        return "\n".join(lines)

    def to_json(self) -> str:
        return json.dumps(
            {
                "table": self.table(),
                "transitions": len(self.stretches),
                "falls": self.falls(),
                "mean_agreement": self.mean_agreement(),
                "bar_met": self.met(),
                "only": None if self.only is None else [list(pair) for pair in self.only],
            },
            indent=2,
        )


def _pair_names(pairs: Sequence[tuple[str, str]]) -> str:
    return ", ".join(f"{source} -> {target}" for source, target in pairs)


def check_pairs(pairs: Sequence[Sequence[str]]) -> tuple[tuple[str, str], ...]:
    """``pairs`` as ``(from, to)`` tuples of two different gaits of
    :data:`~sb3_gaits.envs.multi_gait.MULTI_GAIT_NAMES`; a ValueError naming the bad pair and
    the gaits otherwise."""
    out = []
    for pair in pairs:
        pair = tuple(pair)
        if len(pair) != 2 or not all(g in MULTI_GAIT_NAMES for g in pair) or pair[0] == pair[1]:
            raise ValueError(
                f"a transition is two different gaits (from, to) of {', '.join(MULTI_GAIT_NAMES)}"
                f", got {pair!r}"
            )
        out.append((str(pair[0]), str(pair[1])))
    if not out:
        raise ValueError("only= names no transition; give at least one (from, to) pair")
    return tuple(out)


def _nanmean(values: Sequence[float]) -> float:
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def run_transitions(
    agent: str | Path,
    episodes: int = 20,
    seconds: float = 20.0,
    switch_every: tuple[float, float] = (3.0, 4.0),
    settle_after: float = 1.0,
    threshold: float = 0.85,
    seed: int = 0,
    env_kwargs: dict | None = None,
    only: Sequence[Sequence[str]] | None = None,
    progress=None,
) -> TransitionResult:
    """Run the transition episodes of a multi-gait ``agent`` (see the module docstring).

    :param agent: model ``.zip`` or run folder (its statistics and env kwargs are found as for
        ``sb3-gaits evaluate``).
    :param episodes: episodes to run.
    :param seconds: episode length in simulated seconds.
    :param switch_every: range of the time between two switches, s.
    :param settle_after: seconds after a switch before its agreement counts.
    :param threshold: agreement of the bar, and the level the settling time waits for.
    :param seed: seed of the first episode (each episode adds one) and of the gait order.
    :param env_kwargs: env keywords replacing the agent's own (``{"physics_dt": "1kHz"}``).
    :param only: ``(from, to)`` transitions to measure alone, one per episode in turn (see
        the module docstring); None measures every transition.
    :param progress: called with each finished episode's index and stretches, if given.
    """
    from sb3_gaits.run_folder import find_vecnormalize, resolve_agent
    from sb3_gaits.zoo import load_model

    if episodes < 1 or seconds <= 0 or not 0 < switch_every[0] <= switch_every[1]:
        raise ValueError(
            "episodes must be >= 1, seconds > 0 and switch_every a range 0 < low <= high, got "
            f"{episodes}, {seconds}, {switch_every}"
        )
    if only is not None:
        only = check_pairs(only)
        if seconds <= switch_every[1]:
            raise ValueError(
                f"with only=, seconds ({seconds:g}) must exceed switch_every's high "
                f"({switch_every[1]:g}), so that the target gait has time after the switch"
            )
    # Any agent with the multi-gait env's spaces runs in it (a walk agent does, for instance).
    agent, env_id = resolve_agent(agent, ENV_ID)
    model = load_model(agent, "agent")
    stats = find_vecnormalize(agent, env_id)
    rng = np.random.default_rng(seed)
    visits: Counter[tuple[str, str]] = Counter()
    stretches: list[Stretch] = []
    timelines: list[Timeline] = []
    policy_rate = 40.0
    for episode in range(episodes):
        if only is None:
            sequence = draw_sequence(rng, seconds, switch_every, visits)
        else:
            sequence = draw_pair_sequence(rng, only[episode % len(only)], seconds, switch_every)
        env = make_sequence_env(agent, env_id, sequence, stats, env_kwargs)
        policy_rate = float(env.get_attr("metadata")[0]["render_fps"])
        timeline = run_gait_sequence(model, env, sequence, seed + episode)
        env.close()
        found = timeline.stretches()
        stretches += found
        timelines.append(timeline)
        if progress is not None:
            progress(episode, found)
    cycle_steps = {
        g: max(1, round(multi_gait_spec(g).period * policy_rate)) for g in MULTI_GAIT_NAMES
    }
    return TransitionResult(stretches, settle_after, threshold, cycle_steps, timelines, only)


def draw_sequence(
    rng: np.random.Generator,
    seconds: float,
    switch_every: tuple[float, float],
    visits: Counter[tuple[str, str]] | None = None,
) -> list[GaitSegment]:
    """A random gait sequence of ``seconds``: a first gait, then another gait every
    U(``switch_every``) seconds, never the same twice in a row, each with a forward command
    drawn from :data:`COMMAND_RANGES`.

    With ``visits`` (transition counts over earlier sequences, updated here) each next gait is
    drawn among those whose ``(from, to)`` cell has been visited least, and the first gait
    among those left least often, so that episodes fill the 5 x 5 table evenly: of 2,000
    simulated runs of 20 episodes, uniform draws left a cell empty in 8%, these none (each
    cell visited 4 to 6 times)."""
    names = list(MULTI_GAIT_NAMES)

    def pick(candidates: list[str], count) -> str:
        """Uniform among ``candidates``, or with ``visits`` among those counted least."""
        if visits is not None:
            fewest = min(count(g) for g in candidates)
            candidates = [g for g in candidates if count(g) == fewest]
        return str(rng.choice(candidates))

    gait = pick(names, lambda g: sum(visits[(g, t)] for t in names))
    sequence: list[GaitSegment] = []
    elapsed = 0.0
    while elapsed < seconds:
        vx = float(rng.uniform(*COMMAND_RANGES[gait]))
        length = min(float(rng.uniform(*switch_every)), seconds - elapsed)
        sequence.append(GaitSegment(gait, vx, length))
        elapsed += length
        others = [g for g in names if g != gait]
        following = pick(others, lambda g, source=gait: visits[(source, g)])
        if visits is not None and elapsed < seconds:
            visits[(gait, following)] += 1
        gait = following
    return sequence


def draw_pair_sequence(
    rng: np.random.Generator,
    pair: tuple[str, str],
    seconds: float,
    switch_every: tuple[float, float],
) -> list[GaitSegment]:
    """The sequence of one transition ``pair``: its source gait for U(``switch_every``)
    seconds, then its target to ``seconds``, each with a forward command drawn from
    :data:`COMMAND_RANGES`."""
    source, target = pair
    length = min(float(rng.uniform(*switch_every)), seconds)
    return [
        GaitSegment(source, float(rng.uniform(*COMMAND_RANGES[source])), length),
        GaitSegment(target, float(rng.uniform(*COMMAND_RANGES[target])), seconds - length),
    ]


def make_sequence_env(
    agent: Path,
    env_id: str,
    sequence: Sequence[GaitSegment],
    stats: Path | None,
    env_kwargs: dict | None = None,
    **render_kwargs,
):
    """``env_id``'s env (the multi-gait one; a single-gait one takes a sequence of its own gait
    alone) in ``agent``'s replay settings, from rest, randomization on, no time limit within
    the sequence, starting in the sequence's first gait and command; ``render_kwargs`` go to
    the env (``render_mode``, ``width``, ``height``)."""
    from sb3_gaits.evaluation import make_eval_env, replay_env_kwargs

    first = sequence[0]
    kwargs = {
        **replay_env_kwargs(agent, env_id),
        **(env_kwargs or {}),
        "gait": first.gait,
        "command": (first.vx, 0.0),
        "dynamics_randomization": True,
        "max_episode_steps": 10**6,
        **render_kwargs,
    }
    return make_eval_env(env_id, kwargs, stats)


def run_gait_sequence(
    model, env, sequence: Sequence[GaitSegment], seed: int, on_step=None
) -> Timeline:
    """One episode of ``model`` (deterministic) commanded through ``sequence`` in ``env``
    (a one-env VecEnv of the multi-gait env, built in the first segment's gait and command):
    each later segment's gait and command are set once the previous segments' time has
    passed; it ends with the sequence or a fall. ``on_step(step)`` runs after every step."""
    env.seed(seed)
    obs = env.reset()
    state, start = None, np.ones(1, dtype=bool)
    timeline = Timeline()
    switches = np.cumsum([segment.seconds for segment in sequence])
    current, t, step = 0, 0.0, 0
    while t < switches[-1]:
        if t >= switches[current]:
            current += 1
            env.env_method("set_gait", sequence[current].gait)
            env.env_method("set_command", (sequence[current].vx, 0.0))
        action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
        obs, _, done, infos = env.step(action)
        start = done
        info = infos[0]
        t += info["step_record"].dt
        timeline.add(t, sequence[current].gait, info, command=sequence[current].vx)
        if on_step is not None:
            on_step(step)
        step += 1
        if done[0]:
            timeline.fell = bool(info.get("fell") or info.get("physics_error"))
            break
    return timeline


def gait_diagram_figure(timeline: Timeline, title: str = ""):
    """A gait diagram of one episode: per foot, the commanded stance (pale) and the measured
    contact (dark) over time, the gait in force written above each stretch."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(timeline.times)
    if t.size == 0:
        raise ValueError("the episode has no steps to draw")
    dt = np.diff(t, prepend=0.0)
    start = t - dt
    contact = np.asarray(timeline.contact, dtype=bool).reshape(-1, 2)
    expected = np.asarray(timeline.expected_stance, dtype=bool).reshape(-1, 2)
    fig, ax = plt.subplots(figsize=(12, 2.6))
    for row in range(2):  # left foot above, right below
        y = 1 - row
        for mask, height, color, label in (
            (expected[:, row], 0.8, "#cfe0f5", "commanded stance"),
            (contact[:, row], 0.4, "#1f3f7a", "measured contact"),
        ):
            spans = [(s, d) for s, d, m in zip(start, dt, mask, strict=True) if m]
            ax.broken_barh(
                spans, (y - height / 2, height), color=color, label=label if row == 0 else None
            )
    gaits = timeline.gaits
    changes = [0] + [i for i in range(1, len(gaits)) if gaits[i] != gaits[i - 1]]
    for k, i in enumerate(changes):
        end = t[changes[k + 1] - 1] if k + 1 < len(changes) else t[-1]
        if i > 0:
            ax.axvline(start[i], color="k", lw=1)
        ax.text((start[i] + end) / 2, 1.55, gaits[i], ha="center", va="bottom")
    ax.set(
        xlim=(0, t[-1]),
        ylim=(-0.6, 1.9),
        yticks=[1, 0],
        yticklabels=["left foot", "right foot"],
        xlabel="time (s)",
        title=title,
    )
    ax.legend(loc="upper right", bbox_to_anchor=(1.0, -0.25), ncol=2, frameon=False)
    fig.tight_layout()
    return fig
