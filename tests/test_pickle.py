"""Pickling rebuilds the env from its constructor arguments (``EzPickle``).

A Box2D world cannot be pickled, and SuperSuit's vector envs clone envs with cloudpickle, so a
copy is a fresh env with the same arguments: it must be reset before use and then behaves exactly
like a fresh env.
"""

from __future__ import annotations

import pickle

import cloudpickle
import numpy as np
import pytest

import uncertain_crowd

KWARGS = {"scenario": "random", "n_robots": 4, "n_obstacles": 3, "obstacle_noise_std": 0.02,
          "max_cycles": 50, "obs_format": "dict", "goal_tolerance": 0.2}
SERIALIZERS = {"pickle": (pickle.dumps, pickle.loads),
               "cloudpickle": (cloudpickle.dumps, cloudpickle.loads)}


def actions_for(env, rng: np.random.Generator) -> dict:
    return {a: rng.uniform([0.0, -1.0], [1.0, 1.0]).astype(np.float32) for a in env.agents}


def used_env(**overrides) -> uncertain_crowd.UncertainCrowdEnv:
    env = uncertain_crowd.parallel_env(**{**KWARGS, **overrides})
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(10):
        env.step(actions_for(env, rng))
    return env


def assert_same_tree(x, y) -> None:
    if isinstance(x, dict):
        assert list(x) == list(y)
        for k in x:
            assert_same_tree(x[k], y[k])
    elif isinstance(x, np.ndarray):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    else:
        assert x == y


@pytest.mark.parametrize("serializer", list(SERIALIZERS))
def test_round_trip_behaves_like_a_fresh_env(serializer: str) -> None:
    dumps, loads = SERIALIZERS[serializer]
    original = used_env()
    copy = loads(dumps(original))

    assert type(copy) is uncertain_crowd.UncertainCrowdEnv
    assert copy.world is None and copy.agents == []  # rebuilt, not a snapshot
    with pytest.raises(RuntimeError, match=r"before reset"):
        copy.step({})
    assert copy.possible_agents == original.possible_agents
    assert copy.scenario == original.scenario  # scenario options survive (dataclass equality)
    assert copy.max_cycles == 50 and copy.obs_format == "dict" and copy.goal_tolerance == 0.2
    assert copy.observation_space("robot_0") == original.observation_space("robot_0")

    fresh = uncertain_crowd.parallel_env(**KWARGS)
    obs_copy, infos_copy = copy.reset(seed=11)
    obs_fresh, infos_fresh = fresh.reset(seed=11)
    assert_same_tree(obs_copy, obs_fresh)
    assert_same_tree(infos_copy, infos_fresh)
    rng_a, rng_b = np.random.default_rng(1), np.random.default_rng(1)
    for _ in range(30):
        if not fresh.agents:
            break
        out_copy = copy.step(actions_for(copy, rng_a))
        out_fresh = fresh.step(actions_for(fresh, rng_b))
        for part_copy, part_fresh in zip(out_copy, out_fresh):
            assert_same_tree(part_copy, part_fresh)
    assert copy.num_cycles == fresh.num_cycles > 0

    # the original is untouched by being pickled: it steps on from where it was
    assert original.num_cycles == 10
    if original.agents:
        original.step(actions_for(original, np.random.default_rng(2)))
        assert original.num_cycles == 11


@pytest.mark.parametrize("serializer", list(SERIALIZERS))
def test_round_trip_after_rendering(serializer: str) -> None:
    """A live pygame renderer does not travel; the copy renders its own frames."""
    dumps, loads = SERIALIZERS[serializer]
    original = used_env(render_mode="rgb_array", obs_format="flat")
    frame = original.render()
    copy = loads(dumps(original))
    assert copy.render_mode == "rgb_array" and copy._renderer is None
    copy.reset(seed=3)
    copy_frame = copy.render()
    assert copy_frame.shape == frame.shape and copy_frame.dtype == np.uint8
    original.close()
    copy.close()


def test_aec_form_round_trips() -> None:
    aec = uncertain_crowd.env(scenario="circle", n_robots=3)
    aec.reset(seed=0)
    copy = cloudpickle.loads(cloudpickle.dumps(aec))
    copy.reset(seed=0)
    assert copy.agents == aec.agents
    np.testing.assert_array_equal(copy.observe("robot_1"), aec.observe("robot_1"))
