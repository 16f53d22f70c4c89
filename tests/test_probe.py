"""The uncertainty-sensitivity probe (trainers/evaluation/probe.py): the clearance along the
commanded arc against worked examples, c = 0 / 1 / 2 against the three evaluation modes, the
binning, the in-training version, the errors, and an end-to-end run on a tiny policy file."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from policies.actors import GaussianActor, UncertaintyAwareActor
from policies.learned import LearnedPolicy, save_policy
from policies.predictor import UncertaintyPredictor
from trainers.common.env_spec import EnvSpec
from trainers.evaluation.probe import (
    ProbeArgs,
    actions_at,
    arc_clearance,
    arc_positions,
    bins,
    check_cs,
    collect_states,
    near_summary,
    nearest_uncertainty,
    probe,
    responses,
    sensitivity,
)
from uncertain_crowd.core.lidar import LidarConfig

N_BEAMS = 24
RADIUS = 0.12
# three beams over 180 deg: -90 deg (right), 0 (straight ahead), +90 deg (left)
ANGLES3 = LidarConfig(n_beams=3, fov_deg=180.0).angles
ENV_OPTIONS = {"n_beams": "24", "radius": "1.2"}   # strings, as the command line gives them


def clearance(ranges, v, w, **kw) -> float:
    """The clearance of one state, seen by the three beams of ANGLES3 (computed in float32:
    compare to 1e-6 m)."""
    return float(arc_clearance(np.array([ranges]), np.array([v]), np.array([w]), ANGLES3,
                               4.0, RADIUS, **kw)[0])


def approx(x: float) -> object:
    return pytest.approx(x, abs=1e-6)


# ---------------------------------------------------------------------------- worked examples
def test_arc_positions_follow_the_env_step():
    # v = 1, w = 1, dt = 0.1: step 1 goes 0.1 along heading 0 -> (0.1, 0); the heading turns to
    # 0.1 rad; step 2 goes 0.1 along it -> (0.1 + 0.1 cos 0.1, 0.1 sin 0.1) = (0.19950, 0.00998)
    p = arc_positions(np.array([1.0]), np.array([1.0]), horizon_s=0.2, dt=0.1)[0]
    np.testing.assert_allclose(p, [[0.1, 0.0], [0.1 + 0.1 * math.cos(0.1), 0.1 * math.sin(0.1)]])
    assert arc_positions(np.zeros(2), np.zeros(2)).shape == (2, 10, 2)   # 1 s in 10 steps


def test_clearance_return_straight_ahead():
    # one return 1.0 m straight ahead (the side beams read max_range: no return); v = 0.5,
    # w = 0: after 1 s the robot is at (0.5, 0), 0.5 m from the return: 1.0 - 0.5 - 0.12 = 0.38
    assert clearance([4.0, 1.0, 4.0], 0.5, 0.0) == approx(0.38)
    # standing still: 1.0 - 0.12 = 0.88
    assert clearance([4.0, 1.0, 4.0], 0.0, 0.0) == approx(0.88)


def test_clearance_return_at_the_side():
    # one return 0.5 m to the left (beam +90 deg: the point (0, 0.5)); v = 0.5, w = 0: the poses
    # are (0.05 k, 0), k = 1..10, the nearest the first: sqrt(0.05^2 + 0.5^2) = sqrt(0.2525)
    # = 0.50249, clearance 0.50249 - 0.12 = 0.38249 (moving away does not raise it)
    assert clearance([4.0, 4.0, 0.5], 0.5, 0.0) == approx(math.sqrt(0.2525) - 0.12)
    # the nearest of two returns counts: 0.3 m to the right -> sqrt(0.05^2 + 0.3^2) - 0.12
    assert clearance([0.3, 4.0, 0.5], 0.5, 0.0) == approx(math.sqrt(0.0925) - 0.12)


def test_clearance_turning_arc():
    # v = 0.5, w = 1 and the return 1.0 m ahead. Step j goes 0.05 along heading 0.1 j, so after
    # 10 steps x = 0.05 sum_j cos(0.1 j) = 0.05 * 8.63755 = 0.43188 and
    # y = 0.05 sum_j sin(0.1 j) = 0.05 * 4.17241 = 0.20862; the distance to (1, 0) falls at every
    # step and ends at sqrt(0.56812^2 + 0.20862^2) = sqrt(0.32276 + 0.04352) = 0.60521:
    # clearance 0.60521 - 0.12 = 0.48521, more than the 0.38 of driving straight at it
    j = np.arange(10)
    x, y = 0.05 * np.cos(0.1 * j).sum(), 0.05 * np.sin(0.1 * j).sum()
    assert (x, y) == pytest.approx((0.43188, 0.20862), abs=1e-5)
    assert clearance([4.0, 1.0, 4.0], 0.5, 1.0) == pytest.approx(0.48521, abs=1e-5)
    assert clearance([4.0, 1.0, 4.0], 0.5, 1.0) == approx(math.hypot(1 - x, y) - 0.12)
    # turning the other way is the mirror image
    assert clearance([4.0, 1.0, 4.0], 0.5, -1.0) == pytest.approx(0.48521, abs=1e-5)


def test_clearance_without_returns_and_into_an_obstacle():
    assert clearance([4.0, 4.0, 4.0], 1.0, 0.0) == math.inf      # every beam at max range
    # 0.3 m ahead at 1 m/s: the arc passes through the return (distance 0 at x = 0.3):
    # clearance 0 - 0.12 = -0.12
    assert clearance([4.0, 0.3, 4.0], 1.0, 0.0) == approx(-0.12)


def test_clearance_vectorised_equals_a_loop():
    rng = np.random.default_rng(0)
    angles = LidarConfig(n_beams=N_BEAMS).angles
    ranges = rng.uniform(0.2, 4.0, (50, N_BEAMS))
    ranges[rng.random(ranges.shape) < 0.3] = 4.0
    v, w = rng.uniform(0, 1, 50), rng.uniform(-1, 1, 50)
    fast = arc_clearance(ranges, v, w, angles, 4.0, RADIUS, chunk=7)
    for s in range(50):
        pos, th, best = np.zeros(2), 0.0, math.inf
        for _ in range(10):
            pos = pos + 0.1 * v[s] * np.array([math.cos(th), math.sin(th)])
            th += 0.1 * w[s]
            for r, a in zip(ranges[s], angles):
                if r < 4.0:
                    best = min(best, math.hypot(pos[0] - r * math.cos(a), pos[1] - r * math.sin(a)))
        assert fast[s] == approx(best - RADIUS)


# ---------------------------------------------------------------------------- tiny networks
def tiny_predictor() -> UncertaintyPredictor:
    p = UncertaintyPredictor(n_beams=N_BEAMS, hidden_size=8)
    g = torch.Generator().manual_seed(0)
    with torch.no_grad():  # redraw the weights from a seeded generator (no global RNG)
        for param in p.parameters():
            param.uniform_(-0.3, 0.3, generator=g)
    p.set_calibration(0.02, 0.5)
    return p.eval()


def tiny_actor(predictor: UncertaintyPredictor) -> UncertaintyAwareActor:
    return UncertaintyAwareActor.from_predictor(
        predictor, conv_channels=4, fc_sizes=(16, 8),
        generator=torch.Generator().manual_seed(1)).eval()


def random_states(n: int, seed: int = 0) -> torch.Tensor:
    """Actor inputs [scan | goal | velocity | predicted scan | sigma] with a spread of sigma
    around the calibration (0.02, 0.5), so that doubling it moves the channel."""
    g = torch.Generator().manual_seed(seed)
    b = N_BEAMS
    scan = 0.2 + 3.8 * torch.rand(n, b, generator=g)
    extras = torch.rand(n, 4, generator=g)
    pred = (scan + 0.1 * torch.randn(n, b, generator=g)).clamp(0, 4)
    sigma = 0.4 * torch.rand(n, b, generator=g)
    return torch.cat([scan, extras, pred, sigma], dim=1)


@pytest.fixture(scope="module")
def tiny() -> tuple[UncertaintyPredictor, UncertaintyAwareActor]:
    p = tiny_predictor()
    return p, tiny_actor(p)


@pytest.fixture(scope="module")
def policy_file(tmp_path_factory, tiny) -> Path:
    predictor, actor = tiny
    return save_policy(tmp_path_factory.mktemp("policy") / "policy.pt", actor, predictor)


# ---------------------------------------------------------------------------- scaling
def test_c_0_1_2_give_the_three_modes_actions(tiny):
    _, actor = tiny
    x = random_states(200)
    for c, mode in ((0.0, "over_confident"), (1.0, "balanced"), (2.0, "over_conservative")):
        actor.mode = mode
        expected = actor.act(x, deterministic=True)
        actor.mode = "over_conservative"   # the probe sets the balanced mode itself ...
        assert torch.equal(actions_at(actor, x, c), expected), (c, mode)
        assert actor.mode == "over_conservative"   # ... and restores the actor's
    actor.mode = "balanced"
    # not vacuous: the uncertainty input does move the action
    assert not torch.equal(actions_at(actor, x, 0.0), actions_at(actor, x, 2.0))


def test_bins_by_nearest_reading_and_uncertainty_terciles():
    nearest = np.array([0.2, 0.5, 0.99, 1.0, 1.5, 2.0, 3.9, 0.0, 4.0])
    uncertainty = np.arange(9.0)   # terciles at 8/3 = 2.67 and 16/3 = 5.33
    got = {(g, label): np.flatnonzero(m).tolist() for g, label, m in bins(nearest, uncertainty)}
    assert got[("all", "all")] == list(range(9))
    assert got[("nearest reading", "[0, 0.5) m")] == [0, 7]
    assert got[("nearest reading", "[0.5, 1) m")] == [1, 2]
    assert got[("nearest reading", "[1, 2) m")] == [3, 4]
    assert got[("nearest reading", "[2, inf) m")] == [5, 6, 8]
    assert got[("uncertainty at nearest", "low [0.000, 2.667)")] == [0, 1, 2]
    assert got[("uncertainty at nearest", "middle [2.667, 5.333)")] == [3, 4, 5]
    assert got[("uncertainty at nearest", "high [5.333, 8.000]")] == [6, 7, 8]


def test_nearest_uncertainty_reads_the_beam_of_the_nearest_reading(tiny):
    _, actor = tiny
    x = random_states(2).numpy()
    b = N_BEAMS
    x[:, :b] = 3.0
    x[0, 5], x[1, 17] = 0.4, 0.9                    # the nearest readings
    x[0, 2 * b + 4 + 5] = 0.26                      # (0.26 - 0.02) / (0.5 - 0.02) = 0.5
    x[1, 2 * b + 4 + 17] = 0.9                      # above sigma_hi: clipped to 1
    np.testing.assert_allclose(nearest_uncertainty(actor, x), [0.5, 1.0], rtol=1e-6)


def test_sensitivity_matches_the_probe_measure(tiny):
    _, actor = tiny
    x = random_states(300, seed=3)
    x[:100, :N_BEAMS] = x[:100, :N_BEAMS].clamp(max=0.8)   # a third with readings under 1 m
    angles = LidarConfig(n_beams=N_BEAMS).angles
    s = sensitivity(actor, x, angles, RADIUS, cs=(0.0, 1.0, 2.0))
    resp = responses(actor, x.numpy(), (0.0, 1.0, 2.0), angles, RADIUS)
    ref = near_summary(resp, x[:, :N_BEAMS].min(1).values.numpy() < 1.0)
    assert s["near_fraction"] == pytest.approx(ref["near_states"] / 300)
    assert s["speed_change"] == pytest.approx(ref["speed_change"])
    assert s["clearance_change"] == pytest.approx(ref["clearance_change"])
    assert s["mean_v_c1"] == pytest.approx(float(resp[1.0]["v"].mean()))
    assert set(s) == {"near_fraction", "speed_change", "clearance_change", "mean_v_c0",
                      "mean_v_c1", "mean_v_c2"}


# ---------------------------------------------------------------------------- errors
@pytest.mark.parametrize("cs, match", [
    ((0.0, -1.0, 2.0), "finite number >= 0"),
    ((0.0, math.nan, 2.0), "finite number >= 0"),
    ((0.0, 1.0), r"must include \[0.0, 2.0\]"),
    (("a", 2.0), "sequence of numbers"),
])
def test_bad_c_is_an_error_naming_it(cs, match):
    with pytest.raises(ValueError, match=match):
        check_cs(cs)


def test_baseline_policy_is_an_error_naming_its_kind(tmp_path, tiny):
    _, actor = tiny
    baseline = GaussianActor(n_beams=N_BEAMS, conv_channels=4, fc_sizes=(16, 8),
                             generator=torch.Generator().manual_seed(0))
    path = save_policy(tmp_path / "policy.pt", baseline)
    with pytest.raises(ValueError, match="'baseline' policy, which has no uncertainty input"):
        probe(ProbeArgs(policy=tmp_path, out=tmp_path / "out"))
    with pytest.raises(ValueError, match="'baseline'"):
        sensitivity(baseline, torch.zeros(3, baseline.obs_dim), np.zeros(N_BEAMS), RADIUS)
    assert path.is_file() and not (tmp_path / "out").exists()


def test_missing_policy_file_and_bad_args(tmp_path, policy_file):
    with pytest.raises(ValueError, match="is not a file"):
        probe(ProbeArgs(policy=tmp_path / "missing.pt"))
    with pytest.raises(ValueError, match="no policy file at"):
        probe(ProbeArgs(policy=tmp_path))              # a folder without policy.pt
    with pytest.raises(ValueError, match=r"cs must include"):
        probe(ProbeArgs(policy=policy_file, cs=(0.0, 1.0)))
    with pytest.raises(ValueError, match="max_states must be an integer >= 1, got 0"):
        probe(ProbeArgs(policy=policy_file, max_states=0))
    with pytest.raises(ValueError, match="trained for .* 24 beams"):   # env of 180 beams
        probe(ProbeArgs(policy=policy_file, env=EnvSpec("circle", n_robots=2, max_cycles=3)))


# ---------------------------------------------------------------------------- end to end
def test_collect_states_acts_as_the_learned_policy(tiny):
    import uncertain_crowd
    from trainers.evaluation.episodes import run_episode

    predictor, actor = tiny
    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=3, max_cycles=15,
                                       n_beams=N_BEAMS, radius=1.2)
    states = collect_states(env, actor, predictor, [7])
    after_probe = env.unwrapped.world.robots.positions.copy()
    result = run_episode(env, LearnedPolicy(actor, predictor), 7)
    np.testing.assert_array_equal(env.unwrapped.world.robots.positions, after_probe)
    assert len(states) == sum(r.steps for r in result.robots)   # every live robot, every step
    assert states.shape[1] == actor.obs_dim
    env.close()


def test_probe_end_to_end_writes_its_three_files(tmp_path, policy_file):
    args = ProbeArgs(policy=policy_file.parent, episodes=2, seed=5, max_states=40,
                     env=EnvSpec("circle", n_robots=3, max_cycles=25, env_options=ENV_OPTIONS),
                     out=tmp_path / "probe", device="cpu")
    result = probe(args)
    assert result.n_states == 40
    assert [p.name for p in (result.json_path, result.table_path, result.figure_path)] == \
        ["probe.json", "table.md", "probe.png"]
    assert all(p.is_file() and p.stat().st_size > 0
               for p in (result.json_path, result.table_path, result.figure_path))
    report = json.loads(result.json_path.read_text())
    assert report["states"] == 40 and report["seeds"] == [5, 6]
    assert report["cs"] == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert len(report["rows"]) == (1 + 4 + 3) * 5                 # bins x c
    all_rows = [r for r in report["rows"] if r["group"] == "all"]
    assert [r["states"] for r in all_rows] == [40] * 5
    s = report["summary"]
    assert set(s) >= {"speed_change", "clearance_change", "cautious", "near_states"}
    assert s["cautious"] == ((s["speed_change"] or 0) <= -0.1
                             or (s["clearance_change"] or 0) >= 0.1)
    table = result.table_path.read_text()
    assert "| group | bin | states | c |" in table and "nearest reading" in table
    # the same seeds give the same numbers
    again = probe(ProbeArgs(**{**vars(args), "out": tmp_path / "again"}))
    assert again.rows == result.rows


def test_probe_args_parse_as_a_cli():
    import tyro

    args = tyro.cli(ProbeArgs, args=["--policy", "runs/x", "--cs", "0", "1", "2",
                                     "--max-states", "100"])
    assert args.policy == Path("runs/x") and args.cs == (0.0, 1.0, 2.0)
    assert args.max_states == 100
