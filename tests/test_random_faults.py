"""Sensor-fault augmentation: RandomSensorFaults draws a malfunction per episode from its own
seeded generator, and within an episode is exactly SensorMalfunction with the drawn values."""

from __future__ import annotations

import numpy as np
import pytest

import uncertain_crowd
from uncertain_crowd.wrappers import RandomSensorFaults, SensorMalfunction


def make(**kw):
    return uncertain_crowd.parallel_env(scenario="sensor_malfunction", n_robots=4, **kw)


def rollout(env, seed: int, steps: int = 5) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    out = [np.stack(list(obs.values()))]
    for _ in range(steps):
        obs = env.step({a: np.array([0.5, 0.2], np.float32) for a in env.agents})[0]
        out.append(np.stack(list(obs.values())))
    return np.concatenate(out)


def test_each_episode_is_the_drawn_sensor_malfunction():
    seen = set()
    for seed in range(12):
        aug = RandomSensorFaults(make(), probability=0.8)
        got = rollout(aug, seed)
        if aug.current is None:
            np.testing.assert_array_equal(got, rollout(make(), seed))
            continue
        kind, fov, fill = aug.current
        seen.add(kind)
        ref = SensorMalfunction(make(), fov, kind=kind, **({} if fill is None else
                                                           {"fill_value": fill}))
        np.testing.assert_array_equal(got, rollout(ref, seed))
    assert len(seen) >= 3  # several kinds were drawn


def test_the_draws_repeat_with_the_seed_and_follow_the_options():
    a = RandomSensorFaults(make(), kinds=("fill", "noise"))
    b = RandomSensorFaults(make(), kinds=("fill", "noise"))
    draws = []
    for seed in range(20):
        a.reset(seed=seed)
        b.reset(seed=seed)
        assert a.current == b.current
        draws.append(a.current)
    faulty = [d for d in draws if d is not None]
    assert 0 < len(faulty) < 20
    assert {d[0] for d in faulty} <= {"fill", "noise"}
    assert all(60.0 <= d[1] <= 150.0 for d in faulty)
    assert all(0.1 <= d[2] <= 4.0 for d in faulty if d[0] == "fill")
    never = RandomSensorFaults(make(), probability=0.0)
    for seed in range(5):
        never.reset(seed=seed)
        assert never.current is None


def test_bad_options_are_named():
    with pytest.raises(ValueError, match=r"unknown malfunction kind\(s\) \['smoke'\]"):
        RandomSensorFaults(make(), kinds=("smoke",))
    with pytest.raises(ValueError, match="probability"):
        RandomSensorFaults(make(), probability=1.5)
    with pytest.raises(ValueError, match=r"fov_range must lie in \(0, 360\]"):
        RandomSensorFaults(make(), fov_range=(0.0, 90.0))


def test_training_with_fault_augmentation(tmp_path):
    from trainers.sac.config import resolve_config
    from trainers.sac.trainer import Trainer

    cfg = resolve_config("quick", policy="baseline", fault_augmentation=("fill", "noise"),
                         scenario="circle", n_robots=3, max_cycles=15, episodes=1,
                         env_options={"n_beams": 24, "radius": 1.2}, buffer_size=1000,
                         batch_size=16, learning_starts=10**6, random_transitions=10,
                         conv_channels=4, fc_sizes=(16, 8), eval_every=1, eval_episodes=0,
                         torch_threads=1)
    trainer = Trainer(cfg, tmp_path / "run")
    assert isinstance(trainer.env, RandomSensorFaults)
    assert trainer.env.kinds == ("fill", "noise")
    trainer.run_episode()
    with pytest.raises(ValueError, match=r"unknown malfunction kind\(s\) \['smoke'\]"):
        resolve_config("quick", policy="baseline", fault_augmentation=("smoke",))
