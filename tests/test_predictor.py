"""The uncertainty predictor (paper eqs. 4-5), its checkpoints, its runner, the observation
wrapper, and the evaluation statistics."""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np
import pytest
import torch
from pettingzoo.test import api_test, parallel_api_test
from pettingzoo.utils.conversions import parallel_to_aec

import uncertain_crowd
from policies.predictor import PredictorRunner, UncertaintyPredictor, heteroscedastic_loss
from policies.uncertainty_observation import UncertaintyObservation
from trainers.predictor.evaluate import average_ranks, reliability, spearman, summary_metrics

torch.set_num_threads(1)


def small_model(n_beams: int = 12, hidden: int = 16, max_range: float = 4.0,
                seed: int = 0, T: int = 3) -> UncertaintyPredictor:
    """A random predictor; its mean head is random too (a fresh one starts at zero: no change
    from the current scan), so that the prediction depends on the hidden state."""
    torch.manual_seed(seed)
    model = UncertaintyPredictor(n_beams=n_beams, hidden_size=hidden, max_range=max_range,
                                 window_length=T)
    torch.nn.init.normal_(model.mean_head.weight, std=0.5)
    torch.nn.init.normal_(model.mean_head.bias, std=0.5)
    return model.eval()


# ---------------------------------------------------------------------------------------- loss
def test_loss_is_eq5_by_hand():
    pred = torch.tensor([[0.5, 0.2], [0.9, 0.4]])
    target = torch.tensor([[0.7, 0.2], [0.6, 1.0]])
    s = torch.tensor([[0.0, -2.0], [1.0, -0.5]])
    # (o - o_hat)^2 / (2 sigma^2) + log(sigma^2) / 2, per beam, then the mean of the four
    terms = [
        0.2**2 / (2 * math.exp(0.0)) + 0.0 / 2,
        0.0 / (2 * math.exp(-2.0)) + -2.0 / 2,
        0.3**2 / (2 * math.exp(1.0)) + 1.0 / 2,
        0.6**2 / (2 * math.exp(-0.5)) + -0.5 / 2,
    ]
    expected = sum(terms) / 4
    assert float(heteroscedastic_loss(pred, target, s)) == pytest.approx(expected, rel=1e-6)
    with pytest.raises(ValueError, match="share a shape"):
        heteroscedastic_loss(pred, target, s[:, :1])


def test_loss_is_minimised_at_the_true_variance():
    # For errors of variance v, the expected loss in s is minimal at s = log v.
    err = torch.tensor(np.random.default_rng(0).normal(0, 0.3, 20000), dtype=torch.float32)
    grid = torch.linspace(-5, 0, 501)
    losses = [float(heteroscedastic_loss(torch.zeros_like(err), err, torch.full_like(err, g)))
              for g in grid]
    best = float(grid[int(np.argmin(losses))])
    assert best == pytest.approx(math.log(float(err.square().mean())), abs=0.02)


# ----------------------------------------------------------------------------------- inference
def test_window_and_step_mode_agree():
    model = small_model(n_beams=12, hidden=32)
    g = torch.Generator().manual_seed(1)
    scans = torch.rand(3, 7, 12, generator=g) * 4.0
    vels = torch.rand(3, 7, 2, generator=g) * 2 - 1
    h0 = torch.randn(2, 3, 32, generator=g) * 0.5
    for start in (None, h0):
        with torch.no_grad():
            pred_w, s_w, h_w = model(scans, vels, start)
            h = start
            for t in range(7):
                pred, s, h = model.step(scans[:, t], vels[:, t], h)
                assert torch.allclose(pred, pred_w[:, t], atol=1e-5, rtol=0)
                assert torch.allclose(s, s_w[:, t], atol=1e-5, rtol=0)
        assert torch.allclose(h, h_w, atol=1e-5, rtol=0)


def test_outputs_stay_in_their_ranges():
    model = small_model()
    with torch.no_grad():
        for p in model.parameters():
            p.mul_(50.0)  # saturate every unit
        pred, s, _ = model(torch.rand(64, 3, 12) * 4, torch.randn(64, 3, 2))
    lo, hi = model.log_var_bounds
    assert float(s.min()) >= lo and float(s.max()) <= hi
    assert float(pred.min()) >= 0.0 and float(pred.max()) <= 1.0
    assert torch.allclose(model.sigma(torch.tensor([lo, hi])),
                          torch.tensor([math.exp(lo / 2), math.exp(hi / 2)]))


def test_untrained_residual_model_predicts_no_change():
    torch.manual_seed(0)
    model = UncertaintyPredictor(n_beams=12, hidden_size=8)
    scans = torch.rand(4, 3, 12) * 3.9 + 0.05
    with torch.no_grad():
        pred, _, _ = model(scans, torch.rand(4, 3, 2))
    assert torch.allclose(pred * 4.0, scans, atol=1e-5)
    with torch.no_grad():
        last, _, _ = model(scans, torch.rand(4, 3, 2), last_only=True)
    assert last.shape == (4, 1, 12) and torch.allclose(last[:, 0], pred[:, -1])


def test_bad_input_shapes_are_named():
    model = small_model(n_beams=12)
    with pytest.raises(ValueError, match=r"\[batch, T, 12\]"):
        model(torch.zeros(2, 3, 10), torch.zeros(2, 3, 2))
    with pytest.raises(ValueError, match="velocities"):
        model(torch.zeros(2, 3, 12), torch.zeros(2, 3, 3))


def test_learns_known_heteroscedastic_noise():
    """Target = the last input scan + Gaussian noise whose std depends on the beam and on the
    velocity input; after a few hundred steps the predicted sigma is within 25% of the truth."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    n_beams, T = 3, 3
    base_std = np.array([0.04, 0.06, 0.1])

    def true_std(v):  # (n,) in {0, 1} -> (n, beams)
        return base_std[None, :] * (1.0 + 2.0 * v[:, None])

    def sample(n):
        level = rng.uniform(0.2, 0.8, (n, 1, n_beams)).repeat(T, axis=1)
        v = rng.integers(0, 2, n).astype(np.float32)
        vel = np.zeros((n, T, 2), np.float32)
        vel[:, :, 0] = v[:, None]
        target = level[:, -1] + rng.normal(0, 1, (n, n_beams)) * true_std(v)
        return (torch.tensor(level, dtype=torch.float32), torch.tensor(vel),
                torch.tensor(target, dtype=torch.float32), v)

    model = UncertaintyPredictor(n_beams=n_beams, hidden_size=16, max_range=1.0)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    for _ in range(500):
        scans, vel, target, _ = sample(256)
        pred, s, _ = model(scans, vel)
        loss = heteroscedastic_loss(pred[:, -1], target, s[:, -1])
        opt.zero_grad()
        loss.backward()
        opt.step()
    scans, vel, target, v = sample(4000)
    with torch.no_grad():
        _, s, _ = model(scans, vel)
    sigma = model.sigma(s[:, -1]).numpy()
    truth = true_std(v)
    for value in (0.0, 1.0):
        m = v == value
        est = sigma[m].mean(axis=0)
        ratio = est / truth[m][0]
        assert np.all(np.abs(ratio - 1) < 0.25), (value, est, truth[m][0])


# --------------------------------------------------------------------------------- checkpoints
def test_checkpoint_round_trip(tmp_path):
    model = small_model()
    model.set_calibration(0.01, 0.2)
    path = model.save(tmp_path / "p.pt", train={"epochs_done": 3})
    loaded = UncertaintyPredictor.load(path, n_beams=12)
    assert loaded.calibrated and loaded.train_info == {"epochs_done": 3}
    assert float(loaded.sigma_lo) == pytest.approx(0.01)
    assert float(loaded.sigma_hi) == pytest.approx(0.2)
    x, v = torch.rand(2, 4, 12) * 4, torch.rand(2, 4, 2)
    with torch.no_grad():
        for a, b in zip(model(x, v), loaded(x, v)):
            assert torch.equal(a, b)
    ckpt = torch.load(path, weights_only=True)
    assert ckpt["format"] == "uncertain-crowd/predictor" and ckpt["version"] == 1
    assert set(ckpt) >= {"config", "state_dict", "calibration", "versions", "train"}


def test_checkpoint_errors_are_clear(tmp_path):
    with pytest.raises(ValueError, match="is not a file"):
        UncertaintyPredictor.load(tmp_path / "missing.pt")
    bad = tmp_path / "corrupt.pt"
    bad.write_bytes(b"this is not a checkpoint" * 10)
    with pytest.raises(ValueError, match="corrupt"):
        UncertaintyPredictor.load(bad)
    other = tmp_path / "other.pt"
    torch.save({"format": "something-else", "state_dict": {}}, other)
    with pytest.raises(ValueError, match="not an uncertainty-predictor checkpoint"):
        UncertaintyPredictor.load(other)
    path = UncertaintyPredictor(n_beams=180, hidden_size=8).save(tmp_path / "p180.pt")
    with pytest.raises(ValueError, match="predictor was trained for 180 beams, the env has 90"):
        UncertaintyPredictor.load(path, n_beams=90)
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=2, n_beams=90)
    with pytest.raises(ValueError, match="predictor was trained for 180 beams, the env has 90"):
        UncertaintyObservation(env, path)


# -------------------------------------------------------------------------------------- runner
def test_runner_modes_match_the_network():
    model = small_model(n_beams=12, hidden=16)
    g = torch.Generator().manual_seed(2)
    scans = (torch.rand(3, 6, 12, generator=g) * 4).numpy()
    vels = torch.rand(3, 6, 2, generator=g).numpy()
    rec = PredictorRunner(model, n_robots=5, mode="recurrent")
    win = PredictorRunner(model, n_robots=5, mode="window", window_length=4)
    robots = np.array([4, 0, 2])
    with torch.no_grad():
        full_pred, full_s, _ = model(torch.from_numpy(scans), torch.from_numpy(vels))
    for t in range(6):
        p, sig = rec(robots, scans[:, t], vels[:, t])
        assert np.allclose(p, full_pred[:, t].numpy() * 4.0, atol=1e-5)
        assert np.allclose(sig, np.exp(0.5 * full_s[:, t].numpy()), atol=1e-6)
        rows = np.maximum(np.arange(t - 3, t + 1), 0)  # the last 4 steps, padded with the first
        with torch.no_grad():
            wp, ws, _ = model(torch.from_numpy(scans[:, rows]), torch.from_numpy(vels[:, rows]))
        p, sig = win(robots, scans[:, t], vels[:, t])
        assert np.allclose(p, wp[:, -1].numpy() * 4.0, atol=1e-5)
        assert np.allclose(sig, np.exp(0.5 * ws[:, -1].numpy()), atol=1e-6)
    # resetting one robot makes its next step a first step again; the others keep their state
    rec.reset(np.array([0]))
    p, _ = rec(robots, scans[:, 0], vels[:, 0])
    first, _, _ = model.step(torch.from_numpy(scans[:, 0]), torch.from_numpy(vels[:, 0]), None)
    assert np.allclose(p[1], first[1].detach().numpy() * 4.0, atol=1e-5)
    assert not np.allclose(p[0], first[0].detach().numpy() * 4.0, atol=1e-5)
    with pytest.raises(ValueError, match="valid modes"):
        PredictorRunner(model, 2, mode="sliding")


# ----------------------------------------------------------------------- observation wrapper
def _wrapped(obs_format: str = "flat", **kwargs):
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=3, n_beams=18,
                                       world_size=6.0, min_start_goal_distance=2.0,
                                       max_cycles=25, obs_format=obs_format)
    return UncertaintyObservation(env, small_model(n_beams=18, hidden=8), **kwargs)


def test_uncertainty_observation_passes_pettingzoo_tests():
    env = _wrapped()
    parallel_api_test(env, num_cycles=30)
    api_test(parallel_to_aec(_wrapped()), num_cycles=30)
    api_test(parallel_to_aec(_wrapped("dict")), num_cycles=30)


@pytest.mark.parametrize("mode", ["window", "recurrent"])
def test_uncertainty_observation_layout_and_values(mode):
    env = _wrapped(mode=mode)
    b = 18
    assert env.obs_layout == {
        "scan": slice(0, b), "goal": slice(b, b + 2), "velocity": slice(b + 2, b + 4),
        "predicted_scan": slice(b + 4, 2 * b + 4), "uncertainty": slice(2 * b + 4, 3 * b + 4)}
    space = env.observation_space("robot_0")
    assert space is env.observation_space("robot_1") and space.shape == (3 * b + 4,)
    obs, _ = env.reset(seed=3)
    model = env.predictor
    history = {a: [] for a in env.possible_agents}
    rng = np.random.default_rng(0)
    for _ in range(6):
        for a, o in obs.items():
            history[a].append(o)
            assert space.contains(o)
        if not env.agents:
            break
        obs, *_ = env.step({a: rng.uniform([0, -1], [1, 1]).astype(np.float32)
                            for a in env.agents})
    # the wrapper's prediction at step t is the network run on the robot's steps 0..t
    # (recurrent), or on its last T = 3 steps padded with the first (window)
    seq = np.stack(history["robot_1"])
    scans, vels = torch.from_numpy(seq[:, :b].copy()), torch.from_numpy(seq[:, b + 2:b + 4].copy())
    for t in range(len(seq)):
        rows = np.arange(t + 1) if mode == "recurrent" else np.maximum(np.arange(t - 2, t + 1), 0)
        with torch.no_grad():
            pred, s, _ = model(scans[None, rows], vels[None, rows])
        assert np.allclose(seq[t, b + 4:2 * b + 4], pred[0, -1].numpy() * 4.0, atol=1e-5)
        assert np.allclose(seq[t, 2 * b + 4:], np.exp(0.5 * s[0, -1].numpy()), atol=1e-6)
    # a reset starts every hidden state afresh: the same seed gives the same first observation
    again, _ = env.reset(seed=3)
    assert np.array_equal(again["robot_1"], history["robot_1"][0])


def test_uncertainty_observation_survives_cloudpickle():
    # SuperSuit's vector envs clone the env with cloudpickle
    import cloudpickle

    env = _wrapped()
    first, _ = env.reset(seed=5)
    clone = cloudpickle.loads(cloudpickle.dumps(env))
    again, _ = clone.reset(seed=5)
    assert first.keys() == again.keys()
    assert all(np.array_equal(first[a], again[a]) for a in first)


def test_uncertainty_observation_rejects_reshaped_observations():
    import supersuit

    env = uncertain_crowd.parallel_env(scenario="random", n_robots=2, n_beams=18)
    stacked = supersuit.frame_stack_v1(env, 3)
    with pytest.raises(ValueError, match="apply it inside"):
        UncertaintyObservation(stacked, small_model(n_beams=18, hidden=8))


# ------------------------------------------------------------------------------ evaluation math
def test_spearman_by_hand_with_ties():
    # ranks of x = [1, 2, 2, 3] are [0, 1.5, 1.5, 3]; of y = [10, 30, 20, 40] are [0, 2, 1, 3]
    assert np.allclose(average_ranks(np.array([1.0, 2.0, 2.0, 3.0])), [0, 1.5, 1.5, 3])
    rx, ry = np.array([0, 1.5, 1.5, 3]), np.array([0, 2, 1, 3])
    rx, ry = rx - rx.mean(), ry - ry.mean()
    expected = (rx * ry).sum() / math.sqrt((rx**2).sum() * (ry**2).sum())
    assert spearman(np.array([1, 2, 2, 3]), np.array([10, 30, 20, 40])) == pytest.approx(expected)
    assert spearman(np.arange(10), np.arange(10) ** 3) == pytest.approx(1.0)
    assert spearman(np.arange(10), -np.arange(10)) == pytest.approx(-1.0)


def test_calibrated_gaussian_errors_give_nominal_coverage():
    rng = np.random.default_rng(0)
    sigma = rng.uniform(0.01, 0.2, 200000)
    err = rng.normal(0, 1, sigma.size) * sigma
    rel = reliability(np.abs(err), sigma)
    assert np.allclose(rel["observed"], rel["expected"], atol=0.005)
    m = summary_metrics(np.zeros((1, sigma.size)), err[None], 2 * np.log(sigma)[None], 4.0)
    assert m["coverage_1sigma"] == pytest.approx(NormalDist().cdf(1) * 2 - 1, abs=0.005)
    assert m["coverage_2sigma"] == pytest.approx(NormalDist().cdf(2) * 2 - 1, abs=0.005)
    # the Gaussian NLL of N(0, sigma^2) samples: E[log sigma] + (1 + log 2 pi) / 2
    assert m["nll"] == pytest.approx(np.log(sigma).mean() + 0.5 * (1 + np.log(2 * np.pi)),
                                     abs=0.01)
