"""bench/benchlib.py, the helper every bench script shares, and the layout of bench/: every
script uses the helper, and none is named like a package it would shadow."""

import ast
import importlib.util
import json
import os
import subprocess
import sys
import tomllib

import pytest

from repo_paths import REPO

_spec = importlib.util.spec_from_file_location("bench_benchlib", REPO / "bench" / "benchlib.py")
benchlib = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(benchlib)

BENCH = REPO / "bench"
#: every script: bench/<group>/<name>.py
SCRIPTS = sorted(p for p in BENCH.glob("*/*.py") if p.name != "__init__.py")


def _packages():
    """The top-level packages pyproject.toml installs (``machine``, ``emulator``, ...)."""
    with open(REPO / "pyproject.toml", "rb") as f:
        include = tomllib.load(f)["tool"]["setuptools"]["packages"]["find"]["include"]
    return {p.rstrip("*").rstrip(".") for p in include}


def test_root_is_the_repository_and_first_on_the_path():
    assert os.path.samefile(benchlib.ROOT, REPO)
    assert benchlib.ROOT in sys.path


def test_timed_returns_the_seconds_and_the_result():
    dt, result = benchlib.timed(lambda a, b=0: a + b, 2, b=3)
    assert result == 5 and 0 <= dt < 1


def test_median_timed_calls_repeats_times_and_keeps_the_last_result():
    calls = []
    med, last = benchlib.median_timed(lambda: calls.append(len(calls)) or len(calls), 5)
    assert len(calls) == 5 and last == 5 and med >= 0


def test_median_time_groups_short_calls():
    calls = []
    per_call = benchlib.median_time(lambda: calls.append(1), 3, min_sample_s=0.002)
    # one warm-up call sizes the samples; then 3 samples of the same number of calls each
    assert (len(calls) - 1) % 3 == 0 and len(calls) > 4
    assert 0 < per_call < 0.002
    calls.clear()
    benchlib.median_time(lambda: calls.append(1), 4)
    assert len(calls) == 4                      # without min_sample_s: no warm-up, one call a sample


def test_machine_info_is_json():
    info = benchlib.machine_info()
    assert {"cpu", "cpus", "cpus_usable", "load_1min", "python", "numpy", "numba"} <= set(info)
    assert info["cpus"] >= 1 and info["python"].count(".") == 2
    json.dumps(info)


def test_print_result_prints_one_json_line_last(capsys):
    result = {"figure": 1.5}
    print("a line before")
    benchlib.print_result(result)
    last = capsys.readouterr().out.splitlines()[-1]
    out = json.loads(last)
    assert out["figure"] == 1.5 and out["machine"]["cpus"] >= 1
    assert result == {"figure": 1.5}            # the caller's dict is left as it was
    benchlib.print_result({"machine": "given"})
    assert json.loads(capsys.readouterr().out)["machine"] == "given"


def test_run_python_runs_the_checkout_in_a_fresh_process(tmp_path):
    out = benchlib.run_python("import sys, machine; print(sys.argv[1], machine.__file__)", "x",
                              numba_cache_dir=str(tmp_path))
    arg, path = out.split()
    assert arg == "x" and os.path.samefile(os.path.dirname(os.path.dirname(path)), REPO)
    with pytest.raises(RuntimeError, match="ZeroDivisionError"):
        benchlib.run_python("1 / 0")


def test_the_groups_and_their_scripts():
    assert {p.parent.name for p in SCRIPTS} == {"speed", "studies", "verify"}
    assert len(SCRIPTS) >= 7


def test_no_bench_file_shadows_a_package():
    """Run as a file, a script's folder is first on sys.path: a script there named like a
    package (bench/emulator.py, once) is what ``import emulator`` would find."""
    packages = _packages()
    assert {"machine", "emulator", "engine", "hdl", "host"} <= packages
    names = {p.stem for p in BENCH.rglob("*.py")} | {p.name for p in BENCH.rglob("*") if p.is_dir()}
    assert not names & packages


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_script_uses_benchlib(script):
    """The repository path, the last JSON line (and the timing) come from benchlib: no
    script keeps a copy of its own."""
    tree = ast.parse(script.read_text())
    imports = [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == "bench"]
    assert any(a.name == "benchlib" for n in imports for a in n.names)
    calls = [n.func for n in ast.walk(tree) if isinstance(n, ast.Call)]
    attrs = {(f.value.id, f.attr) for f in calls if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name)}
    assert ("benchlib", "print_result") in attrs and ("benchlib", "parser") in attrs
    assert ("json", "dumps") not in attrs
    assert not any(isinstance(n, ast.FunctionDef) and n.name in ("_median_time", "median_time")
                   for n in ast.walk(tree))


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_script_runs_as_a_file_from_anywhere(script, tmp_path):
    """``python bench/<group>/<script>.py --help`` from another folder: its imports resolve
    (to this checkout) and its options parse."""
    p = subprocess.run([sys.executable, str(script), "--help"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("usage: ")
