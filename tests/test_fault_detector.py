"""The per-beam fault evidence (uncertain_crowd.core.fault_detector) on scans made by hand from a
wall's geometry, and on the env under each malfunction in lockstep with a healthy copy."""

from __future__ import annotations

import numpy as np
import pytest

import uncertain_crowd
from uncertain_crowd.core.fault_detector import SIGNALS, FaultDetector
from uncertain_crowd.wrappers import SensorMalfunction

ANGLES = np.linspace(-np.pi / 2, np.pi / 2, 180)  # the default LiDAR: beam 0 on the right
MAX_RANGE = 4.0


def wall_scan(x_robot: float, wall_x: float = 3.0) -> np.ndarray:
    # a robot on the x axis heading +x towards the wall x = wall_x: beam a reads
    # (wall_x - x_robot) / cos(a) where that is inside the range, else no return (max range)
    d = wall_x - x_robot
    with np.errstate(divide="ignore"):
        r = d / np.cos(ANGLES)
    return np.where((np.cos(ANGLES) > 1e-9) & (r < MAX_RANGE), r, MAX_RANGE)


def drive_at_wall(corrupt=lambda t, scan: scan, steps: int = 25, v: float = 0.5, **kwargs):
    # the scan of step t is taken after moving v dt per step; the velocity observation is the
    # command that made the move (0 at reset)
    det = FaultDetector(1, ANGLES, MAX_RANGE, **kwargs)
    det.reset()
    out = []
    for t in range(steps):
        scan = corrupt(t, wall_scan(v * 0.1 * t))
        vel = np.array([[0.0 if t == 0 else v, 0.0]])
        out.append(det(np.array([0]), scan[None], vel)[0])
    return np.array(out)


def test_a_healthy_scan_of_a_static_wall_gives_no_evidence_while_the_robot_approaches_it():
    score = drive_at_wall()
    assert score.max() < 0.05


def test_a_reading_inside_the_robot_is_impossible_and_stays_suspect():
    def inside(t, scan):
        scan = scan.copy()
        if t == 5:
            scan[10] = 0.05  # 5 cm from the centre of a 0.12 m robot
        return scan

    score = drive_at_wall(inside)
    assert score[:5].max() < 0.05
    assert score[5, 10] == 1.0
    # held, decaying by HOLD_DECAY = 0.99 per step: 0.99 ** 19 after 19 more steps
    assert score[-1, 10] == pytest.approx(0.99 ** 19, abs=1e-9)


def test_a_stuck_return_is_flagged_once_the_robot_has_moved_and_spreads_along_its_run():
    # beams 60-79 (left of ahead, reading the wall) keep their first reading
    first = wall_scan(0.0)

    def stuck(t, scan):
        scan = scan.copy()
        scan[60:80] = first[60:80]
        return scan

    score = drive_at_wall(stuck)
    # STILL_STEPS = 3: from step 3 on (moved 0.15 m since step 0) the stuck returns are still
    assert score[:3, 60:80].max() < 0.5
    assert score[3:, 60:80].min() > 0.95
    healthy = np.r_[0:55, 85:180]
    assert score[:, healthy].max() < 0.3


def test_a_robot_that_stands_still_gives_no_still_evidence():
    det = FaultDetector(1, ANGLES, MAX_RANGE)
    scan = wall_scan(0.0)
    out = [det(np.array([0]), scan[None], np.zeros((1, 2)))[0] for _ in range(20)]
    assert np.max(out) == 0.0


def test_a_noisy_sector_builds_up_evidence_by_the_cusum():
    rng = np.random.default_rng(0)

    def noisy(t, scan):
        scan = scan.copy()
        scan[70:110] = np.clip(scan[70:110] + rng.normal(0.0, 0.5, 40), 0.0, MAX_RANGE)
        return scan

    score = drive_at_wall(noisy)
    assert score[10:, 70:110].mean() > 0.7
    assert score[:, np.r_[0:60, 120:180]].max() < 0.3


def test_lost_returns_between_returns_of_one_surface_are_holes():
    from uncertain_crowd.core.fault_detector import HOLE_REACH, _is_hole

    wall = wall_scan(0.0)  # beams 50-129 read the wall at 3 .. 4 m
    delta = 0.15
    # one lost return: beyond both neighbours
    m = wall.copy()
    m[90] = MAX_RANGE
    assert _is_hole(m, 90, MAX_RANGE, delta)
    # HOLE_REACH = 3 lost returns in a row: the nearest wall returns on each side are one surface
    m = wall.copy()
    m[90:90 + HOLE_REACH] = MAX_RANGE
    assert all(_is_hole(m, j, MAX_RANGE, delta) for j in range(90, 90 + HOLE_REACH))
    # 2 HOLE_REACH + 1 lost in a row: the middle beam has no return within reach
    m = wall.copy()
    m[90:91 + 2 * HOLE_REACH] = MAX_RANGE
    assert not _is_hole(m, 90 + HOLE_REACH, MAX_RANGE, delta)
    # a gap between two objects at different ranges is free space, not a hole
    m = np.full(180, MAX_RANGE)
    m[80:88], m[90:98] = 1.0, 2.5
    assert not _is_hole(m, 88, MAX_RANGE, delta) and not _is_hole(m, 89, MAX_RANGE, delta)
    # healthy beams never are
    assert not any(_is_hole(wall, j, MAX_RANGE, delta) for j in range(180))


def test_dropped_returns_build_up_evidence():
    rng = np.random.default_rng(1)

    def dropout(t, scan):
        scan = scan.copy()
        lost = rng.random(40) < 0.5
        scan[70:110][lost] = MAX_RANGE
        return scan

    score = drive_at_wall(dropout)
    # the lost returns between returns of the wall are holes (without the reach of
    # HOLE_REACH beams, only those beside two returns were: a mean of 0.54 here)
    assert score[10:, 70:110].mean() > 0.75
    assert score[:, np.r_[0:60, 120:180]].max() < 0.3


def test_a_return_lost_for_one_step_flickers_and_its_score_reaches_the_beams_around_it():
    from uncertain_crowd.core.fault_detector import FLICKER_DRIFT, FLICKER_REACH, WEAK_SPREAD_CAP

    def lose(t, scan):
        scan = scan.copy()
        if t in (4, 6):  # beam 90 (straight ahead, 3 m .. 2.7 m of wall) loses its return
            scan[90] = MAX_RANGE
        return scan

    score = drive_at_wall(lose, steps=9, signals=("flicker",))
    # steps 5 and 7 see the return back (within 2 delta of the one before the loss): one event
    # each; the CUSUM S = max(0, S + event - FLICKER_DRIFT) scores S / (S + 1)
    assert score[:5].max() == 0.0
    s5 = 1.0 - FLICKER_DRIFT
    assert score[5, 90] == pytest.approx(s5 / (s5 + 1.0))
    s7 = s5 - FLICKER_DRIFT + 1.0 - FLICKER_DRIFT
    assert score[7, 90] == pytest.approx(s7 / (s7 + 1.0))
    # the beams around it read the wall (returns): a return is no lost one, they score nothing
    assert np.count_nonzero(score[7]) == 1

    def lose_sector(t, scan):  # the same, with beams 80-100 reading no return from step 6 on
        scan = lose(t, scan)
        if t >= 6:
            scan[80:101] = np.where(np.arange(80, 101) == 90, scan[90], MAX_RANGE)
        return scan

    sector = drive_at_wall(lose_sector, steps=8, signals=("flicker",))
    # the flickering beam's score, at most WEAK_SPREAD_CAP in the beams without a return within
    # FLICKER_REACH of it (below the SUSPECT level: a guess is no evidence for the threshold)
    reach = np.r_[90 - FLICKER_REACH:90, 91:91 + FLICKER_REACH]
    assert sector[7, 90] > WEAK_SPREAD_CAP
    assert np.all(sector[7, reach] == WEAK_SPREAD_CAP)
    assert sector[7, [90 - FLICKER_REACH - 1, 91 + FLICKER_REACH]].max() == 0.0
    # a return that comes back more than 2 delta = 0.3 m from the one before the loss (another
    # object) is no flicker: here the return of step 5 is 0.5 m nearer than the wall
    def other(t, scan):
        scan = lose(t, scan)
        if t == 5:
            scan[90] -= 0.5
        return scan

    assert drive_at_wall(other, steps=9, signals=("flicker",)).max() == 0.0


def test_each_signal_is_an_option():
    def fill(t, scan):
        scan = scan.copy()
        scan[60:80] = 0.1 if t % 2 else 0.4  # inside the robot every other step
        return scan

    impossible = drive_at_wall(fill, signals=("impossible",))
    assert impossible[1, 60:80].min() == 1.0 and impossible[0].max() == 0.0
    motion = drive_at_wall(fill, signals=("motion",))
    assert motion[5:, 60:80].mean() > 0.5
    with pytest.raises(ValueError, match=r"unknown signal\(s\) \['sonar'\]; valid signals: "
                                         r"\['impossible', 'still', 'motion', 'spread', "
                                         r"'flicker'\]"):
        FaultDetector(1, ANGLES, MAX_RANGE, signals=("sonar",))
    assert SIGNALS == ("impossible", "still", "motion", "spread", "flicker")


def test_bad_input_is_named():
    det = FaultDetector(2, ANGLES, MAX_RANGE)
    with pytest.raises(ValueError, match=r"scans of shape \(1, 180\)"):
        det(np.array([0]), np.ones((1, 90)), np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"robot indices must be in \[0, 1\], got \[2\]"):
        det(np.array([2]), np.ones((1, 180)), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="evenly spaced"):
        FaultDetector(1, ANGLES[::-1], MAX_RANGE)
    with pytest.raises(ValueError, match="max_range"):
        FaultDetector(1, ANGLES, -1.0)


def lockstep(kind: str, fill: float, seed: int = 123, steps: int = 60):
    """Scores of a healthy and a faulty copy of sensor_malfunction (FOV 90) driven by the same
    scan-ignoring commands, and the blind beams."""
    envs = [uncertain_crowd.parallel_env(scenario="sensor_malfunction", n_robots=8)
            for _ in range(2)]
    bad = SensorMalfunction(envs[1], 90.0, fill_value=fill, kind=kind)
    lidar = envs[0].unwrapped.lidar
    b = lidar.n_beams
    dets = [FaultDetector(8, lidar.angles, lidar.max_range) for _ in range(2)]
    obs = [envs[0].reset(seed=seed)[0], bad.reset(seed=seed)[0]]
    index = {a: i for i, a in enumerate(envs[0].possible_agents)}
    scores: list[list[np.ndarray]] = [[], []]
    for _ in range(steps):
        names = list(obs[0])
        if not names:
            break
        idx = np.array([index[a] for a in names])
        for c in range(2):
            flat = np.stack([obs[c][a] for a in names])
            scores[c].append(dets[c](idx, flat[:, :b], flat[:, b + 2:b + 4]))
        goal = np.stack([obs[0][a][b:b + 2] for a in names])
        act = {a: np.array([0.6 * max(np.cos(g[1]), 0.0), np.clip(1.5 * g[1], -1, 1)],
                           np.float32) for a, g in zip(names, goal)}
        obs = [envs[0].step(act)[0], bad.step(act)[0]]
    return [np.concatenate(s) for s in scores], ~bad.inside


@pytest.mark.parametrize("kind, fill", [("fill", 0.1), ("fill", 0.4), ("noise", 0.1)])
def test_the_blind_sector_of_a_malfunctioning_lidar_is_flagged_and_the_healthy_copy_is_not(
        kind, fill):
    (healthy, faulty), blind = lockstep(kind, fill)
    late = slice(8 * 10, None)  # after about 10 steps of the 8 robots
    assert faulty[late][:, blind].mean() > 0.6
    assert (healthy > 0.5).mean() < 0.02
    assert (faulty[:, ~blind] > 0.5).mean() < 0.05
