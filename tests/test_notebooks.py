"""Every notebook in notebooks/ runs top to bottom on a small budget (UC_NOTEBOOK_SEEDS=2)."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks() -> None:
    assert any(p.name.startswith("01_") for p in NOTEBOOKS)


def execute(path: Path) -> nbformat.NotebookNode:
    """Run the notebook top to bottom in its folder; fails on any cell's error."""
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors, errors
    return nb


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("UC_NOTEBOOK_SEEDS", "2")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    execute(path)


def test_the_training_notebook_reads_a_run_trained_with_scenario_options(tmp_path, monkeypatch):
    """Notebook 03 on a tiny run trained on multi_scenario's hazards set: its evaluation passes
    only the env-level options on (a scenario option such as training_set is not the
    evaluation scenario's)."""
    import json

    from trainers.sac.config import resolve_config
    from trainers.sac.trainer import train

    cfg = resolve_config("quick", policy="baseline", scenario="multi_scenario", n_robots=2,
                         max_cycles=10, episodes=2,
                         env_options={"training_set": "hazards", "n_beams": 24},
                         batch_size=8, learning_starts=10, random_transitions=10,
                         conv_channels=4, fc_sizes=(8, 8), eval_every=1, eval_episodes=1,
                         torch_threads=1)
    run = train(cfg, tmp_path / "tiny", progress=False).run_dir
    monkeypatch.setenv("UC_SAC_RUNS", json.dumps({"tiny": str(run)}))
    monkeypatch.setenv("UC_NOTEBOOK_SEEDS", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    path = next(p for p in NOTEBOOKS if p.name.startswith("03_"))
    nb = execute(path)
    printed = "".join(o.get("text", "") for o in nb.cells[-1].get("outputs", []))
    assert "tiny" in printed and "sensor_malfunction, 20 robots" in printed


def test_the_evaluation_notebook_reads_a_study_with_probes(monkeypatch):
    """Notebook 04 on the v4 study (its default is the ten-seed study, which has no probes):
    the probes' sensitivity table is recomputed and checked against the report."""
    monkeypatch.setenv("UC_STUDY", "../results/study/v4")
    monkeypatch.setenv("UC_NOTEBOOK_SEEDS", "2")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = execute(next(p for p in NOTEBOOKS if p.name.startswith("04_")))
    probe_cell = next(c for c in nb.cells if c.cell_type == "code"
                      and "probes = {}" in "".join(c.source))
    printed = "".join(o.get("text", "") for o in probe_cell.get("outputs", []))
    assert "holds no probes" not in printed
    assert any(o.get("output_type") == "display_data" for o in probe_cell.get("outputs", []))
