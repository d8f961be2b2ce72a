"""``python -m sb3_gaits.train`` (also ``sb3-gaits train``): rl-zoo3's train for sb3-gaits.

All of rl-zoo3's flags work (``-n``, ``--env-kwargs``, ``--vec-env subproc``, ``-tb``, ``-i``,
``--seed``, ``-f``, ``--save-freq``, ...), plus ``--vec-env actor-workers`` (subprocess envs
that also step the actor during rollouts, :class:`sb3_gaits.actor_workers.ActorWorkerVecEnv`:
the fastest choice on one machine) and ``--vec-env ray`` (environments in Ray actors,
:class:`sb3_gaits.ray_vec_env.RayVecEnv`; ``--envs-per-actor N`` of them per actor; a cluster
is joined through ``RAY_ADDRESS``, else a local Ray starts; ``--ray-startup-timeout S``, 60 by
default, is how long the actors may take to start). Defaults filled in when not given:
``--algo ppo_lstm`` (our :class:`MirrorRecurrentPPO`), ``--conf-file zoo_configs/ppo_lstm.yml``,
``--gym-packages sb3_gaits``. Progress comes as plain lines from the conf file's
``TrainingProgressCallback`` (rl-zoo's ``--progress`` bar still works when asked for).
``--gait NAME`` is short for
``--env CassieName-v0``.

Example::

    python -m sb3_gaits.train --algo ppo_lstm --env CassieGait-v0 --env-kwargs gait:"'skip'"
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from sb3_gaits.zoo import (
    ALGO,
    CONF_FILE,
    command_argv,
    extract_vec_env_options,
    has_flag,
    option_value,
    run_zoo,
    use_vec_env,
    user_error,
    with_defaults,
)

#: Printed before rl-zoo's own help by ``--help``.
PACKAGE_HELP = """\
sb3-gaits train (python -m sb3_gaits.train): rl-zoo3's train with sb3-gaits' additions.

sb3-gaits options:
  --gait NAME              short for --env CassieName-v0 (walk, hop, run, gallop, stand, skip),
                           or multi for CassieMultiGait-v0
  --vec-env {dummy,subproc,actor-workers,ray}
                           actor-workers: env workers that also step the actor (the fastest on
                           one machine); ray: envs in Ray actors (RAY_ADDRESS joins a cluster)
  --envs-per-actor N       Ray only: envs per Ray actor (default: 1)
  --ray-startup-timeout S  Ray only: seconds the actors may take to start (default: 60)

Defaults this package changes:
  --algo ppo_lstm          MirrorRecurrentPPO (PD-gain LSTM policy, mirror loss)
  --conf-file FILE         the package's zoo_configs/ppo_lstm.yml (physics 520Hz)
  --gym-packages sb3_gaits
  progress                 plain lines at rollout ends with the real samples/s and an ETA
                           (the conf file's TrainingProgressCallback), instead of a bar
"""


def main(argv: Sequence[str] | None = None) -> None:
    argv = command_argv(argv, "sb3_gaits.train", PACKAGE_HELP)
    try:
        argv, vec_env, ray_kwargs = extract_vec_env_options(argv)
    except ValueError as err:  # a malformed Ray flag
        user_error("sb3_gaits.train", str(err))
    resume = option_value(argv, "-i", "--trained-agent")
    if resume is not None and not Path(resume).is_file():
        user_error("sb3_gaits.train", f"-i {resume}: no such checkpoint file")
    if not CONF_FILE.is_file() and not has_flag(argv, "-conf", "--conf-file"):
        # Package data: missing only from a broken install.
        raise SystemExit(
            f"sb3_gaits.train: the default conf file {CONF_FILE} is missing (reinstall "
            "sb3-gaits, or pass --conf-file)"
        )
    use_vec_env(vec_env, ray_kwargs)
    argv = with_defaults(
        argv,
        [
            (("--algo",), ["--algo", ALGO]),
            (("-conf", "--conf-file"), ["--conf-file", str(CONF_FILE)]),
            (("--gym-packages",), ["--gym-packages", "sb3_gaits"]),
        ],
    )
    run_zoo("train", argv, "sb3_gaits.train")


if __name__ == "__main__":
    main()
