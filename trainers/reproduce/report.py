"""The report of ``uncertain-crowd reproduce``: the verdict on each of the paper's claims
computed from the numbers (:func:`claims`), the paper's figures (Fig. 9 :func:`plot_sweep`,
Fig. 6 :func:`plot_trajectories`) and ``REPORT.md`` (:func:`write_report`)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from trainers.evaluation.behaviours import (
    BEHAVIOURS,
    MODE_COLOURS,
    MODES,
    encounter_holds,
    narrow_corridor_holds,
    path_of,
    uncertain_corridor_holds,
)
from trainers.reproduce.protocol import (
    BEHAVIOUR_OPTIONS,
    CLAIMS,
    EVAL_SEED,
    FOVS_DEG,
    SECTIONS,
    Budget,
)

if TYPE_CHECKING:
    from trainers.evaluation.evaluate import Evaluation


# ------------------------------------------------------------------------------ claims
def _verdict(ok: bool | None) -> str:
    return "not measured" if ok is None else ("held" if ok else "did not hold")


def _sensor_malfunction_claim(sweep: dict[str, dict[float, dict[str, Any]]]
                              ) -> tuple[str, str]:
    ours, base = sweep.get("uncertainty"), sweep.get("baseline")
    if not (ours and base and all(f in ours and f in base for f in FOVS_DEG)):
        return _verdict(None), "sweep incomplete"
    gap_s = {f: ours[f]["success"] - base[f]["success"] for f in FOVS_DEG}
    gap_c = {f: base[f]["collision"] - ours[f]["collision"] for f in FOVS_DEG}
    beats = all(gap_s[f] > 0 and gap_c[f] > 0 for f in FOVS_DEG)
    grows = gap_s[60.0] > gap_s[180.0]
    stuck = ours[60.0]["stuck"] > base[60.0]["stuck"]
    return _verdict(beats and grows and stuck), (
        "success gap ours - baseline by FOV: "
        + ", ".join(f"{f:g}: {gap_s[f]:+.1%}" for f in FOVS_DEG)
        + "; collision gap baseline - ours: "
        + ", ".join(f"{f:g}: {gap_c[f]:+.1%}" for f in FOVS_DEG)
        + f"; beats at every FOV: {beats}; gap grows (60 vs 180): {grows}; stuck at 60 "
          f"ours {ours[60.0]['stuck']:.1%} vs baseline {base[60.0]['stuck']:.1%}: {stuck}")


def _encounter_claim(e: dict[str, dict[str, Any]]) -> tuple[str, str]:
    if not all(m in e for m in MODES):
        return _verdict(None), "encounter not evaluated"
    more = e["over_conservative"]["min_distance_m"] > e["balanced"]["min_distance_m"]
    hit = e["over_confident"]["collision"] > 0
    return _verdict(encounter_holds(e["over_conservative"]["min_distance_m"],
                                    e["balanced"]["min_distance_m"],
                                    e["over_confident"]["collision"])), (
        f"min distance over-conservative {e['over_conservative']['min_distance_m']:.2f} m vs "
        f"balanced {e['balanced']['min_distance_m']:.2f} m: {more}; over-confident "
        f"collision rate {e['over_confident']['collision']:.0%}: hit {hit}")


def _narrow_corridor_claim(n: dict[str, dict[str, Any]]) -> tuple[str, str]:
    if not all(m in n for m in MODES):
        return _verdict(None), "narrow corridor not evaluated"
    t_oc, t_b = n["over_confident"]["time_to_goal_s"], n["balanced"]["time_to_goal_s"]
    text = (f"time to goal over-confident {t_oc if t_oc is None else round(t_oc, 2)} s vs "
            f"balanced {t_b if t_b is None else round(t_b, 2)} s; balanced success "
            f"{n['balanced']['success']:.0%}; over-conservative entered "
            f"{n['over_conservative']['entered_rate']:.0%} of repeats")
    ok = narrow_corridor_holds(t_oc, t_b, n["balanced"]["success"],
                               n["over_conservative"]["entered_rate"])
    if ok is None:
        return _verdict(None), text + " (over-confident never arrived: its time is not measured)"
    return _verdict(ok), text


def _uncertain_corridor_claim(u: dict[str, dict[str, Any]]) -> tuple[str, str]:
    if not all(m in u for m in ("over_confident", "balanced")):
        return _verdict(None), "uncertain corridor not evaluated"
    c_b, c_oc = u["balanced"]["clearance_noisy_m"], u["over_confident"]["clearance_noisy_m"]
    reached = all(math.isfinite(u[m]["signed_mean_x_m"]) for m in ("over_confident", "balanced"))
    return _verdict(uncertain_corridor_holds(c_b, c_oc) if reached else None), (
        f"clearance from the noisy pillars balanced {c_b:.2f} m vs over-confident "
        f"{c_oc:.2f} m; routes: balanced {u['balanced']['route']}, over-confident "
        f"{u['over_confident']['route']}")


def claims(sweep: dict[str, dict[float, dict[str, Any]]],
           behaviours: dict[str, dict[str, dict[str, Any]]]) -> dict[str, tuple[str, str]]:
    """The paper's four claims, each ``(verdict, the numbers)``; verdict "held", "did not hold"
    or "not measured", computed from the measured rates and metrics."""
    return {"sensor_malfunction": _sensor_malfunction_claim(sweep),
            "encounter": _encounter_claim(behaviours.get("encounter", {})),
            "narrow_corridor": _narrow_corridor_claim(behaviours.get("narrow_corridor", {})),
            "uncertain_corridor": _uncertain_corridor_claim(
                behaviours.get("uncertain_corridor", {}))}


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
            p = path_of(r)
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


_BEHAVIOUR_COLUMNS = {
    "encounter": [("min distance (m)", "min_distance_m", False),
                  ("collision", "collision", True), ("success", "success", True),
                  ("time to goal (s)", "time_to_goal_s", False)],
    "narrow_corridor": [("success", "success", True), ("stuck", "stuck", True),
                        ("collision", "collision", True),
                        ("entered corridor", "entered_rate", True),
                        ("time to goal (s)", "time_to_goal_s", False)],
    "uncertain_corridor": [("route", "route", False),
                           ("signed mean x (m, > 0 away from noisy)", "signed_mean_x_m", False),
                           ("clearance noisy (m)", "clearance_noisy_m", False),
                           ("clearance plain (m)", "clearance_plain_m", False),
                           ("success", "success", True),
                           ("collision", "collision", True)]}
CLAIM_TITLES = {
    "sensor_malfunction": "Ours beats the baseline in success and collision at every FOV, the "
                          "gap grows as the FOV shrinks, at 60 deg ours is stuck more often",
    "encounter": "In encounter the over-conservative mode keeps more distance than the balanced "
                 "one, and the over-confident one is hit",
    "narrow_corridor": "In narrow_corridor over-confident is fastest, balanced still arrives, "
                       "over-conservative stays out",
    "uncertain_corridor": "In uncertain_corridor the balanced mode avoids the noisy obstacles "
                          "that over-confident passes"}


def _protocol_lines(budget: Budget) -> list[str]:
    return [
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


def _sweep_lines(sweep: dict) -> list[str]:
    lines = [f"## {SECTIONS[1]}", "", "| policy | FOV (deg) | success | stuck | collision | "
             "time to goal (s) | robot-episodes |", "|---|---|---|---|---|---|---|"]
    for policy, by_fov in sweep.items():
        for f in sorted(by_fov, reverse=True):
            m = by_fov[f]
            lines.append(f"| {policy} | {f:g} | {_fmt(m['success'], True)} | "
                         f"{_fmt(m['stuck'], True)} | {_fmt(m['collision'], True)} | "
                         f"{_fmt(m['time_to_goal_s'])} | {m['robot_episodes']} |")
    return lines + ["", "![Fig. 9: rates against the effective FOV]"
                        "(figures/sensor_malfunction.png)", ""]


def _behaviour_lines(behaviours: dict) -> list[str]:
    lines = []
    for section, name in zip(SECTIONS[2:5], BEHAVIOURS):
        cols = _BEHAVIOUR_COLUMNS[name]
        lines += [f"## {section}", "", "| mode | " + " | ".join(c[0] for c in cols) + " |",
                  "|---|" + "---|" * len(cols)]
        for mode, m in behaviours.get(name, {}).items():
            lines.append(f"| {mode} | " + " | ".join(_fmt(m[k], p) for _, k, p in cols) + " |")
        lines += ["", f"![{name} trajectories: green over-confident, yellow balanced, red "
                      f"over-conservative](figures/{name}.png)", ""]
    return lines


def write_report(out: Path, header: str, budget: Budget, sweep: dict, behaviours: dict,
                 verdicts: dict[str, tuple[str, str]], commands: list[str]) -> Path:
    """``REPORT.md`` with every section (see :data:`SECTIONS`)."""
    lines = ["# Reproduction of Fan et al. 2020, section V", "", header, ""]
    lines += _protocol_lines(budget) + _sweep_lines(sweep) + _behaviour_lines(behaviours)
    lines += [f"## {SECTIONS[5]}", ""]
    lines += [f"- **{CLAIM_TITLES[key]}**: {verdicts[key][0]}. {verdicts[key][1]}."
              for key in CLAIMS]
    lines += ["", f"## {SECTIONS[6]}", "", "```"] + commands + ["```", ""]
    path = out / "REPORT.md"
    path.write_text("\n".join(lines))
    return path

__all__ = ["claims", "plot_sweep", "plot_trajectories", "write_report"]
