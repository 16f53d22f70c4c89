"""The PettingZoo ``ParallelEnv``: a thin adapter over :class:`~uncertain_crowd.core.world.World`.

Agents ``robot_0 … robot_{N-1}`` are differential-drive discs with a 2D LiDAR navigating to goals.

=====================  =============================================================================
Agents                 ``robot_i``, N set by the scenario or ``n_robots``
Action space           ``Box([0, -1], [1, 1], float32)``: linear velocity v (m/s), angular
                       velocity w (rad/s). Finite out-of-range actions are clipped to the bounds;
                       a live robot's NaN, infinite or wrongly shaped action raises ``ValueError``,
                       a missing action for a live robot or an unknown name ``KeyError``.
Ended robots           an action for a robot whose episode has ended is accepted and ignored (not
                       checked): clients such as TorchRL send one for every robot of a group.
                       With no robot live, ``step({})`` (RLlib, SuperSuit's ``black_death_v3``)
                       returns five empty dicts and moves nothing.
Observation (flat)     ``Box(float32)`` of ``n_beams + 4``: ``[scan | goal | velocity]``; slices in
                       ``env.unwrapped.obs_layout``. Every bound is finite.
Observation (dict)     ``Dict(scan, goal, velocity)`` with ``obs_format="dict"``.
scan                   ``n_beams`` ranges (m) from the robot centre, clipped to ``max_range``;
                       beam 0 at -fov/2 (the robot's right), the last at +fov/2 (its left).
goal                   relative goal in polar form, robot frame: (distance m, bearing rad in
                       [-pi, pi]). The distance reads at most ``max_goal_distance``: by default
                       the diagonal of the scenario's region (``Scenario.extent``), so only a
                       robot that has left the region of an open scene can be farther (it reads
                       the cap; rewards and ``infos`` use the true distance).
velocity               the command in effect (v, w), as wheel odometry reports it.
Normalised             ``normalize_obs=True``: scan / ``max_range`` and distance /
                       ``max_goal_distance`` in [0, 1], bearing / pi in [-1, 1], velocity as is
                       (already in [0, 1] x [-1, 1]); the spaces say so. What off-the-shelf
                       learners (SB3, RLlib, TorchRL) expect; the sensor wrappers still take metres.
                       A policy that moves between scenarios (trained in ``multi_scenario``,
                       evaluated in ``sensor_malfunction``) needs one ``max_goal_distance`` for
                       all of them, e.g. 17.0 (``sensor_malfunction``'s diagonal is 16.97 m).
Reward (paper eq. 3)   +20 when the goal is within ``goal_tolerance`` (0.1 m), -20 on collision,
                       else ``2.5 * (d_prev - d)``; optional rotation penalty ``-0.1 |w|`` when
                       ``|w| > 0.7`` (Long et al. 2018), off by default; optional heading
                       shaping ``k * (|b_prev| - |b|)`` of the goal bearing b (potential-based,
                       ``heading_shaping`` = k per rad, 0 by default) and time cost ``-c`` in
                       each step without an arrival or a collision (``time_cost`` = c, 0 by
                       default; see :mod:`uncertain_crowd.reward`). A collision takes
                       precedence over an arrival in the same step.
Termination            arrival or collision. Time limit (``max_cycles``): truncation.
Infos                  one schema from ``reset`` on, every robot in the dicts, numbers only (TorchRL
                       fixes the info layout at the first reset): ``reward_arrival``,
                       ``reward_collision``, ``reward_progress``, ``reward_rotation``,
                       ``reward_heading``, ``reward_time``, ``distance_to_goal`` (floats),
                       ``outcome_code`` (int: 0 running, 1 success, 2 collision, 3 stuck;
                       :func:`outcome_name` gives the word).
                       ``infos="outcome"``: ``outcome_code`` only (clients that turn every
                       info value into a tensor per robot and step, as TorchRL does, run
                       faster with it).
=====================  =============================================================================

A robot that ends leaves ``agents`` in the step it ends; the dicts of that step still hold it.
Its body is removed from the world (``ended_robots="remove"``, default) or parked where it
stopped as a static obstacle (``ended_robots="park"``).

Arguments: ``scenario`` (see :func:`uncertain_crowd.list_scenarios`), ``n_robots`` (None: the
scenario's default), ``max_cycles`` (None: the scenario's time limit), ``render_mode``
(``"human"``, ``"rgb_array"`` or None), ``obs_format`` (``"flat"`` or ``"dict"``),
``robot_radius`` (0.12 m), ``dt`` (0.1 s), ``n_beams`` (180), ``fov_deg`` (180), ``max_range``
(4 m), ``goal_tolerance`` (0.1 m), ``rotation_penalty`` (False), ``heading_shaping`` (0.0),
``time_cost`` (0.0, per step, at most 1), ``ended_robots``,
``render_rays`` (False), ``render_trails`` (True), ``lidar_backend`` (``"numba"``, the compiled
kernel; ``"box2d"`` casts every beam with Box2D's ``RayCast``, the slow reference),
``normalize_obs`` (False), ``max_goal_distance`` (None: the diagonal of the scenario's region;
metres, the cap of the observed goal distance), ``infos`` (``"full"`` or ``"outcome"``), and any
option of the scenario (a misspelt
option is an error that lists the valid ones). Every argument is checked by
:mod:`uncertain_crowd.validation`: a bad value is a ``ValueError`` (a scenario's: a
``ScenarioError``) naming it and its valid range, e.g. ``dt`` in (0, 1] s, ``n_robots`` in
[1, 1000], ``robot_radius`` in (0, 1000] m; bools are not numbers.

Privileged state: :meth:`UncertainCrowdEnv.world_state` returns a read-only
:class:`~uncertain_crowd.core.state.WorldState` (every robot's pose, velocity, goal and radius,
the static geometry, the dynamic obstacles; with ``scan=True`` what each beam of the last scan
hit), which classical baselines, data collection and evaluation read. The reward is
:func:`uncertain_crowd.reward.navigation_reward`.

Pickling (``pickle``, ``cloudpickle``) rebuilds the env from its constructor arguments
(``EzPickle``): the copy must be reset before use.

Version history: v0, first release; within v0: one numeric info schema (the string ``outcome``
left the infos: use :func:`outcome_name`), ended robots' actions ignored, a finite goal-distance
bound, ``normalize_obs``.
"""

from __future__ import annotations

from typing import Any, cast

import gymnasium
import numpy as np
from gymnasium.utils import EzPickle, seeding
from pettingzoo import ParallelEnv

from uncertain_crowd.core.geometry import GeometryError
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.core.lidar import LidarConfig
from uncertain_crowd.core.state import WorldState
from uncertain_crowd.core.world import ENDED_ROBOTS, LIDAR_BACKENDS, World
from uncertain_crowd.outcomes import (  # noqa: F401 (OUTCOME_NAMES, INFO_KEYS: the env's names)
    INFO_KEYS,
    INFO_SCHEMAS,
    OUTCOME_CODES,
    OUTCOME_NAMES,
    outcome_name,
)
from uncertain_crowd.reward import (
    GOAL_TOLERANCE_M,
    MAX_HEADING_GAIN,
    MAX_TIME_COST,
    navigation_reward,
)
from uncertain_crowd.scenarios import ScenarioError, make_scenario
from uncertain_crowd.validation import (
    MAX_COORDINATE_M,
    MAX_DT_S,
    MAX_LENGTH_M,
    MAX_ROBOTS,
    MAX_STEPS,
    check_bool,
    check_choice,
    check_int,
    check_real,
    shown,
)

OBS_FORMATS = ("flat", "dict")
NUMERIC_KINDS = "iuf"  # numpy dtype kinds an action may have: integers and reals
RENDER_MODES = ("human", "rgb_array")
V_MAX, W_MAX = 1.0, 1.0


def _wrap_angle(a: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(a), np.cos(a))


class UncertainCrowdEnv(ParallelEnv, EzPickle):
    """Multi-robot LiDAR navigation (see the module docstring for spaces, reward and options)."""

    metadata = {
        "name": "uncertain_crowd_v0",
        "render_modes": list(RENDER_MODES),
        "render_fps": 10,
        "is_parallelizable": True,
    }
    # The episode's state, None (0) until the first reset (immutable class defaults).
    #: The simulator core of the current episode; read :meth:`world_state` instead, which gives
    #: a documented, read-only snapshot.
    world: World | None = None
    #: The current episode's :class:`~uncertain_crowd.core.layout.Layout` (walls, obstacles,
    #: dynamic obstacles' scripts, starts, goals).
    layout: Layout | None = None
    #: The current episode's time limit in control steps (``max_cycles`` or the layout's).
    time_limit: int | None = None
    np_random: np.random.Generator | None = None
    np_random_seed: int | None = None
    num_cycles: int = 0  # control steps since the reset
    episode: int = 0  # resets so far
    _renderer: Any = None

    def __init__(
        self,
        scenario: str = "random",
        n_robots: int | None = None,
        max_cycles: int | None = None,
        render_mode: str | None = None,
        obs_format: str = "flat",
        robot_radius: float = 0.12,
        dt: float = 0.1,
        n_beams: int = 180,
        fov_deg: float = 180.0,
        max_range: float = 4.0,
        goal_tolerance: float = GOAL_TOLERANCE_M,
        rotation_penalty: bool = False,
        heading_shaping: float = 0.0,
        time_cost: float = 0.0,
        ended_robots: str = "remove",
        render_rays: bool = False,
        render_trails: bool = True,
        lidar_backend: str = "numba",
        normalize_obs: bool = False,
        max_goal_distance: float | None = None,
        infos: str = "full",
        **scenario_options: Any,
    ):
        EzPickle.__init__(
            self, scenario=scenario, n_robots=n_robots, max_cycles=max_cycles,
            render_mode=render_mode, obs_format=obs_format, robot_radius=robot_radius, dt=dt,
            n_beams=n_beams, fov_deg=fov_deg, max_range=max_range,
            goal_tolerance=goal_tolerance, rotation_penalty=rotation_penalty,
            heading_shaping=heading_shaping, time_cost=time_cost, ended_robots=ended_robots,
            render_rays=render_rays,
            render_trails=render_trails, lidar_backend=lidar_backend, normalize_obs=normalize_obs,
            max_goal_distance=max_goal_distance, infos=infos, **scenario_options,
        )
        if n_robots is not None:
            n_robots = check_int("n_robots", n_robots, 1, MAX_ROBOTS, hint=" or None")
        self.render_mode = check_choice("render_mode", render_mode, RENDER_MODES, allow_none=True)
        self.obs_format = check_choice("obs_format", obs_format, OBS_FORMATS)
        self.lidar_backend = check_choice("lidar_backend", lidar_backend, LIDAR_BACKENDS)
        self.ended_robots = check_choice("ended_robots", ended_robots, ENDED_ROBOTS)
        self.max_cycles = None if max_cycles is None else check_int(
            "max_cycles", max_cycles, 1, MAX_STEPS, hint=" or None")
        self.robot_radius = check_real("robot_radius", robot_radius, 0.0, MAX_LENGTH_M,
                                       low_open=True, unit="m")
        self.dt = check_real("dt", dt, 0.0, MAX_DT_S, low_open=True, unit="s")
        self.goal_tolerance = check_real("goal_tolerance", goal_tolerance, 0.0, MAX_LENGTH_M,
                                         low_open=True, unit="m")
        self.rotation_penalty = check_bool("rotation_penalty", rotation_penalty)
        self.heading_shaping = check_real("heading_shaping", heading_shaping, 0, MAX_HEADING_GAIN)
        self.time_cost = check_real("time_cost", time_cost, 0, MAX_TIME_COST)
        self.render_rays = check_bool("render_rays", render_rays)
        self.render_trails = check_bool("render_trails", render_trails)
        self.normalize_obs = check_bool("normalize_obs", normalize_obs)
        self.infos = check_choice("infos", infos, tuple(INFO_SCHEMAS))
        self.lidar = LidarConfig(n_beams=n_beams, fov_deg=fov_deg, max_range=max_range)
        self._make_scenario(scenario, n_robots, max_goal_distance, scenario_options)
        n = self.scenario.n_robots
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self._build_spaces()
        self._distance, self._bearing = np.zeros(n), np.zeros(n)  # to the goal: m, rad

    # ---------------------------------------------------------------------------------- spaces
    def _build_spaces(self) -> None:
        b = self.lidar.n_beams
        self.obs_layout = {"scan": slice(0, b), "goal": slice(b, b + 2),
                           "velocity": slice(b + 2, b + 4)}
        # what one unit of the observation is: metres, metres and radians, or 1 when normalised
        self._scan_unit = self.lidar.max_range if self.normalize_obs else 1.0
        self._goal_unit = ((self.max_goal_distance, np.pi) if self.normalize_obs else (1.0, 1.0))
        scan_space = gymnasium.spaces.Box(0.0, self.lidar.max_range / self._scan_unit, (b,),
                                          np.float32)
        d_hi, bearing_hi = self.max_goal_distance / self._goal_unit[0], np.pi / self._goal_unit[1]
        goal_space = gymnasium.spaces.Box(
            np.array([0.0, -bearing_hi], np.float32), np.array([d_hi, bearing_hi], np.float32),
            dtype=np.float32)
        vel_space = gymnasium.spaces.Box(
            np.array([0.0, -W_MAX], np.float32), np.array([V_MAX, W_MAX], np.float32),
            dtype=np.float32)
        self._obs_space: gymnasium.Space
        if self.obs_format == "flat":
            self._obs_space = gymnasium.spaces.Box(
                np.concatenate([scan_space.low, goal_space.low, vel_space.low]),
                np.concatenate([scan_space.high, goal_space.high, vel_space.high]),
                dtype=np.float32)
        else:
            self._obs_space = gymnasium.spaces.Dict(
                {"scan": scan_space, "goal": goal_space, "velocity": vel_space})
        self._act_space = gymnasium.spaces.Box(
            np.array([0.0, -W_MAX], np.float32), np.array([V_MAX, W_MAX], np.float32),
            dtype=np.float32)
        self.observation_spaces = dict.fromkeys(self.possible_agents, self._obs_space)
        self.action_spaces = dict.fromkeys(self.possible_agents, self._act_space)

    def observation_space(self, agent: str) -> gymnasium.Space:
        self._check_agent_name(agent)
        return self._obs_space

    def action_space(self, agent: str) -> gymnasium.Space:
        self._check_agent_name(agent)
        return self._act_space

    def _check_agent_name(self, agent: str) -> None:
        if agent not in self._index:
            raise KeyError(
                f"agent {agent!r} does not exist; valid agents: robot_0 … "
                f"robot_{len(self.possible_agents) - 1}"
            )

    # ------------------------------------------------------------------------------- episodes
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None or self.np_random is None:
            self.np_random, self.np_random_seed = seeding.np_random(seed)
        layout = self.scenario.build(self.np_random, self.robot_radius)
        self._check_bounds(layout)
        try:
            self.world = World(layout, self.robot_radius, self.lidar, self.dt, self.ended_robots,
                               self.np_random, self.lidar_backend)
        except GeometryError as err:
            raise ScenarioError(f"scenario {self.scenario_name!r}: {err}") from None
        self.layout = layout
        self.time_limit = self.max_cycles if self.max_cycles is not None else layout.max_cycles
        self.num_cycles = 0
        self.episode += 1
        self.agents = list(self.possible_agents)
        idx = np.arange(len(self.agents))
        self._distance, self._bearing = self._goal_polar(idx)
        obs = self._observe(idx, (self._distance, self._bearing))
        zero = np.zeros(len(idx))
        infos = self._infos(self.agents, zero, zero, zero, zero, zero, zero, self._distance,
                            zero.astype(int))
        if self._renderer is not None:
            self._renderer.reset()
        if self.render_mode == "human":
            self.render()
        return obs, infos

    def step(self, actions: dict[str, Any]):
        if self.world is None:
            raise RuntimeError("step() called before reset(); call env.reset(seed=...) first")
        commands = self._validate_actions(actions)
        if not self.agents:  # every robot has ended: nothing moves (RLlib, black_death_v3)
            return {}, {}, {}, {}, {}
        world = self.world
        alive = np.array([self._index[a] for a in self.agents], dtype=np.int64)
        world.step(commands)
        self.num_cycles += 1

        collided = world.collisions()[alive]
        d, bearing = self._goal_polar(alive)
        arrived = (d < self.goal_tolerance) & ~collided
        parts = navigation_reward(self._distance[alive], d, arrived, collided,  # paper eq. (3)
                                  commands[alive, 1], self.rotation_penalty,
                                  self._bearing[alive], bearing, self.heading_shaping,
                                  self.time_cost)
        self._distance[alive], self._bearing[alive] = d, bearing
        reward = parts.total
        terminated = arrived | collided
        truncated = ~terminated & (self.num_cycles >= cast(int, self.time_limit))

        obs = self._observe(alive, (d, bearing))
        names = self.agents
        rewards = dict(zip(names, reward.tolist()))
        terms = dict(zip(names, terminated.tolist()))
        truncs = dict(zip(names, truncated.tolist()))
        codes = np.select([collided, arrived, truncated],  # a collision takes precedence
                          [OUTCOME_CODES["collision"], OUTCOME_CODES["success"],
                           OUTCOME_CODES["stuck"]], OUTCOME_CODES["running"])
        infos = self._infos(names, parts.arrival, parts.collision, parts.progress,
                            parts.rotation, parts.heading, parts.time, d, codes)
        ended = terminated | truncated
        for i in alive[ended]:
            world.end_robot(int(i))
        self.agents = [a for a, e in zip(names, ended.tolist()) if not e]
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def _infos(self, names: list[str], *columns: np.ndarray) -> dict[str, dict[str, Any]]:
        """Each robot's info dict: the keys of ``INFO_SCHEMAS[self.infos]`` as Python numbers
        (``columns``: one array per key of ``INFO_KEYS``, in that order, a value per robot of
        ``names``)."""
        keys = INFO_SCHEMAS[self.infos]
        picked = [c.tolist() for k, c in zip(INFO_KEYS, columns) if k in keys]
        return {a: dict(zip(keys, row)) for a, row in zip(names, zip(*picked))}

    def _validate_actions(self, actions: dict[str, Any]) -> np.ndarray:
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        for a in actions:  # an ended robot's action is ignored; an unknown name is an error
            if a not in self._index:
                raise KeyError(
                    f"action for agent {a!r}, which does not exist; valid agents: {self.agents} "
                    f"(live) of robot_0 … robot_{len(self.possible_agents) - 1}"
                )
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise KeyError(f"no action for live agent(s) {missing}; every live agent must act")
        live = self.agents
        rows = [actions[a] for a in live]
        acts = None
        # fast path: numeric arrays that stack to (n, 2) finite values; else check one by one
        if all(type(r) is np.ndarray and r.dtype.kind in NUMERIC_KINDS for r in rows):
            try:
                acts = np.asarray(rows)
            except ValueError:  # ragged
                acts = None
        if acts is None or acts.shape != (len(live), 2) or not np.isfinite(acts).all():
            acts = np.stack([self._check_action(a, r) for a, r in zip(live, rows)]) if live \
                else acts
        commands = np.zeros((len(self.possible_agents), 2))
        if live:
            commands[[self._index[a] for a in live]] = acts
        np.clip(commands[:, 0], 0.0, V_MAX, out=commands[:, 0])
        np.clip(commands[:, 1], -W_MAX, W_MAX, out=commands[:, 1])
        return commands

    @staticmethod
    def _check_action(agent: str, action: Any) -> np.ndarray:
        try:
            act = np.asarray(action)
        except (ValueError, TypeError) as err:
            act = np.asarray(None)  # ragged
            cause: Exception | None = err
        else:
            cause = None
        if act.dtype.kind not in NUMERIC_KINDS:  # strings, bools, objects, complex numbers
            raise ValueError(
                f"action for {agent!r} is not a numeric (v, w) pair: {shown(action)}"
            ) from cause
        act = act.astype(np.float64)
        if act.size != 2:
            raise ValueError(
                f"action for {agent!r} must have shape (2,) = (v, w), got shape {act.shape}"
            )
        act = act.reshape(2)
        if not np.all(np.isfinite(act)):
            raise ValueError(f"action for {agent!r} is not finite: {act.tolist()}")
        return act

    def _make_scenario(self, scenario: str, n_robots: int | None,
                       max_goal_distance: float | None, options: dict[str, Any]) -> None:
        self.scenario = make_scenario(scenario, n_robots, **options)
        self.scenario_name: str = self.scenario.name
        extent = tuple(float(x) for x in self.scenario.extent(self.robot_radius))
        if not all(np.isfinite(x) and abs(x) <= MAX_COORDINATE_M for x in extent):
            raise ScenarioError(
                f"scenario {self.scenario_name!r} with these options spans the region {extent} "
                f"(m), beyond +-{MAX_COORDINATE_M:g} m (Box2D's float32 positions lose "
                f"precision there); use fewer robots or smaller distances"
            )
        self.extent = cast(tuple[float, float, float, float], extent)
        xmin, ymin, xmax, ymax = self.extent
        if max_goal_distance is None:
            max_goal_distance = float(np.hypot(xmax - xmin, ymax - ymin))
        #: The goal distance an observation reads at most (m).
        self.max_goal_distance = check_real(
            "max_goal_distance", max_goal_distance, 0.0, 3 * MAX_COORDINATE_M, low_open=True,
            unit="m", hint=" or None (the diagonal of the scenario's region)")

    def _check_bounds(self, layout) -> None:
        xmin, ymin, xmax, ymax = self.extent
        bx0, by0, bx1, by1 = layout.bounds
        eps = 1e-9
        if bx0 < xmin - eps or by0 < ymin - eps or bx1 > xmax + eps or by1 > ymax + eps:
            raise ValueError(
                f"scenario {self.scenario_name!r} built a layout with bounds {layout.bounds}, "
                f"outside its extent {self.extent} (which bounds the observation space); a "
                f"scenario whose bounds depend on the draw must override Scenario.extent"
            )

    # ------------------------------------------------------------------------- privileged state
    def world_state(self, scan: bool = False) -> WorldState:
        """A read-only snapshot of the world after the latest ``reset`` or ``step``: every
        robot's pose, velocity, goal and radius, the static geometry, the dynamic obstacles, and
        with ``scan=True`` the last observation's LiDAR reading with what each beam hit
        (:class:`~uncertain_crowd.core.state.WorldState`).

        This is privileged information: what classical baselines, data collection and
        evaluation read; a LiDAR policy gets only its observation.
        """
        if self.world is None:
            raise RuntimeError("world_state() called before reset(); call env.reset() first")
        member = getattr(self.scenario, "last_member", None) or self.scenario_name
        return WorldState.of(self.world, tuple(self.possible_agents), self.episode,
                             self.num_cycles, member, scan)

    # ---------------------------------------------------------------------------- observations
    def _goal_polar(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each robot's goal: distance (m) and bearing in the robot's frame (rad)."""
        w = cast(World, self.world)  # after reset
        delta = w.goals[idx] - w.positions[idx]
        return (np.hypot(delta[:, 0], delta[:, 1]),
                _wrap_angle(np.arctan2(delta[:, 1], delta[:, 0]) - w.headings[idx]))

    def _observe(self, idx: np.ndarray, polar: tuple[np.ndarray, np.ndarray]) -> dict[str, Any]:
        """The robots' observations; ``polar``: their goals' (distance, bearing) at the current
        poses (:meth:`_goal_polar`, which the step needs for the reward too)."""
        w = cast(World, self.world)  # after reset
        scans, _, _ = w.scan(idx)
        distance, bearing = polar
        distance = np.minimum(distance, self.max_goal_distance)
        goal = np.column_stack([distance / self._goal_unit[0], bearing / self._goal_unit[1]])
        goal = goal.astype(np.float32)
        if self.normalize_obs:
            scans = (scans / self._scan_unit).astype(np.float32)
        vel = w.commands[idx].astype(np.float32)
        names = [self.possible_agents[i] for i in idx]
        if self.obs_format == "flat":
            flat = np.concatenate([scans, goal, vel], axis=1)
            return dict(zip(names, flat))
        return {a: {"scan": scans[k], "goal": goal[k], "velocity": vel[k]}
                for k, a in enumerate(names)}

    # ------------------------------------------------------------------------------- rendering
    def render(self):
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        if self.world is None:
            raise RuntimeError("render() called before reset()")
        if self._renderer is None:
            from uncertain_crowd.rendering import Renderer

            self._renderer = Renderer(self, self.render_mode)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
