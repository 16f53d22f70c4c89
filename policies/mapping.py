"""The uncertainty mapping of paper eq. (6): from the predicted per-beam uncertainty to the
log-std of the action distribution.

The std of the uncertainty-aware actor is not learned: it is this pure function of the current
scan and the predictor's per-beam sigma. Closer beams weigh more (the ``2 - o_bar`` term), and
the result is rescaled from [0, 1] to ``[log_std_min, log_std_max]`` (Table I: -2 and 2).
"""

from __future__ import annotations

from torch import Tensor


def _check_bounds(sigma_lo: float | Tensor, sigma_hi: float | Tensor) -> None:
    lo, hi = float(sigma_lo), float(sigma_hi)
    if not (hi > lo):
        raise ValueError(
            f"uncertainty calibration needs sigma_hi > sigma_lo, got sigma_lo={lo!r}, "
            f"sigma_hi={hi!r}"
        )


def normalised_uncertainty(sigma: Tensor, sigma_lo: float | Tensor,
                           sigma_hi: float | Tensor) -> Tensor:
    """sigma_bar_z = clip((sigma - sigma_lo) / (sigma_hi - sigma_lo), 0, 1), per beam (eq. 6).

    ``sigma`` is the predictor's std in normalised units (metres / max_range); ``sigma_lo`` and
    ``sigma_hi`` are the predictor's calibration (its ``sigma_lo`` / ``sigma_hi`` buffers).
    """
    _check_bounds(sigma_lo, sigma_hi)
    return ((sigma - sigma_lo) / (sigma_hi - sigma_lo)).clamp(0.0, 1.0)


def uncertainty_mapping(
    scan_norm: Tensor,
    sigma: Tensor,
    sigma_lo: float | Tensor,
    sigma_hi: float | Tensor,
    log_std_min: float = -2.0,
    log_std_max: float = 2.0,
) -> Tensor:
    """Paper eq. (6): the action log-std of each robot from its scan and predicted uncertainty.

    Args:
        scan_norm: ``[..., N]`` the scan divided by the LiDAR's max range (o_bar, in [0, 1]).
        sigma: ``[..., N]`` the predicted per-beam std, normalised units (see
            :func:`normalised_uncertainty`).
        sigma_lo, sigma_hi: the calibration that maps sigma to [0, 1].
        log_std_min, log_std_max: sigma_min and sigma_max of Table I.

    Returns:
        ``[...]`` one log-std per robot (used for both action dimensions):
        ``log_std_min + (log_std_max - log_std_min) * sum_i sigma_bar_z^i (2 - o_bar^i) / (2N)``.
    """
    if scan_norm.shape != sigma.shape:
        raise ValueError(
            f"scan_norm and sigma must have the same shape, got {tuple(scan_norm.shape)} and "
            f"{tuple(sigma.shape)}"
        )
    if not log_std_max > log_std_min:
        raise ValueError(
            f"log_std_max must exceed log_std_min, got {log_std_min!r}, {log_std_max!r}"
        )
    sigma_bar_a = mapped_uncertainty(scan_norm, sigma, sigma_lo, sigma_hi)
    return log_std_min + (log_std_max - log_std_min) * sigma_bar_a  # eq. (6)


def mapped_uncertainty(scan_norm: Tensor, sigma: Tensor, sigma_lo: float | Tensor,
                       sigma_hi: float | Tensor) -> Tensor:
    """sigma_bar_a of eq. (6), in [0, 1]: ``sum_i sigma_bar_z^i (2 - o_bar^i) / (2N)`` per
    robot (``[..., N]`` -> ``[...]``), the uncertainty that the log-std rescales."""
    n_beams = scan_norm.shape[-1]
    sigma_bar_z = normalised_uncertainty(sigma, sigma_lo, sigma_hi)
    return (sigma_bar_z * (2.0 - scan_norm)).sum(-1) / (2 * n_beams)  # eq. (6)


def speed_cap(sigma_bar_a: Tensor, gain: float) -> Tensor:
    """The share of the top linear speed allowed at mapped uncertainty ``sigma_bar_a``:
    ``1 / (1 + gain * sigma_bar_a)``, 1 at no uncertainty and strictly decreasing in it for
    ``gain > 0`` (the structural caution option, not in the paper; ``gain = 0``: no cap)."""
    return 1.0 / (1.0 + gain * sigma_bar_a)


__all__ = ["mapped_uncertainty", "normalised_uncertainty", "speed_cap", "uncertainty_mapping"]
