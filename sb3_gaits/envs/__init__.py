"""Cassie environments (MuJoCo Menagerie's agility_cassie)."""

from sb3_gaits.envs.cassie_model import CassieModelUnavailable, load_cassie_model

__all__ = ["CassieModelUnavailable", "load_cassie_model"]
