"""Networks: the trunk against plain layers, the squashed Gaussian against a numerical change of
variables, the actors' outputs, the observers, the policy file, and lazy imports."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import torch

from policies import squashed_gaussian as sg
from policies.actors import GaussianActor, UncertaintyAwareActor
from policies.critics import TwinQCritic
from policies.layouts import scan_stack_layout, uncertainty_layout
from policies.observers import ScanStackObserver
from policies.trunk import LongTrunk, conv_output_length
from trainers.sac.reference import QNetwork

LOW, HIGH = torch.tensor(sg.ACTION_LOW), torch.tensor(sg.ACTION_HIGH)


def test_trunk_has_the_long_et_al_shapes():
    assert conv_output_length(180) == 43            # (180-5)//2+1 = 88, (88-3)//2+1 = 43
    t = LongTrunk(3, 180, 4, 2)
    assert t.conv1_weight.shape == (32, 3, 5) and t.conv2_weight.shape == (32, 32, 3)
    assert t.fc1_weight.shape == (1, 32 * 43, 256) and t.fc2_weight.shape == (1, 256 + 4, 128)
    assert t.out_weight.shape == (1, 128, 2)
    with pytest.raises(ValueError, match="at least 9 beams"):
        LongTrunk(3, 8, 4, 2)


def test_twin_critic_in_one_pass_equals_two_separate_plain_networks():
    g = torch.Generator().manual_seed(0)
    actor = GaussianActor(n_beams=30, conv_channels=6, fc_sizes=(24, 12), generator=g)
    twin = TwinQCritic.for_actor(actor, generator=g)
    obs = 4 * torch.rand(7, actor.obs_dim, generator=g)
    action = torch.rand(7, 2, generator=g) * (HIGH - LOW) + LOW
    q = twin(obs, action)
    assert q.shape == (2, 7)
    for e in range(2):
        plain = QNetwork(twin, e)   # nn.Conv1d(k5, s2), nn.Conv1d(k3, s2), nn.Linear layers
        torch.testing.assert_close(q[e], plain(obs, action).view(-1), rtol=1e-5, atol=1e-6)
    assert not torch.allclose(q[0], q[1])   # two independent critics
    # the split pass used by the actor loss gives the same values
    torch.testing.assert_close(twin.q_from_features(*twin.features(obs), action), q)


def test_squashed_gaussian_log_prob_equals_a_numerical_change_of_variables():
    mean = torch.tensor([[0.3, -0.8], [-1.2, 0.1]], dtype=torch.float64)
    log_std = torch.tensor([[-0.5, 0.4], [0.2, -1.0]], dtype=torch.float64)
    u = torch.tensor([[0.7, -0.2], [-2.5, 1.4]], dtype=torch.float64)
    low, high = LOW.double(), HIGH.double()
    # density of a = squash(u): N(u) / |da/du|, da/du by central differences of squash
    h = 1e-6
    dadu = (sg.squash(u + h, low, high) - sg.squash(u - h, low, high)) / (2 * h)
    std = log_std.exp()
    normal = torch.exp(-0.5 * ((u - mean) / std) ** 2) / (std * np.sqrt(2 * np.pi))
    expected = torch.log(normal / dadu).sum(-1)
    torch.testing.assert_close(sg.log_prob(u, mean, log_std, low, high), expected,
                               rtol=1e-7, atol=1e-7)
    # finite far in the tails
    far = torch.tensor([[30.0, -30.0]], dtype=torch.float64)
    assert torch.isfinite(sg.log_prob(far, torch.zeros(1, 2, dtype=torch.float64),
                                      torch.zeros(1, 2, dtype=torch.float64), low, high)).all()


def test_squashed_gaussian_density_integrates_to_one_and_matches_a_histogram():
    mean = torch.tensor([0.4, -0.3], dtype=torch.float64)
    log_std = torch.tensor([0.1, -0.4], dtype=torch.float64)
    low, high = LOW.double(), HIGH.double()
    for d in range(2):
        # density of a_d on a fine grid of its interval (the other dimension integrated out:
        # the dimensions are independent, so the 1-D factor is exp(log_prob) of that dim alone)
        a = torch.linspace(float(low[d]), float(high[d]), 200_001, dtype=torch.float64)[1:-1]
        y = (2 * (a - low[d]) / (high[d] - low[d]) - 1).clamp(-1 + 1e-15, 1 - 1e-15)
        u = torch.atanh(y)
        dens = torch.exp(sg.log_prob(u[:, None], mean[d:d + 1], log_std[d:d + 1],
                                     low[d:d + 1], high[d:d + 1]))
        assert torch.trapezoid(dens, a).item() == pytest.approx(1.0, abs=2e-4)
        # Monte Carlo: 200k samples, 10 bins, compared with the integrated density
        g = torch.Generator().manual_seed(d)
        noise = torch.randn(200_000, 1, generator=g, dtype=torch.float64)
        samples = sg.sample(mean[d:d + 1], log_std[d:d + 1], low[d:d + 1], high[d:d + 1],
                            noise)[0]
        edges = torch.linspace(float(low[d]), float(high[d]), 11, dtype=torch.float64)
        counts = torch.histc(samples[:, 0], bins=10, min=float(low[d]), max=float(high[d]))
        for k in range(10):
            m = (a >= edges[k]) & (a <= edges[k + 1])
            p = torch.trapezoid(dens[m], a[m]).item()
            sd = np.sqrt(200_000 * p * (1 - p))
            assert abs(counts[k].item() - 200_000 * p) < 5 * sd + 50


def test_actors_take_a_batch_of_robots_and_respect_the_bounds():
    g = torch.Generator().manual_seed(2)
    base = GaussianActor(n_beams=30, conv_channels=6, fc_sizes=(24, 12), generator=g)
    unc = UncertaintyAwareActor(n_beams=30, sigma_lo=0.01, sigma_hi=0.2, conv_channels=6,
                                fc_sizes=(24, 12), generator=g)
    for actor in (base, unc):
        obs = torch.rand(9, actor.obs_dim, generator=g) * 4
        obs[:, 30 if actor is unc else 90:][:, :4] = torch.tensor([3.0, 0.2, 0.5, 0.1])
        mean, log_std = actor.distribution(obs)
        rows = torch.cat([actor.distribution(obs[i:i + 1])[0] for i in range(9)])
        torch.testing.assert_close(mean, rows, rtol=1e-5, atol=1e-6)
        a = actor.act(obs)
        torch.testing.assert_close(a, sg.squash(mean, LOW, HIGH))
        s = actor.act(obs, deterministic=False, generator=g)
        for x in (a, s):
            assert (x >= LOW).all() and (x <= HIGH).all()
        with pytest.raises(ValueError, match=r"shape \[batch, "):
            actor.distribution(obs[:, :-1])
    # the baseline's learned log-std is clipped to [-2, 2]
    with torch.no_grad():
        base.trunk.out_bias[0, 0, 2:] = torch.tensor([50.0, -50.0])
    _, log_std = base.distribution(torch.rand(4, base.obs_dim, generator=g))
    assert torch.equal(log_std, torch.tensor([[2.0, -2.0]] * 4))


def test_uncertainty_layout_is_the_observation_wrappers(tmp_path):
    import uncertain_crowd
    from policies.predictor import UncertaintyPredictor
    from policies.uncertainty_observation import UncertaintyObservation

    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=2, n_beams=24)
    wrapped = UncertaintyObservation(env, UncertaintyPredictor(n_beams=24, hidden_size=8))
    ours = uncertainty_layout(24)
    assert {k: wrapped.obs_layout[k] for k in ours} == ours
    assert scan_stack_layout(24)["goal"] == slice(72, 74)


def test_scan_stack_observer_repeats_the_first_scan_and_shifts_per_robot():
    obs0 = np.concatenate([np.arange(6, dtype=np.float32).reshape(2, 3), np.ones((2, 4))], 1)
    ob = ScanStackObserver(n_robots=3, n_beams=3)
    x = ob.reset(np.array([0, 2]), obs0)
    assert x.shape == (2, 13)
    np.testing.assert_array_equal(x[0, :9], [0, 1, 2] * 3)
    obs1 = obs0.copy()
    obs1[:, :3] += 10
    x = ob.step(np.array([2]), obs1[1:])          # only robot 2 moves on
    np.testing.assert_array_equal(x[0, :9], [3, 4, 5, 3, 4, 5, 13, 14, 15])
    x = ob.step(np.array([0, 2]), obs1 + 10)
    np.testing.assert_array_equal(x[0, :9], [0, 1, 2, 0, 1, 2, 20, 21, 22])
    np.testing.assert_array_equal(x[1, :9], [3, 4, 5, 13, 14, 15, 23, 24, 25])
    np.testing.assert_array_equal(x[:, 9:], obs1[:, 3:] + 10)


def test_policy_file_round_trip_and_clear_errors(tmp_path):
    from policies.learned import LearnedPolicy, policy_info, save_policy
    from policies.predictor import UncertaintyPredictor

    g = torch.Generator().manual_seed(3)
    pred = UncertaintyPredictor(n_beams=24, hidden_size=8)
    pred.set_calibration(0.02, 0.3)
    actor = UncertaintyAwareActor.from_predictor(pred, conv_channels=4, fc_sizes=(8, 8),
                                                 generator=g)
    save_policy(tmp_path / "policy.pt", actor, pred, {"episode": 30, "last_eval": {"x": 1.0}})
    assert policy_info(tmp_path / "policy.pt") == {"episode": 30, "last_eval": {"x": 1.0}}
    policy = LearnedPolicy.load(tmp_path / "policy.pt", mode="over_conservative")
    assert policy.actor.mode == "over_conservative"
    assert float(policy.actor.inputs.sigma_hi) == pytest.approx(0.3)
    for p, q in zip(actor.state_dict().values(), policy.actor.state_dict().values()):
        assert torch.equal(p, q)
    import uncertain_crowd
    from trainers.evaluation.episodes import run_episode

    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=2, n_beams=24, max_cycles=5)
    result = run_episode(env, policy, seed=0)
    assert len(result.robots) == 2
    env180 = uncertain_crowd.parallel_env(scenario="circle", n_robots=2)
    with pytest.raises(ValueError, match="trained for 24 beams.*180 beams"):
        run_episode(env180, policy, seed=0)
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="corrupt"):
        LearnedPolicy.load(tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="corrupt"):
        policy_info(tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="needs its predictor"):
        save_policy(tmp_path / "x.pt", actor)


def test_import_policies_loads_no_torch_and_exports_the_networks_lazily():
    code = ("import sys, policies; assert 'torch' not in sys.modules, 'torch imported'; "
            "from policies import UncertaintyAwareActor, TwinQCritic, uncertainty_mapping; "
            "import policies.actors as a; assert UncertaintyAwareActor is a.UncertaintyAwareActor")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
    import policies

    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        policies.Nope  # noqa: B018
