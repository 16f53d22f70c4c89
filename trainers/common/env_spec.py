"""Which env a program runs: the scenario, the robot count, the time limit and typed scenario
options (:class:`EnvSpec`), read from the command line by one parser (:func:`parse_env_options`).

Every program that builds an env from its config (``rollout``, ``collect``, ``evaluate``,
``probe``, ``train``) goes through :func:`make_env`, so an option means the same everywhere. On
the command line the options are KEY VALUE pairs (``--env-options radius 1.0 noisy_side left``);
a value is parsed as JSON where it is JSON (``1.0`` a number, ``[1, 2]`` a list), else kept as
the string. Library callers give typed values (``EnvSpec("circle", env_options={"radius": 1.0})``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any

from tyro.constructors import PrimitiveConstructorSpec


def parse_env_options(options: Mapping[str, Any] | Sequence[str]) -> dict[str, Any]:
    """Env/scenario options with typed values: a string value parsed as JSON where it is JSON
    (as the command line gives them), any other value as it is. ``options`` is a mapping, or the
    flat ``[KEY, VALUE, KEY, VALUE, ...]`` list of the command line."""
    if not isinstance(options, Mapping):
        items = list(options)
        if len(items) % 2:
            raise ValueError(f"env options come as KEY VALUE pairs, got an odd number of words "
                             f"{items!r}")
        options = dict(zip(items[::2], items[1::2]))
    parsed = {}
    for key, value in options.items():
        if isinstance(value, str):
            try:
                value = json.loads(value)
            except json.JSONDecodeError:
                pass
        parsed[str(key)] = value
    return parsed


def _as_words(options: Mapping[str, Any]) -> list[str]:
    return [word for key, value in options.items()
            for word in (key, value if isinstance(value, str) else json.dumps(value))]


EnvOptions = Annotated[dict[str, Any], PrimitiveConstructorSpec(
    nargs="*", metavar="KEY VALUE", instance_from_str=parse_env_options,
    is_instance=lambda value: isinstance(value, dict), str_from_instance=_as_words)]
"""A dict of env/scenario options; on the command line KEY VALUE pairs read by
:func:`parse_env_options`."""


@dataclass
class EnvSpec:
    """The env of a program: ``uncertain_crowd.parallel_env(scenario, n_robots, max_cycles,
    **env_options)``."""

    scenario: str = "sensor_malfunction"
    """Scenario name (see `uncertain_crowd.list_scenarios()`)."""
    n_robots: int | None = None
    """Number of robots (default: the scenario's)."""
    max_cycles: int | None = None
    """Time limit in control steps (default: the scenario's)."""
    env_options: EnvOptions = field(default_factory=dict)
    """Extra env/scenario options as KEY VALUE pairs (values parsed as JSON when possible)."""

    def options(self) -> dict[str, Any]:
        """``env_options`` with typed values (strings parsed as JSON where they are JSON)."""
        return parse_env_options(self.env_options)


def env_level(options: Mapping[str, Any]) -> dict[str, Any]:
    """The entries of ``options`` that the env itself takes (``n_beams``, ``robot_radius``,
    ``normalize_obs``, ...), without the scenario's own (``training_set``, ``radius``, ...)."""
    import inspect

    from uncertain_crowd.env import UncertainCrowdEnv

    params = inspect.signature(UncertainCrowdEnv.__init__).parameters.values()
    own = {p.name for p in params if p.kind is not p.VAR_KEYWORD} - {"self", "scenario"}
    return {k: v for k, v in options.items() if k in own}


def make_env(spec: EnvSpec, **kwargs: Any) -> Any:
    """The PettingZoo ``ParallelEnv`` of ``spec``; ``kwargs`` (e.g. ``render_mode``) go to the
    env as well."""
    import uncertain_crowd

    return uncertain_crowd.parallel_env(scenario=spec.scenario, n_robots=spec.n_robots,
                                        max_cycles=spec.max_cycles, **spec.options(), **kwargs)


__all__ = ["EnvOptions", "EnvSpec", "env_level", "make_env", "parse_env_options"]
