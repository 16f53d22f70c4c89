"""``benchmarks/update_levers.py``: the levers it times compute what they replace (timings
themselves are never asserted)."""

from __future__ import annotations

from pathlib import Path

import torch
from script_loading import load_script

from policies.trunk import LongTrunk

ROOT = Path(__file__).resolve().parents[1]
levers = load_script(ROOT / "benchmarks" / "update_levers.py")


def test_im2col_features_equal_the_trunks_convolutions():
    g = torch.Generator().manual_seed(0)
    for members, channels in ((1, 8), (2, 16), (3, 5)):
        trunk = LongTrunk(3, 180, 4, 2, members, channels, (32, 16), generator=g)
        x = torch.rand(6, 3, 180, generator=g)
        torch.testing.assert_close(levers.im2col_features(trunk, x), trunk.features(x))


def test_the_im2col_learner_updates_like_the_eager_one():
    a = levers.learner("baseline", levers.SMALLER)
    b = levers.with_im2col(levers.learner("baseline", levers.SMALLER))
    batch = levers.make_batch(a.actor.obs_dim, 16, torch.Generator().manual_seed(1))
    sa = a.update(batch, torch.Generator().manual_seed(2))
    sb = b.update(batch, torch.Generator().manual_seed(2))
    for k in ("losses/critic", "losses/actor"):
        assert abs(sa[k] - sb[k]) <= 1e-4 * max(1.0, abs(sa[k]))
    for p, q in zip(a.critic.parameters(), b.critic.parameters()):
        torch.testing.assert_close(p, q, atol=1e-5, rtol=1e-4)

