"""Side by side: Stable-Baselines3 SAC (its default MLP) through SuperSuit on our env, against our
baseline SAC, with the same scenario, wall-clock budget and evaluation.

What it measures: the success / collision / stuck rates per robot-episode (95 % Wilson intervals)
on ``sensor_malfunction`` (20 robots, seeds 0..49, deterministic actions) of an SB3 SAC policy
trained for the same wall-clock time as our baseline, next to our baseline's rates
(``results/sac/baseline/eval_sensor_malfunction/summary.json``). Ours must reach at least its
success rate.

The stack a user would pick instead::

    env = uncertain_crowd.parallel_env(scenario="multi_scenario")     # 10 robots
    env = ScanHistory(env, T=3)                                       # 3 consecutive scans
    env = ss.black_death_v3(env)
    env = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 1, num_cpus=0,
                                base_class="stable_baselines3")       # + VecMonitor
    model = SAC("MlpPolicy", env, buffer_size=300_000, device="cpu")  # all else SB3's defaults

Commands (the real run: 62 minutes of training, then the evaluation and the table)::

    python benchmarks/sb3_sac.py --mode both --minutes 62 --torch-threads 1 --out runs/sb3_sac
    python benchmarks/sb3_sac.py --mode evaluate --out runs/sb3_sac --evaluate-snapshots
    python benchmarks/sb3_sac.py --mode compare --out runs/sb3_sac
    python benchmarks/sb3_sac.py --help

Output in ``--out``: ``model.zip`` (final, without the replay buffer), ``snapshot_<M>min.zip``
every ``--snapshot-minutes``, ``train.json`` (config, SB3's hyperparameters as used, versions,
wall seconds, env steps, updates, episodes, training outcomes), ``tb/`` (TensorBoard), and per
evaluated model ``eval_<scenario>[_<snapshot>]/`` (our evaluator's summary.json,
robot_episodes.csv, outcome_rates.png, poses/), and ``comparison.md``.

Fairness choices:

- **Same scenario, same robots**: ``multi_scenario`` with its default 10 robots and the env's
  default time limit (the drawn member's).
- **Same update-to-data ratio**: SB3's defaults ``train_freq=1`` and ``gradient_steps=1`` on a
  vector env of 10 rows give one gradient update per env step of 10 robots, the 0.1 of our
  ``paper`` preset. (Ours counts only live robots' transitions; SB3's rows also carry finished
  robots, see below, so once robots have ended SB3 makes more updates per env step than ours.)
- **Same buffer size**: ``buffer_size=300_000`` transitions (SB3's default is 1,000,000); every
  other hyperparameter is SB3's default: lr 3e-4, batch 256, ``learning_starts=100``, tau 0.005,
  gamma 0.99, automatic entropy coefficient with target -dim(action) = -2, MLP [256, 256] for the
  actor and each critic, no observation normalisation.
- **Same input**: our baseline reads ``[scan_{t-2} | scan_{t-1} | scan_t | goal | velocity]``
  (3 x 180 + 4 = 544 numbers). The MLP is fed the whole flat ``ScanHistory(T=3)`` observation, as a
  user would: ``[3 scans | 3 velocities | scan_t | goal | velocity]`` (540 + 6 + 184 = 730): a
  superset of ours (the velocity history and a second copy of the current scan in addition), so
  nothing our actor sees is withheld from SB3.
- **Same wall clock**: ``--minutes`` of ``model.learn`` (62 for our baseline's 3,715 s); the budget
  is checked after every env step. Our 62 minutes included its periodic held-out evaluations and
  checkpoints; SB3's are all training, which favours SB3.
- **Same torch threads**: ``--torch-threads`` (1, as our baseline), CPU,
  ``OMP_WAIT_POLICY=PASSIVE``.
- **Same evaluation**: our own evaluator (:func:`trainers.evaluation.evaluate.evaluate`) with
  the adapter :class:`SB3Policy`, which keeps each robot's 3-scan history exactly as
  ``ScanHistory`` does
  (``tests/test_sb3_side_by_side.py`` checks it step by step) and acts with
  ``model.predict(obs, deterministic=True)`` for all live robots at once.

What the stack does that we keep, since it is what the user gets: SuperSuit
3.11's ``black_death_v3`` marks no robot done until the whole episode ends, one phantom step after
the last robot (it tests ``terminations & truncations``), so a robot's arrival or collision is
stored as not done, followed by zero observations with reward 0 until the episode ends (the share
of such rows is in ``train.json``, ``black_death_fraction``).

Seeding: ``SAC(seed=...)`` crashes on this vector env (``ConcatVecEnv`` has no ``seed``), so the
script calls SB3's ``set_random_seed``, which seeds python's, numpy's and torch's global
generators (SB3 draws initial weights, replay indices and actions from them:
no way around globals here), seeds the model's action space (the random actions of the first
``learning_starts`` transitions), and seeds the env through the inner vector env's
``reset(seed=...)``. With ``--max-env-steps`` as the budget, two runs with one seed give identical
parameters (tested); a wall-clock budget stops at a machine-dependent step.
"""

from __future__ import annotations

import os

# OpenMP threads that spin between updates steal the env's core (see benchmarks/sac_update.py);
# only effective before torch is first imported.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import json  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from dataclasses import asdict, dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Literal  # noqa: E402

import numpy as np  # noqa: E402
import tyro  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))  # its sibling modules, as a script
from sb3_evaluation import SB3Policy, check_int, comparison_table  # noqa: E402

MODES = ("train", "evaluate", "both", "compare")
HUGE_TIMESTEPS = 10**12  # learn()'s step budget when only the wall clock stops it


@dataclass
class Args:
    """Train Stable-Baselines3 SAC (default MlpPolicy, buffer 300,000) through SuperSuit on
    multi_scenario with a 3-scan history for a wall-clock budget, evaluate it with our evaluator on
    sensor_malfunction, and compare it with our baseline SAC in a Markdown table."""

    mode: Literal["train", "evaluate", "both", "compare"] = "both"
    """`train`: train and save; `evaluate`: evaluate --model (and with --evaluate-snapshots every
    snapshot beside it), then compare; `both`: train, evaluate, compare; `compare`: only write the
    table from existing summaries."""
    out: Path = Path("runs/sb3_sac")
    """Folder for model.zip, snapshot_<M>min.zip, train.json, tb/, eval_*/ and comparison.md."""
    overwrite: bool = False
    """Allow training into an --out that already holds a trained model (its files are replaced;
    old snapshots are deleted)."""

    # -------------------------------------------------------------------- training
    minutes: float = 62.0
    """Wall-clock training budget in minutes (of model.learn), > 0; our baseline trained 62."""
    snapshot_minutes: float = 10.0
    """Save snapshot_<M>min.zip every this many minutes of training (fractions allowed); 0: none."""
    max_env_steps: int | None = None
    """Also stop after this many env steps (one step of all robots); None: the wall clock only.
    A step budget makes a run reproducible (tests)."""
    seed: int = 0
    """Seed of the env (through the inner vector env's reset), the weights, the replay sampling
    and the warm-up actions."""
    torch_threads: int = 1
    """torch CPU threads for training and evaluation (our baseline: 1)."""
    scenario: str = "multi_scenario"
    """Training scenario (see `uncertain_crowd.list_scenarios()`)."""
    n_robots: int | None = None
    """Robots in the training env (None: the scenario's, 10 for multi_scenario)."""
    max_cycles: int | None = None
    """Time limit of a training episode in control steps (None: the scenario's)."""
    env_options: dict[str, str] = field(default_factory=dict)
    """Extra training env/scenario options as KEY VALUE pairs (values parsed as JSON when
    possible), e.g. n_beams 12."""
    history: int = 3
    """Scans in the ScanHistory wrapper (our baseline: 3)."""
    buffer_size: int = 300_000
    """Replay buffer capacity in transitions (ours: 300,000; SB3's default 1,000,000)."""
    learning_starts: int | None = None
    """Transitions with random actions before the first update (None: SB3's default, 100)."""
    progress: bool = True
    """Show progress bars (training: wall clock; evaluation: repeats)."""

    # -------------------------------------------------------------------- evaluation
    model: Path | None = None
    """Model to evaluate (default: <out>/model.zip)."""
    evaluate_snapshots: bool = False
    """Also evaluate every snapshot_<M>min.zip beside --model."""
    eval_scenario: str = "sensor_malfunction"
    """Evaluation scenario (our baseline's: sensor_malfunction)."""
    repeats: int = 50
    """Evaluation repeats; repeat k uses seed --eval-seed + k (our baseline: 50)."""
    eval_seed: int = 0
    """Seed of the first evaluation repeat (our baseline: 0)."""
    eval_n_robots: int | None = None
    """Robots in the evaluation env (None: the scenario's, 20 for sensor_malfunction)."""
    eval_max_cycles: int | None = None
    """Time limit of an evaluation episode (None: the scenario's)."""
    eval_env_options: dict[str, str] = field(default_factory=dict)
    """Extra evaluation env/scenario options as KEY VALUE pairs (the LiDAR must be the
    training env's)."""
    workers: int = 1
    """Processes running evaluation repeats (the numbers do not depend on it)."""
    save_poses: bool = True
    """Write the evaluator's per-step poses (poses/seed_<seed>.npz)."""

    # -------------------------------------------------------------------- comparison
    baseline_run: Path = Path("results/sac/baseline")
    """Our baseline's run folder: config.json, metrics.csv and eval_<eval-scenario>/summary.json."""


# ------------------------------------------------------------------------------ inputs
def _check_positive_real(name: str, value: Any, allow_zero: bool = False) -> float:
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating)) \
        and math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}")
    return float(value)


def check_args(args: Args) -> None:
    """A ValueError naming the option, the bad value and the valid range, before any work."""
    if args.mode not in MODES:
        raise ValueError(f"unknown --mode {args.mode!r}; valid modes: {list(MODES)}")
    _check_positive_real("--minutes", args.minutes)
    _check_positive_real("--snapshot-minutes", args.snapshot_minutes, allow_zero=True)
    if args.max_env_steps is not None:
        check_int("--max-env-steps", args.max_env_steps, 1)
    check_int("--torch-threads", args.torch_threads, 1)
    check_int("--history", args.history, 1)
    check_int("--buffer-size", args.buffer_size, 1)
    if args.learning_starts is not None:
        check_int("--learning-starts", args.learning_starts, 0)
    check_int("--repeats", args.repeats, 1)
    check_int("--workers", args.workers, 1)


# ------------------------------------------------------------------------------ training
def make_vec_env(scenario: str, n_robots: int | None, max_cycles: int | None,
                 env_options: dict[str, Any], history: int) -> tuple[Any, Any]:
    """The SB3 vector env (``VecMonitor`` over SuperSuit's chain) and the inner ``ConcatVecEnv``
    whose ``reset(seed=)`` seeds it (see the module docstring)."""
    import supersuit as ss
    from stable_baselines3.common.vec_env import VecMonitor

    import uncertain_crowd
    from trainers.common.env_spec import parse_env_options
    from uncertain_crowd.wrappers import ScanHistory

    env = uncertain_crowd.parallel_env(scenario=scenario, n_robots=n_robots,
                                       max_cycles=max_cycles, **parse_env_options(env_options))
    env = ss.black_death_v3(ScanHistory(env, T=history))
    vec = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 1, num_cpus=0,
                                base_class="stable_baselines3")
    with warnings.catch_warnings():  # the env has render_mode None: SB3 says so, harmlessly
        warnings.filterwarnings("ignore", "The `render_mode` attribute is not defined")
        return VecMonitor(vec), vec.venv


def snapshot_minutes_of(path: Path) -> float | None:
    """The minutes in a ``snapshot_<M>min.zip`` name, or None for another name."""
    m = re.fullmatch(r"snapshot_([0-9.e+-]+)min\.zip", path.name)
    return float(m.group(1)) if m else None


def _versions() -> dict[str, str]:
    import gymnasium
    import pettingzoo
    import stable_baselines3
    import supersuit
    import torch  # noqa: F401  (loaded, so library_versions lists it)

    from policies.atomic_io import library_versions

    return {**library_versions(), "stable_baselines3": stable_baselines3.__version__,
            "supersuit": getattr(supersuit, "__version__", "unknown"),
            "pettingzoo": pettingzoo.__version__, "gymnasium": gymnasium.__version__}


def _hyperparameters(model: Any) -> dict[str, Any]:
    """SB3's hyperparameters as the model uses them."""
    return {"policy": "MlpPolicy", "net_arch": model.policy.net_arch,
            "learning_rate": model.learning_rate, "buffer_size": model.buffer_size,
            "learning_starts": model.learning_starts, "batch_size": model.batch_size,
            "tau": model.tau, "gamma": model.gamma,
            "train_freq": [model.train_freq.frequency, model.train_freq.unit.value],
            "gradient_steps": model.gradient_steps, "ent_coef": str(model.ent_coef),
            "target_entropy": float(model.target_entropy),
            "optimize_memory_usage": model.optimize_memory_usage, "device": str(model.device)}


def _train_record(args: Args, model: Any, callback: Any, n_robots: int, wall_s: float,
                  setup_s: float) -> dict[str, Any]:
    """What train.json holds: the config, SB3's hyperparameters, versions and the counts."""
    import torch

    transitions = int(model.num_timesteps)
    robot_episodes = sum(callback.outcomes.values())
    record = {
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(args).items()},
        "sb3": _hyperparameters(model),
        "observation_dim": int(model.observation_space.shape[0]),
        "n_robots": n_robots,
        "versions": _versions(),
        "torch_threads": torch.get_num_threads(),
        "wall_s": wall_s,
        "setup_s": setup_s,
        "stopped_by": callback.stopped_by,
        "env_steps": callback.env_steps,
        "transitions": transitions,
        "updates": int(model._n_updates),
        "episodes": callback.episodes,
        "robot_episodes": robot_episodes,
        "training_outcomes": dict(callback.outcomes),
        "training_success_rate": (callback.outcomes["success"] / robot_episodes
                                  if robot_episodes else None),
        "black_death_fraction": 1.0 - callback.live_rows / max(1, transitions),
        "env_steps_per_s": callback.env_steps / max(wall_s, 1e-9),
        "updates_per_s": int(model._n_updates) / max(wall_s, 1e-9),
        "snapshots": callback.snapshots,
        "model": "model.zip",
    }
    return record


def train(args: Args) -> dict[str, Any]:
    """Train SB3 SAC for the budget; write model.zip, the snapshots, train.json and tb/ to
    ``args.out``; return what train.json holds."""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.utils import set_random_seed

    check_args(args)
    out = Path(args.out)
    if (out / "model.zip").exists() or (out / "train.json").exists():
        if not args.overwrite:
            raise FileExistsError(f"{out} already holds a trained model (model.zip / train.json); "
                                  f"choose another --out or pass --overwrite")
        for old in out.glob("snapshot_*min.zip"):
            old.unlink()
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(args.torch_threads)
    setup_start = time.perf_counter()
    venv, inner = make_vec_env(args.scenario, args.n_robots, args.max_cycles, args.env_options,
                               args.history)
    try:
        # SB3 draws initial weights, replay indices and actions from python's, numpy's and
        # torch's global generators: no way around globals here (SAC(seed=) crashes, see above)
        set_random_seed(args.seed)
        kwargs: dict[str, Any] = {"buffer_size": args.buffer_size}
        if args.learning_starts is not None:
            kwargs["learning_starts"] = args.learning_starts
        model = SAC("MlpPolicy", venv, device="cpu", verbose=0,
                    tensorboard_log=str(out / "tb"), **kwargs)
        model.action_space.seed(args.seed)
        inner.reset(seed=args.seed)  # learn()'s own reset() then continues the seeded stream
        from sb3_budget import WallClockBudget

        callback = WallClockBudget(args.minutes, args.snapshot_minutes, args.max_env_steps, out,
                                   args.progress)
        n_robots = venv.num_envs
        total = HUGE_TIMESTEPS if args.max_env_steps is None else args.max_env_steps * n_robots
        model.learn(total_timesteps=total, callback=callback, log_interval=4,
                    tb_log_name="SAC", progress_bar=False)
        wall_s = callback.elapsed
        model.save(out / "model.zip")
    finally:
        venv.close()
    record = _train_record(args, model, callback, n_robots, wall_s,
                           time.perf_counter() - setup_start - wall_s)
    (out / "train.json").write_text(json.dumps(record, indent=2, default=str) + "\n")
    print(f"SB3 SAC: {record['env_steps']} env steps, {record['updates']} updates, "
          f"{record['episodes']} episodes in {wall_s / 60:.1f} min "
          f"({record['env_steps_per_s']:.1f} env steps/s, {record['updates_per_s']:.1f} "
          f"updates/s); stopped by {record['stopped_by']}. Model: {(out / 'model.zip').resolve()}")
    return record


# ------------------------------------------------------------------------------ evaluation
def evaluate_model(args: Args, model_path: Path, out: Path) -> dict[str, Any]:
    """Our evaluator on ``model_path`` (see :func:`trainers.evaluation.evaluate.evaluate`); writes
    its files to ``out`` (summary.json gains ``policy_file``: the model) and returns the
    summary."""
    import torch

    from trainers.common.env_spec import EnvSpec
    from trainers.evaluation.evaluate import EvaluateArgs, evaluate

    torch.set_num_threads(args.torch_threads)
    policy = SB3Policy.load(model_path, args.history)
    env = EnvSpec(args.eval_scenario, args.eval_n_robots, args.eval_max_cycles,
                  dict(args.eval_env_options))
    eval_args = EvaluateArgs(policy="sb3-sac", env=env, repeats=args.repeats,
                             seed=args.eval_seed, out=out, save_poses=args.save_poses,
                             workers=args.workers, torch_threads=args.torch_threads,
                             progress=args.progress)
    result = evaluate(eval_args, policy=policy)
    summary = {**result.summary, "policy_file": str(model_path)}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    rates = summary["rates"]
    print(f"{model_path}: " + ", ".join(
        f"{o} {rates[o]['rate']:.1%} [{rates[o]['ci95'][0]:.1%}, {rates[o]['ci95'][1]:.1%}]"
        for o in ("success", "collision", "stuck")) + f" over {summary['robot_episodes']} "
        f"robot-episodes -> {out}")
    return summary


def models_to_evaluate(args: Args) -> list[tuple[Path, Path]]:
    """(model file, evaluation folder) pairs: --model, and with --evaluate-snapshots the
    snapshots beside it in order of minutes."""
    model = Path(args.model) if args.model is not None else Path(args.out) / "model.zip"
    if not model.is_file():
        raise FileNotFoundError(f"no SB3 model file at {model}; train one with --mode train "
                                f"(writes <out>/model.zip) or pass --model PATH")
    out = Path(args.out)
    pairs = [(model, out / f"eval_{args.eval_scenario}")]
    if args.evaluate_snapshots:
        snaps = sorted((p for p in model.parent.glob("snapshot_*min.zip")
                        if snapshot_minutes_of(p) is not None), key=snapshot_minutes_of)
        pairs += [(p, out / f"eval_{args.eval_scenario}_{p.stem}") for p in snaps]
    return pairs


# ------------------------------------------------------------------------------ comparison
def compare(args: Args) -> str:
    """Write ``<out>/comparison.md`` from the summaries there and our baseline's; return it."""
    out = Path(args.out)
    base = Path(args.baseline_run)
    snapshot_summaries = sorted(
        out.glob(f"eval_{args.eval_scenario}_snapshot_*min/summary.json"),
        key=lambda p: float(p.parent.name.rsplit("_snapshot_", 1)[1][:-3]))
    table = comparison_table(base / f"eval_{args.eval_scenario}" / "summary.json",
                             out / f"eval_{args.eval_scenario}" / "summary.json", base,
                             out / "train.json", snapshot_summaries)
    (out / "comparison.md").write_text(table)
    print(table)
    return table


# ------------------------------------------------------------------------------ main
def run(args: Args) -> None:
    """Do what ``args.mode`` says (see :class:`Args`)."""
    check_args(args)
    if args.mode in ("train", "both"):
        train(args)
    if args.mode in ("evaluate", "both"):
        for model, out in models_to_evaluate(args):
            evaluate_model(args, model, out)
    if args.mode == "compare":
        compare(args)
    elif args.mode in ("evaluate", "both"):
        baseline = Path(args.baseline_run) / f"eval_{args.eval_scenario}" / "summary.json"
        if baseline.is_file():
            compare(args)
        else:
            print(f"No comparison: our baseline has no evaluation at {baseline}.")


def main(argv: list[str] | None = None) -> None:
    """Entry point: ``python benchmarks/sb3_sac.py --help``."""
    run(tyro.cli(Args, args=argv, description=Args.__doc__))


if __name__ == "__main__":
    main()
