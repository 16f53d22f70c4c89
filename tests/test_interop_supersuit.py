"""SuperSuit's vector env (in-process and multi-process) and Stable-Baselines3 over
:class:`~uncertain_crowd.wrappers.BlackDeath`, the project's replacement of ``black_death_v3``
(``tests/test_supersuit_sb3.py`` covers SuperSuit's own wrapper).

A robot's row is done in the step the robot ends, with ``TimeLimit.truncated`` on a time-limit
truncation; afterwards it is a zero, absorbing row until the episode ends, and the vector env
resets in the step the last robot ends (no phantom step).
"""

from __future__ import annotations

import numpy as np
import pytest
import supersuit as ss
import torch

import uncertain_crowd
from uncertain_crowd.env import OUTCOME_CODES
from uncertain_crowd.wrappers import BlackDeath

# robot_0 arrives in step 39, robot_1 (half speed) in step 79, robot_2 stands still and is
# truncated at the 100-step limit (the set-up of tests/test_interop_torchrl.py)
CIRCLE = {"scenario": "circle", "n_robots": 3, "max_cycles": 100}
SPEEDS = np.array([[1.0, 0.0], [0.5, 0.0], [0.0, 0.0]], np.float32)


def make_vec_env(num_vec_envs: int, num_cpus: int, **env_kwargs):
    env = BlackDeath(uncertain_crowd.parallel_env(**{**CIRCLE, **env_kwargs}))
    vec = ss.pettingzoo_env_to_vec_env_v1(env)
    return ss.concat_vec_envs_v1(vec, num_vec_envs, num_cpus=num_cpus,
                                 base_class="stable_baselines3")


def test_rows_end_with_their_robot() -> None:
    venv = make_vec_env(1, 0)
    try:
        venv.venv.reset(seed=0)
        done_at = {}
        for t in range(1, 101):
            obs, rewards, dones, infos = venv.step(SPEEDS)
            for i in np.flatnonzero(dones):
                done_at.setdefault(i, (t, infos[i], obs[i], rewards[i]))
            # an ended robot's row afterwards: zeros, reward 0, done, empty info
            for i, (t_end, *_) in done_at.items():
                if t > t_end and t < 100:
                    assert dones[i] and rewards[i] == 0.0 and infos[i] == {}
                    assert not obs[i].any()
        (t0, info0, _, r0), (t1, info1, _, _), (t2, info2, _, _) = (done_at[i] for i in range(3))
        assert (t0, t1, t2) == (39, 79, 100)
        assert r0 == pytest.approx(20.0) and info0["outcome_code"] == OUTCOME_CODES["success"]
        assert "TimeLimit.truncated" not in info0 and "TimeLimit.truncated" not in info1
        # the time limit: flagged, not overwritten by the reset infos, with the last observation
        assert info2["TimeLimit.truncated"] and info2["outcome_code"] == OUTCOME_CODES["stuck"]
        assert info2["terminal_observation"].any()
        inner = venv.venv.vec_envs[0].par_env
        assert inner.unwrapped.num_cycles == 0 and inner.agents == inner.possible_agents
    finally:
        venv.close()


def run(venv, seed: int, n_steps: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    obs, _ = venv.venv.reset(seed=seed)
    trace = [obs]
    for _ in range(n_steps):
        actions = rng.uniform([0.0, -1.0], [1.0, 1.0], (venv.num_envs, 2)).astype(np.float32)
        obs, rewards, dones, _ = venv.step(actions)
        trace += [obs, rewards, dones]
    return trace


def test_two_processes_give_the_in_process_transitions() -> None:
    kwargs = {"scenario": "random", "n_robots": 3, "max_cycles": 40, "normalize_obs": True}
    in_process, two_procs = make_vec_env(2, 0, **kwargs), make_vec_env(2, 2, **kwargs)
    try:
        assert type(two_procs.venv).__name__ == "ProcConcatVec"
        a, b = run(in_process, 3, 90), run(two_procs, 3, 90)
    finally:
        in_process.close()
        two_procs.close()
    assert sum(d.sum() for d in a[3::3]) > 0
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert all(np.all((o >= -1.0) & (o <= 1.0)) for o in a[0::3])  # normalised


def test_sb3_sac_stores_time_limits_as_timeouts() -> None:
    """SB3's replay buffer marks the time-limit rows as timeouts (it bootstraps there) and the
    arrivals and collisions as terminal transitions, row by row as the env's outcome codes say."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    class Outcomes(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.codes: list[list[int]] = []

        def _on_step(self) -> bool:
            self.codes.append([i.get("outcome_code", -1) for i in self.locals["infos"]])
            return True

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    venv = make_vec_env(1, 0, max_cycles=30)
    try:
        venv.venv.reset(seed=0)
        model = SAC("MlpPolicy", venv, learning_starts=1000, buffer_size=1000, device="cpu",
                    policy_kwargs={"net_arch": [8]})
        model.action_space.seed(0)  # SB3's random actions (before learning_starts), seeded
        outcomes = Outcomes()
        model.learn(180, callback=outcomes)  # 60 steps of the 3 robots' rows: 2 episodes
        n = model.replay_buffer.pos
        dones, timeouts = model.replay_buffer.dones[:n], model.replay_buffer.timeouts[:n]
        codes = np.array(outcomes.codes)
        assert codes.shape == dones.shape == (60, 3)
        stuck = codes == OUTCOME_CODES["stuck"]
        assert stuck.sum() >= 1  # the time limit (30 steps) truncates a robot
        np.testing.assert_array_equal(timeouts > 0, stuck)
        # done: the step a robot ends, and its absorbing rows after (empty infos) until the
        # episode ends at the time limit
        np.testing.assert_array_equal(dones > 0, codes != OUTCOME_CODES["running"])
        assert np.all(dones[[29, 59]] == 1)
    finally:
        venv.close()
        torch.set_num_threads(before)
