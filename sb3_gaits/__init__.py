"""sb3-gaits: periodic reward composition for bipedal gaits, as a Stable-Baselines3 plugin.

Importing the package registers the Gymnasium ids in :data:`ENV_IDS`.
"""

from sb3_gaits.registration import ENV_IDS, register_envs
from sb3_gaits.rewards import GAITS, GaitSpec, Phase, make_gait, two_beat_gait

__version__ = "0.1.0"

register_envs()

__all__ = ["ENV_IDS", "GAITS", "GaitSpec", "Phase", "__version__", "make_gait", "two_beat_gait"]
