"""The ``sb3-gaits`` command (also ``python -m sb3_gaits``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from sb3_gaits.bar import BARS
from sb3_gaits.rewards.gait import GAITS, make_gait


def _positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}")
    return value


def _progress(text: str) -> None:
    """A progress line of a long command, on stderr so that --json output stays clean."""
    print(text, file=sys.stderr, flush=True)


def _plot_gait(args: argparse.Namespace) -> int:
    from sb3_gaits.plotting import save_gait_figure

    try:
        spec = make_gait(args.gait)
    except ValueError as err:
        print(f"sb3-gaits plot-gait: {err}", file=sys.stderr)
        return 2
    print(save_gait_figure(spec, args.output))
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from sb3_gaits.bar import all_passed, get_bar, verdict_table
    from sb3_gaits.evaluation import (
        evaluate_agent,
        result_json,
        save_force_figure,
        save_gait_force_figure,
    )
    from sb3_gaits.fidelity import contact_strips

    try:
        bar = get_bar(args.bar) if args.bar else None
        if bar is not None and args.speeds is None:
            args.speeds = list(bar.speeds)
        result = evaluate_agent(
            args.agent,
            env_id=args.env,
            gait=args.gait,
            speeds=args.speeds or [0.5, 1.0, 1.5],
            episodes=args.episodes,
            steps=args.steps,
            dynamics_randomization=not args.no_randomization,
            seed=args.seed,
            mirror=args.mirror,
            env_kwargs=args.env_kwargs,
            progress=lambda row: _progress(
                f"vx {row['vx']:.2f}: {row['episodes']} episodes, falls {row['fall_rate']:.2f},"
                f" |vx err| {row['vx_error']:.3f}"
            ),
        )
    except ValueError as err:
        print(f"sb3-gaits evaluate: {err}", file=sys.stderr)
        return 2
    if args.figure:
        print(f"wrote {save_force_figure(result, args.figure)}", file=sys.stderr)
    if args.gait_figure:
        written = save_gait_force_figure(result, args.gait_figure, Path(args.agent).stem)
        print(f"wrote {written}", file=sys.stderr)
    print(result_json(result) if args.json else result.table())
    if args.contacts:
        out = sys.stderr if args.json else sys.stdout
        for vx, records in result.records.items():
            print(
                f"\nvx {vx:.2f}, episode 1 (seed {args.seed}): commanded stance (cmd) and "
                f"measured contact (got), a character per step",
                file=out,
            )
            print(contact_strips(records[0], args.contacts) or "no whole cycle", file=out)
    if bar is not None:
        verdicts = bar.check(result.rows)
        print(verdict_table(verdicts), file=sys.stderr if args.json else sys.stdout)
        return 0 if all_passed(verdicts) else 1
    return 0


def _transition_pair(text: str) -> tuple[str, str]:
    """``--only FROM:TO`` as a checked (from, to) pair."""
    from sb3_gaits.transitions import check_pairs

    try:
        return check_pairs([tuple(text.split(":"))])[0]
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"{text!r}: {err} (write FROM:TO)") from None


def _transitions(args: argparse.Namespace) -> int:
    from sb3_gaits.transitions import run_transitions

    def progress(episode, stretches):
        falls = [s.describe_fall() for s in stretches if s.fell]
        where = f" ({'; '.join(falls)})" if falls else ""
        _progress(
            f"episode {episode + 1}/{args.episodes}: {len(stretches)} switches, "
            f"{len(falls)} falls{where}"
        )

    try:
        result = run_transitions(
            args.agent,
            episodes=args.episodes,
            seconds=args.seconds,
            switch_every=tuple(args.switch_every),
            seed=args.seed,
            env_kwargs=args.env_kwargs,
            only=args.only,
            progress=progress,
        )
    except ValueError as err:
        print(f"sb3-gaits transitions: {err}", file=sys.stderr)
        return 2
    print(result.to_json() if args.json else result.text())
    if args.diagram:
        from sb3_gaits.plotting import save_figure
        from sb3_gaits.transitions import gait_diagram_figure

        title = f"{Path(args.agent).name}: episode 1 (seed {args.seed})"
        path = save_figure(gait_diagram_figure(result.timelines[0], title), args.diagram)
        print(f"wrote {path}", file=sys.stderr)
    return 0 if result.met() else 1


def _robustness(args: argparse.Namespace) -> int:
    from sb3_gaits.robustness import run_robustness, save_robustness_figure

    try:
        result = run_robustness(
            args.agent,
            env_id=args.env,
            gait=args.gait,
            scenarios=args.scenarios,
            episodes=args.episodes,
            speed=args.speed,
            seconds=args.seconds,
            seed=args.seed,
            env_kwargs=args.env_kwargs,
            progress=lambda row: _progress(
                f"{row['scenario']}: {row['episodes']} episodes, no fall in {row['survival']:.2f}"
            ),
        )
    except ValueError as err:
        print(f"sb3-gaits robustness: {err}", file=sys.stderr)
        return 2
    if args.figure:
        print(f"wrote {save_robustness_figure(result, args.figure)}", file=sys.stderr)
    print(result.to_json() if args.json else result.table())
    return 0


def _snapshot(args: argparse.Namespace) -> int:
    from sb3_gaits.snapshot import snapshot

    try:
        print(snapshot(args.run, args.dest, args.tensorboard, args.offset))
    except ValueError as err:
        print(f"sb3-gaits snapshot: {err}", file=sys.stderr)
        return 2
    return 0


def _warm_start(args: argparse.Namespace) -> int:
    from sb3_gaits.warm_start import warm_start
    from sb3_gaits.zoo import gait_env_id

    try:
        out = warm_start(args.checkpoint, gait_env_id(args.gait), args.dest, args.from_env)
    except ValueError as err:
        print(f"sb3-gaits warm-start: {err}", file=sys.stderr)
        return 2
    print(out)
    return 0


def _rescale_targets(args: argparse.Namespace) -> int:
    from sb3_gaits.warm_start import rescale_targets

    try:
        out = rescale_targets(args.checkpoint, args.dest, args.target_scale, args.from_env)
    except ValueError as err:
        print(f"sb3-gaits rescale-targets: {err}", file=sys.stderr)
        return 2
    scale = ",".join(f"{x:g}" for x in args.target_scale)
    print(out)
    print(f'train it on with -i {out} --env-kwargs target_scale:"({scale})"')
    return 0


def _ship(args: argparse.Namespace) -> int:
    from sb3_gaits.shipping import DOCS_AGENTS, ship
    from sb3_gaits.zoo import TRAINED_AGENTS

    try:
        shipped = ship(
            args.checkpoint,
            args.gait,
            curve_csv=args.curve,
            dest_root=args.dest or TRAINED_AGENTS,
            docs_root=args.docs or DOCS_AGENTS,
            episodes=args.episodes,
            steps=args.steps,
            force=args.force,
            transition_episodes=args.transition_episodes,
            held_out_seeds=args.held_out_seeds,
        )
    except ValueError as err:
        print(f"sb3-gaits ship: {err}", file=sys.stderr)
        return 2
    print((shipped.evidence / "evaluation.txt").read_text())
    if (shipped.evidence / "transitions.txt").is_file():
        print((shipped.evidence / "transitions.txt").read_text())
    print(f"agent: {shipped.agent}\nevidence: {shipped.evidence}")
    for single in shipped.single_gait:
        print(f"single-gait agent: {single}")
    return 0


def _sweep(args: argparse.Namespace, train_args: list[str]) -> int:
    from sb3_gaits.sweep import sweep

    try:
        rows = sweep(
            args.gaits,
            args.seeds,
            args.out,
            args.n_timesteps,
            train_args,
            args.speeds,
            args.episodes,
            args.steps,
            args.cpus_per_run,
        )
    except ValueError as err:
        print(f"sb3-gaits sweep: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sb3-gaits sweep: interrupted; finished runs are kept", file=sys.stderr)
        return 130
    for row in rows:
        print(
            f"{row['gait']:8s} seed {row['seed']:<3d} vx {row['vx']:.2f}  falls "
            f"{row['fall_rate']:.2f}  agreement {row['contact_agreement_left']:.3f} / "
            f"{row['contact_agreement_right']:.3f}"
        )
    return 0


#: Subcommands handed to rl-zoo3 with all their arguments (see sb3_gaits.train etc.).
PASS_THROUGH = {
    "train": "sb3_gaits.train",
    "enjoy": "sb3_gaits.enjoy",
    "record-video": "sb3_gaits.record_video",
}


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows every option's default, except where the help says it already or there is none."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "(default:" in text or action.default in (None, False, [], {}):
            return text
        return super()._get_help_string(action)


def _add_env_kwargs(parser: argparse.ArgumentParser) -> None:
    from rl_zoo3.utils import StoreDict  # rl-zoo's KEY:VALUE parser, as its --env-kwargs

    parser.add_argument(
        "--env-kwargs",
        nargs="+",
        action=StoreDict,
        default={},
        help="env keywords replacing the agent's own, as for train (e.g. physics_dt:\"'2kHz'\")",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sb3-gaits", description="Periodic reward composition for bipedal gaits."
    )
    commands = parser.add_subparsers(dest="command", required=True)

    plot = commands.add_parser(
        "plot-gait",
        help="draw a gait's phase intervals and expected phase coefficients",
        description="Draw the paper's Fig. 3 (polar phase intervals) and Fig. 4 (E[C_frc] and "
        "E[C_spd] of each foot over one cycle, hybrid phases shaded) for one gait preset.",
    )
    plot.add_argument("gait", help=f"gait preset: {', '.join(sorted(GAITS))}")
    plot.add_argument("-o", "--output", required=True, help="image file to write (e.g. walk.png)")
    plot.set_defaults(handler=_plot_gait)

    evaluate = commands.add_parser(
        "evaluate",
        help="measure how faithfully a trained agent performs its gait",
        description="Run episodes per commanded speed and print fall rate, speed error, "
        "per-foot contact agreement with the commanded schedule, duty factors and the "
        "left-right phase offset against their commanded values.",
    )
    evaluate.add_argument("agent", help="model .zip, or an rl-zoo run folder holding one")
    evaluate.add_argument("--env", help="env id (default: the agent file's name)")
    evaluate.add_argument("--gait", help="override the gait (CassieGait-v0 agents)")
    evaluate.add_argument(
        "--speeds",
        type=float,
        nargs="+",
        help="commanded vx values, m/s (default: the bar's, or 0.5 1.0 1.5)",
    )
    evaluate.add_argument(
        "--bar",
        help=f"check the gait-fidelity bar of this gait ({', '.join(BARS)}); exit status 1 if "
        "not met",
    )
    evaluate.add_argument("--episodes", type=int, default=5, help="episodes per speed (default: 5)")
    evaluate.add_argument(
        "--steps", type=int, default=400, help="steps per episode, 40 Hz (default: 400 = 10 s)"
    )
    evaluate.add_argument(
        "--no-randomization", action="store_true", help="evaluate on the nominal dynamics"
    )
    evaluate.add_argument("--seed", type=int, default=0, help="first episode's seed (default: 0)")
    evaluate.add_argument("--figure", help="write the Fig. 5 force profile to this image")
    evaluate.add_argument(
        "--gait-figure",
        help="write the gait's phase plot and expected coefficients (as plot-gait draws them) "
        "with the measured force profile beside them to this image",
    )
    evaluate.add_argument(
        "--contacts",
        type=_positive_int,
        metavar="N",
        help="also print each foot's commanded stance and measured contact, a character per "
        "step, over the last N whole cycles of each speed's first episode",
    )
    evaluate.add_argument("--json", action="store_true", help="print the rows as JSON")
    _add_env_kwargs(evaluate)
    evaluate.add_argument(
        "--mirror",
        action="store_true",
        help="also measure the policy's left-right asymmetry along each episode (mirror err)",
    )
    evaluate.set_defaults(handler=_evaluate)

    trans = commands.add_parser(
        "transitions",
        help="measure a multi-gait agent's gait transitions (5 x 5 table); exit 1 if the bar "
        "is not met",
        description="Episodes that switch the gait every 3 to 4 s, in random order over stand, "
        "walk, run, hop and gallop, each with a command inside its bar's speeds (randomization "
        "on). Prints, per (from, to), the contact agreement with the new gait from 1 s after the "
        "switch and the seconds until it reaches 0.85; the bar is no falls and a mean "
        "agreement >= 0.85.",
    )
    trans.add_argument("agent", help="model .zip, or an rl-zoo run folder holding one")
    trans.add_argument("--episodes", type=int, default=20, help="episodes (default: 20)")
    trans.add_argument(
        "--seconds", type=float, default=20.0, help="episode length, s (default: 20)"
    )
    trans.add_argument(
        "--switch-every",
        type=float,
        nargs=2,
        default=[3.0, 4.0],
        metavar=("LOW", "HIGH"),
        help="seconds between two switches, drawn in [LOW, HIGH] (default: 3 4)",
    )
    trans.add_argument("--seed", type=int, default=0, help="first episode's seed (default: 0)")
    trans.add_argument(
        "--only",
        type=_transition_pair,
        action="append",
        metavar="FROM:TO",
        help="measure this transition alone (repeatable, e.g. --only walk:stand --only "
        "run:stand): each episode is then one of them in turn, FROM for 3 to 4 s (--switch-every)"
        " and TO to the episode's end; use a shorter --seconds, e.g. 8",
    )
    trans.add_argument("--json", action="store_true", help="print the table as JSON")
    trans.add_argument(
        "--diagram", help="write the first episode's gait diagram (contacts under the schedule)"
    )
    _add_env_kwargs(trans)
    trans.set_defaults(handler=_transitions)

    robust = commands.add_parser(
        "robustness",
        help="measure how an agent holds up to pushes, terrain, friction, slopes and payload",
        description="Run each scenario's episodes (randomization on, deterministic actions, "
        "one forward command) and print per scenario the share of episodes without a fall "
        "with its 95%% interval, the mean |vx error| and contact agreement; for pushes also "
        "the largest impulse survived in every episode, per direction. Scenarios: "
        "sb3_gaits.robustness.SCENARIOS; a group name (push, terrain, ground, slope, payload) "
        "stands for its scenarios.",
    )
    robust.add_argument("agent", help="model .zip, or an rl-zoo run folder holding one")
    robust.add_argument("--env", help="env id (default: the agent file's name)")
    robust.add_argument("--gait", help="the gait to command (multi-gait agents)")
    robust.add_argument("--scenarios", nargs="+", help="scenario or group names (default: all)")
    robust.add_argument("--episodes", type=int, default=8, help="episodes per scenario")
    robust.add_argument(
        "--speed", type=float, help="commanded vx, m/s (default: from the gait's bar speeds)"
    )
    robust.add_argument("--seconds", type=float, default=8.0, help="episode length, s")
    robust.add_argument("--seed", type=int, default=0, help="first episode's seed")
    robust.add_argument("--figure", help="write survival against push size and per scenario")
    robust.add_argument("--json", action="store_true", help="print the rows as JSON")
    _add_env_kwargs(robust)
    robust.set_defaults(handler=_robustness)

    snap = commands.add_parser(
        "snapshot",
        help="copy a run's newest checkpoint, configs and learning curve into a folder",
        description="Copy the newest rl_model_<N>_steps.zip of an rl-zoo run folder with its "
        "VecNormalize statistics, args.yml and config.yml, and write learning_curve.csv, so "
        "that a long run can be committed and resumed with -i.",
    )
    snap.add_argument("run", help="rl-zoo run folder, e.g. logs/ppo_lstm/CassieWalk-v0_1")
    snap.add_argument("dest", help="folder to write (older checkpoints in it are replaced)")
    snap.add_argument("--tensorboard", help="TensorBoard folder of the run, for gait scalars")
    snap.add_argument(
        "--offset",
        type=int,
        default=0,
        help="samples trained before this run folder began (resumed runs)",
    )
    snap.set_defaults(handler=_snapshot)

    warm = commands.add_parser(
        "warm-start",
        help="prepare a checkpoint of one gait as the start of training another",
        description="Copy a single-gait checkpoint so that sb3_gaits.train --gait GAIT -i "
        "DEST/rl_model_0_steps.zip trains it on another gait: the VecNormalize means of the "
        "phase-ratio inputs are shifted so the new gait's ratios normalize as the old one's "
        "did (to multi: set to the env's gait draws), or, for a gait with another number of "
        "phases (walk to skip), the policy gets zero-weight inputs for the new ratios and acts "
        "as before; the sample count starts again at 0. See sb3_gaits.warm_start.",
    )
    warm.add_argument(
        "checkpoint",
        help="rl_model_<N>_steps.zip with its VecNormalize beside it, or a shipped agent",
    )
    warm.add_argument("dest", help="folder to write rl_model_0_steps.zip and its statistics to")
    warm.add_argument(
        "--gait", required=True, help="the gait to train next (e.g. hop), or multi (multi-gait)"
    )
    warm.add_argument("--from-env", help="env id of the checkpoint (default: its args.yml)")
    warm.set_defaults(handler=_warm_start)

    rescale = commands.add_parser(
        "rescale-targets",
        help="move a checkpoint to a wider (or narrower) PD target range",
        description="Copy a checkpoint so that, in an env built with the new target_scale, it "
        "commands the same targets as before wherever it did not saturate: the action head's "
        "target rows and their fixed log std are rescaled, the sample count is kept. Train on "
        'with -i DEST/<same name> and --env-kwargs target_scale:"(...)".',
    )
    rescale.add_argument(
        "checkpoint", help="rl_model_<N>_steps.zip with its VecNormalize beside it"
    )
    rescale.add_argument("dest", help="folder to write the rescaled checkpoint and statistics to")
    rescale.add_argument(
        "--target-scale",
        required=True,
        type=float,
        nargs=5,
        metavar=("HIP_ROLL", "HIP_YAW", "HIP_PITCH", "KNEE", "FOOT"),
        help="new target range of each leg's motors, rad (default env: 0.4 0.4 1 1 1)",
    )
    rescale.add_argument("--from-env", help="env id of the checkpoint (default: its args.yml)")
    rescale.set_defaults(handler=_rescale_targets)

    ship = commands.add_parser(
        "ship",
        help="evaluate a checkpoint against its gait's bar and add it to trained_agents/",
        description="Evaluate a checkpoint against the gait-fidelity bar (randomization on); "
        "if it meets it (or with --force), write it in rl-zoo's trained-agents layout and its "
        "evaluation table, Fig. 5, learning curve and a GIF under docs/agents/GAIT/. A "
        "multi-gait checkpoint with --gait multi: every gait's bar and the transitions, "
        "evidence under docs/agents/multi-gait/ (with the paper's Fig. 2 as a GIF and a gait "
        "diagram), and a single-gait agent for each gait whose bar it meets.",
    )
    ship.add_argument("checkpoint", help="rl_model_<N>_steps.zip with its VecNormalize beside it")
    ship.add_argument(
        "--gait",
        required=True,
        help="the gait a single-gait checkpoint was trained on (walk, hop, ...); for a "
        "multi-gait checkpoint multi (every gait and the transitions) or one gait of its "
        "family (walk, run, hop, gallop), written as that gait's agent",
    )
    ship.add_argument("--curve", help="learning_curve.csv (default: beside the checkpoint)")
    ship.add_argument("--episodes", type=int, default=5, help="evaluation episodes per speed")
    ship.add_argument("--steps", type=int, default=400, help="evaluation episode length")
    ship.add_argument("--force", action="store_true", help="ship even if the bar is not met")
    ship.add_argument(
        "--held-out-seeds",
        type=int,
        nargs="+",
        default=[],
        metavar="SEED",
        help="also meet the bar on the episodes seeded from each SEED (SEED, SEED + 1, ...; "
        "the bar's own are seeded from 0), e.g. 1000: a bar met on one set of seeds alone "
        "may be luck",
    )
    ship.add_argument(
        "--transition-episodes",
        type=int,
        default=20,
        help="transition episodes of --gait multi (default: 20, the bar's)",
    )
    ship.add_argument("--dest", help="trained-agents folder (default: trained_agents/)")
    ship.add_argument("--docs", help="evidence folder (default: docs/agents/)")
    ship.set_defaults(handler=_ship)

    sweep = commands.add_parser(
        "sweep",
        help="train one run per (gait, seed) as Ray tasks, evaluate each, in one folder",
        description="One sb3_gaits.train run per (gait, seed) as a Ray task (RAY_ADDRESS joins "
        "a cluster), each evaluated at the end; finished runs are skipped when the sweep is "
        "run again. Arguments after -- go to sb3_gaits.train.",
    )
    sweep.add_argument("--gaits", nargs="+", required=True, help="gait presets")
    sweep.add_argument("--seeds", nargs="+", type=int, default=[0], help="seeds")
    sweep.add_argument("-o", "--out", required=True, help="sweep folder")
    sweep.add_argument("-n", "--n-timesteps", type=int, required=True, help="samples per run")
    sweep.add_argument(
        "--speeds", type=float, nargs="+", default=[0.5, 1.0], help="evaluation speeds, m/s"
    )
    sweep.add_argument("--episodes", type=int, default=2, help="evaluation episodes per speed")
    sweep.add_argument("--steps", type=int, default=400, help="evaluation episode length")
    sweep.add_argument("--cpus-per-run", type=float, default=2.0, help="Ray CPUs per run")
    sweep.set_defaults(handler=_sweep)

    for name, module in PASS_THROUGH.items():
        commands.add_parser(
            name, help=f"rl-zoo3's {name.replace('-', '_')} ({module})", add_help=False
        )
    for command in commands.choices.values():
        command.formatter_class = _DefaultsFormatter
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in PASS_THROUGH:
        import importlib

        importlib.import_module(PASS_THROUGH[argv[0]]).main(argv[1:])
        return 0
    if argv and argv[0] == "sweep" and "--" in argv:
        cut = argv.index("--")
        args = build_parser().parse_args(argv[:cut])
        return args.handler(args, argv[cut + 1 :])
    args = build_parser().parse_args(argv)
    if args.handler is _sweep:
        return _sweep(args, [])
    return args.handler(args)
