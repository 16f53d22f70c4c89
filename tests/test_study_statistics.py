"""The study's few-seed statistics (rliable) against hand calculations, and the verdicts they
give on made-up cells."""

from __future__ import annotations

import numpy as np
import pytest

from trainers.study.config import StudyArgs
from trainers.study.few_seeds import aggregates, improvement, iqm, roles, verdicts


def test_iqm_is_the_mean_of_the_middle_half():
    # 8 values sorted: 0.0 0.1 0.2 0.5 0.6 0.7 0.9 1.0; the middle half 0.2 0.5 0.6 0.7
    m = np.array([[0.9, 0.0], [0.5, 1.0], [0.1, 0.6], [0.2, 0.7]])
    point, lo, hi = iqm(m)
    assert point == pytest.approx((0.2 + 0.5 + 0.6 + 0.7) / 4)
    assert lo <= point <= hi
    # a constant matrix has a point interval
    assert iqm(np.full((5, 2), 0.8)) == pytest.approx((0.8, 0.8, 0.8))


def test_probability_of_improvement_counts_wins_and_half_ties():
    # one cell, x = [1.0, 0.5], y = [0.5, 0.0]: pairs (1>.5, 1>0, .5=.5, .5>0) = (3 + 0.5) / 4
    x, y = np.array([[1.0], [0.5]]), np.array([[0.5], [0.0]])
    point, lo, hi = improvement(x, y)
    assert point == pytest.approx(3.5 / 4)
    assert 0.0 <= lo <= point <= hi <= 1.0
    assert improvement(y, y)[0] == pytest.approx(0.5)


def cells(rates: dict[str, list[float]], cell: str) -> dict:
    return {(v, s, cell): {"rates": {"success": {"rate": r}}}
            for v, per_seed in rates.items() for s, r in enumerate(per_seed)}


def test_the_verdicts_follow_the_targets():
    args = StudyArgs(seeds=(0, 1, 2, 3, 4), variants=("baseline", "baseline_aug",
                                                   "uncertainty_fault"),
                     malfunctions=("stuck", "noise"), fovs_deg=(90.0,), generalisation=())
    data = {"cells": {
        **cells({"baseline": [0.96] * 5, "baseline_aug": [0.97] * 5,
                 "uncertainty_fault": [0.99] * 5}, "full"),
        # stuck: baseline 50 %, fault-aware 80 % on every seed (+30 points, P = 1)
        **cells({"baseline": [0.5] * 5, "baseline_aug": [0.9] * 5,
                 "uncertainty_fault": [0.8] * 5}, "stuck-fov90"),
        # noise: the fault-aware variant only 5 points ahead
        **cells({"baseline": [0.6] * 5, "baseline_aug": [0.9] * 5,
                 "uncertainty_fault": [0.65] * 5}, "noise-fov90"),
    }}
    lines = verdicts(args, aggregates(args, data))
    text = "\n".join(lines)
    assert lines[0].startswith("- No clean cost") and "holds" in lines[0]
    assert "- Resilience, uncertainty_fault, stuck at 90 deg: holds (+30.0 points" in text
    assert "- Resilience, uncertainty_fault, noise at 90 deg: fails (+5.0 points" in text
    # baseline_aug saw noise (fill and noise) but not stuck beams: only stuck is compared,
    # and the fault-aware variant is 10 points below it there
    assert ("- Against baseline_aug on a fault it never saw, uncertainty_fault, stuck at 90 deg:"
            " fails (-10.0 points)") in text
    assert "never saw, uncertainty_fault, noise" not in text
    del data["cells"]["uncertainty_fault", 3, "stuck-fov90"]
    assert "stuck at 90 deg: not measured" in "\n".join(verdicts(args, aggregates(args, data)))


def test_the_intervals_are_rliables_own_bootstrap():
    # rliable's get_interval_estimates (arch's stratified bootstrap, percentile method) on the
    # same matrices: the same points, intervals equal up to resampling noise
    import warnings

    from rliable import library as rly
    from rliable import metrics

    rng = np.random.default_rng(3)
    x, y = rng.uniform(0.4, 1.0, (6, 2)), rng.uniform(0.2, 0.9, (6, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        p_iqm, ci_iqm = rly.get_interval_estimates(
            {"x": x}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=2000,
            random_state=np.random.RandomState(0))
        p_poi, ci_poi = rly.get_interval_estimates(
            {"xy": [x, y]}, metrics.probability_of_improvement, reps=2000,
            random_state=np.random.RandomState(0))
    ours = iqm(x)
    assert ours[0] == pytest.approx(float(np.ravel(p_iqm["x"])[0]))
    np.testing.assert_allclose(ours[1:], np.ravel(ci_iqm["x"]), atol=0.03)
    ours = improvement(x, y)
    assert ours[0] == pytest.approx(float(np.ravel(p_poi["xy"])[0]))
    np.testing.assert_allclose(ours[1:], np.ravel(ci_poi["xy"]), atol=0.05)


def test_one_seed_decides_nothing():
    args = StudyArgs(seeds=(0,), variants=("baseline", "uncertainty_fault"),
                     malfunctions=("stuck",), fovs_deg=(90.0,), generalisation=())
    data = {"cells": {**cells({"baseline": [0.96], "uncertainty_fault": [0.99]}, "full"),
                      **cells({"baseline": [0.5], "uncertainty_fault": [0.8]}, "stuck-fov90")}}
    text = "\n".join(verdicts(args, aggregates(args, data)))
    assert ("- Resilience, uncertainty_fault, stuck at 90 deg: one seed, undecided (it would "
            "read 'holds') (+30.0 points") in text


def test_a_fault_aware_variant_trained_with_augmentation_is_not_an_augmented_baseline():
    args = StudyArgs(seeds=tuple(range(5)), variants=("baseline", "baseline_aug",
                                                      "uncertainty_fault_aug"),
                     malfunctions=("stuck",), fovs_deg=(90.0,), generalisation=())
    assert roles(args) == ("baseline", ["uncertainty_fault_aug"], ["baseline_aug"])
    data = {"cells": {**cells({"baseline": [0.9] * 5, "baseline_aug": [0.7] * 5,
                               "uncertainty_fault_aug": [0.8] * 5}, "stuck-fov90")}}
    text = "\n".join(verdicts(args, aggregates(args, data)))
    # compared with the augmented baseline on the unseen stuck beams, never with itself
    assert ("- Against baseline_aug on a fault it never saw, uncertainty_fault_aug, stuck at 90 "
            "deg: holds (+10.0 points)") in text
    assert "Against uncertainty_fault_aug" not in text


def test_fewer_than_five_seeds_decide_no_verdict():
    # two seeds: the stratified bootstrap's interval of P(> baseline) collapses to [1.00, 1.00]
    args = StudyArgs(seeds=(0, 1), variants=("baseline", "uncertainty_fault"),
                     malfunctions=("stuck",), fovs_deg=(90.0,), generalisation=())
    data = {"cells": {**cells({"baseline": [0.5, 0.5], "uncertainty_fault": [0.8, 0.8]},
                              "stuck-fov90")}}
    text = "\n".join(verdicts(args, aggregates(args, data)))
    assert ("- Resilience, uncertainty_fault, stuck at 90 deg: 2 seeds, undecided (it would "
            "read 'holds') (+30.0 points over the baseline, P(> baseline) 1.00 [1.00, 1.00])"
            ) in text
    assert "holds (" not in text.replace("read 'holds') (", "")


def test_a_study_without_the_plain_baseline_compares_with_its_own_unaware_variant():
    def variants(*names):
        return StudyArgs(seeds=(0, 1), variants=names, generalisation=())

    assert roles(variants("uncertainty_fault_aug_timecost", "baseline_timecost")) == \
        ("baseline_timecost", ["uncertainty_fault_aug_timecost"], [])
    assert roles(variants("baseline_timecost", "baseline", "uncertainty_fault_aug"))[0] == \
        "baseline"
    # two plain baselines, neither of them `baseline`: no one reference
    assert roles(variants("baseline_timecost", "baseline_hazards", "uncertainty_fault"))[0] is None
