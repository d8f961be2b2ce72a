"""Rollouts collected inside the env workers (ActorWorkerVecEnv) against the in-process path."""

import contextlib
import os

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import sb3_gaits  # noqa: F401
from sb3_gaits.actor_workers import ActorWorkerVecEnv, ObservationNormalizer
from sb3_gaits.callbacks import GaitMonitorCallback
from sb3_gaits.ppo_mirror import MirrorRecurrentPPO, split_trajectories

pytestmark = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)
SMALL = dict(lstm_hidden_size=16, n_lstm_layers=2)
# Short timeouts and upright-or-not episodes: the rollout holds falls, timeouts and resets.
ENV_KWARGS = {"max_episode_steps": 20}


def make_model(vec_env_cls, normalize_stats=None, training=False, **kwargs):
    venv = make_vec_env(
        "CassieWalk-v0", n_envs=2, seed=0, env_kwargs=ENV_KWARGS, vec_env_cls=vec_env_cls
    )
    if normalize_stats is not None:
        venv = VecNormalize(venv, norm_reward=False, training=training)
        venv.obs_rms.mean[:], venv.obs_rms.var[:] = normalize_stats
    defaults = dict(n_steps=64, trajectories_per_batch=4, seed=0, policy_kwargs=SMALL)
    return MirrorRecurrentPPO("PDGainLstmPolicy", venv, **{**defaults, **kwargs})


def collect(model, n_steps, callback=None):
    from stable_baselines3.common.callbacks import BaseCallback

    class Nothing(BaseCallback):
        def _on_step(self):
            return True

    model._setup_learn(n_steps * model.n_envs, None)
    callback = callback or Nothing()
    callback.init_callback(model)
    callback.on_training_start(locals(), globals())
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, n_steps)
    return callback


@pytest.fixture(scope="module")
def stats():
    rng = np.random.default_rng(1)
    obs_dim = make_vec_env("CassieWalk-v0", n_envs=1).observation_space.shape[0]
    return rng.normal(0, 0.3, obs_dim), rng.uniform(0.5, 2.0, obs_dim)


@pytest.mark.parametrize(
    "env_id, env_kwargs",
    [("CassieWalk-v0", {}), ("CassieMultiGait-v0", {}), ("CassieGait-v0", {"gait": "skip"})],
)
def test_the_envs_infos_travel_as_columns(env_id, env_kwargs):
    # A key that will not pack (a numpy scalar among floats, say) makes every step's info
    # pickled whole: 0.6 ms a step, a fifth of a multi-gait worker's time, once unnoticed.
    from sb3_gaits.actor_workers import PackedInfos

    env = __import__("gymnasium").make(env_id, max_episode_steps=20, **env_kwargs)
    env.reset(seed=0)
    infos, ends = [], set()
    for t in range(45):
        *_, terminated, truncated, info = env.step(env.action_space.sample())
        infos.append(info)
        if terminated or truncated:
            info["terminal_observation"] = np.zeros(1)  # what the workers add at an end
            ends.add(t)
            env.reset()
    packed = PackedInfos.pack(infos)
    assert ends and set(packed.extras) == ends  # per step: only the episode ends' extras
    left = {key for rest in packed.extras.values() for key in rest}
    assert left <= {"terminal_observation", "episode"}
    assert "step_record" in packed.records


@pytest.mark.parametrize("normalize", [False, True])
def test_worker_rollout_equals_the_in_process_rollout(normalize, stats):
    # Near-zero noise makes the actions the policy means, so both paths must drive the envs
    # through the same states: same observations, rewards (with timeout bootstraps), episode
    # starts, critic values and actor states wherever a training trajectory starts.
    stats = stats if normalize else None
    here, workers = make_model(DummyVecEnv, stats), make_model(ActorWorkerVecEnv, stats)
    th.nn.init.normal_(here.policy.action_net.weight, std=0.5)
    th.nn.init.normal_(here.policy.value_net.weight, std=0.5)
    here.policy.log_std.data.fill_(-30.0)
    workers.policy.load_state_dict(here.policy.state_dict())
    try:
        collect(here, 64)
        collect(workers, 64)
        a, b = here.rollout_buffer, workers.rollout_buffer
        assert a.episode_starts.sum() >= 6  # timeouts and falls happened
        np.testing.assert_array_equal(a.episode_starts, b.episode_starts)
        for name in ("observations", "actions", "rewards", "values"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-4, err_msg=name)
        index = split_trajectories(a.episode_starts, here.max_trajectory_length)
        for name in ("hidden_states_pi", "cell_states_pi", "hidden_states_vf", "cell_states_vf"):
            np.testing.assert_allclose(
                getattr(a, name)[index.start, :, index.env],
                getattr(b, name)[index.start, :, index.env],
                atol=1e-5,
                err_msg=name,
            )
        np.testing.assert_allclose(here._last_obs, workers._last_obs, atol=1e-4)
        for x, y in zip(here._last_lstm_states, workers._last_lstm_states, strict=True):
            np.testing.assert_allclose(x[0].numpy(), y[0].numpy(), atol=1e-5)
    finally:
        workers.env.close()


def test_worker_rollouts_train_consistently_and_feed_the_callbacks(stats):
    # Zero learning rate: the update must reproduce the workers' log-probabilities exactly
    # (states, resets and padding right), and the callbacks see every step's infos.
    model = make_model(ActorWorkerVecEnv, stats, training=True, learning_rate=0.0)
    th.nn.init.normal_(model.policy.action_net.weight, std=0.5)
    monitor = GaitMonitorCallback()
    try:
        count = model.get_vec_normalize_env().obs_rms.count
        model.learn(256, callback=monitor)
        values = model.logger.name_to_value
        assert values["train/approx_kl"] < 1e-9
        assert np.isfinite(values["train/mirror_loss"])
        assert 0.0 <= values["gait/contact_agreement"] <= 1.0
        assert model.num_timesteps == 256
        assert len(model.ep_info_buffer) > 0
        # The statistics took in the 2 reset observations learn() starts from and each of
        # the 256 observations after a step.
        assert model.get_vec_normalize_env().obs_rms.count == pytest.approx(count + 2 + 256)
    finally:
        model.env.close()


def test_observation_normalizer_matches_vec_normalize(stats):
    venv = VecNormalize(DummyVecEnv([lambda: __import__("gymnasium").make("CassieWalk-v0")]))
    venv.obs_rms.mean[:], venv.obs_rms.var[:] = stats
    normalizer = ObservationNormalizer.from_running_stats(venv.obs_rms, venv.clip_obs, venv.epsilon)
    obs = np.random.default_rng(0).normal(0, 5, (7, len(stats[0])))
    np.testing.assert_allclose(normalizer(obs), venv.normalize_obs(obs), rtol=1e-6)


class _Crashing:
    """An env whose step raises after a few steps (pickled into the worker by value)."""

    def __new__(cls):
        import gymnasium as gym

        class Crash(gym.Wrapper):
            def __init__(self, env):
                super().__init__(env)
                self.steps = 0

            def step(self, action):
                self.steps += 1
                if self.steps > 5:
                    raise OSError("simulated crash")
                return self.env.step(action)

        return Crash(gym.make("CassieWalk-v0"))


def test_a_worker_that_dies_mid_segment_is_reported():
    model = make_model(ActorWorkerVecEnv)
    venv = ActorWorkerVecEnv([_Crashing, _Crashing])
    try:
        venv.reset()
        zero = np.zeros((2, 2, 16), np.float32)
        with pytest.raises(RuntimeError, match="env worker 0 died"):
            venv.collect_segments(
                model.policy.actor_copy(), None, 50, (zero, zero), [True, True], [0, 1], 300
            )
    finally:
        model.env.close()
        with contextlib.suppress(BrokenPipeError, EOFError):  # its workers are gone
            venv.close()


def test_closing_during_a_collection_stops_the_workers_instead_of_hanging():
    # An interrupted learn (Ctrl-C while the workers collect) closes the env with segments
    # still owed; a worker blocked sending one (larger than the pipe's buffer) used to keep
    # close waiting forever.
    import threading
    from multiprocessing.connection import Connection
    from unittest import mock

    model = make_model(ActorWorkerVecEnv)
    venv = ActorWorkerVecEnv([lambda: __import__("gymnasium").make("CassieWalk-v0")] * 2)
    try:
        venv.reset()
        zero = np.zeros((2, 2, 16), np.float32)
        with (
            mock.patch.object(Connection, "recv", side_effect=KeyboardInterrupt),
            pytest.raises(KeyboardInterrupt),
        ):
            venv.collect_segments(
                model.policy.actor_copy(), None, 400, (zero, zero), [True, True], [0, 1], 300
            )
        closer = threading.Thread(target=venv.close, daemon=True)
        closer.start()
        closer.join(timeout=60)
        assert not closer.is_alive(), "close hung on workers that still owed segments"
        assert venv.closed and not any(p.is_alive() for p in venv.processes)
    finally:
        model.env.close()
