"""machine/ is the description under everything: it imports numpy and the standard library
only, never the golden model, the gateware or the host."""

import ast
import pathlib

import pytest

MACHINE = pathlib.Path(__file__).resolve().parents[2] / "machine"


@pytest.mark.parametrize("path", sorted(MACHINE.glob("*.py")), ids=lambda p: p.name)
def test_machine_imports_no_other_layer(path):
    bad = []
    for node in ast.walk(ast.parse(path.read_text())):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else []
        bad += [n for n in names if n.split(".")[0] in {"emulator", "hdl", "host", "engine", "amaranth"}]
    assert not bad, f"{path.name} imports {bad}"
