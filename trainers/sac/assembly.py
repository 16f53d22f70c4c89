"""Building a SAC run from its configuration, in one place (:func:`assemble_run`): the device
and precision, the training env, the frozen predictor, the learner (actor, twin critics,
temperature), the observer that turns observations into actor inputs, the replay buffer, the
learning-rate schedule and the random streams; plus the episode seeds and the CSV logs of a run
folder. :class:`trainers.sac.trainer.Trainer` runs what this builds."""

from __future__ import annotations

import csv
import dataclasses
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from trainers.common.hardware import resolve_device, resolve_precision
from trainers.sac.config import TrainConfig
from trainers.sac.learner import SoftActorCritic
from trainers.sac.replay import ReplayBuffer
from trainers.sac.schedules import LearningRateSchedule, TemperatureSchedule

if TYPE_CHECKING:
    from policies.actors import SquashedGaussianActor


def episode_seed(seed: int, episode: int) -> int:
    """The env seed of training episode ``episode`` (a 32-bit hash of (seed, episode))."""
    return int(np.random.SeedSequence([int(seed), int(episode)]).generate_state(1)[0])


def load_predictor(path: str | Path, env: Any) -> Any:
    """The frozen predictor at ``path``; ValueError when it does not fit ``env``'s LiDAR."""
    from policies.predictor import UncertaintyPredictor

    lidar = env.unwrapped.lidar
    predictor = UncertaintyPredictor.load(path, n_beams=lidar.n_beams)
    if not np.isclose(predictor.max_range, lidar.max_range):
        raise ValueError(f"predictor {path} was trained for max_range {predictor.max_range} m, "
                         f"the env has {lidar.max_range} m")
    if not predictor.calibrated:
        warnings.warn(f"predictor {path} has no calibration (sigma_lo, sigma_hi); the mapping of "
                      f"eq. 6 uses its log-variance bounds", stacklevel=2)
    return predictor.requires_grad_(False).eval()


def build_learner(cfg: TrainConfig, n_beams: int, max_range: float, predictor: Any = None,
                  generator: torch.Generator | None = None,
                  device: torch.device | str = "cpu") -> SoftActorCritic:
    """Actor, twin critics and learner for ``cfg`` (weights initialised on the CPU from
    ``generator``, then moved to ``device``, so a seed gives the same initial weights anywhere);
    ``cfg.precision`` must be resolved (``fp32`` or ``bf16``)."""
    from policies.actors import GaussianActor, UncertaintyAwareActor
    from policies.critics import TwinQCritic

    # options every preset sets: not None in a resolved configuration
    assert cfg.fc_sizes is not None and cfg.precision is not None
    assert cfg.gamma is not None and cfg.tau is not None and cfg.lr is not None
    assert cfg.target_entropy is not None and cfg.alpha_init is not None
    widths: dict[str, Any] = {"conv_channels": cfg.conv_channels,
                              "fc_sizes": tuple(cfg.fc_sizes)}
    actor: SquashedGaussianActor
    if cfg.policy == "uncertainty":
        actor = UncertaintyAwareActor.from_predictor(
            predictor, negative_alpha=cfg.negative_alpha, speed_cap_gain=cfg.speed_cap_gain,
            mean_reads_uncertainty=cfg.mean_reads_uncertainty,
            fault_evidence=cfg.fault_evidence, fault_mask=cfg.fault_mask, generator=generator,
            **widths)
        assert cfg.alpha_h is not None and cfg.alpha_l is not None and cfg.v_decay is not None
        temperature = TemperatureSchedule(cfg.alpha_h, cfg.alpha_l, cfg.v_decay)
    else:
        actor = GaussianActor(n_beams, max_range, generator=generator, **widths)
        temperature = None
    critic = TwinQCritic.for_actor(actor, generator=generator)
    actor, critic = actor.to(device), critic.to(device)
    return SoftActorCritic(actor, critic, temperature, cfg.gamma, cfg.tau, cfg.lr,
                           cfg.target_entropy, cfg.alpha_init, cfg.precision)


def training_env(cfg: TrainConfig) -> Any:
    """The env the run trains in: the config's scenario, inside ``RandomSensorFaults`` when
    ``fault_augmentation`` names malfunction kinds (in-training evaluations use a plain env)."""
    from trainers.common.env_spec import make_env

    env = make_env(cfg.env_spec())
    if cfg.fault_augmentation:
        from uncertain_crowd.wrappers import RandomSensorFaults

        env = RandomSensorFaults(env, tuple(cfg.fault_augmentation))
    return env


@dataclass
class RunParts:
    """Everything a SAC run is made of, before any episode (:func:`assemble_run`)."""

    cfg: TrainConfig  # resolved, with the precision resolved for the device
    device: torch.device
    env: Any  # the training env (inside RandomSensorFaults with fault_augmentation)
    predictor: Any  # the frozen predictor of the uncertainty-aware policy, else None
    sac: SoftActorCritic
    observer: Any
    buffer: ReplayBuffer
    lr_schedule: LearningRateSchedule
    act_gen: torch.Generator  # actions
    update_gen: torch.Generator  # gradient updates
    replay_rng: np.random.Generator  # replay sampling
    probe_rng: np.random.Generator  # the in-training uncertainty probe's states


def _seeded(seed: int, stream: int, n: int = 1) -> list[int]:
    return [int(x) for x in np.random.SeedSequence([seed, stream]).generate_state(n)]


def assemble_run(cfg: TrainConfig) -> RunParts:
    """Build a run from a resolved configuration (:meth:`TrainConfig.resolved`, or one saved in
    a run folder); ValueError naming the options still unset otherwise.

    The device and the precision are resolved here, once, and the precision is kept in the
    returned ``cfg`` (saved with the run, so a resumed run keeps it). Every random stream is
    seeded from ``cfg.seed``: the initial weights (stream 1), actions, updates and replay
    sampling (stream 2), the probe states (stream 3).
    """
    from policies.observers import observer_for

    unset = cfg.unresolved()
    if unset:
        raise ValueError(f"a run needs a resolved configuration (TrainConfig.resolved()); "
                         f"options still unset: {unset}")
    assert cfg.device is not None and cfg.precision is not None  # not unresolved
    device = resolve_device(cfg.device)
    cfg = dataclasses.replace(cfg, precision=resolve_precision(cfg.precision, device))
    assert cfg.seed is not None and cfg.torch_threads is not None and cfg.buffer_size is not None
    assert cfg.lr is not None and cfg.lr_after is not None and cfg.lr_drop_episode is not None
    torch.set_num_threads(cfg.torch_threads)
    env = training_env(cfg)
    # validate() requires --predictor for the uncertainty policy
    predictor = (load_predictor(str(cfg.predictor), env).to(device)
                 if cfg.policy == "uncertainty" else None)
    base = env.unwrapped
    init = torch.Generator().manual_seed(_seeded(cfg.seed, 1)[0])
    sac = build_learner(cfg, base.lidar.n_beams, base.lidar.max_range, predictor, init, device)
    act, update, replay = _seeded(cfg.seed, 2, 3)
    return RunParts(
        cfg=cfg, device=device, env=env, predictor=predictor, sac=sac,
        observer=observer_for(sac.actor, predictor, env, len(base.possible_agents)),
        buffer=ReplayBuffer(cfg.buffer_size, sac.actor.obs_dim),
        lr_schedule=LearningRateSchedule(cfg.lr, cfg.lr_after, cfg.lr_drop_episode),
        act_gen=torch.Generator().manual_seed(act),
        update_gen=torch.Generator().manual_seed(update),
        replay_rng=np.random.default_rng(replay),
        probe_rng=np.random.default_rng(_seeded(cfg.seed, 3)[0]))


def outcome_rates(outcomes: list[str]) -> dict[str, float]:
    n = max(len(outcomes), 1)
    return {f"{k}_rate": outcomes.count(k) / n for k in ("success", "collision", "stuck")}


class CsvLog:
    """Append rows to a CSV file; on resume, drop the rows of episodes after the checkpoint."""

    def __init__(self, path: Path, fields: tuple[str, ...], keep_before: int | None):
        self.path, self.fields = path, fields
        rows = []
        if keep_before is not None and path.exists():
            with open(path, newline="") as f:
                rows = [r for r in csv.DictReader(f) if int(r["episode"]) < keep_before]
        self._write(rows, "w")

    def _write(self, rows: list[dict], mode: str) -> None:
        with open(self.path, mode, newline="") as f:
            w = csv.DictWriter(f, fieldnames=self.fields)
            if mode == "w":
                w.writeheader()
            w.writerows(rows)

    def add(self, row: dict[str, Any]) -> None:
        self._write([{k: row.get(k, "") for k in self.fields}], "a")


__all__ = ["CsvLog", "RunParts", "assemble_run", "build_learner", "episode_seed",
           "load_predictor", "outcome_rates", "training_env"]
