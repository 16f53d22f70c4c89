"""The fault-aware option: the predictor's sigma combined with per-beam fault evidence, by hand,
in the observer, in a tiny training run, and in a loaded policy; and the detection program on a
tiny grid."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from policies.fault_aware import fault_detector_for, mask_suspect_beams, with_fault_evidence
from policies.mapping import normalised_uncertainty
from policies.observers import PredictorObserver
from policies.predictor import UncertaintyPredictor

N_BEAMS = 24


def test_the_combination_is_the_hand_calculation_and_eq6_reads_the_larger_of_the_two():
    # lo 0.02, hi 0.1: evidence e maps to 0.02 + 0.08 e = [0.02, 0.06, 0.1]
    sigma = np.array([[0.01, 0.05, 0.2]], np.float32)
    evidence = np.array([[0.0, 0.5, 1.0]])
    got = with_fault_evidence(sigma, evidence, 0.02, 0.1)
    np.testing.assert_allclose(got, [[0.02, 0.06, 0.2]], rtol=1e-6)
    # eq. 6's sigma_bar_z: the predictor's [0, 0.375, 1] against e [0, 0.5, 1]: the larger
    bar = normalised_uncertainty(torch.as_tensor(got), 0.02, 0.1).numpy()
    np.testing.assert_allclose(bar, [[0.0, 0.5, 1.0]], atol=1e-6)
    with pytest.raises(ValueError, match=r"same shape, got \(1, 3\) and \(1, 2\)"):
        with_fault_evidence(sigma, evidence[:, :2], 0.02, 0.1)
    with pytest.raises(ValueError, match="sigma_hi > sigma_lo"):
        with_fault_evidence(sigma, evidence, 0.1, 0.1)


def small_env(**kw):
    import uncertain_crowd

    return uncertain_crowd.parallel_env(scenario="circle", n_robots=3, n_beams=N_BEAMS,
                                        radius=1.2, **kw)


def predictor_env_scans():
    """A small calibrated predictor (sigma in [0.02, 0.3]), the small env, its first scans."""
    p = UncertaintyPredictor(n_beams=N_BEAMS, hidden_size=8)
    p.set_calibration(0.02, 0.3)
    p.eval()
    env = small_env()
    obs, _ = env.reset(seed=0)
    return p, env, np.stack([obs[a] for a in env.possible_agents])


def test_the_observer_makes_a_beam_inside_the_robot_fully_uncertain():
    p, env, raw = predictor_env_scans()
    raw[1, 5] = 0.05  # robot 1, beam 5: 5 cm from its centre, inside its 0.12 m radius
    plain = PredictorObserver(p, 3).reset(np.arange(3), raw)
    aware = PredictorObserver(p, 3, fault_detector=fault_detector_for(env)).reset(
        np.arange(3), raw)
    b = N_BEAMS
    # the suspect beam reads no return (the maximum range) in what the predictor and actor read
    assert aware[1, 5] == env.unwrapped.lidar.max_range and plain[1, 5] == pytest.approx(0.05)
    scan_goal_vel = np.ones(b + 4, bool)
    scan_goal_vel[5] = False
    np.testing.assert_array_equal(plain[:, :b + 4][:, scan_goal_vel],
                                  aware[:, :b + 4][:, scan_goal_vel])
    np.testing.assert_array_equal(plain[[0, 2]], aware[[0, 2]])  # the other robots: unchanged
    assert aware[1, -b:][5] == pytest.approx(0.3, rel=1e-6)      # sigma_hi: sigma_bar_z = 1
    with pytest.raises(ValueError, match="fault detector keeps 3 robots of 24 beams; the "
                                         "observer 2 of 24"):
        PredictorObserver(p, 2, fault_detector=fault_detector_for(env))


def test_the_unchanged_mask_hides_a_repeated_suspect_reading_and_keeps_a_changing_one():
    scans = np.array([[0.05, 1.0, 2.0, 3.0]], np.float32)
    previous = np.array([[0.05, 1.3, 2.0, 3.1]], np.float32)
    evidence = np.array([[0.9, 0.9, 0.2, 0.5]])  # suspect: beams 0, 1 and 3 (SUSPECT 0.5)
    np.testing.assert_array_equal(mask_suspect_beams(scans, evidence, 4.0),
                                  [[4.0, 4.0, 2.0, 4.0]])
    # only beam 0 repeats its reading: beams 1 and 3 changed, beam 2 is not suspect
    np.testing.assert_array_equal(mask_suspect_beams(scans, evidence, 4.0, previous),
                                  [[4.0, 1.0, 2.0, 3.0]])
    with pytest.raises(ValueError, match=r"previous scans of shape \(1, 3\) for scans of shape "
                                         r"\(1, 4\)"):
        mask_suspect_beams(scans, evidence, 4.0, previous[:, :3])


def test_the_observer_with_the_unchanged_mask_reads_a_suspect_beam_only_when_it_changes():
    p, env, raw = predictor_env_scans()
    max_range = env.unwrapped.lidar.max_range
    observers = {m: PredictorObserver(p, 3, fault_detector=fault_detector_for(env), fault_mask=m)
                 for m in ("all", "unchanged")}
    raw[1, 5] = 0.05  # inside the robot: suspect from the first scan on, and held
    first = {m: o.reset(np.arange(3), raw) for m, o in observers.items()}
    assert first["all"][1, 5] == first["unchanged"][1, 5] == max_range  # a first scan: masked
    raw[1, 5] = 0.08  # still inside the robot, but a new reading
    second = {m: o.step(np.arange(3), raw) for m, o in observers.items()}
    assert second["all"][1, 5] == max_range and second["unchanged"][1, 5] == pytest.approx(0.08)
    third = {m: o.step(np.arange(3), raw) for m, o in observers.items()}  # the same again
    assert third["all"][1, 5] == third["unchanged"][1, 5] == max_range
    b = N_BEAMS  # the sigma is the same in both: the evidence still makes the beam uncertain
    assert second["unchanged"][1, -b:][5] == pytest.approx(0.3, rel=1e-6)
    with pytest.raises(ValueError, match=r"unknown fault_mask 'some'; valid choices: \['all', "
                                         r"'unchanged'\]"):
        PredictorObserver(p, 3, fault_detector=fault_detector_for(env), fault_mask="some")


def test_a_fault_aware_run_trains_saves_and_loads_with_its_detector(tmp_path):
    from policies.learned import LearnedPolicy, load_policy
    from trainers.sac.config import resolve_config
    from trainers.sac.trainer import train

    torch.manual_seed(0)  # only to draw this test predictor's weights
    pred = UncertaintyPredictor(n_beams=N_BEAMS, hidden_size=8)
    pred.set_calibration(0.02, 0.5)
    path = pred.save(tmp_path / "predictor.pt")
    cfg = resolve_config("quick", policy="uncertainty", predictor=str(path),
                         fault_evidence=True, fault_mask="unchanged", speed_cap_gain=1.0,
                         mean_reads_uncertainty=False,
                         scenario="circle", n_robots=3, max_cycles=20, episodes=2,
                         env_options={"n_beams": N_BEAMS, "radius": 1.2}, buffer_size=2000,
                         batch_size=16, utd=0.2, learning_starts=20, random_transitions=20,
                         conv_channels=4, fc_sizes=(16, 8), eval_every=2, eval_episodes=0,
                         checkpoint_every=1, torch_threads=1)
    run = train(cfg, tmp_path / "run").run_dir
    saved = json.loads((run / "config.json").read_text())
    assert saved["fault_evidence"] is True and saved["fault_mask"] == "unchanged"
    actor, _ = load_policy(run / "policy.pt")
    assert actor.fault_evidence is True and actor.config()["fault_evidence"] is True
    assert actor.fault_mask == "unchanged"
    policy = LearnedPolicy(actor, pred)
    env = small_env()
    obs, _ = env.reset(seed=1)
    policy.reset(env, seed=1)
    assert policy._observer.fault_detector is not None
    assert policy._observer.fault_mask == "unchanged"
    assert set(policy.act(obs, env)) == set(env.agents)


def test_the_baseline_refuses_the_fault_evidence():
    from trainers.sac.config import resolve_config

    with pytest.raises(ValueError, match="--fault-evidence is for --policy uncertainty"):
        resolve_config("quick", policy="baseline", fault_evidence=True)


def test_the_fault_mask_needs_the_fault_evidence_and_is_one_of_the_masks():
    from policies.actors import UncertaintyAwareActor
    from trainers.sac.config import resolve_config

    with pytest.raises(ValueError, match="--fault-mask unchanged is for --fault-evidence True"):
        resolve_config("quick", policy="uncertainty", predictor="p.pt", fault_mask="unchanged")
    with pytest.raises(ValueError, match=r"unknown fault_mask 'frozen'; valid choices: \['all', "
                                         r"'unchanged'\]"):
        resolve_config("quick", policy="uncertainty", predictor="p.pt", fault_evidence=True,
                       fault_mask="frozen")
    with pytest.raises(ValueError, match="fault_mask 'unchanged' needs fault_evidence=True"):
        UncertaintyAwareActor(n_beams=N_BEAMS, fault_mask="unchanged")


def test_a_policy_file_from_before_the_option_masks_every_suspect_beam():
    from pathlib import Path

    from policies.learned import load_policy

    study = Path(__file__).parents[1] / "results/study/ten_seeds/uncertainty_fault_aug-seed0"
    actor, _ = load_policy(study / "policy.pt")
    assert "fault_mask" not in torch.load(study / "policy.pt", weights_only=False)["config"]
    assert actor.fault_evidence is True and actor.fault_mask == "all"


def test_detect_faults_writes_its_tables_on_a_tiny_grid(tmp_path):
    from trainers.evaluation.fault_detection import DetectFaultsArgs, main

    args = DetectFaultsArgs(out=tmp_path / "df", seeds=(5,), malfunctions=("fill0.1", "stuck"),
                            fovs_deg=(90.0,), n_robots=4, steps=30, predictor=None)
    main(args)
    report = (tmp_path / "df" / "REPORT.md").read_text()
    assert "| evidence |" in report and "stuck_return" in report and "stuck_max" in report
    rows = (tmp_path / "df" / "detectors.csv").read_text().splitlines()
    header = rows[0].split(",")
    fill = dict(zip(header, next(r.split(",") for r in rows[1:]
                                 if r.startswith("evidence,fill0.1,"))))
    # a 0.1 m fill lies inside the robot: the evidence flags every changed beam at once
    assert float(fill["auroc"]) > 0.99 and float(fill["tpr"]) == 1.0
    # resumable: the cells are kept, a second call rewrites the same tables
    main(args)
    assert (tmp_path / "df" / "REPORT.md").read_text() == report


def test_changed_steps_marks_the_live_robot_steps_whose_reading_the_fault_moved():
    from trainers.evaluation.fault_detection import Lockstep, changed_steps

    t, n, b = 3, 2, 4
    healthy = np.full((t, n, b), 4.0)
    healthy[2, 1] = np.nan                       # robot 1 has ended by step 2
    faulty = healthy.copy()
    faulty[0, 0, 3] = 3.85                       # a change of 0.15 m: below the 0.2 m threshold
    faulty[1, 1, 0] = 0.1                        # a change of 3.9 m
    faulty[2, 0, :] = 3.7                        # 0.3 m on every beam
    run = Lockstep(healthy, faulty, np.zeros((t, n, 2)), np.ones(b, bool),
                   np.linspace(-1, 1, b), 4.0, 0.12)
    # flattened per step over the live robots: (0,0) (0,1) (1,0) (1,1) (2,0)
    assert changed_steps(run, 0.2).tolist() == [False, False, False, True, True]
    assert changed_steps(run, 0.1).tolist() == [True, False, False, True, True]


def test_detect_faults_reports_the_actor_input_on_changed_robot_steps(tmp_path):
    from trainers.evaluation.fault_detection import DetectFaultsArgs, main

    torch.manual_seed(0)  # only to draw this test predictor's weights
    pred = UncertaintyPredictor(n_beams=180, hidden_size=8)
    pred.set_calibration(0.02, 0.5)
    args = DetectFaultsArgs(out=tmp_path / "df", seeds=(5,), malfunctions=("fill0.1",),
                            fovs_deg=(90.0,), n_robots=4, steps=20,
                            predictor=pred.save(tmp_path / "predictor.pt"))
    main(args)
    rows = (tmp_path / "df" / "actor_input.csv").read_text().splitlines()
    header = rows[0].split(",")
    got = {r["form"]: r for r in (dict(zip(header, line.split(","))) for line in rows[1:])}
    # a 0.1 m fill changes a blind beam of every robot at every step (open space reads 4 m)
    assert all(float(r["changed_share"]) == 1.0 for r in got.values())
    assert all(r["auroc_log_std_changed"] == r["auroc_log_std"] for r in got.values())
    assert "share of robot-steps changed | 1.00" in (tmp_path / "df" / "REPORT.md").read_text()
