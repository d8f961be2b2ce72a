"""``sb3-gaits sweep``: one training run per (gait, seed), as Ray tasks, in one folder.

Layout of ``OUT``::

    OUT/runs/<gait>_seed<seed>/          rl-zoo log folder of that run (checkpoints, TensorBoard)
    OUT/runs/<gait>_seed<seed>/eval.json  its final evaluation rows
    OUT/runs/<gait>_seed<seed>/DONE       written last: a resumed sweep skips the run
    OUT/summary.json                      every finished run's evaluation, one row per speed

Ray: ``RAY_ADDRESS`` joins a cluster, otherwise a local Ray (bound to loopback) starts and
stops at the end. An interrupt (Ctrl-C) cancels the running tasks and stops a Ray it started,
leaving no worker processes behind; finished runs keep their ``DONE`` markers.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path


def run_dir(out: Path, gait: str, seed: int) -> Path:
    return out / "runs" / f"{gait}_seed{seed}"


def train_and_evaluate(
    gait: str,
    seed: int,
    out: str,
    n_timesteps: int,
    train_args: Sequence[str],
    eval_speeds: Sequence[float],
    eval_episodes: int,
    eval_steps: int,
) -> list[dict]:
    """One sweep run: train, evaluate the final agent, then mark the run done."""
    from sb3_gaits.evaluation import evaluate_agent
    from sb3_gaits.train import main as train_main
    from sb3_gaits.zoo import gait_env_id

    folder = run_dir(Path(out), gait, seed)
    folder.mkdir(parents=True, exist_ok=True)
    train_main(
        [
            "--gait",
            gait,
            "--seed",
            str(seed),
            "-n",
            str(n_timesteps),
            "-f",
            str(folder),
            "--eval-freq",
            "-1",
            *train_args,
        ]
    )
    env_id = gait_env_id(gait)
    runs = sorted((folder / "ppo_lstm").glob(f"{env_id}_*"), key=lambda p: p.stat().st_mtime)
    result = evaluate_agent(
        runs[-1], speeds=eval_speeds, episodes=eval_episodes, steps=eval_steps, seed=seed
    )
    rows = [{**row, "seed": seed} for row in result.rows]
    (folder / "eval.json").write_text(json.dumps(rows, indent=2, default=float))
    (folder / "DONE").write_text("done\n")
    return rows


def sweep(
    gaits: Sequence[str],
    seeds: Sequence[int],
    out: str | Path,
    n_timesteps: int,
    train_args: Sequence[str] = (),
    eval_speeds: Sequence[float] = (0.5, 1.0),
    eval_episodes: int = 2,
    eval_steps: int = 400,
    cpus_per_run: float = 2.0,
) -> list[dict]:
    """Run every missing (gait, seed) as a Ray task; return all finished runs' rows.

    :param gaits: gait presets.
    :param seeds: seeds.
    :param out: the sweep folder.
    :param n_timesteps: samples per run.
    :param train_args: further ``sb3_gaits.train`` arguments (``--hyperparams ...``).
    :param eval_speeds: commanded speeds of the final evaluation.
    :param eval_episodes: evaluation episodes per speed.
    :param eval_steps: steps per evaluation episode.
    :param cpus_per_run: CPUs each run's task asks Ray for.
    """
    import ray

    from sb3_gaits.ray_vec_env import start_or_join_ray
    from sb3_gaits.rewards import make_gait

    for gait in gaits:
        make_gait(gait)  # an unknown name fails here, listing the presets
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = start_or_join_ray(log_to_driver=False)
    task = ray.remote(num_cpus=cpus_per_run, max_retries=0)(train_and_evaluate)
    pending = {}
    try:
        for gait in gaits:
            for seed in seeds:
                if (run_dir(out, gait, seed) / "DONE").is_file():
                    print(f"skipping {gait} seed {seed}: already done")
                    continue
                pending[
                    task.remote(
                        gait,
                        seed,
                        str(out),
                        n_timesteps,
                        list(train_args),
                        list(eval_speeds),
                        eval_episodes,
                        eval_steps,
                    )
                ] = (gait, seed)
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            gait, seed = pending.pop(ready[0])
            try:
                ray.get(ready[0])
                print(f"finished {gait} seed {seed}")
            except ray.exceptions.RayError as err:
                print(f"FAILED {gait} seed {seed}: {err}")
    except KeyboardInterrupt:
        print(f"stopping {len(pending)} unfinished runs", file=sys.stderr, flush=True)
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
    rows = []
    for gait in gaits:
        for seed in seeds:
            path = run_dir(out, gait, seed) / "eval.json"
            if path.is_file():
                rows += json.loads(path.read_text())
    (out / "summary.json").write_text(json.dumps(rows, indent=2))
    return rows
