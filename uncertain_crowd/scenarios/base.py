"""Scenario base class and the registry of named scenarios.

A scenario is a small dataclass whose fields are its options (with defaults) and whose
:meth:`Scenario.build` draws one episode's :class:`~uncertain_crowd.core.layout.Layout` from the
env's generator. Adding a scenario is one decorated class::

    @register_scenario("my_world")
    @dataclass
    class MyWorld(Scenario):
        n_robots: int = 4
        def build(self, rng, robot_radius):
            ...
            return Layout(starts=..., goals=..., bounds=...)

``bounds`` must follow from the options (or the class overrides :meth:`Scenario.extent`): the
env's observation space is built from them before any episode is drawn.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, cast

import numpy as np

from uncertain_crowd.core.layout import Layout
from uncertain_crowd.validation import MAX_ROBOTS, check_int, shown

_REGISTRY: dict[str, type[Scenario]] = {}


class ScenarioError(ValueError):
    """A scenario cannot be built as asked (bad option, or no room for its robots)."""


@dataclass
class Scenario:
    """Base of all scenarios: fields are options, ``build`` makes a layout."""

    name: ClassVar[str] = ""
    n_robots: int = 1

    def __post_init__(self) -> None:
        self.n_robots = check_int("n_robots", self.n_robots, 1, MAX_ROBOTS, error=ScenarioError,
                                  context=self.name)

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        raise NotImplementedError

    def extent(self, robot_radius: float) -> tuple[float, float, float, float]:
        """The region ``(xmin, ymin, xmax, ymax)`` (m) that contains the ``bounds`` of every
        layout this scenario builds, known before any episode is drawn.

        The env bounds its observation's goal distance by the region's diagonal (a finite
        space), and checks at every reset that the layout's bounds lie inside. This default
        builds one layout with a fixed generator and takes its bounds: right for every scenario
        whose bounds follow from its options alone; a scenario whose bounds depend on the draw,
        or whose build can fail for some draws, overrides it.
        """
        return self.build(np.random.default_rng(0), robot_radius).bounds

    @classmethod
    def options(cls) -> dict[str, Any]:
        """Option names and defaults."""
        return {f.name: _default(f) for f in dataclasses.fields(cls)}


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    return cast(Callable[[], Any], f.default_factory)()


def register_scenario(name: str):
    """Class decorator: register a :class:`Scenario` subclass under ``name``."""

    def deco(cls: type[Scenario]) -> type[Scenario]:
        if name in _REGISTRY:
            raise ValueError(f"scenario {name!r} is already registered")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return deco


def list_scenarios() -> list[str]:
    """The registered scenario names, sorted (names starting with ``_`` are private: omitted)."""
    return sorted(name for name in _REGISTRY if not name.startswith("_"))


def scenario_class(name: str) -> type[Scenario]:
    if not isinstance(name, str) or name not in _REGISTRY:
        raise ScenarioError(f"unknown scenario {shown(name)}; valid scenarios: "
                            f"{list_scenarios()}")
    return _REGISTRY[name]


def scenario_options(name: str) -> dict[str, Any]:
    """Every option of scenario ``name`` with its default (its class docstring says what each
    does: ``help(type(make_scenario(name)))``); an unknown name lists the valid ones."""
    return scenario_class(name).options()


def make_scenario(name: str, n_robots: int | None = None, **options: Any) -> Scenario:
    """Instantiate scenario ``name``; an unknown option name is an error that lists the valid
    ones."""
    cls = scenario_class(name)
    valid = cls.options()
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ScenarioError(
            f"unknown option(s) {unknown} for scenario {name!r}; valid options: {sorted(valid)}"
        )
    if n_robots is not None:
        options["n_robots"] = n_robots
    return cls(**options)


def sample_points(
    rng: np.random.Generator,
    n: int,
    low: np.ndarray,
    high: np.ndarray,
    min_separation: float,
    avoid: Sequence[tuple[np.ndarray, float]] = (),
    accept=None,
    max_tries: int = 200,
    what: str = "robots",
) -> np.ndarray:
    """Draw ``n`` points uniformly in the box ``[low, high]``, pairwise ``>= min_separation`` apart.

    ``avoid`` lists (centres (K, 2), clearance) that every point must keep away from;
    ``accept(i, p)`` may veto a candidate for point ``i``. Raises :class:`ScenarioError` when a
    point cannot be placed after ``max_tries`` draws.
    """
    pts = np.empty((n, 2))
    for i in range(n):
        for _ in range(max_tries):
            p = rng.uniform(low, high)
            if i and np.min(np.hypot(*(pts[:i] - p).T)) < min_separation:
                continue
            if any(len(c) and np.min(np.hypot(*(c - p).T)) < clr for c, clr in avoid):
                continue
            if accept is not None and not accept(i, p):
                continue
            pts[i] = p
            break
        else:
            raise ScenarioError(
                f"cannot place {n} {what} without overlap: placed {i}, then {max_tries} draws "
                f"failed (area {np.asarray(low).tolist()}..{np.asarray(high).tolist()}, "
                f"minimum separation {min_separation} m); use fewer robots or a larger world"
            )
    return pts
