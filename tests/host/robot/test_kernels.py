"""The compiled robot kernels (host.robot.kernels) against the numpy/pymunk reference
(host.robot.reference).

Tolerance: none.  The kernels do the reference's float operations in the same order, so
poses, sensor values, fitness and crash decisions are compared with ``==`` (bit for bit);
pymunk's own segment queries (the ``"pymunk"`` caster) agree with both to 1e-7 mm in the
hit distances and exactly in the sensor values.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings, strategies as st

from host.robot import kernels
from host.robot.episode import EpisodeParams, evaluate
from host.robot.fitness import ClockwiseProgress
from host.robot.interface import BrainInterface, InterfaceParams
from host.robot.khepera import RobotBatch, RobotParams
from host.robot.reference import (CompiledRayCaster, IRSensors, NumpyRayCaster, PymunkRayCaster,
                                  RAY_FILTER, ReferenceKernels, build_space)
from host.robot.world import World, default_world, load_world
from machine import random_chromosomes
from host.device import DeviceBackend

#: the compiled engine, the CoDi back end of these evaluations
ENGINE = DeviceBackend("engine")

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
WORLDS = {name: load_world(name) for name in ("square", "octagon")}
IFACE = BrainInterface()


def _poses(world, n, rng, near_fraction=0.7):
    """Free poses, most of them close to a wall or a corner (where crashes happen)."""
    out = []
    while len(out) < n:
        x, y = rng.uniform(0, world.size[0]), rng.uniform(0, world.size[1])
        if not world.is_free(x, y):
            continue
        if rng.random() < near_fraction and world.clearance(x, y) > 45:
            continue
        out.append((x, y, rng.uniform(-math.pi, math.pi)))
    return np.array(out)


def _run(world, seeds, poses, sums, params):
    """Drive a batch with channel sums through ``move_by_sums`` (both paths' whole sample);
    returns per robot the list of (values, drives, x, y, theta, crashed, total) and the
    sample at which it crashed (None if it did not)."""
    rb = RobotBatch(world, seeds, params, poses=poses)
    prog = ClockwiseProgress(world.centre, rb.x, rb.y)
    log = [[] for _ in seeds]
    crash = [None] * len(seeds)
    for k, s in enumerate(sums):
        values, drives, scaled = rb.sense_drives(IFACE)
        motors, done = rb.move_by_sums(s, IFACE, prog)
        assert (motors == 5 * np.sign(s)).all()
        assert (done == (rb.crashed | prog.lap)).all()
        for i in range(len(seeds)):
            if rb.crashed[i] and crash[i] is None:
                crash[i] = k
            log[i].append((values[i].tolist(), drives[i].tolist(), scaled[i].tolist(),
                           float(rb.x[i]), float(rb.y[i]), float(rb.theta[i]),
                           bool(rb.crashed[i]), float(prog.total[i])))
    return log, crash


def test_wrap_angle_is_numpy_remainder_bit_for_bit():
    rng = np.random.default_rng(0)
    a = np.concatenate([rng.uniform(-10, 10, 5000), rng.normal(0, 1e3, 500),
                        np.array([0.0, -0.0, math.pi, -math.pi, 2 * math.pi, -2 * math.pi,
                                  3 * math.pi, -3 * math.pi, 1e-300, -1e-300, 1e17, -1e17]),
                        np.nextafter(math.pi, [0.0, 10.0]), np.nextafter(-math.pi, [-10.0, 0.0])])
    ref = np.remainder(a + math.pi, 2.0 * math.pi) - math.pi
    got = np.array([kernels.wrap_angle(v) for v in a.tolist()])
    assert (got == ref).all()
    py = getattr(kernels.wrap_angle, "py_func", kernels.wrap_angle)
    assert (np.array([py(v) for v in a.tolist()]) == ref).all()


@pytest.mark.parametrize("name", sorted(WORLDS))
def test_the_three_casters_agree(name):
    world = WORLDS[name]
    poses = _poses(world, 300, np.random.default_rng(3))
    x, y, th = (np.ascontiguousarray(v) for v in poses.T)
    c, s = np.cos(th), np.sin(th)
    comp = IRSensors(CompiledRayCaster(world.segments))
    fast = IRSensors(NumpyRayCaster(world.segments))
    ref = IRSensors(PymunkRayCaster(build_space(world), RAY_FILTER))
    dc, dn, dr = (ir.ray_depths(x, y, c, s) for ir in (comp, fast, ref))
    assert np.isfinite(dc).sum() > 1000                    # the comparison is not vacuous
    assert ((dc == dn) | (np.isinf(dc) & np.isinf(dn))).all()      # bit for bit
    assert (np.isinf(dc) == np.isinf(dr)).all()
    fin = np.isfinite(dc)
    np.testing.assert_allclose(dc[fin], dr[fin], rtol=0, atol=1e-7)
    assert (comp.read(x, y, c, s) == fast.read(x, y, c, s)).all()
    assert (comp.read(x, y, c, s) == ref.read(x, y, c, s)).all()


@pytest.mark.parametrize("noise", [True, False])
def test_sense_is_the_reference_sense_with_the_same_noise(noise):
    world = default_world()
    poses = _poses(world, 200, np.random.default_rng(8))
    p = dict(sensor_noise=noise, motor_noise=noise)
    a = RobotBatch(world, range(200), RobotParams(caster="compiled", **p), poses=poses)
    b = RobotBatch(world, range(200), RobotParams(caster="numpy", **p), poses=poses)
    va, da, sa = a.sense_drives(IFACE)
    vb = b.sense()
    db, sb = IFACE.drives(vb)
    assert (va == vb).all() and (va == a.sense()).all()
    assert (da == db).all() and (sa == sb).all()
    assert va.dtype == vb.dtype and da.dtype == db.dtype and da.shape == db.shape
    assert (va > 0).mean() > 0.2 and (da == 0).any()     # not vacuous


@pytest.mark.parametrize("caster", ["numpy", "pymunk"])
def test_random_commands_give_the_reference_trajectories(caster):
    """Many robots, arbitrary (also fractional) commands through ``move``, noise on: the
    compiled batch and pymunk's crash test decide the same crashes at the same step, with
    the same poses bit for bit."""
    world = WORLDS["octagon"]
    rng = np.random.default_rng(21)
    n, steps = (40, 200) if caster == "numpy" else (12, 80)
    poses = _poses(world, n, rng)
    cmds = rng.choice([-5.0, 0.0, 5.0, 5.0, 5.0], (steps, 2, n))
    frac = rng.random(cmds.shape) < 0.2
    cmds[frac] = rng.uniform(-5, 5, int(frac.sum()))
    logs = {}
    for c in ("compiled", caster):
        rb = RobotBatch(world, range(100, 100 + n), RobotParams(caster=c), poses=poses)
        entries = []
        for left, right in cmds:
            v = rb.sense()
            new = rb.move(left, right)
            entries.append((v.tolist(), new.tolist(), rb.x.tolist(), rb.y.tolist(),
                            rb.theta.tolist(), rb.crashed.tolist()))
        logs[c] = entries
    assert logs["compiled"] == logs[caster]
    crashed = np.array(logs["compiled"][-1][-1])
    assert 0.2 < crashed.mean() < 0.95                 # crashes and survivors both compared


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 32 - 1), world=st.sampled_from(sorted(WORLDS)),
       n=st.integers(1, 3), noise=st.tuples(st.booleans(), st.booleans()),
       sums=st.lists(st.tuples(st.sampled_from([1, 1, 1, 0, -1]), st.sampled_from([1, 1, 1, 0, -1])),
                     min_size=30, max_size=120))
def test_hypothesis_trajectories_equal_pymunk(seed, world, n, noise, sums):
    world = WORLDS[world]
    rng = np.random.default_rng(seed)
    poses = _poses(world, n, rng, near_fraction=0.9)
    seeds = [int(s) for s in rng.integers(0, 2 ** 63, n)]
    # each robot its own command sequence (a rotation of the drawn one)
    s = np.array(sums, np.int64)
    seq = np.stack([np.roll(s, 7 * i, axis=0) for i in range(n)], 1)         # (T, n, 2)
    p = dict(sensor_noise=noise[0], motor_noise=noise[1])
    comp, crash_c = _run(world, seeds, poses, seq, RobotParams(caster="compiled", **p))
    ref, crash_r = _run(world, seeds, poses, seq, RobotParams(caster="numpy", **p))
    event(f"{sum(c is not None for c in crash_c)} of {n} crashed")
    assert crash_c == crash_r                          # the same crash decisions, same sample
    assert comp == ref                                 # poses, sensors, drives, fitness: bits


def _grazing_world():
    return World.from_dict({
        "format": "cbm-world", "version": 1, "name": "graze", "units": "mm",
        "size": [1000, 1000], "centre": [500, 500],
        "start": {"x": 200, "y": 200, "heading_deg": 0},
        "boundary": [[0, 0], [1000, 0], [1000, 1000], [0, 1000], [0, 0]],
        "obstacles": [{"segment": [[600, 300], [600, 700]]},
                      {"polygon": [[300, 600], [400, 650], [330, 720], [300, 600]]}]})


def test_touching_within_a_few_ulps_is_decided_as_pymunk_does():
    """Robots placed at distance radius -+ a few ulps from a wall, a segment end and an
    oblique edge, standing still: the first step's crash test is pymunk's, to the bit."""
    world = _grazing_world()
    r = 27.5
    poses = []
    for base_x, base_y, ux, uy in ((600.0, 500.0, -1.0, 0.0),          # the wall's face
                                   (600.0, 700.0, 0.0, 1.0),            # beyond its end
                                   (600.0, 700.0, -0.6, 0.8),           # round its end
                                   (400.0, 650.0, 1.0, 0.0)):           # a polygon corner
        for k in range(-4, 5):
            d = r
            for _ in range(abs(k)):
                d = np.nextafter(d, math.inf if k > 0 else 0.0)
            for scale in (1.0, 1 + 1e-12, 1 - 1e-12):
                dd = d * scale
                poses.append((base_x + ux * dd, base_y + uy * dd, 0.3))
    poses = np.array(poses)
    seeds = range(len(poses))
    out = {}
    for c in ("compiled", "numpy"):
        rb = RobotBatch(world, seeds, RobotParams(caster=c, sensor_noise=False, motor_noise=False),
                        poses=poses)
        out[c] = rb.move(np.zeros(len(poses)), np.zeros(len(poses))).tolist()
    assert out["compiled"] == out["numpy"]
    assert any(out["compiled"]) and not all(out["compiled"])


@pytest.fixture(scope="module")
def population():
    return random_chromosomes(IFACE.config, 8, np.random.default_rng(7))


def test_evaluate_compiled_equals_the_reference_path(population):
    world = default_world()
    seeds = [31, 32, 33, 34, 35, 36, 37, 38]
    res = {}
    for c in ("compiled", "numpy"):
        p = EpisodeParams(robot=RobotParams(caster=c), max_samples=150)
        res[c] = evaluate(population, world, seeds, p, trace_robot=2, backend=ENGINE)
    a, b = res["compiled"], res["numpy"]
    for name in ("fitness", "lap", "crashed", "samples", "final_pose", "growth_ticks", "neurons"):
        assert (getattr(a, name) == getattr(b, name)).all(), name
    assert a.trace.to_dict() == b.trace.to_dict()
    moved = np.hypot(*(a.final_pose[:, :2] - world.start[:2]).T) > 10
    assert moved.any()


def test_run_folder_parameters_stay_readable():
    old = EpisodeParams().to_dict()
    old["robot"]["caster"] = "numpy"                   # what earlier run folders recorded
    assert EpisodeParams.from_dict(json.loads(json.dumps(old))).robot.caster == "numpy"
    assert EpisodeParams.from_dict(EpisodeParams().to_dict()) == EpisodeParams()
    d = EpisodeParams().to_dict()
    assert d["robot"]["caster"] == "compiled"
    assert InterfaceParams.from_dict(d["interface"]) == InterfaceParams()


_PY_RUN = """
import json, numpy as np
from host.robot.khepera import RobotBatch, RobotParams
from host.robot.interface import BrainInterface
from host.robot.fitness import ClockwiseProgress
from host.robot.world import load_world
w, iface = load_world("octagon"), BrainInterface()
rng = np.random.default_rng(4)
poses = [(150 + 20 * i, 500 + 30 * i, 0.4 * i) for i in range(4)]
rb = RobotBatch(w, [9, 8, 7, 6], RobotParams(), poses=poses)
prog = ClockwiseProgress(w.centre, rb.x, rb.y)
out = []
for k in range(40):
    v, d, s = rb.sense_drives(iface)
    m, done = rb.move_by_sums(rng.integers(-1, 2, (4, 2)), iface, prog)
    out.append([v.tolist(), d.sum(1).tolist(), rb.x.tolist(), rb.y.tolist(), rb.theta.tolist(),
                rb.crashed.tolist(), prog.total.tolist()])
print(json.dumps(out))
"""


def test_disabled_jit_runs_the_same_code_to_the_same_bits():
    runs = {}
    for flag in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=flag)
        r = subprocess.run([sys.executable, "-c", _PY_RUN], cwd=ROOT, env=env, capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        runs[flag] = json.loads(r.stdout)
    assert runs["0"] == runs["1"]
    assert any(runs["0"][-1][5])                       # a robot crashed on the way


def test_the_numba_cache_lives_in_the_user_cache_folder(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    r = subprocess.run([sys.executable, "-c", "import host.robot.kernels, numba; print(numba.config.CACHE_DIR)"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(tmp_path / "cbm-toolkit" / "numba")
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")        # an explicit choice is kept
    r = subprocess.run([sys.executable, "-c", "import host.robot.kernels, numba; print(numba.config.CACHE_DIR)"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == str(tmp_path / "mine")


def test_the_robot_kernels_import_numba_only_through_engine_jit():
    """The cache set-up is written once (engine.jit); the robot's compiled modules use it."""
    import host.robot.fused as f
    import host.robot.kernels as k
    for mod in (k, f):
        src = open(mod.__file__).read()
        assert "import numba" not in src and "from engine.jit import njit" in src, mod.__name__


def test_the_batch_runs_on_the_compiled_kernels_or_the_reference():
    world = load_world("square")
    assert RobotBatch(world, [0]).compiled
    for c in ("numpy", "pymunk"):
        rb = RobotBatch(world, [0, 1], RobotParams(caster=c))
        assert not rb.compiled and isinstance(rb._kernels, ReferenceKernels)
        assert isinstance(rb._kernels.caster, NumpyRayCaster if c == "numpy" else PymunkRayCaster)


@pytest.mark.slow
@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 32 - 1), world=st.sampled_from(sorted(WORLDS)),
       n=st.integers(1, 6), noise=st.tuples(st.booleans(), st.booleans()),
       sums=st.lists(st.tuples(st.sampled_from([1, 1, 1, 0, -1]), st.sampled_from([1, 1, 1, 0, -1])),
                     min_size=30, max_size=400))
def test_many_more_hypothesis_trajectories_equal_pymunk(seed, world, n, noise, sums):
    test_hypothesis_trajectories_equal_pymunk.hypothesis.inner_test(seed, world, n, noise, sums)


@pytest.mark.slow
def test_a_long_evaluation_is_the_same_on_every_path():
    pop = random_chromosomes(IFACE.config, 20, np.random.default_rng(1))
    res = {c: evaluate(pop, "square", range(20), EpisodeParams(robot=RobotParams(caster=c),
                                                               max_samples=1500), backend=ENGINE)
           for c in ("compiled", "numpy", "pymunk")}
    for c in ("numpy", "pymunk"):
        for name in ("fitness", "lap", "crashed", "samples", "final_pose"):
            assert (getattr(res["compiled"], name) == getattr(res[c], name)).all(), (c, name)
