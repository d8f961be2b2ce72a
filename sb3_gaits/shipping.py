"""``sb3-gaits ship CHECKPOINT --gait NAME``: a trained agent into the package, with its evidence.

1. Evaluates the checkpoint against the gait's fidelity bar (:mod:`sb3_gaits.bar`,
   dynamics randomization on); refuses to ship an agent that misses it unless forced.
2. Writes the agent in rl-zoo's trained-agents layout, so that ``sb3-gaits enjoy --gait NAME``
   and stock ``python -m rl_zoo3.enjoy --algo ppo_lstm --gym-packages sb3_gaits -f
   trained_agents`` run it::

       trained_agents/ppo_lstm/CassieWalk-v0_1/CassieWalk-v0.zip
       trained_agents/ppo_lstm/CassieWalk-v0_1/CassieWalk-v0/{vecnormalize.pkl,config.yml,args.yml}

   The optimizer state is dropped (a fresh optimizer is saved), which halves the file.
3. Writes the evidence beside the README's figures (``docs/agents/NAME/``): the evaluation
   table with the bar's verdicts (``evaluation.txt``, ``evaluation.json``), the paper's Fig. 5
   for the agent (``fig5.png``), the learning curve from a snapshot's ``learning_curve.csv``
   (``learning_curve.png``) and a short headless-rendered GIF (``NAME.gif``).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sb3_gaits.bar import all_passed, get_bar, verdict_table
from sb3_gaits.plotting import save_learning_curve
from sb3_gaits.run_folder import (
    TRAINED_AGENTS,
    checkpoint_stats_path,
    copy_meta_files,
    find_vecnormalize,
    trained_agent_folder,
)
from sb3_gaits.zoo import REPO_ROOT, gait_env_id, load_model

DOCS_AGENTS = REPO_ROOT / "docs" / "agents"


@dataclass
class Shipped:
    """Where :func:`ship` put things, and whether the bar was met."""

    agent: Path
    evidence: Path
    bar_met: bool


def export_agent(checkpoint: Path, env_id: str, dest_root: Path) -> Path:
    """Write ``checkpoint`` (with its VecNormalize statistics and the ``config.yml`` /
    ``args.yml`` that describe it, :func:`sb3_gaits.run_folder.meta_folder`) as experiment 1
    of ``env_id`` under ``dest_root``; an older export of the same env is replaced."""
    stats = checkpoint_stats_path(checkpoint)
    if not stats.is_file():
        raise ValueError(f"{checkpoint} has no VecNormalize statistics beside it ({stats.name})")
    model = load_model(checkpoint)
    policy = model.policy
    # A fresh optimizer: the shipped agent acts; whoever trains it further starts Adam anew.
    policy.optimizer = policy.optimizer_class(
        [p for p in policy.parameters() if p.requires_grad],
        lr=model.lr_schedule(1),
        **policy.optimizer_kwargs,
    )
    run = trained_agent_folder(env_id, dest_root)
    if run.exists():
        shutil.rmtree(run)
    (run / env_id).mkdir(parents=True)
    model.save(run / f"{env_id}.zip")
    shutil.copy2(stats, run / env_id / "vecnormalize.pkl")
    copy_meta_files(checkpoint, run / env_id, env_id)
    agent = run / f"{env_id}.zip"
    if (run / env_id / "args.yml").is_file():
        _write_replay_env_kwargs(agent, env_id)
    return agent


def _write_replay_env_kwargs(agent: Path, env_id: str) -> None:
    """Make the shipped ``args.yml`` carry the env an agent is replayed in: rl-zoo's enjoy
    builds its env from ``args.yml``'s ``env_kwargs`` alone, so without this it would miss
    ``config.yml``'s (the reward's force scale) and keep training-only devices (episodes that
    start moving). ``config.yml`` stays as trained."""
    import yaml

    from sb3_gaits.evaluation import replay_env_kwargs

    path = agent.parent / env_id / "args.yml"
    args = yaml.load(path.read_text(), Loader=yaml.UnsafeLoader)
    args["env_kwargs"] = replay_env_kwargs(agent, env_id)
    path.write_text(yaml.dump(args))


def save_gif(
    agent: Path,
    env_id: str,
    path: Path,
    vx: float,
    seconds: float = 5.0,
    size: tuple[int, int] = (320, 240),
    seed: int = 0,
) -> Path:
    """A headless-rendered GIF of the agent at command (vx, 0), every other policy step
    (20 frames per second at the default 40 Hz), in the env it was trained in (its physics
    rate, ...), started at rest as in the bar's evaluation."""
    from PIL import Image

    from sb3_gaits.evaluation import make_eval_env, replay_env_kwargs

    model = load_model(agent, "agent")
    width, height = size
    kwargs = dict(
        replay_env_kwargs(agent, env_id),
        command=(vx, 0.0),
        render_mode="rgb_array",
        width=width,
        height=height,
    )
    env = make_eval_env(env_id, kwargs, find_vecnormalize(agent, env_id))
    env.seed(seed)
    obs, state, start = env.reset(), None, np.ones(1, dtype=bool)
    frames = []
    for step in range(int(seconds * 40)):
        action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
        obs, _, start, _ = env.step(action)
        if step % 2 == 0:
            frames.append(Image.fromarray(env.get_images()[0]).quantize(colors=64))
        if start[0]:
            break
    env.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=50, loop=0)
    return path


def ship(
    checkpoint: str | Path,
    gait: str,
    curve_csv: str | Path | None = None,
    dest_root: str | Path = TRAINED_AGENTS,
    docs_root: str | Path = DOCS_AGENTS,
    episodes: int = 5,
    steps: int = 400,
    force: bool = False,
    seed: int = 0,
) -> Shipped:
    """Evaluate, then export ``checkpoint`` and its evidence (see the module docstring).

    :param checkpoint: ``rl_model_<N>_steps.zip`` with its VecNormalize statistics beside it.
    :param gait: the gait preset it was trained on (its bar and its env id).
    :param curve_csv: a snapshot's ``learning_curve.csv`` (default: the one beside the
        checkpoint, if any).
    :param dest_root: the trained-agents folder.
    :param docs_root: where the evidence goes, one folder per gait.
    :param episodes: evaluation episodes per commanded speed.
    :param steps: evaluation episode length in policy steps.
    :param force: ship even when the bar is not met (the verdicts say so).
    :param seed: seed of the first evaluation episode.
    :raises ValueError: when the bar is not met and ``force`` is off; nothing is written then.
    """
    from sb3_gaits.evaluation import evaluate_agent, result_json, save_force_figure

    checkpoint = Path(checkpoint)
    bar, env_id = get_bar(gait), gait_env_id(gait)
    result = evaluate_agent(
        checkpoint, env_id=env_id, speeds=bar.speeds, episodes=episodes, steps=steps, seed=seed
    )
    verdicts = bar.check(result.rows)
    met = all_passed(verdicts)
    report = f"{result.table()}\n\n{verdict_table(verdicts)}\n"
    if not met and not force:
        raise ValueError(f"{checkpoint} does not meet the {gait} bar:\n{report}")
    agent = export_agent(checkpoint, env_id, Path(dest_root))
    docs = Path(docs_root) / gait
    docs.mkdir(parents=True, exist_ok=True)
    (docs / "evaluation.txt").write_text(
        f"{checkpoint.name}, {episodes} episodes of {steps} steps per speed, "
        f"dynamics randomization on\n\n{report}"
    )
    (docs / "evaluation.json").write_text(
        json.dumps({"rows": json.loads(result_json(result)), "bar_met": met}, indent=2)
    )
    save_force_figure(result, docs / "fig5.png")
    curve = Path(curve_csv) if curve_csv else checkpoint.parent / "learning_curve.csv"
    if curve.is_file():
        save_learning_curve(curve, docs / "learning_curve.png")
    save_gif(agent, env_id, docs / f"{gait}.gif", vx=float(bar.speeds[len(bar.speeds) // 2]))
    return Shipped(agent, docs, met)
