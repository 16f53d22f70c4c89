"""The robots' state in one episode: one typed record of arrays with a row per robot.

Row ``i`` is the robot ``robot_i`` of the env. :class:`~uncertain_crowd.core.world.World` owns
one :class:`RobotState` and writes it (``World.robots``); Box2D holds the bodies, this record
holds what the env, the renderer and :class:`~uncertain_crowd.core.state.WorldState` read.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uncertain_crowd.core.layout import Layout


def _wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi]."""
    return np.arctan2(np.sin(a), np.cos(a))


@dataclass(eq=False)
class RobotState:
    """Every robot's pose, goal, command and status (world frame, metres, radians, seconds).

    Attributes:
        radius: the radius of every robot's disc (m).
        positions: ``(N, 2)`` float64 centres, as Box2D reports them after each step.
        headings: ``(N,)`` float64 headings (rad, counter-clockwise from +x).
        goals: ``(N, 2)`` float64 goal points.
        commands: ``(N, 2)`` float64 the command (v m/s, w rad/s) in effect; zero once ended.
        active: ``(N,)`` bool, still in its episode.
        present: ``(N,)`` bool, has a body in the world (False once removed).
        collided_with: per robot, ``(HitKind, owner)`` of its last touching contact, or None.
    """

    radius: float
    positions: np.ndarray
    headings: np.ndarray
    goals: np.ndarray
    commands: np.ndarray
    active: np.ndarray
    present: np.ndarray
    collided_with: list[tuple[int, int] | None] = field(default_factory=list)

    def __post_init__(self) -> None:
        n = len(self.positions)
        shapes = {"positions": (n, 2), "headings": (n,), "goals": (n, 2), "commands": (n, 2),
                  "active": (n,), "present": (n,)}
        for name, shape in shapes.items():
            got = np.shape(getattr(self, name))
            if got != shape:
                raise ValueError(f"RobotState.{name} must have shape {shape} for {n} robots, "
                                 f"got {got}")
        if not self.collided_with:
            self.collided_with = [None] * n
        if len(self.collided_with) != n:
            raise ValueError(f"RobotState.collided_with must have {n} entries, got "
                             f"{len(self.collided_with)}")

    @classmethod
    def at_start(cls, layout: Layout, radius: float) -> RobotState:
        """The robots at the layout's starts: at rest, active, present."""
        n = layout.n_robots
        return cls(radius=float(radius), positions=layout.starts[:, :2].copy(),
                   headings=layout.starts[:, 2].copy(), goals=layout.goals.copy(),
                   commands=np.zeros((n, 2)), active=np.ones(n, dtype=bool),
                   present=np.ones(n, dtype=bool))

    def __len__(self) -> int:
        return len(self.positions)

    def velocities(self) -> np.ndarray:
        """``(N, 2)``: each robot's linear velocity in the world frame (m/s), from its command."""
        heading = self.headings
        return self.commands[:, :1] * np.column_stack([np.cos(heading), np.sin(heading)])

    def goal_polar(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Robots ``idx``'s goals in their own frames: distance (m) and bearing (rad, [-pi, pi],
        positive to the left)."""
        delta = self.goals[idx] - self.positions[idx]
        return (np.hypot(delta[:, 0], delta[:, 1]),
                _wrap_angle(np.arctan2(delta[:, 1], delta[:, 0]) - self.headings[idx]))

    def end(self, i: int) -> None:
        """Robot ``i``'s episode ended: inactive, its command zero."""
        self.active[i] = False
        self.commands[i] = 0.0


__all__ = ["RobotState"]
