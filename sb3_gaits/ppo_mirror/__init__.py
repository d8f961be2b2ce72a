"""Recurrent PPO with a mirror loss and whole-trajectory minibatches.

- :mod:`~sb3_gaits.ppo_mirror.ppo_mirror`: the algorithm, :class:`MirrorRecurrentPPO` (its
  short ``train()``: PPO's loss and the mirror loss);
- :mod:`~sb3_gaits.ppo_mirror.buffers`: the rollout buffer that cuts trajectories, values them
  with the critic and serves padded, masked minibatches;
- :mod:`~sb3_gaits.ppo_mirror.collectors`: rollout collection, in process or in the env workers.
"""

from sb3_gaits.ppo_mirror.buffers import TrajectoryBatch, TrajectoryRolloutBuffer
from sb3_gaits.ppo_mirror.collectors import (
    ActorWorkerCollector,
    InProcessCollector,
    RolloutCollector,
)
from sb3_gaits.ppo_mirror.ppo_mirror import MirrorRecurrentPPO
from sb3_gaits.trajectories import TrajectoryIndex, split_trajectories

__all__ = [
    "ActorWorkerCollector",
    "InProcessCollector",
    "MirrorRecurrentPPO",
    "RolloutCollector",
    "TrajectoryBatch",
    "TrajectoryIndex",
    "TrajectoryRolloutBuffer",
    "split_trajectories",
]
