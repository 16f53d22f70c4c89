"""The shape of the code (ARCHITECTURE.md, "Layers: one direction only"): the import graph
between the project's files has no circle, no file imports a layer above its own
(uncertain_crowd <- policies <- trainers <- benchmarks), nothing imports the command-line table,
no file is over 500 lines and no function over 60 outside the numba kernel.

Every import counts, those inside functions and under ``TYPE_CHECKING`` too: a lazy import that
closes a circle is still a circle for a reader, and one that goes up the layers still makes the
lower layer need the upper one.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("uncertain_crowd", "policies", "trainers", "benchmarks")  # each may import the left
MAX_FILE_LINES = 500
MAX_FUNCTION_LINES = 60
# functions allowed over the limit, with the reason
LONG_FUNCTIONS = {
    "uncertain_crowd/core/lidar.py::cast_rays": "the numba ray-casting kernel, one loop nest",
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _files() -> list[Path]:
    return sorted(p for layer in LAYERS for p in (ROOT / layer).rglob("*.py"))


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The project modules ``path`` imports (anywhere in the file), as module names."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            # `from pkg import mod` imports the module pkg.mod when there is one
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                       for a in node.names]
        else:
            continue
        for target in targets:
            while target and target not in modules:  # `import a.b.c` of a module a.b
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def import_graph() -> dict[str, set[str]]:
    """Module name -> the project modules it imports."""
    files = _files()
    modules = {_module_name(p) for p in files}
    return {_module_name(p): _imports(p, modules) for p in files}


def _layer(module: str) -> int:
    return LAYERS.index(module.split(".")[0])


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One circle of imports (its modules in order, the first repeated at the end), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)) is not None:
                return cycle
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (cycle := visit(start)) is not None:
            return cycle
    return None


def test_the_cycle_finder_finds_a_circle_and_accepts_a_tree():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"a"}}) == ["a", "a"]


def test_the_graph_sees_lazy_and_type_checking_imports():
    graph = import_graph()
    # trainers.sac.trainer imports trainers.evaluation.sensitivity inside a method,
    # trainers.evaluation.behaviours imports trainers.evaluation.evaluate under TYPE_CHECKING
    assert "trainers.evaluation.sensitivity" in graph["trainers.sac.trainer"]
    assert "trainers.evaluation.evaluate" in graph["trainers.evaluation.behaviours"]
    assert "uncertain_crowd" in graph["trainers.common.env_spec"]


def test_no_circle_between_the_project_files():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_no_import_goes_up_the_layers():
    up = sorted(f"{a} imports {b}" for a, deps in import_graph().items() for b in deps
                if _layer(b) > _layer(a))
    assert up == [], "\n".join(up)


def test_nothing_imports_the_command_line_table():
    users = sorted(a for a, deps in import_graph().items() if "trainers.cli" in deps)
    assert users == [], f"{users} import trainers.cli; it only maps commands to programs"


#: what the simulator core may import of the package it is in (ARCHITECTURE.md)
CORE_MAY_IMPORT = ("uncertain_crowd.core", "uncertain_crowd.validation")


def test_the_core_imports_only_the_core_and_the_argument_checks():
    """The core is free of the env, the wrappers, the scenarios and of PettingZoo/Gymnasium."""
    graph = import_graph()
    core = [m for m in graph if m.startswith("uncertain_crowd.core")]
    assert "uncertain_crowd.core.robots" in core and "uncertain_crowd.core.world" in core
    wrong = sorted(f"{m} imports {d}" for m in core for d in graph[m]
                   if not d.startswith(CORE_MAY_IMPORT))
    assert wrong == [], "\n".join(wrong)
    foreign = sorted(p.name for p in (ROOT / "uncertain_crowd" / "core").glob("*.py")
                     if any(f"import {lib}" in p.read_text() or f"from {lib}" in p.read_text()
                            for lib in ("pettingzoo", "gymnasium")))
    assert foreign == [], f"{foreign} import PettingZoo or Gymnasium"


#: trainers/ by job (ARCHITECTURE.md): folder -> the folders of trainers/ it may import
TRAINER_FOLDERS = {
    "common": set(),
    "backends": {"common"},
    "predictor": {"common"},
    "evaluation": {"common", "backends"},
    "sac": {"common", "evaluation"},
    "study": {"common", "backends", "evaluation", "sac"},
    "reproduce": {"common", "evaluation", "predictor", "sac"},
}


def _folder(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "trainers" and len(parts) > 1 and parts[1] != "cli" else None


def test_trainers_is_in_folders_by_job_that_import_one_way():
    graph = import_graph()
    folders = {_folder(m) for m in graph} - {None}
    assert folders == set(TRAINER_FOLDERS), f"trainers/ holds {sorted(folders)}: modules outside "\
        "a job's folder, or a folder the layering does not name"
    wrong = sorted(f"{a} imports {b}" for a, deps in graph.items() for b in deps
                   if (fa := _folder(a)) and (fb := _folder(b)) and fa != fb
                   and fb not in TRAINER_FOLDERS[fa])
    assert wrong == [], "\n".join(wrong)
    # no module name repeats its folder's (trainers/study/study_report.py)
    stutter = sorted(m for m in graph if (f := _folder(m)) and m.count(".") > 1
                     and m.split(".")[-1].startswith(f))
    assert stutter == [], stutter


def test_no_file_over_500_lines():
    long = sorted(f"{p.relative_to(ROOT)}: {n}" for p in _files()
                  if (n := len(p.read_text().splitlines())) > MAX_FILE_LINES)
    assert long == [], "\n".join(long)


def long_functions() -> dict[str, int]:
    """``path::name`` -> lines, for every function of the repository's .py files over the limit."""
    out = {}
    skip = {".venv", "build", ".git", "runs", "results"}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT)
        if skip & set(rel.parts):
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    out[f"{rel.as_posix()}::{node.name}"] = n
    return out


def test_no_function_over_60_lines():
    over = {k: n for k, n in long_functions().items()
            if k not in LONG_FUNCTIONS}
    assert over == {}, "functions over 60 lines:\n" + "\n".join(
        f"{k}: {n}" for k, n in sorted(over.items()))
