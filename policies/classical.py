"""Classical baselines: ORCA and social force from ``navground``, fed privileged state.

Long et al. (2018) compare their learned policy with NH-ORCA; the paper's baselines follow. We take
the behaviours from ``navground.core`` rather than ``pyrvo`` (RVO2): navground has differential-
drive (two-wheel) kinematics and turns the collision-free velocity into a feasible (v, w) command
itself, and it needs only numpy and PyYAML. pyrvo is holonomic (it returns a planar velocity that
a unicycle cannot follow) and comes with its own simulator, which we do not use.

**Privileged information.** These controllers do not read the LiDAR. Every step they read, from
``env.unwrapped.world``, each robot's exact position, heading and velocity, its goal, the exact
positions and velocities of every robot and dynamic obstacle within ``sensing_radius``, and the
static geometry (walls and polygon edges as line segments, circular obstacles as navground
discs). The LiDAR policies get none of this: these baselines show what a non-learned controller
with full knowledge of the state does, and sensor wrappers (``SensorMalfunction``, noise) do not
affect them by construction.

One navground behaviour per robot, updated from the world before each command:

- kinematics: ``TwoWheelsDifferentialDriveKinematics`` with wheel speeds up to ``v_max`` = 1 m/s
  and a wheel axis of ``2 v_max / w_max`` = 2 m, so that both env bounds hold, v <= 1 m/s and
  |w| <= 1 rad/s (the feasible set is the diamond |v| + |w| <= 1, inside the env's box); it never
  plans backwards (the env's v >= 0). The command is clipped to the action space anyway.
- radius: ``env.unwrapped.robot_radius + safety_margin``; others are given with their true radius.
- target: the goal point with a tolerance of half the env's goal tolerance.
- neighbours: the other robots that still have a body (with the velocity their last command
  gives; parked ones stand still) and the dynamic obstacles (``world.dynamic_velocities``).

Measured with the defaults (20 seeds each; success / collision / stuck per robot): ORCA on
``sensor_malfunction`` 1.00 / 0.00 / 0.00 (400 robots), on ``circle`` with 5 cm position jitter
0.92 / 0.04 / 0.04, on ``random`` with 5 obstacles 0.95 / 0.00 / 0.05 (the stuck ones wait
behind an obstacle: ORCA is a local planner), on ``encounter`` 1.00 (also with 0.3 m lateral
jitter). Without the symmetry breaking (``bias_angle=0``) the jittered circle gives
0.01 / 0.08 / 0.91 and the exact head-on ``encounter`` a collision. On the unjittered ``circle``
(the same layout for every seed, perfectly symmetric) ORCA deadlocks either way: 0 arrivals.
Safety margins below 0.15 m collide more (0.05 m: 28 % collisions on the jittered circle),
larger ones stall more (0.2 m: 14 % stuck there); ``narrow_corridor`` (0.4 m wide) needs a
margin below 0.08 m to let the inflated disc through (0.05 m: success).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from navground import core

from policies.base import Policy

BEHAVIORS = ("ORCA", "SocialForce")


def _check_number(name: str, value: float, positive: bool) -> None:
    ok = np.isfinite(value) and (value > 0 if positive else value >= 0)
    if not ok:
        raise ValueError(f"{name} must be a finite number {'> 0' if positive else '>= 0'}, "
                         f"got {value!r}")


class NavgroundPolicy(Policy):
    """A navground behaviour (``"ORCA"`` or ``"SocialForce"``) per robot, fed privileged state.

    See the module docstring for what it reads: this is privileged information that the LiDAR
    policies do not get (``privileged = True``). Deterministic: ``reset``'s seed is not used.

    Symmetry breaking (``bias_angle``): navground's ORCA on differential-drive robots stalls when
    robots meet head-on (both slow down along their heading and neither turns; navground's own
    simulator does the same on an antipodal circle). While another robot or a dynamic obstacle is
    within ``bias_radius``, the goal direction a robot aims for is turned clockwise by
    ``bias_angle``, so robots prefer to pass on the right; in free space it aims straight at the
    goal. ``bias_angle=0`` gives navground's behaviour unchanged.

    Args:
        behavior: ``"ORCA"`` or ``"SocialForce"``.
        safety_margin: added to the robot radius in planning (m), >= 0.
        sensing_radius: neighbours (robots, dynamic obstacles) farther than this, centre to
            centre, are ignored (m); default 4 m, the LiDAR's range.
        horizon: navground's planning horizon (s).
        time_horizon: ORCA's time horizon for moving neighbours (s).
        static_time_horizon: ORCA's time horizon for static line obstacles (s).
        effective_center: ORCA plans for a point ahead of the wheel axis (navground's handling of
            non-holonomic kinematics) instead of the centre.
        optimal_speed: the speed a robot prefers when free (m/s), in (0, 1].
        wheel_axis: distance between the wheels (m); None: ``2 v_max / w_max`` (2 m), the axis
            for which wheel speeds within ``v_max`` give exactly the env's bounds on v and w.
        bias_angle: symmetry-breaking turn of the goal direction (rad, clockwise), >= 0.
        bias_radius: the turn applies while a neighbour is this close (m, centre to centre).
        options: further navground properties of the behaviour, e.g. ``{"tau": 0.5}`` for
            social force (``behavior.properties`` lists them).
    """

    privileged = True

    def __init__(
        self,
        behavior: str = "ORCA",
        safety_margin: float = 0.15,
        sensing_radius: float = 4.0,
        horizon: float = 5.0,
        time_horizon: float = 2.0,
        static_time_horizon: float = 1.0,
        effective_center: bool = False,
        optimal_speed: float = 1.0,
        wheel_axis: float | None = None,
        bias_angle: float = 0.5,
        bias_radius: float = 1.5,
        options: dict[str, Any] | None = None,
    ):
        if behavior not in BEHAVIORS:
            raise ValueError(f"unknown behavior {behavior!r}; valid choices: {list(BEHAVIORS)}")
        for name, value in (("safety_margin", safety_margin), ("bias_angle", bias_angle),
                            ("bias_radius", bias_radius)):
            _check_number(name, value, positive=False)
        for name, value in (("sensing_radius", sensing_radius), ("horizon", horizon),
                            ("time_horizon", time_horizon),
                            ("static_time_horizon", static_time_horizon)):
            _check_number(name, value, positive=True)
        if wheel_axis is not None:
            _check_number("wheel_axis", wheel_axis, positive=True)
        if not 0.0 < optimal_speed <= 1.0:
            raise ValueError(f"optimal_speed must be in (0, 1] m/s, got {optimal_speed!r}")
        self.behavior = behavior
        self.safety_margin = float(safety_margin)
        self.sensing_radius = float(sensing_radius)
        self.horizon = float(horizon)
        self.time_horizon = float(time_horizon)
        self.static_time_horizon = float(static_time_horizon)
        self.effective_center = bool(effective_center)
        self.optimal_speed = float(optimal_speed)
        self.wheel_axis = None if wheel_axis is None else float(wheel_axis)
        self.bias_angle = float(bias_angle)
        self.bias_radius = float(bias_radius)
        self.options = dict(options or {})
        self._make_behavior(core.kinematics.TwoWheelsDifferentialDriveKinematics(), 0.1)  # checks
        self._behaviors: list[core.Behavior] = []
        self._world = None
        self._index: dict[str, int] = {}

    # ------------------------------------------------------------------------------ episodes
    def reset(self, env: Any, seed: int | None = None) -> None:
        """Build one behaviour per robot for the world of the episode that ``env`` just began."""
        base = env.unwrapped
        world = base.world
        if world is None:
            raise RuntimeError("NavgroundPolicy.reset() needs a reset env: call env.reset() first")
        high = base.action_space(base.possible_agents[0]).high
        v_max, w_max = float(high[0]), float(high[1])
        axis = 2.0 * v_max / w_max if self.wheel_axis is None else self.wheel_axis
        lines = [core.LineSegment(s[:2], s[2:]) for s in world.static.segments]
        discs = [core.Disc(c[:2], c[2]) for c in world.static.circles]
        self._behaviors = []
        for _ in range(world.n_robots):
            kin = core.kinematics.TwoWheelsDifferentialDriveKinematics(
                max_speed=v_max, wheel_axis=axis, max_angular_speed=w_max)
            kin.max_backward_speed = 0.0
            b = self._make_behavior(kin, base.robot_radius + self.safety_margin)
            state = b.environment_state
            state.line_obstacles = lines
            state.static_obstacles = discs
            self._behaviors.append(b)
        self._world = world
        self._index = {a: i for i, a in enumerate(base.possible_agents)}

    def _make_behavior(self, kin: core.Kinematics, radius: float) -> core.Behavior:
        if self.behavior == "ORCA":
            b = core.behaviors.ORCABehavior(kin, radius)
            b.time_horizon = self.time_horizon
            b.static_time_horizon = self.static_time_horizon
            b.is_using_effective_center = self.effective_center
        else:
            b = core.behaviors.SocialForceBehavior(kin, radius)
        b.horizon = self.horizon
        b.optimal_speed = self.optimal_speed
        for name, value in self.options.items():
            if not b.has(name):
                raise ValueError(
                    f"unknown option {name!r} for navground {self.behavior}; valid options: "
                    f"{sorted(b.properties)}"
                )
            b.set(name, value)
        return b

    # -------------------------------------------------------------------------------- acting
    def act(self, observations: dict[str, Any], env: Any) -> dict[str, np.ndarray]:
        base = env.unwrapped
        world = base.world
        if world is not self._world:
            raise RuntimeError(
                "the env was reset since NavgroundPolicy.reset(): call policy.reset(env) after "
                "every env.reset()"
            )
        names = list(base.agents)
        if not names:
            return {}
        heading = world.headings
        velocity = world.commands[:, :1] * np.column_stack([np.cos(heading), np.sin(heading)])
        # what a robot must avoid besides static geometry: the other robots with a body (a
        # parked one stands still) and the dynamic obstacles, with their velocities
        robots = np.flatnonzero(world.present)
        pos = np.concatenate([world.positions[robots], world.dynamic_positions])
        vel = np.concatenate([np.where(world.active[robots, None], velocity[robots], 0.0),
                              world.dynamic_velocities])
        rad = np.concatenate([np.full(len(robots), base.robot_radius), world.dynamic_radii])
        rad = rad.tolist()
        ids = np.concatenate([robots, world.n_robots + np.arange(len(world.dynamic_radii))])
        id_list = ids.tolist()
        live = np.array([self._index[a] for a in names])
        dist = np.hypot(*(pos[None, :, :] - world.positions[live, None, :]).transpose(2, 0, 1))
        near = (dist <= self.sensing_radius) & (ids[None, :] != live[:, None])
        # symmetry breaking: aim at the goal turned clockwise while a neighbour is close
        delta = world.goals[live] - world.positions[live]
        crowded = np.any(near & (dist < self.bias_radius), axis=1)
        turn = (self.bias_angle > 0) & crowded & (np.hypot(*delta.T) > 2 * base.goal_tolerance)
        c, s = np.cos(self.bias_angle), np.sin(self.bias_angle)
        turned = np.column_stack([c * delta[:, 0] + s * delta[:, 1],
                                  -s * delta[:, 0] + c * delta[:, 1]])
        aim = world.positions[live] + np.where(turn[:, None], turned, delta)
        tolerance = base.goal_tolerance / 2
        space = base.action_space(names[0])
        low, high = space.low.astype(np.float64), space.high.astype(np.float64)
        commands = np.zeros((len(names), 2))
        for k, i in enumerate(live):
            b = self._behaviors[i]
            b.position = world.positions[i]
            b.orientation = float(heading[i])
            b.velocity = velocity[i]
            b.angular_speed = float(world.commands[i, 1])
            b.environment_state.neighbors = [
                core.Neighbor(pos[j], rad[j], vel[j], id_list[j]) for j in np.flatnonzero(near[k])
            ]
            b.target = core.Target.Point(aim[k], tolerance)
            cmd = b.compute_cmd(base.dt, core.Frame.relative)
            commands[k] = cmd.velocity[0], cmd.angular_speed
        commands[~np.isfinite(commands)] = 0.0
        commands = np.clip(commands, low, high).astype(np.float32)
        actions = dict(zip(names, commands))
        return actions


class ORCA(NavgroundPolicy):
    """Optimal reciprocal collision avoidance (navground's ORCA), privileged state; see
    :class:`NavgroundPolicy` for the arguments."""

    def __init__(self, **kwargs: Any):
        super().__init__(behavior="ORCA", **kwargs)


class SocialForce(NavgroundPolicy):
    """Helbing & Molnar's social force model (navground's SocialForce), privileged state; see
    :class:`NavgroundPolicy` for the arguments.

    navground's social force measures distances between centres: it ignores radii (the robot's,
    the safety margin and the neighbours'), so it keeps no more room from a large disc than from
    a small one. Measured with the defaults (10 seeds; success / collision / stuck):
    ``sensor_malfunction`` 1.00 / 0.00 / 0.00, ``random`` with 5 obstacles 0.84 / 0.00 / 0.16,
    ``circle`` with 5 cm jitter 0.14 / 0.00 / 0.86 (too slow for the time limit), ``encounter``
    with 0.3 m jitter 0.3 / 0.7 / 0.0 (the 0.2 m obstacle's radius is ignored).
    """

    def __init__(self, **kwargs: Any):
        super().__init__(behavior="SocialForce", **kwargs)
