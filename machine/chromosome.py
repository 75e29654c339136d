"""The genotype: one segment per cell, in raster order.

Segment layout (``shared/spec/codi-model.md``): bits 0..5 growth mask G, bit 6 neuron seed NS,
bits 7..12 sign mask S (codi-1bit only).  Arrays of segments are ``uint16`` with the cell axis
last, so ``(N,)`` is one chromosome and ``(B, N)`` a population.
"""

import json
import os
from dataclasses import dataclass

import numpy as np

from .config import MachineConfig
from .errors import ChromosomeError, ConfigError, FileFormatError
from .checks import check_int, check_probability
from .files import json_bytes, npz_bytes, read_json, read_npz, write_json, write_npz
from .geometry import MAX_CELLS, parse_size
from .presets import get_preset

__all__ = ["GROWTH_MASK", "NS_BIT", "SIGN_SHIFT", "pack_segments", "unpack_segments",
           "random_chromosomes", "validate_segments", "seed_lattice_mask", "Chromosome",
           "FORMAT", "FORMAT_VERSION", "JSON_SEGMENT_LIMIT", "CHROMOSOME_JSON_BYTES",
           "CHROMOSOME_NPZ_BYTES"]

GROWTH_MASK = 0x3F
NS_BIT = 6
SIGN_SHIFT = 7
FORMAT = "cbm-chromosome"
FORMAT_VERSION = 1
#: a value in a chromosome .json from here up is no segment value (the reader says so)
JSON_SEGMENT_LIMIT = 1 << 31
#: the most bytes a chromosome .json can take: one segment for every cell of the largest
#: box (``MAX_CELLS``), each as many digits as the largest value the reader takes, and the
#: header (format, version, size, preset, info)
CHROMOSOME_JSON_BYTES = json_bytes(MAX_CELLS, len(str(JSON_SEGMENT_LIMIT - 1)))
#: ... a chromosome .npz: the segments of the largest box as 8-byte integers (the widest
#: integers an array holds) and the JSON meta
CHROMOSOME_NPZ_BYTES = npz_bytes(MAX_CELLS * np.dtype(np.int64).itemsize)


def pack_segments(growth, ns, sign=0):
    """Segments from growth masks, seed bits and sign masks (broadcasting arrays)."""
    growth = np.asarray(growth, np.uint16)
    ns = np.asarray(ns, np.uint16)
    sign = np.asarray(sign, np.uint16)
    if (growth > GROWTH_MASK).any() or (sign > GROWTH_MASK).any() or (ns > 1).any():
        raise ChromosomeError("growth and sign masks must be 6-bit values and ns 0 or 1")
    return growth | (ns << NS_BIT) | (sign << SIGN_SHIFT)


def unpack_segments(segments):
    """``(growth, ns, sign)`` arrays from segments."""
    s = np.asarray(segments, np.uint16)
    return s & GROWTH_MASK, (s >> NS_BIT) & 1, (s >> SIGN_SHIFT) & GROWTH_MASK


def seed_lattice_mask(config: MachineConfig):
    """``(N,)`` bool: the cells where a neuron may be seeded."""
    sx, sy, sz = config.preset.seed_lattice
    x, y, z = config.box.coord_arrays()
    return (x % sx == 0) & (y % sy == 0) & (z % sz == 0)


def random_chromosomes(config: MachineConfig, n, rng, growth_bit_probability=None,
                       seed_probability=None, excitatory_probability=None):
    """``(n, N)`` random segments.

    Each growth bit is set with ``growth_bit_probability``; the NS bit with
    ``seed_probability`` on seed-lattice cells (always clear elsewhere); each sign bit (when
    the preset has them) with ``excitatory_probability``.  Defaults come from the preset.
    ``rng`` is a ``numpy.random.Generator`` or an integer seed.
    """
    p = config.preset
    pg = p.growth_bit_probability if growth_bit_probability is None else growth_bit_probability
    ps = p.seed_probability if seed_probability is None else seed_probability
    pe = p.excitatory_probability if excitatory_probability is None else excitatory_probability
    pg, ps, pe = (check_probability(v, name, ChromosomeError) for name, v in (
        ("growth_bit_probability", pg), ("seed_probability", ps), ("excitatory_probability", pe)))
    n = check_int(n, "number of chromosomes", lo=0, error=ChromosomeError)
    rng = np.random.default_rng(rng)
    N = config.n_cells
    weights = (1 << np.arange(6, dtype=np.uint16)).astype(np.uint16)
    growth = ((rng.random((n, N, 6)) < pg).astype(np.uint16) * weights).sum(-1, dtype=np.uint16)
    ns = ((rng.random((n, N)) < ps) & seed_lattice_mask(config)).astype(np.uint16)
    if p.sign_mask:
        sign = ((rng.random((n, N, 6)) < pe).astype(np.uint16) * weights).sum(-1, dtype=np.uint16)
    else:
        sign = np.zeros((n, N), np.uint16)
    return pack_segments(growth, ns, sign)


def validate_segments(segments, config: MachineConfig, batched=None):
    """Check a chromosome (``(N,)``) or population (``(B, N)``) against a configuration.

    Returns the segments as a ``uint16`` array.  ``batched`` forces the expected rank.
    """
    try:
        a = np.asarray(segments)
    except Exception:
        raise ChromosomeError("chromosome must be an array of integer segments") from None
    if a.dtype == object or not (np.issubdtype(a.dtype, np.integer) or a.dtype == bool):
        raise ChromosomeError(f"chromosome segments must be integers, not {a.dtype}")
    if batched is True and a.ndim != 2 or batched is False and a.ndim != 1 or a.ndim not in (1, 2):
        want = {True: "(modules, cells)", False: "(cells,)", None: "(cells,) or (modules, cells)"}[batched]
        raise ChromosomeError(f"chromosome array must have shape {want}, not {a.shape}")
    N = config.n_cells
    if a.shape[-1] != N:
        X, Y, Z = config.size
        raise ChromosomeError(
            f"chromosome has {a.shape[-1]} segments but the {X}x{Y}x{Z} box has {N} cells")
    bits = config.preset.segment_bits
    if a.size and (a.min() < 0 or a.max() >= (1 << bits)):
        flat = a.reshape(-1, N)
        bad = np.argwhere((flat < 0) | (flat >= (1 << bits)))[0]
        raise ChromosomeError(
            f"segment {int(bad[1])} has value {int(flat[tuple(bad)])}, wider than the "
            f"segment width of {bits} bits for preset {config.preset.name!r}")
    return a.astype(np.uint16)


@dataclass
class Chromosome:
    """One chromosome with the box size and preset it was made for."""

    segments: np.ndarray
    size: tuple
    preset: str = "cho-song"

    def __post_init__(self):
        self.size = parse_size(self.size, "chromosome size")
        preset = get_preset(self.preset)
        self.preset = preset.name
        self.segments = validate_segments(self.segments, MachineConfig(self.size, preset), batched=False)

    @property
    def segment_bits(self):
        return get_preset(self.preset).segment_bits

    def check_config(self, config: MachineConfig):
        """Refuse to run this chromosome on a configuration it was not made for."""
        if tuple(config.size) != self.size:
            a, b = "x".join(map(str, self.size)), "x".join(map(str, config.size))
            raise ChromosomeError(f"chromosome is for a {a} box but the configuration size is {b}")
        if config.preset.segment_bits != self.segment_bits or config.preset.name != self.preset:
            raise ChromosomeError(
                f"chromosome is for preset {self.preset!r} but the configuration preset is "
                f"{config.preset.name!r}")
        return self.segments

    # files ---------------------------------------------------------------------------
    def to_json_dict(self):
        return {"format": FORMAT, "version": FORMAT_VERSION, "preset": self.preset,
                "size": list(self.size), "segment_bits": self.segment_bits,
                "segments": [int(v) for v in self.segments]}

    def save(self, path, info=None):
        """Write ``.json`` (text) or ``.npz``; the extension picks the format.

        ``info`` is an optional JSON-able mapping stored with the chromosome (for example
        the fitness and generation of an evolved individual); readers ignore it.
        """
        path = os.fspath(path)
        doc = self.to_json_dict()
        if info:
            doc["info"] = info
        if path.endswith(".npz"):
            write_npz(path, {k: v for k, v in doc.items() if k != "segments"}, segments=self.segments)
        else:
            write_json(path, doc)

    @classmethod
    def load(cls, path):
        """Read a chromosome file written by ``save``; errors name the problem."""
        path = os.fspath(path)
        if path.endswith(".npz"):
            meta, arrays = read_npz(path, "chromosome", ["segments"], limit=CHROMOSOME_NPZ_BYTES)
            segments = arrays["segments"]
        else:
            meta = read_json(path, "chromosome", limit=CHROMOSOME_JSON_BYTES)
            if meta.get("format") != FORMAT:
                raise FileFormatError(f"{path} is not a chromosome file (format is not {FORMAT!r})")
            segments = meta.get("segments")
            if not isinstance(segments, list) or not all(
                    isinstance(v, int) and not isinstance(v, bool) for v in segments):
                raise FileFormatError(f"{path}: 'segments' must be a list of integers")
            wide = next((k for k, v in enumerate(segments) if not 0 <= v < JSON_SEGMENT_LIMIT), None)
            if wide is not None:
                raise ChromosomeError(f"{path}: segment {wide} has value {_brief(segments[wide])}, "
                                      f"not a segment value")
            segments = np.array(segments, np.int64)
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise FileFormatError(f"{path} is not a chromosome file (format is not {FORMAT!r})")
        if not _is_int(meta.get("version")) or meta.get("version") != FORMAT_VERSION:
            raise FileFormatError(
                f"{path}: unsupported chromosome format version {_brief(meta.get('version'))} "
                f"(this toolkit reads version {FORMAT_VERSION})")
        for key in ("preset", "size"):
            if key not in meta:
                raise FileFormatError(f"{path}: chromosome file lacks {key!r}")
        size = meta["size"]
        if not isinstance(size, list) or len(size) != 3 or not all(_is_int(v) for v in size):
            hint = " (write it as a list, [8, 8, 8])" if isinstance(size, str) else ""
            raise FileFormatError(f"{path}: 'size' must be a list of three positive integers "
                                  f"like [8, 8, 8], not {_brief(size)}{hint}")
        if not isinstance(meta["preset"], str):
            raise FileFormatError(f"{path}: 'preset' must be a preset name, not {_brief(meta['preset'])}")
        bits = meta.get("segment_bits")
        if bits is not None and not _is_int(bits):
            raise FileFormatError(f"{path}: 'segment_bits' must be an integer, not {_brief(bits)}")
        try:
            chrom = cls(segments, size, meta["preset"])
        except (ChromosomeError, ConfigError) as e:
            raise ChromosomeError(f"{path}: {e}") from None
        if meta.get("segment_bits", chrom.segment_bits) != chrom.segment_bits:
            raise ChromosomeError(
                f"{path}: segment_bits {meta['segment_bits']} does not match preset {chrom.preset!r}")
        return chrom


def _is_int(v):
    return isinstance(v, int) and not isinstance(v, bool)


def _brief(v, limit=40):
    """``v`` as JSON text (as the file spells it), cut short for an error message."""
    try:
        text = json.dumps(v)
    except (TypeError, ValueError):
        text = repr(v)
    return text if len(text) <= limit else text[:limit - 3] + "..."
