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
      rollout and update.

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
        self._clock = time.perf_counter()
        self._last_timesteps = 0

    def _on_training_start(self) -> None:
        n_envs = self.training_env.num_envs
        self._sums = [defaultdict(float) for _ in range(n_envs)]
        self._records = [GaitRecord() for _ in range(n_envs)]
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
            if done:
                self._finish_episode(i, info)
        return True

    def _finish_episode(self, i: int, info: dict) -> None:
        record, sums = self._records[i], self._sums[i]
        steps = max(len(record), 1)
        episode = {f"gait/{k}": v / steps for k, v in sums.items()}
        episode["gait/fall_rate"] = float(bool(info.get("fell") or info.get("physics_error")))
        if len(record) > 1 and "commanded_offset" in info:
            metrics = gait_fidelity(record, info["commanded_offset"], info["commanded_duty"])
            episode["gait/contact_agreement"] = 0.5 * (
                metrics["contact_agreement_left"] + metrics["contact_agreement_right"]
            )
            for name in (
                "duty_factor_error",
                "duty_factor_left",
                "duty_factor_right",
                "phase_offset_error",
                "vx_error",
                "forward_speed",
                "commanded_forward_speed",
                "force_in_swing",
                "force_in_stance",
            ):
                episode[f"gait/{name}"] = metrics[name]
        self._episodes.append(episode)
        self._sums[i] = defaultdict(float)
        self._records[i] = GaitRecord()

    def _on_rollout_end(self) -> None:
        now = time.perf_counter()
        samples = self.num_timesteps - self._last_timesteps
        if now > self._clock and samples > 0:
            self.logger.record("gait/samples_per_second", samples / (now - self._clock))
        self._clock, self._last_timesteps = now, self.num_timesteps
        if not self._episodes:
            return
        keys = {k for episode in self._episodes for k in episode}
        for key in sorted(keys):
            values = [e[key] for e in self._episodes if key in e and np.isfinite(e[key])]
            if values:
                self.logger.record(key, float(np.mean(values)))
