"""Cassie environments (MuJoCo Menagerie's agility_cassie)."""

from sb3_gaits.envs.cassie import ROBOT_LAYOUT, CassieEnv
from sb3_gaits.envs.cassie_model import CassieModelUnavailable, load_cassie_model
from sb3_gaits.envs.factory import make_cassie_gait_env, make_cassie_multi_gait_env
from sb3_gaits.envs.gait_wrapper import PeriodicGaitWrapper
from sb3_gaits.envs.layout import ObservationLayout
from sb3_gaits.envs.multi_gait import MultiGaitWrapper
from sb3_gaits.registration import ENV_IDS, register_envs

__all__ = [
    "ENV_IDS",
    "ROBOT_LAYOUT",
    "CassieEnv",
    "CassieModelUnavailable",
    "MultiGaitWrapper",
    "ObservationLayout",
    "PeriodicGaitWrapper",
    "load_cassie_model",
    "make_cassie_gait_env",
    "make_cassie_multi_gait_env",
    "register_envs",
]
