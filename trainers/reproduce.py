"""Reproduce the paper's section V: one command, one report (``uncertain-crowd reproduce``).

The chain: collect the predictor's data (``trainers.collect``), train the predictor
(``trainers.train_predictor``), train the baseline and the uncertainty-aware policy with it
(``trainers.train_sac``), evaluate (``trainers.evaluate``); or, with ``--from DIR``, only the
evaluation of existing checkpoints. ``REPORT.md`` in the output folder holds every table and
figure, the commands that made them and, for each of the paper's four claims, a verdict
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

import json
import math
import shlex
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from trainers.cli import ReproduceArgs
    from trainers.evaluate import Evaluation

PRESETS_NAMES = ("quick", "paper")
FOVS_DEG = (180.0, 150.0, 120.0, 90.0, 60.0)
MODES = ("over_confident", "balanced", "over_conservative")
MODE_COLOURS = {"over_confident": "tab:green", "balanced": "gold", "over_conservative": "tab:red"}
SWEEP_POLICIES = ("uncertainty", "baseline", "orca")
BEHAVIOURS = ("encounter", "narrow_corridor", "uncertain_corridor")
BEHAVIOUR_OPTIONS = {"encounter": {"lateral_jitter": 0.1},
                     "narrow_corridor": {},
                     "uncertain_corridor": {"noisy_side": "left"}}
EVAL_SEED = 10_000
SECTIONS = ("Protocol", "Sensor malfunction (paper V-D)", "Encounter (paper V-B)",
            "Narrow corridor (paper V-B)", "Uncertain corridor (paper V-B)", "Claims", "Commands")
CLAIMS = ("sensor_malfunction", "encounter", "narrow_corridor", "uncertain_corridor")


@dataclass(frozen=True)
class Budget:
    """How much work each step does (the protocol above does not change with it)."""

    collect_episodes: int
    collect_scenario: str
    collect_n_robots: int | None
    collect_max_cycles: int | None
    collect_env_options: dict[str, str]
    predictor: dict[str, Any]          # TrainPredictorArgs overrides
    train: dict[str, Any]              # TrainArgs overrides (both policies)
    sweep_repeats: int
    sweep_n_robots: int
    behaviour_repeats: int
    eval_max_cycles: int | None
    n_beams: int | None


BUDGETS: dict[str, Budget] = {
    "paper": Budget(collect_episodes=1000, collect_scenario="multi_scenario", collect_n_robots=None,
                    collect_max_cycles=None, collect_env_options={}, predictor={}, train={},
                    sweep_repeats=50, sweep_n_robots=20, behaviour_repeats=20,
                    eval_max_cycles=None, n_beams=None),
    "quick": Budget(collect_episodes=100, collect_scenario="multi_scenario",
                    collect_n_robots=None, collect_max_cycles=None, collect_env_options={},
                    predictor={}, train={}, sweep_repeats=5, sweep_n_robots=20,
                    behaviour_repeats=3, eval_max_cycles=None, n_beams=None),
}
TINY_N_BEAMS = 24
TINY = Budget(
    collect_episodes=2, collect_scenario="random", collect_n_robots=3, collect_max_cycles=30,
    collect_env_options={"world_size": "6.0", "min_start_goal_distance": "2.0"},
    predictor=dict(epochs=1, batch_size=32, windows_per_epoch=64, T=3, hidden_size=8,
                   eval_windows=32, calibration_windows=32, max_steps=2, threads=1),
    train=dict(scenario="circle", n_robots=3, max_cycles=15, episodes=2,
               env_options={"radius": "1.0"}, buffer_size=2000, batch_size=8,
               learning_starts=10, random_transitions=10, conv_channels=4, fc_sizes=(8, 8),
               eval_every=10, eval_episodes=0, checkpoint_every=10, torch_threads=1),
    sweep_repeats=1, sweep_n_robots=3, behaviour_repeats=1, eval_max_cycles=15,
    n_beams=TINY_N_BEAMS)


def resolve_budget(args: ReproduceArgs) -> Budget:
    """The preset's budget (``tiny``: the smoke-test budget), with the explicit overrides."""
    if args.preset not in BUDGETS:
        raise ValueError(f"unknown preset {args.preset!r}; valid presets: {list(BUDGETS)}")
    budget = TINY if args.tiny else BUDGETS[args.preset]
    over = {"sweep_repeats": args.sweep_repeats, "behaviour_repeats": args.behaviour_repeats,
            "sweep_n_robots": args.sweep_n_robots, "collect_episodes": args.collect_episodes}
    over = {k: v for k, v in over.items() if v is not None}
    checked = {**over, **({} if args.train_episodes is None
                          else {"train_episodes": args.train_episodes})}
    for k, v in checked.items():
        if isinstance(v, bool) or int(v) != v or v < 1:
            raise ValueError(f"{k} must be an integer >= 1, got {v!r}")
    budget = replace(budget, **over)
    if args.train_episodes is not None:
        budget = replace(budget, train={**budget.train, "episodes": args.train_episodes})
    return budget


def _env_options(budget: Budget, extra: dict[str, Any] | None = None) -> dict[str, str]:
    opts = {} if budget.n_beams is None else {"n_beams": str(budget.n_beams)}
    opts.update({k: (v if isinstance(v, str) else json.dumps(v)) for k, v in (extra or {}).items()})
    return opts


def _command(name: str, args: Any) -> str:
    """The ``uncertain-crowd`` command line equivalent to the dataclass ``args``."""
    import dataclasses

    parts = ["uncertain-crowd", name]
    for f in fields(args):
        value = getattr(args, f.name)
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = dataclasses.MISSING
        if value == default or value is None:
            continue
        flag = "--" + f.name.replace("_", "-")
        if isinstance(value, bool):
            parts.append(flag if value else "--no-" + f.name.replace("_", "-"))
        elif isinstance(value, dict):
            if value:
                parts.append(flag)
                parts += [shlex.quote(str(x)) for kv in value.items() for x in kv]
        elif isinstance(value, (tuple, list)):
            parts.append(flag)
            parts += [shlex.quote(str(x)) for x in value]
        else:
            parts += [flag, shlex.quote(str(value))]
    return " ".join(parts)


# ------------------------------------------------------------------------------ the chain
def train_chain(args: ReproduceArgs, budget: Budget, out: Path,
                commands: list[str]) -> dict[str, Path]:
    """Collect, train the predictor, train both policies; returns the two policy files."""
    from trainers.cli import CollectArgs, TrainArgs, TrainPredictorArgs, train_cmd
    from trainers.collect import collect
    from trainers.train_predictor import train_predictor

    c = CollectArgs(out=out / "data", scenario=budget.collect_scenario,
                    episodes=budget.collect_episodes, n_robots=budget.collect_n_robots,
                    max_cycles=budget.collect_max_cycles, seed=args.seed,
                    episodes_per_shard=min(50, budget.collect_episodes),
                    env_options=_env_options(budget, budget.collect_env_options),
                    workers=args.workers, progress=args.progress)
    commands.append(_command("collect", c))
    collect(c)
    p = TrainPredictorArgs(data=out / "data", out=out / "predictor", preset=args.preset,
                           seed=args.seed, progress=args.progress, device=args.device,
                           **budget.predictor)
    commands.append(_command("train-predictor", p))
    predictor = train_predictor(p)
    files = {}
    for policy in ("baseline", "uncertainty"):
        opts = dict(budget.train)
        opts["env_options"] = _env_options(budget, opts.get("env_options"))
        t = TrainArgs(policy=policy, preset=args.preset, out=out, run_name=policy,
                      predictor=Path(predictor) if policy == "uncertainty" else None,
                      seed=args.seed, progress=args.progress, device=args.device, **opts)
        commands.append(_command("train", t))
        result = train_cmd(t)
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
def _evaluate(name: str, commands: list[str], **kw: Any) -> Evaluation:
    from trainers.cli import EvaluateArgs
    from trainers.evaluate import evaluate

    e = EvaluateArgs(**kw)
    commands.append(_command("evaluate", e))
    return evaluate(e)


def _robot_radius() -> float:
    import inspect

    from uncertain_crowd.env import UncertainCrowdEnv

    return float(inspect.signature(UncertainCrowdEnv).parameters["robot_radius"].default)


def layout_of(scenario: str, env_options: dict[str, str], seed: int) -> Any:
    """The layout the env builds for ``scenario`` at ``seed``."""
    import uncertain_crowd
    from trainers.evaluate import env_options as parse

    env = uncertain_crowd.parallel_env(scenario=scenario, n_robots=1, **parse(env_options))
    env.reset(seed=seed)
    layout = env.unwrapped.layout
    env.close()
    return layout


def _point_polygon_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Distance from each point (K, 2) to a convex polygon's boundary (0 inside)."""
    a, b = vertices, np.roll(vertices, -1, axis=0)
    ab = b - a
    t = np.clip(((points[:, None] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    d = np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=-1).min(1)
    cross = ab[:, 0] * (points[:, None, 1] - a[:, 1]) - ab[:, 1] * (points[:, None, 0] - a[:, 0])
    inside = (cross >= 0).all(1)
    return np.where(inside, 0.0, d)


def _obstacle_distance(points: np.ndarray, obstacle: Any) -> np.ndarray:
    if hasattr(obstacle, "vertices"):
        return _point_polygon_distance(points, np.asarray(obstacle.vertices, np.float64))
    c = np.asarray(obstacle.center, np.float64)
    return np.maximum(np.linalg.norm(points - c, axis=1) - obstacle.radius, 0.0)


def _path(repeat: Any, i: int = 0) -> np.ndarray:
    return repeat.poses[repeat.active[:, i], i, :2] if repeat.active[:, i].any() \
        else repeat.poses[:1, i, :2]


def encounter_metrics(ev: Evaluation) -> dict[str, Any]:
    """Minimum centre distance robot 0 - dynamic obstacle 0 per repeat (while the robot is in
    its episode), collision rate, time to goal."""
    dists = []
    for r in ev.repeats:
        act = r.active[:, 0].copy()
        act[0] = True  # the pose after the reset
        d = np.linalg.norm(r.poses[act, 0, :2] - r.dynamic_positions[act, 0], axis=1)
        dists.append(float(d.min()))
    return {"min_distance_m": float(np.mean(dists)), "min_distance_per_repeat": dists,
            **_rates(ev)}


def narrow_corridor_metrics(ev: Evaluation) -> dict[str, Any]:
    """Rates, time to goal, and the share of repeats in which the robot entered (x > 0)."""
    entered = [bool((_path(r)[:, 0] > 0.0).any()) for r in ev.repeats]
    return {"entered_rate": float(np.mean(entered)), **_rates(ev)}


def uncertain_corridor_metrics(ev: Evaluation, layout: Any, radius: float) -> dict[str, Any]:
    """Mean x inside the corridor's length (> 0: away from the noisy row), minimum clearance
    from the noisy and from the plain pillars (means over repeats)."""
    noisy = [o for o in layout.obstacles if o.noise_std > 0]
    plain = [o for o in layout.obstacles if o.noise_std == 0]
    verts = np.concatenate([np.asarray(o.vertices) for o in layout.obstacles])
    y_lo, y_hi = verts[:, 1].min(), verts[:, 1].max()
    noisy_sign = float(np.sign(np.mean([np.asarray(o.vertices)[:, 0].mean() for o in noisy])))
    xs, d_noisy, d_plain = [], [], []
    for r in ev.repeats:
        p = _path(r)
        inside = (p[:, 1] >= y_lo) & (p[:, 1] <= y_hi)
        xs.append(float(-noisy_sign * p[inside, 0].mean()) if inside.any() else math.nan)
        d_noisy.append(float(min(_obstacle_distance(p, o).min() for o in noisy)) - radius)
        d_plain.append(float(min(_obstacle_distance(p, o).min() for o in plain)) - radius)
    return {"signed_mean_x_m": _nanmean(xs), "route": _route(_nanmean(xs)),
            "clearance_noisy_m": float(np.mean(d_noisy)),
            "clearance_plain_m": float(np.mean(d_plain)), **_rates(ev)}


def _nanmean(values: list[float]) -> float:
    a = np.asarray(values, np.float64)
    return float(np.nanmean(a)) if np.isfinite(a).any() else math.nan


def _route(signed_x: float) -> str:
    if not math.isfinite(signed_x):
        return "did not reach the corridor"
    return "plain side" if signed_x > 0 else "noisy side"


def _rates(ev: Evaluation) -> dict[str, Any]:
    s = ev.summary
    return {"success": s["rates"]["success"]["rate"], "collision": s["rates"]["collision"]["rate"],
            "stuck": s["rates"]["stuck"]["rate"], "time_to_goal_s": s["time_to_goal_s"]["mean_s"],
            "robot_episodes": s["robot_episodes"]}


# ------------------------------------------------------------------------------ claims
def _verdict(ok: bool | None) -> str:
    return "not measured" if ok is None else ("held" if ok else "did not hold")


def _finite(*values: Any) -> bool:
    return all(v is not None and isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def claims(sweep: dict[str, dict[float, dict[str, Any]]],
           behaviours: dict[str, dict[str, dict[str, Any]]]) -> dict[str, tuple[str, str]]:
    """The paper's four claims, each ``(verdict, the numbers)``; verdict "held", "did not hold"
    or "not measured", computed from the measured rates and metrics."""
    out: dict[str, tuple[str, str]] = {}
    ours, base = sweep.get("uncertainty"), sweep.get("baseline")
    if ours and base and all(f in ours and f in base for f in FOVS_DEG):
        gap_s = {f: ours[f]["success"] - base[f]["success"] for f in FOVS_DEG}
        gap_c = {f: base[f]["collision"] - ours[f]["collision"] for f in FOVS_DEG}
        beats = all(gap_s[f] > 0 and gap_c[f] > 0 for f in FOVS_DEG)
        grows = gap_s[60.0] > gap_s[180.0]
        stuck = ours[60.0]["stuck"] > base[60.0]["stuck"]
        out["sensor_malfunction"] = (_verdict(beats and grows and stuck), (
            "success gap ours - baseline by FOV: "
            + ", ".join(f"{f:g}: {gap_s[f]:+.1%}" for f in FOVS_DEG)
            + "; collision gap baseline - ours: "
            + ", ".join(f"{f:g}: {gap_c[f]:+.1%}" for f in FOVS_DEG)
            + f"; beats at every FOV: {beats}; gap grows (60 vs 180): {grows}; stuck at 60 "
              f"ours {ours[60.0]['stuck']:.1%} vs baseline {base[60.0]['stuck']:.1%}: {stuck}"))
    else:
        out["sensor_malfunction"] = (_verdict(None), "sweep incomplete")
    e = behaviours.get("encounter", {})
    if all(m in e for m in MODES):
        more = e["over_conservative"]["min_distance_m"] > e["balanced"]["min_distance_m"]
        hit = e["over_confident"]["collision"] > 0
        out["encounter"] = (_verdict(more and hit), (
            f"min distance over-conservative {e['over_conservative']['min_distance_m']:.2f} m vs "
            f"balanced {e['balanced']['min_distance_m']:.2f} m: {more}; over-confident "
            f"collision rate {e['over_confident']['collision']:.0%}: hit {hit}"))
    else:
        out["encounter"] = (_verdict(None), "encounter not evaluated")
    n = behaviours.get("narrow_corridor", {})
    if all(m in n for m in MODES):
        t_oc, t_b = n["over_confident"]["time_to_goal_s"], n["balanced"]["time_to_goal_s"]
        arrives = n["balanced"]["success"] > 0
        stays_out = n["over_conservative"]["entered_rate"] < 0.5
        text = (f"time to goal over-confident {t_oc if t_oc is None else round(t_oc, 2)} s vs "
                f"balanced {t_b if t_b is None else round(t_b, 2)} s; balanced success "
                f"{n['balanced']['success']:.0%}; over-conservative entered "
                f"{n['over_conservative']['entered_rate']:.0%} of repeats")
        if not arrives:
            out["narrow_corridor"] = (_verdict(False), text)
        elif not _finite(t_oc, t_b):
            out["narrow_corridor"] = (_verdict(None), text + " (over-confident never arrived: "
                                      "its time is not measured)")
        else:
            out["narrow_corridor"] = (_verdict(t_oc < t_b and stays_out), text)
    else:
        out["narrow_corridor"] = (_verdict(None), "narrow corridor not evaluated")
    u = behaviours.get("uncertain_corridor", {})
    if all(m in u for m in ("over_confident", "balanced")):
        c_b, c_oc = u["balanced"]["clearance_noisy_m"], u["over_confident"]["clearance_noisy_m"]
        reached = all(math.isfinite(u[m]["signed_mean_x_m"]) for m in ("over_confident",
                                                                       "balanced"))
        out["uncertain_corridor"] = (_verdict(c_b > c_oc if reached else None), (
            f"clearance from the noisy pillars balanced {c_b:.2f} m vs over-confident "
            f"{c_oc:.2f} m; routes: balanced {u['balanced']['route']}, over-confident "
            f"{u['over_confident']['route']}"))
    else:
        out["uncertain_corridor"] = (_verdict(None), "uncertain corridor not evaluated")
    return out


# ------------------------------------------------------------------------------ figures
def plot_sweep(sweep: dict[str, dict[float, dict[str, Any]]], path: Path) -> None:
    """The paper's Fig. 9: success, stuck and collision rate against the effective FOV."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.2), layout="constrained")
    colours = {"uncertainty": "tab:blue", "baseline": "tab:orange", "orca": "tab:gray"}
    for j, outcome in enumerate(("success", "stuck", "collision")):
        ax = fig.add_subplot(1, 3, j + 1)
        for policy, by_fov in sweep.items():
            f = sorted(by_fov, reverse=True)
            v = np.array([by_fov[x][outcome] for x in f])
            ci = np.array([by_fov[x]["ci95"][outcome] for x in f])
            err = np.stack([v - ci[:, 0], ci[:, 1] - v]).clip(min=0)
            ax.errorbar(f, v, yerr=err, marker="o", capsize=3, label=policy,
                        color=colours.get(policy))
        ax.set_xlabel("effective FOV (deg)")
        ax.set_title(f"{outcome} rate")
        ax.set_ylim(-0.02, 1.02)
        ax.invert_xaxis()
        if j == 0:
            ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)


def plot_trajectories(evals: dict[str, Evaluation], layout: Any, title: str, path: Path) -> None:
    """Trajectories of every repeat, green / yellow / red for over-confident / balanced /
    over-conservative (Fig. 6), over the layout (noisy obstacles red, dynamic paths dashed)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon

    fig = Figure(figsize=(5, 5), layout="constrained")
    ax = fig.add_subplot()
    for w in layout.walls:
        ax.plot([w.start[0], w.end[0]], [w.start[1], w.end[1]], color="k", lw=1.5)
    for o in layout.obstacles:
        colour = "tab:red" if o.noise_std > 0 else "k"
        if hasattr(o, "vertices"):
            ax.add_patch(Polygon(np.asarray(o.vertices), color=colour, alpha=0.6))
        else:
            ax.add_patch(Circle(o.center, o.radius, color=colour, alpha=0.6))
    for mode, ev in evals.items():
        for k, r in enumerate(ev.repeats):
            p = _path(r)
            ax.plot(p[:, 0], p[:, 1], color=MODE_COLOURS[mode], lw=1.2, alpha=0.8,
                    label=mode if k == 0 else None)
            if r.dynamic_positions.shape[1]:
                ax.plot(r.dynamic_positions[:, 0, 0], r.dynamic_positions[:, 0, 1], "--",
                        color="tab:purple", lw=0.8, label="dynamic obstacle" if
                        (k == 0 and mode == next(iter(evals))) else None)
        ax.plot(*ev.repeats[0].goals[0], marker="*", color="k", ms=10)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=110)


# ------------------------------------------------------------------------------ report
def _fmt(v: Any, pct: bool = False) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.1%}" if pct else (f"{v:.2f}" if isinstance(v, float) else str(v))


def write_report(out: Path, header: str, budget: Budget, sweep: dict, behaviours: dict,
                 verdicts: dict[str, tuple[str, str]], commands: list[str]) -> Path:
    """``REPORT.md`` with every section (see :data:`SECTIONS`)."""
    L = ["# Reproduction of Fan et al. 2020, section V", "", header, "",
         f"## {SECTIONS[0]}", "",
         f"- Sensor malfunction: `sensor_malfunction`, {budget.sweep_n_robots} robots, effective "
         f"FOV {', '.join(f'{f:g}' for f in FOVS_DEG)} deg (out-of-FOV beams 0.1 m), "
         f"{budget.sweep_repeats} repeats (seeds {EVAL_SEED}..), policies uncertainty-aware "
         f"(balanced), baseline, ORCA; rates per robot-episode, 95 % Wilson intervals.",
         f"- Resilient behaviours: {', '.join(f'`{b}`' for b in BEHAVIOURS)} (options "
         f"{json.dumps(BEHAVIOUR_OPTIONS)}), one robot, the three modes, deterministic actions, "
         f"{budget.behaviour_repeats} repeats (seeds {EVAL_SEED}..).",
         f"- Time limit: {budget.eval_max_cycles or 'the scenario default'} control steps; "
         f"LiDAR beams: {budget.n_beams or 'the env default (180)'}.",
         "- Fixed before the run; the verdicts below are computed from the numbers.", ""]
    L += [f"## {SECTIONS[1]}", "", "| policy | FOV (deg) | success | stuck | collision | "
          "time to goal (s) | robot-episodes |", "|---|---|---|---|---|---|---|"]
    for policy, by_fov in sweep.items():
        for f in sorted(by_fov, reverse=True):
            m = by_fov[f]
            L.append(f"| {policy} | {f:g} | {_fmt(m['success'], True)} | {_fmt(m['stuck'], True)}"
                     f" | {_fmt(m['collision'], True)} | {_fmt(m['time_to_goal_s'])} | "
                     f"{m['robot_episodes']} |")
    L += ["", "![Fig. 9: rates against the effective FOV](figures/sensor_malfunction.png)", ""]
    cols = {"encounter": [("min distance (m)", "min_distance_m", False),
                          ("collision", "collision", True), ("success", "success", True),
                          ("time to goal (s)", "time_to_goal_s", False)],
            "narrow_corridor": [("success", "success", True), ("stuck", "stuck", True),
                                ("collision", "collision", True),
                                ("entered corridor", "entered_rate", True),
                                ("time to goal (s)", "time_to_goal_s", False)],
            "uncertain_corridor": [("route", "route", False),
                                   ("signed mean x (m, > 0 away from noisy)", "signed_mean_x_m",
                                    False),
                                   ("clearance noisy (m)", "clearance_noisy_m", False),
                                   ("clearance plain (m)", "clearance_plain_m", False),
                                   ("success", "success", True),
                                   ("collision", "collision", True)]}
    for section, name in zip(SECTIONS[2:5], BEHAVIOURS):
        L += [f"## {section}", "", "| mode | " + " | ".join(c[0] for c in cols[name]) + " |",
              "|---|" + "---|" * len(cols[name])]
        for mode, m in behaviours.get(name, {}).items():
            L.append(f"| {mode} | " + " | ".join(_fmt(m[k], p) for _, k, p in cols[name]) + " |")
        L += ["", f"![{name} trajectories: green over-confident, yellow balanced, red "
                  f"over-conservative](figures/{name}.png)", ""]
    L += [f"## {SECTIONS[5]}", ""]
    titles = {"sensor_malfunction": "Ours beats the baseline in success and collision at every "
                                    "FOV, the gap grows as the FOV shrinks, at 60 deg ours is "
                                    "stuck more often",
              "encounter": "In encounter the over-conservative mode keeps more distance than the "
                           "balanced one, and the over-confident one is hit",
              "narrow_corridor": "In narrow_corridor over-confident is fastest, balanced still "
                                 "arrives, over-conservative stays out",
              "uncertain_corridor": "In uncertain_corridor the balanced mode avoids the noisy "
                                    "obstacles that over-confident passes"}
    for key in CLAIMS:
        verdict, numbers = verdicts[key]
        L.append(f"- **{titles[key]}**: {verdict}. {numbers}.")
    L += ["", f"## {SECTIONS[6]}", "", "```"] + commands + ["```", ""]
    path = out / "REPORT.md"
    path.write_text("\n".join(L))
    return path


# ------------------------------------------------------------------------------ entry
def reproduce(args: ReproduceArgs) -> Path:
    """Run the chain (or, with ``args.from_dir``, only the evaluation) and write the report;
    returns the path of ``REPORT.md``."""
    start = time.perf_counter()
    budget = resolve_budget(args)
    commands: list[str] = []
    if args.from_dir is not None:
        files = find_policies(args.from_dir)
        out = Path(args.out) if args.out is not None else Path(args.from_dir)
        n_beams = {_n_beams_of(p) for p in files.values()}
        if len(n_beams) != 1:
            raise ValueError(f"--from {args.from_dir}: the two policies read different beam "
                             f"counts {sorted(n_beams)}; they must see the same LiDAR")
        budget = replace(budget, n_beams=n_beams.pop())
        listed = ", ".join(f"{k}: `{v}`" for k, v in files.items())
        header = (f"Evaluation of existing checkpoints ({listed}), preset `{args.preset}`"
                  + (" (tiny budget)" if args.tiny else "") + ".")
    else:
        out = Path(args.out) if args.out is not None else Path("results") / (
            f"reproduce-{args.preset}-{time.strftime('%Y%m%d-%H%M%S')}")
        out.mkdir(parents=True, exist_ok=True)
        files = train_chain(args, budget, out, commands)
        header = (f"Full chain, preset `{args.preset}`" + (" (tiny budget)" if args.tiny else "")
                  + f", seed {args.seed}.")
    out.mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(exist_ok=True)
    ev_root = out / "eval"
    common = dict(max_cycles=budget.eval_max_cycles, seed=EVAL_SEED, workers=args.workers,
                  device=args.device,
                  progress=args.progress, env_options=_env_options(budget))
    sweep: dict[str, dict[float, dict[str, Any]]] = {p: {} for p in SWEEP_POLICIES}
    for fov in FOVS_DEG:
        for policy in SWEEP_POLICIES:
            name = str(files[policy]) if policy in files else policy
            ev = _evaluate("evaluate", commands, policy=name,
                           mode="balanced" if policy == "uncertainty" else None,
                           scenario="sensor_malfunction", repeats=budget.sweep_repeats,
                           n_robots=budget.sweep_n_robots, effective_fov_deg=fov,
                           save_poses=False,
                           out=ev_root / "sensor_malfunction" / f"{policy}-fov{fov:g}", **common)
            m = _rates(ev)
            m["ci95"] = {o: ev.summary["rates"][o]["ci95"] for o in ("success", "stuck",
                                                                      "collision")}
            sweep[policy][fov] = m
    plot_sweep(sweep, out / "figures" / "sensor_malfunction.png")
    radius = _robot_radius()
    behaviours: dict[str, dict[str, dict[str, Any]]] = {}
    for scenario in BEHAVIOURS:
        opts = _env_options(budget, BEHAVIOUR_OPTIONS[scenario])
        layout = layout_of(scenario, opts, EVAL_SEED)
        evals = {}
        for mode in MODES:
            evals[mode] = _evaluate("evaluate", commands, policy=str(files["uncertainty"]),
                                    mode=mode, scenario=scenario,
                                    repeats=budget.behaviour_repeats, n_robots=1,
                                    out=ev_root / scenario / mode,
                                    **{**common, "env_options": opts})
        if scenario == "encounter":
            behaviours[scenario] = {m: encounter_metrics(e) for m, e in evals.items()}
        elif scenario == "narrow_corridor":
            behaviours[scenario] = {m: narrow_corridor_metrics(e) for m, e in evals.items()}
        else:
            behaviours[scenario] = {m: uncertain_corridor_metrics(e, layout, radius)
                                    for m, e in evals.items()}
        plot_trajectories(evals, layout, f"{scenario}, {budget.behaviour_repeats} repeats",
                          out / "figures" / f"{scenario}.png")
    verdicts = claims(sweep, behaviours)
    results = {"budget": asdict(budget), "sweep": {p: {str(f): m for f, m in v.items()}
                                                   for p, v in sweep.items()},
               "behaviours": behaviours, "claims": verdicts,
               "policies": {k: str(v) for k, v in files.items()},
               "wall_s": time.perf_counter() - start}
    (out / "results.json").write_text(json.dumps(results, indent=2, default=str) + "\n")
    path = write_report(out, header, budget, sweep, behaviours, verdicts,
                        [_command("reproduce", args).replace("--from-dir", "--from")] + commands)
    return path


__all__ = ["BUDGETS", "CLAIMS", "FOVS_DEG", "SECTIONS", "Budget", "claims", "find_policies",
           "reproduce", "resolve_budget", "write_report"]
