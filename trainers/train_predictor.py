"""Train the uncertainty predictor (paper eqs. 4-5) on a collected dataset.

Paper (section IV-D): about 25,000 trajectories split 80/20, Adam with learning rate 1e-3,
batch 4096, 50 epochs: the ``paper`` preset. The ``quick`` preset (3 epochs of 50,000 windows,
batch 512) finishes in a few minutes on 2 cores. A window is the last ``T`` steps of
(scan, velocity) before a step and the target is the scan of the next step
(:class:`~trainers.scan_dataset.ScanWindows`); the loss (eq. 5) is taken on the last output.

Outputs in ``--out``:

- ``predictor.pt``: the trained predictor (:meth:`UncertaintyPredictor.save` format), with its
  calibration constants ``sigma_lo`` / ``sigma_hi`` (percentiles of the predicted sigma over a
  fixed sample of training windows) and the training info (dataset, split, metrics). Written
  after every epoch.
- ``train_state.pt``: what ``--resume`` needs (model, optimiser, epoch, step, RNG states,
  history), written after every epoch.
- ``tb/``: TensorBoard logs: ``losses/train``, ``losses/held_out``, ``metrics/*_rmse_m``
  (``metrics/held_out_persistence_rmse_m``: the forecast "no change", for reference),
  ``metrics/*_coverage_1sigma``, ``metrics/*_coverage_2sigma``, ``calibration/*``,
  ``charts/samples_per_s``.
- ``history.json`` (one row per epoch) and ``config.json``.

The only randomness is the initial weights (``torch.manual_seed(seed)``) and the window order (a
numpy generator seeded with ``seed``): a resumed run continues exactly as an uninterrupted one.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from policies.predictor import UncertaintyPredictor, heteroscedastic_loss
from trainers.eval_predictor import (
    persistence_rmse,
    predict_windows,
    sample_windows,
    summary_metrics,
)
from trainers.hardware import resolve_device
from trainers.scan_dataset import ScanWindows, TrajectoryDataset

if TYPE_CHECKING:
    from trainers.cli import TrainPredictorArgs

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {"epochs": 50, "batch_size": 4096, "lr": 1e-3, "windows_per_epoch": 0},
    "quick": {"epochs": 3, "batch_size": 512, "lr": 1e-3, "windows_per_epoch": 50000},
}
# settings that must not change when a run is resumed
_FIXED_ON_RESUME = ("data", "T", "hidden_size", "num_layers", "residual", "log_var_bounds",
                    "held_out_fraction", "batch_size", "lr", "windows_per_epoch", "seed",
                    "max_grad_norm", "eval_windows", "calibration_windows",
                    "calibration_percentiles")


def resolve(args: TrainPredictorArgs) -> dict[str, Any]:
    """The effective settings: ``args`` with the options left at None taken from the preset."""
    if args.preset not in PRESETS:
        raise ValueError(f"unknown preset {args.preset!r}; valid presets: {list(PRESETS)}")
    hp = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(args).items()}
    for k, v in PRESETS[args.preset].items():
        if hp[k] is None:
            hp[k] = v
    hp["log_var_bounds"] = list(hp["log_var_bounds"])
    hp["calibration_percentiles"] = list(hp["calibration_percentiles"])
    for name in ("epochs", "batch_size", "T", "hidden_size", "num_layers", "threads", "log_every"):
        if isinstance(hp[name], bool) or int(hp[name]) != hp[name] or hp[name] < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {hp[name]!r}")
    for name in ("windows_per_epoch", "eval_windows", "calibration_windows"):
        if int(hp[name]) != hp[name] or hp[name] < 0:
            raise ValueError(f"{name} must be an integer >= 0 (0: all), got {hp[name]!r}")
    if not (math.isfinite(hp["lr"]) and hp["lr"] > 0):
        raise ValueError(f"lr must be a positive number, got {hp['lr']!r}")
    if hp["max_steps"] is not None and hp["max_steps"] < 1:
        raise ValueError(f"max_steps must be >= 1 or None, got {hp['max_steps']!r}")
    lo, hi = hp["calibration_percentiles"]
    if not 0 <= lo < hi <= 100:
        raise ValueError(f"calibration_percentiles must satisfy 0 <= lo < hi <= 100, got "
                         f"{hp['calibration_percentiles']!r}")
    return hp


def calibrate(model: UncertaintyPredictor, windows: ScanWindows, indices: np.ndarray,
              percentiles: tuple[float, float], batch_size: int = 4096) -> tuple[float, float]:
    """``sigma_lo``, ``sigma_hi``: the given percentiles of the predicted sigma (normalised) over
    all beams of the windows ``indices``."""
    p = predict_windows(model, windows, indices, batch_size)
    sigma = np.exp(0.5 * p["log_var"].astype(np.float64)).ravel()
    lo, hi = np.percentile(sigma, percentiles)
    if not hi > lo:  # a constant prediction: widen so that eq. 6 stays defined
        hi = lo * (1 + 1e-3) + 1e-9
    return float(lo), float(hi)


def _tensors(batch: dict[str, np.ndarray], max_range: float,
             device: torch.device) -> tuple[torch.Tensor, ...]:
    return tuple(torch.from_numpy(a).to(device) for a in (
        batch["scans"], batch["velocities"], batch["target"] / np.float32(max_range)))


def _save_state(path: Path, state: dict[str, Any]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(state, tmp)
    tmp.replace(path)


def train_predictor(args: TrainPredictorArgs) -> Path:
    """Train (or resume) as ``args`` says; returns the path of ``predictor.pt``."""
    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    hp = resolve(args)
    torch.set_num_threads(int(hp["threads"]))
    device = resolve_device(hp["device"])
    out = Path(args.out)
    state_path = out / "train_state.pt"
    if state_path.exists() and not args.resume:
        raise ValueError(f"{out} holds a training run already ({state_path.name}); pass --resume "
                         f"to continue it, or choose another --out")
    if args.resume and not state_path.exists():
        raise ValueError(f"--resume: nothing to resume in {out} (no {state_path.name})")
    dataset = TrajectoryDataset(args.data, hp["held_out_fraction"])
    T = int(hp["T"])
    train_w = ScanWindows(dataset, "train", T)
    held_w = ScanWindows(dataset, "held_out", T)
    sample_seed = np.random.SeedSequence(hp["seed"], spawn_key=(7,)).generate_state(1)[0]
    eval_idx = sample_windows(len(held_w), hp["eval_windows"], int(sample_seed))
    calib_idx = sample_windows(len(train_w), hp["calibration_windows"], int(sample_seed) + 1)

    torch.manual_seed(hp["seed"])
    model = UncertaintyPredictor(dataset.n_beams, hp["hidden_size"], hp["num_layers"],
                                 dataset.max_range, tuple(hp["log_var_bounds"]), T,
                                 hp["residual"])
    if args.resume:
        st = torch.load(state_path, map_location="cpu", weights_only=True)
        changed = [k for k in _FIXED_ON_RESUME if st["config"].get(k) != hp[k]]
        if changed:
            details = ", ".join(f"{k}: {st['config'].get(k)!r} -> {hp[k]!r}" for k in changed)
            raise ValueError(f"cannot resume {out} with other settings ({details}); use the "
                             f"original options")
        model.load_state_dict(st["model"])
    model = model.to(device)  # the optimiser's state follows the parameters' device
    opt = torch.optim.Adam(model.parameters(), lr=hp["lr"])
    rng = np.random.default_rng(hp["seed"])
    start_epoch, step, history = 0, 0, []
    if args.resume:
        opt.load_state_dict(st["optimizer"])
        rng.bit_generator.state = st["numpy_rng"]
        torch.set_rng_state(st["torch_rng"])
        start_epoch, step, history = st["epoch"], st["step"], st["history"]
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(hp, indent=1))
    writer = SummaryWriter(str(out / "tb"), purge_step=step if args.resume else None)
    r = dataset.max_range
    bs = int(hp["batch_size"])
    epochs = int(hp["epochs"])
    n_per_epoch = len(train_w) if hp["windows_per_epoch"] == 0 else min(
        len(train_w), int(hp["windows_per_epoch"]))
    steps_per_epoch = math.ceil(n_per_epoch / bs)
    total = steps_per_epoch * epochs if hp["max_steps"] is None else min(
        steps_per_epoch * epochs, int(hp["max_steps"]))
    bar = tqdm(total=total, initial=min(step, total), unit="step", desc="train-predictor",
               disable=not args.progress)
    print(f"train-predictor: {len(train_w)} training windows ({(~dataset.held_out).sum()} "
          f"trajectories), {len(held_w)} held-out windows ({dataset.held_out.sum()}); "
          f"{n_per_epoch} windows x {epochs} epochs, batch {bs}", flush=True)
    stopped = hp["max_steps"] is not None and step >= hp["max_steps"]
    epoch = start_epoch
    for epoch in range(start_epoch, epochs):
        if stopped:
            break
        model.train()
        order = rng.permutation(len(train_w))[:n_per_epoch]
        sums = {"loss": 0.0, "se": 0.0, "c1": 0.0, "c2": 0.0, "n": 0}
        log = {"loss": 0.0, "se": 0.0, "c1": 0.0, "c2": 0.0, "n": 0}
        t0, seen = time.perf_counter(), 0
        for s in range(0, n_per_epoch, bs):
            scans, vels, target = _tensors(train_w.batch(order[s:s + bs]), r, device)
            pred, log_var, _ = model(scans, vels, last_only=True)
            pred, log_var = pred[:, -1], log_var[:, -1]
            loss = heteroscedastic_loss(pred, target, log_var)  # paper eq. 5
            opt.zero_grad(set_to_none=True)
            loss.backward()
            if hp["max_grad_norm"] is not None:
                torch.nn.utils.clip_grad_norm_(model.parameters(), hp["max_grad_norm"])
            opt.step()
            step += 1
            seen += len(target)
            with torch.no_grad():
                err = target - pred
                z = err.abs() * torch.exp(-0.5 * log_var)
                part = {"loss": float(loss.detach()) * err.numel(), "se": float(err.square().sum()),
                        "c1": float((z <= 1).sum()), "c2": float((z <= 2).sum()),
                        "n": err.numel()}
            for d in (sums, log):
                for k, v in part.items():
                    d[k] += v
            if step % hp["log_every"] == 0:
                n = log["n"]
                writer.add_scalar("losses/train", log["loss"] / n, step)
                writer.add_scalar("metrics/train_rmse_m", math.sqrt(log["se"] / n) * r, step)
                writer.add_scalar("metrics/train_coverage_1sigma", log["c1"] / n, step)
                writer.add_scalar("metrics/train_coverage_2sigma", log["c2"] / n, step)
                writer.add_scalar("charts/samples_per_s", seen / (time.perf_counter() - t0), step)
                log = dict.fromkeys(log, 0.0)
                log["n"] = 0
            bar.update(1)
            bar.set_postfix(epoch=epoch + 1, loss=f"{part['loss'] / part['n']:.3f}")
            if hp["max_steps"] is not None and step >= hp["max_steps"]:
                stopped = True
                break
        train_time = time.perf_counter() - t0
        # ---- end of epoch: held-out metrics, calibration, checkpoints
        model.eval()
        held = predict_windows(model, held_w, eval_idx, max(bs, 1024))
        held_m = summary_metrics(held["pred"], held["target"], held["log_var"], r)
        sigma_lo, sigma_hi = calibrate(model, train_w, calib_idx,
                                       tuple(hp["calibration_percentiles"]), max(bs, 1024))
        model.set_calibration(sigma_lo, sigma_hi)
        n = max(sums["n"], 1)
        row = {"epoch": epoch + 1, "step": step, "train_loss": sums["loss"] / n,
               "train_rmse_m": math.sqrt(sums["se"] / n) * r,
               "train_coverage_1sigma": sums["c1"] / n, "train_coverage_2sigma": sums["c2"] / n,
               "held_out_loss": held_m["loss_eq5"], "held_out_rmse_m": held_m["rmse_m"],
               "held_out_persistence_rmse_m": persistence_rmse(held, r),
               "held_out_coverage_1sigma": held_m["coverage_1sigma"],
               "held_out_coverage_2sigma": held_m["coverage_2sigma"],
               "sigma_lo": sigma_lo, "sigma_hi": sigma_hi,
               "samples_per_s": seen / max(train_time, 1e-9)}
        history.append(row)
        writer.add_scalar("losses/held_out", row["held_out_loss"], step)
        writer.add_scalar("metrics/held_out_rmse_m", row["held_out_rmse_m"], step)
        writer.add_scalar("metrics/held_out_persistence_rmse_m",
                          row["held_out_persistence_rmse_m"], step)
        writer.add_scalar("metrics/held_out_coverage_1sigma", row["held_out_coverage_1sigma"], step)
        writer.add_scalar("metrics/held_out_coverage_2sigma", row["held_out_coverage_2sigma"], step)
        writer.add_scalar("calibration/sigma_lo", sigma_lo, step)
        writer.add_scalar("calibration/sigma_hi", sigma_hi, step)
        writer.add_scalar("charts/epoch", epoch + 1, step)
        writer.flush()
        model.save(out / "predictor.pt", train={
            "dataset": str(args.data), "dataset_config": dataset.manifest["config"],
            "T": T, "epochs_done": epoch + 1, "steps": step,
            "held_out_fraction": dataset.held_out_fraction, "split_seed": dataset.split_seed,
            "n_train_windows": len(train_w), "n_held_out_windows": len(held_w),
            "calibration_percentiles": list(hp["calibration_percentiles"]),
            "calibration_windows": int(len(calib_idx)), "held_out_metrics": held_m,
            "settings": hp,
        })
        _save_state(state_path, {
            "config": hp, "optimizer": opt.state_dict(),
            "model": {k: v.cpu() for k, v in model.state_dict().items()},
            "epoch": epoch + 1, "step": step, "numpy_rng": rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(), "history": history,
        })
        (out / "history.json").write_text(json.dumps(history, indent=1))
        tqdm.write(f"epoch {epoch + 1}/{epochs}: train loss {row['train_loss']:.4f}, held-out "
                   f"loss {row['held_out_loss']:.4f}, RMSE {row['held_out_rmse_m']:.4f} m "
                   f"(persistence "
                   f"{row['held_out_persistence_rmse_m']:.4f} m), "
                   f"coverage {row['held_out_coverage_1sigma']:.3f}/"
                   f"{row['held_out_coverage_2sigma']:.3f}, sigma_lo/hi {sigma_lo:.4f}/"
                   f"{sigma_hi:.4f}, {row['samples_per_s']:.0f} windows/s")
    bar.close()
    writer.close()
    path = out / "predictor.pt"
    print(f"Predictor: {path.resolve()}")
    return path
