"""The tanh-squashed Gaussian rescaled to the action bounds (SAC's action distribution).

``u ~ N(mean, exp(log_std)^2)`` per action dimension, ``a = low + (tanh(u) + 1) (high - low) / 2``.
Change of variables, the density of ``a`` in the env's action units:

    log p(a) = sum_d [log N(u_d) - log(1 - tanh(u_d)^2) - log((high_d - low_d) / 2)]

``log(1 - tanh(u)^2)`` is computed as ``2 (log 2 - u - softplus(-2u))``, exact and finite for
every ``u``.

:func:`sample` also returns ``log_det = sum_d log |da_d / du_d|``, the change of variables
alone, so that ``log_prob + log_det`` is the Gaussian's log-density before the squashing
(:func:`trainers.sac.learner.entropy_log_prob` uses it for a negative temperature).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor

#: The env's action bounds: v in [0, 1] m/s, w in [-1, 1] rad/s (Long et al. 2018).
ACTION_LOW = (0.0, -1.0)
ACTION_HIGH = (1.0, 1.0)
_LOG_SQRT_2PI = 0.5 * math.log(2 * math.pi)


def log1m_tanh_sq(u: Tensor) -> Tensor:
    """``log(1 - tanh(u)^2)``, numerically stable."""
    return 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))


def squash(u: Tensor, low: Tensor, high: Tensor) -> Tensor:
    """Map pre-tanh values to the action box: ``low + (tanh(u) + 1) (high - low) / 2``."""
    return low + (torch.tanh(u) + 1.0) * (0.5 * (high - low))


def _gaussian_terms(u: Tensor, mean: Tensor, log_std: Tensor) -> Tensor:
    z = (u - mean) * torch.exp(-log_std)
    return -0.5 * z * z - log_std - _LOG_SQRT_2PI


def gaussian_log_prob(u: Tensor, mean: Tensor, log_std: Tensor) -> Tensor:
    """Log-density of the pre-tanh value ``u`` under ``N(mean, exp(log_std)^2)``, summed over the
    last dim."""
    return _gaussian_terms(u, mean, log_std).sum(-1)


def log_det_jacobian(u: Tensor, low: Tensor, high: Tensor) -> Tensor:
    """``sum_d log |d squash(u)_d / du_d|`` = ``sum_d [log(1 - tanh(u_d)^2) + log((high_d -
    low_d) / 2)]``."""
    return (log1m_tanh_sq(u) + torch.log(0.5 * (high - low))).sum(-1)


def log_prob(u: Tensor, mean: Tensor, log_std: Tensor, low: Tensor, high: Tensor) -> Tensor:
    """Log-density (action units) of ``squash(u)``, summed over the last dim."""
    return gaussian_log_prob(u, mean, log_std) - log_det_jacobian(u, low, high)


def sample(mean: Tensor, log_std: Tensor, low: Tensor, high: Tensor,
           noise: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Reparameterised sample with standard-normal ``noise``: returns (action, log_prob of the
    action, log_det of the squashing)."""
    u = mean + torch.exp(log_std) * noise
    log_det = log_det_jacobian(u, low, high)
    return squash(u, low, high), gaussian_log_prob(u, mean, log_std) - log_det, log_det


__all__ = ["ACTION_HIGH", "ACTION_LOW", "gaussian_log_prob", "log1m_tanh_sq", "log_det_jacobian",
           "log_prob", "sample", "squash"]
