"""The ``uncertain-crowd`` command line: one program, one subcommand per job.

``uncertain-crowd rollout`` runs a controller on a scenario for a few seeded episodes and writes
an animation and a table of outcomes to a run folder. ``uncertain-crowd <command> --help``
explains every option.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import tyro

from trainers.probe import ProbeArgs, probe_cmd
from trainers.study import StudyArgs, study_cmd
from trainers.task_graph import BackendArgs


@dataclass
class RolloutArgs:
    """Run a controller on a scenario and record it: an animation (GIF) of the first episode,
    and per-robot outcomes of every episode (CSV and Markdown)."""

    scenario: str = "sensor_malfunction"
    """Scenario name (see `uncertain_crowd.list_scenarios()`)."""
    policy: str = "orca"
    """Controller: `orca` and `social_force` are navground's classical behaviours fed privileged
    state (neighbours' exact positions and velocities); `goal_seeker` heads to the goal and slows
    down near obstacles, from its own observation only; or a trained policy: a `policy.pt`
    written by `uncertain-crowd train`, or its run folder (deterministic actions)."""
    mode: str | None = None
    """Evaluation mode of an uncertainty-aware policy file: over_confident, balanced (its
    default) or over_conservative."""
    episodes: int = 3
    """Number of episodes; episode k uses seed `seed + k`."""
    seed: int = 0
    """Seed of the first episode."""
    n_robots: int | None = None
    """Number of robots (default: the scenario's)."""
    max_cycles: int | None = None
    """Time limit in control steps (default: the scenario's)."""
    out: Path = Path("runs")
    """Parent folder of the run folder."""
    gif: bool = True
    """Write an animation of the first episode."""
    gif_every: int = 2
    """Keep every k-th frame in the animation."""
    env_options: dict[str, str] = field(default_factory=dict)
    """Extra env/scenario options as KEY VALUE pairs (values parsed as JSON when possible)."""


def _parse_options(options: dict[str, str]) -> dict:
    parsed = {}
    for k, v in options.items():
        try:
            parsed[k] = json.loads(v)
        except json.JSONDecodeError:
            parsed[k] = v
    return parsed


def rollout(args: RolloutArgs) -> Path:
    """Run ``args.episodes`` episodes; returns the run folder."""
    import imageio.v3 as iio
    from tqdm import tqdm

    import uncertain_crowd
    from trainers.evaluate import check_policy_fits, make_policy
    from trainers.rollout import run_episode

    policy, info = make_policy(args.policy, args.mode)
    env = uncertain_crowd.parallel_env(
        scenario=args.scenario, n_robots=args.n_robots, max_cycles=args.max_cycles,
        render_mode="rgb_array" if args.gif else None, **_parse_options(args.env_options))
    check_policy_fits(policy, env, args.policy)
    label = info["kind"] if info["file"] is None else Path(info["file"]).parent.name or info["kind"]
    run_dir = args.out / f"{args.scenario}-{label}-{time.strftime('%Y%m%d-%H%M%S')}"
    run_dir.mkdir(parents=True, exist_ok=True)
    rows, totals = [], {"success": 0, "collision": 0, "stuck": 0}
    for k in tqdm(range(args.episodes), desc=f"{args.scenario} / {args.policy}", unit="episode"):
        result = run_episode(env, policy, args.seed + k, record_frames=args.gif and k == 0)
        if result.frames:
            frames = result.frames[:: max(1, args.gif_every)] + [result.frames[-1]]
            iio.imwrite(run_dir / "episode_0.gif", frames, duration=1000 * env.dt *
                        max(1, args.gif_every), loop=0)
        for r in result.robots:
            rows.append({"episode": k, "seed": result.seed, **asdict(r)})
            totals[r.outcome] += 1
    env.close()
    with open(run_dir / "outcomes.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    n = sum(totals.values())
    lines = [f"# {args.scenario} with {args.policy}", "",
             f"{args.episodes} episodes, seeds {args.seed}..{args.seed + args.episodes - 1}, "
             f"{n} robot-episodes.", "", "| outcome | count | rate |", "|---|---|---|"]
    lines += [f"| {k} | {v} | {v / n:.1%} |" for k, v in totals.items()]
    (run_dir / "outcomes.md").write_text("\n".join(lines) + "\n")
    (run_dir / "config.json").write_text(json.dumps(asdict(args), default=str, indent=2))
    print("\n".join(lines))
    print(f"\nRun folder: {run_dir.resolve()}")
    if args.gif:
        print(f"Animation:  {(run_dir / 'episode_0.gif').resolve()}")
    return run_dir


@dataclass
class CollectArgs:
    """Collect the predictor's training data: a behaviour policy drives the robots of the
    training scenarios and every robot's trajectory (scans, velocities, actions, what each beam
    hit, poses, outcome) is stored in shards. Resumable: re-run with the same --out to continue."""

    out: Path = Path("runs/predictor_data")
    """Dataset folder (created; an existing collection there is resumed, never duplicated)."""
    scenario: str = "multi_scenario"
    """Training scenario (see `uncertain_crowd.list_scenarios()`)."""
    policies: tuple[str, ...] = ("orca", "social_force")
    """Behaviour policies: `orca`, `social_force` (navground, privileged state), `goal_seeker`;
    episode k uses policies[k % len(policies)]."""
    episodes: int = 1000
    """Total number of episodes in the folder (raise it and re-run to extend a collection)."""
    seed: int = 0
    """Base seed: episode k uses a seed derived from (seed, k); also seeds the 80/20 split."""
    n_robots: int | None = None
    """Number of robots (default: the scenario's)."""
    max_cycles: int | None = None
    """Time limit in control steps (default: the scenario's)."""
    action_noise: float = 0.0
    """Std of Gaussian noise added to the behaviour policy's (v, w), for more varied data."""
    episodes_per_shard: int = 50
    """Episodes per shard (the unit of resumption: an interrupted shard is redone)."""
    workers: int = 1
    """Processes collecting shards at once (the data do not depend on it)."""
    env_options: dict[str, str] = field(default_factory=dict)
    """Extra env/scenario options as KEY VALUE pairs (values parsed as JSON when possible)."""
    progress: bool = True
    """Show a progress bar."""


def collect_cmd(args: CollectArgs) -> Path:
    from trainers.collect import collect

    root = collect(args)
    print(f"Dataset: {root.resolve()}")
    return root


@dataclass
class TrainPredictorArgs:
    """Train the uncertainty predictor (paper eqs. 4-5) on a collected dataset. Options left at
    None take the preset's value: `paper` (Adam 1e-3, batch 4096, 50 epochs over all windows) or
    `quick` (3 epochs of 50,000 windows, batch 512: a few minutes on 2 cores)."""

    data: Path
    """Dataset folder written by `uncertain-crowd collect`."""
    out: Path = Path("runs/predictor")
    """Output folder: predictor.pt (the trained predictor), train_state.pt (for --resume),
    tb/ (TensorBoard logs), history.json, config.json."""
    preset: Literal["paper", "quick"] = "paper"
    """Budget preset that fills the options left at None."""
    epochs: int | None = None
    """Epochs (None: preset, paper 50, quick 3)."""
    batch_size: int | None = None
    """Windows per gradient step (None: preset, paper 4096, quick 512)."""
    lr: float | None = None
    """Adam learning rate (None: preset, 1e-3)."""
    windows_per_epoch: int | None = None
    """Training windows drawn (without replacement, fresh each epoch) per epoch; 0: all
    (None: preset, paper all, quick 50000)."""
    T: int = 10
    """Window length: the predictor reads the last T steps."""
    hidden_size: int = 256
    """GRU units per layer (paper: 256)."""
    num_layers: int = 2
    """GRU layers (paper: 2)."""
    residual: bool = True
    """Predict the next scan as a change of the current one (an untrained model predicts no
    change); --no-residual: a plain sigmoid head."""
    log_var_bounds: tuple[float, float] = (-12.0, 2.0)
    """Bounds of the predicted log-variance (normalised units)."""
    max_grad_norm: float | None = 5.0
    """Clip the gradient norm to this (None: no clipping)."""
    held_out_fraction: float = 0.2
    """Share of trajectories held out (split by trajectory, seeded by the collection seed)."""
    eval_windows: int = 20000
    """Held-out windows evaluated after each epoch (a fixed sample; 0: all)."""
    calibration_windows: int = 20000
    """Training windows whose predicted sigmas give sigma_lo / sigma_hi (a fixed sample; 0: all)."""
    calibration_percentiles: tuple[float, float] = (5.0, 95.0)
    """Percentiles of the predicted sigma (all beams) that become sigma_lo and sigma_hi."""
    max_steps: int | None = None
    """Stop after this many gradient steps in total (smoke tests; the epoch it stops in is
    checkpointed as done)."""
    seed: int = 0
    """Seed of the initial weights and the window order."""
    threads: int = 2
    """torch CPU threads."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where the predictor trains (auto: CUDA when torch sees a GPU, else the CPU); checkpoints
    are written from CPU copies and load on any device."""
    resume: bool = False
    """Continue the run in --out from its last epoch checkpoint (model, optimiser, RNG states)."""
    log_every: int = 20
    """Gradient steps between TensorBoard points of the training metrics."""
    progress: bool = True
    """Show a progress bar."""


def train_predictor_cmd(args: TrainPredictorArgs) -> Path:
    from trainers.train_predictor import train_predictor

    return train_predictor(args)


@dataclass
class EvalPredictorArgs:
    """Evaluate a trained predictor on the held-out split: NLL, RMSE, 1/2-sigma coverage, a
    reliability diagram, Spearman correlation of sigma and error, sigma by what the beam hit,
    and figures of predicted scans shaded by uncertainty (the paper's Fig. 4)."""

    predictor: Path
    """Predictor checkpoint (predictor.pt from train-predictor)."""
    data: Path
    """Dataset folder written by `uncertain-crowd collect`."""
    out: Path | None = None
    """Output folder for metrics.json and figures (default: <predictor folder>/eval)."""
    split: Literal["held_out", "train", "all"] = "held_out"
    """Which split to evaluate (the split of training, read from the checkpoint)."""
    max_windows: int = 100000
    """Windows evaluated (a seeded sample; 0: all)."""
    stream_trajectories: int = 200
    """Whole trajectories run both ways the observation wrapper can run the predictor (window
    mode, and recurrent: hidden state carried from the start), compared by steps since the
    start; 0: skip."""
    examples: int = 4
    """Panels in the prediction figure (Fig. 4)."""
    batch_size: int = 4096
    """Windows per forward pass."""
    seed: int = 0
    """Seed of the window sample."""
    threads: int = 2
    """torch CPU threads."""


def eval_predictor_cmd(args: EvalPredictorArgs) -> dict:
    from trainers.eval_predictor import eval_predictor

    return eval_predictor(args)


@dataclass
class TrainArgs:
    """Train a navigation policy by parameter-shared decentralised SAC (paper sections IV-B,
    IV-C): `uncertainty` (the uncertainty-aware actor: std mapped from the frozen predictor's
    uncertainty, eq. 6, and the temperature decaying from 0.1 to -0.01) or `baseline` (three
    stacked scans, learned std, automatic temperature). Options left at None take the preset's
    value: `quick` (a small policy in a few minutes on 2 cores) or `paper` (the paper's schedule:
    500 episodes of multi_scenario). The run folder gets config.json, checkpoint.pt,
    replay_buffer.npz, policy.pt, metrics.csv, eval.csv and tb/ (TensorBoard)."""

    policy: Literal["uncertainty", "baseline"] | None = None
    """`uncertainty` (needs --predictor) or `baseline`; required unless --resume."""
    preset: Literal["quick", "study", "paper"] = "quick"
    """Budget preset that fills the options left at None: quick (the main job, minutes),
    study (a policy for multi-seed studies in at most 20 minutes), paper (section V-A)."""
    predictor: Path | None = None
    """Predictor checkpoint (predictor.pt from `uncertain-crowd train-predictor`); required for
    --policy uncertainty. Its beam count and range must be the env's."""
    resume: Path | None = None
    """Continue the run in this folder (or its checkpoint.pt) with its saved config, bit for bit;
    only --episodes, --max-minutes and --progress may be given with it."""
    max_minutes: float | None = None
    """Wall-clock budget of this invocation: after the episode that passes it, checkpoint and stop
    (continue with --resume)."""
    out: Path = Path("runs")
    """Parent folder of the run folder."""
    run_name: str | None = None
    """Run folder name (default: <policy>-<scenario>-<preset>-seed<seed>-<time>)."""
    progress: bool = True
    """Show a progress bar."""
    seed: int | None = None
    """Seed of the weights, the episode seeds, actions and replay sampling (None: 0)."""
    scenario: str | None = None
    """Training scenario (None: preset, multi_scenario)."""
    n_robots: int | None = None
    """Robots per episode (None: preset, quick 6, paper the scenario's)."""
    max_cycles: int | None = None
    """Time limit in control steps (None: preset, quick 250, paper the scenario's)."""
    env_options: dict[str, str] | None = None
    """Extra env/scenario options as KEY VALUE pairs (values parsed as JSON when possible)."""
    episodes: int | None = None
    """Total training episodes; an episode is one reset of the multi-robot world (None: preset,
    quick 40, paper 500)."""
    buffer_size: int | None = None
    """Replay buffer capacity in transitions (None: preset, quick 100000, paper 300000)."""
    batch_size: int | None = None
    """Transitions per gradient update (None: preset, quick 64, paper 256)."""
    utd: float | None = None
    """Update-to-data ratio: gradient updates per stored robot transition (None: preset, quick
    0.25, paper 0.1: one update per env step of 10 robots)."""
    learning_starts: int | None = None
    """Stored transitions before the first update (None: preset, quick 1000, paper 5000)."""
    random_transitions: int | None = None
    """Transitions with uniform random actions at the start (None: preset, quick 1000, paper
    5000)."""
    gamma: float | None = None
    """Discount (None: preset, 0.99, Table I)."""
    tau: float | None = None
    """Polyak rate of the target critics (None: preset, 0.005)."""
    lr: float | None = None
    """Adam learning rate before --lr-drop-episode (None: preset, 1e-3)."""
    lr_after: float | None = None
    """Adam learning rate from --lr-drop-episode on (None: preset, 1e-4)."""
    lr_drop_episode: int | None = None
    """Episode of the learning-rate drop (None: preset, quick 30, paper 200)."""
    alpha_h: float | None = None
    """Temperature decay (uncertainty): initial alpha (None: preset, 0.1, Table I)."""
    alpha_l: float | None = None
    """Temperature decay (uncertainty): final alpha, negative to avoid uncertainty (None: preset,
    -0.01, Table I)."""
    v_decay: float | None = None
    """Temperature decay (uncertainty): alpha decrease per gradient update (None: preset, paper
    5e-6 (alpha_l after 22000 updates), quick 1.375e-5 (after 8000))."""
    target_entropy: float | None = None
    """Automatic temperature (baseline): target entropy (None: preset, -2 = -dim(action))."""
    alpha_init: float | None = None
    """Automatic temperature (baseline): initial alpha (None: preset, 0.1)."""
    negative_alpha: Literal["gaussian", "action"] | None = None
    """What a negative temperature acts on (uncertainty): `gaussian`, the entropy of the Gaussian
    before the tanh squashing, set by the mapped std alone, with the squashing's entropy loss
    still penalised; or `action`, the squashed action's entropy as in plain SAC (diverges once
    alpha < 0: the tanh correction then rewards saturated actions without bound). (None:
    preset, gaussian.)"""
    speed_cap_gain: float | None = None
    """Structural caution (uncertainty; not in the paper): cap each robot's top linear speed at
    v_max / (1 + gain * sigma_bar_a), sigma_bar_a the mapped uncertainty of eq. 6, so that more
    predicted uncertainty can only lower the reachable speed; the learned mean, which also
    reads the uncertainty, can push towards the cap (None: preset, 0 = no cap, the paper's
    actor)."""
    mean_reads_uncertainty: bool | None = None
    """Whether the mean of the uncertainty-aware actor reads the uncertainty channel (None:
    preset, True = the paper's actor). With `--mean-reads-uncertainty False` (not in the paper) the
    mean reads the scan and the predicted scan only, so that with --speed-cap-gain > 0 more
    predicted uncertainty can only lower the deterministic speed."""
    conv_channels: int | None = None
    """Filters per convolution of actor and critics (None: preset, quick 16, paper 32 as Long
    et al.)."""
    fc_sizes: tuple[int, int] | None = None
    """Widths of the two FC layers (None: preset, quick 128 64, paper 256 128 as Long et al.)."""
    eval_every: int | None = None
    """Episodes between evaluations (None: preset, quick 10, paper 25)."""
    eval_episodes: int | None = None
    """Evaluation episodes on held-out seeds, deterministic actions (None: preset, quick 2,
    paper 5; 0: no evaluation)."""
    eval_scenario: str | None = None
    """Evaluation scenario (None: the training scenario)."""
    eval_seed: int | None = None
    """Evaluation episode j uses seed eval_seed + j (None: preset, 1000000)."""
    checkpoint_every: int | None = None
    """Episodes between checkpoints (None: preset, 10)."""
    save_buffer: bool | None = None
    """Save the replay buffer with each checkpoint, needed for a bit-for-bit resume (None:
    preset, True)."""
    torch_threads: int | None = None
    """torch CPU threads (None: preset, quick and study 1, paper 2); the env is single-threaded."""
    device: Literal["auto", "cpu", "cuda"] | None = None
    """Where networks, replay batches and the predictor run; the env stays on the CPU (None:
    preset, auto = CUDA when torch sees a GPU, else the CPU)."""
    precision: Literal["auto", "fp32", "bf16"] | None = None
    """Forward passes in fp32 or under bf16 autocast (None: preset, auto = bf16 on a CPU with
    bf16 units, AVX512-BF16 or AMX, detected at start; fp32 elsewhere). The resolved value is
    saved in config.json."""


_RESUME_OPTIONS = ("resume", "episodes", "max_minutes", "progress")


def train_cmd(args: TrainArgs):
    """Start or resume a SAC run; returns its :class:`~trainers.train_sac.TrainResult`."""
    import os
    from dataclasses import fields

    # OpenMP threads that spin between the updates steal the env's core: let them sleep (only
    # effective before torch is first imported, as it is from the command line)
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from trainers.sac_config import TrainConfig, resolve_config
    from trainers.train_sac import resume, train

    defaults = TrainArgs()
    if args.resume is not None:
        given = [f.name for f in fields(TrainArgs)
                 if f.name not in _RESUME_OPTIONS
                 and getattr(args, f.name) != getattr(defaults, f.name)]
        if given:
            raise ValueError(
                f"--resume continues the saved run with its saved config; only --episodes, "
                f"--max-minutes and --progress may be given with it, got "
                f"{['--' + g.replace('_', '-') for g in given]}")
        result = resume(args.resume, args.episodes, args.max_minutes, args.progress)
    else:
        if args.policy is None:
            raise ValueError("--policy is required: `uncertainty` (with --predictor) or "
                             "`baseline`; or --resume RUN_DIR to continue a run")
        config_names = {f.name for f in fields(TrainConfig)}
        options = {f.name: getattr(args, f.name) for f in fields(TrainArgs)
                   if f.name in config_names and f.name not in ("preset",)}
        if args.env_options is not None:
            options["env_options"] = _parse_options(args.env_options)
        cfg = resolve_config(args.preset, **options)
        name = args.run_name or (f"{cfg.policy}-{cfg.scenario}-{cfg.preset}-seed{cfg.seed}-"
                                 f"{time.strftime('%Y%m%d-%H%M%S')}")
        result = train(cfg, args.out / name, args.max_minutes, args.progress)
    state = "finished" if result.finished else "stopped (continue with --resume)"
    print(f"\n{result.episodes_done} episodes, {state}.")
    if result.last_eval:
        e = result.last_eval
        print(f"Last evaluation: success {e['success_rate']:.1%}, collision "
              f"{e['collision_rate']:.1%}, stuck {e['stuck_rate']:.1%} over "
              f"{e['robot_episodes']} robot-episodes.")
    print(f"Run folder: {result.run_dir.resolve()}")
    return result


@dataclass
class EvaluateArgs(BackendArgs):
    """Evaluate a policy: N seeded repeats of a scenario under sensor wrappers; outcome rates
    per robot-episode (success, collision, stuck) with 95 % Wilson intervals, mean time to goal
    of the successful ones, per-step poses. Writes summary.json, robot_episodes.csv,
    outcome_rates.png and poses/seed_<seed>.npz to --out (see `trainers.evaluate`)."""

    policy: str = "orca"
    """`orca`, `social_force` (navground, privileged state: the sensor wrappers do not affect
    them), `goal_seeker`, or a SAC policy file (policy.pt from `uncertain-crowd train`, or its
    run folder)."""
    mode: str | None = None
    """Mode of an uncertainty-aware policy file: `over_confident`, `balanced` or
    `over_conservative` (None: the file's, balanced)."""
    stochastic: bool = False
    """Sample a policy file's actions from its squashed Gaussian (seeded by the repeat's seed)
    instead of acting with squash(mean)."""
    scenario: str = "sensor_malfunction"
    """Scenario name (see `uncertain_crowd.list_scenarios()`)."""
    repeats: int = 10
    """Number of repeats (episodes); repeat k uses seed `seed + k`."""
    seed: int = 0
    """Seed of the first repeat."""
    n_robots: int | None = None
    """Number of robots (default: the scenario's)."""
    max_cycles: int | None = None
    """Time limit in control steps (default: the scenario's)."""
    effective_fov_deg: float | None = None
    """Effective LiDAR field of view in (0, 180] degrees (SensorMalfunction: beams outside it
    read 0.1 m, paper V-D); None: the full field of view."""
    malfunction_fill_m: float | None = None
    """What a beam outside the effective field of view reads, in metres, in [0, max_range]
    (None: 0.1 m, the paper's value); only with --effective-fov-deg."""
    malfunction: Literal["fill", "noise", "dropout", "stuck"] = "fill"
    """What the beams outside the effective field of view read (SensorMalfunction's kind; only
    with --effective-fov-deg): `fill`, --malfunction-fill-m metres (the paper's); `noise`, the
    true range plus Gaussian noise of 0.5 m; `dropout`, max_range (a lost return) with
    probability 0.5 each step, else the true range; `stuck`, their reading at reset."""
    lidar_noise_std: float = 0.0
    """Gaussian range noise (m) on every beam with a return (LidarNoise, applied before
    SensorMalfunction); 0: none."""
    lidar_dropout: float = 0.0
    """Probability that a beam is dropped and reads max_range (LidarNoise); 0: none."""
    env_options: dict[str, str] = field(default_factory=dict)
    """Extra env/scenario options as KEY VALUE pairs (values parsed as JSON when possible)."""
    out: Path | None = None
    """Output folder (default:
    runs/eval/<scenario>-<policy>[-<mode>][-fov<F>]-seed<seed>-<time>)."""
    save_poses: bool = True
    """Write the per-step poses of every repeat (poses/seed_<seed>.npz)."""
    workers: int = 1
    """Processes running repeats at once, each with its own env and policy; with --backend ray,
    the Ray tasks the repeats are split into (the numbers depend on neither)."""
    torch_threads: int = 1
    """torch CPU threads per process (per Ray task: its CPUs) for a learned policy."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where a learned policy's networks run (auto: CUDA when torch sees a GPU, else the CPU);
    the env always runs on the CPU."""
    progress: bool = True
    """Show a progress bar."""


def evaluate_cmd(args: EvaluateArgs):
    """Evaluate and print the rates; returns the :class:`~trainers.evaluate.Evaluation`."""
    from trainers.evaluate import evaluate

    result = evaluate(args)
    s = result.summary
    print(f"{s['robot_episodes']} robot-episodes ({s['repeats']} repeats x {s['n_robots']} "
          f"robots), 95 % Wilson intervals:")
    for name, r in s["rates"].items():
        print(f"  {name:9s} {r['rate']:6.1%}  [{r['ci95'][0]:.1%}, {r['ci95'][1]:.1%}]  "
              f"({r['count']})")
    t = s["time_to_goal_s"]
    if t["n"]:
        print(f"  time to goal {t['mean_s']:.2f} s (mean of {t['n']} successes)")
    print(f"Output folder: {result.out.resolve()}")
    return result


@dataclass
class ReproduceArgs:
    """Reproduce the paper's section V in one run: collect, train the predictor, train the
    baseline and the uncertainty-aware policy, evaluate the sensor-malfunction sweep (Fig. 9) and
    the three resilient behaviours (Fig. 6); or, with --from, only evaluate existing checkpoints.
    Writes REPORT.md (tables, figures, the commands, a verdict per claim) to --out (see
    `trainers.reproduce` for the protocol)."""

    preset: Literal["quick", "paper"] = "quick"
    """Budget: `quick` (a short chain, few repeats) or `paper` (the paper's training schedule, 50
    sweep repeats, 20 behaviour repeats)."""
    from_dir: Annotated[Path | None, tyro.conf.arg(name="from")] = None
    """Evaluate the checkpoints in this folder instead of training: baseline/policy.pt and
    uncertainty/policy.pt, or run folders of `uncertain-crowd train` (baseline-*, uncertainty-*)."""
    out: Path | None = None
    """Output folder (default: results/reproduce-<preset>-<time>; with --from: that folder)."""
    tiny: bool = False
    """Smoke-test budget (seconds: 2 collection episodes of 3 robots, a few predictor steps, 2
    training episodes per policy, 1 repeat per case with 3 robots, 24 beams)."""
    sweep_repeats: int | None = None
    """Repeats per FOV and policy in the sensor-malfunction sweep (None: the budget's)."""
    sweep_n_robots: int | None = None
    """Robots in the sensor-malfunction sweep (None: the budget's, 20 but tiny)."""
    behaviour_repeats: int | None = None
    """Repeats per mode in each resilient-behaviour scenario (None: the budget's)."""
    collect_episodes: int | None = None
    """Predictor data: collection episodes (None: the budget's)."""
    train_episodes: int | None = None
    """SAC training episodes per policy (None: the budget's)."""
    seed: int = 0
    """Seed of the collection, the predictor and both trainings."""
    workers: int = 1
    """Processes for collection and evaluation repeats."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where the predictor, both policies and the evaluated networks run (auto: CUDA when torch
    sees a GPU, else the CPU); the envs run on the CPU."""
    progress: bool = True
    """Show progress bars."""


def reproduce_cmd(args: ReproduceArgs) -> Path:
    """Run `trainers.reproduce.reproduce`; returns the path of REPORT.md."""
    from trainers.reproduce import reproduce

    path = reproduce(args)
    print(f"Report: {path.resolve()}")
    return path


COMMANDS = {"rollout": (RolloutArgs, rollout),
            "probe": (ProbeArgs, probe_cmd),
            "collect": (CollectArgs, collect_cmd),
            "train-predictor": (TrainPredictorArgs, train_predictor_cmd),
            "eval-predictor": (EvalPredictorArgs, eval_predictor_cmd),
            "train": (TrainArgs, train_cmd),
            "evaluate": (EvaluateArgs, evaluate_cmd),
            "reproduce": (ReproduceArgs, reproduce_cmd),
            "study": (StudyArgs, study_cmd)}


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``uncertain-crowd`` console script."""
    args = tyro.extras.subcommand_cli_from_dict(
        {name: cls for name, (cls, _) in COMMANDS.items()}, args=argv, description=__doc__)
    for cls, run in COMMANDS.values():
        if isinstance(args, cls):
            run(args)
            return


if __name__ == "__main__":
    main()
