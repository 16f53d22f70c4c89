"""What masking the suspect beams does: the fault-aware actors of seeds 2-4 (the three whose
robots rarely circle their goals at full FOV) in the malfunction cells at FOV 90, with their
suspect beams read as they are instead of as "no return" (the detector's evidence still raises
sigma and so eq. 6's std and the speed cap), against the study's own cells (masked).

It runs the study's code, in which these actors trained (commit 4903aa9: a checkout of it at
``--study-code``), 10 repeats from scene seed 0 as the study's sweep cells, deterministic
actions; resumable (a cell with its ``summary.json`` is kept):

    git worktree add ../study10 4903aa9
    python results/study/ten_seeds/masking.py --study-code ../study10 \
        > results/study/ten_seeds/masking.md
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RUNS = tuple(f"uncertainty_fault_aug-seed{s}" for s in (2, 3, 4))
CELLS = {"fill0.1-fov90": ("fill", 0.1), "fill4-fov90": ("fill", 4.0),
         "noise-fov90": ("noise", None), "dropout-fov90": ("dropout", None),
         "stuck-fov90": ("stuck", None)}


def unmasked_cell(run: str, cell: str, out: Path) -> dict:
    """The cell's rates with ``mask_suspect_beams`` replaced by the identity (the study's
    ``evaluate``; its other arguments as the study's sweep cell)."""
    if not (out / "summary.json").is_file():
        import policies.observers as observers

        # the study's code (``--study-code``) has these modules; this checkout has moved them
        from trainers.env_spec import EnvSpec  # type: ignore[import-not-found]
        from trainers.evaluate import EvaluateArgs, evaluate  # type: ignore[import-not-found]

        observers.mask_suspect_beams = lambda scans, evidence, max_range: scans
        kind, fill = CELLS[cell]
        evaluate(EvaluateArgs(policy=str(HERE / run / "policy.pt"), repeats=10, seed=0,
                              env=EnvSpec(scenario="sensor_malfunction", n_robots=20),
                              effective_fov_deg=90.0, malfunction=kind, malfunction_fill_m=fill,
                              save_poses=False, out=out, progress=False))
        for extra in ("robot_episodes.csv", "outcome_rates.png"):
            (out / extra).unlink(missing_ok=True)
    return json.loads((out / "summary.json").read_text())["rates"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--study-code", type=Path, required=True,
                   help="a checkout of the study's commit (4903aa9)")
    args = p.parse_args()
    sys.path.insert(0, str(args.study_code.resolve()))
    import torch

    torch.set_num_threads(1)
    print(f"<!-- {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, study code at "
          f"{args.study_code}, one torch thread -->\n")
    print("Success / collision in %, masked (the study's cell) -> unmasked.\n")
    print("| cell | " + " | ".join(RUNS) + " |")
    print("|---|" + "---|" * len(RUNS))
    for cell in CELLS:
        row = []
        for run in RUNS:
            m = json.loads((HERE / "cells" / run / cell / "summary.json").read_text())["rates"]
            u = unmasked_cell(run, cell, HERE / "masking" / run / cell)
            row.append(f"{100 * m['success']['rate']:.1f} / {100 * m['collision']['rate']:.1f} "
                       f"-> {100 * u['success']['rate']:.1f} / {100 * u['collision']['rate']:.1f}")
        print(f"| {cell} | " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()
