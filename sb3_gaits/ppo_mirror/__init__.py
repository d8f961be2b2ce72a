"""Recurrent PPO with a mirror loss and whole-trajectory minibatches."""

from sb3_gaits.ppo_mirror.ppo_mirror import MirrorRecurrentPPO, TrajectoryIndex, split_trajectories

__all__ = ["MirrorRecurrentPPO", "TrajectoryIndex", "split_trajectories"]
