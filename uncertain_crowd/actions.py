"""The robots' action: its space and the checks that turn an ``actions`` dict into commands.

An action is ``(v, w)``: linear velocity v in [0, 1] m/s, angular velocity w in [-1, 1] rad/s.
Finite out-of-range values are clipped to the bounds; a live robot's NaN, infinite, non-numeric
or wrongly shaped action raises ``ValueError``, a missing action for a live robot or an unknown
name ``KeyError``. An action for a robot whose episode has ended is accepted and ignored.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from uncertain_crowd.validation import shown

V_MAX, W_MAX = 1.0, 1.0
NUMERIC_KINDS = "iuf"  # numpy dtype kinds an action may have: integers and reals
_LOW, _HIGH = np.array([0.0, -W_MAX]), np.array([V_MAX, W_MAX])  # (v, w) bounds, one clip


def action_space() -> gymnasium.spaces.Box:
    """``Box([0, -1], [1, 1], float32)``: (v m/s, w rad/s)."""
    return gymnasium.spaces.Box(np.array([0.0, -W_MAX], np.float32),
                                np.array([V_MAX, W_MAX], np.float32), dtype=np.float32)


def commands_from(actions: dict[str, Any], live: list[str], index: dict[str, int]) -> np.ndarray:
    """``(N, 2)`` float64 commands for the ``N = len(index)`` robots: the live robots' actions,
    checked and clipped, zero for the others.

    Args:
        actions: agent name -> action, as ``step`` received it.
        live: the names of the robots still in their episode (each must have an action).
        index: every agent name -> its row.
    """
    if not isinstance(actions, dict):
        raise TypeError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
    for a in actions:  # an ended robot's action is ignored; an unknown name is an error
        if a not in index:
            raise KeyError(
                f"action for agent {a!r}, which does not exist; valid agents: {live} "
                f"(live) of robot_0 … robot_{len(index) - 1}"
            )
    missing = [a for a in live if a not in actions]
    if missing:
        raise KeyError(f"no action for live agent(s) {missing}; every live agent must act")
    rows = [actions[a] for a in live]
    acts = None
    # fast path: numeric arrays that stack to (n, 2) finite values; else check one by one
    if all(type(r) is np.ndarray and r.dtype.kind in NUMERIC_KINDS for r in rows):
        try:
            acts = np.asarray(rows)
        except ValueError:  # ragged
            acts = None
    if live and (acts is None or acts.shape != (len(live), 2) or not np.isfinite(acts).all()):
        acts = np.stack([check_action(a, r) for a, r in zip(live, rows)])
    commands = np.zeros((len(index), 2))
    if live:
        commands[[index[a] for a in live]] = acts
    return np.clip(commands, _LOW, _HIGH, out=commands)


def check_action(agent: str, action: Any) -> np.ndarray:
    """One robot's action as a float64 ``(2,)`` array, or a ``ValueError`` naming the agent and
    what is wrong (not numeric, wrong shape, not finite). Not clipped."""
    try:
        act = np.asarray(action)
    except (ValueError, TypeError) as err:
        act = np.asarray(None)  # ragged
        cause: Exception | None = err
    else:
        cause = None
    if act.dtype.kind not in NUMERIC_KINDS:  # strings, bools, objects, complex numbers
        raise ValueError(
            f"action for {agent!r} is not a numeric (v, w) pair: {shown(action)}"
        ) from cause
    act = act.astype(np.float64)
    if act.size != 2:
        raise ValueError(
            f"action for {agent!r} must have shape (2,) = (v, w), got shape {act.shape}"
        )
    act = act.reshape(2)
    if not np.all(np.isfinite(act)):
        raise ValueError(f"action for {agent!r} is not finite: {act.tolist()}")
    return act


__all__ = ["V_MAX", "W_MAX", "action_space", "check_action", "commands_from"]
