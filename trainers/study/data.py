"""What a study folder holds, read for the report (:mod:`trainers.study.report`): each run's
budget and in-training selection, the evaluated actor, the probes and every cell's summary."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from policies.learned import policy_info
from trainers.sac.config import TrainConfig
from trainers.study.config import (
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


def run_budget(run_dir: Path) -> dict[str, Any] | None:
    """Episodes, updates, training minutes and precision of a run (None before its first
    episode)."""
    path = run_dir / "metrics.csv"
    if not path.is_file():
        return None
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    last = rows[-1]
    return {"episodes": int(last["episode"]) + 1, "updates": int(last["updates"]),
            "minutes": float(last["wall_s"]) / 60.0, "precision": run_precision(run_dir)}


def run_precision(run_dir: Path) -> str | None:
    """The precision the run was configured with (its config.json; None without one)."""
    saved = read_json(run_dir / "config.json")
    return None if saved is None else str(TrainConfig.from_json(saved).precision)


def selection(run_dir: Path) -> str | None:
    """How the run's in-training evaluations (which pick best_policy.pt) were made, from its
    config.json (None without one)."""
    saved = read_json(run_dir / "config.json")
    if saved is None:
        return None
    cfg = TrainConfig.from_json(saved)
    if not cfg.eval_episodes:
        return "no in-training evaluation"
    return (f"{cfg.eval_episodes} episodes of {cfg.env_spec(cfg.eval_scenario).scenario} "
            f"every {cfg.eval_every} episodes")


def selected_actor(path: Path) -> dict[str, Any] | None:
    """Episode and in-training success of a best_policy.pt (None while it is missing)."""
    if not path.is_file():
        return None
    info = policy_info(path)
    e = info.get("last_eval") or {}
    return {"episode": info.get("episode"), "success": e.get("success_rate"),
            "robot_episodes": e.get("robot_episodes")}


def read_json(path: Path) -> dict[str, Any] | None:
    return json.loads(path.read_text()) if path.is_file() else None


def gather(args: StudyArgs) -> dict[str, Any]:
    """Everything the folder holds for ``args``'s variants, seeds and cells."""
    data: dict[str, Any] = {"runs": {}, "selection": {}, "actors": {}, "probes": {},
                            "cells": {}, "scenes": {}}
    cells = args.out / made_from(args, "cells")
    for v in args.variants:
        for s in args.seeds:
            run_dir = args.out / run_name(v, s)
            data["runs"][v, s] = run_budget(run_dir)
            data["selection"][v, s] = selection(run_dir)
            if args.checkpoint == "best":
                data["actors"][v, s] = selected_actor(policy_file(args, v, s))
            if is_uncertainty_aware(v):
                probe = read_json(run_dir / made_from(args, "probe") / "probe.json")
                data["probes"][v, s] = probe["summary"] if probe else None
            for b in args.behaviours:
                for mode in modes_of(v):
                    name = scene_cell_name(b, mode)
                    data["scenes"][v, s, name] = read_json(
                        cells / run_name(v, s) / name / "metrics.json")
            names = [cell_name(m, f) for m, f in sweep_cells(args)] + [
                generalisation_cell_name(g, m, args.generalisation_fov_deg)
                for g, m in generalisation_cells(args)]
            for name in names:
                data["cells"][v, s, name] = read_json(cells / run_name(v, s) / name /
                                                      "summary.json")
    return data


def success(data: dict[str, Any], v: str, seeds: tuple[int, ...], cell: str) -> list[float] | None:
    """Per-seed success rates of a cell, or None while any is missing."""
    out = [data["cells"].get((v, s, cell)) for s in seeds]
    return None if any(c is None for c in out) else [c["rates"]["success"]["rate"] for c in out]


__all__ = ["gather", "read_json", "run_budget", "run_precision", "selected_actor", "selection",
           "success"]
