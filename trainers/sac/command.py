"""``uncertain-crowd train``: start or resume a SAC run (:mod:`trainers.sac.trainer`), say how it
went, and stop cleanly on Ctrl-C or SIGTERM.

Stopping: the run keeps what its last checkpoint holds (checkpoints are taken at episode
boundaries, every ``checkpoint_every`` episodes and at the end); the episode in progress and any
after the checkpoint are dropped when it resumes. One line says where it stopped and the exact
command that continues it; the exit status is 130. ``--resume`` says from which episode it
continues and how many recorded episodes it discards.
"""

from __future__ import annotations

import csv
import sys
import time
from functools import partial
from pathlib import Path

from trainers.sac.config import TrainArgs, TrainConfig
from trainers.sac.trainer import TrainResult, read_checkpoint, resume, train


def run_name(cfg: TrainConfig) -> str:
    """The default run folder name: ``<policy>-<scenario>-<preset>-seed<seed>-<time>``."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return f"{cfg.policy}-{cfg.scenario}-{cfg.preset}-seed{cfg.seed}-{stamp}"


def checkpointed_episodes(run_dir: Path) -> int:
    """Episodes the run folder's checkpoint holds (0 without one)."""
    return int(read_checkpoint(run_dir)["episode"]) if (run_dir / "checkpoint.pt").is_file() \
        else 0


def recorded_after(run_dir: Path, episode: int) -> int:
    """Rows of ``metrics.csv`` for episodes at or after ``episode`` (a stopped run's, which a
    resume drops)."""
    path = run_dir / "metrics.csv"
    if not path.is_file():
        return 0
    with open(path, newline="") as f:
        return sum(1 for row in csv.DictReader(f) if int(row["episode"]) >= episode)


def main(args: TrainArgs) -> TrainResult:
    """``uncertain-crowd train``: start or resume a SAC run and print how it went."""
    if args.resume is not None:
        given = args.options_given_with_resume()
        if given:
            raise ValueError(
                f"--resume continues the saved run with its saved config; only --episodes, "
                f"--max-minutes and --progress may be given with it, got {given}")
        path = Path(args.resume)
        run_dir = path if path.is_dir() else path.parent
        done = int(read_checkpoint(path)["episode"])
        dropped = recorded_after(run_dir, done)
        print(f"Resuming {run_dir} from episode {done} (its last checkpoint)" +
              (f"; the {dropped} episode(s) recorded after it are discarded." if dropped
               else "."))
        start = partial(resume, args.resume, args.config.episodes, args.max_minutes,
                        args.progress)
    else:
        if args.config.policy is None:
            raise ValueError("--policy is required: `uncertainty` (with --predictor) or "
                             "`baseline`; or --resume RUN_DIR to continue a run")
        cfg = args.config.resolved()
        run_dir = args.out / (args.run_name or run_name(cfg))
        start = partial(train, cfg, run_dir, args.max_minutes, args.progress)
    try:  # SIGTERM arrives as KeyboardInterrupt too (trainers.cli's terminate_as_interrupt)
        result = start()
    except KeyboardInterrupt:
        kept = checkpointed_episodes(run_dir)
        print(f"\ninterrupted: {run_dir} keeps {kept} episode(s), its last checkpoint; "
              f"continue with: uncertain-crowd train --resume {run_dir}", file=sys.stderr)
        raise SystemExit(130) from None
    state = "finished" if result.finished else "stopped (continue with --resume)"
    print(f"\n{result.episodes_done} episodes, {state}.")
    if result.last_eval:
        e = result.last_eval
        print(f"Last evaluation: success {e['success_rate']:.1%}, collision "
              f"{e['collision_rate']:.1%}, stuck {e['stuck_rate']:.1%} over "
              f"{e['robot_episodes']} robot-episodes.")
    print(f"Run folder: {result.run_dir.resolve()}")
    return result


__all__ = ["checkpointed_episodes", "main", "recorded_after", "run_name"]
