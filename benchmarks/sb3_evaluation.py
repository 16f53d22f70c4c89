"""What ``benchmarks/sb3_sac.py`` evaluates and reports: the adapter that puts an SB3 model
behind our :class:`~policies.base.Policy` interface (:class:`SB3Policy`), and the Markdown table
that sets it beside our baseline (:func:`comparison_table`)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from policies.base import Policy
from trainers.evaluation.summary import seed_range
from uncertain_crowd.wrappers.observation_history import ObservationHistory, observation_format


def check_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


class SB3Policy(Policy):
    """An SB3 model behind our :class:`~policies.base.Policy` interface, fed what
    ``ScanHistory(env, T)`` would give it.

    ``evaluate`` builds its env without ``ScanHistory``, so the adapter keeps each robot's last
    ``T`` scans and velocities itself, as ``ScanHistory`` does (same helpers, same order): at the
    first ``act`` after ``reset`` the history holds T copies of the first scan and velocity; at
    every later one it shifts in the observation of every robot in ``observations`` (live ones and
    those that ended in the last step). Its input is then ``[T scans | T velocities | the env's
    observation]`` and it acts with ``model.predict(batch, deterministic=True)`` for all live
    robots at once.

    Args:
        model: an SB3 model (or anything with ``predict`` and ``observation_space``) trained on
            ``ScanHistory(env, T)``'s flat observations.
        history: T, the model's scan history length.
        deterministic: act with the policy's mean action (SB3's ``deterministic=True``).
    """

    def __init__(self, model: Any, history: int = 3, deterministic: bool = True):
        self.model = model
        self.T = check_int("history", history, 1)
        self.deterministic = deterministic
        self._history: ObservationHistory | None = None
        self._started = False

    @classmethod
    def load(cls, path: str | Path, history: int = 3) -> SB3Policy:
        """The adapter over ``SAC.load(path)`` (CPU); a FileNotFoundError naming the path when
        there is no such file."""
        from stable_baselines3 import SAC

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no SB3 model file at {path}; train one with "
                                    f"`python benchmarks/sb3_sac.py --mode train` (writes "
                                    f"<out>/model.zip) or pass --model PATH")
        return cls(SAC.load(path, device="cpu"), history)

    def reset(self, env: Any, seed: int | None = None) -> None:
        fmt, layout = observation_format(env, "SB3Policy")
        if fmt != "flat":
            raise ValueError("SB3Policy needs the env's flat observations (obs_format='flat'), "
                             "got dict observations")
        n_beams = layout["scan"].stop - layout["scan"].start
        size = max(s.stop for s in layout.values())
        want = (self.T * n_beams + 2 * self.T + size,)
        have = tuple(self.model.observation_space.shape)
        if have != want:
            raise ValueError(
                f"the model reads observations of shape {have}; the env with a {self.T}-scan "
                f"history gives {want} ({n_beams} beams): train and evaluate on one LiDAR and "
                f"one history length")
        self._history = ObservationHistory(env.possible_agents, self.T, n_beams, fmt, layout)
        self._started = False

    def act(self, observations: dict[str, Any], env: Any) -> dict[str, np.ndarray]:
        if self._history is None:
            raise RuntimeError("SB3Policy.act() before reset(env)")
        obs = self._history.record(observations, fill=not self._started)
        self._started = True
        live = list(env.agents)
        if not live:
            return {}
        batch = np.stack([obs[a] for a in live])
        actions, _ = self.model.predict(batch, deterministic=self.deterministic)
        return dict(zip(live, np.asarray(actions, dtype=np.float32)))


# ------------------------------------------------------------------------------ comparison
def _ci(rate: dict[str, Any]) -> str:
    lo, hi = rate["ci95"]
    return f"{rate['rate']:.1%} [{lo:.1%}, {hi:.1%}]"


def _baseline_training(run: Path) -> dict[str, Any]:
    """Minutes, updates, transitions, episodes and torch threads of our run folder."""
    info: dict[str, Any] = {"minutes": None, "updates": None, "transitions": None,
                            "episodes": None, "torch_threads": None}
    metrics = run / "metrics.csv"
    if metrics.is_file():
        with open(metrics, newline="") as f:
            rows = list(csv.DictReader(f))
        if rows:
            last = rows[-1]
            info.update(minutes=float(last["wall_s"]) / 60.0, updates=int(last["updates"]),
                        transitions=int(last["transitions"]), episodes=int(last["episode"]))
    config = run / "config.json"
    if config.is_file():
        info["torch_threads"] = json.loads(config.read_text()).get("torch_threads")
    return info


def _fmt(value: Any, spec: str = "") -> str:
    return "n/a" if value is None else format(value, spec)


def _row(name: str, s: dict[str, Any], minutes: Any, updates: Any, transitions: Any,
         threads: Any) -> str:
    r = s["rates"]
    return (f"| {name} | {_fmt(minutes, '.1f')} | {_fmt(updates, ',')} | "
            f"{_fmt(transitions, ',')} | {_fmt(threads)} | {_ci(r['success'])} | "
            f"{_ci(r['collision'])} | {_ci(r['stuck'])} | {s['robot_episodes']} |")


def _snapshot_row(path: Path, tr: dict[str, Any]) -> str:
    """The row of the SB3 snapshot whose summary is ``path`` (its training numbers from
    train.json, ``tr``)."""
    s = json.loads(path.read_text())
    name = path.parent.name.split("_snapshot_")[-1]
    snap = {x["file"]: x for x in tr.get("snapshots", [])}.get(f"snapshot_{name}.zip", {})
    transitions = snap["env_steps"] * tr["n_robots"] if snap and "n_robots" in tr else None
    return _row(f"SB3 snapshot {name}", s, snap["wall_s"] / 60.0 if snap else None,
                snap.get("updates"), transitions, tr.get("torch_threads"))


def comparison_table(baseline_summary: Path, sb3_summary: Path,
                     baseline_run: Path | None = None, sb3_train: Path | None = None,
                     snapshot_summaries: list[Path] | None = None) -> str:
    """A Markdown table of our baseline and the SB3 model(s): success / collision / stuck rates
    with 95 % Wilson intervals, training minutes, updates, transitions, torch threads; and whether
    ours reaches at least SB3's success rate.

    Args:
        baseline_summary: our evaluator's summary.json of our baseline.
        sb3_summary: our evaluator's summary.json of the final SB3 model.
        baseline_run: our run folder (config.json, metrics.csv; default: the summary's parent's
            parent).
        sb3_train: SB3's train.json (default: beside the SB3 summary's folder).
        snapshot_summaries: summaries of SB3 snapshots, each in ``eval_<scenario>_snapshot_<M>min``.
    """
    for path in (baseline_summary, sb3_summary):
        if not Path(path).is_file():
            raise FileNotFoundError(f"no summary.json at {path}; evaluate first "
                                    f"(`uncertain-crowd evaluate` for ours, --mode evaluate here)")
    ours = json.loads(Path(baseline_summary).read_text())
    sb3 = json.loads(Path(sb3_summary).read_text())
    run = Path(baseline_run) if baseline_run is not None else Path(baseline_summary).parent.parent
    train_path = Path(sb3_train) if sb3_train is not None \
        else Path(sb3_summary).parent.parent / "train.json"
    tr = json.loads(train_path.read_text()) if train_path.is_file() else {}
    b = _baseline_training(run)

    first, last = seed_range(ours)
    header = ("| policy | training min | updates | transitions stored | torch threads | success | "
              "collision | stuck | robot-episodes |")
    lines = [f"Evaluation: {ours['scenario']}, {ours['n_robots']} robots, {ours['repeats']} "
             f"repeats (seeds {first}..{last}), deterministic actions; "
             f"rates per robot-episode with 95 % Wilson intervals.", "", header,
             "|---|---|---|---|---|---|---|---|---|"]

    lines.append(_row("ours: SAC baseline (3 scans, conv trunk)", ours, b["minutes"], b["updates"],
                     b["transitions"], b["torch_threads"]))
    minutes = tr["wall_s"] / 60.0 if "wall_s" in tr else None
    lines.append(_row("SB3 SAC MlpPolicy via SuperSuit (final)", sb3, minutes, tr.get("updates"),
                     tr.get("transitions"), tr.get("torch_threads")))
    lines += [_snapshot_row(Path(path), tr) for path in snapshot_summaries or []]
    mine = {k: ours.get(k) for k in ("scenario", "n_robots", "repeats")}
    theirs = {k: sb3.get(k) for k in ("scenario", "n_robots", "repeats")}
    mine["seeds"], theirs["seeds"] = seed_range(ours), seed_range(sb3)
    for key in mine:
        if mine[key] != theirs[key]:
            lines.append(f"\nWARNING: the evaluations differ in {key}: ours {mine[key]!r}, "
                         f"SB3 {theirs[key]!r}: not the same evaluation.")
    o, s_ = ours["rates"]["success"], sb3["rates"]["success"]
    overlap = o["ci95"][0] <= s_["ci95"][1] and s_["ci95"][0] <= o["ci95"][1]
    verdict = "yes" if o["rate"] >= s_["rate"] else "NO"
    lines += ["", f"Ours reaches at least SB3's success rate: **{verdict}** "
              f"({o['rate']:.1%} vs {s_['rate']:.1%}; the 95 % intervals "
              f"{'overlap' if overlap else 'do not overlap'})."]
    return "\n".join(lines) + "\n"


__all__ = ["SB3Policy", "check_int", "comparison_table"]
