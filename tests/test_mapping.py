"""The uncertainty mapping of paper eq. (6), by hand, and the actor's use of it (its modes)."""

from __future__ import annotations

import pytest
import torch

from policies.actors import UncertaintyAwareActor
from policies.mapping import normalised_uncertainty, uncertainty_mapping


def test_mapping_equals_a_hand_calculation_of_eq6():
    # robot 0: o_bar = [0, 0.5, 1, 0.25], sigma = [0.05, 0.2, 0.5, 0.1], lo 0.1, hi 0.3
    #   sigma_bar_z = clip([-0.25, 0.5, 2.0, 0.0], 0, 1) = [0, 0.5, 1, 0]
    #   (2 - o_bar) = [2, 1.5, 1, 1.75]; sum = 0 + 0.75 + 1 + 0 = 1.75; / (2 * 4) = 0.21875
    #   log std = -2 + 4 * 0.21875 = -1.125
    # robot 1: o_bar = [0.1, 0.1, 0.9, 0.9], sigma = [0.3, 0.15, 0.25, 0.4]
    #   sigma_bar_z = [1, 0.25, 0.75, 1]; weights [1.9, 1.9, 1.1, 1.1]
    #   sum = 1.9 + 0.475 + 0.825 + 1.1 = 4.3; / 8 = 0.5375; log std = -2 + 4 * 0.5375 = 0.15
    scan = torch.tensor([[0.0, 0.5, 1.0, 0.25], [0.1, 0.1, 0.9, 0.9]])
    sigma = torch.tensor([[0.05, 0.2, 0.5, 0.1], [0.3, 0.15, 0.25, 0.4]])
    out = uncertainty_mapping(scan, sigma, 0.1, 0.3)
    assert out.shape == (2,)
    torch.testing.assert_close(out, torch.tensor([-1.125, 0.15]), rtol=0, atol=1e-6)
    # other sigma_min / sigma_max: the same sigma_bar_a rescaled
    out = uncertainty_mapping(scan, sigma, 0.1, 0.3, log_std_min=-1.0, log_std_max=0.0)
    torch.testing.assert_close(out, torch.tensor([-1 + 0.21875, -1 + 0.5375]), rtol=0, atol=1e-6)


def test_zero_uncertainty_gives_sigma_min_and_full_uncertainty_next_to_the_robot_sigma_max():
    g = torch.Generator().manual_seed(0)
    scan = torch.rand(5, 180, generator=g)
    low = torch.full((5, 180), 0.01)   # at or below sigma_lo everywhere
    assert torch.equal(uncertainty_mapping(scan, low, 0.02, 0.2), torch.full((5,), -2.0))
    near = torch.zeros(5, 180)         # every beam touching the robot
    high = torch.full((5, 180), 0.5)   # above sigma_hi everywhere
    torch.testing.assert_close(uncertainty_mapping(near, high, 0.02, 0.2), torch.full((5,), 2.0))
    # the same full uncertainty at the maximum range weighs half: sigma_bar_a = 1/2
    far = torch.ones(5, 180)
    torch.testing.assert_close(uncertainty_mapping(far, high, 0.02, 0.2), torch.zeros(5))


def test_normalised_uncertainty_clips_to_unit_interval():
    s = torch.tensor([0.0, 0.1, 0.2, 0.3, 1.0])
    torch.testing.assert_close(normalised_uncertainty(s, 0.1, 0.3),
                               torch.tensor([0.0, 0.0, 0.5, 1.0, 1.0]))


def test_mapping_rejects_bad_calibration_and_shapes():
    x = torch.zeros(2, 4)
    with pytest.raises(ValueError, match="sigma_hi > sigma_lo.*0.3.*0.1"):
        uncertainty_mapping(x, x, 0.3, 0.1)
    with pytest.raises(ValueError, match="same shape"):
        uncertainty_mapping(x, torch.zeros(2, 5), 0.1, 0.3)
    with pytest.raises(ValueError, match="log_std_max must exceed"):
        uncertainty_mapping(x, x, 0.1, 0.3, log_std_min=1.0, log_std_max=1.0)


def _uncertainty_obs(scan_m, sigma, n_beams, goal=(3.0, 0.5), vel=(0.4, -0.2)):
    b = scan_m.shape[0]
    pred = torch.full((b, n_beams), 2.0)
    rest = torch.tensor([*goal, *vel]).expand(b, 4)
    return torch.cat([scan_m, rest, pred, sigma], dim=1)


def test_actor_log_std_is_the_mapping_and_the_modes_change_only_the_uncertainty_input():
    n = 20
    g = torch.Generator().manual_seed(1)
    actor = UncertaintyAwareActor(n_beams=n, max_range=4.0, sigma_lo=0.05, sigma_hi=0.25,
                                  conv_channels=4, fc_sizes=(16, 8), generator=g)
    scan = 4.0 * torch.rand(3, n, generator=g)
    sigma = 0.3 * torch.rand(3, n, generator=g)
    obs = _uncertainty_obs(scan, sigma, n)
    mean_b, log_std_b = actor.distribution(obs)
    expected = uncertainty_mapping(scan / 4.0, sigma, 0.05, 0.25)
    torch.testing.assert_close(log_std_b, expected[:, None].expand(3, 2))
    # the log-std has no learned part: it depends on no actor parameter (the mean does)
    assert mean_b.requires_grad and not log_std_b.requires_grad

    actor.mode = "over_confident"   # uncertainty input zero -> log_std_min
    mean_c, log_std_c = actor.distribution(obs)
    assert torch.equal(log_std_c, torch.full((3, 2), -2.0))
    actor.mode = "balanced"
    torch.testing.assert_close(actor.distribution(_uncertainty_obs(scan, torch.zeros(3, n), n))[0],
                               mean_c)

    actor.mode = "over_conservative"  # predicted uncertainty doubled
    mean_x, log_std_x = actor.distribution(obs)
    actor.mode = "balanced"
    mean_d, log_std_d = actor.distribution(_uncertainty_obs(scan, 2 * sigma, n))
    torch.testing.assert_close(log_std_x, log_std_d)
    torch.testing.assert_close(mean_x, mean_d)
    assert (log_std_x >= log_std_b).all() and (log_std_x > log_std_b).any()
    with pytest.raises(ValueError, match="unknown mode 'careful'.*over_confident"):
        actor.mode = "careful"


# ------------------------------------------------------------- structural caution (speed cap)
def test_speed_cap_worked_example_and_monotone():
    from policies.mapping import mapped_uncertainty, speed_cap

    # the robot-0 example above: sigma_bar_a = 0.21875; gain 2: cap = 1 / (1 + 0.4375) = 0.69565
    scan = torch.tensor([[0.0, 0.5, 1.0, 0.25]])
    sigma = torch.tensor([[0.05, 0.2, 0.5, 0.1]])
    a = mapped_uncertainty(scan, sigma, 0.1, 0.3)
    torch.testing.assert_close(a, torch.tensor([0.21875]), rtol=0, atol=1e-7)
    torch.testing.assert_close(speed_cap(a, 2.0), torch.tensor([1 / 1.4375]), rtol=0, atol=1e-7)
    grid = torch.linspace(0, 1, 11)
    caps = speed_cap(grid, 3.0)
    assert caps[0] == 1.0 and (caps[1:] < caps[:-1]).all()       # strictly decreasing
    assert torch.equal(speed_cap(grid, 0.0), torch.ones(11))      # gain 0: no cap


def test_speed_cap_actor_bounds_v_by_the_mapped_uncertainty_and_keeps_log_probs_exact():
    from policies import squashed_gaussian as sg
    from policies.mapping import mapped_uncertainty, speed_cap

    n = 20
    g = torch.Generator().manual_seed(4)
    kw = dict(n_beams=n, max_range=4.0, sigma_lo=0.05, sigma_hi=0.25, conv_channels=4,
              fc_sizes=(16, 8))
    plain = UncertaintyAwareActor(generator=torch.Generator().manual_seed(4), **kw)
    capped = UncertaintyAwareActor(speed_cap_gain=2.0, generator=g, **kw)
    scan = 4.0 * torch.rand(6, n, generator=g)
    sigma = 0.3 * torch.rand(6, n, generator=g)
    obs = _uncertainty_obs(scan, sigma, n)
    cap = speed_cap(mapped_uncertainty(scan / 4.0, sigma, 0.05, 0.25), 2.0)
    assert (cap < 1).all()
    # the same weights: the capped actor's deterministic v is the plain one's times the cap,
    # w is unchanged
    a_plain, a_cap = plain.act(obs), capped.act(obs)
    torch.testing.assert_close(a_cap[:, 0], a_plain[:, 0] * cap, rtol=1e-6, atol=1e-7)
    torch.testing.assert_close(a_cap[:, 1], a_plain[:, 1])
    # samples stay under the cap, and their log-probabilities are the change of variables with
    # the narrowed bounds: log p_plain(a / cap) - log cap
    noise = torch.randn(6, 2, generator=g)
    s_cap, lp_cap, _ = capped.sample(obs, noise)
    s_plain, lp_plain, _ = plain.sample(obs, noise)
    assert (s_cap[:, 0] <= cap + 1e-7).all()
    torch.testing.assert_close(lp_cap, lp_plain - torch.log(cap), rtol=1e-5, atol=1e-5)
    mean, log_std, low, high = capped.policy(obs)
    u = mean + log_std.exp() * noise
    torch.testing.assert_close(lp_cap, sg.log_prob(u, mean, log_std, low, high))
    # the modes: more uncertainty, a lower cap (over_confident: no cap at all)
    caps = {}
    for mode in ("over_confident", "balanced", "over_conservative"):
        capped.mode = mode
        caps[mode] = capped.policy(obs)[3][:, 0]
    assert torch.equal(caps["over_confident"], torch.ones(6))
    assert (caps["over_conservative"] <= caps["balanced"]).all()
    assert (caps["balanced"] < 1).all()
    # the policy file keeps the gain; 0 (the paper's actor) and bad values
    from policies.actors import make_actor

    assert make_actor("uncertainty", **capped.config()).speed_cap_gain == 2.0
    assert make_actor("uncertainty", **{k: v for k, v in plain.config().items()
                                        if k != "speed_cap_gain"}).speed_cap_gain == 0.0
    for bad in (-1.0, float("nan"), True, "2"):
        with pytest.raises(ValueError, match=r"speed_cap_gain must be a finite number in \[0, "):
            UncertaintyAwareActor(speed_cap_gain=bad, **kw)


def test_mean_without_uncertainty_makes_the_capped_speed_fall_with_the_uncertainty():
    """--no-mean-reads-uncertainty: the mean reads [scan, predicted scan] only, so w does not
    depend on the uncertainty at all and v = cap * v_mean falls as the uncertainty grows."""
    from policies.actors import make_actor
    from policies.mapping import mapped_uncertainty, speed_cap

    n = 20
    g = torch.Generator().manual_seed(5)
    kw = dict(n_beams=n, max_range=4.0, sigma_lo=0.05, sigma_hi=0.25, conv_channels=4,
              fc_sizes=(16, 8))
    actor = UncertaintyAwareActor(speed_cap_gain=1.0, mean_reads_uncertainty=False,
                                  generator=g, **kw)
    assert actor.trunk.conv_channels == 4 and actor.config()["mean_reads_uncertainty"] is False
    scan = 4.0 * torch.rand(8, n, generator=g)
    sigma = 0.3 * torch.rand(8, n, generator=g)
    speeds, turns = [], []
    for c in (0.0, 0.5, 1.0, 1.5, 2.0):
        a = actor.act(_uncertainty_obs(scan, c * sigma, n))
        speeds.append(a[:, 0])
        turns.append(a[:, 1])
        cap = speed_cap(mapped_uncertainty(scan / 4.0, c * sigma, 0.05, 0.25), 1.0)
        torch.testing.assert_close(a[:, 0], speeds[0] * cap, rtol=1e-6, atol=1e-7)
    for v_lo, v_hi in zip(speeds[1:], speeds[:-1]):
        assert (v_lo <= v_hi).all()
    assert (speeds[-1] < speeds[0]).all()
    for w in turns[1:]:
        torch.testing.assert_close(w, turns[0])
    # the paper's actor (the default) reads the uncertainty: w changes with it
    paper = UncertaintyAwareActor(generator=torch.Generator().manual_seed(5), **kw)
    assert not torch.allclose(paper.act(_uncertainty_obs(scan, 0 * sigma, n))[:, 1],
                              paper.act(_uncertainty_obs(scan, 2 * sigma, n))[:, 1])
    # the policy file keeps the option; configs without it load as the paper's actor
    assert make_actor("uncertainty", **actor.config()).mean_reads_uncertainty is False
    old = {k: v for k, v in paper.config().items() if k != "mean_reads_uncertainty"}
    assert make_actor("uncertainty", **old).mean_reads_uncertainty is True
    for bad in (0, 1, "no", None):
        with pytest.raises(ValueError, match="mean_reads_uncertainty must be True or False"):
            UncertaintyAwareActor(mean_reads_uncertainty=bad, **kw)
