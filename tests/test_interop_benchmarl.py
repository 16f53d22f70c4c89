"""The BenchMARL task of ``examples/benchmarl_task.py`` with the real library: the task builds
(specs, group map, options, the SensorMalfunction wrapper), the outcome metrics count what the
env reports, a few MASAC and ISAC iterations run, and ``examples/benchmarl_masac.py`` trains and
evaluates on a tiny budget. Needs BenchMARL (``pip install 'uncertain-crowd[benchmarl]'``):
without it only the test of the error that names the extra runs."""

from __future__ import annotations

import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from script_loading import load_script

import uncertain_crowd

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CIRCLE = {"n_robots": 3, "max_cycles": 120}  # robot_0 arrives, then robot_1, robot_2 is stuck


def load_task_module(name: str = "benchmarl_task") -> ModuleType:
    """``examples/benchmarl_task.py`` imported as ``name`` (in ``sys.modules``: BenchMARL
    pickles the task)."""
    return load_script(EXAMPLES / "benchmarl_task.py", name)


@pytest.fixture(scope="module")
def bt() -> ModuleType:
    """The task module (the `test` extra installs BenchMARL: no skip when it is missing)."""
    return load_task_module()


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def test_without_benchmarl_the_error_names_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "benchmarl", None)
    with pytest.raises(ImportError, match=r"pip install 'uncertain-crowd\[benchmarl\]'"):
        load_task_module("benchmarl_task_without_benchmarl")


def test_the_tasks_are_the_scenarios(bt) -> None:
    names = [m.lower() for m in bt.UncertainCrowdTask.__members__]
    assert "multi_scenario" in names and "sensor_malfunction" in names
    assert set(names) <= set(uncertain_crowd.list_scenarios())
    task = bt.UncertainCrowdTask.SENSOR_MALFUNCTION.get_task(bt.task_config())
    assert task.supports_continuous_actions() and not task.supports_discrete_actions()
    assert task.env_name() == "uncertain_crowd"
    with pytest.raises(TypeError):
        bt.task_config(n_robot=3)  # a misspelt option


def test_the_env_and_its_specs(bt) -> None:
    """A ``SerialEnv`` of ``num_envs`` copies, one group ``"robot"``, observations without the
    mask and the info, an info spec of the outcome code, BenchMARL's evaluation length."""
    task = bt.UncertainCrowdTask.CIRCLE.get_task(bt.task_config(**CIRCLE))
    env = task.get_env_fun(num_envs=2, continuous_actions=True, seed=0, device="cpu")()
    assert env.batch_size == (2,)
    assert task.group_map(env) == {"robot": ["robot_0", "robot_1", "robot_2"]}
    obs = task.observation_spec(env)
    assert list(obs["robot"].keys()) == ["observation"] and obs["robot", "observation"].shape == (
        3, 184)
    assert list(task.info_spec(env)["robot", "info"].keys()) == ["outcome_code"]
    assert task.action_spec(env)["robot", "action"].shape == (3, 2)
    assert task.state_spec(env) is None and task.action_mask_spec(env) is None
    assert task.max_steps(env) == 120
    td = env.reset()
    assert td["robot", "observation"].shape == (2, 3, 184) and td["robot", "mask"].all()
    env.close()
    free = bt.UncertainCrowdTask.MULTI_SCENARIO.get_task(bt.task_config())
    assert free.max_steps(env) == 500  # no max_cycles: eval_max_steps


def test_sensor_malfunction_option(bt) -> None:
    """``effective_fov_deg=90``: the 90 beams outside read 0.1 m (0.025 of the 4 m range)."""
    config = bt.task_config(effective_fov_deg=90.0, n_robots=4)
    td = bt.make_env("sensor_malfunction", config, seed=0).reset()
    scans = td["robot", "observation"][:, :180].numpy()
    blind = np.isclose(scans, 0.1 / 4.0).sum(axis=1)
    assert (blind >= 90).all()
    full = bt.make_env("sensor_malfunction", bt.task_config(n_robots=4), seed=0).reset()
    assert (np.isclose(full["robot", "observation"][:, :180].numpy(), 0.025).sum(1) < 90).all()


def test_outcome_metrics_count_the_env_outcomes(bt) -> None:
    """Three robots on a circle: two arrive, one stands still and is truncated (stuck); the
    counts, the rates and ``log_info`` say so, and the rollout's outcome codes agree."""
    import torch

    env = bt.make_env("circle", bt.task_config(**CIRCLE), seed=0)
    speeds = torch.tensor([[1.0, 0.0], [0.5, 0.0], [0.0, 0.0]])

    def policy(td):
        td["robot", "action"] = speeds.clone()
        return td

    td = env.rollout(500, policy, break_when_any_done=False, break_when_all_done=True)
    counts = bt.outcome_counts(td)
    assert dict(counts) == {"success": 2, "collision": 0, "stuck": 1}
    assert bt.rates(counts) == pytest.approx({"success": 2 / 3, "collision": 0, "stuck": 1 / 3})
    info = bt.UncertainCrowdClass.log_info(td)
    assert info["collection/robot/ended"] == 3.0
    assert info["collection/robot/success_rate"] == pytest.approx(2 / 3)
    # one episode: every robot ended once; a copy cut at the first done is the same
    assert bt.outcome_counts(bt.first_episode(td)) == counts


def last_logged(folder: Path, name: str) -> float:
    """The last value BenchMARL's CSV logger wrote for the scalar ``name`` under ``folder``."""
    (path,) = folder.rglob(f"{name}.csv")
    return float(path.read_text().split()[-1].split(",")[-1])


@pytest.mark.parametrize("algorithm", ["masac", "isac"])
def test_a_few_iterations(bt, algorithm: str, tmp_path: Path) -> None:
    """Two iterations of 100 frames over two 4-robot copies (40-step episodes): BenchMARL logs
    the collected batches' outcome rates, and the rates of its own evaluation episodes."""
    from benchmarl.experiment import Experiment
    from benchmarl.models.mlp import MlpConfig

    task = bt.UncertainCrowdTask.MULTI_SCENARIO.get_task(bt.task_config(n_robots=4, max_cycles=40))
    config = bt.experiment_config(
        save_folder=str(tmp_path), max_n_iters=2, loggers=["csv"], evaluation=True,
        evaluation_interval=100, evaluation_episodes=2, off_policy_collected_frames_per_batch=100,
        off_policy_n_envs_per_worker=2, off_policy_n_optimizer_steps=3,
        off_policy_train_batch_size=16, off_policy_memory_size=1_000,
        off_policy_init_random_frames=50)
    model = MlpConfig.get_from_yaml()
    model.num_cells = [16]
    outcomes = bt.EvaluationOutcomes()
    experiment = Experiment(task=task, algorithm_config=bt.algorithm_config(algorithm),
                            model_config=model, seed=0, config=config, callbacks=[outcomes])
    assert experiment.config.share_policy_params and experiment.algorithm_config.share_param_critic
    experiment.run()
    assert experiment.total_frames == 200 and experiment.n_iters_performed == 2
    # 50 steps per copy and iteration: each copy's 40-step episode ended in each batch
    assert last_logged(tmp_path, "collection_robot_ended") >= 8
    rates = [last_logged(tmp_path, f"collection_robot_{k}_rate") for k in bt.RATES]
    assert sum(rates) == pytest.approx(1.0)
    assert [row["iteration"] for row in outcomes.history] == [0, 1]
    for row in outcomes.history:  # 2 episodes of 4 robots, each ending within 40 steps
        assert row["ended"] == 8
        assert sum(row[k] for k in bt.RATES) == pytest.approx(1.0)
    assert last_logged(tmp_path, "eval_robot_success_rate") == outcomes.history[-1]["success"]
    assert last_logged(tmp_path, "eval_robot_ended") == 8


def test_the_example_trains_with_the_heading_shaping_it_is_given(bt, tmp_path: Path,
                                                                  monkeypatch) -> None:
    monkeypatch.syspath_prepend(str(EXAMPLES))  # the example imports its sibling benchmarl_task
    masac = load_script(EXAMPLES / "benchmarl_masac.py")  # BenchMARL pickles its callbacks
    for shaping, options in ((0.5, {"heading_shaping": 0.5}), (0.0, {})):
        args = masac.Args(heading_shaping=shaping, iterations=1, frames_per_batch=40, n_envs=2,
                          hidden=16)
        experiment = masac.make_experiment(args, str(tmp_path), masac.Progress(args))
        assert experiment.task.config["env_options"] == options
        env = bt.make_env("multi_scenario", experiment.task.config, seed=0)
        assert env._env.unwrapped.heading_shaping == shaping  # TorchRL's wrapper keeps _env
