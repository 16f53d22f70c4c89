"""Collect the predictor's training data: a behaviour policy drives the robots of the training
scenarios, and every robot's whole trajectory is stored (paper section IV-D: "we use the trained
navigation network ... to collect training data in the multi-scenario environment").

Per robot and step: the scan (what the robot sees), its velocity and goal observation, the action
it took, what each beam hit (wall / static obstacle, robot, dynamic obstacle, and whether that
object is a noisy one), its pose, and per trajectory the outcome. The on-disk format (shards of
memory-mappable ``.npy`` files, scans in uint16 millimetres) and the 80/20 split by trajectory
are described in :mod:`trainers.predictor.dataset`.

- **Seeded.** Episode ``k`` resets the env with ``episode_seed(seed, k)`` (a 63-bit number from
  ``SeedSequence(seed, spawn_key=(k,))``); the policy is reset with that seed too, and the
  optional action noise comes from a generator derived from it. An episode's data depend on
  ``(seed, k)`` and the config only, so a collection is reproducible episode by episode.
- **Resumable.** Episodes are written in shards of up to ``episodes_per_shard`` whole episodes
  (episodes [k E, (k + 1) E), named by their first episode); a shard is written into
  ``shard_<start>.partial/`` and renamed when complete. Re-running with the same output folder
  deletes half-written shards and collects only the episodes no complete shard holds, so no
  trajectory is ever stored twice. Raising ``episodes`` extends a finished collection (lowering
  it deletes nothing). The rest of the config must match the folder's ``manifest.json`` (an
  error lists what differs).
- **Parallel.** ``workers`` > 1 collects that many shards at once in separate processes; the
  data are the same as with one process.
- **Behaviour policies.** ``orca`` and ``social_force`` (navground, privileged state: see
  :mod:`policies.classical`) and ``goal_seeker`` (the smoke-test controller); with several,
  episode ``k`` uses ``policies[k % len(policies)]``. A trained-policy checkpoint is not
  supported yet (the trained baseline comes with the SAC work).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import tyro

from policies.base import Policy
from trainers.common.env_spec import EnvSpec, make_env, parse_env_options
from trainers.common.policy_loading import CLASSICAL_POLICIES, make_policy, policy_file
from trainers.predictor.dataset import (
    FORMAT,
    NOISY_FLAG,
    SCAN_UNIT_M,
    STEP_ARRAYS,
    TRAJECTORY_DTYPE,
    VERSION,
    remove_partial_shards,
    scans_to_storage,
    shard_dirs,
    write_shard,
)

BEHAVIOUR_POLICIES = CLASSICAL_POLICIES
# config keys that may change between runs into the same folder
_RESUMABLE_KEYS = ("episodes", "progress", "workers")


@dataclass
class CollectArgs:
    """Collect the predictor's training data: a behaviour policy drives the robots of the
    training scenarios and every robot's trajectory (scans, velocities, actions, what each beam
    hit, poses, outcome) is stored in shards. Resumable: re-run with the same --out to continue."""

    out: Path = Path("runs/predictor_data")
    """Dataset folder (created; an existing collection there is resumed, never duplicated)."""
    env: Annotated[EnvSpec, tyro.conf.OmitArgPrefixes] = field(
        default_factory=lambda: EnvSpec("multi_scenario"))
    """The training scenario, robots, time limit and options."""
    policies: tuple[str, ...] = ("orca", "social_force")
    """Behaviour policies: `orca`, `social_force` (navground, privileged state), `goal_seeker`;
    episode k uses policies[k % len(policies)]."""
    episodes: int = 1000
    """Total number of episodes in the folder (raise it and re-run to extend a collection)."""
    seed: int = 0
    """Base seed: episode k uses a seed derived from (seed, k); also seeds the 80/20 split."""
    action_noise: float = 0.0
    """Std of Gaussian noise added to the behaviour policy's (v, w), for more varied data."""
    episodes_per_shard: int = 50
    """Episodes per shard (the unit of resumption: an interrupted shard is redone)."""
    workers: int = 1
    """Processes collecting shards at once (the data do not depend on it)."""
    progress: bool = True
    """Show a progress bar."""


def episode_seed(seed: int, k: int) -> int:
    """The env seed of episode ``k`` of a collection seeded with ``seed`` (63 bits)."""
    state = np.random.SeedSequence(int(seed), spawn_key=(int(k),)).generate_state(2, np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1]))


def make_behaviour_policy(name: str) -> Policy:
    """A behaviour policy by name: ``orca``, ``social_force`` or ``goal_seeker``."""
    if name in CLASSICAL_POLICIES:
        return make_policy(name)[0]
    if name.endswith((".pth", ".zip")) or policy_file(name) is not None or Path(name).exists():
        raise ValueError(
            f"behaviour policy {name!r} looks like a checkpoint; trained behaviour policies are "
            f"not supported yet; valid policies: {list(BEHAVIOUR_POLICIES)}"
        )
    raise ValueError(
        f"unknown behaviour policy {name!r}; valid policies: {list(BEHAVIOUR_POLICIES)}")


def hit_codes(state: Any) -> np.ndarray:
    """Stored hit codes (``HitKind | NOISY_FLAG``), ``(n, B)``, of the last observation's scan in
    a ``world_state(scan=True)`` snapshot: what each beam hit, flagged where it has perception
    noise."""
    codes = state.scan.kind.astype(np.uint8)
    codes[state.beam_noise_std() > 0] |= NOISY_FLAG
    return codes


def run_recorded_episode(env: Any, policy: Policy, seed: int, action_noise: float = 0.0
                         ) -> list[dict[str, Any]]:
    """One episode; returns per robot (in robot order) its trajectory as arrays.

    Each trajectory dict holds the :data:`~trainers.predictor.dataset.STEP_ARRAYS` (scans in metres,
    float32) and ``robot``, ``outcome`` (code, see ``uncertain_crowd.env.OUTCOME_CODES``).
    """
    base = env.unwrapped
    if base.obs_format != "flat":
        raise ValueError("collection needs the env's flat observations (obs_format='flat')")
    obs, _ = env.reset(seed=seed)
    policy.reset(env, seed)
    noise_rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))
    layout = base.obs_layout
    index = {a: i for i, a in enumerate(base.possible_agents)}
    n = len(index)
    record: list[dict[str, list]] = [{k: [] for k in STEP_ARRAYS} for _ in range(n)]
    outcome = np.zeros(n, np.int8)

    def observe(observations: dict[str, np.ndarray]) -> None:
        w = base.world_state(scan=True)
        codes = hit_codes(w)
        for k, i in enumerate(w.scan.robots):
            o = observations[base.possible_agents[i]]
            r = record[i]
            r["scans"].append(o[layout["scan"]])
            r["hits"].append(codes[k])
            r["velocities"].append(o[layout["velocity"]])
            r["goals"].append(o[layout["goal"]])
            r["poses"].append((w.positions[i, 0], w.positions[i, 1], w.headings[i]))

    space = base.action_space(base.possible_agents[0])
    observe(obs)
    while base.agents:
        actions = policy.act(obs, env)
        live = list(actions)
        a = np.stack([np.asarray(actions[x], np.float64).reshape(2) for x in live])
        if action_noise > 0:
            a += noise_rng.normal(0.0, action_noise, a.shape)
        # the command the env applies (it clips to the bounds too), which is what we store
        a = np.clip(a, space.low, space.high).astype(np.float32)
        actions = dict(zip(live, a))
        for agent, act in actions.items():
            record[index[agent]]["actions"].append(act)
        obs, _, terms, truncs, infos = env.step(actions)
        for agent in obs:
            if terms[agent] or truncs[agent]:
                outcome[index[agent]] = infos[agent]["outcome_code"]
        observe(obs)
    return [_trajectory(r, i, int(outcome[i])) for i, r in enumerate(record)]


_STEP_DTYPES = {"scans": np.float32, "hits": np.uint8, "velocities": np.float32,
                "goals": np.float32, "actions": np.float32, "poses": np.float32}


def _trajectory(record: dict[str, list], robot: int, outcome: int) -> dict[str, Any]:
    """One robot's recorded steps as arrays; the last step has no action (NaN)."""
    record["actions"].append(np.full(2, np.nan, np.float32))
    return {**{k: np.asarray(record[k], dtype) for k, dtype in _STEP_DTYPES.items()},
            "robot": robot, "outcome": outcome}


class _ShardBuffer:
    """Trajectories of whole episodes, waiting to be written as one shard."""

    def __init__(self, max_range: float):
        self.max_range = max_range
        self.steps: dict[str, list[np.ndarray]] = {k: [] for k in STEP_ARRAYS}
        self.rows: list[tuple] = []
        self.n_steps = 0
        self.first_episode: int | None = None
        self.n_episodes = 0

    def add(self, episode: int, seed: int, policy: int, trajectories: list[dict]) -> None:
        if self.first_episode is None:
            self.first_episode = episode
        self.n_episodes += 1
        for t in trajectories:
            length = len(t["scans"])
            self.rows.append((self.n_steps, length, episode, t["robot"], t["outcome"], seed,
                              policy))
            self.n_steps += length
            for k in STEP_ARRAYS:
                value = t[k]
                self.steps[k].append(scans_to_storage(value, self.max_range) if k == "scans"
                                     else value)

    def write(self, root: Path) -> Path:
        assert self.first_episode is not None  # a shard holds at least one episode (add)
        steps = {k: np.concatenate(v) for k, v in self.steps.items()}
        trajs = np.array(self.rows, dtype=TRAJECTORY_DTYPE)
        span = (self.first_episode, self.first_episode + self.n_episodes)
        return write_shard(root, span, steps, trajs)


def plan_shards(covered: list[tuple[int, int]], episodes: int, per_shard: int
                ) -> list[tuple[int, int]]:
    """The episode ranges [start, end) still to collect, one per shard: every episode below
    ``episodes`` that no complete shard covers, cut at multiples of ``per_shard``."""
    done = np.zeros(episodes, bool)
    for a, b in covered:
        done[a:min(b, episodes)] = True
    chunks, k = [], 0
    while k < episodes:
        if done[k]:
            k += 1
            continue
        stop, end = k, min((k // per_shard + 1) * per_shard, episodes)
        while stop < end and not done[stop]:
            stop += 1
        chunks.append((k, stop))
        k = stop
    return chunks


class _Collector:
    """One process's env and behaviour policies; collects and writes whole shards."""

    def __init__(self, args: CollectArgs):
        self.args = args
        self.policies = [make_behaviour_policy(p) for p in args.policies]
        self.env = make_env(args.env)

    def run(self, chunk: tuple[int, int], on_episode: Callable[[int], None] | None = None
            ) -> tuple[int, int]:
        """Collect episodes [start, end) and write their shard; returns (episodes, steps)."""
        buffer = _ShardBuffer(self.env.lidar.max_range)
        for k in range(*chunk):
            seed = episode_seed(self.args.seed, k)
            p = k % len(self.policies)
            trajectories = run_recorded_episode(self.env, self.policies[p], seed,
                                                self.args.action_noise)
            buffer.add(k, seed, p, trajectories)
            if on_episode is not None:
                on_episode(sum(len(t["scans"]) for t in trajectories))
        buffer.write(Path(self.args.out))
        return chunk[1] - chunk[0], buffer.n_steps


_WORKER: dict[str, _Collector] = {}


def _worker_init(args: CollectArgs) -> None:
    _WORKER["collector"] = _Collector(args)


def _worker_run(chunk: tuple[int, int]) -> tuple[int, int]:
    return _WORKER["collector"].run(chunk)


def _manifest(args: CollectArgs, env: Any) -> dict[str, Any]:
    lidar = env.unwrapped.lidar
    config: dict[str, Any] = {k: (str(v) if isinstance(v, Path) else v)
                              for k, v in asdict(args).items()}
    config.update(config.pop("env"))  # the manifest keeps the flat keys it always had
    config["env_options"] = args.env.options()
    config["policies"] = list(args.policies)
    config.pop("out")
    import uncertain_crowd

    return {
        "format": FORMAT, "version": VERSION, "n_beams": lidar.n_beams,
        "fov_deg": lidar.fov_deg, "max_range": lidar.max_range,
        "angles": lidar.angles.tolist(), "scan_unit_m": SCAN_UNIT_M,
        "dt": env.unwrapped.dt, "robot_radius": env.unwrapped.robot_radius,
        "uncertain_crowd_version": uncertain_crowd.__version__, "config": config,
    }


def _check_manifest(path: Path, new: dict[str, Any]) -> None:
    old = json.loads(path.read_text())
    if old.get("format") != FORMAT:
        raise ValueError(
            f"{path} is not a trajectory dataset manifest (format {old.get('format')!r})")
    a = {k: v for k, v in old["config"].items() if k not in _RESUMABLE_KEYS}
    b = {k: v for k, v in json.loads(json.dumps(new["config"])).items()
         if k not in _RESUMABLE_KEYS}
    # options written as strings by earlier versions compare by their typed values
    a["env_options"] = parse_env_options(a.get("env_options", {}))
    diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    if diff:
        details = ", ".join(f"{k}: folder {a.get(k)!r} vs now {b.get(k)!r}" for k in diff)
        raise ValueError(
            f"{path.parent} holds a collection with another config ({details}); resume with the "
            f"same options or choose another --out folder"
        )


def collect(args: CollectArgs) -> Path:
    """Run the collection ``args`` describes (resuming in ``args.out``); returns the folder.

    With ``args.workers`` > 1, shards are collected by that many processes at once; the data are
    the same as with one (each episode depends on its seed alone)."""
    from tqdm import tqdm

    if args.episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {args.episodes!r}")
    if args.episodes_per_shard < 1:
        raise ValueError(f"episodes_per_shard must be >= 1, got {args.episodes_per_shard!r}")
    if args.workers < 1:
        raise ValueError(f"workers must be >= 1, got {args.workers!r}")
    if not np.isfinite(args.action_noise) or args.action_noise < 0:
        raise ValueError(f"action_noise must be >= 0, got {args.action_noise!r}")
    if not args.policies:
        raise ValueError(f"give at least one behaviour policy; valid: {list(BEHAVIOUR_POLICIES)}")
    collector = _Collector(args)  # validates the policies and the env options
    env = collector.env
    if env.lidar.max_range / SCAN_UNIT_M > np.iinfo(np.uint16).max:
        raise ValueError(f"max_range {env.lidar.max_range} m does not fit uint16 millimetres")
    root = Path(args.out)
    root.mkdir(parents=True, exist_ok=True)
    manifest = _manifest(args, env)
    manifest_path = root / "manifest.json"
    if manifest_path.exists():
        _check_manifest(manifest_path, manifest)
    else:
        manifest_path.write_text(json.dumps(manifest, indent=1))
    remove_partial_shards(root)
    covered = [tuple(json.loads((d / "meta.json").read_text())["episodes"])
               for d in shard_dirs(root)]
    chunks = plan_shards(covered, args.episodes, args.episodes_per_shard)
    todo = sum(b - a for a, b in chunks)
    bar = tqdm(total=args.episodes, initial=args.episodes - todo, unit="episode",
               desc=f"collect {args.env.scenario}", disable=not args.progress)
    steps = 0
    if args.workers == 1 or len(chunks) <= 1:
        def on_episode(n: int) -> None:
            nonlocal steps
            steps += n
            bar.update(1)
            bar.set_postfix(steps=steps)

        for chunk in chunks:
            collector.run(chunk, on_episode)
    else:
        import multiprocessing as mp

        # forkserver, not fork: a fork copies the locks this process's threads hold
        methods = mp.get_all_start_methods()
        context = mp.get_context("forkserver" if "forkserver" in methods else "spawn")
        with context.Pool(min(args.workers, len(chunks)), _worker_init, (args,)) as pool:
            for n_episodes, n_steps in pool.imap_unordered(_worker_run, chunks):
                steps += n_steps
                bar.update(n_episodes)
                bar.set_postfix(steps=steps)
    bar.close()
    env.close()
    return root


def main(args: CollectArgs) -> Path:
    """``uncertain-crowd collect``: collect and print the dataset folder."""
    root = collect(args)
    print(f"Dataset: {root.resolve()}")
    return root
