"""The uncertainty predictor (paper eq. 4) and its loss (paper eq. 5).

``sigma_z^{t+1}, o_hat_z^{t+1} = F_pred(o_z^{t-T:t}, o_v^{t-T:t})``: two GRU layers of 256 units
read the last T steps of (scan / max_range, velocity (v, w)); two linear heads on the last GRU
layer give, per beam, the predicted next scan and the log-variance ``s = log sigma^2``.

Units: inputs are the env's scans in metres (normalised inside by ``max_range``) and velocities
as in the observation. Outputs are in normalised units (metres / ``max_range``):

- the predicted scan, in (0, 1): ``sigmoid(logit(o_bar_t) + head_mean)`` with ``o_bar_t`` the
  current scan / max_range clipped to [1e-3, 1 - 1e-3] (``residual=True``, default, choice): the
  network learns the change from the current scan, and an untrained one predicts "no change"
  (the persistence forecast), which trains much faster on a CPU budget. ``residual=False`` gives
  the plain ``sigmoid(head_mean)``;
- ``s = lo + (hi - lo) * sigmoid(head_s)``, a smooth clamp to ``log_var_bounds`` (default
  (-12, 2), i.e. sigma in [exp(-6), exp(1)] = [0.0025, 2.72] normalised, 1 cm to 10.9 m at a
  4 m range). The smooth clamp keeps gradients alive at the bounds, unlike a hard clamp.

Window mode (``forward`` over T steps from a zero hidden state) and step mode (``step`` T times,
carrying the hidden state) compute the same thing; a test holds them to 1e-5.

Calibration (used by the mapping of paper eq. 6): the buffers ``sigma_lo`` and ``sigma_hi`` are
the 5th and 95th percentiles of the predicted sigma over all beams of a sample of training-split
windows (choice: the paper gives no values; the percentiles ignore the few extreme beams).
``trainers.predictor.train`` sets them after every epoch. Before that they hold the sigma bounds
of ``log_var_bounds`` and ``calibrated`` is False.

Checkpoints (``save`` / ``load``) are self-describing dicts (format key, version, config, state
dict, calibration, library versions, training info) and ``load`` says clearly what is wrong with
a file that is not one, or that was trained for another beam count.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from policies.atomic_io import library_versions
from policies.checkpoint_io import check_format, load_checked, save_checkpoint
from uncertain_crowd.validation import check_bool, check_int, check_interval, check_real
from uncertain_crowd.wrappers import HistoryBuffer

CHECKPOINT_FORMAT = "uncertain-crowd/predictor"
CHECKPOINT_VERSION = 1
# (expected format, what it is, version, what the version message calls it) for check_format.
_CHECKPOINT_KIND = (CHECKPOINT_FORMAT, "an uncertainty-predictor checkpoint", CHECKPOINT_VERSION,
                    "predictor checkpoint")
RUNNER_MODES = ("recurrent", "window")
RESIDUAL_EPS = 1e-3


def heteroscedastic_loss(pred: Tensor, target: Tensor, log_var: Tensor) -> Tensor:
    """Paper eq. 5 per beam, averaged over beams and batch:
    ``(target - pred)^2 / (2 exp(s)) + s / 2`` with ``s = log sigma^2`` (Kendall & Gal 2017).

    The paper writes the numerator as a norm; per beam (what a per-beam sigma needs) it is the
    squared error. All arguments share one shape and one unit (normalised ranges)."""
    if not (pred.shape == target.shape == log_var.shape):
        raise ValueError(
            f"pred, target and log_var must share a shape, got {tuple(pred.shape)}, "
            f"{tuple(target.shape)}, {tuple(log_var.shape)}"
        )
    return (0.5 * (target - pred).square() * torch.exp(-log_var) + 0.5 * log_var).mean()  # eq. 5


class UncertaintyPredictor(nn.Module):
    """GRU predictor of the next scan and its per-beam uncertainty (paper eq. 4).

    Args:
        n_beams: beams per scan.
        hidden_size: units per GRU layer (256 in the paper).
        num_layers: GRU layers (2 in the paper).
        max_range: LiDAR range (m) that normalises scans.
        log_var_bounds: (lo, hi) of the predicted ``s = log sigma^2`` (normalised units).
        window_length: the T the model was trained with (information for users; the network
            itself takes windows of any length).
        residual: predict the next scan as a change of the current one (see the module
            docstring); the mean head starts at zero, so an untrained model predicts no change.
    """

    sigma_lo: Tensor  # buffers: the calibration of eq. 6 (normalised sigma units)
    sigma_hi: Tensor

    def __init__(self, n_beams: int = 180, hidden_size: int = 256, num_layers: int = 2,
                 max_range: float = 4.0, log_var_bounds: tuple[float, float] = (-12.0, 2.0),
                 window_length: int = 10, residual: bool = True):
        super().__init__()
        self.n_beams, self.hidden_size, self.num_layers, self.window_length = (
            check_int(name, value, 1) for name, value in (
                ("n_beams", n_beams), ("hidden_size", hidden_size), ("num_layers", num_layers),
                ("window_length", window_length)))
        self.max_range = check_real("max_range", max_range, 0.0, low_open=True, unit="m")
        lo, hi = check_interval("log_var_bounds", log_var_bounds, strict=True)
        self.log_var_bounds = (lo, hi)
        self.residual = check_bool("residual", residual)
        self.gru = nn.GRU(self.n_beams + 2, self.hidden_size, self.num_layers, batch_first=True)
        self.mean_head = nn.Linear(self.hidden_size, self.n_beams)
        self.log_var_head = nn.Linear(self.hidden_size, self.n_beams)
        if self.residual:
            nn.init.zeros_(self.mean_head.weight)
            nn.init.zeros_(self.mean_head.bias)
        self.register_buffer("sigma_lo", torch.tensor(math.exp(0.5 * lo)))
        self.register_buffer("sigma_hi", torch.tensor(math.exp(0.5 * hi)))
        self.calibrated = False
        self.train_info: dict[str, Any] = {}

    def config(self) -> dict[str, Any]:
        """The constructor arguments."""
        return {"n_beams": self.n_beams, "hidden_size": self.hidden_size,
                "num_layers": self.num_layers, "max_range": self.max_range,
                "log_var_bounds": list(self.log_var_bounds), "window_length": self.window_length,
                "residual": self.residual}

    # --------------------------------------------------------------------------------- inference
    def forward(self, scans: Tensor, velocities: Tensor, hidden: Tensor | None = None, *,
                last_only: bool = False) -> tuple[Tensor, Tensor, Tensor]:
        """Window mode: ``scans`` [B, T, n_beams] metres, ``velocities`` [B, T, 2].

        Returns the predicted next scan at every step [B, T, n_beams] (normalised, in (0, 1)),
        ``s = log sigma^2`` [B, T, n_beams] (normalised units, within ``log_var_bounds``), and the
        final hidden state [num_layers, B, hidden_size]. Output ``[:, t]`` predicts the scan of
        step t + 1 from the steps up to t. With ``last_only`` the heads run on the last step only
        and the outputs are [B, 1, n_beams] (training needs no more).
        """
        if scans.dim() != 3 or scans.shape[-1] != self.n_beams:
            raise ValueError(f"scans must have shape [batch, T, {self.n_beams}], got "
                             f"{tuple(scans.shape)}")
        if velocities.shape != (*scans.shape[:2], 2):
            raise ValueError(f"velocities must have shape [{scans.shape[0]}, {scans.shape[1]}, 2],"
                             f" got {tuple(velocities.shape)}")
        scan_norm = scans / self.max_range
        out, hidden = self.gru(torch.cat([scan_norm, velocities], dim=-1), hidden)
        if last_only:
            out, scan_norm = out[:, -1:], scan_norm[:, -1:]
        logits = self.mean_head(out)
        if self.residual:
            logits = logits + torch.logit(scan_norm.clamp(RESIDUAL_EPS, 1.0 - RESIDUAL_EPS))
        pred = torch.sigmoid(logits)
        lo, hi = self.log_var_bounds
        log_var = lo + (hi - lo) * torch.sigmoid(self.log_var_head(out))
        return pred, log_var, hidden

    def step(self, scan: Tensor, velocity: Tensor, hidden: Tensor | None
             ) -> tuple[Tensor, Tensor, Tensor]:
        """Step mode: one step for N robots, ``scan`` [N, n_beams] m, ``velocity`` [N, 2], and the
        hidden state carried from the previous step (None at a robot's first step)."""
        pred, log_var, hidden = self.forward(scan[:, None], velocity[:, None], hidden)
        return pred[:, 0], log_var[:, 0], hidden

    @staticmethod
    def sigma(log_var: Tensor) -> Tensor:
        """``exp(s / 2)``: the standard deviation, normalised units."""
        return torch.exp(0.5 * log_var)

    @property
    def sigma_bounds(self) -> tuple[np.float32, np.float32]:
        """The range of sigma the predictor can output, ``exp(log_var_bounds / 2)`` (normalised
        units, float32): what an observation's uncertainty is clipped to and its space spans."""
        lo, hi = self.log_var_bounds
        return np.float32(math.exp(0.5 * lo)), np.float32(math.exp(0.5 * hi))

    # ------------------------------------------------------------------------------ calibration
    def set_calibration(self, sigma_lo: float, sigma_hi: float) -> None:
        """Set the calibration constants of paper eq. 6 (normalised sigma units)."""
        lo, hi = check_interval("the calibration (sigma_lo, sigma_hi)", (sigma_lo, sigma_hi),
                                0.0, strict=True)
        self.sigma_lo.fill_(lo)
        self.sigma_hi.fill_(hi)
        self.calibrated = True

    # ------------------------------------------------------------------------------- checkpoints
    def checkpoint(self, train: dict[str, Any] | None = None) -> dict[str, Any]:
        """The checkpoint dict that :meth:`save` writes."""
        return {
            "format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "config": self.config(),
            "state_dict": {k: v.detach().cpu().clone() for k, v in self.state_dict().items()},
            "calibration": {"sigma_lo": float(self.sigma_lo), "sigma_hi": float(self.sigma_hi),
                            "calibrated": self.calibrated},
            "versions": library_versions(),
            "train": dict(self.train_info if train is None else train),
        }

    def save(self, path: str | Path, train: dict[str, Any] | None = None) -> Path:
        """Write the checkpoint (atomically: a temporary file, then a rename)."""
        return save_checkpoint(self.checkpoint(train), path)

    @classmethod
    def from_checkpoint(cls, ckpt: Any, source: str = "checkpoint",
                        n_beams: int | None = None) -> UncertaintyPredictor:
        """Build from a checkpoint dict (see :meth:`load`)."""
        check_format(ckpt, source, *_CHECKPOINT_KIND)
        config = dict(ckpt["config"])
        if n_beams is not None and int(config["n_beams"]) != int(n_beams):
            raise ValueError(f"predictor was trained for {config['n_beams']} beams, the env has "
                             f"{n_beams} ({source})")
        config["log_var_bounds"] = tuple(config["log_var_bounds"])
        model = cls(**config)
        model.load_state_dict(ckpt["state_dict"])
        model.calibrated = bool(ckpt["calibration"].get("calibrated", False))
        model.train_info = dict(ckpt.get("train", {}))
        model.eval()
        return model

    @classmethod
    def load(cls, path: str | Path, n_beams: int | None = None) -> UncertaintyPredictor:
        """Load a checkpoint written by :meth:`save`, on the CPU, in eval mode.

        Raises ValueError when ``path`` is not a file, is corrupt or not a predictor checkpoint,
        or when ``n_beams`` is given and differs from the beam count it was trained for.
        """
        path = Path(path)
        ckpt = load_checked(path, "predictor checkpoint", *_CHECKPOINT_KIND)
        return cls.from_checkpoint(ckpt, str(path), n_beams)


class PredictorRunner:
    """Runs a predictor for a team of robots every step: batched, one state per robot.

    This is what :class:`~policies.uncertainty_observation.UncertaintyObservation` uses, and what a
    trainer that runs the predictor itself should use, so both give the same inputs.

    Modes:

    - ``"recurrent"`` (default, as agreed with the SAC work): step mode, the GRU hidden state
      carried from the robot's episode start (reset with :meth:`reset`). After more than T steps
      the network runs on longer histories than it was trained on: ``eval-predictor`` reports
      the difference under ``streaming`` (with a briefly trained model the held-out NLL was
      clearly worse, and sigma about 40% larger, beyond 5 T steps).
    - ``"window"``: every step the predictor reads the robot's last ``window_length`` steps from
      a zero hidden state: paper eq. 4 as written, and exactly the training input (at the
      episode start the window is padded with the first step, as ``ScanHistory`` does); about
      ``window_length`` times the compute (20 robots: ~13 ms a step against ~2 ms, one thread).

    Args:
        predictor: the trained predictor (put in eval mode).
        n_robots: the team size (robot indices 0..n_robots-1).
        mode: ``"recurrent"`` or ``"window"``.
        window_length: T for the window mode (default: the predictor's ``window_length``).
    """

    def __init__(self, predictor: UncertaintyPredictor, n_robots: int, mode: str = "recurrent",
                 window_length: int | None = None):
        if mode not in RUNNER_MODES:
            raise ValueError(f"unknown mode {mode!r}; valid modes: {list(RUNNER_MODES)}")
        self.predictor = predictor.eval()
        self.mode = mode
        self.n_robots = int(n_robots)
        self.T = int(window_length or predictor.window_length)
        p = predictor
        self._dtype = next(p.parameters()).dtype
        self._device = next(p.parameters()).device
        self._hidden = torch.zeros(p.num_layers, self.n_robots, p.hidden_size, dtype=self._dtype,
                                   device=self._device)
        self._window = HistoryBuffer(self.n_robots, self.T, p.n_beams)
        self._fresh = np.ones(self.n_robots, bool)

    def reset(self, robots: np.ndarray | None = None) -> None:
        """Forget the state of ``robots`` (all robots by default): their episode starts anew."""
        sel = slice(None) if robots is None else np.asarray(robots, dtype=np.int64)
        if isinstance(sel, np.ndarray):
            self._hidden[:, torch.as_tensor(sel, device=self._device)] = 0.0
        else:
            self._hidden.zero_()
        self._fresh[sel] = True

    @torch.no_grad()
    def __call__(self, robots: np.ndarray, scans: np.ndarray, velocities: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """One step for ``robots`` (indices): scans (n, B) m, velocities (n, 2).

        Returns the predicted next scan (n, B) in METRES and sigma (n, B) in normalised units.
        """
        robots = np.asarray(robots, dtype=np.int64)
        if not len(robots):
            b = self.predictor.n_beams
            return np.zeros((0, b), np.float32), np.zeros((0, b), np.float32)
        scans = np.asarray(scans, np.float32)
        velocities = np.asarray(velocities, np.float32)
        p = self.predictor
        if self.mode == "recurrent":
            idx = torch.as_tensor(robots, device=self._device)
            pred, log_var, h = p.step(self._tensor(scans), self._tensor(velocities),
                                      self._hidden[:, idx].contiguous())
            self._hidden[:, idx] = h
        else:
            fresh = self._fresh[robots]
            self._window.push(robots[fresh], scans[fresh], velocities[fresh], fill=True)
            self._window.push(robots[~fresh], scans[~fresh], velocities[~fresh], fill=False)
            pred, log_var, _ = p(self._tensor(self._window.scans[robots]),
                                 self._tensor(self._window.velocities[robots]))
            pred, log_var = pred[:, -1], log_var[:, -1]
        self._fresh[robots] = False
        return ((pred * p.max_range).cpu().numpy().astype(np.float32),
                p.sigma(log_var).cpu().numpy().astype(np.float32))

    def _tensor(self, a: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(a, dtype=self._dtype, device=self._device)
