"""The study over training seeds: one command trains every variant on every seed with the same
budget, evaluates the malfunction grid, probes the uncertainty sensitivity and writes
``REPORT.md`` (``uncertain-crowd study``).

Layout of ``--out`` (every step skips what is already there, so a rerun resumes)::

    <variant>-seed<s>/                 a training run (trainers.train_sac), resumed if unfinished
    <variant>-seed<s>/probe/           the uncertainty sensitivity (trainers.probe), uncertainty
                                       variants only
    cells/<variant>-seed<s>/<cell>/    one evaluation (trainers.evaluate): ``full`` (the full field
                                       of view), ``<malfunction>-fov<F>``, or a behaviour scene
                                       ``<scene>[-<mode>]`` (with ``metrics.json``)
    REPORT.md, sweep.png, cells.csv    trainers.study_report

Budgets: every variant gets the preset's episodes (``--episodes`` overrides them for all);
the number of updates follows from the transitions collected and is reported per run.

The tasks run on a pool of ``--workers`` processes, one torch thread each: every training at
once, and each run's probe and evaluation cells as soon as its training is done. A task depends
on its arguments only, so the pool's size and the order change no number.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal

#: variant -> training options over the preset (``policy`` says which actor)
VARIANTS: dict[str, dict[str, Any]] = {
    "baseline": {"policy": "baseline"},
    "uncertainty": {"policy": "uncertainty"},
    "uncertainty_cap1": {"policy": "uncertainty", "speed_cap_gain": 1.0},
    "uncertainty_mono1": {"policy": "uncertainty", "speed_cap_gain": 1.0,
                          "mean_reads_uncertainty": False},
    "uncertainty_mono05": {"policy": "uncertainty", "speed_cap_gain": 0.5,
                           "mean_reads_uncertainty": False},
}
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
}
MODES = ("over_confident", "balanced", "over_conservative")
EVAL_SCENARIO = "sensor_malfunction"
EVAL_SEED = 0  # repeats 0 .. R-1 of sensor_malfunction, as results/study's evaluations


@dataclass
class StudyArgs:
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
    """Variants to train and compare (see trainers.study.VARIANTS: baseline, uncertainty = the
    paper's forms; uncertainty_cap1 = speed cap of gain 1; uncertainty_mono1 and
    uncertainty_mono05 = speed cap of gain 1 or 0.5 with a mean that does not read the
    uncertainty)."""
    preset: Literal["study", "quick", "paper"] = "study"
    """Training preset of every run."""
    episodes: int | None = None
    """Training episodes of every run (None: the preset's)."""
    malfunctions: tuple[str, ...] = tuple(MALFUNCTIONS)
    """Malfunctions of the sweep (see trainers.study.MALFUNCTIONS)."""
    fovs_deg: tuple[float, ...] = (150.0, 120.0, 90.0, 60.0)
    """Effective fields of view of the sweep, in (0, 180) degrees (180 is the `full` cell)."""
    repeats: int = 50
    """Repeats of the full-FOV cell (20 robots each)."""
    sweep_repeats: int = 20
    """Repeats of each malfunction cell."""
    n_robots: int = 20
    """Robots of the evaluation scenario."""
    behaviours: tuple[str, ...] = tuple(BEHAVIOURS)
    """Behaviour scenes (see trainers.study.BEHAVIOURS), one robot, each mode of the
    uncertainty-aware variants."""
    behaviour_repeats: int = 20
    """Repeats of each behaviour cell."""
    probe: bool = True
    """Probe the uncertainty sensitivity of the uncertainty-aware variants."""
    probe_episodes: int = 5
    """Rollout episodes whose states the probe uses (see `uncertain-crowd probe --help`)."""
    workers: int = 2
    """Processes running tasks at once (one torch thread each)."""
    device: Literal["auto", "cpu", "cuda"] = "cpu"
    """Where each task's networks run."""
    report_only: bool = False
    """Only write the report from what the folder holds."""
    extra_train: dict[str, str] = field(default_factory=dict)
    """Extra training options for every run, KEY VALUE (values parsed as JSON when possible)."""


# ------------------------------------------------------------------------------ the tasks
def run_name(variant: str, seed: int) -> str:
    return f"{variant}-seed{seed}"


def cell_name(malfunction: str | None, fov: float | None) -> str:
    return "full" if malfunction is None else f"{malfunction}-fov{fov:g}"


def train_task(args: StudyArgs, variant: str, seed: int) -> dict[str, Any]:
    """Train (or resume, or keep) one run; returns its budget."""
    from trainers.sac_config import resolve_config
    from trainers.train_sac import read_checkpoint, resume, train

    run_dir = args.out / run_name(variant, seed)
    if (run_dir / "checkpoint.pt").exists():
        state = read_checkpoint(run_dir / "checkpoint.pt")
        if int(state["episode"]) < int(state["config"]["episodes"]):
            resume(run_dir, progress=False)
    else:
        options = {**VARIANTS[variant], "seed": seed, "torch_threads": 1, "device": args.device,
                   "episodes": args.episodes, **parsed(args.extra_train)}
        if options["policy"] == "uncertainty":
            options["predictor"] = str(args.predictor)
        train(resolve_config(args.preset, **options), run_dir, progress=False)
    return {"run": run_dir.name}


def probe_task(args: StudyArgs, variant: str, seed: int) -> dict[str, Any]:
    from trainers.probe import ProbeArgs, probe

    run_dir = args.out / run_name(variant, seed)
    if not (run_dir / "probe" / "probe.json").is_file():
        probe(ProbeArgs(policy=run_dir, episodes=args.probe_episodes, out=run_dir / "probe",
                        device=args.device))
    return {"run": run_dir.name}


def eval_task(args: StudyArgs, variant: str, seed: int, malfunction: str | None,
              fov: float | None) -> dict[str, Any]:
    """Evaluate one cell (kept when its summary exists)."""
    from trainers.cli import EvaluateArgs
    from trainers.evaluate import evaluate

    out = args.out / "cells" / run_name(variant, seed) / cell_name(malfunction, fov)
    if not (out / "summary.json").is_file():
        kind, fill = MALFUNCTIONS[malfunction] if malfunction else ("fill", None)
        evaluate(EvaluateArgs(
            policy=str(args.out / run_name(variant, seed) / "policy.pt"),
            scenario=EVAL_SCENARIO, n_robots=args.n_robots, seed=EVAL_SEED,
            repeats=args.sweep_repeats if malfunction else args.repeats,
            effective_fov_deg=fov, malfunction=kind, malfunction_fill_m=fill, out=out,
            save_poses=False, progress=False, torch_threads=1, device=args.device))
    return {"cell": str(out)}


def behaviour_task(args: StudyArgs, variant: str, seed: int, scene: str,
                   mode: str | None) -> dict[str, Any]:
    """Evaluate one behaviour cell and its scene's metrics (kept when they exist)."""
    import json

    from trainers.cli import EvaluateArgs
    from trainers.evaluate import evaluate
    from trainers.reproduce import encounter_metrics, narrow_corridor_metrics

    out = args.out / "cells" / run_name(variant, seed) / (scene + (f"-{mode}" if mode else ""))
    if not (out / "metrics.json").is_file():
        scenario, options = BEHAVIOURS[scene]
        ev = evaluate(EvaluateArgs(
            policy=str(args.out / run_name(variant, seed) / "policy.pt"), mode=mode,
            scenario=scenario, env_options=dict(options), seed=EVAL_SEED,
            repeats=args.behaviour_repeats, out=out, save_poses=False, progress=False,
            torch_threads=1, device=args.device))
        metrics = (encounter_metrics if scenario == "encounter" else narrow_corridor_metrics)(ev)
        tmp = out / "metrics.json.tmp"
        tmp.write_text(json.dumps(metrics, indent=1))
        tmp.replace(out / "metrics.json")
    return {"cell": str(out)}


def parsed(options: dict[str, str]) -> dict[str, Any]:
    from trainers.cli import _parse_options

    return _parse_options(options) if options else {}


# ------------------------------------------------------------------------------ the backend
def _call(task: tuple[Callable[..., dict[str, Any]], tuple[Any, ...]]) -> dict[str, Any]:
    fn, fn_args = task
    import torch

    torch.set_num_threads(1)
    return fn(*fn_args)


Task = tuple[Callable[..., dict[str, Any]], tuple[Any, ...]]


def run_graph(roots: list[Task], followers: Callable[[Task], list[Task]], workers: int,
              desc: str = "study") -> int:
    """Run ``roots`` and, as each task finishes, the tasks ``followers(task)`` names, on
    ``workers`` spawned processes (inline for one); returns the number of tasks run. A task's
    error stops the study (the tasks already finished keep their files)."""
    from concurrent.futures import FIRST_COMPLETED, wait

    from tqdm import tqdm

    bar = tqdm(desc=desc, unit="task", total=len(roots))
    done = 0
    if workers == 1:
        queue = list(roots)
        while queue:
            task = queue.pop(0)
            _call(task)
            done += 1
            more = followers(task)
            queue = more + queue  # depth first: a run's cells right after its training
            bar.total += len(more)
            bar.update(1)
        bar.close()
        return done
    import multiprocessing as mp

    with ProcessPoolExecutor(workers, mp.get_context("spawn")) as pool:
        pending = {pool.submit(_call, t): t for t in roots}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                task = pending.pop(future)
                future.result()  # re-raises a task's error here
                done += 1
                for t in followers(task):
                    pending[pool.submit(_call, t)] = t
                    bar.total += 1
                bar.update(1)
    bar.close()
    return done


def check_args(args: StudyArgs) -> None:
    """Clear errors for bad study options, before any work starts."""
    from uncertain_crowd.validation import check_choices, check_int, check_real

    check_choices("variants", args.variants, list(VARIANTS), item="variant")
    check_choices("malfunctions", args.malfunctions, list(MALFUNCTIONS), item="malfunction")
    for fov in args.fovs_deg:
        check_real("fovs_deg", fov, 0.0, 180.0, low_open=True, high_open=True, unit="degrees",
                   hint=" (180 is the full-FOV cell)")
    if args.behaviours:
        check_choices("behaviours", args.behaviours, list(BEHAVIOURS), item="behaviour")
    for name in ("repeats", "sweep_repeats", "n_robots", "workers", "probe_episodes",
                 "behaviour_repeats"):
        check_int(name, getattr(args, name), low=1)
    if not args.seeds or len(set(args.seeds)) != len(args.seeds):
        raise ValueError(f"seeds must be distinct training seeds, got {args.seeds!r}")
    if any(VARIANTS[v]["policy"] == "uncertainty" for v in args.variants) \
            and not Path(args.predictor).is_file():
        raise ValueError(f"predictor {str(args.predictor)!r} is not a file (the uncertainty "
                         f"variants need one: `uncertain-crowd train-predictor`)")


def study(args: StudyArgs) -> Path:
    """Run (or resume) the whole study; returns the report's path."""
    from trainers.study_report import write_report

    check_args(args)
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # inherited by the spawned workers
    start = time.perf_counter()
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        roots = [(train_task, (args, v, s)) for s in args.seeds for v in args.variants]
        run_graph(roots, lambda task: after_training(args, task), args.workers)
    return write_report(args, time.perf_counter() - start)


def after_training(args: StudyArgs, task: Task) -> list[Task]:
    """What a finished training run unlocks: its probe and its evaluation cells."""
    if task[0] is not train_task:
        return []
    _, v, s = task[1]
    cells = [(None, None)] + [(m, f) for m in args.malfunctions for f in args.fovs_deg]
    probe = [(probe_task, (args, v, s))] if args.probe and \
        VARIANTS[v]["policy"] == "uncertainty" else []
    modes = MODES if VARIANTS[v]["policy"] == "uncertainty" else (None,)
    scenes = [(behaviour_task, (args, v, s, b, mode)) for b in args.behaviours for mode in modes]
    return probe + [(eval_task, (args, v, s, m, f)) for m, f in cells] + scenes


def study_cmd(args: StudyArgs) -> Path:
    path = study(args)
    print(f"Report: {path.resolve()}")
    return path


__all__ = ["BEHAVIOURS", "MALFUNCTIONS", "MODES", "VARIANTS", "StudyArgs", "cell_name", "run_graph", "run_name",
           "study"]
