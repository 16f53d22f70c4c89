"""Argument checks shared by ``uncertain_crowd``, ``policies`` and ``trainers``: one way to say
that a value is wrong.

Each ``check_*`` returns the value in its canonical type (``int``, ``float``, ``bool``, the
matching choice) or raises ``error`` (``ValueError`` by default; scenarios pass
:class:`~uncertain_crowd.scenarios.ScenarioError`) with a message that names the argument, the
valid range or choices, and the value given::

    >>> check_int("n_robots", 0, low=1, high=MAX_ROBOTS)
    Traceback (most recent call last):
    ValueError: n_robots must be an integer in [1, 10000], got 0
    >>> check_real("radius", float("nan"), low=0.0, context="circle")
    Traceback (most recent call last):
    ValueError: circle: radius must be a finite number >= 0, got nan

Rules every check follows:

- ``bool`` (and ``numpy.bool_``) is not a number: ``True`` is no integer and no real.
- Integers are ``int``, numpy integers, or integral finite reals (``3.0``, as JSON gives them).
- Reals are finite unless ``finite=False``: NaN is never valid.
- Strings, ``None``, sequences and arrays are no numbers (no conversion from ``"3"``).
- Upper bounds are part of the check: huge values are errors here, not overflows in numpy or
  Box2D later. The module constants below are the project-wide limits.
"""

from __future__ import annotations

import math
import numbers
import reprlib
from collections.abc import Sequence
from typing import Any

import numpy as np

#: The largest length (m) one option may take: a scenario's size, a clearance, a radius.
MAX_LENGTH_M = 1000.0
#: Every point of a scenario's region lies within this distance (m) of the origin on each axis.
#: Box2D stores positions in float32: at 1e4 m its resolution is about 1 mm.
MAX_COORDINATE_M = 1.0e4
#: The smallest half-extent (m) of a polygon obstacle: Box2D merges polygon vertices closer than
#: half its linear slop (2.5 mm), so a smaller polygon degenerates.
MIN_SIZE_M = 0.01
#: The most robots a scenario may hold.
MAX_ROBOTS = 10_000
#: The most items (obstacles, pillars) a scenario option may ask for.
MAX_COUNT = 10_000
#: The longest time limit (control steps).
MAX_STEPS = 10**9
#: The most LiDAR beams per scan.
MAX_BEAMS = 3600
#: The longest observation history (steps) a wrapper keeps.
MAX_HISTORY = 1000
#: The largest control step (s): Box2D moves a body at most 2 m and pi/2 rad per step
#: (``b2_maxTranslation``, ``b2_maxRotation``), so beyond pi/2 s at 1 rad/s a robot would no
#: longer follow its command.
MAX_DT_S = 1.0
#: The largest speed (m/s) of a scripted obstacle (ten times a robot's top speed).
MAX_SPEED_MPS = 10.0

_REPR = reprlib.Repr()
_REPR.maxstring, _REPR.maxlong, _REPR.maxother = 60, 40, 60


def shown(value: Any) -> str:
    """``repr(value)``, shortened for messages (a 400-digit integer, a long list)."""
    return _REPR.repr(value)


def _prefix(context: str) -> str:
    return f"{context}: " if context else ""


def _fmt(x: float) -> str:
    return format(x, "g") if isinstance(x, float) else str(x)


def describe_range(low: float | None, high: float | None, low_open: bool = False,
                   high_open: bool = False) -> str:
    """``" in [low, high)"``, ``" > low"``, ``" <= high"``, or ``""`` without bounds."""
    if low is not None and high is not None:
        return (f" in {'(' if low_open else '['}{_fmt(low)}, {_fmt(high)}"
                f"{')' if high_open else ']'}")
    if low is not None:
        return f" {'>' if low_open else '>='} {_fmt(low)}"
    if high is not None:
        return f" {'<' if high_open else '<='} {_fmt(high)}"
    return ""


def _as_float(value: Any) -> float:
    try:
        return float(value)
    except OverflowError:  # an int beyond float's range
        return math.inf if value > 0 else -math.inf


def is_real(value: Any) -> bool:
    """True for ints, floats and numpy numbers; False for bools, strings, arrays, None."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def check_int(name: str, value: Any, low: int | None = None, high: int | None = None, *,
              error: type[Exception] = ValueError, context: str = "", hint: str = "") -> int:
    """``value`` as an ``int`` in ``[low, high]`` (either bound may be None).

    ``hint`` is put after the range in the message (``" (history length in steps)"``).
    """
    n = None
    if isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_)):
        n = int(value)
    elif is_real(value):
        x = _as_float(value)
        if math.isfinite(x) and x.is_integer():
            n = int(x)
    if n is not None and (low is None or n >= low) and (high is None or n <= high):
        return n
    raise error(f"{_prefix(context)}{name} must be an integer{describe_range(low, high)}{hint}, "
                f"got {shown(value)}")


def check_real(name: str, value: Any, low: float | None = None, high: float | None = None, *,
               low_open: bool = False, high_open: bool = False, finite: bool = True,
               unit: str = "", error: type[Exception] = ValueError, context: str = "",
               hint: str = "") -> float:
    """``value`` as a ``float`` in the range given by ``low``/``high`` (None: unbounded),
    open at an end with ``low_open``/``high_open``; finite unless ``finite=False`` (NaN never).

    ``unit`` follows the range in the message (``"m"``), then ``hint``.
    """
    if is_real(value):
        x = _as_float(value)
        if not math.isnan(x) and (not finite or math.isfinite(x)) and (
                low is None or (x > low if low_open else x >= low)) and (
                high is None or (x < high if high_open else x <= high)):
            return x
    what = "a finite number" if finite else "a number"
    unit = f" {unit}" if unit else ""
    raise error(f"{_prefix(context)}{name} must be {what}"
                f"{describe_range(low, high, low_open, high_open)}{unit}{hint}, "
                f"got {shown(value)}")


def check_bool(name: str, value: Any, *, error: type[Exception] = ValueError,
               context: str = "") -> bool:
    """``value`` as a ``bool``: only ``True``/``False`` (or numpy's), never 0, 1 or ``"yes"``."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise error(f"{_prefix(context)}{name} must be True or False, got {shown(value)}")


def _matching(value: Any, choices: Sequence[Any]) -> Any:
    for c in choices:  # compare only values of the choice's type: no array or set semantics
        if isinstance(value, type(c)) and not isinstance(value, (bool, np.bool_)) and value == c:
            return c
    raise LookupError


def check_choice(name: str, value: Any, choices: Sequence[Any], *, allow_none: bool = False,
                 error: type[Exception] = ValueError, context: str = "") -> Any:
    """The element of ``choices`` equal to ``value`` (or None when ``allow_none``)."""
    if value is None and allow_none:
        return None
    try:
        return _matching(value, choices)
    except LookupError:
        raise error(f"{_prefix(context)}unknown {name} {value!r}; valid choices: {list(choices)}"
                    f"{' or None' if allow_none else ''}") from None


def check_choices(name: str, values: Any, choices: Sequence[Any], *, item: str = "choice",
                  error: type[Exception] = ValueError, context: str = "") -> tuple[Any, ...]:
    """A non-empty sequence (not a string) of elements of ``choices``, as a tuple; ``item``
    names one element in the message (``"obstacle shape"``)."""
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
        raise error(f"{_prefix(context)}{name} must be a non-empty sequence of {item}s from "
                    f"{list(choices)}, got {shown(values)}")
    out, bad = [], []
    for v in values:
        try:
            out.append(_matching(v, choices))
        except LookupError:
            bad.append(v)
    if bad:
        raise error(f"{_prefix(context)}unknown {item}(s) {bad}; valid {item}s: {list(choices)}")
    return tuple(out)


def check_interval(name: str, value: Any, low: float | None = None, high: float | None = None,
                   *, low_open: bool = False, strict: bool = False, unit: str = "",
                   error: type[Exception] = ValueError, context: str = "") -> tuple[float, float]:
    """A ``(lo, hi)`` pair of finite numbers, each in ``[low, high]`` (``(low, high]`` with
    ``low_open``), with ``lo <= hi`` (``lo < hi`` when ``strict``)."""
    pair = None
    if isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes)) \
            and len(value) == 2 and all(is_real(v) for v in value):
        lo, hi = _as_float(value[0]), _as_float(value[1])
        inside = all(math.isfinite(v) and (low is None or (v > low if low_open else v >= low))
                     and (high is None or v <= high) for v in (lo, hi))
        if inside and (lo < hi if strict else lo <= hi):
            pair = (lo, hi)
    if pair is None:
        order = "min < max" if strict else "min <= max"
        unit = f" {unit}" if unit else ""
        raise error(f"{_prefix(context)}{name} must be a (min, max) pair of finite numbers"
                    f"{describe_range(low, high, low_open)}{unit} with {order}, "
                    f"got {shown(value)}")
    return pair


__all__ = [
    "MAX_BEAMS", "MAX_COORDINATE_M", "MAX_COUNT", "MAX_DT_S", "MAX_HISTORY", "MAX_LENGTH_M",
    "MAX_ROBOTS", "MAX_SPEED_MPS", "MAX_STEPS", "MIN_SIZE_M", "check_bool", "check_choice",
    "check_choices", "check_int", "check_interval", "check_real", "describe_range", "is_real",
    "shown",
]
