"""The study's report: tables over training seeds, verdicts, the sweep figure (``REPORT.md``,
``sweep.png``, ``cells.csv`` in the study folder; see :mod:`trainers.study.runner`).

Over seeds: the mean, each seed's value, and a 95 % Student-t interval of the mean (``n - 1``
degrees of freedom; none for one seed). Inside a seed: the robot-episode Wilson intervals of
``trainers.evaluation.evaluate`` (in ``cells.csv``). Comparisons between variants are paired by
training seed: the interval is the t-interval of the per-seed differences.
"""

from __future__ import annotations

import csv
import math
import platform
import time
from pathlib import Path
from typing import Any

from trainers.common.hardware import cpu_model
from trainers.evaluation.behaviours import (
    encounter_holds,
    narrow_corridor_holds,
    uncertain_corridor_holds,
)
from trainers.evaluation.malfunctions import MALFUNCTIONS
from trainers.study.config import (
    BEHAVIOURS,
    CHECKPOINTS,
    INVOCATIONS,
    SCENE_METRICS,
    StudyArgs,
    baseline_for,
    cell_name,
    is_uncertainty_aware,
    made_from,
    modes_of,
    scene_cell_name,
)
from trainers.study.data import gather, success
from trainers.study.few_seeds import plot_profiles, resilience_section

#: t_{0.975, df} for df = 1 .. 30 (two-sided 95 %); beyond, the normal 1.96 is within 4 %
T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042)
CAUTION = 0.10  # cautious: speed falls or clearance grows by at least 10 % from c = 0 to 2
TARGET_SUCCESS = 0.95


def t_interval(values: list[float]) -> tuple[float, float | None, float | None]:
    """(mean, low, high): the 95 % Student-t interval of the mean (None, None for one value)."""
    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, None, None
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = (T975[n - 2] if n - 1 <= len(T975) else 1.96) * sd / math.sqrt(n)
    return mean, mean - half, mean + half


def pct(x: float | None, signed: bool = False) -> str:
    return "-" if x is None else (f"{100 * x:+.1f} %" if signed else f"{100 * x:.1f} %")


def over_seeds(values: list[float], signed: bool = False) -> str:
    """``mean [low, high] (v0 / v1 / ...)`` in per cent."""
    mean, lo, hi = t_interval(values)
    ci = "" if lo is None else f" [{pct(lo, signed)}, {pct(hi, signed)}]"
    return f"{pct(mean, signed)}{ci} ({' / '.join(pct(v, signed) for v in values)})"


# ------------------------------------------------------------------------------ sections
def training_section(args: StudyArgs, data: dict[str, Any]) -> list[str]:
    ways = {data["selection"][v, s] for v in args.variants for s in args.seeds} - {None}
    lines = ["## Training budgets", ""]
    if len(ways) == 1:
        lines += [f"In-training evaluations (held-out seeds; they select best_policy.pt): "
                  f"{ways.pop()}.", ""]
    lines += ["| variant | seed | episodes | updates | training (min) | precision | evaluated "
              "actor |", "|---|---|---|---|---|---|---|"]
    for v in args.variants:
        for s in args.seeds:
            b = data["runs"][v, s]
            cols = ("- | - | - | -" if b is None else
                    f"{b['episodes']} | {b['updates']:,} | {b['minutes']:.1f} | {b['precision']}")
            lines.append(f"| {v} | {s} | {cols} | {evaluated_actor(args, data, v, s)} |")
    lines += precision_text(data)
    if len(ways) > 1:
        lines += ["", "In-training evaluations (they select best_policy.pt): " + "; ".join(
            f"{v} seed {s}: {data['selection'][v, s]}" for v in args.variants
            for s in args.seeds if data["selection"][v, s] is not None) + "."]
    return lines + [""]


def precision_text(data: dict[str, Any]) -> list[str]:
    """A warning where the runs were trained in more than one precision (a study made before
    the study pinned one, or of runs copied together): their differences are not the seeds'
    alone."""
    runs = {(v, s): b["precision"] for (v, s), b in data["runs"].items() if b is not None}
    kinds = sorted({p for p in runs.values() if p is not None})
    if len(kinds) < 2:
        return []
    rare = min(kinds, key=lambda k: sum(p == k for p in runs.values()))
    named = ", ".join(f"{v} seed {s}" for (v, s), p in runs.items() if p == rare)
    return ["", f"**The runs were not all trained alike**: {rare} for {named}; "
            f"{' and '.join(k for k in kinds if k != rare)} for the others. Differences between "
            f"these runs are not the seeds' alone.", ""]


def evaluated_actor(args: StudyArgs, data: dict[str, Any], v: str, s: int) -> str:
    """Which actor of the run the cells evaluate: the last, or the selected one with its
    in-training success."""
    b = data["runs"][v, s]
    if args.checkpoint == "last":
        return "-" if b is None else f"last (after episode {b['episodes']})"
    a = data["actors"][v, s]
    if a is None or a["episode"] is None:
        return "-"
    rate = "" if a["success"] is None else (f", in-training success {pct(a['success'])}"
                                            f" of {a['robot_episodes']} robot-episodes")
    return f"best: after episode {a['episode']}{rate}"


def full_fov_section(args: StudyArgs, data: dict[str, Any]) -> list[str]:
    title = f"## Full field of view ({args.repeats} repeats x {args.n_robots} robots per seed)"
    lines = [title,
             "", "Success: seed mean [95 % t-interval over seeds, not clipped to 0-100 %] "
             "(per seed).", "",
             "| variant | success | collision | stuck | every seed >= 95 % |",
             "|---|---|---|---|---|"]
    for v in args.variants:
        cells = [data["cells"].get((v, s, "full")) for s in args.seeds]
        if any(c is None for c in cells):
            lines.append(f"| {v} | not evaluated yet | | | |")
            continue
        rate = {k: [c["rates"][k]["rate"] for c in cells] for k in ("success", "collision",
                                                                      "stuck")}
        ok = "yes" if min(rate["success"]) >= TARGET_SUCCESS else "no"
        mean = {k: pct(t_interval(x)[0]) for k, x in rate.items()}
        lines.append(f"| {v} | {over_seeds(rate['success'])} | {mean['collision']} | "
                     f"{mean['stuck']} | {ok} |")
    return lines + [""]


def sensitivity_section(args: StudyArgs, data: dict[str, Any]) -> list[str]:
    lines = ["## Uncertainty sensitivity (trainers.evaluation.probe, states with a reading "
             "under 1 m)", "",
             "Change from c = 0 to c = 2 of the mean commanded speed and of the median clearance "
             "along the next 1 s of the commanded arc; cautious = speed falls by at least 10 % or "
             "clearance grows by at least 10 %.", "",
             "| variant | speed change | clearance change | cautious on every seed |",
             "|---|---|---|---|"]
    for v in [v for v in args.variants if (v, args.seeds[0]) in data["probes"]]:
        probes = [data["probes"][v, s] for s in args.seeds]
        if any(p is None for p in probes):
            lines.append(f"| {v} | not probed yet | | |")
            continue
        cautious = all(p["speed_change"] <= -CAUTION or p["clearance_change"] >= CAUTION
                       for p in probes)
        lines.append(f"| {v} | {over_seeds([p['speed_change'] for p in probes], True)} | "
                     f"{over_seeds([p['clearance_change'] for p in probes], True)} | "
                     f"{'yes' if cautious else 'no'} |")
    return lines + [""]


def sweep_section(args: StudyArgs, data: dict[str, Any]) -> list[str]:
    """Per malfunction: success by FOV and variant, and the central claim's verdict."""
    aware = [v for v in args.variants if is_uncertainty_aware(v)]
    lines = [f"## Sensor malfunction sweep ({args.sweep_repeats} repeats x {args.n_robots} "
             "robots per seed and cell)", "",
             "Success: seed mean [95 % t-interval over seeds, not clipped to 0-100 %] (per seed). "
             "Claim (paper V-D): the "
             "uncertainty-aware policy's seed-mean success is at least that of the baseline "
             "trained on the same scenes (`baseline` for the paper set, `baseline_hazards` for "
             "the hazards set) at every effective FOV.", ""]
    for m in args.malfunctions:
        kind, fill = MALFUNCTIONS[m]
        lines += [f"### {m}: blind beams " + (f"read {fill:g} m" if kind == "fill" else kind), "",
                  "| FOV (deg) | " + " | ".join(args.variants) + " |",
                  "|---|" + "---|" * len(args.variants)]
        for f in args.fovs_deg:
            row = [success(data, v, args.seeds, cell_name(m, f)) for v in args.variants]
            lines.append(f"| {f:g} | " + " | ".join("-" if r is None else over_seeds(r)
                                                     for r in row) + " |")
        lines += [""] + [claim_line(args, data, m, v) for v in aware
                         if baseline_for(v) in args.variants] + [""]
    return lines


def central_claim(args: StudyArgs, data: dict[str, Any], m: str,
                  v: str) -> tuple[str, str]:
    """The central claim for variant ``v`` under malfunction ``m``, ``(verdict, the numbers)``:
    holds when its seed-mean success is at least that of the baseline trained on the same scenes
    (:func:`baseline_for`) at every FOV; "not informative" when every value is 0 (the claim is
    then empty); the numbers say whether the paired interval at the worst FOV excludes 0."""
    worst: tuple[float, list[float]] | None = None
    values: list[float] = []
    base = baseline_for(v)
    for f in args.fovs_deg:
        a = success(data, v, args.seeds, cell_name(m, f))
        b = success(data, base, args.seeds, cell_name(m, f))
        if a is None or b is None:
            return "not measured yet", ""
        values += a + b
        diff = [x - y for x, y in zip(a, b)]
        if worst is None or t_interval(diff)[0] < t_interval(worst[1])[0]:
            worst = (f, diff)
    if not any(values):
        return "not informative", "0 % success for both at every FOV"
    assert worst is not None  # values is not empty, so the loop ran and set it
    f, diff = worst
    mean, lo, hi = t_interval(diff)  # lo and hi are None together
    resolved = "" if lo is None or hi is None or lo > 0 or hi < 0 else "; the interval includes 0"
    return ("holds" if mean >= 0 else "does not hold",
            f"smallest seed-mean difference at FOV {f:g} deg: {over_seeds(diff, True)}{resolved}")


def claim_line(args: StudyArgs, data: dict[str, Any], m: str, v: str) -> str:
    """:func:`central_claim` as a line of the report."""
    verdict, numbers = central_claim(args, data, m, v)
    return f"- {v} vs {baseline_for(v)}: " + (f"**{verdict}** ({numbers})." if numbers else
                                               f"{verdict}.")


def scene_values(data: dict[str, Any], v: str, seeds: tuple[int, ...], cell: str,
                 key: str) -> list[float] | None:
    """Per-seed values of a behaviour metric (None while a cell is missing or a value is not
    measured, e.g. a time to goal without arrivals)."""
    out = [data["scenes"].get((v, s, cell)) for s in seeds]
    if any(c is None or c.get(key) is None for c in out):
        return None
    values = [float(c[key]) for c in out]
    return None if any(math.isnan(x) for x in values) else values


def _mean_text(values: list[float] | None, unit: str) -> str:
    if values is None:
        return "-"
    if unit == "%":
        return over_seeds(values)
    return f"{sum(values) / len(values):.2f} {unit} ({' / '.join(f'{x:.2f}' for x in values)})"


def behaviour_section(args: StudyArgs, data: dict[str, Any]) -> list[str]:
    """Per scene: rates and the scene's metric by variant and mode, and the paper's claim."""
    lines = [f"## Behaviours (paper V-B; one robot, {args.behaviour_repeats} repeats per seed "
             "and cell)", "", "Seed mean (per seed). Encounter: the mean over repeats of the "
             "minimum centre distance to the obstacle. Narrow corridor: the share of repeats in "
             "which the robot entered the corridor. Uncertain corridor: the mean over repeats "
             "of the minimum clearance from the noisy pillars (distance minus the robot's "
             "radius).", ""]
    for b in args.behaviours:
        scenario, options = BEHAVIOURS[b]
        metric, unit = SCENE_METRICS[scenario]
        lines += [f"### {b}: `{scenario}` {options}", "",
                  f"| policy | success | collision | stuck | time to goal | {metric} |",
                  "|---|---|---|---|---|---|"]
        for v in args.variants:
            for mode in modes_of(v):
                cell = scene_cell_name(b, mode)
                vals = [scene_values(data, v, args.seeds, cell, k) for k in
                        ("success", "collision", "stuck", "time_to_goal_s", metric)]
                lines.append(f"| {v}" + (f" ({mode})" if mode else "") + " | " + " | ".join(
                    _mean_text(x, u) for x, u in zip(vals, ("%", "%", "%", "s", unit))) + " |")
        lines += [""] + [scene_claim_line(args, data, b, v) for v in args.variants
                         if is_uncertainty_aware(v)] + [""]
    return lines


def scene_claim(args: StudyArgs, data: dict[str, Any], b: str, v: str) -> tuple[str, str]:
    """The paper's claim for a scene on seed means, ``(verdict, the numbers)``, by the criteria
    of trainers.reproduce.runner: encounter, the over-conservative mode keeps more distance than the
    balanced one and the over-confident one is hit; narrow corridor, the over-confident mode
    arrives sooner than the balanced one, the balanced one arrives (seed-mean success above 0;
    if not, the claim does not hold) and the over-conservative one mostly stays out;
    uncertain corridor, the balanced mode keeps more clearance from the noisy pillars than the
    over-confident one."""
    def mean(mode: str, key: str) -> float | None:
        x = scene_values(data, v, args.seeds, scene_cell_name(b, mode), key)
        return None if x is None else sum(x) / len(x)

    scenario = BEHAVIOURS[b][0]
    if scenario == "encounter":
        d_c, d_b = mean("over_conservative", "min_distance_m"), mean("balanced", "min_distance_m")
        hit = mean("over_confident", "collision")
        if d_c is None or d_b is None or hit is None:
            return "not measured", ""
        return ("holds" if encounter_holds(d_c, d_b, hit) else "does not hold",
                f"over-conservative keeps {d_c:.2f} m vs balanced {d_b:.2f} m; over-confident "
                f"collision {pct(hit)}")
    if scenario == "uncertain_corridor":
        c_b = mean("balanced", "clearance_noisy_m")
        c_oc = mean("over_confident", "clearance_noisy_m")
        reached = [mean(mode, "signed_mean_x_m") for mode in ("balanced", "over_confident")]
        if c_b is None or c_oc is None or None in reached:
            return "not measured", "a mode never reached the corridor on some seed"
        return ("holds" if uncertain_corridor_holds(c_b, c_oc) else "does not hold",
                f"clearance from the noisy pillars balanced {c_b:.2f} m vs over-confident "
                f"{c_oc:.2f} m; mean x in the corridor, > 0 away from the noisy row: balanced "
                f"{reached[0]:+.2f} m, over-confident {reached[1]:+.2f} m")
    arrived, entered = mean("balanced", "success"), mean("over_conservative", "entered_rate")
    if arrived is None or entered is None:
        return "not measured", ""
    t_oc, t_b = mean("over_confident", "time_to_goal_s"), mean("balanced", "time_to_goal_s")
    ok = narrow_corridor_holds(t_oc, t_b, arrived, entered)
    if arrived == 0:  # the balanced mode does not get through: the claim fails, whatever else
        return "does not hold", (f"the balanced mode never arrives; over-conservative entered "
                                 f"{pct(entered)}")
    if ok is None:
        return "not measured", ("balanced success " + pct(arrived) + ", but the over-confident "
                                "or the balanced mode never arrived on some seed: no time to "
                                "compare")
    return ("holds" if ok else "does not hold",
            f"time to goal over-confident {t_oc:.2f} s vs balanced {t_b:.2f} s; balanced success "
            f"{pct(arrived)}; over-conservative entered {pct(entered)}")


def scene_claim_line(args: StudyArgs, data: dict[str, Any], b: str, v: str) -> str:
    """:func:`scene_claim` as a line of the report."""
    verdict, numbers = scene_claim(args, data, b, v)
    return f"- {v}: **{verdict}**" + (f" ({numbers})." if numbers else ".")


def claims_section(args: StudyArgs, data: dict[str, Any]) -> list[str]:
    """The paper's four claims, a verdict per uncertainty-aware variant and case, computed over
    the training seeds by :func:`central_claim` and :func:`scene_claim` (the numbers are in
    the sections below)."""
    aware = [v for v in args.variants if is_uncertainty_aware(v)]
    if not aware:
        return []
    rows = [("sensor malfunction (V-D)", m,
             [central_claim(args, data, m, v)[0] if baseline_for(v) in args.variants
              else "no baseline in the study" for v in aware]) for m in args.malfunctions]
    rows += [(f"{BEHAVIOURS[b][0].replace('_', ' ')} (V-B)", b,
              [scene_claim(args, data, b, v)[0] for v in aware]) for b in args.behaviours]
    return ["## The paper's four claims", "",
            "Verdicts over the training seeds (seed means; the numbers and intervals are in the "
            "sections below). Sensor malfunction: the uncertainty-aware policy's success is at "
            "least its baseline's at every FOV of the sweep. Encounter: the over-conservative "
            "mode keeps more distance than the balanced one, and the over-confident one is "
            "hit. Narrow corridor: the over-confident mode arrives sooner than the balanced "
            "one, the balanced one arrives, and the over-conservative one enters in fewer than "
            "half the repeats. "
            "Uncertain corridor: the balanced mode keeps more clearance from the noisy pillars "
            "than the over-confident one.", "",
            "| claim | case | " + " | ".join(aware) + " |", "|---|---|" + "---|" * len(aware)] + \
        [f"| {claim} | {case} | " + " | ".join(verdicts) + " |" for claim, case, verdicts in rows] \
        + [""]


def write_cells_csv(args: StudyArgs, data: dict[str, Any]) -> None:
    with open(args.out / made_from(args, "cells.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["variant", "seed", "cell", "robot_episodes", "success", "success_lo",
                    "success_hi", "collision", "stuck"])
        for (v, s, cell), c in sorted(data["cells"].items(), key=lambda kv: str(kv[0])):
            if c is not None:
                r = c["rates"]
                w.writerow([v, s, cell, c["robot_episodes"], r["success"]["rate"],
                            *r["success"]["ci95"], r["collision"]["rate"], r["stuck"]["rate"]])


def plot_sweep(args: StudyArgs, data: dict[str, Any]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(args.malfunctions)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.2), sharey=True, squeeze=False)
    fovs = [180.0, *args.fovs_deg]
    for ax, m in zip(axes[0], args.malfunctions):
        for v in args.variants:
            per_fov = [success(data, v, args.seeds, "full" if f == 180 else cell_name(m, f))
                       for f in fovs]
            xs = [f for f, r in zip(fovs, per_fov) if r is not None]
            rs = [r for r in per_fov if r is not None]
            if not rs:
                continue
            line = ax.plot(xs, [sum(r) / len(r) for r in rs], marker="o", label=v)[0]
            for x, r in zip(xs, rs):
                ax.scatter([x] * len(r), r, s=8, color=line.get_color(), alpha=0.5)
        ax.set_title(m, fontsize=9)
        ax.set_xlabel("effective FOV (deg)")
        ax.invert_xaxis()
    axes[0][0].set_ylabel("success (seed mean; dots: seeds)")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    path = args.out / made_from(args, "sweep.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def read_invocations(folder: Path) -> list[dict[str, str]]:
    """The rows of a study folder's ``invocations.csv`` (none when it has no such file)."""
    path = Path(folder) / INVOCATIONS
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def invocations_text(args: StudyArgs, wall_s: float | None) -> str:
    """The header's line on time: this invocation's, and all recorded ones' (a resumed study's
    wall-clock time is the sum of its invocations')."""
    rows = read_invocations(args.out)
    this = ("this report was rewritten from the folder (`--report-only`)" if wall_s is None else
            f"this command's wall-clock time: {wall_s / 60:.1f} min")
    if not rows:
        return this + " (no invocation recorded in invocations.csv)."
    total = sum(float(r["wall_s"]) for r in rows) / 60.0
    by = {c: sum(float(r["wall_s"]) for r in rows if r["checkpoint"] == c) / 60.0
          for c in dict.fromkeys(r["checkpoint"] for r in rows)}
    return (this + f"; the {len(rows)} invocation{'s' * (len(rows) != 1)} recorded in "
            f"`{INVOCATIONS}` (training and evaluation) took {total:.1f} min in all (" +
            ", ".join(f"{m:.1f} min with --checkpoint {c}" for c, m in by.items()) + ").")


def warm_start_text(args: StudyArgs) -> list[str]:
    """The header's line on the runs' origin with ``--warm-start``: the folder they were forked
    from and the time recorded there (their first episodes were trained there)."""
    if args.warm_start is None:
        return []
    rows = read_invocations(Path(args.warm_start))
    there = (f"{sum(float(r['wall_s']) for r in rows) / 60.0:.1f} min recorded in its "
             f"`{INVOCATIONS}`" if rows else f"no invocation recorded in its `{INVOCATIONS}`")
    return [f"The runs continue those of `{args.warm_start}` (each forked at its last checkpoint "
            f"and trained on here: the time above is the continuation and the cells; the first "
            f"part took {there}).", ""]


def write_report(args: StudyArgs, wall_s: float | None) -> Path:
    """Write the report of ``args``'s folder; ``wall_s`` is this invocation's time (None: the
    report only)."""
    data = gather(args)
    write_cells_csv(args, data)
    plot_sweep(args, data)
    header = [
        "# Study over training seeds", "",
        f"Written {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {cpu_model()} "
        f"({platform.machine()}); " + invocations_text(args, wall_s), "", *warm_start_text(args),
        f"Variants {', '.join(args.variants)}; training seeds {', '.join(map(str, args.seeds))}; "
        f"preset `{args.preset}`" + (f", {args.episodes} episodes" if args.episodes else "") +
        f"; evaluation `sensor_malfunction`, deterministic actions, "
        f"{'final policies' if args.checkpoint == 'last' else 'best checkpoints'} "
        f"({CHECKPOINTS[args.checkpoint][0]}).",
        "", f"![sweep]({made_from(args, 'sweep.png')})", ""]
    plot_profiles(args, data)
    text = header + training_section(args, data) + full_fov_section(args, data) + \
        resilience_section(args, data) + sensitivity_section(args, data) + \
        claims_section(args, data) + sweep_section(args, data) + behaviour_section(args, data)
    path = args.out / made_from(args, "REPORT.md")
    path.write_text("\n".join(text) + "\n")
    return path


__all__ = ["T975", "central_claim", "claims_section", "over_seeds",
           "scene_claim", "t_interval", "write_report"]
