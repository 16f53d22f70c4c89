"""Named scenarios. Importing this package registers the built-in ones."""

from uncertain_crowd.scenarios import (  # noqa: F401  (registration)
    circle,
    corridor,
    crossing,
    doorway,
    encounter,
    generalisation,
    multi_scenario,
    narrow_corridor,
    random_field,
    random_obstacles,
    uncertain_corridor,
)
from uncertain_crowd.scenarios.base import (
    Scenario,
    ScenarioError,
    list_scenarios,
    make_scenario,
    register_scenario,
    sample_points,
    scenario_options,
)

__all__ = [
    "Scenario",
    "ScenarioError",
    "list_scenarios",
    "make_scenario",
    "register_scenario",
    "sample_points",
    "scenario_options",
]
