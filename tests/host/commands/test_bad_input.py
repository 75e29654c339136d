"""Property-based bad input: every input format (chromosome JSON and .npz, world, evolution
configuration, checkpoint, statistics, vectors, brain) corrupted in many ways, and the command-line
options given impossible values.  For each, the command must answer with exit status 2 and
exactly one stderr line that names the file or the option, with no traceback, and leave
every file that was there before byte for byte as it was (and create none).

Each corruption is chosen to be invalid (not merely different), so exit status 2 is the
only right answer; the commands run in-process."""

import contextlib
import io
import json
import os
import shutil
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from machine import Chromosome
from host.commands.cli import main as cbm
from host.evolution.experiment import EvolutionConfig, run_evolution
from host.evolution.ga import GAParams
from host.robot.episode import EpisodeParams
from host.robot.interface import BrainInterface, InterfaceParams
from host.robot.world import load_world
from repo_paths import BRAINS, VECTORS
from snapshots import snapshot

#: examples per property (``CBM_BAD_INPUT_EXAMPLES=2000`` for a long hunt)
EXAMPLES = int(os.environ.get("CBM_BAD_INPUT_EXAMPLES", "25"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
VECTOR_CASE = "cho-song-4x4x4"


# --- the pristine inputs ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    root = tmp_path_factory.mktemp("pristine")
    cfg = BrainInterface().config
    segs = np.random.default_rng(5).integers(0, 128, cfg.n_cells).astype(np.uint16)
    Chromosome(segs, cfg.size, "cho-song").save(root / "chrom.json")
    Chromosome(segs, cfg.size, "cho-song").save(root / "chrom.npz")
    (root / "world.json").write_text(json.dumps(load_world("square").to_dict(), indent=1))
    config = EvolutionConfig(EpisodeParams(InterfaceParams(), max_samples=30), GAParams(population=4),
                             "square", 2, 7)
    run_evolution(root / "run", config, workers=1, progress=False, stop_after=1)
    shutil.copytree(os.path.join(VECTORS, VECTOR_CASE), root / "vec" / VECTOR_CASE)
    shutil.copytree(BRAINS, root / "brains")
    (root / "vec" / "index.json").write_text(json.dumps(
        {"format": "cbm-vectors", "version": 1, "cases": [VECTOR_CASE]}, indent=1) + "\n")
    # the pristine inputs are good: each command works on them
    assert _call(root, ["vectors", "--replay", "emulator", "--out", "vec"])[0] == 0
    return root


def _call(folder, argv):
    """``(status, stdout, stderr)`` of ``cbm ARGV`` run in ``folder``."""
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(folder)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = cbm(argv)
    finally:
        os.chdir(old)
    return rc, out.getvalue(), err.getvalue()


@contextlib.contextmanager
def _workspace(pristine):
    with tempfile.TemporaryDirectory(prefix="cbm-bad-") as d:
        shutil.copytree(pristine, d, dirs_exist_ok=True)
        yield d


def _refused(folder, argv, *names):
    """Run ``cbm ARGV``: status 2, one stderr line naming one of ``names``, nothing changed."""
    before = snapshot(folder)
    rc, out, err = _call(folder, argv)
    lines = err.strip().splitlines()
    assert rc == 2, (argv, rc, out[-300:], err[-600:])
    assert len(lines) == 1 and "Traceback" not in err, lines
    assert lines[0].startswith(f"cbm {argv[0]}: error: ") or lines[0].startswith("cbm: error: "), lines
    assert any(n in lines[0] for n in names), (names, lines[0])
    assert snapshot(folder) == before, "a file was created or changed"
    return lines[0]


# --- corruptions ----------------------------------------------------------------------------

def _json_text(obj):
    return json.dumps(obj, indent=1)


#: values of each JSON type, for "the wrong kind of value"
ANY_SCALAR = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                       st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=12))
ANY = st.one_of(ANY_SCALAR, st.lists(ANY_SCALAR, max_size=4),
                st.dictionaries(st.text(max_size=5), ANY_SCALAR, max_size=3))


def _not(value):
    """Anything but ``value`` (nor an equal-comparing bool or float)."""
    return ANY.filter(lambda v: not (v == value and type(v) is type(value)))


def byte_damage(valid: bytes, closing: bytes):
    """Damaged bytes that cannot parse: a cut before the last ``closing`` byte, junk in
    front, or bytes that are not UTF-8."""
    last = valid.rindex(closing)
    return st.one_of(
        st.integers(0, last).map(lambda k: valid[:k]),
        st.tuples(st.sampled_from([b"\xff", b"\x00", b"#", b"}", b"PK"]), st.binary(max_size=20))
          .map(lambda t: t[0] + t[1] + valid),
        st.integers(0, len(valid)).map(lambda k: valid[:k] + b"\xc3\x28" + valid[k:]),
        st.binary(min_size=1, max_size=64).filter(lambda b: not b.strip().startswith((b"{", b"[")) or True)
          .map(lambda b: b"\xfe" + b),
    )


def _set(doc, path, value):
    d = doc
    for k in path[:-1]:
        d = d[k]
    if value is _DELETE:
        del d[path[-1]]
    else:
        d[path[-1]] = value
    return doc


_DELETE = object()


def field_damage(doc, fields):
    """``doc`` (as JSON text) with one field of ``fields`` ({path: strategy}) made invalid."""
    items = sorted(fields.items())
    return st.sampled_from(items).flatmap(
        lambda item: item[1].map(lambda v: _json_text(_set(json.loads(json.dumps(doc)), item[0], v))))


POS = st.integers(1, 10**6)
NOT_INT = st.one_of(st.floats(allow_nan=False, allow_infinity=False).filter(lambda f: f != int(f)),
                    st.booleans(), st.text(max_size=6), st.none(), st.lists(st.integers(), max_size=2))
DELETE = st.just(_DELETE)

# chromosome --------------------------------------------------------------------------------

def chromosome_fields(doc):
    n = len(doc["segments"])
    return {
        ("format",): st.one_of(_not("cbm-chromosome"), DELETE),
        ("version",): st.one_of(_not(1), st.just(1.0), st.just(True), DELETE),
        ("size",): st.one_of(
            st.lists(st.one_of(st.integers(-9, 40), st.floats(0.5, 9.5), st.booleans()), max_size=5)
              .filter(lambda v: v != [8, 8, 8]),
            st.just([8.5, 8, 8]), st.just([True, 8, 8]), st.just("8x8x8"), ANY_SCALAR, DELETE),
        ("preset",): st.one_of(ANY.filter(lambda v: v != "cho-song"), DELETE),
        ("segment_bits",): st.one_of(st.integers().filter(lambda v: v != 7), NOT_INT),
        ("segments",): st.one_of(
            st.lists(st.integers(0, 127), max_size=5),              # too short
            st.tuples(st.integers(0, n - 1), st.one_of(st.integers(128, 2**70), st.integers(max_value=-1),
                                                       NOT_INT))
              .map(lambda t: doc["segments"][:t[0]] + [t[1]] + doc["segments"][t[0] + 1:]),
            ANY_SCALAR, DELETE),
    }


@SETTINGS
@given(data=st.data())
def test_corrupt_chromosome_json(pristine, data):
    doc = json.loads((pristine / "chrom.json").read_text())
    valid = (pristine / "chrom.json").read_bytes()
    bad = data.draw(st.one_of(byte_damage(valid, b"}"),
                              field_damage(doc, chromosome_fields(doc)).map(str.encode),
                              ANY.filter(lambda v: not isinstance(v, dict)).map(lambda v: json.dumps(v).encode())))
    with _workspace(pristine) as w:
        with open(os.path.join(w, "chrom.json"), "wb") as f:
            f.write(bad)
        _refused(w, ["replay", "chrom.json", "--out", "out", "--samples", "5"], "chrom.json")


def _npz_variants(pristine):
    doc = json.loads((pristine / "chrom.json").read_text())
    meta = {k: v for k, v in doc.items() if k != "segments"}
    segs = np.array(doc["segments"], np.uint16)
    valid = (pristine / "chrom.npz").read_bytes()

    def npz(m, **arrays):
        buf = io.BytesIO()
        np.savez(buf, **arrays, **({} if m is None else {"meta": np.array(json.dumps(m))}))
        return buf.getvalue()

    def npy(a):
        buf = io.BytesIO()
        np.save(buf, a)
        return buf.getvalue()

    meta_damage = st.sampled_from(sorted((k, v) for k, v in chromosome_fields(doc).items()
                                         if k != ("segments",))).flatmap(
        lambda item: item[1].map(lambda v: _set(json.loads(json.dumps(meta)), item[0], v)))
    return st.one_of(
        st.integers(0, len(valid) - 1).map(lambda k: valid[:k]),               # truncated
        st.binary(max_size=300),                                               # random bytes
        st.just(b"PK\x03\x04").map(lambda p: p + bytes(range(200))),
        st.just(npy(segs)),                                                    # a .npy named .npz
        meta_damage.map(lambda m: npz(m, segments=segs)),
        st.just(npz(None, segments=segs)),                                     # no meta
        st.just(npz(meta)),                                                    # no segments
        st.just(npz(meta, segments=segs.astype(np.float64))),
        st.just(npz(meta, segments=segs[:100])),
        st.just(npz(meta, segments=segs.reshape(8, 64))),
        st.just(npz(meta, segments=np.array([{"x": 1}] * 3, dtype=object))),   # a pickle
        st.integers(0, 511).map(lambda i: npz(meta, segments=np.where(np.arange(512) == i, 300, segs))),
        st.just(npz(meta, segments=segs, meta_extra=np.zeros(3))).map(
            lambda b: b.replace(b"meta.npy", b"meta.np_")),
    )


@SETTINGS
@given(data=st.data())
def test_corrupt_chromosome_npz(pristine, data):
    bad = data.draw(_npz_variants(pristine))
    with _workspace(pristine) as w:
        with open(os.path.join(w, "chrom.npz"), "wb") as f:
            f.write(bad)
        msg = _refused(w, ["replay", "chrom.npz", "--out", "out", "--samples", "5"], "chrom.npz")
        assert "pickle" not in msg.lower()


# world ---------------------------------------------------------------------------------------

def world_fields():
    point_bad = st.one_of(ANY_SCALAR, st.lists(st.floats(0, 1000), max_size=1),
                          st.lists(st.floats(0, 1000), min_size=3, max_size=4),
                          st.tuples(st.floats(1001, 1e6), st.floats(0, 1000)).map(list),
                          st.tuples(st.floats(0, 1000), st.floats(-1e6, -0.1)).map(list))
    return {
        ("format",): st.one_of(_not("cbm-world"), DELETE),
        ("version",): st.one_of(_not(1), st.just(1.0), DELETE),
        ("name",): st.one_of(st.just(""), ANY.filter(lambda v: not isinstance(v, str)), DELETE),
        ("units",): st.one_of(_not("mm"), DELETE),
        ("size",): st.one_of(point_bad, st.tuples(st.floats(0, 199), st.floats(200, 1000)).map(list),
                             st.just([1.0, 1.0]), DELETE),
        ("centre",): st.one_of(point_bad, DELETE),
        ("boundary",): st.one_of(ANY_SCALAR, st.lists(st.tuples(st.floats(0, 1000), st.floats(0, 1000))
                                                      .map(list), max_size=3),
                                 st.just([[0, 0], [1000, 0], [1000, 1000], [0, 1000]]),       # open
                                 st.just([[0, 0], [1000, 1000], [1000, 0], [0, 1000], [0, 0]]),  # crossing
                                 DELETE),
        ("obstacles",): st.one_of(ANY_SCALAR.filter(lambda v: v is not None),
                                  st.lists(ANY_SCALAR, min_size=1, max_size=2),
                                  st.just([{"polygon": [[0, 0]], "segment": []}]),
                                  st.just([{"segment": [[1, 1], [1, 1.5]]}])),
        ("start",): st.one_of(ANY_SCALAR, DELETE, st.just({"x": 500, "y": 150}),
                              st.just({"x": 500, "y": 150, "heading_deg": 0, "z": 1}),
                              st.just({"x": 500, "y": 500, "heading_deg": 0}),             # in the block
                              st.just({"x": 10, "y": 10, "heading_deg": 0}),               # in the wall
                              st.just({"x": -5, "y": 150, "heading_deg": 0}),
                              st.just({"x": "500", "y": 150, "heading_deg": 0})),
        ("extra_field",): ANY,
    }


@SETTINGS
@given(data=st.data(), command=st.sampled_from(["replay", "evolve"]))
def test_corrupt_world(pristine, data, command):
    doc = json.loads((pristine / "world.json").read_text())
    valid = (pristine / "world.json").read_bytes()
    bad = data.draw(st.one_of(byte_damage(valid, b"}"), field_damage(doc, world_fields()).map(str.encode)))
    with _workspace(pristine) as w:
        with open(os.path.join(w, "world.json"), "wb") as f:
            f.write(bad)
        argv = (["replay", "chrom.json", "--out", "out", "--samples", "5", "--world", "world.json"]
                if command == "replay" else
                ["evolve", "--generations", "1", "--population", "4", "--max-samples", "5",
                 "--world", "world.json", "--out", "newrun", "--workers", "1", "--no-progress"])
        _refused(w, argv, "world.json")


# evolution configuration, checkpoint, statistics -------------------------------------------

def config_fields():
    # (not deleted: a missing rate is its default, which may be the value the run recorded)
    rate_bad = st.one_of(st.floats(1.0001, 1e6), st.floats(-1e6, -0.0001), NOT_INT.filter(
        lambda v: not isinstance(v, float)))
    return {
        ("format",): st.one_of(_not("cbm-evolution"), DELETE),
        ("version",): st.one_of(_not(1), st.just(1.0), DELETE),
        ("generations",): st.one_of(st.integers(max_value=0), st.integers(10**6 + 1), NOT_INT, DELETE),
        ("seed",): st.one_of(st.integers(max_value=-1), st.integers(2**63, 2**70), NOT_INT, DELETE),
        ("ga",): st.one_of(ANY_SCALAR, DELETE, st.just({"population": 4, "no_such": 1})),
        ("ga", "population"): st.one_of(st.integers(max_value=1), NOT_INT),
        ("ga", "mutation_rate"): rate_bad,
        ("ga", "crossover_rate"): rate_bad,
        ("episode",): st.one_of(ANY_SCALAR, DELETE),
        ("episode", "max_samples"): st.one_of(st.integers(max_value=0), NOT_INT),
        ("episode", "interface"): st.one_of(ANY_SCALAR, st.just({"no_such": 1})),
        ("episode", "interface", "size"): st.one_of(
            st.just([1, 1, 1]), st.just([100000, 1, 1]), st.just([0, 8, 8]), st.just([8.5, 8, 8]),
            st.just([True, 8, 8]), st.just("8x8"), st.just(-8)),
        ("episode", "interface", "preset"): st.one_of(st.text(max_size=8).filter(
            lambda t: t not in ("cho-song", "codi-1bit")), st.integers()),
        ("episode", "interface", "burst_steps"): st.one_of(st.integers(max_value=0), NOT_INT),
        ("episode", "interface", "output_size"): st.one_of(st.integers(max_value=0), st.integers(9, 10**6),
                                                           NOT_INT),
        ("world",): st.one_of(ANY_SCALAR, DELETE, st.just({"format": "cbm-world"})),
        ("world", "units"): _not("mm"),
    }


@SETTINGS
@given(data=st.data(), command=st.sampled_from(["resume", "replay"]))
def test_corrupt_evolution_config(pristine, data, command):
    doc = json.loads((pristine / "run" / "config.json").read_text())
    valid = (pristine / "run" / "config.json").read_bytes()
    bad = data.draw(st.one_of(byte_damage(valid, b"}"), field_damage(doc, config_fields()).map(str.encode)))
    with _workspace(pristine) as w:
        with open(os.path.join(w, "run", "config.json"), "wb") as f:
            f.write(bad)
        argv = (["evolve", "--resume", "run", "--workers", "1", "--no-progress"] if command == "resume"
                else ["replay", "chrom.json", "--params", "run/config.json", "--out", "out", "--samples", "5"])
        _refused(w, argv, "config.json")


def _checkpoint_variants(pristine):
    path = pristine / "run" / "checkpoint.npz"
    valid = path.read_bytes()
    with np.load(path) as z:
        meta, pop = json.loads(str(z["meta"][()])), np.array(z["population"])

    def ckpt(m, p):
        buf = io.BytesIO()
        np.savez(buf, population=p, meta=np.array(json.dumps(m)))
        return buf.getvalue()

    def with_meta(key, v):
        m = dict(meta)
        if v is _DELETE:
            m.pop(key)
        else:
            m[key] = v
        return ckpt(m, pop)

    meta_bad = {"format": st.one_of(_not(meta["format"]), DELETE),
                "version": st.one_of(_not(1), st.just(True), DELETE),
                "generation": st.one_of(st.integers(max_value=-1), st.integers(3, 10**9), NOT_INT, DELETE),
                "config_sha256": st.one_of(_not(meta["config_sha256"]), DELETE)}
    return st.one_of(
        st.integers(0, len(valid) - 1).map(lambda k: valid[:k]),
        st.binary(max_size=400),
        st.sampled_from(sorted(meta_bad.items())).flatmap(
            lambda item: item[1].map(lambda v: with_meta(item[0], v))),
        st.just(ckpt(meta, pop[:2])),
        st.just(ckpt(meta, pop.astype(np.int64))),
        st.just(ckpt(meta, pop.astype(np.float32))),
        st.just(ckpt(meta, np.array([None] * 4, dtype=object))),
        st.tuples(st.integers(0, pop.shape[0] - 1), st.integers(0, pop.shape[1] - 1),
                  st.integers(128, 65535)).map(                           # over-wide segments
            lambda t: ckpt(meta, _poke(pop, t[0], t[1], t[2]))),
    )


def _poke(pop, i, j, v):
    p = pop.copy()
    p[i, j] = v
    return p


@SETTINGS
@given(data=st.data())
def test_corrupt_checkpoint(pristine, data):
    bad = data.draw(_checkpoint_variants(pristine))
    with _workspace(pristine) as w:
        with open(os.path.join(w, "run", "checkpoint.npz"), "wb") as f:
            f.write(bad)
        msg = _refused(w, ["evolve", "--resume", "run", "--workers", "1", "--no-progress"], "checkpoint.npz")
        assert "pickle" not in msg.lower()


@SETTINGS
@given(data=st.data(), name=st.sampled_from(["stats.jsonl", "timing.jsonl"]))
def test_corrupt_statistics(pristine, data, name):
    valid = (pristine / "run" / name).read_bytes()
    line = valid.rstrip(b"\n")
    bad = data.draw(st.one_of(
        st.integers(0, len(line)).map(lambda k: line[:k] + b"\xff\xfe" + line[k:] + b"\n"),   # not UTF-8
        st.binary(min_size=1, max_size=30).map(lambda b: b"\x80" + b.replace(b"\n", b"") + b"\n"),
        ANY.filter(lambda v: not isinstance(v, dict)).map(lambda v: json.dumps(v).encode() + b"\n"),
        st.integers(0, len(line) - 1).map(lambda k: line[:k] + b"\n" + valid),              # torn, not last
        st.one_of(st.integers(1, 99), st.integers(max_value=-1), NOT_INT).map(
            lambda g: json.dumps(dict(json.loads(line), generation=g)).encode() + b"\n"),
    ).filter(lambda b: name == "stats.jsonl" or b"generation" not in b or b"\xff" in b or b"\x80" in b
             or not b.startswith(b"{")))
    with _workspace(pristine) as w:
        with open(os.path.join(w, "run", name), "wb") as f:
            f.write(bad)
        _refused(w, ["evolve", "--resume", "run", "--workers", "1", "--no-progress"], name)


def test_stats_without_a_row_the_checkpoint_needs(pristine):
    with _workspace(pristine) as w:
        open(os.path.join(w, "run", "stats.jsonl"), "wb").close()
        _refused(w, ["evolve", "--resume", "run", "--workers", "1", "--no-progress"], "stats.jsonl")


# vectors -----------------------------------------------------------------------------------

def case_fields(doc):
    n_in, n_ch = len(doc["config"]["input_cells"]), len(doc["config"]["channels"])
    ticks = doc["growth"]["ticks"]
    steps0 = doc["signal"]["bursts"][0]["steps"]
    return {
        ("format",): st.one_of(_not("cbm-vectors"), DELETE),
        ("version",): st.one_of(_not(1), st.just(1.0), DELETE),
        ("name",): st.one_of(ANY.filter(lambda v: not isinstance(v, str)), DELETE),
        ("config",): st.one_of(ANY_SCALAR, DELETE),
        ("config", "size"): st.one_of(st.just([0, 4, 4]), st.just("4x4"), st.just([4.5, 4, 4])),
        ("config", "preset"): st.text(max_size=6).filter(lambda t: t not in ("cho-song", "codi-1bit")),
        ("growth",): st.one_of(ANY_SCALAR, DELETE),
        ("growth", "ticks"): st.one_of(st.integers().filter(lambda v: v != ticks), NOT_INT, DELETE),
        ("growth", "stable"): st.one_of(ANY.filter(lambda v: not isinstance(v, bool)), DELETE),
        ("growth", "words_file"): st.one_of(st.just("nothing.hex"), st.just("../x.hex"), ANY_SCALAR),
        ("signal",): st.one_of(ANY_SCALAR, DELETE),
        ("signal", "bursts"): st.one_of(ANY_SCALAR, st.lists(ANY_SCALAR, min_size=1, max_size=2)),
        ("signal", "bursts", 0, "steps"): st.one_of(st.integers().filter(lambda v: v != steps0), NOT_INT),
        ("signal", "bursts", 0, "drives"): st.one_of(
            st.lists(st.integers(0, 3), max_size=n_in + 3).filter(lambda v: len(v) != n_in),
            st.lists(NOT_INT.filter(lambda v: not isinstance(v, list)), min_size=n_in, max_size=n_in),
            ANY_SCALAR),
        ("signal", "bursts", 0, "channels"): st.one_of(
            st.lists(st.integers(), max_size=n_ch + 3).filter(lambda v: len(v) != n_ch), ANY_SCALAR),
    }


def _hex_damage(valid):
    lines = valid.decode().splitlines()
    return st.one_of(
        st.integers(0, len(lines) - 1).map(lambda k: "\n".join(lines[:k] + lines[k + 1:]) + "\n"),
        st.tuples(st.integers(0, len(lines)), st.text("ghijxyz!-. ", min_size=1, max_size=4).filter(str.strip))
          .map(lambda t: "\n".join(lines[:t[0]] + [t[1]] + lines[t[0]:]) + "\n"),
        st.integers(0, len(lines) - 1).map(lambda k: "\n".join(lines[:k] + ["fffff"] + lines[k + 1:]) + "\n"),
    ).map(str.encode)


@SETTINGS
@given(data=st.data(), target=st.sampled_from(["case.json", "genotype.hex", "growth.hex",
                                                "signal.hex", "index.json"]))
def test_corrupt_vectors(pristine, data, target):
    case = pristine / "vec" / VECTOR_CASE
    if target == "index.json":
        doc = json.loads((pristine / "vec" / "index.json").read_text())
        fields = {("format",): st.one_of(_not("cbm-vectors"), DELETE),
                  ("version",): st.one_of(_not(1), DELETE),
                  ("cases",): st.one_of(ANY_SCALAR, st.just(["../vec"]), st.just(["nothing-here"]),
                                        st.just([VECTOR_CASE, 3]), DELETE)}
        path = os.path.join("vec", "index.json")
        valid = (pristine / path).read_bytes()
        bad = data.draw(st.one_of(byte_damage(valid, b"}"), field_damage(doc, fields).map(str.encode)))
    elif target == "case.json":
        doc = json.loads((case / "case.json").read_text())
        path = os.path.join("vec", VECTOR_CASE, "case.json")
        valid = (pristine / path).read_bytes()
        bad = data.draw(st.one_of(byte_damage(valid, b"}"), field_damage(doc, case_fields(doc)).map(str.encode)))
    else:
        path = os.path.join("vec", VECTOR_CASE, target)
        bad = data.draw(_hex_damage((pristine / path).read_bytes()))
    with _workspace(pristine) as w:
        with open(os.path.join(w, path), "wb") as f:
            f.write(bad)
        names = [target] + (["nothing-here", "../vec", "vec/"] if target == "index.json" else []) + \
            (["nothing.hex", "x.hex", "words_file"] if target == "case.json" else [])
        _refused(w, ["vectors", "--replay", "emulator", "--out", "vec"], *names)


# brain -------------------------------------------------------------------------------------

def brain_fields(doc):
    names = [m["name"] for m in doc["modules"]]
    not_a_module = st.one_of(st.text("abxyz", min_size=1, max_size=6).filter(lambda t: t not in names),
                             ANY.filter(lambda v: not isinstance(v, str)))
    return {
        ("format",): st.one_of(_not("cbm-brain"), DELETE),
        ("version",): st.one_of(_not(1), st.just(1.0), st.just(True), st.just(2), DELETE),
        ("steps",): st.one_of(st.integers(max_value=0), st.integers(65537, 10**9), NOT_INT, DELETE),
        ("modules",): st.one_of(st.just([]), ANY_SCALAR, DELETE),
        ("modules", 0, "name"): st.one_of(st.sampled_from(names[1:] + ["", "9x", "a b", "x" * 65]),
                                          ANY.filter(lambda v: not isinstance(v, str)), DELETE),
        ("modules", 0, "size"): st.one_of(st.sampled_from([[0, 4, 4], [-1, 4, 4], [4.5, 4, 4],
                                                           [4, 4], [True, 4, 4]]), DELETE),
        ("modules", 0, "chromosome"): st.one_of(st.just("nowhere.json"), st.just({"segments": [1, 2]}),
                                                ANY_SCALAR.filter(lambda v: not isinstance(v, str)), DELETE),
        ("connections", 0, "to", "module"): not_a_module,
        ("connections", 0, "from", "module"): not_a_module,
        ("connections", 0, "from", "channel"): st.one_of(
            st.text("abxyz", min_size=1, max_size=6).filter(lambda t: t != "out"), ANY_SCALAR, DELETE),
        ("connections", 0, "to", "input"): st.one_of(st.integers(2, 10**6), st.integers(max_value=-1),
                                                     st.just([9, 9, 9]), st.just(1.5), DELETE),
        ("connections", 0, "mode"): st.one_of(st.text("xyz", min_size=1, max_size=5), ANY.filter(
            lambda v: v not in ("spike", "clamp"))),
        ("outputs", 0, "from", "module"): not_a_module,
        ("inputs", 0, "to"): st.one_of(st.just([]), ANY_SCALAR, DELETE),
    }


@SETTINGS
@given(data=st.data())
def test_corrupt_brain(pristine, data):
    path = pristine / "brains" / "loop3.json"
    doc = json.loads(path.read_text())
    valid = path.read_bytes()
    bad = data.draw(st.one_of(byte_damage(valid, b"}"), field_damage(doc, brain_fields(doc)).map(str.encode),
                              ANY.filter(lambda v: not isinstance(v, dict)).map(lambda v: json.dumps(v).encode())))
    with _workspace(pristine) as w:
        with open(os.path.join(w, "brains", "loop3.json"), "wb") as f:
            f.write(bad)
        for argv in (["brain", "check", "brains/loop3.json"],
                     ["brain", "run", "brains/loop3.json", "--steps", "2", "--out", "out"]):
            _refused(w, argv, "loop3.json")


# command-line options ----------------------------------------------------------------------

#: text that is no number, some of it starting with '-' (which argparse takes for an option)
NOT_A_NUMBER = st.text("abcxyz,.-:;", min_size=1, max_size=6).filter(
    lambda t: not t.startswith("--") and t not in ("-",))
NEG = st.integers(max_value=-1).map(str)
BAD_SIZE = st.one_of(st.sampled_from(["-8x8x8", "0x8x8", "8x8", "8x8x8x8", "8.5x8x8", "x", "1x1x1",
                                      "100000x1x1", "2000x2000x2000", "8x8x-1"]), NOT_A_NUMBER)

EVOLVE_OPTIONS = {
    "--generations": st.one_of(st.integers(max_value=0).map(str), st.just("1000001"), NOT_A_NUMBER),
    "--population": st.one_of(st.integers(max_value=1).map(str), NOT_A_NUMBER),
    "--seed": st.one_of(NEG, st.just(str(2**63)), NOT_A_NUMBER),
    "--mutation-rate": st.one_of(st.floats(1.001, 1e9).map(str), st.floats(-1e9, -0.001).map(str),
                                 st.just("nan"), NOT_A_NUMBER),
    "--crossover-rate": st.one_of(st.floats(1.001, 1e9).map(str), st.just("-inf"), NOT_A_NUMBER),
    "--elites": st.one_of(NEG, st.integers(4, 100).map(str), NOT_A_NUMBER),
    "--max-samples": st.one_of(st.integers(max_value=0).map(str), NOT_A_NUMBER),
    "--burst-steps": st.one_of(st.integers(max_value=0).map(str), NOT_A_NUMBER),
    "--output-size": st.one_of(st.integers(max_value=0).map(str), st.integers(9, 10**6).map(str),
                               NOT_A_NUMBER),
    "--size": BAD_SIZE,
    "--preset": st.text("abcxyz-", min_size=1, max_size=8).filter(
        lambda t: t not in ("cho-song", "codi-1bit") and not t.startswith("--") and t != "-"),
    "--world": st.text("abcxyz", min_size=1, max_size=8).filter(lambda t: t not in ("square", "octagon")),
    "--workers": st.one_of(st.integers(max_value=0).map(str), NOT_A_NUMBER),
    "--device": st.text("abcxyz", min_size=1, max_size=8).filter(
        lambda t: t not in ("engine", "emulator", "sim", "verilator")),
    "--lanes": st.one_of(st.integers(max_value=0).map(str), st.just("3"), NOT_A_NUMBER),
    "--dask-timeout": st.one_of(st.just("0"), st.floats(-1e9, 0).map(str), st.just("nan"), NOT_A_NUMBER),
}


def _names(opt):
    """The ways a message may name an option."""
    bare = opt.lstrip("-")
    return [opt, bare, bare.replace("-", "_"), bare.replace("-", " ")]


@SETTINGS
@given(data=st.data(), opt=st.sampled_from(sorted(EVOLVE_OPTIONS)))
def test_bad_evolve_options(pristine, data, opt):
    value = data.draw(EVOLVE_OPTIONS[opt])
    extra = ["--dask", "tcp://127.0.0.1:1"] if opt == "--dask-timeout" else []
    with _workspace(pristine) as w:
        _refused(w, ["evolve", "--generations", "1", "--population", "4", "--max-samples", "5",
                     "--out", "newrun", "--workers", "1", "--no-progress", *extra, opt, value], *_names(opt))


OTHER_OPTIONS = {
    ("replay", "--seed"): st.one_of(NEG, NOT_A_NUMBER),
    ("replay", "--samples"): st.one_of(st.integers(max_value=0).map(str), NOT_A_NUMBER),
    ("replay", "--device"): EVOLVE_OPTIONS["--device"],
    ("replay", "--lanes"): EVOLVE_OPTIONS["--lanes"],
    ("replay", "--world"): EVOLVE_OPTIONS["--world"],
    ("replay", "--out"): st.just("chrom.json"),
    ("replay", "--params"): st.just("nothing.json"),
    ("demo", "--seed"): st.one_of(NEG, NOT_A_NUMBER),
    ("demo", "--steps"): st.one_of(NEG, NOT_A_NUMBER),
    ("demo", "--size"): BAD_SIZE.filter(lambda s: s not in ("1x1x1", "100000x1x1")),
    ("demo", "--png"): st.sampled_from(["x.json", "x", "x.npz", "nowhere/x.png", "run"]),
    ("demo", "--preset"): EVOLVE_OPTIONS["--preset"],
    ("vectors", "--lanes"): st.one_of(st.integers(max_value=0).map(str), NOT_A_NUMBER),
    ("vectors", "--replay"): st.text("abcxyz", min_size=1, max_size=8).filter(
        lambda t: t not in ("emulator", "sim", "verilator", "icarus")),
    ("verilog", "--size"): BAD_SIZE.filter(lambda s: s not in ("1x1x1", "100000x1x1")),
    ("verilog", "--lanes"): st.one_of(st.integers(max_value=0).map(str), st.just("3"), NOT_A_NUMBER),
    ("verilog", "--preset"): EVOLVE_OPTIONS["--preset"],
    ("verilog", "--input"): st.one_of(st.just("9,0,0"), st.just("1,2"), NOT_A_NUMBER),
    ("verilog", "--channel"): st.one_of(st.just("9,9,9"), st.just("1;2"), NOT_A_NUMBER),
    ("verilog", "--max-growth-ticks"): st.one_of(st.integers(max_value=0).map(str), NOT_A_NUMBER),
    ("verilog", "--drive-max"): st.one_of(NEG, NOT_A_NUMBER),
    ("verilog", "--output"): st.sampled_from(["run", "nowhere/m.v"]),
    ("synth", "--lanes"): st.one_of(st.sampled_from(["1,,2", ",", "2,", "1,3", "0"]), NOT_A_NUMBER),
    ("synth", "--freq"): st.one_of(st.just("0"), st.floats(-1e9, 0).map(str), st.just("inf"), NOT_A_NUMBER),
    ("synth", "--seed"): st.one_of(st.just("1.5"), NOT_A_NUMBER),
    ("synth", "--target"): st.text("abcxyz", min_size=1, max_size=8).filter(lambda t: t not in ("ice40", "ecp5")),
    ("synth", "--size"): BAD_SIZE.filter(lambda s: s not in ("1x1x1", "100000x1x1")),
    ("synth", "--json"): st.sampled_from(["nowhere/s.json", "run"]),
}

BASE = {"replay": ["replay", "chrom.json", "--out", "out", "--samples", "5"],
        "demo": ["demo", "--size", "4x4x4"],
        "vectors": ["vectors", "--replay", "emulator", "--out", "vec"],
        "verilog": ["verilog", "--size", "4x4x4", "-o", "m.v"],
        "synth": ["synth", "--size", "4x4x4"]}


@SETTINGS
@given(data=st.data(), which=st.sampled_from(sorted(OTHER_OPTIONS)))
def test_bad_options_of_the_other_commands(pristine, data, which, monkeypatch):
    from host.toolchain import synth
    monkeypatch.setattr(synth, "synthesize", lambda *a, **k: pytest.fail("synthesis started"))
    command, opt = which
    value = data.draw(OTHER_OPTIONS[which])
    names = _names(opt) + [value] + (["-o"] if opt == "--output" else [])
    with _workspace(pristine) as w:
        _refused(w, [*BASE[command], opt, value], *names)


# FIFOs and links to /dev/zero in place of every input file ---------------------------------
#
# A reader that opened a FIFO would wait for a writer for ever, and one that read /dev/zero
# would never finish: each command runs in a child process with a timeout, so that such a
# regression fails here instead of hanging the test run.

#: (command line, the input file it reads, relative to the workspace)
SPECIAL_FILE_CASES = {
    "replay chromosome .json": (["replay", "chrom.json", "--out", "out", "--samples", "5"], "chrom.json"),
    "replay chromosome .npz": (["replay", "chrom.npz", "--out", "out", "--samples", "5"], "chrom.npz"),
    "replay --world": (["replay", "chrom.json", "--out", "out", "--samples", "5", "--world",
                        "world.json"], "world.json"),
    "replay --params": (["replay", "chrom.json", "--out", "out", "--samples", "5", "--params",
                         "run/config.json"], "run/config.json"),
    "simulate chromosome": (["simulate", "chrom.json"], "chrom.json"),
    "evolve --world": (["evolve", "--generations", "1", "--population", "4", "--max-samples", "5",
                        "--world", "world.json", "--out", "newrun", "--workers", "1",
                        "--no-progress"], "world.json"),
    **{f"evolve --resume {name}": (["evolve", "--resume", "run", "--workers", "1", "--no-progress"],
                                   f"run/{name}")
       for name in ("config.json", "checkpoint.npz", "stats.jsonl", "timing.jsonl",
                    "best/gen_0000.json")},
    **{f"vectors {name}": (["vectors", "--replay", "emulator", "--out", "vec"], path)
       for name, path in (("index.json", "vec/index.json"),
                          *((n, f"vec/{VECTOR_CASE}/{n}") for n in
                            ("case.json", "genotype.hex", "growth.hex", "signal.hex")))},
}

_SPECIAL_CHILD = """
import contextlib, io, json, os, sys
from host.commands.cli import main
for folder, argv in json.loads(sys.argv[1]):
    out, err = io.StringIO(), io.StringIO()
    os.chdir(folder)
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    print(json.dumps([rc, out.getvalue()[-300:], err.getvalue()]), flush=True)
"""


@pytest.mark.skipif(not hasattr(os, "mkfifo") or not os.path.exists("/dev/zero"),
                    reason="POSIX FIFOs and /dev/zero")
@pytest.mark.parametrize("case", sorted(SPECIAL_FILE_CASES))
def test_a_fifo_or_a_link_to_dev_zero_for_an_input_file(pristine, case):
    import subprocess
    import sys
    from repo_paths import REPO
    argv, rel = SPECIAL_FILE_CASES[case]
    with _workspace(pristine) as fifo_w, _workspace(pristine) as zero_w:
        os.remove(os.path.join(fifo_w, rel))
        os.mkfifo(os.path.join(fifo_w, rel))
        os.remove(os.path.join(zero_w, rel))
        os.symlink("/dev/zero", os.path.join(zero_w, rel))
        before = {w: snapshot(w) for w in (fifo_w, zero_w)}
        r = subprocess.run([sys.executable, "-c", _SPECIAL_CHILD,
                            json.dumps([[fifo_w, argv], [zero_w, argv]])],
                           capture_output=True, text=True, timeout=120,
                           env=dict(os.environ, PYTHONPATH=str(REPO)))
        assert r.returncode == 0, r.stderr[-2000:]
        results = [json.loads(line) for line in r.stdout.splitlines()]
        assert len(results) == 2, r.stdout
        for (rc, out, err), what, w in zip(results, ("a named pipe (FIFO)", "a character device "
                                                     "(/dev/zero)"), (fifo_w, zero_w)):
            lines = err.strip().splitlines()
            assert rc == 2, (case, rc, out, err)
            assert len(lines) == 1 and "Traceback" not in err, lines
            assert lines[0].startswith(f"cbm {argv[0]}: error: ")
            assert f"{rel} is {what}, not a regular file" in lines[0], lines[0]
            assert snapshot(w) == before[w], "a file was created or changed"
