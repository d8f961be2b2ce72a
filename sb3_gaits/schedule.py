"""Training recipes as data: the ``schedule:`` key of a zoo yml entry.

A schedule is a list of stages. Each stage holds from a sample count on and sets env keyword
arguments and hyperparameters on top of the config's own and of every earlier stage's::

    CassieWalk-v0:
      <<: *paper
      schedule:
        - from: 0
          why: the paper's learning rate for a new task
          hyperparams: {learning_rate: 1.0e-4}
        - from: 20_000_000
          until: 30_000_000
          why: ask for speed more strictly once the gait is there
          env_kwargs: {speed_error_scale: 1.25}

Keys of a stage: ``from`` (the sample count it starts at; strictly increasing), ``until``
(optional: its numbers ramp linearly from the values in force before the stage, at ``from``,
to its own, at ``until``, each of which the config or an earlier stage must set; other values
switch at ``from``), ``why`` (a sentence, for readers),
``env_kwargs`` and ``hyperparams`` (:data:`HYPERPARAMETERS`).

A nested mapping merges key by key into the one in force: after ``weights: {cmd: 1.0,
bipedal: 1.5}``, a stage with ``weights: {cmd: 3.0}`` keeps ``bipedal: 1.5``, and one with
``multi_gait_kwargs: {family_weights: {walk: {cmd: 4.5}}}`` keeps every other multi-gait
keyword and family. A list or any other value replaces the one before whole. A key once set
keeps its value until a stage sets it again (to return to a default, set the default).

A stage applies at the first rollout that starts at or after ``from`` samples (that rollout
and its update run with it). Changed env kwargs rebuild every env in place, under its
``Monitor``, with the new keywords, in the training process, the env workers or the Ray
actors alike (:class:`RebuildableEnv`); the episodes in progress end there (their last
rollout's values were already bootstrapped from the state they were in) and new ones start.
A resumed run (``-i CHECKPOINT``) starts with the stage in force at the checkpoint's sample
count. The whole schedule is saved in the run's ``config.yml``; evaluation and ``enjoy`` run
an agent with the env kwargs in force at its sample count (the final stage's for a finished
run).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.utils import FloatSchedule
from stable_baselines3.common.vec_env import VecEnv

#: Hyperparameters a stage may set, with the check each value must pass.
HYPERPARAMETERS: dict[str, tuple[str, Callable[[Any], bool]]] = {
    "learning_rate": ("a number > 0", lambda v: _number(v) and v > 0),
    "clip_range": ("a number > 0", lambda v: _number(v) and v > 0),
    "target_kl": ("a number > 0 or null", lambda v: v is None or (_number(v) and v > 0)),
    "mirror_coef": ("a number >= 0", lambda v: _number(v) and v >= 0),
    "ent_coef": ("a number >= 0", lambda v: _number(v) and v >= 0),
    "vf_coef": ("a number >= 0", lambda v: _number(v) and v >= 0),
    "max_grad_norm": ("a number > 0", lambda v: _number(v) and v > 0),
    "n_epochs": ("a whole number >= 1", lambda v: isinstance(v, int) and v >= 1),
}
STAGE_KEYS = ("from", "until", "why", "env_kwargs", "hyperparams")


class ScheduleError(ValueError):
    """A schedule that cannot run, found before training starts."""


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _ramps(value: Any) -> bool:
    """Whether a stage's ``value`` ramps under ``until`` (a float; ints, like counts, switch)."""
    return _number(value) and not isinstance(value, int)


@dataclass(frozen=True)
class Stage:
    """One stage of a :class:`Schedule` (see the module docstring for the yml keys)."""

    start: int
    until: int | None = None
    why: str = ""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    hyperparams: dict[str, Any] = field(default_factory=dict)

    def label(self, index: int) -> str:
        return f"schedule stage {index} (from {self.start:,})"


@dataclass(frozen=True)
class Schedule:
    """The stages of a training run, in order of their sample counts."""

    stages: tuple[Stage, ...]

    @classmethod
    def from_config(cls, raw: Any) -> Schedule:
        """A schedule from the yml's list of stages; ``ValueError`` naming the stage and the
        key for anything wrong in it."""
        if not isinstance(raw, list | tuple):
            raise ScheduleError(f"schedule must be a list of stages, got {type(raw).__name__}")
        stages: list[Stage] = []
        for index, entry in enumerate(raw):
            where = f"schedule stage {index}"
            if not isinstance(entry, dict):
                raise ScheduleError(
                    f"{where}: a stage is a mapping with keys {', '.join(STAGE_KEYS)}"
                )
            unknown = sorted(set(entry) - set(STAGE_KEYS))
            if unknown:
                raise ScheduleError(
                    f"{where}: unknown key {unknown[0]!r}; valid keys are {', '.join(STAGE_KEYS)}"
                )
            start = entry.get("from")
            if not isinstance(start, int) or isinstance(start, bool) or start < 0:
                raise ScheduleError(f"{where}: 'from' must be a sample count >= 0, got {start!r}")
            where = f"{where} (from {start:,})"
            if stages and start <= stages[-1].start:
                raise ScheduleError(
                    f"{where}: sample counts must increase, but the stage before starts at "
                    f"{stages[-1].start:,}"
                )
            until = entry.get("until")
            if until is not None and (not isinstance(until, int) or until <= start):
                raise ScheduleError(
                    f"{where}: 'until' must be a sample count > {start:,}, got {until!r}"
                )
            if stages and stages[-1].until is not None and start < stages[-1].until:
                raise ScheduleError(
                    f"{where}: starts inside the ramp of the stage before (until "
                    f"{stages[-1].until:,})"
                )
            env_kwargs, hyperparams = entry.get("env_kwargs") or {}, entry.get("hyperparams") or {}
            for name, value in (("env_kwargs", env_kwargs), ("hyperparams", hyperparams)):
                if not isinstance(value, dict):
                    raise ScheduleError(f"{where}: {name} must be a mapping, got {value!r}")
            for key, value in hyperparams.items():
                if key not in HYPERPARAMETERS:
                    raise ScheduleError(
                        f"{where}: unknown hyperparameter {key!r}; a schedule sets "
                        f"{', '.join(HYPERPARAMETERS)}"
                    )
                what, valid = HYPERPARAMETERS[key]
                if not valid(value):
                    hint = (
                        " (YAML reads 1e-4 as a string: write 1.0e-4)"
                        if isinstance(value, str)
                        else ""
                    )
                    raise ScheduleError(
                        f"{where}: hyperparams {key} must be {what}, got {value!r}{hint}"
                    )
            stages.append(Stage(start, until, str(entry.get("why", "")), env_kwargs, hyperparams))
        return cls(tuple(stages))

    def stage_at(self, samples: int) -> int:
        """Index of the stage in force at ``samples`` (-1 before the first)."""
        return sum(stage.start <= samples for stage in self.stages) - 1

    def values_at(
        self, samples: int, base_env_kwargs: dict, base_hyperparams: dict
    ) -> tuple[dict, dict]:
        """The env kwargs and hyperparameters in force at ``samples``: the bases, then every
        stage that has started, a ramping stage's numbers interpolated."""
        env_kwargs, hyperparams = dict(base_env_kwargs), dict(base_hyperparams)
        for stage in self.stages:
            if stage.start > samples:
                break
            share = 1.0
            if stage.until is not None:
                share = min(1.0, (samples - stage.start) / (stage.until - stage.start))
            env_kwargs = _ramped(env_kwargs, stage.env_kwargs, share)
            hyperparams = _ramped(hyperparams, stage.hyperparams, share)
        return env_kwargs, hyperparams

    def final_env_kwargs(self, base_env_kwargs: dict) -> dict:
        end = max([s.until or s.start for s in self.stages], default=0)
        return self.values_at(end, base_env_kwargs, {})[0]

    def check_env_kwargs(self, base_env_kwargs: dict, make_env: Callable[[dict], Any]) -> None:
        """Build the env with each stage's env kwargs (at the end of its ramp) through
        ``make_env``; ``ValueError`` naming the stage and the key the env rejects."""
        for index, stage in enumerate(self.stages):
            if not stage.env_kwargs:
                continue
            before = self.values_at(stage.start - 1, base_env_kwargs, {})[0]
            unset = _unset_ramps(before, stage.env_kwargs) if stage.until is not None else []
            if unset:  # it would switch at 'from' instead: say so rather than not ramp
                raise ScheduleError(
                    f"{stage.label(index)}: ramps env_kwargs {unset[0]} from a value nothing "
                    f"sets before {stage.start:,} samples: give its starting value in the "
                    "config's env_kwargs or an earlier stage, or drop 'until' to switch at 'from'"
                )
            after = self.values_at(stage.until or stage.start, base_env_kwargs, {})[0]
            try:
                make_env(after)
                continue
            except Exception as err:  # the env's own errors: find the key that causes one
                failure = err
            for key in stage.env_kwargs:
                try:
                    make_env({**before, key: after[key]})
                except Exception as err:
                    raise ScheduleError(
                        f"{stage.label(index)}: env_kwargs {key}={after[key]!r} is rejected by "
                        f"the env: {type(err).__name__}: {err}"
                    ) from err
            raise ScheduleError(
                f"{stage.label(index)}: the env rejects its env_kwargs together: "
                f"{type(failure).__name__}: {failure}"
            ) from failure


def merged(values: dict, changes: dict) -> dict:
    """``values`` with ``changes`` in place as a stage in force sets them: nested mappings
    merged key by key, anything else replaced (``values`` itself is left as it was)."""
    return _ramped(values, changes, 1.0)


def _unset_ramps(current: dict, target: dict, prefix: str = "") -> list[str]:
    """Keys (dotted) of the numbers in ``target`` that :func:`_ramped` could not ramp, because
    ``current`` has no number to start from."""
    unset = []
    for key, value in target.items():
        old = current.get(key)
        if isinstance(value, dict):
            unset += _unset_ramps(old if isinstance(old, dict) else {}, value, f"{prefix}{key}.")
        elif _ramps(value) and not _number(old):
            unset.append(f"{prefix}{key}")
    return unset


def _ramped(current: dict, target: dict, share: float) -> dict:
    """``current`` with ``target``'s values, ``share`` of the way along the ramps: a nested
    mapping merges key by key at every share (inside a ramp and after it alike), so a stage
    names only the keys it changes; a number that ramps moves from its old value; anything
    else (a list, a string, a whole number) replaces the old value."""
    out = dict(current)
    for key, value in target.items():
        old = current.get(key)
        if isinstance(value, dict) and isinstance(old, dict):
            out[key] = _ramped(old, value, share)
        elif share < 1.0 and _ramps(value) and _number(old):
            out[key] = old + share * (value - old)
        else:
            out[key] = value
    return out


def read_schedule(hyperparams: dict) -> Schedule | None:
    """The ``schedule`` of an rl-zoo hyperparameter entry, removed from it (the algorithm does
    not take it), or None."""
    raw = hyperparams.pop("schedule", None)
    return None if raw is None else Schedule.from_config(raw)


class RebuildableEnv(gym.Wrapper):
    """Lets a schedule rebuild a training env with new keywords: wraps the ``Monitor`` of an
    rl-zoo env and replaces the env under it, so that the Monitor's file and episode counts go
    on. Otherwise transparent.

    :param env: a ``Monitor``-wrapped env made by ``gymnasium.make``.
    """

    def rebuild_with(self, env_kwargs: dict, seed: int) -> None:
        """Replace the env under the Monitor with ``gymnasium.make(id, **env_kwargs)``, seeded
        with ``seed``; the caller resets afterwards."""
        monitor = self.env
        if not isinstance(monitor, Monitor):
            raise TypeError(f"RebuildableEnv wraps a Monitor, got {type(monitor).__name__}")
        old = monitor.env
        new = gym.make(old.spec.id, **env_kwargs)
        if new.observation_space != old.observation_space or new.action_space != old.action_space:
            new.close()
            raise ValueError(
                f"a schedule cannot change the spaces of {old.spec.id} (env_kwargs {env_kwargs})"
            )
        new.reset(seed=int(seed))
        monitor.env = new
        old.close()


class ScheduleCallback(BaseCallback):
    """Applies a :class:`Schedule` at rollout starts: hyperparameters on the model, env kwargs
    by rebuilding the training envs (and ``eval_envs``) in place; logs ``schedule/stage`` and
    the scheduled numbers to TensorBoard, and where each stage begins the scheduled values in
    force that are not numbers (``omega_scaled: [foot_force]``) as text (JSON).

    :param schedule: the stages.
    :param base_env_kwargs: the env kwargs the envs were built with (config and command line).
    :param eval_envs: further VecEnvs to rebuild alike (rl-zoo's evaluation env).
    :param built_with: the env kwargs the envs were built with, if not ``base_env_kwargs``
        (the stage in force where training starts, for example); they are rebuilt at the
        start only when the stage in force then wants others.
    :param seed: seed of the rebuilt envs' resets (with the sample count and the env index).
    :param verbose: 1 prints a line at each stage change.
    """

    def __init__(
        self,
        schedule: Schedule,
        base_env_kwargs: dict,
        eval_envs: Sequence[VecEnv] = (),
        built_with: dict | None = None,
        seed: int = 0,
        verbose: int = 1,
    ):
        super().__init__(verbose)
        self.schedule = schedule
        self.base_env_kwargs = dict(base_env_kwargs)
        self.eval_envs = list(eval_envs)
        self.seed = int(seed)
        self._base_hyperparams: dict = {}
        self._env_kwargs = dict(base_env_kwargs if built_with is None else built_with)
        self._stage = -2

    def _on_training_start(self) -> None:
        keys = {k for s in self.schedule.stages for k in s.hyperparams}
        self._base_hyperparams = {k: _model_value(self.model, k) for k in keys}
        self._apply()

    def _on_rollout_start(self) -> None:
        self._apply()

    def _on_step(self) -> bool:
        return True

    def _apply(self) -> None:
        samples = int(self.model.num_timesteps)
        env_kwargs, hyperparams = self.schedule.values_at(
            samples, self.base_env_kwargs, self._base_hyperparams
        )
        stage = self.schedule.stage_at(samples)
        began = stage != self._stage
        if began and self.verbose and stage >= 0:
            entry = self.schedule.stages[stage]
            print(
                f"schedule: stage {stage} (from {entry.start:,}) in force at {samples:,} samples"
                + (f": {entry.why}" if entry.why else "")
            )
        self._stage = stage
        for key, value in hyperparams.items():
            _set_model_value(self.model, key, value)
        if env_kwargs != self._env_kwargs:
            for venv in [self.training_env, *self.eval_envs]:
                rebuild_vec_env(venv, env_kwargs, self.seed, samples)
            if hasattr(self.model, "_last_obs"):
                self.model._last_obs = self.training_env.reset()
                self.model._last_episode_starts = np.ones(self.training_env.num_envs, dtype=bool)
            self._env_kwargs = env_kwargs
        scheduled = self._scheduled(env_kwargs)
        self.logger.record("schedule/stage", stage)
        for key, value in _leaves("", {**hyperparams, **scheduled}):
            if _number(value):
                # Not in the console's table: it cuts keys to 36 characters, so nested keys
                # such as multi_gait_kwargs.family_weights.hop.cmd and .bipedal would collide
                # there (SB3 raises). The console shows the stage, and where it begins its why.
                self.logger.record(f"schedule/{key}", float(value), exclude=("stdout", "log"))
        if began:
            # What a scalar cannot show (a list of names, a string), as text, where a stage begins.
            for key, value in _leaves("", scheduled):
                if not _number(value):
                    text = json.dumps(value)
                    self.logger.record(f"schedule/{key}", text, exclude=("stdout", "log"))

    def _scheduled(self, env_kwargs: dict) -> dict:
        keys = {k for s in self.schedule.stages for k in s.env_kwargs}
        return {k: env_kwargs[k] for k in keys if k in env_kwargs}


def rebuild_vec_env(venv: VecEnv, env_kwargs: dict, seed: int, samples: int) -> None:
    """Rebuild every env of ``venv`` (through any VecEnv wrappers) with ``env_kwargs``."""
    for i in range(venv.num_envs):
        env_seed = int(np.random.SeedSequence([seed, samples, i]).generate_state(1)[0])
        venv.env_method("rebuild_with", env_kwargs, env_seed, indices=[i])


def _model_value(model, key: str) -> Any:
    value = getattr(model, key)
    if key in ("learning_rate", "clip_range") and callable(value):
        return value(1.0)  # a schedule function: its value at the start
    return value


def _set_model_value(model, key: str, value: Any) -> None:
    if key == "learning_rate":
        model.learning_rate, model.lr_schedule = value, FloatSchedule(value)
    elif key == "clip_range":
        model.clip_range = FloatSchedule(value)
    else:
        setattr(model, key, value)


def _leaves(prefix: str, values: dict):
    """(dotted key, value) of every value in ``values`` that is not a dict, nested dicts
    flattened (``weights.cmd``)."""
    for key, value in sorted(values.items()):
        if isinstance(value, dict):
            yield from _leaves(f"{prefix}{key}.", value)
        else:
            yield f"{prefix}{key}", value
