"""``dataset_summary``: the small JSON description of a collection, checked against a count made
trajectory by trajectory."""

from __future__ import annotations

import json

import numpy as np
import pytest

from trainers.common.env_spec import EnvSpec
from trainers.predictor.collect import CollectArgs, collect
from trainers.predictor.dataset import HIT_CLASSES, TrajectoryDataset, dataset_summary, hit_classes
from uncertain_crowd.core.lidar import HitKind
from uncertain_crowd.env import OUTCOME_CODES


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> TrajectoryDataset:
    root = tmp_path_factory.mktemp("summary") / "d"
    env = EnvSpec("random", n_robots=3, max_cycles=30,
                  env_options={"world_size": 6.0, "min_start_goal_distance": 2.0, "n_beams": 24,
                               "n_obstacles": 3, "obstacle_noise_std": 0.2})
    collect(CollectArgs(out=root, env=env, policies=("goal_seeker",), episodes=3,
                        episodes_per_shard=2, progress=False))
    return TrajectoryDataset(root)


def test_summary_counts_match_a_loop_over_trajectories(dataset):
    s = json.loads(json.dumps(dataset_summary(dataset)))  # JSON-ready
    trajs = [dataset.trajectory(j) for j in range(len(dataset))]
    hits = np.concatenate([t["hits"] for t in trajs])
    assert s["n_trajectories"] == len(trajs) == 9 and s["n_episodes"] == 3
    assert s["n_steps"] == sum(len(t["scans"]) for t in trajs) == s["hits"]["n_steps_counted"]
    assert s["trajectory_length"]["max"] == max(len(t["scans"]) for t in trajs)
    cls = hit_classes(hits)
    for k, name in enumerate(HIT_CLASSES):
        assert s["hits"]["classes"][name] == pytest.approx(np.mean(cls == k))
    for kind in HitKind:
        assert s["hits"]["kinds"][kind.name.lower()] == pytest.approx(
            np.mean((hits & 0x7F) == kind))
    assert s["hits"]["classes"]["noisy"] > 0  # the noisy obstacles were seen
    codes = dataset.trajectories["outcome"]
    for name, code in OUTCOME_CODES.items():
        assert s["outcomes"][name] == int(np.sum(codes == code))
    assert s["outcomes_by_policy"]["goal_seeker"] == s["outcomes"]
    held = dataset.held_out
    assert (s["split"]["train_trajectories"], s["split"]["held_out_trajectories"]) == (
        int((~held).sum()), int(held.sum()))


def test_summary_step_sample(dataset):
    n = dataset_summary(dataset)["n_steps"]
    a = dataset_summary(dataset, max_steps=20, seed=1)
    assert a["hits"]["n_steps_counted"] == 20
    assert sum(a["hits"]["classes"].values()) == pytest.approx(1.0)
    assert a == dataset_summary(dataset, max_steps=20, seed=1)
    assert dataset_summary(dataset, max_steps=n + 5)["hits"]["n_steps_counted"] == n
    with pytest.raises(ValueError, match="max_steps"):
        dataset_summary(dataset, max_steps=-1)
