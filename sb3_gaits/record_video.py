"""``python -m sb3_gaits.record_video`` (also ``sb3-gaits record-video``): rl-zoo3's
record_video, which has no ``--gym-packages`` of its own, with the sb3-gaits envs registered.

Defaults when not given: ``--algo ppo_lstm``, ``-f`` the shipped ``trained_agents/`` folder,
``-o videos`` (in the current folder, not inside the agent's).
``--gait walk`` is short for ``--env CassieWalk-v0``. Renders headless (``MUJOCO_GL=egl``).
"""

from __future__ import annotations

import os

# Before anything imports mujoco (``import sb3_gaits`` does not): mujoco reads it on import.
os.environ.setdefault("MUJOCO_GL", "egl")

from collections.abc import Sequence  # noqa: E402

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
sb3-gaits record-video (python -m sb3_gaits.record_video): rl-zoo3's record_video with
sb3-gaits' additions. Renders headless (MUJOCO_GL=egl).

sb3-gaits options:
  --gait NAME              short for --env CassieName-v0 (walk, hop, ...), or multi

Defaults this package changes:
  --algo ppo_lstm
  -f FOLDER                the shipped trained_agents/ folder
  -o FOLDER                videos (in the current folder; rl-zoo's is the agent's own)
"""


def main(argv: Sequence[str] | None = None) -> None:
    argv = command_argv(argv, "sb3_gaits.record_video", PACKAGE_HELP)
    argv = with_defaults(
        argv,
        [
            (("--algo",), ["--algo", ALGO]),
            (("-f", "--folder"), ["-f", str(TRAINED_AGENTS)]),
            # rl-zoo's default writes into the agent's folder, the shipped ones among them.
            (("-o", "--output-folder"), ["-o", "videos"]),
        ],
    )
    require_trained_agent(argv, "sb3_gaits.record_video")
    argv = with_replay_env_kwargs(argv)
    run_zoo("record_video", argv, "sb3_gaits.record_video")


if __name__ == "__main__":
    main()
