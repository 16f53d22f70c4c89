"""SuperSuit's vector conversion and Stable-Baselines3 on top of it.

The chain is ``black_death_v3`` (robots end at different times) -> ``pettingzoo_env_to_vec_env_v1``
-> ``concat_vec_envs_v1(..., base_class="stable_baselines3")``. Known upstream behaviour
(SuperSuit 3.11, SB3 2.9): the SB3 model must not get ``seed=`` (``ConcatVecEnv`` has no
``seed``, and neither does the SB3 wrapper's ``reset(seed=)`` work), so the inner vector env's
``reset(seed=)`` seeds every copy of the env (copy ``i`` gets ``seed + i``), and
``model.action_space.seed`` SB3's random first actions; and ``black_death_v3`` of SuperSuit 3.11
ends an episode one phantom step late, stepping the env once with no live robot.
"""

from __future__ import annotations

import numpy as np
import pytest
import supersuit as ss

import uncertain_crowd

N_ROBOTS = 3  # small robot counts keep this fast; the LiDAR keeps its default 180 beams


def make_vec_env(num_vec_envs: int, num_cpus: int, **env_kwargs):
    kwargs = {"scenario": "random", "n_robots": N_ROBOTS, **env_kwargs}
    env = ss.black_death_v3(uncertain_crowd.parallel_env(**kwargs))
    vec = ss.pettingzoo_env_to_vec_env_v1(env)
    return ss.concat_vec_envs_v1(vec, num_vec_envs, num_cpus=num_cpus,
                                 base_class="stable_baselines3")


def run(venv, seed: int, n_steps: int):
    """Seed through the inner vector env, then step with seeded random actions."""
    rng = np.random.default_rng(seed)
    obs, _ = venv.venv.reset(seed=seed)
    trace = [obs]
    for _ in range(n_steps):
        actions = rng.uniform([0.0, -1.0], [1.0, 1.0], (venv.num_envs, 2)).astype(np.float32)
        obs, rewards, dones, infos = venv.step(actions)
        assert obs.shape == (venv.num_envs, 184) and obs.dtype == np.float32
        assert rewards.shape == dones.shape == (venv.num_envs,)
        assert np.all(np.isfinite(rewards)) and len(infos) == venv.num_envs
        trace += [obs, rewards, dones]
    return trace


def test_vec_env_spaces() -> None:
    venv = make_vec_env(num_vec_envs=2, num_cpus=0)
    try:
        assert venv.num_envs == 2 * N_ROBOTS
        env = uncertain_crowd.parallel_env(scenario="random", n_robots=N_ROBOTS)
        assert venv.observation_space == env.observation_space("robot_0")
        assert venv.action_space == env.action_space("robot_0")
        assert venv.render_mode is None
    finally:
        venv.close()


def test_in_process_and_two_processes_agree() -> None:
    """Both run, and the same seed gives the same transitions in-process and in 2 processes
    (SuperSuit gives copy ``i`` the seed ``seed + i`` in both)."""
    in_process = make_vec_env(num_vec_envs=2, num_cpus=0)
    two_procs = make_vec_env(num_vec_envs=2, num_cpus=2)
    try:
        assert type(two_procs.venv).__name__ == "ProcConcatVec"
        a = run(in_process, seed=4, n_steps=150)
        b = run(two_procs, seed=4, n_steps=150)
    finally:
        in_process.close()
        two_procs.close()
    assert sum(d.sum() for d in a[3::3]) > 0  # episodes ended and auto-reset within the run
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    # the two copies of the env are seeded differently: different first observations
    assert not np.array_equal(a[0][:N_ROBOTS], a[0][N_ROBOTS:])


def test_black_death_episode_end() -> None:
    """Every robot truncates at ``max_cycles``; the vector env reports all rows done together, at
    ``max_cycles`` or (SuperSuit 3.11's phantom step) one step later, then starts a new episode."""
    max_cycles = 5
    venv = make_vec_env(num_vec_envs=1, num_cpus=0, scenario="circle", max_cycles=max_cycles)
    try:
        venv.venv.reset(seed=0)
        stop = np.zeros((venv.num_envs, 2), np.float32)  # nobody moves: nobody collides
        first_done = None
        for t in range(1, max_cycles + 3):
            obs, _, dones, _ = venv.step(stop)
            assert dones.all() or not dones.any()
            if dones.all():
                first_done = t
                break
        assert first_done in (max_cycles, max_cycles + 1)
        inner = venv.venv.vec_envs[0].par_env.unwrapped
        assert inner.num_cycles == 0 and inner.agents == inner.possible_agents  # auto-reset
        # the observation after the done is the new episode's first one, not black-death zeros
        assert np.all(obs[:, :180] > 0)
    finally:
        venv.close()


def test_env_accepts_the_phantom_step() -> None:
    """What ``black_death_v3`` 3.11 does after the last robot ended: ``step({})``."""
    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=2, max_cycles=2)
    env.reset(seed=0)
    stop = np.zeros(2, np.float32)
    for _ in range(2):
        env.step({a: stop for a in env.agents})
    assert env.agents == []
    assert env.step({}) == ({}, {}, {}, {}, {})


@pytest.fixture
def one_torch_thread():
    """A tiny MLP gains nothing from intra-op threads; on a shared 2-core machine two threads made
    ``learn(1000)`` 12-20 s instead of 0.5-0.7 s."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.mark.parametrize("num_cpus", [0, 2])
def test_sb3_ppo_learns(num_cpus: int, one_torch_thread) -> None:
    import torch
    from stable_baselines3 import PPO

    venv = make_vec_env(num_vec_envs=2, num_cpus=num_cpus)
    try:
        venv.venv.reset(seed=0)  # seed the env, not the model (see the module docstring)
        model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=2, device="cpu",
                    verbose=0)
        before = [p.detach().clone() for p in model.policy.parameters()]
        model.learn(1000)
        # PPO updated the policy from what the vector env returned (learn(1000) always ends
        # with num_timesteps >= 1000: that proves nothing)
        after = list(model.policy.parameters())
        assert any(not torch.equal(b, a.detach()) for b, a in zip(before, after))
        obs = venv.reset()
        actions, _ = model.predict(obs, deterministic=True)
        assert actions.shape == (venv.num_envs, 2) and np.all(np.isfinite(actions))
        values = model.policy.predict_values(model.policy.obs_to_tensor(obs)[0])
        assert np.all(np.isfinite(values.detach().numpy()))
    finally:
        venv.close()
