"""The benchmarks stand on their own: no imports from the tests, and ``make bench`` runs where
the tests run (a missing simulator skips, as the AVR tests do)."""

from __future__ import annotations

import ast
import ctypes.util
import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

from rigs import avr_sim

BENCH = Path(__file__).resolve().parent.parent / "bench"


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"_bench_{name}", BENCH / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _imported(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module is not None:
            names.add(node.module)
    return names


def test_no_benchmark_imports_the_tests() -> None:
    scripts = sorted(BENCH.glob("*.py"))
    assert scripts
    for path in scripts:
        bad = {n for n in _imported(path) if n == "tests" or n.startswith("tests.")}
        assert not bad, f"{path.name} imports {sorted(bad)}"


def test_bench_avr_skips_without_simavr_headers(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bench = _load("bench_avr")
    monkeypatch.setattr(avr_sim, "SIMAVR_INCLUDE", tmp_path)
    assert bench.main([]) == 0
    out = capsys.readouterr().out
    assert "skipped" in out and "sim_avr.h" in out and "libsimavr-dev" in out


def test_bench_avr_skips_without_simavr_library(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    bench = _load("bench_avr")
    real = ctypes.util.find_library
    monkeypatch.setattr(
        ctypes.util, "find_library", lambda name: None if name == "simavr" else real(name)
    )
    assert bench.main([]) == 0
    out = capsys.readouterr().out
    assert "skipped" in out and "libsimavr" in out and "libsimavr-dev" in out
