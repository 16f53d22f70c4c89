"""The training budget of ``benchmarks/sb3_sac.py``: an SB3 callback that stops ``learn`` at a
wall-clock (or env-step) budget, saves the snapshots and counts what SB3 does not."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm

from uncertain_crowd.env import outcome_name


def snapshot_name(minutes: float) -> str:
    """``snapshot_<M>min.zip``."""
    return f"snapshot_{minutes:g}min.zip"


class WallClockBudget(BaseCallback):
    """Stops ``learn`` at the wall-clock (or env-step) budget, saves the snapshots, counts
    episodes, training outcomes and black-death rows, and shows a wall-clock progress bar."""

    def __init__(self, minutes: float, snapshot_minutes: float, max_env_steps: int | None,
                 out: Path, progress: bool) -> None:
        super().__init__(verbose=0)
        self.budget_s = minutes * 60.0
        self.snapshot_minutes, self.snapshot_s = snapshot_minutes, snapshot_minutes * 60.0
        self.max_env_steps, self.out, self.progress = max_env_steps, out, progress
        self.next_snapshot = 1
        self.snapshots: list[dict[str, Any]] = []
        self.env_steps = 0
        self.episodes = 0
        self.live_rows = 0
        self.outcomes = {"success": 0, "collision": 0, "stuck": 0}
        self.stopped_by = "learn"
        self.start = 0.0
        self.elapsed = 0.0
        self.bar: Any = None
        self._last_bar = 0.0

    def _on_training_start(self) -> None:
        self.start = time.perf_counter()
        self.bar = tqdm(total=round(self.budget_s), unit="s", desc="SB3 SAC training",
                        disable=not self.progress,
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n}/{total} s "
                                   "{postfix}")

    def _count(self) -> None:
        self.env_steps += 1
        dones, infos = self.locals["dones"], self.locals["infos"]
        if np.all(dones):
            self.episodes += 1  # the phantom step: nobody lives in it
            return
        for info in infos:
            if "outcome_code" in info:  # black_death gives finished robots {} infos
                self.live_rows += 1
            if info.get("outcome_code", 0):  # 0: still running
                self.outcomes[outcome_name(info["outcome_code"])] += 1

    def _on_step(self) -> bool:
        self._count()
        self.elapsed = time.perf_counter() - self.start
        while self.snapshot_s > 0 and self.elapsed >= self.next_snapshot * self.snapshot_s \
                and self.next_snapshot * self.snapshot_s < self.budget_s:
            self._save_snapshot(self.next_snapshot * self.snapshot_minutes)
            self.next_snapshot += 1
        if self.elapsed - self._last_bar >= 1.0:
            self._last_bar = self.elapsed
            self._refresh_bar()
        if self.elapsed >= self.budget_s:
            self.stopped_by = "minutes"
            return False
        if self.max_env_steps is not None and self.env_steps >= self.max_env_steps:
            self.stopped_by = "max_env_steps"
            return False
        return True

    def _refresh_bar(self) -> None:
        self.bar.n = min(round(self.elapsed), self.bar.total)
        rate = self.env_steps / max(self.elapsed, 1e-9)
        self.bar.set_postfix_str(f"env steps {self.env_steps} ({rate:.0f}/s), updates "
                                 f"{self.model._n_updates}, episodes {self.episodes}")
        if self.episodes:
            self.logger.record("rollout/robot_success_rate",
                               self.outcomes["success"] / max(1, sum(self.outcomes.values())))
        self.logger.record("time/env_steps_per_s", rate)

    def _save_snapshot(self, at_minutes: float) -> None:
        path = self.out / snapshot_name(at_minutes)
        self.model.save(path)
        self.snapshots.append({"minutes": at_minutes, "file": path.name,
                               "wall_s": self.elapsed, "env_steps": self.env_steps,
                               "updates": int(self.model._n_updates)})

    def _on_training_end(self) -> None:
        self._refresh_bar()
        self.bar.close()


__all__ = ["WallClockBudget", "snapshot_name"]
