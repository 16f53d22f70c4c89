"""The configuration of a SAC training run, its presets, and how command-line options fill them.

:class:`TrainConfig` is the resolved configuration, saved with every run (``config.json``) and in
every checkpoint. ``uncertain-crowd train`` options left at None take the preset's value
(:func:`resolve_config`); every option is described in ``uncertain-crowd train --help``.

Presets:

- ``paper``: the paper's schedule (section V-A, Table I): 500 episodes of ``multi_scenario``,
  Adam 1e-3 then 1e-4 from episode 200, gamma 0.99, tau 0.005, alpha from 0.1 down to -0.01 at
  5e-6 per gradient update (reached after 22,000 updates), batch 256, one update per env step of
  10 robots (UTD 0.1). About an hour per 100 episodes on 2 cores (see the README).
- ``quick``: a small policy in a few minutes on 2 cores: the same trunk with half the filters
  and half the FC widths (16; 128, 64), 40 episodes of ``multi_scenario`` with 6 robots, time
  limit 250 steps, batch 128, UTD 0.25 (11,000-12,700 updates), and the schedules compressed to
  it (the learning rate drops at episode 30; alpha reaches alpha_l after 8,000 updates instead
  of 22,000). Measured on the 2-core development machine, otherwise idle (``results/
  quick_preset/``): the baseline trains in 341-353 s and reaches 87.5 %, 51.5 % and 99 %
  success in ``sensor_malfunction`` (20 robots, 10 repeats) for seeds 0, 1, 2 (batch 64, the
  earlier value: 236-256 s and 11 %, 35 %, 91.5 %); the run-to-run spread at this budget is
  large. One torch thread: at these sizes a second thread waiting passively between operations
  (``OMP_WAIT_POLICY=PASSIVE``, which ``train`` sets) costs more than it gives
  (``BENCHMARKS.md``).
- ``study``: a policy for studies over training seeds, in at most 20 minutes of training on one
  core: the quick preset's half-width trunk, batch 128, UTD 0.25, on ``multi_scenario`` with its
  own robot count and time limits, 70 episodes, the learning rate dropping to 1e-4 at episode
  50, alpha reaching alpha_l after 15,000 updates, and
  in-training evaluations in ``sensor_malfunction`` (3 episodes every 10), the scene the
  targets are measured in. Measured results: ``results/study/``.

Device and precision (``device``, ``precision``; :mod:`trainers.hardware`) default to ``auto``
in every preset: CUDA when torch sees a GPU, and bf16 autocast on a CPU with bf16 units.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from trainers.hardware import DEVICES, PRECISIONS

POLICIES = ("uncertainty", "baseline")


@dataclass
class TrainConfig:
    """A resolved SAC run configuration (see ``uncertain-crowd train --help`` for each field)."""

    policy: str = "uncertainty"
    preset: str = "paper"
    predictor: str | None = None
    scenario: str = "multi_scenario"
    n_robots: int | None = None
    max_cycles: int | None = None
    env_options: dict[str, Any] = field(default_factory=dict)
    episodes: int = 500
    buffer_size: int = 300_000
    batch_size: int = 256
    utd: float = 0.1
    learning_starts: int = 5_000
    random_transitions: int = 5_000
    gamma: float = 0.99
    tau: float = 0.005
    lr: float = 1e-3
    lr_after: float = 1e-4
    lr_drop_episode: int = 200
    alpha_h: float = 0.1
    alpha_l: float = -0.01
    v_decay: float = 5e-6
    target_entropy: float = -2.0
    alpha_init: float = 0.1
    negative_alpha: str = "gaussian"
    speed_cap_gain: float = 0.0
    mean_reads_uncertainty: bool = True
    conv_channels: int = 32
    fc_sizes: tuple[int, int] = (256, 128)
    eval_every: int = 25
    eval_episodes: int = 5
    eval_scenario: str | None = None
    eval_seed: int = 1_000_000
    checkpoint_every: int = 10
    save_buffer: bool = True
    seed: int = 0
    torch_threads: int = 2
    device: str = "auto"
    precision: str = "auto"

    def validate(self) -> None:
        """Raise ValueError naming the first bad value."""
        if self.policy not in POLICIES:
            raise ValueError(f"unknown policy {self.policy!r}; valid policies: {list(POLICIES)}")
        if self.preset not in PRESETS:
            raise ValueError(f"unknown preset {self.preset!r}; valid presets: {list(PRESETS)}")
        positive = ("episodes", "buffer_size", "batch_size", "eval_every", "checkpoint_every",
                    "torch_threads", "conv_channels")
        for name in positive:
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        for name in ("learning_starts", "random_transitions", "eval_episodes", "lr_drop_episode"):
            value = getattr(self, name)
            if int(value) != value or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        if not self.utd > 0:
            raise ValueError(f"utd (gradient updates per stored transition) must be > 0, "
                             f"got {self.utd!r}")
        if not (self.lr > 0 and self.lr_after > 0):
            raise ValueError(f"learning rates must be > 0, got lr={self.lr}, "
                             f"lr_after={self.lr_after}")
        if self.device not in DEVICES:
            raise ValueError(f"unknown device {self.device!r}; valid devices: {list(DEVICES)}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"unknown precision {self.precision!r}; valid precisions: "
                             f"{list(PRECISIONS)}")
        if self.negative_alpha not in ("gaussian", "action"):
            raise ValueError(f"unknown negative_alpha {self.negative_alpha!r}; valid choices: "
                             f"['gaussian', 'action']")
        if len(self.fc_sizes) != 2 or min(self.fc_sizes) < 1:
            raise ValueError(f"fc_sizes must be two widths >= 1, got {self.fc_sizes!r}")
        if self.policy == "uncertainty" and not self.predictor:
            raise ValueError(
                "--policy uncertainty needs --predictor PATH (a predictor checkpoint from "
                "`uncertain-crowd train-predictor`); the baseline (--policy baseline) needs none"
            )
        if not (isinstance(self.speed_cap_gain, (int, float)) and 0 <= self.speed_cap_gain < 1e6):
            raise ValueError(f"speed_cap_gain must be a finite number >= 0, got "
                             f"{self.speed_cap_gain!r}")
        if self.policy == "baseline" and self.speed_cap_gain:
            raise ValueError("--speed-cap-gain is for --policy uncertainty (it caps the speed by "
                             "the predicted uncertainty); the baseline has none")
        if not isinstance(self.mean_reads_uncertainty, bool):
            raise ValueError(f"mean_reads_uncertainty must be True or False, got "
                             f"{self.mean_reads_uncertainty!r}")
        if self.policy == "baseline" and not self.mean_reads_uncertainty:
            raise ValueError("--mean-reads-uncertainty False is for --policy uncertainty (the "
                             "baseline reads no uncertainty)")
        if self.policy == "baseline" and self.predictor:
            raise ValueError("--predictor is for --policy uncertainty; the baseline reads three "
                             "stacked scans and no predictor")

    def to_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["fc_sizes"] = list(self.fc_sizes)
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> TrainConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names - {"autocast_bf16"})
        if unknown:
            raise ValueError(f"unknown config field(s) {unknown}; valid fields: {sorted(names)}")
        d = dict(d)
        if "autocast_bf16" in d:  # configs written before --precision
            d.setdefault("precision", "bf16" if d.pop("autocast_bf16") else "fp32")
        if "fc_sizes" in d:
            d["fc_sizes"] = tuple(d["fc_sizes"])
        return cls(**d)


PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "quick": {
        "n_robots": 6, "max_cycles": 250, "episodes": 40, "buffer_size": 100_000,
        "batch_size": 128, "utd": 0.25, "learning_starts": 1_000, "random_transitions": 1_000,
        "lr_drop_episode": 30, "v_decay": 0.11 / 8_000, "conv_channels": 16,
        "fc_sizes": (128, 64), "eval_every": 10, "eval_episodes": 2, "checkpoint_every": 10,
        "torch_threads": 1,
    },
    "study": {
        "episodes": 70, "buffer_size": 200_000, "batch_size": 128, "utd": 0.25,
        "learning_starts": 2_000, "random_transitions": 2_000, "lr_drop_episode": 50,
        "v_decay": 0.11 / 15_000, "conv_channels": 16, "fc_sizes": (128, 64),
        "eval_every": 10, "eval_episodes": 3, "eval_scenario": "sensor_malfunction",
        "checkpoint_every": 10, "torch_threads": 1,
    },
}


def resolve_config(preset: str, **options: Any) -> TrainConfig:
    """The preset's configuration with every option that is not None put over it."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; valid presets: {list(PRESETS)}")
    names = {f.name for f in dataclasses.fields(TrainConfig)}
    unknown = sorted(set(options) - names)
    if unknown:
        raise ValueError(f"unknown option(s) {unknown}; valid options: {sorted(names)}")
    values = {**PRESETS[preset], **{k: v for k, v in options.items() if v is not None}}
    if values.get("predictor") is not None:
        values["predictor"] = str(values["predictor"])
    if "fc_sizes" in values:
        values["fc_sizes"] = tuple(values["fc_sizes"])
    cfg = TrainConfig(preset=preset, **values)
    cfg.validate()
    return cfg


__all__ = ["POLICIES", "PRESETS", "TrainConfig", "resolve_config"]
