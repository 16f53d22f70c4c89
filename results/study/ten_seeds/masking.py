"""What masking the suspect beams does: the fault-aware actors of seeds 2-4 (the three whose
robots rarely circle their goals at full FOV) at full FOV and in the malfunction cells at FOV 90,
with their suspect beams read as they are (`unmasked`: the detector's evidence still raises sigma
and so eq. 6's std and the speed cap) and with only the suspect beams whose reading repeats the
last step's masked (`unchanged`, what `--fault-mask unchanged` does), against the study's own
cells (every suspect beam masked, the form these actors trained with).

It runs the study's code, in which these actors trained (commit 4903aa9: a checkout of it at
``--study-code``; that code has no `--fault-mask`, so the two forms are patched into its
observer here), each cell with the arguments the study's cell recorded, deterministic actions;
resumable (a cell with its ``summary.json`` is kept):

    git worktree add ../study10 4903aa9
    python results/study/ten_seeds/masking.py --study-code ../study10 \
        > results/study/ten_seeds/masking.md
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
RUNS = tuple(f"uncertainty_fault_aug-seed{s}" for s in (2, 3, 4))
#: the study's cells evaluated again (each with the arguments its own summary.json records)
CELLS = ("full", "fill0.1-fov90", "fill4-fov90", "noise-fov90", "dropout-fov90", "stuck-fov90")
FORMS = {"unmasked": "masking", "unchanged": "masking_unchanged"}  # form -> its folder


def patch_observer(form: str) -> None:
    """Replace the study code's ``mask_suspect_beams`` in its observer: the identity
    (``unmasked``), or the ``unchanged`` mask, which needs each robot's last raw scan (kept per
    observer, set around each call of the observer's ``_run``)."""
    # the study code's module, whose functions differ from this checkout's: untyped here
    observers: Any = importlib.import_module("policies.observers")
    from uncertain_crowd.core.fault_detector import SUSPECT

    mask = observers.mask_suspect_beams
    if form == "unmasked":
        observers.mask_suspect_beams = lambda scans, evidence, max_range: scans
        return
    context: dict[str, Any] = {}
    cls = observers.PredictorObserver
    run = cls._run

    def unchanged(scans: np.ndarray, evidence: np.ndarray, max_range: float) -> np.ndarray:
        last, idx, first = context["last"], context["idx"], context["first"]
        scans = np.asarray(scans, dtype=np.float32)
        previous = scans if first else np.stack([last.get(int(i), scans[k] * np.nan)
                                                 for k, i in enumerate(idx)])
        last.update({int(i): scans[k].copy() for k, i in enumerate(idx)})
        keep = (np.asarray(evidence) >= SUSPECT) & (previous != scans)  # suspect, changed
        return np.where(keep, scans, mask(scans, evidence, max_range))

    def reset(self: Any, idx: np.ndarray, obs: np.ndarray) -> np.ndarray:
        self.runner.reset(np.asarray(idx, dtype=np.int64))
        if self.fault_detector is not None:
            self.fault_detector.reset(np.asarray(idx, dtype=np.int64))
        return traced(self, idx, obs, True)

    def traced(self: Any, idx: np.ndarray, obs: np.ndarray, first: bool) -> np.ndarray:
        context.update(last=self.__dict__.setdefault("_last_scans", {}), idx=idx, first=first)
        return run(self, idx, obs)

    observers.mask_suspect_beams = unchanged
    cls.reset = reset
    cls.step = lambda self, idx, obs: traced(self, idx, obs, False)


def study_cell(run: str, name: str) -> dict:
    """The study's own ``summary.json`` of a cell (its rates, and the config it ran with)."""
    return json.loads((HERE / "cells" / run / name / "summary.json").read_text())


def cell(run: str, name: str, out: Path) -> dict:
    """The cell's rates: the study's ``evaluate`` with the patched observer, run with the
    arguments the study's cell recorded (scenario, robots, repeats, seed, FOV, malfunction)."""
    if not (out / "summary.json").is_file():
        # the study's code (``--study-code``) has these modules; this checkout has moved them
        from trainers.env_spec import EnvSpec  # type: ignore[import-not-found]
        from trainers.evaluate import EvaluateArgs, evaluate  # type: ignore[import-not-found]

        config = study_cell(run, name)["config"]
        same = {k: config[k] for k in ("repeats", "seed", "effective_fov_deg", "malfunction",
                                       "malfunction_fill_m", "lidar_noise_std", "lidar_dropout")}
        evaluate(EvaluateArgs(policy=str(HERE / run / "policy.pt"), env=EnvSpec(**config["env"]),
                              save_poses=False, out=out, progress=False, **same))
        for extra in ("robot_episodes.csv", "outcome_rates.png"):
            (out / extra).unlink(missing_ok=True)
    return json.loads((out / "summary.json").read_text())["rates"]


def shown(rates: dict) -> str:
    return f"{100 * rates['success']['rate']:.1f} / {100 * rates['collision']['rate']:.1f}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--study-code", type=Path, required=True,
                   help="a checkout of the study's commit (4903aa9)")
    p.add_argument("--form", choices=list(FORMS),
                   help="evaluate this form's missing cells (in a process of its own: the patch "
                        "stays); without it, each form's cells run in a subprocess, then the "
                        "table is printed")
    args = p.parse_args()
    sys.path.insert(0, str(args.study_code.resolve()))
    if args.form:
        import torch

        torch.set_num_threads(1)
        patch_observer(args.form)
        for run in RUNS:
            for name in CELLS:
                cell(run, name, HERE / FORMS[args.form] / run / name)
        return
    import subprocess

    for form in FORMS:
        subprocess.run([sys.executable, __file__, "--study-code", str(args.study_code),
                        "--form", form], check=True)
    print(f"<!-- {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, study code at "
          f"{args.study_code}, one torch thread -->\n")
    print("Success / collision in %: masked (the study's cell) | unmasked | unchanged mask.\n")
    print("| cell | " + " | ".join(RUNS) + " |")
    print("|---|" + "---|" * len(RUNS))
    for name in CELLS:
        row = [" \\| ".join([shown(study_cell(run, name)["rates"])]
                            + [shown(cell(run, name, HERE / FORMS[f] / run / name))
                               for f in FORMS]) for run in RUNS]
        print(f"| {name} | " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()
