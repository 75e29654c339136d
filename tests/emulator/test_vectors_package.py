"""The golden vectors are package data of ``emulator`` (``emulator/sim_vectors/``): found
through the package wherever it is installed, named in pyproject.toml's package-data, in
the wheel, and replayed by ``cbm vectors --replay emulator`` from a plain (non-editable)
installation outside the source tree."""

import glob
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import tomllib
import zipfile

import pytest

import emulator
from emulator import vectors
from emulator.vectors import load_vectors, packaged_vectors
from machine.errors import FileFormatError
from repo_paths import REPO, VECTORS

#: what a build of the project needs from the source tree
SOURCES = ("pyproject.toml", "README.md", "machine", "emulator", "engine", "hdl", "host")


def _tree(folder):
    return sorted(os.path.relpath(os.path.join(r, f), folder)
                  for r, _, files in os.walk(folder) for f in files)


def test_the_vectors_are_found_through_the_package(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    folder = packaged_vectors()
    package = os.path.dirname(os.path.abspath(emulator.__file__))
    assert os.path.samefile(folder, os.path.join(package, "sim_vectors"))
    assert [c.name for c in load_vectors(folder)] == [c.name for c in load_vectors(VECTORS)]


def test_an_installation_without_them_is_told_to_give_a_folder(monkeypatch):
    monkeypatch.setattr(vectors, "PACKAGED_FOLDER", "no_such_folder")
    with pytest.raises(FileFormatError, match=r"golden vectors are not installed .*--out DIR"):
        packaged_vectors()


def test_package_data_names_every_vector_file():
    """pyproject.toml's package-data patterns for ``emulator`` match every file of the
    committed set (what setuptools copies into the wheel), and only those."""
    with open(REPO / "pyproject.toml", "rb") as f:
        patterns = tomllib.load(f)["tool"]["setuptools"]["package-data"]["emulator"]
    package = REPO / "emulator"
    matched = {os.path.relpath(p, package) for pat in patterns for p in glob.glob(str(package / pat))}
    committed = {os.path.join("sim_vectors", f) for f in _tree(VECTORS)}
    assert matched == committed


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """A wheel of the project, built offline where setuptools is at hand, from a copy of
    the sources (the build's own folders stay out of the source tree)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    for name in SOURCES:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            src.mkdir(exist_ok=True)
            shutil.copy2(path, src / name)
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(src)]
    offline = _has_setuptools()
    if offline:
        cmd[4:4] = ["--no-build-isolation", "--no-index"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    built, = (tmp / "dist").glob("cam_brain_toolkit-*.whl")
    return built


def _has_setuptools():
    """Whether this interpreter can build the wheel offline: setuptools >= 64 (pyproject's
    build requirement) with ``bdist_wheel``, its own from 70.1, before in the ``wheel``
    package (the test extra installs it); else pip builds in an isolated environment,
    fetching setuptools."""
    import importlib.util
    try:
        import setuptools
    except ImportError:
        return False
    version = tuple(int(v) for v in setuptools.__version__.split(".")[:2] if v.isdigit())
    return version >= (70, 1) or (version >= (64,) and importlib.util.find_spec("wheel") is not None)


@pytest.mark.slow
def test_the_wheel_holds_every_vector_file(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    want = {f"emulator/sim_vectors/{f}".replace(os.sep, "/") for f in _tree(VECTORS)}
    assert want <= names
    assert not any(n.startswith(("sim_vectors/", "bench/", "tests/")) for n in names)


@pytest.mark.slow
def test_cbm_vectors_replay_from_a_plain_installation(wheel, tmp_path):
    """``pip install`` of the wheel (not editable) into a fresh venv, its dependencies seen
    from this interpreter's site-packages, then ``cbm vectors --replay emulator`` in a
    folder outside the source tree: every case found in the installed package and ok."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    child_site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                capture_output=True, text=True, check=True).stdout.strip()
    # the dependencies from here (this interpreter's site folders, not the source tree: a
    # folder named in a .pth is put on the path, its own .pth files, an editable install's
    # among them, are not read)
    parents = [*site.getsitepackages(), sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
    if site.ENABLE_USER_SITE and os.path.isdir(site.getusersitepackages()):
        parents.append(site.getusersitepackages())
    with open(os.path.join(child_site, "cbm_test_dependencies.pth"), "w") as f:
        f.write("".join(p + "\n" for p in dict.fromkeys(parents) if os.path.isdir(p)))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    p = subprocess.run([str(py), "-m", "pip", "install", "--no-deps", "--no-index", "-q", str(wheel)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = subprocess.run([str(py), "-c", "import emulator.vectors as v; print(v.packaged_vectors())"],
                           cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert where.returncode == 0, where.stderr
    folder = where.stdout.strip()
    assert os.path.commonpath([folder, child_site]) == child_site, folder     # the installed copy
    assert _tree(folder) == _tree(VECTORS)
    run = subprocess.run([str(venv / "bin" / "cbm"), "vectors", "--replay", "emulator"], cwd=work,
                         env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    lines = run.stdout.splitlines()
    assert len(lines) == len(load_vectors(VECTORS)) and all(ln.endswith(": ok") for ln in lines)
