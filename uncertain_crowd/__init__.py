"""uncertain-crowd: multi-robot LiDAR navigation under uncertainty, as a PettingZoo ParallelEnv.

>>> import uncertain_crowd
>>> env = uncertain_crowd.parallel_env(scenario="circle", n_robots=6)
>>> observations, infos = env.reset(seed=0)

The env is also registered in PettingZoo's registry as ``uncertain_crowd/UncertainCrowd-v0``
when this package is imported (PettingZoo has no entry-point hook that registers without an
import)::

    import uncertain_crowd, pettingzoo
    pettingzoo.make("parallel", "uncertain_crowd/UncertainCrowd-v0", scenario="random")

``help(uncertain_crowd.parallel_env)`` prints the table of arguments;
``uncertain_crowd.list_scenarios()`` the scenarios and ``uncertain_crowd.scenario_options(name)``
a scenario's options with their defaults.
"""

from __future__ import annotations

import sys
from typing import Any

import pettingzoo
from pettingzoo.utils.conversions import parallel_to_aec

from uncertain_crowd.core.state import WorldState
from uncertain_crowd.env import UncertainCrowdEnv, outcome_name
from uncertain_crowd.scenarios import list_scenarios, scenario_options

__version__ = "0.1.0"
ENV_ID = "uncertain_crowd/UncertainCrowd-v0"


def parallel_env(**kwargs: Any) -> UncertainCrowdEnv:
    """The native ``ParallelEnv``; see :mod:`uncertain_crowd.env` for every argument."""
    return UncertainCrowdEnv(**kwargs)


def env(**kwargs: Any):
    """The AEC form of :func:`parallel_env` (PettingZoo's ``parallel_to_aec``)."""
    return parallel_to_aec(UncertainCrowdEnv(**kwargs))


raw_env = UncertainCrowdEnv
# the argument table of uncertain_crowd.env, which the function ``env`` hides as an attribute
_ARGUMENTS = sys.modules["uncertain_crowd.env"].__doc__ or ""
parallel_env.__doc__ = f"{parallel_env.__doc__}\n\n{_ARGUMENTS}"
env.__doc__ = f"{env.__doc__}\n\n{_ARGUMENTS}"

if ENV_ID not in pettingzoo.parallel_registry:
    pettingzoo.register("parallel", ENV_ID, entry_point="uncertain_crowd:parallel_env")
    pettingzoo.register("aec", ENV_ID, entry_point="uncertain_crowd:env")

__all__ = ["ENV_ID", "UncertainCrowdEnv", "WorldState", "env", "list_scenarios", "outcome_name",
           "parallel_env", "raw_env", "scenario_options"]
