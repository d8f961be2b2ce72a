"""Every agent shipped in trained_agents/ loads and stays up for 400 steps (10 s)."""

import os

import numpy as np
import pytest

import sb3_gaits  # noqa: F401
from sb3_gaits.evaluation import make_eval_env, replay_env_kwargs
from sb3_gaits.zoo import ALGO, TRAINED_AGENTS

SHIPPED = sorted(TRAINED_AGENTS.glob(f"{ALGO}/*_1/*.zip"))
#: The command each shipped gait is checked at.
COMMAND = {"CassieWalk-v0": (1.0, 0.0), "CassieHop-v0": (0.5, 0.0)}

pytestmark = pytest.mark.skipif(
    not os.environ.get("MENAGERIE_ROOT"), reason="no offline Cassie model (MENAGERIE_ROOT)"
)


@pytest.mark.parametrize("agent", SHIPPED, ids=[a.stem for a in SHIPPED])
def test_shipped_agent_stays_up_for_400_steps(agent):
    from sb3_gaits.ppo_mirror import MirrorRecurrentPPO

    env_id = agent.stem
    model = MirrorRecurrentPPO.load(agent, device="cpu")
    kwargs = dict(
        replay_env_kwargs(agent, env_id),  # e.g. its physics rate; from rest
        command=COMMAND.get(env_id, (0.5, 0.0)),
        max_episode_steps=400,
    )
    env = make_eval_env(env_id, kwargs, agent.parent / env_id / "vecnormalize.pkl")
    env.seed(0)
    obs, state, start = env.reset(), None, np.ones(1, dtype=bool)
    for step in range(400):
        action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
        obs, _, start, infos = env.step(action)
        if start[0]:
            assert step == 399 and not infos[0]["fell"], f"fell at step {step}"
