"""The genotype (machine/chromosome.py): segment layout, random generation, validation,
files."""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import machine
from machine import MachineConfig, Chromosome, ChromosomeError, FileFormatError, CbmError
from machine.errors import ConfigError
from emulator import grow
from machine.chromosome import (pack_segments, unpack_segments, random_chromosomes, validate_segments, seed_lattice_mask)



# --- layout ----------------------------------------------------------------------------------

def test_pack_segments_layout():
    # bits 0..5 G, bit 6 NS, bits 7..12 S
    assert int(pack_segments(5, 1, 3)) == 5 + 64 + 3 * 128
    assert int(pack_segments(63, 0, 0)) == 63
    assert int(pack_segments(0, 1)) == 64
    assert int(pack_segments(0, 0, 63)) == 63 << 7
    a = pack_segments([1, 2, 63], [0, 1, 1], [0, 0, 63])
    assert a.tolist() == [1, 2 + 64, 63 + 64 + (63 << 7)]
    g, ns, s = unpack_segments(a)
    assert g.tolist() == [1, 2, 63] and ns.tolist() == [0, 1, 1] and s.tolist() == [0, 0, 63]


@pytest.mark.parametrize("args", [(64, 0, 0), (0, 2, 0), (0, 0, 64)])
def test_pack_segments_rejects_wide_fields(args):
    with pytest.raises(ChromosomeError, match="6-bit|ns"):
        pack_segments(*args)


# --- random chromosomes --------------------------------------------------------------------------

@pytest.mark.parametrize("preset", ["cho-song", "codi-1bit"])
def test_random_chromosomes_shape_width_and_lattice(preset):
    cfg = MachineConfig((8, 8, 4), preset)
    segs = random_chromosomes(cfg, 5, 123, seed_probability=1.0)
    assert segs.shape == (5, 256) and segs.dtype == np.uint16
    bits = 7 if preset == "cho-song" else 13
    assert segs.max() < (1 << bits)
    ns = (segs >> 6) & 1
    lattice = np.zeros(256, bool)
    for i in range(256):
        x, y, z = i % 8, (i // 8) % 8, i // 64
        lattice[i] = (x % 4 == 0 and y % 4 == 0 and z % 2 == 0) if preset == "codi-1bit" else True
    # with seed probability 1 every lattice cell, and no other, has NS
    assert np.array_equal(ns.astype(bool), np.broadcast_to(lattice, ns.shape))
    assert np.array_equal(seed_lattice_mask(cfg), lattice)


def test_random_chromosome_probabilities():
    cfg = MachineConfig((4, 4, 4), "codi-1bit")
    segs = random_chromosomes(cfg, 2, 0, growth_bit_probability=1.0, seed_probability=0.0,
                              excitatory_probability=0.0)
    assert ((segs & 63) == 63).all() and not (segs >> 6).any()
    segs = random_chromosomes(cfg, 2, 0, growth_bit_probability=0.0, seed_probability=0.0,
                              excitatory_probability=1.0)
    assert not (segs & 127).any() and ((segs >> 7) == 63).all()
    # the preset's defaults are used when not given: roughly 19.4% growth bits
    segs = random_chromosomes(MachineConfig((8, 8, 8)), 20, 1)
    frac = np.unpackbits((segs & 63).astype(np.uint8)[..., None], axis=-1).mean() * 8 / 6
    assert 0.17 < frac < 0.22


def test_random_chromosomes_seeded():
    cfg = MachineConfig((6, 6, 6))
    a = random_chromosomes(cfg, 4, 42)
    assert np.array_equal(a, random_chromosomes(cfg, 4, 42))
    assert np.array_equal(a, random_chromosomes(cfg, 4, np.random.default_rng(42)))
    assert not np.array_equal(a, random_chromosomes(cfg, 4, 43))


@pytest.mark.parametrize("kw, name", [
    (dict(growth_bit_probability=1.5), "growth_bit_probability"),
    (dict(seed_probability=-0.1), "seed_probability"),
    (dict(excitatory_probability="x"), "excitatory_probability"),
])
def test_random_chromosomes_bad_probability(kw, name):
    with pytest.raises(ChromosomeError, match=name):
        random_chromosomes(MachineConfig((3, 3, 3)), 1, 0, **kw)


@pytest.mark.parametrize("n", [-1, 1.5, True])
def test_random_chromosomes_bad_count(n):
    with pytest.raises(ChromosomeError, match="number of chromosomes"):
        random_chromosomes(MachineConfig((3, 3, 3)), n, 0)


# --- validation ---------------------------------------------------------------------------------

def test_validate_segments_accepts_both_ranks():
    cfg = MachineConfig((3, 3, 3), "codi-1bit")
    a = validate_segments(np.full(27, (1 << 13) - 1, np.int64), cfg)
    assert a.dtype == np.uint16 and a.shape == (27,)
    assert validate_segments(np.zeros((2, 27), np.int32), cfg).shape == (2, 27)


@pytest.mark.parametrize("preset, value", [("cho-song", 128), ("cho-song", 1 << 12),
                                           ("codi-1bit", 1 << 13), ("cho-song", -1)])
def test_segment_wider_than_preset(preset, value):
    cfg = MachineConfig((3, 3, 3), preset)
    segs = np.zeros(27, np.int64)
    segs[5] = value
    with pytest.raises(ChromosomeError, match="width") as ei:
        validate_segments(segs, cfg)
    assert preset in str(ei.value) and "segment 5" in str(ei.value)
    with pytest.raises(ChromosomeError, match="width"):
        grow(cfg, segs)
    with pytest.raises(ChromosomeError, match="width"):
        Chromosome(segs, (3, 3, 3), preset)


def test_box_size_mismatch():
    cfg = MachineConfig((4, 4, 4))
    with pytest.raises(ChromosomeError, match="segments") as ei:
        validate_segments(np.zeros(27, np.uint16), cfg)
    assert "27" in str(ei.value) and "64" in str(ei.value)
    with pytest.raises(ChromosomeError, match="segments"):
        grow(cfg, np.zeros((2, 63), np.uint16))
    chrom = Chromosome(np.zeros(27, np.uint16), (3, 3, 3))
    with pytest.raises(ChromosomeError, match="size"):
        chrom.check_config(cfg)
    # same cell count, different shape: still refused
    chrom = Chromosome(np.zeros(64, np.uint16), (8, 8, 1))
    with pytest.raises(ChromosomeError, match="size"):
        chrom.check_config(cfg)
    assert np.array_equal(Chromosome(np.zeros(64, np.uint16), (4, 4, 4)).check_config(cfg),
                          np.zeros(64))


def test_preset_mismatch():
    chrom = Chromosome(np.zeros(27, np.uint16), (3, 3, 3), "codi-1bit")
    with pytest.raises(ChromosomeError, match="preset"):
        chrom.check_config(MachineConfig((3, 3, 3), "cho-song"))


@pytest.mark.parametrize("bad", [np.zeros((2, 2, 27)), np.zeros(27, float), ["a"] * 27,
                                 np.zeros((), np.uint16)])
def test_validate_segments_bad_arrays(bad):
    with pytest.raises(ChromosomeError, match="chromosome"):
        validate_segments(bad, MachineConfig((3, 3, 3)))


def test_errors_are_cbm_errors():
    for cls in (ChromosomeError, FileFormatError, machine.ConfigError, machine.InputError):
        assert issubclass(cls, CbmError)


# --- files ---------------------------------------------------------------------------------------

@pytest.fixture
def chrom():
    cfg = MachineConfig((4, 3, 2), "codi-1bit")
    return Chromosome(random_chromosomes(cfg, 1, 7)[0], (4, 3, 2), "codi-1bit")


@pytest.mark.parametrize("ext", ["json", "npz"])
def test_save_load_roundtrip(tmp_path, chrom, ext):
    p = tmp_path / f"c.{ext}"
    chrom.save(p)
    back = Chromosome.load(p)
    assert np.array_equal(back.segments, chrom.segments)
    assert back.size == (4, 3, 2) and back.preset == "codi-1bit"
    assert back.segment_bits == 13
    assert not list(tmp_path.glob("*.tmp"))


def test_json_file_contents(tmp_path, chrom):
    p = tmp_path / "c.json"
    chrom.save(p)
    d = json.loads(p.read_text())
    assert d["format"] == "cbm-chromosome" and d["version"] == 1
    assert d["size"] == [4, 3, 2] and d["preset"] == "codi-1bit" and d["segment_bits"] == 13
    assert d["segments"] == chrom.segments.tolist()


def _json(tmp_path, chrom, **changes):
    d = chrom.to_json_dict()
    d.update(changes)
    p = tmp_path / "c.json"
    p.write_text(json.dumps(d))
    return p


def test_load_not_json(tmp_path):
    p = tmp_path / "c.json"
    p.write_text("this is not json {")
    with pytest.raises(FileFormatError, match="JSON"):
        Chromosome.load(p)
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(FileFormatError):
        Chromosome.load(p)


def test_load_json_not_an_object(tmp_path):
    p = tmp_path / "c.json"
    p.write_text("[1, 2, 3]")
    with pytest.raises(FileFormatError, match="chromosome"):
        Chromosome.load(p)


def test_load_wrong_format(tmp_path, chrom):
    with pytest.raises(FileFormatError, match="format"):
        Chromosome.load(_json(tmp_path, chrom, format="something-else"))


@pytest.mark.parametrize("content", [
    {"name": "a robot world", "walls": [[0, 0, 1, 1]]},          # another kind of JSON file
    {"segments": [0] * 24, "size": [4, 3, 2]},                   # no "format" at all
])
def test_load_foreign_json(tmp_path, content):
    """A JSON file that is not a chromosome file is reported as such (its format), not
    by whichever chromosome field it happens to lack."""
    p = tmp_path / "c.json"
    p.write_text(json.dumps(content))
    with pytest.raises(FileFormatError, match="format|not a chromosome file"):
        Chromosome.load(p)


@pytest.mark.parametrize("version", [2, 0, "1", None])
def test_load_wrong_version(tmp_path, chrom, version):
    with pytest.raises(FileFormatError, match="version"):
        Chromosome.load(_json(tmp_path, chrom, version=version))


@pytest.mark.parametrize("key", ["preset", "size"])
def test_load_missing_key(tmp_path, chrom, key):
    d = chrom.to_json_dict()
    del d[key]
    p = tmp_path / "c.json"
    p.write_text(json.dumps(d))
    with pytest.raises(FileFormatError, match=key):
        Chromosome.load(p)


@pytest.mark.parametrize("segments", [[1, 2, "x"], "abc", [1.5] * 24, [True] * 24])
def test_load_bad_segments(tmp_path, chrom, segments):
    with pytest.raises(FileFormatError, match="segments"):
        Chromosome.load(_json(tmp_path, chrom, segments=segments))


def test_load_inconsistent_contents(tmp_path, chrom):
    with pytest.raises(ChromosomeError, match="segments"):
        Chromosome.load(_json(tmp_path, chrom, segments=[0] * 23))
    with pytest.raises(ChromosomeError, match="width"):
        Chromosome.load(_json(tmp_path, chrom, segments=[1 << 13] * 24))
    with pytest.raises(ChromosomeError, match="segment_bits"):
        Chromosome.load(_json(tmp_path, chrom, segment_bits=7))
    with pytest.raises(CbmError, match="no-such-preset"):
        Chromosome.load(_json(tmp_path, chrom, preset="no-such-preset"))


def test_load_missing_file(tmp_path):
    with pytest.raises(FileFormatError, match="does not exist"):
        Chromosome.load(tmp_path / "nope.json")


def test_load_npz_without_meta(tmp_path):
    p = tmp_path / "c.npz"
    np.savez(p, segments=np.zeros(24, np.uint16))
    with pytest.raises(FileFormatError, match="npz"):
        Chromosome.load(p)


def test_load_npz_wrong_format(tmp_path):
    p = tmp_path / "c.npz"
    np.savez(p, segments=np.zeros(24, np.uint16),
             meta=np.array(json.dumps({"format": "other", "version": 1})))
    with pytest.raises(FileFormatError, match="format"):
        Chromosome.load(p)


def test_load_npz_bad_meta(tmp_path, chrom):
    p = tmp_path / "c.npz"
    np.savez(p, segments=chrom.segments, meta=np.array("{not json"))
    with pytest.raises(FileFormatError, match="npz"):
        Chromosome.load(p)
    meta = {k: v for k, v in chrom.to_json_dict().items() if k != "segments"}
    meta["version"] = 7
    np.savez(p, segments=chrom.segments, meta=np.array(json.dumps(meta)))
    with pytest.raises(FileFormatError, match="version"):
        Chromosome.load(p)


def test_load_npz_not_a_zip(tmp_path):
    p = tmp_path / "c.npz"
    p.write_text("plain text, not an archive")
    with pytest.raises(FileFormatError):
        Chromosome.load(p)


@pytest.mark.parametrize("keep", [0.5, 0.9, 4])
def test_load_truncated_npz(tmp_path, chrom, keep):
    p = tmp_path / "c.npz"
    chrom.save(p)
    data = p.read_bytes()
    n = keep if isinstance(keep, int) else int(len(data) * keep)
    p.write_bytes(data[:n])
    with pytest.raises(FileFormatError, match="npz"):
        Chromosome.load(p)


def test_load_empty_npz(tmp_path):
    p = tmp_path / "c.npz"
    p.write_bytes(b"")
    with pytest.raises(FileFormatError):
        Chromosome.load(p)


@settings(max_examples=20, deadline=None)
@given(st.sampled_from(["cho-song", "codi-1bit"]), st.integers(0, 2 ** 32 - 1),
       st.sampled_from([(2, 3, 4), (5, 1, 2), (8, 8, 2)]))
def test_roundtrip_any_chromosome(tmp_path_factory, preset, seed, size):
    cfg = MachineConfig(size, preset)
    segs = random_chromosomes(cfg, 1, seed, seed_probability=0.5)[0]
    c = Chromosome(segs, size, preset)
    d = tmp_path_factory.mktemp("rt")
    for ext in ("json", "npz"):
        c.save(d / f"c.{ext}")
        back = Chromosome.load(d / f"c.{ext}")
        assert np.array_equal(back.check_config(cfg), segs)


@pytest.mark.parametrize("size, shown", [([8.5, 8, 8], "[8.5, 8, 8]"), ([True, 8, 8], "[true, 8, 8]"),
                                         ("8x8x8", '"8x8x8"'), ([8, 8], "[8, 8]"), (512, "512")])
def test_load_refuses_a_size_that_is_not_three_integers(tmp_path, chrom, size, shown):
    # [8.5, 8, 8] used to run as 8x8x8, [true, 8, 8] as 1x8x8, "8x8x8" gave int()'s message
    p = tmp_path / "c.json"
    chrom.save(p)
    doc = json.loads(p.read_text())
    doc["size"] = size
    p.write_text(json.dumps(doc))
    with pytest.raises(FileFormatError) as e:
        Chromosome.load(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: 'size' must be a list of three positive integers like [8, 8, 8], not {shown}")
    assert "int()" not in msg and "\n" not in msg


def test_load_refuses_a_segment_beyond_any_width(tmp_path, chrom):
    p = tmp_path / "c.json"
    chrom.save(p)
    doc = json.loads(p.read_text())
    doc["segments"][3] = 2 ** 70                     # numpy's int64 used to overflow
    p.write_text(json.dumps(doc))
    with pytest.raises(ChromosomeError, match=r"segment 3 has value 1180591620717411303424"):
        Chromosome.load(p)


def test_constructor_refuses_fractional_and_boolean_sizes():
    with pytest.raises(ConfigError, match="chromosome size must be three positive integers"):
        Chromosome(np.zeros(512, np.uint16), (8.5, 8, 8))
    with pytest.raises(ConfigError, match="chromosome size must be three positive integers"):
        Chromosome(np.zeros(64, np.uint16), (True, 8, 8))


def test_the_largest_chromosomes_fit_the_file_limits_and_a_larger_file_is_refused(tmp_path):
    import json
    from machine.chromosome import (CHROMOSOME_JSON_BYTES, CHROMOSOME_NPZ_BYTES, FORMAT,
                                    FORMAT_VERSION, JSON_SEGMENT_LIMIT)
    from machine.geometry import MAX_CELLS
    size = (128, 128, 64)
    assert size[0] * size[1] * size[2] == MAX_CELLS
    # the largest box, written by the toolkit, loads
    segs = np.full(MAX_CELLS, (1 << 13) - 1, np.uint16)
    for name in ("big.json", "big.npz"):
        Chromosome(segs, size, "codi-1bit").save(tmp_path / name, info={"generation": 7})
        assert np.array_equal(Chromosome.load(tmp_path / name).segments, segs)
    # ... and written by hand, pretty-printed, every segment the widest value the reader
    # takes (refused as no segment value, but only once read), it is within the limit
    doc = {"format": FORMAT, "version": FORMAT_VERSION, "size": list(size), "preset": "codi-1bit",
           "segments": [JSON_SEGMENT_LIMIT - 1] * MAX_CELLS}
    assert len(json.dumps(doc, indent=8)) <= CHROMOSOME_JSON_BYTES
    wide = tmp_path / "wide.npz"
    np.savez(wide, segments=np.zeros(MAX_CELLS, np.int64), meta=np.array(json.dumps(doc | {"segments": 0})))
    assert wide.stat().st_size <= CHROMOSOME_NPZ_BYTES
    for name, limit in (("huge.json", CHROMOSOME_JSON_BYTES), ("huge.npz", CHROMOSOME_NPZ_BYTES)):
        with open(tmp_path / name, "wb") as f:
            f.truncate(limit + 1)                         # sparse: nothing to read
        with pytest.raises(FileFormatError, match=rf"{name} is {limit + 1} bytes, more than a "
                                                  rf"chromosome file can be \({limit}\)"):
            Chromosome.load(tmp_path / name)
