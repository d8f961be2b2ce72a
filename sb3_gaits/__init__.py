"""sb3-gaits: periodic reward composition for bipedal gaits, as a Stable-Baselines3 plugin."""

from sb3_gaits.rewards import GAITS, GaitSpec, Phase, make_gait, two_beat_gait

__version__ = "0.1.0"

__all__ = ["GAITS", "GaitSpec", "Phase", "__version__", "make_gait", "two_beat_gait"]
