"""The trajectory dataset that ``uncertain-crowd collect`` writes, and the predictor's windows.

A dataset is a folder::

    manifest.json           format, version, LiDAR geometry, the collection config
    shard_00000000/         episodes [start, end) of the collection (named by start), written whole
        meta.json           {"episodes": [start, end], "n_steps": S, "n_trajectories": J}
        scans.npy           (S, B) uint16   ranges in millimetres (the robot's scan)
        hits.npy            (S, B) uint8    what each beam hit: HitKind | NOISY_FLAG
        velocities.npy      (S, 2) float32  (v, w), the velocity part of the observation
        goals.npy           (S, 2) float32  (distance, bearing), the goal part of the observation
        actions.npy         (S, 2) float32  the command applied after this observation (clipped
                                            to the action bounds); NaN on a trajectory's last
                                            step (it ended there)
        poses.npy           (S, 3) float32  x, y, heading (world frame) when the scan was taken
        trajectories.npy    (J,) structured TRAJECTORY_DTYPE: start, length, episode, robot,
                                            outcome code, episode seed, behaviour policy index
    shard_00000050/ ...

A trajectory is one robot's episode: its observations from reset to the step it ended (that
last observation included), stored as consecutive rows. Every array is a plain ``.npy`` file,
so :class:`TrajectoryDataset` opens them with ``np.load(mmap_mode="r")`` and nothing is read
before it is indexed.

Scans are stored as uint16 millimetres, not float16: the error is at most 0.5 mm everywhere
(float16 has a spacing of 2 mm between 2 and 4 m and 4 mm beyond), the maximum range (4 m ->
4000) is exact, so "no return" stays exactly "no return", and the size is the same 2 bytes per
beam. Ranges up to 65.535 m fit.

``hits`` holds the :class:`~uncertain_crowd.core.lidar.HitKind` of what each beam hit, with bit 7
(``NOISY_FLAG``) set when that object has a perception-noise level (``noise_std > 0``);
:func:`hit_classes` maps the codes onto :data:`HIT_CLASSES`.

The split into a training and a held-out part is by trajectory, never by step, and
deterministic: trajectory (episode e, robot i) is held out iff a uniform number drawn from
``SeedSequence(split_seed, spawn_key=(e, i))`` falls below ``held_out_fraction``. A trajectory's
side therefore never changes when the dataset grows. On a tiny dataset where one side would be
empty, the trajectory with the most extreme draw moves over.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uncertain_crowd.core.lidar import HitKind

FORMAT = "uncertain-crowd/trajectories"
VERSION = 1
SCAN_UNIT_M = 0.001  # scans are stored in millimetres
NOISY_FLAG = 0x80
HIT_CLASSES = ("none", "static", "robot", "dynamic", "noisy")
SPLITS = ("train", "held_out", "all")
STEP_ARRAYS = ("scans", "hits", "velocities", "goals", "actions", "poses")
TRAJECTORY_DTYPE = np.dtype([
    ("start", np.int64), ("length", np.int32), ("episode", np.int64), ("robot", np.int32),
    ("outcome", np.int8), ("seed", np.int64), ("policy", np.int16),
])
_SHARD = re.compile(r"^shard_(\d{8})$")


def hit_classes(codes: np.ndarray) -> np.ndarray:
    """Index into :data:`HIT_CLASSES` for each stored hit code: ``none`` (no return),
    ``static`` (wall or plain static obstacle), ``robot``, ``dynamic`` (plain dynamic obstacle),
    ``noisy`` (any obstacle with a perception-noise level)."""
    codes = np.asarray(codes, dtype=np.uint8)
    kind = codes & np.uint8(0x7F)
    out = np.zeros(codes.shape, dtype=np.int8)
    out[(kind == HitKind.WALL) | (kind == HitKind.OBSTACLE)] = 1
    out[kind == HitKind.ROBOT] = 2
    out[kind == HitKind.DYNAMIC] = 3
    out[(codes & NOISY_FLAG) != 0] = 4
    return out


def scans_to_storage(scans_m: np.ndarray, max_range: float) -> np.ndarray:
    """Ranges in metres -> uint16 millimetres (rounded, clipped to ``[0, max_range]``)."""
    mm = np.rint(np.clip(scans_m, 0.0, max_range) / SCAN_UNIT_M)
    return mm.astype(np.uint16)


def scans_from_storage(stored: np.ndarray) -> np.ndarray:
    """uint16 millimetres -> float32 metres."""
    return stored.astype(np.float32) * np.float32(SCAN_UNIT_M)


# ------------------------------------------------------------------------------------ writing
def shard_dirs(root: Path) -> list[Path]:
    """The complete shards of a dataset folder, in order (a shard is complete once renamed)."""
    if not root.is_dir():
        return []
    found = sorted(p for p in root.iterdir() if p.is_dir() and _SHARD.match(p.name))
    return [p for p in found if (p / "meta.json").is_file()]


def remove_partial_shards(root: Path) -> list[Path]:
    """Delete shards that a killed run left half-written (``*.partial``); returns them."""
    stale = [p for p in root.glob("shard_*.partial") if p.is_dir()] if root.is_dir() else []
    for p in stale:
        shutil.rmtree(p)
    return stale


def shard_name(first_episode: int) -> str:
    """The folder name of the shard whose first episode is ``first_episode``."""
    return f"shard_{int(first_episode):08d}"


def write_shard(root: Path, episodes: tuple[int, int], steps: dict[str, np.ndarray],
                trajectories: np.ndarray) -> Path:
    """Write the shard of episodes [start, end) atomically: into ``shard_<start>.partial/``,
    then rename it."""
    final = root / shard_name(episodes[0])
    if final.exists():
        raise FileExistsError(f"shard {final} exists already; refusing to overwrite it")
    tmp = root / f"{shard_name(episodes[0])}.partial"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    n = len(steps["scans"])
    for name in STEP_ARRAYS:
        if len(steps[name]) != n:
            raise ValueError(f"array {name!r} has {len(steps[name])} rows, scans have {n}")
        np.save(tmp / f"{name}.npy", steps[name])
    np.save(tmp / "trajectories.npy", trajectories.astype(TRAJECTORY_DTYPE))
    meta = {"episodes": [int(episodes[0]), int(episodes[1])], "n_steps": int(n),
            "n_trajectories": int(len(trajectories))}
    (tmp / "meta.json").write_text(json.dumps(meta))
    os.replace(tmp, final)
    return final


# ------------------------------------------------------------------------------------ reading
@dataclass
class Shard:
    """One shard's arrays, memory-mapped."""

    path: Path
    episodes: tuple[int, int]
    arrays: dict[str, np.ndarray]
    trajectories: np.ndarray


class TrajectoryDataset:
    """A collected dataset, memory-mapped: nothing is read until it is indexed.

    Args:
        root: the folder ``uncertain-crowd collect`` wrote.
        held_out_fraction: the share of trajectories held out (0.2: the paper's 80/20 split).
        split_seed: seed of the split; None: the collection seed from the manifest.
    """

    def __init__(self, root: str | Path, held_out_fraction: float = 0.2,
                 split_seed: int | None = None):
        self.root = Path(root)
        manifest_path = self.root / "manifest.json"
        if not manifest_path.is_file():
            raise ValueError(
                f"{self.root} is not a trajectory dataset (no manifest.json); create one with "
                f"`uncertain-crowd collect --out {self.root}`"
            )
        try:
            self.manifest: dict[str, Any] = json.loads(manifest_path.read_text())
        except json.JSONDecodeError as err:
            raise ValueError(f"{manifest_path} is not valid JSON: {err}") from None
        if self.manifest.get("format") != FORMAT or self.manifest.get("version") != VERSION:
            raise ValueError(
                f"{manifest_path} is format {self.manifest.get('format')!r} version "
                f"{self.manifest.get('version')!r}; expected {FORMAT!r} version {VERSION}"
            )
        if not 0.0 < held_out_fraction < 1.0:
            raise ValueError(f"held_out_fraction must be in (0, 1), got {held_out_fraction!r}")
        self.n_beams = int(self.manifest["n_beams"])
        self.max_range = float(self.manifest["max_range"])
        self.angles = np.asarray(self.manifest["angles"], dtype=np.float64)
        self.policies: list[str] = list(self.manifest["config"]["policies"])
        self.shards: list[Shard] = []
        for path in shard_dirs(self.root):
            meta = json.loads((path / "meta.json").read_text())
            arrays = {name: np.load(path / f"{name}.npy", mmap_mode="r") for name in STEP_ARRAYS}
            trajs = np.load(path / "trajectories.npy")
            self.shards.append(Shard(path, tuple(meta["episodes"]), arrays, trajs))
        if not self.shards:
            raise ValueError(f"{self.root} holds no complete shard; run `uncertain-crowd collect`")
        spans = sorted(s.episodes for s in self.shards)
        for (a0, a1), (b0, b1) in zip(spans, spans[1:]):
            if b0 < a1:
                raise ValueError(f"{self.root}: shards of episodes [{a0}, {a1}) and [{b0}, {b1}) "
                                 f"overlap; the folder was not written by one collection")
        # one row per trajectory, over all shards
        self.trajectories = np.concatenate([s.trajectories for s in self.shards])
        self.trajectory_shard = np.concatenate(
            [np.full(len(s.trajectories), k, np.int32) for k, s in enumerate(self.shards)])
        seed = int(self.manifest["config"]["seed"]) if split_seed is None else int(split_seed)
        self.held_out_fraction = float(held_out_fraction)
        self.split_seed = seed
        self.held_out = split_trajectories(self.trajectories["episode"],
                                           self.trajectories["robot"], held_out_fraction, seed)

    @property
    def n_steps(self) -> int:
        return int(self.trajectories["length"].sum())

    def __len__(self) -> int:
        """Number of trajectories."""
        return len(self.trajectories)

    def split_indices(self, split: str) -> np.ndarray:
        """Trajectory indices of ``split`` (``"train"``, ``"held_out"`` or ``"all"``)."""
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; valid splits: {list(SPLITS)}")
        if split == "all":
            return np.arange(len(self.trajectories))
        return np.flatnonzero(self.held_out if split == "held_out" else ~self.held_out)

    def trajectory(self, j: int) -> dict[str, np.ndarray]:
        """All step arrays of trajectory ``j`` (scans in metres), read into memory."""
        shard = self.shards[int(self.trajectory_shard[j])]
        t = self.trajectories[j]
        rows = slice(int(t["start"]), int(t["start"]) + int(t["length"]))
        out = {name: np.asarray(shard.arrays[name][rows]) for name in STEP_ARRAYS}
        out["scans"] = scans_from_storage(out["scans"])
        return out


def split_trajectories(episodes: np.ndarray, robots: np.ndarray, held_out_fraction: float,
                       seed: int) -> np.ndarray:
    """(J,) bool: held out or not, per trajectory (see the module docstring)."""
    u = np.array([
        np.random.SeedSequence(seed, spawn_key=(int(e), int(r))).generate_state(1)[0]
        for e, r in zip(episodes, robots)
    ], dtype=np.float64) / 2.0**32
    held = u < held_out_fraction
    if len(u) >= 2 and held.all():
        held[np.argmax(u)] = False
    if len(u) >= 2 and not held.any():
        held[np.argmin(u)] = True
    return held


class ScanWindows:
    """The predictor's training examples: the last ``T`` steps of (scan, velocity) -> next scan.

    Window ``k`` ends at some step ``t`` of a trajectory (every step but the last, which has no
    next scan) and holds steps ``t-T+1 .. t``; before the trajectory's first step it repeats the
    first step, as :class:`~uncertain_crowd.wrappers.ScanHistory` does at reset. Data are read
    from the memory maps only when a batch is asked for.

    Args:
        dataset: the opened dataset.
        split: ``"train"``, ``"held_out"`` or ``"all"``.
        T: window length (steps).
    """

    def __init__(self, dataset: TrajectoryDataset, split: str, T: int):
        if isinstance(T, bool) or int(T) != T or T < 1:
            raise ValueError(f"T must be an integer >= 1 (window length in steps), got {T!r}")
        self.dataset = dataset
        self.split = split
        self.T = int(T)
        trajs = dataset.split_indices(split)
        if not len(trajs):
            raise ValueError(
                f"the {split!r} split of {dataset.root} is empty ({len(dataset)} trajectories); "
                f"collect more episodes"
            )
        info = dataset.trajectories[trajs]
        n_windows = np.maximum(info["length"].astype(np.int64) - 1, 0)
        self.trajectory_index = np.repeat(trajs, n_windows)
        self.shard = dataset.trajectory_shard[self.trajectory_index]
        self.first = np.repeat(info["start"], n_windows)  # row of the trajectory's first step
        within = np.arange(n_windows.sum()) - np.repeat(np.cumsum(n_windows) - n_windows,
                                                        n_windows)
        self.end = self.first + within  # row of the window's last step
        if not len(self.end):
            raise ValueError(f"the {split!r} split of {dataset.root} has no trajectory longer "
                             f"than one step")

    def __len__(self) -> int:
        return len(self.end)

    def rows(self, windows: np.ndarray) -> np.ndarray:
        """(n, T) shard rows of the given windows (padded with the first step)."""
        offsets = np.arange(-self.T + 1, 1)
        return np.maximum(self.end[windows, None] + offsets, self.first[windows, None])

    def batch(self, windows: np.ndarray, with_hits: bool = False) -> dict[str, np.ndarray]:
        """The windows ``windows`` (indices) as arrays, in that order:

        ``scans`` (n, T, B) float32 metres, ``velocities`` (n, T, 2) float32, ``target``
        (n, B) float32 metres (the scan one step after the window), and with ``with_hits``
        ``target_hits`` (n, B) uint8 (the hit codes of the target scan).
        """
        windows = np.asarray(windows, dtype=np.int64)
        n, b = len(windows), self.dataset.n_beams
        scans = np.empty((n, self.T, b), np.float32)
        vels = np.empty((n, self.T, 2), np.float32)
        target = np.empty((n, b), np.float32)
        hits = np.empty((n, b), np.uint8) if with_hits else None
        rows = self.rows(windows)
        shard_of = self.shard[windows]
        for s in np.unique(shard_of):
            sel = np.flatnonzero(shard_of == s)
            arrays = self.dataset.shards[int(s)].arrays
            r = rows[sel]
            scans[sel] = scans_from_storage(arrays["scans"][r.ravel()]).reshape(len(sel), self.T, b)
            vels[sel] = np.asarray(arrays["velocities"][r.ravel()]).reshape(len(sel), self.T, 2)
            nxt = self.end[windows[sel]] + 1
            target[sel] = scans_from_storage(arrays["scans"][nxt])
            if hits is not None:  # with_hits
                hits[sel] = arrays["hits"][nxt]
        out: dict[str, np.ndarray] = {"scans": scans, "velocities": vels, "target": target}
        if hits is not None:
            out["target_hits"] = hits
        return out

    def __getitem__(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One window: (scans (T, B), velocities (T, 2), target (B,)), metres."""
        b = self.batch(np.array([k]))
        return b["scans"][0], b["velocities"][0], b["target"][0]


# ------------------------------------------------------------------------------------ summary
def _shares(counts: np.ndarray) -> list[float]:
    total = counts.sum()
    return (counts / total).tolist() if total else [float("nan")] * len(counts)


def dataset_summary(dataset: TrajectoryDataset, max_steps: int = 0, seed: int = 0
                    ) -> dict[str, Any]:
    """What a collection holds, as a small JSON-ready dict (to keep beside a trained predictor
    when the dataset itself is too large to share).

    Keys: ``config`` (the collection config), ``n_beams``, ``max_range``, ``n_episodes``,
    ``n_trajectories``, ``n_steps``, ``trajectory_length`` (mean, median, min, max steps),
    ``split`` (held-out fraction, seed, trajectories per side), ``outcomes`` (trajectories per
    outcome name), ``outcomes_by_policy`` (the same per behaviour policy), and ``hits``: the share
    of beams per class of :data:`HIT_CLASSES` (``classes``) and per
    :class:`~uncertain_crowd.core.lidar.HitKind` (``kinds``), over all steps or, with
    ``max_steps`` > 0, over a seeded uniform sample of that many steps (``n_steps_counted``).
    """
    from uncertain_crowd.env import OUTCOME_CODES

    if isinstance(max_steps, bool) or int(max_steps) != max_steps or max_steps < 0:
        raise ValueError(f"max_steps must be an integer >= 0 (0: all steps), got {max_steps!r}")
    t = dataset.trajectories
    names = {code: name for name, code in OUTCOME_CODES.items()}

    def outcome_counts(rows: np.ndarray) -> dict[str, int]:
        counts = np.bincount(rows["outcome"].astype(np.int64), minlength=len(names))
        return {names[k]: int(c) for k, c in enumerate(counts)}

    lengths = t["length"].astype(np.int64)
    shard_steps = np.array([len(s.arrays["hits"]) for s in dataset.shards], np.int64)
    total = int(shard_steps.sum())
    if 0 < max_steps < total:
        picked = np.sort(np.random.default_rng(seed).choice(total, int(max_steps), replace=False))
    else:
        picked = None
    code_counts = np.zeros(256, np.int64)
    offsets = np.concatenate([[0], np.cumsum(shard_steps)])
    for k, shard in enumerate(dataset.shards):
        hits = shard.arrays["hits"]
        if picked is not None:
            rows = picked[(picked >= offsets[k]) & (picked < offsets[k + 1])] - offsets[k]
            hits = hits[rows]
        code_counts += np.bincount(np.asarray(hits).ravel(), minlength=256)
    codes = np.arange(256, dtype=np.uint8)
    class_counts = np.bincount(hit_classes(codes), weights=code_counts, minlength=len(HIT_CLASSES))
    kind_counts = np.bincount(codes & 0x7F, weights=code_counts, minlength=128)[:len(HitKind)]
    held = dataset.held_out
    return {
        "config": dataset.manifest["config"], "n_beams": dataset.n_beams,
        "max_range": dataset.max_range,
        "n_episodes": int(len(np.unique(t["episode"]))), "n_trajectories": int(len(t)),
        "n_steps": int(lengths.sum()),
        "trajectory_length": {"mean": float(lengths.mean()), "median": float(np.median(lengths)),
                              "min": int(lengths.min()), "max": int(lengths.max())},
        "split": {"held_out_fraction": dataset.held_out_fraction,
                  "split_seed": dataset.split_seed, "train_trajectories": int((~held).sum()),
                  "held_out_trajectories": int(held.sum())},
        "outcomes": outcome_counts(t),
        "outcomes_by_policy": {name: outcome_counts(t[t["policy"] == p])
                               for p, name in enumerate(dataset.policies)},
        "hits": {"n_steps_counted": int(total if picked is None else len(picked)),
                 "classes": dict(zip(HIT_CLASSES, _shares(class_counts))),
                 "kinds": {k.name.lower(): s for k, s in zip(HitKind, _shares(kind_counts))}},
    }
