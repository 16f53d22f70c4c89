"""``results/study/training_curves.py`` on hand-made runs: the windows' means, the change per
seed, the episode where alpha turns negative and where the learning rate drops, as written by
hand below; a folder that is not one is named."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]
SCRIPT = ROOT / "results/study/training_curves.py"
EPISODES = range(9, 100, 10)


def make_run(folder: Path, name: str, success: list[float], alpha: list[float]) -> None:
    run = folder / name
    run.mkdir(parents=True)
    (run / "eval.csv").write_text("episode,success_rate\n" + "".join(
        f"{e},{s}\n" for e, s in zip(EPISODES, success)))
    # training episodes alternate between two members: "open" (all arrive) and "door" (the
    # odd episodes: all collide before episode 50, all time out from it on)
    (run / "metrics.csv").write_text(
        "episode,alpha,learning_rate,member,success_rate,collision_rate,stuck_rate\n" + "".join(
            f"{e},{a},{1e-3 if e < 50 else 1e-4},"
            + ("open,1,0,0" if e % 2 == 0 else "door,0,1,0" if e < 50 else "door,0,0,1")
            + "\n" for e, a in zip(range(100), alpha)))


def curves(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *argv], cwd=ROOT, capture_output=True,
                          text=True, env={"PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"})


def test_the_table_of_hand_made_runs(tmp_path: Path) -> None:
    # seed 0 falls from 0.8 (episodes 39-59) to 0.5 (79-99); seed 1 rises from 0.4 to 0.7
    make_run(tmp_path, "aware-seed0", [0, 0, 0, .8, .8, .8, 0, .5, .5, .5],
             [0.1 - 0.004 * e for e in range(100)])  # below 0 from episode 26
    make_run(tmp_path, "aware-seed1", [0, 0, 0, .4, .4, .4, 0, .7, .7, .7],
             [0.1 - 0.004 * e for e in range(100)])
    make_run(tmp_path, "base-seed3", [1.0] * 10, [0.05] * 100)
    (tmp_path / "base-seed4").mkdir()  # no eval.csv: left out
    out = curves(str(tmp_path), "--out", str(tmp_path / "curves"))
    assert out.returncode == 0, out.stderr
    blocks = [b.splitlines() for b in out.stdout.split("\n\n")]
    (table,) = [b for b in blocks if b[0].startswith("| variant | seeds |")]
    rows = {r.split(" | ")[0][2:]: r.split(" | ") for r in table[2:]}
    assert rows["aware"][1:7] == ["2", "26", "50", "60.0 %", "60.0 %",
                                  "+0.0 points; 1 of 2"]
    assert rows["aware"][7] == "0: 80 -> 50, 1: 40 -> 70 |"
    assert rows["base"][1:7] == ["1", "never", "50", "100.0 %", "100.0 %",
                                 "+0.0 points; 0 of 1"]
    members = out.stdout.splitlines()[-4:]  # the member table: header, rule, one row each
    assert members[0] == "| variant | door | open |"
    assert members[2] == "| aware | 0 / 0 / 100 (50) | 100 / 0 / 0 (50) |"
    assert (tmp_path / "curves.png").stat().st_size > 0
    assert (tmp_path / "curves.md").read_text().splitlines() == out.stdout.splitlines()


def test_a_missing_folder_is_named(tmp_path: Path) -> None:
    out = curves(str(tmp_path / "nowhere"), "--out", str(tmp_path / "c"))
    assert out.returncode != 0 and "not a folder: " in out.stderr and "nowhere" in out.stderr
