"""``uncertain-crowd detect-faults``: how well each per-beam score tells a broken beam from a
healthy one, measured from outside on rollouts that no detector was developed on.

Protocol (lockstep): for each malfunction, effective FOV and seed, two copies of the scene (the
same seed), one healthy and one under :class:`~uncertain_crowd.wrappers.SensorMalfunction`, are
driven by the same commands from a controller that ignores the scan (turn to the goal, a speed
drawn per robot in [0.3, 1.0] m/s), so both copies have the very same trajectories. Each score
runs on each copy with its own state.

- **Positives**: the blind beams of the faulty copy whose reading the fault changed by more than
  ``--min-change`` m (a fault that leaves the reading true is harmless and cannot be seen).
  ``stuck`` is split into ``stuck_return`` (the beam is stuck at a return) and ``stuck_max``
  (stuck at the maximum range: it looks like free space).
- **Negatives** (AUROC): the same beams in the healthy copy, at every step.
- **False positives** at the threshold (``--threshold``, the detector's ``SUSPECT`` level): the
  share of every beam of the healthy copy scoring at least it, and of the faulty copy's seen
  (healthy) beams.

Scores: ``evidence`` (:class:`~uncertain_crowd.core.fault_detector.FaultDetector`, all signals),
each of its signals alone (``evidence:<signal>``), ``naive`` (no memory: a reading inside the
robot, a return unchanged for one step while the robot moved, the spread of the last 10 changes of
the reading over 0.5 m), and with ``--predictor`` the predictor's normalised sigma (eq. 5) beam by
beam. With ``--predictor`` the table ``actor_input.csv`` gives the AUROC, faulty against healthy
per robot-step, of what the uncertainty-aware actor acts on: the log-std of eq. 6 (the speed cap
is a decreasing function of the same quantity, so it has the same AUROC) from the predictor's
sigma alone, and from the sigma combined with the evidence
(:func:`policies.fault_aware.with_fault_evidence`).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from policies.atomic_io import atomic_open, write_text_atomic
from trainers.common.stats import auroc
from trainers.evaluation.malfunctions import MALFUNCTIONS

NAIVE_WINDOW = 10


@dataclass
class DetectFaultsArgs:
    """Measure per-beam fault scores as detectors in the lockstep protocol (module docstring):
    AUROC and false-positive rates per malfunction and effective FOV, in one table."""

    out: Path = Path("runs/fault_detection")
    """Output folder (detectors.csv, actor_input.csv, REPORT.md, config.json)."""
    seeds: tuple[int, ...] = tuple(range(30000, 30010))
    """Scene seeds (the detector was developed on 10000-10003: keep these apart)."""
    malfunctions: tuple[str, ...] = tuple(MALFUNCTIONS)
    """Malfunctions (see trainers.evaluation.malfunctions.MALFUNCTIONS)."""
    fovs_deg: tuple[float, ...] = (90.0, 60.0)
    """Effective fields of view, degrees."""
    scenario: str = "sensor_malfunction"
    """Scenario of the rollouts."""
    n_robots: int = 20
    """Robots per scene."""
    steps: int = 300
    """Control steps per rollout (fewer when every robot has ended)."""
    min_change: float = 0.2
    """A blind beam is a positive where the fault changed its reading by more than this (m)."""
    threshold: float = 0.5
    """Score at or above which a beam counts as flagged (false and true positive rates)."""
    predictor: Path | None = Path("results/predictor/predictor.pt")
    """Predictor whose sigma is scored too, with the actor-input table (None: skip)."""


@dataclass
class Lockstep:
    healthy: np.ndarray    # (T, N, B) m, NaN where a robot has ended
    faulty: np.ndarray     # (T, N, B)
    velocity: np.ndarray   # (T, N, 2)
    blind: np.ndarray      # (B,) bool
    angles: np.ndarray     # (B,)
    max_range: float
    robot_radius: float


def scan_blind_commands(goals: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """(v, w) that turn each robot to its goal (distance, bearing) and drive at ``speed``."""
    v = np.clip(np.cos(goals[:, 1]), 0.0, 1.0) * np.minimum(speed, np.clip(goals[:, 0], 0.05, 1))
    return np.column_stack([v, np.clip(1.5 * goals[:, 1], -1.0, 1.0)]).astype(np.float32)


def lockstep_rollout(seed: int, malfunction: str, fov: float, scenario: str = "sensor_malfunction",
                     n_robots: int | None = 20, steps: int = 300) -> Lockstep:
    """One scene healthy and under ``malfunction`` at ``fov``, on the same trajectories."""
    import uncertain_crowd
    from uncertain_crowd.wrappers import SensorMalfunction

    kind, fill = MALFUNCTIONS[malfunction]
    kw = {} if n_robots is None else {"n_robots": n_robots}
    envs = [uncertain_crowd.parallel_env(scenario=scenario, **kw) for _ in range(2)]
    bad = SensorMalfunction(envs[1], fov, kind=kind, **({} if fill is None else
                                                          {"fill_value": fill}))
    base = envs[0].unwrapped
    b, names = base.lidar.n_beams, base.possible_agents
    index = {a: i for i, a in enumerate(names)}
    speed = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(7,))).uniform(
        0.3, 1.0, len(names))
    shape = (steps, len(names))
    healthy, faulty = np.full((*shape, b), np.nan), np.full((*shape, b), np.nan)
    velocity = np.full((*shape, 2), np.nan)
    obs_h, obs_f = envs[0].reset(seed=seed)[0], bad.reset(seed=seed)[0]
    t = 0
    for t in range(steps):
        live = list(obs_h)
        if not live:
            break
        i = np.array([index[a] for a in live])
        flat_h = np.stack([obs_h[a] for a in live])
        healthy[t, i], velocity[t, i] = flat_h[:, :b], flat_h[:, b + 2:b + 4]
        faulty[t, i] = np.stack([obs_f[a][:b] for a in live])
        act = dict(zip(live, scan_blind_commands(flat_h[:, b:b + 2], speed[i])))
        obs_h, obs_f = envs[0].step(act)[0], bad.step(act)[0]
    else:
        t = steps
    return Lockstep(healthy[:t], faulty[:t], velocity[:t], ~bad.inside,
                    np.asarray(base.lidar.angles), float(base.lidar.max_range),
                    float(base.robot_radius))


def run_online(make: Callable[[int], Any], scans: np.ndarray, velocity: np.ndarray
               ) -> np.ndarray:
    """Run a per-step scorer (``make(n_robots)`` gives one with ``reset`` and a call
    ``(robots, scans, velocities) -> (k, B)``) over a rollout: (T, N, B), NaN where ended."""
    t_steps, n, _ = scans.shape
    scorer = make(n)
    scorer.reset()
    out = np.full(scans.shape, np.nan)
    for t in range(t_steps):
        live = np.flatnonzero(np.isfinite(scans[t, :, 0]))
        if len(live):
            out[t, live] = scorer(live, scans[t, live], velocity[t, live])
    return out


def naive_scores(run: Lockstep, scans: np.ndarray) -> np.ndarray:
    """The memoryless score (module docstring), (T, N, B)."""
    inside = scans < run.robot_radius - 1e-3
    diff = np.diff(scans, axis=0, prepend=np.nan)
    moving = (np.abs(run.velocity) > 0.02).any(-1, keepdims=True)
    still = (np.abs(diff) < 1e-5) & (scans < run.max_range - 1e-3) & moving
    rough = np.full(scans.shape, 0.0)
    for t in range(1, len(scans)):
        window = diff[max(1, t - NAIVE_WINDOW + 1):t + 1]
        if len(window) >= 2:
            rough[t] = np.nan_to_num(np.std(window, axis=0)) / 0.5
    score = np.maximum(np.maximum(inside, still).astype(float), np.clip(rough, 0.0, 1.0))
    return np.where(np.isfinite(scans), score, np.nan)


def evidence_maker(run: Lockstep, signals: tuple[str, ...] | None = None) -> Callable:
    from uncertain_crowd.core.fault_detector import SIGNALS, FaultDetector

    def make(n: int) -> FaultDetector:
        return FaultDetector(n, run.angles, run.max_range, run.robot_radius,
                             signals=signals or SIGNALS)
    return make


def observer_input(scans: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """The env's flat observations ``[scan | goal | velocity]`` of some robots, goal zero (no
    observer reads it)."""
    return np.concatenate([scans, np.zeros((len(scans), 2)), velocities],
                          axis=1).astype(np.float32)


class _SigmaScorer:
    """The predictor's normalised sigma per beam, as the uncertainty-aware actor reads it
    (:class:`~policies.observers.PredictorObserver`, its clipping included)."""

    def __init__(self, predictor, n: int):
        from policies.observers import PredictorObserver

        self.observer = PredictorObserver(predictor, n)
        self.fresh = True

    def reset(self) -> None:
        self.fresh = True

    def __call__(self, robots, scans, velocities):
        advance = self.observer.reset if self.fresh else self.observer.step
        self.fresh = False
        return advance(robots, observer_input(scans, velocities))[:, -self.observer.n_beams:]


def cell_rows(name: str, malfunction: str, fov: float, runs: list[Lockstep],
              scores: list[tuple[np.ndarray, np.ndarray]], args: DetectFaultsArgs) -> list[dict]:
    """The table rows of one score over one cell's rollouts (``scores``: healthy, faulty)."""
    groups = ({"stuck_return": True, "stuck_max": False} if malfunction == "stuck"
              else {malfunction: None})
    rows = []
    for group, returns in groups.items():
        parts: dict[str, list[np.ndarray]] = {k: [] for k in ("pos", "neg", "fp_all", "fp_seen")}
        for run, (sh, sf) in zip(runs, scores):
            changed = np.abs(run.faulty - run.healthy) > args.min_change
            if returns is not None:  # stuck: split by what the beam is stuck at
                first = np.argmax(np.isfinite(run.faulty[:, :, 0]), axis=0)
                stuck_at = run.faulty[first, np.arange(run.faulty.shape[1])]  # (N, B)
                ret = (stuck_at < run.max_range - 1e-3)[None]
                changed &= ret if returns else ~ret
            blind = run.blind
            parts["pos"].append(sf[:, :, blind][changed[:, :, blind]])
            parts["neg"].append(sh[:, :, blind][np.isfinite(sh[:, :, blind])])
            parts["fp_all"].append(sh[np.isfinite(sh)])
            seen = sf[:, :, ~blind]
            parts["fp_seen"].append(seen[np.isfinite(seen)])
        pos, neg, fp_all, fp_seen = (np.concatenate(x) for x in parts.values())
        rows.append({"score": name, "malfunction": group, "fov_deg": fov,
                     "auroc": auroc(pos, neg), "positives": len(pos),
                     "tpr": float(np.mean(pos >= args.threshold)) if len(pos) else float("nan"),
                     "fpr_healthy": float(np.mean(fp_all >= args.threshold)),
                     "fpr_seen_beams": float(np.mean(fp_seen >= args.threshold))})
    return rows


def observed_log_std(run: Lockstep, scans: np.ndarray, predictor, fault_aware: bool
                     ) -> np.ndarray:
    """Eq. 6's log-std per live robot-step of a rollout (flattened), from what the
    uncertainty-aware actor reads (:class:`~policies.observers.PredictorObserver`: the paper's
    form, or the fault-aware one with its detector)."""
    import torch

    from policies.mapping import uncertainty_mapping
    from policies.observers import PredictorObserver
    from uncertain_crowd.core.fault_detector import FaultDetector

    n, b = scans.shape[1], scans.shape[2]
    detector = (FaultDetector(n, run.angles, run.max_range, run.robot_radius)
                if fault_aware else None)
    observer = PredictorObserver(predictor, n, fault_detector=detector)
    out = []
    for t in range(len(scans)):  # every robot starts at t = 0 (the scene's reset), then ends
        live = np.flatnonzero(np.isfinite(scans[t, :, 0]))
        raw = observer_input(scans[t, live], run.velocity[t, live])
        x = observer.reset(live, raw) if t == 0 else observer.step(live, raw)
        scan_norm = torch.as_tensor(x[:, :b] / float(predictor.max_range))
        out.append(uncertainty_mapping(scan_norm, torch.as_tensor(x[:, -b:]),
                                       predictor.sigma_lo, predictor.sigma_hi).numpy())
    return np.concatenate(out)


def changed_steps(run: Lockstep, min_change: float) -> np.ndarray:
    """Per live robot-step (flattened in :func:`observed_log_std`'s order): does the fault change
    any beam's reading by more than ``min_change`` m at this step?"""
    diff = np.abs(np.nan_to_num(run.faulty) - np.nan_to_num(run.healthy)) > min_change
    changed = diff.any(-1)
    return np.concatenate([changed[t, np.isfinite(run.healthy[t, :, 0])]
                           for t in range(len(run.healthy))])


def actor_input_rows(malfunction: str, fov: float, predictor, runs: list[Lockstep],
                     min_change: float = 0.2) -> list[dict]:
    """AUROC (faulty against healthy robot-steps) of eq. 6's log-std, paper form and fault-aware:
    over every robot-step, and over the robot-steps where the fault changes a reading by more
    than ``min_change`` m (on the others both copies read the same scan now; only a memory of
    earlier steps can tell them apart)."""
    changed = np.concatenate([changed_steps(r, min_change) for r in runs])
    out = []
    for form in ("paper", "fault_aware"):
        aware = form == "fault_aware"
        h = np.concatenate([observed_log_std(r, r.healthy, predictor, aware) for r in runs])
        f = np.concatenate([observed_log_std(r, r.faulty, predictor, aware) for r in runs])
        out.append({"form": form, "malfunction": malfunction, "fov_deg": fov,
                    "auroc_log_std": auroc(f, h),
                    "auroc_log_std_changed": (auroc(f[changed], h[changed]) if changed.any()
                                              else float("nan")),
                    "changed_share": float(changed.mean()),
                    "mean_log_std_healthy": float(h.mean()),
                    "mean_log_std_faulty": float(f.mean()), "robot_steps": len(h)})
    return out


def write_csv(path: Path, rows: list[dict]) -> None:
    with atomic_open(path, newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def score_cell(malfunction: str, fov: float, args: DetectFaultsArgs, predictor
               ) -> tuple[list[dict], list[dict]]:
    """Every score's rows, and the actor-input rows, of one (malfunction, FOV) cell."""
    from uncertain_crowd.core.fault_detector import SIGNALS

    runs = [lockstep_rollout(s, malfunction, fov, args.scenario, args.n_robots, args.steps)
            for s in args.seeds]
    makers: dict[str, Callable[[Lockstep], Callable]] = {
        "evidence": lambda r: evidence_maker(r),
        **{f"evidence:{sig}": (lambda r, sig=sig: evidence_maker(r, (sig,))) for sig in SIGNALS
           if sig != "spread"},
    }
    if predictor is not None:
        makers["sigma"] = lambda r: (lambda n: _SigmaScorer(predictor, n))
    rows = []
    for name, maker in makers.items():
        scores = [(run_online(maker(r), r.healthy, r.velocity),
                   run_online(maker(r), r.faulty, r.velocity)) for r in runs]
        rows += cell_rows(name, malfunction, fov, runs, scores, args)
    naive = [(naive_scores(r, r.healthy), naive_scores(r, r.faulty)) for r in runs]
    rows += cell_rows("naive", malfunction, fov, runs, naive, args)
    actor = ([] if predictor is None
             else actor_input_rows(malfunction, fov, predictor, runs, args.min_change))
    return rows, actor


def actor_table(actor: list[dict], key: str) -> list[str]:
    """A markdown table of ``key`` of the actor-input rows: a row per form, a column per cell."""
    lines = ["| form | " + " | ".join(f"{r['malfunction']} {r['fov_deg']:g}"
                                      for r in actor if r["form"] == "paper") + " |",
             "|---|" + "---|" * (len(actor) // 2)]
    for form in ("paper", "fault_aware"):
        lines.append(f"| {form} | " + " | ".join(
            f"{r[key]:.3f}" for r in actor if r["form"] == form) + " |")
    return lines


def report(rows: list[dict], actor: list[dict], args: DetectFaultsArgs) -> str:
    """REPORT.md: AUROC per score and malfunction at each FOV, the evidence's error rates, and
    what the actor acts on."""
    lines = ["# Per-beam fault detection", "",
             f"Lockstep protocol (`trainers/evaluation/fault_detection.py`): `{args.scenario}`, "
             f"{args.n_robots} robots, up to {args.steps} steps, seeds "
             f"{args.seeds[0]}-{args.seeds[-1]} ({len(args.seeds)}); positives: blind beams "
             f"changed by more than {args.min_change:g} m; negatives: the same beams healthy; "
             f"threshold {args.threshold:g}.", ""]
    groups = list(dict.fromkeys(r["malfunction"] for r in rows))
    for fov in args.fovs_deg:
        lines += [f"## AUROC at FOV {fov:g} deg", "",
                  "| score | " + " | ".join(groups) + " |",
                  "|---|" + "---|" * len(groups)]
        for name in dict.fromkeys(r["score"] for r in rows):
            cells = {r["malfunction"]: r for r in rows if r["score"] == name
                     and r["fov_deg"] == fov}
            lines.append(f"| {name} | " + " | ".join(
                f"{cells[g]['auroc']:.3f}" if g in cells else "-" for g in groups) + " |")
        ev = {r["malfunction"]: r for r in rows if r["score"] == "evidence"
              and r["fov_deg"] == fov}
        lines += ["", f"`evidence` at threshold {args.threshold:g}, FOV {fov:g} deg:", "",
                  "| malfunction | positives | true positives | false positives, healthy copy "
                  "| false positives, seen beams of the faulty copy |", "|---|---|---|---|---|"]
        lines += [f"| {g} | {r['positives']} | {100 * r['tpr']:.1f} % | "
                  f"{100 * r['fpr_healthy']:.2f} % | {100 * r['fpr_seen_beams']:.2f} % |"
                  for g, r in ev.items()]
        lines.append("")
    if actor:
        lines += ["## What the actor acts on", "",
                  "AUROC of eq. 6's log-std, faulty against healthy robot-steps (the speed cap "
                  "orders the robot-steps the same way):", ""] + actor_table(actor, "auroc_log_std")
        lines += ["", "The same on the robot-steps where the fault changes a reading by more than "
                  f"{args.min_change:g} m now (on the others the two copies read the same scan; "
                  "only a memory of earlier steps can tell them apart), and the share of such "
                  "robot-steps:", ""] + actor_table(actor, "auroc_log_std_changed")
        lines.append("| share of robot-steps changed | " + " | ".join(
            f"{r['changed_share']:.2f}" for r in actor if r["form"] == "paper") + " |")
        lines.append("")
    return "\n".join(lines)


def main(args: DetectFaultsArgs) -> Path:
    """Run every cell (resuming from ``<out>/cells/``) and write the tables and REPORT.md."""
    from tqdm import tqdm

    from uncertain_crowd.validation import check_choices, check_real

    check_choices("malfunctions", args.malfunctions, tuple(MALFUNCTIONS), item="malfunction")
    for fov in args.fovs_deg:
        check_real("fovs_deg", fov, 0.0, 180.0, low_open=True, high_open=True, unit="degrees")
    if not args.seeds:
        raise ValueError("seeds must name at least one seed")
    predictor = None
    if args.predictor is not None:
        import torch

        from policies.predictor import UncertaintyPredictor

        torch.set_num_threads(1)
        predictor = UncertaintyPredictor.load(args.predictor).eval()
    cells_dir = args.out / "cells"
    cells_dir.mkdir(parents=True, exist_ok=True)
    rows, actor = [], []
    grid = [(m, f) for f in args.fovs_deg for m in args.malfunctions]
    for malfunction, fov in tqdm(grid, desc="detect-faults cells"):
        path = cells_dir / f"{malfunction}-fov{fov:g}.json"
        if path.is_file():
            done = json.loads(path.read_text())
        else:
            cell_rows_, actor_rows = score_cell(malfunction, fov, args, predictor)
            done = {"rows": cell_rows_, "actor": actor_rows}
            write_text_atomic(path, json.dumps(done, indent=1) + "\n")
        rows += done["rows"]
        actor += done["actor"]
    write_csv(args.out / "detectors.csv", rows)
    if actor:
        write_csv(args.out / "actor_input.csv", actor)
    write_text_atomic(args.out / "config.json",
                      json.dumps(asdict(args), indent=2, default=str) + "\n")
    write_text_atomic(args.out / "REPORT.md", report(rows, actor, args))
    print(f"detect-faults: {args.out / 'REPORT.md'}")
    return args.out


__all__ = ["DetectFaultsArgs", "Lockstep", "lockstep_rollout", "main", "naive_scores",
           "scan_blind_commands"]
