"""Per-step infos sent from the env workers as columns (no simulator needed)."""

import pickle

import numpy as np

from sb3_gaits.actor_workers import PackedInfos


def step_info(t: int) -> dict:
    info = {
        "foot_force": np.full((2, 3), float(t)),
        "foot_contact": np.array([t % 2 == 0, True]),
        "reward_x_speed": 0.5 * t,
        "fell": t == 3,
        "phase": t,  # an int column
        "TimeLimit.truncated": False,
    }
    if t == 3:  # an episode end: keys only some steps have
        info["terminal_observation"] = np.arange(4.0)
        info["episode"] = {"r": 1.5, "l": 4, "t": 0.1}
    if t == 5:
        info["reward_x_speed"] = np.float64(2.5)  # not the column's type: stays per step
        info["foot_force"] = np.zeros(3)  # another shape
    return info


def test_unpack_gives_back_every_step_and_value():
    infos = [step_info(t) for t in range(7)]
    packed = pickle.loads(pickle.dumps(PackedInfos.pack(infos)))
    assert "terminal_observation" not in packed.arrays and 3 in packed.extras
    assert "fell" in packed.scalars and "foot_contact" in packed.arrays
    back = packed.unpack()
    assert len(back) == len(infos)
    for original, restored in zip(infos, back, strict=True):
        assert original.keys() == restored.keys()
        for key, value in original.items():
            if isinstance(value, np.ndarray):
                np.testing.assert_array_equal(restored[key], value)
                assert restored[key].dtype == value.dtype
            else:
                assert restored[key] == value and type(restored[key]) is type(value)


def test_an_empty_segment_packs():
    assert PackedInfos.pack([]).unpack() == []


def test_step_records_travel_field_by_field_and_come_back_as_records():
    from sb3_gaits.envs.step_record import StepRecord

    def record(t: int) -> StepRecord:
        vector = np.full(3, float(t))
        return StepRecord(
            foot_force=np.full((2, 3), float(t)),
            foot_velocity=-np.full((2, 3), float(t)),
            pelvis_velocity=vector,
            pelvis_orientation=np.array([1.0, 0, 0, t]),
            target_orientation=np.array([1.0, 0, 0, 0]),
            pelvis_angular_velocity=vector,
            pelvis_acceleration=vector,
            motor_torque=np.full(10, float(t)),
            action=np.full(10, 0.1 * t),
            previous_action=np.zeros(10),
            command=np.array([t, 0.0]),
            dt=0.025 + t,
            pelvis_height=1.0 - 0.01 * t,
        )

    infos = [{"step_record": record(t), "fell": False} for t in range(5)]
    packed = pickle.loads(pickle.dumps(PackedInfos.pack(infos)))
    assert "step_record" in packed.records and not packed.extras  # no per-step leftovers
    for t, restored in enumerate(packed.unpack()):
        back = restored["step_record"]
        assert isinstance(back, StepRecord) and back.foot_position is None
        assert back.dt == 0.025 + t and back.pelvis_height == 1.0 - 0.01 * t
        np.testing.assert_array_equal(back.foot_force, infos[t]["step_record"].foot_force)
        np.testing.assert_array_equal(back.command, [t, 0.0])


def test_numpy_scalar_and_string_columns_travel_as_columns_with_their_types():
    infos = [
        {"height": np.float64(0.9 + t), "family": "hop", "count": np.int64(t)} for t in range(4)
    ]
    packed = pickle.loads(pickle.dumps(PackedInfos.pack(infos)))
    assert not packed.extras  # nothing left to pickle step by step
    for original, restored in zip(infos, packed.unpack(), strict=True):
        for key, value in original.items():
            assert restored[key] == value and type(restored[key]) is type(value)
