"""The study's options and tables: variants, malfunctions, behaviour scenes, folder names
(used by :mod:`trainers.study`, which runs the study, and :mod:`trainers.study_report`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from trainers.reproduce_protocol import MODES
from trainers.task_graph import BackendArgs

#: variant -> training options over the preset (``policy`` says which actor)
VARIANTS: dict[str, dict[str, Any]] = {
    "baseline": {"policy": "baseline"},
    # the unaware baseline trained with sensor-fault augmentation of two kinds; dropout and stuck
    # beams stay unseen, so the sweep has faults that no variant saw
    "baseline_aug": {"policy": "baseline", "fault_augmentation": ("fill", "noise")},
    "uncertainty": {"policy": "uncertainty"},
    "uncertainty_cap1": {"policy": "uncertainty", "speed_cap_gain": 1.0},
    "uncertainty_mono1": {"policy": "uncertainty", "speed_cap_gain": 1.0,
                          "mean_reads_uncertainty": False},
    "uncertainty_mono05": {"policy": "uncertainty", "speed_cap_gain": 0.5,
                           "mean_reads_uncertainty": False},
    # the fault-aware uncertainty (policies.fault_aware) in the structural form and the paper's
    "uncertainty_fault": {"policy": "uncertainty", "speed_cap_gain": 1.0,
                          "mean_reads_uncertainty": False, "fault_evidence": True},
    "uncertainty_fault_paper": {"policy": "uncertainty", "fault_evidence": True},
    # uncertainty_fault trained with baseline_aug's augmentation (the same kinds, so dropout and
    # stuck beams stay unseen): the actor meets the evidence and the masked beams in training
    "uncertainty_fault_aug": {"policy": "uncertainty", "speed_cap_gain": 1.0,
                              "mean_reads_uncertainty": False, "fault_evidence": True,
                              "fault_augmentation": ("fill", "noise")},
}
# the same variants trained on multi_scenario's "hazards" set instead of the
# paper's
VARIANTS.update({f"{v}_hazards": {**VARIANTS[v], "env_options": {"training_set": "hazards"}}
                 for v in ("baseline", "uncertainty", "uncertainty_cap1", "uncertainty_mono1")})
# the baselines and the fault-aware variant trained on multi_scenario's "broad" set
VARIANTS.update({f"{v}_broad": {**VARIANTS[v], "env_options": {"training_set": "broad"}}
                 for v in ("baseline", "baseline_aug", "uncertainty_fault_aug")})
#: malfunction -> (SensorMalfunction kind, fill value in metres or None)
MALFUNCTIONS: dict[str, tuple[str, float | None]] = {
    "fill0.1": ("fill", 0.1),    # the paper's 0.1 m
    "fill0.4": ("fill", 0.4),    # the paper's other reading: 0.1 of the normalised range
    "fill4": ("fill", 4.0),      # the maximum range: the blind sector looks free
    "noise": ("noise", None),    # detectable: the reading jumps from step to step
    "dropout": ("dropout", None),
    "stuck": ("stuck", None),
}
#: behaviour scene -> (scenario, options): paper V-B's scenes, made harder in one respect each
BEHAVIOURS: dict[str, tuple[str, dict[str, Any]]] = {
    "encounter": ("encounter", {"lateral_jitter": 0.1}),            # the paper's, 0.5 m/s
    "encounter_fast": ("encounter", {"lateral_jitter": 0.1, "obstacle_speed": 1.0}),
    "corridor0.4": ("narrow_corridor", {"width": 0.4}),              # the paper's width
    "corridor0.7": ("narrow_corridor", {"width": 0.7}),
    "corridor1.0": ("narrow_corridor", {"width": 1.0}),
    "uncertain_corridor": ("uncertain_corridor", {"noisy_side": "left"}),  # the paper's
}
#: behaviour scenario -> (the metric its table shows, its unit)
SCENE_METRICS = {"encounter": ("min_distance_m", "m"), "narrow_corridor": ("entered_rate", "%"),
                 "uncertain_corridor": ("clearance_noisy_m", "m")}
#: generalisation scene -> (scenario, options): evaluation-only families that no training set
#: holds (uncertain_crowd/scenarios/generalisation.py; "crowd" is `random` at five times the
#: training density), with the fixed test seeds GENERALISATION_SEED ..
GENERALISATION: dict[str, tuple[str, dict[str, Any]]] = {
    "pillar_room": ("pillar_room", {}),
    "office": ("office", {}),
    "cluttered_corridor": ("cluttered_corridor", {}),
    "crowd": ("random", {"n_robots": 24, "world_size": 7.0}),
}
GENERALISATION_SEED = 900_000
#: the study folder's record of its invocations (trainers.study.record_invocation)
INVOCATIONS = "invocations.csv"
INVOCATION_COLUMNS = ("started_utc", "checkpoint", "backend", "workers", "wall_s", "cpu")
EVAL_SCENARIO = "sensor_malfunction"
EVAL_SEED = 0  # repeats 0 .. R-1 of sensor_malfunction, as results/study's evaluations


@dataclass
class StudyArgs(BackendArgs):
    """Train each variant on each training seed with equal budgets (the `study` preset by
    default), evaluate sensor_malfunction at the full field of view and under each malfunction
    at each effective FOV, probe the uncertainty sensitivity, and write REPORT.md with per-seed
    values, seed means and intervals over seeds. Rerunning the command resumes: finished runs,
    probes and cells are kept."""

    out: Path = Path("runs/study")
    """Study folder (runs, cells and the report)."""
    predictor: Path = Path("results/predictor/predictor.pt")
    """Predictor checkpoint of the uncertainty-aware variants."""
    seeds: tuple[int, ...] = (0, 1, 2)
    """Training seeds."""
    variants: tuple[str, ...] = ("baseline", "uncertainty", "uncertainty_mono1")
    """Variants to train and compare (see trainers.study_config.VARIANTS: baseline, uncertainty =
    the paper's forms; baseline_aug = the baseline trained with sensor-fault augmentation (fill
    and noise malfunctions in half the training episodes; dropout and stuck beams unseen);
    uncertainty_cap1 = speed cap of gain 1; uncertainty_mono1 and uncertainty_mono05 = speed cap
    of gain 1 or 0.5 with a mean that does not read the uncertainty; uncertainty_fault =
    uncertainty_mono1 with the fault-aware sigma (the predictor's combined with per-beam fault
    evidence, suspect beams masked: policies.fault_aware), uncertainty_fault_paper = the paper's
    form with it; uncertainty_fault_aug = uncertainty_fault trained with baseline_aug's
    augmentation; *_hazards = the same trained on multi_scenario's `hazards` set: random
    walkers, noisy obstacles, a doorway)."""
    preset: Literal["study", "quick", "paper"] = "study"
    """Training preset of every run."""
    episodes: int | None = None
    """Training episodes of every run (None: the preset's)."""
    malfunctions: tuple[str, ...] = tuple(MALFUNCTIONS)
    """Malfunctions of the sweep (see trainers.study_config.MALFUNCTIONS)."""
    fovs_deg: tuple[float, ...] = (150.0, 120.0, 90.0, 60.0)
    """Effective fields of view of the sweep, in (0, 180) degrees (180 is the `full` cell)."""
    repeats: int = 50
    """Repeats of the full-FOV cell (20 robots each)."""
    sweep_repeats: int = 20
    """Repeats of each malfunction cell."""
    n_robots: int = 20
    """Robots of the evaluation scenario."""
    behaviours: tuple[str, ...] = tuple(BEHAVIOURS)
    """Behaviour scenes (see trainers.study_config.BEHAVIOURS), one robot, each mode of the
    uncertainty-aware variants."""
    behaviour_repeats: int = 20
    """Repeats of each behaviour cell."""
    generalisation: tuple[str, ...] = tuple(GENERALISATION)
    """Scenes of the generalisation set (see trainers.study_config.GENERALISATION: families no
    training set holds), each evaluated healthy and under each of --generalisation-malfunctions
    at --generalisation-fov-deg; fixed test seeds from 900000."""
    generalisation_malfunctions: tuple[str, ...] = ("fill0.4", "noise", "dropout", "stuck")
    """Malfunctions of the generalisation set (see trainers.study_config.MALFUNCTIONS)."""
    generalisation_fov_deg: float = 90.0
    """Effective FOV of the generalisation set's malfunction cells."""
    generalisation_repeats: int = 10
    """Repeats of each generalisation cell."""
    probe: bool = True
    """Probe the uncertainty sensitivity of the uncertainty-aware variants."""
    probe_episodes: int = 5
    """Rollout episodes whose states the probe uses (see `uncertain-crowd probe --help`)."""
    workers: int = 2
    """Processes running tasks at once (one torch thread each); with --backend ray and no
    --ray-address, the CPUs of the Ray started here (a cluster's own CPUs decide otherwise)."""
    device: Literal["auto", "cpu", "cuda"] = "cpu"
    """Where each task's networks run (on Ray, `cuda` asks a GPU for each task)."""
    report_only: bool = False
    """Only write the report from what the folder holds."""
    checkpoint: Literal["last", "best"] = "last"
    """Which actor of each run is evaluated and probed: `last` (policy.pt) or `best`
    (best_policy.pt, the actor at the run's best in-training evaluation); `best` writes its
    cells to cells_best/, its probes to <run>/probe_best/ and its report to REPORT_best.md
    (cells_best.csv, sweep_best.png), beside those of `last`."""
    extra_train: dict[str, str] = field(default_factory=dict)
    """Extra training options for every run, KEY VALUE (values parsed as JSON when possible)."""


def run_name(variant: str, seed: int) -> str:
    return f"{variant}-seed{seed}"


#: --checkpoint -> (the policy file in a run folder, the suffix of what is made from it)
CHECKPOINTS = {"last": ("policy.pt", ""), "best": ("best_policy.pt", "_best")}


def policy_file(args: StudyArgs, variant: str, seed: int) -> Path:
    """The policy file of ``--checkpoint`` in the run folder of ``variant`` and ``seed``."""
    return args.out / run_name(variant, seed) / CHECKPOINTS[args.checkpoint][0]


def made_from(args: StudyArgs, name: str) -> str:
    """``name`` (a folder or file the study writes: "cells", "probe", "REPORT.md") for
    ``--checkpoint``: itself for `last`, with `_best` before its extension for `best`."""
    stem, dot, ext = name.partition(".")
    return stem + CHECKPOINTS[args.checkpoint][1] + dot + ext


def cell_name(malfunction: str | None, fov: float | None) -> str:
    return "full" if malfunction is None else f"{malfunction}-fov{fov:g}"


def scene_cell_name(scene: str, mode: str | None) -> str:
    return scene + (f"-{mode}" if mode else "")


def is_uncertainty_aware(variant: str) -> bool:
    return VARIANTS[variant]["policy"] == "uncertainty"


def baseline_for(variant: str) -> str:
    """The uncertainty-unaware variant trained on the same scenes as ``variant`` (the same
    ``env_options``): the one its claims are paired with (``uncertainty_hazards`` ->
    ``baseline_hazards``, ``uncertainty`` -> ``baseline``); never the augmented baseline."""
    scenes = VARIANTS[variant].get("env_options", {})
    (base,) = [b for b, o in VARIANTS.items()
               if o["policy"] == "baseline" and o.get("env_options", {}) == scenes
               and not o.get("fault_augmentation")]
    return base


def modes_of(variant: str) -> tuple[str | None, ...]:
    """The evaluation modes of a variant's behaviour cells (None: the baseline's one cell)."""
    return MODES if is_uncertainty_aware(variant) else (None,)


def generalisation_cell_name(scene: str, malfunction: str | None, fov: float) -> str:
    return f"gen-{scene}" + (f"-{malfunction}-fov{fov:g}" if malfunction else "")


def generalisation_cells(args: StudyArgs) -> list[tuple[str, str | None]]:
    """(scene, malfunction or None) of each generalisation cell."""
    return [(g, m) for g in args.generalisation
            for m in (None, *args.generalisation_malfunctions)]


def sweep_cells(args: StudyArgs) -> list[tuple[str | None, float | None]]:
    """(malfunction, FOV) of each sensor_malfunction cell: the full FOV, then the grid."""
    return [(None, None)] + [(m, f) for m in args.malfunctions for f in args.fovs_deg]


__all__ = ["BEHAVIOURS", "CHECKPOINTS", "GENERALISATION", "GENERALISATION_SEED", "INVOCATIONS",
           "INVOCATION_COLUMNS", "MALFUNCTIONS", "MODES", "SCENE_METRICS", "VARIANTS",
           "StudyArgs", "baseline_for", "cell_name", "generalisation_cell_name",
           "generalisation_cells", "is_uncertainty_aware", "made_from", "modes_of", "policy_file",
           "run_name", "scene_cell_name", "sweep_cells"]
