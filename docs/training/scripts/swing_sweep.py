"""How well does a multi-gait policy keep a two-beat gait's schedule at each swing it is given?

Runs the bar's evaluation (``sb3_gaits.evaluation.evaluate_agent``: deterministic,
randomization on, each episode from rest) in ``CassieMultiGait-v0`` (or ``--env``) under a
two-beat gait fixed for the whole episode, once per swing ratio and cycle period asked for,
and prints each foot's contact agreement, duty and contact in the first / second half of
its commanded swings (a late lift-off / an early landing), the share of cycles with a
flight phase, and the mean speed and its error. With ``--profile`` it also prints, per foot,
each eighth of the commanded swing: the share of steps in contact, and the median force of
those steps (N), pooled over the whole swings of all episodes.

The default gait is the hop (both feet at offset 0) in place, on 20 episodes from seed 100:
five episodes swing by about 0.04 in agreement, too much to tell two checkpoints apart.

Run: ``MENAGERIE_ROOT=../shared/menagerie python docs/training/scripts/swing_sweep.py
MULTI_CHECKPOINT --swings 0.4 0.5 0.6 0.7 [--periods 0.6] [--offset 0] [--speeds 0] [--profile]``
"""

from __future__ import annotations

import argparse

import numpy as np

import sb3_gaits  # noqa: F401  (registers the envs)
from sb3_gaits.evaluation import evaluate_agent
from sb3_gaits.fidelity import whole_swings
from sb3_gaits.rewards.gait import two_beat_gait

EIGHTHS = 8
FEET = ("left", "right")


def print_profile(records) -> None:
    """Per foot and eighth of the commanded swing: contact share, median force in contact."""
    for foot, name in enumerate(FEET):
        in_contact, force_in_contact = [[] for _ in range(EIGHTHS)], [[] for _ in range(EIGHTHS)]
        for record in records:
            contact = np.asarray(record.contact, dtype=bool)[:, foot]
            force = np.asarray(record.foot_force)[:, foot]
            steps, within, length = whole_swings(np.asarray(record.expected_stance)[:, foot])
            eighth = np.minimum((within + 0.5) / length * EIGHTHS, EIGHTHS - 1).astype(int)
            for k in range(EIGHTHS):
                chosen = steps[eighth == k]
                in_contact[k] += contact[chosen].tolist()
                force_in_contact[k] += force[chosen][contact[chosen]].tolist()
        share = " ".join(f"{np.mean(c):5.2f}" if c else "    -" for c in in_contact)
        median = " ".join(f"{np.median(f):5.0f}" if f else "    -" for f in force_in_contact)
        print(f"    {name:5s} in contact per eighth of swing  {share}")
        print(f"    {name:5s} median force in contact, N      {median}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", help="model .zip (its statistics beside it)")
    parser.add_argument(
        "--env",
        default="CassieMultiGait-v0",
        help="env to run it in (a single-gait agent's own, e.g. CassieHop-v0, also takes the gait)",
    )
    parser.add_argument("--swings", type=float, nargs="+", default=[0.5], help="swing ratios")
    parser.add_argument("--periods", type=float, nargs="+", default=[0.6], help="cycle periods, s")
    parser.add_argument(
        "--offset", type=float, default=0.0, help="the right foot's offset (0: hop, 0.5: walk/run)"
    )
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.0], help="vx, m/s")
    parser.add_argument("--episodes", type=int, default=20, help="episodes per point")
    parser.add_argument("--seed", type=int, default=100, help="first episode's seed")
    parser.add_argument("--profile", action="store_true", help="also print the swing eighths")
    args = parser.parse_args()

    for period in args.periods:
        for swing in args.swings:
            gait = two_beat_gait(swing, 0.0, args.offset, period=period, name="two_beat")
            result = evaluate_agent(
                args.checkpoint,
                env_id=args.env,
                gait=gait,
                speeds=args.speeds,
                episodes=args.episodes,
                seed=args.seed,
            )
            for row, vx in zip(result.rows, args.speeds, strict=True):
                print(
                    f"swing {swing:g}, period {period:g} s, vx {vx:g} m/s "
                    f"({row['forward_speed']:.2f} m/s, error {row['vx_error']:.3f}): agreement "
                    f"{row['contact_agreement_left']:.3f} / {row['contact_agreement_right']:.3f}, "
                    f"duty {row['duty_factor_left']:.3f} / {row['duty_factor_right']:.3f} "
                    f"(commanded {row['commanded_duty']:.2f}), contact in the swing's first half "
                    f"{row['swing_contact_first_half_left']:.2f} / "
                    f"{row['swing_contact_first_half_right']:.2f}, second half "
                    f"{row['swing_contact_second_half_left']:.2f} / "
                    f"{row['swing_contact_second_half_right']:.2f}, a flight in "
                    f"{row['flight_share']:.0%} of cycles",
                    flush=True,
                )
                if args.profile:
                    print_profile(result.records[vx])


if __name__ == "__main__":
    main()
