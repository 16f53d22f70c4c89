"""The options of ``uncertain-crowd train-predictor`` and ``eval-predictor``, and the predictor's
training presets (:data:`PRESETS`, in the one preset form of :mod:`trainers.common.presets`).

Presets: ``paper`` (section IV-D: Adam 1e-3, batch 4096, 50 epochs over all windows) and
``quick`` (a few epochs of a sample of the windows, a smaller batch: minutes on 2 cores).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from trainers.common.presets import preset_hints

BASE_PRESET = "paper"
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {"epochs": 50, "batch_size": 4096, "lr": 1e-3, "windows_per_epoch": 0},
    "quick": {"epochs": 3, "batch_size": 512, "windows_per_epoch": 50000},
}


@preset_hints(PRESETS, BASE_PRESET)
@dataclass
class TrainPredictorArgs:
    """Train the uncertainty predictor (paper eqs. 4-5) on a collected dataset. Options left at
    None take the preset's value: `paper` (the paper's schedule over all windows) or `quick`
    (a few epochs of a sample of the windows: minutes on 2 cores)."""

    data: Path
    """Dataset folder written by `uncertain-crowd collect`."""
    out: Path = Path("runs/predictor")
    """Output folder: predictor.pt (the trained predictor), train_state.pt (for --resume),
    tb/ (TensorBoard logs), history.json, config.json."""
    preset: Literal["paper", "quick"] = "paper"
    """Budget preset that fills the options left at None."""
    epochs: int | None = None
    """Epochs."""
    batch_size: int | None = None
    """Windows per gradient step."""
    lr: float | None = None
    """Adam learning rate."""
    windows_per_epoch: int | None = None
    """Training windows drawn (without replacement, fresh each epoch) per epoch; 0: all."""
    T: int = 10
    """Window length: the predictor reads the last T steps."""
    hidden_size: int = 256
    """GRU units per layer (paper: 256)."""
    num_layers: int = 2
    """GRU layers (paper: 2)."""
    residual: bool = True
    """Predict the next scan as a change of the current one (an untrained model predicts no
    change); --no-residual: a plain sigmoid head."""
    log_var_bounds: tuple[float, float] = (-12.0, 2.0)
    """Bounds of the predicted log-variance (normalised units)."""
    max_grad_norm: float | None = 5.0
    """Clip the gradient norm to this (None: no clipping)."""
    held_out_fraction: float = 0.2
    """Share of trajectories held out (split by trajectory, seeded by the collection seed)."""
    eval_windows: int = 20000
    """Held-out windows evaluated after each epoch (a fixed sample; 0: all)."""
    calibration_windows: int = 20000
    """Training windows whose predicted sigmas give sigma_lo / sigma_hi (a fixed sample; 0: all)."""
    calibration_percentiles: tuple[float, float] = (5.0, 95.0)
    """Percentiles of the predicted sigma (all beams) that become sigma_lo and sigma_hi."""
    max_steps: int | None = None
    """Stop after this many gradient steps in total (smoke tests; the epoch it stops in is
    checkpointed as done)."""
    seed: int = 0
    """Seed of the initial weights and the window order."""
    threads: int = 2
    """torch CPU threads."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where the predictor trains (auto: CUDA when torch sees a GPU, else the CPU); checkpoints
    are written from CPU copies and load on any device."""
    resume: bool = False
    """Continue the run in --out from its last epoch checkpoint (model, optimiser, RNG states)."""
    log_every: int = 20
    """Gradient steps between TensorBoard points of the training metrics."""
    progress: bool = True
    """Show a progress bar."""


@dataclass
class EvalPredictorArgs:
    """Evaluate a trained predictor on the held-out split: NLL, RMSE, 1/2-sigma coverage, a
    reliability diagram, Spearman correlation of sigma and error, sigma by what the beam hit,
    and figures of predicted scans shaded by uncertainty (the paper's Fig. 4)."""

    predictor: Path
    """Predictor checkpoint (predictor.pt from train-predictor)."""
    data: Path
    """Dataset folder written by `uncertain-crowd collect`."""
    out: Path | None = None
    """Output folder for metrics.json and figures (default: <predictor folder>/eval)."""
    split: Literal["held_out", "train", "all"] = "held_out"
    """Which split to evaluate (the split of training, read from the checkpoint)."""
    max_windows: int = 100000
    """Windows evaluated (a seeded sample; 0: all)."""
    stream_trajectories: int = 200
    """Whole trajectories run both ways the observation wrapper can run the predictor (window
    mode, and recurrent: hidden state carried from the start), compared by steps since the
    start; 0: skip."""
    examples: int = 4
    """Panels in the prediction figure (Fig. 4)."""
    batch_size: int = 4096
    """Windows per forward pass."""
    seed: int = 0
    """Seed of the window sample."""
    threads: int = 2
    """torch CPU threads."""


__all__ = ["BASE_PRESET", "PRESETS", "EvalPredictorArgs", "TrainPredictorArgs"]
