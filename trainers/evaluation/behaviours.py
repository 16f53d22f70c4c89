"""The resilient behaviours of the paper's section V-B measured on evaluations: the scenes and
the uncertainty modes, the metrics of each scene computed from the evaluations' poses, and the
paper's claims on them. ``reproduce`` (one run per policy) and ``study`` (over training seeds)
both read them from here."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, cast

import numpy as np

if TYPE_CHECKING:
    from trainers.evaluation.evaluate import Evaluation

MODES = ("over_confident", "balanced", "over_conservative")
MODE_COLOURS = {"over_confident": "tab:green", "balanced": "gold", "over_conservative": "tab:red"}
BEHAVIOURS = ("encounter", "narrow_corridor", "uncertain_corridor")


def layout_of(scenario: str, env_options: dict[str, Any], seed: int) -> Any:
    """The layout the env builds for ``scenario`` at ``seed``."""
    from trainers.common.env_spec import EnvSpec, make_env

    env = make_env(EnvSpec(scenario, n_robots=1, env_options=dict(env_options)))
    env.reset(seed=seed)
    layout = env.unwrapped.layout
    env.close()
    return layout


def robot_radius() -> float:
    """The env's default robot radius (m), which the behaviour metrics' clearances subtract."""
    import inspect

    from uncertain_crowd.env import UncertainCrowdEnv

    return float(inspect.signature(UncertainCrowdEnv).parameters["robot_radius"].default)


def _point_polygon_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Distance from each point (K, 2) to a convex polygon's boundary (0 inside)."""
    a, b = vertices, np.roll(vertices, -1, axis=0)
    ab = b - a
    t = np.clip(((points[:, None] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    d = np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=-1).min(1)
    cross = ab[:, 0] * (points[:, None, 1] - a[:, 1]) - ab[:, 1] * (points[:, None, 0] - a[:, 0])
    inside = (cross >= 0).all(1)
    return np.where(inside, 0.0, d)


def _obstacle_distance(points: np.ndarray, obstacle: Any) -> np.ndarray:
    if hasattr(obstacle, "vertices"):
        return _point_polygon_distance(points, np.asarray(obstacle.vertices, np.float64))
    c = np.asarray(obstacle.center, np.float64)
    return np.maximum(np.linalg.norm(points - c, axis=1) - obstacle.radius, 0.0)


def path_of(repeat: Any, i: int = 0) -> np.ndarray:
    """The positions ``(T, 2)`` of robot ``i`` while it is in its episode (its first pose when
    it never was)."""
    return repeat.poses[repeat.active[:, i], i, :2] if repeat.active[:, i].any() \
        else repeat.poses[:1, i, :2]


def encounter_metrics(ev: Evaluation) -> dict[str, Any]:
    """Minimum centre distance robot 0 - dynamic obstacle 0 per repeat (while the robot is in
    its episode), collision rate, time to goal."""
    dists = []
    for r in ev.repeats:
        act = r.active[:, 0].copy()
        act[0] = True  # the pose after the reset
        d = np.linalg.norm(r.poses[act, 0, :2] - r.dynamic_positions[act, 0], axis=1)
        dists.append(float(d.min()))
    return {"min_distance_m": float(np.mean(dists)), "min_distance_per_repeat": dists,
            **evaluation_rates(ev)}


def narrow_corridor_metrics(ev: Evaluation) -> dict[str, Any]:
    """Rates, time to goal, and the share of repeats in which the robot entered (x > 0)."""
    entered = [bool((path_of(r)[:, 0] > 0.0).any()) for r in ev.repeats]
    return {"entered_rate": float(np.mean(entered)), **evaluation_rates(ev)}


def uncertain_corridor_metrics(ev: Evaluation, layout: Any, radius: float) -> dict[str, Any]:
    """Mean x inside the corridor's length (> 0: away from the noisy row), minimum clearance
    from the noisy and from the plain pillars (means over repeats)."""
    noisy = [o for o in layout.obstacles if o.noise_std > 0]
    plain = [o for o in layout.obstacles if o.noise_std == 0]
    verts = np.concatenate([np.asarray(o.vertices) for o in layout.obstacles])
    y_lo, y_hi = verts[:, 1].min(), verts[:, 1].max()
    noisy_sign = float(np.sign(np.mean([np.asarray(o.vertices)[:, 0].mean() for o in noisy])))
    xs, d_noisy, d_plain = [], [], []
    for r in ev.repeats:
        p = path_of(r)
        inside = (p[:, 1] >= y_lo) & (p[:, 1] <= y_hi)
        xs.append(float(-noisy_sign * p[inside, 0].mean()) if inside.any() else math.nan)
        d_noisy.append(float(min(_obstacle_distance(p, o).min() for o in noisy)) - radius)
        d_plain.append(float(min(_obstacle_distance(p, o).min() for o in plain)) - radius)
    return {"signed_mean_x_m": _nanmean(xs), "route": _route(_nanmean(xs)),
            "clearance_noisy_m": float(np.mean(d_noisy)),
            "clearance_plain_m": float(np.mean(d_plain)), **evaluation_rates(ev)}


def behaviour_metrics(scenario: str, ev: Evaluation, layout: Any) -> dict[str, Any]:
    """The metrics of a behaviour scene's evaluation (``layout``: the scene's, from
    :func:`layout_of`): :func:`encounter_metrics`, :func:`narrow_corridor_metrics` or
    :func:`uncertain_corridor_metrics`."""
    if scenario == "encounter":
        return encounter_metrics(ev)
    if scenario == "narrow_corridor":
        return narrow_corridor_metrics(ev)
    if scenario == "uncertain_corridor":
        return uncertain_corridor_metrics(ev, layout, robot_radius())
    raise ValueError(f"scenario {scenario!r} is not a behaviour scene: choose one of "
                     f"{list(BEHAVIOURS)}")


# the paper's behaviour claims (V-B) on a scene's metrics, one run's or seed means; the reports
# (trainers.reproduce.report, trainers.study.report) say each verdict in their own words
def encounter_holds(conservative_m: float, balanced_m: float, confident_collision: float) -> bool:
    """The over-conservative mode keeps more distance than the balanced one, and the
    over-confident one is hit."""
    return conservative_m > balanced_m and confident_collision > 0


def narrow_corridor_holds(confident_s: float | None, balanced_s: float | None,
                          balanced_success: float, conservative_entered: float) -> bool | None:
    """The balanced mode arrives (else the claim fails), the over-confident one sooner (None:
    not measured, a time to goal missing) and the over-conservative one mostly stays out."""
    if not balanced_success > 0:
        return False
    if not all(t is not None and math.isfinite(t) for t in (confident_s, balanced_s)):
        return None
    return cast(float, confident_s) < cast(float, balanced_s) and conservative_entered < 0.5


def uncertain_corridor_holds(balanced_noisy_m: float, confident_noisy_m: float) -> bool:
    """The balanced mode keeps more clearance from the noisy pillars than the over-confident
    one."""
    return balanced_noisy_m > confident_noisy_m


def _nanmean(values: list[float]) -> float:
    a = np.asarray(values, np.float64)
    return float(np.nanmean(a)) if np.isfinite(a).any() else math.nan


def _route(signed_x: float) -> str:
    if not math.isfinite(signed_x):
        return "did not reach the corridor"
    return "plain side" if signed_x > 0 else "noisy side"


def evaluation_rates(ev: Evaluation) -> dict[str, Any]:
    """Success, collision and stuck rates, mean time to goal and robot-episodes of ``ev``."""
    s = ev.summary
    return {"success": s["rates"]["success"]["rate"], "collision": s["rates"]["collision"]["rate"],
            "stuck": s["rates"]["stuck"]["rate"], "time_to_goal_s": s["time_to_goal_s"]["mean_s"],
            "robot_episodes": s["robot_episodes"]}


__all__ = ["BEHAVIOURS", "MODES", "MODE_COLOURS", "behaviour_metrics", "encounter_holds",
           "encounter_metrics", "evaluation_rates", "layout_of", "narrow_corridor_holds",
           "narrow_corridor_metrics", "path_of", "robot_radius", "uncertain_corridor_holds",
           "uncertain_corridor_metrics"]
