"""A straightforward SAC update in the style of CleanRL's ``sac_continuous_action.py``.

The yardstick for :class:`trainers.sac.learner.SoftActorCritic` (``benchmarks/sac_update.py`` times
both; ``tests/test_sac.py`` checks that they compute the same update): two separate critic networks
(plain ``Conv1d`` / ``Linear`` layers), each run on its own; the actor loss through full critic
forward and backward passes; a fresh actor pass for the temperature loss; a Python loop for the
target update. Same networks, same losses (with :func:`trainers.sac.learner.entropy_log_prob`),
same order as CleanRL with ``policy_frequency = 1``.
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from policies.critics import TwinQCritic
from policies.trunk import conv_output_length
from trainers.sac.learner import entropy_log_prob

if TYPE_CHECKING:
    from policies.actors import SquashedGaussianActor


class QNetwork(nn.Module):
    """One Long et al. critic with plain layers, built from member ``e`` of a twin critic."""

    def __init__(self, twin: TwinQCritic, e: int):
        super().__init__()
        t = twin.trunk
        c = t.conv_channels
        self.inputs = copy.deepcopy(twin.inputs)
        self.conv1 = nn.Conv1d(t.in_channels, c, 5, stride=2)
        self.conv2 = nn.Conv1d(c, c, 3, stride=2)
        self.fc1 = nn.Linear(c * conv_output_length(t.n_beams), t.fc_sizes[0])
        self.fc2 = nn.Linear(t.fc_sizes[0] + t.extra_dim, t.fc_sizes[1])
        self.out = nn.Linear(t.fc_sizes[1], 1)
        # plain layers have biases (bias=True), which torch types as optional
        assert self.conv1.bias is not None and self.conv2.bias is not None
        with torch.no_grad():
            self.conv1.weight.copy_(t.conv1_weight[e * c:(e + 1) * c])
            self.conv1.bias.copy_(t.conv1_bias[e * c:(e + 1) * c])
            self.conv2.weight.copy_(t.conv2_weight[e * c:(e + 1) * c])
            self.conv2.bias.copy_(t.conv2_bias[e * c:(e + 1) * c])
            for name in ("fc1", "fc2", "out"):
                layer = getattr(self, name)
                layer.weight.copy_(getattr(t, f"{name}_weight")[e].T)
                layer.bias.copy_(getattr(t, f"{name}_bias")[e, 0])

    def forward(self, obs: Tensor, action: Tensor) -> Tensor:
        x = self.inputs(obs)
        h = F.relu(self.conv1(x.channels))
        h = F.relu(self.conv2(h))
        h = F.relu(self.fc1(h.flatten(1)))
        h = F.relu(self.fc2(torch.cat([h, x.extras, action], dim=1)))
        return self.out(h)


class ReferenceSAC:
    """CleanRL-style learner over an actor and the two members of ``twin`` (copied)."""

    def __init__(self, actor: SquashedGaussianActor, twin: TwinQCritic, alpha: float = 0.1,
                 autotune: bool = False, gamma: float = 0.99, tau: float = 0.005,
                 lr: float = 1e-3, target_entropy: float = -2.0):
        self.actor = actor
        self.qf1, self.qf2 = QNetwork(twin, 0), QNetwork(twin, 1)
        self.qf1_target, self.qf2_target = copy.deepcopy(self.qf1), copy.deepcopy(self.qf2)
        self.gamma, self.tau, self.autotune = gamma, tau, autotune
        self.negative = getattr(actor, "negative_alpha", "action")
        self.q_optimizer = torch.optim.Adam(
            list(self.qf1.parameters()) + list(self.qf2.parameters()), lr=lr)
        self.actor_optimizer = torch.optim.Adam(list(actor.parameters()), lr=lr)
        self.alpha = float(alpha)
        if autotune:
            self.target_entropy = target_entropy
            self.log_alpha = torch.tensor(math.log(alpha), requires_grad=True)
            self.a_optimizer = torch.optim.Adam([self.log_alpha], lr=lr)

    def update(self, data: dict[str, Tensor], generator: torch.Generator,
               alpha: float | None = None) -> None:
        """One update; ``alpha`` overrides the temperature (the decay schedule's value)."""
        if alpha is not None:
            self.alpha = alpha
        n = data["obs"].shape[0]
        noise_next = torch.randn(n, 2, generator=generator)
        noise_pi = torch.randn(n, 2, generator=generator)
        with torch.no_grad():
            next_state_actions, lp, det = self.actor.sample(data["next_obs"], noise_next)
            next_state_log_pi = entropy_log_prob(lp, det, self.alpha, self.negative)
            qf1_next_target = self.qf1_target(data["next_obs"], next_state_actions)
            qf2_next_target = self.qf2_target(data["next_obs"], next_state_actions)
            min_qf_next_target = (torch.min(qf1_next_target, qf2_next_target).view(-1)
                                  - self.alpha * next_state_log_pi)
            next_q_value = (data["reward"].flatten() + (1 - data["terminated"].flatten())
                            * self.gamma * min_qf_next_target.view(-1))
        qf1_a_values = self.qf1(data["obs"], data["action"]).view(-1)
        qf2_a_values = self.qf2(data["obs"], data["action"]).view(-1)
        qf_loss = F.mse_loss(qf1_a_values, next_q_value) + F.mse_loss(qf2_a_values, next_q_value)
        self.q_optimizer.zero_grad()
        qf_loss.backward()
        self.q_optimizer.step()

        pi, lp, det = self.actor.sample(data["obs"], noise_pi)
        log_pi = entropy_log_prob(lp, det, self.alpha, self.negative)
        qf1_pi = self.qf1(data["obs"], pi)
        qf2_pi = self.qf2(data["obs"], pi)
        min_qf_pi = torch.min(qf1_pi, qf2_pi).view(-1)
        actor_loss = ((self.alpha * log_pi) - min_qf_pi).mean()
        self.actor_optimizer.zero_grad()
        actor_loss.backward()
        self.actor_optimizer.step()
        if self.autotune:
            with torch.no_grad():
                _, log_pi, _ = self.actor.sample(data["obs"],
                                                 torch.randn(n, 2, generator=generator))
            alpha_loss = (-self.log_alpha.exp() * (log_pi + self.target_entropy)).mean()
            self.a_optimizer.zero_grad()
            alpha_loss.backward()
            self.a_optimizer.step()
            self.alpha = self.log_alpha.exp().item()

        for net, target in ((self.qf1, self.qf1_target), (self.qf2, self.qf2_target)):
            for param, target_param in zip(net.parameters(), target.parameters()):
                target_param.data.copy_(self.tau * param.data + (1 - self.tau) * target_param.data)


__all__ = ["QNetwork", "ReferenceSAC"]
