"""The engine's compilation: the on-disk cache lives in the user's cache folder (not the
source tree), is reused by the next process, and NUMBA_DISABLE_JIT=1 runs the same kernels
as plain Python with the same results."""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

# a tiny run of both phases on both presets, checked against the golden model; prints the
# cache folder and the time of the first call of each kernel
SCRIPT = r"""
import json, sys, time
import numpy as np
import engine
import numba
import emulator
from machine import MachineConfig, random_chromosomes
out = {"cache_dir": engine.cache_dir(), "numba_cache_dir": numba.config.CACHE_DIR,
       "disable_jit": bool(numba.config.DISABLE_JIT)}
for preset in sys.argv[1:]:
    cfg = MachineConfig((3, 3, 2), preset, input_cells=[(0, 0, 0), (1, 1, 0)],
                        channels=[[(1, 1, 1), (2, 1, 0)]])
    segs = random_chromosomes(cfg, 2, 5, seed_probability=0.5, growth_bit_probability=0.4)
    t = time.perf_counter()
    res = engine.grow(cfg, segs)
    t_grow = time.perf_counter() - t
    want = emulator.grow(cfg, segs)
    assert res.phenotype == want.phenotype and (res.ticks == want.ticks).all()
    e = engine.SignalState(cfg, res.phenotype, segs)
    g = emulator.SignalState(cfg, res.phenotype, segs)
    t = time.perf_counter()
    got = e.burst(np.array([[1, 0], [2, 1]]), 4)
    t_sig = time.perf_counter() - t
    assert (got == g.burst(np.array([[1, 0], [2, 1]]), 4)).all()
    e, g = e.select([1, 1, 0]), g.select([1, 1, 0])
    assert (e.burst(np.ones((3, 2), int), 3) == g.burst(np.ones((3, 2), int), 3)).all()
    assert e.phenotype() == g.phenotype()
    out[preset] = {"grow_s": t_grow, "signal_s": t_sig}
print(json.dumps(out))
"""


def _run(env_changes, *presets):
    env = dict(os.environ)
    for k, v in env_changes.items():
        if v is None:
            env.pop(k, None)
        else:
            env[k] = v
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    p = subprocess.run([sys.executable, "-c", SCRIPT, *presets], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def _cache_files(folder):
    return sorted(os.path.relpath(os.path.join(r, f), folder)
                  for r, _, fs in os.walk(folder) for f in fs if f.endswith((".nbi", ".nbc")))


def test_disable_jit_runs_the_same_code_as_python(tmp_path):
    out = _run({"NUMBA_DISABLE_JIT": "1", "NUMBA_CACHE_DIR": str(tmp_path / "c")},
               "cho-song", "codi-1bit")
    assert out["disable_jit"]
    assert _cache_files(tmp_path) == []


def test_cache_goes_to_the_user_cache_folder_and_is_reused(tmp_path):
    """Cold cache (first run: compiles cho-song's kernels), then a second process."""
    env = {"NUMBA_CACHE_DIR": None, "XDG_CACHE_HOME": str(tmp_path / "xdg"), "NUMBA_DISABLE_JIT": None}
    before_src = _cache_files(ROOT)
    first = _run(env, "cho-song")
    folder = str(tmp_path / "xdg" / "cbm-toolkit" / "numba")
    assert first["cache_dir"] == folder and first["numba_cache_dir"] == folder
    files = _cache_files(folder)
    assert any(f.endswith(".nbi") for f in files) and any(f.endswith(".nbc") for f in files)
    assert _cache_files(ROOT) == before_src             # nothing written in the source tree
    second = _run(env, "cho-song")
    assert _cache_files(folder) == files                # loaded, not compiled again
    compile_s = first["cho-song"]["grow_s"] + first["cho-song"]["signal_s"]
    print(f"cho-song first-run JIT compile {compile_s:.2f} s, from cache "
          f"{second['cho-song']['grow_s'] + second['cho-song']['signal_s']:.2f} s")


def test_numba_cache_dir_is_honoured(tmp_path):
    out = _run({"NUMBA_CACHE_DIR": str(tmp_path / "mine"), "NUMBA_DISABLE_JIT": "1"}, "cho-song")
    assert out["cache_dir"] == str(tmp_path / "mine")


@pytest.mark.slow
def test_cold_compile_time_both_presets(tmp_path):
    """First-run JIT time with an empty cache: cho-song (the default experiment) within
    about 10 s; codi-1bit shares the signaling kernel and adds its growth kernel."""
    out = _run({"NUMBA_CACHE_DIR": str(tmp_path / "c"), "NUMBA_DISABLE_JIT": None},
               "cho-song", "codi-1bit")
    cho = out["cho-song"]["grow_s"] + out["cho-song"]["signal_s"]
    codi = out["codi-1bit"]["grow_s"] + out["codi-1bit"]["signal_s"]
    print(f"first-run JIT compile: cho-song {cho:.2f} s, codi-1bit (after cho-song) {codi:.2f} s")
    assert cho < 15
