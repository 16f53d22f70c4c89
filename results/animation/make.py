"""Side-by-side animation: the SAC baseline and the uncertainty-aware SAC policy in one scene.

What it shows: the two reference policies (``results/sac/baseline/policy.pt``, left, and
``results/sac/uncertainty/policy.pt`` in its default ``balanced`` mode, right), each driving all
20 robots of the ``sensor_malfunction`` scene (random starts and goals on an open 12 x 12 m
plane), reset with the same seed, so both start from the same starts and goals. Both LiDARs
suffer the same malfunction: ``SensorMalfunction`` keeps only the centre ``--effective-fov-deg``
of the 180-degree scan, and every beam outside it reads ``--fill-m`` metres. Actions are
deterministic (``squash(mean)``), as in ``uncertain-crowd evaluate``.

Each robot is a coloured disc with a heading tick, its goal a cross of its colour, its path a
thin line; a robot whose episode ended is a ring where it ended. Over each live robot, the scan
in its last observation (what the policy got): a light red wedge over the beams inside the
effective field of view (drawn to at most 1 m of their 4 m, cut shorter where a beam read less),
and a dark red contour through the blind beams at what they read (two arcs at ``--fill-m``: to
the policy, a wall that close on both sides). Each panel's title strip gives the time and the
running count of robots that arrived, collided and got stuck (the time limit); a panel whose
episode ended first holds its last frame (marked "ended"). Under both panels, a legend.

The env, the policies and the episode loop are the evaluation's own
(``trainers.evaluation.evaluate.make_eval_env``, ``trainers.common.policy_loading.make_policy``,
``trainers.evaluation.episodes.run_episode``), so the outcomes printed at the end are those
``uncertain-crowd evaluate --scenario sensor_malfunction --repeats 1 --seed S
--effective-fov-deg F --malfunction-fill-m M`` counts for each policy.

Deterministic: one torch thread, a seeded scene and deterministic actions, so the same options
give the same GIF bytes on the same kind of CPU.

Run from the repository root: ``.venv/bin/python results/animation/make.py`` (``--help``).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper
from PIL import Image, ImageDraw, ImageFont

from policies.base import observation_fields
from trainers.common.env_spec import EnvSpec
from trainers.common.policy_loading import check_policy_fits, make_policy
from trainers.evaluation.episodes import RobotOutcome, run_episode
from trainers.evaluation.evaluate import EvaluateArgs, make_eval_env
from uncertain_crowd.rendering import BACKGROUND, PARKED, PLAIN
from uncertain_crowd.rendering import PALETTE as ROBOT_COLORS

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
POLICIES = (("SAC baseline", ROOT / "results/sac/baseline/policy.pt"),
            ("uncertainty-aware SAC", ROOT / "results/sac/uncertainty/policy.pt"))
SCENARIO = "sensor_malfunction"
SEEN = (230, 80, 80, 60)  # RGBA of the wedge of beams inside the effective field of view
SEEN_DRAW_M = 1.0  # drawn up to this range (of the 4 m), so that 20 wedges leave the scene legible
BLIND = (170, 0, 0, 255)  # RGBA of the blind beams' contour
BLIND_PX = 2  # its width
TITLE_PX = 40  # height of each panel's title strip
FOOTER_PX = 34  # height of the legend under both panels
PALETTE_COLORS = 128  # colours of the GIF's one palette (fewer than 256: one is left free for
# the transparency of unchanged pixels)
OUTCOMES = (("success", "arrived"), ("collision", "collided"), ("stuck", "stuck"))


@dataclass
class Episode:
    """One policy's episode: its panel title, frames (after the reset, then after every step),
    the robots' outcomes and the control period."""

    title: str
    frames: list[np.ndarray]
    robots: list[RobotOutcome]
    dt: float

    def counts(self, step: int) -> dict[str, int]:
        """How many robots had each outcome by ``step``."""
        out = dict.fromkeys((name for name, _ in OUTCOMES), 0)
        for r in self.robots:
            if r.steps <= step:
                out[r.outcome] += 1
        return out


def unit_vectors(angles: np.ndarray) -> np.ndarray:
    """(B, 2) unit vectors of the world-frame ``angles`` (radians)."""
    return np.column_stack([np.cos(angles), np.sin(angles)])


def blind_runs(inside: np.ndarray) -> list[np.ndarray]:
    """The indices of each run of consecutive blind beams (``~inside``), in beam order."""
    blind = np.flatnonzero(~inside)
    if not len(blind):
        return []
    return [r for r in np.split(blind, np.flatnonzero(np.diff(blind) > 1) + 1) if len(r) > 1]


class ObservedRays(BaseParallelWrapper):
    """Renders ``size`` px frames of the wrapped env with, over each live robot, the scan it
    observed last (what the policy got from the wrapper stack): the beams inside the effective
    field of view (``inside``) as a light wedge to what they read, the blind beams as a dark
    contour at what they read. It changes no observation, reward or action."""

    def __init__(self, env: Any, inside: np.ndarray, size: int):
        super().__init__(env)
        self.inside = np.asarray(inside, dtype=bool)
        self.size = size
        self._obs: dict[str, Any] = {}

    def reset(self, seed: int | None = None, options: dict | None = None):
        self._obs, infos = self.env.reset(seed=seed, options=options)
        return self._obs, infos

    def step(self, actions: dict[str, Any]):
        out = self.env.step(actions)
        self._obs = out[0]
        return out

    def render(self) -> np.ndarray:
        frame = Image.fromarray(self.env.render())
        zoom = self.size / frame.width
        image = frame.resize((self.size, self.size), Image.Resampling.LANCZOS).convert("RGBA")
        base = self.unwrapped
        live = [a for a in base.agents if a in self._obs]
        if live:
            layer = Image.new("RGBA", image.size, (0, 0, 0, 0))
            self._draw_scans(ImageDraw.Draw(layer), live, zoom)
            image = Image.alpha_composite(image, layer)
        return np.asarray(image.convert("RGB"))

    def _draw_scans(self, draw: ImageDraw.ImageDraw, live: list[str], zoom: float) -> None:
        base = self.unwrapped
        scans = observation_fields(self._obs, live, self)["scan"]
        if base.normalize_obs:
            scans = scans * base.lidar.max_range
        state = base.world_state()
        to_px = base._renderer.px  # the env renderer's world -> pixel map (set by render())

        def px(p: np.ndarray) -> tuple[float, float]:
            x, y = to_px(p)
            return x * zoom, y * zoom

        seen = np.flatnonzero(self.inside)
        for name, scan in zip(live, scans):
            i = base.possible_agents.index(name)
            unit = unit_vectors(state.headings[i] + base.lidar.angles)
            end = scan[:, None] * unit + state.positions[i]
            near = np.minimum(scan, SEEN_DRAW_M)[:, None] * unit + state.positions[i]
            if len(seen):
                draw.polygon([px(state.positions[i])] + [px(p) for p in near[seen]], fill=SEEN)
            for sector in blind_runs(self.inside):  # what the blind beams read: a contour
                draw.line([px(p) for p in end[sector]], fill=BLIND, width=BLIND_PX)


def run(title: str, policy_file: Path, opts: argparse.Namespace) -> Episode:
    """One episode of ``policy_file`` in the evaluation's env under the malfunction, with frames."""
    options = {"render_mode": "rgb_array", "render_rays": False}
    args = EvaluateArgs(policy=str(policy_file), seed=opts.seed, device="cpu",
                        env=EnvSpec(SCENARIO, max_cycles=opts.max_steps, env_options=options),
                        effective_fov_deg=opts.effective_fov_deg, malfunction_fill_m=opts.fill_m)
    env = make_eval_env(args)
    policy, _ = make_policy(args.policy, args.mode, args.stochastic, args.device)
    check_policy_fits(policy, env, args.policy)
    env = ObservedRays(env, env.inside, opts.panel_px)
    result = run_episode(env, policy, opts.seed, record_frames=True)
    dt = env.unwrapped.dt
    env.close()
    return Episode(title, result.frames, result.robots, dt)


def font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """Pillow's bundled font at ``size`` px (the same on every machine with this Pillow)."""
    return ImageFont.load_default(size=size)


def panel(episode: Episode, t: int, size: int) -> Image.Image:
    """``episode`` at step ``t`` (its last frame once it has ended), ``size`` px wide, under a
    title strip with the time and the running outcome counts."""
    last = len(episode.frames) - 1
    step = min(t, last)
    scene = Image.fromarray(episode.frames[step])
    image = Image.new("RGB", (size, TITLE_PX + size), (255, 255, 255))
    image.paste(scene, (0, TITLE_PX))
    draw = ImageDraw.Draw(image)
    draw.text((6, 3), episode.title, fill=(0, 0, 0), font=font(16))
    counts = episode.counts(step)
    words = "  ".join(f"{label} {counts[name]}" for name, label in OUTCOMES)
    clock = f"t {step * episode.dt:4.1f} s" + (" (ended)" if t > last else "")
    draw.text((6, 22), f"{clock}   {words}", fill=(60, 60, 60), font=font(12))
    draw.rectangle([0, TITLE_PX, size - 1, TITLE_PX + size - 1], outline=(150, 150, 150))
    return image


def blend(rgba: tuple[int, int, int, int]) -> tuple[int, int, int]:
    """``rgba`` over the scene's background."""
    alpha = rgba[3] / 255
    return tuple(round(alpha * c + (1 - alpha) * b) for c, b in zip(rgba[:3], BACKGROUND))


def footer(width: int, opts: argparse.Namespace, dt: float, n_robots: int) -> Image.Image:
    """The legend under both panels: the scene, the malfunction, the playback speed and what
    the overlays mean."""
    image = Image.new("RGB", (width, FOOTER_PX), (255, 255, 255))
    draw = ImageDraw.Draw(image)
    speed = opts.every * dt * opts.fps
    scene = (f"{SCENARIO}, {n_robots} robots, seed {opts.seed}; LiDAR sees the centre "
             f"{opts.effective_fov_deg:g} of 180 deg, blind beams read {opts.fill_m:g} m; "
             f"{speed:g}x real time")
    draw.text((6, 2), scene, fill=(0, 0, 0), font=font(12))
    x, y = 6, 24  # y: the centre line of the second row
    draw.pieslice([(x - 14, y - 14), (x + 14, y + 14)], -40, 40, fill=blend(SEEN))
    x = legend_text(draw, x + 18, y, f"seen (drawn to {SEEN_DRAW_M:g} m)")
    draw.arc([(x - 12, y - 8), (x + 4, y + 8)], 120, 240, fill=BLIND[:3], width=BLIND_PX)
    x = legend_text(draw, x + 10, y, "blind beams, at what they read")
    draw.ellipse([(x, y - 4), (x + 8, y + 4)], outline=ROBOT_COLORS[0], width=2)
    legend_text(draw, x + 12, y, "a robot that ended")
    return image


def legend_text(draw: ImageDraw.ImageDraw, x: float, y: float, text: str) -> float:
    """``text`` from ``x``, centred on ``y``; returns where the next legend entry starts."""
    draw.text((x, y), text, fill=(60, 60, 60), font=font(12), anchor="lm")
    return x + draw.textlength(text, font=font(12)) + 22


def frame_steps(episodes: Sequence[Episode], every: int) -> list[int]:
    """The steps drawn: every ``every``-th one up to the longer episode's end, and that end."""
    last = max(len(e.frames) for e in episodes) - 1
    steps = list(range(0, last + 1, every))
    return steps if steps[-1] == last else [*steps, last]


def compose(episodes: Sequence[Episode], opts: argparse.Namespace) -> list[Image.Image]:
    """The GIF's frames: the panels side by side over the legend, one per drawn step."""
    size = opts.panel_px
    bottom = footer(size * len(episodes), opts, episodes[0].dt, len(episodes[0].robots))
    frames = []
    for t in frame_steps(episodes, opts.every):
        image = Image.new("RGB", (size * len(episodes), TITLE_PX + size + FOOTER_PX))
        for k, episode in enumerate(episodes):
            image.paste(panel(episode, t, size), (k * size, 0))
        image.paste(bottom, (0, TITLE_PX + size))
        frames.append(image)
    return frames


def write_gif(frames: Sequence[Image.Image], out: Path, fps: float) -> None:
    """``frames`` as a looping GIF at ``fps``, every frame in one palette of the first and last
    frames' colours (no dithering), so the encoder stores only what changed between frames."""
    first, last = frames[0], frames[-1]
    sample = Image.new("RGB", (first.width, 2 * first.height))
    sample.paste(first, (0, 0))
    sample.paste(last, (0, first.height))
    fixed = [*ROBOT_COLORS, BACKGROUND, PLAIN, PARKED, BLIND[:3], (0, 0, 0), (60, 60, 60),
             (255, 255, 255)]
    rest = sample.quantize(PALETTE_COLORS - len(fixed), method=Image.Quantize.MEDIANCUT,
                           dither=Image.Dither.NONE).getpalette()
    palette = Image.new("P", (1, 1))
    palette.putpalette([c for rgb in fixed for c in rgb] + rest[:3 * (PALETTE_COLORS - len(fixed))])
    indexed = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    out.parent.mkdir(parents=True, exist_ok=True)
    # optimize: each frame after the first stores only its changed pixels (the rest transparent)
    indexed[0].save(out, save_all=True, append_images=indexed[1:], duration=round(1000 / fps),
                    loop=0, optimize=True)


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description="Animate the SAC baseline and the uncertainty-aware SAC policy side by side "
                    f"in one seeded {SCENARIO} scene (20 robots) under the same LiDAR "
                    "malfunction; prints both policies' outcome counts.")
    parser.add_argument("--seed", type=int, default=0,
                        help="scene seed of both episodes (starts and goals) (default: 0)")
    parser.add_argument("--effective-fov-deg", type=float, default=90.0,
                        help="effective LiDAR field of view in (0, 180] degrees: the centre "
                             "beams kept by SensorMalfunction (default: 90)")
    parser.add_argument("--fill-m", type=float, default=0.4,
                        help="what every beam outside the effective field of view reads, in "
                             "metres (default: 0.4; the paper's 0.1 m freezes both policies)")
    parser.add_argument("--out", type=Path, default=HERE / "side_by_side.gif",
                        help="the GIF to write (default: results/animation/side_by_side.gif)")
    parser.add_argument("--every", type=int, default=2,
                        help="frame stride: draw every k-th control step (0.1 s each), and the "
                             "last (default: 2; at 10 fps the GIF then plays at twice real time)")
    parser.add_argument("--fps", type=float, default=10.0,
                        help="frames per second of the GIF (default: 10)")
    parser.add_argument("--panel-px", type=int, default=360,
                        help="width of each policy's panel in pixels (default: 360)")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="time limit of each episode in control steps (default: the "
                             "scene's, 500 = 50 s); a smaller one for quick tests")
    opts = parser.parse_args(argv)
    for name in ("every", "panel_px", "max_steps"):
        value = getattr(opts, name)
        if value is not None and value < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {value}")
    return opts


def main(argv: Sequence[str] | None = None) -> Path:
    """Run both policies, write the GIF, print the outcome counts; returns the GIF's path."""
    import torch

    opts = parse_args(argv)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # one thread: the same actions, to the bit, on each run
    try:
        episodes = [run(title, path, opts) for title, path in POLICIES]
    finally:
        torch.set_num_threads(threads)
    frames = compose(episodes, opts)
    write_gif(frames, opts.out, opts.fps)
    print(f"{opts.out}: {len(frames)} frames, {opts.out.stat().st_size / 1e6:.2f} MB")
    for e in episodes:
        ended = max(r.steps for r in e.robots)
        counts = ", ".join(f"{name} {n}" for name, n in e.counts(ended).items())
        print(f"{e.title}: {counts} (of {len(e.robots)}; last robot ended at "
              f"{ended * e.dt:.1f} s)")
    return opts.out


if __name__ == "__main__":
    main()
