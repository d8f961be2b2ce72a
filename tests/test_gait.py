import numpy as np
import pytest

from sb3_gaits.rewards import GAITS, GaitSpec, Phase, make_gait, symmetric_gait, two_beat_gait

CYCLE = (np.arange(1000) + 0.5) / 1000


def _swing_intervals(stance: np.ndarray) -> int:
    """Number of contiguous swing stretches of a periodic boolean stance schedule."""
    swing = ~stance
    return int(np.sum(swing & ~np.roll(swing, 1)))


def test_presets_exist():
    assert set(GAITS) == {"stand", "walk", "run", "hop", "gallop", "skip"}


@pytest.mark.parametrize("name", sorted(GAITS))
def test_table_matches_exact(name):
    gait = GAITS[name]
    phi = np.random.default_rng(1).uniform(-2, 3, 2000)
    np.testing.assert_allclose(
        gait.expected_coefficients(phi), gait.exact_expected_coefficients(phi), atol=1e-4
    )
    assert gait.expected_coefficients(phi).shape == (2000, 2, 2)
    assert gait.expected_coefficients(0.3).shape == (2, 2)


@pytest.mark.parametrize("name", sorted(GAITS))
def test_table_samples_are_the_exact_coefficients(name):
    from sb3_gaits.rewards.gait import TABLE_SIZE

    gait = GAITS[name]
    grid = np.arange(TABLE_SIZE + 1) / TABLE_SIZE
    np.testing.assert_allclose(
        gait.coefficient_table, gait.exact_expected_coefficients(grid), rtol=0, atol=1e-12
    )


def test_table_accurate_at_high_kappa():
    gait = two_beat_gait(0.4, 0.0, 0.5, kappa=100.0)
    phi = np.random.default_rng(2).uniform(0, 1, 4000)
    np.testing.assert_allclose(
        gait.expected_coefficients(phi), gait.exact_expected_coefficients(phi), atol=1e-4
    )


@pytest.mark.parametrize("name", sorted(GAITS))
def test_coefficients_in_range_and_each_foot_penalized_somewhere(name):
    coef = GAITS[name].expected_coefficients(CYCLE)
    assert np.all(coef <= 1e-12) and np.all(coef >= -1 - 1e-12)
    # Two-phase gaits: force and speed coefficients are complementary, summing to -1.
    np.testing.assert_allclose(coef.sum(axis=-1), -1.0, atol=1e-9)


def test_offset_shifts_the_right_foot():
    walk = GAITS["walk"]
    coef = walk.expected_coefficients(CYCLE)
    shifted = walk.expected_coefficients(CYCLE + 0.5)
    np.testing.assert_allclose(coef[:, 1], shifted[:, 0], atol=1e-9)


def test_walk_double_support_and_alternating():
    stance = GAITS["walk"].expected_stance(CYCLE)
    assert np.any(stance.all(axis=-1))  # double support
    assert not np.any((~stance).all(axis=-1))  # never both feet in the air
    assert np.any(stance[:, 0] & ~stance[:, 1]) and np.any(stance[:, 1] & ~stance[:, 0])
    # Alternating: each foot swings while the other stands.
    assert np.all(stance[~stance[:, 0], 1]) and np.all(stance[~stance[:, 1], 0])


def test_run_flight_and_alternating():
    stance = GAITS["run"].expected_stance(CYCLE)
    assert np.any((~stance).all(axis=-1))  # flight
    assert not np.any(stance.all(axis=-1))  # no double support
    assert np.all(~stance[stance[:, 0], 1])  # when left stands, right swings


def test_hop_feet_in_phase_with_flight():
    gait = GAITS["hop"]
    stance = gait.expected_stance(CYCLE)
    np.testing.assert_array_equal(stance[:, 0], stance[:, 1])
    assert np.any((~stance).all(axis=-1))
    coef = gait.expected_coefficients(CYCLE)
    np.testing.assert_allclose(coef[:, 0], coef[:, 1])


def test_skip_two_swings_per_foot():
    gait = GAITS["skip"]
    stance = gait.expected_stance(CYCLE)
    assert gait.ratios.shape == (2, 4)
    for foot in range(2):
        assert _swing_intervals(stance[:, foot]) == 2
    assert np.any((~stance).all(axis=-1))  # the hops have flight


def test_gallop_asymmetric_with_one_flight():
    stance = GAITS["gallop"].expected_stance(CYCLE)
    flight = (~stance).all(axis=-1)
    assert np.any(flight) and np.any(stance.all(axis=-1))
    assert _swing_intervals(~flight) == 1  # one flight stretch per cycle


def test_stand_has_no_swing():
    gait = GAITS["stand"]
    assert gait.expected_stance(CYCLE).all()
    coef = gait.expected_coefficients(CYCLE)
    np.testing.assert_allclose(coef[..., 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(coef[..., 1], -1.0, atol=1e-12)
    assert gait.swing_ratio == 0.0


def test_ratios_clock_and_duty():
    walk = GAITS["walk"]
    np.testing.assert_allclose(walk.ratios, [[0.4, 0.6], [0.4, 0.6]])
    np.testing.assert_allclose(walk.duty_factor(), [0.6, 0.6])
    np.testing.assert_allclose(walk.clock(0.25), [1.0, -1.0], atol=1e-12)
    assert walk.clock(np.zeros(5)).shape == (5, 2)


def test_wrapping_phases_equal_unwrapped():
    a = symmetric_gait([Phase.stance(0.6, 0.2), Phase.swing(0.2, 0.6)], 0.0, 0.5)
    b = symmetric_gait([Phase.stance(0.6, 1.2), Phase.swing(0.2, 0.6)], 0.0, 0.5)
    np.testing.assert_allclose(
        a.exact_expected_coefficients(CYCLE), b.exact_expected_coefficients(CYCLE)
    )


def test_make_gait():
    assert make_gait("walk") is GAITS["walk"]
    spec = two_beat_gait(0.45, 0.1, 0.6)
    assert make_gait(spec) is spec
    with pytest.raises(ValueError, match="gallop, hop, run, skip, stand, walk"):
        make_gait("moonwalk")
    with pytest.raises(ValueError, match="GaitSpec"):
        make_gait(3)


@pytest.mark.parametrize("ratio", [0.0, 1.0, -0.2, 1.5])
def test_two_beat_ratio_must_be_inside_unit_interval(ratio):
    with pytest.raises(ValueError, match=r"swing_ratio must lie in \(0, 1\)"):
        two_beat_gait(ratio, 0.0, 0.5)


def test_malformed_specs():
    with pytest.raises(ValueError, match="do not tile"):
        symmetric_gait([Phase.swing(0.0, 0.4), Phase.stance(0.5, 1.0)], 0.0, 0.5)
    with pytest.raises(ValueError, match="do not tile"):
        symmetric_gait(
            [Phase.swing(0.0, 0.4), Phase.stance(0.4, 0.9), Phase.swing(0.9, 0.5)], 0.0, 0.5
        )
    with pytest.raises(ValueError, match="kappa"):
        two_beat_gait(0.4, 0.0, 0.5, kappa=0.0)
    with pytest.raises(ValueError, match="same number of phases"):
        GaitSpec(((Phase.stance(0.0, 1.0),), (Phase.swing(0.0, 0.5), Phase.stance(0.5, 1.0))))
    with pytest.raises(ValueError, match="period"):
        two_beat_gait(0.4, 0.0, 0.5, period=0.0)
    with pytest.raises(ValueError, match="start must lie"):
        Phase.swing(1.2, 1.5)
    with pytest.raises(ValueError, match="no phases"):
        symmetric_gait([], 0.0, 0.5)


@pytest.mark.parametrize("name", sorted(GAITS))
def test_scalar_paths_match_vector_paths(name):
    gait = GAITS[name]
    for phi in np.random.default_rng(0).uniform(0, 1, 50):
        np.testing.assert_array_equal(
            gait.expected_stance(float(phi)), gait.expected_stance(np.array([phi]))[0]
        )
        np.testing.assert_allclose(
            gait.expected_coefficients(float(phi)), gait.expected_coefficients(np.array([phi]))[0]
        )
