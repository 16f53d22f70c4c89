"""scripts/setup.sh takes every extra of pyproject.toml and names them when given another."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_setup_takes_every_extra_and_refuses_others():
    extras = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
                 ["optional-dependencies"])
    listed = re.search(r'^EXTRAS="([^"]+)"', (ROOT / "scripts/setup.sh").read_text(), re.M)
    assert listed and set(listed.group(1).split()) == extras
    done = subprocess.run(["bash", str(ROOT / "scripts/setup.sh"), "bogus"],
                          capture_output=True, text=True, timeout=30)
    assert done.returncode == 2
    assert "unknown extra 'bogus'; valid extras:" in done.stderr
    assert all(e in done.stderr for e in extras)
