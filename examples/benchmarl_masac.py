"""BenchMARL ISAC (or MASAC) on uncertain-crowd: the task of ``examples/benchmarl_task.py``,
trained on multi_scenario with BenchMARL's ``Experiment``, then evaluated deterministically in
sensor_malfunction with the project's outcome rates.

Every robot is in the one group ``"robot"``; one policy (``share_policy_params``) and one critic
(``share_param_critic``) serve every robot. MASAC's critic is centralised (it reads every
robot's observation and action of a world copy), ISAC's reads one robot's. BenchMARL counts
*frames*: one frame is one env step of one world copy, with every robot of that copy in it;
``--frames-per-batch`` frames are collected per iteration over ``--n-envs`` copies (a
``SerialEnv``), then ``--optimizer-steps`` gradient steps each sample ``--batch-size`` frames.
The policy acts for each robot from its own observation only, so the evaluation applies it
to sensor_malfunction's 20 robots in chunks of the training group's size.

Measured (results/libraries/benchmarl_isac_seed0.json): 99.0 % success in
sensor_malfunction after 61 min of training on one core (ISAC with these defaults, seed 0; 0 %
at 10, 20 and 30 min, 95 % at 40). Measured (results/libraries/benchmarl_masac_seed0.json):
0.0 % success in sensor_malfunction after 60 min (MASAC with BenchMARL's update rate,
``--algorithm masac --optimizer-steps 100 --batch-size 128``: the robots learned to stand
still). The defaults take the CleanRL example's sample rate: one gradient step per frame
collected, 26 frames (260 robot-samples) per step.

Needs a venv with the benchmarl extra (``pip install 'uncertain-crowd[benchmarl]'``):

    python examples/benchmarl_masac.py --minutes 60 --iterations 100000 \
        --snapshot-every-min 10 --eval-episodes 50 --curve benchmarl_seed0.json
    python examples/benchmarl_masac.py                                   # train, evaluate
    python examples/benchmarl_masac.py --algorithm masac                 # MASAC instead
    python examples/benchmarl_masac.py --algorithm isac --heading-shaping 0.5   # with shaping
    python examples/benchmarl_masac.py --iterations 1 --frames-per-batch 40 --n-envs 2 \
        --optimizer-steps 2 --batch-size 16 --hidden 32 --eval-episodes 1   # smoke
"""

from __future__ import annotations

import json
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import tyro

EXTRA = "pip install 'uncertain-crowd[benchmarl]'"
try:
    import benchmarl_task as bt  # without BenchMARL: an ImportError that names the extra
    from benchmarl.experiment import Experiment
    from benchmarl.experiment.callback import Callback
    from benchmarl.models.mlp import MlpConfig
    from tensordict import TensorDict, TensorDictBase
    from torchrl.envs.utils import ExplorationType, set_exploration_type
except ImportError as err:
    if EXTRA in str(err):
        raise
    raise ImportError(f"this example needs BenchMARL, which is not installed: {EXTRA} "
                      f"({err})") from err


@dataclass
class Args:
    seed: int = 0
    algorithm: str = "isac"
    """isac or masac"""
    scenario: str = "multi_scenario"
    """training scenario (a task of UncertainCrowdTask)"""
    n_robots: int = 10
    heading_shaping: float = 0.0
    """the env's heading shaping in training (a reward term paying turns towards the goal, per
    rad; 0: the paper's reward); the evaluation reports outcomes, which it does not change"""
    frames_per_batch: int = 1_000
    """frames (env steps of one world copy) collected per iteration, a multiple of --n-envs"""
    n_envs: int = 10
    """world copies stepped in turn (BenchMARL's off_policy_n_envs_per_worker)"""
    iterations: int = 100
    """collected batches, each followed by --optimizer-steps gradient steps"""
    minutes: float = 0.0
    """stop after the first iteration that ends past this many minutes of training (the clock
    stops while snapshots are evaluated); 0: no time limit, train for --iterations"""
    snapshot_every_min: float = 0.0
    """evaluate the policy every this many minutes of training (0: only at the end)"""
    snapshot_episodes: int = 5
    """seeded sensor_malfunction episodes per snapshot"""
    curve: str | None = None
    """where to write the snapshots' and the final success against training minutes (.json)"""
    optimizer_steps: int = 1_000
    """gradient steps per iteration (1,000: one per frame collected)"""
    batch_size: int = 26
    """frames per gradient step (each holds every robot of its world copy: 26 frames of 10
    robots, 260 samples)"""
    buffer_size: int = 100_000
    """frames the replay buffer keeps"""
    random_frames: int = 1_000
    """frames of uniform random actions before the policy acts"""
    lr: float = 3e-4
    gamma: float = 0.99
    hidden: int = 256
    eval_episodes: int = 10
    """seeded episodes of sensor_malfunction after training"""
    eval_fov_deg: float | None = None
    """evaluate under SensorMalfunction with this effective FOV (degrees); None: full FOV"""
    save_folder: str | None = None
    """where BenchMARL writes its experiment folder (None: a temporary folder)"""
    torch_threads: int = 1


class ChunkedPolicy:
    """A BenchMARL policy trained on groups of ``n`` robots, applied to any number of robots of
    an unbatched env ``n`` at a time (zero observations pad the last chunk). With one shared
    set of parameters and actions from each robot's own observation, the chunks give each
    robot the action the policy would give it in any group."""

    def __init__(self, policy: Any, n: int) -> None:
        self.policy, self.n = policy, n

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        obs = td[bt.GROUP, "observation"]
        robots, dim = obs.shape
        chunks = -(-robots // self.n)
        padded = torch.cat([obs, obs.new_zeros(chunks * self.n - robots, dim)])
        group = TensorDict({"observation": padded.reshape(chunks, self.n, dim)},
                           batch_size=[chunks, self.n])
        out = self.policy(TensorDict({bt.GROUP: group}, batch_size=[chunks]))
        td[bt.GROUP, "action"] = out[bt.GROUP, "action"].reshape(chunks * self.n, -1)[:robots]
        return td


def evaluate(policy: Any, n: int, args: Args, episodes: int, seed: int) -> Counter:
    """Outcomes of every robot-episode of ``sensor_malfunction``, deterministic actions."""
    config = bt.task_config(effective_fov_deg=args.eval_fov_deg)
    env = bt.make_env("sensor_malfunction", config)
    chunked = ChunkedPolicy(policy, n)
    counts: Counter = Counter()
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for k in range(episodes):
            env.set_seed(seed + k)
            td = env.rollout(10_000, chunked, break_when_any_done=False, break_when_all_done=True)
            counts.update(bt.outcome_counts(td))
    env.close()
    return counts


def outcome_line(counts: Counter) -> str:
    return (f"sensor_malfunction over {sum(counts.values())} robot-episodes: "
            + ", ".join(f"{k} {v:.1%}" for k, v in bt.rates(counts).items()))


class Clock:
    """Minutes of training: the clock stops while a snapshot is evaluated."""

    def __init__(self) -> None:
        self.start, self.paused = time.perf_counter(), 0.0

    def minutes(self) -> float:
        return (time.perf_counter() - self.start - self.paused) / 60


class TimeUp(KeyboardInterrupt):
    """Ends BenchMARL's training loop after --minutes: BenchMARL closes the experiment on a
    ``KeyboardInterrupt`` and raises it again, and ``main`` catches it."""


class Progress(Callback):
    """Prints each iteration (frames, the outcomes of the robot-episodes that ended in its batch,
    frames per second of training), evaluates snapshots every --snapshot-every-min minutes, and
    ends training after --minutes."""

    def __init__(self, args: Args) -> None:
        super().__init__()
        self.args, self.clock = args, Clock()
        self.curve: list[dict] = []
        self.counts: Counter = Counter()
        self.iterations = 0

    def on_batch_collected(self, batch: TensorDictBase) -> None:
        self.counts = bt.outcome_counts(batch)

    def on_train_end(self, training_td: TensorDictBase, group: str) -> None:
        exp, args = self.experiment, self.args
        it, frames, ended = exp.n_iters_performed + 1, exp.total_frames, sum(self.counts.values())
        self.iterations = it
        success = f"{self.counts['success'] / ended:.1%}" if ended else "-"
        print(f"iteration {it}: {frames} frames, {ended} robot-episodes ended, success "
              f"{success}, {frames / (60 * self.clock.minutes()):.0f} frames/s", flush=True)
        due = args.snapshot_every_min * (len(self.curve) + 1)
        if args.snapshot_every_min and self.clock.minutes() >= due:
            t, began = self.clock.minutes(), time.perf_counter()
            counts = evaluate(exp.policy, len(exp.group_map[group]), args,
                              args.snapshot_episodes, seed=10_000 + args.seed)
            self.curve.append({"minutes": round(t, 2), "iterations": it, "frames": frames,
                               **bt.rates(counts)})
            self.clock.paused += time.perf_counter() - began
            print(f"{t:5.1f} min, iterations {it}: success {self.curve[-1]['success']:.1%}",
                  flush=True)
        if args.minutes and self.clock.minutes() >= args.minutes:
            raise TimeUp


def make_experiment(args: Args, folder: str, progress: Progress) -> Experiment:
    """BenchMARL's ``Experiment`` of --algorithm on --scenario with the budget of ``args``."""
    name = args.scenario.upper()
    if name not in bt.UncertainCrowdTask.__members__:
        raise ValueError(f"unknown scenario {args.scenario!r}; valid: "
                         f"{', '.join(m.lower() for m in bt.UncertainCrowdTask.__members__)}")
    if args.frames_per_batch % args.n_envs:
        raise ValueError(f"--frames-per-batch ({args.frames_per_batch}) must be a multiple of "
                         f"--n-envs ({args.n_envs})")
    env_options = {"heading_shaping": args.heading_shaping} if args.heading_shaping else {}
    task = bt.UncertainCrowdTask[name].get_task(bt.task_config(n_robots=args.n_robots,
                                                               env_options=env_options))
    config = bt.experiment_config(
        save_folder=folder, max_n_iters=args.iterations, lr=args.lr, gamma=args.gamma,
        off_policy_collected_frames_per_batch=args.frames_per_batch,
        off_policy_n_envs_per_worker=args.n_envs,
        off_policy_n_optimizer_steps=args.optimizer_steps,
        off_policy_train_batch_size=args.batch_size,
        off_policy_memory_size=args.buffer_size,
        off_policy_init_random_frames=args.random_frames)
    model = MlpConfig.get_from_yaml()
    model.num_cells = [args.hidden, args.hidden]
    return Experiment(task=task, algorithm_config=bt.algorithm_config(args.algorithm),
                      model_config=model, seed=args.seed, config=config, callbacks=[progress])


def save_curve(path: str, args: Args, curve: list[dict]) -> None:
    Path(path).write_text(json.dumps({"args": vars(args), "snapshots": curve}, indent=1))


def main(args: Args) -> None:
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.torch_threads)
    progress = Progress(args)
    with tempfile.TemporaryDirectory() as tmp:
        experiment = make_experiment(args, args.save_folder or tmp, progress)
        progress.clock = Clock()
        try:
            experiment.run()
        except TimeUp:
            pass
        trained, frames = progress.clock.minutes(), experiment.total_frames
        iterations = progress.iterations
        n = len(experiment.group_map[bt.GROUP])
        counts = evaluate(experiment.policy, n, args, args.eval_episodes,
                          seed=10_000 + args.seed)
    if args.curve:
        save_curve(args.curve, args, [*progress.curve, {
            "minutes": round(trained, 2), "iterations": iterations, "frames": frames,
            "final": True, **bt.rates(counts)}])
    print(f"trained {iterations} iterations ({frames} frames) in {trained:.1f} min; "
          f"{outcome_line(counts)}")


if __name__ == "__main__":
    main(tyro.cli(Args))
