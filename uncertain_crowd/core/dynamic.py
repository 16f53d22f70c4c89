"""Scripted, non-reactive dynamic obstacles.

A dynamic obstacle is a disc that moves on its own script and never reacts to anyone: it is a
Box2D kinematic body, so it pushes robots out of its way and robots cannot push it. LiDAR sees it
and contacts with it are collisions, but it is not an agent.

Scripts (``motion``):

- ``"to_goal"``: straight to the last waypoint at ``speed``, then stop (the paper's encounter
  obstacle: "goes to the goal without any avoidance action").
- ``"back_and_forth"``: along the waypoints, then back, forever.
- ``"random_walk"``: heading follows a random walk; every step the heading changes by a Gaussian of
  ``jitter`` rad (the env's seeded generator), and the mover reflects off the ``bounds`` box. This
  is behavioural uncertainty: its motion cannot be predicted from its past.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MOTIONS = ("to_goal", "back_and_forth", "random_walk")


@dataclass(frozen=True)
class DynamicObstacle:
    """A scripted disc. ``waypoints`` start at the initial position (metres, world frame)."""

    waypoints: tuple[tuple[float, float], ...]
    radius: float = 0.12
    speed: float = 0.5
    motion: str = "to_goal"
    jitter: float = 0.3
    bounds: tuple[float, float, float, float] | None = None
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        if self.motion not in MOTIONS:
            raise ValueError(f"unknown motion {self.motion!r}; valid motions: {list(MOTIONS)}")
        if len(self.waypoints) < 1 or (self.motion != "random_walk" and len(self.waypoints) < 2):
            raise ValueError(
                f"motion {self.motion!r} needs a start and at least one more waypoint, "
                f"got {self.waypoints}"
            )
        for name in ("radius", "speed", "jitter", "noise_std"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0 or (name == "radius" and value == 0):
                raise ValueError(f"dynamic obstacle {name} must be finite and >= 0, got {value!r}")
        if self.motion == "random_walk" and self.bounds is None:
            raise ValueError("motion 'random_walk' needs bounds (xmin, ymin, xmax, ymax)")


class DynamicScript:
    """The state of one obstacle's script; ``velocity`` gives the next step's velocity."""

    def __init__(self, spec: DynamicObstacle, rng: np.random.Generator):
        self.spec = spec
        self.rng = rng
        self.target = 1
        self.direction = 1
        start, nxt = np.asarray(spec.waypoints[0]), np.asarray(spec.waypoints[-1])
        if spec.motion == "random_walk":
            self.heading = float(rng.uniform(-np.pi, np.pi))
        else:
            d = nxt - start
            self.heading = float(np.arctan2(d[1], d[0]))

    def velocity(self, position: np.ndarray, dt: float) -> tuple[float, float]:
        spec = self.spec
        if spec.motion == "random_walk":
            self.heading += float(self.rng.normal(0.0, spec.jitter))
            v = spec.speed * np.array([np.cos(self.heading), np.sin(self.heading)])
            assert spec.bounds is not None  # __post_init__: random_walk needs bounds
            xmin, ymin, xmax, ymax = spec.bounds
            nxt = position + v * dt
            if not xmin + spec.radius <= nxt[0] <= xmax - spec.radius:
                v[0] = -v[0]
            if not ymin + spec.radius <= nxt[1] <= ymax - spec.radius:
                v[1] = -v[1]
            self.heading = float(np.arctan2(v[1], v[0]))
            return float(v[0]), float(v[1])
        pts = spec.waypoints
        while True:
            goal = np.asarray(pts[self.target])
            delta = goal - position
            dist = float(np.hypot(*delta))
            if dist > 1e-6:
                break
            if not self._advance():
                return 0.0, 0.0
        step = min(spec.speed, dist / dt)
        return float(delta[0] / dist * step), float(delta[1] / dist * step)

    def _advance(self) -> bool:
        n = len(self.spec.waypoints)
        if self.spec.motion == "to_goal":
            if self.target == n - 1:
                return False
            self.target += 1
            return True
        nxt = self.target + self.direction
        if not 0 <= nxt < n:
            self.direction = -self.direction
            nxt = self.target + self.direction
        self.target = nxt
        return True
