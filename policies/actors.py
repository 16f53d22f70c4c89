"""SAC actors: the uncertainty-aware actor (paper section IV-B) and the uncertainty-unaware
baseline.

Both output a tanh-squashed Gaussian over (v, w) rescaled to the action bounds
(:mod:`policies.squashed_gaussian`) and take a batch of robots at once (flat observations, see
:mod:`policies.inputs`).

- :class:`UncertaintyAwareActor`: the mean comes from the Long et al. trunk over the channels
  [scan, predicted scan, uncertainty] plus (goal, velocity); the log-std is **not learned**: it is
  the uncertainty mapping of eq. (6), one value per robot for both action dimensions. ``mode``
  selects the evaluation mode (``over_confident`` / ``balanced`` / ``over_conservative``).
- :class:`GaussianActor`: the trunk over three consecutive scans, with a learned state-dependent
  log-std clipped to [-2, 2].

``actor.act(obs)`` gives deterministic actions (``squash(mean)``); ``actor.sample(obs, noise)``
reparameterised samples with their log-probabilities (tanh correction included) and the
log-determinant of the squashing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import torch
from torch import Tensor, nn

from policies import squashed_gaussian as sg
from policies.fault_aware import FAULT_MASKS
from policies.inputs import MODES, NetworkInputs, ScanStackInput, UncertaintyInput
from policies.mapping import mapped_uncertainty, speed_cap, uncertainty_mapping
from policies.trunk import LongTrunk
from uncertain_crowd.validation import check_bool, check_choice, check_real

if TYPE_CHECKING:
    from policies.predictor import UncertaintyPredictor

NEGATIVE_ALPHA = ("gaussian", "action")


class SquashedGaussianActor(nn.Module):
    """Common part: the action bounds, sampling and deterministic actions."""

    kind: str = ""
    # submodules and buffers, declared for mypy (it reads them through Module.__getattr__ as
    # Tensor | Module); set in __init__
    inputs: ScanStackInput | UncertaintyInput
    trunk: LongTrunk
    action_low: Tensor
    action_high: Tensor
    #: what a negative temperature acts on (see :func:`trainers.sac.learner.entropy_log_prob`)
    negative_alpha: str = "action"

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("action_low", torch.tensor(sg.ACTION_LOW))
        self.register_buffer("action_high", torch.tensor(sg.ACTION_HIGH))

    @property
    def obs_dim(self) -> int:
        return self.inputs.obs_dim

    def distribution_from(self, inputs: NetworkInputs) -> tuple[Tensor, Tensor]:
        raise NotImplementedError

    def distribution(self, obs: Tensor) -> tuple[Tensor, Tensor]:
        """``[B, obs_dim]`` -> (mean, log_std), each ``[B, 2]`` (pre-tanh)."""
        return self.distribution_from(self.inputs(obs))

    def action_bounds(self, inputs: NetworkInputs) -> tuple[Tensor, Tensor]:
        """(low, high) of the squashed actions: the env's bounds (``[2]``), or per robot
        (``[B, 2]``) where an actor narrows them."""
        return self.action_low, self.action_high

    def policy(self, obs: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """``[B, obs_dim]`` -> (mean, log_std, low, high): the squashed Gaussian's parameters."""
        inputs = self.inputs(obs)
        return (*self.distribution_from(inputs), *self.action_bounds(inputs))

    def sample(self, obs: Tensor, noise: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Reparameterised actions for standard-normal ``noise [B, 2]``, their log-probabilities
        (action units) and the log-determinant of the squashing (see
        :func:`policies.squashed_gaussian.sample`)."""
        mean, log_std, low, high = self.policy(obs)
        return sg.sample(mean, log_std, low, high, noise)

    @torch.no_grad()
    def act(self, obs: Tensor, deterministic: bool = True,
            generator: torch.Generator | None = None) -> Tensor:
        """Actions for a batch of robots: ``squash(mean)``, or a sample drawn with ``generator``."""
        mean, log_std, low, high = self.policy(obs)
        if deterministic:
            return sg.squash(mean, low, high)
        noise = torch.randn(mean.shape, generator=generator, dtype=mean.dtype).to(mean.device)
        return sg.sample(mean, log_std, low, high, noise)[0]

    def config(self) -> dict[str, Any]:
        raise NotImplementedError


class UncertaintyAwareActor(SquashedGaussianActor):
    """Paper section IV-B: mean from the trunk, log-std from the uncertainty mapping (eq. 6).

    ``negative_alpha`` says what a negative temperature acts on (:func:`trainers.sac.learner.
    entropy_log_prob`): ``"gaussian"`` (default), the entropy of the Gaussian before the tanh
    squashing, which only the mapped std sets, so that the agent lowers it only by going where
    the predicted uncertainty is low (the uncertainty-averse behaviour of section IV-B), while
    the entropy lost to the squashing stays penalised; ``"action"``, the entropy of the squashed
    action as in plain SAC, whose tanh correction ``-log(1 - tanh(u)^2)`` grows without bound as
    the mean saturates, so that alpha < 0 rewards pinning v to 0 or 1 and w to +-1 (measured on
    the quick preset: the policy entropy fell to -5e12 within 20 episodes of alpha < 0 and the
    robots stopped; ``tests/test_sac.py`` shows the mechanism).

    Args:
        n_beams, max_range: the LiDAR's (must match the env and the predictor).
        sigma_lo, sigma_hi: the predictor's calibration (see :meth:`from_predictor`).
        log_std_min, log_std_max: sigma_min, sigma_max of Table I (-2, 2).
        mode: evaluation mode, one of ``over_confident``, ``balanced``, ``over_conservative``.
        conv_channels, fc_sizes: trunk widths (Long et al.: 32, (256, 128)).
        negative_alpha: ``"gaussian"`` (default) or ``"action"``, see above.
        speed_cap_gain: the structural caution option (not in the paper; 0, the default, is the
            paper's actor): the top linear speed of each robot becomes ``v_max / (1 + gain *
            sigma_bar_a)`` (:func:`policies.mapping.speed_cap`), sigma_bar_a the mapped
            uncertainty of eq. 6, so that more predicted uncertainty can only lower the speed
            the squashed Gaussian can reach (its log-densities use the narrowed bounds). The
            mean, which reads the uncertainty channel too, can still move towards the bound:
            the cap limits the speed, it does not by itself make the policy slow down.
        mean_reads_uncertainty: whether the trunk that gives the mean reads the uncertainty
            channel (True, the default, the paper's actor: channels [scan, predicted scan,
            uncertainty]). False (not in the paper): the mean reads [scan, predicted scan] only,
            so that the predicted uncertainty acts through eq. 6's std and the speed cap alone;
            with ``speed_cap_gain > 0`` more uncertainty can then only lower the deterministic
            speed (``v = cap * v_mean``, ``v_mean`` independent of the uncertainty).
        fault_evidence: the fault-aware option (not in the paper; False, the default, is the
            paper's sigma alone): the sigma the actor reads is the predictor's combined with
            per-beam fault evidence, and suspect beams read no return
            (:mod:`policies.fault_aware`). The combination happens in the observer
            (:class:`~policies.observers.PredictorObserver`, which keeps the detector's state
            per robot); the flag travels with the actor's config so that a loaded policy
            builds the same observer.
        fault_mask: with ``fault_evidence``, which suspect beams read no return:
            ``all`` (the default) or ``unchanged`` (:data:`policies.fault_aware.FAULT_MASKS`);
            it travels with the config too.
        generator: for the initial weights.
    """

    kind = "uncertainty"
    inputs: UncertaintyInput

    def __init__(self, n_beams: int = 180, max_range: float = 4.0, sigma_lo: float = 0.0,
                 sigma_hi: float = 1.0, log_std_min: float = -2.0, log_std_max: float = 2.0,
                 mode: str = "balanced", conv_channels: int = 32,
                 fc_sizes: tuple[int, int] = (256, 128), negative_alpha: str = "gaussian",
                 speed_cap_gain: float = 0.0, mean_reads_uncertainty: bool = True,
                 fault_evidence: bool = False, fault_mask: str = "all",
                 generator: torch.Generator | None = None):
        super().__init__()
        if negative_alpha not in NEGATIVE_ALPHA:
            raise ValueError(f"unknown negative_alpha {negative_alpha!r}; valid choices: "
                             f"{list(NEGATIVE_ALPHA)}")
        self.speed_cap_gain = check_real("speed_cap_gain", speed_cap_gain, 0.0, 1e6,
                                         high_open=True, hint=" (0: no cap, the paper's actor)")
        self.mean_reads_uncertainty = check_bool("mean_reads_uncertainty", mean_reads_uncertainty)
        self.fault_evidence = check_bool("fault_evidence", fault_evidence)
        self.fault_mask = check_choice("fault_mask", fault_mask, FAULT_MASKS)
        if self.fault_mask != "all" and not self.fault_evidence:
            raise ValueError(f"fault_mask {fault_mask!r} needs fault_evidence=True (without the "
                             "fault evidence no beam is suspect)")
        self.negative_alpha = negative_alpha
        self.inputs = UncertaintyInput(n_beams, max_range, sigma_lo, sigma_hi, mode)
        self.log_std_min, self.log_std_max = float(log_std_min), float(log_std_max)
        n_channels = 3 if mean_reads_uncertainty else 2
        self.trunk = LongTrunk(n_channels, n_beams, 4, 2, 1, conv_channels, fc_sizes, generator)

    @classmethod
    def from_predictor(cls, predictor: UncertaintyPredictor, **kwargs: Any
                       ) -> UncertaintyAwareActor:
        """An actor for ``predictor``'s beams, max range and calibration (``sigma_lo/hi``)."""
        return cls(n_beams=predictor.n_beams, max_range=predictor.max_range,
                   sigma_lo=float(predictor.sigma_lo), sigma_hi=float(predictor.sigma_hi),
                   **kwargs)

    @property
    def mode(self) -> str:
        return self.inputs.mode

    @mode.setter
    def mode(self, mode: str) -> None:
        self.inputs.mode = mode

    def distribution_from(self, inputs: NetworkInputs) -> tuple[Tensor, Tensor]:
        channels = inputs.channels if self.mean_reads_uncertainty else inputs.channels[:, :2]
        mean = self.trunk(channels, inputs.extras)[0]
        assert inputs.sigma is not None  # UncertaintyInput always gives the sigma
        log_std = uncertainty_mapping(inputs.scan_norm, inputs.sigma, self.inputs.sigma_lo,
                                      self.inputs.sigma_hi, self.log_std_min, self.log_std_max)
        return mean, log_std.unsqueeze(-1).expand_as(mean)

    def action_bounds(self, inputs: NetworkInputs) -> tuple[Tensor, Tensor]:
        if self.speed_cap_gain == 0.0:
            return self.action_low, self.action_high
        assert inputs.sigma is not None  # UncertaintyInput always gives the sigma
        sigma_bar_a = mapped_uncertainty(inputs.scan_norm, inputs.sigma, self.inputs.sigma_lo,
                                         self.inputs.sigma_hi)
        cap = speed_cap(sigma_bar_a, self.speed_cap_gain)
        low, high = self.action_low, self.action_high
        v_high = low[0] + (high[0] - low[0]) * cap
        return low, torch.stack([v_high, high[1].expand_as(v_high)], dim=-1)

    def config(self) -> dict[str, Any]:
        return {"n_beams": self.inputs.n_beams, "max_range": self.inputs.max_range,
                "sigma_lo": float(self.inputs.sigma_lo), "sigma_hi": float(self.inputs.sigma_hi),
                "log_std_min": self.log_std_min, "log_std_max": self.log_std_max,
                "mode": self.mode, "conv_channels": self.trunk.conv_channels,
                "fc_sizes": list(self.trunk.fc_sizes), "negative_alpha": self.negative_alpha,
                "speed_cap_gain": self.speed_cap_gain,
                "mean_reads_uncertainty": self.mean_reads_uncertainty,
                "fault_evidence": self.fault_evidence, "fault_mask": self.fault_mask}


class GaussianActor(SquashedGaussianActor):
    """The uncertainty-unaware baseline: three stacked scans, learned state-dependent log-std.

    The trunk outputs (mean_v, mean_w, log_std_v, log_std_w); the log-std is clipped to
    ``[log_std_min, log_std_max]`` (-2, 2).
    """

    kind = "baseline"
    inputs: ScanStackInput

    def __init__(self, n_beams: int = 180, max_range: float = 4.0, n_frames: int = 3,
                 log_std_min: float = -2.0, log_std_max: float = 2.0, conv_channels: int = 32,
                 fc_sizes: tuple[int, int] = (256, 128),
                 generator: torch.Generator | None = None):
        super().__init__()
        self.inputs = ScanStackInput(n_beams, max_range, n_frames)
        self.log_std_min, self.log_std_max = float(log_std_min), float(log_std_max)
        self.trunk = LongTrunk(n_frames, n_beams, 4, 4, 1, conv_channels, fc_sizes, generator)

    def distribution_from(self, inputs: NetworkInputs) -> tuple[Tensor, Tensor]:
        out = self.trunk(inputs.channels, inputs.extras)[0]
        return out[:, :2], out[:, 2:].clamp(self.log_std_min, self.log_std_max)

    def config(self) -> dict[str, Any]:
        return {"n_beams": self.inputs.n_beams, "max_range": self.inputs.max_range,
                "n_frames": self.inputs.n_frames, "log_std_min": self.log_std_min,
                "log_std_max": self.log_std_max, "conv_channels": self.trunk.conv_channels,
                "fc_sizes": list(self.trunk.fc_sizes)}


ACTORS = {"uncertainty": UncertaintyAwareActor, "baseline": GaussianActor}


def make_actor(kind: str, **config: Any) -> SquashedGaussianActor:
    """The actor class for ``kind`` (``uncertainty`` or ``baseline``) built from ``config``."""
    if kind not in ACTORS:
        raise ValueError(f"unknown actor kind {kind!r}; valid kinds: {list(ACTORS)}")
    if "fc_sizes" in config:
        config = {**config, "fc_sizes": tuple(config["fc_sizes"])}
    return ACTORS[kind](**config)


__all__ = ["ACTORS", "MODES", "NEGATIVE_ALPHA", "GaussianActor", "SquashedGaussianActor",
           "UncertaintyAwareActor", "make_actor"]
