"""``RayVecEnv``: an SB3 ``VecEnv`` whose environments live in Ray actors.

Each actor holds a group of ``envs_per_actor`` environments and steps them together, so one
round trip to the actor serves the whole group. It behaves as ``SubprocVecEnv`` does: episodes
reset automatically, ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` are
set, seeds given to ``seed()`` apply at the next ``reset()``, and ``get_attr``, ``set_attr``,
``env_method`` and rendering reach the environments through the actors.

Ray itself: an existing cluster is joined through ``RAY_ADDRESS`` (or ``address=``); otherwise
a local Ray starts, and stops again when the VecEnv closes. A crashed env or actor raises
``RayEnvError`` naming the env indices, instead of hanging. So does an actor that does not
start: each actor must be built and answer once within ``startup_timeout_s`` (an actor that
Ray cannot place, because other actors hold the CPUs it asks for, would otherwise wait for
ever), and that error lists the Ray resources it saw.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

import cloudpickle
import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)
from stable_baselines3.common.vec_env.subproc_vec_env import _stack_obs


class RayEnvError(RuntimeError):
    """An environment, or the Ray actor holding it, failed."""


class EnvGroup:
    """The body of one Ray actor: a group of environments stepped together.

    :param env_fns: the group's environment constructors, cloudpickled.
    """

    def __init__(self, env_fns: bytes):
        os.environ.setdefault("MUJOCO_GL", "egl")
        import sb3_gaits  # noqa: F401  (registers the gait envs in this actor's process)

        self.envs: list[gym.Env] = [fn() for fn in cloudpickle.loads(env_fns)]

    def spaces(self):
        env = self.envs[0]
        return env.observation_space, env.action_space, env.render_mode

    def reset(self, seeds: list[int | None], options: list[dict]) -> list[tuple[Any, dict]]:
        out = []
        for env, seed, option in zip(self.envs, seeds, options, strict=True):
            out.append(env.reset(seed=seed, **({"options": option} if option else {})))
        return out

    def step(self, actions: np.ndarray) -> list[tuple]:
        out = []
        for env, action in zip(self.envs, actions, strict=True):
            obs, reward, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            reset_info: dict = {}
            if done:
                info["terminal_observation"] = obs
                obs, reset_info = env.reset()
            out.append((obs, reward, done, info, reset_info))
        return out

    def get_attr(self, name: str, local: list[int]) -> list[Any]:
        return [self.envs[i].get_wrapper_attr(name) for i in local]

    def set_attr(self, name: str, value: Any, local: list[int]) -> list[None]:
        for i in local:
            self.envs[i].set_wrapper_attr(name, value)
        return [None] * len(local)

    def env_method(self, name: str, args, kwargs, local: list[int]) -> list[Any]:
        return [self.envs[i].get_wrapper_attr(name)(*args, **kwargs) for i in local]

    def is_wrapped(self, wrapper_class: type, local: list[int]) -> list[bool]:
        from stable_baselines3.common.env_util import is_wrapped

        return [is_wrapped(self.envs[i], wrapper_class) for i in local]

    def render(self, local: list[int]) -> list[Any]:
        return [self.envs[i].render() for i in local]

    def close(self) -> None:
        for env in self.envs:
            env.close()
        return None


def _resources_seen(ray) -> str:
    """The cluster's CPUs in all and free now, for error messages."""
    total = ray.cluster_resources().get("CPU", 0.0)
    free = ray.available_resources().get("CPU", 0.0)
    return f"{total:g} CPUs in the cluster, {free:g} free"


def start_or_join_ray(address: str | None = None, **init_kwargs: Any) -> bool:
    """Make sure this process is connected to Ray; return whether it started a local Ray
    (which the caller then stops with ``ray.shutdown()``).

    Already connected: nothing to do. ``address`` or ``RAY_ADDRESS``: join that cluster.
    Otherwise a local Ray starts, bound to loopback (``127.0.0.1``) with no dashboard: it
    serves this process alone, so nothing else on the network needs to reach it.
    ``init_kwargs`` go to ``ray.init`` and override those defaults.
    """
    ray = _ray()
    if ray.is_initialized():
        return False
    address = address or os.environ.get("RAY_ADDRESS") or None
    if address is None:
        init_kwargs = {"_node_ip_address": "127.0.0.1", "include_dashboard": False, **init_kwargs}
    ray.init(address=address, **init_kwargs)
    return True


def _ray():
    try:
        import ray
    except ImportError as err:  # pragma: no cover - depends on the install
        raise ImportError(
            "RayVecEnv needs Ray: pip install 'sb3-gaits[ray]' (or pip install ray)"
        ) from err
    return ray


class RayVecEnv(VecEnv):
    """SB3 VecEnv over Ray actors, each stepping ``envs_per_actor`` environments.

    :param env_fns: one constructor per environment, as for ``SubprocVecEnv``.
    :param envs_per_actor: environments per actor (the last actor may hold fewer).
    :param address: Ray cluster address; default ``RAY_ADDRESS``, else a local Ray is started
        (see :func:`start_or_join_ray`).
    :param actor_options: options for each actor (``num_cpus``, ``resources``, ...); default
        ``{"num_cpus": 1}``.
    :param timeout_s: the longest wait for an actor's answer to a step, reset or other call
        before giving up with an error.
    :param startup_timeout_s: the longest wait for the actors to be placed, built and to give
        their first answer (the spaces); past it, ``RayEnvError`` names the envs that did not
        start and the Ray resources seen.
    :param ray_init_kwargs: extra ``ray.init`` arguments when this VecEnv starts Ray.
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]],
        envs_per_actor: int = 1,
        address: str | None = None,
        actor_options: dict[str, Any] | None = None,
        timeout_s: float = 600.0,
        startup_timeout_s: float = 60.0,
        ray_init_kwargs: dict[str, Any] | None = None,
    ):
        if envs_per_actor < 1:
            raise ValueError(f"envs_per_actor must be >= 1, got {envs_per_actor}")
        for name, value in (("timeout_s", timeout_s), ("startup_timeout_s", startup_timeout_s)):
            if not value > 0:
                raise ValueError(f"{name} must be a positive number of seconds, got {value}")
        ray = _ray()
        self._started_ray = start_or_join_ray(address, **(ray_init_kwargs or {}))
        self.timeout_s = float(timeout_s)
        self.startup_timeout_s = float(startup_timeout_s)
        self.envs_per_actor = int(envs_per_actor)
        n_envs = len(env_fns)
        self._groups = [
            list(range(i, min(i + envs_per_actor, n_envs)))
            for i in range(0, n_envs, envs_per_actor)
        ]
        actor_options = actor_options or {"num_cpus": 1}
        self._actor_options = dict(actor_options)
        wanted = actor_options.get("num_cpus", 1) * len(self._groups)
        total = ray.cluster_resources().get("CPU", 0.0)
        if wanted > total:
            # Actors that can never be placed would wait for ever: say so now instead.
            raise ValueError(
                f"{len(self._groups)} env actors with num_cpus={actor_options.get('num_cpus', 1)}"
                f" need {wanted:g} CPUs, the Ray cluster has {total:g}; raise envs_per_actor"
                " or lower actor_options['num_cpus']"
            )
        remote = ray.remote(**actor_options)(EnvGroup)
        self._actors = [
            remote.remote(cloudpickle.dumps([CloudpickleWrapper(env_fns[i]).var for i in g]))
            for g in self._groups
        ]
        self._where = [(a, k) for a, g in enumerate(self._groups) for k in range(len(g))]
        # Every actor answers once before the first step, so a failing constructor, or an
        # actor Ray cannot place, shows here and not as a silent wait.
        spaces = self._wait_for_startup([a.spaces.remote() for a in self._actors])
        observation_space, action_space, render_mode = spaces[0]
        super().__init__(n_envs, observation_space, action_space)
        self.render_mode = render_mode
        self._pending: list | None = None
        self.closed = False

    # --- plumbing --------------------------------------------------------------------------------
    def _wait_for_startup(self, futures: list) -> list:
        """The actors' first answers, or ``RayEnvError`` naming the envs whose actors did not
        start within ``startup_timeout_s`` and the Ray resources seen."""
        ray = _ray()
        _, late = ray.wait(futures, num_returns=len(futures), timeout=self.startup_timeout_s)
        if late:
            envs = [i for f, g in zip(futures, self._groups, strict=True) if f in late for i in g]
            message = (
                f"env(s) {envs}: their Ray actors were not placed, built and answering (the"
                f" first call, spaces) within startup_timeout_s={self.startup_timeout_s:g} s."
                f" Ray resources: {_resources_seen(ray)}. Each actor asks for"
                f" {self._actor_options}; other actors (another RayVecEnv, say) may hold the"
                " CPUs: raise envs_per_actor, lower actor_options['num_cpus'] or start Ray with"
                " more CPUs"
            )
            for actor in self._actors:
                ray.kill(actor)
            raise RayEnvError(message)
        return self._get(futures, self._groups)

    def _get(self, futures: list, groups: list[list[int]]) -> list:
        """Wait for the actors' answers; a failure names the environments it concerns."""
        ray = _ray()
        results = []
        for future, group in zip(futures, groups, strict=True):
            try:
                results.append(ray.get(future, timeout=self.timeout_s))
            except ray.exceptions.GetTimeoutError as err:
                raise RayEnvError(
                    f"env(s) {group} gave no answer within {self.timeout_s} s"
                ) from err
            except (ray.exceptions.RayActorError, ray.exceptions.RayTaskError) as err:
                raise RayEnvError(f"env(s) {group} failed in their Ray actor: {err}") from err
        return results

    def _by_actor(self, indices: VecEnvIndices) -> dict[int, list[int]]:
        chosen: dict[int, list[int]] = {}
        for i in self._get_indices(indices):
            actor, local = self._where[i]
            chosen.setdefault(actor, []).append(local)
        return chosen

    def _call(self, indices: VecEnvIndices, method: str, *args) -> list[Any]:
        chosen = self._by_actor(indices)
        futures = [
            getattr(self._actors[a], method).remote(*args, local) for a, local in chosen.items()
        ]
        groups = [[self._groups[a][k] for k in local] for a, local in chosen.items()]
        return [x for part in self._get(futures, groups) for x in part]

    # --- VecEnv API ------------------------------------------------------------------------------
    def reset(self) -> VecEnvObs:
        futures = [
            actor.reset.remote([self._seeds[i] for i in g], [self._options[i] for i in g])
            for actor, g in zip(self._actors, self._groups, strict=True)
        ]
        results = [x for part in self._get(futures, self._groups) for x in part]
        obs, self.reset_infos = zip(*results, strict=True)
        self.reset_infos = list(self.reset_infos)
        self._reset_seeds()
        self._reset_options()
        return _stack_obs(list(obs), self.observation_space)

    def step_async(self, actions: np.ndarray) -> None:
        self._pending = [
            actor.step.remote(actions[g[0] : g[-1] + 1])
            for actor, g in zip(self._actors, self._groups, strict=True)
        ]

    def step_wait(self) -> VecEnvStepReturn:
        if self._pending is None:
            raise RuntimeError("step_wait() without step_async()")
        futures, self._pending = self._pending, None
        results = [x for part in self._get(futures, self._groups) for x in part]
        obs, rewards, dones, infos, self.reset_infos = zip(*results, strict=True)
        self.reset_infos = list(self.reset_infos)
        # float32 rewards and bool dones, as DummyVecEnv returns them.
        return (
            _stack_obs(list(obs), self.observation_space),
            np.array(rewards, np.float32),
            np.array(dones),
            list(infos),
        )

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._call(indices, "get_attr", attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._call(indices, "set_attr", attr_name, value)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        return self._call(indices, "env_method", method_name, method_args, method_kwargs)

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return self._call(indices, "is_wrapped", wrapper_class)

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        return self._call(None, "render")

    def close(self) -> None:
        if self.closed:
            return
        ray = _ray()
        for actor in self._actors:
            try:
                ray.get(actor.close.remote(), timeout=30)
            except Exception:  # an actor that already died has nothing to close
                pass
            ray.kill(actor)
        self.closed = True
        if self._started_ray:
            ray.shutdown()
