"""2D LiDAR: a compiled kernel over all robots and beams at once, and a Box2D reference.

Beam order: beam ``i`` points at ``angles[i]`` radians relative to the robot's heading, counter-
clockwise positive. With a field of view below 360 deg the beams span ``[-fov/2, +fov/2]`` with
both ends included, so with the defaults (180 beams, 180 deg) index 0 looks 90 deg to the robot's
right, the middle beams look straight ahead and index 179 looks 90 deg to its left. With a
360 deg field of view the beams start behind the robot (-180 deg) and the last one stops one step
short of +180 deg.

Ranges are measured from the robot's centre, in metres, and clipped to ``max_range`` (a beam
that hits nothing reads ``max_range``). Each beam also reports what it hit as a
(:class:`HitKind`, owner index) pair.

The kernel (:func:`cast_rays`) does a broad phase per robot: only the primitives listed in the
cells of a uniform grid (cells of the maximum range) near the robot are looked at, when the scene
is large enough for the grid to pay; a primitive farther than the maximum range is skipped, and a
near one is tested only against the beams inside the angular interval it subtends. It follows
Box2D's conventions: a circle that contains the ray's origin is not hit (so a robot never sees
itself) and segments are two-sided. :func:`reference_scan` casts the same beams with Box2D's
``b2World.RayCast`` and stays in the code base for tests and for the benchmark.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numba
import numpy as np

from uncertain_crowd.validation import MAX_BEAMS, MAX_LENGTH_M, check_int, check_real


class HitKind(IntEnum):
    """What a beam hit."""

    NONE = 0
    WALL = 1
    OBSTACLE = 2
    ROBOT = 3
    DYNAMIC = 4


@dataclass(frozen=True)
class LidarConfig:
    """LiDAR geometry: ``n_beams`` beams over ``fov_deg`` degrees, ranges up to ``max_range`` m."""

    n_beams: int = 180
    fov_deg: float = 180.0
    max_range: float = 4.0

    def __post_init__(self) -> None:  # canonical types (frozen: set through object)
        object.__setattr__(self, "n_beams", check_int("n_beams", self.n_beams, 1, MAX_BEAMS))
        object.__setattr__(self, "fov_deg", check_real("fov_deg", self.fov_deg, 0.0, 360.0,
                                                       low_open=True, unit="degrees"))
        object.__setattr__(self, "max_range", check_real(
            "max_range", self.max_range, 0.0, MAX_LENGTH_M, low_open=True, unit="m"))

    @property
    def angles(self) -> np.ndarray:
        """Beam angles relative to the heading, radians, in beam order."""
        half = np.deg2rad(self.fov_deg) / 2
        if self.fov_deg >= 360:
            return -np.pi + 2 * np.pi * np.arange(self.n_beams) / self.n_beams
        if self.n_beams == 1:
            return np.zeros(1)
        return np.linspace(-half, half, self.n_beams)


_TWO_PI = 2.0 * np.pi
#: robot-primitive pairs above which :func:`cast_rays` finds each robot's primitives on a grid
GRID_PAIRS = 20_000
#: at most this many grid cells (the cell grows for a scene that would need more)
GRID_MAX_CELLS = 1 << 20


@numba.njit(cache=True, fastmath=False, nogil=True)
def _segment_hit(ox, oy, dx, dy, x1, y1, x2, y2, tmax):
    # Ray o + t d against segment (x1, y1)-(x2, y2); returns t or tmax + 1 when missed.
    ex = x2 - x1
    ey = y2 - y1
    den = dx * ey - dy * ex
    if den == 0.0:
        return tmax + 1.0
    wx = x1 - ox
    wy = y1 - oy
    t = (wx * ey - wy * ex) / den
    u = (wx * dy - wy * dx) / den
    if t >= 0.0 and t <= tmax and u >= 0.0 and u <= 1.0:
        return t
    return tmax + 1.0


@numba.njit(cache=True, fastmath=False, nogil=True)
def _circle_hit(ox, oy, dx, dy, cx, cy, r, tmax):
    # Entering intersection of the ray with a circle that does not contain the origin.
    sx = ox - cx
    sy = oy - cy
    b = sx * sx + sy * sy - r * r
    c = sx * dx + sy * dy
    sigma = c * c - b
    if sigma < 0.0 or b < 0.0:
        return tmax + 1.0
    t = -(c + np.sqrt(sigma))
    if t >= 0.0 and t <= tmax:
        return t
    return tmax + 1.0


@numba.njit(cache=True, nogil=True)
def _beam_window(lo, hi, a0, da, n_beams, out):
    # Beam index ranges [i0, i1) whose relative angle may lie in [lo, hi], with lo in (-pi, pi]
    # and hi - lo <= pi: the part above pi wraps to -pi. Writes up to two ranges into ``out``.
    count = 0
    for k in range(2):
        shift = -k * _TWO_PI
        i0 = int(np.ceil((lo + shift - a0) / da - 1e-9))
        i1 = int(np.floor((hi + shift - a0) / da + 1e-9)) + 1
        if i0 < 0:
            i0 = 0
        if i1 > n_beams:
            i1 = n_beams
        if i1 > i0:
            out[count, 0] = i0
            out[count, 1] = i1
            count += 1
    return count


@numba.njit(cache=True, nogil=True)
def _wrap(a):
    while a > np.pi:
        a -= _TWO_PI
    while a <= -np.pi:
        a += _TWO_PI
    return a


@numba.njit(cache=True, nogil=True)
def _bounds(segments, circles, i):
    # the axis-aligned box of primitive i (segments first, then circles)
    n_seg = segments.shape[0]
    if i < n_seg:
        return (min(segments[i, 0], segments[i, 2]), min(segments[i, 1], segments[i, 3]),
                max(segments[i, 0], segments[i, 2]), max(segments[i, 1], segments[i, 3]))
    c = i - n_seg
    r = circles[c, 2]
    return circles[c, 0] - r, circles[c, 1] - r, circles[c, 0] + r, circles[c, 1] + r


@numba.njit(cache=True, nogil=True)
def build_grid(segments, circles, cell):
    """A uniform grid over every primitive (segments, then circles, one index space): each
    primitive is listed in every cell its bounding box overlaps. Returns ``(x0, y0, cell, nx,
    ny, start, items)``: cell ``(ix, iy)`` holds ``items[start[k]:start[k + 1]]``, ``k = iy nx
    + ix``. ``cell`` grows when the scene would need more than ``GRID_MAX_CELLS`` cells."""
    m = segments.shape[0] + circles.shape[0]
    x0, y0, x1, y1 = np.inf, np.inf, -np.inf, -np.inf
    for i in range(m):
        a, b, c, d = _bounds(segments, circles, i)
        x0, y0, x1, y1 = min(x0, a), min(y0, b), max(x1, c), max(y1, d)
    if m == 0:
        x0 = y0 = 0.0
        x1 = y1 = 1.0
    while (int((x1 - x0) / cell) + 1) * (int((y1 - y0) / cell) + 1) > GRID_MAX_CELLS:
        cell *= 2.0
    nx, ny = int((x1 - x0) / cell) + 1, int((y1 - y0) / cell) + 1
    start = np.zeros(nx * ny + 1, np.int64)
    for i in range(m):  # count
        a, b, c, d = _bounds(segments, circles, i)
        for iy in range(int((b - y0) / cell), int((d - y0) / cell) + 1):
            for ix in range(int((a - x0) / cell), int((c - x0) / cell) + 1):
                start[iy * nx + ix + 1] += 1
    for k in range(nx * ny):
        start[k + 1] += start[k]
    items = np.empty(start[-1], np.int64)
    fill = start[:-1].copy()
    for i in range(m):  # fill, in ascending index
        a, b, c, d = _bounds(segments, circles, i)
        for iy in range(int((b - y0) / cell), int((d - y0) / cell) + 1):
            for ix in range(int((a - x0) / cell), int((c - x0) / cell) + 1):
                k = iy * nx + ix
                items[fill[k]] = i
                fill[k] += 1
    return x0, y0, cell, nx, ny, start, items


@numba.njit(cache=True, nogil=True)
def _near(ox, oy, max_range, x0, y0, cell, nx, ny, start, items, stamp, n, found):
    # the primitives listed in the cells that the square of half-side max_range about the
    # origin overlaps, each once (stamp), in ascending index: the order of the all-pairs pass
    count = 0
    ix0 = max(0, int((ox - max_range - x0) // cell))
    ix1 = min(nx - 1, int((ox + max_range - x0) // cell))
    iy0 = max(0, int((oy - max_range - y0) // cell))
    iy1 = min(ny - 1, int((oy + max_range - y0) // cell))
    for iy in range(iy0, iy1 + 1):
        for ix in range(ix0, ix1 + 1):
            k = iy * nx + ix
            for q in range(start[k], start[k + 1]):
                i = items[q]
                if stamp[i] != n:
                    stamp[i] = n
                    found[count] = i
                    count += 1
    found[:count].sort()
    return count


@numba.njit(cache=True, nogil=True)
def cast_rays(
    origins,
    headings,
    a0,
    da,
    n_beams,
    max_range,
    segments,
    circles,
    self_circle,
    out_range,
    out_prim,
    grid_pairs=GRID_PAIRS,
):
    """Cast ``n_beams`` beams from every origin; fill ``out_range`` (N, B) and ``out_prim`` (N, B).

    Beam ``i`` of robot ``n`` points at ``headings[n] + a0 + i * da``. ``out_prim`` gets the index
    of the primitive hit: ``0..M-1`` for segments, ``M..M+K-1`` for circles, ``-1`` for none.
    ``self_circle[n]`` is the index in ``circles`` of robot ``n``'s own body (skipped), or -1.
    With more than ``grid_pairs`` robot-primitive pairs (default :data:`GRID_PAIRS`), the
    primitives near each robot come from a uniform grid (:func:`build_grid`) instead of all of
    them; they are tested in the same order, so the result is the same bit for bit.
    """
    n_rob = origins.shape[0]
    n_seg = segments.shape[0]
    m = n_seg + circles.shape[0]
    windows = np.empty((2, 2), dtype=np.int64)
    cos_b = np.empty(n_beams)
    sin_b = np.empty(n_beams)
    gridded = n_rob * m > grid_pairs
    if gridded:
        x0, y0, cell, nx, ny, start, items = build_grid(segments, circles, max(max_range, 0.5))
        stamp = np.full(m, -1, np.int64)
        found = np.empty(m, np.int64)
    else:
        x0, y0, cell, nx, ny = 0.0, 0.0, 1.0, 1, 1
        start = items = stamp = found = np.zeros(0, np.int64)
    for n in range(n_rob):
        ox = origins[n, 0]
        oy = origins[n, 1]
        h = headings[n]
        for i in range(n_beams):
            a = h + a0 + i * da
            cos_b[i] = np.cos(a)
            sin_b[i] = np.sin(a)
            out_range[n, i] = max_range
            out_prim[n, i] = -1
        count = m
        if gridded:
            count = _near(ox, oy, max_range, x0, y0, cell, nx, ny, start, items, stamp, n, found)
        for q in range(count):  # ascending index: segments, then circles
            i = found[q] if gridded else q
            if i < n_seg:
                x1 = segments[i, 0]
                y1 = segments[i, 1]
                x2 = segments[i, 2]
                y2 = segments[i, 3]
                # distance from the origin to the segment
                ex = x2 - x1
                ey = y2 - y1
                ll = ex * ex + ey * ey
                u = 0.0
                if ll > 0.0:
                    u = ((ox - x1) * ex + (oy - y1) * ey) / ll
                    u = min(1.0, max(0.0, u))
                px = x1 + u * ex - ox
                py = y1 + u * ey - oy
                dist = np.sqrt(px * px + py * py)
                if dist > max_range:
                    continue
                if dist < 1e-9:
                    count_w = 1
                    windows[0, 0] = 0
                    windows[0, 1] = n_beams
                else:
                    a1 = _wrap(np.arctan2(y1 - oy, x1 - ox) - h)
                    a2 = _wrap(np.arctan2(y2 - oy, x2 - ox) - h)
                    lo = min(a1, a2)
                    hi = max(a1, a2)
                    if hi - lo > np.pi:  # the segment subtends the arc through +-pi
                        lo, hi = hi, lo + _TWO_PI
                    count_w = _beam_window(lo - 1e-7, hi + 1e-7, a0, da, n_beams, windows)
                for w in range(count_w):
                    for b in range(windows[w, 0], windows[w, 1]):
                        t = _segment_hit(ox, oy, cos_b[b], sin_b[b], x1, y1, x2, y2,
                                         out_range[n, b])
                        if t < out_range[n, b]:
                            out_range[n, b] = t
                            out_prim[n, b] = i
                continue
            c = i - n_seg
            if c == self_circle[n]:
                continue
            cx = circles[c, 0]
            cy = circles[c, 1]
            r = circles[c, 2]
            d = np.sqrt((cx - ox) ** 2 + (cy - oy) ** 2)
            if d - r > max_range or d <= r:
                continue
            mid = np.arctan2(cy - oy, cx - ox) - h
            half = np.arcsin(r / d)
            mid = _wrap(mid)
            lo = mid - half
            if lo <= -np.pi:
                lo += _TWO_PI
            count_w = _beam_window(lo - 1e-7, lo + 2.0 * half + 1e-7, a0, da, n_beams, windows)
            for w in range(count_w):
                for b in range(windows[w, 0], windows[w, 1]):
                    t = _circle_hit(ox, oy, cos_b[b], sin_b[b], cx, cy, r, out_range[n, b])
                    if t < out_range[n, b]:
                        out_range[n, b] = t
                        out_prim[n, b] = i


def reference_scan(
    world, origins: np.ndarray, headings: np.ndarray, angles: np.ndarray, max_range: float,
    ignore=None,
) -> tuple[np.ndarray, list[list[Any]]]:
    """Cast the same beams with Box2D's ``b2World.RayCast`` (slow; for tests and benchmarks).

    ``ignore[n]`` is a Box2D body whose fixtures robot ``n``'s beams pass through (its own body).
    Returns ranges (N, B) and, per beam, the ``userData`` of the body hit (``None`` for none).
    """
    from Box2D import b2RayCastCallback

    class _Closest(b2RayCastCallback):
        def __init__(self, skip):
            super().__init__()
            self.skip = skip
            self.fraction = 1.0
            self.body = None

        def ReportFixture(self, fixture, point, normal, fraction):
            if fixture.body is self.skip:
                return -1.0
            if fraction < self.fraction:
                self.fraction = fraction
                self.body = fixture.body
            return fraction

    n, b = len(origins), len(angles)
    ranges = np.full((n, b), max_range, dtype=np.float64)
    hits: list[list[object]] = [[None] * b for _ in range(n)]
    for k in range(n):
        ox, oy = float(origins[k, 0]), float(origins[k, 1])
        cb = _Closest(None if ignore is None else ignore[k])
        for i in range(b):
            a = headings[k] + angles[i]
            end = (ox + max_range * np.cos(a), oy + max_range * np.sin(a))
            cb.fraction, cb.body = 1.0, None
            world.RayCast(cb, (ox, oy), end)
            if cb.body is not None:
                ranges[k, i] = cb.fraction * max_range
                hits[k][i] = cb.body.userData
    return ranges, hits
