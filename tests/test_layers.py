"""The stages form layers: every import of the package goes to a floor below its own.

The imports are read from the source (every ``import`` that runs: at the top of a module and
inside functions; those under ``if TYPE_CHECKING:`` only name types and are left out), so an
import made "on first use" counts like any other. A stage is a top-level module or package of
``amb_codegen``; :data:`FLOORS` lists them from the bottom up, and the README's architecture
section shows the same floors.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

import amb_codegen

#: The floors, bottom first; a stage imports only its own modules and stages of lower floors.
FLOORS: tuple[tuple[str, ...], ...] = (
    ("__init__", "interface", "errors", "jsondoc", "threads"),
    ("config", "fixed", "files", "events"),
    ("model", "law", "fe"),
    ("analysis", "design"),
    ("quantize",),
    ("admit", "host", "emit"),
    ("verify",),
    ("search",),
    ("pipeline",),
    ("remedies",),
    ("summary", "report"),
    ("cli",),
    ("__main__",),
)

ROOT = Path(amb_codegen.__file__).parent
README = ROOT.parent / "README.md"


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _stage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _type_only(tree: ast.AST) -> set[int]:
    """Ids of the nodes inside ``if TYPE_CHECKING:`` blocks."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out.update(id(x) for x in ast.walk(node))
    return out


def imports() -> dict[str, set[tuple[str, int]]]:
    """Every module of the package and the ``amb_codegen`` modules it imports (with lines)."""
    mods = {_module(p): p for p in ROOT.rglob("*.py")}
    out: dict[str, set[tuple[str, int]]] = defaultdict(set)
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = _type_only(tree)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            targets: list[str] = []
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, *([node.module] if node.module else [])])
                targets = [
                    f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names
                ]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for t in targets:
                if t.startswith("amb_codegen") and t != name:
                    out[name].add((t, node.lineno))
    return out


def _floor_of() -> dict[str, int]:
    return {s: k for k, floor in enumerate(FLOORS) for s in floor}


def test_every_stage_has_a_floor() -> None:
    stages = {_stage(_module(p)) for p in ROOT.rglob("*.py")}
    assert stages == set(_floor_of()), stages ^ set(_floor_of())


def test_every_import_goes_down() -> None:
    floor = _floor_of()
    up = [
        f"{m}:{line} imports {t}"
        for m, ts in imports().items()
        for t, line in sorted(ts)
        if _stage(t) != _stage(m) and floor[_stage(t)] >= floor[_stage(m)]
    ]
    assert not up, "\n".join(up)


def test_no_import_of_the_package_inside_a_function() -> None:
    """An import on first use that dodges a cycle is the cycle, postponed."""
    lazy = []
    for path in ROOT.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = _type_only(tree)
        for fn in ast.walk(tree):
            if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                for x in ast.walk(fn):
                    mod = x.module if isinstance(x, ast.ImportFrom) else None
                    if mod and mod.startswith("amb_codegen") and id(x) not in skip:
                        lazy.append(f"{_module(path)}:{x.lineno} imports {mod}")
    assert not lazy, "\n".join(lazy)


def test_the_package_inits_hand_names_on() -> None:
    """A package ``__init__`` holds imports, ``__all__`` and its docstring: no logic."""
    heavy = []
    for path in ROOT.rglob("__init__.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in tree.body:
            if isinstance(node, ast.FunctionDef | ast.ClassDef | ast.AsyncFunctionDef):
                heavy.append(f"{_module(path)}: {node.name}")
    assert not heavy, heavy


@pytest.mark.parametrize("floor", FLOORS, ids=lambda f: "+".join(f))
def test_the_readme_shows_the_floor(floor: tuple[str, ...]) -> None:
    text = README.read_text(encoding="utf-8")
    section = text.split("## Architecture", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| ")]
    assert any(all(f"`{s}`" in row for s in floor) for row in rows), floor
