"""CassieMultiGait-v0: drawn gaits for training, one commanded gait, switches at run time."""

import os

import gymnasium as gym
import numpy as np
import pytest

from sb3_gaits.bar import get_bar
from sb3_gaits.envs.multi_gait import (
    FAMILY_FORWARD_SPEEDS,
    MULTI_GAIT_NAMES,
    MultiGaitWrapper,
    gait_family,
    multi_gait_spec,
)
from sb3_gaits.rewards import GAITS, two_beat_gait

needs_model = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)


@pytest.mark.parametrize("name", MULTI_GAIT_NAMES)
def test_every_preset_is_its_own_family(name):
    assert gait_family(multi_gait_spec(name)) == name


@pytest.mark.parametrize(
    ("swing", "theta_right", "family"),
    [
        (0.05, 0.5, "stand"),
        (0.4, 0.02, "hop"),
        (0.45, 0.5, "walk"),
        (0.55, 0.48, "run"),
        (0.5, 0.3, "gallop"),
        (0.5, 0.97, "hop"),
    ],
)
def test_gait_family_of_drawn_gaits(swing, theta_right, family):
    assert gait_family(two_beat_gait(swing, 0.0, theta_right)) == family


def test_multi_gait_spec_refuses_what_the_env_cannot_observe():
    with pytest.raises(ValueError, match="choose one of stand, walk, run, hop, gallop"):
        multi_gait_spec("skip")
    with pytest.raises(ValueError, match="has 4 phases per foot"):
        multi_gait_spec(GAITS["skip"])
    with pytest.raises(ValueError, match="gait name or a GaitSpec"):
        multi_gait_spec(3)


def _multi_gait_recipe_env_kwargs() -> dict:
    """The env kwargs of the multi-gait zoo recipe's last stage (what the agent ends on)."""
    from sb3_gaits.run_folder import read_zoo_yaml
    from sb3_gaits.schedule import Schedule
    from sb3_gaits.zoo import CONF_FILE

    entry = read_zoo_yaml(CONF_FILE)["CassieMultiGait-v0"]
    return Schedule.from_config(entry["schedule"]).final_env_kwargs(entry.get("env_kwargs") or {})


@needs_model
@pytest.mark.parametrize("source", ["defaults", "zoo recipe"])
def test_the_drawn_ranges_hold_every_preset_and_its_bar_speeds(source):
    # The bars are judged at the presets: training must draw them, under the env's defaults
    # and under the multi-gait recipe's last stage alike.
    kwargs = {} if source == "defaults" else _multi_gait_recipe_env_kwargs()
    env = gym.make("CassieMultiGait-v0", **kwargs)
    wrapper = env.get_wrapper_attr("sample_gait").__self__
    assert isinstance(wrapper, MultiGaitWrapper)
    families = {gait_family(wrapper.sample_gait(np.random.default_rng(k))) for k in range(300)}
    assert families == set(MULTI_GAIT_NAMES)
    for name in MULTI_GAIT_NAMES:
        spec = multi_gait_spec(name)
        swing_range = wrapper.stand_swing_range if name == "stand" else wrapper.swing_range
        swing_range = wrapper.swing_ranges.get(name, swing_range)
        assert swing_range[0] <= spec.swing_ratio <= swing_range[1], name
        assert wrapper.period_range[0] <= spec.period <= wrapper.period_range[1], name
        if name == "gallop":
            low, high = wrapper.gallop_offset_range
            assert low <= spec.offsets[1] <= high
        low, high = wrapper.forward_speeds[name]
        bar_speeds = get_bar(name).speeds if name in ("walk", "hop") else ()
        assert all(low <= v <= high for v in bar_speeds), name
    env.close()


@needs_model
def test_offset_probs_set_the_share_of_each_offset_and_the_default_draws_as_before():
    from collections import Counter

    default = gym.make("CassieMultiGait-v0").get_wrapper_attr("sample_gait").__self__
    rng = np.random.default_rng(5)
    # The default draws one integer for the offset kind, as earlier versions did.
    expected = []
    for _ in range(50):
        standing = rng.random() < default.stand_prob
        rng.uniform(*(default.stand_swing_range if standing else default.swing_range))
        kind = rng.integers(3)
        expected.append((0.0, 0.5, rng.uniform(0.0, 0.5))[kind])
        rng.uniform(*default.period_range)
    rng = np.random.default_rng(5)
    drawn = [default.sample_gait(rng).offsets[1] for _ in range(50)]
    np.testing.assert_allclose(drawn, expected)
    hoppy = (
        gym.make("CassieMultiGait-v0", multi_gait_kwargs={"offset_probs": (0.6, 0.2, 0.2)})
        .get_wrapper_attr("sample_gait")
        .__self__
    )
    rng = np.random.default_rng(0)
    offsets = Counter(float(hoppy.sample_gait(rng).offsets[1]) in (0.0, 0.5) for _ in range(3000))
    kinds = Counter(
        round(float(g.offsets[1]), 6) for g in (hoppy.sample_gait(rng) for _ in range(3000))
    )
    assert kinds[0.0] / 3000 == pytest.approx(0.6, abs=0.03)
    assert kinds[0.5] / 3000 == pytest.approx(0.2, abs=0.03)
    assert offsets[False] / 3000 == pytest.approx(0.2, abs=0.03)
    with pytest.raises(ValueError, match="offset_probs must be 3 probabilities"):
        gym.make("CassieMultiGait-v0", multi_gait_kwargs={"offset_probs": (0.5, 0.5, 0.5)})


@needs_model
def test_drawn_commands_follow_the_family():
    env = gym.make("CassieMultiGait-v0")
    layout = env.get_wrapper_attr("observation_layout")
    seen = {}
    for seed in range(60):
        obs, info = env.reset(seed=seed)
        vx = float(obs[layout["command"]][0])
        low, high = FAMILY_FORWARD_SPEEDS[info["gait_family"]]
        assert vx == 0.0 or low <= vx <= high, (info["gait_family"], vx)
        seen.setdefault(info["gait_family"], []).append(vx)
    assert all(v == 0.0 for v in seen["stand"])
    assert max(seen["run"]) >= 1.0


@needs_model
def test_forward_speeds_replace_a_familys_command_range():
    # The single-gait hop drifted forward under a zero command until a third of its commands
    # were backwards (docs/training/hop.md): a recipe can ask the same of the multi-gait hop.
    env = gym.make(
        "CassieMultiGait-v0",
        zero_command_prob=0.0,
        multi_gait_kwargs={"forward_speeds": {"hop": [-0.5, -0.2]}, "offset_probs": (1, 0, 0)},
    )
    assert env.get_wrapper_attr("forward_speeds")["walk"] == FAMILY_FORWARD_SPEEDS["walk"]
    layout = env.get_wrapper_attr("observation_layout")
    hops = []
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        if info["gait_family"] == "hop":
            hops.append(float(obs[layout["command"]][0]))
    assert len(hops) > 10 and all(-0.5 <= vx <= -0.2 for vx in hops)


@needs_model
@pytest.mark.parametrize(
    ("ranges", "message"),
    [
        ({"stand": (0.0, 1.0)}, "takes ranges for walk, run, hop, gallop"),
        ({"skip": (0.0, 1.0)}, "got 'skip'"),
        ({"hop": (1.0, 0.0)}, r"forward_speeds\['hop'\] must be \(low, high\)"),
        ({"run": "fast"}, r"forward_speeds\['run'\] must be"),
        ({"run": (1.0, float("nan"))}, r"forward_speeds\['run'\] must be"),
    ],
)
def test_bad_forward_speeds_are_refused(ranges, message):
    with pytest.raises(ValueError, match=message):
        gym.make("CassieMultiGait-v0", multi_gait_kwargs={"forward_speeds": ranges})


@needs_model
def test_zero_command_probs_set_a_familys_share_of_zero_commands():
    # The single-gait hop learned to hop in place once half of its commands were zero
    # (docs/training/hop.md): a recipe can ask the same of the multi-gait hop alone.
    hoppy = (
        gym.make("CassieMultiGait-v0", multi_gait_kwargs={"zero_command_probs": {"hop": 0.5}})
        .get_wrapper_attr("sample_command")
        .__self__
    )
    assert hoppy.env.unwrapped.zero_command_prob == pytest.approx(0.1)
    rng = np.random.default_rng(9)
    zeros = {name: 0 for name in ("walk", "hop", "gallop", "run")}
    draws = 1000
    for _ in range(draws):
        for family in zeros:
            command = hoppy.sample_command(rng, multi_gait_spec(family))
            if command.any():
                low, high = FAMILY_FORWARD_SPEEDS[family]
                assert low <= command[0] <= high, (family, command)
            zeros[family] += not command.any()
    assert zeros["hop"] / draws == pytest.approx(0.5, abs=0.05)
    for family in ("walk", "gallop", "run"):  # the inner env's share, as before
        assert zeros[family] / draws == pytest.approx(0.1, abs=0.03), family


@needs_model
@pytest.mark.parametrize(
    ("probs", "message"),
    [
        ({"stand": 0.5}, "takes shares for walk, run, hop, gallop"),
        ({"hop": 1.5}, r"zero_command_probs\['hop'\] must be a probability in \[0, 1\]"),
        ({"run": "often"}, r"zero_command_probs\['run'\] must be a probability"),
    ],
)
def test_bad_zero_command_probs_are_refused(probs, message):
    with pytest.raises(ValueError, match=message):
        gym.make("CassieMultiGait-v0", multi_gait_kwargs={"zero_command_probs": probs})


CMD_TERMS = ("reward_x_speed", "reward_y_speed", "reward_orientation")


@needs_model
def test_family_weights_reweigh_only_the_steps_of_their_family():
    # R_cmd off under hop: the hop's steps lose their command terms, the walk's keep theirs,
    # and set_gait carries the weights over with the family mid-episode.
    kwargs = dict(gait="hop", command=(0.5, 0.0), dynamics_randomization=False)
    plain = gym.make("CassieMultiGait-v0", **kwargs)
    eased = gym.make(
        "CassieMultiGait-v0", **kwargs, multi_gait_kwargs={"family_weights": {"hop": {"cmd": 0}}}
    )
    for env in (plain, eased):
        env.reset(seed=3)
    action = np.zeros(plain.action_space.shape, dtype=np.float32)
    for step in range(6):
        if step == 3:
            for env in (plain, eased):
                env.get_wrapper_attr("set_gait")("walk")
        (_, r_plain, *_, i_plain), (_, r_eased, *_, i_eased) = (
            plain.step(action),
            eased.step(action),
        )
        assert i_plain["gait_family"] == i_eased["gait_family"] == ("hop" if step < 3 else "walk")
        cmd = sum(i_plain[name] for name in CMD_TERMS)
        assert cmd < 0  # the robot stands still under a 0.5 m/s command
        if step < 3:
            assert all(i_eased[name] == 0 for name in CMD_TERMS)
            assert r_eased == pytest.approx(r_plain - cmd)
        else:
            assert r_eased == pytest.approx(r_plain)
            for name in CMD_TERMS:
                assert i_eased[name] == pytest.approx(i_plain[name])


@needs_model
@pytest.mark.parametrize(
    ("weights", "message"),
    [
        ({"skip": {"cmd": 1.0}}, "family_weights takes weights for stand, walk, run, hop"),
        ({"hop": {"speed": 1.0}}, r"family_weights\['hop'\]: unknown reward weight"),
        ({"hop": {"cmd": -1.0}}, r"family_weights\['hop'\]: reward weight cmd must be"),
        ({"hop": 1.0}, r"family_weights\['hop'\] must map reward weight names to numbers"),
    ],
)
def test_bad_family_weights_are_refused(weights, message):
    with pytest.raises(ValueError, match=message):
        gym.make("CassieMultiGait-v0", multi_gait_kwargs={"family_weights": weights})


@needs_model
def test_swing_ranges_move_a_familys_swings_and_keep_the_other_draws():
    # A run asked for more flight: its swings move into (0.6, 0.75), every other draw (and
    # which family each draw is) stays as it was.
    plain = gym.make("CassieMultiGait-v0").get_wrapper_attr("sample_gait")
    wider = gym.make(
        "CassieMultiGait-v0", multi_gait_kwargs={"swing_ranges": {"run": (0.6, 0.75)}}
    ).get_wrapper_attr("sample_gait")
    rng_plain, rng_wider = np.random.default_rng(3), np.random.default_rng(3)
    runs = []
    for _ in range(400):
        before, after = plain(rng_plain), wider(rng_wider)
        family = gait_family(before)
        assert gait_family(after) == family
        assert np.array_equal(after.offsets, before.offsets) and after.period == before.period
        if family == "run":
            assert 0.6 <= after.swing_ratio <= 0.75
            runs.append((before.swing_ratio, after.swing_ratio))
        else:
            assert after.swing_ratio == before.swing_ratio
    assert len(runs) > 40
    # The move is linear, from the run's part of swing_range (0.5 to 0.7) onto (0.6, 0.75).
    old, new = np.array(runs).T
    np.testing.assert_allclose(new, 0.6 + (old - 0.5) / 0.2 * 0.15)
    assert new.max() - new.min() > 0.12


@needs_model
@pytest.mark.parametrize(
    ("ranges", "message"),
    [
        ({"stand": (0.0, 0.05)}, "takes ranges for walk, run, hop, gallop"),
        ({"walk": (0.4, 0.55)}, r"swing_ranges\['walk'\] must be .* high < 0.5"),
        ({"run": (0.45, 0.7)}, r"swing_ranges\['run'\] must be .* 0.5 <= low"),
        ({"hop": (0.7, 0.6)}, r"swing_ranges\['hop'\] must be"),
        ({"gallop": "long"}, r"swing_ranges\['gallop'\] must be"),
    ],
)
def test_bad_swing_ranges_are_refused(ranges, message):
    with pytest.raises(ValueError, match=message):
        gym.make("CassieMultiGait-v0", multi_gait_kwargs={"swing_ranges": ranges})


@needs_model
def test_gallop_offset_range_gathers_the_gallops_and_keeps_the_other_draws():
    # The gallop's offset stayed 0.1-0.15 short of its preset's while its draws spread over
    # 0 to 0.5 (docs/training/multi-gait.md): a recipe can draw them around 0.25 instead.
    plain = gym.make("CassieMultiGait-v0").get_wrapper_attr("sample_gait")
    near = gym.make(
        "CassieMultiGait-v0", multi_gait_kwargs={"gallop_offset_range": (0.15, 0.35)}
    ).get_wrapper_attr("sample_gait")
    rng_plain, rng_near = np.random.default_rng(4), np.random.default_rng(4)
    moved = []
    for _ in range(400):
        before, after = plain(rng_plain), near(rng_near)
        assert after.swing_ratio == before.swing_ratio and after.period == before.period
        if before.offsets[1] in (0.0, 0.5):  # hop, walk and run draws stay as they were
            assert after.offsets[1] == before.offsets[1]
        else:
            assert gait_family(after) in ("gallop", "stand")
            moved.append((before.offsets[1], after.offsets[1]))
    assert len(moved) > 80
    # The same random number, moved linearly from U(0, 0.5) onto U(0.15, 0.35).
    old, new = np.array(moved).T
    np.testing.assert_allclose(new, 0.15 + old / 0.5 * 0.2)


@needs_model
@pytest.mark.parametrize("bad", [(0.3, 0.2), (-0.1, 0.3), (0.2, 0.6), "wide", (0.1,)])
def test_bad_gallop_offset_ranges_are_refused(bad):
    with pytest.raises(ValueError, match=r"gallop_offset_range must be \(low, high\) with 0 <="):
        gym.make("CassieMultiGait-v0", multi_gait_kwargs={"gallop_offset_range": bad})


@needs_model
@pytest.mark.parametrize("name", MULTI_GAIT_NAMES)
def test_a_fixed_gait_is_kept_through_every_step(name):
    env = gym.make(
        "CassieMultiGait-v0",
        gait=name,
        multi_gait_kwargs={"switch_prob": 1.0},  # would switch every step if it drew gaits
        command=(0.5, 0.0) if name != "stand" else None,
        dynamics_randomization=False,
    )
    layout = env.get_wrapper_attr("observation_layout")
    spec = multi_gait_spec(name)
    for seed in (0, 1):
        obs, info = env.reset(seed=seed)
        assert info["gait_family"] == name
        for _ in range(5):
            np.testing.assert_allclose(obs[layout["ratios"]], spec.ratios.ravel(), atol=1e-6)
            obs, _, terminated, _, info = env.step(np.zeros(30))
            assert info["gait_family"] == name and not terminated
        if name == "stand":
            np.testing.assert_allclose(obs[layout["command"]], 0.0)


@needs_model
def test_a_gait_name_the_env_cannot_take_fails_at_make():
    with pytest.raises(ValueError, match="does not take gait 'skip'"):
        gym.make("CassieMultiGait-v0", gait="skip")


@needs_model
def test_set_gait_switches_mid_episode_with_a_continuous_clock():
    env = gym.make("CassieMultiGait-v0", gait="walk", command=(0.5, 0.0))
    layout = env.get_wrapper_attr("observation_layout")
    env.reset(seed=3)
    for _ in range(7):
        _, _, _, _, info = env.step(np.zeros(30))
    phi_before = env.get_wrapper_attr("phi")
    env.get_wrapper_attr("set_gait")("hop")
    assert env.get_wrapper_attr("phi") == phi_before
    obs, _, _, _, info = env.step(np.zeros(30))
    assert info["gait_family"] == "hop" and info["phi"] == phi_before
    hop = GAITS["hop"]
    np.testing.assert_allclose(obs[layout["ratios"]], hop.ratios.ravel(), atol=1e-6)
    phi = env.get_wrapper_attr("phi")
    assert phi == pytest.approx((phi_before + info["step_record"].dt / hop.period) % 1.0)
    np.testing.assert_allclose(  # both clocks in phase: hop's offsets
        obs[layout["clock"]], np.sin(2 * np.pi * (phi + np.array(hop.offsets))), atol=1e-6
    )
    env.get_wrapper_attr("set_gait")("stand")
    obs, _, _, _, info = env.step(np.zeros(30))
    np.testing.assert_allclose(obs[layout["command"]], 0.0)
    with pytest.raises(ValueError, match="choose one of"):
        env.get_wrapper_attr("set_gait")("moonwalk")


@needs_model
def test_period_sets_the_cadence_of_the_commanded_gaits():
    env = gym.make("CassieMultiGait-v0", gait="walk", period=0.7, command=(0.5, 0.0))
    env.reset(seed=0)
    walk = env.get_wrapper_attr("gait")
    assert walk.period == 0.7 and walk.phases == GAITS["walk"].phases
    phi = env.get_wrapper_attr("phi")
    _, _, _, _, info = env.step(np.zeros(30))
    after = env.get_wrapper_attr("phi")
    assert after == pytest.approx((phi + info["step_record"].dt / 0.7) % 1.0)
    env.get_wrapper_attr("set_gait")("hop")  # a switch keeps the cadence
    hop = env.get_wrapper_attr("gait")
    assert hop.period == 0.7 and hop.phases == GAITS["hop"].phases
    assert gym.make("CassieMultiGait-v0", gait="run").get_wrapper_attr("gait").period == 0.6


@needs_model
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"period": 0.7}, "give gait= as well"),
        ({"gait": "walk", "period": -0.7}, "period"),
        ({"gait": "walk", "period": float("nan")}, "period"),
    ],
)
def test_a_period_without_a_gait_or_out_of_range_is_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make("CassieMultiGait-v0", **kwargs)


@needs_model
@pytest.mark.slow
def test_training_logs_each_gait_family():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import KVWriter, Logger

    from sb3_gaits.callbacks import GaitMonitorCallback
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    venv = make_vec_env(
        "CassieMultiGait-v0",
        n_envs=1,
        seed=0,
        env_kwargs={"multi_gait_kwargs": {"switch_prob": 0.05}},
    )
    model = MirrorRecurrentPPO(
        "PDGainLstmPolicy",
        venv,
        n_steps=512,
        trajectories_per_batch=4,
        policy_kwargs=dict(lstm_hidden_size=16),
        seed=0,
    )
    values = {}

    class Capture(KVWriter):
        def write(self, key_values, key_excluded, step=0):
            values.update(key_values)

    model.set_logger(Logger(folder=None, output_formats=[Capture()]))
    model.learn(512, callback=GaitMonitorCallback())
    shares = {k.split("/")[1]: v for k, v in values.items() if k.endswith("/share")}
    assert len(shares) >= 3 and set(shares) <= set(MULTI_GAIT_NAMES)
    assert sum(shares.values()) == pytest.approx(1.0)
    for family in shares:
        assert 0.0 <= values[f"gait/{family}/fall_rate"] <= 1.0
        if f"gait/{family}/contact_agreement" in values:
            assert 0.0 <= values[f"gait/{family}/contact_agreement"] <= 1.0
    assert any(f"gait/{family}/vx_error" in values for family in shares)
    venv.close()


@needs_model
def test_a_moving_start_moves_at_the_drawn_gaits_command():
    # The gait and its command are drawn before the robot is placed, so a moving start takes
    # a share of that command: standing episodes start still (reset noise: +-0.02 m/s).
    env = gym.make("CassieMultiGait-v0", moving_start_prob=1.0)
    layout = env.get_wrapper_attr("observation_layout")
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        command = obs[layout["command"]]
        np.testing.assert_allclose(command, info["step_record"].command, atol=1e-6)
        velocity = info["step_record"].pelvis_velocity[:2]
        if info["gait_family"] == "stand":
            assert np.abs(velocity).max() < 0.03
        else:
            share = (velocity[0] - 0.0) / command[0] if command[0] else 0.0
            assert -0.05 <= share <= 1.05


@needs_model
def test_a_seed_fixes_the_drawn_gait_and_command():
    env = gym.make("CassieMultiGait-v0")
    first = env.reset(seed=11)
    env.reset(seed=12)
    again = env.reset(seed=11)
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(first[1]["gait_offsets"], again[1]["gait_offsets"])


@needs_model
def test_a_switch_shows_in_the_next_observation():
    env = gym.make("CassieMultiGait-v0", multi_gait_kwargs={"switch_prob": 1.0})
    layout = env.get_wrapper_attr("observation_layout")
    env.reset(seed=3)
    for _ in range(20):
        obs, _, terminated, truncated, _ = env.step(np.zeros(30))
        # The gait (ratios) and the command in the observation are those of the next step.
        wrapper = env.unwrapped
        np.testing.assert_allclose(obs[layout["command"]], wrapper.command, atol=1e-6)
        ratios = env.get_wrapper_attr("gait").ratios.ravel()
        np.testing.assert_allclose(obs[layout["ratios"]], ratios, atol=1e-6)
        if terminated or truncated:
            break
