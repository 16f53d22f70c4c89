"""uncertain-crowd as a BenchMARL task: a ``TaskClass`` and its ``Task`` enum, one member per
scenario, the outcome rates as BenchMARL metrics, and the configs the examples train with.

    task = UncertainCrowdTask.MULTI_SCENARIO.get_task(task_config(n_robots=10))
    experiment = Experiment(task=task, algorithm_config=algorithm_config("masac"),
                            model_config=MlpConfig.get_from_yaml(), seed=0,
                            config=experiment_config(save_folder="runs"),
                            callbacks=[EvaluationOutcomes()])

The env goes to TorchRL's ``PettingZooWrapper`` as in ``examples/torchrl_ippo.py``:
``use_mask=True, done_on_any=False`` keeps every robot in the one group ``"robot"`` while robots
end one by one, and the env resets when the last robot has ended; ``infos="outcome"`` gives the
one info entry the metrics need. The env factory always returns a ``SerialEnv`` of ``num_envs``
copies (sub-env ``i`` seeded ``seed + i``): BenchMARL then evaluates with
``break_when_any_done=False`` and cuts each rollout at the env's first done, so an evaluation
episode runs until every robot has ended (an unbatched env would be cut at the first robot's
end, since BenchMARL breaks its rollout when any done entry is set).

BenchMARL's losses read no ``("robot", "mask")``: after a robot has ended, until the episode
ends, its rows read a zero observation, reward 0, ``terminated`` and ``truncated`` True
(absorbing, worth nothing, as under :class:`uncertain_crowd.wrappers.BlackDeath`), and they
go into the replay buffer with the others. The arrival, collision or
time-limit step itself is a proper transition (``terminated`` on arrival and collision,
``truncated`` only at the time limit, where the critics bootstrap).

Parameter sharing: the robots are homogeneous and form one group, so
``share_policy_params=True`` (:func:`experiment_config`) gives one policy for every robot, and
``share_param_critic=True`` (:func:`algorithm_config`) one critic (MASAC's is centralised over
the group's observations and actions, ISAC's is per robot).

Metrics: :meth:`UncertainCrowdClass.log_info` adds ``collection/robot/{success,collision,
stuck}_rate`` and ``collection/robot/ended`` (the robot-episodes that ended in the batch) to
every iteration's log; :class:`EvaluationOutcomes` logs the same rates of BenchMARL's own
evaluation episodes (``eval/robot/...``) and keeps them in ``history``.

Needs BenchMARL: ``pip install 'uncertain-crowd[benchmarl]'``.
"""

from __future__ import annotations

import copy
import functools
from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any

import uncertain_crowd
from uncertain_crowd.outcomes import OUTCOME_CODES
from uncertain_crowd.wrappers import SensorMalfunction

try:
    from benchmarl.algorithms import IsacConfig, MasacConfig
    from benchmarl.environments.common import Task, TaskClass
    from benchmarl.experiment import ExperimentConfig
    from benchmarl.experiment.callback import Callback
    from tensordict import TensorDictBase
    from torchrl.data import Composite
    from torchrl.envs import EnvBase, SerialEnv
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
except ImportError as err:
    raise ImportError(f"the BenchMARL task needs BenchMARL, which is not installed: "
                      f"pip install 'uncertain-crowd[benchmarl]' ({err})") from err

GOAL_SCALE_M = 17.0  # one goal-distance scale for every scene (sensor_malfunction: 16.97 m)
GROUP = "robot"  # the group TorchRL puts robot_0 ... robot_{N-1} in
RATES = ("success", "collision", "stuck")
ALGORITHMS = {"masac": MasacConfig, "isac": IsacConfig}


@dataclass
class TaskConfig:
    """The options of an uncertain-crowd task (its scenario is the task's name)."""

    n_robots: int | None = None
    """robots per world (None: the scenario's default, e.g. multi_scenario 10,
    sensor_malfunction 20)"""
    max_cycles: int | None = None
    """time limit in steps (None: the scenario's, which multi_scenario draws per episode)"""
    normalize_obs: bool = True
    max_goal_distance: float | None = GOAL_SCALE_M
    effective_fov_deg: float | None = None
    """wrap the env in SensorMalfunction with this effective FOV (degrees); None: full FOV"""
    malfunction_kind: str = "fill"
    """SensorMalfunction's kind: fill, noise, dropout or stuck"""
    fill_value: float = 0.1
    """what a blind beam reads under kind fill (m)"""
    eval_max_steps: int = 500
    """BenchMARL's evaluation rollout length when max_cycles is None (sensor_malfunction's time
    limit; multi_scenario's members have 180 to 400 steps)"""
    env_options: dict[str, Any] = field(default_factory=dict)
    """any other argument of uncertain_crowd.parallel_env, scenario options included"""


def task_config(**options: Any) -> dict[str, Any]:
    """A task's config dict: :class:`TaskConfig`'s defaults with ``options`` (checked names)."""
    return asdict(TaskConfig(**options))


def make_env(scenario: str, config: dict[str, Any], seed: int | None = None,
             device: Any = "cpu") -> PettingZooWrapper:
    """One TorchRL env of ``scenario`` under ``config`` (a :func:`task_config` dict), its
    first reset seeded with ``seed``."""
    kwargs = {k: config[k] for k in ("normalize_obs", "max_goal_distance")}
    for name in ("n_robots", "max_cycles"):
        if config[name] is not None:
            kwargs[name] = config[name]
    env = uncertain_crowd.parallel_env(scenario=scenario, infos="outcome",
                                       **{**config["env_options"], **kwargs})
    if config["effective_fov_deg"] is not None:
        env = SensorMalfunction(env, config["effective_fov_deg"],
                                fill_value=config["fill_value"], kind=config["malfunction_kind"])
    return PettingZooWrapper(env, use_mask=True, done_on_any=False, seed=seed, device=device)


def _only(spec: Composite, keep: str) -> Composite:
    """``spec`` with each group holding its ``keep`` entry only."""
    spec = spec.clone()
    for group in list(spec.keys()):
        for key in list(spec[group].keys()):
            if key != keep:
                del spec[group, key]
    return spec


def _serial_env(makers: list, device: Any) -> SerialEnv:
    """A started ``SerialEnv`` of one sub-env per maker. Started: BenchMARL's
    ``Experiment.close`` closes the evaluation env, and a ``SerialEnv`` that never started
    raises "trying to close a closed environment" (with ``evaluation=False`` nothing else
    starts it)."""
    env = SerialEnv(len(makers), makers, device=device)
    env.start()
    return env


class UncertainCrowdClass(TaskClass):
    """The BenchMARL task class of uncertain-crowd: continuous actions, one group ``"robot"``."""

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None,
                    device: Any):
        config = copy.deepcopy(self.config)
        scenario = self.name.lower()
        seeds = [None if seed is None else seed + i for i in range(num_envs)]
        makers = [functools.partial(make_env, scenario, config, s, device) for s in seeds]
        return functools.partial(_serial_env, makers, device)

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        return self.config["max_cycles"] or self.config["eval_max_steps"]

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        n = env.full_action_spec_unbatched[GROUP, "action"].shape[0]
        return {GROUP: [f"{GROUP}_{i}" for i in range(n)]}

    def observation_spec(self, env: EnvBase) -> Composite:
        return _only(env.full_observation_spec_unbatched, "observation")

    def info_spec(self, env: EnvBase) -> Composite | None:
        return _only(env.full_observation_spec_unbatched, "info")

    def state_spec(self, env: EnvBase) -> Composite | None:
        return None

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    @staticmethod
    def env_name() -> str:
        return "uncertain_crowd"

    @staticmethod
    def log_info(batch: TensorDictBase) -> dict[str, float]:
        counts = outcome_counts(batch)
        return {"collection/robot/ended": float(sum(counts.values())),
                **{f"collection/robot/{k}_rate": v for k, v in rates(counts).items()}}


class UncertainCrowdTask(Task):
    """The uncertain-crowd tasks: one per scenario (``uncertain_crowd.list_scenarios()``)."""

    CIRCLE = None
    CLUTTERED_CORRIDOR = None
    CORRIDOR = None
    CROSSING = None
    DOORWAY = None
    ENCOUNTER = None
    MULTI_SCENARIO = None
    NARROW_CORRIDOR = None
    OFFICE = None
    PILLAR_ROOM = None
    RANDOM = None
    RANDOM_OBSTACLES = None
    SENSOR_MALFUNCTION = None
    UNCERTAIN_CORRIDOR = None

    @staticmethod
    def associated_class():
        return UncertainCrowdClass


def outcome_counts(td: TensorDictBase) -> Counter:
    """Outcomes of the robot-episodes that end in ``td`` (any batch shape; a robot ends in the
    step whose ``("next", "robot", "done")`` is set while its ``("robot", "mask")`` is)."""
    ended = td["next", GROUP, "done"].squeeze(-1) & td[GROUP, "mask"]
    codes = td["next", GROUP, "info", "outcome_code"][ended].long()
    counts: Counter = Counter()
    for name in RATES:
        counts[name] = int((codes == OUTCOME_CODES[name]).sum())
    return counts


def rates(counts: Counter) -> dict[str, float]:
    """Success, collision and stuck rates of ``counts`` (0 when nothing ended)."""
    n = max(sum(counts.values()), 1)
    return {k: counts[k] / n for k in RATES}


def first_episode(rollout: TensorDictBase) -> TensorDictBase:
    """A (time,) rollout up to and including its env's first done step."""
    done = rollout["next", "done"].reshape(rollout.shape[0], -1).any(-1)
    if done.any():
        return rollout[: int(done.nonzero()[0]) + 1]
    return rollout


class EvaluationOutcomes(Callback):
    """Logs the success, collision and stuck rates of BenchMARL's evaluation episodes
    (``eval/robot/..._rate``, ``eval/robot/ended``) and appends them to ``history``, with the
    iteration and the frames collected so far."""

    def __init__(self) -> None:
        super().__init__()
        self.history: list[dict[str, float]] = []

    def on_evaluation_end(self, rollouts: list[TensorDictBase]) -> None:
        counts: Counter = Counter()
        for rollout in rollouts:
            counts.update(outcome_counts(first_episode(rollout)))
        row = {"ended": float(sum(counts.values())), **rates(counts)}
        self.history.append({"iteration": self.experiment.n_iters_performed,
                             "frames": self.experiment.total_frames, **row})
        self.experiment.logger.log({f"eval/robot/{k if k == 'ended' else k + '_rate'}": v
                                    for k, v in row.items()},
                                   step=self.experiment.n_iters_performed)


def experiment_config(**overrides: Any) -> ExperimentConfig:
    """BenchMARL's default experiment config with one shared policy per group, no loggers (no
    wandb), no JSON, no rendering, no evaluation, on the CPU; ``overrides`` set its fields."""
    config = ExperimentConfig.get_from_yaml()
    settings = {"share_policy_params": True, "loggers": [], "create_json": False,
                "render": False, "evaluation": False, "checkpoint_at_end": False,
                "sampling_device": "cpu", "train_device": "cpu", "buffer_device": "cpu",
                "max_n_frames": None, **overrides}
    for name, value in settings.items():
        if not hasattr(config, name):
            raise ValueError(f"ExperimentConfig has no field {name!r}")
        setattr(config, name, value)
    return config


def algorithm_config(name: str, share_critic: bool = True) -> Any:
    """The yaml defaults of ``masac`` or ``isac``, with ``share_param_critic=share_critic``."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; valid: {', '.join(ALGORITHMS)}")
    config = ALGORITHMS[name].get_from_yaml()
    config.share_param_critic = share_critic
    return config

