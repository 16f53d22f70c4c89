"""What a newcomer finds without reading the source: help() of the env functions shows the
argument table, each scenario's options and defaults are listed, in Python and on the command
line; the results index names every folder that holds a policy file, and the result pages link
only to files that exist."""

from __future__ import annotations

import os
import pydoc
import re
from pathlib import Path

import pytest

import uncertain_crowd


def test_help_of_the_env_functions_shows_the_argument_table():
    for fn in (uncertain_crowd.parallel_env, uncertain_crowd.env):
        text = pydoc.render_doc(fn, renderer=pydoc.plaintext)
        assert "robot_radius" in text and "ended_robots" in text and "n_beams" in text


def test_scenario_options_lists_every_option_with_its_default():
    options = uncertain_crowd.scenario_options("doorway")
    assert options["door_width"] == (0.5, 1.0) and options["n_robots"] == 10
    with pytest.raises(ValueError, match=r"unknown scenario 'doorwy'; valid scenarios: \[.*"
                                         r"'doorway'"):
        uncertain_crowd.scenario_options("doorwy")


def test_the_scenarios_command(capsys):
    from trainers.cli import main

    main(["scenarios"])
    listed = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in listed] == uncertain_crowd.list_scenarios()
    main(["scenarios", "--name", "pillar_room"])
    text = capsys.readouterr().out
    assert "pillar_room: options and defaults" in text and "pillar_spacing  (1.4, 2.0)" in text
    with pytest.raises(SystemExit) as stop:
        main(["scenarios", "--name", "nowhere"])
    assert stop.value.code == 2
    assert "error: unknown scenario 'nowhere'" in capsys.readouterr().err


def test_evaluate_says_which_file_and_actor_it_loaded(tmp_path, capsys):
    from pathlib import Path

    from trainers.cli import main

    policy = Path(__file__).parents[1] / "results/study/v3/baseline-seed0/best_policy.pt"
    main(["evaluate", "--policy", str(policy), "--scenario", "circle", "--n-robots", "2",
          "--max-cycles", "5", "--repeats", "1", "--no-progress", "--out", str(tmp_path / "e")])
    out = capsys.readouterr().out
    assert (f"Policy file: {policy} (baseline, the best in-training evaluation's: the actor "
            f"after episode ") in out


ROOT = Path(__file__).resolve().parents[1]
RESULT_PAGES = ["README.md", "results/README.md", "results/study/README.md",
                "results/study/HISTORY.md"]


@pytest.mark.parametrize("page", RESULT_PAGES)
def test_a_result_page_links_only_to_files_that_exist(page: str) -> None:
    path = ROOT / page
    for target in re.findall(r"\]\(([^)\s]+)\)", path.read_text()):
        file = target.partition("#")[0]
        if file and not target.startswith(("http://", "https://")):
            assert (path.parent / file).exists(), f"{page} links to {target}"


def test_the_results_index_names_the_folder_of_every_policy_file() -> None:
    """Every .pt under results/ lies in a folder that results/README.md names (a study's
    version folder, or a top-level folder), so a newcomer learns what each one is."""
    index = (ROOT / "results/README.md").read_text()
    files = sorted((ROOT / "results").rglob("*.pt"))
    assert files
    for file in files:
        parts = file.relative_to(ROOT / "results").parts
        folder = "/".join(parts[:2]) if parts[0] == "study" else parts[0]
        assert f"`{folder}/" in index, f"results/README.md does not name {folder}/ ({file.name})"


def test_the_repository_stands_alone() -> None:
    """No committed text points the reader to the team's notes outside the repository (the
    design, style and ecosystem notes, the folder beside the checkout) or to its tracker's issue
    numbers: what a reader needs is written into the README, ARCHITECTURE.md and the
    docstrings, and results say what was measured (an upstream issue is cited by its URL)."""
    root = Path(__file__).resolve().parents[1]
    outside = re.compile(r"\b(DESIGN|STYLE|ECO" r"SYSTEM)\.md\b|\.\./sha" r"red\b"
                         r"|\biss" r"ues? #?\d+|(?<![&\w/])#\d+\b")  # and no tracker numbers
    cited = []
    for folder, subfolders, files in os.walk(root):
        subfolders[:] = [d for d in subfolders if not d.startswith(".") and d != "node_modules"]
        for name in files:
            path = Path(folder, name)
            if path.suffix in {".py", ".md", ".ipynb", ".sh", ".toml", ".txt"}:
                text = path.read_text(errors="replace")
                cited += [f"{path.relative_to(root)}: {m[0]}" for m in outside.finditer(text)]
    assert not cited, cited
