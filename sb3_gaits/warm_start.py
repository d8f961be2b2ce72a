"""``sb3-gaits warm-start CHECKPOINT DEST --gait NAME``: begin a new gait from a trained one.

A hop policy need not learn to balance and step from scratch: it can start from a walk
checkpoint, since every single-gait env has the same observation and action spaces and the
gaits differ only in the gait block of the observation (phase ratios and clocks). Two things
stand in the way of a plain ``-i``, and this module removes both:

- The ``VecNormalize`` statistics. A single-gait env's phase ratios are constants, so their
  running variance is ~0 and any other gait's ratios normalize to the clip value (+-10): the
  new gait would start with inputs the policy has never seen. The ratio entries' means are
  shifted by the difference of the two gaits' ratios, so that the new gait's ratios normalize
  to exactly what the old one's did; every other statistic is kept. The clocks need nothing:
  sines of a uniform phase have the same statistics in every gait. The policy then tells the
  new gait by its clocks (in phase for hop) and period, which is all a single-gait policy needs.
- The sample count. Checkpoints, TensorBoard curves and the "samples to the bar" figure of the
  new run should count the new gait's samples, so the copy starts at 0 (the weights and the
  optimizer state are kept).

The result, ``DEST/rl_model_0_steps.zip`` with its statistics beside it, is resumed with
``python -m sb3_gaits.train --gait NAME -i DEST/rl_model_0_steps.zip ...``.

A multi-gait target (``--gait multi``, ``CassieMultiGait-v0``) draws a new gait every episode,
so its ratios vary and a shift of constant statistics is the wrong transformation. Instead:

- the ratio entries' mean and variance are set to those of the env's gait distribution
  (20,000 draws of its ``sample_gait``), so that the normalized ratios are spread as training
  will see them, not pinned at +-10 around the walk's constants;
- the policy's input weights on the ratio entries (the first LSTM layer of the actor and of
  the critic) are folded into that layer's bias and then set to zero, with their Adam
  moments. The source gait's ratios were constants, so all those weights ever did was add
  W x_source (x_source: the source ratios under the source's statistics, which need not be 0:
  the shipped walk's are about +-0.9) to the layer's input; in the bias they still do, so the
  warm-started policy, on the source gait, acts exactly as the source did (tested), and
  training grows the weights as the ratios start to matter.

A target whose gaits have another number of phases per foot (skip's four against walk's two:
47 observation entries against 43) has its own ratio inputs. The policy's first LSTM layers
(actor and critic) get new input weights: the columns of every block the two layouts share
(the robot's state, the command, the clocks) are copied, the target's ratio columns are zero,
and what the source's constant ratios added is folded into the bias as above, so that on the
shared inputs the new policy acts exactly as the source did (tested). The statistics of the
shared blocks are kept; the new ratio entries get the target gait's ratios as mean and a
variance of 1, so they normalize to 0 (they are constants of the target gait). The
optimizer's state is mapped: the Adam moments of the copied columns are kept, those of the
new columns start at zero, and every other parameter's state is kept as it was.

A multi-gait source is refused: it is resumed with ``-i``, not warm-started.

``sb3-gaits rescale-targets CHECKPOINT DEST --target-scale ...`` (:func:`rescale_targets`) moves
a checkpoint to an env with another PD target range, keeping what the policy commands.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym

from sb3_gaits.run_folder import checkpoint_name, checkpoint_stats_path, training_env_id

WARM_START_NAME = checkpoint_name(0)


def _gait_wrapper(env: gym.Env):
    from sb3_gaits.envs.gait_wrapper import PeriodicGaitWrapper

    layer = env
    while not isinstance(layer, PeriodicGaitWrapper):
        if not hasattr(layer, "env"):
            raise ValueError(f"{env.spec.id if env.spec else env} has no gait layer")
        layer = layer.env
    return layer


def _check_layouts(source_wrapper, target_wrapper) -> None:
    from sb3_gaits.envs.multi_gait import MultiGaitWrapper

    if isinstance(source_wrapper, MultiGaitWrapper):
        raise ValueError(
            "warm starts begin from a single-gait checkpoint (CassieWalk-v0, CassieHop-v0, ...);"
            " a multi-gait checkpoint goes on training with -i"
        )
    source_layout = source_wrapper.observation_layout
    target_layout = target_wrapper.observation_layout
    differing = [
        name
        for (name, a), (other, b) in zip(source_layout, target_layout, strict=False)
        if name != other or a.stop - a.start != b.stop - b.start
    ]
    if [n for n, _ in source_layout] != [n for n, _ in target_layout] or set(differing) - {
        "ratios"
    }:
        raise ValueError(
            f"the two gaits' observations differ in layout beyond their phase ratios "
            f"({source_layout.describe()} against {target_layout.describe()})"
        )
    if differing and isinstance(target_wrapper, MultiGaitWrapper):
        raise ValueError(
            "a multi-gait target takes two-phase gaits only; its source must be one too"
        )


def shifted_ratio_statistics(stats, source_wrapper, target_wrapper) -> None:
    """Shift ``stats.obs_rms.mean`` (a ``VecNormalize``) in place on the phase-ratio entries so
    that ``target_wrapper``'s ratios normalize as ``source_wrapper``'s did (single gaits)."""
    ratios = source_wrapper.observation_layout["ratios"]
    shift = target_wrapper.gait.ratios.ravel() - source_wrapper.gait.ratios.ravel()
    stats.obs_rms.mean[ratios] += shift


def sampled_ratio_statistics(stats, multi_gait_wrapper, draws: int = 20_000) -> None:
    """Set ``stats.obs_rms`` on the phase-ratio entries, in place, to the mean and variance of
    the ratios of ``draws`` gaits drawn as ``multi_gait_wrapper`` draws them in training."""
    import numpy as np

    rng = np.random.default_rng(0)
    ratios = np.stack([multi_gait_wrapper.sample_gait(rng).ratios.ravel() for _ in range(draws)])
    entries = multi_gait_wrapper.observation_layout["ratios"]
    stats.obs_rms.mean[entries] = ratios.mean(axis=0)
    stats.obs_rms.var[entries] = ratios.var(axis=0)


def fold_constant_inputs(model, entries: slice, values) -> None:
    """Move what the observation ``entries`` add to the first LSTM layer of the actor and of
    the critic when they hold the normalized ``values`` into that layer's bias, then zero
    their input weights and those weights' Adam moments."""
    import torch as th

    policy = model.policy
    state = policy.optimizer.state
    with th.no_grad():
        for lstm in (policy.lstm_actor, policy.lstm_critic):
            weight = lstm.weight_ih_l0
            x = th.as_tensor(values, dtype=weight.dtype)
            lstm.bias_ih_l0 += weight[:, entries] @ x
            weight[:, entries] = 0.0
            for moment in ("exp_avg", "exp_avg_sq"):
                if moment in state.get(weight, {}):
                    state[weight][moment][:, entries] = 0.0


def _column_map(source_layout, target_layout) -> list[tuple[slice, slice]]:
    """(source slice, target slice) of every block the two layouts share in size."""
    return [
        (a, b)
        for (_, a), (_, b) in zip(source_layout, target_layout, strict=True)
        if a.stop - a.start == b.stop - b.start
    ]


def widened_statistics(stats, source_layer, target_layer, target_space) -> None:
    """Give ``stats`` (a ``VecNormalize``) the target layout, in place: shared blocks keep
    their mean and variance, the target's ratio entries get its constant ratios as mean and
    a variance of 1."""
    import numpy as np
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    old = stats.obs_rms
    new = RunningMeanStd(shape=target_space.shape)
    new.count = old.count
    target_layout = target_layer.observation_layout
    for a, b in _column_map(source_layer.observation_layout, target_layout):
        new.mean[b], new.var[b] = old.mean[a], old.var[a]
    ratios = target_layout["ratios"]
    new.mean[ratios] = target_layer.gait.ratios.ravel()
    new.var[ratios] = 1.0
    stats.obs_rms = new
    stats.observation_space = target_space
    assert np.all(np.isfinite(new.mean)) and np.all(new.var > 0)


def widened_policy(model, source_layout, target_layout, target_space) -> None:
    """Give ``model``'s first LSTM layers (actor, critic) the target layout's input size, in
    place: shared blocks keep their weights, the target's ratio columns are zero (the source
    ratios were folded into the bias before, :func:`fold_constant_inputs`); the optimizer is
    rebuilt over the new parameters with its state mapped the same way."""
    import torch as th

    policy = model.policy
    columns = _column_map(source_layout, target_layout)
    old_optimizer = policy.optimizer
    old_params = old_optimizer.param_groups[0]["params"]
    replaced = {}
    with th.no_grad():
        for lstm in (policy.lstm_actor, policy.lstm_critic):
            old = lstm.weight_ih_l0
            weight = th.zeros(old.shape[0], target_space.shape[0], dtype=old.dtype)
            for a, b in columns:
                weight[:, b] = old[:, a]
            lstm.weight_ih_l0 = th.nn.Parameter(weight)
            lstm.input_size = target_space.shape[0]
            replaced[id(old)] = lstm.weight_ih_l0
    state = old_optimizer.state_dict()
    for index, param in enumerate(old_params):
        if id(param) in replaced and index in state["state"]:
            for moment in ("exp_avg", "exp_avg_sq"):
                if moment in state["state"][index]:
                    old_moment = state["state"][index][moment]
                    mapped = th.zeros_like(replaced[id(param)])
                    for a, b in columns:
                        mapped[:, b] = old_moment[:, a]
                    state["state"][index][moment] = mapped
    new_params = [replaced.get(id(p), p) for p in old_params]
    policy.optimizer = policy.optimizer_class(
        new_params, lr=model.lr_schedule(1), **policy.optimizer_kwargs
    )
    policy.optimizer.load_state_dict(state)
    policy.observation_space = model.observation_space = target_space
    policy.features_extractor._observation_space = target_space
    policy.features_extractor._features_dim = target_space.shape[0]
    policy.features_dim = target_space.shape[0]


def _normalized(stats, values, entries: slice):
    """``values`` at the observation ``entries``, normalized as ``stats`` normalizes them."""
    import numpy as np

    rms = stats.obs_rms
    scaled = (values - rms.mean[entries]) / np.sqrt(rms.var[entries] + stats.epsilon)
    return np.clip(scaled, -stats.clip_obs, stats.clip_obs)


def _checkpoint_stats(checkpoint: Path, purpose: str, env_id: str | None) -> Path:
    """The statistics of ``checkpoint`` (beside a checkpoint, or in a shipped agent's or a
    run's ``<env id>/`` folder); ``ValueError`` if either file is missing."""
    from sb3_gaits.run_folder import find_vecnormalize

    if not checkpoint.is_file():
        raise ValueError(f"{checkpoint} does not exist")
    stats_path = find_vecnormalize(checkpoint, env_id or checkpoint.stem)
    if stats_path is None:
        raise ValueError(
            f"{checkpoint_stats_path(checkpoint)} does not exist ({purpose} needs the "
            "checkpoint and its VecNormalize statistics, rl_model_vecnormalize_<N>_steps.pkl)"
        )
    return stats_path


def warm_start(
    checkpoint: str | Path,
    target_env_id: str,
    dest: str | Path,
    source_env_id: str | None = None,
) -> Path:
    """Write ``dest/rl_model_0_steps.zip`` and its ``VecNormalize`` statistics: the policy of
    ``checkpoint`` (an ``rl_model_<N>_steps.zip`` with its statistics beside it), ready to be
    trained on ``target_env_id`` with ``-i`` from a sample count of 0.

    :param checkpoint: the source checkpoint.
    :param target_env_id: the env to train next (e.g. ``CassieHop-v0``, ``CassieMultiGait-v0``).
    :param dest: folder to write (created).
    :param source_env_id: the env the checkpoint was trained on; default: from its
        ``args.yml``.
    :return: the path of the new checkpoint.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import sb3_gaits  # noqa: F401  (registers the envs)
    from sb3_gaits.envs.multi_gait import MultiGaitWrapper
    from sb3_gaits.evaluation import training_env_kwargs
    from sb3_gaits.zoo import load_model

    checkpoint = Path(checkpoint)
    stats_path = _checkpoint_stats(checkpoint, "a warm start", source_env_id)
    if target_env_id not in gym.registry:
        raise ValueError(f"unknown env id {target_env_id!r}")
    source_env_id = source_env_id or training_env_id(checkpoint)
    source = gym.make(source_env_id, **training_env_kwargs(checkpoint, source_env_id))
    source_venv = DummyVecEnv([lambda: source])
    target = DummyVecEnv([lambda: gym.make(target_env_id)])
    try:
        if source.action_space != target.action_space:
            raise ValueError(
                f"{source_env_id} and {target_env_id} have different action spaces: a policy "
                "cannot move between them"
            )
        source_layer, target_layer = _gait_wrapper(source), _gait_wrapper(target.envs[0])
        _check_layouts(source_layer, target_layer)
        # Loaded onto the source env (this checks the spaces the statistics were made for).
        stats = VecNormalize.load(str(stats_path), source_venv)
        source_layout = source_layer.observation_layout
        target_layout = target_layer.observation_layout
        source_ratios = _normalized(
            stats, source_layer.gait.ratios.ravel(), source_layout["ratios"]
        )
        widen = source.observation_space != target.observation_space
        to_multi_gait = isinstance(target_layer, MultiGaitWrapper)
        if widen:
            widened_statistics(stats, source_layer, target_layer, target.observation_space)
        elif to_multi_gait:
            sampled_ratio_statistics(stats, target_layer)
        else:
            shifted_ratio_statistics(stats, source_layer, target_layer)
    finally:
        source_venv.close()
        target.close()
    model = load_model(checkpoint)
    if widen or to_multi_gait:
        # What the source's constant ratios added moves into the bias (both layouts).
        fold_constant_inputs(model, source_layout["ratios"], source_ratios)
    if widen:
        widened_policy(model, source_layout, target_layout, target.observation_space)
    model.num_timesteps = 0
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out = dest / WARM_START_NAME
    model.save(out)
    stats.save(str(checkpoint_stats_path(out)))
    return out


def rescale_targets(
    checkpoint: str | Path,
    dest: str | Path,
    target_scale: Sequence[float],
    source_env_id: str | None = None,
) -> Path:
    """Write ``dest/<checkpoint's name>`` and its ``VecNormalize`` statistics: the policy of
    ``checkpoint`` with its target outputs rescaled for an env built with ``target_scale``.

    Under the new scale the rescaled policy commands the same mean targets and the same target
    noise in rad as the old one did, wherever its mean was inside [-1, 1]; where the old mean
    lay beyond +-1 (and the env clipped it), the new one reaches further, which is what widening
    a range is for. The action head's target rows (weights and bias) are multiplied by
    old / new scale, the fixed log std of those rows is shifted by log(old / new), and Adam's
    moment estimates of the rescaled parameters follow (the gradient of a parameter multiplied
    by r is divided by r). Everything else, the sample count among it, is kept: training goes on
    with ``-i`` and ``--env-kwargs target_scale:...``.

    :param checkpoint: the source checkpoint, ``rl_model_<N>_steps.zip`` with its statistics
        beside it.
    :param dest: folder to write (created); it must not be the checkpoint's own folder.
    :param target_scale: the new target range of each leg's five motors (hip roll, hip yaw,
        hip pitch, knee, foot), rad.
    :param source_env_id: the env the checkpoint was trained on; default: from its
        ``args.yml``. Its old scale is the ``target_scale`` it was trained with (from the rl-zoo
        files beside it), else the env's default.
    :return: the path of the new checkpoint.
    """
    import shutil

    import numpy as np
    import torch as th

    from sb3_gaits.envs.cassie import LEG_TARGET_SCALE, leg_target_scale
    from sb3_gaits.evaluation import training_env_kwargs
    from sb3_gaits.zoo import load_model

    checkpoint = Path(checkpoint)
    stats_path = _checkpoint_stats(checkpoint, "rescaling", source_env_id)
    dest = Path(dest)
    if dest.resolve() == checkpoint.parent.resolve():
        raise ValueError(f"dest {dest} is the checkpoint's own folder: pick another")
    new = leg_target_scale(target_scale)
    source_env_id = source_env_id or training_env_id(checkpoint)
    old = leg_target_scale(
        training_env_kwargs(checkpoint, source_env_id).get("target_scale", LEG_TARGET_SCALE)
    )
    model = load_model(checkpoint)
    policy = model.policy
    if policy.action_space.shape[0] < 10:
        raise ValueError(f"{checkpoint}'s policy has no 10 target outputs to rescale")
    ratio = th.as_tensor(np.tile(old / new, 2), dtype=policy.log_std.dtype)
    head = policy.action_net
    optimizer_state = policy.optimizer.state
    with th.no_grad():
        for param, r in ((head.weight, ratio[:, None]), (head.bias, ratio)):
            param[:10] *= r
            moments = optimizer_state.get(param, {})
            if "exp_avg" in moments:
                moments["exp_avg"][:10] /= r
                moments["exp_avg_sq"][:10] /= r**2
        policy.log_std[:10] += th.log(ratio)
    dest.mkdir(parents=True, exist_ok=True)
    out = dest / checkpoint.name
    model.save(out)
    shutil.copy(stats_path, checkpoint_stats_path(out))
    return out
