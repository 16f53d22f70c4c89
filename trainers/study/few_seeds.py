"""The study's statistics made for few training seeds (rliable; Agarwal et al. 2021, "Deep RL at
the Edge of the Statistical Precipice") and the resilience verdicts read from them.

- **IQM**: the interquartile mean of the success rates of every (seed, cell) of a group, with
  a 95 % stratified-bootstrap interval (resampling seeds within each cell).
- **Probability of improvement** P(X > Y): the chance that variant X's success on a random seed
  beats variant Y's on a random seed, averaged over the group's cells, with its 95 % interval.
- **Performance profile**: the share of (seed, cell) pairs of the sweep and the generalisation
  set whose success exceeds tau, for tau in [0, 1] (``profiles.png``).

The point estimates are rliable's own (``metrics.aggregate_iqm``,
``metrics.probability_of_improvement``). Their intervals are the stratified percentile bootstrap
that rliable's ``get_interval_estimates`` computes, vectorised here with numpy: through rliable
(which loops in Python over ``arch``'s resamples) one interval took 5 s for an IQM and 15 s for a
probability of improvement of a 10 x 4 matrix on the AMD EPYC, about 75 of them per report;
``tests/test_study_statistics.py`` checks that both give the same intervals. The resamples come
from a ``Generator`` seeded with :data:`BOOTSTRAP_SEED` (no global generator): a rebuilt report
gives the same intervals.

Verdicts (the targets the variants are judged by):

- *resilience*: under each malfunction at FOV 90 and 60 deg, a fault-aware variant's IQM is at
  least the baseline's plus 10 points wherever the baseline is below 90 %, with the lower end of
  the interval of P(fault-aware > baseline) above 0.5; and its IQM is at least the augmented
  baseline's on the malfunction kinds the augmentation left out;
- *generalisation*: on the generalisation set, with and without each malfunction, its IQM is at
  least the baseline's, and at least 85 % with no fault;
- *no clean cost*: every variant's IQM at the full FOV is at least 95 %.

With fewer than :data:`MIN_VERDICT_SEEDS` (5) training seeds a verdict reads "undecided", with the
numbers that would decide it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from trainers.evaluation.malfunctions import MALFUNCTIONS
from trainers.study.config import (
    VARIANTS,
    StudyArgs,
    cell_name,
    generalisation_cell_name,
    made_from,
    sweep_cells,
)

BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0
RESILIENCE_FOVS = (90.0, 60.0)
#: below this many training seeds no verdict is read: the stratified bootstrap resamples each
#: cell's few seeds, and its intervals collapse (two seeds that all favour one variant give
#: P(> baseline) 1.00 [1.00, 1.00]); the targets are judged over ten
MIN_VERDICT_SEEDS = 5


def scores(data: dict[str, Any], v: str, seeds: tuple[int, ...], cells: list[str]
           ) -> np.ndarray | None:
    """Success rates (n_seeds, n_cells) in [0, 1], or None while any cell is missing."""
    out = [[data["cells"].get((v, s, c)) for c in cells] for s in seeds]
    if any(x is None for row in out for x in row):
        return None
    return np.array([[x["rates"]["success"]["rate"] for x in row] for row in out])


def _stratified(matrix: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``BOOTSTRAP_REPS`` resamples (reps, n_seeds, n_cells) of ``matrix``: the seeds drawn with
    replacement within each cell, as rliable's stratified bootstrap draws them."""
    n, k = matrix.shape
    rows = rng.integers(0, n, size=(BOOTSTRAP_REPS, n, k))
    return matrix[rows, np.arange(k)[None, None, :]]


def _percentiles(values: np.ndarray) -> tuple[float, float]:
    lo, hi = np.percentile(values, [2.5, 97.5])
    return float(lo), float(hi)


def iqm(matrix: np.ndarray) -> tuple[float, float, float]:
    """rliable's IQM (``metrics.aggregate_iqm``) and its 95 % stratified-bootstrap percentile
    interval."""
    from rliable import metrics
    from scipy.stats import trim_mean

    rng = np.random.default_rng(BOOTSTRAP_SEED)
    boot = _stratified(np.asarray(matrix, float), rng).reshape(BOOTSTRAP_REPS, -1)
    return (float(metrics.aggregate_iqm(matrix)),
            *_percentiles(trim_mean(boot, proportiontocut=0.25, axis=1)))


def _improvement_of(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    # P(X > Y) per leading index: over cells, the mean of Mann-Whitney U / (n m), ties half
    gt = (x[..., :, None, :] > y[..., None, :, :]).mean(axis=(-3, -2))
    eq = (x[..., :, None, :] == y[..., None, :, :]).mean(axis=(-3, -2))
    return (gt + 0.5 * eq).mean(axis=-1)


def improvement(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """rliable's probability of improvement P(X > Y) (``metrics.probability_of_improvement``)
    and its 95 % stratified-bootstrap percentile interval (X and Y resampled apart)."""
    from rliable import metrics

    rng = np.random.default_rng(BOOTSTRAP_SEED)
    x, y = np.asarray(x, float), np.asarray(y, float)
    boot = _improvement_of(_stratified(x, rng), _stratified(y, rng))
    return (float(metrics.probability_of_improvement(x, y)), *_percentiles(boot))


def groups(args: StudyArgs) -> dict[str, list[str]]:
    """Group name -> its cells: the full FOV, each sweep cell, the generalisation set healthy and
    under each malfunction."""
    out = {"full FOV": [cell_name(None, None)]}
    out.update({f"{m} at {f:g} deg": [cell_name(m, f)] for m, f in sweep_cells(args) if m})
    fov = args.generalisation_fov_deg
    if args.generalisation:
        out["generalisation, no fault"] = [generalisation_cell_name(g, None, fov)
                                           for g in args.generalisation]
        for m in args.generalisation_malfunctions:
            out[f"generalisation, {m} at {fov:g} deg"] = [
                generalisation_cell_name(g, m, fov) for g in args.generalisation]
    return out


def roles(args: StudyArgs) -> tuple[str | None, list[str], list[str]]:
    """(the plain baseline, the fault-aware variants, the augmented unaware baselines) of the
    study; a fault-aware variant trained with augmentation is not one of the baselines. The
    plain baseline is ``baseline`` where the study has it, else its one unaware variant trained
    without augmentation (e.g. ``baseline_timecost``), else None."""
    plain = [v for v in args.variants if VARIANTS[v]["policy"] == "baseline"
             and not VARIANTS[v].get("fault_augmentation")]
    base = "baseline" if "baseline" in plain else plain[0] if len(plain) == 1 else None
    aware = [v for v in args.variants if VARIANTS[v].get("fault_evidence")]
    augmented = [v for v in args.variants if VARIANTS[v].get("fault_augmentation")
                 and VARIANTS[v]["policy"] == "baseline"]
    return base, aware, augmented


def interval_text(t: tuple[float, float, float] | None, pct: bool = True) -> str:
    """``estimate [low, high]``: in % with one decimal (``pct``), else as a probability with
    two; "-" for None."""
    if t is None:
        return "-"
    k = 100.0 if pct else 1.0
    d = 1 if pct else 2
    return f"{k * t[0]:.{d}f} [{k * t[1]:.{d}f}, {k * t[2]:.{d}f}]"


def aggregates(args: StudyArgs, data: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Per group: each variant's IQM triple and its P(> baseline) triple (None when missing)."""
    base, _, _ = roles(args)
    out: dict[str, dict[str, Any]] = {}
    for name, cells in groups(args).items():
        mats = {v: scores(data, v, args.seeds, cells) for v in args.variants}
        row: dict[str, Any] = {"iqm": {v: None if m is None else iqm(m) for v, m in mats.items()},
                               "poi": {}}
        if base is not None and (base_m := mats[base]) is not None:
            row["poi"] = {v: improvement(m, base_m) for v, m in mats.items()
                          if v != base and m is not None}
        out[name] = row
    return out


def verdicts(args: StudyArgs, agg: dict[str, dict[str, Any]]) -> list[str]:
    """One line per target and fault-aware variant (module docstring). With fewer than
    :data:`MIN_VERDICT_SEEDS` training seeds every verdict reads "N seeds, undecided", with the
    numbers that would decide it."""
    base, aware, augmented = roles(args)
    lines = []

    def _verdict(ok: bool | None, detail: str) -> str:
        word = "not measured" if ok is None else ("holds" if ok else "fails")
        n = len(args.seeds)
        if ok is not None and n < MIN_VERDICT_SEEDS:
            word = f"{'one seed' if n == 1 else f'{n} seeds'}, undecided (it would read '{word}')"
        return f"{word} ({detail})" if detail else word

    full = agg.get("full FOV", {}).get("iqm", {})
    low = {v: t[0] for v, t in full.items() if t is not None}
    clean_ok = None if len(low) < len(args.variants) else all(x >= 0.95 for x in low.values())
    lines.append("- No clean cost (every variant's IQM at full FOV >= 95 %): " + _verdict(
        clean_ok, ", ".join(f"{v} {100 * x:.1f} %" for v, x in low.items())))
    for a in aware:
        for m in args.malfunctions:
            for f in [f for f in RESILIENCE_FOVS if f in args.fovs_deg]:
                row = agg.get(f"{m} at {f:g} deg")
                b_t = None if row is None or base is None else row["iqm"].get(base)
                a_t = None if row is None else row["iqm"].get(a)
                p_t = None if row is None else row["poi"].get(a)
                if b_t is None or a_t is None or p_t is None:
                    ok, why = None, ""
                elif b_t[0] >= 0.9:
                    ok, why = True, f"baseline {100 * b_t[0]:.1f} % >= 90 %: no gain asked"
                else:
                    ok = a_t[0] >= b_t[0] + 0.10 and p_t[1] > 0.5
                    why = (f"{100 * (a_t[0] - b_t[0]):+.1f} points over the baseline, "
                           f"P(> baseline) {interval_text(p_t, pct=False)}")
                lines.append(f"- Resilience, {a}, {m} at {f:g} deg: {_verdict(ok, why)}")
        for g in augmented:
            unseen = [m for m in args.malfunctions
                      if MALFUNCTIONS[m][0] not in VARIANTS[g]["fault_augmentation"]]
            for m in unseen:
                for f in [f for f in RESILIENCE_FOVS if f in args.fovs_deg]:
                    row = agg.get(f"{m} at {f:g} deg", {"iqm": {}})["iqm"]
                    ok = None if row.get(a) is None or row.get(g) is None else \
                        row[a][0] >= row[g][0]
                    why = "" if ok is None else f"{100 * (row[a][0] - row[g][0]):+.1f} points"
                    lines.append(f"- Against {g} on a fault it never saw, {a}, {m} at {f:g} deg:"
                                 f" {_verdict(ok, why)}")
        for name, row in agg.items():
            if not name.startswith("generalisation"):
                continue
            a_t, b_t = row["iqm"].get(a), row["iqm"].get(base) if base else None
            ok = None if a_t is None or b_t is None else a_t[0] >= b_t[0] and (
                "no fault" not in name or a_t[0] >= 0.85)
            why = "" if ok is None or b_t is None else (  # b_t is None only where ok is
                f"{100 * a_t[0]:.1f} % against the baseline's {100 * b_t[0]:.1f} %"
                + ("; at least 85 % needed" if "no fault" in name else ""))
            lines.append(f"- Generalisation, {a}, {name[len('generalisation, '):]}: "
                         f"{_verdict(ok, why)}")
    return lines


def resilience_section(args: StudyArgs, data: dict[str, Any]) -> list[str]:
    """The report's section: IQM per group and variant, P(> baseline), the verdicts."""
    agg = aggregates(args, data)
    base, _, _ = roles(args)
    others = [v for v in args.variants if v != base] if base is not None else []
    poi = (f"P(> {base}): the probability that the variant's success on a random seed beats "
           f"the baseline's [95 % interval]" if base is not None else
           "no P(improvement): the study has no one unaware baseline trained without "
           "augmentation to compare with")
    lines = ["## Resilience over training seeds (rliable)", "",
             f"Interquartile mean of success over every (seed, cell) of a group, with its 95 % "
             f"stratified-bootstrap interval ({BOOTSTRAP_REPS} resamples); {poi}. "
             f"Generalisation set: scenes {', '.join(args.generalisation)} "
             f"(families no training set holds), {args.generalisation_repeats} repeats each.", "",
             "| " + " | ".join(["group", *(f"{v} IQM %" for v in args.variants),
                                *(f"P({v} > {base})" for v in others)]) + " |",
             "|---|" + "---|" * (len(args.variants) + len(others))]
    for name, row in agg.items():
        cols = [name, *(interval_text(row["iqm"][v]) for v in args.variants),
                *(interval_text(row["poi"].get(v), pct=False) for v in others)]
        lines.append("| " + " | ".join(cols) + " |")
    lines += ["", "Verdicts:", "", *verdicts(args, agg), "",
              f"![performance profiles]({made_from(args, 'profiles.png')})", ""]
    return lines


def plot_profiles(args: StudyArgs, data: dict[str, Any]) -> Path | None:
    """``profiles.png``: the performance profile of each variant over every sweep and
    generalisation cell (the share of (seed, cell) with success above tau)."""
    import matplotlib.pyplot as plt
    from rliable import library as rly

    cells = [c for name, cs in groups(args).items() if name != "full FOV" for c in cs]
    taus = np.linspace(0.0, 1.0, 101)
    fig, ax = plt.subplots(figsize=(6, 4))
    drawn = False
    for v in args.variants:
        m = scores(data, v, args.seeds, cells)
        if m is None:
            continue
        ax.plot(taus, [rly.run_score_deviation(m, t) for t in taus], label=v)
        drawn = True
    path = args.out / made_from(args, "profiles.png")
    if drawn:
        ax.set_xlabel("success rate tau")
        ax.set_ylabel("share of (seed, cell) with success > tau")
        ax.set_title(f"Performance profiles over {len(cells)} cells x {len(args.seeds)} seeds")
        ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
    plt.close(fig)
    return path if drawn else None


__all__ = ["BOOTSTRAP_REPS", "aggregates", "groups", "improvement", "interval_text", "iqm",
           "plot_profiles", "resilience_section", "roles", "scores", "verdicts"]
