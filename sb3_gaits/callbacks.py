"""TensorBoard monitoring of gait training: reward components, falls, gait fidelity, speed."""

from __future__ import annotations

import time
from collections import defaultdict, deque

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_gaits.fidelity import GaitRecord, gait_fidelity


class GaitMonitorCallback(BaseCallback):
    """Logs, at the end of every rollout, means over the last ``window`` finished episodes:

    - ``gait/reward_<name>``: per-step mean of every reward component (``info["reward_*"]``);
    - ``gait/fall_rate``: share of episodes that ended in a fall or a physics error;
    - ``gait/contact_agreement``, ``gait/duty_factor_error``, ``gait/duty_factor_left``,
      ``gait/duty_factor_right``, ``gait/phase_offset_error``, ``gait/vx_error``,
      ``gait/forward_speed``, ``gait/commanded_forward_speed``, ``gait/force_in_swing``,
      ``gait/force_in_stance``: gait fidelity (:mod:`sb3_gaits.fidelity`) of the training
      episodes (the per-foot duty factors show a lopsided gait that the mean hides);
    - ``gait/samples_per_second``: environment samples per wall-clock second over the last
      rollout and update;
    - with a multi-gait env (``info["gait_family"]``), ``gait/<family>/<metric>`` for each
      family (stand, walk, run, hop, gallop): the same fidelity metrics and fall rate over the
      last ``window`` stretches of one commanded gait (an episode, or the part of it between
      two switches), and ``gait/<family>/share``, that family's share of those stretches.

    The mirror loss is logged by the algorithm (``train/mirror_loss``).

    :param window: number of recent episodes averaged.
    :param verbose: verbosity.
    """

    def __init__(self, window: int = 100, verbose: int = 0):
        super().__init__(verbose)
        self.window = int(window)
        self._episodes: deque[dict[str, float]] = deque(maxlen=self.window)
        self._sums: list[defaultdict[str, float]] = []
        self._records: list[GaitRecord] = []
        self._stretches: deque[tuple[str, dict[str, float]]] = deque(maxlen=self.window)
        self._stretch_records: list[GaitRecord] = []
        self._stretch_keys: list[tuple | None] = []
        self._stretch_infos: list[dict | None] = []
        self._clock = time.perf_counter()
        self._last_timesteps = 0

    def _on_training_start(self) -> None:
        n_envs = self.training_env.num_envs
        self._sums = [defaultdict(float) for _ in range(n_envs)]
        self._records = [GaitRecord() for _ in range(n_envs)]
        self._stretch_records = [GaitRecord() for _ in range(n_envs)]
        self._stretch_keys = [None] * n_envs
        self._stretch_infos = [None] * n_envs
        self._clock = time.perf_counter()
        self._last_timesteps = self.num_timesteps

    def _on_step(self) -> bool:
        infos, dones = self.locals["infos"], self.locals["dones"]
        for i, (info, done) in enumerate(zip(infos, dones, strict=True)):
            sums = self._sums[i]
            for key, value in info.items():
                if key.startswith("reward_"):
                    sums[key] += value
            if "phi" in info and "foot_contact" in info:
                self._records[i].add(info)
                if "gait_family" in info:
                    self._add_to_stretch(i, info)
            if done:
                self._finish_episode(i, info)
                if self._stretch_keys[i] is not None:
                    self._finish_stretch(
                        i, fell=bool(info.get("fell") or info.get("physics_error"))
                    )
        return True

    def _finish_episode(self, i: int, info: dict) -> None:
        record, sums = self._records[i], self._sums[i]
        steps = max(len(record), 1)
        episode = {f"gait/{k}": v / steps for k, v in sums.items()}
        episode["gait/fall_rate"] = float(bool(info.get("fell") or info.get("physics_error")))
        if len(record) > 1 and "commanded_offset" in info:
            episode.update(_fidelity_scalars(record, info, "gait/"))
        self._episodes.append(episode)
        self._sums[i] = defaultdict(float)
        self._records[i] = GaitRecord()

    # --- per gait family (multi-gait envs) -------------------------------------------------------
    def _add_to_stretch(self, i: int, info: dict) -> None:
        """Add a step to env i's stretch of one commanded gait, closing the stretch first when
        the gait changed (a switch)."""
        key = (info["gait_family"], info["commanded_offset"], tuple(info["commanded_duty"]))
        if self._stretch_keys[i] is not None and key != self._stretch_keys[i]:
            self._finish_stretch(i, fell=False)
        self._stretch_keys[i], self._stretch_infos[i] = key, info
        self._stretch_records[i].add(info)

    def _finish_stretch(self, i: int, fell: bool) -> None:
        record, info = self._stretch_records[i], self._stretch_infos[i]
        scalars = {"fall_rate": float(fell)}
        if len(record) > 1:
            scalars.update(_fidelity_scalars(record, info, ""))
        self._stretches.append((info["gait_family"], scalars))
        self._stretch_records[i] = GaitRecord()
        self._stretch_keys[i] = self._stretch_infos[i] = None

    def _log_families(self) -> None:
        by_family: defaultdict[str, list[dict[str, float]]] = defaultdict(list)
        for family, scalars in self._stretches:
            by_family[family].append(scalars)
        for family, stretches in sorted(by_family.items()):
            self.logger.record(f"gait/{family}/share", len(stretches) / len(self._stretches))
            for key in sorted({k for s in stretches for k in s}):
                values = [s[key] for s in stretches if key in s and np.isfinite(s[key])]
                if values:
                    self.logger.record(f"gait/{family}/{key}", float(np.mean(values)))

    def _on_rollout_end(self) -> None:
        now = time.perf_counter()
        samples = self.num_timesteps - self._last_timesteps
        if now > self._clock and samples > 0:
            self.logger.record("gait/samples_per_second", samples / (now - self._clock))
        self._clock, self._last_timesteps = now, self.num_timesteps
        if self._stretches:
            self._log_families()
        if not self._episodes:
            return
        keys = {k for episode in self._episodes for k in episode}
        for key in sorted(keys):
            values = [e[key] for e in self._episodes if key in e and np.isfinite(e[key])]
            if values:
                self.logger.record(key, float(np.mean(values)))


#: The fidelity metrics logged per episode (and per gait family), besides the agreement.
FIDELITY_SCALARS = (
    "duty_factor_error",
    "duty_factor_left",
    "duty_factor_right",
    "phase_offset_error",
    "vx_error",
    "forward_speed",
    "commanded_forward_speed",
    "force_in_swing",
    "force_in_stance",
)


def _fidelity_scalars(record: GaitRecord, info: dict, prefix: str) -> dict[str, float]:
    """Gait fidelity of ``record`` against the schedule ``info`` commands, as scalars."""
    metrics = gait_fidelity(record, info["commanded_offset"], info["commanded_duty"])
    out = {
        f"{prefix}contact_agreement": 0.5
        * (metrics["contact_agreement_left"] + metrics["contact_agreement_right"])
    }
    out.update({f"{prefix}{name}": metrics[name] for name in FIDELITY_SCALARS})
    return out
