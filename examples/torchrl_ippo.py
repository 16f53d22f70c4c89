"""TorchRL IPPO on uncertain-crowd: ``PettingZooWrapper``, a ``Collector``, and PPO updates of one
actor and one critic shared by every robot (parameter sharing, decentralised execution).

The env goes in unmodified. ``use_mask=True, done_on_any=False`` keeps every robot in the
``"robot"`` group while robots end one by one: ``("robot", "mask")`` says which robots acted in a
step, the env ignores the actions TorchRL sends for ended robots, and the env resets when the
last robot has ended. The PPO loss is taken over the transitions of robots that acted only.

Measured (results/examples/torchrl_seed0.json): 45.9 % success in sensor_malfunction after 45 min
of training (seed 0, the defaults, 20 robots, full FOV, 1,000 robot-episodes; 8.4 % collision,
45.7 % stuck), on one thread of a 2-core Intel Xeon shared with other jobs. PPO learns slowly
and unsteadily here: the success of its own stochastic batches rose from 3 % to about 60 %, and
snapshots of 100 robot-episodes every 5 min read 9, 0, 0, 2, 3, 2, 1, 93, 50 %
(results/examples/README.md).

    .venv/bin/python examples/torchrl_ippo.py --minutes 45 --iterations 100000 \
        --snapshot-every-min 5 --eval-episodes 50 --curve torchrl_seed0.json   # the run above
    .venv/bin/python examples/torchrl_ippo.py                                  # train, evaluate
    .venv/bin/python examples/torchrl_ippo.py --frames-per-batch 100 --iterations 1 \
        --eval-episodes 1
"""

from __future__ import annotations

import inspect
import json
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import torch
import tyro
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor, TanhNormal
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

import uncertain_crowd

# TorchRL 0.15 registers the policy's transforms on the env unless told not to; 0.11
# (BenchMARL's) has no such option
COLLECTOR_OPTIONS = ({"auto_register_policy_transforms": False}
                     if "auto_register_policy_transforms" in inspect.signature(Collector).parameters
                     else {})

GOAL_SCALE_M = 17.0  # one goal-distance scale for every scene (sensor_malfunction: 16.97 m)
ROBOT = "robot"  # the group TorchRL puts robot_0 ... robot_{N-1} in


@dataclass
class Args:
    seed: int = 0
    scenario: str = "multi_scenario"
    n_robots: int = 10
    frames_per_batch: int = 2_000
    """env steps per collected batch (each holds every robot)"""
    iterations: int = 200
    """collected batches, each followed by the PPO epochs"""
    minutes: float = 0.0
    """stop after the first iteration that ends past this many minutes of training (the clock
    stops while snapshots are evaluated); 0: no time limit, train for --iterations"""
    snapshot_every_min: float = 0.0
    """evaluate the policy every this many minutes of training (0: only at the end)"""
    snapshot_episodes: int = 5
    """seeded sensor_malfunction episodes per snapshot"""
    curve: str | None = None
    """where to write the snapshots' and the final success against training minutes (.json)"""
    epochs: int = 4
    minibatch_size: int = 2_048
    """robot-transitions per gradient step"""
    lr: float = 3e-4
    gamma: float = 0.99
    lmbda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coef: float = 1e-3
    hidden: int = 256
    eval_episodes: int = 10
    """seeded episodes of sensor_malfunction after training"""
    torch_threads: int = 1


def make_env(scenario: str, n_robots: int | None = None) -> PettingZooWrapper:
    kwargs = {} if n_robots is None else {"n_robots": n_robots}
    env = uncertain_crowd.parallel_env(scenario=scenario, normalize_obs=True,
                                       max_goal_distance=GOAL_SCALE_M, **kwargs)
    return PettingZooWrapper(env, use_mask=True, done_on_any=False)


def mlp(n_in: int, n_out: int, hidden: int) -> nn.Module:
    return nn.Sequential(nn.Linear(n_in, hidden), nn.Tanh(), nn.Linear(hidden, hidden), nn.Tanh(),
                         nn.Linear(hidden, n_out))


def make_agent(env: PettingZooWrapper, hidden: int) -> tuple[ProbabilisticActor, TensorDictModule]:
    """The shared actor (a tanh-squashed Gaussian inside the action bounds) and critic."""
    obs_dim = env.observation_spec[ROBOT, "observation"].shape[-1]
    action_spec = env.full_action_spec[ROBOT, "action"]
    body = nn.Sequential(mlp(obs_dim, 2 * action_spec.shape[-1], hidden), NormalParamExtractor())
    actor = ProbabilisticActor(
        TensorDictModule(body, in_keys=[(ROBOT, "observation")],
                         out_keys=[(ROBOT, "loc"), (ROBOT, "scale")]),
        in_keys=[(ROBOT, "loc"), (ROBOT, "scale")], out_keys=[(ROBOT, "action")],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": action_spec.space.low[0], "high": action_spec.space.high[0]},
        return_log_prob=True, log_prob_key=(ROBOT, "sample_log_prob"),
    )
    critic = TensorDictModule(mlp(obs_dim, 1, hidden), in_keys=[(ROBOT, "observation")],
                              out_keys=[(ROBOT, "state_value")])
    return actor, critic


def make_loss(actor, critic, args: Args) -> tuple[ClipPPOLoss, GAE]:
    loss = ClipPPOLoss(actor, critic, clip_epsilon=args.clip_epsilon,
                       entropy_coeff=args.entropy_coef, normalize_advantage=True)
    loss.set_keys(action=(ROBOT, "action"), sample_log_prob=(ROBOT, "sample_log_prob"),
                  value=(ROBOT, "state_value"), advantage=(ROBOT, "advantage"),
                  value_target=(ROBOT, "value_target"), reward=(ROBOT, "reward"),
                  done=(ROBOT, "done"), terminated=(ROBOT, "terminated"))
    gae = GAE(gamma=args.gamma, lmbda=args.lmbda, value_network=critic, average_gae=False)
    gae.set_keys(value=(ROBOT, "state_value"), advantage=(ROBOT, "advantage"),
                 value_target=(ROBOT, "value_target"), reward=(ROBOT, "reward"),
                 done=(ROBOT, "done"), terminated=(ROBOT, "terminated"))
    return loss, gae


def acted(batch: TensorDict) -> TensorDict:
    """The transitions of robots that acted (``("robot", "mask")``), as a flat batch."""
    rows = batch[ROBOT][batch[ROBOT, "mask"]]
    return TensorDict({ROBOT: rows}, batch_size=rows.batch_size)


def evaluate(actor: ProbabilisticActor, episodes: int, seed: int) -> Counter:
    """Outcomes of every robot-episode of ``sensor_malfunction``, deterministic actions."""
    env = make_env("sensor_malfunction")
    counts: Counter = Counter()
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for k in range(episodes):
            env.set_seed(seed + k)
            td = env.rollout(10_000, actor, break_when_any_done=False, break_when_all_done=True)
            codes = td["next", ROBOT, "info", "outcome_code"]
            ended = td["next", ROBOT, "done"].squeeze(-1) & td[ROBOT, "mask"]
            counts.update(uncertain_crowd.outcome_name(int(c)) for c in codes[ended])
    return counts




def rates(counts: Counter) -> dict[str, float]:
    n = max(sum(counts.values()), 1)
    return {k: counts[k] / n for k in ("success", "collision", "stuck")}


def outcome_line(counts: Counter) -> str:
    return (f"sensor_malfunction over {sum(counts.values())} robot-episodes: "
            + ", ".join(f"{k} {v:.1%}" for k, v in rates(counts).items()))


class Clock:
    """Minutes of training: the clock stops while a snapshot is evaluated."""

    def __init__(self) -> None:
        self.start, self.paused = time.perf_counter(), 0.0

    def minutes(self) -> float:
        return (time.perf_counter() - self.start - self.paused) / 60


def maybe_snapshot(policy, args: Args, clock: Clock, curve: list[dict], **where: int) -> None:
    """Every --snapshot-every-min minutes of training: evaluates ``policy`` on
    --snapshot-episodes and appends the result to ``curve``."""
    if not args.snapshot_every_min or clock.minutes() < args.snapshot_every_min * (len(curve) + 1):
        return
    t, began = clock.minutes(), time.perf_counter()
    counts = evaluate(policy, args.snapshot_episodes, seed=10_000 + args.seed)
    curve.append({"minutes": round(t, 2), **where, **rates(counts)})
    clock.paused += time.perf_counter() - began
    print(f"{t:5.1f} min, " + ", ".join(f"{k} {v}" for k, v in where.items())
          + f": success {curve[-1]['success']:.1%}", flush=True)


def save_curve(path: str, args: Args, curve: list[dict]) -> None:
    Path(path).write_text(json.dumps({"args": vars(args), "snapshots": curve}, indent=1))


def main(args: Args) -> None:
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.torch_threads)
    env = make_env(args.scenario, args.n_robots)
    env.set_seed(args.seed)
    actor, critic = make_agent(env, args.hidden)
    loss, gae = make_loss(actor, critic, args)
    optimizer = torch.optim.Adam(loss.parameters(), lr=args.lr)
    collector = Collector(env, actor, frames_per_batch=args.frames_per_batch,
                          total_frames=args.frames_per_batch * args.iterations,
                          **COLLECTOR_OPTIONS)
    clock, curve = Clock(), []
    for it, batch in enumerate(collector):
        with torch.no_grad():
            gae(batch)  # advantages per robot along time; an ended robot's done cuts its trace
        data = acted(batch)
        for _ in range(args.epochs):
            for idx in torch.randperm(data.numel()).split(args.minibatch_size):
                parts = loss(data[idx])
                total = parts["loss_objective"] + parts["loss_critic"] + parts["loss_entropy"]
                optimizer.zero_grad()
                total.backward()
                nn.utils.clip_grad_norm_(loss.parameters(), 1.0)
                optimizer.step()
        collector.update_policy_weights_()
        ends = batch["next", ROBOT, "done"].squeeze(-1) & batch[ROBOT, "mask"]
        codes = batch["next", ROBOT, "info", "outcome_code"][ends]
        success = (codes == 1).float().mean().item() if len(codes) else float("nan")
        print(f"iteration {it + 1}: {data.numel()} robot-transitions, {len(codes)} robot-episodes "
              f"ended, success {success:.1%}, {60 * clock.minutes():.0f} s")
        maybe_snapshot(actor, args, clock, curve, iterations=it + 1)
        if args.minutes and clock.minutes() >= args.minutes:
            break
    collector.shutdown()
    trained = clock.minutes()
    counts = evaluate(actor, args.eval_episodes, seed=10_000 + args.seed)
    if args.curve:
        save_curve(args.curve, args, [*curve, {"minutes": round(trained, 2), "iterations": it + 1,
                                               "final": True, **rates(counts)}])
    print(f"trained {it + 1} iterations in {trained:.1f} min; {outcome_line(counts)}")


if __name__ == "__main__":
    main(tyro.cli(Args))
