"""The trajectory rollout buffer: every step served once per epoch, padding masked, states
zeroed where a trajectory starts an episode."""

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_gaits.ppo_mirror import RolloutCollector, TrajectoryRolloutBuffer
from sb3_gaits.ppo_mirror.buffers import Timeout

N_STEPS, N_ENVS, LAYERS, HIDDEN = 10, 2, 2, 3


def zero_critic(obs, lengths, state):
    """Values 0 everywhere; the state passes through."""
    return th.zeros(obs.shape[:2]), state


@pytest.fixture
def buffer():
    buffer = TrajectoryRolloutBuffer(
        N_STEPS,
        spaces.Box(-10, 10, (1,)),
        spaces.Box(-1, 1, (2,)),
        (N_STEPS, LAYERS, N_ENVS, HIDDEN),
        "cpu",
        n_envs=N_ENVS,
        max_trajectory_length=3,
    )
    steps, envs = np.meshgrid(np.arange(N_STEPS), np.arange(N_ENVS), indexing="ij")
    buffer.observations[..., 0] = 10 * steps + envs  # each step's own label
    buffer.episode_starts[[0, 4], 0] = 1
    buffer.episode_starts[7, 1] = 1
    buffer.hidden_states_pi[:] = 1.0
    buffer.rewards[:] = 1.0
    return buffer


def finish(buffer):
    state = (th.zeros(LAYERS, N_ENVS, HIDDEN), th.zeros(LAYERS, N_ENVS, HIDDEN))
    return buffer.finish(zero_critic, state, np.zeros((N_ENVS, 1)), np.zeros(N_ENVS))


def test_trajectories_exist_only_after_finish(buffer):
    with pytest.raises(RuntimeError, match="finish"):
        next(buffer.minibatches(4))


def test_an_epoch_serves_every_step_once_with_padding_masked(buffer):
    finish(buffer)
    seen = []
    for batch in buffer.minibatches(3):
        assert batch.observations.shape[1] <= 3 and batch.mask.shape == batch.advantages.shape
        labels = batch.observations[..., 0]
        seen += labels[batch.mask].int().tolist()
        for k, fresh in enumerate(batch.starts_episode.tolist()):
            first = int(labels[0, k])
            assert fresh == bool(buffer.episode_starts[first // 10, first % 10])
            # The stored actor state (all ones) is kept unless the trajectory starts an episode.
            expected = 0.0 if fresh else 1.0
            assert th.all(batch.lstm_states.pi[0][:, k] == expected)
            # Within a trajectory the steps follow each other in time.
            steps = labels[:, k][batch.mask[:, k]]
            assert th.all(th.diff(steps) == 10)
    assert sorted(seen) == sorted(int(x) for x in buffer.observations[..., 0].flatten())
    assert len(buffer.trajectories) == 8


def test_timeouts_add_the_discounted_value_of_their_terminal_observation(buffer):
    def five(obs, lengths, state):
        return th.full(obs.shape[:2], 5.0), state

    buffer.timeouts.append(Timeout(step=3, env=0, terminal_observation=np.zeros(1)))
    state = (th.zeros(LAYERS, N_ENVS, HIDDEN), th.zeros(LAYERS, N_ENVS, HIDDEN))
    buffer.finish(five, state, np.zeros((N_ENVS, 1)), np.zeros(N_ENVS))
    assert buffer.rewards[3, 0] == pytest.approx(1.0 + buffer.gamma * 5.0)
    assert np.sum(buffer.rewards != 1.0) == 1


def test_the_collector_follows_the_vec_env():
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from sb3_gaits.actor_workers import ActorWorkerVecEnv
    from sb3_gaits.ppo_mirror import ActorWorkerCollector, InProcessCollector

    dummy = DummyVecEnv([lambda: __import__("gymnasium").make("Pendulum-v1")])
    assert isinstance(RolloutCollector.for_env(dummy), InProcessCollector)
    assert isinstance(RolloutCollector.for_env(VecNormalize(dummy)), InProcessCollector)
    workers = ActorWorkerVecEnv([lambda: __import__("gymnasium").make("Pendulum-v1")])
    try:
        assert isinstance(RolloutCollector.for_env(workers), ActorWorkerCollector)
        assert isinstance(RolloutCollector.for_env(VecNormalize(workers)), ActorWorkerCollector)
    finally:
        workers.close()


def _tiny_model(venv):
    """A MirrorRecurrentPPO of 32-step rollouts and one small LSTM layer, no mirror loss."""
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    return MirrorRecurrentPPO(
        "PDGainLstmPolicy",
        venv,
        n_steps=32,
        trajectories_per_batch=4,
        mirror_coef=0.0,
        policy_kwargs=dict(lstm_hidden_size=8, n_lstm_layers=1),
    )


def test_a_callback_that_stops_the_worker_rollout_leaves_vec_normalize_as_it_was():
    import gymnasium as gym
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from sb3_gaits.actor_workers import ActorWorkerVecEnv

    class StopAtFive(BaseCallback):
        def _on_step(self):
            return self.n_calls < 5

    venv = VecNormalize(ActorWorkerVecEnv([lambda: gym.make("Pendulum-v1")] * 2))
    model = _tiny_model(venv)
    try:
        model.learn(64, callback=StopAtFive())
        assert model.num_timesteps == 5 * 2  # stopped in the replay, at the fifth step
        assert venv.norm_obs  # the replay's switch is undone
        before = venv.obs_rms.count
        venv.reset()  # and the envs step for real again, through VecNormalize
        for _ in range(3):
            venv.step(np.zeros((2, 1)))
        assert venv.obs_rms.count == pytest.approx(before + 2 + 3 * 2)
    finally:
        venv.close()


def test_callbacks_and_checkpoints_of_a_worker_rollout_see_vec_normalize_as_configured(tmp_path):
    """The replay switches VecNormalize's observation handling off around each step: a
    checkpoint saved from a callback in the middle of it must not carry the switch (a resumed
    or evaluated checkpoint would then run on raw observations)."""
    import gymnasium as gym
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from sb3_gaits.actor_workers import ActorWorkerVecEnv

    class RecordNormObs(BaseCallback):
        seen: list[bool] = []

        def _on_step(self):
            self.seen.append(self.model.get_vec_normalize_env().norm_obs)
            return True

    venv = VecNormalize(ActorWorkerVecEnv([lambda: gym.make("Pendulum-v1")] * 2))
    model = _tiny_model(venv)
    record = RecordNormObs()
    checkpoints = CheckpointCallback(5, str(tmp_path), save_vecnormalize=True)
    try:
        model.learn(64, callback=CallbackList([record, checkpoints]))
    finally:
        venv.close()
    assert len(record.seen) == 32 and all(record.seen)
    saved = sorted(tmp_path.glob("rl_model_vecnormalize_*_steps.pkl"))
    assert len(saved) == 6  # mid-rollout saves, at every fifth step
    for path in saved:
        loaded = VecNormalize.load(str(path), DummyVecEnv([lambda: gym.make("Pendulum-v1")]))
        assert loaded.norm_obs, path.name
