"""TensorBoard monitoring of gait training: reward components, falls, gait fidelity, speed."""

from __future__ import annotations

import sys
import time
from collections import defaultdict, deque
from datetime import timedelta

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
      ``gait/force_in_stance``, ``gait/flight_share``, ``gait/pelvis_height``: gait fidelity
      (:mod:`sb3_gaits.fidelity`) of the training episodes (the per-foot duty factors show a
      lopsided gait that the mean hides);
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
        self._reward_keys: list[list[str]] = [[] for _ in range(n_envs)]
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
            if not sums:  # an episode's first step names its reward terms
                self._reward_keys[i] = [k for k in info if k.startswith("reward_")]
            for key in self._reward_keys[i]:
                sums[key] += info.get(key, 0.0)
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
    # The run and hop bars' criterion: the share of whole cycles with both feet off the ground.
    "flight_share",
    # The posture: a gait that meets its schedule in a crouch shows here, not in the agreement.
    "pelvis_height",
)


def _fidelity_scalars(record: GaitRecord, info: dict, prefix: str) -> dict[str, float]:
    """Gait fidelity of ``record`` against the schedule ``info`` commands, as scalars."""
    metrics = gait_fidelity(
        record,
        info["commanded_offset"],
        info["commanded_duty"],
        info.get("commanded_touchdowns"),
    )
    out = {
        f"{prefix}contact_agreement": 0.5
        * (metrics["contact_agreement_left"] + metrics["contact_agreement_right"]),
        # The share of whole cycles with the commanded touchdowns (NaN without a whole cycle).
        f"{prefix}touchdown_match": 0.5
        * (metrics["touchdown_match_left"] + metrics["touchdown_match_right"]),
        # Where the swing's contact error lies: a late lift-off (first half), an early touchdown.
        **{
            f"{prefix}swing_contact_{half}_half": 0.5
            * (
                metrics[f"swing_contact_{half}_half_left"]
                + metrics[f"swing_contact_{half}_half_right"]
            )
            for half in ("first", "second")
        },
    }
    out.update({f"{prefix}{name}": metrics[name] for name in FIDELITY_SCALARS})
    return out


class TrainingProgressCallback(BaseCallback):
    """Plain progress lines that tell the truth on every VecEnv, in a terminal or a log file.

    At the start, a line saying that the first rollout of N samples is being collected (so the
    first TensorBoard point is expected after it); then at the end of each rollout, at most
    every ``min_interval_s`` seconds, the samples done out of the total, the samples per
    wall-clock second over the last ``window`` rollouts and updates, and the ETA at that rate.
    Counting at rollout ends is what keeps the rate honest: with env workers that collect a
    whole rollout on their own, the steps reach the callbacks only afterwards, all at once.

    :param window: rollouts the rate is measured over.
    :param min_interval_s: least seconds between two lines.
    :param stream: where the lines go (default ``sys.stdout``).
    :param verbose: verbosity.
    """

    def __init__(self, window: int = 3, min_interval_s: float = 30.0, stream=None, verbose=0):
        super().__init__(verbose)
        self.window = int(window)
        self.min_interval_s = float(min_interval_s)
        self.stream = stream
        self._marks: deque[tuple[float, int]] = deque(maxlen=self.window + 1)
        self._last_line = -float("inf")
        self._total = 0

    def _print(self, text: str) -> None:
        print(text, file=self.stream or sys.stdout, flush=True)

    def _on_training_start(self) -> None:
        # learn() has set _total_timesteps to the end count (a resumed run's included).
        self._total = int(self.model._total_timesteps)
        rollout = int(self.model.n_steps * self.training_env.num_envs)
        self._marks.clear()
        self._marks.append((time.perf_counter(), self.num_timesteps))
        self._print(
            f"collecting the first rollout of {rollout:,} samples (from {self.num_timesteps:,});"
            f" progress and the first TensorBoard point follow when it and its update are done"
        )

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        # A rollout starts after the previous one's update: the mark covers both.
        now = time.perf_counter()
        if self._marks and self.num_timesteps == self._marks[-1][1]:
            return
        self._marks.append((now, self.num_timesteps))
        if now - self._last_line >= self.min_interval_s:
            self._last_line = now
            self._print(self.progress_line())

    def _on_training_end(self) -> None:
        self._marks.append((time.perf_counter(), self.num_timesteps))
        self._print(self.progress_line())

    def progress_line(self) -> str:
        """The samples done, the recent rate and the ETA."""
        (t0, n0), (t1, n1) = self._marks[0], self._marks[-1]
        done, total = self.num_timesteps, max(self._total, 1)
        rate = (n1 - n0) / (t1 - t0) if t1 > t0 and n1 > n0 else float("nan")
        left = max(total - done, 0)
        eta = str(timedelta(seconds=round(left / rate))) if rate == rate and rate > 0 else "?"
        return (
            f"samples {done:,} / {total:,} ({100 * done / total:.1f}%), {rate:,.0f} samples/s "
            f"over the last {len(self._marks) - 1} rollouts and updates, ETA {eta}"
        )
