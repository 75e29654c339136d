"""The layers of the tree and what each may import: one table, checked on every module.

Every import counts, at module level or inside a function (a lazy import is still a
dependency).  A package may import itself, the layers its row names, the standard library
and third-party packages (``hdl`` only Amaranth and pure standard-library modules);
``host``'s subpackages are layers of their own.  No layer may import a private name of
another (``engine._kernels``, ``host.toolchain.synth._describe``), and no two modules may
import each other, directly or round a longer loop.
"""

import ast
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: layer -> the first-party layers it may import (besides itself), bottom to top
LAYERS = {
    "host": set(),                     # the package of host/'s layers: nothing of its own
    "machine": set(),
    "emulator": {"machine"},
    "engine": {"machine"},
    "hdl": {"machine"},
    "host.device": {"machine", "emulator", "engine", "hdl"},
    "host.toolchain": {"machine", "hdl", "host.device"},
    "host.robot": {"machine", "engine"},
    "host.plots": {"machine", "host.robot"},
    "host.evolution": {"machine", "host.robot", "host.device", "host.plots"},
    "host.commands": {"machine", "emulator", "engine", "hdl", "host.device", "host.toolchain",
                      "host.robot", "host.plots", "host.evolution"},
}
FIRST_PARTY = {"machine", "emulator", "engine", "hdl", "host"}
#: what gateware code may take from the standard library (pure computation: no I/O, no processes)
HDL_STDLIB = {"re", "dataclasses", "typing", "enum", "functools", "itertools", "math", "types",
              "contextlib"}


def module_name(path):
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def layer_of(module):
    """The layer a first-party module belongs to (``host.x.y`` -> ``host.x``)."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "host" and len(parts) > 1 else parts[0]


def imports(path):
    """``(module imported, names taken, line)`` for every import in ``path``, relative
    imports resolved against the module's package."""
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    nodes = [n for n in ast.walk(ast.parse(path.read_text(), str(path)))
             if isinstance(n, (ast.Import, ast.ImportFrom))]
    for node in sorted(nodes, key=lambda n: (n.lineno, n.col_offset)):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, (), node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            yield target, tuple(a.name for a in node.names), node.lineno


def source_files():
    files = []
    for top in sorted(FIRST_PARTY):
        files += sorted((ROOT / top).rglob("*.py"))
    return files


def violations(path):
    me = module_name(path)
    mine = layer_of(me)
    allowed = LAYERS[mine]
    bad = []
    for target, names, line in imports(path):
        top = target.split(".")[0]
        where = f"{path.relative_to(ROOT)}:{line}"
        if top not in FIRST_PARTY:
            if mine == "hdl" and top != "amaranth" and top not in HDL_STDLIB:
                bad.append(f"{where}: hdl imports {target}")
            continue
        # a bare "import host" or "from host import device" names the layer in the names
        targets = [target] if target.count(".") or top != "host" else \
            [f"host.{n}" for n in names]
        for t in targets:
            theirs = layer_of(t)
            if theirs != mine and theirs not in allowed:
                bad.append(f"{where}: {mine} imports {t} ({theirs} is not below {mine})")
            # private modules of the importer's own package are its own business; a private
            # module of another package, or a private name of any other module, is not
            own = t.rpartition(".")[0] == me.rpartition(".")[0] or t.startswith(me + ".")
            private = ([p for p in t.split(".")[1:] if p.startswith("_")] if not own else []) + \
                [n for n in names if n.startswith("_") and f"{t}.{n}" != me]
            if private:
                bad.append(f"{where}: {mine} imports the private {t} {private}")
    return bad


@pytest.mark.parametrize("path", source_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_module_imports_only_the_layers_below(path):
    assert layer_of(module_name(path)) in LAYERS, f"{path} is in no layer of LAYERS"
    bad = violations(path)
    assert not bad, "\n".join(bad)


def _graph():
    """Module -> the first-party modules it imports (a ``from pkg import mod`` names a
    module when ``pkg/mod.py`` exists)."""
    known = {module_name(p): p for p in source_files()}
    graph = {}
    for name, path in known.items():
        edges = set()
        for target, names, _ in imports(path):
            if target.split(".")[0] not in FIRST_PARTY:
                continue
            subs = [f"{target}.{n}" for n in names if f"{target}.{n}" in known]
            edges.update(subs or ([target] if target in known else []))
        edges.discard(name)
        graph[name] = edges
    return graph


def cycles(graph):
    """The strongly connected groups of more than one module (Tarjan)."""
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                out.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_two_modules_import_each_other():
    # a package's __init__ that re-exports its modules is not a loop with them
    graph = _graph()
    for name in graph:
        if (ROOT / name.replace(".", "/") / "__init__.py").exists():
            graph[name] = {t for t in graph[name] if not t.startswith(name + ".")}
    assert cycles(graph) == []


def test_the_checks_see_a_violation(tmp_path, monkeypatch):
    """A planted import of each kind is found: an upward import, a private one, a lazy one,
    a loop."""
    pkg = tmp_path / "engine"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from emulator.growth import grow\n"
                              "def f():\n    from host.device import open_device\n"
                              "from machine._x import y\nfrom . import b\n")
    (pkg / "b.py").write_text("from .a import f\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    monkeypatch.setattr(sys.modules[__name__], "FIRST_PARTY", {"engine", "emulator", "host", "machine"})
    bad = violations(pkg / "a.py")
    assert [b.split(": ", 1)[1] for b in bad] == [
        "engine imports emulator.growth (emulator is not below engine)",
        "engine imports host.device (host.device is not below engine)",
        "engine imports the private machine._x ['_x']",
    ]
    (pkg / "c.py").write_text("from ._private import fine\nfrom .b import _helper\n")
    assert [b.split(": ", 1)[1] for b in violations(pkg / "c.py")] == [
        "engine imports the private engine.b ['_helper']"]
    assert cycles(_graph()) == [["engine.a", "engine.b"]]
