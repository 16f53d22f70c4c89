"""Training schedules: the temperature decay of paper section IV-C and the learning-rate drop.

- :class:`TemperatureSchedule`: ``alpha = max(alpha_l, alpha_h - v_decay * k)`` after ``k``
  gradient updates (Table I: alpha_h 0.1, alpha_l -0.01, v_decay 5e-6; the paper does not name
  the unit of k: we read it as one gradient update). It reaches alpha_l at
  ``k = (alpha_h - alpha_l) / v_decay`` = 22,000 updates and stays there. A negative alpha
  rewards low entropy: the policy learns to avoid uncertain regions.
- :class:`LearningRateSchedule`: ``lr`` before episode ``drop_episode``, ``lr_after`` from it on
  (paper: 1e-3, then 1e-4 from episode 200).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TemperatureSchedule:
    """alpha(k) = max(alpha_l, alpha_h - v_decay * k), k = gradient updates done."""

    alpha_h: float = 0.1
    alpha_l: float = -0.01
    v_decay: float = 5e-6

    def __post_init__(self) -> None:
        if not self.alpha_h >= self.alpha_l:
            raise ValueError(
                f"alpha_h must be >= alpha_l, got alpha_h={self.alpha_h}, alpha_l={self.alpha_l}"
            )
        if not self.v_decay >= 0:
            raise ValueError(f"v_decay must be >= 0, got {self.v_decay}")

    def __call__(self, k: int) -> float:
        return max(self.alpha_l, self.alpha_h - self.v_decay * k)

    @property
    def floor_update(self) -> float:
        """The update count at which alpha reaches alpha_l (inf when v_decay is 0)."""
        if self.v_decay == 0:
            return float("inf") if self.alpha_h > self.alpha_l else 0.0
        return (self.alpha_h - self.alpha_l) / self.v_decay


@dataclass(frozen=True)
class LearningRateSchedule:
    """lr until episode ``drop_episode`` (exclusive), then ``lr_after``."""

    lr: float = 1e-3
    lr_after: float = 1e-4
    drop_episode: int = 200

    def __call__(self, episode: int) -> float:
        return self.lr if episode < self.drop_episode else self.lr_after


__all__ = ["LearningRateSchedule", "TemperatureSchedule"]
