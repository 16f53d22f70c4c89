"""Parameter-shared decentralised SAC on the multi-robot env (paper sections IV-B, IV-C).

Every live robot acts with the same actor, and every robot's transition goes into one replay
buffer. An episode is one reset of the multi-robot world; it lasts until every robot has ended.
Each env step:

1. the live robots' observations become actor inputs through the policy's observer (the frozen
   predictor, one step at a time with a hidden state per robot reset at the episode start, or
   the three-scan stack; :mod:`policies.observers`);
2. all live robots act at once: uniform random actions for the first ``random_transitions``
   transitions, then samples of the actor;
3. one transition per robot that acted is stored, its last one included: ``terminated`` is 1 on
   arrival or collision and 0 on a time-limit truncation (the target bootstraps through it);
   a robot that has ended stores nothing more;
4. once ``learning_starts`` transitions are stored, ``utd`` gradient updates per stored
   transition are made (:class:`trainers.sac.learner.SoftActorCritic`).

Randomness: the env is reset with a seed derived from (seed, episode) (:func:`episode_seed`);
actions, updates and replay sampling draw from their own ``torch.Generator`` /
``numpy.random.Generator``, whose states are checkpointed. Checkpoints are taken at episode
boundaries, so a resumed run continues bit for bit: same weights after the same updates as a run
that was never interrupted (with the replay buffer saved, ``save_buffer``).

Evaluation every ``eval_every`` episodes: ``eval_episodes`` episodes on held-out seeds
(``eval_seed + j``), deterministic actions ``squash(mean)`` (balanced mode), success / collision /
stuck rates per robot-episode.

A run folder holds ``config.json``, ``checkpoint.pt`` (actor, critics, targets, optimisers,
temperature, schedule state, RNG states, config, versions), ``replay_buffer.npz`` (only with
``save_buffer``: an exact resume), ``policy.pt``
(the actor, and the predictor for the uncertainty-aware policy: :class:`policies.learned.
LearnedPolicy`), ``best_policy.pt`` (the same at the evaluation with the highest success rate so
far), ``metrics.csv`` (one row per episode), ``eval.csv`` and ``tb/`` (TensorBoard).

Per episode (``metrics.csv``; TensorBoard ``charts/*`` and ``losses/*`` with the episode as step):
the mean return per robot (``reward``), success / collision / stuck rates of its robots, alpha,
the policy entropy (``-mean log pi`` of the squashed actions in the actor updates) and that of
the Gaussian before the squashing (``gaussian_entropy``: for the uncertainty-aware actor, set by
the mapped std, the entropy of the paper's Fig. 7), the losses, ``sps`` (robot transitions
per second of wall time, updates included), ``updates_per_s`` (per second of update time) and
the ``multi_scenario`` member drawn. ``eval.csv`` / ``eval/*``: the evaluations.
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from policies.atomic_io import atomic_open, library_versions, write_text_atomic
from policies.checkpoint_io import load_checked, save_checkpoint
from trainers.common.env_spec import make_env
from trainers.common.interruption import signals_deferred
from trainers.common.run_lock import RunLock
from trainers.sac.assembly import CsvLog, assemble_run, episode_seed, outcome_rates
from trainers.sac.config import TrainConfig
from uncertain_crowd.env import outcome_name

CHECKPOINT_FORMAT = "uncertain-crowd/sac-checkpoint"
CHECKPOINT_VERSION = 1
METRIC_FIELDS = (
    "episode", "transitions", "updates", "wall_s", "steps", "robots", "reward", "success_rate",
    "collision_rate", "stuck_rate", "alpha", "policy_entropy", "critic_loss", "actor_loss",
    "alpha_loss", "q_mean", "learning_rate", "sps", "updates_per_s", "member", "gaussian_entropy",
)
_STAT_COLUMNS = {"losses/critic": "critic_loss", "losses/actor": "actor_loss",
                 "losses/alpha": "alpha_loss", "losses/q_mean": "q_mean",
                 "charts/policy_entropy": "policy_entropy",
                 "charts/gaussian_entropy": "gaussian_entropy"}
PROBE_STATES = 1000  # buffer states of the in-training uncertainty probe
EVAL_FIELDS = ("episode", "updates", "transitions", "wall_s", "robot_episodes", "success_rate",
               "collision_rate", "stuck_rate", "reward", "time_to_goal_s")


@dataclass
class TrainResult:
    """What a call of :func:`train` or :func:`resume` did."""

    run_dir: Path
    episodes_done: int
    finished: bool
    last_eval: dict[str, float] | None


class Trainer:
    """One SAC run: the env, the learner, the buffer, the RNGs and the run folder."""

    def __init__(self, cfg: TrainConfig, run_dir: Path, state: dict[str, Any] | None = None):
        """``cfg``: a resolved configuration (:func:`~trainers.sac.assembly.assemble_run` builds
        the run from it); ``state``: a checkpoint to continue from."""
        parts = assemble_run(cfg)
        cfg = parts.cfg
        self.cfg, self.run_dir, self.device = cfg, Path(run_dir), parts.device
        self.env, self.predictor, self.sac = parts.env, parts.predictor, parts.sac
        self.observer, self.buffer, self.lr_schedule = (parts.observer, parts.buffer,
                                                        parts.lr_schedule)
        self.act_gen, self.update_gen = parts.act_gen, parts.update_gen
        self.replay_rng, self.probe_rng = parts.replay_rng, parts.probe_rng
        self.n_robots = len(self.env.unwrapped.possible_agents)
        self.n_beams = self.env.unwrapped.lidar.n_beams
        self.max_range = self.env.unwrapped.lidar.max_range
        # the in-training uncertainty probe's fixed states: drawn once from the buffer with
        # probe_rng (training's random streams stay as they are), checkpointed
        self.probe_states: torch.Tensor | None = None
        self.episode = 0
        self.credit = 0.0
        self.elapsed_s = 0.0
        self.last_eval: dict[str, float] | None = None
        self.best_eval: dict[str, float] | None = None
        self.eval_env = None
        self.low = self.sac.actor.action_low
        self.high = self.sac.actor.action_high
        if state is not None:
            self._load_state(state)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self.run_dir / "config.json", json.dumps(cfg.to_json(), indent=2) + "\n")
        keep = self.episode if state is not None else None
        self.metrics = CsvLog(self.run_dir / "metrics.csv", METRIC_FIELDS, keep)
        self.evals = CsvLog(self.run_dir / "eval.csv", EVAL_FIELDS, keep)
        from torch.utils.tensorboard import SummaryWriter

        self.writer = SummaryWriter(str(self.run_dir / "tb"),
                                    purge_step=self.episode if state is not None else None)

    # -------------------------------------------------------------------------- episodes
    def run_episode(self) -> dict[str, Any]:
        """Collect one training episode (with its updates); returns its statistics."""
        cfg, env, buf = self.cfg, self.env, self.buffer
        assert cfg.seed is not None and cfg.learning_starts is not None  # resolved: a preset's
        ep = self.episode
        lr = self.lr_schedule(ep)
        self.sac.set_lr(lr)
        t0 = time.perf_counter()
        obs, _ = env.reset(seed=episode_seed(cfg.seed, ep))
        names = env.possible_agents
        index = {a: i for i, a in enumerate(names)}
        idx = np.array([index[a] for a in env.agents])
        current = np.zeros((self.n_robots, buf.obs_dim), np.float32)
        current[idx] = self.observer.reset(idx, np.stack([obs[names[i]] for i in idx]))
        returns = np.zeros(self.n_robots)
        outcomes: list[str] = []
        stats: dict[str, list[float]] = {}
        steps = transitions = updates = 0
        update_time = 0.0
        while env.agents:
            live = np.array([index[a] for a in env.agents])
            x = current[live]
            actions = self._actions(x)
            obs, rewards, terms, truncs, infos = env.step(
                {names[i]: actions[k] for k, i in enumerate(live)})
            next_x = self.observer.step(live, np.stack([obs[names[i]] for i in live]))
            reward = np.array([rewards[names[i]] for i in live], np.float32)
            terminated = np.array([terms[names[i]] for i in live], np.float32)
            buf.add(x, actions, reward, next_x, terminated, live, ep)
            current[live] = next_x
            returns[live] += reward
            outcomes += [outcome_name(infos[names[i]]["outcome_code"]) for i in live
                         if terms[names[i]] or truncs[names[i]]]
            steps += 1
            transitions += len(live)
            # the second test holds whenever the first does, unless the run resumed without
            # its buffer: then the updates wait until it holds learning_starts transitions again
            if buf.added >= cfg.learning_starts and \
                    len(buf) >= min(cfg.learning_starts, buf.capacity):
                tu = time.perf_counter()
                updates += self._learn(len(live), stats)
                update_time += time.perf_counter() - tu
        wall = time.perf_counter() - t0
        row = {
            "episode": ep, "transitions": buf.added, "updates": self.sac.updates, "steps": steps,
            "robots": self.n_robots, "reward": float(returns.mean()), **outcome_rates(outcomes),
            "alpha": self.sac.alpha, "learning_rate": lr, "sps": transitions / wall,
            "updates_per_s": updates / update_time if updates else 0.0,
            "member": env.unwrapped.world_state().scenario,
            **{col: float(np.mean(stats[k])) for k, col in _STAT_COLUMNS.items() if k in stats},
        }
        self.episode += 1
        return row

    def _actions(self, x: np.ndarray) -> np.ndarray:
        """Uniform random actions for the first ``random_transitions`` transitions, then samples
        of the actor at the inputs ``x`` of the live robots."""
        assert self.cfg.random_transitions is not None  # resolved: a preset's
        if self.buffer.added < self.cfg.random_transitions:
            u = torch.rand(len(x), 2, generator=self.act_gen)
            return (self.low + (self.high - self.low) * u).numpy()
        return self.sac.actor.act(torch.from_numpy(x).to(self.device), False,
                                  self.act_gen).cpu().numpy()

    def _learn(self, n_stored: int, stats: dict[str, list[float]]) -> int:
        """``utd`` gradient updates per stored transition (the fractional part carried over);
        appends their statistics to ``stats``, returns the number of updates made."""
        cfg = self.cfg
        assert cfg.utd is not None and cfg.batch_size is not None  # resolved: a preset's
        self.credit += n_stored * cfg.utd
        updates = 0
        while self.credit >= 1.0:
            batch = self.buffer.sample(cfg.batch_size, self.replay_rng, self.device)
            for k, v in self.sac.update(batch, self.update_gen).items():
                stats.setdefault(k, []).append(v)
            self.credit -= 1.0
            updates += 1
        return updates

    # ------------------------------------------------------------------------------ eval
    def evaluate(self) -> dict[str, float]:
        """Deterministic episodes on the held-out seeds ``eval_seed + j``."""
        from policies.learned import LearnedPolicy
        from trainers.evaluation.episodes import run_episode

        cfg = self.cfg
        assert cfg.eval_episodes is not None and cfg.eval_seed is not None  # resolved
        if self.eval_env is None:
            self.eval_env = make_env(cfg.env_spec(cfg.eval_scenario))
        policy = LearnedPolicy(self.sac.actor, self.predictor, deterministic=True)
        outcomes, rewards, times = [], [], []
        for j in range(cfg.eval_episodes):
            result = run_episode(self.eval_env, policy, cfg.eval_seed + j)
            for r in result.robots:
                outcomes.append(r.outcome)
                rewards.append(r.total_reward)
                if r.outcome == "success":
                    times.append(r.time_s)
        self.sac.actor.train()
        return {"robot_episodes": len(outcomes), **outcome_rates(outcomes),
                "reward": float(np.mean(rewards)) if rewards else 0.0,
                "time_to_goal_s": float(np.mean(times)) if times else float("nan")}

    # ------------------------------------------------------------------------ checkpoints
    def _state(self) -> dict[str, Any]:
        assert self.cfg.seed is not None  # resolved: a preset's
        return {
            "format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
            "config": self.cfg.to_json(), "episode": self.episode, "credit": self.credit,
            "transitions": self.buffer.added, "elapsed_s": self.elapsed_s,
            "learner": self.sac.state_dict(),
            "rng": {"act": self.act_gen.get_state(), "update": self.update_gen.get_state(),
                    "replay": self.replay_rng.bit_generator.state,
                    "env_seed_of_next_episode": episode_seed(self.cfg.seed, self.episode)},
            "buffer_saved": self.cfg.save_buffer, "last_eval": self.last_eval,
            "best_eval": self.best_eval,
            "probe_states": self.probe_states,
            "probe_rng": self.probe_rng.bit_generator.state,
            "versions": library_versions(),
        }

    def save_checkpoint(self) -> Path:
        """Write ``checkpoint.pt`` (and ``replay_buffer.npz``, ``policy.pt``) atomically."""
        from policies.learned import save_policy

        d = self.run_dir
        with signals_deferred():  # Ctrl-C or SIGTERM waits until the three files agree
            if self.cfg.save_buffer:
                with atomic_open(d / "replay_buffer.npz", "wb") as f:
                    self.buffer.save(f)
            # the policy before the checkpoint: a checkpoint that says "finished" (what the
            # study takes as done) always has its final policy.pt beside it, even if the
            # process dies between the two writes
            save_policy(d / "policy.pt", self.sac.actor, self.predictor,
                        {"episode": self.episode, "updates": self.sac.updates,
                         "config": self.cfg.to_json(), "last_eval": self.last_eval})
            save_checkpoint(self._state(), d / "checkpoint.pt")
        return d / "checkpoint.pt"

    def _keep_best(self) -> None:
        """``best_policy.pt``: the actor at the in-training evaluation with the highest success
        rate so far (the latest of equals), a checkpoint to select on the evaluation seeds and
        then test on others (training curves at these budgets go up and down)."""
        from policies.learned import save_policy

        e = self.last_eval
        assert e is not None  # called right after an evaluation
        if self.best_eval is not None and e["success_rate"] < self.best_eval["success_rate"]:
            return
        self.best_eval = {**e, "episode": self.episode, "updates": self.sac.updates}
        save_policy(self.run_dir / "best_policy.pt", self.sac.actor, self.predictor,
                    {"episode": self.episode, "updates": self.sac.updates,
                     "config": self.cfg.to_json(), "last_eval": e,
                     "selected_by": "the highest success rate of the in-training evaluations "
                                    "(eval_scenario, eval_episodes on seeds eval_seed + j)"})

    def _load_state(self, state: dict[str, Any]) -> None:
        self.sac.load_state_dict(state["learner"])
        self.act_gen.set_state(state["rng"]["act"])
        self.update_gen.set_state(state["rng"]["update"])
        self.replay_rng.bit_generator.state = state["rng"]["replay"]
        self.episode = int(state["episode"])
        self.credit = float(state["credit"])
        self.elapsed_s = float(state["elapsed_s"])
        self.last_eval = state.get("last_eval")
        self.best_eval = state.get("best_eval")
        self.probe_states = state.get("probe_states")
        if "probe_rng" in state:
            self.probe_rng.bit_generator.state = state["probe_rng"]
        buffer_file = self.run_dir / "replay_buffer.npz"
        if state.get("buffer_saved") and buffer_file.exists():
            self.buffer.load(buffer_file)
            if self.buffer.added != int(state["transitions"]):
                raise ValueError(
                    f"{buffer_file} holds {self.buffer.added} transitions, the checkpoint expects "
                    f"{state['transitions']}: the two files come from different moments")
        else:
            warnings.warn(f"resuming {self.run_dir} without its replay buffer (train with "
                          f"--save-buffer True to keep it): the buffer refills with the current "
                          f"policy's transitions from this episode on and the updates resume "
                          f"once it holds learning_starts ({self.cfg.learning_starts}) again, so "
                          f"the run will not match an uninterrupted one", stacklevel=2)
            self.buffer.added = int(state["transitions"])

    # ------------------------------------------------------------------------------ loop
    def run(self, max_minutes: float | None = None, progress: bool = True) -> TrainResult:
        """Train until ``cfg.episodes`` episodes are done or ``max_minutes`` have passed (then
        checkpoint and return; :func:`resume` continues)."""
        from tqdm import tqdm

        cfg = self.cfg
        # options every preset sets: not None in a resolved configuration
        assert cfg.episodes is not None and cfg.eval_every is not None
        assert cfg.checkpoint_every is not None
        start = time.perf_counter()
        bar = tqdm(total=cfg.episodes, initial=self.episode, unit="episode", disable=not progress,
                   desc=f"SAC {cfg.policy}", dynamic_ncols=True)
        recent: list[float] = []
        timed_out = False
        try:
            while self.episode < cfg.episodes:
                t = time.perf_counter()
                row = self.run_episode()
                ep = row["episode"]
                due = (ep + 1) % cfg.eval_every == 0 or self.episode == cfg.episodes
                if due and cfg.eval_episodes:
                    self.last_eval = self.evaluate()
                # the logs are written with Ctrl-C and SIGTERM held: an interrupt inside
                # TensorBoard's event queue can leave its writer thread waiting forever, and the
                # final flush with it
                with signals_deferred():
                    self._log(row, due, t)
                recent = (recent + [row["success_rate"]])[-10:]
                bar.update(1)
                bar.set_postfix(success=f"{np.mean(recent):.2f}", alpha=f"{row['alpha']:.3f}",
                                updates=self.sac.updates)
                timed_out = (max_minutes is not None
                             and time.perf_counter() - start > 60.0 * max_minutes)
                if (self.episode % cfg.checkpoint_every == 0 or self.episode == cfg.episodes
                        or timed_out):
                    self.save_checkpoint()
                if timed_out:
                    break
        finally:
            bar.close()
            self.writer.flush()
        finished = self.episode >= cfg.episodes
        return TrainResult(self.run_dir, self.episode, finished, self.last_eval)

    def _log(self, row: dict[str, Any], evaluated: bool, started: float) -> None:
        """An episode's logs, and those of the evaluation that followed it (``started``: the
        episode's start, ``time.perf_counter()``)."""
        ep = row["episode"]
        if evaluated:
            if self.cfg.eval_episodes:
                self._log_eval(ep)
                self._keep_best()
            self._log_sensitivity(ep)
        self.elapsed_s += time.perf_counter() - started
        row["wall_s"] = self.elapsed_s
        self._log_episode(row)

    def _log_episode(self, row: dict[str, Any]) -> None:
        self.metrics.add(row)
        ep, w = row["episode"], self.writer
        for k in ("reward", "success_rate", "collision_rate", "stuck_rate", "alpha",
                  "policy_entropy", "gaussian_entropy", "learning_rate"):
            if k in row:
                w.add_scalar(f"charts/{k}", row[k], ep)
        w.add_scalar("charts/SPS", row["sps"], ep)
        w.add_scalar("charts/updates_per_s", row["updates_per_s"], ep)
        w.add_scalar("charts/episode_steps", row["steps"], ep)
        for k in ("critic_loss", "actor_loss", "alpha_loss", "q_mean"):
            if k in row:
                w.add_scalar(f"losses/{k.removesuffix('_loss')}", row[k], ep)

    def _log_sensitivity(self, ep: int) -> None:
        """TensorBoard ``sensitivity/*``: the deterministic action's response to scaling the
        uncertainty input from c = 0 to 2 on fixed buffer states
        (:func:`trainers.evaluation.sensitivity. sensitivity`; uncertainty-aware policy only), so a
        run shows whether the mechanism is learned."""
        from trainers.evaluation.sensitivity import sensitivity

        if self.cfg.policy != "uncertainty" or self.buffer.size < PROBE_STATES:
            return
        if self.probe_states is None:
            idx = self.probe_rng.choice(self.buffer.size, PROBE_STATES, replace=False)
            self.probe_states = torch.from_numpy(self.buffer.obs[idx].copy())
        base = self.env.unwrapped
        for k, v in sensitivity(self.sac.actor, self.probe_states, base.lidar.angles,
                                base.robot_radius).items():
            self.writer.add_scalar(f"sensitivity/{k}", v, ep)
        self.sac.actor.train()

    def _log_eval(self, ep: int) -> None:
        e = self.last_eval
        assert e is not None  # called right after an evaluation
        self.evals.add({"episode": ep, "updates": self.sac.updates,
                        "transitions": self.buffer.added, "wall_s": self.elapsed_s, **e})
        for k in ("success_rate", "collision_rate", "stuck_rate", "reward"):
            self.writer.add_scalar(f"eval/{k}", e[k], ep)

    def close(self) -> None:
        self.writer.close()
        self.env.close()
        if self.eval_env is not None:
            self.eval_env.close()


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """A SAC training checkpoint; ValueError with the reason when it is missing or not one."""
    path = Path(path)
    if path.is_dir():
        path = path / "checkpoint.pt"
    if not path.is_file():
        raise ValueError(f"no checkpoint at {path} (give a run folder of `uncertain-crowd train` "
                         f"or its checkpoint.pt)")
    return load_checked(path, "checkpoint", CHECKPOINT_FORMAT, "a SAC training checkpoint",
                        CHECKPOINT_VERSION, "SAC checkpoint")


def _run_to_end(trainer: Trainer, max_minutes: float | None, progress: bool) -> TrainResult:
    try:
        return trainer.run(max_minutes, progress)
    finally:
        trainer.close()


def train(cfg: TrainConfig, run_dir: str | Path, max_minutes: float | None = None,
          progress: bool = True) -> TrainResult:
    """Start a new run in ``run_dir`` (which must not hold a checkpoint yet). ``cfg`` is
    resolved here (:meth:`TrainConfig.resolved`) unless it already is."""
    run_dir = Path(run_dir)
    if cfg.unresolved():
        cfg = cfg.resolved()
    with RunLock(run_dir):  # one program per run folder; RunFolderLocked names the holder
        if (run_dir / "checkpoint.pt").exists():
            raise ValueError(f"{run_dir} already holds a run; continue it with --resume "
                             f"{run_dir} or choose another --run-name")
        return _run_to_end(Trainer(cfg, run_dir), max_minutes, progress)


def resume(path: str | Path, episodes: int | None = None, max_minutes: float | None = None,
           progress: bool = True) -> TrainResult:
    """Continue the run whose folder (or checkpoint.pt) is ``path``, optionally to a larger
    ``episodes`` budget."""
    path = Path(path)
    run_dir = path if path.is_dir() else path.parent
    if not run_dir.is_dir():
        read_checkpoint(path)  # the ValueError "no checkpoint at ..."
    with RunLock(run_dir, create=False):  # read the checkpoint only once the run is ours
        state = read_checkpoint(path)
        cfg = TrainConfig.from_json(state["config"])
        if episodes is not None:
            if episodes < int(state["episode"]):
                raise ValueError(f"--episodes {episodes} is below the {state['episode']} "
                                 f"episodes this run has done")
            cfg.episodes = int(episodes)
        return _run_to_end(Trainer(cfg, run_dir, state), max_minutes, progress)


__all__ = ["CHECKPOINT_FORMAT", "TrainResult", "Trainer", "read_checkpoint", "resume", "train"]
