"""Periodic reward composition (paper Sec. III): phase indicators, gait specs, reward terms.

Pure numpy and scipy, no simulator: every piece can be used and tested on its own.
"""

from sb3_gaits.rewards.composition import (
    MEASUREMENT_NAMES,
    TRANSITION_NAMES,
    Measurements,
    RewardBreakdown,
    RewardWeights,
    component_weights,
    compose_reward,
    multi_gait_reward,
    single_gait_reward,
)
from sb3_gaits.rewards.gait import (
    DEFAULT_KAPPA,
    FOOT_NAMES,
    GAITS,
    QUANTITY_NAMES,
    GaitSpec,
    Phase,
    make_gait,
    symmetric_gait,
    two_beat_gait,
)
from sb3_gaits.rewards.indicator import (
    expected_indicator,
    expected_indicator_grid,
    lifted_vonmises_cdf,
)
from sb3_gaits.rewards.terms import (
    OMEGA_SCALED_TERMS,
    check_omega_scaled,
    omega,
    q_action_diff,
    q_foot_force,
    q_foot_speed,
    q_hop_symmetry,
    q_orientation,
    q_pelvis_acc,
    q_speed_error,
    q_standing_cost,
    q_torque,
    step_measurements,
)

__all__ = [
    "DEFAULT_KAPPA",
    "FOOT_NAMES",
    "GAITS",
    "QUANTITY_NAMES",
    "GaitSpec",
    "Measurements",
    "Phase",
    "RewardBreakdown",
    "RewardWeights",
    "MEASUREMENT_NAMES",
    "OMEGA_SCALED_TERMS",
    "TRANSITION_NAMES",
    "component_weights",
    "check_omega_scaled",
    "compose_reward",
    "expected_indicator",
    "expected_indicator_grid",
    "lifted_vonmises_cdf",
    "make_gait",
    "multi_gait_reward",
    "omega",
    "q_action_diff",
    "q_foot_force",
    "q_foot_speed",
    "q_hop_symmetry",
    "q_orientation",
    "q_pelvis_acc",
    "q_speed_error",
    "q_standing_cost",
    "q_torque",
    "single_gait_reward",
    "step_measurements",
    "symmetric_gait",
    "two_beat_gait",
]
