"""The README's commands do what its text says: every ``uncertain-crowd`` command in its shell
blocks parses (the command exists, every flag and value is valid), the quick ones run as
written from a fresh folder, its Python blocks run, and every set-up command names an extra
that exists."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```(\w*)\n(.*?)```", README, re.S)
#: commands that take seconds: run as written (the rest are parsed only)
QUICK = ("rollout", "scenarios")


def _shell_commands() -> list[list[str]]:
    """Every command of the shell blocks as its words: continuations joined, comments dropped,
    commands chained with ``&&`` apart."""
    commands = []
    for lang, body in BLOCKS:
        if lang not in ("bash", "sh", "console"):
            continue
        for line in body.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            while "&&" in words:
                cut = words.index("&&")
                commands.append(words[:cut])
                words = words[cut + 1:]
            if words:
                commands.append(words)
    return commands


def _cli_commands() -> list[list[str]]:
    """The arguments of every ``uncertain-crowd`` command."""
    return [words[1:] for words in _shell_commands() if Path(words[0]).name == "uncertain-crowd"]


COMMANDS = _cli_commands()


def test_the_readme_has_the_commands_this_test_reads() -> None:
    names = {c[0] for c in COMMANDS if c}
    assert {"train", "evaluate", "rollout", "study", "collect"} <= names
    assert any(lang == "python" for lang, _ in BLOCKS)


@pytest.mark.parametrize("argv", COMMANDS, ids=[" ".join(c)[:60] for c in COMMANDS])
def test_every_readme_command_parses(argv: list[str]) -> None:
    import tyro

    from trainers.cli import COMMANDS as TABLE

    assert argv and argv[0] in TABLE, f"unknown command in the README: {argv}"
    options, _ = TABLE[argv[0]]
    tyro.cli(options, args=argv[1:])  # a bad flag or value exits with the parser's message


@pytest.mark.parametrize("argv", [c for c in COMMANDS if c[0] in QUICK],
                         ids=lambda c: " ".join(c)[:60])
def test_the_quick_readme_commands_run_as_written(argv: list[str], tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "trainers.cli", *argv], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    if argv[0] == "rollout":  # "GIF + outcome table"
        assert list(tmp_path.glob("runs/*/episode_0.gif")) and "| success |" in done.stdout


def test_the_python_blocks_run(tmp_path: Path) -> None:
    """The env blocks, in order, as one script (the later ones use the first one's env)."""
    code = "\n".join(body for lang, body in BLOCKS if lang == "python")
    script = tmp_path / "readme.py"
    script.write_text(code)
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr[-2000:]


def test_every_set_up_command_names_an_extra() -> None:
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    setups = [w for w in _shell_commands() if w[:2] == ["bash", "scripts/setup.sh"]]
    assert setups, "the README gives a set-up-only command"
    for words in setups:
        assert words[2:] == [] or (len(words) == 3 and words[2] in extras), words
    named = set(re.findall(r"`(\w+)` \(", README.split("`setup.sh` takes any extra")[1][:800]))
    assert named == set(extras), "the README's list of extras is pyproject's"
