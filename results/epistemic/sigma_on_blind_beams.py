"""The mechanism of the epistemic option, measured directly: the mapped uncertainty (eq. 6's
sigma_bar in [0, 1]) on the blind and the working beams, with the policy's predictor alone and
with the ensemble, along the same seeded trajectories (`sensor_malfunction`, 20 robots, the
policy's own actions without the ensemble).

    python results/epistemic/sigma_on_blind_beams.py --policy runs/study/uncertainty_mono1-seed0 \
        --members M1 M2 --out results/epistemic/sigma_on_blind_beams.md
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import tyro

from policies.base import observation_fields
from policies.mapping import normalised_uncertainty
from policies.observers import PredictorObserver
from policies.predictor import UncertaintyPredictor
from trainers.env_spec import EnvSpec
from trainers.evaluate import EvaluateArgs, make_eval_env
from trainers.policy_factory import make_policy
from trainers.study_config import MALFUNCTIONS


@dataclass
class Args:
    policy: Path
    """An uncertainty-aware policy file or run folder."""
    members: tuple[Path, ...]
    """Extra predictor checkpoints of the ensemble."""
    out: Path | None = None
    """Where to write the table (markdown); printed anyway."""
    fov_deg: float = 60.0
    malfunctions: tuple[str, ...] = ("fill0.1", "fill0.4", "fill4", "noise", "dropout", "stuck")
    episodes: int = 2
    steps: int = 150


def measure(args: Args, malfunction: str | None) -> dict[str, float]:
    kind, fill = MALFUNCTIONS[malfunction] if malfunction else ("fill", None)
    eval_args = EvaluateArgs(policy=str(args.policy), env=EnvSpec("sensor_malfunction", 20),
                             effective_fov_deg=args.fov_deg if malfunction else None,
                             malfunction=kind, malfunction_fill_m=fill)
    env = make_eval_env(eval_args)
    policy, _ = make_policy(str(args.policy))
    pred = policy.predictor  # type: ignore[attr-defined]
    members = [UncertaintyPredictor.load(p, pred.n_beams) for p in args.members]
    inside = env.inside if malfunction else np.ones(pred.n_beams, bool)
    sums = {k: [] for k in ("alone_blind", "alone_seen", "ens_blind", "ens_seen")}
    for ep in range(args.episodes):
        obs, _ = env.reset(seed=ep)
        policy.reset(env, seed=ep)
        n = len(env.possible_agents)
        alone, ens = PredictorObserver(pred, n), PredictorObserver(pred, n, members)
        index = {a: i for i, a in enumerate(env.possible_agents)}
        for t in range(args.steps):
            if not env.agents:
                break
            live = list(env.agents)
            idx = np.array([index[a] for a in live])
            read = observation_fields(obs, live, env)
            raw = np.concatenate([read["scan"], read["goal"], read["velocity"]], axis=1)
            for name, obsr in (("alone", alone), ("ens", ens)):
                x = (obsr.step if t else obsr.reset)(idx, raw)
                bar = normalised_uncertainty(torch.from_numpy(x[:, -pred.n_beams:]),
                                             pred.sigma_lo, pred.sigma_hi).numpy()
                sums[f"{name}_seen"].append(bar[:, inside].mean())
                if not inside.all():
                    sums[f"{name}_blind"].append(bar[:, ~inside].mean())
            obs, *_ = env.step(policy.act(obs, env))
    return {k: float(np.mean(v)) if v else float("nan") for k, v in sums.items()}


def main(args: Args) -> None:
    lines = [f"Mean sigma_bar (eq. 6, in [0, 1]) over {args.episodes} episodes x up to "
             f"{args.steps} steps of `sensor_malfunction` (20 robots), policy `{args.policy}`, "
             f"FOV {args.fov_deg:g} deg for the malfunctions, ensemble of the policy's "
             f"predictor + {len(args.members)}.", "",
             "| malfunction | blind beams: alone | blind: ensemble | working beams: alone | "
             "working: ensemble |", "|---|---|---|---|---|"]
    for m in (None, *args.malfunctions):
        r = measure(args, m)
        lines.append(f"| {m or 'none (full FOV)'} | {r['alone_blind']:.3f} | "
                     f"{r['ens_blind']:.3f} | {r['alone_seen']:.3f} | {r['ens_seen']:.3f} |")
        print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if args.out:
        args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    torch.set_num_threads(1)
    main(tyro.cli(Args))
