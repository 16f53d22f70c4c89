"""Evaluate a policy: seeded repeats of a scenario under sensor wrappers, outcome rates per
robot-episode with 95 % Wilson intervals, the time to goal, and per-step poses for plotting.

Protocol (``uncertain-crowd evaluate``, see :class:`EvaluateArgs`):

- **Policy.** ``orca`` / ``social_force`` (navground, privileged state: the sensor wrappers do
  not affect them, see :mod:`policies.classical`), ``goal_seeker``, or a SAC policy file
  (``policy.pt`` from ``uncertain-crowd train``, or its run folder), acting deterministically
  (``squash(mean)``), or with ``stochastic`` sampling its squashed Gaussian (the spread the
  uncertainty mapping of eq. 6 sets) from a torch generator seeded with the repeat's seed. An
  uncertainty-aware policy runs in the mode given (``over_confident``, ``balanced``,
  ``over_conservative``; default: the file's, ``balanced``).
- **Env.** the :class:`~trainers.common.env_spec.EnvSpec` (scenario, robots, time limit, options),
  then ``LidarNoise(std, dropout)`` when either is non-zero, then
  ``SensorMalfunction(effective_fov_deg, kind=malfunction)`` when given (beams outside the
  effective FOV read 0.1 m, paper section V-D, or ``malfunction_fill_m``; or, by
  ``malfunction``, noise, lost returns or their reading at reset): noise first, so a blind
  beam reads exactly what its kind says.
- **Repeats.** Repeat ``k`` resets the env and the policy with seed ``seed + k``; a repeat
  depends on its seed and the config only, so ``workers`` > 1 (a process pool over repeats, each
  worker with its own env and policy) gives the same numbers as one process. ``batch`` B > 1:
  repeats ``0 .. B-1``, then the next B, in lockstep (:func:`~.episodes.run_episodes`; see
  :attr:`EvaluateArgs.batch`), the same numbers for the same B whatever ``workers``.
- **Outcomes** per robot-episode (``outcome_name(infos[robot]["outcome_code"])``): success
  (arrived without collision within the time limit), collision, stuck (time limit). Rates over
  all robot-episodes of all repeats with 95 % Wilson score intervals
  (:func:`trainers.common.stats.wilson_interval`). The
  interval treats robot-episodes as independent trials; robots of one repeat share a world, so
  it is narrower than the spread over repeats would give.
- **Time to goal**: seconds from the reset to the step of arrival, over the successful
  robot-episodes (mean, standard deviation, median).

Output folder:

- ``summary.json``: the config, counts, rates with intervals, time to goal, versions;
  ``seed_range`` ``{"first", "last"}``, the seeds of the first and last repeats
  (:func:`seed_range` also reads the ``seeds`` pair of older summaries).
- ``robot_episodes.csv``: one row per robot-episode (repeat, seed, agent, outcome, steps,
  time_s, total_reward).
- ``outcome_rates.png``: the three rates with their Wilson intervals.
- ``poses/seed_<seed>.npz`` (with ``save_poses``): ``poses`` (T+1, N, 3) x, y, heading after the
  reset and after every step (an ended robot keeps its last pose), ``active`` (T+1, N) whether
  each robot is still in its episode, ``dynamic_positions`` (T+1, M, 2), ``goals`` (N, 2).
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import sys
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, cast

import numpy as np
import tyro

from policies.atomic_io import atomic_open, library_versions, write_text_atomic
from policies.base import Policy
from trainers.backends.task_graph import BackendArgs, check_backend
from trainers.common.env_spec import EnvSpec, make_env
from trainers.common.policy_loading import check_policy_fits, make_policy
from trainers.evaluation.episodes import EpisodeResult, RobotOutcome, run_episode, run_episodes
from trainers.evaluation.summary import (
    MALFUNCTION_FILL_M,
    OUTCOMES,
    plot_outcome_rates,
    seed_range,
    summarise,
)

if TYPE_CHECKING:
    from policies.learned import LearnedPolicy

MAX_EFFECTIVE_FOV_DEG = 180.0
ROW_FIELDS = ("repeat", "seed", "agent", "outcome", "steps", "time_s", "total_reward")


@dataclass
class EvaluateArgs(BackendArgs):
    """Evaluate a policy: N seeded repeats of a scenario under sensor wrappers; outcome rates
    per robot-episode (success, collision, stuck) with 95 % Wilson intervals, mean time to goal
    of the successful ones, per-step poses. Writes summary.json, robot_episodes.csv,
    outcome_rates.png and poses/seed_<seed>.npz to --out (see `trainers.evaluation.evaluate`)."""

    policy: str = "orca"
    """`orca`, `social_force` (navground, privileged state: the sensor wrappers do not affect
    them), `goal_seeker`, or a SAC policy file from `uncertain-crowd train` (best_policy.pt,
    the best in-training actor, or policy.pt, the last); a run folder means its policy.pt."""
    mode: str | None = None
    """Mode of an uncertainty-aware policy file: `over_confident`, `balanced` or
    `over_conservative` (None: the file's, balanced)."""
    stochastic: bool = False
    """Sample a policy file's actions from its squashed Gaussian (seeded by the repeat's seed)
    instead of acting with squash(mean)."""
    ensemble: tuple[Path, ...] = ()
    """Predictor checkpoints (predictor.pt from `uncertain-crowd train-predictor`) whose
    disagreement with an uncertainty-aware policy's own predictor is added to its sigma before
    eq. 6 (the epistemic option, policies.ensemble); empty: the paper's sigma alone."""
    epistemic_weight: float = 1.0
    """Weight of the ensemble's disagreement (the std of the members' predicted scans)."""
    env: Annotated[EnvSpec, tyro.conf.OmitArgPrefixes] = field(default_factory=EnvSpec)
    """The scenario, robots, time limit and options."""
    repeats: int = 10
    """Number of repeats (episodes); repeat k uses seed `seed + k`."""
    seed: int = 0
    """Seed of the first repeat."""
    effective_fov_deg: float | None = None
    """Effective LiDAR field of view in (0, 180] degrees (SensorMalfunction: beams outside it
    read 0.1 m, paper V-D); None: the full field of view."""
    malfunction_fill_m: float | None = None
    """What a beam outside the effective field of view reads, in metres, in [0, max_range]
    (None: 0.1 m, the paper's value); only with --effective-fov-deg."""
    malfunction: Literal["fill", "noise", "dropout", "stuck"] = "fill"
    """What the beams outside the effective field of view read (SensorMalfunction's kind; only
    with --effective-fov-deg): `fill`, --malfunction-fill-m metres (the paper's); `noise`, the
    true range plus Gaussian noise of 0.5 m; `dropout`, max_range (a lost return) with
    probability 0.5 each step, else the true range; `stuck`, their reading at reset."""
    lidar_noise_std: float = 0.0
    """Gaussian range noise (m) on every beam with a return (LidarNoise, applied before
    SensorMalfunction); 0: none."""
    lidar_dropout: float = 0.0
    """Probability that a beam is dropped and reads max_range (LidarNoise); 0: none."""
    out: Path | None = None
    """Output folder (default:
    runs/eval/<scenario>-<policy>[-<mode>][-fov<F>]-seed<seed>-<time>)."""
    save_poses: bool = True
    """Write the per-step poses of every repeat (poses/seed_<seed>.npz)."""
    workers: int = 1
    """Processes running repeats at once, each with its own env and policy; with --backend ray,
    the Ray tasks the repeats are split into (the numbers depend on neither)."""
    torch_threads: int = 1
    """torch CPU threads per process (per Ray task: its CPUs) for a learned policy."""
    batch: int = 1
    """Repeats stepped in lockstep in one process (repeats 0 .. batch-1, then the next batch),
    with one pass of a learned policy's networks over all their robots per step; deterministic
    learned policies only (the others run one repeat at a time). Faster; the same numbers for
    the same batch (and any workers), the same distribution as 1, not its numbers (a matrix
    product's last bits depend on its row count, and closed-loop episodes part from there)."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where a learned policy's networks run (auto: CUDA when torch sees a GPU, else the CPU);
    the env always runs on the CPU."""
    progress: bool = True
    """Show a progress bar."""


@dataclass
class RepeatResult:
    """One repeat: its seed, how each robot's episode ended, and the per-step logs."""

    repeat: int
    seed: int
    robots: list[RobotOutcome]
    goals: np.ndarray              # (N, 2)
    poses: np.ndarray              # (T+1, N, 3) x, y, heading
    active: np.ndarray             # (T+1, N) bool
    dynamic_positions: np.ndarray  # (T+1, M, 2)


@dataclass
class Evaluation:
    """What :func:`evaluate` measured: ``summary`` (as in summary.json), ``rows`` (as in
    robot_episodes.csv), the repeats with their pose logs, and the output folder."""

    summary: dict[str, Any]
    rows: list[dict[str, Any]]
    repeats: list[RepeatResult]
    out: Path


# ------------------------------------------------------------------------------ inputs
def check_effective_fov(effective_fov_deg: float | None) -> float | None:
    """``effective_fov_deg`` as a float in (0, 180] degrees (None stays None); a ValueError
    naming the value otherwise."""
    if effective_fov_deg is None:
        return None
    value = effective_fov_deg
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or not 0.0 < value <= MAX_EFFECTIVE_FOV_DEG:
        raise ValueError(f"effective_fov_deg must be in (0, {MAX_EFFECTIVE_FOV_DEG:g}] degrees, "
                         f"got {effective_fov_deg!r}")
    return float(value)


def check_malfunction(args: EvaluateArgs) -> str | None:
    """The malfunction kind of ``args`` (None without ``effective_fov_deg``); a ValueError for
    an unknown kind, a kind other than ``fill`` without an effective field of view, or a fill
    value with another kind."""
    from uncertain_crowd.validation import check_choice
    from uncertain_crowd.wrappers import MALFUNCTION_KINDS

    kind = check_choice("malfunction", args.malfunction, MALFUNCTION_KINDS)
    if args.effective_fov_deg is None:
        if kind != "fill":
            raise ValueError(f"malfunction={kind!r} only applies with effective_fov_deg (the "
                             "blind beams of SensorMalfunction); give --effective-fov-deg too")
        return None
    if kind != "fill" and args.malfunction_fill_m is not None:
        raise ValueError(f"malfunction_fill_m={args.malfunction_fill_m!r} is what blind beams "
                         f"read under malfunction 'fill', not {kind!r}")
    return kind


def malfunction_fill(args: EvaluateArgs) -> float | None:
    """What a blind beam reads under ``args`` (None without ``effective_fov_deg``); a
    ValueError when ``malfunction_fill_m`` is given without an effective field of view (the
    range itself is checked by :class:`~uncertain_crowd.wrappers.SensorMalfunction`)."""
    if args.effective_fov_deg is None:
        if args.malfunction_fill_m is not None:
            raise ValueError(f"malfunction_fill_m={args.malfunction_fill_m!r} only applies with "
                             "effective_fov_deg (the blind beams of SensorMalfunction); give "
                             "both or neither")
        return None
    return MALFUNCTION_FILL_M if args.malfunction_fill_m is None else args.malfunction_fill_m


def make_eval_env(args: EvaluateArgs) -> Any:
    """The env of ``args`` with its sensor wrappers: ``LidarNoise`` (when the std or the dropout
    is non-zero), then ``SensorMalfunction`` (when ``effective_fov_deg`` is given)."""
    from uncertain_crowd.wrappers import LidarNoise, SensorMalfunction

    fov = check_effective_fov(args.effective_fov_deg)
    fill = malfunction_fill(args)
    kind = check_malfunction(args)
    env = make_env(args.env)
    if args.lidar_noise_std != 0 or args.lidar_dropout != 0:
        env = LidarNoise(env, std=args.lidar_noise_std, dropout=args.lidar_dropout)
    if fov is not None:
        assert fill is not None and kind is not None  # both set with effective_fov_deg
        try:
            env = SensorMalfunction(env, fov, fill_value=fill, kind=kind)
        except ValueError as e:  # the FOV is checked above: this is the fill value
            raise ValueError(f"malfunction_fill_m: {e}") from e
    return env


# ------------------------------------------------------------------------------ repeats
@contextlib.contextmanager
def _torch_threads(n: int | None) -> Iterator[None]:
    """torch's CPU threads set to ``n`` inside the block (when torch is loaded), restored after."""
    torch = sys.modules.get("torch")
    if n is None or torch is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


class _Runner:
    """An env and a policy built from the args; runs repeat ``k``."""

    def __init__(self, args: EvaluateArgs, policy: Policy | None = None):
        self.args = args
        self.env = make_eval_env(args)
        if policy is None:
            self.policy, self.info = make_policy(args.policy, args.mode, args.stochastic,
                                                 args.device, args.ensemble,
                                                 args.epistemic_weight)
        else:
            self.policy = policy
            self.info = {"kind": type(policy).__name__, "mode": None, "file": None}
        check_policy_fits(self.policy, self.env, args.policy)
        self.envs = [self.env]
        #: repeats run in lockstep (a deterministic learned policy: one with ``act_many``)
        self.batch = args.batch if (hasattr(self.policy, "act_many")
                                    and getattr(self.policy, "deterministic", False)) else 1

    def run(self, k: int) -> RepeatResult:
        seed = self.args.seed + k
        generator = getattr(self.policy, "generator", None)
        if generator is not None:
            generator.manual_seed(seed)
        return self._result(k, self.env, run_episode(self.env, self.policy, seed,
                                                     record_poses=True))

    def run_chunk(self, ks: list[int]) -> list[RepeatResult]:
        """Repeats ``ks``, in lockstep when :attr:`batch` > 1 (``len(ks)`` at most it)."""
        if self.batch == 1 or len(ks) == 1:
            return [self.run(k) for k in ks]
        while len(self.envs) < len(ks):
            self.envs.append(make_eval_env(self.args))
        envs = self.envs[:len(ks)]
        done = run_episodes(envs, self.policy, [self.args.seed + k for k in ks],
                            record_poses=True)
        return [self._result(k, env, r) for k, env, r in zip(ks, envs, done)]

    @staticmethod
    def _result(k: int, env: Any, result: EpisodeResult) -> RepeatResult:
        goals = env.unwrapped.world_state().goals
        return RepeatResult(k, result.seed, result.robots, np.array(goals),
                            np.stack(result.poses), np.stack(result.active),
                            np.stack(result.dynamic_positions))

    def close(self) -> None:
        for env in self.envs:
            env.close()


_WORKER: dict[str, _Runner] = {}


def _worker_init(args: EvaluateArgs, policy: Policy | None) -> None:
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(args.torch_threads)
    _WORKER["runner"] = _Runner(args, policy)


def _worker_run(ks: list[int]) -> list[RepeatResult]:
    return _WORKER["runner"].run_chunk(ks)


# ------------------------------------------------------------------------------ summary
def default_out(args: EvaluateArgs, info: dict[str, Any]) -> Path:
    """``runs/eval/<scenario>-<policy>[-<mode>][-fov<F>]-seed<seed>-<time>``."""
    label = info["kind"] + (f"-{info['mode']}" if info.get("mode") else "")
    fov = f"-fov{args.effective_fov_deg:g}" if args.effective_fov_deg is not None else ""
    if args.malfunction_fill_m is not None:
        fov += f"-fill{args.malfunction_fill_m:g}"
    if args.malfunction != "fill":
        fov += f"-{args.malfunction}"
    if args.ensemble:
        fov += f"-ensemble{len(args.ensemble)}"
    return Path("runs/eval") / (f"{args.env.scenario}-{label}{fov}-seed{args.seed}-"
                                f"{time.strftime('%Y%m%d-%H%M%S')}")


def _write(out: Path, summary: dict[str, Any], rows: list[dict[str, Any]],
           repeats: list[RepeatResult], save_poses: bool) -> None:
    """Every file atomically, ``summary.json`` last: a folder with a summary is complete (the
    study skips such a cell), whoever was killed while writing it."""
    out.mkdir(parents=True, exist_ok=True)
    with atomic_open(out / "robot_episodes.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(ROW_FIELDS))
        writer.writeheader()
        writer.writerows(rows)
    with atomic_open(out / "outcome_rates.png", "wb") as f:
        plot_outcome_rates(summary, f)
    if save_poses:
        (out / "poses").mkdir(exist_ok=True)
        for r in repeats:
            with atomic_open(out / "poses" / f"seed_{r.seed}.npz", "wb") as f:
                np.savez_compressed(f, poses=r.poses, active=r.active,
                                    dynamic_positions=r.dynamic_positions, goals=r.goals)
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2, default=str) + "\n")


# ------------------------------------------------------------------------------ evaluate
def _run_chunk(args: EvaluateArgs, policy: Policy | None, ks: list[int]) -> list[RepeatResult]:
    """Repeats ``ks`` (a task of the Ray backend)."""
    _worker_init(args, policy)
    runner = _WORKER["runner"]
    return [r for b in in_batches(ks, runner.batch) for r in runner.run_chunk(b)]


def in_batches(ks: list[int], batch: int) -> list[list[int]]:
    """``ks`` in consecutive lockstep batches of ``batch`` (the last may be shorter)."""
    return [ks[i:i + batch] for i in range(0, len(ks), batch)]


def whole_batches(repeats: int, batch: int, parts: int) -> list[list[int]]:
    """Repeats ``0 .. repeats-1`` in at most ``parts`` runs of whole lockstep batches: a repeat
    shares its batch with the same repeats in any split (the Ray tasks' chunks)."""
    batches = in_batches(list(range(repeats)), batch)
    return [[k for i in part.tolist() for k in batches[i]]
            for part in np.array_split(np.arange(len(batches)), min(parts, len(batches)))]


def _run_repeats(args: EvaluateArgs, runner: _Runner, policy: Policy | None
                 ) -> list[RepeatResult]:
    """Every repeat, in order: inline, on a local process pool (``workers`` > 1), or as
    ``workers`` Ray tasks of consecutive repeats (``backend`` ray)."""
    from tqdm import tqdm

    learned = hasattr(runner.policy, "actor")
    n_workers = min(args.workers, args.repeats)
    label = runner.info["kind"] + (f" ({runner.info['mode']})" if runner.info["mode"] else "")
    desc = f"evaluate {label} on {args.env.scenario}"
    if args.backend == "ray":
        from trainers.backends.ray_tasks import map_tasks

        chunks = whole_batches(args.repeats, runner.batch, n_workers)
        done = map_tasks(_run_chunk, [(args, policy, ks) for ks in chunks], args.ray_address,
                         args.device, n_workers, args.torch_threads, desc, args.progress)
        return [r for chunk in done for r in chunk]
    bar = tqdm(total=args.repeats, unit="repeat", desc=desc, disable=not args.progress)
    repeats: list[RepeatResult] = []
    batches = in_batches(list(range(args.repeats)), runner.batch)
    if n_workers == 1:
        with _torch_threads(args.torch_threads if learned else None):
            for ks in batches:
                repeats += runner.run_chunk(ks)
                bar.update(len(ks))
    else:
        import multiprocessing as mp

        # workers forked from forkserver's clean process, never from this one: a fork copies
        # the locks that this process's other threads (torch's, Ray's, TensorBoard's) hold, and
        # a worker that waits on one never ends (nor does the pool's shutdown); spawn for a GPU
        # policy (a learned policy, one with an actor, is a LearnedPolicy)
        on_gpu = learned and next(cast("LearnedPolicy", runner.policy).actor.parameters()).is_cuda
        server = "forkserver" in mp.get_all_start_methods() and not on_gpu
        context = mp.get_context("forkserver" if server else "spawn")
        with context.Pool(n_workers, _worker_init, (args, policy)) as pool:
            for done in pool.imap_unordered(_worker_run, batches):
                repeats += done
                bar.update(len(done))
        repeats.sort(key=lambda r: r.repeat)
    bar.close()
    return repeats


def evaluate(args: EvaluateArgs, policy: Policy | None = None) -> Evaluation:
    """Run ``args.repeats`` seeded repeats and summarise them (see the module docstring).

    Args:
        args: what to evaluate and how (:class:`EvaluateArgs`).
        policy: a :class:`~policies.base.Policy` to use instead of the one ``args.policy`` names
            (which then only labels it); with ``workers`` > 1 each worker gets a copy.

    Returns:
        the :class:`Evaluation`; its files are written to ``args.out`` (default:
        :func:`default_out`).
    """
    for name in ("repeats", "workers", "torch_threads", "batch"):
        value = getattr(args, name)
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    check_backend(args)
    start = time.perf_counter()
    runner = _Runner(args, policy)  # validates everything before any work starts
    repeats = _run_repeats(args, runner, policy)
    runner.close()
    rows = [{"repeat": r.repeat, "seed": r.seed, **asdict(o)} for r in repeats for o in r.robots]
    base = runner.env.unwrapped
    summary = {
        "policy": args.policy, "policy_kind": runner.info["kind"], "mode": runner.info["mode"],
        "policy_file": runner.info["file"], "stochastic": args.stochastic,
        "ensemble": [str(p) for p in args.ensemble],
        "epistemic_weight": args.epistemic_weight if args.ensemble else None,
        "privileged": bool(runner.policy.privileged),
        "scenario": args.env.scenario, "n_robots": len(base.possible_agents), "dt": base.dt,
        "effective_fov_deg": check_effective_fov(args.effective_fov_deg),
        "malfunction": check_malfunction(args),
        "malfunction_fill_m": malfunction_fill(args) if args.malfunction == "fill" else None,
        "lidar_noise_std": args.lidar_noise_std, "lidar_dropout": args.lidar_dropout,
        "repeats": args.repeats,
        "seed_range": {"first": args.seed, "last": args.seed + args.repeats - 1},
        **summarise(rows),
        "config": json.loads(json.dumps(asdict(args), default=str)),
        "versions": library_versions(),
        "wall_s": time.perf_counter() - start,
    }
    out = Path(args.out) if args.out is not None else default_out(args, runner.info)
    _write(out, summary, rows, repeats, args.save_poses)
    return Evaluation(summary, rows, repeats, out)


def main(args: EvaluateArgs) -> Evaluation:
    """``uncertain-crowd evaluate``: evaluate and print the rates."""
    result = evaluate(args)
    s = result.summary
    if s["policy_file"]:
        from policies.learned import policy_info

        info = policy_info(s["policy_file"])
        actor = (f"the actor after episode {info['episode']}" if "episode" in info
                 else "an actor")
        which = ("the best in-training evaluation's" if Path(s["policy_file"]).name ==
                 "best_policy.pt" else "the last")
        print(f"Policy file: {s['policy_file']} ({s['policy_kind']}, {which}: {actor})")
    print(f"{s['robot_episodes']} robot-episodes ({s['repeats']} repeats x {s['n_robots']} "
          f"robots), 95 % Wilson intervals:")
    for name, r in s["rates"].items():
        print(f"  {name:9s} {r['rate']:6.1%}  [{r['ci95'][0]:.1%}, {r['ci95'][1]:.1%}]  "
              f"({r['count']})")
    t = s["time_to_goal_s"]
    if t["n"]:
        print(f"  time to goal {t['mean_s']:.2f} s (mean of {t['n']} successes)")
    print(f"Output folder: {result.out.resolve()}")
    return result


__all__ = ["OUTCOMES", "EvaluateArgs", "Evaluation", "RepeatResult", "check_effective_fov",
           "check_malfunction", "evaluate", "main", "make_eval_env", "malfunction_fill",
           "plot_outcome_rates", "seed_range", "summarise"]
