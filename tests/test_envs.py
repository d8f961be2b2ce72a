import os

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import sb3_gaits
from sb3_gaits.envs import ENV_IDS, CassieEnv
from sb3_gaits.envs.cassie import (
    GAIN_SCALE,
    NEUTRAL_D_GAIN,
    NEUTRAL_P_GAIN,
    NEUTRAL_POSE,
    TARGET_SCALE,
)
from sb3_gaits.rewards import GAITS

pytestmark = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)


def run(env, actions, seed=0):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append(obs)
        if terminated or truncated:
            break
    return np.array(out)


def test_registered_ids():
    assert {"CassieGait-v0", "CassieMultiGait-v0", "CassieWalk-v0", "CassieSkip-v0"} <= set(ENV_IDS)
    assert set(ENV_IDS) <= set(gym.registry)
    env = gym.make("CassieGait-v0")
    assert env.spec.max_episode_steps == 300
    env.close()


def test_make_with_module_prefix_imports_the_plugin():
    env = gym.make("sb3_gaits:CassieGait-v0", gait="skip")
    assert env.get_wrapper_attr("gait") is GAITS["skip"]
    assert env.observation_space.shape == (37 + 8 + 2,)
    env.close()


@pytest.mark.parametrize(
    "env_id,kwargs",
    [("CassieGait-v0", {"gait": g}) for g in GAITS]
    + [("CassieMultiGait-v0", {}), ("CassieHop-v0", {})],
)
def test_check_env(env_id, kwargs):
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, **kwargs)
    gym_check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=True)
    env.close()


def test_unknown_gait_lists_valid_names():
    with pytest.raises(ValueError, match="valid gaits are gallop, hop, run, skip, stand, walk"):
        gym.make("CassieGait-v0", gait="moonwalk")


def test_seeding_is_deterministic():
    env = gym.make("CassieGait-v0", gait="walk")
    actions = np.random.default_rng(0).uniform(-0.5, 0.5, (40, 30))
    a, b = run(env, actions, seed=7), run(env, actions, seed=7)
    np.testing.assert_array_equal(a, b)
    c = run(env, actions, seed=8)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_moving_start_gives_the_pelvis_a_share_of_the_command():
    command = np.array([1.0, 0.2])
    moving = gym.make("CassieWalk-v0", command=tuple(command), moving_start_prob=1.0)
    still = gym.make("CassieWalk-v0", command=tuple(command))
    shares = []
    for seed in range(6):
        _, info = moving.reset(seed=seed)
        _, info_still = still.reset(seed=seed)
        # The same start plus a velocity along the command (reset noise: +-0.02 m/s).
        extra = (
            info["step_record"].pelvis_velocity[:2] - info_still["step_record"].pelvis_velocity[:2]
        )
        share = extra[0] / command[0]
        np.testing.assert_allclose(extra, share * command, atol=1e-9)
        assert 0.0 <= share <= 1.0
        shares.append(share)
    assert np.ptp(shares) > 0.2  # a fresh share every episode
    # Off (the default), the episodes are those of an env without the argument.
    off = gym.make("CassieWalk-v0", command=tuple(command), moving_start_prob=0.0)
    np.testing.assert_array_equal(off.reset(seed=3)[0], still.reset(seed=3)[0])
    with pytest.raises(ValueError, match=r"moving_start_prob must be in \[0, 1\]"):
        gym.make("CassieWalk-v0", moving_start_prob=1.5)


@pytest.mark.parametrize("env_id", ["CassieGait-v0", "CassieMultiGait-v0"])
def test_reward_components_sum_to_reward_and_stay_in_unit_interval(env_id):
    env = gym.make(env_id)
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(60):
        _, reward, terminated, truncated, info = env.step(rng.uniform(-0.3, 0.3, 30))
        components = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert "reward_foot_force_left" in components and "reward_bias" in components
        assert sum(components.values()) == pytest.approx(reward, abs=1e-12)
        assert 0.0 <= reward <= 1.0
        assert isinstance(reward, float)
        if terminated or truncated:
            env.reset()
    if env_id == "CassieMultiGait-v0":
        assert {"reward_standing_cost", "reward_hop_symmetry"} <= set(info)


def test_upright_robot_earns_more_than_a_fallen_one():
    # Falling must never pay: a step's reward is >= 0 and a fall ends the episode, and the
    # reward of the neutral robot in its first steps is well above zero.
    env = gym.make("CassieGait-v0", gait="walk", dynamics_randomization=False)
    env.reset(seed=0)
    _, reward, terminated, _, _ = env.step(np.zeros(30))
    assert not terminated and reward > 0.5


def test_zero_action_holds_neutral_pose_and_gains():
    env = CassieEnv(dynamics_randomization=False)
    env.reset(seed=0)
    env.step(np.zeros(30))
    m = env.model
    np.testing.assert_allclose(env.data.ctrl, NEUTRAL_POSE)
    np.testing.assert_allclose(m.actuator_gainprm[:, 0] * m.actuator_gear[:, 0], NEUTRAL_P_GAIN)
    np.testing.assert_allclose(
        -m.actuator_biasprm[:, 2] * m.actuator_gear[:, 0] ** 2, NEUTRAL_D_GAIN
    )


@pytest.mark.parametrize("leg_scale", [None, (0.3, 0.5, 1.2, 1.5, 0.8)])
def test_pd_law_and_torque_limits(leg_scale):
    kwargs = {} if leg_scale is None else {"target_scale": leg_scale}
    env = CassieEnv(dynamics_randomization=False, **kwargs)
    env.reset(seed=0)
    action = np.random.default_rng(0).uniform(-1, 1, 30)
    env.step(action)
    m, d = env.model, env.data
    mujoco.mj_forward(m, d)
    q, qd = d.qpos[env._motor_qpos], d.qvel[env._motor_qvel]
    p = NEUTRAL_P_GAIN * (1 + GAIN_SCALE * action[10:20])
    dg = NEUTRAL_D_GAIN * (1 + GAIN_SCALE * action[20:30])
    scale = TARGET_SCALE if leg_scale is None else np.tile(leg_scale, 2)
    target = NEUTRAL_POSE + scale * action[:10]
    np.testing.assert_allclose(d.ctrl, target)
    limit = m.actuator_ctrlrange[:, 1] * m.actuator_gear[:, 0]
    expected = np.clip(p * (target - q) - dg * qd, -limit, limit)
    np.testing.assert_allclose(
        d.actuator_force * m.actuator_gear[:, 0], expected, rtol=1e-9, atol=1e-9
    )
    assert np.all(p > 0) and np.all(dg > 0)


@pytest.mark.parametrize(
    "bad", [(1.0, 1.0, 1.0, 1.0), (0.4, 0.4, 1.0, -1.0, 1.0), [0.4] * 4 + [np.nan]]
)
def test_target_scale_must_be_five_positive_ranges(bad):
    with pytest.raises(ValueError, match="target_scale must be 5 finite positive ranges"):
        CassieEnv(target_scale=bad)


def test_learn_gains_false_gives_ten_targets():
    env = gym.make("CassieGait-v0", learn_gains=False)
    assert env.action_space.shape == (10,)
    env.reset(seed=0)
    env.step(np.zeros(10))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(30))


def test_actions_are_clipped():
    env = CassieEnv(dynamics_randomization=False)
    a = run(env, [np.full(30, 5.0)] * 3)
    b = run(env, [np.full(30, 1.0)] * 3)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    "bad", [np.full(30, np.nan), np.zeros(29), np.zeros((2, 30)), np.r_[np.zeros(29), np.inf]]
)
def test_bad_action_raises_and_leaves_the_simulation_untouched(bad):
    env = gym.make("CassieGait-v0")
    env.reset(seed=0)
    base = env.unwrapped
    qpos, time = base.data.qpos.copy(), base.data.time
    with pytest.raises(ValueError, match="action"):
        env.step(bad)
    np.testing.assert_array_equal(base.data.qpos, qpos)
    assert base.data.time == time


def test_physics_blowup_terminates_with_flag_and_finite_observation():
    env = gym.make("CassieGait-v0")
    env.reset(seed=0)
    env.unwrapped.data.qvel[:] = 1e12
    obs, reward, terminated, truncated, info = env.step(np.zeros(30))
    assert terminated and info["physics_error"]
    assert np.all(np.isfinite(obs)) and np.isfinite(reward) and reward == 0.0


def test_fall_terminates_with_flag():
    env = gym.make("CassieGait-v0", dynamics_randomization=False)
    env.reset(seed=0)
    steps, terminated = 0, False
    while not terminated and steps < 300:
        _, _, terminated, _, info = env.step(np.zeros(30))
        steps += 1
    # The neutral pose does not balance (knees buckle): it falls within about 1.5 s.
    assert terminated and info["fell"] and not info["physics_error"] and steps < 120


def test_randomization_draws_per_reset_and_never_drifts():
    env = CassieEnv(dynamics_randomization=True)
    nominal = CassieEnv(dynamics_randomization=False)
    nominal.reset(seed=0)
    frictions, masses = [], []
    for seed in range(20):
        _, info = env.reset(seed=seed)
        frictions.append(info["dynamics"]["friction"])
        ratio = env.model.body_mass[1:] / nominal.model.body_mass[1:]
        masses.append(ratio)
        assert np.all((ratio >= 0.5) & (ratio <= 1.5))
        damped = nominal.model.dof_damping > 0
        damping = env.model.dof_damping[damped] / nominal.model.dof_damping[damped]
        assert np.all((damping >= 0.3 - 1e-12) & (damping <= 4.0 + 1e-12))
        assert 0.35 <= info["dynamics"]["friction"] <= 1.1
        assert abs(info["dynamics"]["slope_roll"]) <= 0.03
        assert np.all(np.abs(env.encoder_offset) <= 0.05)
        assert 45 <= env.frame_skip <= 56
    assert len(set(frictions)) == 20
    # Each reset starts from the nominal model: the 20th draw is as spread as the first.
    assert np.std(masses[-1]) > 0.1
    env.randomizer.restore()
    np.testing.assert_array_equal(env.model.body_mass, nominal.model.body_mass)
    np.testing.assert_array_equal(env.model.dof_damping, nominal.model.dof_damping)


def test_encoder_offset_shows_in_observation():
    env = CassieEnv(dynamics_randomization=True)
    obs, _ = env.reset(seed=3)
    layout = env.observation_layout
    true = env.data.qpos[env._motor_qpos]
    np.testing.assert_allclose(
        obs[layout["motor_position"]] - true, env.encoder_offset[:10], atol=1e-6
    )


def test_command_fixed_and_sampled():
    env = gym.make("CassieGait-v0", command=(1.0, -0.2))
    obs, _ = env.reset(seed=0)
    layout = env.get_wrapper_attr("observation_layout")
    np.testing.assert_allclose(obs[layout["command"]], [1.0, -0.2])
    env = gym.make("CassieGait-v0")
    commands = {tuple(env.reset(seed=s)[0][layout["command"]]) for s in range(30)}
    assert len(commands) > 20 and (0.0, 0.0) in commands
    stand = gym.make("CassieGait-v0", gait="stand")
    np.testing.assert_allclose(stand.reset(seed=0)[0][layout["command"]], [0.0, 0.0])


def test_clock_advances_with_simulated_time():
    env = gym.make(
        "CassieGait-v0", gait="walk", random_start_phase=False, dynamics_randomization=False
    )
    obs, _ = env.reset(seed=0)
    layout = env.get_wrapper_attr("observation_layout")
    np.testing.assert_allclose(obs[layout["clock"]], [0.0, 0.0], atol=1e-6)  # sin(0), sin(pi)
    np.testing.assert_allclose(obs[layout["ratios"]], [0.4, 0.6, 0.4, 0.6], atol=1e-6)
    for _ in range(6):  # 6 steps of 25 ms = 0.15 s = a quarter of the 0.6 s cycle
        obs, *_ = env.step(np.zeros(30))
    np.testing.assert_allclose(obs[layout["clock"]], [1.0, -1.0], atol=1e-5)


def test_period_sets_the_cadence_and_keeps_the_phases():
    env = gym.make(
        "CassieWalk-v0", period=0.8, random_start_phase=False, dynamics_randomization=False
    )
    obs, _ = env.reset(seed=0)
    layout = env.get_wrapper_attr("observation_layout")
    gait = env.get_wrapper_attr("gait")
    assert gait.period == 0.8 != GAITS["walk"].period
    assert gait.phases == GAITS["walk"].phases
    np.testing.assert_allclose(obs[layout["ratios"]], [0.4, 0.6, 0.4, 0.6], atol=1e-6)
    for _ in range(8):  # 8 steps of 25 ms = 0.2 s = a quarter of the 0.8 s cycle
        obs, *_ = env.step(np.zeros(30))
    np.testing.assert_allclose(obs[layout["clock"]], [1.0, -1.0], atol=1e-5)


@pytest.mark.parametrize("period", [0.0, -0.8, float("nan")])
def test_bad_period_is_refused(period):
    with pytest.raises(ValueError, match="period"):
        gym.make("CassieWalk-v0", period=period)


def test_multi_gait_samples_gaits_and_observes_them():
    env = gym.make("CassieMultiGait-v0")
    layout = env.get_wrapper_attr("observation_layout")
    ratios, offsets = set(), set()
    for seed in range(25):
        obs, info = env.reset(seed=seed)
        swing = obs[layout["ratios"]][0]
        assert swing == pytest.approx(info["gait_swing_ratio"], abs=1e-6)
        ratios.add(round(float(swing), 3))
        offsets.add(round(float(info["gait_offsets"][1]), 3))
        if swing < 0.1:
            np.testing.assert_allclose(obs[layout["command"]], 0.0)
    assert any(r < 0.1 for r in ratios) and any(0.35 <= r <= 0.7 for r in ratios)
    assert {0.0, 0.5} <= offsets and len(offsets) > 3


def test_human_rendering_syncs_a_passive_viewer_at_reset_and_every_step(monkeypatch):
    # No display here: a stand-in for mujoco.viewer.launch_passive records what the env asks.
    from mujoco import viewer

    class FakeViewer:
        def __init__(self, model, data):
            self.model, self.data, self.syncs, self.closed = model, data, 0, False

        def sync(self):
            self.syncs += 1

        def close(self):
            self.closed = True

    launched = []
    monkeypatch.setattr(
        viewer, "launch_passive", lambda m, d: launched.append(FakeViewer(m, d)) or launched[-1]
    )
    env = gym.make("CassieGait-v0", render_mode="human")
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    base = env.unwrapped
    assert len(launched) == 1 and launched[0].model is base.model and launched[0].data is base.data
    assert launched[0].syncs == 1 + 3  # the reset and every step
    env.close()
    assert launched[0].closed


def test_rgb_array_rendering():
    env = gym.make("CassieGait-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 5
    env.close()


# --- mirroring ---------------------------------------------------------------------------------
def test_mirror_maps_are_involutions():
    env = gym.make("CassieGait-v0", gait="skip")
    mirror_obs = env.get_wrapper_attr("mirror_observation")
    mirror_act = env.get_wrapper_attr("mirror_action")
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(5, env.observation_space.shape[0]))
    act = rng.normal(size=(5, 30))
    np.testing.assert_array_equal(mirror_obs(mirror_obs(obs)), obs)
    np.testing.assert_array_equal(mirror_act(mirror_act(act)), act)
    assert not np.allclose(mirror_obs(obs), obs)
    layout = env.get_wrapper_attr("observation_layout")
    m = mirror_obs(obs)
    np.testing.assert_array_equal(m[:, layout["clock"]], obs[:, layout["clock"]][:, ::-1])
    np.testing.assert_array_equal(m[:, layout["command"]][:, 1], -obs[:, layout["command"]][:, 1])
    np.testing.assert_array_equal(m[:, layout["ratios"]][:, :4], obs[:, layout["ratios"]][:, 4:])


def _symmetric_start(base: CassieEnv):
    """Home pose with the right leg set to the exact mirror image of the left."""
    qpos = base._home_qpos.copy()
    mirrored, _ = base.mirror_state(qpos, np.zeros(base.model.nv))
    right = [i for i in range(base.model.njnt) if base.model.joint(i).name.startswith("right-")]
    for j in right:
        adr = base.model.jnt_qposadr[j]
        width = 4 if base.model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL else 1
        qpos[adr : adr + width] = mirrored[adr : adr + width]
    return qpos


def _mirror_rollouts(mirror_action):
    kwargs = dict(dynamics_randomization=False, reset_noise_scale=0.0, random_start_phase=False)
    gait = GAITS["skip"]  # asymmetric within a cycle: the two feet's clocks differ
    env_a = gym.make("CassieGait-v0", gait=gait, command=(0.5, 0.2), **kwargs)
    env_b = gym.make("CassieGait-v0", gait=gait.mirrored(), command=(0.5, -0.2), **kwargs)
    mirror_obs = env_a.get_wrapper_attr("mirror_observation")
    obs = []
    for env in (env_a, env_b):
        env.reset(seed=0)
        base = env.unwrapped
        base.data.qpos[:] = _symmetric_start(base)
        base.data.qvel[:] = 0.0
        mujoco.mj_forward(base.model, base.data)
    rng = np.random.default_rng(0)
    errors = []
    for _ in range(10):
        a = rng.uniform(-0.4, 0.4, 30)
        oa, *_ = env_a.step(a)
        ob, *_ = env_b.step(mirror_action(a))
        errors.append(np.abs(mirror_obs(oa) - ob).max())
        obs.append((oa, ob))
    return np.array(errors)


def test_mirror_maps_agree_with_the_physics():
    env = gym.make("CassieGait-v0")
    mirror_act = env.get_wrapper_attr("mirror_action")
    errors = _mirror_rollouts(mirror_act)
    # What remains is the model's own left-right asymmetry (see CassieEnv.mirror_state).
    assert errors.max() < 0.01, errors

    # The check has teeth: swapping legs without the hip roll/yaw sign flips breaks it.
    def swap_only(a):
        return np.concatenate([np.r_[a[5:10], a[0:5]], a[15:20], a[10:15], a[25:30], a[20:25]])

    assert _mirror_rollouts(swap_only).max() > 10 * max(errors.max(), 1e-3)


def test_mirror_state_is_consistent_with_kinematics():
    base = CassieEnv(dynamics_randomization=False)
    base.reset(seed=0)
    m, d = base.model, base.data
    rng = np.random.default_rng(0)
    d.qpos[base._motor_qpos] += rng.uniform(-0.2, 0.2, 10)
    mujoco.mj_kinematics(m, d)
    xpos = d.xpos.copy()
    qpos, _ = base.mirror_state(d.qpos.copy(), d.qvel.copy())
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    for b in range(1, m.nbody):
        name = m.body(b).name
        other = name.replace("left-", "R").replace("right-", "left-").replace("R", "right-")
        mirrored = xpos[m.body(other).id] * [1, -1, 1]
        np.testing.assert_allclose(d.xpos[b], mirrored, atol=1e-3)


def test_package_exports_env_ids():
    assert sb3_gaits.ENV_IDS is ENV_IDS


def test_reward_weights_as_an_env_keyword_mapping():
    # The form an rl-zoo config or --env-kwargs weights:"dict(cmd=0.5)" passes.
    env = gym.make("CassieWalk-v0", weights={"cmd": 0.5}, command=(1.0, 0.0))
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(30))
    q = env.get_wrapper_attr("measurements")(info)
    names = env.get_wrapper_attr("term_names")
    assert info["reward_x_speed"] == pytest.approx(-0.5 / 3 * q[names.index("x_speed")])
    with pytest.raises(ValueError, match="valid names"):
        gym.make("CassieWalk-v0", weights={"command": 0.5})


@pytest.mark.parametrize("env_id", ["CassieGait-v0", "CassieMultiGait-v0"])
def test_env_reward_equals_the_reward_library(env_id):
    from sb3_gaits.envs.multi_gait import foot_symmetry_error
    from sb3_gaits.rewards import (
        Measurements,
        multi_gait_reward,
        omega,
        q_hop_symmetry,
        q_standing_cost,
        single_gait_reward,
    )

    env = gym.make(env_id)
    env.reset(seed=2)
    rng = np.random.default_rng(2)
    for _ in range(30):
        gait = env.get_wrapper_attr("gait")
        _, reward, terminated, truncated, info = env.step(rng.uniform(-0.3, 0.3, 30))
        if terminated or truncated:
            break
        w = float(omega(gait.swing_ratio))
        # The measurements themselves are checked against the per-term kernels in
        # test_terms; here the composition is: the env's reward against the library's.
        q = env.get_wrapper_attr("measurements")(info)
        coef = gait.exact_expected_coefficients(info["phi"])
        if env_id == "CassieGait-v0":
            expected = single_gait_reward(coef, Measurements.from_array(q))
        else:
            err = foot_symmetry_error(info["step_record"].foot_position)
            m = Measurements.from_array(
                q, q_hop_symmetry(err, *gait.offsets), q_standing_cost(err, q[7])
            )
            expected = multi_gait_reward(coef, m, w)
        assert reward == pytest.approx(expected.total, abs=1e-4)
        for name, value in expected.components.items():
            assert info[f"reward_{name}"] == pytest.approx(value, abs=1e-4)


def test_foot_forces_sum_each_contact_on_its_foot():
    env = gym.make("CassieGait-v0", min_pelvis_height=-1.0, max_tilt=10.0)
    env.reset(seed=0)
    base = env.unwrapped
    m, d = base.model, base.data
    rng = np.random.default_rng(0)
    touched = 0
    for _ in range(120):
        env.step(rng.uniform(-0.5, 0.5, 30))
        expected, wrench = np.zeros((2, 3)), np.zeros(6)
        for i in range(d.ncon):
            bodies = m.geom_bodyid[d.contact.geom[i]]
            mujoco.mj_contactForce(m, d, i, wrench)
            world = d.contact.frame[i].reshape(3, 3).T @ wrench[:3]
            for foot, body in enumerate(base._foot_body):
                expected[foot] += world * (int(bodies[1] == body) - int(bodies[0] == body))
        np.testing.assert_allclose(base.foot_forces(), expected, atol=1e-9)
        touched += np.any(expected != 0)
    assert touched > 50


def test_foot_velocities_are_the_feet_centers_of_mass():
    env = gym.make("CassieGait-v0", min_pelvis_height=-1.0, max_tilt=10.0)
    env.reset(seed=1)
    base = env.unwrapped
    rng, res = np.random.default_rng(1), np.zeros(6)
    for _ in range(40):
        env.step(rng.uniform(-0.5, 0.5, 30))
        for foot, body in enumerate(base._foot_body):
            mujoco.mj_objectVelocity(base.model, base.data, mujoco.mjtObj.mjOBJ_BODY, body, res, 0)
            np.testing.assert_allclose(base.foot_velocities()[foot], res[3:], atol=1e-9)
    assert np.abs(base.foot_velocities()).max() > 0.01  # the feet did move


def test_foot_positions_are_in_the_pelvis_heading_frame():
    env = gym.make("CassieMultiGait-v0", gait="walk", min_pelvis_height=-1.0, max_tilt=10.0)
    env.reset(seed=4)
    base = env.unwrapped
    m, d = base.model, base.data
    rng = np.random.default_rng(4)
    for _ in range(20):
        env.step(rng.uniform(-0.5, 0.5, 30))
    mujoco.mj_kinematics(m, d)  # body positions of this qpos (a step leaves them one substep old)
    # The world offsets turned by minus the heading (the pelvis x axis projected on the floor).
    frame = np.zeros(9)
    mujoco.mju_quat2Mat(frame, d.qpos[3:7])
    heading = np.arctan2(frame[3], frame[0])
    c, s = np.cos(heading), np.sin(heading)
    unturn = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    world = d.xpos[base._foot_body] - d.qpos[0:3]
    feet = base._foot_positions()
    np.testing.assert_allclose(feet, world @ unturn.T, atol=1e-12)
    # Turning the whole robot about the vertical moves the feet in the world, not in its frame.
    turn = np.zeros(4)
    mujoco.mju_axisAngle2Quat(turn, np.array([0.0, 0.0, 1.0]), 0.9)
    mujoco.mju_mulQuat(d.qpos[3:7], turn, d.qpos[3:7].copy())
    mujoco.mj_kinematics(m, d)
    assert not np.allclose(d.xpos[base._foot_body] - d.qpos[0:3], world, atol=1e-3)
    np.testing.assert_allclose(base._foot_positions(), feet, atol=1e-9)


def test_skipping_sensors_in_substeps_leaves_trajectory_and_readings_unchanged():
    # The env evaluates MuJoCo's sensors only in the last physics step of an action; a replay
    # with plain mj_step(nstep=frame_skip) (sensors every step) must agree bit for bit.
    env = gym.make("CassieGait-v0", min_pelvis_height=-1.0, max_tilt=10.0)
    env.reset(seed=2)
    base = env.unwrapped
    m, d = base.model, base.data
    flags = m.opt.disableflags
    replay = mujoco.MjData(m)
    rng = np.random.default_rng(2)
    for _ in range(30):
        mujoco.mj_copyData(replay, m, d)
        env.step(rng.uniform(-0.5, 0.5, 30))
        assert m.opt.disableflags == flags  # restored after every action
        replay.ctrl[:] = d.ctrl  # the gains the step set live in the model
        mujoco.mj_step(m, replay, nstep=base.frame_skip)
        np.testing.assert_array_equal(d.qpos, replay.qpos)
        np.testing.assert_array_equal(d.qvel, replay.qvel)
        np.testing.assert_array_equal(d.sensordata, replay.sensordata)
    assert np.abs(base.foot_forces()).max() > 1.0  # the readings compared were real contacts


def _weighted_random_steps(env: gym.Env, seed: int, steps: int):
    """Yield (component weights, gait, info) of up to ``steps`` small random actions."""
    from sb3_gaits.rewards import component_weights

    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        gait, phi = env.get_wrapper_attr("gait"), env.get_wrapper_attr("phi")
        _, _, terminated, truncated, info = env.step(rng.uniform(-0.2, 0.2, 30))
        if terminated or truncated:
            return
        yield component_weights(gait.expected_coefficients(phi)), gait, info


@pytest.mark.parametrize("env_id", ["CassieGait-v0", "CassieMultiGait-v0"])
def test_foot_force_scale_sets_the_force_kernel(env_id):
    from sb3_gaits.rewards import omega, q_foot_force

    env = gym.make(env_id, foot_force_scale=100.0)
    loaded = 0
    for w, gait, info in _weighted_random_steps(env, 4, 20):
        om = float(omega(gait.swing_ratio))
        q = np.array([q_foot_force(f, om, 100.0) for f in info["step_record"].foot_force])
        assert info["reward_foot_force_left"] == pytest.approx(w[0] * q[0], abs=1e-12)
        assert info["reward_foot_force_right"] == pytest.approx(w[1] * q[1], abs=1e-12)
        loaded += bool(0.05 < q.max() < 0.999)  # in the kernel's slope, not saturated
    assert loaded > 5


@pytest.mark.parametrize("env_id", ["CassieGait-v0", "CassieMultiGait-v0"])
def test_foot_force_exponent_sets_the_force_kernel(env_id):
    from sb3_gaits.rewards import omega, q_foot_force

    env = gym.make(env_id, foot_force_scale=150.0, foot_force_exponent=1.0)
    light = 0
    for w, gait, info in _weighted_random_steps(env, 4, 20):
        om = float(omega(gait.swing_ratio))
        forces = info["step_record"].foot_force
        q = np.array([1.0 - np.exp(-om * np.linalg.norm(f) / 150.0) for f in forces])
        assert info["reward_foot_force_left"] == pytest.approx(w[0] * q[0], abs=1e-12)
        assert info["reward_foot_force_right"] == pytest.approx(w[1] * q[1], abs=1e-12)
        for f, q_linear in zip(forces, q, strict=True):
            if 20.0 < np.linalg.norm(f) < 150.0:  # a light load: dearer than squared
                assert q_linear > q_foot_force(f, om, 150.0)
                light += 1
    assert light > 5


@pytest.mark.parametrize("exponent", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_foot_force_exponent_is_refused(exponent):
    with pytest.raises(ValueError, match="foot_force_exponent must be a positive power"):
        gym.make("CassieMultiGait-v0", foot_force_exponent=exponent)


@pytest.mark.parametrize("scale", [0.0, -5.0, float("nan"), float("inf")])
def test_bad_foot_force_scale_is_refused(scale):
    with pytest.raises(ValueError, match="foot_force_scale"):
        gym.make("CassieGait-v0", foot_force_scale=scale)


@pytest.mark.parametrize("env_id", ["CassieGait-v0", "CassieMultiGait-v0"])
def test_speed_error_scale_sets_the_speed_kernel(env_id):
    from sb3_gaits.rewards import omega, q_speed_error

    env = gym.make(env_id, speed_error_scale=2.0, command=(1.5, 0.2))
    steps = 0
    for w, gait, info in _weighted_random_steps(env, 5, 10):
        steps += 1
        om, (cx, cy), (vx, vy) = (
            omega(gait.swing_ratio),
            info["step_record"].command,
            info["step_record"].pelvis_velocity[:2],
        )
        q_x, q_y = q_speed_error(cx, vx, om, 2.0), q_speed_error(cy, vy, om, 2.0)
        assert info["reward_x_speed"] == pytest.approx(w[4] * q_x, abs=1e-12)
        assert info["reward_y_speed"] == pytest.approx(w[5] * q_y, abs=1e-12)
        if om > 0.5:  # a locomotion gait, where the two rates differ
            assert q_x != pytest.approx(q_speed_error(cx, vx, om), abs=1e-6)
    assert steps == 10  # every step was checked: none ended the episode


def test_omega_scaled_holds_a_standing_robot_to_its_zero_command():
    from sb3_gaits.rewards import q_foot_speed, q_speed_error

    kwargs = dict(gait="stand", speed_error_scale=1.25)
    paper = gym.make("CassieMultiGait-v0", **kwargs)
    held = gym.make("CassieMultiGait-v0", omega_scaled=["foot_force"], **kwargs)
    assert held.get_wrapper_attr("omega_scaled") == ("foot_force",)
    moved = 0
    for (w, _, info), (_, _, paper_info) in zip(
        _weighted_random_steps(held, 3, 15), _weighted_random_steps(paper, 3, 15), strict=True
    ):
        record = info["step_record"]
        assert tuple(record.command) == (0.0, 0.0)
        vx = record.pelvis_velocity[0]
        assert info["reward_x_speed"] == pytest.approx(w[4] * q_speed_error(0, vx, 1.0, 1.25))
        speed = q_foot_speed(record.foot_velocity[0], 1.0)
        assert info["reward_foot_speed_left"] == pytest.approx(w[2] * speed, abs=1e-12)
        # The same steps (rewards do not act on the robot): the force term is the paper's,
        # scaled by omega ~ 0.007 at this swing ratio, so the standing swing asks no lift.
        np.testing.assert_array_equal(record.foot_force, paper_info["step_record"].foot_force)
        assert info["reward_foot_force_left"] == paper_info["reward_foot_force_left"]
        for name in ("x_speed", "foot_speed_left"):  # omega ~ 0: almost unmeasured
            assert abs(paper_info[f"reward_{name}"]) < abs(info[f"reward_{name}"]) / 20 + 1e-12
        moved += abs(vx) > 0.01
    assert moved > 0  # the random actions moved the pelvis, so the speed term was tested


def test_bad_omega_scaled_is_refused_by_the_env():
    with pytest.raises(ValueError, match="omega_scaled takes each of"):
        gym.make("CassieGait-v0", omega_scaled=["x_speed", "pelvis_speed"])


@pytest.mark.parametrize("scale", [0.0, -0.5, float("nan"), float("inf")])
def test_bad_speed_error_scale_is_refused(scale):
    with pytest.raises(ValueError, match="speed_error_scale"):
        gym.make("CassieGait-v0", speed_error_scale=scale)


@pytest.mark.parametrize(
    ("physics_dt", "timestep", "integrator", "frame_skip"),
    [
        ("2kHz", 0.0005, "EULER", 50),
        ("1kHz", 0.001, "EULER", 25),
        ("520Hz", 0.025 / 13, "IMPLICITFAST", 13),
        (0.00125, 0.00125, "EULER", 20),
    ],
)
def test_physics_presets_set_timestep_integrator_and_a_whole_action(
    physics_dt, timestep, integrator, frame_skip
):
    env = gym.make("CassieWalk-v0", physics_dt=physics_dt, dynamics_randomization=False)
    cassie = env.unwrapped
    assert cassie.model.opt.timestep == pytest.approx(timestep)
    assert cassie.model.opt.integrator == getattr(mujoco.mjtIntegrator, f"mjINT_{integrator}")
    assert cassie.frame_skip == frame_skip
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(30))
    assert info["step_record"].dt == pytest.approx(
        0.025
    )  # the policy runs at 40 Hz whatever the physics
    assert cassie.dt == info["step_record"].dt
    assert not info["physics_error"]


def test_dt_is_the_current_policy_step_under_rate_jitter():
    env = gym.make("CassieWalk-v0", physics_dt="1kHz")
    seen = set()
    for seed in range(6):
        env.reset(seed=seed)
        _, _, _, _, info = env.step(np.zeros(30))
        assert env.unwrapped.dt == info["step_record"].dt
        seen.add(round(info["step_record"].dt, 6))
    assert len(seen) > 1 and all(0.0225 <= dt <= 0.0275 for dt in seen)  # 40 Hz +- 10%


def test_a_physics_preset_object_and_a_bad_name():
    from sb3_gaits.envs.cassie import PhysicsPreset

    preset = PhysicsPreset(0.002, "implicit", iterations=20, tolerance=1e-6)
    cassie = gym.make("CassieWalk-v0", physics_dt=preset).unwrapped
    opt = cassie.model.opt
    assert (opt.timestep, opt.iterations, opt.tolerance) == (0.002, 20, 1e-6)
    assert opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICIT
    with pytest.raises(ValueError, match="valid presets are 2kHz, 1kHz, 520Hz"):
        gym.make("CassieWalk-v0", physics_dt="500Hz")
    with pytest.raises(ValueError, match="valid integrators are euler, rk4, implicit"):
        PhysicsPreset(0.002, "implicitfst")


def test_a_push_delivers_the_impulse_it_names():
    # Weightless and off the ground: the robot's momentum changes by the push alone (PD torques,
    # the closed loops and joint damping are internal forces).
    env = gym.make("CassieWalk-v0", physics_dt="1kHz", dynamics_randomization=False)
    cassie = env.unwrapped
    env.reset(seed=0)
    cassie.model.opt.gravity[:] = 0.0
    cassie.data.qpos[2] += 1.0
    mujoco.mj_forward(cassie.model, cassie.data)
    mass = cassie.model.body_subtreemass[1]

    def momentum():  # of the state now (mj_step leaves derived quantities a step behind)
        mujoco.mj_forward(cassie.model, cassie.data)
        mujoco.mj_subtreeVel(cassie.model, cassie.data)
        return mass * cassie.data.subtree_linvel[1].copy()

    before = momentum()
    impulse = np.array([20.0, -10.0, 5.0])
    cassie.apply_impulse(impulse)
    env.step(np.zeros(30))
    np.testing.assert_allclose(momentum() - before, impulse, atol=0.05)
    after = momentum()
    env.step(np.zeros(30))  # the push lasts one step only
    np.testing.assert_allclose(momentum(), after, atol=0.05)
    with pytest.raises(ValueError, match="impulse must be a finite"):
        cassie.apply_impulse([1.0, 2.0])


def test_reset_options_set_the_episode_conditions_and_reject_unknown_ones():
    env = gym.make("CassieWalk-v0", physics_dt="1kHz")
    cassie = env.unwrapped
    env.reset(seed=0)
    nominal_mass = cassie.model.body_mass[1]
    env.reset(seed=0, options={"friction": 0.2, "floor_tilt": (0.0, 0.1), "payload": 10.0})
    assert cassie.model.geom_friction[cassie._floor, 0] == 0.2
    assert cassie.randomizer.floor_height_below(1.0, 0.0) == pytest.approx(-np.tan(0.1))
    assert cassie.model.body_mass[1] == pytest.approx(nominal_mass + 10.0)
    env.reset(seed=0)  # the next episode draws afresh
    assert cassie.model.body_mass[1] == pytest.approx(nominal_mass)
    with pytest.raises(ValueError, match="unknown reset option 'mass'; valid options are friction"):
        env.reset(options={"mass": 1.0})
    with pytest.raises(ValueError, match="payload must be a mass >= 0"):
        env.reset(options={"payload": -5.0})


def test_the_pelvis_height_is_measured_above_the_ground_below_it():
    env = gym.make("CassieWalk-v0", physics_dt="1kHz")
    cassie = env.unwrapped
    _, info = env.reset(seed=0, options={"floor_tilt": (0.0, 0.1)})
    qpos = cassie.data.qpos
    below = cassie.randomizer.floor_height_below(qpos[0], qpos[1])
    assert info["step_record"].pelvis_height == pytest.approx(qpos[2] - below)
    # 3 m ahead the floor lies 3 tan(0.1) = 0.30 m lower: 0.45 m up in the world is 0.75 m
    # above it, standing; at the floor's pivot the same 0.45 m is below the fall height.
    qpos[0:3] = (3.0, 0.0, 0.45)
    assert cassie.pelvis_height() == pytest.approx(0.45 + 3.0 * np.tan(0.1))
    assert not cassie._has_fallen()
    qpos[0] = 0.0
    assert cassie.pelvis_height() == pytest.approx(0.45) and cassie._has_fallen()


def test_reset_takes_the_episodes_command_and_refuses_a_bad_one():
    env = gym.make("CassieWalk-v0", moving_start_prob=1.0)
    layout = env.unwrapped.observation_layout
    plain = env.reset(seed=4)
    obs, info = env.reset(seed=4, options={"command": (0.7, -0.1)})
    np.testing.assert_allclose(obs[layout["command"]], [0.7, -0.1], atol=1e-6)
    np.testing.assert_array_equal(info["step_record"].command, [0.7, -0.1])
    # Only the command (and the start velocity that follows it) differ.
    assert not np.array_equal(
        plain[1]["step_record"].pelvis_velocity, info["step_record"].pelvis_velocity
    )
    np.testing.assert_array_equal(
        plain[1]["step_record"].pelvis_orientation, info["step_record"].pelvis_orientation
    )
    for bad in ((1.0,), (np.nan, 0.0), "fast"):
        with pytest.raises(ValueError, match=r"command must be a finite \(vx, vy\) pair"):
            env.reset(seed=4, options={"command": bad})
    obs = env.unwrapped.set_command((0.2, 0.0))
    np.testing.assert_allclose(obs[layout["command"]], [0.2, 0.0])
