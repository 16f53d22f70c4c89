"""Reproduce the paper's section V: one command, one report (``uncertain-crowd reproduce``).

The chain: collect the predictor's data (``trainers.predictor.collect``), train the predictor
(``trainers.predictor.train``), train the baseline and the uncertainty-aware policy with it
(``trainers.sac.trainer``), evaluate (``trainers.evaluation.evaluate``); or, with ``--from DIR``,
only the evaluation of existing checkpoints. ``REPORT.md`` in the output folder holds every table
and figure, the commands that made them and, for each of the paper's four claims, a verdict
computed from the numbers.

Protocol (fixed before any run; the preset only sets the budget):

- **Sensor malfunction (paper V-D)**: ``sensor_malfunction`` with 20 robots (paper preset),
  effective FOV 180, 150, 120, 90 and 60 deg (out-of-FOV beams read 0.1 m), repeats seeds
  ``EVAL_SEED`` .. ``EVAL_SEED + repeats - 1`` (paper 50), for the uncertainty-aware policy
  (balanced), the baseline and ORCA. Rates per robot-episode with 95 % Wilson intervals.
  The sweep keeps no per-step poses (rates only; 50 repeats of 20 robots are 1.5-3 MB each).
- **Resilient behaviours (paper V-B)**: ``encounter`` (``lateral_jitter`` 0.1 m, so the seeds
  differ; the obstacle still hits a robot that stands still), ``narrow_corridor`` and
  ``uncertain_corridor`` (noisy row on the left), one robot, the uncertainty-aware policy in each
  of its three modes, deterministic actions, repeats (paper 20).
  ``encounter``: minimum centre distance robot - dynamic obstacle over the robot's episode,
  collision rate, time to goal. ``narrow_corridor``: success and stuck rates, time to goal, share
  of repeats in which the robot entered the corridor (x > 0). ``uncertain_corridor``: the robot's
  mean x while inside the corridor's length, signed so that > 0 is away from the noisy row, and
  the minimum clearance (centre distance minus robot radius) from the noisy and the plain pillars.
- **Claims** (paper V): see :func:`claims`; a claim whose numbers are missing (no successes to
  time, for instance) is "not measured".
"""

from __future__ import annotations

import dataclasses
import json
import shlex
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Annotated, Any, Literal

import tyro

from trainers.common.env_spec import EnvSpec
from trainers.common.presets import apply_preset, preset_hints
from trainers.evaluation.behaviours import (
    BEHAVIOURS,
    MODE_COLOURS,
    MODES,
    behaviour_metrics,
    encounter_metrics,
    evaluation_rates,
    layout_of,
    narrow_corridor_metrics,
    uncertain_corridor_metrics,
)
from trainers.evaluation.evaluate import EvaluateArgs, Evaluation, evaluate
from trainers.reproduce.protocol import (
    BEHAVIOUR_OPTIONS,
    BUDGETS,
    CLAIMS,
    EVAL_SEED,
    FOVS_DEG,
    PRESET_NAMES,
    SECTIONS,
    SWEEP_POLICIES,
    Budget,
    env_options,
)
from trainers.reproduce.report import claims, plot_sweep, plot_trajectories, write_report


@preset_hints(BUDGETS, "paper")
@dataclass
class ReproduceArgs:
    """Reproduce the paper's section V in one run: collect, train the predictor, train the
    baseline and the uncertainty-aware policy, evaluate the sensor-malfunction sweep (Fig. 9) and
    the three resilient behaviours (Fig. 6); or, with --from, only evaluate existing checkpoints.
    Writes REPORT.md (tables, figures, the commands, a verdict per claim) to --out (see
    `trainers.reproduce.runner` for the protocol)."""

    preset: Literal["quick", "paper"] = "quick"
    """Budget: `quick` (a short chain, few repeats) or `paper` (the paper's training schedule and
    repeats)."""
    from_dir: Annotated[Path | None, tyro.conf.arg(name="from")] = None
    """Evaluate the checkpoints in this folder instead of training: baseline/policy.pt and
    uncertainty/policy.pt, or run folders of `uncertain-crowd train` (baseline-*, uncertainty-*)."""
    out: Path | None = None
    """Output folder (default: results/reproduce-<preset>-<time>; with --from: that folder)."""
    tiny: bool = False
    """Smoke-test budget `tiny` (seconds: a few collection episodes of few robots, a few
    predictor steps, 2 training episodes per policy, 1 repeat per case, few beams)."""
    sweep_repeats: int | None = None
    """Repeats per FOV and policy in the sensor-malfunction sweep."""
    sweep_n_robots: int | None = None
    """Robots in the sensor-malfunction sweep."""
    behaviour_repeats: int | None = None
    """Repeats per mode in each resilient-behaviour scenario."""
    collect_episodes: int | None = None
    """Predictor data: collection episodes."""
    train_episodes: int | None = None
    """SAC training episodes per policy (None: the budget's)."""
    seed: int = 0
    """Seed of the collection, the predictor and both trainings."""
    workers: int = 1
    """Processes for collection and evaluation repeats."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where the predictor, both policies and the evaluated networks run (auto: CUDA when torch
    sees a GPU, else the CPU); the envs run on the CPU."""
    progress: bool = True
    """Show progress bars."""


def resolve_budget(args: ReproduceArgs) -> Budget:
    """The preset's budget (``tiny``: the smoke-test budget), with the explicit overrides."""
    if args.preset not in PRESET_NAMES:
        raise ValueError(f"unknown preset {args.preset!r}; valid presets: {list(PRESET_NAMES)}")
    over = {"sweep_repeats": args.sweep_repeats, "behaviour_repeats": args.behaviour_repeats,
            "sweep_n_robots": args.sweep_n_robots, "collect_episodes": args.collect_episodes,
            "train_episodes": args.train_episodes}
    for k, v in over.items():
        if v is not None and (isinstance(v, bool) or int(v) != v or v < 1):
            raise ValueError(f"{k} must be an integer >= 1, got {v!r}")
    train_episodes = over.pop("train_episodes")
    budget = Budget(**apply_preset(BUDGETS, "tiny" if args.tiny else args.preset, "paper",
                                   **over))
    if train_episodes is not None:
        budget = replace(budget, train={**budget.train, "episodes": train_episodes})
    return budget


def _words(value: Any) -> list[str]:
    """A value as the words of the command line: a dict as KEY VALUE pairs (the value as JSON
    where the env-option parser reads it back as JSON), a sequence word by word."""
    if isinstance(value, dict):
        return [w for k, v in value.items()
                for w in (str(k), v if isinstance(v, str) else json.dumps(v))]
    if isinstance(value, (tuple, list)):
        return [str(x) for x in value]
    return [str(value)]


def _command_parts(args: Any, defaults: Any = None) -> list[str]:
    """The flags of ``args`` that differ from the defaults (``defaults``: the default instance
    of a nested dataclass, whose values can differ from its own class's)."""
    parts = []
    for f in dataclasses.fields(args):
        value = getattr(args, f.name)
        if defaults is not None:
            default = getattr(defaults, f.name)
        elif f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = dataclasses.MISSING
        if dataclasses.is_dataclass(value):  # nested options (tyro.conf.OmitArgPrefixes)
            parts += _command_parts(value, default)
            continue
        if value == default or value is None or value == {}:
            continue
        flag = "--" + f.name.replace("_", "-")
        if isinstance(value, bool):
            parts.append(flag if value else "--no-" + f.name.replace("_", "-"))
        else:
            parts += [flag] + [shlex.quote(w) for w in _words(value)]
    return parts


def command(name: str, args: Any) -> str:
    """The ``uncertain-crowd`` command line equivalent to the dataclass ``args``."""
    return " ".join(["uncertain-crowd", name] + _command_parts(args))


# ------------------------------------------------------------------------------ the chain
def train_chain(args: ReproduceArgs, budget: Budget, out: Path,
                commands: list[str]) -> dict[str, Path]:
    """Collect, train the predictor, train both policies; returns the two policy files."""
    from trainers.predictor.collect import CollectArgs, collect
    from trainers.predictor.config import TrainPredictorArgs
    from trainers.predictor.train import train_predictor
    from trainers.sac.config import TrainArgs, TrainConfig
    from trainers.sac.trainer import train

    c = CollectArgs(out=out / "data", env=EnvSpec(
        budget.collect_scenario, budget.collect_n_robots, budget.collect_max_cycles,
        env_options(budget, budget.collect_env_options)), episodes=budget.collect_episodes,
        seed=args.seed, episodes_per_shard=min(50, budget.collect_episodes),
        workers=args.workers, progress=args.progress)
    commands.append(command("collect", c))
    collect(c)
    p = TrainPredictorArgs(data=out / "data", out=out / "predictor", preset=args.preset,
                           seed=args.seed, progress=args.progress, device=args.device,
                           **budget.predictor)
    commands.append(command("train-predictor", p))
    predictor = train_predictor(p)
    files = {}
    for policy in ("baseline", "uncertainty"):
        opts = {**budget.train, "env_options": env_options(budget,
                                                           budget.train.get("env_options"))}
        t = TrainArgs(TrainConfig(policy=policy, preset=args.preset,
                                  predictor=str(predictor) if policy == "uncertainty" else None,
                                  seed=args.seed, device=args.device, **opts),
                      out=out, run_name=policy, progress=args.progress)
        commands.append(command("train", t))
        result = train(t.config, out / policy, progress=args.progress)
        files[policy] = Path(result.run_dir) / "policy.pt"
    return files


def find_policies(folder: Path) -> dict[str, Path]:
    """``baseline`` and ``uncertainty`` policy files in ``folder``: ``<folder>/<kind>/policy.pt``,
    or run folders of ``uncertain-crowd train`` (``<kind>-<scenario>-...``; the newest by name
    when there are several)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"--from {folder}: no such folder (expected one holding "
                         f"baseline/policy.pt and uncertainty/policy.pt, or run folders of "
                         f"`uncertain-crowd train`)")
    found: dict[str, Path] = {}
    for kind in ("baseline", "uncertainty"):
        direct = folder / kind / "policy.pt"
        if direct.is_file():
            found[kind] = direct
            continue
        runs = sorted(p for p in folder.glob(f"{kind}-*/policy.pt") if p.is_file())
        if runs:
            found[kind] = runs[-1]
    missing = [k for k in ("baseline", "uncertainty") if k not in found]
    if missing:
        raise ValueError(f"--from {folder}: no policy file for {missing}; expected "
                         f"{folder}/<kind>/policy.pt or {folder}/<kind>-*/policy.pt for kinds "
                         f"['baseline', 'uncertainty']")
    return found


def _n_beams_of(path: Path) -> int:
    from policies.learned import load_policy

    actor, _ = load_policy(path)
    return int(actor.inputs.n_beams)


# ------------------------------------------------------------------------------ evaluation
def _evaluate(commands: list[str], **kw: Any) -> Evaluation:
    e = EvaluateArgs(**kw)
    commands.append(command("evaluate", e))
    return evaluate(e)


def _sweep(args: ReproduceArgs, budget: Budget, files: dict[str, Path], ev_root: Path,
           commands: list[str]) -> dict[str, dict[float, dict[str, Any]]]:
    """The sensor-malfunction sweep: every policy at every effective FOV (paper V-D)."""
    env = EnvSpec("sensor_malfunction", budget.sweep_n_robots, budget.eval_max_cycles,
                  env_options(budget))
    sweep: dict[str, dict[float, dict[str, Any]]] = {p: {} for p in SWEEP_POLICIES}
    for fov in FOVS_DEG:
        for policy in SWEEP_POLICIES:
            ev = _evaluate(commands, policy=str(files.get(policy, policy)),
                           mode="balanced" if policy == "uncertainty" else None, env=env,
                           repeats=budget.sweep_repeats, seed=EVAL_SEED,
                           effective_fov_deg=fov, save_poses=False,
                           out=ev_root / "sensor_malfunction" / f"{policy}-fov{fov:g}",
                           workers=args.workers, device=args.device, progress=args.progress)
            m = evaluation_rates(ev)
            m["ci95"] = {o: ev.summary["rates"][o]["ci95"] for o in ("success", "stuck",
                                                                      "collision")}
            sweep[policy][fov] = m
    return sweep


def _behaviours(args: ReproduceArgs, budget: Budget, policy: Path, out: Path,
                commands: list[str]) -> dict[str, dict[str, dict[str, Any]]]:
    """The three resilient behaviours, each in the three modes (paper V-B), with their
    trajectory figures."""
    behaviours: dict[str, dict[str, dict[str, Any]]] = {}
    for scenario in BEHAVIOURS:
        opts = env_options(budget, BEHAVIOUR_OPTIONS[scenario])
        layout = layout_of(scenario, opts, EVAL_SEED)
        env = EnvSpec(scenario, 1, budget.eval_max_cycles, opts)
        evals = {mode: _evaluate(commands, policy=str(policy), mode=mode, env=env,
                                 repeats=budget.behaviour_repeats, seed=EVAL_SEED,
                                 out=out / "eval" / scenario / mode, workers=args.workers,
                                 device=args.device, progress=args.progress)
                 for mode in MODES}
        behaviours[scenario] = {m: behaviour_metrics(scenario, e, layout)
                                for m, e in evals.items()}
        plot_trajectories(evals, layout, f"{scenario}, {budget.behaviour_repeats} repeats",
                          out / "figures" / f"{scenario}.png")
    return behaviours


# ------------------------------------------------------------------------------ entry
def _policies_to_evaluate(args: ReproduceArgs, budget: Budget, commands: list[str]
                          ) -> tuple[dict[str, Path], Path, Budget, str]:
    """The two policy files (found with --from, else trained), the output folder, the budget
    (with --from: the policies' beam count) and the report's header."""
    tiny = " (tiny budget)" if args.tiny else ""
    if args.from_dir is not None:
        files = find_policies(args.from_dir)
        out = Path(args.out) if args.out is not None else Path(args.from_dir)
        n_beams = {_n_beams_of(p) for p in files.values()}
        if len(n_beams) != 1:
            raise ValueError(f"--from {args.from_dir}: the two policies read different beam "
                             f"counts {sorted(n_beams)}; they must see the same LiDAR")
        listed = ", ".join(f"{k}: `{v}`" for k, v in files.items())
        header = f"Evaluation of existing checkpoints ({listed}), preset `{args.preset}`{tiny}."
        return files, out, replace(budget, n_beams=n_beams.pop()), header
    out = Path(args.out) if args.out is not None else Path("results") / (
        f"reproduce-{args.preset}-{time.strftime('%Y%m%d-%H%M%S')}")
    out.mkdir(parents=True, exist_ok=True)
    files = train_chain(args, budget, out, commands)
    return files, out, budget, f"Full chain, preset `{args.preset}`{tiny}, seed {args.seed}."


def reproduce(args: ReproduceArgs) -> Path:
    """Run the chain (or, with ``args.from_dir``, only the evaluation) and write the report;
    returns the path of ``REPORT.md``."""
    start = time.perf_counter()
    commands: list[str] = []
    files, out, budget, header = _policies_to_evaluate(args, resolve_budget(args), commands)
    out.mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(exist_ok=True)
    sweep = _sweep(args, budget, files, out / "eval", commands)
    plot_sweep(sweep, out / "figures" / "sensor_malfunction.png")
    behaviours = _behaviours(args, budget, files["uncertainty"], out, commands)
    verdicts = claims(sweep, behaviours)
    results = {"budget": asdict(budget), "sweep": {p: {str(f): m for f, m in v.items()}
                                                   for p, v in sweep.items()},
               "behaviours": behaviours, "claims": verdicts,
               "policies": {k: str(v) for k, v in files.items()},
               "wall_s": time.perf_counter() - start}
    (out / "results.json").write_text(json.dumps(results, indent=2, default=str) + "\n")
    return write_report(out, header, budget, sweep, behaviours, verdicts,
                        [command("reproduce", args).replace("--from-dir", "--from")] + commands)


def main(args: ReproduceArgs) -> Path:
    """``uncertain-crowd reproduce``: run :func:`reproduce`; returns the path of REPORT.md."""
    path = reproduce(args)
    print(f"Report: {path.resolve()}")
    return path


__all__ = ["BEHAVIOURS", "BEHAVIOUR_OPTIONS", "BUDGETS", "CLAIMS", "EVAL_SEED", "FOVS_DEG",
           "MODES", "MODE_COLOURS", "SECTIONS", "SWEEP_POLICIES", "Budget", "ReproduceArgs",
           "claims", "command", "encounter_metrics", "evaluation_rates", "find_policies",
           "layout_of", "main", "narrow_corridor_metrics", "plot_sweep", "plot_trajectories",
           "reproduce", "resolve_budget", "uncertain_corridor_metrics", "write_report"]
