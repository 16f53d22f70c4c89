"""Presets, one way for every program: a preset is a table of field values; an option left at
None takes the preset's value, and a preset lists only where it differs from the base preset.

``train`` (:data:`trainers.sac.config.PRESETS`), ``train-predictor``
(:data:`trainers.predictor.train.PRESETS`) and ``reproduce``
(:data:`trainers.reproduce.runner.BUDGETS`) resolve their options with :func:`apply_preset`;
:func:`preset_hints` puts each preset's value into ``--help`` from the same table, so the help
cannot drift from it.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Mapping
from typing import Annotated, Any, TypeVar

T = TypeVar("T")
Presets = Mapping[str, Mapping[str, Any]]


def preset_values(presets: Presets, preset: str, base: str) -> dict[str, Any]:
    """Every value of ``preset``: the ``base`` preset's table with ``preset``'s put over it."""
    if preset not in presets:
        raise ValueError(f"unknown preset {preset!r}; valid presets: {list(presets)}")
    return {**presets[base], **presets[preset]}


def apply_preset(presets: Presets, preset: str, base: str, **options: Any) -> dict[str, Any]:
    """The values of ``preset`` (see :func:`preset_values`) with every option that is not None
    put over them; a ValueError names an option the table does not know."""
    values = preset_values(presets, preset, base)
    unknown = sorted(set(options) - set(values))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown}; valid options: {sorted(values)}")
    return {**values, **{k: v for k, v in options.items() if v is not None}}


def _show(value: Any) -> str:
    if value is None:
        return "unset"
    if isinstance(value, (dict, tuple, list)) and not value:
        return "none"
    if isinstance(value, (tuple, list)):
        return " ".join(_show(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def preset_hint(presets: Presets, base: str, name: str) -> str:
    """``(None: the preset's, quick 128, paper 256)`` for the field ``name``; one value when
    every preset has the same."""
    values = {p: preset_values(presets, p, base)[name] for p in presets}
    shown = {p: _show(v) for p, v in values.items()}
    if len(set(shown.values())) == 1:
        return f"(None: the preset's, {next(iter(shown.values()))})"
    return "(None: the preset's, " + ", ".join(f"{p} {v}" for p, v in shown.items()) + ")"


def preset_hints(presets: Presets, base: str) -> Callable[[type[T]], type[T]]:
    """A class decorator for a config dataclass: every field the ``base`` preset gives shows
    each preset's value in ``--help`` in place of tyro's ``(default: None)``."""
    import tyro

    def decorate(cls: type[T]) -> type[T]:
        hints = typing.get_type_hints(cls, include_extras=True)
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            if f.name in presets[base]:
                cls.__annotations__[f.name] = Annotated[
                    hints[f.name],
                    tyro.conf.arg(help_behavior_hint=preset_hint(presets, base, f.name))]
        return cls

    return decorate


__all__ = ["apply_preset", "preset_hint", "preset_hints", "preset_values"]
