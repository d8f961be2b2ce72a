import os

import mujoco
import pytest

from sb3_gaits.envs import CassieModelUnavailable, load_cassie_model

needs_model = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)


@needs_model
def test_scene_has_cassie_and_floor():
    model = load_cassie_model()
    assert isinstance(model, mujoco.MjModel)
    assert model.nu == 10 and model.nq == 35
    assert model.opt.timestep == pytest.approx(0.0005)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor") >= 0
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_step(model, data, nstep=20)
    assert data.qpos[2] > 0.9  # pelvis still near its 1.006 m standing height


@needs_model
def test_robot_only_entry_has_no_floor():
    model = load_cassie_model("cassie")
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor") == -1


def test_missing_model_names_menagerie_root(tmp_path, monkeypatch):
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path))
    with pytest.raises(CassieModelUnavailable, match="MENAGERIE_ROOT"):
        load_cassie_model()


def test_unknown_entry():
    with pytest.raises(ValueError, match="scene"):
        load_cassie_model("nope")
