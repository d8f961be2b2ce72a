"""``python -m sb3_gaits.enjoy`` (also ``sb3-gaits enjoy``): rl-zoo3's enjoy for sb3-gaits.

Defaults when not given: ``--algo ppo_lstm``, ``--gym-packages sb3_gaits``, ``-f`` the shipped
``trained_agents/`` folder. ``--gait walk`` is short for ``--env CassieWalk-v0``. Stock
``python -m rl_zoo3.enjoy --algo ppo_lstm --gym-packages sb3_gaits -f trained_agents`` loads
the same agents.
"""

from __future__ import annotations

from collections.abc import Sequence

from sb3_gaits.zoo import (
    ALGO,
    TRAINED_AGENTS,
    command_argv,
    require_trained_agent,
    run_zoo,
    with_defaults,
    with_replay_env_kwargs,
)

#: Printed before rl-zoo's own help by ``--help``.
PACKAGE_HELP = """\
sb3-gaits enjoy (python -m sb3_gaits.enjoy): rl-zoo3's enjoy with sb3-gaits' additions.

sb3-gaits options:
  --gait NAME              short for --env CassieName-v0 (walk, hop, ...), or multi

Defaults this package changes:
  --algo ppo_lstm
  --gym-packages sb3_gaits
  -f FOLDER                the shipped trained_agents/ folder
"""


def main(argv: Sequence[str] | None = None) -> None:
    argv = command_argv(argv, "sb3_gaits.enjoy", PACKAGE_HELP)
    argv = with_defaults(
        argv,
        [
            (("--algo",), ["--algo", ALGO]),
            (("--gym-packages",), ["--gym-packages", "sb3_gaits"]),
            (("-f", "--folder"), ["-f", str(TRAINED_AGENTS)]),
        ],
    )
    require_trained_agent(argv, "sb3_gaits.enjoy")
    argv = with_replay_env_kwargs(argv)
    run_zoo("enjoy", argv, "sb3_gaits.enjoy")


if __name__ == "__main__":
    main()
