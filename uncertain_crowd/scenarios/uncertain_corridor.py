"""``uncertain_corridor``: the paper's section V scene, a corridor whose two sides are rows of
pillars, one row noisy (red), the other plain (black)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uncertain_crowd.core.geometry import Obstacle, box_obstacle, rectangle_walls
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import Scenario, ScenarioError, register_scenario
from uncertain_crowd.scenarios.checks import (
    counts,
    lengths,
    require_room_for_robots,
    sizes,
    time_limit,
)
from uncertain_crowd.validation import check_choice

NOISY_SIDES = ("left", "right", "random")


@register_scenario("uncertain_corridor")
@dataclass
class UncertainCorridor(Scenario):
    """A straight corridor lined by two rows of pillars; one row is perceived with noise.

    The paper's figure: the over-confident policy drives straight to the goal, the balanced one
    keeps away from the noisy (red) obstacles. So the direct path is open and the corridor's two
    halves are two routes of the same shape, one along the noisy row, one along the plain row.
    Every dimension is mirror symmetric about x = 0:

    - the corridor runs along +y, ``corridor_width`` m wide (default 2.4: two lanes of 1.2 m)
      between the lines x = -corridor_width/2 and x = +corridor_width/2, and ``corridor_length`` m
      long (default 6.0), centred at the origin: it starts at y = -corridor_length/2 and ends at
      y = +corridor_length/2;
    - each side is a row of ``n_pillars`` (default 5, at least 2) square pillars ``pillar_size`` m
      on a side (default 0.4), their inner faces on the corridor's edge, the first one's south
      face at the corridor's start, the last one's north face at its end, evenly spaced between
      (defaults: centres 1.4 m apart, gaps of 1.0 m);
    - plain walls enclose the room, ``side_clearance`` m (default 0.3) beyond the pillars' outer
      faces, so the pillars stand free (room width corridor_width + 2 pillar_size +
      2 side_clearance, 3.8 m by default), and ``room_margin`` m (default 1.0) beyond the last
      start and the last goal at the ends;
    - the robot starts on the axis x = 0, ``approach`` m (default 1.5) south of the corridor's
      start, facing north (+y); its goal is on the axis ``approach`` m north of the corridor's end.

    The pillars on the ``noisy_side`` have perception noise ``noise_std`` m (default 0.3): a beam
    that hits them gets Gaussian range noise of that std (they are drawn red). The other row has
    none. ``noisy_side`` is ``"left"`` (default; the west row, x < 0, on a northbound robot's
    left), ``"right"``, or ``"random"`` (drawn from the env's generator each reset); it changes
    only which row is noisy, never the geometry. Obstacle order in the layout: the left pillars
    south to north, then the right pillars south to north.

    With ``n_robots`` > 1 (default 1) robots queue on the axis ``spacing`` m apart (default 0.8),
    the first nearest the corridor, and goals line up north, the first robot's farthest.
    ``max_cycles`` default 400 (40 s at dt 0.1 s).
    """

    n_robots: int = 1
    noise_std: float = 0.3
    noisy_side: str = "left"
    corridor_width: float = 2.4
    corridor_length: float = 6.0
    n_pillars: int = 5
    pillar_size: float = 0.4
    side_clearance: float = 0.3
    approach: float = 1.5
    room_margin: float = 1.0
    spacing: float = 0.8
    max_cycles: int = 400

    def __post_init__(self) -> None:
        super().__post_init__()
        self.noisy_side = check_choice("noisy_side", self.noisy_side, NOISY_SIDES,
                                       error=ScenarioError, context=self.name)
        lengths(self, "corridor_width", "corridor_length", "side_clearance", "approach",
                "room_margin", "spacing", positive=True)
        sizes(self, "pillar_size")
        lengths(self, "noise_std")
        counts(self, "n_pillars", low=2)  # a row from the corridor's start to its end
        time_limit(self, zero_means_default=False)
        if self.n_pillars * self.pillar_size >= self.corridor_length:
            raise ScenarioError(
                f"{self.name}: {self.n_pillars} pillars of {self.pillar_size} m leave no gaps in a "
                f"corridor {self.corridor_length} m long; corridor_length must be > "
                f"n_pillars * pillar_size = {self.n_pillars * self.pillar_size} m"
            )

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        r = robot_radius
        if self.corridor_width / 2 <= 2 * r:
            raise ScenarioError(
                f"{self.name}: a corridor {self.corridor_width} m wide has lanes of "
                f"{self.corridor_width / 2} m that cannot pass a robot of radius {r} m; "
                f"corridor_width must be > {4 * r} m"
            )
        require_room_for_robots(self.name, r, self.n_robots, self.spacing,
                                approach=self.approach, room_margin=self.room_margin)
        side = self.noisy_side
        if side == "random":
            side = ("left", "right")[int(rng.integers(2))]
        noise = {"left": (self.noise_std, 0.0), "right": (0.0, self.noise_std)}[side]
        hw, hl, hp = self.corridor_width / 2, self.corridor_length / 2, self.pillar_size / 2
        ys = np.linspace(-hl + hp, hl - hp, self.n_pillars)  # pillar centres, south to north
        obstacles: list[Obstacle] = [
            box_obstacle((sign * (hw + hp), float(y)), (hp, hp), noise_std=std)
            for sign, std in ((-1.0, noise[0]), (1.0, noise[1]))
            for y in ys
        ]
        outer = hw + self.pillar_size + self.side_clearance  # |x| of the room's side walls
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
