"""Sensor wrappers SensorMalfunction, LidarNoise and ScanHistory: alone, composed, with SuperSuit.

References: the beam geometry is recomputed by hand (beam k of 180 over 180 deg sits at
-90 + 180 k / 179 deg); the raw env, stepped in lockstep with the same seed and actions, gives
the scans a wrapper must start from (the wrappers never touch the env's own generator, so both
worlds stay identical).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import supersuit as ss
from pettingzoo.test import api_test, parallel_api_test
from pettingzoo.utils.conversions import parallel_to_aec

import uncertain_crowd
from uncertain_crowd.wrappers import LidarNoise, ScanHistory, SensorMalfunction

B = 180
MAX_RANGE = 4.0
FORMATS = ["flat", "dict"]


def make_env(obs_format: str = "flat", **kwargs) -> uncertain_crowd.UncertainCrowdEnv:
    kwargs.setdefault("scenario", "random")
    kwargs.setdefault("n_robots", 4)
    return uncertain_crowd.parallel_env(obs_format=obs_format, **kwargs)


def scan_of(obs, env) -> np.ndarray:
    """The current scan of one observation, flat or dict."""
    if isinstance(obs, dict):
        return obs["scan"]
    return obs[env.obs_layout["scan"]]  # the wrapper's layout (ScanHistory has its own)


def actions_for(env, rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {a: rng.uniform([0.0, -1.0], [1.0, 1.0]).astype(np.float32) for a in env.agents}


def lockstep(raw, wrapped, seed: int, n_steps: int):
    """Reset both envs with ``seed``, step them with the same seeded actions; yield obs pairs."""
    rng = np.random.default_rng(seed)
    obs_r, _ = raw.reset(seed=seed)
    obs_w, _ = wrapped.reset(seed=seed)
    yield obs_r, obs_w
    for _ in range(n_steps):
        if not raw.agents:
            return
        assert wrapped.agents == raw.agents
        actions = actions_for(raw, rng)
        obs_r, *_ = raw.step(actions)
        obs_w, *_ = wrapped.step(actions)
        assert np.array_equal(raw.unwrapped.world.robots.positions,
                              wrapped.unwrapped.world.robots.positions)
        yield obs_r, obs_w


# ----------------------------------------------------------------------------- SensorMalfunction
@pytest.mark.parametrize("obs_format", FORMATS)
def test_sensor_malfunction_at_180_deg_changes_nothing(obs_format: str) -> None:
    raw, wrapped = make_env(obs_format), SensorMalfunction(make_env(obs_format), 180.0)
    for obs_r, obs_w in lockstep(raw, wrapped, seed=3, n_steps=10):
        assert obs_r.keys() == obs_w.keys()
        for a in obs_r:
            if obs_format == "dict":
                for key in obs_r[a]:
                    np.testing.assert_array_equal(obs_w[a][key], obs_r[a][key])
            else:
                np.testing.assert_array_equal(obs_w[a], obs_r[a])


@pytest.mark.parametrize("fov", [150, 120, 90, 60])
@pytest.mark.parametrize("obs_format", FORMATS)
def test_sensor_malfunction_blinds_exactly_the_beams_outside_the_centred_fov(
    fov: int, obs_format: str
) -> None:
    # Beam k looks at -90 + 180 k / 179 deg; |angle| <= F/2 holds for k in [90 - F/2, 90 + F/2):
    # e.g. F = 90: 180 k / 179 in [45, 135] <=> k in [44.75, 134.25] <=> k = 45 .. 134.
    angle_deg = -90.0 + 180.0 * np.arange(B) / 179.0
    expected_inside = np.abs(angle_deg) <= fov / 2
    assert expected_inside.sum() == fov
    assert np.array_equal(np.flatnonzero(expected_inside), np.arange(90 - fov // 2, 90 + fov // 2))

    wrapped = SensorMalfunction(make_env(obs_format), fov)
    np.testing.assert_array_equal(wrapped.inside, expected_inside)
    raw = make_env(obs_format)
    n_checked = 0
    for obs_r, obs_w in lockstep(raw, wrapped, seed=fov, n_steps=5):
        for a in obs_r:
            s_r, s_w = scan_of(obs_r[a], raw), scan_of(obs_w[a], wrapped)
            assert s_w.shape == (B,) and s_w.dtype == np.float32
            np.testing.assert_array_equal(s_w[expected_inside], s_r[expected_inside])
            assert np.all(s_w[~expected_inside] == np.float32(0.1))
            # the beams outside did see something else: the fill is the wrapper's doing
            assert np.any(s_r[~expected_inside] != np.float32(0.1))
            if obs_format == "flat":
                rest = np.ones(B + 4, bool)
                rest[:B] = False
                np.testing.assert_array_equal(obs_w[a][rest], obs_r[a][rest])
            else:
                np.testing.assert_array_equal(obs_w[a]["goal"], obs_r[a]["goal"])
                np.testing.assert_array_equal(obs_w[a]["velocity"], obs_r[a]["velocity"])
            assert wrapped.observation_space(a).contains(obs_w[a])
            n_checked += 1
    assert n_checked >= 4 * 6


def malfunction_lockstep(kind: str, seed: int = 5, n_steps: int = 12, fov: float = 90.0, **kw):
    """(raw scans, wrapped scans, robot names) per step of a lockstep run, 10 robots."""
    raw = make_env(n_robots=10, n_obstacles=4)
    wrapped = SensorMalfunction(make_env(n_robots=10, n_obstacles=4), fov, kind=kind, **kw)
    steps = []
    for obs_r, obs_w in lockstep(raw, wrapped, seed, n_steps):
        assert obs_r.keys() == obs_w.keys()
        for a in obs_w:
            assert wrapped.observation_space(a).contains(obs_w[a])
        steps.append(({a: scan_of(obs_r[a], raw).astype(np.float64) for a in obs_r},
                      {a: scan_of(obs_w[a], wrapped).astype(np.float64) for a in obs_w}))
    return wrapped.inside, steps


def test_sensor_malfunction_fill_values_of_the_protocol() -> None:
    for fill in (0.1, 0.4, MAX_RANGE):
        inside, steps = malfunction_lockstep("fill", fill_value=fill, n_steps=3)
        for raw, seen in steps:
            for a in raw:
                np.testing.assert_array_equal(seen[a][inside], raw[a][inside])
                assert np.all(seen[a][~inside] == np.float32(fill))


def test_sensor_malfunction_noise_has_the_asked_std_on_the_blind_beams_only() -> None:
    std = 0.2
    inside, steps = malfunction_lockstep("noise", noise_std=std, n_steps=15)
    err = []
    for raw, seen in steps:
        for a in raw:
            np.testing.assert_array_equal(seen[a][inside], raw[a][inside])
            r, s = raw[a][~inside], seen[a][~inside]
            assert np.all((s >= 0) & (s <= MAX_RANGE))
            mid = (r > 1.0) & (r < MAX_RANGE - 1.0)  # clipping 5 std away: negligible
            err.extend(s[mid] - r[mid])
    err = np.asarray(err)
    n = err.size
    assert n > 1000
    assert abs(err.std() / std - 1) < 5 / np.sqrt(2 * n)
    assert abs(err.mean()) < 5 * std / np.sqrt(n)


def test_sensor_malfunction_dropout_loses_returns_at_the_asked_rate() -> None:
    p = 0.3
    inside, steps = malfunction_lockstep("dropout", dropout=p, n_steps=15)
    lost = kept = 0
    for raw, seen in steps:
        for a in raw:
            np.testing.assert_array_equal(seen[a][inside], raw[a][inside])
            r, s = raw[a][~inside], seen[a][~inside]
            # a blind beam reads its true range or max_range (a lost return), nothing else
            assert np.all((s == r) | (s == MAX_RANGE))
            has_return = r < MAX_RANGE
            lost += int((s[has_return] == MAX_RANGE).sum())
            kept += int((s[has_return] == r[has_return]).sum())
    n = lost + kept
    assert n > 1000
    # binomial rate: within 5 standard errors of p
    assert abs(lost / n - p) < 5 * np.sqrt(p * (1 - p) / n)


def test_sensor_malfunction_stuck_beams_keep_their_reading_at_reset() -> None:
    inside, steps = malfunction_lockstep("stuck", n_steps=20)
    first_raw, first_seen = steps[0]
    changed = 0
    for raw, seen in steps:
        for a in raw:
            np.testing.assert_array_equal(seen[a][inside], raw[a][inside])
            np.testing.assert_array_equal(seen[a][~inside], first_raw[a][~inside])
            changed += int(np.any(raw[a][~inside] != first_raw[a][~inside]))
    assert changed > 10  # the world did move: the frozen sector is the wrapper's doing


@pytest.mark.parametrize("kind", ["noise", "dropout"])
def test_sensor_malfunction_random_kinds_repeat_with_the_seed(kind: str) -> None:
    a = malfunction_lockstep(kind, seed=9, n_steps=6)[1]
    b = malfunction_lockstep(kind, seed=9, n_steps=6)[1]
    c = malfunction_lockstep(kind, seed=10, n_steps=6)[1]
    for (_, sa), (_, sb) in zip(a, b):
        for name in sa:
            np.testing.assert_array_equal(sa[name], sb[name])
    assert any(not np.array_equal(sa[n], sc[n]) for (_, sa), (_, sc) in zip(a, c) for n in sa
               if n in sc)


@pytest.mark.parametrize("bad, match", [
    (dict(kind="broken"), r"unknown malfunction kind 'broken'; valid choices: \['fill'"),
    (dict(kind=None), "unknown malfunction kind None"),
    (dict(noise_std=0.0), "noise_std must be a finite number > 0 m, got 0.0"),
    (dict(noise_std=float("nan")), "noise_std must be a finite number"),
    (dict(dropout=0.0), r"dropout must be a finite number in \(0, 1\], got 0.0"),
    (dict(dropout=True), "dropout must be a finite number"),
])
def test_sensor_malfunction_bad_kind_arguments_name_the_value(bad: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        SensorMalfunction(make_env(), 90.0, **bad)


# ------------------------------------------------------------------------------------ LidarNoise
def collect_noise(std: float, dropout: float, dropout_value: float | None, seed: int = 0,
                  n_steps: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Raw and noisy scans (n, B) over a short lockstep run of 10 robots in a walled room."""
    raw = make_env(n_robots=10, n_obstacles=4)
    wrapped = LidarNoise(make_env(n_robots=10, n_obstacles=4), std, dropout, dropout_value)
    raws, noisy = [], []
    for obs_r, obs_w in lockstep(raw, wrapped, seed, n_steps):
        for a in obs_r:
            raws.append(scan_of(obs_r[a], raw))
            noisy.append(scan_of(obs_w[a], wrapped))
            assert wrapped.observation_space(a).contains(obs_w[a])
    return np.array(raws, np.float64), np.array(noisy, np.float64)


def test_lidar_noise_has_the_asked_std_on_beams_with_a_return() -> None:
    std = 0.05
    raw, noisy = collect_noise(std, 0.0, None)
    mid = (raw > 0.5) & (raw < MAX_RANGE - 0.5)  # clipping 10 std away: negligible
    err = (noisy - raw)[mid]
    n = err.size
    assert n > 2000
    # sample std of n Gaussians: relative standard error 1 / sqrt(2 n); allow 5 of them
    assert abs(err.std() / std - 1) < 5 / np.sqrt(2 * n)
    assert abs(err.mean()) < 5 * std / np.sqrt(n)
    assert np.all((noisy >= 0) & (noisy <= MAX_RANGE))
    # no return, no range to perturb: those beams keep reading max_range
    no_return = raw == MAX_RANGE
    assert no_return.sum() > 100
    assert np.all(noisy[no_return] == MAX_RANGE)


def test_lidar_noise_drops_beams_at_the_asked_rate() -> None:
    p = 0.2
    raw, noisy = collect_noise(0.0, p, dropout_value=0.0)
    dropped = noisy == 0.0
    n = dropped.size
    assert abs(dropped.mean() - p) < 5 * np.sqrt(p * (1 - p) / n)
    np.testing.assert_array_equal(noisy[~dropped], raw[~dropped])  # std 0: the rest untouched
    # default dropout_value: a dropped beam reads max_range, as a LiDAR without a return
    _, all_dropped = collect_noise(0.0, 1.0, None, n_steps=1)
    assert np.all(all_dropped == MAX_RANGE)


def test_lidar_noise_seeding() -> None:
    # circle without jitter: the same world for every seed, so only the noise can differ
    def episode(env, seed):
        obs, _ = env.reset(seed=seed)
        scans = [np.stack([scan_of(o, env) for o in obs.values()])]
        for _ in range(3):
            obs, *_ = env.step({a: np.array([0.5, 0.0], np.float32) for a in env.agents})
            scans.append(np.stack([scan_of(o, env) for o in obs.values()]))
        return np.array(scans)

    def make():
        return LidarNoise(make_env(scenario="circle", n_robots=6), 0.05, 0.1)

    a, b = make(), make()
    first = episode(a, 7)
    np.testing.assert_array_equal(first, episode(b, 7))  # same seed, same noise
    assert not np.array_equal(first, episode(b, 8))  # another seed, other noise
    np.testing.assert_array_equal(first, episode(a, 7))  # reseeding restarts the stream
    assert not np.array_equal(first, episode(a, None))  # no seed: the stream goes on
    raw = make_env(scenario="circle", n_robots=6)
    assert np.array_equal(episode(raw, 7), episode(raw, 8))  # the world itself is seed-free
    # never seeded: the noise derives from the seed the env drew itself, so it can be replayed
    c = make()
    unseeded = episode(c, None)
    np.testing.assert_array_equal(unseeded, episode(make(), c.unwrapped.np_random_seed))


# ----------------------------------------------------------------------------------- ScanHistory
@pytest.mark.parametrize("obs_format", FORMATS)
@pytest.mark.parametrize("T", [1, 4])
def test_scan_history_holds_the_last_T_scans_and_velocities(obs_format: str, T: int) -> None:
    raw, wrapped = make_env(obs_format), ScanHistory(make_env(obs_format), T)
    layout = wrapped.obs_layout
    past: dict[str, list] = {}
    for obs_r, obs_w in lockstep(raw, wrapped, seed=5, n_steps=12):
        assert obs_r.keys() == obs_w.keys()
        for a in obs_r:
            o_r, o_w = obs_r[a], obs_w[a]
            vel_r = o_r["velocity"] if obs_format == "dict" else o_r[raw.obs_layout["velocity"]]
            history = past.setdefault(a, [])
            history.append((scan_of(o_r, raw).copy(), vel_r.copy()))
            # documented: at reset the history is T copies of the first scan and velocity
            want = [history[0]] * max(0, T - len(history)) + history[-T:]
            want_scans = np.stack([s for s, _ in want])
            want_vels = np.stack([v for _, v in want])
            if obs_format == "dict":
                got_scans, got_vels = o_w["scan_history"], o_w["velocity_history"]
                for key in o_r:
                    np.testing.assert_array_equal(o_w[key], o_r[key])
            else:
                got_scans = o_w[layout["scan_history"]].reshape(T, B)
                got_vels = o_w[layout["velocity_history"]].reshape(T, 2)
                tail = slice(layout["scan"].start, None)
                np.testing.assert_array_equal(o_w[tail], o_r)  # the wrapped obs, unchanged
                np.testing.assert_array_equal(got_scans[-1], o_w[layout["scan"]])
            np.testing.assert_array_equal(got_scans, want_scans)
            np.testing.assert_array_equal(got_vels, want_vels)
            assert wrapped.observation_space(a).contains(o_w)
    assert max(len(h) for h in past.values()) > T


def test_scan_history_layout_and_space() -> None:
    wrapped = ScanHistory(make_env(), 3)
    head = 3 * B + 3 * 2
    assert wrapped.obs_layout == {
        "scan_history": slice(0, 3 * B), "velocity_history": slice(3 * B, head),
        "scan": slice(head, head + B), "goal": slice(head + B, head + B + 2),
        "velocity": slice(head + B + 2, head + B + 4),
    }
    space = wrapped.observation_space("robot_0")
    assert space.shape == (head + B + 4,) and space.dtype == np.float32
    assert space is wrapped.observation_space("robot_0") is wrapped.observation_space("robot_3")
    assert wrapped.observation_spaces["robot_1"] is space
    assert np.all(space.high[:3 * B] == MAX_RANGE)
    np.testing.assert_array_equal(space.low[3 * B:head], [0.0, -1.0] * 3)
    d = ScanHistory(make_env("dict"), 3).observation_space("robot_0")
    assert d["scan_history"].shape == (3, B) and d["velocity_history"].shape == (3, 2)
    with pytest.raises(KeyError, match="robot_9"):
        wrapped.observation_space("robot_9")


# ------------------------------------------------------------------------ the PettingZoo checkers
def full_stack(obs_format: str, **kwargs):
    env = make_env(obs_format, **kwargs)
    return ScanHistory(SensorMalfunction(LidarNoise(env, 0.03, 0.05), 90.0), 3)


@pytest.mark.parametrize("obs_format", FORMATS)
def test_the_wrappers_compose(obs_format: str) -> None:
    raw, wrapped = make_env(obs_format), full_stack(obs_format)
    blind = ~SensorMalfunction(make_env(), 90.0).inside
    for obs_r, obs_w in lockstep(raw, wrapped, seed=9, n_steps=6):
        for a in obs_r:
            if obs_format == "dict":
                history = obs_w[a]["scan_history"]
            else:
                history = obs_w[a][wrapped.obs_layout["scan_history"]].reshape(3, B)
            # noise first, then the malfunction: blind beams read exactly the fill value
            assert np.all(history[:, blind] == np.float32(0.1))
            np.testing.assert_array_equal(history[-1], scan_of(obs_w[a], wrapped))
            seen, true = history[-1][~blind], scan_of(obs_r[a], raw)[~blind]
            assert np.any(seen != true)  # and the beams it keeps are noisy


def test_sensor_wrappers_over_normalized_observations() -> None:
    """Over ``normalize_obs=True`` the wrappers work in metres and give back units of max_range:
    the stack's scans are the metre stack's divided by ``max_range``."""
    metres = full_stack("flat")
    units = full_stack("flat", normalize_obs=True)
    assert units.observation_space("robot_0").high[units.obs_layout["scan_history"]].max() == 1.0
    n = 0
    for obs_m, obs_u in lockstep(metres, units, seed=9, n_steps=6):
        for a in obs_m:
            for key in ("scan_history", "scan"):
                sl = units.obs_layout[key]
                np.testing.assert_allclose(obs_u[a][sl], obs_m[a][sl] / MAX_RANGE, rtol=1e-6)
            assert units.observation_space(a).contains(obs_u[a])
            n += 1
    assert n > 4


WRAPPED = {
    "SensorMalfunction": lambda f: SensorMalfunction(make_env(f, max_cycles=60), 120.0),
    "LidarNoise": lambda f: LidarNoise(make_env(f, max_cycles=60), 0.05, 0.1),
    "ScanHistory": lambda f: ScanHistory(make_env(f, max_cycles=60), 3),
    "all_three": lambda f: full_stack(f, max_cycles=60),
}


# api_test's advice that does not apply (as in test_pettingzoo_api.py): a Dict observation is
# not one array. Every other warning fails.
API_TEST_ADVICE = {
    "flat": set(),
    "dict": {"Observation is not a NumPy array",
             "Observation space for each agent probably should be gymnasium.spaces.box or "
             "gymnasium.spaces.discrete"},
}


@pytest.mark.parametrize("name", list(WRAPPED))
@pytest.mark.parametrize("obs_format", FORMATS)
def test_pettingzoo_api(name: str, obs_format: str) -> None:
    env = WRAPPED[name](obs_format)
    # parallel_api_test takes wrappers: it only rejects AEC <-> parallel converters as `unwrapped`
    assert env.unwrapped is not env
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=100)
        api_test(parallel_to_aec(WRAPPED[name](obs_format)), num_cycles=100)
    unexpected = {str(w.message) for w in caught} - API_TEST_ADVICE[obs_format]
    assert not unexpected


@pytest.mark.parametrize("obs_format", FORMATS)
def test_multi_step_determinism_through_wrappers(obs_format: str) -> None:
    def run(env, seed):
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        for _ in range(40):
            if not env.agents:
                break
            obs, rew, *_ = env.step(actions_for(env, rng))
            trace.append((obs, rew))
        return trace

    def same(x, y) -> bool:
        if isinstance(x, dict):
            return x.keys() == y.keys() and all(same(x[k], y[k]) for k in x)
        if isinstance(x, (list, tuple)):
            return len(x) == len(y) and all(same(u, v) for u, v in zip(x, y))
        return np.array_equal(x, y)

    a, b = full_stack(obs_format, n_obstacles=3), full_stack(obs_format, n_obstacles=3)
    first = run(a, 11)
    assert len(first) > 10
    assert same(first, run(b, 11))
    assert same(first, run(a, 11))
    assert not same(first, run(b, 12))


# -------------------------------------------------------------------------- SuperSuit and SB3
def test_supersuit_stack_and_sb3_ppo_learn() -> None:
    import torch
    from stable_baselines3 import PPO

    env = SensorMalfunction(make_env(n_robots=4, max_cycles=80), 90.0)
    env = ss.frame_stack_v1(env, 3)
    env = ss.black_death_v3(env)
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    venv = ss.concat_vec_envs_v1(venv, 1, num_cpus=0, base_class="stable_baselines3")
    assert venv.observation_space.shape == (3 * (B + 4),)
    # SB3VecEnvWrapper.reset(seed=...) calls ConcatVecEnv.seed, which does not exist (SuperSuit
    # 3.11): seed the inner ConcatVecEnv; later unseeded resets go on from its generators.
    venv.venv.reset(seed=0)
    obs = venv.reset()
    assert obs.shape == (4, 3 * (B + 4))
    blind = ~SensorMalfunction(make_env(), 90.0).inside
    for frame in range(3):  # the malfunction reaches every stacked frame (or its zero padding)
        scans = obs[:, frame * (B + 4): frame * (B + 4) + B]
        assert np.all(np.isin(scans[:, blind], [0.0, np.float32(0.1)]))
    assert np.all(obs[:, 2 * (B + 4): 2 * (B + 4) + B][:, blind] == np.float32(0.1))

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a tiny MLP: more threads only contend on a busy machine
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=2, verbose=0)
            before = [p.detach().clone() for p in model.policy.parameters()]
            model.learn(total_timesteps=1000)
    finally:
        torch.set_num_threads(threads)
    after = list(model.policy.parameters())  # PPO learned from the wrapped observations
    assert any(not np.allclose(b.numpy(), a.detach().numpy()) for b, a in zip(before, after))
    venv.close()


# ---------------------------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("fov", [0, -30, 360.5, float("nan"), True, "90"])
def test_sensor_malfunction_rejects_bad_fov(fov) -> None:
    with pytest.raises(ValueError, match=r"effective_fov_deg must be .*in \(0, 360\] degrees, "
                                         r"got "):
        SensorMalfunction(make_env(), fov)


def test_bad_arguments_name_the_value_and_the_valid_range() -> None:
    env = make_env()
    SensorMalfunction(env, 360.0)  # the upper end is valid
    with pytest.raises(ValueError, match=r"effective_fov_deg must be a finite number in \(0, 360\] "
                                         r"degrees, got 0"):
        SensorMalfunction(env, 0)
    with pytest.raises(ValueError, match=r"fill_value must be a finite number in \[0, 4\] m "
                                         r"\(max_range\), got 5.0"):
        SensorMalfunction(env, 90.0, fill_value=5.0)
    with pytest.raises(ValueError, match=r"std must be a finite number in \[0, 1000\] m, got -0.1"):
        LidarNoise(env, -0.1)
    with pytest.raises(ValueError, match=r"std must be a finite number in \[0, 1000\] m, got nan"):
        LidarNoise(env, float("nan"))
    with pytest.raises(ValueError, match=r"dropout must be a finite number in \[0, 1\] \(a "
                                         r"probability\), got 1.5"):
        LidarNoise(env, 0.1, dropout=1.5)
    with pytest.raises(ValueError, match=r"dropout_value must be a finite number in \[0, 4\] m "
                                         r"\(max_range\) or None, got -1.0"):
        LidarNoise(env, 0.1, dropout=0.1, dropout_value=-1.0)
    for T in (0, -2, 2.5, True):
        with pytest.raises(ValueError, match=r"T must be an integer in \[1, 1000\] \(history "
                                             r"length in steps\)"):
            ScanHistory(env, T)


def test_wrong_wrapper_order_is_an_error_that_names_the_right_one() -> None:
    for wrapper in (lambda e: SensorMalfunction(e, 90.0), lambda e: LidarNoise(e, 0.1)):
        for fmt in FORMATS:
            with pytest.raises(ValueError, match=r"apply ScanHistory outside it"):
                wrapper(ScanHistory(make_env(fmt), 2))
        with pytest.raises(ValueError, match=r"inside\) wrappers .* frame_stack_v1"):
            wrapper(ss.frame_stack_v1(make_env(), 3))
    with pytest.raises(ValueError, match=r"frame_stack_v1"):
        ScanHistory(ss.frame_stack_v1(make_env(), 3), 2)
    with pytest.raises(ValueError, match=r"already has a scan history: apply ScanHistory once"):
        ScanHistory(ScanHistory(make_env(), 2), 2)
