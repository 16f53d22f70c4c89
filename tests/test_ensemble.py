"""The epistemic option: an ensemble of predictors whose disagreement adds to
the policy's predictor's sigma, checked against a hand calculation and against the single
predictor it extends."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from policies.actors import GaussianActor, UncertaintyAwareActor
from policies.ensemble import EnsembleRunner, combined_sigma
from policies.learned import LearnedPolicy, save_policy
from policies.observers import PredictorObserver
from policies.predictor import PredictorRunner, UncertaintyPredictor

N_BEAMS = 24


def predictor(seed: int) -> UncertaintyPredictor:
    """A small untrained predictor whose every weight is drawn from ``seed`` (a residual head
    at its zero initialisation would predict "no change" for every seed: no disagreement)."""
    p = UncertaintyPredictor(n_beams=N_BEAMS, hidden_size=8)
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for w in p.parameters():
            w.copy_(0.3 * torch.randn(w.shape, generator=g))
    p.set_calibration(0.02, 0.3)
    return p.eval()


def test_combined_sigma_is_the_hand_calculation() -> None:
    sigma = np.array([[0.1, 0.0]])
    preds = np.array([[[0.2, 0.5]], [[0.4, 0.5]]])  # members disagree on beam 0 only
    # beam 0: std(0.2, 0.4; ddof 1) = 0.1414; sqrt(0.1^2 + 0.1414^2) = sqrt(0.03) = 0.1732
    got = combined_sigma(sigma, preds)
    assert got[0, 0] == pytest.approx(math.sqrt(0.03), rel=1e-6)
    assert got[0, 1] == 0.0
    assert combined_sigma(sigma, preds, weight=2.0)[0, 0] == pytest.approx(
        math.sqrt(0.01 + 4 * 0.02), rel=1e-6)
    three = np.array([[[0.1, 0.0]], [[0.2, 0.0]], [[0.6, 0.0]]])  # std (ddof 1) = 0.2646
    assert combined_sigma(np.zeros((1, 2)), three)[0, 0] == pytest.approx(
        math.sqrt(((0.1 - 0.3) ** 2 + (0.2 - 0.3) ** 2 + 0.3 ** 2) / 2), rel=1e-6)


def steps(rng: np.random.Generator, n: int = 3, t: int = 6):
    for _ in range(t):
        yield (rng.uniform(0.2, 4.0, (n, N_BEAMS)).astype(np.float32),
               rng.uniform(-1, 1, (n, 2)).astype(np.float32))


def test_identical_members_change_nothing_and_others_only_add() -> None:
    p, q = predictor(0), predictor(1)
    single = PredictorRunner(p, 3)
    same = EnsembleRunner(p, [predictor(0)], 3)
    other = EnsembleRunner(p, [q], 3)
    by_hand = PredictorRunner(q, 3)
    robots = np.arange(3)
    for scans, vel in steps(np.random.default_rng(0)):
        pred, sigma = single(robots, scans, vel)
        pred_same, sigma_same = same(robots, scans, vel)
        np.testing.assert_array_equal(pred, pred_same)
        np.testing.assert_allclose(sigma, sigma_same, rtol=1e-6)
        pred_o, sigma_o = other(robots, scans, vel)
        np.testing.assert_array_equal(pred, pred_o)  # the policy's predictor's scan
        q_pred, _ = by_hand(robots, scans, vel)
        spread = np.abs(pred - q_pred) / p.max_range / math.sqrt(2)  # std of two, ddof 1
        np.testing.assert_allclose(sigma_o, np.sqrt(sigma ** 2 + spread ** 2), rtol=1e-5)
        assert np.all(sigma_o >= sigma - 1e-7) and np.any(sigma_o > sigma)


def test_reset_forgets_every_members_state() -> None:
    p, q = predictor(0), predictor(1)
    ens = EnsembleRunner(p, [q], 2)
    fresh = EnsembleRunner(p, [q], 2)
    data = list(steps(np.random.default_rng(1), n=2, t=4))
    for scans, vel in data:
        ens(np.arange(2), scans, vel)
    ens.reset(np.array([1]))
    a = ens(np.array([1]), data[0][0][1:], data[0][1][1:])
    b = fresh(np.array([1]), data[0][0][1:], data[0][1][1:])
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_observer_and_policy_take_the_ensemble() -> None:
    p, q = predictor(0), predictor(1)
    raw = np.random.default_rng(2).uniform(0.2, 4.0, (3, N_BEAMS + 4)).astype(np.float32)
    plain = PredictorObserver(p, 3).reset(np.arange(3), raw)
    ens = PredictorObserver(p, 3, [q]).reset(np.arange(3), raw)
    b = N_BEAMS
    np.testing.assert_array_equal(plain[:, :-b], ens[:, :-b])  # scan, goal, velocity, prediction
    assert np.all(ens[:, -b:] >= plain[:, -b:] - 1e-7) and np.any(ens[:, -b:] > plain[:, -b:])
    actor = UncertaintyAwareActor.from_predictor(p, conv_channels=4, fc_sizes=(8, 8),
                                                 generator=torch.Generator().manual_seed(0))
    assert LearnedPolicy(actor, p, ensemble=[q]).ensemble == [q]
    baseline = GaussianActor(n_beams=N_BEAMS, conv_channels=4, fc_sizes=(8, 8),
                             generator=torch.Generator().manual_seed(0))
    with pytest.raises(ValueError, match="uncertainty-aware actor only"):
        LearnedPolicy(baseline, ensemble=[q])


def test_bad_members_and_weights_are_clear_errors() -> None:
    p = predictor(0)
    with pytest.raises(ValueError, match="at least one member"):
        EnsembleRunner(p, [], 2)
    other = UncertaintyPredictor(n_beams=12, hidden_size=8)
    with pytest.raises(ValueError, match="member 1 reads 12 beams"):
        EnsembleRunner(p, [other], 2)
    with pytest.raises(ValueError, match="epistemic_weight"):
        EnsembleRunner(p, [predictor(1)], 2, epistemic_weight=-1.0)


def test_evaluate_with_an_ensemble(tmp_path) -> None:
    from trainers.common.env_spec import EnvSpec
    from trainers.evaluation.evaluate import EvaluateArgs, evaluate

    p, q = predictor(0), predictor(1)
    actor = UncertaintyAwareActor.from_predictor(p, conv_channels=4, fc_sizes=(8, 8),
                                                 generator=torch.Generator().manual_seed(0))
    policy = save_policy(tmp_path / "ours.pt", actor, p)
    member = q.save(tmp_path / "member.pt")
    env = EnvSpec("circle", 3, 15, {"n_beams": N_BEAMS})
    args = EvaluateArgs(policy=str(policy), env=env, repeats=1, save_poses=False,
                        progress=False, effective_fov_deg=60.0, out=tmp_path / "plain")
    plain = evaluate(args)
    args.ensemble, args.out = (member,), tmp_path / "ens"
    ens = evaluate(args)
    assert ens.summary["ensemble"] == [str(member)] and ens.summary["epistemic_weight"] == 1.0
    assert plain.summary["ensemble"] == [] and plain.summary["epistemic_weight"] is None
    assert ens.summary["robot_episodes"] == 3
    baseline = GaussianActor(n_beams=N_BEAMS, conv_channels=4, fc_sizes=(8, 8),
                             generator=torch.Generator().manual_seed(0))
    args.policy = str(save_policy(tmp_path / "base.pt", baseline))
    with pytest.raises(ValueError, match="ensemble of predictors applies to an uncertainty"):
        evaluate(args)
    args.policy = "orca"
    with pytest.raises(ValueError, match="ensemble of predictors applies to an uncertainty"):
        evaluate(args)
    args.policy, args.ensemble = str(policy), (tmp_path / "missing.pt",)
    with pytest.raises(ValueError, match="missing.pt"):
        evaluate(args)
