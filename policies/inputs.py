"""What the networks read: flat per-robot observation vectors split into scan channels and extras.

Two layouts, each ``3 * n_beams + 4`` floats per robot, named in :mod:`policies.layouts` (the
observers pack them with the same objects):

- **uncertainty-aware** (:func:`~policies.layouts.uncertainty_layout`, also the layout of
  ``policies.uncertainty_observation.UncertaintyObservation``): ``[scan (m) | goal | velocity |
  predicted_scan (m) | uncertainty]``, the uncertainty being the predictor's per-beam sigma in
  normalised units (metres / max_range). Channels: ``[scan / max_range, predicted_scan /
  max_range, sigma_bar_z]``, where ``sigma_bar_z = clip((sigma - sigma_lo) / (sigma_hi -
  sigma_lo), 0, 1)`` (paper eq. 6).
- **scan stack** (:func:`~policies.layouts.scan_stack_layout`, the baseline, Long et al.):
  ``[scan_{t-2} | scan_{t-1} | scan_t | goal | velocity]``, oldest first. Channels: the three
  scans / max_range.

Extras: ``(goal distance m, goal bearing rad, v, w)``.

Evaluation modes of the uncertainty-aware input (paper section V): ``balanced`` uses the
predicted sigma; ``over_confident`` sets sigma to 0, so the uncertainty channel is 0 and the
mapping of eq. 6 gives ``log_std_min``; ``over_conservative`` doubles the predicted sigma before
the calibration and clipping (for the channel and the mapping alike).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor, nn

from policies.layouts import scan_stack_layout, uncertainty_layout
from policies.mapping import normalised_uncertainty

MODES = ("over_confident", "balanced", "over_conservative")


class NetworkInputs(NamedTuple):
    channels: Tensor        # [B, 3, n_beams]
    extras: Tensor          # [B, 4]: goal (2), velocity (2)
    scan_norm: Tensor       # [B, n_beams]: current scan / max_range
    sigma: Tensor | None    # [B, n_beams]: sigma after the mode (uncertainty-aware only)


def _check_obs(obs: Tensor, dim: int, what: str) -> None:
    if obs.dim() != 2 or obs.shape[1] != dim:
        raise ValueError(
            f"{what} expects observations of shape [batch, {dim}], got {tuple(obs.shape)}"
        )


class ScanStackInput(nn.Module):
    """Splits scan-stack observations (see the module docstring)."""

    def __init__(self, n_beams: int, max_range: float, n_frames: int = 3):
        super().__init__()
        self.n_beams, self.max_range, self.n_frames = int(n_beams), float(max_range), int(n_frames)
        self.layout = scan_stack_layout(self.n_beams, self.n_frames)
        self.obs_dim = self.layout.dim
        self._extras = self.layout.span("goal", "velocity")

    def forward(self, obs: Tensor) -> NetworkInputs:
        _check_obs(obs, self.obs_dim, "ScanStackInput")
        scans = obs[:, self.layout["scans"]]
        channels = scans.reshape(-1, self.n_frames, self.n_beams) / self.max_range
        return NetworkInputs(channels, obs[:, self._extras], channels[:, -1], None)


class UncertaintyInput(nn.Module):
    """Splits uncertainty-aware observations (see the module docstring).

    ``sigma_lo`` / ``sigma_hi`` (buffers) are the predictor's calibration; ``mode`` is one of
    :data:`MODES`.
    """

    sigma_lo: Tensor  # buffers (declared for mypy, which reads them as Tensor | Module)
    sigma_hi: Tensor

    def __init__(self, n_beams: int, max_range: float, sigma_lo: float, sigma_hi: float,
                 mode: str = "balanced"):
        super().__init__()
        self.n_beams, self.max_range = int(n_beams), float(max_range)
        self.layout = uncertainty_layout(self.n_beams)
        self.obs_dim = self.layout.dim
        self._extras = self.layout.span("goal", "velocity")
        if not (float(sigma_hi) > float(sigma_lo) >= 0.0):
            raise ValueError(
                f"uncertainty calibration needs sigma_hi > sigma_lo >= 0, got "
                f"sigma_lo={float(sigma_lo)!r}, sigma_hi={float(sigma_hi)!r}"
            )
        self.register_buffer("sigma_lo", torch.tensor(float(sigma_lo)))
        self.register_buffer("sigma_hi", torch.tensor(float(sigma_hi)))
        self.mode = mode

    @property
    def mode(self) -> str:
        return self._mode

    @mode.setter
    def mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; valid modes: {list(MODES)}")
        self._mode = mode

    def forward(self, obs: Tensor) -> NetworkInputs:
        _check_obs(obs, self.obs_dim, "UncertaintyInput")
        scan_norm = obs[:, self.layout["scan"]] / self.max_range
        predicted = obs[:, self.layout["predicted_scan"]] / self.max_range
        sigma = obs[:, self.layout["uncertainty"]]
        if self._mode == "over_confident":
            sigma = torch.zeros_like(sigma)
        elif self._mode == "over_conservative":
            sigma = 2.0 * sigma
        sigma_bar = normalised_uncertainty(sigma, self.sigma_lo, self.sigma_hi)
        channels = torch.stack([scan_norm, predicted, sigma_bar], dim=1)
        return NetworkInputs(channels, obs[:, self._extras], scan_norm, sigma)


__all__ = ["MODES", "NetworkInputs", "ScanStackInput", "UncertaintyInput"]
