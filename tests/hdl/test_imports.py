"""hdl/ is gateware and the wire format it owns: it imports Amaranth, itself and the shared
machine description (``machine``), and nothing else (no golden model, no host, no tools)."""

import ast
import pathlib

import pytest

HDL = pathlib.Path(__file__).resolve().parents[2] / "hdl"
#: the standard library modules gateware code may use (pure computation, no I/O or processes)
PURE_STDLIB = {"re", "dataclasses", "typing", "enum", "functools", "itertools", "math"}


def imported_modules(path):
    """Top-level names of every module ``path`` imports (absolute; relative ones as '.')."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name.split(".")[0], node.lineno
        elif isinstance(node, ast.ImportFrom):
            yield ("." if node.level else node.module.split(".")[0]), node.lineno


def allowed(top):
    return top in {".", "amaranth", "hdl", "machine"} or top in PURE_STDLIB


@pytest.mark.parametrize("path", sorted(HDL.glob("*.py")), ids=lambda p: p.name)
def test_hdl_imports_only_amaranth_itself_and_the_machine_description(path):
    bad = [f"{path.name}:{line}: {top}" for top, line in imported_modules(path) if not allowed(top)]
    assert not bad, "hdl imports outside Amaranth, hdl and machine: " + ", ".join(bad)


def test_the_check_sees_a_forbidden_import(tmp_path):
    f = tmp_path / "x.py"
    f.write_text("import os\nfrom emulator.growth import grow\nfrom . import cell\nfrom machine import Design\n")
    assert [t for t, _ in imported_modules(f) if not allowed(t)] == ["os", "emulator"]
