"""``results/animation/make.py``: the side-by-side GIF of the two reference policies, on a tiny
budget (4 control steps, every second one drawn)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image
from script_loading import load_script

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "results" / "animation" / "make.py"
make = load_script(SCRIPT, "animation_make")

TINY = ["--max-steps", "4", "--every", "2"]


def test_gif_is_two_panels_wide_has_every_drawn_step_and_repeats_to_the_byte(tmp_path, capsys):
    first, second = tmp_path / "a.gif", tmp_path / "b.gif"
    assert make.main([*TINY, "--out", str(first)]) == first
    printed = capsys.readouterr().out
    make.main([*TINY, "--out", str(second)])
    assert first.is_file() and first.stat().st_size > 0
    panel = make.parse_args([]).panel_px
    with Image.open(first) as gif:
        assert gif.size == (2 * panel, make.TITLE_PX + panel + make.FOOTER_PX)
        assert gif.n_frames == 3  # steps 0, 2 and 4 (the last)
    assert first.read_bytes() == second.read_bytes()
    # the time limit of 4 steps ends every robot's episode: stuck, all 20 of each policy
    assert "SAC baseline: success 0, collision 0, stuck 20" in printed
    assert "uncertainty-aware SAC: success 0, collision 0, stuck 20" in printed


def test_the_shorter_episode_holds_its_last_frame_and_its_counts():
    robots = [make.RobotOutcome("robot_0", "success", 2, 0.2, 20.0),
              make.RobotOutcome("robot_1", "collision", 3, 0.3, -20.0)]
    frames = [np.full((8, 8, 3), k, dtype=np.uint8) for k in range(4)]  # steps 0-3
    short = make.Episode("short", frames, robots, 0.1)
    long = make.Episode("long", frames + frames[:3], [], 0.1)  # steps 0-6
    assert make.frame_steps([short, long], 2) == [0, 2, 4, 6]
    assert make.frame_steps([short, long], 4) == [0, 4, 6]
    assert short.counts(1) == {"success": 0, "collision": 0, "stuck": 0}
    assert short.counts(3) == {"success": 1, "collision": 1, "stuck": 0}
    held = np.asarray(make.panel(short, 6, 8))[make.TITLE_PX:]
    assert (held[1:-1, 1:-1] == 3).all()  # the frame of step 3, its last (inside the border)
