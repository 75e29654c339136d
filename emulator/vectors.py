"""Golden simulation vectors: small stimulus/response cases that any simulator can replay.

A vector set is a folder with ``index.json`` and one sub-folder per case.  A case holds

- ``case.json``: the machine configuration, the growth result and the signaling bursts
  (drives in, channel sums out), with ``format``/``version`` fields;
- ``genotype.hex``: one chromosome segment per line, in raster order (``$readmemh``);
- ``growth.hex``: the packed phenotype word of every cell after every growth tick
  (tick 1 first, ``N`` lines per tick);
- ``signal.hex``: the packed phenotype word of every cell after every signaling step.

The full format is documented in ``emulator/sim_vectors/README.md``.  Files are written
deterministically (fixed seeds, sorted JSON keys, fixed formatting) so ``cbm vectors --out
DIR`` reproduces the committed ``emulator/sim_vectors/`` (package data, installed with the
package: ``packaged_vectors()``) byte for byte.
"""

import importlib.resources
import json
import os
import pathlib
from dataclasses import dataclass, field

import numpy as np

from machine.chromosome import random_chromosomes, pack_segments, validate_segments
from machine.config import MachineConfig
from machine.errors import CbmError, FileFormatError
from machine.files import json_bytes, read_bytes, read_json, write_atomic
from machine.geometry import MAX_CELLS
from .growth import grow
from machine.phenotype import word_bits
from machine.presets import get_preset
from .signaling import SignalState

__all__ = ["VectorCase", "Burst", "generate_cases", "write_vectors", "load_vectors", "load_case",
           "packaged_vectors", "PACKAGED_FOLDER",
           "check_case", "FORMAT", "FORMAT_VERSION"]

FORMAT = "cbm-vectors"
FORMAT_VERSION = 1
#: the most words a case's words file holds (a case with more growth ticks or signaling
#: steps is refused as implausible)
MAX_VECTOR_WORDS = 1 << 26
#: the most bytes a line of a words file takes: a 32-bit word's hex digits (``$readmemh``'s
#: widest) and a line end
HEX_LINE_BYTES = len(f"{(1 << 32) - 1:x}\r\n")
#: the most bytes a case.json takes: the configuration's cells (three coordinates each,
#: every cell of the largest box once as an input and once in a channel) and the bursts'
#: drives and channel sums (no more numbers than the words a signal file holds), each a
#: 32-bit number at most, and the header
CASE_FILE_BYTES = json_bytes(2 * 3 * MAX_CELLS + MAX_VECTOR_WORDS, len(str(-(1 << 31))))
#: the most cases an index lists (the toolkit's own set has 8) and the longest folder name
MAX_VECTOR_CASES = 1 << 16
NAME_BYTES = 255
#: the most bytes an index.json takes: the case names, quoted
INDEX_FILE_BYTES = json_bytes(MAX_VECTOR_CASES, NAME_BYTES + len('""'))


@dataclass
class Burst:
    steps: int
    drives: list            # one drive per input cell
    channels: list          # channel sums after the burst


@dataclass
class VectorCase:
    name: str
    description: str
    config: MachineConfig
    segments: np.ndarray            # (N,)
    growth_words: np.ndarray        # (ticks, N)
    ticks: int
    stable: bool
    bursts: list = field(default_factory=list)
    signal_words: np.ndarray = None  # (total steps, N)

    @property
    def total_steps(self):
        return sum(b.steps for b in self.bursts)


# --- generation ---------------------------------------------------------------------------

def _face_square(size, face, k):
    """Cells of a centred k x k square on a face ('x0', 'x1', 'y0', 'y1', 'z0', 'z1')."""
    X, Y, Z = size
    axis = "xyz".index(face[0])
    fixed = 0 if face[1] == "0" else size[axis] - 1
    others = [a for a in range(3) if a != axis]
    lo = [max(0, (size[a] - k) // 2) for a in others]
    cells = []
    for j in range(lo[1], min(size[others[1]], lo[1] + k)):
        for i in range(lo[0], min(size[others[0]], lo[0] + k)):
            c = [0, 0, 0]
            c[axis] = fixed
            c[others[0]] = i
            c[others[1]] = j
            cells.append(tuple(c))
    return cells


def _lone_neuron(cfg, cell, growth_mask, sign=0):
    N = cfg.n_cells
    growth = np.zeros(N, np.uint16)
    ns = np.zeros(N, np.uint16)
    i = cfg.box.index(*cell)
    growth[i] = growth_mask
    ns[i] = 1
    # trail cells forward growth along +x and +z so the structure is more than a star
    growth[(np.arange(N) % 3) == 0] |= 0b010001
    return pack_segments(growth, ns, sign)


def _active_io(cfg, segments, rng, n_channels):
    """Input cells and channels placed on the grown structure, so the case is lively.

    Inputs: every neuron plus a few other cells (whose drives must be ignored); channels:
    random non-blank cells, each channel holding at least one neuron when there is one.
    """
    ph = grow(cfg, segments[None]).phenotype
    t = ph.type[0]
    box = cfg.box
    cells = lambda idx: [tuple(int(v) for v in box.coords(int(i))) for i in sorted(idx)]
    neurons = np.flatnonzero(t == 1)
    others = np.flatnonzero(t != 1)
    extra = rng.choice(others, size=min(len(others), max(2, len(neurons) // 2)), replace=False)
    inputs = cells(np.concatenate([neurons, extra]))
    grown = np.flatnonzero(t != 0)
    chans = []
    for k in range(n_channels):
        pick = list(rng.choice(grown, size=min(len(grown), 5), replace=False))
        if len(neurons):
            n = int(rng.choice(neurons))
            if n not in pick:
                pick[0] = n
        chans.append(cells(pick))
    return cfg.replace(input_cells=inputs, channels=chans)


def _case_specs():
    """The fixed list of cases: (name, description, config, segments-maker, seed, layout).

    ``layout`` is ``"active"`` to place inputs and channels on the grown structure, or
    ``"fixed"`` to keep the configuration's own.
    """
    specs = []
    rnd = lambda p: (lambda c, r: random_chromosomes(c, 1, r, seed_probability=p)[0])
    specs.append(("cho-song-4x4x4", "cho-song, closed 4x4x4 cube",
                  MachineConfig((4, 4, 4), "cho-song"), rnd(0.12), 101, ("active", 2)))
    specs.append(("cho-song-6x4x5", "cho-song, closed non-cube 6x4x5",
                  MachineConfig((6, 4, 5), "cho-song"), rnd(0.08), 201, ("active", 3)))
    size = (8, 8, 8)
    inputs = []
    for face in ("x0", "x1", "y0", "y1"):
        inputs += _face_square(size, face, 6)
    cfg = MachineConfig(size, "cho-song", input_cells=inputs,
                        channels=[_face_square(size, "z1", 2), _face_square(size, "z0", 2)],
                        channel_names=["left", "right"])
    specs.append(("cho-song-8x8x8-faces", "cho-song 8x8x8 with the robot experiment's face "
                  "input squares and top/bottom output channels", cfg, rnd(0.08), 301, ("fixed", 0)))
    wrap = get_preset("cho-song").replace(name="cho-song-wrap", wrap_x=True, wrap_y=True)
    specs.append(("cho-song-wrap-6x6x3", "cho-song rule with x and y wrapped (a preset variant)",
                  MachineConfig((6, 6, 3), wrap), rnd(0.1), 401, ("active", 2)))
    specs.append(("codi-1bit-8x8x4", "codi-1bit (x, y wrapped, seed lattice 4/4/2, 4-tick growth period)",
                  MachineConfig((8, 8, 4), "codi-1bit"), rnd(0.9), 501, ("active", 2)))
    dense = get_preset("codi-1bit").replace(name="codi-1bit-dense", seed_lattice=(2, 1, 2))
    specs.append(("codi-1bit-5x3x4", "codi-1bit variant with a denser seed lattice (2, 1, 2) on an "
                  "odd non-cube, wrapped", MachineConfig((5, 3, 4), dense), rnd(0.8), 601, ("active", 1)))
    specs.append(("cho-song-tick-limit", "cho-song 6x6x6 whose growth is cut off by "
                  "max_growth_ticks = 3 (not stable)",
                  MachineConfig((6, 6, 6), "cho-song", max_growth_ticks=3), rnd(0.05), 801, ("active", 2)))
    cfg = MachineConfig((8, 8, 4), "codi-1bit", input_cells=[(4, 4, 2)], channels=[[(5, 4, 2), (6, 4, 2)]])
    specs.append(("codi-1bit-lone-neuron", "one codi-1bit neuron at (4, 4, 2), gate +x, "
                  "driven every step", cfg,
                  lambda c, r: _lone_neuron(c, (4, 4, 2), 0b110110, sign=0b111111), 701, ("fixed", 0)))
    return specs


def _burst_plan(cfg, rng, total_steps=40):
    """Bursts of 1..5 steps with fresh random drives each, ``total_steps`` steps in all."""
    plan = []
    left = total_steps
    while left > 0:
        k = int(min(left, rng.choice([1, 1, 1, 2, 3, 5])))
        drives = rng.integers(0, min(3, cfg.drive_max) + 1, cfg.n_inputs)
        drives[rng.random(cfg.n_inputs) < 0.4] = 0
        plan.append((k, [int(v) for v in drives]))
        left -= k
    return plan


def run_case(name, description, config, segments, plan):
    """Run the golden model on one case and record every tick and step."""
    segments = validate_segments(segments, config, batched=False)
    words = []
    acc_bits = config.preset.acc_bits
    res = grow(config, segments[None], on_tick=lambda t, p: words.append(p.words(acc_bits)[0]))
    ticks = int(res.ticks[0])
    growth_words = np.array(words[:ticks], np.uint16).reshape(ticks, config.n_cells)
    st = SignalState(config, res.phenotype, segments[None])
    bursts, sig_words = [], []
    for k, drives in plan:
        st.set_drives(np.array([drives]))
        rows = np.zeros(config.n_channels, np.int64)
        for _ in range(k):
            st.step()
            ph = st.phenotype()
            sig_words.append(ph.words(acc_bits)[0])
            for c in range(config.n_channels):
                rows[c] += int(ph.sig[0, config.channel_indices(c)].sum())
        bursts.append(Burst(k, list(drives), [int(v) for v in rows]))
    return VectorCase(name, description, config, segments, growth_words, ticks, bool(res.stable[0]),
                      bursts, np.array(sig_words, np.uint16).reshape(-1, config.n_cells))


def generate_cases():
    """The golden cases, computed by the emulator from fixed seeds.

    Where a case's channels stay silent for a chromosome, the next seed is tried (up to
    20), so that every case exercises the channel sums.
    """
    cases = []
    for name, desc, cfg, make, seed, (layout, n_channels) in _case_specs():
        for attempt in range(20):
            rng = np.random.default_rng(seed + 1000 * attempt)
            segs = make(cfg, rng)
            c = _active_io(cfg, segs, rng, n_channels) if layout == "active" else cfg
            case = run_case(name, desc, c, segs, _burst_plan(c, rng))
            if any(any(b.channels) for b in case.bursts):
                break
        cases.append(case)
    return cases


# --- files ----------------------------------------------------------------------------

def _hex_lines(values, width_bits):
    digits = (width_bits + 3) // 4
    return "".join(f"{int(v):0{digits}x}\n" for v in np.asarray(values).ravel())


def _json_text(obj):
    return json.dumps(obj, indent=1, sort_keys=True) + "\n"


def write_case(case: VectorCase, folder):
    os.makedirs(folder, exist_ok=True)
    cfg = case.config
    wbits = word_bits(cfg.preset.acc_bits)
    meta = {
        "format": FORMAT, "version": FORMAT_VERSION, "name": case.name,
        "description": case.description, "config": cfg.to_dict(),
        "cells": cfg.n_cells, "segment_bits": cfg.preset.segment_bits, "word_bits": wbits,
        "genotype_file": "genotype.hex",
        "growth": {"ticks": case.ticks, "stable": case.stable, "words_file": "growth.hex"},
        "signal": {"steps": case.total_steps, "words_file": "signal.hex",
                   "bursts": [{"steps": b.steps, "drives": b.drives, "channels": b.channels}
                              for b in case.bursts]},
    }
    files = {
        "case.json": _json_text(meta),
        "genotype.hex": _hex_lines(case.segments, cfg.preset.segment_bits),
        "growth.hex": _hex_lines(case.growth_words, wbits),
        "signal.hex": _hex_lines(case.signal_words, wbits),
    }
    for fname, text in files.items():
        write_atomic(os.path.join(folder, fname), text)


def write_vectors(out_dir, cases=None):
    """Write every case and ``index.json`` (last) into ``out_dir``; returns the case names.

    Every file is written atomically, so an interrupted write leaves each file old or new.
    """
    cases = generate_cases() if cases is None else cases
    os.makedirs(out_dir, exist_ok=True)
    for case in cases:
        write_case(case, os.path.join(out_dir, case.name))
    index = {"format": FORMAT, "version": FORMAT_VERSION, "cases": [c.name for c in cases]}
    write_atomic(os.path.join(out_dir, "index.json"), _json_text(index))
    return [c.name for c in cases]


#: the package data folder of the toolkit's own golden vectors (``emulator/sim_vectors/``)
PACKAGED_FOLDER = "sim_vectors"


def packaged_vectors():
    """The folder of the toolkit's own golden vectors, package data of ``emulator``
    (``emulator/sim_vectors/``, installed with it), wherever the command is run from; a
    ``FileFormatError`` when the installation lacks them."""
    folder = importlib.resources.files(__package__).joinpath(PACKAGED_FOLDER)
    index = folder.joinpath("index.json")
    if not isinstance(folder, pathlib.Path) or not index.is_file():
        # not installed as files (say, a zip import) or installed without its package data
        raise FileFormatError(f"the toolkit's golden vectors are not installed (no {index}); "
                              f"give the vector folder with --out DIR")
    return str(folder)


def _read_hex(path, count, width_bits, what, source="case.json"):
    if not os.path.lexists(path):
        raise FileFormatError(f"{path}: {what} file is missing")
    data = read_bytes(path, what, limit=count * HEX_LINE_BYTES)
    try:
        lines = data.decode("ascii").split()
        if any(not all(c in "0123456789abcdefABCDEF" for c in v) for v in lines):
            raise ValueError
        vals = np.array([int(v, 16) for v in lines], np.int64) if lines else np.zeros(0, np.int64)
    except (ValueError, UnicodeDecodeError, OverflowError):
        raise FileFormatError(f"{path}: {what} file holds a line that is not a hex number") from None
    if vals.size != count:
        raise FileFormatError(f"{path}: {what} file has {vals.size} values, {source} expects {count}")
    if vals.size and (vals.min() < 0 or vals.max() >= 1 << width_bits):
        raise FileFormatError(f"{path}: {what} file holds a value wider than {width_bits} bits")
    return vals.astype(np.uint16)


def _read_meta(path, what):
    """A vector JSON file (case or index) with the right format and version."""
    if not os.path.lexists(path):
        raise FileFormatError(f"{path}: vector {what} is missing")
    limit = CASE_FILE_BYTES if what == "case" else INDEX_FILE_BYTES
    meta = read_json(path, f"vector {what}", limit=limit)
    if meta.get("format") != FORMAT:
        raise FileFormatError(f"{path}: not a vector {what} (format is not {FORMAT!r})")
    v = meta.get("version")
    if not isinstance(v, int) or isinstance(v, bool) or v != FORMAT_VERSION:
        raise FileFormatError(f"{path}: unsupported vector format version {v!r}")
    return meta


def _field(d, key, kind, where):
    """``d[key]`` checked to be of ``kind`` ("int" >= 0, "bool", "str", "list", "dict")."""
    if not isinstance(d, dict):
        raise FileFormatError(f"{where} must be an object")
    if key not in d:
        raise FileFormatError(f"missing field {key!r}")
    v = d[key]
    ok = {"int": isinstance(v, int) and not isinstance(v, bool) and v >= 0,
          "bool": isinstance(v, bool), "str": isinstance(v, str),
          "list": isinstance(v, list), "dict": isinstance(v, dict)}[kind]
    if not ok:
        want = {"int": "a non-negative integer", "bool": "true or false", "str": "a string",
                "list": "a list", "dict": "an object"}[kind]
        raise FileFormatError(f"{where}.{key} must be {want}, not {json.dumps(v)[:40]}")
    return v


def _ints(v, where):
    if not isinstance(v, list) or not all(isinstance(x, int) and not isinstance(x, bool) for x in v):
        raise FileFormatError(f"{where} must be a list of integers")
    return list(v)


def _file_name(d, key, default, where):
    name = d.get(key, default)
    if not isinstance(name, str) or not name or os.path.basename(name) != name or name in (".", ".."):
        raise FileFormatError(f"{where}.{key} must be a file name in the case folder, not {name!r}")
    return name


def load_case(folder) -> VectorCase:
    """Read one case folder; every problem raises ``FileFormatError`` naming the file."""
    path = os.path.join(folder, "case.json")
    meta = _read_meta(path, "case")
    try:
        name = _field(meta, "name", "str", "case")
        desc = meta.get("description", "")
        if not isinstance(desc, str):
            raise FileFormatError("case.description must be a string")
        if not isinstance(meta.get("config"), dict):
            raise FileFormatError("missing field 'config'" if "config" not in meta else
                                  "case.config must be an object")
        cfg = MachineConfig.from_dict(meta["config"])
        g = _field(meta, "growth", "dict", "case")
        s = _field(meta, "signal", "dict", "case")
        ticks, stable = _field(g, "ticks", "int", "growth"), _field(g, "stable", "bool", "growth")
        bursts = []
        for k, b in enumerate(_field(s, "bursts", "list", "signal")):
            w = f"signal.bursts[{k}]"
            bursts.append(Burst(_field(b, "steps", "int", w), _ints(_field(b, "drives", "list", w), f"{w}.drives"),
                                _ints(_field(b, "channels", "list", w), f"{w}.channels")))
        files = (_file_name(meta, "genotype_file", "genotype.hex", "case"),
                 _file_name(g, "words_file", "growth.hex", "growth"),
                 _file_name(s, "words_file", "signal.hex", "signal"))
    except FileFormatError as e:
        raise FileFormatError(f"{path}: {e}") from None
    except (TypeError, ValueError, CbmError) as e:
        raise FileFormatError(f"{path}: {' '.join(str(e).split())[:160]}") from None
    for b in bursts:
        if len(b.drives) != cfg.n_inputs or len(b.channels) != cfg.n_channels:
            raise FileFormatError(f"{path}: a burst's drives or channels do not match the configuration")
    N = cfg.n_cells
    wbits = word_bits(cfg.preset.acc_bits)
    if ticks * N > MAX_VECTOR_WORDS or sum(b.steps for b in bursts) * N > MAX_VECTOR_WORDS:
        raise FileFormatError(f"{path}: implausibly many growth ticks or signaling steps")
    segs = _read_hex(os.path.join(folder, files[0]), N, cfg.preset.segment_bits, "genotype")
    gw = _read_hex(os.path.join(folder, files[1]), ticks * N, wbits, "growth")
    steps = sum(b.steps for b in bursts)
    sw = _read_hex(os.path.join(folder, files[2]), steps * N, wbits, "signal")
    return VectorCase(name, desc, cfg, segs, gw.reshape(ticks, N), ticks, stable, bursts,
                      sw.reshape(steps, N))


def load_vectors(folder):
    """All cases listed in ``folder/index.json``."""
    if not os.path.isdir(folder):
        raise FileFormatError(f"vector folder {folder} does not exist")
    path = os.path.join(folder, "index.json")
    index = _read_meta(path, "index")
    cases = index.get("cases")
    if not isinstance(cases, list) or not all(
            isinstance(c, str) and c and os.path.basename(c) == c and c not in (".", "..") for c in cases):
        raise FileFormatError(f"{path}: not a vector index (no list of case folder names)")
    return [load_case(os.path.join(folder, name)) for name in cases]


def check_case(case: VectorCase):
    """Replay a case on the emulator; returns a list of mismatch descriptions (empty = pass)."""
    plan = [(b.steps, b.drives) for b in case.bursts]
    got = run_case(case.name, case.description, case.config, case.segments, plan)
    problems = []
    if got.ticks != case.ticks or got.stable != case.stable:
        problems.append(f"growth took {got.ticks} ticks (stable={got.stable}), expected "
                        f"{case.ticks} (stable={case.stable})")
    else:
        bad = np.argwhere(got.growth_words != case.growth_words)
        if bad.size:
            t, c = bad[0]
            problems.append(f"after growth tick {t + 1}, cell {c} differs")
    bad = np.argwhere(got.signal_words != case.signal_words) if got.signal_words.shape == case.signal_words.shape else [[0, 0]]
    if len(bad):
        s, c = bad[0]
        problems.append(f"after signaling step {s + 1}, cell {c} differs")
    for k, (a, b) in enumerate(zip(got.bursts, case.bursts)):
        if a.channels != b.channels:
            problems.append(f"burst {k}: channels {a.channels}, expected {b.channels}")
            break
    return problems
