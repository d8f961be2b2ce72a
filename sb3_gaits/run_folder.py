"""Where rl-zoo and this package keep a model's files: the one module that knows the layouts.

- a run folder, ``logs/ppo_lstm/<env id>_<k>/``: checkpoints ``rl_model_<N>_steps.zip``
  with their statistics ``rl_model_vecnormalize_<N>_steps.pkl`` beside them; the final
  ``<env id>.zip`` or ``best_model.zip``; ``<env id>/`` with ``args.yml``, ``config.yml`` and
  the final ``vecnormalize.pkl``;
- a snapshot, ``training_runs/<name>/`` (``sb3-gaits snapshot``): one checkpoint with its
  statistics, and ``args.yml`` and ``config.yml`` beside them;
- a trained agent, ``trained_agents/ppo_lstm/<env id>_1/`` (``sb3-gaits ship``, rl-zoo's
  trained-agents layout): ``<env id>.zip`` and ``<env id>/`` with its ``vecnormalize.pkl``,
  ``config.yml`` and ``args.yml``.

Evaluation, warm starts, shipping, snapshots and the zoo glue find files through these
functions. rl-zoo's own helpers (``rl_zoo3.utils.get_saved_hyperparams``,
``get_model_path``) expect its command-line layout of ``-f FOLDER --env ID --exp-id K`` and
the final model; these also take a bare checkpoint or snapshot.
"""

from __future__ import annotations

import re
from pathlib import Path

#: The rl-zoo algorithm name this package's MirrorRecurrentPPO takes over.
ALGO = "ppo_lstm"
#: Where the shipped agents live in a source checkout, in rl-zoo's trained-agents layout.
TRAINED_AGENTS = Path(__file__).resolve().parents[1] / "trained_agents"
#: rl-zoo's names of the files that describe a run.
META_FILES = ("config.yml", "args.yml")
_CHECKPOINT = re.compile(r"rl_model_(\d+)_steps")


def checkpoint_name(samples: int) -> str:
    """The file name SB3's ``CheckpointCallback`` gives the model at ``samples``."""
    return f"rl_model_{int(samples)}_steps.zip"


def checkpoint_sample_count(path: str | Path) -> int | None:
    """The sample count in a checkpoint's name ``rl_model_<N>_steps.zip``; None for other
    names (a final model)."""
    match = _CHECKPOINT.fullmatch(Path(path).stem)
    return int(match[1]) if match else None


def model_sample_count(path: str | Path) -> int | None:
    """The samples ``path``'s model was trained on: from a checkpoint's name, else the
    ``num_timesteps`` SB3 saves in every model zip (a final or shipped model); None when
    the file holds neither."""
    import json
    import zipfile

    samples = checkpoint_sample_count(path)
    if samples is not None:
        return samples
    try:
        with zipfile.ZipFile(path) as archive:
            samples = json.loads(archive.read("data")).get("num_timesteps")
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return int(samples) if isinstance(samples, int) else None


def checkpoint_stats_path(path: str | Path) -> Path:
    """The ``VecNormalize`` statistics saved beside a checkpoint ``rl_model_<N>_steps.zip``."""
    path = Path(path)
    return path.with_name(path.name.replace("rl_model_", "rl_model_vecnormalize_")).with_suffix(
        ".pkl"
    )


def newest_checkpoint(folder: Path) -> tuple[Path, int]:
    """The newest ``rl_model_<N>_steps.zip`` in ``folder``, and N; ``ValueError`` if none."""
    found = [
        (samples, path)
        for path in Path(folder).glob("rl_model_*_steps.zip")
        if (samples := checkpoint_sample_count(path)) is not None
    ]
    if not found:
        raise ValueError(f"no rl_model_<N>_steps.zip checkpoint in {folder}")
    samples, path = max(found)
    return path, samples


def read_zoo_yaml(path: Path) -> dict:
    """An rl-zoo ``args.yml`` or ``config.yml`` as a dict (rl-zoo writes them as the (key,
    value) pairs of an OrderedDict, which only yaml's unsafe loader reads)."""
    import yaml

    return dict(yaml.load(Path(path).read_text(), Loader=yaml.UnsafeLoader))


def meta_folder(model: Path, env_id: str | None = None) -> Path | None:
    """The folder holding the ``config.yml`` / ``args.yml`` that describe ``model``: its run's
    ``<env id>/`` subfolder (any env's when ``env_id`` is None), else its own folder (a
    snapshot); None when there is none."""
    model = Path(model)
    if env_id:
        subfolders = [model.parent / env_id]
    else:
        subfolders = sorted(p for p in model.parent.iterdir() if p.is_dir())
    for folder in (*subfolders, model.parent):
        if any((folder / name).is_file() for name in META_FILES):
            return folder
    return None


def copy_meta_files(model: Path, dest: Path, env_id: str | None = None) -> None:
    """Copy the ``config.yml`` / ``args.yml`` that describe ``model`` (:func:`meta_folder`)
    into the folder ``dest``; nothing when there are none."""
    import shutil

    folder = meta_folder(model, env_id)
    for name in META_FILES if folder else ():
        if (folder / name).is_file():
            shutil.copy2(folder / name, Path(dest) / name)


def find_vecnormalize(model: Path, env_id: str) -> Path | None:
    """The ``VecNormalize`` statistics that belong to ``model``: a checkpoint's own first (in a
    run folder, ``<env id>/vecnormalize.pkl`` is the final or best model's, saved at another
    sample count), then the run's or the trained agent's ``<env id>/vecnormalize.pkl``, then a
    ``vecnormalize.pkl`` beside the model."""
    model = Path(model)
    for candidate in (
        checkpoint_stats_path(model),
        model.parent / env_id / "vecnormalize.pkl",
        model.parent / "vecnormalize.pkl",
    ):
        if candidate.is_file():
            return candidate
    return None


def training_env_id(model: Path) -> str:
    """The env id ``model`` was trained on, from the ``args.yml`` that describes it."""
    folder = meta_folder(model)
    if folder is not None and (folder / "args.yml").is_file():
        env_id = read_zoo_yaml(folder / "args.yml").get("env")
        if env_id:
            return str(env_id)
    raise ValueError(
        f"cannot tell which env {Path(model).name} was trained on (no args.yml beside it): "
        "pass the env id"
    )


def resolve_agent(agent: str | Path, env_id: str | None) -> tuple[Path, str]:
    """A model ``.zip`` or a folder (run, snapshot or trained agent) as (zip path, env id).

    A folder gives its final ``Cassie*-v0.zip``, else (a run still training) its
    ``best_model.zip``, else its newest checkpoint. The env id is ``env_id``, else the zip's
    name when it is a registered id, else that of the ``args.yml`` that describes it.
    """
    import gymnasium as gym

    agent = Path(agent)
    if agent.is_dir():
        finals = sorted(agent.glob("Cassie*-v0.zip"))
        if env_id is not None:
            finals = [z for z in finals if z.stem == env_id]
        fallbacks = [agent / "best_model.zip"] if (agent / "best_model.zip").is_file() else []
        try:
            fallbacks.append(newest_checkpoint(agent)[0])
        except ValueError:
            pass
        if not finals and not fallbacks:
            raise ValueError(
                f"no agent in {agent}: it holds no Cassie*-v0.zip, best_model.zip or "
                "rl_model_<N>_steps.zip"
            )
        agent = (finals or fallbacks)[0]
    if not agent.is_file():
        raise ValueError(f"agent {agent} does not exist")
    if env_id is None:
        if agent.stem in gym.registry:
            env_id = agent.stem
        else:
            try:
                env_id = training_env_id(agent)
            except ValueError:
                raise ValueError(
                    f"cannot tell the env of {agent.name} (no args.yml beside it): pass --env "
                    "(one of the sb3_gaits ids)"
                ) from None
    return agent, env_id


def trained_agent_folder(env_id: str, root: Path = TRAINED_AGENTS) -> Path:
    """The folder ``sb3-gaits ship`` writes ``env_id``'s agent to (experiment 1 of rl-zoo's
    trained-agents layout), under ``root``."""
    return Path(root) / ALGO / f"{env_id}_1"


def trained_agent_model(env_id: str, root: Path = TRAINED_AGENTS) -> Path:
    """The shipped model of ``env_id`` under ``root``."""
    return trained_agent_folder(env_id, root) / f"{env_id}.zip"
