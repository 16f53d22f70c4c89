"""``WorldState``: a read-only snapshot of the privileged state of one episode's world.

What a LiDAR robot cannot sense but a classical baseline, a data collector or an evaluation
needs: every robot's exact pose, velocity and goal, the static geometry, the dynamic obstacles
with their velocities, and on request what each beam of the last scan hit. Take one with
:meth:`UncertainCrowdEnv.world_state() <uncertain_crowd.env.UncertainCrowdEnv.world_state>`;
every array is a copy that cannot be written, so a snapshot never changes when the env steps.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from uncertain_crowd.core.lidar import HitKind

if TYPE_CHECKING:
    from uncertain_crowd.core.world import LidarReading, World


def _frozen(a: ArrayLike, dtype: type | None = None) -> np.ndarray:
    out = np.array(a, dtype=dtype, copy=True)
    out.flags.writeable = False
    return out


def static_arrays(world: World) -> dict[str, np.ndarray]:
    """The parts of a snapshot that stay fixed for an episode, built once per world (read-only,
    so every snapshot of the episode shares them)."""
    cached = world.snapshot_cache.get("static")
    if cached is None:
        obstacles, dynamic = world.layout.obstacles, world.layout.dynamic_obstacles
        cached = {
            "radii": _frozen(np.full(world.n_robots, world.robots.radius)),
            "segments": _frozen(world.static.segments),
            "circles": _frozen(world.static.circles),
            "obstacle_centers": _frozen(np.array([o.center for o in obstacles],
                                                 np.float64).reshape(-1, 2)),
            "obstacle_radii": _frozen([o.bounding_radius() for o in obstacles], np.float64),
            "obstacle_noise_std": _frozen([o.noise_std for o in obstacles], np.float64),
            "dynamic_radii": _frozen(world.dynamic_radii, np.float64),
            "dynamic_noise_std": _frozen([d.noise_std for d in dynamic], np.float64),
        }
        world.snapshot_cache["static"] = cached
    return cached


@dataclass(frozen=True)
class WorldState:
    """The world after the latest ``reset`` or ``step``. Rows of the robot arrays follow
    ``agents`` (the env's ``possible_agents``), ended robots included; metres, radians, seconds,
    world frame.

    Attributes:
        agents: robot names, one per row of the robot arrays.
        episode: how many resets the env has done (1 in the first episode).
        num_cycles: control steps since the reset.
        dt: the control step (s).
        scenario: the scenario that built this episode's layout (for ``multi_scenario``, the
            member drawn at this reset).
        positions: ``(N, 2)`` robot centres.
        headings: ``(N,)`` robot headings (rad, counter-clockwise from +x).
        commands: ``(N, 2)`` the command (v m/s, w rad/s) in effect; (0, 0) once ended.
        velocities: ``(N, 2)`` the command's linear velocity in the world frame,
            ``v (cos heading, sin heading)``.
        goals: ``(N, 2)`` goal points.
        radii: ``(N,)`` robot radii.
        active: ``(N,)`` bool, the robot is still in its episode.
        present: ``(N,)`` bool, the robot has a body in the world (live, or parked after its end
            with ``ended_robots="park"``).
        segments: ``(M, 4)`` static line segments ``[x1, y1, x2, y2]``: walls and the edges of
            polygon obstacles.
        circles: ``(K, 3)`` static discs ``[x, y, r]``.
        obstacle_centers: ``(P, 2)`` centres of the static obstacles, in layout order.
        obstacle_radii: ``(P,)`` their bounding radii.
        obstacle_noise_std: ``(P,)`` their perception-noise levels (m; 0: plain).
        dynamic_positions: ``(D, 2)`` dynamic obstacles' centres.
        dynamic_velocities: ``(D, 2)`` their velocities in the last step.
        dynamic_radii: ``(D,)`` their radii.
        dynamic_noise_std: ``(D,)`` their perception-noise levels (m).
        scan: the last observation's LiDAR reading (robots, ranges, hit kinds, owners), with
            ``world_state(scan=True)``; None otherwise or before the first observation.
    """

    agents: tuple[str, ...]
    episode: int
    num_cycles: int
    dt: float
    scenario: str
    positions: np.ndarray
    headings: np.ndarray
    commands: np.ndarray
    velocities: np.ndarray
    goals: np.ndarray
    radii: np.ndarray
    active: np.ndarray
    present: np.ndarray
    segments: np.ndarray
    circles: np.ndarray
    obstacle_centers: np.ndarray
    obstacle_radii: np.ndarray
    obstacle_noise_std: np.ndarray
    dynamic_positions: np.ndarray
    dynamic_velocities: np.ndarray
    dynamic_radii: np.ndarray
    dynamic_noise_std: np.ndarray
    scan: LidarReading | None = None

    @classmethod
    def of(cls, world: World, agents: tuple[str, ...], episode: int, num_cycles: int,
           scenario: str, scan: bool = False) -> WorldState:
        """A snapshot of ``world`` (copies)."""
        robots = world.robots
        reading = None
        if scan and world.last_scan is not None:
            r = world.last_scan
            reading = type(r)(*(_frozen(a) for a in r))
        return cls(
            agents=tuple(agents), episode=int(episode), num_cycles=int(num_cycles),
            dt=float(world.dt), scenario=str(scenario),
            positions=_frozen(robots.positions), headings=_frozen(robots.headings),
            commands=_frozen(robots.commands), velocities=_frozen(robots.velocities()),
            goals=_frozen(robots.goals), active=_frozen(robots.active),
            present=_frozen(robots.present), dynamic_positions=_frozen(world.dynamic_positions),
            dynamic_velocities=_frozen(world.dynamic_velocities), scan=reading,
            **static_arrays(world),
        )

    def beam_noise_std(self) -> np.ndarray:
        """``(n, B)``: the perception-noise level (m) of what each beam of :attr:`scan` hit; 0
        for plain obstacles, walls, robots and beams that hit nothing."""
        if self.scan is None:
            raise ValueError("beam_noise_std() needs the scan: take the state with "
                             "world_state(scan=True) after a reset")
        kind, owner = self.scan.kind, self.scan.owner
        std = np.zeros(kind.shape)
        for k, table in ((HitKind.OBSTACLE, self.obstacle_noise_std),
                         (HitKind.DYNAMIC, self.dynamic_noise_std)):
            mask = kind == k
            if mask.any():
                std[mask] = table[owner[mask]]
        return std

    def __repr__(self) -> str:
        shapes = ", ".join(f"{f.name}={getattr(self, f.name).shape}" for f in fields(self)
                           if isinstance(getattr(self, f.name), np.ndarray))
        return (f"WorldState(episode={self.episode}, num_cycles={self.num_cycles}, "
                f"scenario={self.scenario!r}, {shapes})")


__all__ = ["WorldState"]
