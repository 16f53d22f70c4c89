"""``uncertain_corridor``: the paper's section V scene, two equal routes, one lined with noisy
obstacles."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uncertain_crowd.core.geometry import box_obstacle, rectangle_walls
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import Scenario, ScenarioError, register_scenario
from uncertain_crowd.scenarios.checks import require_count, require_nonnegative, require_positive

NOISY_SIDES = ("left", "right", "random")


@register_scenario("uncertain_corridor")
@dataclass
class UncertainCorridor(Scenario):
    """Two passages of the same shape around a central block; one is lined with noisy obstacles.

    The robot travels north (+y) from a start south of the block to a goal north of it, both on
    the axis x = 0, so the route through the left (west, x < 0) passage and the route through the
    right passage have the same length. Every dimension is mirror symmetric about x = 0:

    - the central block, ``block_width`` m wide (default 2.0) and ``block_length`` m long (default
      3.0) centred at the origin, is two boxes, its left and right halves;
    - a passage ``passage_width`` m wide (default 1.0) on each side of the block;
    - a side block ``side_thickness`` m thick (default 0.5) and ``block_length`` long beyond each
      passage, against the room's side wall, so the passages are the only ways north;
    - the start is ``approach`` m (default 2.0) south of the block, the goal ``approach`` m north;
    - walls enclose a room as wide as blocks and passages and ``room_margin`` m (default 1.0)
      longer at each end than the last start or goal.

    Both boxes along the ``noisy_side`` passage (its half of the central block and its side block)
    have perception noise ``noise_std`` m (default 0.3): a beam that hits them gets Gaussian range
    noise of that std (they are drawn red). The other two have none. ``noisy_side`` is ``"left"``
    (default), ``"right"``, or ``"random"`` (drawn from the env's generator each reset).
    Obstacle order in the layout: left side block, left half, right half, right side block.

    With ``n_robots`` > 1 (default 1) robots queue on the axis ``spacing`` m apart (default 0.8),
    the first nearest the block, and goals line up north, the first robot's farthest.
    ``max_cycles`` default 400 (40 s at dt 0.1 s).
    """

    n_robots: int = 1
    noise_std: float = 0.3
    noisy_side: str = "left"
    block_width: float = 2.0
    block_length: float = 3.0
    passage_width: float = 1.0
    side_thickness: float = 0.5
    approach: float = 2.0
    room_margin: float = 1.0
    spacing: float = 0.8
    max_cycles: int = 400

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.noisy_side not in NOISY_SIDES:
            raise ScenarioError(
                f"{self.name}: unknown noisy_side {self.noisy_side!r}; valid choices: "
                f"{list(NOISY_SIDES)}"
            )
        require_positive(self.name, block_width=self.block_width,
                         block_length=self.block_length, passage_width=self.passage_width,
                         side_thickness=self.side_thickness, approach=self.approach,
                         room_margin=self.room_margin, spacing=self.spacing,
                         max_cycles=self.max_cycles)
        require_nonnegative(self.name, noise_std=self.noise_std)
        require_count(self.name, max_cycles=self.max_cycles)

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        r = robot_radius
        if self.passage_width <= 2 * r:
            raise ScenarioError(
                f"{self.name}: passages {self.passage_width} m wide cannot pass a robot of "
                f"radius {r} m; passage_width must be > {2 * r} m"
            )
        for name in ("approach", "room_margin"):
            if getattr(self, name) <= r:
                raise ScenarioError(
                    f"{self.name}: {name} {getattr(self, name)} m must exceed the robot radius "
                    f"{r} m"
                )
        if self.n_robots > 1 and self.spacing <= 2 * r:
            raise ScenarioError(
                f"{self.name}: queued robots {self.spacing} m apart overlap (radius {r} m); "
                f"spacing must be > {2 * r} m"
            )
        side = self.noisy_side
        if side == "random":
            side = ("left", "right")[int(rng.integers(2))]
        noise = {"left": (self.noise_std, 0.0), "right": (0.0, self.noise_std)}[side]
        hb, hl = self.block_width / 2, self.block_length / 2
        inner = hb + self.passage_width  # |x| of the passages' outer edges
        outer = inner + self.side_thickness  # |x| of the room's side walls
        obstacles = []
        for sign, std in ((-1.0, noise[0]), (1.0, noise[1])):
            side_block = box_obstacle((sign * (inner + outer) / 2, 0.0),
                                      (self.side_thickness / 2, hl), noise_std=std)
            half_block = box_obstacle((sign * hb / 2, 0.0), (hb / 2, hl), noise_std=std)
            obstacles += [side_block, half_block] if sign < 0 else [half_block, side_block]
        n = self.n_robots
        k = np.arange(n)
        y0 = hl + self.approach
        starts = np.column_stack([np.zeros(n), -(y0 + k * self.spacing), np.full(n, np.pi / 2)])
        goals = np.column_stack([np.zeros(n), y0 + (n - 1 - k) * self.spacing])
        top = y0 + (n - 1) * self.spacing + self.room_margin
        return Layout(
            starts=starts,
            goals=goals,
            bounds=(-outer, -top, outer, top),
            walls=rectangle_walls(-outer, -top, outer, top),
            obstacles=obstacles,
            max_cycles=self.max_cycles,
        )
