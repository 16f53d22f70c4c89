"""Uncertainty sensitivity, measured: how the deterministic action of an uncertainty-aware policy
responds when its uncertainty input is scaled (``uncertain-crowd probe``).

Protocol (:func:`probe`, options in :class:`ProbeArgs`):

- **States.** Seeded held-out rollouts of the policy itself (scenario ``multi_scenario`` by
  default; episode ``k`` uses seed ``seed + k``, default from 2,000,000, away from training's
  evaluation seeds 1,000,000 + j and its hashed episode seeds), deterministic actions
  (``squash(mean)``) in the balanced mode. For every live robot and step the actor's input
  ``x = [scan | goal | velocity | predicted scan | sigma]`` is kept as the policy's
  :class:`~policies.observers.PredictorObserver` built it (:mod:`policies.inputs`); at most
  ``max_states`` of them are kept, drawn without replacement by a numpy generator seeded with
  ``seed``.
- **Scaling.** For each c in ``cs`` (default 0, 0.5, 1, 1.5, 2) the sigma part of ``x`` is
  multiplied by c and the actor, in the balanced mode, gives ``squash(mean)``. This is what the
  evaluation modes do (:class:`~policies.inputs.UncertaintyInput`): c = 0 is ``over_confident``
  (sigma zero), c = 1 ``balanced``, c = 2 ``over_conservative`` (sigma doubled before the
  calibration and clipping of eq. 6); ``tests/test_probe.py`` checks that the actions agree.
- **Clearance along the commanded arc.** The robot's own frame (pose (0, 0), heading 0); the
  command (v, w) is integrated for ``HORIZON_S`` = 1 s in steps of ``ARC_DT`` = 0.1 s as the env
  moves a robot (each step along the heading at its start, then the heading turns by w dt,
  :meth:`uncertain_crowd.core.world.World.step`). At each of the 10 poses reached, the distance
  to the nearest return of the *current* scan (beam end points, beam i at
  ``env.unwrapped.lidar.angles[i]``, beam 0 at -fov/2; a beam at ``max_range`` is no return),
  minus the robot radius; the clearance is the minimum over the arc (negative: the arc runs into
  a return; +inf: no return at all).
- **Report.** Mean v, mean |w| and the median clearance over states, for all states and binned
  by the nearest reading (min of the scan: [0, 0.5), [0.5, 1), [1, 2), [2, inf) m) and by the
  predicted uncertainty of the nearest obstacle (sigma_bar_z of eq. 6, at c = 1, of the beam
  with the nearest reading) in terciles over the states. At states with a reading under
  ``NEAR_M`` = 1 m, the two numbers of the issue's targets: ``speed_change`` = (v(2) - v(0)) /
  v(0) of the mean speed and ``clearance_change`` = (m(2) - m(0)) / |m(0)| of the median
  clearance; the policy is ``cautious`` when speed_change <= -0.10 or clearance_change >= +0.10.

Output folder: ``probe.json`` (every number, the config, the state counts), ``table.md`` (the
table) and ``probe.png`` (mean v and median clearance against c, one line per nearest-reading
bin).

:func:`sensitivity` is the cheap version for training logs: the same measure on a fixed batch of
states (e.g. from the replay buffer), a pure function over tensors.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, cast

import numpy as np
import tyro

from policies.atomic_io import write_text_atomic
from trainers.common.env_spec import EnvSpec, make_env
from trainers.common.policy_loading import check_policy_fits, make_policy, policy_file
from trainers.evaluation.sensitivity import (
    ARC_DT,
    HORIZON_S,
    NEAR_M,
    actions_at,
    arc_clearance,
    arc_positions,
    balanced,
    check_cs,
    check_uncertainty_actor,
    relative_changes,
    scale_uncertainty,
    sensitivity,
)

if TYPE_CHECKING:
    from policies.learned import LearnedPolicy

READING_BINS = (0.0, 0.5, 1.0, 2.0, math.inf)
DEFAULT_CS = (0.0, 0.5, 1.0, 1.5, 2.0)


@dataclass
class ProbeArgs:
    """Measure the uncertainty sensitivity of an uncertainty-aware policy: at a fixed set of
    states from seeded held-out rollouts, scale the uncertainty input by c (0 over-confident,
    1 balanced, 2 over-conservative) and report the deterministic action's mean v, mean |w| and
    the clearance along the next 1 s of its commanded arc, overall and binned by the nearest
    reading and by the predicted uncertainty. Writes probe.json, table.md and probe.png to --out
    (see `trainers.evaluation.probe`)."""

    policy: Path
    """Policy file of an uncertainty-aware policy (policy.pt written by `uncertain-crowd train
    --policy uncertainty`, or its run folder)."""
    env: Annotated[EnvSpec, tyro.conf.OmitArgPrefixes] = field(
        default_factory=lambda: EnvSpec("multi_scenario"))
    """The scenario of the rollouts that give the states, its robots, time limit and options."""
    episodes: int = 5
    """Rollout episodes; episode k uses seed `seed + k`."""
    seed: int = 2_000_000
    """Seed of the first episode and of the subsample of states (2000000: away from the seeds
    of training's evaluation episodes, 1000000 + j)."""
    max_states: int = 5000
    """Keep at most this many states (a seeded sample without replacement)."""
    cs: tuple[float, ...] = DEFAULT_CS
    """Factors on the predicted uncertainty; must include 0 and 2, which the summary compares."""
    out: Path | None = None
    """Output folder (default: runs/probe/<run folder name>-<scenario>-seed<seed>-<time>)."""
    torch_threads: int = 1
    """torch CPU threads."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where the actor and the predictor run (auto: CUDA when torch sees a GPU, else the CPU);
    the env always runs on the CPU."""


@dataclass
class ProbeResult:
    """What :func:`probe` measured: the table ``rows`` (one per group, bin and c), the
    ``summary`` at states with a reading under 1 m, the number of states, and the files."""

    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    n_states: int
    out: Path
    json_path: Path
    table_path: Path
    figure_path: Path


# ------------------------------------------------------------------------------ states
def load_uncertainty_policy(name: str | Path, device: str = "cpu") -> tuple[Any, Any, Path]:
    """(actor, predictor, file) of the uncertainty-aware policy file ``name`` (a policy.pt or
    its run folder) on ``device``; a ValueError naming the file for a missing or baseline one."""
    if policy_file(name) is None:
        raise ValueError(f"no policy file at {name}: give a policy.pt written by `uncertain-crowd "
                         f"train --policy uncertainty`, or its run folder")
    made, info = make_policy(name, device=device)
    policy = cast("LearnedPolicy", made)  # a policy file makes a LearnedPolicy
    check_uncertainty_actor(policy.actor, info["file"])
    return policy.actor, policy.predictor, Path(info["file"])


def collect_states(env: Any, actor: Any, predictor: Any, seeds: Sequence[int]) -> np.ndarray:
    """The actor inputs ``[N, 3 n_beams + 4]`` of every live robot at every step of one episode
    per seed, acting with ``squash(mean)`` in the balanced mode (as
    :class:`~policies.learned.LearnedPolicy` acts: one
    :class:`~policies.observers.PredictorObserver` per episode, reset at the first step)."""
    import torch

    from policies.base import observation_fields
    from policies.observers import observer_for

    base = env.unwrapped
    index = {a: i for i, a in enumerate(base.possible_agents)}
    device = next(actor.parameters()).device
    chunks = []
    with balanced(actor):
        for seed in seeds:
            observations, _ = env.reset(seed=int(seed))
            observer = observer_for(actor, predictor, env, len(index))
            advance = observer.reset
            while env.agents:
                live = list(env.agents)
                read = observation_fields(observations, live, env)
                raw = np.concatenate([read["scan"], read["goal"], read["velocity"]], axis=1)
                x = advance(np.array([index[a] for a in live]), raw)
                advance = observer.step
                chunks.append(x)
                a = actor.act(torch.from_numpy(x).to(device)).cpu().numpy()
                observations, *_ = env.step(dict(zip(live, a)))
    return np.concatenate(chunks).astype(np.float32)


def subsample(states: np.ndarray, max_states: int, seed: int) -> np.ndarray:
    """At most ``max_states`` rows of ``states``, drawn without replacement (order kept) by a
    numpy generator seeded with ``seed``."""
    if len(states) <= max_states:
        return states
    rng = np.random.default_rng(seed)
    return states[np.sort(rng.choice(len(states), max_states, replace=False))]


# ------------------------------------------------------------------------------ measures
def responses(actor: Any, states: np.ndarray, cs: Sequence[float], angles: np.ndarray,
              robot_radius: float) -> dict[float, dict[str, np.ndarray]]:
    """Per c: ``v``, ``w`` and ``clearance`` ``[S]`` of the deterministic actions at ``states``
    with the uncertainty scaled by c."""
    import torch

    scan = states[:, :actor.inputs.n_beams]
    x = torch.from_numpy(states)
    out = {}
    for c in cs:
        a = actions_at(actor, x, c).numpy().astype(np.float64)
        out[c] = {"v": a[:, 0], "w": a[:, 1],
                  "clearance": arc_clearance(scan, a[:, 0], a[:, 1], angles,
                                             actor.inputs.max_range, robot_radius)}
    return out


def nearest_uncertainty(actor: Any, states: np.ndarray) -> np.ndarray:
    """sigma_bar_z (eq. 6, as predicted: c = 1) of the beam with the nearest reading, ``[S]``."""
    import torch

    from policies.layouts import uncertainty_layout
    from policies.mapping import normalised_uncertainty

    layout = uncertainty_layout(actor.inputs.n_beams)
    nearest = states[:, layout["scan"]].argmin(axis=1)
    sigma = states[np.arange(len(states)), layout["uncertainty"].start + nearest]
    lo, hi = actor.inputs.sigma_lo.cpu(), actor.inputs.sigma_hi.cpu()
    return normalised_uncertainty(torch.from_numpy(sigma), lo, hi).numpy()


def bins(nearest_m: np.ndarray, uncertainty: np.ndarray) -> list[tuple[str, str, np.ndarray]]:
    """(group, label, mask) of every bin: ``all``; ``nearest reading`` over
    :data:`READING_BINS` (m, half-open); ``uncertainty at nearest`` in terciles of
    ``uncertainty`` over the states ([q0, q1/3), [q1/3, q2/3), [q2/3, q1]; ties at an edge go to
    the upper bin, so the bins need not hold a third each)."""
    out = [("all", "all", np.ones(len(nearest_m), bool))]
    for lo, hi in zip(READING_BINS[:-1], READING_BINS[1:]):
        out.append(("nearest reading", f"[{lo:g}, {hi:g}) m",
                    (nearest_m >= lo) & (nearest_m < hi)))
    if len(uncertainty):
        q = np.quantile(uncertainty, [0.0, 1 / 3, 2 / 3, 1.0])
        which = np.searchsorted(q[1:3], uncertainty, side="right")
        for k, name in enumerate(("low", "middle", "high")):
            label = f"{name} [{q[k]:.3f}, {q[k + 1]:.3f}{']' if k == 2 else ')'}"
            out.append(("uncertainty at nearest", label, which == k))
    return out


def _stats(r: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, float | None]:
    if not mask.any():
        return {"mean_v": None, "mean_abs_w": None, "median_clearance_m": None}
    return {"mean_v": float(r["v"][mask].mean()),
            "mean_abs_w": float(np.abs(r["w"][mask]).mean()),
            "median_clearance_m": float(np.median(r["clearance"][mask]))}


def table_rows(resp: dict[float, dict[str, np.ndarray]],
               bin_list: list[tuple[str, str, np.ndarray]]) -> list[dict[str, Any]]:
    """One row per bin and c: group, bin, states, c, mean_v, mean_abs_w, median_clearance_m
    (None for an empty bin)."""
    return [{"group": group, "bin": label, "states": int(mask.sum()), "c": c,
             **_stats(resp[c], mask)}
            for group, label, mask in bin_list for c in resp]


def near_summary(resp: dict[float, dict[str, np.ndarray]], near: np.ndarray) -> dict[str, Any]:
    """The issue's two numbers at the states ``near`` (a reading under 1 m), with their inputs."""
    v = {c: (float(r["v"][near].mean()) if near.any() else math.nan) for c, r in resp.items()}
    m = {c: (float(np.median(r["clearance"][near])) if near.any() else math.nan)
         for c, r in resp.items()}
    return {"near_m": NEAR_M, "near_states": int(near.sum()),
            **relative_changes(v, m),
            "mean_v": {f"{c:g}": v[c] for c in resp},
            "median_clearance_m": {f"{c:g}": m[c] for c in resp}}


# ------------------------------------------------------------------------------ outputs
def _finite(obj: Any) -> Any:
    """``obj`` with every non-finite float as None (strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, spec)


def write_table(path: Path, report: dict[str, Any]) -> Path:
    """``table.md``: the summary at states under 1 m, then one row per bin and c."""
    s = report["summary"]
    lines = [f"# Uncertainty sensitivity of {report['policy_file']}", "",
             f"{report['states']} states (of {report['states_collected']}) from "
             f"{report['config']['episodes']} episodes of "
             f"{report['config']['env']['scenario']}, seeds "
             f"{report['seeds'][0]}..{report['seeds'][-1]}; deterministic actions, uncertainty "
             f"input times c (0 over-confident, 1 balanced, 2 over-conservative).", "",
             f"At the {s['near_states']} states with a reading under {s['near_m']:g} m, "
             f"c = 0 -> 2: speed {_fmt(s['speed_change'], '+.1%')}, clearance "
             f"{_fmt(s['clearance_change'], '+.1%')}: "
             f"{'cautious' if s['cautious'] else 'not cautious'} (a 10 % fall of speed or rise "
             f"of clearance).", "",
             "| group | bin | states | c | mean v (m/s) | mean abs w (rad/s) | "
             "median clearance (m) |", "|---|---|---|---|---|---|---|"]
    for r in report["rows"]:
        lines.append(f"| {r['group']} | {r['bin']} | {r['states']} | {r['c']:g} | "
                     f"{_fmt(r['mean_v'], '.3f')} | {_fmt(r['mean_abs_w'], '.3f')} | "
                     f"{_fmt(r['median_clearance_m'], '.3f')} |")
    path.write_text("\n".join(lines) + "\n")
    return path


def plot_probe(rows: list[dict[str, Any]], path: Path, title: str = "") -> Path:
    """``probe.png``: mean v and median clearance against c, one line per nearest-reading bin
    (and all states, dashed)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.4), layout="constrained")
    axes = fig.subplots(1, 2)
    groups = [("all", "all")] + sorted({(r["group"], r["bin"]) for r in rows
                                        if r["group"] == "nearest reading"},
                                       key=lambda gb: float(gb[1][1:].split(",")[0]))
    for group, label in groups:
        sel = [r for r in rows if (r["group"], r["bin"]) == (group, label)]
        if not sel or sel[0]["states"] == 0:
            continue
        style = {"color": "black", "linestyle": "--"} if group == "all" else {"marker": "o"}
        name = f"{label} ({sel[0]['states']})"
        for ax, key in zip(axes, ("mean_v", "median_clearance_m")):
            ax.plot([r["c"] for r in sel], [r[key] for r in sel], label=name, **style)
    axes[0].set_ylabel("mean v (m/s)")
    axes[1].set_ylabel("median clearance along 1 s arc (m)")
    for ax in axes:
        ax.set_xlabel("c (uncertainty input x c)")
        ax.grid(alpha=0.3)
    axes[1].legend(title="nearest reading (states)", fontsize=7, title_fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=120)
    return path


# ------------------------------------------------------------------------------ probe
def _check_args(args: ProbeArgs) -> tuple[float, ...]:
    for name in ("episodes", "max_states", "torch_threads"):
        value = getattr(args, name)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return check_cs(args.cs)


def default_out(args: ProbeArgs, path: Path) -> Path:
    """``runs/probe/<run folder name>-<scenario>-seed<seed>-<time>``."""
    label = path.parent.name or path.stem
    return Path("runs/probe") / (f"{label}-{args.env.scenario}-seed{args.seed}-"
                                 f"{time.strftime('%Y%m%d-%H%M%S')}")


def _make_env(args: ProbeArgs, actor: Any, predictor: Any, source: str) -> Any:
    from policies.learned import LearnedPolicy

    env = make_env(args.env)
    check_policy_fits(LearnedPolicy(actor, predictor), env, source)
    return env


def probe(args: ProbeArgs) -> ProbeResult:
    """Measure the uncertainty sensitivity of ``args.policy`` (see the module docstring) and
    write probe.json, table.md and probe.png to ``args.out`` (default: :func:`default_out`)."""
    import torch

    start = time.perf_counter()
    cs = _check_args(args)
    threads = torch.get_num_threads()
    torch.set_num_threads(args.torch_threads)
    try:
        actor, predictor, path = load_uncertainty_policy(args.policy, args.device)
        env = _make_env(args, actor, predictor, str(path))
        base = env.unwrapped
        angles, radius = np.asarray(base.lidar.angles), float(base.robot_radius)
        seeds = [args.seed + k for k in range(args.episodes)]
        collected = collect_states(env, actor, predictor, seeds)
        env.close()
        states = subsample(collected, args.max_states, args.seed)
        resp = responses(actor, states, cs, angles, radius)
        nearest = states[:, :actor.inputs.n_beams].min(axis=1)
        rows = table_rows(resp, bins(nearest, nearest_uncertainty(actor, states)))
    finally:
        torch.set_num_threads(threads)
    report = {"policy_file": str(path), "actor": actor.config(), "seeds": seeds,
              "states": len(states), "states_collected": len(collected), "cs": list(cs),
              "summary": near_summary(resp, nearest < NEAR_M), "rows": rows,
              "horizon_s": HORIZON_S, "arc_dt": ARC_DT, "robot_radius": radius,
              "reading_bins_m": list(READING_BINS),
              "config": {k: (str(v) if isinstance(v, Path) else v)
                         for k, v in asdict(args).items()},
              "wall_s": time.perf_counter() - start}
    out = Path(args.out) if args.out is not None else default_out(args, path)
    out.mkdir(parents=True, exist_ok=True)
    table = write_table(out / "table.md", report)
    title = f"{path} on {args.env.scenario}, {len(states)} states"
    figure = plot_probe(rows, out / "probe.png", title)
    # last and atomically: a probe.json means a finished probe (the study skips it then)
    json_path = write_text_atomic(out / "probe.json",
                                  json.dumps(_finite(report), indent=2, allow_nan=False) + "\n")
    return ProbeResult(rows, report["summary"], len(states), out, json_path, table, figure)


def main(args: ProbeArgs) -> ProbeResult:
    """``uncertain-crowd probe``: run :func:`probe` and print the summary and the output
    folder."""
    result = probe(args)
    s = result.summary
    print(f"{result.n_states} states; at the {s['near_states']} with a reading under "
          f"{s['near_m']:g} m, c = 0 -> 2: speed {_fmt(s['speed_change'], '+.1%')}, clearance "
          f"{_fmt(s['clearance_change'], '+.1%')} "
          f"({'cautious' if s['cautious'] else 'not cautious'})")
    print(f"Output folder: {result.out.resolve()}")
    return result


__all__ = ["ARC_DT", "DEFAULT_CS", "HORIZON_S", "NEAR_M", "READING_BINS", "ProbeArgs",
           "ProbeResult", "actions_at", "arc_clearance", "arc_positions", "bins", "check_cs",
           "collect_states", "main", "probe", "relative_changes", "scale_uncertainty",
           "sensitivity", "subsample"]
