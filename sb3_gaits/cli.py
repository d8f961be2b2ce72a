"""The ``sb3-gaits`` command (also ``python -m sb3_gaits``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from sb3_gaits.rewards.gait import GAITS, make_gait


def _plot_gait(args: argparse.Namespace) -> int:
    from sb3_gaits.plotting import save_gait_figure

    try:
        spec = make_gait(args.gait)
    except ValueError as err:
        print(f"sb3-gaits plot-gait: {err}", file=sys.stderr)
        return 2
    print(save_gait_figure(spec, args.output))
    return 0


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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.handler(args)
