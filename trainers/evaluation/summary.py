"""The numbers and the figure of an evaluation (:mod:`trainers.evaluation.evaluate`): outcome
counts and rates per robot-episode with 95 % Wilson intervals, the time to goal of the successful
ones, a bar chart of the three rates, and the seed range a summary records.
"""

from __future__ import annotations

from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from trainers.common.stats import wilson_interval

if TYPE_CHECKING:
    from matplotlib.figure import Figure

OUTCOMES = ("success", "collision", "stuck")
MALFUNCTION_FILL_M = 0.1  # paper V-D: "set to a small value (0.1 m)"; --malfunction-fill-m


def summarise(rows: list[dict[str, Any]], z: float = 1.96) -> dict[str, Any]:
    """Counts, rates with Wilson intervals (``ci95``: [low, high] at ``z``) and the time to goal
    of the successful ones, over robot-episode ``rows`` (dicts with ``outcome`` and ``time_s``)."""
    n = len(rows)
    if n == 0:
        raise ValueError("no robot-episodes to summarise")
    unknown = {r["outcome"] for r in rows} - set(OUTCOMES)
    if unknown:
        raise ValueError(f"unknown outcomes {sorted(unknown)}; valid outcomes: {list(OUTCOMES)}")
    counts = {o: sum(r["outcome"] == o for r in rows) for o in OUTCOMES}
    rates = {o: {"count": c, "rate": c / n, "ci95": list(wilson_interval(c, n, z))}
             for o, c in counts.items()}
    times = np.array([r["time_s"] for r in rows if r["outcome"] == "success"], np.float64)
    time_to_goal = {
        "n": int(len(times)),
        "mean_s": float(times.mean()) if len(times) else None,
        "std_s": float(times.std(ddof=1)) if len(times) > 1 else None,
        "median_s": float(np.median(times)) if len(times) else None,
    }
    return {"robot_episodes": n, "counts": counts, "rates": rates, "time_to_goal_s": time_to_goal}


def plot_outcome_rates(summary: dict[str, Any], path: str | Path | IO[bytes] | None = None
                       ) -> Figure:
    """Bar chart of the success, collision and stuck rates with their 95 % Wilson intervals;
    saved to ``path`` (a file name, or a binary file open for writing) when given."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.5, 3.2), layout="constrained")
    ax = fig.add_subplot()
    rates = summary["rates"]
    values = np.array([rates[o]["rate"] for o in OUTCOMES])
    ci = np.array([rates[o]["ci95"] for o in OUTCOMES])
    err = np.stack([values - ci[:, 0], ci[:, 1] - values]).clip(min=0)
    ax.bar(OUTCOMES, values, yerr=err, capsize=6, color=["tab:green", "tab:red", "tab:orange"])
    for i, v in enumerate(values):
        ax.text(i, ci[i, 1] + 0.02, f"{v:.0%}", ha="center", va="bottom", fontsize=8)
    ax.set_ylim(0, 1.12)
    ax.set_ylabel("rate per robot-episode")
    label = summary.get("policy_kind") or summary.get("policy", "")
    if summary.get("mode"):
        label += f" ({summary['mode']})"
    fov = summary.get("effective_fov_deg")
    title = f"{label} on {summary.get('scenario', '')}" + (f", FOV {fov:g} deg" if fov else "")
    fill = summary.get("malfunction_fill_m")
    if fov and fill is not None and fill != MALFUNCTION_FILL_M:
        title += f" (blind beams {fill:g} m)"
    if fov and summary.get("malfunction") not in (None, "fill"):
        title += f" (blind beams: {summary['malfunction']})"
    ax.set_title(f"{title}\n{summary['robot_episodes']} robot-episodes, 95 % Wilson intervals",
                 fontsize=9)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def seed_range(summary: dict[str, Any]) -> tuple[int, int]:
    """The first and last episode seeds of a ``summary.json`` (repeat k has seed first + k):
    its ``seed_range``, or the ``seeds`` pair [first, last] of summaries written before it."""
    if "seed_range" in summary:
        return int(summary["seed_range"]["first"]), int(summary["seed_range"]["last"])
    if "seeds" in summary:
        first, last = summary["seeds"]
        return int(first), int(last)
    raise ValueError(f"the summary has no seed_range (nor the older seeds); its keys: "
                     f"{sorted(summary)}")


__all__ = ["MALFUNCTION_FILL_M", "OUTCOMES", "plot_outcome_rates", "seed_range", "summarise"]
