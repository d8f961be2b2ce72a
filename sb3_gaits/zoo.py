"""Glue to rl-zoo3: our algorithm under the ``ppo_lstm`` name, our conf file and plugin.

rl-zoo3 reads its options from ``sys.argv``; each entry point here fills in the defaults a
sb3-gaits user wants (any of which the user may override on the command line) and then runs
rl-zoo3's own ``train``, ``enjoy`` or ``record_video`` unchanged.
"""

from __future__ import annotations

import importlib.resources
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from sb3_gaits.run_folder import (
    ALGO,
    TRAINED_AGENTS,
    checkpoint_sample_count,
    checkpoint_stats_path,
)

REPO_ROOT = Path(__file__).resolve().parents[1]
#: The package's zoo configs (package data, so that a plain ``pip install .`` can train; the
#: source checkout's top-level ``zoo_configs`` links to them).
ZOO_CONFIGS = Path(str(importlib.resources.files("sb3_gaits") / "zoo_configs"))
CONF_FILE = ZOO_CONFIGS / f"{ALGO}.yml"


def load_model(path: str | Path, what: str = "checkpoint"):
    """The ``MirrorRecurrentPPO`` saved in ``path`` (on the CPU), or ``ValueError`` saying why
    not; ``what`` names the file in the message (``"agent"``, ``"checkpoint"``)."""
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    try:
        return MirrorRecurrentPPO.load(path, device="cpu")
    except Exception as err:  # a truncated or foreign file fails in many different ways
        raise ValueError(f"cannot load {what} {path}: {type(err).__name__}: {err}") from err


class _ContinuingSampleCount:
    """A model whose ``learn`` carries its sample count on (``reset_num_timesteps=False``), as
    rl-zoo's ``ExperimentManager.learn`` calls it; everything else is the model's."""

    def __init__(self, model):
        self._model = model

    def learn(self, total_timesteps: int, **kwargs):
        return self._model.learn(total_timesteps, reset_num_timesteps=False, **kwargs)

    def __getattr__(self, name: str):
        return getattr(self._model, name)


def _experiment_manager_class():
    import gymnasium as gym
    from rl_zoo3.exp_manager import ExperimentManager
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize

    from sb3_gaits.ray_vec_env import RayVecEnv  # imports without Ray; Ray loads on use
    from sb3_gaits.schedule import RebuildableEnv, ScheduleCallback, read_schedule

    class GaitExperimentManager(ExperimentManager):
        """rl-zoo's experiment manager with resumable checkpoints: every checkpoint saves the
        VecNormalize statistics beside it, and ``-i rl_model_<N>_steps.zip`` loads them back
        (stock rl-zoo would look only for the statistics written at the end of a run)."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            #: whether the model was loaded from ``-i`` (its sample count then carries on).
            self.resumed = False
            if self.default_vec_env_cls is not None:  # see use_vec_env
                self.vec_env_kwargs = dict(self.extra_vec_env_kwargs)

        def read_hyperparameters(self):
            # Stock rl-zoo replaces a config's env_kwargs with --env-kwargs as a whole (and
            # leaves the eval env without the config's); here --env-kwargs adds to them, so
            # `--env-kwargs gait:"'skip'"` keeps the config's reward settings.
            cli_kwargs, self.env_kwargs = self.env_kwargs, {}
            try:
                hyperparams, saved = super().read_hyperparameters()
            finally:
                self.env_kwargs = cli_kwargs
            if "env_kwargs" in hyperparams:
                merged = {**hyperparams["env_kwargs"], **cli_kwargs}
                hyperparams["env_kwargs"] = saved["env_kwargs"] = merged
                if self._eval_env_kwargs_args is None:
                    self.eval_env_kwargs = merged
            # The schedule stays in the saved config.yml; the algorithm does not take it.
            self.schedule = read_schedule(hyperparams)
            if self.schedule is not None:
                env_id = self.env_name.gym_id
                self.schedule_base_env_kwargs = dict(hyperparams.get("env_kwargs", cli_kwargs))
                self.schedule.check_env_kwargs(
                    self.schedule_base_env_kwargs,
                    lambda kwargs: gym.make(env_id, **kwargs).close(),
                )
                # Build the envs as the stage in force where training starts wants them.
                start = checkpoint_sample_count(self.trained_agent or "") or 0
                at_start = self.schedule.values_at(start, self.schedule_base_env_kwargs, {})[0]
                hyperparams["env_kwargs"] = at_start
                if self._eval_env_kwargs_args is None:
                    self.eval_env_kwargs = at_start
            return hyperparams, saved

        def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False):
            if getattr(self, "schedule", None) is None:
                return self._create_envs(n_envs, eval_env, no_log)
            # A schedule rebuilds the envs under their Monitor (RebuildableEnv right above it).
            user_wrapper = self.env_wrapper

            def wrap(env):
                env = RebuildableEnv(env)
                return user_wrapper(env) if user_wrapper is not None else env

            self.env_wrapper = wrap
            try:
                return self._create_envs(n_envs, eval_env, no_log)
            finally:
                self.env_wrapper = user_wrapper

        def _create_envs(self, n_envs: int, eval_env: bool, no_log: bool):
            # The eval env steps only between rollouts: on Ray it would hold an actor's CPU
            # for nothing, and on a small machine keep the training actors from being placed
            # (the cause of the old `--vec-env ray` hang). It runs in this process instead.
            if not eval_env or not issubclass(self.vec_env_class, RayVecEnv):
                return super().create_envs(n_envs, eval_env, no_log)
            saved = self.vec_env_class, self.vec_env_kwargs
            self.vec_env_class, self.vec_env_kwargs = DummyVecEnv, {}
            try:
                return super().create_envs(n_envs, eval_env, no_log)
            finally:
                self.vec_env_class, self.vec_env_kwargs = saved

        def create_callbacks(self) -> None:
            super().create_callbacks()
            for callback in self.callbacks:
                if isinstance(callback, CheckpointCallback):
                    callback.save_vecnormalize = True
            if getattr(self, "schedule", None) is not None:
                eval_envs = [c.eval_env for c in self.callbacks if isinstance(c, EvalCallback)]
                self.callbacks.append(
                    ScheduleCallback(
                        self.schedule,
                        self.schedule_base_env_kwargs,
                        eval_envs,
                        built_with=self.env_kwargs,
                        seed=self.seed or 0,
                    )
                )

        def _load_pretrained_agent(self, hyperparams, env):
            try:
                model = super()._load_pretrained_agent(hyperparams, env)
            except Exception as err:  # truncated or foreign files fail in many ways
                raise ValueError(
                    f"cannot resume from {self.trained_agent}: {type(err).__name__}: {err}"
                ) from err
            self.resumed = True
            return model

        def learn(self, model) -> None:
            # Resuming continues the sample count (checkpoint names, TensorBoard curves and
            # schedules carry on); -n is still the number of further samples.
            super().learn(_ContinuingSampleCount(model) if self.resumed else model)

        def _maybe_normalize(self, env: VecEnv, eval_env: bool) -> VecEnv:
            stats = checkpoint_stats_path(self.trained_agent) if self.trained_agent else None
            if stats is None or not stats.is_file():
                return super()._maybe_normalize(env, eval_env)
            print(f"Loading VecNormalize stats of the checkpoint: {stats}")
            env = VecNormalize.load(str(stats), env)
            if eval_env:
                env.training = False
                env.norm_reward = False
            return env

    return GaitExperimentManager


#: ``--vec-env`` values rl-zoo3 does not know, and the VecEnv each one builds.
EXTRA_VEC_ENVS = {
    "ray": "sb3_gaits.ray_vec_env.RayVecEnv",
    "actor-workers": "sb3_gaits.actor_workers.ActorWorkerVecEnv",
}


#: Ray-only flags of ``sb3_gaits.train``: flag -> (RayVecEnv keyword, type, what it takes).
RAY_FLAGS = {
    "--envs-per-actor": ("envs_per_actor", int, "a whole number"),
    "--ray-startup-timeout": ("startup_timeout_s", float, "a number of seconds"),
}


def extract_vec_env_options(argv: Sequence[str]) -> tuple[list[str], str | None, dict]:
    """Take ``--vec-env ray|actor-workers`` and the Ray flags (:data:`RAY_FLAGS`) out of
    ``argv`` (rl-zoo3 knows none of them); return the rest, the VecEnv asked for (None:
    rl-zoo's own ``dummy``/``subproc``, left in the rest) and the ``RayVecEnv`` keywords."""
    argv, rest, vec_env, ray_kwargs = list(argv), [], None, {}
    flags = ("--vec-env", *RAY_FLAGS)
    i = 0
    while i < len(argv):
        word = argv[i]
        if word in flags and i + 1 < len(argv):
            key, value, i = word, argv[i + 1], i + 2
        elif word.split("=", 1)[0] in flags and "=" in word:
            key, value = word.split("=", 1)
            i += 1
        else:
            rest.append(word)
            i += 1
            continue
        if key in RAY_FLAGS:
            name, kind, what = RAY_FLAGS[key]
            try:
                ray_kwargs[name] = kind(value)
            except ValueError:
                raise ValueError(f"{key} takes {what}, got {value!r}") from None
        elif value in EXTRA_VEC_ENVS:
            vec_env = value
        else:
            rest += [key, value]
    return rest, vec_env, ray_kwargs


def use_vec_env(vec_env: str | None, ray_kwargs: dict | None = None) -> None:
    """Make rl-zoo's experiments in this process build their envs as ``vec_env`` (a key of
    :data:`EXTRA_VEC_ENVS`; Ray with the ``RayVecEnv`` keywords ``ray_kwargs``), or (None)
    as rl-zoo's ``--vec-env`` says."""
    import importlib

    import rl_zoo3.exp_manager

    install_algorithm()
    manager = rl_zoo3.exp_manager.ExperimentManager
    if vec_env is None:
        manager.default_vec_env_cls = None
        manager.extra_vec_env_kwargs = {}
        return
    if vec_env not in EXTRA_VEC_ENVS:
        raise ValueError(f"unknown --vec-env {vec_env!r}; choose from {sorted(EXTRA_VEC_ENVS)}")
    module, name = EXTRA_VEC_ENVS[vec_env].rsplit(".", 1)
    manager.default_vec_env_cls = getattr(importlib.import_module(module), name)
    manager.extra_vec_env_kwargs = dict(ray_kwargs or {}) if vec_env == "ray" else {}


def install_algorithm() -> None:
    """Make ``--algo ppo_lstm`` mean :class:`MirrorRecurrentPPO` in this process, with
    resumable checkpoints (see ``GaitExperimentManager``)."""
    import rl_zoo3
    import rl_zoo3.exp_manager
    import rl_zoo3.utils

    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    rl_zoo3.utils.ALGOS[ALGO] = MirrorRecurrentPPO
    rl_zoo3.ALGOS[ALGO] = MirrorRecurrentPPO
    if not getattr(rl_zoo3.exp_manager.ExperimentManager, "sb3_gaits", False):
        manager = _experiment_manager_class()
        manager.sb3_gaits = True
        rl_zoo3.exp_manager.ExperimentManager = manager


def has_flag(argv: Sequence[str], *flags: str) -> bool:
    """Whether any of ``flags`` is given, as ``--flag value`` or ``--flag=value``."""
    return any(a in flags or a.split("=", 1)[0] in flags for a in argv)


def with_defaults(argv: Sequence[str], defaults: Sequence[tuple[tuple[str, ...], list[str]]]):
    """Append each default ``(flags, words)`` whose flags the user did not give."""
    argv = list(argv)
    for flags, words in defaults:
        if not has_flag(argv, *flags):
            argv += words
    return argv


#: ``--gait`` value of the multi-gait env.
MULTI_GAIT = "multi"


def gait_env_id(gait: str) -> str:
    """The env id of a ``--gait`` value: a preset's own (``walk`` -> ``CassieWalk-v0``), or
    ``CassieMultiGait-v0`` for ``multi``."""
    from sb3_gaits.rewards import GAITS

    if gait == MULTI_GAIT:
        return "CassieMultiGait-v0"
    if gait not in GAITS:
        raise ValueError(
            f"unknown gait {gait!r}; valid gaits are {', '.join(sorted(GAITS))}, or "
            f"{MULTI_GAIT} for the multi-gait env"
        )
    return f"Cassie{gait.capitalize()}-v0"


def print_package_help(argv: Sequence[str], text: str) -> None:
    """With ``-h``/``--help`` in ``argv``, print this package's flags and changed defaults
    (``text``) before rl-zoo prints its own help."""
    if "-h" in argv or "--help" in argv:
        print(text.rstrip() + "\n\nrl-zoo3's own options follow.\n", flush=True)


def user_error(prog: str, message: str) -> NoReturn:
    """End a command on a user's mistake: one line on stderr, exit status 2, no traceback."""
    print(f"{prog}: {message}", file=sys.stderr)
    raise SystemExit(2)


def option_value(argv: Sequence[str], *flags: str) -> str | None:
    """The value given to any of ``flags`` (``--flag value`` or ``--flag=value``), or None."""
    for i, word in enumerate(argv):
        if word in flags and i + 1 < len(argv):
            return argv[i + 1]
        if "=" in word and word.split("=", 1)[0] in flags:
            return word.split("=", 1)[1]
    return None


def require_known_env(argv: Sequence[str], prog: str) -> None:
    """Stop with a sentence when ``--env`` names no registered env, listing the package's."""
    import gymnasium as gym

    from sb3_gaits.registration import ENV_IDS, register_envs

    register_envs()
    env_id = option_value(argv, "--env")
    if env_id is not None and env_id not in gym.registry:
        user_error(prog, f"unknown env {env_id!r}; the sb3-gaits envs are {', '.join(ENV_IDS)}")


def require_trained_agent(argv: Sequence[str], prog: str) -> None:
    """Stop with a sentence (not rl-zoo's traceback) when the agents folder of ``argv`` has no
    run of its env: say which agents ship and how to train the one asked for."""
    env_id, folder = option_value(argv, "--env"), option_value(argv, "-f", "--folder")
    algo = option_value(argv, "--algo") or ALGO
    if env_id is None or folder is None:
        return  # rl-zoo's own defaults and messages apply
    if any(p.is_dir() for p in (Path(folder) / algo).glob(f"{env_id}_[0-9]*")):
        return
    shipped = sorted(p.name.rsplit("_", 1)[0] for p in (TRAINED_AGENTS / ALGO).glob("*_[0-9]*"))
    gait = env_id.removeprefix("Cassie").removesuffix("-v0").lower()
    how = "--gait multi" if env_id == "CassieMultiGait-v0" else f"--gait {gait}"
    user_error(
        prog,
        f"no trained {algo} agent for {env_id} in {folder}; the agents that ship are "
        f"{', '.join(shipped) or 'none'}; train one with: python -m sb3_gaits.train {how}",
    )


def with_replay_env_kwargs(argv: Sequence[str]) -> list[str]:
    """``argv`` of rl-zoo's enjoy or record_video, with the env kwargs the model it will load
    was trained under put first in ``--env-kwargs`` (the user's own, after them, win).

    rl-zoo builds that env from ``args.yml``'s ``env_kwargs`` alone, which misses the zoo
    config's and a schedule's; :func:`sb3_gaits.evaluation.replay_env_kwargs` has them all, at
    the model's sample count, from rest. Left unchanged when the model is not found (rl-zoo
    then says so)."""
    from huggingface_sb3 import EnvironmentName
    from rl_zoo3.utils import get_model_path

    from sb3_gaits.evaluation import replay_env_kwargs

    argv = list(argv)
    env_id, folder = option_value(argv, "--env"), option_value(argv, "-f", "--folder")
    if env_id is None or folder is None:
        return argv
    checkpoint = option_value(argv, "--load-checkpoint")
    try:
        exp_id = int(option_value(argv, "--exp-id") or 0)
        _, model_path, _ = get_model_path(
            exp_id,
            folder,
            option_value(argv, "--algo") or ALGO,
            EnvironmentName(env_id),
            load_best=has_flag(argv, "--load-best"),
            load_checkpoint=checkpoint,
            load_last_checkpoint=has_flag(argv, "--load-last-checkpoint"),
        )
    except (AssertionError, ValueError):
        return argv
    pairs = [f"{k}:{v!r}" for k, v in replay_env_kwargs(Path(model_path), env_id).items()]
    if "--env-kwargs" in argv:
        at = argv.index("--env-kwargs") + 1
        return [*argv[:at], *pairs, *argv[at:]]
    return [*argv, "--env-kwargs", *pairs] if pairs else argv


def command_argv(argv: Sequence[str] | None, prog: str, package_help: str) -> list[str]:
    """The first steps of every wrapped rl-zoo command: ``argv`` (default ``sys.argv[1:]``)
    with ``--help`` answered by ``package_help`` first, ``--gait`` expanded and ``--env``
    checked; a mistake ends the command with one line (:func:`user_error`)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    print_package_help(argv, package_help)
    try:
        argv = expand_gait_option(argv)
    except ValueError as err:
        user_error(prog, str(err))
    require_known_env(argv, prog)
    return argv


def expand_gait_option(argv: Sequence[str]) -> list[str]:
    """Turn ``--gait NAME`` into ``--env CassieName-v0`` (one trained-agent folder per gait)."""
    argv = list(argv)
    for i, word in enumerate(argv):
        if word == "--gait" and i + 1 < len(argv):
            return [*argv[:i], "--env", gait_env_id(argv[i + 1]), *argv[i + 2 :]]
        if word.startswith("--gait="):
            return [*argv[:i], "--env", gait_env_id(word.split("=", 1)[1]), *argv[i + 1 :]]
    return argv


def run_zoo(module: str, argv: Sequence[str], prog: str) -> None:
    """Run rl-zoo3's script ``module`` (``train``, ``enjoy``, ``record_video``) with ``argv``,
    as ``python -m rl_zoo3.<module>`` would (record_video has no function to call)."""
    import runpy

    import sb3_gaits  # noqa: F401  (registers the envs in this process)
    from sb3_gaits.schedule import ScheduleError

    install_algorithm()
    saved = sys.argv
    sys.argv = [prog, *argv]
    try:
        runpy.run_module(f"rl_zoo3.{module}", run_name="__main__", alter_sys=False)
    except TypeError as err:
        # A keyword the env or the algorithm does not take (--env-kwargs, --hyperparams) is
        # the user's mistake, not a bug: say it in one line.
        if "unexpected keyword argument" not in str(err):
            raise
        user_error(prog, f"{err} (check --env-kwargs and --hyperparams)")
    except ScheduleError as err:  # found before training started: nothing was written
        user_error(prog, str(err))
    finally:
        sys.argv = saved
