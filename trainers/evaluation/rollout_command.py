"""``uncertain-crowd rollout``: run a controller on a scenario for a few seeded episodes and
record them, an animation (GIF) of the first episode and the per-robot outcomes of every episode
(CSV and Markdown), in a run folder."""

from __future__ import annotations

import csv
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Annotated

import tyro

from trainers.common.env_spec import EnvSpec, make_env
from trainers.common.policy_loading import check_policy_fits, make_policy
from trainers.evaluation.episodes import run_episode


@dataclass
class RolloutArgs:
    """Run a controller on a scenario and record it: an animation (GIF) of the first episode,
    and per-robot outcomes of every episode (CSV and Markdown)."""

    env: Annotated[EnvSpec, tyro.conf.OmitArgPrefixes] = field(default_factory=EnvSpec)
    """The scenario, robots, time limit and options."""
    policy: str = "orca"
    """Controller: `orca` and `social_force` are navground's classical behaviours fed privileged
    state (neighbours' exact positions and velocities); `goal_seeker` heads to the goal and slows
    down near obstacles, from its own observation only; or a trained policy: a `policy.pt`
    written by `uncertain-crowd train`, or its run folder (deterministic actions)."""
    mode: str | None = None
    """Evaluation mode of an uncertainty-aware policy file: over_confident, balanced (its
    default) or over_conservative."""
    episodes: int = 3
    """Number of episodes; episode k uses seed `seed + k`."""
    seed: int = 0
    """Seed of the first episode."""
    out: Path = Path("runs")
    """Parent folder of the run folder."""
    gif: bool = True
    """Write an animation of the first episode."""
    gif_every: int = 2
    """Keep every k-th frame in the animation."""


def _write_outcomes(args: RolloutArgs, run_dir: Path, rows: list[dict],
                    totals: dict[str, int]) -> list[str]:
    with open(run_dir / "outcomes.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    n = sum(totals.values())
    lines = [f"# {args.env.scenario} with {args.policy}", "",
             f"{args.episodes} episodes, seeds {args.seed}..{args.seed + args.episodes - 1}, "
             f"{n} robot-episodes.", "", "| outcome | count | rate |", "|---|---|---|"]
    lines += [f"| {k} | {v} | {v / n:.1%} |" for k, v in totals.items()]
    (run_dir / "outcomes.md").write_text("\n".join(lines) + "\n")
    (run_dir / "config.json").write_text(json.dumps(asdict(args), default=str, indent=2))
    return lines


def rollout(args: RolloutArgs) -> Path:
    """Run ``args.episodes`` episodes; returns the run folder."""
    import imageio.v3 as iio
    from tqdm import tqdm

    policy, info = make_policy(args.policy, args.mode)
    env = make_env(args.env, render_mode="rgb_array" if args.gif else None)
    check_policy_fits(policy, env, args.policy)
    label = info["kind"] if info["file"] is None else Path(info["file"]).parent.name or info["kind"]
    scenario = args.env.scenario
    run_dir = args.out / f"{scenario}-{label}-{time.strftime('%Y%m%d-%H%M%S')}"
    run_dir.mkdir(parents=True, exist_ok=True)
    rows, totals = [], {"success": 0, "collision": 0, "stuck": 0}
    for k in tqdm(range(args.episodes), desc=f"{scenario} / {args.policy}", unit="episode"):
        result = run_episode(env, policy, args.seed + k, record_frames=args.gif and k == 0)
        if result.frames:
            frames = result.frames[:: max(1, args.gif_every)] + [result.frames[-1]]
            iio.imwrite(run_dir / "episode_0.gif", frames, duration=1000 * env.dt *
                        max(1, args.gif_every), loop=0)
        for r in result.robots:
            rows.append({"episode": k, "seed": result.seed, **asdict(r)})
            totals[r.outcome] += 1
    env.close()
    lines = _write_outcomes(args, run_dir, rows, totals)
    print("\n".join(lines))
    print(f"\nRun folder: {run_dir.resolve()}")
    if args.gif:
        print(f"Animation:  {(run_dir / 'episode_0.gif').resolve()}")
    return run_dir


main = rollout

__all__ = ["RolloutArgs", "main", "rollout"]
