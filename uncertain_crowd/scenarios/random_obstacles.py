"""``random_obstacles``: the random field with static obstacles of mixed shapes (training set)."""

from __future__ import annotations

from dataclasses import dataclass

from uncertain_crowd.scenarios.base import register_scenario
from uncertain_crowd.scenarios.random_field import OBSTACLE_SHAPES, RandomField


@register_scenario("random_obstacles")
@dataclass
class RandomObstacles(RandomField):
    """Long et al. 2018's random scenario with static obstacles: :class:`RandomField` with
    ``n_obstacles`` = 8 obstacles whose shapes are drawn from box, circle and convex polygon
    (3 to 6 sides), sizes ``obstacle_size`` = (0.2, 0.6) m half-extent, in a ``world_size`` = 10 m
    square enclosed by walls. Starts and goals keep ``obstacle_clearance`` = 0.4 m from each
    obstacle's bounding circle. No dynamic obstacles. Every other option is :class:`RandomField`'s.

    With the defaults it holds up to about 20 robots; more raise a ``ScenarioError`` that asks for a
    larger ``world_size`` or fewer obstacles.
    """

    n_obstacles: int = 8
    obstacle_shapes: tuple[str, ...] = OBSTACLE_SHAPES
