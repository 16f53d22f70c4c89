"""The ``uncertain-crowd`` command line: one program, one subcommand per job.

``uncertain-crowd rollout`` runs a controller on a scenario for a few seeded episodes and writes
an animation and a table of outcomes to a run folder. ``uncertain-crowd <command> --help``
explains every option.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

import tyro

POLICIES = ("goal_seeker",)


@dataclass
class RolloutArgs:
    """Run a controller on a scenario and record it: an animation (GIF) of the first episode,
    and per-robot outcomes of every episode (CSV and Markdown)."""

    scenario: str = "sensor_malfunction"
    """Scenario name (see `uncertain_crowd.list_scenarios()`)."""
    policy: Literal["goal_seeker"] = "goal_seeker"
    """Controller: `goal_seeker` heads to the goal and slows down near obstacles."""
    episodes: int = 3
    """Number of episodes; episode k uses seed `seed + k`."""
    seed: int = 0
    """Seed of the first episode."""
    n_robots: int | None = None
    """Number of robots (default: the scenario's)."""
    max_cycles: int | None = None
    """Time limit in control steps (default: the scenario's)."""
    out: Path = Path("runs")
    """Parent folder of the run folder."""
    gif: bool = True
    """Write an animation of the first episode."""
    gif_every: int = 2
    """Keep every k-th frame in the animation."""
    env_options: dict[str, str] = field(default_factory=dict)
    """Extra env/scenario options as KEY VALUE pairs (values parsed as JSON when possible)."""


def make_policy(name: str):
    from policies import GoalSeeker

    if name == "goal_seeker":
        return GoalSeeker()
    raise ValueError(f"unknown policy {name!r}; valid policies: {list(POLICIES)}")


def _parse_options(options: dict[str, str]) -> dict:
    parsed = {}
    for k, v in options.items():
        try:
            parsed[k] = json.loads(v)
        except json.JSONDecodeError:
            parsed[k] = v
    return parsed


def rollout(args: RolloutArgs) -> Path:
    """Run ``args.episodes`` episodes; returns the run folder."""
    import imageio.v3 as iio
    from tqdm import tqdm

    import uncertain_crowd
    from trainers.rollout import run_episode

    env = uncertain_crowd.parallel_env(
        scenario=args.scenario, n_robots=args.n_robots, max_cycles=args.max_cycles,
        render_mode="rgb_array" if args.gif else None, **_parse_options(args.env_options))
    policy = make_policy(args.policy)
    run_dir = args.out / f"{args.scenario}-{args.policy}-{time.strftime('%Y%m%d-%H%M%S')}"
    run_dir.mkdir(parents=True, exist_ok=True)
    rows, totals = [], {"success": 0, "collision": 0, "stuck": 0}
    for k in tqdm(range(args.episodes), desc=f"{args.scenario} / {args.policy}", unit="episode"):
        result = run_episode(env, policy, args.seed + k, record_frames=args.gif and k == 0)
        if result.frames:
            frames = result.frames[:: max(1, args.gif_every)] + [result.frames[-1]]
            iio.imwrite(run_dir / "episode_0.gif", frames, duration=1000 * env.dt *
                        max(1, args.gif_every), loop=0)
        for r in result.robots:
            rows.append({"episode": k, "seed": result.seed, **asdict(r)})
            totals[r.outcome] += 1
    env.close()
    with open(run_dir / "outcomes.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    n = sum(totals.values())
    lines = [f"# {args.scenario} with {args.policy}", "",
             f"{args.episodes} episodes, seeds {args.seed}..{args.seed + args.episodes - 1}, "
             f"{n} robot-episodes.", "", "| outcome | count | rate |", "|---|---|---|"]
    lines += [f"| {k} | {v} | {v / n:.1%} |" for k, v in totals.items()]
    (run_dir / "outcomes.md").write_text("\n".join(lines) + "\n")
    (run_dir / "config.json").write_text(json.dumps(asdict(args), default=str, indent=2))
    print("\n".join(lines))
    print(f"\nRun folder: {run_dir.resolve()}")
    if args.gif:
        print(f"Animation:  {(run_dir / 'episode_0.gif').resolve()}")
    return run_dir


COMMANDS = {"rollout": (RolloutArgs, rollout)}


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``uncertain-crowd`` console script."""
    args = tyro.extras.subcommand_cli_from_dict(
        {name: cls for name, (cls, _) in COMMANDS.items()}, args=argv, description=__doc__)
    for cls, run in COMMANDS.values():
        if isinstance(args, cls):
            run(args)
            return


if __name__ == "__main__":
    main()
