"""Confidence intervals for the outcome rates of an evaluation."""

from __future__ import annotations

import math


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927).

    With ``p = successes / n``::

        centre    = (p + z^2 / (2n)) / (1 + z^2 / n)
        half-width = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2))

    Unlike the normal (Wald) interval it stays inside [0, 1] and does not collapse to a point at
    0 or n successes. ``z = 1.96`` gives the 95 % interval.

    Args:
        successes: number of successes, in [0, n].
        n: number of trials, >= 1.
        z: standard-normal quantile of the two-sided level, > 0.

    Returns:
        (low, high), clipped to [0, 1].
    """
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    if isinstance(successes, bool) or int(successes) != successes or not 0 <= successes <= n:
        raise ValueError(f"successes must be an integer in [0, n] = [0, {n}], got {successes!r}")
    if not (math.isfinite(z) and z > 0):
        raise ValueError(f"z must be a finite number > 0, got {z!r}")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


__all__ = ["auroc", "wilson_interval"]


def auroc(positives, negatives) -> float:
    """The area under the ROC curve of a score that should be higher on ``positives``: the
    probability that a random positive scores above a random negative, ties counting one half
    (the Mann-Whitney U statistic over ``len(positives) * len(negatives)``); NaN when either is
    empty."""
    import numpy as np

    pos = np.asarray(positives, dtype=np.float64).ravel()
    neg = np.asarray(negatives, dtype=np.float64).ravel()
    if not len(pos) or not len(neg):
        return float("nan")
    values, inverse, counts = np.unique(np.concatenate([pos, neg]), return_inverse=True,
                                        return_counts=True)
    mid_rank = np.cumsum(counts) - (counts - 1) / 2.0  # 1-based ranks, ties averaged
    ranks = mid_rank[inverse]
    n1 = len(pos)
    return float((ranks[:n1].sum() - n1 * (n1 + 1) / 2) / (n1 * len(neg)))
