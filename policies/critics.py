"""Twin Q critics: two Long et al. trunks with the action joined at the FC stage, in one pass.

``critic(obs, action)`` gives ``[2, B]``: Q1 and Q2 of each robot's (observation, action). The two
critics are independent networks stacked into one :class:`~policies.trunk.LongTrunk` with
``members=2``, so both run in one batched pass. The critic reads the same observations as its
actor (:mod:`policies.inputs`); an uncertainty-aware critic always reads the predicted sigma as
is (``balanced``).

:meth:`TwinQCritic.features` and :meth:`TwinQCritic.q_from_features` split the pass where the
action joins, so that the actor's loss can take the observation part without gradients.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import torch
from torch import Tensor, nn

from policies.inputs import NetworkInputs, ScanStackInput, UncertaintyInput
from policies.trunk import LongTrunk

if TYPE_CHECKING:
    from policies.actors import SquashedGaussianActor


class TwinQCritic(nn.Module):
    """Q1, Q2 over ``inputs`` (a :class:`~policies.inputs.ScanStackInput` or
    :class:`~policies.inputs.UncertaintyInput`) and a 2-d action.

    Args:
        inputs: the observation splitter (its channels count must be 3 or ``n_frames``).
        action_dim: 2 for (v, w).
        conv_channels, fc_sizes: trunk widths (Long et al.: 32, (256, 128)).
        generator: for the initial weights.
    """

    # submodules, declared for mypy (it reads them through Module.__getattr__ as Tensor | Module)
    inputs: ScanStackInput | UncertaintyInput
    trunk: LongTrunk

    def __init__(self, inputs: ScanStackInput | UncertaintyInput, action_dim: int = 2,
                 conv_channels: int = 32, fc_sizes: tuple[int, int] = (256, 128),
                 generator: torch.Generator | None = None):
        super().__init__()
        self.inputs = inputs
        if hasattr(inputs, "mode"):
            inputs.mode = "balanced"
        channels = getattr(inputs, "n_frames", 3)
        self.trunk = LongTrunk(channels, inputs.n_beams, 4 + action_dim, 1, 2, conv_channels,
                               fc_sizes, generator)

    @classmethod
    def for_actor(cls, actor: SquashedGaussianActor, generator: torch.Generator | None = None
                  ) -> TwinQCritic:
        """Critics reading what ``actor`` reads, with the actor's trunk widths."""
        return cls(copy.deepcopy(actor.inputs), 2, actor.trunk.conv_channels,
                   actor.trunk.fc_sizes, generator)

    def features(self, obs: Tensor) -> tuple[Tensor, Tensor]:
        """The action-free part: (``[2, B, 256]`` features, ``[B, 4]`` goal and velocity)."""
        x: NetworkInputs = self.inputs(obs)
        return self.trunk.features(x.channels), x.extras

    def q_from_features(self, features: Tensor, extras: Tensor, action: Tensor) -> Tensor:
        """``[2, B]`` Q values from :meth:`features` and the actions ``[B, 2]``."""
        return self.trunk.head(features, torch.cat([extras, action], dim=-1)).squeeze(-1)

    def forward(self, obs: Tensor, action: Tensor) -> Tensor:
        """``[2, B]``: Q1 and Q2 of each (observation, action)."""
        return self.q_from_features(*self.features(obs), action)


__all__ = ["TwinQCritic"]
