"""scripts/setup.sh takes every extra of pyproject.toml and names them when given another; the
extras hold what their comments promise (the light clients without torch, Ray or RLlib)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

ROOT = Path(__file__).resolve().parents[1]
EXTRAS: dict[str, list[str]] = tomllib.loads((ROOT / "pyproject.toml").read_text())[
    "project"]["optional-dependencies"]
SELF = re.compile(r"^uncertain-crowd\[([^\]]+)\]$")


def _name(requirement: str) -> str:
    """The distribution name of a requirement string, lower case (``ray[rllib]>=2`` -> ray)."""
    found = re.match(r"[A-Za-z0-9._-]+", requirement)
    assert found, requirement
    return found.group(0).lower().replace("_", "-")


def _closure(extra: str) -> set[str]:
    """The requirement strings of ``extra`` with the project's own extras it names expanded."""
    out: set[str] = set()
    for req in EXTRAS[extra]:
        inner = SELF.match(req)
        if inner:
            for e in inner.group(1).split(","):
                out |= _closure(e.strip())
        else:
            out.add(req)
    return out


def _valid_extras_named(stderr: str) -> list[str]:
    found = re.search(r"unknown extra '[^']*'; valid extras: (.+)$", stderr.strip(), re.M)
    assert found, stderr
    return found.group(1).split(", ")


def test_setup_takes_every_extra_and_refuses_others():
    done = subprocess.run(["bash", str(ROOT / "scripts/setup.sh"), "bogus"],
                          capture_output=True, text=True, timeout=30)
    assert done.returncode == 2
    assert "scripts/setup.sh: unknown extra 'bogus'; valid extras:" in done.stderr
    # the list is read from pyproject.toml: exactly its extras, in its order
    assert _valid_extras_named(done.stderr) == list(EXTRAS)


def test_part_of_an_extra_or_several_extras_at_once_are_refused():
    for bad in ("trai", "light interop", "test,light"):
        done = subprocess.run(["bash", str(ROOT / "scripts/setup.sh"), bad],
                              capture_output=True, text=True, timeout=30)
        assert done.returncode == 2, bad
        assert f"unknown extra '{bad}'" in done.stderr


def test_every_self_reference_names_an_existing_extra():
    for extra, reqs in EXTRAS.items():
        for req in reqs:
            inner = SELF.match(req)
            if inner:
                assert {e.strip() for e in inner.group(1).split(",")} <= set(EXTRAS), (extra, req)


def test_the_light_clients_need_no_torch_ray_or_rllib():
    light = _closure("light")
    names = {_name(r) for r in light}
    assert "supersuit" in names
    assert not names & {"torch", "ray", "torchrl", "tensordict", "stable-baselines3"}
    assert not any("rllib" in r for r in light)
    assert not any(_name(r) == "gymnasium" for r in light)  # the core's gymnasium stays


def test_interop_takes_supersuit_from_the_light_extra():
    assert any(SELF.match(r) and "light" in SELF.match(r).group(1).split(",")
               for r in EXTRAS["interop"])
    assert "supersuit" not in {_name(r) for r in EXTRAS["interop"]}
    assert "supersuit" in {_name(r) for r in _closure("interop")}


def test_the_notebooks_extra_brings_a_front_end():
    names = {_name(r) for r in _closure("notebooks")}
    assert {"jupyterlab", "nbconvert", "ipykernel", "nbclient"} <= names
