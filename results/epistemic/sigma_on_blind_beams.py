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
from policies.ensemble import combined_sigma
from policies.mapping import normalised_uncertainty
from policies.predictor import PredictorRunner, UncertaintyPredictor
from trainers.common.env_spec import EnvSpec
from trainers.common.policy_loading import make_policy
from trainers.evaluation.evaluate import EvaluateArgs, make_eval_env
from trainers.evaluation.malfunctions import MALFUNCTIONS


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
    """Means of sigma_bar alone / with the ensemble, and medians of the members' disagreement
    (std of the predicted scans, normalised units) and of the spread of their log-sigmas, on
    the blind and the working beams."""
    kind, fill = MALFUNCTIONS[malfunction] if malfunction else ("fill", None)
    eval_args = EvaluateArgs(policy=str(args.policy), env=EnvSpec("sensor_malfunction", 20),
                             effective_fov_deg=args.fov_deg if malfunction else None,
                             malfunction=kind, malfunction_fill_m=fill)
    env = make_eval_env(eval_args)
    policy, _ = make_policy(str(args.policy))
    pred = policy.predictor  # type: ignore[attr-defined]
    members = [pred] + [UncertaintyPredictor.load(p, pred.n_beams) for p in args.members]
    blind = ~env.inside if malfunction else np.zeros(pred.n_beams, bool)
    logs: dict[str, list[np.ndarray]] = {k: [] for k in ("alone", "ens", "spread", "logsig")}
    index = {a: i for i, a in enumerate(env.possible_agents)}
    for ep in range(args.episodes):
        obs, _ = env.reset(seed=ep)
        policy.reset(env, seed=ep)
        runners = [PredictorRunner(m, len(index)) for m in members]
        for _ in range(args.steps):
            if not env.agents:
                break
            live = list(env.agents)
            read = observation_fields(obs, live, env)
            outs = [r(np.array([index[a] for a in live]), read["scan"], read["velocity"])
                    for r in runners]
            scans = np.stack([o[0] for o in outs]) / pred.max_range
            sigma0 = outs[0][1]
            for name, sigma in (("alone", sigma0), ("ens", combined_sigma(sigma0, scans))):
                logs[name].append(normalised_uncertainty(
                    torch.from_numpy(sigma), pred.sigma_lo, pred.sigma_hi).numpy())
            logs["spread"].append(scans.std(axis=0, ddof=1))
            logs["logsig"].append(np.log(np.stack([o[1] for o in outs])).std(axis=0, ddof=1))
            obs, *_ = env.step(policy.act(obs, env))
    out = {}
    for name, parts in logs.items():
        a = np.concatenate(parts)
        stat = np.mean if name in ("alone", "ens") else np.median
        out[f"{name}_seen"] = float(stat(a[:, ~blind]))
        out[f"{name}_blind"] = float(stat(a[:, blind])) if blind.any() else float("nan")
    return out


def main(args: Args) -> None:
    lines = [f"Mean sigma_bar (eq. 6, in [0, 1]) over {args.episodes} episodes x up to "
             f"{args.steps} steps of `sensor_malfunction` (20 robots), policy `{args.policy}`, "
             f"FOV {args.fov_deg:g} deg for the malfunctions, ensemble of the policy's "
             f"predictor + {len(args.members)}.", "",
             "sigma_bar: mean; disagreement (std of the members' predicted scans, normalised "
             "units, i.e. x 4 m) and log-sigma spread (std of the members' log sigma): medians. "
             "Each cell: blind beams / working beams.", "",
             "| malfunction | sigma_bar alone | sigma_bar ensemble | disagreement | "
             "log-sigma spread |", "|---|---|---|---|---|"]
    for m in (None, *args.malfunctions):
        r = measure(args, m)
        cells = [f"{r[k + '_blind']:.4f} / {r[k + '_seen']:.4f}"
                 for k in ("alone", "ens", "spread", "logsig")]
        lines.append(f"| {m or 'none (full FOV)'} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if args.out:
        args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    torch.set_num_threads(1)
    main(tyro.cli(Args))
