"""The study over training seeds: one command trains every variant on every seed with the same
budget, evaluates the malfunction grid, probes the uncertainty sensitivity and writes
``REPORT.md`` (``uncertain-crowd study``).

Layout of ``--out`` (every step skips what is already there, so a rerun resumes)::

    <variant>-seed<s>/                 a training run (trainers.sac.trainer), resumed if unfinished
    <variant>-seed<s>/probe/           the uncertainty sensitivity (trainers.evaluation.probe),
                                       uncertainty variants only
    cells/<variant>-seed<s>/<cell>/    one evaluation (trainers.evaluation.evaluate): ``full``
                                       (the full field of view), ``<malfunction>-fov<F>``, a
                                       behaviour scene ``<scene>[-<mode>]`` (with
                                       ``metrics.json``), or a scene of the generalisation set
                                       ``gen-<scene>[-<malfunction>-fov<F>]``
    <variant>-seed<s>/forked_from.json with --warm-start: the earlier run it continues
    REPORT.md, sweep.png, cells.csv    trainers.study.report
    invocations.csv                    one row per invocation that ran tasks: when, which
                                       checkpoint, backend, workers, wall-clock s (kept up to
                                       date as each task ends), CPU

With ``--checkpoint best`` the runs' ``best_policy.pt`` is evaluated instead of ``policy.pt``,
into ``cells_best/``, ``<variant>-seed<s>/probe_best/``, ``REPORT_best.md``, ``sweep_best.png``
and ``cells_best.csv``; the training runs are the same.

Budgets: every variant gets the preset's episodes (``--episodes`` overrides them for all);
the number of updates follows from the transitions collected and is reported per run.

The tasks run on a pool of ``--workers`` processes, one torch thread each: every training at
once, and each run's probe and evaluation cells as soon as its training is done. A task depends
on its arguments only, so the pool's size and the order change no number. With ``--backend ray``
the same tasks are Ray tasks (:mod:`trainers.backends.ray_tasks`): on a cluster (``--ray-address``,
the study folder on a file system all nodes share) or a Ray started here; a task lost with its
worker is retried, and it resumes (a training from its last checkpoint) or finds its files done.
"""

from __future__ import annotations

import csv
import json
import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal, cast

from policies.atomic_io import atomic_open, write_text_atomic
from trainers.backends.task_graph import Task, check_backend, run_graph
from trainers.common.hardware import PRECISIONS
from trainers.evaluation.malfunctions import MALFUNCTIONS
from trainers.study.config import (
    BEHAVIOURS,
    CHECKPOINTS,
    EVAL_SCENARIO,
    EVAL_SEED,
    GENERALISATION,
    GENERALISATION_SEED,
    INVOCATION_COLUMNS,
    INVOCATIONS,
    VARIANTS,
    StudyArgs,
    cell_name,
    generalisation_cell_name,
    generalisation_cells,
    is_uncertainty_aware,
    made_from,
    modes_of,
    policy_file,
    run_name,
    scene_cell_name,
    sweep_cells,
)


# ------------------------------------------------------------------------------ the tasks
def run_config(args: StudyArgs, variant: str, seed: int) -> Any:
    """The resolved training configuration the study gives ``variant`` on ``seed``."""
    from trainers.common.env_spec import parse_env_options
    from trainers.sac.config import resolve_config

    # the buffer is saved: an interrupted training resumes to the numbers of an
    # uninterrupted one (--extra-train save_buffer false trades that for disk)
    options = {**VARIANTS[variant], "seed": seed, "torch_threads": 1, "device": args.device,
               "precision": args.precision, "episodes": args.episodes, "save_buffer": True,
               **parse_env_options(args.extra_train)}
    if options["policy"] == "uncertainty":
        options["predictor"] = str(args.predictor)
    return resolve_config(args.preset, **options)


def train_task(args: StudyArgs, variant: str, seed: int) -> dict[str, Any]:
    """Train (or resume, or keep) one run; with ``--warm-start``, a run missing here starts as a
    fork of the run of the same name there and trains on to this study's episodes."""
    from trainers.sac.fork import fork_run, is_fork
    from trainers.sac.trainer import read_checkpoint, resume, train

    run_dir = args.out / run_name(variant, seed)
    cfg = run_config(args, variant, seed)
    if args.warm_start is not None and not (run_dir / "checkpoint.pt").exists():
        source = Path(args.warm_start) / run_dir.name
        check_same_run(read_checkpoint(source)["config"], cfg, source)
        fork_run(source, run_dir)
    if not (run_dir / "checkpoint.pt").exists():
        train(cfg, run_dir, progress=False)
        return {"run": run_dir.name}
    state = read_checkpoint(run_dir / "checkpoint.pt")
    done, planned = int(state["episode"]), int(state["config"]["episodes"])
    if done > cfg.episodes or (planned != cfg.episodes and not is_fork(run_dir)):
        raise ValueError(
            f"{run_dir} was trained for {planned} episodes ({done} done), this study gives "
            f"{cfg.episodes}: study a larger budget in a new folder with --warm-start "
            f"{args.out} (its runs are forked and continued), or give --episodes {planned}")
    if done < cfg.episodes:
        resume(run_dir, episodes=cfg.episodes, progress=False)
    return {"run": run_dir.name}


def check_same_run(saved: dict[str, Any], cfg: Any, source: Path) -> None:
    """ValueError naming the options in which the run in ``source`` (its saved configuration)
    is not the run this study would train, the episodes aside (a predictor at another path
    counts as the same when its bytes are; an ``auto`` device or precision here matches what the
    run resolved it to, which its resume keeps)."""
    from trainers.sac.config import TrainConfig

    old, new = TrainConfig.from_json(saved).to_json(), cfg.to_json()
    differ = [k for k in new if k != "episodes" and old.get(k) != new[k]
              and not (k in ("device", "precision") and new[k] == "auto")]
    if "predictor" in differ and old["predictor"] and new["predictor"] \
            and Path(old["predictor"]).is_file() \
            and Path(old["predictor"]).read_bytes() == Path(new["predictor"]).read_bytes():
        differ.remove("predictor")
    if differ:
        raise ValueError(f"--warm-start: the run in {source} is not the one this study trains: "
                         + ", ".join(f"{k} {old.get(k)!r} there, {new[k]!r} here"
                                     for k in differ))
    if int(saved["episodes"]) > cfg.episodes:
        raise ValueError(f"--warm-start: the run in {source} was trained for {saved['episodes']} "
                         f"episodes, more than this study's {cfg.episodes}")


def probe_task(args: StudyArgs, variant: str, seed: int) -> dict[str, Any]:
    from trainers.evaluation.probe import ProbeArgs, probe

    run_dir = args.out / run_name(variant, seed)
    out = run_dir / made_from(args, "probe")
    if not (out / "probe.json").is_file():
        probe(ProbeArgs(policy=policy_file(args, variant, seed), episodes=args.probe_episodes,
                        out=out, device=args.device))
    return {"run": run_dir.name}


def eval_task(args: StudyArgs, variant: str, seed: int, malfunction: str | None,
              fov: float | None) -> dict[str, Any]:
    """Evaluate one cell (kept when its summary exists)."""
    from trainers.common.env_spec import EnvSpec
    from trainers.evaluation.evaluate import EvaluateArgs, evaluate

    out = args.out / made_from(args, "cells") / run_name(variant, seed) / cell_name(malfunction,
                                                                                   fov)
    if not (out / "summary.json").is_file():
        kind, fill = MALFUNCTIONS[malfunction] if malfunction else ("fill", None)
        evaluate(EvaluateArgs(
            policy=str(policy_file(args, variant, seed)),
            env=EnvSpec(EVAL_SCENARIO, args.n_robots), seed=EVAL_SEED,
            repeats=args.sweep_repeats if malfunction else args.repeats,
            effective_fov_deg=fov, malfunction=kind, malfunction_fill_m=fill, out=out,
            save_poses=False, progress=False, torch_threads=1, batch=args.eval_batch,
            device=args.device))
    return {"cell": str(out)}


def generalisation_task(args: StudyArgs, variant: str, seed: int, scene: str,
                        malfunction: str | None) -> dict[str, Any]:
    """Evaluate one cell of the generalisation set (kept when its summary exists)."""
    from trainers.common.env_spec import EnvSpec
    from trainers.evaluation.evaluate import EvaluateArgs, evaluate

    fov = args.generalisation_fov_deg
    out = (args.out / made_from(args, "cells") / run_name(variant, seed)
           / generalisation_cell_name(scene, malfunction, fov))
    if not (out / "summary.json").is_file():
        scenario, options = GENERALISATION[scene]
        options = dict(options)
        n_robots = options.pop("n_robots", None)
        kind, fill = MALFUNCTIONS[malfunction] if malfunction else ("fill", None)
        evaluate(EvaluateArgs(
            policy=str(policy_file(args, variant, seed)),
            env=EnvSpec(scenario, n_robots, env_options=options), seed=GENERALISATION_SEED,
            repeats=args.generalisation_repeats, effective_fov_deg=fov if malfunction else None,
            malfunction=kind, malfunction_fill_m=fill, out=out, save_poses=False,
            progress=False, torch_threads=1, batch=args.eval_batch,
            device=args.device))
    return {"cell": str(out)}


def behaviour_task(args: StudyArgs, variant: str, seed: int, scene: str,
                   mode: str | None) -> dict[str, Any]:
    """Evaluate one behaviour cell and its scene's metrics (kept when they exist; written
    atomically, after the cell's summary: ``metrics.json`` marks the cell done)."""
    from trainers.common.env_spec import EnvSpec
    from trainers.evaluation.behaviours import behaviour_metrics, layout_of
    from trainers.evaluation.evaluate import EvaluateArgs, evaluate

    out = args.out / made_from(args, "cells") / run_name(variant, seed) / scene_cell_name(scene,
                                                                                         mode)
    if not (out / "metrics.json").is_file():
        scenario, options = BEHAVIOURS[scene]
        ev = evaluate(EvaluateArgs(
            policy=str(policy_file(args, variant, seed)), mode=mode,
            env=EnvSpec(scenario, env_options=dict(options)), seed=EVAL_SEED,
            repeats=args.behaviour_repeats, out=out, save_poses=False, progress=False,
            torch_threads=1, batch=args.eval_batch,
            device=args.device))
        metrics = behaviour_metrics(scenario, ev, layout_of(scenario, options, EVAL_SEED))
        write_text_atomic(out / "metrics.json", json.dumps(metrics, indent=1))
    return {"cell": str(out)}


def check_args(args: StudyArgs) -> None:
    """Clear errors for bad study options, before any work starts."""
    from uncertain_crowd.validation import check_choice, check_choices, check_int, check_real

    check_backend(args)
    check_choices("variants", args.variants, list(VARIANTS), item="variant")
    check_choice("checkpoint", args.checkpoint, tuple(CHECKPOINTS))
    check_choices("malfunctions", args.malfunctions, list(MALFUNCTIONS), item="malfunction")
    for fov in args.fovs_deg:
        check_real("fovs_deg", fov, 0.0, 180.0, low_open=True, high_open=True, unit="degrees",
                   hint=" (180 is the full-FOV cell)")
    if args.behaviours:
        check_choices("behaviours", args.behaviours, list(BEHAVIOURS), item="behaviour")
    if args.generalisation:
        check_choices("generalisation", args.generalisation, list(GENERALISATION), item="scene")
    if args.generalisation_malfunctions:
        check_choices("generalisation_malfunctions", args.generalisation_malfunctions,
                      list(MALFUNCTIONS), item="malfunction")
    check_real("generalisation_fov_deg", args.generalisation_fov_deg, 0.0, 180.0,
               low_open=True, high_open=True, unit="degrees")
    for name in ("repeats", "sweep_repeats", "n_robots", "workers", "probe_episodes",
                 "behaviour_repeats", "generalisation_repeats", "eval_batch"):
        check_int(name, getattr(args, name), low=1)
    if args.warm_start is not None:
        if not Path(args.warm_start).is_dir():
            raise ValueError(f"warm_start {str(args.warm_start)!r} is not a folder (give the "
                             f"folder of an earlier study, whose runs this one continues)")
        if Path(args.warm_start).resolve() == Path(args.out).resolve():
            raise ValueError(f"warm_start {str(args.warm_start)!r} is --out itself: a study "
                             f"continues another study's runs in a folder of its own")
    if "precision" in args.extra_train:
        raise ValueError(f"extra_train sets precision {args.extra_train['precision']!r}: give "
                         f"--precision instead (one precision for every run of the study; "
                         f"valid precisions: {list(PRECISIONS)})")
    if not args.seeds or len(set(args.seeds)) != len(args.seeds):
        raise ValueError(f"seeds must be distinct training seeds, got {args.seeds!r}")
    if any(is_uncertainty_aware(v) for v in args.variants) \
            and not Path(args.predictor).is_file():
        raise ValueError(f"predictor {str(args.predictor)!r} is not a file (the uncertainty "
                         f"variants need one: `uncertain-crowd train-predictor`)")


def study(args: StudyArgs) -> Path:
    """Run (or resume) the whole study; returns the report's path."""
    from trainers.study.report import write_report

    check_args(args)
    if args.backend == "ray" and not args.report_only:
        from trainers.backends.ray_tasks import require_ray

        require_ray()  # the error naming the extra, before any work
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # inherited by the spawned workers
    start = time.perf_counter()
    started = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())
    # absolute paths: a task may run in another working directory (a Ray worker, another node)
    args = replace(args, out=Path(args.out).resolve(), predictor=Path(args.predictor).resolve(),
                   warm_start=None if args.warm_start is None else Path(args.warm_start).resolve())
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        args = replace(args, precision=study_precision(args))  # resolved once, here
        roots = [(train_task, (args, v, s)) for s in args.seeds for v in args.variants]

        def done(task: Task) -> list[Task]:  # the time so far is kept as each task ends
            record_invocation(args, started, time.perf_counter() - start)
            return after_training(args, task)

        record_invocation(args, started, 0.0)
        try:
            if args.backend == "ray":
                from trainers.backends.ray_tasks import run_graph as run_on_ray

                run_on_ray(roots, done, args.ray_address, args.device, args.workers)
            else:
                run_graph(roots, done, args.workers)
        finally:  # an interrupted invocation's time counts too (a kill -9: up to its last task)
            record_invocation(args, started, time.perf_counter() - start)
    return write_report(args, None if args.report_only else time.perf_counter() - start)


def run_precisions(folder: Path) -> dict[str, str]:
    """The precision each training run in ``folder`` was configured with (its config.json)."""
    from trainers.study.data import run_precision

    return {p.parent.name: cast(str, run_precision(p.parent))
            for p in sorted(folder.glob("*/config.json"))}


def study_precision(args: StudyArgs) -> Literal["fp32", "bf16"]:
    """The one precision of every run in ``args.out`` (see ``StudyArgs.precision``): ``auto``
    resolved to the runs' own precision there (in a new folder with ``--warm-start``, those of
    the runs it continues), or where there are none, on this machine;
    ValueError where the folder's runs disagree with each other or with ``--precision``."""
    from trainers.common.hardware import resolve_device, resolve_precision

    folder = Path(args.out)
    held = run_precisions(folder)
    if not held and args.warm_start is not None:  # a new folder continues those runs
        folder = Path(args.warm_start)
        held = run_precisions(folder)
    kinds = sorted(set(held.values()))
    wanted = args.precision if args.precision != "auto" else kinds[0] if kinds else \
        resolve_precision("auto", resolve_device(args.device))
    if kinds and kinds != [wanted]:
        runs = "; ".join(f"{k}: " + ", ".join(r for r, p in held.items() if p == k)
                         for k in kinds)
        raise ValueError(f"the runs in {folder} were trained in {' and '.join(kinds)} ({runs}), "
                         f"this study asks for {args.precision!r}: a study's runs share one "
                         f"precision; train the others again, or study in a new folder "
                         f"(--report-only still reports this one)")
    return cast('Literal["fp32", "bf16"]', wanted)


def record_invocation(args: StudyArgs, started: str, wall_s: float) -> None:
    """Record this invocation (its ``started`` time and the wall-clock so far) in the folder's
    ``invocations.csv``: its row is added on the first call and rewritten on the next ones, so
    that an invocation killed without warning keeps the time up to its last finished task (the
    report sums the rows: a resumed study's wall-clock time is that of all its invocations)."""
    from trainers.common.hardware import cpu_model

    path = args.out / INVOCATIONS
    rows: list[list[str]] = []
    if path.is_file():
        with open(path, newline="") as f:
            rows = list(csv.reader(f))[1:]  # without the header
    row = [started, args.checkpoint, args.backend, str(args.workers), f"{wall_s:.1f}",
           cpu_model()]
    rows = [r for r in rows if r[:4] != row[:4]] + [row]
    with atomic_open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(INVOCATION_COLUMNS)
        w.writerows(rows)


def after_training(args: StudyArgs, task: Task) -> list[Task]:
    """What a finished training run unlocks: its probe and its evaluation cells."""
    if task[0] is not train_task:
        return []
    _, v, s = task[1]
    probe = [(probe_task, (args, v, s))] if args.probe and is_uncertainty_aware(v) else []
    scenes = [(behaviour_task, (args, v, s, b, mode)) for b in args.behaviours
              for mode in modes_of(v)]
    general = [(generalisation_task, (args, v, s, g, m)) for g, m in generalisation_cells(args)]
    return probe + [(eval_task, (args, v, s, m, f)) for m, f in sweep_cells(args)] + scenes + \
        general


def main(args: StudyArgs) -> Path:
    """``uncertain-crowd study``: run or resume the study, print the report's path."""
    path = study(args)
    print(f"Report: {path.resolve()}")
    return path


__all__ = ["StudyArgs", "main", "run_graph", "study"]
