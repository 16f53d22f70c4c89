"""``benchmarks/library_table.py``: every library's command carries the protocol's flags and
each flag is one its example declares; ours trains, stops at a snapshot, is evaluated, resumes
and writes a curve in the examples' format; the table reads every finished curve."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from script_loading import load_script

ROOT = Path(__file__).resolve().parents[1]
lt = load_script(ROOT / "benchmarks" / "library_table.py")


@pytest.mark.parametrize("lib", sorted(lt.EXAMPLE_RUNS))
def test_an_example_run_gets_the_protocol_and_flags_its_example_declares(lib, tmp_path):
    args = lt.Args(out=tmp_path, minutes=30.0, snapshot_every_min=10.0, episodes=50)
    command = lt.example_command(args, lib, seed=1)
    script = Path(command[1])
    assert script.is_file() and script.parent == ROOT / "examples"
    pairs = dict(zip(command[2::2], command[3::2]))
    assert pairs["--seed"] == "1" and pairs["--minutes"] == "30.0"
    assert pairs["--snapshot-every-min"] == "10.0"
    assert pairs["--snapshot-episodes"] == pairs["--eval-episodes"] == "50"
    assert pairs["--curve"] == str(tmp_path / f"{lib}-seed1.json")
    fields = set(re.findall(r"^    (\w+): ", script.read_text(), flags=re.M))  # Args' fields
    for flag in pairs:
        assert flag[2:].replace("-", "_") in fields, (lib, flag)


def test_bad_input_names_the_valid_choices(tmp_path):
    with pytest.raises(SystemExit, match="unknown libraries.*valid: ours_sac"):
        lt.main(lt.Args(out=tmp_path, libraries=("sb4",)))
    with pytest.raises(SystemExit, match="--jobs must be in"):
        lt.main(lt.Args(out=tmp_path, jobs=99))


def test_ours_trains_in_snapshots_and_the_table_reads_every_curve(tmp_path):
    # episodes of 20 steps of 2 robots, far shorter than a snapshot's 1.8 s
    args = lt.Args(out=tmp_path, libraries=("ours_sac", "cleanrl_sac"), seeds=(0,),
                   minutes=0.06, snapshot_every_min=0.03, episodes=1,
                   extra={"ours_sac": "--n-robots 2 --max-cycles 20"})
    # a finished curve of another library is kept as it is (a rerun continues the table)
    other = {"args": {}, "snapshots": [{"minutes": 0.03, "env_steps": 100, "success": 0.5},
                                       {"minutes": 0.06, "env_steps": 450, "success": 0.75,
                                        "final": True}]}
    (tmp_path / "cleanrl_sac-seed0.json").write_text(json.dumps(other))
    lt.main(args)
    snaps = json.loads((tmp_path / "ours_sac-seed0.json").read_text())["snapshots"]
    assert len(snaps) == 2 and snaps[-1].get("final") and not snaps[0].get("final")
    assert 0 < snaps[0]["minutes"] <= snaps[1]["minutes"]
    assert snaps[0]["gradient_steps"] <= snaps[1]["gradient_steps"]
    for k, snap in enumerate(snaps, 1):  # each snapshot is an evaluation of 20 robots
        s = json.loads((tmp_path / "ours_sac-seed0" / f"eval_{k}" / "summary.json").read_text())
        assert s["seed_range"] == {"first": 10_000, "last": 10_000}
        assert snap["success"] == s["rates"]["success"]["rate"]
    # resumed, not restarted: the second invocation continued the first one's metrics
    rows = (tmp_path / "ours_sac-seed0" / "metrics.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == list(range(len(rows)))
    text = (tmp_path / "table.md").read_text()
    assert "| cleanrl_sac | 50.0 % (50.0) | 75.0 % (75.0) | 1: 0.06 | env steps 7,500 |" in text
    assert "| ours_sac | " in text and (tmp_path / "curves.png").is_file()
