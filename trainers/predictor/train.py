"""Train the uncertainty predictor (paper eqs. 4-5) on a collected dataset.

Paper (section IV-D): about 25,000 trajectories split 80/20, Adam with learning rate 1e-3,
batch 4096, 50 epochs: the ``paper`` preset; ``quick`` is a short one
(:data:`trainers.predictor.config.PRESETS`). A window is the last ``T`` steps of
(scan, velocity) before a step and the target is the scan of the next step
(:class:`~trainers.predictor.dataset.ScanWindows`); the loss (eq. 5) is taken on the last output.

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

The only randomness is the initial weights (drawn from torch's generator seeded with ``seed``
inside ``torch.random.fork_rng``, so the caller's global generator is left as it was) and the
window order (a numpy generator seeded with ``seed``): a resumed run continues exactly as an
uninterrupted one.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch

from policies.checkpoint_io import save_checkpoint
from policies.predictor import UncertaintyPredictor, heteroscedastic_loss
from trainers.common.hardware import resolve_device
from trainers.common.presets import apply_preset
from trainers.predictor.config import BASE_PRESET, PRESETS, TrainPredictorArgs
from trainers.predictor.dataset import ScanWindows, TrajectoryDataset
from trainers.predictor.evaluate import (
    persistence_rmse,
    predict_windows,
    sample_windows,
    summary_metrics,
)

# settings that must not change when a run is resumed
_FIXED_ON_RESUME = ("data", "T", "hidden_size", "num_layers", "residual", "log_var_bounds",
                    "held_out_fraction", "batch_size", "lr", "windows_per_epoch", "seed",
                    "max_grad_norm", "eval_windows", "calibration_windows",
                    "calibration_percentiles")
_PRESET_OPTIONS = tuple(PRESETS[BASE_PRESET])


def resolve(args: TrainPredictorArgs) -> dict[str, Any]:
    """The effective settings: ``args`` with the options left at None taken from the preset."""
    hp: dict[str, Any] = {k: (str(v) if isinstance(v, Path) else v)
                          for k, v in asdict(args).items()}
    hp.update(apply_preset(PRESETS, args.preset, BASE_PRESET,
                           **{k: hp[k] for k in _PRESET_OPTIONS}))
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


def _read_resume_state(args: TrainPredictorArgs, hp: dict[str, Any], state_path: Path
                       ) -> dict[str, Any] | None:
    """The saved training state for ``--resume`` (None without it); a ValueError when a run is
    there without ``--resume``, none with it, or its fixed settings differ."""
    out = state_path.parent
    if state_path.exists() and not args.resume:
        raise ValueError(f"{out} holds a training run already ({state_path.name}); pass --resume "
                         f"to continue it, or choose another --out")
    if not args.resume:
        return None
    if not state_path.exists():
        raise ValueError(f"--resume: nothing to resume in {out} (no {state_path.name})")
    st = torch.load(state_path, map_location="cpu", weights_only=True)
    changed = [k for k in _FIXED_ON_RESUME if st["config"].get(k) != hp[k]]
    if changed:
        details = ", ".join(f"{k}: {st['config'].get(k)!r} -> {hp[k]!r}" for k in changed)
        raise ValueError(f"cannot resume {out} with other settings ({details}); use the "
                         f"original options")
    return st


def _zero_sums() -> dict[str, float]:
    return {"loss": 0.0, "se": 0.0, "c1": 0.0, "c2": 0.0, "n": 0}


class PredictorTraining:
    """One predictor training run: the data, the model, the optimiser, the window order and
    the logs; :meth:`run` trains the remaining epochs."""

    def __init__(self, args: TrainPredictorArgs):
        from torch.utils.tensorboard import SummaryWriter

        hp = self.hp = resolve(args)
        torch.set_num_threads(int(hp["threads"]))
        self.args, self.device, self.out = args, resolve_device(hp["device"]), Path(args.out)
        self.state_path = self.out / "train_state.pt"
        st = _read_resume_state(args, hp, self.state_path)
        self.dataset = TrajectoryDataset(args.data, hp["held_out_fraction"])
        self.T = int(hp["T"])
        self.train_w = ScanWindows(self.dataset, "train", self.T)
        self.held_w = ScanWindows(self.dataset, "held_out", self.T)
        sample_seed = np.random.SeedSequence(hp["seed"], spawn_key=(7,)).generate_state(1)[0]
        self.eval_idx = sample_windows(len(self.held_w), hp["eval_windows"], int(sample_seed))
        self.calib_idx = sample_windows(len(self.train_w), hp["calibration_windows"],
                                        int(sample_seed) + 1)
        with torch.random.fork_rng(devices=[]):  # the caller's global generator stays as it was
            torch.manual_seed(hp["seed"])
            model = UncertaintyPredictor(self.dataset.n_beams, hp["hidden_size"],
                                         hp["num_layers"], self.dataset.max_range,
                                         tuple(hp["log_var_bounds"]), self.T, hp["residual"])
        if st is not None:
            model.load_state_dict(st["model"])
        self.model = model.to(self.device)  # the optimiser's state follows the parameters'
        self.opt = torch.optim.Adam(self.model.parameters(), lr=hp["lr"])
        self.rng = np.random.default_rng(hp["seed"])
        self.start_epoch, self.step, self.history = 0, 0, []
        if st is not None:
            self.opt.load_state_dict(st["optimizer"])
            self.rng.bit_generator.state = st["numpy_rng"]
            self.start_epoch, self.step, self.history = st["epoch"], st["step"], st["history"]
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "config.json").write_text(json.dumps(hp, indent=1))
        self.writer = SummaryWriter(str(self.out / "tb"),
                                    purge_step=self.step if st is not None else None)
        self.batch_size, self.epochs = int(hp["batch_size"]), int(hp["epochs"])
        self.n_per_epoch = len(self.train_w) if hp["windows_per_epoch"] == 0 else min(
            len(self.train_w), int(hp["windows_per_epoch"]))

    def _stop(self) -> bool:
        return self.hp["max_steps"] is not None and self.step >= self.hp["max_steps"]

    def run(self) -> Path:
        """Train the remaining epochs; returns the path of ``predictor.pt``."""
        from tqdm import tqdm

        hp, bs, epochs = self.hp, self.batch_size, self.epochs
        steps_per_epoch = math.ceil(self.n_per_epoch / bs)
        total = steps_per_epoch * epochs if hp["max_steps"] is None else min(
            steps_per_epoch * epochs, int(hp["max_steps"]))
        bar = tqdm(total=total, initial=min(self.step, total), unit="step",
                   desc="train-predictor", disable=not self.args.progress)
        held_out = self.dataset.held_out
        print(f"train-predictor: {len(self.train_w)} training windows ({(~held_out).sum()} "
              f"trajectories), {len(self.held_w)} held-out windows ({held_out.sum()}); "
              f"{self.n_per_epoch} windows x {epochs} epochs, batch {bs}", flush=True)
        for epoch in range(self.start_epoch, epochs):
            if self._stop():
                break
            t0 = time.perf_counter()
            sums, seen = self._train_epoch(epoch, bar)
            row = self._end_epoch(epoch, sums, seen, time.perf_counter() - t0)
            tqdm.write(f"epoch {epoch + 1}/{epochs}: train loss {row['train_loss']:.4f}, "
                       f"held-out loss {row['held_out_loss']:.4f}, RMSE "
                       f"{row['held_out_rmse_m']:.4f} m (persistence "
                       f"{row['held_out_persistence_rmse_m']:.4f} m), coverage "
                       f"{row['held_out_coverage_1sigma']:.3f}/"
                       f"{row['held_out_coverage_2sigma']:.3f}, sigma_lo/hi "
                       f"{row['sigma_lo']:.4f}/{row['sigma_hi']:.4f}, "
                       f"{row['samples_per_s']:.0f} windows/s")
        bar.close()
        self.writer.close()
        return self.out / "predictor.pt"

    def _train_epoch(self, epoch: int, bar: Any) -> tuple[dict[str, float], int]:
        """The gradient steps of one epoch (paper eq. 5 on the last output of each window);
        returns the sums of the loss, squared error and coverage counts, and the windows seen."""
        model, opt, hp, r = self.model, self.opt, self.hp, self.dataset.max_range
        model.train()
        order = self.rng.permutation(len(self.train_w))[:self.n_per_epoch]
        sums, log = _zero_sums(), _zero_sums()
        t0, seen = time.perf_counter(), 0
        for s in range(0, self.n_per_epoch, self.batch_size):
            scans, vels, target = _tensors(self.train_w.batch(order[s:s + self.batch_size]), r,
                                           self.device)
            pred, log_var, _ = model(scans, vels, last_only=True)
            pred, log_var = pred[:, -1], log_var[:, -1]
            loss = heteroscedastic_loss(pred, target, log_var)  # paper eq. 5
            opt.zero_grad(set_to_none=True)
            loss.backward()
            if hp["max_grad_norm"] is not None:
                torch.nn.utils.clip_grad_norm_(model.parameters(), hp["max_grad_norm"])
            opt.step()
            self.step += 1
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
            if self.step % hp["log_every"] == 0:
                self._log_train(log, seen / (time.perf_counter() - t0))
                log = _zero_sums()
            bar.update(1)
            bar.set_postfix(epoch=epoch + 1, loss=f"{part['loss'] / part['n']:.3f}")
            if self._stop():
                break
        return sums, seen

    def _log_train(self, log: dict[str, float], samples_per_s: float) -> None:
        n, r, w, step = log["n"], self.dataset.max_range, self.writer, self.step
        w.add_scalar("losses/train", log["loss"] / n, step)
        w.add_scalar("metrics/train_rmse_m", math.sqrt(log["se"] / n) * r, step)
        w.add_scalar("metrics/train_coverage_1sigma", log["c1"] / n, step)
        w.add_scalar("metrics/train_coverage_2sigma", log["c2"] / n, step)
        w.add_scalar("charts/samples_per_s", samples_per_s, step)

    def _end_epoch(self, epoch: int, sums: dict[str, float], seen: int,
                   train_time: float) -> dict[str, Any]:
        """Held-out metrics, calibration, the history row, TensorBoard and the checkpoints."""
        model, hp, r, bs = self.model, self.hp, self.dataset.max_range, self.batch_size
        model.eval()
        held = predict_windows(model, self.held_w, self.eval_idx, max(bs, 1024))
        held_m = summary_metrics(held["pred"], held["target"], held["log_var"], r)
        sigma_lo, sigma_hi = calibrate(model, self.train_w, self.calib_idx,
                                       tuple(hp["calibration_percentiles"]), max(bs, 1024))
        model.set_calibration(sigma_lo, sigma_hi)
        n = max(sums["n"], 1)
        row = {"epoch": epoch + 1, "step": self.step, "train_loss": sums["loss"] / n,
               "train_rmse_m": math.sqrt(sums["se"] / n) * r,
               "train_coverage_1sigma": sums["c1"] / n, "train_coverage_2sigma": sums["c2"] / n,
               "held_out_loss": held_m["loss_eq5"], "held_out_rmse_m": held_m["rmse_m"],
               "held_out_persistence_rmse_m": persistence_rmse(held, r),
               "held_out_coverage_1sigma": held_m["coverage_1sigma"],
               "held_out_coverage_2sigma": held_m["coverage_2sigma"],
               "sigma_lo": sigma_lo, "sigma_hi": sigma_hi,
               "samples_per_s": seen / max(train_time, 1e-9)}
        self.history.append(row)
        self._log_epoch(row)
        self._save(epoch, held_m)
        return row

    def _log_epoch(self, row: dict[str, Any]) -> None:
        w, step = self.writer, self.step
        for tag, key in (("losses/held_out", "held_out_loss"),
                         ("metrics/held_out_rmse_m", "held_out_rmse_m"),
                         ("metrics/held_out_persistence_rmse_m", "held_out_persistence_rmse_m"),
                         ("metrics/held_out_coverage_1sigma", "held_out_coverage_1sigma"),
                         ("metrics/held_out_coverage_2sigma", "held_out_coverage_2sigma"),
                         ("calibration/sigma_lo", "sigma_lo"), ("calibration/sigma_hi", "sigma_hi"),
                         ("charts/epoch", "epoch")):
            w.add_scalar(tag, row[key], step)
        w.flush()

    def _save(self, epoch: int, held_m: dict[str, Any]) -> None:
        """``predictor.pt`` (with its training info), ``train_state.pt`` and ``history.json``."""
        hp, dataset = self.hp, self.dataset
        self.model.save(self.out / "predictor.pt", train={
            "dataset": str(self.args.data), "dataset_config": dataset.manifest["config"],
            "T": self.T, "epochs_done": epoch + 1, "steps": self.step,
            "held_out_fraction": dataset.held_out_fraction, "split_seed": dataset.split_seed,
            "n_train_windows": len(self.train_w), "n_held_out_windows": len(self.held_w),
            "calibration_percentiles": list(hp["calibration_percentiles"]),
            "calibration_windows": int(len(self.calib_idx)), "held_out_metrics": held_m,
            "settings": hp,
        })
        save_checkpoint({
            "config": hp, "optimizer": self.opt.state_dict(),
            "model": {k: v.cpu() for k, v in self.model.state_dict().items()},
            "epoch": epoch + 1, "step": self.step, "numpy_rng": self.rng.bit_generator.state,
            "history": self.history,
        }, self.state_path)
        (self.out / "history.json").write_text(json.dumps(self.history, indent=1))


def train_predictor(args: TrainPredictorArgs) -> Path:
    """Train (or resume) as ``args`` says; returns the path of ``predictor.pt``."""
    path = PredictorTraining(args).run()
    print(f"Predictor: {path.resolve()}")
    return path


main = train_predictor
