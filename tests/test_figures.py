"""Figures whose texts do not overlap: titles of neighbouring panels, the suptitle, the edges."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from trainers.predictor.dataset import NOISY_FLAG  # noqa: E402
from trainers.predictor.evaluate import plot_predictions  # noqa: E402
from uncertain_crowd.core.lidar import HitKind, LidarConfig  # noqa: E402


def fake_predictions(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """``n`` windows whose beams hit every class, so every title lists four classes (the
    longest titles)."""
    rng = np.random.default_rng(seed)
    b = 180
    target = rng.uniform(0.2, 0.9, (n, b)).astype(np.float32)
    codes = np.array([HitKind.WALL, HitKind.ROBOT, HitKind.DYNAMIC,
                      HitKind.OBSTACLE | NOISY_FLAG], np.uint8)
    return {"target": target,
            "pred": np.clip(target + rng.normal(0, 0.05, (n, b)), 0, 1).astype(np.float32),
            "log_var": rng.uniform(-8, 0, (n, b)).astype(np.float32),
            "hits": rng.choice(codes, (n, b)),
            "window_indices": rng.integers(100_000, 999_999, n)}


@pytest.mark.parametrize("n_panels", [1, 4, 6])
def test_prediction_figure_titles_do_not_overlap(n_panels: int) -> None:
    import matplotlib.pyplot as plt

    fig = plot_predictions(fake_predictions(n_panels), LidarConfig().angles, 4.0,
                           list(range(n_panels)))
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        texts = [ax.title for ax in fig.axes if ax.get_title()] + [fig._suptitle]
        assert len(texts) == n_panels + 1
        boxes = [t.get_window_extent(renderer) for t in texts]
        for (i, a), (j, b) in itertools.combinations(enumerate(boxes), 2):
            assert not a.overlaps(b), f"titles {texts[i].get_text()!r} and {texts[j].get_text()!r}"
        frame = fig.bbox
        for t, box in zip(texts, boxes):
            assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and box.y1 <= frame.y1, t.get_text()
        for ax in fig.axes:  # and no title runs into a panel
            if ax.get_title():
                for t, box in zip(texts, boxes):
                    assert not ax.get_window_extent(renderer).overlaps(box), t.get_text()
    finally:
        plt.close(fig)
