"""uncertain-crowd: multi-robot LiDAR navigation under uncertainty, as a PettingZoo ParallelEnv.

>>> import uncertain_crowd
>>> env = uncertain_crowd.parallel_env(scenario="circle", n_robots=6)
>>> observations, infos = env.reset(seed=0)

The env is also registered in PettingZoo's registry as ``uncertain_crowd/UncertainCrowd-v0``::

    pettingzoo.make("parallel", "uncertain_crowd/UncertainCrowd-v0", scenario="random")
"""

from __future__ import annotations

from typing import Any

import pettingzoo
from pettingzoo.utils.conversions import parallel_to_aec

from uncertain_crowd.core.state import WorldState
from uncertain_crowd.env import UncertainCrowdEnv, outcome_name
from uncertain_crowd.scenarios import list_scenarios

__version__ = "0.1.0"
ENV_ID = "uncertain_crowd/UncertainCrowd-v0"


def parallel_env(**kwargs: Any) -> UncertainCrowdEnv:
    """The native ``ParallelEnv``; see :mod:`uncertain_crowd.env` for every argument."""
    return UncertainCrowdEnv(**kwargs)


def env(**kwargs: Any):
    """The AEC form of :func:`parallel_env` (PettingZoo's ``parallel_to_aec``)."""
    return parallel_to_aec(UncertainCrowdEnv(**kwargs))


raw_env = UncertainCrowdEnv

if ENV_ID not in pettingzoo.parallel_registry:
    pettingzoo.register("parallel", ENV_ID, entry_point="uncertain_crowd:parallel_env")
    pettingzoo.register("aec", ENV_ID, entry_point="uncertain_crowd:env")

__all__ = ["ENV_ID", "UncertainCrowdEnv", "WorldState", "env", "list_scenarios", "outcome_name",
           "parallel_env", "raw_env"]
