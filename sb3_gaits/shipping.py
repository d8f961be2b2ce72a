"""``sb3-gaits ship CHECKPOINT --gait NAME``: a trained agent into the package, with its evidence.

1. Evaluates the checkpoint against the gait's fidelity bar (:mod:`sb3_gaits.bar`,
   dynamics randomization on), and again on held-out episodes if asked (``--held-out-seeds``);
   refuses to ship an agent that misses it on any of them unless forced.
2. Writes the agent in rl-zoo's trained-agents layout, so that ``sb3-gaits enjoy --gait NAME``
   and stock ``python -m rl_zoo3.enjoy --algo ppo_lstm --gym-packages sb3_gaits -f
   trained_agents`` run it::

       trained_agents/ppo_lstm/CassieWalk-v0_1/CassieWalk-v0.zip
       trained_agents/ppo_lstm/CassieWalk-v0_1/CassieWalk-v0/{vecnormalize.pkl,config.yml,args.yml}

   The optimizer state is dropped (a fresh optimizer is saved), which halves the file.
3. Writes the evidence beside the README's figures (``docs/agents/NAME/``): the evaluation
   table with the bar's verdicts (``evaluation.txt``, ``evaluation.json``), the paper's Fig. 5
   for the agent (``fig5.png``), the gait's phase plot with the agent's measured force
   profile beside it (``gait_and_force.png``, as ``evaluate --gait-figure`` draws it), the
   learning curve from a snapshot's ``learning_curve.csv`` (``learning_curve.png``) and a
   short headless-rendered GIF (``NAME.gif``).

A multi-gait checkpoint (trained on ``CassieMultiGait-v0``) ships two ways:

- ``--gait multi``: every gait of ``MULTI_GAIT_NAMES`` against its bar and the transition bar
  (:mod:`sb3_gaits.transitions`); the agent goes to ``CassieMultiGait-v0_1`` only if all are
  met, with ``docs/agents/multi-gait/`` holding each gait's table, Fig. 5 and gait-and-force
  figure, the transition table, the learning curve, the paper's Fig. 2 as a GIF
  (:data:`FIG2_SEQUENCE`) and the gait diagram of that episode. Each gait whose bar it meets
  is also written as that gait's single-gait agent (below).
- ``--gait run`` (a gait of its family): that gait's bar, measured in the multi-gait env with
  the gait fixed, and the agent written as ``CassieRun-v0_1``, whose files say
  ``CassieRun-v0`` and the single-gait env's keyword arguments. Both envs give the policy the
  same observation for walk, run, hop and gallop; the multi-gait standing gait has two phases
  per foot and ``CassieStand-v0``'s one, so standing stays with the multi-gait agent.
"""

from __future__ import annotations

import json
import shutil
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from sb3_gaits.bar import all_passed, get_bar, verdict_table
from sb3_gaits.envs.multi_gait import MULTI_GAIT_NAMES
from sb3_gaits.evaluation import (
    EvaluationResult,
    evaluate_agent,
    result_json,
    save_force_figure,
    save_gait_force_figure,
)
from sb3_gaits.plotting import save_figure, save_learning_curve
from sb3_gaits.run_folder import (
    TRAINED_AGENTS,
    checkpoint_stats_path,
    copy_meta_files,
    find_vecnormalize,
    read_zoo_yaml,
    trained_agent_folder,
    training_env_id,
)
from sb3_gaits.transitions import ENV_ID as MULTI_ENV_ID
from sb3_gaits.transitions import (
    GaitSegment,
    Timeline,
    gait_diagram_figure,
    make_sequence_env,
    run_gait_sequence,
    run_transitions,
)
from sb3_gaits.zoo import MULTI_GAIT, REPO_ROOT, gait_env_id, load_model

DOCS_AGENTS = REPO_ROOT / "docs" / "agents"
#: The paper's Fig. 2 (hop, gallop, walk), then run and stand, 3 s each: the shipped
#: multi-gait agent's GIF and gait diagram, each command inside its gait's bar.
FIG2_SEQUENCE = (
    GaitSegment("hop", 0.5, 3.0),
    GaitSegment("gallop", 1.0, 3.0),
    GaitSegment("walk", 1.0, 3.0),
    GaitSegment("run", 2.0, 3.0),
    GaitSegment("stand", 0.0, 3.0),
)
#: The multi-gait env's keyword arguments that the single-gait env does not take.
MULTI_GAIT_ONLY_ENV_KWARGS = ("gait", "multi_gait_kwargs")


@dataclass
class Shipped:
    """Where :func:`ship` put things, and whether the bar was met (for ``--gait multi``:
    every gait's and the transitions'); ``single_gait`` lists the single-gait agents written
    from a multi-gait one."""

    agent: Path
    evidence: Path
    bar_met: bool
    single_gait: list[Path] = field(default_factory=list)


@dataclass
class BarEvaluation:
    """One gait's evaluation and the verdicts of its bar, with those of any held-out episodes
    (the same bar on episodes seeded apart from the bar's own)."""

    gait: str
    result: EvaluationResult
    verdicts: list[tuple[str, bool, str]]
    seed: int = 0
    held_out: list[BarEvaluation] = field(default_factory=list)

    @property
    def met(self) -> bool:
        """The bar met on the bar's episodes and on every held-out set."""
        return all_passed(self.verdicts) and all(h.met for h in self.held_out)

    def report(self) -> str:
        text = f"{self.result.table()}\n\n{verdict_table(self.verdicts)}\n"
        for h in self.held_out:
            text += f"\nheld-out episodes, seeds from {h.seed}:\n\n{h.report()}"
        return text

    def to_dict(self) -> dict:
        """The rows and verdict of each episode set, for ``evaluation.json``; ``bar_met``
        is this set's own, ``held_out`` lists the others."""
        data = {
            "seed": self.seed,
            "rows": json.loads(result_json(self.result)),
            "bar_met": all_passed(self.verdicts),
        }
        if self.held_out:
            data["held_out"] = [h.to_dict() for h in self.held_out]
        return data


def evaluate_bar(
    checkpoint: Path,
    gait: str,
    env_id: str,
    episodes: int,
    steps: int,
    seed: int,
    held_out_seeds: Sequence[int] = (),
) -> BarEvaluation:
    """``checkpoint`` under ``gait``'s bar in ``env_id`` (the gait fixed to ``gait`` when the
    env is the multi-gait one), on the episodes seeded from ``seed`` and again on those
    seeded from each of ``held_out_seeds``."""
    bar = get_bar(gait)
    result = evaluate_agent(
        checkpoint,
        env_id=env_id,
        gait=gait if env_id == MULTI_ENV_ID else None,
        speeds=bar.speeds,
        episodes=episodes,
        steps=steps,
        seed=seed,
    )
    evaluation = BarEvaluation(gait, result, bar.check(result.rows), seed)
    evaluation.held_out = [
        evaluate_bar(checkpoint, gait, env_id, episodes, steps, s) for s in held_out_seeds
    ]
    return evaluation


def check_held_out_seeds(seed: int, held_out_seeds: Sequence[int], episodes: int) -> None:
    """``ValueError`` unless each held-out set's episodes (``s`` to ``s + episodes - 1``)
    share no seed with the bar's (from ``seed``) or with another held-out set's, and no
    seed is negative (the envs take seeds from 0 up)."""
    earlier = [("the bar's episodes", seed)]
    for s in held_out_seeds:
        if s < 0:
            raise ValueError(f"held-out seed {s} is negative: choose seeds from 0 up")
        for name, b in earlier:
            if abs(s - b) < episodes:
                raise ValueError(
                    f"held-out seed {s} shares episodes with {name} (seeds {b} to "
                    f"{b + episodes - 1} at {episodes} episodes per speed): choose held-out "
                    f"seeds at least {episodes} apart from {seed} and from each other"
                )
        earlier.append((f"the held-out episodes from seed {s}", s))


def export_agent(
    checkpoint: Path, env_id: str, dest_root: Path, trained_env_id: str | None = None
) -> Path:
    """Write ``checkpoint`` (with its VecNormalize statistics and the ``config.yml`` /
    ``args.yml`` that describe it, :func:`sb3_gaits.run_folder.meta_folder`) as experiment 1
    of ``env_id`` under ``dest_root``; an older export of the same env is replaced.

    ``trained_env_id`` (default ``env_id``) is the env it was trained on: a multi-gait
    checkpoint exported as a single-gait agent gets files that describe the single-gait env
    (:func:`_write_replay_env_kwargs`)."""
    trained_env_id = trained_env_id or env_id
    stats = checkpoint_stats_path(checkpoint)
    if not stats.is_file():
        raise ValueError(f"{checkpoint} has no VecNormalize statistics beside it ({stats.name})")
    model = load_model(checkpoint)
    policy = model.policy
    # A fresh optimizer: the shipped agent acts; whoever trains it further starts Adam anew.
    policy.optimizer = policy.optimizer_class(
        [p for p in policy.parameters() if p.requires_grad],
        lr=model.lr_schedule(1),
        **policy.optimizer_kwargs,
    )
    run = trained_agent_folder(env_id, dest_root)
    if run.exists():
        shutil.rmtree(run)
    (run / env_id).mkdir(parents=True)
    model.save(run / f"{env_id}.zip")
    shutil.copy2(stats, run / env_id / "vecnormalize.pkl")
    copy_meta_files(checkpoint, run / env_id, trained_env_id)
    agent = run / f"{env_id}.zip"
    if (run / env_id / "args.yml").is_file():
        _write_replay_env_kwargs(agent, env_id, single_gait=trained_env_id != env_id)
    return agent


def _write_replay_env_kwargs(agent: Path, env_id: str, single_gait: bool = False) -> None:
    """Make the shipped ``args.yml`` carry the env an agent is replayed in: rl-zoo's enjoy
    builds its env from ``args.yml``'s ``env_kwargs`` alone, so without this it would miss
    ``config.yml``'s (the reward's force scale) and keep training-only devices (episodes that
    start moving). ``config.yml`` stays as trained.

    With ``single_gait`` (a multi-gait agent exported for the single-gait ``env_id``) both
    files describe that env: its id, the env kwargs without the multi-gait ones, and in
    ``config.yml`` the schedule's stage in force as plain ``env_kwargs`` (the schedule set
    multi-gait kwargs, and stays with the multi-gait run's files) beside the training
    hyperparameters."""
    import yaml

    from sb3_gaits.evaluation import replay_env_kwargs

    folder = agent.parent / env_id
    args = yaml.load((folder / "args.yml").read_text(), Loader=yaml.UnsafeLoader)
    kwargs = replay_env_kwargs(agent, env_id)
    if single_gait:
        kwargs = {k: v for k, v in kwargs.items() if k not in MULTI_GAIT_ONLY_ENV_KWARGS}
        args["env"] = env_id
        if (folder / "config.yml").is_file():
            config = read_zoo_yaml(folder / "config.yml")
            config.pop("schedule", None)
            config["env_kwargs"] = kwargs
            config["trained_on"] = MULTI_ENV_ID
            # As rl-zoo writes it (an OrderedDict), which its enjoy reads back.
            (folder / "config.yml").write_text(yaml.dump(OrderedDict(config)))
    args["env_kwargs"] = kwargs
    (folder / "args.yml").write_text(yaml.dump(args))


def save_gif(
    agent: Path,
    env_id: str,
    path: Path,
    sequence: Sequence[GaitSegment],
    size: tuple[int, int] = (320, 240),
    seed: int = 0,
) -> Timeline:
    """A headless-rendered GIF of the agent commanded through ``sequence`` (one segment for a
    single-gait agent), every other policy step (20 frames per second at 40 Hz), in the env
    it was trained in (its physics rate, ...), from rest as in the bar's evaluation; returns
    the episode's :class:`~sb3_gaits.transitions.Timeline` (its gait diagram)."""
    from PIL import Image

    model = load_model(agent, "agent")
    width, height = size
    env = make_sequence_env(
        agent,
        env_id,
        sequence,
        find_vecnormalize(agent, env_id),
        render_mode="rgb_array",
        width=width,
        height=height,
    )
    frames = []

    def grab(step: int) -> None:
        if step % 2 == 0:
            frames.append(Image.fromarray(env.get_images()[0]).quantize(colors=64))

    timeline = run_gait_sequence(model, env, sequence, seed, on_step=grab)
    env.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=50, loop=0)
    return timeline


def ship(
    checkpoint: str | Path,
    gait: str,
    curve_csv: str | Path | None = None,
    dest_root: str | Path = TRAINED_AGENTS,
    docs_root: str | Path = DOCS_AGENTS,
    episodes: int = 5,
    steps: int = 400,
    force: bool = False,
    seed: int = 0,
    transition_episodes: int = 20,
    held_out_seeds: Sequence[int] = (),
) -> Shipped:
    """Evaluate, then export ``checkpoint`` and its evidence (see the module docstring).

    :param checkpoint: ``rl_model_<N>_steps.zip`` with its VecNormalize statistics beside it.
    :param gait: the gait to ship: the preset a single-gait checkpoint was trained on, or for
        a multi-gait checkpoint ``multi`` or a gait of its family (walk, run, hop, gallop).
    :param curve_csv: a snapshot's ``learning_curve.csv`` (default: the one beside the
        checkpoint, if any).
    :param dest_root: the trained-agents folder.
    :param docs_root: where the evidence goes, one folder per gait (``multi-gait``).
    :param episodes: evaluation episodes per commanded speed.
    :param steps: evaluation episode length in policy steps.
    :param force: ship even when the bar is not met (the verdicts say so); from a multi-gait
        agent, single-gait agents are written only for the gaits whose bars it meets.
    :param seed: seed of the first evaluation episode (and of the transition episodes).
    :param transition_episodes: transition episodes of ``--gait multi`` (the bar: 20 of 20 s).
    :param held_out_seeds: first seeds of more episode sets, ``episodes`` per speed each, on
        which each gait's bar must be met as well (the transitions keep their own episodes):
        a bar met on one set of seeds alone may be luck.
        Their tables go into ``evaluation.txt`` and ``evaluation.json``; the figures come from
        the bar's own episodes.
    :raises ValueError: when a bar is not met and ``force`` is off, or when held-out episodes
        share seeds with the bar's or each other's; nothing is written then.
    """
    checkpoint = Path(checkpoint)
    check_held_out_seeds(seed, held_out_seeds, episodes)
    # Refuses a gait the checkpoint was not trained on, before anything runs (the multi-gait
    # branch evaluates each of its gaits in the multi-gait env itself).
    evaluated_in = _evaluation_env_id(checkpoint, gait)
    if gait == MULTI_GAIT:
        return _ship_multi_gait(
            checkpoint,
            curve_csv,
            Path(dest_root),
            Path(docs_root),
            episodes,
            steps,
            force,
            seed,
            transition_episodes,
            held_out_seeds,
        )
    evaluation = evaluate_bar(checkpoint, gait, evaluated_in, episodes, steps, seed, held_out_seeds)
    if not evaluation.met and not force:
        raise ValueError(f"{checkpoint} does not meet the {gait} bar:\n{evaluation.report()}")
    agent = export_agent(checkpoint, gait_env_id(gait), Path(dest_root), evaluated_in)
    docs = Path(docs_root) / gait
    _write_evidence(evaluation, checkpoint, agent, docs, episodes, steps, curve_csv)
    return Shipped(agent, docs, evaluation.met)


def _evaluation_env_id(checkpoint: Path, gait: str) -> str:
    """The env to evaluate ``checkpoint`` in, checked against the ``gait`` to ship: a
    single-gait checkpoint ships its own gait, in that gait's env; a multi-gait one ships
    ``multi`` or a gait of its family that a single-gait env can serve, in the multi-gait
    env."""
    own = gait_env_id(gait)  # an unknown gait fails here, naming the valid ones
    try:
        trained_on = training_env_id(checkpoint)
    except ValueError:
        trained_on = own  # a bare checkpoint: taken to be of the gait it is shipped as
    if trained_on == MULTI_ENV_ID:
        servable = [g for g in MULTI_GAIT_NAMES if g != "stand"]
        if gait != MULTI_GAIT and gait not in servable:
            raise ValueError(
                f"a multi-gait checkpoint ships as {MULTI_GAIT} or as one of "
                f"{', '.join(servable)}, not {gait!r} (its standing gait has two phases per "
                "foot, CassieStand-v0's one: the multi-gait agent serves standing)"
            )
        return trained_on
    if trained_on not in (own, "CassieGait-v0"):  # CassieGait-v0 takes any gait= kwarg
        raise ValueError(
            f"{checkpoint.name} was trained on {trained_on}: ship it as that env's gait, "
            f"not {gait!r} ({own})"
        )
    return own


def _write_evidence(
    evaluation: BarEvaluation,
    checkpoint: Path,
    agent: Path,
    docs: Path,
    episodes: int,
    steps: int,
    curve_csv: str | Path | None,
) -> None:
    """A single-gait agent's evidence in ``docs`` (see the module docstring)."""
    docs.mkdir(parents=True, exist_ok=True)
    _write_evaluation(docs, checkpoint, {evaluation.gait: evaluation}, episodes, steps)
    save_force_figure(evaluation.result, docs / "fig5.png")
    save_gait_force_figure(evaluation.result, docs / "gait_and_force.png", agent.stem)
    _save_curve(checkpoint, curve_csv, docs)
    speeds = get_bar(evaluation.gait).speeds
    vx = float(speeds[len(speeds) // 2])
    gif = docs / f"{evaluation.gait}.gif"
    save_gif(agent, agent.stem, gif, [GaitSegment(evaluation.gait, vx, 5.0)])


def _write_evaluation(
    docs: Path, checkpoint: Path, evaluations: dict[str, BarEvaluation], episodes: int, steps: int
) -> None:
    """``evaluation.txt`` (each gait's table and verdicts) and ``evaluation.json``."""
    header = (
        f"{checkpoint.name}, {episodes} episodes of {steps} steps per speed, "
        "dynamics randomization on\n\n"
    )
    text = header + _report(evaluations)
    if len(evaluations) == 1:
        (evaluation,) = evaluations.values()
        data = evaluation.to_dict()
    else:
        data = {g: e.to_dict() for g, e in evaluations.items()}
    (docs / "evaluation.txt").write_text(text)
    (docs / "evaluation.json").write_text(json.dumps(data, indent=2))


def _report(evaluations: dict[str, BarEvaluation]) -> str:
    """One gait's table and verdicts, or each gait's under a ``## gait`` heading."""
    if len(evaluations) == 1:
        return next(iter(evaluations.values())).report()
    return "\n".join(f"## {g}\n\n{e.report()}" for g, e in evaluations.items())


def _save_curve(checkpoint: Path, curve_csv: str | Path | None, docs: Path) -> None:
    curve = Path(curve_csv) if curve_csv else checkpoint.parent / "learning_curve.csv"
    if curve.is_file():
        save_learning_curve(curve, docs / "learning_curve.png")


def _ship_multi_gait(
    checkpoint: Path,
    curve_csv: str | Path | None,
    dest_root: Path,
    docs_root: Path,
    episodes: int,
    steps: int,
    force: bool,
    seed: int,
    transition_episodes: int,
    held_out_seeds: Sequence[int],
) -> Shipped:
    """``ship --gait multi`` (see the module docstring)."""
    evaluations = {
        g: evaluate_bar(checkpoint, g, MULTI_ENV_ID, episodes, steps, seed, held_out_seeds)
        for g in MULTI_GAIT_NAMES
    }
    transitions = run_transitions(checkpoint, episodes=transition_episodes, seed=seed)
    met = all(e.met for e in evaluations.values()) and transitions.met()
    if not met and not force:
        raise ValueError(
            f"{checkpoint} does not meet the multi-gait bars:\n{_report(evaluations)}\n"
            f"{transitions.text()}"
        )
    agent = export_agent(checkpoint, MULTI_ENV_ID, dest_root)
    docs = docs_root / "multi-gait"
    docs.mkdir(parents=True, exist_ok=True)
    _write_evaluation(docs, checkpoint, evaluations, episodes, steps)
    (docs / "transitions.txt").write_text(
        f"{checkpoint.name}, {transition_episodes} episodes of 20 s, dynamics randomization "
        f"on\n\n{transitions.text()}\n"
    )
    (docs / "transitions.json").write_text(transitions.to_json())
    for g, evaluation in evaluations.items():
        save_force_figure(evaluation.result, docs / f"fig5_{g}.png")
        save_gait_force_figure(evaluation.result, docs / f"gait_and_force_{g}.png", g)
    _save_curve(checkpoint, curve_csv, docs)
    timeline = save_gif(agent, MULTI_ENV_ID, docs / "multi-gait.gif", FIG2_SEQUENCE, seed=seed)
    names = " -> ".join(segment.gait for segment in FIG2_SEQUENCE)
    save_figure(gait_diagram_figure(timeline, names), docs / "gait_diagram.png")
    single_gait = []
    for g, evaluation in evaluations.items():
        if evaluation.met and g != "stand":
            single = export_agent(checkpoint, gait_env_id(g), dest_root, MULTI_ENV_ID)
            evidence = docs_root / g
            _write_evidence(evaluation, checkpoint, single, evidence, episodes, steps, curve_csv)
            single_gait.append(single)
    return Shipped(agent, docs, met, single_gait)
