"""A script of the repository (``benchmarks/``, ``examples/``, ``results/``) imported as a module
by the tests, which have no package to import it from."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]


def load_script(path: Path, name: str | None = None) -> ModuleType:
    """``path`` imported as the module ``name`` (default: the file's stem), registered in
    ``sys.modules`` (dataclasses and pickling look a module up by its name); on an error during
    the import it is not left registered."""
    name = name or path.stem
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None, path
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module
