import numpy as np
import pytest

from sb3_gaits.rewards import (
    GAITS,
    Measurements,
    RewardWeights,
    compose_reward,
    multi_gait_reward,
    omega,
    q_action_diff,
    q_foot_force,
    q_foot_speed,
    q_hop_symmetry,
    q_orientation,
    q_pelvis_acc,
    q_speed_error,
    q_standing_cost,
    q_torque,
    single_gait_reward,
)


def test_kernels_match_appendix_table():
    assert q_foot_force([0.0, 0.0, 10.0]) == pytest.approx(1 - np.exp(-1.0))
    assert q_foot_force([3.0, 4.0, 0.0], omega=0.5) == pytest.approx(1 - np.exp(-0.125))
    # A force scale s gives 1 - exp(-(|f| / s)^2); the default is the Appendix's 10 N.
    assert q_foot_force([0.0, 60.0, 80.0], scale=100.0) == pytest.approx(1 - np.exp(-1.0))
    assert q_foot_force([0.0, 0.0, 150.0]) > 1 - 1e-12  # saturated at a share of the weight
    assert q_foot_force([0.0, 0.0, 150.0], scale=100.0) == pytest.approx(1 - np.exp(-2.25))
    # An exponent p gives 1 - exp(-omega (|f| / s)^p): p = 1 charges a light load sooner.
    light = [0.0, 30.0, 40.0]  # 50 N
    assert q_foot_force(light, scale=150.0, exponent=1.0) == pytest.approx(1 - np.exp(-1 / 3))
    assert q_foot_force(light, 0.5, 150.0, 1.0) == pytest.approx(1 - np.exp(-1 / 6))
    assert q_foot_force(light, scale=150.0, exponent=2.0) == pytest.approx(1 - np.exp(-1 / 9))
    assert q_foot_force(light, scale=150.0, exponent=1.5) == pytest.approx(
        1 - np.exp(-((1 / 3) ** 1.5))
    )
    assert q_foot_speed([0.0, 0.5, 0.0]) == pytest.approx(1 - np.exp(-0.5))
    assert q_speed_error(1.0, 0.75) == pytest.approx(1 - np.exp(-0.5))
    # A speed error scale s gives 1 - exp(-omega |error| / s); the default is the rate 2.
    assert q_speed_error(1.5, 0.0, scale=1.0) == pytest.approx(1 - np.exp(-1.5))
    assert q_speed_error(1.5, 0.0, omega=0.5, scale=2.0) == pytest.approx(1 - np.exp(-0.375))
    assert q_orientation([1, 0, 0, 0], [1, 0, 0, 0]) == pytest.approx(0.0)
    assert q_orientation([1, 0, 0, 0], [-1, 0, 0, 0]) == pytest.approx(0.0)
    half_turn_z = [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]
    assert q_orientation(half_turn_z, [1, 0, 0, 0]) == pytest.approx(1 - np.exp(-1.5))
    assert q_action_diff(np.ones(4) * 0.1, np.zeros(4)) == pytest.approx(1 - np.exp(-1.0))
    assert q_torque([30.0, 40.0]) == pytest.approx(1 - np.exp(-2.5))
    assert q_pelvis_acc([0, 0, 2.0], [0, 3.0, 4.0]) == pytest.approx(1 - np.exp(-0.7))
    assert q_standing_cost(0.1, 0.01) == pytest.approx(1 - np.exp(-0.3))


def test_terms_take_one_steps_values_as_lists_or_arrays():
    force = [3.0, 4.0, 0.0]
    assert q_foot_force(np.array(force), 0.5) == q_foot_force(force, 0.5)
    assert isinstance(q_torque(np.array([30.0, 40.0])), float)
    with pytest.raises(ValueError):  # a quaternion against a 3-vector
        q_orientation([1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0])


def test_omega_regions():
    assert omega(0.0) < 1e-3
    assert omega(0.35) > 0.99 and omega(0.7) > 0.99
    assert omega(0.15) == pytest.approx(0.5)


def test_hop_symmetry_active_only_when_offsets_match():
    assert q_hop_symmetry(0.3, 0.0, 0.0) == pytest.approx(1 - np.exp(-0.3))
    assert q_hop_symmetry(0.3, 0.0, 0.25) < 0.01


def _measurements(**over):
    base = dict(
        foot_force=(0.9, 0.1),
        foot_speed=(0.2, 0.7),
        x_speed=0.3,
        y_speed=0.1,
        orientation=0.05,
        action_diff=0.2,
        torque=0.6,
        pelvis_acc=0.3,
        hop_symmetry=0.4,
        standing_cost=0.5,
    )
    base.update(over)
    return Measurements(**base)


@pytest.mark.parametrize("name", sorted(GAITS))
@pytest.mark.parametrize("phi", [0.0, 0.13, 0.5, 0.77])
def test_components_sum_to_total(name, phi):
    coef = GAITS[name].expected_coefficients(phi)
    m = _measurements()
    single = single_gait_reward(coef, m)
    assert sum(single.components.values()) == pytest.approx(single.total)
    multi = multi_gait_reward(coef, m, locomotion_weight=0.8)
    assert sum(multi.components.values()) == pytest.approx(multi.total)
    assert set(multi.components) - set(single.components) == {"standing_cost", "hop_symmetry"}


def test_single_gait_reward_formula():
    coef = np.array([[-1.0, 0.0], [0.0, -1.0]])  # left in swing, right in stance
    m = _measurements()
    r = single_gait_reward(coef, m, RewardWeights())
    # Groups are means of their terms (composition module docstring).
    expected = (
        1.0 + 0.4 * (-0.9 - 0.7) / 2 + 0.3 * -(0.3 + 0.1 + 0.05) / 3 + 0.1 * -(0.2 + 0.6 + 0.3) / 3
    )
    assert r.total == pytest.approx(expected)
    assert r.components["foot_force_left"] == pytest.approx(-0.4 * 0.9 / 2)
    assert r.components["foot_speed_left"] == 0.0
    assert r.components["bias"] == 1.0


def test_multi_gait_transition_penalties():
    coef = np.zeros((2, 2))
    m = _measurements()
    standing = multi_gait_reward(coef, m, locomotion_weight=0.0)
    assert standing.components["standing_cost"] == pytest.approx(-0.1 * 0.5)
    assert standing.components["hop_symmetry"] == pytest.approx(-0.1 * 0.4)
    walking = multi_gait_reward(coef, m, locomotion_weight=1.0)
    assert walking.components["standing_cost"] == 0.0


def test_perfect_step_earns_the_bias_and_any_cost_lowers_it():
    coef = GAITS["walk"].expected_coefficients(0.2)
    perfect = Measurements((0.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert single_gait_reward(coef, perfect).total == pytest.approx(1.0)
    assert single_gait_reward(coef, _measurements()).total < 1.0


def test_compose_rejects_duplicate_names():
    with pytest.raises(ValueError, match="twice"):
        compose_reward(1.0, [("a", 1.0, 1.0), ("a", 1.0, 2.0)])


@pytest.mark.parametrize("name", sorted(GAITS))
def test_reward_bounded_by_zero_and_one(name):
    # The Appendix's stated bound: every step's reward lies in [0, 1], worst measurements
    # included, so that ending an episode never pays.
    rng = np.random.default_rng(0)
    gait = GAITS[name]
    for phi in rng.uniform(0, 1, 50):
        coef = gait.expected_coefficients(phi)
        worst = Measurements((1.0, 1.0), (1.0, 1.0), 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
        for m in (worst, _measurements()):
            assert 0.0 <= single_gait_reward(coef, m).total <= 1.0
            for w in (0.0, 0.5, 1.0):
                assert -1e-12 <= multi_gait_reward(coef, m, w).total <= 1.0


def test_step_measurements_are_the_appendix_kernels_by_hand():
    from sb3_gaits.rewards import step_measurements

    q = step_measurements(
        foot_force=np.array([[0.0, 60.0, 80.0], [0.0, 0.0, 0.0]]),  # |f| = 100 N, 0
        foot_velocity=np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0]]),  # 0, |v| = 0.5 m/s
        command=np.array([1.0, 0.0]),
        pelvis_velocity=np.array([0.75, 0.1, 0.0]),
        pelvis_orientation=np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]),
        target_orientation=np.array([1.0, 0, 0, 0]),
        action=np.full(4, 0.1),
        previous_action=np.zeros(4),  # ||a - a'|| = 0.2
        torque=np.array([30.0, 40.0]),  # ||tau|| = 50
        angular_velocity=np.array([0, 0, 2.0]),
        linear_acceleration=np.array([0, 3.0, 4.0]),  # 2 + 5
        omega=0.5,
        foot_force_scale=100.0,
        speed_error_scale=1.0,
    )
    by_hand = [
        1 - np.exp(-0.5 * 1.0),  # 0.5 * (100 / 100)^2
        0.0,
        0.0,
        1 - np.exp(-2 * 0.5 * 0.25),
        1 - np.exp(-0.5 * 0.25 / 1.0),
        1 - np.exp(-0.5 * 0.1 / 1.0),
        1 - np.exp(-3 * 0.5),  # a quarter turn: (q . q_des)^2 = 1/2
        1 - np.exp(-5 * 0.2),
        1 - np.exp(-0.05 * 50),
        1 - np.exp(-0.1 * 7),
    ]
    np.testing.assert_allclose(q, by_hand, rtol=1e-12, atol=1e-15)
    m = Measurements.from_array(q)
    assert m.foot_speed == (q[2], q[3]) and m.pelvis_acc == q[9]


def _standing_step(**kwargs):
    from sb3_gaits.rewards import step_measurements

    return step_measurements(
        foot_force=np.array([[0.0, 0.0, 150.0], [0.0, 0.0, 20.0]]),
        foot_velocity=np.array([[0.2, 0.0, 0.1], [0.0, 0.3, 0.0]]),
        command=np.zeros(2),
        pelvis_velocity=np.array([0.2, -0.05, 0.0]),
        pelvis_orientation=np.array([1.0, 0, 0, 0]),
        target_orientation=np.array([1.0, 0, 0, 0]),
        action=np.full(4, 0.1),
        previous_action=np.zeros(4),
        torque=np.array([30.0, 40.0]),
        angular_velocity=np.array([0, 0, 0.5]),
        linear_acceleration=np.array([0, 1.0, 0.0]),
        foot_force_scale=100.0,
        **kwargs,
    )


def test_terms_left_out_of_omega_scaled_keep_their_weight_in_the_standing_region():
    moving, standing = _standing_step(omega=1.0), _standing_step(omega=0.0)
    # The Appendix: omega ~ 0 switches the feet and the speed errors off, nothing else.
    np.testing.assert_array_equal(standing[:6], 0.0)
    assert (moving[:6] > 0).all()
    np.testing.assert_array_equal(standing[6:], moving[6:])
    held = _standing_step(omega=0.0, omega_scaled=("foot_force",))
    np.testing.assert_array_equal(held[:2], 0.0)  # the force still goes unmeasured
    np.testing.assert_array_equal(held[2:], moving[2:])  # feet and pelvis held still
    only_speed = _standing_step(omega=0.0, omega_scaled=["foot_force", "foot_speed"])
    np.testing.assert_array_equal(only_speed[:4], 0.0)
    np.testing.assert_array_equal(only_speed[4:], moving[4:])


@pytest.mark.parametrize(
    ("names", "message"),
    [
        ("x_speed", "a list of term names"),
        (["pelvis_speed"], "'pelvis_speed' is not one of them"),
        (["x_speed", "x_speed"], "at most once"),
        ([1.0], "a list of term names"),
        (5, "a list of term names"),
    ],
)
def test_bad_omega_scaled_is_refused_with_the_valid_names(names, message):
    from sb3_gaits.rewards import OMEGA_SCALED_TERMS, check_omega_scaled

    with pytest.raises(ValueError, match=message) as error:
        check_omega_scaled(names)
    assert all(name in str(error.value) for name in OMEGA_SCALED_TERMS)


def test_reward_weights_from_a_mapping():
    weights = RewardWeights.coerce({"cmd": 0.5})
    assert weights == RewardWeights(cmd=0.5) and weights.bipedal == RewardWeights().bipedal
    assert RewardWeights.coerce(None) == RewardWeights()
    coef = np.array([[-1.0, 0.0], [0.0, -1.0]])
    m = _measurements()
    stronger = single_gait_reward(coef, m, {"cmd": 0.5})
    assert stronger.components["x_speed"] == pytest.approx(-0.5 * 0.3 / 3)
    assert stronger.total < single_gait_reward(coef, m).total
    with pytest.raises(ValueError, match=r"unknown reward weight\(s\) \['speed'\]; valid names"):
        RewardWeights.coerce({"speed": 0.5})
    with pytest.raises(ValueError, match="cmd must be a finite number >= 0"):
        RewardWeights(cmd=-0.1)
    with pytest.raises(ValueError, match="bipedal must be a finite number"):
        RewardWeights.coerce({"bipedal": float("nan")})
    with pytest.raises(ValueError, match="must be a RewardWeights, a mapping"):
        RewardWeights.coerce(0.5)
