"""The named flat observation layouts (policies.layouts): what the observers pack is what the
networks' inputs unpack, with the offsets written once."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from policies.inputs import ScanStackInput, UncertaintyInput
from policies.layouts import FlatLayout, scan_stack_layout, uncertainty_layout


def test_the_uncertainty_layout_by_hand():
    lay = uncertainty_layout(5)
    # [scan 0:5 | goal 5:7 | velocity 7:9 | predicted 9:14 | uncertainty 14:19]
    assert dict(lay) == {"scan": slice(0, 5), "goal": slice(5, 7), "velocity": slice(7, 9),
                         "predicted_scan": slice(9, 14), "uncertainty": slice(14, 19)}
    assert lay.dim == 19 == 3 * 5 + 4
    assert lay.span("goal", "velocity") == slice(5, 9)
    assert dict(scan_stack_layout(5, 3)) == {"scans": slice(0, 15), "goal": slice(15, 17),
                                             "velocity": slice(17, 19)}


def test_pack_puts_each_part_where_the_input_reads_it():
    b, n = 6, 3
    g = np.random.default_rng(0)
    parts = {"scan": g.uniform(0, 4, (n, b)), "goal": g.normal(size=(n, 2)),
             "velocity": g.normal(size=(n, 2)), "predicted_scan": g.uniform(0, 4, (n, b)),
             "uncertainty": g.uniform(0.02, 0.5, (n, b))}
    flat = uncertainty_layout(b).pack(**parts)
    assert flat.dtype == np.float32 and flat.shape == (n, 3 * b + 4)
    x = UncertaintyInput(b, 4.0, 0.01, 0.6)(torch.from_numpy(flat))
    np.testing.assert_allclose(x.scan_norm.numpy(), parts["scan"] / 4.0, rtol=1e-6)
    np.testing.assert_allclose(x.channels[:, 1].numpy(), parts["predicted_scan"] / 4.0,
                               rtol=1e-6)
    np.testing.assert_allclose(x.sigma.numpy(), parts["uncertainty"], rtol=1e-6)
    np.testing.assert_allclose(x.extras.numpy(),
                               np.concatenate([parts["goal"], parts["velocity"]], 1), rtol=1e-6)
    stack = scan_stack_layout(b).pack(scans=np.arange(n * 3 * b).reshape(n, 3 * b),
                                      goal=parts["goal"], velocity=parts["velocity"])
    y = ScanStackInput(b, 4.0)(torch.from_numpy(stack))
    np.testing.assert_allclose(y.channels[1, 2].numpy(), np.arange(3 * b)[2 * b:] / 4.0 +
                               3 * b / 4.0)


def test_pack_and_layouts_refuse_what_does_not_fit():
    lay = uncertainty_layout(4)
    ok = {"scan": np.zeros((2, 4)), "goal": np.zeros((2, 2)), "velocity": np.zeros((2, 2)),
          "predicted_scan": np.zeros((2, 4)), "uncertainty": np.zeros((2, 4))}
    with pytest.raises(ValueError, match="pack needs exactly the parts"):
        lay.pack(**{k: v for k, v in ok.items() if k != "goal"})
    with pytest.raises(ValueError, match=r"part 'uncertainty' must be \[N, 4\]"):
        lay.pack(**{**ok, "uncertainty": np.zeros((2, 3))})
    with pytest.raises(KeyError, match="no part 'sigma'"):
        lay["sigma"]
    with pytest.raises(ValueError, match="distinct names and sizes >= 1"):
        FlatLayout((("a", 2), ("a", 1)))
    with pytest.raises(ValueError, match="comes before"):
        lay.span("velocity", "goal")


def test_the_sigma_bounds_are_the_predictors_once():
    from policies.predictor import UncertaintyPredictor

    p = UncertaintyPredictor(n_beams=8, hidden_size=4, log_var_bounds=(-10.0, 1.0))
    lo, hi = p.sigma_bounds
    assert lo == np.float32(math.exp(-5.0)) and hi == np.float32(math.exp(0.5))
    import uncertain_crowd
    from policies.observers import PredictorObserver
    from policies.uncertainty_observation import UncertaintyObservation

    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=2, n_beams=8)
    assert UncertaintyObservation(env, p).sigma_bounds == (lo, hi)
    assert PredictorObserver(p, 2).sigma_bounds == (lo, hi)
