"""``uncertain-crowd scenarios``: the registered scenarios, or one scenario's options with their
defaults and its documentation."""

from __future__ import annotations

import inspect
from dataclasses import dataclass


@dataclass
class ScenariosArgs:
    """List the scenarios (name and summary), or with --name one scenario's options, their
    defaults and its documentation; options go to `--env-options KEY VALUE` (or to
    `uncertain_crowd.parallel_env(scenario=NAME, KEY=VALUE)`)."""

    name: str | None = None
    """A scenario's name (default: list them all)."""


def describe(name: str | None) -> str:
    """The text the command prints."""
    from uncertain_crowd.scenarios import list_scenarios, scenario_options
    from uncertain_crowd.scenarios.base import scenario_class

    if name is None:
        width = max(len(n) for n in list_scenarios())
        docs = {n: inspect.getdoc(scenario_class(n)) or "" for n in list_scenarios()}
        return "\n".join(f"{n:<{width}}  {doc.splitlines()[0]}" for n, doc in docs.items())
    options = scenario_options(name)  # a ScenarioError naming the valid ones
    width = max(len(k) for k in options)
    lines = [f"{name}: options and defaults", ""]
    lines += [f"  {k:<{width}}  {v!r}" for k, v in options.items()]
    return "\n".join(lines + ["", inspect.getdoc(scenario_class(name)) or ""])


def main(args: ScenariosArgs) -> str:
    text = describe(args.name)
    print(text)
    return text


__all__ = ["ScenariosArgs", "describe", "main"]
