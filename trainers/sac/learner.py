"""Soft actor-critic updates for one shared actor and twin critics (paper section IV-C).

The losses, as pure functions (``tests/test_sac.py`` checks them against worked examples):

- critic target: ``y = r + gamma (1 - terminated) (min_j Q'_j(s', a') - alpha log pi(a'|s'))``,
  ``a' ~ pi(.|s')``, ``Q'`` the target critics (soft Bellman backup with the entropy term of
  eq. 7; a truncated transition has ``terminated = 0`` and bootstraps);
- critic loss: ``sum_j mean (Q_j(s, a) - y)^2``;
- actor loss: ``mean(alpha log pi(a~|s) - min_j Q_j(s, a~))``, ``a~ ~ pi(.|s)`` reparameterised;
- temperature loss (automatic temperature, the baseline): ``mean(-exp(log_alpha)
  (log pi(a~|s) + target_entropy))``.

The temperature is either the decay schedule (the uncertainty-aware policy; alpha may go
negative) or learned (the baseline, target entropy -2 = -dim(action)). ``log pi`` in these terms
is :func:`entropy_log_prob`: the squashed action's log-density, except that for the
uncertainty-aware actor a negative alpha acts on the Gaussian before the squashing (see there).

One :meth:`SoftActorCritic.update` follows CleanRL's ``sac_continuous_action`` step for step
(critic step, then the actor step against the updated critics, then the temperature, then Polyak
averaging of the targets with tau), and does less work:

- both critics run as one batched pass (:class:`~policies.critics.TwinQCritic`);
- the actor loss takes the critics' action-free features (convolutions and first FC layer)
  without gradients and back-propagates only into the actor (``backward(inputs=...)``), instead
  of a full forward and backward through both critics whose gradients are then thrown away;
- the temperature loss reuses the actor step's log-probabilities instead of a further actor
  pass (as Stable-Baselines3 and the SAC authors' code do; CleanRL draws fresh ones);
- the target update is one fused ``_foreach_lerp_``.

With ``precision="bf16"`` the forward passes run under bf16 autocast on the networks' device
(:mod:`trainers.common.hardware` chooses it where the CPU has bf16 units; on CPUs without them it is
slower, see ``benchmarks/sac_update.py``). All noise comes from a caller's CPU
``torch.Generator`` and is moved to the networks' device, so a seed gives the same noise on any
device.
"""

from __future__ import annotations

import contextlib
import copy
import math
from typing import TYPE_CHECKING, Any

import torch
from torch import Tensor

from trainers.sac.schedules import TemperatureSchedule

if TYPE_CHECKING:
    from policies.actors import SquashedGaussianActor
    from policies.critics import TwinQCritic


def entropy_log_prob(log_prob: Tensor, log_det: Tensor, alpha: float,
                     negative_alpha: str = "action") -> Tensor:
    """The ``log pi`` that the entropy terms weigh with ``alpha``.

    ``log_prob`` is the squashed action's log-density and ``log_det`` the squashing's
    log-determinant, so ``log_prob + log_det = log N(u)``. For ``alpha >= 0``, or with
    ``negative_alpha="action"``, this is ``log_prob`` (plain SAC). For ``alpha < 0`` with
    ``negative_alpha="gaussian"`` it is ``log_prob + 2 log_det``, so that
    ``alpha * log pi = alpha log N(u) - |alpha| log_det``: the negative temperature lowers the
    entropy of the Gaussian (set by the mapped std of eq. 6, so only by avoiding uncertainty),
    while the entropy lost to the tanh squashing stays penalised, with weight ``|alpha|``. (With
    plain SAC's ``alpha log_prob`` a negative alpha rewards saturating the mean without bound.)
    The terms are continuous in alpha at 0.
    """
    if alpha < 0 and negative_alpha == "gaussian":
        return log_prob + 2.0 * log_det
    return log_prob


def critic_target(reward: Tensor, terminated: Tensor, next_q: Tensor, next_log_prob: Tensor,
                  alpha: float, gamma: float) -> Tensor:
    """Soft Bellman target ``r + gamma (1 - terminated) (min_j next_q_j - alpha next_log_prob)``;
    ``next_q`` is ``[2, B]``."""
    soft_value = next_q.min(dim=0).values - alpha * next_log_prob
    return reward + gamma * (1.0 - terminated) * soft_value


def critic_loss(q: Tensor, target: Tensor) -> Tensor:
    """``sum_j mean_b (q_jb - target_b)^2`` for ``q [2, B]`` (the sum of the two MSE losses)."""
    return (q - target).pow(2).mean(dim=-1).sum()


def actor_loss(q_pi: Tensor, log_prob: Tensor, alpha: float) -> Tensor:
    """``mean(alpha log_prob - min_j q_pi_j)`` for ``q_pi [2, B]``."""
    return (alpha * log_prob - q_pi.min(dim=0).values).mean()


def temperature_loss(log_alpha: Tensor, log_prob: Tensor, target_entropy: float) -> Tensor:
    """``mean(-exp(log_alpha) (log_prob + target_entropy))``; ``log_prob`` carries no gradient."""
    return (-log_alpha.exp() * (log_prob.detach() + target_entropy)).mean()


class SoftActorCritic:
    """The learner: actor, twin critics, target critics, optimisers and the temperature.

    Args:
        actor: a :class:`~policies.actors.SquashedGaussianActor`.
        critic: a :class:`~policies.critics.TwinQCritic` over the same observations.
        temperature: the decay schedule, or None for automatic temperature.
        gamma, tau: discount and Polyak rate (0.99, 0.005).
        lr: Adam learning rate of all optimisers (see :meth:`set_lr`).
        target_entropy, alpha_init: automatic temperature only.
        precision: ``fp32``, or ``bf16`` to run the forward passes under bf16 autocast.
    """

    def __init__(self, actor: SquashedGaussianActor, critic: TwinQCritic,
                 temperature: TemperatureSchedule | None = None, gamma: float = 0.99,
                 tau: float = 0.005, lr: float = 1e-3, target_entropy: float = -2.0,
                 alpha_init: float = 0.1, precision: str = "fp32"):
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        if not 0.0 < tau <= 1.0:
            raise ValueError(f"tau must be in (0, 1], got {tau}")
        if temperature is None and not alpha_init > 0:
            raise ValueError(f"automatic temperature needs alpha_init > 0, got {alpha_init}")
        self.actor, self.critic = actor, critic
        self.target = copy.deepcopy(critic).requires_grad_(False)
        self.temperature = temperature
        self.gamma, self.tau, self.target_entropy = float(gamma), float(tau), float(target_entropy)
        if precision not in ("fp32", "bf16"):
            raise ValueError(f"unknown precision {precision!r}; valid precisions: "
                             f"['fp32', 'bf16']")
        self.precision = precision
        self.device = next(actor.parameters()).device
        self.negative = getattr(actor, "negative_alpha", "action")
        self.actor_params: list[Tensor] = list(actor.parameters())
        self.critic_params: list[Tensor] = list(critic.parameters())
        self.target_params: list[Tensor] = list(self.target.parameters())
        self.actor_opt = torch.optim.Adam(self.actor_params, lr=lr)
        self.critic_opt = torch.optim.Adam(self.critic_params, lr=lr)
        self.log_alpha: Tensor | None = None
        self.alpha_opt: torch.optim.Optimizer | None = None
        if temperature is None:
            self.log_alpha = torch.tensor(math.log(alpha_init), device=self.device,
                                          requires_grad=True)
            self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=lr)
        self.updates = 0

    # ------------------------------------------------------------------------------ settings
    @property
    def alpha(self) -> float:
        """The temperature used by the next update."""
        if self.temperature is not None:
            return self.temperature(self.updates)
        assert self.log_alpha is not None  # set in __init__ when there is no schedule
        return float(self.log_alpha.detach().exp())

    def optimizers(self) -> list[torch.optim.Optimizer]:
        return [o for o in (self.actor_opt, self.critic_opt, self.alpha_opt) if o is not None]

    def set_lr(self, lr: float) -> None:
        """Set the learning rate of every optimiser."""
        for opt in self.optimizers():
            for group in opt.param_groups:
                group["lr"] = lr

    def _autocast(self):
        if self.precision == "bf16":
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    # -------------------------------------------------------------------------------- update
    def update(self, batch: dict[str, Tensor], generator: torch.Generator) -> dict[str, float]:
        """One gradient update on ``batch`` (keys ``obs, action, reward, next_obs, terminated``);
        returns the losses and statistics of this update."""
        obs, action = batch["obs"], batch["action"]
        n = obs.shape[0]
        alpha = self.alpha
        noise_next = torch.randn(n, 2, generator=generator).to(self.device)
        noise_pi = torch.randn(n, 2, generator=generator).to(self.device)

        with torch.no_grad(), self._autocast():
            next_action, next_lp, next_det = self.actor.sample(batch["next_obs"], noise_next)
            next_q = self.target(batch["next_obs"], next_action).float()
        next_log_prob = entropy_log_prob(next_lp.float(), next_det.float(), alpha, self.negative)
        y = critic_target(batch["reward"], batch["terminated"], next_q, next_log_prob, alpha,
                          self.gamma)
        with self._autocast():
            q = self.critic(obs, action).float()
        loss_q = critic_loss(q, y)
        self.critic_opt.zero_grad(set_to_none=True)
        loss_q.backward()
        self.critic_opt.step()

        with self._autocast():
            pi, log_prob, log_det = self.actor.sample(obs, noise_pi)
            with torch.no_grad():
                features, extras = self.critic.features(obs)
            q_pi = self.critic.q_from_features(features, extras, pi).float()
        log_prob, log_det = log_prob.float(), log_det.float()
        loss_pi = actor_loss(q_pi, entropy_log_prob(log_prob, log_det, alpha, self.negative),
                             alpha)
        self.actor_opt.zero_grad(set_to_none=True)
        loss_pi.backward(inputs=self.actor_params)
        self.actor_opt.step()

        stats = {"losses/critic": loss_q.item(), "losses/actor": loss_pi.item(),
                 "losses/q_mean": q.detach().mean().item(), "charts/alpha": alpha,
                 "charts/policy_entropy": -log_prob.detach().mean().item(),
                 "charts/gaussian_entropy": -(log_prob + log_det).detach().mean().item()}
        if self.log_alpha is not None:
            assert self.alpha_opt is not None  # set in __init__ together with log_alpha
            loss_alpha = temperature_loss(self.log_alpha, log_prob, self.target_entropy)
            self.alpha_opt.zero_grad(set_to_none=True)
            loss_alpha.backward()
            self.alpha_opt.step()
            stats["losses/alpha"] = loss_alpha.item()

        with torch.no_grad():
            torch._foreach_lerp_(self.target_params, self.critic_params, self.tau)
        self.updates += 1
        return stats

    # ---------------------------------------------------------------------------- state
    def state_dict(self) -> dict[str, Any]:
        state = {
            "actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
            "target": self.target.state_dict(), "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(), "updates": self.updates,
        }
        if self.log_alpha is not None:
            assert self.alpha_opt is not None  # set in __init__ together with log_alpha
            state["log_alpha"] = self.log_alpha.detach().clone()
            state["alpha_opt"] = self.alpha_opt.state_dict()
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.target.load_state_dict(state["target"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.updates = int(state["updates"])
        if self.log_alpha is not None:
            assert self.alpha_opt is not None  # set in __init__ together with log_alpha
            if "log_alpha" not in state:
                raise ValueError("checkpoint has no learned temperature (log_alpha) for this run")
            with torch.no_grad():
                self.log_alpha.copy_(state["log_alpha"])
            self.alpha_opt.load_state_dict(state["alpha_opt"])


__all__ = ["SoftActorCritic", "actor_loss", "critic_loss", "critic_target", "entropy_log_prob",
           "temperature_loss"]
