"""``python -m sb3_gaits.train`` (also ``sb3-gaits train``): rl-zoo3's train for sb3-gaits.

All of rl-zoo3's flags work (``-n``, ``--env-kwargs``, ``--vec-env subproc``, ``-tb``, ``-i``,
``--seed``, ``-f``, ``--save-freq``, ...). Defaults filled in when not given: ``--algo ppo_lstm``
(our :class:`MirrorRecurrentPPO`), ``--conf-file zoo_configs/ppo_lstm.yml``, ``--gym-packages
sb3_gaits`` and the progress bar. ``--gait NAME`` is short for ``--env CassieName-v0``.

Example::

    python -m sb3_gaits.train --algo ppo_lstm --env CassieGait-v0 --env-kwargs gait:"'skip'"
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from sb3_gaits.zoo import ALGO, CONF_FILE, expand_gait_option, run_zoo, with_defaults


def main(argv: Sequence[str] | None = None) -> None:
    argv = expand_gait_option(sys.argv[1:] if argv is None else argv)
    argv = with_defaults(
        argv,
        [
            (("--algo",), ["--algo", ALGO]),
            (("-conf", "--conf-file"), ["--conf-file", str(CONF_FILE)]),
            (("--gym-packages",), ["--gym-packages", "sb3_gaits"]),
            (("-P", "--progress"), ["--progress"]),
        ],
    )
    run_zoo("train", argv, "sb3_gaits.train")


if __name__ == "__main__":
    main()
