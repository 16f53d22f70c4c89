"""TorchRL IPPO on uncertain-crowd: ``PettingZooWrapper``, a ``Collector``, and PPO updates of one
actor and one critic shared by every robot (parameter sharing, decentralised execution).

The env goes in unmodified. ``use_mask=True, done_on_any=False`` keeps every robot in the
``"robot"`` group while robots end one by one: ``("robot", "mask")`` says which robots acted in a
step, the env ignores the actions TorchRL sends for ended robots, and the env resets when the
last robot has ended. The PPO loss is taken over the transitions of robots that acted only.

Success in ``sensor_malfunction`` (20 robots, full FOV) after the default budget: not yet
measured (no learning run has been made with this script yet).

    .venv/bin/python examples/torchrl_ippo.py                                  # train, evaluate
    .venv/bin/python examples/torchrl_ippo.py --frames-per-batch 100 --iterations 1 \
        --eval-episodes 1
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass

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
                          auto_register_policy_transforms=False)
    start = time.perf_counter()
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
              f"ended, success {success:.1%}, {time.perf_counter() - start:.0f} s")
    collector.shutdown()
    minutes = (time.perf_counter() - start) / 60
    counts = evaluate(actor, args.eval_episodes, seed=10_000 + args.seed)
    n = max(sum(counts.values()), 1)
    print(f"trained {args.iterations} iterations in {minutes:.1f} min; sensor_malfunction over "
          f"{n} robot-episodes: " + ", ".join(f"{k} {counts[k] / n:.1%}"
                                              for k in ("success", "collision", "stuck")))


if __name__ == "__main__":
    main(tyro.cli(Args))
