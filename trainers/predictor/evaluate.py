"""Evaluate the uncertainty predictor on the held-out split, and the figures that show it.

Metrics (``metrics.json``), all per beam over a seeded sample of held-out windows:

- ``loss_eq5``: the training loss (paper eq. 5), normalised units; ``nll``: the Gaussian negative
  log-likelihood, ``loss_eq5 + log(2 pi) / 2``, normalised units (``nll_m``: in metres).
- ``rmse_m``: root-mean-square error of the predicted next scan, metres;
  ``persistence_rmse_m``: the same for the forecast "the next scan is the current one".
- ``coverage_1sigma`` / ``coverage_2sigma``: the share of errors within 1 and 2 predicted sigmas
  (a calibrated Gaussian gives 0.683 and 0.954); ``reliability``: expected vs observed coverage
  of central intervals over a range of levels (the reliability diagram).
- ``spearman_sigma_abs_error``: rank correlation of predicted sigma and absolute error (scipy's
  ``spearmanr`` when scipy is installed, else the same statistic from average ranks in numpy).
- ``by_hit``: per class of what the target beam hit (none, static, robot, dynamic, noisy): count,
  mean and median sigma (m), RMSE (m), coverage.
- ``streaming``: on whole trajectories, the recurrent use (hidden state carried from the episode
  start, as :class:`~policies.uncertainty_observation.UncertaintyObservation` runs it) against
  the window use (the training input), by time since the episode start.

Figures: ``reliability.png``, ``predictions.png`` (the paper's Fig. 4: predicted scan points,
brighter where more uncertain, over the ground-truth points, in the robot frame),
``sigma_by_hit.png`` and ``sigma_vs_error.png``. Every function here is importable for notebooks.
"""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path
from statistics import NormalDist
from typing import Any

import numpy as np
import torch

from policies.predictor import UncertaintyPredictor
from trainers.predictor.config import EvalPredictorArgs
from trainers.predictor.dataset import HIT_CLASSES, ScanWindows, TrajectoryDataset, hit_classes

RELIABILITY_LEVELS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)
HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


# --------------------------------------------------------------------------------- predictions
@torch.no_grad()
def predict_windows(model: UncertaintyPredictor, windows: ScanWindows, indices: np.ndarray,
                    batch_size: int = 4096, with_hits: bool = False) -> dict[str, np.ndarray]:
    """Window-mode predictions for the windows ``indices``.

    Returns ``pred``, ``target`` and ``last`` (the window's last scan: the persistence forecast)
    (n, B) in normalised units, ``log_var`` (n, B) (normalised units), and with ``with_hits`` the
    target beams' hit codes ``hits`` (n, B).
    """
    model.eval()
    n, b = len(indices), model.n_beams
    out = {k: np.empty((n, b), np.float32) for k in ("pred", "target", "log_var", "last")}
    if with_hits:
        out["hits"] = np.empty((n, b), np.uint8)
    for s in range(0, n, batch_size):
        idx = indices[s:s + batch_size]
        batch = windows.batch(idx, with_hits=with_hits)
        device = next(model.parameters()).device
        pred, log_var, _ = model(torch.from_numpy(batch["scans"]).to(device),
                                 torch.from_numpy(batch["velocities"]).to(device),
                                 last_only=True)
        out["pred"][s:s + len(idx)] = pred[:, -1].cpu().numpy()
        out["log_var"][s:s + len(idx)] = log_var[:, -1].cpu().numpy()
        out["target"][s:s + len(idx)] = batch["target"] / model.max_range
        out["last"][s:s + len(idx)] = batch["scans"][:, -1] / model.max_range
        if with_hits:
            out["hits"][s:s + len(idx)] = batch["target_hits"]
    return out


def sample_windows(n_windows: int, max_windows: int, seed: int) -> np.ndarray:
    """A sorted seeded sample of ``max_windows`` window indices (all: 0, or too few windows)."""
    if max_windows <= 0 or max_windows >= n_windows:
        return np.arange(n_windows)
    return np.sort(np.random.default_rng(seed).choice(n_windows, max_windows, replace=False))


# ------------------------------------------------------------------------------------- metrics
def summary_metrics(pred: np.ndarray, target: np.ndarray, log_var: np.ndarray,
                    max_range: float) -> dict[str, float]:
    """``loss_eq5``, ``nll``, ``nll_m``, ``rmse_m``, ``coverage_1sigma``, ``coverage_2sigma``,
    ``mean_sigma_m`` over all beams; inputs in normalised units."""
    err = np.asarray(target, np.float64) - pred
    s = np.asarray(log_var, np.float64)
    sigma = np.exp(0.5 * s)
    loss = float(np.mean(0.5 * err**2 * np.exp(-s) + 0.5 * s))  # paper eq. 5
    z = np.abs(err) / sigma
    return {
        "loss_eq5": loss, "nll": loss + HALF_LOG_2PI,
        "nll_m": loss + HALF_LOG_2PI + math.log(max_range),
        "rmse_m": float(np.sqrt(np.mean(err**2)) * max_range),
        "coverage_1sigma": float(np.mean(z <= 1.0)), "coverage_2sigma": float(np.mean(z <= 2.0)),
        "mean_sigma_m": float(np.mean(sigma) * max_range), "n_beams_total": int(err.size),
    }


def persistence_rmse(predictions: dict[str, np.ndarray], max_range: float) -> float:
    """RMSE (m) of the persistence forecast (the next scan equals the current one): the reference
    that a predictor of motion has to beat."""
    err = predictions["target"].astype(np.float64) - predictions["last"]
    return float(np.sqrt(np.mean(err**2)) * max_range)


def reliability(abs_error: np.ndarray, sigma: np.ndarray,
                levels: tuple[float, ...] = RELIABILITY_LEVELS) -> dict[str, list[float]]:
    """Expected vs observed coverage of central Gaussian intervals ``|e| <= z_p sigma``,
    ``z_p = Phi^-1((1 + p) / 2)``, for each level ``p``."""
    ratio = np.asarray(abs_error, np.float64) / sigma
    z = [NormalDist().inv_cdf((1 + p) / 2) for p in levels]
    return {"expected": list(levels), "observed": [float(np.mean(ratio <= zp)) for zp in z],
            "z": z}


def average_ranks(x: np.ndarray) -> np.ndarray:
    """Ranks 0..n-1 of ``x``, ties sharing their average rank."""
    _, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    start = np.cumsum(counts) - counts
    return (start + (counts - 1) / 2.0)[inverse.reshape(-1)]


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation (scipy.stats.spearmanr if installed, else average ranks)."""
    x, y = np.asarray(x, np.float64).ravel(), np.asarray(y, np.float64).ravel()
    if len(x) != len(y) or len(x) < 2:
        raise ValueError(f"spearman needs two samples of one length >= 2, got {len(x)}, {len(y)}")
    try:
        from scipy.stats import spearmanr
    except ImportError:
        rx, ry = average_ranks(x), average_ranks(y)
        rx, ry = rx - rx.mean(), ry - ry.mean()
        den = math.sqrt(float(np.sum(rx**2)) * float(np.sum(ry**2)))
        return float(np.sum(rx * ry) / den) if den > 0 else float("nan")
    return float(spearmanr(x, y).statistic)


def metrics_by_hit(pred: np.ndarray, target: np.ndarray, log_var: np.ndarray, hits: np.ndarray,
                   max_range: float) -> dict[str, dict[str, float]]:
    """Per class of :data:`~trainers.predictor.dataset.HIT_CLASSES` (what the target beam hit):
    ``count``, ``mean_sigma_m``, ``median_sigma_m``, ``rmse_m``, ``coverage_1sigma``; classes
    without beams have count 0 and NaN statistics."""
    cls = hit_classes(hits)
    sigma = np.exp(0.5 * np.asarray(log_var, np.float64)) * max_range
    err = (np.asarray(target, np.float64) - pred) * max_range
    out = {}
    for k, name in enumerate(HIT_CLASSES):
        m = cls == k
        if not m.any():
            out[name] = {"count": 0, "mean_sigma_m": float("nan"), "median_sigma_m": float("nan"),
                         "rmse_m": float("nan"), "coverage_1sigma": float("nan")}
            continue
        out[name] = {"count": int(m.sum()), "mean_sigma_m": float(sigma[m].mean()),
                     "median_sigma_m": float(np.median(sigma[m])),
                     "rmse_m": float(np.sqrt(np.mean(err[m] ** 2))),
                     "coverage_1sigma": float(np.mean(np.abs(err[m]) <= sigma[m]))}
    return out


@torch.no_grad()
def streaming_metrics(model: UncertaintyPredictor, dataset: TrajectoryDataset,
                      trajectories: np.ndarray, T: int, chunk: int = 256) -> dict[str, Any]:
    """Recurrent (hidden state carried from each trajectory's start) vs window (last ``T`` steps
    from a zero state) predictions on whole trajectories; metrics by steps since the start."""
    model.eval()
    bins = [(0, T), (T, 5 * T), (5 * T, None)]
    acc: dict[str, list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]]] = {
        mode: [[] for _ in bins] for mode in ("recurrent", "window")}
    for c in range(0, len(trajectories), chunk):
        data = [dataset.trajectory(int(j)) for j in trajectories[c:c + chunk]]
        lengths = np.array([len(d["scans"]) for d in data])
        n, L, b = len(data), int(lengths.max()), model.n_beams
        scans = np.zeros((n, L, b), np.float32)
        vels = np.zeros((n, L, 2), np.float32)
        for k, d in enumerate(data):
            scans[k, :lengths[k]] = d["scans"]
            vels[k, :lengths[k]] = d["velocities"]
        s_t, v_t = torch.from_numpy(scans), torch.from_numpy(vels)
        rec_pred, rec_lv, _ = model(s_t, v_t)  # one pass from zero == stepping (tested)
        for t in range(L - 1):
            valid = np.flatnonzero(t + 1 < lengths)
            if not len(valid):
                break
            rows = np.maximum(np.arange(t - T + 1, t + 1), 0)
            w_pred, w_lv, _ = model(s_t[valid][:, rows], v_t[valid][:, rows], last_only=True)
            target = scans[valid, t + 1] / model.max_range
            k = next(i for i, (lo, hi) in enumerate(bins) if t >= lo and (hi is None or t < hi))
            acc["recurrent"][k].append((rec_pred[valid, t].numpy(), target,
                                        rec_lv[valid, t].numpy()))
            acc["window"][k].append((w_pred[:, -1].numpy(), target, w_lv[:, -1].numpy()))
    out: dict[str, Any] = {"n_trajectories": int(len(trajectories)), "T": T, "by_age": []}
    for k, (lo, hi) in enumerate(bins):
        row: dict[str, Any] = {"steps_since_start": [lo, hi]}
        for mode in ("recurrent", "window"):
            if acc[mode][k]:
                p, t_, lv = (np.concatenate(x) for x in zip(*acc[mode][k]))
                m = summary_metrics(p, t_, lv, model.max_range)
                row[mode] = {key: m[key] for key in ("nll", "rmse_m", "coverage_1sigma",
                                                     "coverage_2sigma", "mean_sigma_m")}
                row["n_steps"] = int(len(p))
        out["by_age"].append(row)
    return out


def evaluate(model: UncertaintyPredictor, dataset: TrajectoryDataset, split: str = "held_out",
             T: int | None = None, max_windows: int = 100000, stream_trajectories: int = 200,
             batch_size: int = 4096, seed: int = 0) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """All metrics of the module docstring on ``split``; returns (metrics, predictions of the
    sampled windows with their hit codes, for the figures)."""
    if model.n_beams != dataset.n_beams:
        raise ValueError(f"predictor was trained for {model.n_beams} beams, the dataset has "
                         f"{dataset.n_beams}")
    T = int(T or model.window_length)
    windows = ScanWindows(dataset, split, T)
    idx = sample_windows(len(windows), max_windows, seed)
    p = predict_windows(model, windows, idx, batch_size, with_hits=True)
    r = model.max_range
    metrics: dict[str, Any] = {"split": split, "T": T, "n_windows": int(len(idx)),
                               "n_windows_in_split": int(len(windows))}
    metrics.update(summary_metrics(p["pred"], p["target"], p["log_var"], r))
    metrics["persistence_rmse_m"] = persistence_rmse(p, r)
    abs_err = np.abs(p["target"] - p["pred"]).ravel()
    sigma = np.exp(0.5 * p["log_var"].astype(np.float64)).ravel()
    metrics["reliability"] = reliability(abs_err, sigma)
    sub = np.random.default_rng(seed).permutation(len(abs_err))[:1_000_000]
    metrics["spearman_sigma_abs_error"] = spearman(sigma[sub], abs_err[sub])
    metrics["by_hit"] = metrics_by_hit(p["pred"], p["target"], p["log_var"], p["hits"], r)
    metrics["calibration"] = {"sigma_lo": float(model.sigma_lo), "sigma_hi": float(model.sigma_hi),
                              "calibrated": model.calibrated}
    if stream_trajectories > 0:
        trajs = dataset.split_indices(split)
        order = np.random.default_rng(seed + 1).permutation(len(trajs))
        pick = np.sort(order[:stream_trajectories])
        metrics["streaming"] = streaming_metrics(model, dataset, trajs[pick], T)
    p["window_indices"] = idx
    return metrics, p


# ------------------------------------------------------------------------------------- figures
def _pyplot():
    import sys

    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:  # headless CLI; keep a notebook's own backend
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_reliability(metrics: dict[str, Any], path: Path | None = None):
    """The reliability diagram: observed vs expected coverage of central intervals."""
    plt = _pyplot()
    rel = metrics["reliability"]
    fig, ax = plt.subplots(figsize=(4.2, 4.0))
    ax.plot([0, 1], [0, 1], "--", color="0.6", label="calibrated")
    ax.plot(rel["expected"], rel["observed"], "o-", color="tab:red", label="predictor")
    ax.set(xlabel="expected coverage (Gaussian)", ylabel="observed coverage", xlim=(0, 1),
           ylim=(0, 1), title=f"Reliability ({metrics['split']}, {metrics['n_windows']} windows)")
    ax.legend(loc="upper left")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def choose_examples(hits: np.ndarray, n: int, seed: int = 0, min_beams: int = 10) -> list[int]:
    """Rows to show: for each of robot, noisy, dynamic, static (in that order), a random window
    whose target scan has at least ``min_beams`` beams of that class (else the one with the
    most); then random rows."""
    cls = hit_classes(hits)
    rng = np.random.default_rng(seed)
    chosen: list[int] = []
    for name in ("robot", "noisy", "dynamic", "static"):
        count = (cls == HIT_CLASSES.index(name)).sum(axis=1)
        count[chosen] = 0
        if len(chosen) >= n or count.max() == 0:
            continue
        candidates = np.flatnonzero(count >= min(min_beams, count.max()))
        chosen.append(int(rng.choice(candidates)))
    rest = [int(i) for i in rng.permutation(len(hits)) if i not in chosen]
    return (chosen + rest)[:n]


def plot_predictions(predictions: dict[str, np.ndarray], angles: np.ndarray, max_range: float,
                     rows: list[int], path: Path | None = None):
    """The paper's Fig. 4: in the robot frame (x ahead, y left), ground-truth points of the next
    scan (blue) and predicted points (red, brighter = more uncertain); beams without a return
    (at the maximum range) are not drawn."""
    plt = _pyplot()
    from matplotlib.colors import LinearSegmentedColormap

    cmap = LinearSegmentedColormap.from_list("uncertainty", [(0.3, 0.0, 0.0), (1.0, 0.0, 0.0),
                                                             (1.0, 0.75, 0.75)])
    sig_all = np.exp(0.5 * predictions["log_var"][rows]) * max_range
    vmin, vmax = float(np.percentile(sig_all, 1)), float(np.percentile(sig_all, 99))
    vmax = max(vmax, vmin * 1.01 + 1e-6)
    # panels of (0.5 + max_range) x (2 max_range) m at equal aspect; constrained layout keeps
    # the titles, labels and the colour bar apart
    fig, axes = plt.subplots(1, len(rows), figsize=(2.4 * len(rows) + 1.2, 4.6), squeeze=False,
                             layout="constrained")
    sc = None
    for ax, r in zip(axes[0], rows):
        gt = predictions["target"][r] * max_range
        pr = predictions["pred"][r] * max_range
        sig = np.exp(0.5 * predictions["log_var"][r]) * max_range
        cls = hit_classes(predictions["hits"][r])
        g = gt < 0.999 * max_range
        p = pr < 0.99 * max_range
        ax.scatter(gt[g] * np.cos(angles[g]), gt[g] * np.sin(angles[g]), s=7, c="tab:blue",
                   label="ground truth")
        sc = ax.scatter(pr[p] * np.cos(angles[p]), pr[p] * np.sin(angles[p]), s=7, c=sig[p],
                        cmap=cmap, vmin=vmin, vmax=vmax, label="prediction")
        ax.add_patch(plt.Circle((0, 0), 0.12, color="k", fill=False))
        ax.arrow(0, 0, 0.3, 0, width=0.02, color="k")
        present = [HIT_CLASSES[k] for k in np.unique(cls) if HIT_CLASSES[k] != "none"]
        ax.set(aspect="equal", xlim=(-0.5, max_range), ylim=(-max_range, max_range))
        ax.set_title(f"window {int(predictions['window_indices'][r])}\n" + ", ".join(present),
                     fontsize=9)
        ax.set_xlabel("x (m, ahead)")
    axes[0][0].set_ylabel("y (m, left)")
    axes[0][0].legend(loc="lower left", fontsize=7)
    if sc is not None:
        fig.colorbar(sc, ax=axes[0].tolist(), label="predicted sigma (m)", shrink=0.8)
    title = ("Next scan in the robot frame: prediction (red, brighter = more uncertain) over "
             "the ground truth (blue)")
    width = fig.get_figwidth()  # about 11 characters of 10 pt per inch
    fig.suptitle(textwrap.fill(title, max(30, int(11 * width))), fontsize=10)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def plot_sigma_by_hit(metrics: dict[str, Any], path: Path | None = None):
    """Mean predicted sigma and RMSE by what the target beam hit."""
    plt = _pyplot()
    names = [k for k in HIT_CLASSES if metrics["by_hit"][k]["count"] > 0]
    sig = [metrics["by_hit"][k]["mean_sigma_m"] for k in names]
    rmse = [metrics["by_hit"][k]["rmse_m"] for k in names]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.bar(x - 0.2, sig, 0.4, label="mean predicted sigma", color="tab:red")
    ax.bar(x + 0.2, rmse, 0.4, label="RMSE", color="tab:blue")
    ax.set_xticks(x, [f"{k}\n(n={metrics['by_hit'][k]['count']})" for k in names])
    ax.set(ylabel="metres", title="Uncertainty by what the beam hit")
    ax.legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def plot_sigma_vs_error(predictions: dict[str, np.ndarray], max_range: float, n_bins: int = 20,
                        path: Path | None = None):
    """RMS error against predicted sigma in sigma-quantile bins (calibrated: on the diagonal)."""
    plt = _pyplot()
    sigma = np.exp(0.5 * predictions["log_var"].astype(np.float64)).ravel() * max_range
    err = (predictions["target"] - predictions["pred"]).astype(np.float64).ravel() * max_range
    edges = np.unique(np.quantile(sigma, np.linspace(0, 1, n_bins + 1)))
    which = np.clip(np.searchsorted(edges, sigma, side="right") - 1, 0, len(edges) - 2)
    ms = np.array([sigma[which == k].mean() for k in range(len(edges) - 1) if (which == k).any()])
    rms = np.array([np.sqrt(np.mean(err[which == k] ** 2)) for k in range(len(edges) - 1)
                    if (which == k).any()])
    fig, ax = plt.subplots(figsize=(4.2, 4.0))
    top = max(ms.max(), rms.max()) * 1.1
    ax.plot([0, top], [0, top], "--", color="0.6", label="calibrated")
    ax.plot(ms, rms, "o-", color="tab:red", label="predictor")
    ax.set(xscale="log", yscale="log", xlabel="mean predicted sigma (m)", ylabel="RMS error (m)",
           title="Error vs predicted sigma")
    ax.legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


# ----------------------------------------------------------------------------------------- CLI
def eval_predictor(args: EvalPredictorArgs) -> dict[str, Any]:
    """Evaluate ``args.predictor`` on ``args.data``; writes metrics.json and figures."""
    torch.set_num_threads(int(args.threads))
    model = UncertaintyPredictor.load(args.predictor)
    info = model.train_info
    dataset = TrajectoryDataset(args.data, float(info.get("held_out_fraction", 0.2)),
                                info.get("split_seed"))
    out = Path(args.out) if args.out is not None else Path(args.predictor).parent / "eval"
    out.mkdir(parents=True, exist_ok=True)
    metrics, pred = evaluate(model, dataset, args.split, None, args.max_windows,
                             args.stream_trajectories, args.batch_size, args.seed)
    metrics["predictor"] = str(args.predictor)
    metrics["data"] = str(args.data)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
    plt = _pyplot()
    for fig in (plot_reliability(metrics, out / "reliability.png"),
                plot_predictions(pred, dataset.angles, model.max_range,
                                 choose_examples(pred["hits"], args.examples, args.seed),
                                 out / "predictions.png"),
                plot_sigma_by_hit(metrics, out / "sigma_by_hit.png"),
                plot_sigma_vs_error(pred, model.max_range, path=out / "sigma_vs_error.png")):
        plt.close(fig)
    print(f"{args.split}: NLL {metrics['nll']:.3f} (normalised), RMSE {metrics['rmse_m']:.4f} m, "
          f"coverage 1 sigma {metrics['coverage_1sigma']:.3f}, 2 sigma "
          f"{metrics['coverage_2sigma']:.3f}, Spearman(sigma, |e|) "
          f"{metrics['spearman_sigma_abs_error']:.3f}")
    for k, v in metrics["by_hit"].items():
        if v["count"]:
            print(f"  {k:8s} n={v['count']:9d}  mean sigma {v['mean_sigma_m']:.4f} m  "
                  f"RMSE {v['rmse_m']:.4f} m")
    print(f"Evaluation: {out.resolve()}")
    return metrics


main = eval_predictor
