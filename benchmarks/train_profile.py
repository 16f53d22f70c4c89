"""Benchmark: where a training run's wall-clock time goes, end to end.

Runs :meth:`trainers.sac.trainer.Trainer.run` for a few episodes of a preset (the ``study`` preset
by default: the run a study over ten seeds repeats thirty times) with timers around each part of
the loop, and prints the seconds and the share of the run's wall-clock time of each:

- ``env.step``: the simulator (Box2D, the LiDAR kernel) and the wrappers;
- ``observer``: turning observations into actor inputs (the three-scan stack, or the frozen
  predictor one step at a time, with the fault detector under ``--fault-evidence``);
- ``actor.act``: sampling the actions of the live robots;
- ``replay.add`` / ``replay.sample``: the replay buffer;
- ``sac.update``: the gradient updates (critics, actor, temperature, targets);
- ``evaluate``: the in-training evaluations (which select ``best_policy.pt``);
- ``checkpoint``: saving the checkpoint and the policy files;
- ``other``: the rest (the loop itself, logging, TensorBoard).

The parts nest in the order of the loop; none contains another. One torch thread by default, as
every study run has.

    python benchmarks/train_profile.py                                  # baseline, 12 episodes
    python benchmarks/train_profile.py --policy uncertainty --fault-evidence
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections import defaultdict
from pathlib import Path


def timed(totals: dict[str, float], name: str, fn):
    """``fn`` with its time added to ``totals[name]``; calls made inside another timed part
    (the actor acting within ``evaluate``) count for the outer part only."""
    def wrapper(*args, **kwargs):
        if totals["_depth"]:
            return fn(*args, **kwargs)
        totals["_depth"] += 1
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            totals[name] += time.perf_counter() - t0
            totals["_depth"] -= 1
    return wrapper


def profile(policy: str, episodes: int, preset: str, predictor: str, fault_evidence: bool,
            threads: int, seed: int) -> dict[str, float]:
    """Seconds per part (and ``wall``) of a ``preset`` run of ``episodes`` episodes."""
    from trainers.sac.config import resolve_config
    from trainers.sac.trainer import Trainer

    options = {"policy": policy, "episodes": episodes, "seed": seed, "torch_threads": threads}
    if policy == "uncertainty":
        options.update(predictor=predictor, fault_evidence=fault_evidence)
    cfg = resolve_config(preset, **options)
    totals: dict[str, float] = defaultdict(float)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, Path(tmp) / "run")
        trainer.env.step = timed(totals, "env.step", trainer.env.step)
        for method in ("reset", "step"):
            setattr(trainer.observer, method,
                    timed(totals, "observer", getattr(trainer.observer, method)))
        trainer.sac.actor.act = timed(totals, "actor.act", trainer.sac.actor.act)
        trainer.buffer.add = timed(totals, "replay.add", trainer.buffer.add)
        trainer.buffer.sample = timed(totals, "replay.sample", trainer.buffer.sample)
        trainer.sac.update = timed(totals, "sac.update", trainer.sac.update)
        trainer.evaluate = timed(totals, "evaluate", trainer.evaluate)
        trainer.save_checkpoint = timed(totals, "checkpoint", trainer.save_checkpoint)
        t0 = time.perf_counter()
        trainer.run(progress=False)
        totals["wall"] = time.perf_counter() - t0
        totals["updates"] = float(trainer.sac.updates)
        trainer.close()
    return dict(totals)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", choices=("baseline", "uncertainty"), default="baseline")
    p.add_argument("--episodes", type=int, default=12, help="training episodes (default 12)")
    p.add_argument("--preset", default="study", help="training preset (default: study)")
    p.add_argument("--predictor", default="results/predictor/predictor.pt",
                   help="predictor of the uncertainty-aware policy")
    p.add_argument("--fault-evidence", action="store_true",
                   help="the fault-aware observer (uncertainty-aware policy)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    t = profile(a.policy, a.episodes, a.preset, a.predictor, a.fault_evidence, a.threads,
                a.seed)
    parts = ["env.step", "observer", "actor.act", "replay.add", "replay.sample", "sac.update",
             "evaluate", "checkpoint"]
    wall = t["wall"]
    print(f"{a.policy} ({'fault-aware, ' if a.fault_evidence else ''}{a.preset} preset), "
          f"{a.episodes} episodes, {a.threads} torch thread(s): {wall:.1f} s, "
          f"{t['updates']:.0f} updates ({t['updates'] / max(t.get('sac.update', 0.0), 1e-9):.1f} "
          f"updates/s of update time, {t['updates'] / wall:.1f} per s of wall-clock)")
    for name in parts:
        print(f"  {name:14s} {t.get(name, 0.0):8.1f} s  {100 * t.get(name, 0.0) / wall:5.1f} %")
    other = wall - sum(t.get(n, 0.0) for n in parts)
    print(f"  {'other':14s} {other:8.1f} s  {100 * other / wall:5.1f} %")


if __name__ == "__main__":
    main()
