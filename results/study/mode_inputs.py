"""How far the over-confident and over-conservative modes' inputs lie outside training:
the uncertainty channel sigma_bar (eq. 6) at c = 0, 1, 2 on states of the training
scenario, against the balanced (c = 1) distribution, which is what training saw.

    python results/study/mode_inputs.py --policy runs/study/uncertainty-seed0 \
        --out results/study/mode_inputs.md

States: held-out `multi_scenario` rollouts (seeds 2,000,000 + k, as `uncertain-crowd probe`) of
the policy itself, balanced mode.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import tyro

from policies.layouts import uncertainty_layout
from policies.mapping import normalised_uncertainty
from trainers.common.env_spec import EnvSpec, make_env
from trainers.evaluation.probe import collect_states, load_uncertainty_policy


@dataclass
class Args:
    policy: Path
    """An uncertainty-aware policy file or run folder."""
    episodes: int = 5
    out: Path | None = None


def main(args: Args) -> None:
    actor, predictor, path = load_uncertainty_policy(args.policy)
    env = make_env(EnvSpec("multi_scenario"), n_beams=predictor.n_beams)
    states = collect_states(env, actor, predictor, [2_000_000 + k for k in range(args.episodes)])
    sigma = torch.from_numpy(states[:, uncertainty_layout(predictor.n_beams)["uncertainty"]])
    bar = {c: normalised_uncertainty(c * sigma, predictor.sigma_lo, predictor.sigma_hi).numpy()
           for c in (0.0, 1.0, 2.0)}
    mean1 = bar[1.0].mean(axis=1)
    p01, p99, top = np.percentile(mean1, 1), np.percentile(mean1, 99), mean1.max()
    lines = [f"`{path}`, {len(states)} states of {args.episodes} held-out `multi_scenario` "
             f"episodes; sigma_bar = eq. 6's uncertainty channel in [0, 1]. Training sees "
             f"c = 1 (balanced).", "",
             "| c | mode | beams at 0 | beams at 1 (clipped) | state mean sigma_bar: median | "
             "states above c = 1's 99th pct. | above c = 1's maximum | below c = 1's 1st pct. |",
             "|---|---|---|---|---|---|---|---|"]
    for c, mode in ((0.0, "over-confident"), (1.0, "balanced"), (2.0, "over-conservative")):
        b, m = bar[c], bar[c].mean(axis=1)
        lines.append(f"| {c:g} | {mode} | {np.mean(b == 0):.1%} | {np.mean(b >= 1):.1%} | "
                     f"{np.median(m):.3f} | {np.mean(m > p99):.1%} | {np.mean(m > top):.1%} | "
                     f"{np.mean(m < p01):.1%} |")
    lines += ["", f"c = 1's state means: 1st percentile {p01:.3f}, 99th {p99:.3f}, "
              f"maximum {top:.3f}."]
    text = "\n".join(lines) + "\n"
    if args.out:
        args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    torch.set_num_threads(1)
    main(tyro.cli(Args))
