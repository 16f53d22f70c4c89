"""The uncertainty sensitivity measure: the deterministic action's response when the uncertainty
input of an uncertainty-aware actor is scaled by c (0 over-confident, 1 balanced, 2
over-conservative), and the clearance along the commanded arc that it is judged by.

The full protocol with its report is ``uncertain-crowd probe`` (:mod:`trainers.evaluation.probe`);
:func:`sensitivity` is the cheap version for training logs: the same measure on a fixed batch of
states (e.g. from the replay buffer), a pure function over tensors.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

HORIZON_S = 1.0   # the commanded arc is followed this long
ARC_DT = 0.1      # in steps of the env's control step
NEAR_M = 1.0      # the summary numbers are taken at states with a reading under this
CAUTION = 0.10    # a 10 % fall of speed or rise of clearance counts as cautious
SUMMARY_CS = (0.0, 2.0)  # over-confident and over-conservative: the summary compares them
BATCH = 4096             # states per forward pass


# ------------------------------------------------------------------------------ geometry
def arc_positions(v: np.ndarray, w: np.ndarray, horizon_s: float = HORIZON_S,
                  dt: float = ARC_DT) -> np.ndarray:
    """Positions ``[S, T, 2]`` reached after each of the T = horizon_s / dt steps of the command
    ``(v[s], w[s])`` from (0, 0) with heading 0, moved as the env moves a robot: each step goes
    ``v dt`` along the heading at its start, then the heading turns by ``w dt``."""
    n = int(round(horizon_s / dt))
    if n < 1 or not math.isclose(n * dt, horizon_s, rel_tol=1e-9):
        raise ValueError(f"horizon_s must be a positive multiple of dt, got horizon_s="
                         f"{horizon_s!r}, dt={dt!r}")
    v = np.asarray(v, np.float64)[:, None]
    heading = np.asarray(w, np.float64)[:, None] * dt * np.arange(n)  # heading during step k
    x = np.cumsum(v * dt * np.cos(heading), axis=1)
    y = np.cumsum(v * dt * np.sin(heading), axis=1)
    return np.stack([x, y], axis=-1)


def arc_clearance(ranges: np.ndarray, v: np.ndarray, w: np.ndarray, angles: np.ndarray,
                  max_range: float, robot_radius: float, horizon_s: float = HORIZON_S,
                  dt: float = ARC_DT, chunk: int = 1024) -> np.ndarray:
    """The clearance ``[S]`` (m) along the commanded arc of each state: the minimum over the
    poses of :func:`arc_positions` of the distance to the nearest return of the current scan,
    minus ``robot_radius``.

    Args:
        ranges: ``[S, B]`` the scans (m, from the robot centre); a beam at ``max_range`` (within
            1e-6 of it) is no return and is ignored.
        v, w: ``[S]`` the commands (m/s, rad/s).
        angles: ``[B]`` beam angles (rad) relative to the heading (``env.unwrapped.lidar.angles``).
        max_range: the LiDAR's range (m); robot_radius: the robot's (m).
        horizon_s, dt: the arc's duration and step (s).
        chunk: states per block (memory).

    Returns:
        the clearance per state; +inf for a scan without any return.
    """
    ranges = np.asarray(ranges, np.float64)
    angles = np.asarray(angles, np.float64)
    if ranges.ndim != 2 or ranges.shape[1] != len(angles):
        raise ValueError(f"ranges must have shape [states, {len(angles)}] (one range per beam "
                         f"angle), got {ranges.shape}")
    v, w = np.asarray(v, np.float64), np.asarray(w, np.float64)
    if v.shape != (len(ranges),) or w.shape != (len(ranges),):
        raise ValueError(f"v and w must have shape ({len(ranges)},), got {v.shape}, {w.shape}")
    out = np.empty(len(ranges))
    cos, sin = np.cos(angles), np.sin(angles)
    for s in range(0, len(ranges), chunk):
        r = ranges[s:s + chunk]
        # beam end points [S, B] (float32: a distance to within 1e-6 m, at twice the speed);
        # a beam without a return is put at infinity
        ex = np.where(r < max_range * (1 - 1e-6), r * cos, np.inf).astype(np.float32)
        ey = (r * sin).astype(np.float32)
        pos = arc_positions(v[s:s + chunk], w[s:s + chunk], horizon_s, dt).astype(np.float32)
        dx = pos[:, :, None, 0] - ex[:, None, :]                                # [S, T, B]
        dy = pos[:, :, None, 1] - ey[:, None, :]
        d2 = dx * dx
        d2 += dy * dy
        out[s:s + chunk] = np.sqrt(d2.min(axis=(1, 2)).astype(np.float64)) - robot_radius
    return out


# ------------------------------------------------------------------------------ scaling
def check_cs(cs: Sequence[float], required: Sequence[float] = SUMMARY_CS) -> tuple[float, ...]:
    """``cs`` as a tuple of floats; a ValueError naming the value unless every c is finite and
    >= 0 and ``required`` (0 and 2, the modes the summary compares) are among them."""
    try:
        values = tuple(float(c) for c in cs)
    except (TypeError, ValueError):
        raise ValueError(f"cs must be a sequence of numbers, got {cs!r}") from None
    bad = [c for c in values if not (math.isfinite(c) and c >= 0.0)]
    if bad or not values:
        raise ValueError(f"every c must be a finite number >= 0 (0 over-confident, 1 balanced, "
                         f"2 over-conservative), got cs={cs!r}")
    missing = [c for c in required if c not in values]
    if missing:
        raise ValueError(f"cs must include {list(required)} (the over-confident and "
                         f"over-conservative modes that the summary compares), got cs={cs!r}")
    return values


def check_uncertainty_actor(actor: Any, source: str = "the actor") -> None:
    """A ValueError naming the kind unless ``actor`` is an uncertainty-aware actor."""
    from policies.actors import UncertaintyAwareActor

    if not isinstance(actor, UncertaintyAwareActor):
        kind = getattr(actor, "kind", type(actor).__name__)
        raise ValueError(f"the probe scales the uncertainty input of an uncertainty-aware policy "
                         f"(kind 'uncertainty'); {source} is a {kind!r} policy, which has no "
                         f"uncertainty input")


def scale_uncertainty(x: Any, c: float, n_beams: int) -> Any:
    """A copy of the actor inputs ``x [S, 3 n_beams + 4]`` (tensor) with the sigma part times c."""
    from policies.layouts import uncertainty_layout

    x = x.clone()
    x[:, uncertainty_layout(n_beams)["uncertainty"]] *= c
    return x


@contextlib.contextmanager
def balanced(actor: Any) -> Iterator[None]:
    """``actor`` in the balanced mode inside the block; its mode restored after."""
    before = actor.mode
    actor.mode = "balanced"
    try:
        yield
    finally:
        actor.mode = before


def actions_at(actor: Any, x: Any, c: float) -> Any:
    """The deterministic actions ``squash(mean) [S, 2]`` (on the CPU) of the uncertainty-aware
    ``actor`` at inputs ``x`` (tensor) with the uncertainty scaled by ``c``."""
    import torch

    check_uncertainty_actor(actor)
    device = next(actor.parameters()).device
    n_beams = actor.inputs.n_beams
    out = []
    with balanced(actor), torch.no_grad():
        for s in range(0, len(x), BATCH):
            xs = scale_uncertainty(x[s:s + BATCH].to(device, torch.float32), c, n_beams)
            out.append(actor.act(xs, deterministic=True).cpu())
    return torch.cat(out) if out else torch.zeros(0, 2)


def relative_changes(v: dict[float, float], clearance: dict[float, float]) -> dict[str, float]:
    """``speed_change`` = (v[2] - v[0]) / v[0], ``clearance_change`` = (m[2] - m[0]) / |m[0]|
    (NaN where undefined) and ``cautious`` (either reaches 10 % the careful way)."""
    def change(a: float, b: float) -> float:
        if not (math.isfinite(a) and math.isfinite(b)) or a == 0:
            return math.nan
        return (b - a) / abs(a)

    speed = change(v[0.0], v[2.0])
    clear = change(clearance[0.0], clearance[2.0])
    return {"speed_change": speed, "clearance_change": clear,
            "cautious": bool(speed <= -CAUTION or clear >= CAUTION)}


def sensitivity(actor: Any, states: Any, scan_angles: Any, robot_radius: float,
                cs: Sequence[float] = SUMMARY_CS) -> dict[str, float]:
    """The cheap in-training probe: the response of the deterministic action to scaling the
    uncertainty input, on a fixed batch of actor inputs (e.g. from the replay buffer).

    Args:
        actor: an :class:`~policies.actors.UncertaintyAwareActor` (its mode is left as it is).
        states: ``[S, 3 n_beams + 4]`` actor inputs (tensor or array, any device).
        scan_angles: ``[n_beams]`` beam angles (rad), ``env.unwrapped.lidar.angles``.
        robot_radius: m, ``env.unwrapped.robot_radius``.
        cs: factors on the uncertainty; must include 0 and 2.

    Returns:
        ``speed_change`` and ``clearance_change`` (as in :func:`relative_changes`; NaN without
        states under 1 m) at the states with a reading under 1 m, ``near_fraction`` (their
        share), and ``mean_v_c<c>`` (mean v over all states) for each c.
    """
    import torch

    check_uncertainty_actor(actor)
    cs = check_cs(cs)
    states = torch.as_tensor(states, dtype=torch.float32)
    n_beams, max_range = actor.inputs.n_beams, actor.inputs.max_range
    if len(scan_angles) != n_beams:
        raise ValueError(f"scan_angles has {len(scan_angles)} angles; the actor reads "
                         f"{n_beams} beams")
    scan = states[:, :n_beams].cpu().numpy()
    near = scan.min(axis=1) < NEAR_M
    out: dict[str, float] = {"near_fraction": float(near.mean()) if len(near) else math.nan}
    v_near, clear_near = {}, {}
    for c in cs:
        a = actions_at(actor, states, c).numpy().astype(np.float64)
        out[f"mean_v_c{c:g}"] = float(a[:, 0].mean()) if len(a) else math.nan
        if near.any():
            clear = arc_clearance(scan[near], a[near, 0], a[near, 1], scan_angles, max_range,
                                  robot_radius)
            v_near[c], clear_near[c] = float(a[near, 0].mean()), float(np.median(clear))
        else:
            v_near[c] = clear_near[c] = math.nan
    changes = relative_changes(v_near, clear_near)
    out["speed_change"], out["clearance_change"] = (changes["speed_change"],
                                                    changes["clearance_change"])
    return out


__all__ = ["ARC_DT", "CAUTION", "HORIZON_S", "NEAR_M", "SUMMARY_CS", "actions_at",
           "arc_clearance", "arc_positions", "balanced", "check_cs", "check_uncertainty_actor",
           "relative_changes", "scale_uncertainty", "sensitivity"]
