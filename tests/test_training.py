import os

import numpy as np
import pytest
import torch as th
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from sb3_contrib.common.recurrent.type_aliases import RNNStates
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

import sb3_gaits  # noqa: F401
from sb3_gaits.policies import PDGainLstmPolicy
from sb3_gaits.ppo_mirror import MirrorRecurrentPPO, split_trajectories

needs_model = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)
SMALL = dict(lstm_hidden_size=16, n_lstm_layers=2)


def make_model(env_id="CassieWalk-v0", n_envs=2, normalize=True, env_kwargs=None, **kwargs):
    venv = make_vec_env(env_id, n_envs=n_envs, seed=0, env_kwargs=env_kwargs)
    if normalize:
        venv = VecNormalize(venv, norm_reward=False)
    defaults = dict(n_steps=64, trajectories_per_batch=4, seed=0, policy_kwargs=SMALL)
    return MirrorRecurrentPPO("PDGainLstmPolicy", venv, **{**defaults, **kwargs})


def test_split_trajectories():
    starts = np.zeros((10, 2))
    starts[[0, 4], 0] = 1
    starts[[7], 1] = 1
    index = split_trajectories(starts, max_length=3)
    pieces = sorted(zip(index.env, index.start, index.length, index.starts_episode, strict=True))
    assert pieces == [
        (0, 0, 3, True),
        (0, 3, 1, False),
        (0, 4, 3, True),
        (0, 7, 3, False),
        (1, 0, 3, False),
        (1, 3, 3, False),
        (1, 6, 1, False),
        (1, 7, 3, True),
    ]
    assert index.length.sum() == 20


def test_fast_sequence_path_matches_the_per_step_loop():
    th.manual_seed(0)
    lstm = th.nn.LSTM(5, 8, num_layers=2)
    n_seq, steps = 3, 7
    features = th.randn(n_seq * steps, 5)
    states = (th.randn(2, n_seq, 8), th.randn(2, n_seq, 8))
    starts = th.zeros(n_seq, steps)
    starts[0, 0] = starts[2, 0] = 1.0  # resets at sequence starts only
    ours, ours_state = PDGainLstmPolicy._process_sequence(features, states, starts.flatten(), lstm)
    stock, stock_state = RecurrentActorCriticPolicy._process_sequence(
        features, states, starts.flatten(), lstm
    )
    th.testing.assert_close(ours, stock)
    th.testing.assert_close(ours_state[0], stock_state[0])


@needs_model
def test_policy_starts_neutral_with_fixed_std():
    model = make_model()
    policy = model.policy
    obs = th.randn(5, model.observation_space.shape[0])
    states = (th.zeros(2, 5, 16), th.zeros(2, 5, 16))
    mean = policy.mean_actions(obs[None], states)
    assert th.all(mean == 0.0)  # neutral pose and neutral gains
    assert policy.action_std == pytest.approx(np.exp(-1.0))
    assert not policy.log_std.requires_grad
    optimized = {id(p) for group in policy.optimizer.param_groups for p in group["params"]}
    assert id(policy.log_std) not in optimized
    assert policy.lstm_actor.num_layers == 2 and policy.lstm_critic is not None


@needs_model
def test_std_stays_fixed_through_training_and_reload(tmp_path):
    model = make_model()
    model.learn(256)
    assert model.policy.action_std == pytest.approx(np.exp(-1.0))
    assert th.any(model.policy.action_net.weight != 0)  # the head did train
    model.save(tmp_path / "agent.zip")
    loaded = MirrorRecurrentPPO.load(tmp_path / "agent.zip")
    assert loaded.policy.action_std == pytest.approx(np.exp(-1.0))
    assert not loaded.policy.log_std.requires_grad
    assert loaded.policy.lstm_output_dim == 16
    loaded.set_env(model.get_env())
    loaded.learn(128)
    assert loaded.policy.action_std == pytest.approx(np.exp(-1.0))


@needs_model
def test_trajectory_batches_reproduce_the_rollout_log_probs():
    # With a zero learning rate the policy does not move, so evaluating the stored rollout
    # trajectory by trajectory must give back the rollout's own log-probabilities: any mistake
    # in LSTM initial states, resets or padding shows up as a KL above zero.
    model = make_model(learning_rate=0.0, n_steps=128, mirror_coef=0.0)
    th.nn.init.normal_(model.policy.action_net.weight, std=0.5)
    model.learn(256)
    assert model.logger.name_to_value["train/approx_kl"] < 1e-9
    assert model.logger.name_to_value["train/clip_fraction"] == 0.0


@needs_model
@pytest.mark.parametrize("learn_gains", [True, False])
@pytest.mark.parametrize("normalize", [True, False])
@pytest.mark.parametrize("mirror_coef", [0.0, 0.4])
def test_tiny_learn(learn_gains, normalize, mirror_coef):
    model = make_model(
        normalize=normalize, mirror_coef=mirror_coef, env_kwargs={"learn_gains": learn_gains}
    )
    model.learn(256)
    values = model.logger.name_to_value
    assert np.isfinite(values["train/value_loss"])
    assert ("train/mirror_loss" in values) == (mirror_coef > 0)
    assert model.policy.action_net.out_features == (30 if learn_gains else 10)


@needs_model
def test_tensorboard_runs_are_named_after_the_algorithm(tmp_path):
    model = make_model(tensorboard_log=str(tmp_path))
    model.learn(64)
    assert [p.name for p in tmp_path.iterdir()] == ["MirrorRecurrentPPO_1"]


@needs_model
def test_multi_gait_learns():
    model = make_model("CassieMultiGait-v0")
    model.learn(256)
    assert np.isfinite(model.logger.name_to_value["train/mirror_loss"])


def mirror_error(model, n=200):
    """Mean squared asymmetry of the policy on rollout states: ||mu(s) - M_a(mu(M_s(s)))||^2."""
    venv = model.get_env()
    rng = np.random.default_rng(1)
    obs = venv.reset()
    raw = []
    for _ in range(n):
        raw.append(venv.get_original_obs() if isinstance(venv, VecNormalize) else obs)
        obs, *_ = venv.step(rng.uniform(-0.3, 0.3, (venv.num_envs, 30)))
    raw = np.array(raw)  # (T, n_envs, obs)
    obs_map = venv.get_attr("observation_mirror", [0])[0]
    act_map = venv.get_attr("action_mirror", [0])[0]
    norm = venv.normalize_obs if isinstance(venv, VecNormalize) else (lambda x: x)
    zero = th.zeros(2, raw.shape[1], 16)
    with th.no_grad():
        mu = model.policy.mean_actions(th.as_tensor(norm(raw), dtype=th.float32), (zero, zero))
        mu_m = model.policy.mean_actions(
            th.as_tensor(norm(obs_map(raw)), dtype=th.float32), (zero, zero)
        )
    return float(((mu.numpy() - act_map(mu_m.numpy())) ** 2).mean())


@needs_model
@pytest.mark.parametrize("mirror_gradient", [True, False])
def test_mirror_loss_lowers_the_mirror_error(mirror_gradient):
    # A large coefficient, so that in 1,024 steps the loss is not drowned by the value loss
    # under gradient clipping (with 4.0 the error drops by a quarter, with 40 about sixfold).
    errors = {}
    for coef in (0.0, 40.0):
        model = make_model(
            mirror_coef=coef,
            mirror_gradient=mirror_gradient,
            learning_rate=1e-3,
            n_steps=128,
            n_epochs=4,
        )
        model.learn(1024)
        errors[coef] = mirror_error(model)
        if coef:
            # What the loss measured in training agrees with the error measured afterwards.
            trained = model.logger.name_to_value["train/mirror_loss"]
            assert 0.2 * errors[coef] < trained < 5 * errors[coef]
    assert errors[40.0] < 0.5 * errors[0.0], errors


@needs_model
def test_detached_mirror_branch_gives_the_same_target_without_its_gradient():
    policy = make_model(n_steps=8).policy
    th.nn.init.normal_(policy.action_net.weight, std=0.5)
    obs, mirrored = th.randn(5, 3, 43), th.randn(5, 3, 43)
    zero = th.zeros(2, 3, 16)
    states = RNNStates((zero, zero), (zero, zero))
    actions = th.zeros(5, 3, 30)
    both = policy.evaluate_trajectories(obs, actions, states, mirrored, mirror_gradient=True)
    fixed = policy.evaluate_trajectories(obs, actions, states, mirrored, mirror_gradient=False)
    for a, b in zip(both, fixed, strict=True):
        th.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)
    assert both[3].requires_grad and not fixed[3].requires_grad
    assert fixed[2].requires_grad  # the unmirrored branch still trains


def test_mirror_coef_must_be_non_negative():
    with pytest.raises(ValueError, match="mirror_coef"):
        MirrorRecurrentPPO("PDGainLstmPolicy", "Pendulum-v1", mirror_coef=-1.0)


def test_mirror_loss_needs_mirror_maps():
    model = MirrorRecurrentPPO("PDGainLstmPolicy", "Pendulum-v1", n_steps=32, policy_kwargs=SMALL)
    with pytest.raises(ValueError, match="observation_mirror"):
        model.learn(64)
    MirrorRecurrentPPO(
        "PDGainLstmPolicy", "Pendulum-v1", n_steps=32, mirror_coef=0.0, policy_kwargs=SMALL
    ).learn(64)


def collect_one_rollout(model, n_steps):
    """One collect_rollouts call, as learn() makes it, with a callback that does nothing."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Nothing(BaseCallback):
        def _on_step(self):
            return True

    model._setup_learn(n_steps * model.n_envs, None)
    callback = Nothing()
    callback.init_callback(model)
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, n_steps)


def _stepwise_critic_values(model, buffer):
    """Critic values of a first rollout, one LSTM step at a time, reset at episode starts."""
    policy = model.policy
    n_steps, n_envs = buffer.episode_starts.shape
    layers, hidden = policy.lstm_critic.num_layers, policy.lstm_critic.hidden_size
    h, c = th.zeros(layers, n_envs, hidden), th.zeros(layers, n_envs, hidden)
    values = np.zeros((n_steps, n_envs))
    with th.no_grad():
        for t in range(n_steps):
            keep = th.as_tensor(1.0 - buffer.episode_starts[t], dtype=th.float32).view(1, -1, 1)
            obs = th.as_tensor(buffer.observations[t], dtype=th.float32)
            out, (h, c) = policy.lstm_critic(
                policy.extract_features(obs)[None], (h * keep, c * keep)
            )
            values[t] = policy.value_net(policy.mlp_extractor.forward_critic(out[0]))[:, 0]
    return values


@needs_model
@pytest.mark.parametrize("max_length", [300, 20])
def test_batched_critic_matches_a_stepwise_critic(max_length):
    # Values from the batched critic passes must equal a plain step-by-step critic, including
    # pieces split at max_trajectory_length (a second wave) and episode resets.
    model = make_model(
        n_steps=96,
        max_trajectory_length=max_length,
        learning_rate=0.0,
        env_kwargs={"min_pelvis_height": -10.0, "max_tilt": 10.0},
    )
    th.nn.init.normal_(model.policy.value_net.weight, std=0.5)
    collect_one_rollout(model, 96)
    buffer = model.rollout_buffer
    np.testing.assert_allclose(buffer.values, _stepwise_critic_values(model, buffer), atol=1e-5)


@needs_model
def test_timeouts_are_bootstrapped():
    model = make_model(
        n_steps=64,
        env_kwargs={"min_pelvis_height": -10.0, "max_tilt": 10.0, "max_episode_steps": 20},
    )
    th.nn.init.constant_(model.policy.value_net.bias, 5.0)
    collect_one_rollout(model, 64)
    rewards = model.rollout_buffer.rewards
    # Per-step rewards lie in [0, 1]; at each timeout gamma * V(terminal) ~ 0.99 * 5 is added.
    assert rewards.max() > 4.0 and np.sum(rewards > 2.0) == 2 * 3


@needs_model
@pytest.mark.parametrize("vec_env", ["dummy", "actor-workers"])
def test_progress_lines_count_samples_at_rollout_ends(vec_env):
    import io
    import re

    from stable_baselines3.common.vec_env import DummyVecEnv

    from sb3_gaits.actor_workers import ActorWorkerVecEnv
    from sb3_gaits.callbacks import TrainingProgressCallback

    cls = {"dummy": DummyVecEnv, "actor-workers": ActorWorkerVecEnv}[vec_env]
    venv = VecNormalize(make_vec_env("CassieWalk-v0", n_envs=2, seed=0, vec_env_cls=cls))
    model = MirrorRecurrentPPO(
        "PDGainLstmPolicy", venv, n_steps=64, trajectories_per_batch=4, seed=0, policy_kwargs=SMALL
    )
    out = io.StringIO()
    try:
        model.learn(384, callback=TrainingProgressCallback(min_interval_s=0.0, stream=out))
    finally:
        venv.close()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("collecting the first rollout of 128 samples (from 0)")
    counts = [
        int(m.group(1).replace(",", ""))
        for m in map(re.compile(r"samples ([\d,]+) /").match, lines[1:])
    ]
    assert counts == [128, 256, 384]
    assert all("/ 384 " in line for line in lines[1:]) and lines[-1].count("(100.0%)") == 1
    rates = [
        float(re.search(r"([\d,.]+) samples/s", line).group(1).replace(",", ""))
        for line in lines[1:]
    ]
    assert all(rate > 0 for rate in rates)
    assert "ETA 0:00:00" in lines[-1]


@pytest.mark.parametrize("policy", ["MlpLstmPolicy", RecurrentActorCriticPolicy])
def test_the_algorithm_takes_only_its_own_policy_and_says_so_before_building(policy):
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    with pytest.raises(
        ValueError, match="trains PDGainLstmPolicy .*valid aliases: PDGainLstmPolicy"
    ):
        MirrorRecurrentPPO(policy, "CartPole-v1")
