"""The mirror maps on their own (no simulator)."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_gaits.envs.mirror import SignedPermutation, mirror_normalized, swap_halves


def test_signed_permutation_rejects_what_is_not_one():
    with pytest.raises(ValueError, match="permutation"):
        SignedPermutation([0, 0, 1], [1, 1, 1])
    with pytest.raises(ValueError, match="same length"):
        SignedPermutation([0, 1], [1, 1, 1])
    with pytest.raises(ValueError, match="size 4"):
        swap_halves(4)(np.zeros(3))


def test_concatenated_maps_act_on_their_own_blocks():
    m = SignedPermutation.concatenate([swap_halves(2), SignedPermutation([0], [-1])])
    np.testing.assert_array_equal(m(np.array([[1.0, 2.0, 3.0]])), [[2.0, 1.0, -3.0]])


def test_mirror_normalized_mirrors_in_raw_units():
    # Running statistics that differ per entry, as the two legs' do after training.
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]))
    venv.obs_rms.mean = np.array([1.0, -2.0, 0.5])
    venv.obs_rms.var = np.array([4.0, 0.25, 1.0])
    mirror = SignedPermutation([1, 0, 2], [1, 1, -1])
    raw = np.random.default_rng(0).normal(size=(6, 3))
    normalized = venv.normalize_obs(raw)

    got = mirror_normalized(mirror, normalized, venv)
    np.testing.assert_allclose(got, venv.normalize_obs(mirror(raw)), atol=1e-5)
    assert got.dtype == np.float32
    # Mirroring the normalized vector directly would be a different (wrong) observation.
    assert not np.allclose(mirror(normalized), got, atol=0.1)
    np.testing.assert_allclose(mirror_normalized(mirror, raw, None), mirror(raw), atol=1e-6)
    # A VecNormalize that leaves observations alone passes them through as raw ones.
    venv.norm_obs = False
    np.testing.assert_allclose(mirror_normalized(mirror, raw, venv), mirror(raw), atol=1e-6)
