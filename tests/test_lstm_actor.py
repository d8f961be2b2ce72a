"""The numpy copy of the actor that rollout workers step (no simulator needed)."""

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from torch import nn

from sb3_gaits.policies import PDGainLstmPolicy

OBS_DIM, ACT_DIM = 12, 5


def make_policy(**kwargs) -> PDGainLstmPolicy:
    th.manual_seed(0)
    policy = PDGainLstmPolicy(
        spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32),
        spaces.Box(-1.0, 1.0, (ACT_DIM,), np.float32),
        lambda _: 1e-4,
        lstm_hidden_size=16,
        **kwargs,
    )
    nn.init.normal_(policy.action_net.weight, std=0.5)  # the head starts at zero
    nn.init.normal_(policy.action_net.bias, std=0.5)
    return policy


@pytest.mark.parametrize("kwargs", [{}, {"net_arch": dict(pi=[8, 8], vf=[])}, {"n_lstm_layers": 3}])
def test_numpy_actor_steps_as_the_torch_actor(kwargs):
    policy = make_policy(**kwargs)
    actor = policy.actor_copy()
    layers = policy.lstm_actor.num_layers
    rng = np.random.default_rng(0)
    state_t = (th.zeros(layers, 1, 16), th.zeros(layers, 1, 16))
    state_n = (np.zeros((layers, 16), np.float32), np.zeros((layers, 16), np.float32))
    for _ in range(30):
        obs = rng.normal(0, 2, OBS_DIM).astype(np.float32)
        with th.no_grad():
            mean_t, state_t = policy.actor_step(th.as_tensor(obs)[None], state_t)
        mean_n, state_n = actor.step(obs, state_n)
        np.testing.assert_allclose(mean_n, mean_t[0].numpy(), atol=2e-6)
        np.testing.assert_allclose(state_n[0], state_t[0][:, 0].numpy(), atol=2e-6)
        np.testing.assert_allclose(state_n[1], state_t[1][:, 0].numpy(), atol=2e-6)
    assert abs(mean_n).max() > 0.1  # the comparison was not between zeros


def test_the_copy_keeps_the_weights_of_its_moment():
    policy = make_policy()
    actor = policy.actor_copy()
    zero = (np.zeros((2, 16), np.float32), np.zeros((2, 16), np.float32))
    obs = np.ones(OBS_DIM, np.float32)
    before, _ = actor.step(obs, zero)
    with th.no_grad():
        policy.action_net.bias.add_(1.0)
    after, _ = actor.step(obs, zero)
    np.testing.assert_array_equal(before, after)


def test_samples_have_the_fixed_std_and_their_log_probabilities():
    policy = make_policy()
    actor = policy.actor_copy()
    mean = np.linspace(-0.5, 0.5, ACT_DIM).astype(np.float32)
    rng = np.random.default_rng(1)
    draws = [actor.sample(mean, rng) for _ in range(20000)]
    actions = np.stack([a for a, _ in draws])
    np.testing.assert_allclose(actions.std(axis=0), np.exp(-1.0), rtol=0.03)
    np.testing.assert_allclose(actions.mean(axis=0), mean, atol=0.01)
    std = th.exp(policy.log_std.detach())
    for action, log_prob in draws[:5]:
        expected = th.distributions.Normal(th.as_tensor(mean), std).log_prob(th.as_tensor(action))
        assert log_prob == pytest.approx(float(expected.sum()), abs=1e-4)


def test_a_layer_it_cannot_copy_is_named():
    policy = make_policy(net_arch=dict(pi=[8], vf=[]), activation_fn=nn.SiLU)
    with pytest.raises(ValueError, match="cannot copy a SiLU layer"):
        policy.actor_copy()
