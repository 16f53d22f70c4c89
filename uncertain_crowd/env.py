"""The PettingZoo ``ParallelEnv``: a thin adapter over :class:`~uncertain_crowd.core.world.World`.

Agents ``robot_0 … robot_{N-1}`` are differential-drive discs with a 2D LiDAR navigating to goals.

=====================  =============================================================================
Agents                 ``robot_i``, N set by the scenario or ``n_robots``
Action space           ``Box([0, -1], [1, 1], float32)``: linear velocity v (m/s), angular velocity w
                       (rad/s). Finite out-of-range actions are clipped to the bounds; NaN or
                       infinite actions raise ``ValueError``.
Observation (flat)     ``Box(float32)`` of ``n_beams + 4``: ``[scan | goal | velocity]``; slices in
                       ``env.unwrapped.obs_layout``.
Observation (dict)     ``Dict(scan, goal, velocity)`` with ``obs_format="dict"``.
scan                   ``n_beams`` ranges (m) from the robot centre, clipped to ``max_range``; beam 0
                       at -fov/2 (the robot's right), the last at +fov/2 (its left).
goal                   relative goal in polar form, robot frame: (distance m, bearing rad in [-pi, pi]).
velocity               the command in effect (v, w), as wheel odometry reports it.
Reward (paper eq. 3)   +20 when the goal is within ``goal_tolerance`` (0.1 m), -20 on collision,
                       else ``2.5 * (d_prev - d)``; optional rotation penalty ``-0.1 |w|`` when
                       ``|w| > 0.7`` (Long et al. 2018), off by default. A collision takes
                       precedence over an arrival in the same step.
Termination            arrival or collision. Time limit (``max_cycles``): truncation.
Infos                  every step, every live robot: ``reward_arrival``, ``reward_collision``,
                       ``reward_progress``, ``reward_rotation``, ``distance_to_goal``,
                       ``outcome_code`` (0 running, 1 success, 2 collision, 3 stuck); on its last
                       step also ``outcome`` in {"success", "collision", "stuck"}.
=====================  =============================================================================

A robot that ends leaves ``agents`` in the step it ends; the dicts of that step still hold it.
Its body is removed from the world (``ended_robots="remove"``, default) or parked where it
stopped as a static obstacle (``ended_robots="park"``).

Arguments: ``scenario`` (see :func:`uncertain_crowd.list_scenarios`), ``n_robots`` (None: the
scenario's default), ``max_cycles`` (None: the scenario's time limit), ``render_mode``
(``"human"``, ``"rgb_array"`` or None), ``obs_format`` (``"flat"`` or ``"dict"``),
``robot_radius`` (0.12 m), ``dt`` (0.1 s), ``n_beams`` (180), ``fov_deg`` (180), ``max_range``
(4 m), ``goal_tolerance`` (0.1 m), ``rotation_penalty`` (False), ``ended_robots``,
``render_rays`` (False), ``render_trails`` (True), ``lidar_backend`` (``"numba"``, the compiled
kernel; ``"box2d"`` casts every beam with Box2D's ``RayCast``, the slow reference), and any option of the scenario (a misspelt
option is an error that lists the valid ones).

Pickling (``pickle``, ``cloudpickle``) rebuilds the env from its constructor arguments
(``EzPickle``): the copy must be reset before use.

Version history: v0, first release.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium.utils import EzPickle, seeding
from pettingzoo import ParallelEnv

from uncertain_crowd.core.lidar import LidarConfig
from uncertain_crowd.core.world import ENDED_ROBOTS, LIDAR_BACKENDS, World
from uncertain_crowd.scenarios import make_scenario

OBS_FORMATS = ("flat", "dict")
RENDER_MODES = ("human", "rgb_array")
V_MAX, W_MAX = 1.0, 1.0
OUTCOME_CODES = {"running": 0, "success": 1, "collision": 2, "stuck": 3}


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
        goal_tolerance: float = 0.1,
        rotation_penalty: bool = False,
        ended_robots: str = "remove",
        render_rays: bool = False,
        render_trails: bool = True,
        lidar_backend: str = "numba",
        **scenario_options: Any,
    ):
        EzPickle.__init__(
            self, scenario=scenario, n_robots=n_robots, max_cycles=max_cycles,
            render_mode=render_mode, obs_format=obs_format, robot_radius=robot_radius, dt=dt,
            n_beams=n_beams, fov_deg=fov_deg, max_range=max_range,
            goal_tolerance=goal_tolerance, rotation_penalty=rotation_penalty,
            ended_robots=ended_robots, render_rays=render_rays, render_trails=render_trails,
            lidar_backend=lidar_backend, **scenario_options,
        )
        if n_robots is not None and (
            isinstance(n_robots, bool) or int(n_robots) != n_robots or n_robots < 1
        ):
            raise ValueError(f"n_robots must be an integer >= 1 or None, got {n_robots!r}")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(
                f"unknown render_mode {render_mode!r}; valid choices: {list(RENDER_MODES)} or None"
            )
        if obs_format not in OBS_FORMATS:
            raise ValueError(f"unknown obs_format {obs_format!r}; valid choices: {list(OBS_FORMATS)}")
        if lidar_backend not in LIDAR_BACKENDS:
            raise ValueError(
                f"unknown lidar_backend {lidar_backend!r}; valid choices: {list(LIDAR_BACKENDS)}"
            )
        if ended_robots not in ENDED_ROBOTS:
            raise ValueError(
                f"unknown ended_robots {ended_robots!r}; valid choices: {list(ENDED_ROBOTS)}"
            )
        if max_cycles is not None and (int(max_cycles) != max_cycles or max_cycles < 1):
            raise ValueError(f"max_cycles must be an integer >= 1 or None, got {max_cycles!r}")
        for name, value in (("robot_radius", robot_radius), ("dt", dt),
                            ("goal_tolerance", goal_tolerance)):
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        self.scenario = make_scenario(scenario, n_robots, **scenario_options)
        self.scenario_name = scenario
        self.lidar = LidarConfig(n_beams=int(n_beams), fov_deg=float(fov_deg),
                                 max_range=float(max_range))
        self.max_cycles = max_cycles
        self.render_mode = render_mode
        self.obs_format = obs_format
        self.robot_radius = float(robot_radius)
        self.dt = float(dt)
        self.goal_tolerance = float(goal_tolerance)
        self.rotation_penalty = bool(rotation_penalty)
        self.ended_robots = ended_robots
        self.render_rays = bool(render_rays)
        self.render_trails = bool(render_trails)
        self.lidar_backend = lidar_backend

        n = self.scenario.n_robots
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        b = self.lidar.n_beams
        self.obs_layout = {"scan": slice(0, b), "goal": slice(b, b + 2),
                           "velocity": slice(b + 2, b + 4)}
        scan_space = gymnasium.spaces.Box(0.0, self.lidar.max_range, (b,), np.float32)
        goal_space = gymnasium.spaces.Box(
            np.array([0.0, -np.pi], np.float32), np.array([np.inf, np.pi], np.float32),
            dtype=np.float32)
        vel_space = gymnasium.spaces.Box(
            np.array([0.0, -W_MAX], np.float32), np.array([V_MAX, W_MAX], np.float32),
            dtype=np.float32)
        if obs_format == "flat":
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
        self.world: World | None = None
        self.np_random: np.random.Generator | None = None
        self.np_random_seed: int | None = None
        self.num_cycles = 0
        self._renderer = None

    # ---------------------------------------------------------------------------------- spaces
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
        self.layout = layout
        self.world = World(layout, self.robot_radius, self.lidar, self.dt, self.ended_robots,
                           self.np_random, self.lidar_backend)
        self.time_limit = self.max_cycles if self.max_cycles is not None else layout.max_cycles
        self.num_cycles = 0
        self.agents = list(self.possible_agents)
        idx = np.arange(len(self.agents))
        self._distance = self._goal_distance(idx)
        obs = self._observe(idx)
        zero = {"reward_arrival": 0.0, "reward_collision": 0.0, "reward_progress": 0.0,
                "reward_rotation": 0.0}
        infos = {a: {**zero, "distance_to_goal": float(self._distance[i]), "outcome_code": 0}
                 for i, a in enumerate(self.agents)}
        if self._renderer is not None:
            self._renderer.reset()
        if self.render_mode == "human":
            self.render()
        return obs, infos

    def step(self, actions: dict[str, Any]):
        if self.world is None:
            raise RuntimeError("step() called before reset(); call env.reset(seed=...) first")
        commands = self._validate_actions(actions)
        world = self.world
        alive = np.array([self._index[a] for a in self.agents], dtype=np.int64)
        world.step(commands)
        self.num_cycles += 1

        collided = world.collisions()[alive]
        d = self._goal_distance(alive)
        arrived = (d < self.goal_tolerance) & ~collided
        progress = 2.5 * (self._distance[alive] - d)  # paper eq. (3)
        self._distance[alive] = d
        r_arrival = np.where(arrived, 20.0, 0.0)
        r_collision = np.where(collided, -20.0, 0.0)
        r_progress = np.where(arrived | collided, 0.0, progress)
        r_rotation = np.zeros(len(alive))
        if self.rotation_penalty:
            w = np.abs(commands[alive, 1])
            r_rotation = np.where(w > 0.7, -0.1 * w, 0.0)
        reward = r_arrival + r_collision + r_progress + r_rotation
        terminated = arrived | collided
        truncated = ~terminated & (self.num_cycles >= self.time_limit)

        obs = self._observe(alive)
        rewards, terms, truncs, infos = {}, {}, {}, {}
        survivors = []
        for k, i in enumerate(alive):
            a = self.possible_agents[i]
            rewards[a] = float(reward[k])
            terms[a] = bool(terminated[k])
            truncs[a] = bool(truncated[k])
            info = {
                "reward_arrival": float(r_arrival[k]),
                "reward_collision": float(r_collision[k]),
                "reward_progress": float(r_progress[k]),
                "reward_rotation": float(r_rotation[k]),
                "distance_to_goal": float(d[k]),
                "outcome_code": 0,
            }
            if terminated[k] or truncated[k]:
                outcome = "collision" if collided[k] else "success" if arrived[k] else "stuck"
                info["outcome"] = outcome
                info["outcome_code"] = OUTCOME_CODES[outcome]
            else:
                survivors.append(a)
            infos[a] = info
        for k, i in enumerate(alive):
            if terminated[k] or truncated[k]:
                world.end_robot(int(i))
        self.agents = survivors
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def _validate_actions(self, actions: dict[str, Any]) -> np.ndarray:
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        extra = [a for a in actions if a not in self.agents]
        if extra:
            for a in extra:
                if a not in self._index:
                    raise KeyError(
                        f"action for agent {a!r}, which does not exist; valid agents: "
                        f"{self.agents}"
                    )
            raise KeyError(
                f"action for agent(s) {extra}, whose episode has ended; live agents: "
                f"{self.agents}"
            )
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise KeyError(f"no action for live agent(s) {missing}; every live agent must act")
        live = self.agents
        try:
            acts = np.asarray([actions[a] for a in live], dtype=np.float64)
        except (ValueError, TypeError):
            acts = None  # ragged or not numeric: find the culprit below
        if acts is None or acts.shape != (len(live), 2) or not np.isfinite(acts).all():
            acts = np.stack([self._check_action(a, actions[a]) for a in live]) if live else acts
        commands = np.zeros((len(self.possible_agents), 2))
        if live:
            commands[[self._index[a] for a in live]] = acts
        np.clip(commands[:, 0], 0.0, V_MAX, out=commands[:, 0])
        np.clip(commands[:, 1], -W_MAX, W_MAX, out=commands[:, 1])
        return commands

    @staticmethod
    def _check_action(agent: str, action: Any) -> np.ndarray:
        try:
            act = np.asarray(action, dtype=np.float64)
        except (ValueError, TypeError) as err:
            raise ValueError(f"action for {agent!r} is not a numeric (v, w) pair: {action!r}") from err
        if act.size != 2:
            raise ValueError(
                f"action for {agent!r} must have shape (2,) = (v, w), got shape {act.shape}"
            )
        act = act.reshape(2)
        if not np.all(np.isfinite(act)):
            raise ValueError(f"action for {agent!r} is not finite: {act.tolist()}")
        return act

    # ---------------------------------------------------------------------------- observations
    def _goal_distance(self, idx: np.ndarray) -> np.ndarray:
        w = self.world
        delta = w.goals[idx] - w.positions[idx]
        return np.hypot(delta[:, 0], delta[:, 1])

    def _observe(self, idx: np.ndarray) -> dict[str, Any]:
        w = self.world
        scans, self.last_hit_kind, self.last_hit_owner = w.scan(idx)
        self.last_scan_robots = idx
        delta = w.goals[idx] - w.positions[idx]
        bearing = _wrap_angle(np.arctan2(delta[:, 1], delta[:, 0]) - w.headings[idx])
        goal = np.column_stack([np.hypot(delta[:, 0], delta[:, 1]), bearing]).astype(np.float32)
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
