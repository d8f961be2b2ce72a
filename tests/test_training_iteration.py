"""The training iteration gives the parameters recorded before the algorithm's split."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent / "reference"))
from training_iteration import RECORD, VEC_ENVS, train_one_iteration  # noqa: E402

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
    ),
]


@pytest.mark.parametrize("vec_env", list(VEC_ENVS))
def test_a_fixed_seed_iteration_reproduces_the_recorded_parameters(vec_env):
    recorded = np.load(RECORD)
    result = train_one_iteration(vec_env)
    expected = {k: recorded[k] for k in recorded.files if k.startswith(f"{vec_env}/")}
    assert sorted(result) == sorted(expected)
    for name, value in expected.items():
        np.testing.assert_allclose(result[name], value, rtol=1e-5, atol=1e-6, err_msg=name)
    # The iteration did move the policy: the record is not the initial parameters.
    assert np.abs(expected[f"{vec_env}/action_net.weight"]).max() > 0
