"""Classical baselines: ORCA and social force from ``navground``, fed privileged state.

Long et al. (2018) compare their learned policy with NH-ORCA; the paper's baselines follow. We take
the behaviours from ``navground.core`` rather than ``pyrvo`` (RVO2): navground has differential-
drive (two-wheel) kinematics and turns the collision-free velocity into a feasible (v, w) command
itself, and it needs only numpy and PyYAML. pyrvo is holonomic (it returns a planar velocity that
a unicycle cannot follow) and comes with its own simulator, which we do not use.

**Privileged information.** These controllers do not read the LiDAR. Every step they read, from
``env.unwrapped.world_state()`` (:class:`~uncertain_crowd.core.state.WorldState`), each robot's
exact position, heading and velocity, its goal, the exact positions and velocities of every
robot and dynamic obstacle within ``sensing_radius``, and the static geometry (walls and polygon
edges as line segments, circular obstacles as navground discs). The LiDAR policies get none of
this: these baselines show what a non-learned controller with full knowledge of the state does,
and sensor wrappers (``SensorMalfunction``, noise) do not affect them by construction.

One navground behaviour per robot, updated from the world before each command:

- kinematics: ``TwoWheelsDifferentialDriveKinematics`` with wheel speeds up to ``v_max`` = 1 m/s
  and a wheel axis of ``2 v_max / w_max`` = 2 m, so that both env bounds hold, v <= 1 m/s and
  |w| <= 1 rad/s (the feasible set is the diamond |v| + |w| <= 1, inside the env's box); it never
  plans backwards (the env's v >= 0). The command is clipped to the action space anyway.
- radius: ``env.unwrapped.robot_radius + safety_margin``; others are given with their true radius.
- target: the goal point with a tolerance of half the env's goal tolerance.
- neighbours: the other robots that still have a body (with the velocity their last command
  gives; parked ones stand still) and the dynamic obstacles (``dynamic_velocities``).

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

from typing import Any, cast

import numpy as np
from navground import core

from policies.base import Policy
from uncertain_crowd.validation import check_bool, check_choice, check_real

BEHAVIORS = ("ORCA", "SocialForce")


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
        self.behavior = check_choice("behavior", behavior, BEHAVIORS)
        self.safety_margin = check_real("safety_margin", safety_margin, 0.0)
        self.sensing_radius = check_real("sensing_radius", sensing_radius, 0.0, low_open=True)
        self.horizon = check_real("horizon", horizon, 0.0, low_open=True)
        self.time_horizon = check_real("time_horizon", time_horizon, 0.0, low_open=True)
        self.static_time_horizon = check_real("static_time_horizon", static_time_horizon, 0.0,
                                              low_open=True)
        self.effective_center = check_bool("effective_center", effective_center)
        self.optimal_speed = check_real("optimal_speed", optimal_speed, 0.0, 1.0, low_open=True,
                                        unit="m/s")
        self.wheel_axis = None if wheel_axis is None else check_real(
            "wheel_axis", wheel_axis, 0.0, low_open=True, hint=" or None")
        self.bias_angle = check_real("bias_angle", bias_angle, 0.0)
        self.bias_radius = check_real("bias_radius", bias_radius, 0.0)
        self.options = dict(options or {})
        self._make_behavior(core.kinematics.TwoWheelsDifferentialDriveKinematics(), 0.1)  # checks
        self._behaviors: list[core.Behavior] = []
        self._episode: tuple[Any, int] | None = None  # (env, episode) of the last reset
        self._index: dict[str, int] = {}

    # ------------------------------------------------------------------------------ episodes
    def reset(self, env: Any, seed: int | None = None) -> None:
        """Build one behaviour per robot for the world of the episode that ``env`` just began."""
        base = env.unwrapped
        try:
            state = base.world_state()
        except RuntimeError:
            raise RuntimeError("NavgroundPolicy.reset() needs a reset env: call env.reset() "
                               "first") from None
        high = base.action_space(base.possible_agents[0]).high
        v_max, w_max = float(high[0]), float(high[1])
        axis = 2.0 * v_max / w_max if self.wheel_axis is None else self.wheel_axis
        lines = [core.LineSegment(s[:2], s[2:]) for s in state.segments]
        discs = [core.Disc(c[:2], c[2]) for c in state.circles]
        self._behaviors = []
        for radius in state.radii:
            kin = core.kinematics.TwoWheelsDifferentialDriveKinematics(
                max_speed=v_max, wheel_axis=axis, max_angular_speed=w_max)
            kin.max_backward_speed = 0.0
            b = self._make_behavior(kin, float(radius) + self.safety_margin)
            env_state = cast(core.GeometricState, b.environment_state)  # what both behaviours use
            env_state.line_obstacles = lines
            env_state.static_obstacles = discs
            self._behaviors.append(b)
        self._episode = (base, state.episode)
        self._index = {a: i for i, a in enumerate(state.agents)}

    def _make_behavior(self, kin: core.Kinematics, radius: float) -> core.Behavior:
        b: core.Behavior
        if self.behavior == "ORCA":
            orca = core.behaviors.ORCABehavior(kin, radius)
            orca.time_horizon = self.time_horizon
            orca.static_time_horizon = self.static_time_horizon
            orca.is_using_effective_center = self.effective_center
            b = orca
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
        state = base.world_state()
        if self._episode is None or self._episode[0] is not base \
                or self._episode[1] != state.episode:
            raise RuntimeError(
                "the env was reset since NavgroundPolicy.reset(): call policy.reset(env) after "
                "every env.reset()"
            )
        names = list(base.agents)
        if not names:
            return {}
        heading, velocity = state.headings, state.velocities
        # what a robot must avoid besides static geometry: the other robots with a body (a
        # parked one stands still) and the dynamic obstacles, with their velocities
        robots = np.flatnonzero(state.present)
        pos = np.concatenate([state.positions[robots], state.dynamic_positions])
        vel = np.concatenate([np.where(state.active[robots, None], velocity[robots], 0.0),
                              state.dynamic_velocities])
        rad = np.concatenate([state.radii[robots], state.dynamic_radii])
        rad = rad.tolist()
        ids = np.concatenate([robots, len(state.agents) + np.arange(len(state.dynamic_radii))])
        id_list = ids.tolist()
        live = np.array([self._index[a] for a in names])
        dist = np.hypot(*(pos[None, :, :] - state.positions[live, None, :]).transpose(2, 0, 1))
        near = (dist <= self.sensing_radius) & (ids[None, :] != live[:, None])
        # symmetry breaking: aim at the goal turned clockwise while a neighbour is close
        delta = state.goals[live] - state.positions[live]
        crowded = np.any(near & (dist < self.bias_radius), axis=1)
        turn = (self.bias_angle > 0) & crowded & (np.hypot(*delta.T) > 2 * base.goal_tolerance)
        c, s = np.cos(self.bias_angle), np.sin(self.bias_angle)
        turned = np.column_stack([c * delta[:, 0] + s * delta[:, 1],
                                  -s * delta[:, 0] + c * delta[:, 1]])
        aim = state.positions[live] + np.where(turn[:, None], turned, delta)
        tolerance = base.goal_tolerance / 2
        space = base.action_space(names[0])
        low, high = space.low.astype(np.float64), space.high.astype(np.float64)
        commands = np.zeros((len(names), 2))
        for k, i in enumerate(live):
            b = self._behaviors[i]
            b.position = state.positions[i]
            b.orientation = float(heading[i])
            b.velocity = velocity[i]
            b.angular_speed = float(state.commands[i, 1])
            b.environment_state.neighbors = [
                core.Neighbor(pos[j], rad[j], vel[j], id_list[j]) for j in np.flatnonzero(near[k])
            ]
            b.target = core.Target.Point(aim[k], tolerance)
            cmd = b.compute_cmd(state.dt, core.Frame.relative)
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
