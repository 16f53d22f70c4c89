"""The simulator core, free of PettingZoo: a Box2D world of differential-drive robots.

The core imports only the core and :mod:`uncertain_crowd.validation`, neither PettingZoo nor
Gymnasium (ARCHITECTURE.md at the repository's root: layers, where to add a scenario or a
wrapper).

Robots are dynamic Box2D discs. Every control step the command (v, w) of each robot is applied
as its body velocity (v along the heading, w about its centre) and the world advances ``dt``
seconds; Box2D integrates the motion and resolves contacts. A collision is a touching Box2D
contact between a robot and anything else (wall, obstacle, robot, dynamic obstacle). Box2D gives
polygons and walls a skin of ``b2_polygonRadius`` (1 cm): a robot touches a wall or a box when its
disc comes within 1 cm of the surface; discs have no skin. The LiDAR measures the true surfaces.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from Box2D import b2_staticBody, b2World

from uncertain_crowd.core.dynamic import DynamicScript
from uncertain_crowd.core.geometry import CircleObstacle, GeometryError, static_primitives
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.core.lidar import HitKind, LidarConfig, cast_rays, reference_scan
from uncertain_crowd.core.robots import RobotState

ENDED_ROBOTS = ("remove", "park")
LIDAR_BACKENDS = ("numba", "box2d")
VELOCITY_ITERATIONS = 8
POSITION_ITERATIONS = 3


class LidarReading(NamedTuple):
    """One scan of some robots, as :meth:`World.scan` returned it (perception noise included).

    ``robots`` (n,) the robot indices, in row order; ``ranges`` (n, B) float32 metres; ``kind``
    (n, B) :class:`HitKind` codes; ``owner`` (n, B) the index of what each beam hit (-1: nothing).
    """

    robots: np.ndarray
    ranges: np.ndarray
    kind: np.ndarray
    owner: np.ndarray


class World:
    """One episode's physics and sensing.

    Args:
        layout: what the scenario built.
        robot_radius: radius of every robot's disc (metres).
        lidar: beam geometry.
        dt: control step (seconds).
        ended_robots: what happens to the body of a robot whose episode ended: ``"remove"`` takes
            it out of the world (default); ``"park"`` leaves it where it stopped, as a static
            obstacle that others see and can hit.
        rng: the generator for sensor noise and random-walk obstacles.
        lidar_backend: ``"numba"`` (the compiled kernel, default) or ``"box2d"`` (Box2D's
            ``RayCast`` per beam: the slow reference, for tests and the benchmark).
    """

    def __init__(
        self,
        layout: Layout,
        robot_radius: float,
        lidar: LidarConfig,
        dt: float,
        ended_robots: str,
        rng: np.random.Generator,
        lidar_backend: str = "numba",
    ):
        if ended_robots not in ENDED_ROBOTS:
            raise ValueError(
                f"unknown ended_robots {ended_robots!r}; valid choices: {list(ENDED_ROBOTS)}"
            )
        if lidar_backend not in LIDAR_BACKENDS:
            raise ValueError(
                f"unknown lidar_backend {lidar_backend!r}; valid choices: {list(LIDAR_BACKENDS)}"
            )
        self.lidar_backend = lidar_backend
        self.layout = layout
        self.lidar = lidar
        self.dt = float(dt)
        self.ended_robots = ended_robots
        self.rng = rng
        self.n_robots = layout.n_robots
        #: Every robot's pose, goal, command and status (:class:`RobotState`), kept in step
        #: with the Box2D bodies.
        self.robots = RobotState.at_start(layout, robot_radius)

        self.b2 = b2World(gravity=(0, 0), doSleep=False)
        self._build_static()
        self.robot_bodies = []
        for i, (x, y, th) in enumerate(layout.starts):
            body = self.b2.CreateDynamicBody(position=(x, y), angle=th, fixedRotation=False)
            body.CreateCircleFixture(radius=self.robots.radius, density=1.0, friction=0.0)
            body.userData = (HitKind.ROBOT, i)
            self.robot_bodies.append(body)
        # read the poses back: Box2D stores them in float32, and every later step reads them
        self.robots.positions[:] = np.array(
            [(b.position.x, b.position.y) for b in self.robot_bodies],
            dtype=np.float64).reshape(-1, 2)
        self.robots.headings[:] = [b.angle for b in self.robot_bodies]
        self._build_dynamic(rng)
        self._angles = lidar.angles
        self._da = float(self._angles[1] - self._angles[0]) if lidar.n_beams > 1 else 1.0
        #: The most recent :meth:`scan` (None before the first): what the robots last observed.
        #: The renderer draws its rays from it, so drawing never scans again (a scan with noisy
        #: obstacles draws from the generator and would change the episode).
        self.last_scan: LidarReading | None = None
        #: What :mod:`uncertain_crowd.core.state` builds once per episode (static geometry).
        self.snapshot_cache: dict[str, dict[str, np.ndarray]] = {}
        self._rebuild_lookup()

    # ----------------------------------------------------------------------------- construction
    def _build_static(self) -> None:
        layout = self.layout
        for i, wall in enumerate(layout.walls):
            body = self.b2.CreateStaticBody()
            body.CreateEdgeFixture(vertices=[wall.start, wall.end], friction=0.0)
            body.userData = (HitKind.WALL, i)
        for i, obs in enumerate(layout.obstacles):
            if isinstance(obs, CircleObstacle):
                body = self.b2.CreateStaticBody(position=obs.center)
                body.CreateCircleFixture(radius=obs.radius, friction=0.0)
            else:
                body = self.b2.CreateStaticBody()
                try:
                    body.CreatePolygonFixture(vertices=list(obs.vertices), friction=0.0)
                except AssertionError as err:  # Box2D's float32 checks (area, convex hull)
                    raise GeometryError(
                        f"obstacle {i}, a polygon of bounding radius {obs.bounding_radius():.3g} "
                        f"m at {obs.center}, is too small for Box2D so far from the origin "
                        f"(float32: {str(err).rsplit(': ', 1)[-1]}); use larger obstacles or "
                        f"a smaller scene"
                    ) from None
            body.userData = (HitKind.OBSTACLE, i)
        self.static = static_primitives(layout.walls, layout.obstacles)
        obstacle_noise = np.array([o.noise_std for o in layout.obstacles], dtype=np.float64)
        self._obstacle_noise = obstacle_noise.reshape(-1)
        self._dynamic_noise = np.array(
            [d.noise_std for d in layout.dynamic_obstacles], dtype=np.float64
        ).reshape(-1)
        self._any_noise = bool(np.any(obstacle_noise > 0) or np.any(self._dynamic_noise > 0))

    def _build_dynamic(self, rng: np.random.Generator) -> None:
        specs = self.layout.dynamic_obstacles
        self.dynamic_bodies, self.dynamic_scripts = [], []
        for j, spec in enumerate(specs):
            body = self.b2.CreateKinematicBody(position=spec.waypoints[0])
            body.CreateCircleFixture(radius=spec.radius, density=1.0, friction=0.0)
            body.userData = (HitKind.DYNAMIC, j)
            self.dynamic_bodies.append(body)
            self.dynamic_scripts.append(DynamicScript(spec, rng))
        self.dynamic_positions = np.array([spec.waypoints[0] for spec in specs],
                                          dtype=np.float64).reshape(-1, 2)
        self.dynamic_velocities = np.zeros_like(self.dynamic_positions)
        self.dynamic_radii = np.array([s.radius for s in specs]).reshape(-1)

    def _rebuild_lookup(self) -> None:
        # primitive index -> (kind, owner); the last entry stands for "nothing hit"
        st = self.static
        robots = np.flatnonzero(self.robots.present)
        n_dyn = len(self.dynamic_bodies)
        self._present_robots = robots
        kinds = np.concatenate([
            st.segment_kind, st.circle_kind,
            np.full(len(robots), HitKind.ROBOT, np.int8),
            np.full(n_dyn, HitKind.DYNAMIC, np.int8), [HitKind.NONE],
        ]).astype(np.int8)
        owners = np.concatenate([
            st.segment_owner, st.circle_owner, robots, np.arange(n_dyn), [-1]
        ]).astype(np.int32)
        self._prim_kind, self._prim_owner = kinds, owners
        # robot i's own circle in the per-step circle array, for the robots that scan
        self._circle_of_robot = np.full(self.n_robots, -1, np.int64)
        self._circle_of_robot[robots] = len(st.circles) + np.arange(len(robots))

    # ------------------------------------------------------------------------------- dynamics
    def step(self, commands: np.ndarray) -> None:
        """Apply (v, w) commands (N, 2) to the active robots and advance one control step."""
        active = np.flatnonzero(self.robots.active)
        cmd = commands[active]
        self.robots.commands[active] = cmd
        th = self.robots.headings[active]
        v = cmd[:, 0]
        rows = active.tolist()
        bodies = self.robot_bodies
        for i, vx, vy, w in zip(rows, (v * np.cos(th)).tolist(), (v * np.sin(th)).tolist(),
                                cmd[:, 1].tolist()):
            body = bodies[i]
            body.linearVelocity = (vx, vy)
            body.angularVelocity = w
        for j, (body, script) in enumerate(zip(self.dynamic_bodies, self.dynamic_scripts)):
            body.linearVelocity = script.velocity(self.dynamic_positions[j], self.dt)
        self.b2.Step(self.dt, VELOCITY_ITERATIONS, POSITION_ITERATIONS)
        self.b2.contactManager.Collide()  # touching flags for the new positions
        read = [(p.x, p.y, b.angle) for b in (bodies[i] for i in rows) for p in (b.position,)]
        if read:
            poses = np.asarray(read)
            self.robots.positions[active] = poses[:, :2]
            self.robots.headings[active] = poses[:, 2]
        for j, body in enumerate(self.dynamic_bodies):
            p, v = body.position, body.linearVelocity
            self.dynamic_positions[j] = p.x, p.y
            self.dynamic_velocities[j] = v.x, v.y

    def collisions(self) -> np.ndarray:
        """(N,) bool: active robots in a touching contact now; fills ``collided_with``."""
        hit = np.zeros(self.n_robots, dtype=bool)
        for contact in self.b2.contacts:
            if not contact.touching:
                continue
            a = contact.fixtureA.body.userData
            b = contact.fixtureB.body.userData
            for me, other in ((a, b), (b, a)):
                if me[0] == HitKind.ROBOT and self.robots.active[me[1]]:
                    hit[me[1]] = True
                    self.robots.collided_with[me[1]] = other
        return hit

    def end_robot(self, i: int) -> None:
        """End robot ``i``'s episode: remove its body or park it, as ``ended_robots`` says."""
        self.robots.end(i)
        body = self.robot_bodies[i]
        if self.ended_robots == "remove":
            self.b2.DestroyBody(body)
            self.robot_bodies[i] = None
            self.robots.present[i] = False
            self._rebuild_lookup()
        else:
            body.linearVelocity = (0, 0)
            body.angularVelocity = 0
            body.type = b2_staticBody

    # -------------------------------------------------------------------------------- sensing
    def circles(self) -> np.ndarray:
        """All discs for this step's scans: static circles, present robots, dynamic obstacles."""
        robots = self._present_robots
        s, r = len(self.static.circles), len(robots)
        out = np.empty((s + r + len(self.dynamic_bodies), 3))
        out[:s] = self.static.circles
        out[s:s + r, :2] = self.robots.positions[robots]
        out[s:s + r, 2] = self.robots.radius
        if self.dynamic_bodies:
            out[s + r:, :2] = self.dynamic_positions
            out[s + r:, 2] = self.dynamic_radii
        return out

    def scan(self, robots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """LiDAR for the given robot indices: ranges (n, B) float32, hit kind (n, B) int8, owner.

        Beams that hit an obstacle with a perception-noise level get Gaussian range noise of that
        standard deviation from the world's generator, clipped to ``[0, max_range]``. The result
        is also kept (copied) in :attr:`last_scan`.
        """
        n, b = len(robots), self.lidar.n_beams
        state = self.robots
        if self.lidar_backend == "box2d":
            ranges, hits = reference_scan(
                self.b2, state.positions[robots], state.headings[robots], self._angles,
                self.lidar.max_range, ignore=[self.robot_bodies[i] for i in robots])
            kind = np.array([[h[0] if h else HitKind.NONE for h in row] for row in hits],
                            dtype=np.int8).reshape(n, b)
            owner = np.array([[h[1] if h else -1 for h in row] for row in hits],
                             dtype=np.int32).reshape(n, b)
        else:
            ranges = np.empty((n, b), dtype=np.float64)
            prim = np.empty((n, b), dtype=np.int64)
            cast_rays(
                state.positions[robots], state.headings[robots], float(self._angles[0]), self._da,
                b, float(self.lidar.max_range), self.static.segments, self.circles(),
                self._circle_of_robot[robots], ranges, prim,
            )
            kind, owner = self._prim_kind[prim], self._prim_owner[prim]
        if self._any_noise:
            std = np.zeros((n, b))
            for k, table in ((HitKind.OBSTACLE, self._obstacle_noise),
                             (HitKind.DYNAMIC, self._dynamic_noise)):
                mask = kind == k
                if mask.any():
                    std[mask] = table[owner[mask]]
            noisy = std > 0
            if noisy.any():
                ranges[noisy] += self.rng.normal(0.0, 1.0, int(noisy.sum())) * std[noisy]
                np.clip(ranges, 0.0, self.lidar.max_range, out=ranges)
        ranges = ranges.astype(np.float32)
        self.last_scan = LidarReading(np.array(robots, dtype=np.int64), ranges.copy(), kind, owner)
        return ranges, kind, owner
