"""Per-beam fault evidence from a robot's own scans and odometry, fitted on no fault.

A LiDAR beam that is broken (reads a constant, is stuck, drops its returns, is noisy) betrays
itself against physics, not against a model of the fault. :class:`FaultDetector` keeps, per robot,
its last few scans and an odometry pose integrated from its velocity observation (the command in
effect, (v, w), which the simulator applies as: move ``v dt`` along the old heading, then turn
``w dt``), and gives every beam a score in [0, 1] from these signals:

- **impossible**: a reading closer than the robot's own radius (a live robot has no obstacle
  inside its body); held.
- **still while moving**: a return (below the maximum range) bit-identical to the beam's reading
  ``STILL_STEPS`` steps ago while the robot moved or turned since (a real return changes when the
  robot moves); held.
- **inconsistent with ego-motion**: the last scan's returns are moved into the current frame by the
  robot's own motion. Every object moves at most ``object_speed`` (m/s) in one step, so a current
  return with no old return within ``delta = object_speed dt + SLACK_M`` (plus the beam spacing at
  its range) is *unexplained*, an old return with no current one near it while the beam at its
  bearing reads beyond it has *vanished*, a beam that reads beyond both neighbours, or beyond the
  nearest returns within ``HOLE_REACH`` beams on each side when these lie on one surface, is a
  *hole* (a lost return), and a beam that reads through the old return at its bearing while a beam
  within two still sees it reads *through* (weighted ``THROUGH_WEIGHT``). Returns of beams that
  were suspect at the last step vouch for nothing. These events are accumulated per beam by a CUSUM
  (``S = max(0, S + x - CUSUM_DRIFT)``), so isolated events (object edges, robots that end) fade
  and repeated ones build up. The first scan of an episode has no history: only its holes count.
- **flicker**: a beam that read a return two steps ago, none at the last step, and the same return
  again now (within ``2 delta``: the robot and the object each moved at most ``delta``) lost a
  return for one step; nothing physical does that (an occluder reads closer, not beyond). The
  events go into a second CUSUM per beam (drift ``FLICKER_DRIFT``) whose score also reaches, at
  most ``WEAK_SPREAD_CAP``, the beams within ``FLICKER_REACH`` on each side that read no return: a
  sensor that drops returns drops them over a sector, so a beam beside a flickering one that
  reads free space may be a lost return too (a beam that reads a return is not).
- **spread along a still run**: a beam that has not changed since ``STILL_STEPS`` ago, beside a
  suspect beam that has not changed either, inherits its score (x ``SPREAD_KEEP`` per beam) when
  both read returns; into beams that read the maximum range (which free space does too) at most
  ``WEAK_SPREAD_CAP``. Broken sectors are contiguous and constant in time; free space changes
  nothing where it meets a live return.

The score of a beam is ``max(held, S / (S + 1), INSTANT_WEIGHT x, F / (F + 1))``, ``F`` the
beam's flicker CUSUM (for a beam that reads no return, also the largest within ``FLICKER_REACH``,
capped). The constants are physical (radius, speed of the scene's fastest mover) or set once by
hand on healthy and development rollouts (scene seeds 10000-10001; the flicker signal's on
10000-10003); nothing is fitted to labelled faults. What the detector cannot see: a broken beam
that reads what a healthy one would (max range in free space), and a constant reading while the
robot stands still.

The kernel (numba, one robot at a time) is split in small steps: :func:`_advance_pose`,
:func:`_sure_evidence`, :func:`_motion_events`, :func:`_flicker_events`, :func:`_spread_still_runs`.
"""

from __future__ import annotations

import numba
import numpy as np

from uncertain_crowd.validation import check_choices, check_int, check_real

#: the detector's signals (see the module docstring), each an option of :class:`FaultDetector`
SIGNALS = ("impossible", "still", "motion", "spread", "flicker")
STILL_STEPS = 3          # steps back that "still while moving" compares with
HOLD_DECAY = 0.99        # per step: held (sure) evidence halves in about 70 steps
SLACK_M = 0.05           # m added to an object's one-step motion in the consistency tests
CUSUM_DRIFT = 0.1        # per step: the CUSUM's allowance for healthy events
INSTANT_WEIGHT = 0.3     # the score an event gives the very step it happens
THROUGH_WEIGHT = 0.4     # a "through" event counts less (object edges make some)
SPREAD_KEEP = 0.98       # per beam along a still run of returns
WEAK_SPREAD_CAP = 0.45   # at most this much spreads into still beams that read the maximum range
SUSPECT = 0.5            # a beam scoring this much at the last step vouches for nothing
HOLE_REACH = 3           # beams on each side within which a hole's surface is looked for
HOLE_SLOPE_M = 0.05      # m of range difference allowed per beam across a hole
FLICKER_DRIFT = 0.05     # per step: the flicker CUSUM's allowance
FLICKER_REACH = 6        # beams on each side that a flickering beam's score reaches
MIN_MOTION = 0.03        # m or rad since STILL_STEPS ago that count as moving
_EPS_M = 1e-3
_SAME_M = 1e-5


@numba.njit(cache=True, nogil=True)
def _advance_pose(pose, v, w, dt):
    pose[0] += v * dt * np.cos(pose[2])
    pose[1] += v * dt * np.sin(pose[2])
    pose[2] += w * dt


@numba.njit(cache=True, nogil=True)
def _to_frame(r, ang, src, dst):
    # a return (range r, beam angle ang) of a scan taken at pose src, in the frame of pose dst
    x = src[0] + r * np.cos(src[2] + ang) - dst[0]
    y = src[1] + r * np.sin(src[2] + ang) - dst[1]
    c, s = np.cos(dst[2]), np.sin(dst[2])
    return c * x + s * y, -s * x + c * y


@numba.njit(cache=True, nogil=True)
def _sure_evidence(m, old, moved, max_range, radius, signals, sure, same):
    # sure[j]: impossible or still while moving; same[j]: unchanged since STILL_STEPS ago
    for j in range(m.shape[0]):
        same[j] = moved and abs(m[j] - old[j]) < _SAME_M
        sure[j] = ((signals[0] and m[j] < radius - _EPS_M)
                   or (signals[1] and same[j] and m[j] < max_range - _EPS_M))


@numba.njit(cache=True, nogil=True)
def _project_last(last, src, dst, prev, angles, max_range, delta, ox, oy, orho, oj, usable):
    # the last scan's returns in the current frame; oj: the beam at their bearing (-1: none)
    b = angles.shape[0]
    da = (angles[-1] - angles[0]) / (b - 1)
    for i in range(b):
        oj[i] = -1
        usable[i] = last[i] < max_range - _EPS_M
        if not usable[i]:
            continue
        ox[i], oy[i] = _to_frame(last[i], angles[i], src, dst)
        orho[i] = np.hypot(ox[i], oy[i])
        j = int(np.rint((np.arctan2(oy[i], ox[i]) - angles[0]) / da))
        if (1 <= j < b - 1 and orho[i] < max_range - delta - 0.1 and prev[i] < SUSPECT):
            oj[i] = j


@numba.njit(cache=True, nogil=True)
def _is_hole(m, j, max_range, delta):
    # beam j reads beyond both neighbours' returns, or beyond the nearest returns within
    # HOLE_REACH beams on each side when those two lie on one surface (ranges within
    # delta + HOLE_SLOPE_M per beam between them)
    b = m.shape[0]
    side = max(m[max(j - 1, 0)], m[min(j + 1, b - 1)])
    if side < max_range - _EPS_M:
        return m[j] > side + delta
    left, right, kl, kr = np.inf, np.inf, 0, 0
    for k in range(1, HOLE_REACH + 1):
        if j - k >= 0 and m[j - k] < max_range - _EPS_M:
            left, kl = m[j - k], k
            break
    for k in range(1, HOLE_REACH + 1):
        if j + k < b and m[j + k] < max_range - _EPS_M:
            right, kr = m[j + k], k
            break
    if not (np.isfinite(left) and np.isfinite(right)):
        return False
    return (abs(left - right) < delta + HOLE_SLOPE_M * (kl + kr)
            and m[j] > max(left, right) + delta)


@numba.njit(cache=True, nogil=True)
def _motion_events(m, angles, max_range, delta, ox, oy, orho, oj, usable, x):
    # x[j]: this step's ego-motion events (unexplained, vanished, hole, through), in [0, 1]
    b = m.shape[0]
    da = (angles[-1] - angles[0]) / (b - 1)
    seen = np.zeros(b, np.bool_)
    expected = np.full(b, np.inf)
    for j in range(b):
        x[j] = 0.0
        if m[j] >= max_range - _EPS_M:
            continue
        cx, cy = m[j] * np.cos(angles[j]), m[j] * np.sin(angles[j])
        tol2 = (delta + m[j] * da * 1.5) ** 2
        explained = False
        for i in range(b):
            if usable[i] and (cx - ox[i]) ** 2 + (cy - oy[i]) ** 2 < tol2:
                explained = True
                seen[i] = True
        if not explained:
            x[j] = 1.0
    for i in range(b):
        j = oj[i]
        if j >= 0:
            expected[j] = min(expected[j], orho[i])
            if not seen[i] and m[j] > orho[i] + delta:
                x[j] = 1.0  # vanished
    for j in range(b):
        if _is_hole(m, j, max_range, delta):
            x[j] = 1.0  # hole
        elif np.isfinite(expected[j]) and m[j] > expected[j] + delta:
            for k in (j - 2, j - 1, j + 1, j + 2):
                if 0 <= k < b and abs(m[k] - expected[j]) < delta:
                    x[j] = max(x[j], THROUGH_WEIGHT)
                    break


@numba.njit(cache=True, nogil=True)
def _flicker_events(m, last, older, max_range, tol, flicker):
    # the flicker CUSUM: a return two steps ago, none at the last step, the same return now
    for j in range(m.shape[0]):
        lost = (older[j] < max_range - _EPS_M and last[j] >= max_range - _EPS_M
                and m[j] < max_range - _EPS_M and abs(m[j] - older[j]) < tol)
        flicker[j] = max(0.0, flicker[j] + (1.0 if lost else 0.0) - FLICKER_DRIFT)


@numba.njit(cache=True, nogil=True)
def _reach_flicker(score, flicker, m, max_range):
    # a beam takes its own flicker score and, when it reads no return (which a lost one does),
    # the largest within FLICKER_REACH beams of it
    n = score.shape[0]
    for j in range(n):
        f = flicker[j]
        score[j] = max(score[j], f / (f + 1.0))
        if m[j] >= max_range - _EPS_M:
            for i in range(max(0, j - FLICKER_REACH), min(n, j + FLICKER_REACH + 1)):
                f = max(f, flicker[i])
            score[j] = max(score[j], min(f / (f + 1.0), WEAK_SPREAD_CAP))


@numba.njit(cache=True, nogil=True)
def _spread_still_runs(score, m, same, max_range):
    # both directions along runs of beams unchanged since STILL_STEPS ago
    b = m.shape[0]
    for step in (1, -1):
        start, stop = (1, b) if step == 1 else (b - 2, -1)
        for j in range(start, stop, step):
            k = j - step
            if not (same[j] and same[k]):
                continue
            if m[j] < max_range - _EPS_M and m[k] < max_range - _EPS_M:
                score[j] = max(score[j], SPREAD_KEEP * score[k])
            else:
                score[j] = max(score[j], min(SPREAD_KEEP * score[k], WEAK_SPREAD_CAP))


@numba.njit(cache=True, nogil=True)
def _update(robots, scans, velocities, history, poses, count, pose, held, cusum, flicker, prev,
            angles, max_range, radius, dt, delta, signals, out):
    b = angles.shape[0]
    slots = history.shape[1]
    sure = np.zeros(b, np.bool_)
    same = np.zeros(b, np.bool_)
    x = np.zeros(b)
    ox, oy, orho = np.zeros(b), np.zeros(b), np.zeros(b)
    oj = np.zeros(b, np.int64)
    usable = np.zeros(b, np.bool_)
    for k in range(robots.shape[0]):
        r = robots[k]
        m = scans[k]
        _advance_pose(pose[r], velocities[k, 0], velocities[k, 1], dt)
        back = (count[r] - STILL_STEPS) % slots
        moved = count[r] >= STILL_STEPS and (
            np.hypot(pose[r, 0] - poses[r, back, 0], pose[r, 1] - poses[r, back, 1]) > MIN_MOTION
            or abs(pose[r, 2] - poses[r, back, 2]) > MIN_MOTION)
        _sure_evidence(m, history[r, back], moved, max_range, radius, signals, sure, same)
        if signals[2] and count[r] >= 1:
            last = (count[r] - 1) % slots
            _project_last(history[r, last], poses[r, last], pose[r], prev[r], angles, max_range,
                          delta, ox, oy, orho, oj, usable)
            _motion_events(m, angles, max_range, delta, ox, oy, orho, oj, usable, x)
        else:  # the first scan: only the holes, which need no history
            for j in range(b):
                x[j] = 1.0 if signals[2] and _is_hole(m, j, max_range, delta) else 0.0
        if signals[4] and count[r] >= 2:
            _flicker_events(m, history[r, (count[r] - 1) % slots],
                            history[r, (count[r] - 2) % slots], max_range, 2.0 * delta,
                            flicker[r])
        for j in range(b):
            held[r, j] = max(held[r, j] * HOLD_DECAY, 1.0 if sure[j] else 0.0)
            cusum[r, j] = max(0.0, cusum[r, j] + x[j] - CUSUM_DRIFT)
            s = cusum[r, j]
            out[k, j] = max(held[r, j], s / (s + 1.0), INSTANT_WEIGHT * x[j])
        if signals[4]:
            _reach_flicker(out[k], flicker[r], m, max_range)
        if signals[3]:
            _spread_still_runs(out[k], m, same, max_range)
        slot = count[r] % slots
        history[r, slot] = m
        poses[r, slot] = pose[r]
        prev[r] = out[k]
        count[r] += 1


class FaultDetector:
    """Per-beam fault evidence for every robot of an env (see the module docstring).

    Call :meth:`reset` with the robots whose episode starts (before their first scan), then the
    detector with each step's scans and velocity observations of any subset of robots; every
    call advances those robots by one control step.

    Args:
        n_robots: robots it keeps a state for (indices ``0 .. n_robots - 1``).
        angles: the LiDAR's beam angles (rad, relative to the heading, ascending, evenly spaced).
        max_range: the LiDAR's maximum range (m); a reading at it is no return.
        robot_radius: the robot's radius (m).
        dt: the control step (s).
        object_speed: the largest speed of anything in the scene (m/s), robots included; 1.0, the
            robots' top speed.
        signals: the signals it uses, a subset of :data:`SIGNALS` (default: all).
    """

    def __init__(self, n_robots: int, angles: np.ndarray, max_range: float,
                 robot_radius: float = 0.12, dt: float = 0.1, object_speed: float = 1.0,
                 signals: tuple[str, ...] = SIGNALS):
        self.n_robots = check_int("n_robots", n_robots, 1)
        self.angles = np.ascontiguousarray(angles, dtype=np.float64)
        if self.angles.ndim != 1 or len(self.angles) < 3:
            raise ValueError(f"angles must be a 1-D array of at least 3 beam angles, got shape "
                             f"{self.angles.shape}")
        steps = np.diff(self.angles)
        if not np.allclose(steps, steps[0]) or steps[0] <= 0:
            raise ValueError("angles must be ascending and evenly spaced (a LiDAR's beam angles)")
        self.max_range = check_real("max_range", max_range, 0.0, low_open=True, unit="m")
        self.robot_radius = check_real("robot_radius", robot_radius, 0.0, unit="m")
        self.dt = check_real("dt", dt, 0.0, low_open=True, unit="s")
        self.object_speed = check_real("object_speed", object_speed, 0.0, unit="m/s")
        self.signals = tuple(check_choices("signals", signals, SIGNALS, item="signal",
                                                    context="FaultDetector"))
        self._signals = np.array([name in self.signals for name in SIGNALS])
        self.delta = self.object_speed * self.dt + SLACK_M
        n, b = self.n_robots, len(self.angles)
        self._history = np.zeros((n, STILL_STEPS + 1, b))
        self._poses = np.zeros((n, STILL_STEPS + 1, 3))
        self._count = np.zeros(n, np.int64)
        self._pose = np.zeros((n, 3))
        self._held = np.zeros((n, b))
        self._cusum = np.zeros((n, b))
        self._flicker = np.zeros((n, b))
        self._prev = np.zeros((n, b))

    @property
    def n_beams(self) -> int:
        return len(self.angles)

    def reset(self, robots: np.ndarray | None = None) -> None:
        """Start the episodes of ``robots`` (all when None): no history, no evidence."""
        sel = slice(None) if robots is None else np.asarray(robots, dtype=np.int64)
        for a in (self._history, self._poses, self._pose, self._held, self._cusum, self._flicker,
                  self._prev):
            a[sel] = 0.0
        self._count[sel] = 0

    def __call__(self, robots: np.ndarray, scans: np.ndarray, velocities: np.ndarray
                 ) -> np.ndarray:
        """The evidence ``(k, n_beams)`` in [0, 1] for robots ``robots`` (k,), given their scans
        ``(k, n_beams)`` in metres and velocity observations ``(k, 2)``."""
        robots = np.ascontiguousarray(robots, dtype=np.int64)
        scans = np.ascontiguousarray(scans, dtype=np.float64)
        velocities = np.ascontiguousarray(velocities, dtype=np.float64)
        k = len(robots)
        if scans.shape != (k, self.n_beams) or velocities.shape != (k, 2):
            raise ValueError(f"expected scans of shape ({k}, {self.n_beams}) and velocities of "
                             f"shape ({k}, 2) for {k} robots, got {scans.shape} and "
                             f"{velocities.shape}")
        if k and (robots.min() < 0 or robots.max() >= self.n_robots):
            raise ValueError(f"robot indices must be in [0, {self.n_robots - 1}], got "
                             f"{robots.tolist()}")
        out = np.zeros((k, self.n_beams))
        _update(robots, scans, velocities, self._history, self._poses, self._count, self._pose,
                self._held, self._cusum, self._flicker, self._prev, self.angles, self.max_range,
                self.robot_radius, self.dt, self.delta, self._signals, out)
        return out


__all__ = ["SIGNALS", "SUSPECT", "FaultDetector"]
