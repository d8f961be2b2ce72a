"""RayVecEnv on a local Ray instance bound to loopback."""

import os
import sys

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
from conftest import tiny_sweep_args, tiny_train_args

ray = pytest.importorskip("ray")

from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

from sb3_gaits.ray_vec_env import RayEnvError, RayVecEnv  # noqa: E402

needs_model = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)


# The Ray workers cannot import this test module: send its classes by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    # Logical CPUs: one per env actor (the default actor request), more than this machine has.
    ray.init(num_cpus=4, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    yield
    ray.shutdown()


class Exploding(gym.Env):
    """Raises (or kills its process) at a given step, to test fault reporting."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,))
    action_space = gym.spaces.Box(-1.0, 1.0, (1,))

    def __init__(self, fail_at=3, hard=False):
        self.fail_at, self.hard, self.t = fail_at, hard, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(2, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        if self.t == self.fail_at:
            if self.hard:
                os._exit(1)
            raise RuntimeError("boom")
        return np.zeros(2, dtype=np.float32), 0.0, False, False, {}


def rollout(venv, actions, seed):
    venv.seed(seed)
    out = [venv.reset()]
    for a in actions:
        obs, reward, done, infos = venv.step(a)
        out.append((obs, reward, done, [i.get("terminal_observation") for i in infos]))
    return out


@needs_model
@pytest.mark.parametrize("envs_per_actor", [1, 2])
def test_identical_trajectories_to_dummy_vec_env(envs_per_actor):
    n_envs = 3
    kwargs = dict(env_kwargs={"max_episode_steps": 15})
    ray_env = make_vec_env(
        "CassieWalk-v0",
        n_envs=n_envs,
        vec_env_cls=RayVecEnv,
        vec_env_kwargs={"envs_per_actor": envs_per_actor},
        **kwargs,
    )
    dummy = make_vec_env("CassieWalk-v0", n_envs=n_envs, vec_env_cls=DummyVecEnv, **kwargs)
    actions = np.random.default_rng(0).uniform(-0.5, 0.5, (40, n_envs, 30))
    a, b = rollout(ray_env, actions, seed=5), rollout(dummy, actions, seed=5)
    np.testing.assert_array_equal(a[0], b[0])
    for (oa, ra, da, ta), (ob, rb, db, tb) in zip(a[1:], b[1:], strict=True):
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(da, db)
        for x, y in zip(ta, tb, strict=True):
            assert (x is None) == (y is None)
            if x is not None:
                np.testing.assert_array_equal(x, y)
    assert any(d.any() for _, _, d, _ in a[1:])  # episodes did end and reset
    ray_env.close()
    dummy.close()


@needs_model
def test_attributes_methods_and_rendering():
    venv = make_vec_env(
        "CassieWalk-v0",
        n_envs=3,
        vec_env_cls=RayVecEnv,
        vec_env_kwargs={"envs_per_actor": 2},
        env_kwargs={"render_mode": "rgb_array", "width": 64, "height": 48},
    )
    venv.reset()
    assert [g.name for g in venv.get_attr("gait")] == ["walk"] * 3
    mirror = venv.get_attr("observation_mirror", [0])[0]
    assert len(mirror) == venv.observation_space.shape[0]
    venv.set_attr("contact_threshold", 55.0, indices=[2])
    assert venv.get_attr("contact_threshold") == [20.0, 20.0, 55.0]
    assert venv.env_method("get_wrapper_attr", "contact_threshold", indices=[1, 2]) == [20.0, 55.0]
    images = venv.get_images()
    assert len(images) == 3 and images[0].shape == (48, 64, 3)
    from stable_baselines3.common.monitor import Monitor

    assert venv.env_is_wrapped(Monitor) == [True, True, True]
    venv.close()


def test_failing_env_names_itself():
    venv = RayVecEnv(
        [lambda: Exploding(fail_at=99), lambda: Exploding(fail_at=3)], envs_per_actor=1
    )
    venv.reset()
    venv.step(np.zeros((2, 1)))
    venv.step(np.zeros((2, 1)))
    with pytest.raises(RayEnvError, match=r"env\(s\) \[1\]"):
        venv.step(np.zeros((2, 1)))
    venv.close()


def test_dead_actor_names_its_envs_and_does_not_hang():
    venv = RayVecEnv(
        [
            lambda: Exploding(fail_at=99),
            lambda: Exploding(fail_at=2, hard=True),
            lambda: Exploding(fail_at=99),
        ],
        envs_per_actor=2,
        timeout_s=60,
    )
    venv.reset()
    venv.step(np.zeros((3, 1)))
    with pytest.raises(RayEnvError, match=r"env\(s\) \[0, 1\]"):
        venv.step(np.zeros((3, 1)))
    venv.close()


def test_bad_group_size():
    with pytest.raises(ValueError, match="envs_per_actor"):
        RayVecEnv([lambda: Exploding()], envs_per_actor=0)


def test_too_many_actors_for_the_cluster_is_an_error_not_a_hang():
    with pytest.raises(ValueError, match="need 5 CPUs, the Ray cluster has 4"):
        RayVecEnv([Exploding] * 5, envs_per_actor=1)


def test_failing_constructor_names_the_env():
    def broken():
        raise OSError("no model here")

    with pytest.raises(RayEnvError, match=r"env\(s\) \[1\]"):
        RayVecEnv([Exploding, broken], envs_per_actor=1)


def test_actor_that_cannot_be_placed_is_an_error_naming_the_resources():
    holder = RayVecEnv([Exploding] * 4, envs_per_actor=1)  # every one of the 4 CPUs
    try:
        with pytest.raises(RayEnvError) as caught:
            RayVecEnv([Exploding], envs_per_actor=1, startup_timeout_s=3)
        message = str(caught.value)
        assert message.startswith("env(s) [0]: their Ray actors were not placed")
        assert "startup_timeout_s=3 s" in message and "first call, spaces" in message
        assert "4 CPUs in the cluster, 0 free" in message
        holder.reset()  # the failed VecEnv left the running one alone
    finally:
        holder.close()


@pytest.mark.parametrize("key", ["timeout_s", "startup_timeout_s"])
def test_bad_timeouts(key):
    with pytest.raises(ValueError, match=f"{key} must be a positive number of seconds"):
        RayVecEnv([Exploding], **{key: 0})


def test_extract_vec_env_options():
    from sb3_gaits.zoo import extract_vec_env_options

    argv = ["--env", "X", "--vec-env", "ray", "--envs-per-actor", "3"]
    assert extract_vec_env_options(argv) == (["--env", "X"], "ray", {"envs_per_actor": 3})
    assert extract_vec_env_options(["--vec-env=ray", "--ray-startup-timeout=5"]) == (
        [],
        "ray",
        {"startup_timeout_s": 5.0},
    )
    assert extract_vec_env_options(["--vec-env", "actor-workers"]) == ([], "actor-workers", {})
    assert extract_vec_env_options(["--vec-env", "subproc", "-n", "5"]) == (
        ["--vec-env", "subproc", "-n", "5"],
        None,
        {},
    )
    with pytest.raises(ValueError, match="--envs-per-actor takes a whole number, got 'two'"):
        extract_vec_env_options(["--envs-per-actor", "two"])


@needs_model
def test_train_with_vec_env_ray(tmp_path):
    from sb3_gaits.cli import main as cli_main

    cli_main(
        tiny_train_args(
            "CassieWalk-v0",
            128,
            str(tmp_path),
            "--vec-env",
            "ray",
            "--envs-per-actor",
            "2",
            "--eval-freq",
            "-1",
        )
    )
    assert (tmp_path / "ppo_lstm" / "CassieWalk-v0_1" / "CassieWalk-v0.zip").is_file()
    assert ray.is_initialized()  # it used the running instance and left it running


@needs_model
def test_sweep_runs_each_gait_and_seed_once_and_resumes(tmp_path, capsys):
    from sb3_gaits.cli import main as cli_main

    args = tiny_sweep_args(tmp_path, ["walk", "hop"], [0])
    assert cli_main(args) == 0
    for gait in ("walk", "hop"):
        run = tmp_path / "runs" / f"{gait}_seed0"
        assert (run / "DONE").is_file() and (run / "eval.json").is_file()
        assert list(run.glob("ppo_lstm/Cassie*-v0_1/Cassie*-v0.zip"))
    import json

    rows = json.loads((tmp_path / "summary.json").read_text())
    assert sorted(r["gait"] for r in rows) == ["hop", "walk"]
    capsys.readouterr()
    assert cli_main(args) == 0  # again: nothing left to train
    out = capsys.readouterr().out
    assert "skipping walk seed 0" in out and "skipping hop seed 0" in out


def test_sweep_unknown_gait(tmp_path, capsys):
    from sb3_gaits.cli import main as cli_main

    assert cli_main(["sweep", "--gaits", "moonwalk", "-o", str(tmp_path), "-n", "10"]) == 2
    assert "valid gaits" in capsys.readouterr().err
