"""The configuration of a SAC training run (``uncertain-crowd train``), its presets, and the
command's options.

:class:`TrainConfig` is one dataclass for the command line, for library calls and for the saved
run: an option left at None takes the preset's value (:data:`PRESETS`, resolved by
:meth:`TrainConfig.resolved` / :func:`resolve_config`), and the resolved configuration is saved
with every run (``config.json``) and in every checkpoint. :class:`TrainArgs` adds what one
invocation does with it (a new run folder, or ``--resume``). Every option is described in
``uncertain-crowd train --help``, with each preset's value.

Presets:

- ``paper``: the paper's schedule (section V-A, Table I): 500 episodes of ``multi_scenario``,
  Adam 1e-3 then 1e-4 from episode 200, gamma 0.99, tau 0.005, alpha from 0.1 down to -0.01 at
  5e-6 per gradient update (reached after 22,000 updates), batch 256, one update per env step of
  10 robots (UTD 0.1).
- ``quick``: a small policy in minutes: the same trunk with half the filters and half the FC
  widths, fewer robots, a shorter time limit, a higher update-to-data ratio, and the schedules
  compressed to its budget (the learning rate drops earlier; alpha reaches alpha_l after fewer
  updates), and heading shaping of gain 0.5 in training (not in the paper; robots circled
  beside their goals without it). One torch thread: at these sizes a second thread waiting
  passively between operations (``OMP_WAIT_POLICY=PASSIVE``, which ``train`` sets) costs more
  than it gives (``BENCHMARKS.md``). Measured results: ``results/quick_preset/``.
- ``study``: a policy for studies over training seeds on one core: the quick preset's
  half-width trunk on ``multi_scenario`` with its own robot count and time limits, a longer
  schedule, in-training evaluations in ``sensor_malfunction`` (held-out seeds), the scene the
  targets are measured in, and the quick preset's heading shaping. Measured results:
  ``results/study/``.

Device and precision (``device``, ``precision``; :mod:`trainers.common.hardware`) default to
``auto`` in every preset: CUDA when torch sees a GPU, and bf16 autocast on a CPU with bf16 units.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, cast

import tyro

from trainers.common.env_spec import EnvOptions, EnvSpec, env_level, parse_env_options
from trainers.common.hardware import DEVICES, PRECISIONS
from trainers.common.presets import apply_preset, preset_hints
from uncertain_crowd.reward import MAX_HEADING_GAIN
from uncertain_crowd.validation import check_bool, check_choice, check_choices, check_real

POLICIES = ("uncertainty", "baseline")
BASE_PRESET = "paper"
PRESETS: dict[str, dict[str, Any]] = {
    "quick": {
        "n_robots": 6, "max_cycles": 250, "heading_shaping": 0.5, "episodes": 40,
        "buffer_size": 100_000, "batch_size": 128, "utd": 0.25, "learning_starts": 1_000,
        "random_transitions": 1_000, "lr_drop_episode": 30, "v_decay": 0.11 / 8_000,
        "conv_channels": 16,
        "fc_sizes": (128, 64), "eval_every": 10, "eval_episodes": 2, "checkpoint_every": 10,
        "torch_threads": 1,
    },
    "study": {
        "heading_shaping": 0.5, "episodes": 70, "buffer_size": 200_000, "batch_size": 128,
        "utd": 0.25, "learning_starts": 2_000, "random_transitions": 2_000, "lr_drop_episode": 50,
        "v_decay": 0.11 / 15_000, "conv_channels": 16, "fc_sizes": (128, 64),
        "eval_every": 10, "eval_episodes": 3, "eval_scenario": "sensor_malfunction",
        "checkpoint_every": 10, "torch_threads": 1,
    },
    "paper": {
        "seed": 0, "scenario": "multi_scenario", "n_robots": None, "max_cycles": None,
        "env_options": {}, "heading_shaping": 0.0, "episodes": 500, "buffer_size": 300_000,
        "batch_size": 256, "utd": 0.1, "learning_starts": 5_000, "random_transitions": 5_000,
        "gamma": 0.99,
        "tau": 0.005, "lr": 1e-3, "lr_after": 1e-4, "lr_drop_episode": 200, "alpha_h": 0.1,
        "alpha_l": -0.01, "v_decay": 5e-6, "target_entropy": -2.0, "alpha_init": 0.1,
        "negative_alpha": "gaussian", "speed_cap_gain": 0.0, "mean_reads_uncertainty": True,
        "fault_evidence": False, "fault_mask": "all", "fault_augmentation": (),
        "conv_channels": 32,
        "fc_sizes": (256, 128), "eval_every": 25, "eval_episodes": 5, "eval_scenario": None,
        "eval_seed": 1_000_000, "checkpoint_every": 10, "save_buffer": False, "torch_threads": 2,
        "device": "auto", "precision": "auto",
    },
}
_POSITIVE = ("episodes", "buffer_size", "batch_size", "eval_every", "checkpoint_every",
             "torch_threads", "conv_channels")
_NON_NEGATIVE = ("learning_starts", "random_transitions", "eval_episodes", "lr_drop_episode")


@preset_hints(PRESETS, BASE_PRESET)
@dataclass
class TrainConfig:
    """A SAC run's configuration (the options of ``uncertain-crowd train``, see
    :class:`TrainArgs`): options left at None take the preset's value (:meth:`resolved`)."""

    policy: Literal["uncertainty", "baseline"] | None = None
    """`uncertainty` (needs --predictor) or `baseline`; required unless --resume."""
    preset: Literal["quick", "study", "paper"] = "quick"
    """Budget preset that fills the options left at None: quick (the main job, minutes),
    study (a policy for multi-seed studies), paper (section V-A)."""
    predictor: str | None = None
    """Predictor checkpoint (predictor.pt from `uncertain-crowd train-predictor`); required for
    --policy uncertainty. Its beam count and range must be the env's."""
    seed: int | None = None
    """Seed of the weights, the episode seeds, actions and replay sampling."""
    scenario: str | None = None
    """Training scenario (see `uncertain_crowd.list_scenarios()`)."""
    n_robots: int | None = None
    """Robots per episode (unset: the scenario's)."""
    max_cycles: int | None = None
    """Time limit in control steps (unset: the scenario's)."""
    env_options: EnvOptions | None = None
    """Extra env/scenario options as KEY VALUE pairs (values parsed as JSON when possible)."""
    heading_shaping: float | None = None
    """Gain k (per rad) of the env's heading shaping in training (not in the paper; 0 = the
    paper's reward): a potential-based term k (|b_prev| - |b|) of the goal bearing b that pays
    turning towards the goal, so that policies stop circling beside their goals
    (uncertain_crowd.reward; results/quick_preset/README.md). Success is measured as before."""
    episodes: int | None = None
    """Total training episodes; an episode is one reset of the multi-robot world."""
    buffer_size: int | None = None
    """Replay buffer capacity in transitions."""
    batch_size: int | None = None
    """Transitions per gradient update."""
    utd: float | None = None
    """Update-to-data ratio: gradient updates per stored robot transition (0.1: one update per
    env step of 10 robots)."""
    learning_starts: int | None = None
    """Stored transitions before the first update."""
    random_transitions: int | None = None
    """Transitions with uniform random actions at the start."""
    gamma: float | None = None
    """Discount (Table I)."""
    tau: float | None = None
    """Polyak rate of the target critics."""
    lr: float | None = None
    """Adam learning rate before --lr-drop-episode."""
    lr_after: float | None = None
    """Adam learning rate from --lr-drop-episode on."""
    lr_drop_episode: int | None = None
    """Episode of the learning-rate drop."""
    alpha_h: float | None = None
    """Temperature decay (uncertainty): initial alpha (Table I)."""
    alpha_l: float | None = None
    """Temperature decay (uncertainty): final alpha, negative to avoid uncertainty (Table I)."""
    v_decay: float | None = None
    """Temperature decay (uncertainty): alpha decrease per gradient update (alpha_l is reached
    after (alpha_h - alpha_l) / v_decay updates)."""
    target_entropy: float | None = None
    """Automatic temperature (baseline): target entropy (-2 = -dim(action))."""
    alpha_init: float | None = None
    """Automatic temperature (baseline): initial alpha."""
    negative_alpha: Literal["gaussian", "action"] | None = None
    """What a negative temperature acts on (uncertainty): `gaussian`, the entropy of the Gaussian
    before the tanh squashing, set by the mapped std alone, with the squashing's entropy loss
    still penalised; or `action`, the squashed action's entropy as in plain SAC (diverges once
    alpha < 0: the tanh correction then rewards saturated actions without bound)."""
    speed_cap_gain: float | None = None
    """Structural caution (uncertainty; not in the paper): cap each robot's top linear speed at
    v_max / (1 + gain * sigma_bar_a), sigma_bar_a the mapped uncertainty of eq. 6, so that more
    predicted uncertainty can only lower the reachable speed; the learned mean, which also
    reads the uncertainty, can push towards the cap (0 = no cap, the paper's actor)."""
    mean_reads_uncertainty: bool | None = None
    """Whether the mean of the uncertainty-aware actor reads the uncertainty channel (True = the
    paper's actor). With `--mean-reads-uncertainty False` (not in the paper) the mean reads the
    scan and the predicted scan only, so that with --speed-cap-gain > 0 more predicted
    uncertainty can only lower the deterministic speed."""
    fault_evidence: bool | None = None
    """The fault-aware option (uncertainty; not in the paper): the actor's sigma is the
    predictor's combined with per-beam fault evidence from the robot's own scans and odometry
    (policies.fault_aware; False = the paper's sigma alone)."""
    fault_mask: Literal["all", "unchanged"] | None = None
    """With --fault-evidence: which suspect beams the predictor and the actor read as no return:
    `all` (every suspect beam) or `unchanged` (only those whose reading repeats the last step's:
    a frozen reading says nothing, a noisy one still locates the obstacle; policies.fault_aware)."""
    fault_augmentation: tuple[str, ...] | None = None
    """Sensor-fault augmentation in training (any policy; not in the paper): every training
    episode, with probability 0.5, the LiDAR malfunctions with a kind drawn from these
    (fill, noise, dropout, stuck), an effective FOV drawn from 60-150 deg and a fill from
    0.1-4 m (uncertain_crowd.wrappers.RandomSensorFaults); none = no augmentation. In-training
    evaluations stay healthy."""
    conv_channels: int | None = None
    """Filters per convolution of actor and critics (32 as Long et al.)."""
    fc_sizes: tuple[int, int] | None = None
    """Widths of the two FC layers (256 128 as Long et al.)."""
    eval_every: int | None = None
    """Episodes between evaluations."""
    eval_episodes: int | None = None
    """Evaluation episodes on held-out seeds, deterministic actions (0: no evaluation)."""
    eval_scenario: str | None = None
    """Evaluation scenario (unset: the training scenario)."""
    eval_seed: int | None = None
    """Evaluation episode j uses seed eval_seed + j."""
    checkpoint_every: int | None = None
    """Episodes between checkpoints."""
    save_buffer: bool | None = None
    """`--save-buffer True` keeps the replay buffer (replay_buffer.npz, written with each
    checkpoint) for an exact, bit-for-bit --resume; off by default: 438 MB per 100k transitions
    with the default 180 beams (8 (3 n_beams + 4) + 24 bytes per transition). Without it,
    --resume starts from an empty buffer that refills with new transitions."""
    torch_threads: int | None = None
    """torch CPU threads; the env is single-threaded."""
    device: Literal["auto", "cpu", "cuda"] | None = None
    """Where networks, replay batches and the predictor run; the env stays on the CPU (auto =
    CUDA when torch sees a GPU, else the CPU)."""
    precision: Literal["auto", "fp32", "bf16"] | None = None
    """Forward passes in fp32 or under bf16 autocast (auto = bf16 on a CPU with bf16 units,
    AVX512-BF16 or AMX, detected at start; fp32 elsewhere). The resolved value is saved in
    config.json."""

    def resolved(self) -> TrainConfig:
        """This configuration with every option left at None taken from the preset, checked
        (:meth:`validate`); a resolved configuration resolves to itself."""
        return resolve_config(self.preset, **{f.name: getattr(self, f.name)
                                              for f in dataclasses.fields(self)
                                              if f.name != "preset"})

    def unresolved(self) -> list[str]:
        """The options still at None that the preset fills: empty once :meth:`resolved` (and
        for a configuration saved in a run folder)."""
        return [name for name, value in PRESETS[BASE_PRESET].items()
                if value is not None and getattr(self, name) is None]

    def env_spec(self, scenario: str | None = None) -> EnvSpec:
        """The training env (or, with ``scenario``, the evaluation env) of this configuration.
        Another scenario than the training one gets the env's own options only (``n_beams``,
        ...), not the training scenario's (``training_set``, ``member_options``, ...)."""
        options = dict(self.env_options or {})
        if scenario is not None and scenario != self.scenario:
            options = env_level(parse_env_options(options))
        if self.heading_shaping:
            options["heading_shaping"] = self.heading_shaping
        # the scenario is None only before resolution (every preset sets it)
        return EnvSpec(cast(str, scenario or self.scenario), self.n_robots, self.max_cycles,
                       options)

    def validate(self) -> None:
        """Raise ValueError naming the first bad value of a resolved configuration."""
        if self.policy not in POLICIES:
            raise ValueError(f"unknown policy {self.policy!r}; valid policies: {list(POLICIES)}")
        if self.preset not in PRESETS:
            raise ValueError(f"unknown preset {self.preset!r}; valid presets: {list(PRESETS)}")
        for name in _POSITIVE:
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        for name in _NON_NEGATIVE:
            value = getattr(self, name)
            if int(value) != value or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        # utd, lr, lr_after and fc_sizes: set by every preset, so not None once resolved
        assert self.utd is not None and self.lr is not None and self.lr_after is not None
        assert self.fc_sizes is not None
        if not self.utd > 0:
            raise ValueError(f"utd (gradient updates per stored transition) must be > 0, "
                             f"got {self.utd!r}")
        if not (self.lr > 0 and self.lr_after > 0):
            raise ValueError(f"learning rates must be > 0, got lr={self.lr}, "
                             f"lr_after={self.lr_after}")
        if self.device not in DEVICES:
            raise ValueError(f"unknown device {self.device!r}; valid devices: {list(DEVICES)}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"unknown precision {self.precision!r}; valid precisions: "
                             f"{list(PRECISIONS)}")
        if self.negative_alpha not in ("gaussian", "action"):
            raise ValueError(f"unknown negative_alpha {self.negative_alpha!r}; valid choices: "
                             f"['gaussian', 'action']")
        if len(self.fc_sizes) != 2 or min(self.fc_sizes) < 1:
            raise ValueError(f"fc_sizes must be two widths >= 1, got {self.fc_sizes!r}")
        check_bool("save_buffer", self.save_buffer)
        self._validate_policy_options()

    def _validate_policy_options(self) -> None:
        if self.policy == "uncertainty" and not self.predictor:
            raise ValueError(
                "--policy uncertainty needs --predictor PATH (a predictor checkpoint from "
                "`uncertain-crowd train-predictor`); the baseline (--policy baseline) needs none"
            )
        if "heading_shaping" in (self.env_options or {}):
            raise ValueError("give heading_shaping as --heading-shaping, not in --env-options "
                             f"(got env_options {self.env_options!r})")
        check_real("heading_shaping", self.heading_shaping, 0.0, MAX_HEADING_GAIN,
                   unit="per rad")
        if not (isinstance(self.speed_cap_gain, (int, float)) and 0 <= self.speed_cap_gain < 1e6):
            raise ValueError(f"speed_cap_gain must be a finite number >= 0, got "
                             f"{self.speed_cap_gain!r}")
        if self.policy == "baseline" and self.speed_cap_gain:
            raise ValueError("--speed-cap-gain is for --policy uncertainty (it caps the speed by "
                             "the predicted uncertainty); the baseline has none")
        check_bool("mean_reads_uncertainty", self.mean_reads_uncertainty)
        if self.policy == "baseline" and not self.mean_reads_uncertainty:
            raise ValueError("--mean-reads-uncertainty False is for --policy uncertainty (the "
                             "baseline reads no uncertainty)")
        check_bool("fault_evidence", self.fault_evidence)
        assert self.fault_augmentation is not None  # every preset sets it
        self.fault_augmentation = tuple(self.fault_augmentation)  # a JSON list from a config
        if self.fault_augmentation:
            from uncertain_crowd.wrappers import MALFUNCTION_KINDS

            check_choices("fault_augmentation", self.fault_augmentation, MALFUNCTION_KINDS,
                          item="malfunction kind")
        from policies.fault_aware import FAULT_MASKS

        check_choice("fault_mask", self.fault_mask, FAULT_MASKS)
        if self.fault_mask != "all" and not self.fault_evidence:
            raise ValueError(f"--fault-mask {self.fault_mask} is for --fault-evidence True "
                             "(without the fault evidence no beam is suspect)")
        if self.policy == "baseline" and self.fault_evidence:
            raise ValueError("--fault-evidence is for --policy uncertainty (it adds to the "
                             "predicted uncertainty); the baseline reads none")
        if self.policy == "baseline" and self.predictor:
            raise ValueError("--predictor is for --policy uncertainty; the baseline reads three "
                             "stacked scans and no predictor")

    def to_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        assert self.fc_sizes is not None  # a resolved configuration's (every preset sets it)
        d["fc_sizes"] = list(self.fc_sizes)
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> TrainConfig:
        """A saved configuration (``config.json``, a checkpoint's ``config``), also one written
        by an earlier version."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names - {"autocast_bf16"})
        if unknown:
            raise ValueError(f"unknown config field(s) {unknown}; valid fields: {sorted(names)}")
        d = dict(d)
        if "autocast_bf16" in d:  # configs written before --precision
            d.setdefault("precision", "bf16" if d.pop("autocast_bf16") else "fp32")
        for name, value in PRESETS[BASE_PRESET].items():  # fields added since: their defaults
            d.setdefault(name, value)
        d["fc_sizes"] = tuple(d["fc_sizes"])
        d["fault_augmentation"] = tuple(d["fault_augmentation"])
        return cls(**d)


_FREE = ("policy", "predictor")  # the options no preset sets


def resolve_config(preset: str, **options: Any) -> TrainConfig:
    """The preset's configuration with every option that is not None put over it, checked."""
    free = {k: options.pop(k) for k in _FREE if k in options}
    values = apply_preset(PRESETS, preset, BASE_PRESET, **options)
    if free.get("predictor") is not None:
        free["predictor"] = str(free["predictor"])
    values["fc_sizes"] = tuple(values["fc_sizes"])
    values["env_options"] = dict(values["env_options"])
    cfg = TrainConfig(preset=preset, **free, **values)  # type: ignore[arg-type]
    cfg.validate()
    return cfg


@dataclass
class TrainArgs:
    """Train a navigation policy by parameter-shared decentralised SAC (paper sections IV-B,
    IV-C): `uncertainty` (the uncertainty-aware actor: std mapped from the frozen predictor's
    uncertainty, eq. 6, and the temperature decaying from alpha_h to alpha_l) or `baseline`
    (three stacked scans, learned std, automatic temperature). Options left at None take the
    preset's value: `quick` (a small policy in minutes), `study` (for multi-seed studies) or
    `paper` (the paper's schedule: 500 episodes of multi_scenario). The run folder gets
    config.json, checkpoint.pt, policy.pt, metrics.csv, eval.csv and tb/ (TensorBoard), and
    replay_buffer.npz with --save-buffer True."""

    config: Annotated[TrainConfig, tyro.conf.OmitArgPrefixes] = field(
        default_factory=TrainConfig)
    """The run's configuration."""
    resume: Path | None = None
    """Continue the run in this folder (or its checkpoint.pt) with its saved config (bit for bit
    if it was trained with --save-buffer True); only --episodes, --max-minutes and --progress
    may be given with it."""
    max_minutes: float | None = None
    """Wall-clock budget of this invocation: after the episode that passes it, checkpoint and stop
    (continue with --resume)."""
    out: Path = Path("runs")
    """Parent folder of the run folder."""
    run_name: str | None = None
    """Run folder name (default: <policy>-<scenario>-<preset>-seed<seed>-<time>)."""
    progress: bool = True
    """Show a progress bar."""

    def options_given_with_resume(self) -> list[str]:
        """The options of the configuration given besides --resume, which takes the saved one
        (--episodes may raise its budget)."""
        default = TrainConfig()
        return ["--" + f.name.replace("_", "-") for f in dataclasses.fields(TrainConfig)
                if f.name != "episodes"
                and getattr(self.config, f.name) != getattr(default, f.name)]


__all__ = ["BASE_PRESET", "POLICIES", "PRESETS", "TrainArgs", "TrainConfig", "resolve_config"]
