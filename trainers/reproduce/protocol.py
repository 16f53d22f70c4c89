"""The protocol of ``uncertain-crowd reproduce`` (the paper's section V, fixed before any run;
see :mod:`trainers.reproduce.runner`): the cases and the budgets that only set how much work
each step does (the behaviour scenes' metrics and claims: :mod:`trainers.evaluation.behaviours`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

PRESET_NAMES = ("paper", "quick")
FOVS_DEG = (180.0, 150.0, 120.0, 90.0, 60.0)
SWEEP_POLICIES = ("uncertainty", "baseline", "orca")
BEHAVIOUR_OPTIONS: dict[str, dict[str, Any]] = {"encounter": {"lateral_jitter": 0.1},
                                                "narrow_corridor": {},
                                                "uncertain_corridor": {"noisy_side": "left"}}
EVAL_SEED = 10_000
SECTIONS = ("Protocol", "Sensor malfunction (paper V-D)", "Encounter (paper V-B)",
            "Narrow corridor (paper V-B)", "Uncertain corridor (paper V-B)", "Claims", "Commands")
CLAIMS = ("sensor_malfunction", "encounter", "narrow_corridor", "uncertain_corridor")


@dataclass(frozen=True)
class Budget:
    """How much work each step does (the protocol does not change with it)."""

    collect_episodes: int
    collect_scenario: str
    collect_n_robots: int | None
    collect_max_cycles: int | None
    collect_env_options: dict[str, Any]
    predictor: dict[str, Any]          # TrainPredictorArgs overrides
    train: dict[str, Any]              # TrainConfig overrides (both policies)
    sweep_repeats: int
    sweep_n_robots: int
    behaviour_repeats: int
    eval_max_cycles: int | None
    n_beams: int | None


TINY_N_BEAMS = 24
# the budgets as presets (trainers.common.presets): `tiny` is the smoke-test budget of --tiny
BUDGETS: dict[str, dict[str, Any]] = {
    "paper": dict(collect_episodes=1000, collect_scenario="multi_scenario",
                  collect_n_robots=None, collect_max_cycles=None, collect_env_options={},
                  predictor={}, train={}, sweep_repeats=50, sweep_n_robots=20,
                  behaviour_repeats=20, eval_max_cycles=None, n_beams=None),
    "quick": dict(collect_episodes=100, sweep_repeats=5, behaviour_repeats=3),
    "tiny": dict(
        collect_episodes=2, collect_scenario="random", collect_n_robots=3, collect_max_cycles=30,
        collect_env_options={"world_size": 6.0, "min_start_goal_distance": 2.0},
        predictor=dict(epochs=1, batch_size=32, windows_per_epoch=64, T=3, hidden_size=8,
                       eval_windows=32, calibration_windows=32, max_steps=2, threads=1),
        train=dict(scenario="circle", n_robots=3, max_cycles=15, episodes=2,
                   env_options={"radius": 1.0}, buffer_size=2000, batch_size=8,
                   learning_starts=10, random_transitions=10, conv_channels=4, fc_sizes=(8, 8),
                   eval_every=10, eval_episodes=0, checkpoint_every=10, torch_threads=1),
        sweep_repeats=1, sweep_n_robots=3, behaviour_repeats=1, eval_max_cycles=15,
        n_beams=TINY_N_BEAMS),
}


def env_options(budget: Budget, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The env options of an evaluation under ``budget``: its beam count, and ``extra``."""
    return {**({} if budget.n_beams is None else {"n_beams": budget.n_beams}), **(extra or {})}


__all__ = ["BEHAVIOUR_OPTIONS", "BUDGETS", "Budget", "CLAIMS", "EVAL_SEED", "FOVS_DEG",
           "PRESET_NAMES", "SECTIONS", "SWEEP_POLICIES", "env_options"]
