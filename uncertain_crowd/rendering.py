"""Top-down rendering with pygame: ``rgb_array`` frames without a display, or a ``human`` window.

Drawn: walls and static obstacles (black; noisy ones red), dynamic obstacles (purple), goals
(crosses in each robot's colour), robots (discs with a heading tick), optional LiDAR rays
(``render_rays``) and trails (``render_trails``). A robot whose episode ended is drawn where it
ended: a ring in its colour once its body was removed (``ended_robots="remove"``), a grey disc
when parked; so a frame taken after the episode still shows every robot's end.

Rendering reads the env and changes nothing in it: the rays are the scan the robots last observed
(``world.last_scan``, perception noise included), never a new scan, so an episode is the same
with or without rendering.
"""

from __future__ import annotations

import os

import numpy as np

from uncertain_crowd.core.geometry import CircleObstacle
from uncertain_crowd.core.lidar import HitKind

SIZE = 600
BACKGROUND = (250, 250, 247)
PLAIN = (40, 40, 40)
NOISY = (214, 39, 40)
DYNAMIC = (118, 42, 131)
PARKED = (160, 160, 160)
PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (148, 103, 189), (140, 86, 75),
           (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207), (57, 59, 121)]


class Renderer:
    def __init__(self, env, mode: str):
        if mode == "rgb_array":
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame

        self.pg = pygame
        self.env = env
        self.mode = mode
        pygame.init()
        if mode == "human":
            self.screen = pygame.display.set_mode((SIZE, SIZE))
            pygame.display.set_caption("uncertain-crowd")
            self.clock = pygame.time.Clock()
        self.surface = pygame.Surface((SIZE, SIZE))
        self.trails: list[list[tuple[int, int]]] = []
        self.reset()

    def reset(self) -> None:
        env = self.env
        xmin, ymin, xmax, ymax = env.layout.bounds
        pad = 0.5
        span = max(xmax - xmin, ymax - ymin) + 2 * pad
        self.scale = SIZE / span
        self.origin = np.array([(xmin + xmax) / 2 - span / 2, (ymin + ymax) / 2 - span / 2])
        self.trails = [[] for _ in range(len(env.possible_agents))]

    def px(self, p) -> tuple[int, int]:
        q = (np.asarray(p, dtype=float) - self.origin) * self.scale
        return int(round(q[0])), int(round(SIZE - q[1]))

    def render(self):
        pg, env, surf = self.pg, self.env, self.surface
        w = env.world
        r = w.robots
        surf.fill(BACKGROUND)
        # one-metre grid
        xmin, ymin, xmax, ymax = env.layout.bounds
        for x in np.arange(np.floor(xmin), np.ceil(xmax) + 1):
            pg.draw.line(surf, (232, 232, 228), self.px((x, ymin - 1)), self.px((x, ymax + 1)))
        for y in np.arange(np.floor(ymin), np.ceil(ymax) + 1):
            pg.draw.line(surf, (232, 232, 228), self.px((xmin - 1, y)), self.px((xmax + 1, y)))
        if not env.layout.walls:  # an open plane: a faint frame shows the scenario's area
            pg.draw.rect(surf, (200, 200, 196), pg.Rect(*self.px((xmin, ymax)),
                         int((xmax - xmin) * self.scale), int((ymax - ymin) * self.scale)), 1)
        for wall in env.layout.walls:
            pg.draw.line(surf, PLAIN, self.px(wall.start), self.px(wall.end), 3)
        for obs in env.layout.obstacles:
            color = NOISY if obs.noise_std > 0 else PLAIN
            if isinstance(obs, CircleObstacle):
                pg.draw.circle(surf, color, self.px(obs.center),
                               max(1, int(obs.radius * self.scale)))
            else:
                pg.draw.polygon(surf, color, [self.px(v) for v in obs.vertices])
        for j, spec in enumerate(env.layout.dynamic_obstacles):
            color = NOISY if spec.noise_std > 0 else DYNAMIC
            pg.draw.circle(surf, color, self.px(w.dynamic_positions[j]),
                           max(2, int(spec.radius * self.scale)))
        r_px = max(2, int(env.robot_radius * self.scale))
        for i in range(w.n_robots):
            color = PALETTE[i % len(PALETTE)]
            g = self.px(r.goals[i])
            pg.draw.line(surf, color, (g[0] - 5, g[1] - 5), (g[0] + 5, g[1] + 5), 2)
            pg.draw.line(surf, color, (g[0] - 5, g[1] + 5), (g[0] + 5, g[1] - 5), 2)
            if r.active[i]:
                self.trails[i].append(self.px(r.positions[i]))
            if env.render_trails and len(self.trails[i]) > 1:
                pg.draw.lines(surf, color, False, self.trails[i], 1)
        if env.render_rays and len(env.agents) and w.last_scan is not None:
            self._draw_rays()
        for i in range(w.n_robots):
            color = PALETTE[i % len(PALETTE)] if r.active[i] or not r.present[i] else PARKED
            c = self.px(r.positions[i])
            if not r.present[i]:  # removed at its end: a ring where it ended
                pg.draw.circle(surf, color, c, r_px, 2)
                continue
            pg.draw.circle(surf, color, c, r_px)
            tip = r.positions[i] + 1.6 * env.robot_radius * np.array(
                [np.cos(r.headings[i]), np.sin(r.headings[i])])
            pg.draw.line(surf, PLAIN, c, self.px(tip), 2)
        if self.mode == "human":
            self.screen.blit(surf, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self.clock.tick(env.metadata["render_fps"])
            return None
        return np.ascontiguousarray(np.transpose(pg.surfarray.array3d(surf), (1, 0, 2)),
                                    dtype=np.uint8)

    def _draw_rays(self) -> None:
        # the scan the robots observed: scanning again would draw perception noise from the
        # env's generator and change the episode
        pg, env, surf, w = self.pg, self.env, self.surface, self.env.world
        r = w.robots
        idx, ranges = w.last_scan.robots, w.last_scan.ranges
        angles = env.lidar.angles
        for k, i in enumerate(idx):
            if not r.active[i]:
                continue
            a = r.headings[i] + angles
            ends = r.positions[i] + ranges[k][:, None] * np.column_stack([np.cos(a), np.sin(a)])
            for e in ends[::3]:
                pg.draw.line(surf, (255, 200, 200), self.px(r.positions[i]), self.px(e), 1)

    def close(self) -> None:
        if self.mode == "human":
            self.pg.display.quit()


__all__ = ["Renderer", "HitKind"]
