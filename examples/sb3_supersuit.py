"""Stable-Baselines3 SAC on uncertain-crowd through SuperSuit, one policy for every robot.

Every robot is one row of an SB3 vector env (SuperSuit's ``pettingzoo_env_to_vec_env_v1``), so
SB3's single-agent SAC trains one shared policy on all robots' transitions. What the env needs
for that, and why an earlier SB3 run here learned nothing (``results/sb3_sac/``, 0.8 % success):

- ``normalize_obs=True``: scans in [0, 1] instead of metres up to 4, the goal distance in
  [0, 1] instead of metres up to ~17; with one ``max_goal_distance`` (17 m) for the training and
  the evaluation scenes, so the goal distance means the same in both;
- :class:`uncertain_crowd.wrappers.BlackDeath` instead of SuperSuit's ``black_death_v3``: a
  robot's row is done in the step the robot ends (``black_death_v3`` reports every robot as running
  until all have ended, so an arrival was never a terminal transition), and a time-limit
  truncation carries ``TimeLimit.truncated`` (SB3 bootstraps there instead of treating the time
  limit as a terminal state).

Measured (results/sb3_example/seed0.json): 87.6 % success in sensor_malfunction after 60 min
of training (20 robots, full FOV, 1,000 robot-episodes; 1.6 % collision), on one thread of a
2-core Intel Xeon shared with other jobs; snapshots of 100 robot-episodes every 5 min reached
100 % after 10 min and stayed between 65 and 100 %. Seeds 1 and 2 with ``--minutes 20``:
Measured (results/sb3_example/seed1.json): 90.0 % success in sensor_malfunction after 20 min;
Measured (results/sb3_example/seed2.json): 97.5 % success in sensor_malfunction after 20 min
(results/sb3_example/README.md has the curves).

    .venv/bin/python examples/sb3_supersuit.py --minutes 60 --snapshot-every-min 5 \
        --total-timesteps 10000000 --eval-episodes 50 --curve seed0.json --save seed0.zip
    .venv/bin/python examples/sb3_supersuit.py                      # 300,000 steps (~11 min)
    .venv/bin/python examples/sb3_supersuit.py --load seed0.zip --eval-episodes 50  # evaluate
    .venv/bin/python examples/sb3_supersuit.py --total-timesteps 300 --eval-episodes 1  # smoke
"""

from __future__ import annotations

import json
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import supersuit as ss
import torch
import tyro
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import set_random_seed

import uncertain_crowd
from uncertain_crowd.wrappers import BlackDeath

GOAL_SCALE_M = 17.0  # one goal-distance scale for every scene (sensor_malfunction: 16.97 m)


@dataclass
class Args:
    scenario: str = "multi_scenario"
    """training scenario (Long et al.'s mix by default)"""
    n_robots: int = 10
    """robots per training world: rows of the vector env per copy"""
    total_timesteps: int = 300_000
    """transitions, as SB3 counts them: one per row (robot) per vector-env step"""
    minutes: float = 0.0
    """stop after this many minutes of training (the clock stops while snapshots are
    evaluated); 0: no time limit, train for --total-timesteps"""
    snapshot_every_min: float = 0.0
    """evaluate the policy every this many minutes of training (0: only at the end)"""
    snapshot_episodes: int = 5
    """seeded sensor_malfunction episodes per snapshot"""
    curve: str | None = None
    """where to write the snapshots' success against training minutes (a .json; a .png of the
    same name is drawn next to it)"""
    num_vec_envs: int = 1
    """copies of the env"""
    num_cpus: int = 0
    """processes for the copies (0: in this process)"""
    seed: int = 0
    """seeds the env copies (copy i: seed + i), SB3's random first actions and the networks'
    initial weights and sampling (SB3 draws those from torch's global generator): one seed, one
    run, on one CPU kind"""
    eval_episodes: int = 10
    """seeded episodes of sensor_malfunction after training"""
    torch_threads: int = 1
    """torch's intra-op threads (a small MLP: more only contend with the env)"""
    save: str | None = None
    """where to save the SB3 model (a .zip), if anywhere; with --snapshot-every-min each
    snapshot's model too (<save>-<minutes>min.zip)"""
    load: str | None = None
    """evaluate this saved model (a .zip from --save) instead of training one"""


def make_vec_env(args: Args):
    env = uncertain_crowd.parallel_env(scenario=args.scenario, n_robots=args.n_robots,
                                       normalize_obs=True, max_goal_distance=GOAL_SCALE_M)
    vec = ss.pettingzoo_env_to_vec_env_v1(BlackDeath(env))
    return ss.concat_vec_envs_v1(vec, args.num_vec_envs, num_cpus=args.num_cpus,
                                 base_class="stable_baselines3")


def evaluate(model: SAC, episodes: int, seed: int) -> Counter:
    """Outcomes of every robot-episode of ``sensor_malfunction``, deterministic actions."""
    env = uncertain_crowd.parallel_env(scenario="sensor_malfunction", normalize_obs=True,
                                       max_goal_distance=GOAL_SCALE_M)
    counts: Counter = Counter()
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        while env.agents:
            names = list(obs)
            actions, _ = model.predict(np.stack([obs[a] for a in names]), deterministic=True)
            obs, _, _, _, infos = env.step(dict(zip(names, actions)))
            counts.update(uncertain_crowd.outcome_name(i["outcome_code"]) for i in infos.values()
                          if i["outcome_code"])
    return counts


def rates(counts: Counter) -> dict[str, float]:
    n = max(sum(counts.values()), 1)
    return {k: counts[k] / n for k in ("success", "collision", "stuck")}


def outcome_line(counts: Counter) -> str:
    return (f"sensor_malfunction over {sum(counts.values())} robot-episodes: "
            + ", ".join(f"{k} {v:.1%}" for k, v in rates(counts).items()))


class Snapshots(BaseCallback):
    """Evaluates the policy every ``every_min`` minutes of training and stops at ``budget_min``.

    The training clock stops while a snapshot is evaluated, so the minutes are training only."""

    def __init__(self, args: Args):
        super().__init__()
        self.args, self.curve = args, []

    def _on_training_start(self) -> None:
        self.start, self.paused = time.perf_counter(), 0.0
        self.next = self.args.snapshot_every_min

    def minutes(self) -> float:
        return (time.perf_counter() - self.start - self.paused) / 60

    def _on_step(self) -> bool:
        if self.args.snapshot_every_min and self.minutes() >= self.next:
            t, began = self.minutes(), time.perf_counter()
            counts = evaluate(self.model, self.args.snapshot_episodes, seed=10_000 + self.args.seed)
            self.paused += time.perf_counter() - began
            self.curve.append({"minutes": round(t, 2), "timesteps": self.num_timesteps,
                               **rates(counts)})
            if self.args.save:
                self.model.save(str(Path(self.args.save).with_suffix("")) + f"-{t:.0f}min.zip")
            print(f"{t:5.1f} min, {self.num_timesteps} steps: success "
                  f"{self.curve[-1]['success']:.1%}", flush=True)
            self.next += self.args.snapshot_every_min
        return not self.args.minutes or self.minutes() < self.args.minutes


def save_curve(path: Path, curve: list[dict], args: Args) -> None:
    path.write_text(json.dumps({"args": vars(args), "snapshots": curve}, indent=1))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot([c["minutes"] for c in curve], [100 * c["success"] for c in curve], "o-")
    ax.set(xlabel="training minutes", ylabel="success in sensor_malfunction (%)", ylim=(0, 100),
           title=f"SB3 SAC through SuperSuit, seed {args.seed}")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path.with_suffix(".png"), dpi=120)


def main(args: Args) -> None:
    torch.set_num_threads(args.torch_threads)
    if args.load:
        counts = evaluate(SAC.load(args.load, device="cpu"), args.eval_episodes,
                          seed=10_000 + args.seed)
        print(f"{args.load}: {outcome_line(counts)}")
        return
    venv = make_vec_env(args)
    venv.venv.reset(seed=args.seed)  # SB3's seed= does not reach SuperSuit's vector env
    set_random_seed(args.seed)  # torch's global generator: SB3's weights and action sampling
    model = SAC("MlpPolicy", venv, learning_starts=min(1000, args.total_timesteps // 2),
                device="cpu", verbose=0)
    model.action_space.seed(args.seed)  # SB3's uniform actions before learning_starts
    snapshots = Snapshots(args)
    model.learn(args.total_timesteps, callback=snapshots)
    minutes = snapshots.minutes()
    venv.close()
    if args.save:
        model.save(args.save)
    counts = evaluate(model, args.eval_episodes, seed=10_000 + args.seed)
    final = {"minutes": round(minutes, 2), "timesteps": model.num_timesteps, **rates(counts)}
    if args.curve:
        save_curve(Path(args.curve), [*snapshots.curve, {**final, "final": True}], args)
    print(f"trained {model.num_timesteps} steps in {minutes:.1f} min; {outcome_line(counts)}")


if __name__ == "__main__":
    main(tyro.cli(Args))
