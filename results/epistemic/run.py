"""The epistemic option on the malfunction sweep: the study's
uncertainty-aware policies evaluated with an ensemble of predictors (`evaluate --ensemble`),
cell for cell as `uncertain-crowd study` evaluates them without it, and the table against the
study's committed cells (`--study-cells`, by default `results/study/seeds/cells.csv`).

    python results/epistemic/run.py --runs runs/study --members M1 M2 --out runs/epistemic
    python results/epistemic/run.py --runs runs/v3study --checkpoint best --members M1 M2 \
        --study-cells results/study/v3/cells_best.csv --table-dir results/epistemic/v3 ...
    python results/epistemic/run.py --runs runs/study --members M1 M2 --out runs/epistemic \
        --table-only   # only (re)write table.md and cells.csv here from what exists

Each cell is kept when its summary.json exists (resumable). Prints the table too.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import tyro

from trainers.common.env_spec import EnvSpec
from trainers.evaluation.evaluate import EvaluateArgs, evaluate
from trainers.evaluation.malfunctions import MALFUNCTIONS
from trainers.study.config import CHECKPOINTS, EVAL_SCENARIO, EVAL_SEED, cell_name
from trainers.study.report import over_seeds

HERE = Path(__file__).resolve().parent


@dataclass
class Args:
    runs: Path = Path("runs/study")
    """The study's run folder (its <variant>-seed<s>/policy.pt or best_policy.pt)."""
    checkpoint: str = "last"
    """Which actor of each run: `last` (policy.pt) or `best` (best_policy.pt)."""
    study_cells: Path = HERE.parent / "study" / "seeds" / "cells.csv"
    """The study's cells without the ensemble, to compare with (its cells.csv or
    cells_best.csv)."""
    table_dir: Path = HERE
    """Where table.md and cells.csv are written."""
    members: tuple[Path, ...] = ()
    """Extra predictor checkpoints of the ensemble."""
    out: Path = Path("runs/epistemic")
    """Where the cells go (cells/<variant>-seed<s>/<cell>/summary.json)."""
    variants: tuple[str, ...] = ("uncertainty", "uncertainty_mono1")
    seeds: tuple[int, ...] = (0, 1, 2)
    malfunctions: tuple[str, ...] = ("fill4", "noise", "dropout", "stuck")
    fovs_deg: tuple[float, ...] = (120.0, 60.0)
    repeats: int = 10
    """Repeats per cell (20 robots each), as the study's sweep (`--sweep-repeats 10`)."""
    full_repeats: int = 10
    """Repeats of the full-FOV cell (0: none)."""
    table_only: bool = False


def cells(args: Args) -> list[tuple[str | None, float | None]]:
    full = [(None, None)] if args.full_repeats else []
    return full + [(m, f) for m in args.malfunctions for f in args.fovs_deg]


def run_cells(args: Args) -> None:
    for v in args.variants:
        for s in args.seeds:
            for m, f in cells(args):
                out = args.out / "cells" / f"{v}-seed{s}" / cell_name(m, f)
                if (out / "summary.json").is_file():
                    continue
                kind, fill = MALFUNCTIONS[m] if m else ("fill", None)
                ev = evaluate(EvaluateArgs(
                    policy=str(args.runs / f"{v}-seed{s}" / CHECKPOINTS[args.checkpoint][0]),
                    env=EnvSpec(EVAL_SCENARIO, 20), seed=EVAL_SEED,
                    repeats=args.repeats if m else args.full_repeats, effective_fov_deg=f,
                    malfunction=kind, malfunction_fill_m=fill, out=out, save_poses=False,
                    progress=False, torch_threads=1, ensemble=args.members))
                rate = ev.summary["rates"]["success"]["rate"]
                print(f"{v} seed {s} {cell_name(m, f)}: success {rate:.1%} "
                      f"({ev.summary['wall_s']:.0f} s)", flush=True)


def study_cells(args: Args) -> dict[tuple[str, int, str], float]:
    with open(args.study_cells) as f:
        return {(r["variant"], int(r["seed"]), r["cell"]): float(r["success"])
                for r in csv.DictReader(f)}


def table(args: Args) -> str:
    study = study_cells(args)
    rows, lines = [], [
        "| cell | baseline | " + " | ".join(f"{v} | {v} + ensemble" for v in args.variants)
        + " |", "|---|---|" + "---|---|" * len(args.variants)]
    for m, f in cells(args):
        name = cell_name(m, f)
        base = [study[("baseline", s, name)] for s in args.seeds if ("baseline", s, name) in study]
        parts = [over_seeds(base) if len(base) == len(args.seeds) else "-"]
        for v in args.variants:
            plain = [study.get((v, s, name)) for s in args.seeds]
            ens = []
            for s in args.seeds:
                path = args.out / "cells" / f"{v}-seed{s}" / name / "summary.json"
                if path.is_file():
                    summary = json.loads(path.read_text())
                    ens.append(summary["rates"]["success"]["rate"])
                    rows.append({"variant": v, "seed": s, "cell": name,
                                 "ensemble_members": len(summary["ensemble"]),
                                 "robot_episodes": summary["robot_episodes"],
                                 **{k: summary["rates"][k]["rate"] for k in ("success", "collision",
                                                                     "stuck")}})
            parts.append(over_seeds(plain) if None not in plain else "-")  # type: ignore[arg-type]
            parts.append(over_seeds(ens) if len(ens) == len(args.seeds) else "-")
        lines.append(f"| {name} | " + " | ".join(parts) + " |")
    with open(args.table_dir / "cells.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, ["variant", "seed", "cell", "ensemble_members", "robot_episodes",
                                "success", "collision", "stuck"])
        w.writeheader()
        w.writerows(rows)
    return "\n".join(lines) + "\n"


def main(args: Args) -> None:
    if args.checkpoint not in CHECKPOINTS:
        raise SystemExit(f"--checkpoint {args.checkpoint!r}: choose one of {sorted(CHECKPOINTS)}")
    if not args.table_only:
        if not args.members:
            raise SystemExit("--members: at least one predictor checkpoint for the ensemble")
        run_cells(args)
    args.table_dir.mkdir(parents=True, exist_ok=True)
    text = table(args)
    (args.table_dir / "table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main(tyro.cli(Args))
