"""A brain: many CoDi modules, the connections between them, its sensors and its motors.

The CBM's run mode as data (``shared/spec/brain.md``, ``docs/brain.md``).  A ``Brain`` is
read once from a ``cbm-brain`` file (``Brain.load``) or a mapping (``Brain.from_dict``),
validated as a whole there (every name resolved, every cell and channel checked, every
chromosome read and matched to its module) and then passed on as a value: the runners
(``emulator.brain``, ``engine.brain``) take it as it is.

Semantics of one brain step (the same for every runner, so the order in which modules run,
how many run at once, or paging cannot change a bit):

- every module runs ``steps`` signaling steps (one burst) with one drive per input cell,
  held for the burst;
- the drive of an input cell fed by a connection comes from the source channel's value (its
  burst sum) in the *previous* brain step (0 at brain step 0): ``spike`` (default, the
  CBM's 1-bit trains) gives ``level`` (default 1) if that value is above 0, else 0;
  ``clamp`` gives the value clamped to ``0..drive_max`` of the receiving module;
- an input cell fed by an external input takes that input's drive for this brain step;
  an input cell nobody feeds gets 0;
- one input cell has at most one source (two are refused); feedback loops, a module's
  channel feeding its own inputs included, are allowed: every module sees only the
  previous step's values.
"""

import json
import os
import re
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from .checks import check_choice, check_int
from .chromosome import Chromosome, validate_segments
from .config import MachineConfig
from .errors import CbmError, ChromosomeError, ConfigError, FileFormatError, InputError
from .files import json_bytes, read_json, write_atomic
from .presets import PRESETS

__all__ = ["Brain", "BrainModule", "config_groups", "Connection", "ExternalInput", "ExternalOutput", "DriveMode",
           "BrainTrace", "FORMAT", "FORMAT_VERSION", "INPUTS_FORMAT", "INPUTS_FORMAT_VERSION",
           "MAX_STEPS", "BRAIN_JSON_BYTES", "INPUTS_JSON_BYTES"]

FORMAT = "cbm-brain"
FORMAT_VERSION = 1
#: the external inputs' drives per brain step, as ``cbm brain run --inputs`` reads them
INPUTS_FORMAT = "cbm-brain-inputs"
INPUTS_FORMAT_VERSION = 1
#: the most signaling steps one brain step may take
MAX_STEPS = 1 << 16
#: the most numbers a brain file holds (inline segments, cells, indices): a brain larger
#: than this names its chromosomes as files (``.npz`` for large ones)
BRAIN_VALUES = 1 << 22
BRAIN_JSON_BYTES = json_bytes(BRAIN_VALUES)
#: ... an inputs file: its drive values
INPUTS_JSON_BYTES = json_bytes(BRAIN_VALUES)
#: module, channel, input and output names: short identifiers (they appear in file names,
#: data files and one-line error messages)
NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_-]{0,63}")

_KEYS = {"format", "version", "description", "steps", "modules", "connections", "inputs", "outputs"}
_CONFIG_KEYS = {"size", "preset", "input_cells", "channels", "channel_names", "max_growth_ticks",
                "drive_max", "neuron_activity"}


class DriveMode(StrEnum):
    """How a connection turns its source channel's value into the destination's drive."""

    SPIKE = "spike"       # level if the value is above 0, else 0 (a 1-bit train)
    CLAMP = "clamp"       # the value clamped to 0..drive_max


@dataclass(frozen=True, eq=False)
class BrainModule:
    """One module: its name, configuration, chromosome segments ``(N,)`` (read-only) and
    the chromosome file as the brain file names it (None: inline segments)."""

    name: str
    config: MachineConfig
    segments: np.ndarray
    chromosome: str | None = None

    def __post_init__(self):
        if not isinstance(self.config, MachineConfig):
            raise ConfigError(f"module {self.name!r}: config must be a MachineConfig")
        try:
            segs = validate_segments(self.segments, self.config, batched=False)
        except ChromosomeError as e:
            raise ChromosomeError(f"module {self.name!r}: {e}") from None
        segs.setflags(write=False)
        object.__setattr__(self, "segments", segs)


@dataclass(frozen=True)
class Connection:
    """Channel ``channel`` of module ``source`` drives input ``input`` of module ``target``
    (indices into ``Brain.modules``, the module's channels and its input cells)."""

    source: int
    channel: int
    target: int
    input: int
    mode: DriveMode = DriveMode.SPIKE
    level: int = 1

    def __post_init__(self):
        object.__setattr__(self, "mode", check_choice(self.mode, DriveMode, "connection mode"))


@dataclass(frozen=True)
class ExternalInput:
    """A sensor: one drive per brain step into each ``(module, input)`` of ``targets``."""

    name: str
    targets: tuple


@dataclass(frozen=True)
class ExternalOutput:
    """A motor: the value of channel ``channel`` of module ``module`` per brain step."""

    name: str
    module: int
    channel: int


@dataclass(frozen=True)
class BrainTrace:
    """What running a brain gives: ``outputs`` ``(T, n_outputs)``, each external output's
    channel value per brain step, and, when asked for, ``channels``: per module
    ``(T, n_channels)``, every channel's value per brain step."""

    outputs: np.ndarray
    channels: tuple | None = None

    @classmethod
    def of(cls, brain, flat, channels=False):
        """The trace of ``brain`` from ``flat`` ``(T, brain.n_channels_total)``, every
        module's channels per brain step side by side; ``channels``: keep them per module."""
        per = None
        if channels:
            per = tuple(flat[:, o:o + m.config.n_channels].copy()
                        for o, m in zip(brain.channel_offsets, brain.modules))
        return cls(flat[:, brain.output_channels].copy(), per)


def _cell_text(c):
    return "(" + ", ".join(str(v) for v in c) + ")"


class Brain:
    """A validated brain.  Build it with ``from_dict`` / ``load`` (or from its parts: the
    constructor checks the whole again, so no invalid brain exists)."""

    def __init__(self, modules, connections=(), inputs=(), outputs=(), steps=1, description=""):
        self.modules = tuple(modules)
        self.connections = tuple(connections)
        self.inputs = tuple(inputs)
        self.outputs = tuple(outputs)
        self.steps = check_int(steps, "steps", 1, MAX_STEPS)
        if not isinstance(description, str):
            raise ConfigError("description must be a text")
        self.description = description
        self._check()
        offsets = np.cumsum([0] + [m.config.n_channels for m in self.modules])
        #: where each module's channels start in the flat vector of every channel's value
        self.channel_offsets = tuple(int(v) for v in offsets[:-1])
        self.n_channels_total = int(offsets[-1])

    # --- the whole brain's checks ---------------------------------------------------------
    def _check(self):
        if not self.modules:
            raise ConfigError("a brain needs at least one module")
        for kind, items in (("module", self.modules), ("external input", self.inputs),
                            ("external output", self.outputs)):
            seen = set()
            for it in items:
                if not isinstance(it.name, str) or not NAME_RE.fullmatch(it.name):
                    raise ConfigError(f"{kind} name {it.name!r} is not a name (letters, digits, "
                                      f"'_' and '-', starting with a letter or '_', at most 64)")
                if it.name in seen:
                    raise ConfigError(f"two {kind}s are named {it.name!r}")
                seen.add(it.name)
        for m in self.modules:
            names = m.config.channel_names
            for n in names:
                if not NAME_RE.fullmatch(n):
                    raise ConfigError(f"module {m.name!r}: channel name {n!r} is not a name "
                                      f"(letters, digits, '_' and '-', starting with a letter or '_')")
            dup = next((n for n in names if names.count(n) > 1), None)
            if dup is not None:
                raise ConfigError(f"module {m.name!r}: two channels are named {dup!r}")
        sources = {}                      # (module, input) -> what feeds it
        for k, c in enumerate(self.connections):
            what = f"connections[{k}] ({self._describe(c)})"
            self._check_channel(c.source, c.channel, what)
            self._check_input(c.target, c.input, what)
            check_int(c.level, f"{what}: level", 0, self.modules[c.target].config.drive_max)
            self._one_source(sources, (c.target, c.input), what)
        for inp in self.inputs:
            what = f"external input {inp.name!r}"
            if not inp.targets:
                raise ConfigError(f"{what} feeds no input cell")
            for t in inp.targets:
                self._check_input(t[0], t[1], what)
                self._one_source(sources, tuple(t), what)
        for out in self.outputs:
            self._check_channel(out.module, out.channel, f"external output {out.name!r}")

    def _module(self, m, what):
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or not 0 <= m < len(self.modules):
            raise ConfigError(f"{what}: no module {m!r}")
        return self.modules[m]

    def _check_channel(self, m, ch, what):
        mod = self._module(m, what)
        if isinstance(ch, bool) or not isinstance(ch, (int, np.integer)) \
                or not 0 <= ch < mod.config.n_channels:
            raise ConfigError(f"{what}: module {mod.name!r} has no channel {ch!r}")

    def _check_input(self, m, i, what):
        mod = self._module(m, what)
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < mod.config.n_inputs:
            raise ConfigError(f"{what}: module {mod.name!r} has no input {i!r} "
                              f"(it has {mod.config.n_inputs} input cells)")

    def _one_source(self, sources, key, what):
        if key in sources:
            mod = self.modules[key[0]]
            cell = mod.config.input_cells[key[1]]
            raise ConfigError(f"input {key[1]} {_cell_text(cell)} of module {mod.name!r} has two "
                              f"sources: {sources[key]} and {what}")
        sources[key] = what

    def _describe(self, c):
        """``a.out -> b input 0`` (as far as the indices name something)."""
        def name(m):
            return self.modules[m].name if isinstance(m, int) and 0 <= m < len(self.modules) else f"#{m}"

        def chan(m, ch):
            try:
                return self.modules[m].config.channel_names[ch]
            except (IndexError, TypeError):
                return f"#{ch}"
        return f"{name(c.source)}.{chan(c.source, c.channel)} -> {name(c.target)} input {c.input}"

    # --- lookups ----------------------------------------------------------------------------
    @property
    def module_names(self):
        return tuple(m.name for m in self.modules)

    @property
    def input_names(self):
        return tuple(i.name for i in self.inputs)

    @property
    def output_names(self):
        return tuple(o.name for o in self.outputs)

    def describe(self, connection):
        """A connection in words: ``a.out -> b input 0``."""
        return self._describe(connection)

    def input_drive_max(self, k):
        """The largest drive external input ``k`` may give (the least ``drive_max`` of the
        modules it feeds)."""
        return min(self.modules[m].config.drive_max for m, _ in self.inputs[k].targets)

    @property
    def output_channels(self):
        """Each external output's index in the flat vector of every channel's value."""
        return np.array([self.channel_offsets[o.module] + o.channel for o in self.outputs], np.int64)

    # --- external input drives ------------------------------------------------------------
    def check_inputs(self, inputs, n_steps):
        """The external inputs' drives for ``n_steps`` brain steps, ``(n_steps, n_inputs)``
        ``int16``, from ``None`` (all 0), an array of that shape, or a mapping from input
        name to one drive (every step) or a list of at least ``n_steps`` drives (the first
        ``n_steps`` are used); an input the mapping leaves out is 0.  Each drive is an
        integer in ``0..drive_max`` of every module the input feeds (``InputError``)."""
        n_steps = check_int(n_steps, "brain steps", lo=0, error=InputError)
        K = len(self.inputs)
        out = np.zeros((n_steps, K), np.int16)
        if inputs is None:
            return out
        if isinstance(inputs, dict):
            known = {n: k for k, n in enumerate(self.input_names)}
            for name, values in inputs.items():
                if name not in known:
                    raise InputError(f"the brain has no external input {_brief(name)} (its inputs: "
                                     f"{', '.join(self.input_names) or 'none'})")
                k = known[name]
                if isinstance(values, list):
                    if len(values) < n_steps:
                        raise InputError(f"external input {name!r} gives {len(values)} drives, "
                                         f"fewer than the {n_steps} brain steps")
                    values = values[:n_steps]
                else:
                    values = [values] * n_steps
                hi = self.input_drive_max(k)
                for t, v in enumerate(values):
                    out[t, k] = check_int(v, f"external input {name!r} drive {t}", 0, hi, InputError)
            return out
        try:
            a = np.asarray(inputs)
        except Exception:
            raise InputError("external inputs must be a mapping or an array") from None
        if a.shape != (n_steps, K) or not (np.issubdtype(a.dtype, np.integer) or a.size == 0):
            raise InputError(f"external inputs must be ({n_steps}, {K}) integers, not "
                             f"{a.shape} {a.dtype}")
        for k in range(K):
            col = a[:, k]
            hi = self.input_drive_max(k)
            if col.size and (col.min() < 0 or col.max() > hi):
                raise InputError(f"external input {self.inputs[k].name!r} drives must lie in "
                                 f"0..{hi}")
        out[...] = a
        return out

    def load_inputs(self, path, n_steps):
        """``check_inputs`` of a ``cbm-brain-inputs`` file: ``{"format": "cbm-brain-inputs",
        "version": 1, "inputs": {NAME: drive or [drive per brain step, ...]}}``."""
        path = os.fspath(path)
        d = read_json(path, "brain inputs", limit=INPUTS_JSON_BYTES, unique_keys=True)
        try:
            _check_header(d, INPUTS_FORMAT, INPUTS_FORMAT_VERSION, "brain inputs")
            unknown = sorted(set(d) - {"format", "version", "inputs", "description"})
            if unknown:
                raise FileFormatError(f"unknown field {unknown[0]!r}")
            inputs = d.get("inputs", {})
            if not isinstance(inputs, dict):
                raise FileFormatError("'inputs' must map input names to drives")
            return self.check_inputs(inputs, n_steps)
        except CbmError as e:
            raise type(e)(f"{path}: {e}") from None

    # --- files ------------------------------------------------------------------------------
    @classmethod
    def load(cls, path):
        """Read and validate a ``cbm-brain`` file and every chromosome file it names
        (relative to the brain file's folder)."""
        path = os.fspath(path)
        d = read_json(path, "brain", limit=BRAIN_JSON_BYTES, unique_keys=True)
        return cls.from_dict(d, base=os.path.dirname(os.path.abspath(path)), source=path)

    @classmethod
    def from_dict(cls, d, base=None, source="brain"):
        """A brain from its file's mapping; chromosome files are read relative to ``base``
        (default: the current folder).  Every error is one line starting ``SOURCE: ``."""
        try:
            return _Reader(d, base, source).brain()
        except CbmError as e:
            raise type(e)(f"{source}: {e}") from None

    def to_dict(self, inline=False):
        """The file's mapping; chromosomes that came from files are named again (relative
        to the brain file they were read with) unless ``inline``."""
        mods = []
        for m in self.modules:
            cfg = m.config.to_dict()
            p = m.config.preset
            if PRESETS.get(p.name) == p:
                cfg["preset"] = p.name
            entry = {"name": m.name, **cfg}
            if m.chromosome is not None and not inline:
                entry["chromosome"] = m.chromosome
            else:
                entry["chromosome"] = {"segments": [int(v) for v in m.segments]}
            mods.append(entry)

        def inp(m, i):
            return {"module": self.modules[m].name, "input": int(i)}

        def chan(m, ch):
            return {"module": self.modules[m].name, "channel": self.modules[m].config.channel_names[ch]}
        conns = []
        for c in self.connections:
            e = {"from": chan(c.source, c.channel), "to": inp(c.target, c.input)}
            if c.mode is not DriveMode.SPIKE:
                e["mode"] = c.mode.value
            if c.level != 1:
                e["level"] = c.level
            conns.append(e)
        d = {"format": FORMAT, "version": FORMAT_VERSION}
        if self.description:
            d["description"] = self.description
        d.update({"steps": self.steps, "modules": mods, "connections": conns,
                  "inputs": [{"name": i.name, "to": [inp(m, k) for m, k in i.targets]} for i in self.inputs],
                  "outputs": [{"name": o.name, "from": chan(o.module, o.channel)} for o in self.outputs]})
        return d

    def save(self, path, inline=False):
        """Write the brain file (atomically; same brain, same bytes): one line per field,
        each list of numbers (a cell, a chromosome's segments) on one line."""
        write_atomic(path, _json_text(self.to_dict(inline)) + "\n")

    def __eq__(self, other):
        return isinstance(other, Brain) and self.to_dict(True) == other.to_dict(True)

    def __repr__(self):
        return (f"Brain({len(self.modules)} modules, {len(self.connections)} connections, "
                f"{len(self.inputs)} inputs, {len(self.outputs)} outputs, steps={self.steps})")


def config_groups(brain: Brain):
    """The brain's modules grouped by equal configuration: ``[(config, [module index])]``,
    in order of each group's first module (one engine batch, one gateware machine each)."""
    groups = {}
    for m, mod in enumerate(brain.modules):
        key = json.dumps(mod.config.to_dict(), sort_keys=True)
        groups.setdefault(key, (mod.config, []))[1].append(m)
    return list(groups.values())


def _check_header(d, fmt, version, what):
    """Refuse a mapping of another format or version (the caller names the file)."""
    if d.get("format") != fmt:
        raise FileFormatError(f"not {'an' if what[0] in 'aeiou' else 'a'} {what} file "
                              f"(format is not {fmt!r})")
    v = d.get("version")
    if isinstance(v, bool) or not isinstance(v, int) or v != version:
        newer = "a newer version, " if isinstance(v, int) and not isinstance(v, bool) and v > version else ""
        raise FileFormatError(f"unsupported {what} format version {str(v)[:20]} "
                              f"({newer}this toolkit reads version {version})")


class _Reader:
    """Turns a brain file's mapping into a ``Brain``: types, names and references, each
    error naming the module, connection or external input at fault."""

    def __init__(self, d, base, source):
        self.d = d
        self.base = base
        self.source = source

    def brain(self):
        d = self.d
        if not isinstance(d, dict):
            raise FileFormatError("a brain must be a JSON object")
        _check_header(d, FORMAT, FORMAT_VERSION, "brain")
        unknown = sorted(set(d) - _KEYS)
        if unknown:
            raise FileFormatError(f"unknown field {unknown[0]!r} (a brain has: {', '.join(sorted(_KEYS))})")
        if "steps" not in d:
            raise FileFormatError("the brain lacks 'steps' (signaling steps per brain step)")
        steps = check_int(d["steps"], "'steps'", 1, MAX_STEPS)
        description = d.get("description", "")
        if not isinstance(description, str):
            raise FileFormatError("'description' must be a text")
        mods = self._list("modules", required=True)
        if not mods:
            raise ConfigError("'modules' is empty: a brain needs at least one module")
        self.modules = []
        self.index = {}
        for k, m in enumerate(mods):
            mod = self._module(k, m)
            if mod.name in self.index:
                raise ConfigError(f"modules[{k}]: two modules are named {mod.name!r}")
            self.index[mod.name] = k
            self.modules.append(mod)
        conns = [self._connection(k, c) for k, c in enumerate(self._list("connections"))]
        inputs = [self._input(k, i) for k, i in enumerate(self._list("inputs"))]
        outputs = [self._output(k, o) for k, o in enumerate(self._list("outputs"))]
        for kind, items in (("external inputs", inputs), ("external outputs", outputs)):
            names = [i.name for i in items]
            dup = next((n for n in names if names.count(n) > 1), None)
            if dup is not None:
                raise ConfigError(f"two {kind} are named {dup!r}")
        return Brain(self.modules, conns, inputs, outputs, steps, description)

    def _list(self, key, required=False):
        if key not in self.d:
            if required:
                raise FileFormatError(f"the brain lacks {key!r}")
            return []
        v = self.d[key]
        if not isinstance(v, list):
            raise FileFormatError(f"{key!r} must be a list, not {type(v).__name__}")
        return v

    def _name(self, v, what):
        if not isinstance(v, str) or not NAME_RE.fullmatch(v):
            raise ConfigError(f"{what}: name {_brief(v)} is not a name (letters, digits, '_' and '-', "
                              f"starting with a letter or '_', at most 64)")
        return v

    def _module(self, k, m):
        where = f"modules[{k}]"
        if not isinstance(m, dict):
            raise FileFormatError(f"{where} must be an object")
        if "name" not in m:
            raise FileFormatError(f"{where} lacks 'name'")
        name = self._name(m["name"], where)
        where = f"module {name!r}"
        unknown = sorted(set(m) - _CONFIG_KEYS - {"name", "chromosome"})
        if unknown:
            raise FileFormatError(f"{where}: unknown field {unknown[0]!r}")
        cfg = {key: v for key, v in m.items() if key in _CONFIG_KEYS}
        for key in ("input_cells", "channels", "channel_names"):
            if key in cfg and not isinstance(cfg[key], list):
                raise FileFormatError(f"{where}: {key!r} must be a list")
        for key in ("input_cells", "channels"):
            for j, c in enumerate(cfg.get(key, ())):
                if not isinstance(c, list):
                    raise FileFormatError(f"{where}: {key}[{j}] must be a list")
        try:
            config = MachineConfig.from_dict(cfg)
        except CbmError as e:
            raise ConfigError(f"{where}: {e}") from None
        except (TypeError, ValueError) as e:
            raise ConfigError(f"{where}: invalid configuration ({' '.join(str(e).split())[:120]})") from None
        if "chromosome" not in m:
            raise FileFormatError(f"{where} lacks 'chromosome' (a file name or {{\"segments\": [...]}})")
        chrom = m["chromosome"]
        if isinstance(chrom, str) and chrom:
            path = chrom if self.base is None else os.path.join(self.base, chrom)
            try:
                loaded = Chromosome.load(path)        # its errors name the file
            except CbmError as e:
                raise type(e)(f"{where}: {e}") from None
            try:
                segments = loaded.check_config(config)
            except CbmError as e:
                raise type(e)(f"{where}: {chrom}: {e}") from None
            return BrainModule(name, config, segments, chrom)
        if isinstance(chrom, dict) and set(chrom) == {"segments"}:
            segs = chrom["segments"]
            if not isinstance(segs, list) or not all(
                    isinstance(v, int) and not isinstance(v, bool) for v in segs):
                raise ChromosomeError(f"{where}: chromosome segments must be a list of integers")
            if any(not 0 <= v < 1 << 16 for v in segs):
                bad = next(j for j, v in enumerate(segs) if not 0 <= v < 1 << 16)
                raise ChromosomeError(f"{where}: chromosome segment {bad} has value {segs[bad]}, "
                                      f"not a segment value")
            try:
                segments = validate_segments(np.array(segs, np.int64), config, batched=False)
            except ChromosomeError as e:
                raise ChromosomeError(f"{where}: {e}") from None
            return BrainModule(name, config, segments, None)
        raise FileFormatError(f"{where}: 'chromosome' must be a file name or {{\"segments\": [...]}}")

    def _ref(self, r, what, kind):
        """``(module index, module)`` of a ``{"module": NAME, kind: ...}`` reference."""
        if not isinstance(r, dict) or set(r) != {"module", kind}:
            raise FileFormatError(f"{what} must be an object {{\"module\": NAME, \"{kind}\": ...}}")
        name = r["module"]
        if not isinstance(name, str) or name not in self.index:
            raise ConfigError(f"{what}: unknown module {_brief(name)} (the modules: "
                              f"{_some(self.index)})")
        m = self.index[name]
        return m, self.modules[m]

    def _channel(self, r, what):
        m, mod = self._ref(r, what, "channel")
        ch = r["channel"]
        names = mod.config.channel_names
        if not isinstance(ch, str) or ch not in names:
            raise ConfigError(f"{what}: module {mod.name!r} has no channel {_brief(ch)} (its channels: "
                              f"{_some(names)})")
        return m, names.index(ch)

    def _target(self, r, what):
        m, mod = self._ref(r, what, "input")
        i = r["input"]
        cfg = mod.config
        if isinstance(i, int) and not isinstance(i, bool):
            if not 0 <= i < cfg.n_inputs:
                raise ConfigError(f"{what}: module {mod.name!r} has no input {i} (it has "
                                  f"{cfg.n_inputs} input cells, 0..{cfg.n_inputs - 1})"
                                  if cfg.n_inputs else f"{what}: module {mod.name!r} has no input cells")
            return m, i
        if isinstance(i, list) and len(i) == 3 and all(isinstance(v, int) and not isinstance(v, bool) for v in i):
            c = tuple(i)
            if not cfg.box.contains(c):
                X, Y, Z = cfg.size
                raise ConfigError(f"{what}: cell {_cell_text(c)} is outside the {X}x{Y}x{Z} box "
                                  f"of module {mod.name!r}")
            if c not in cfg.input_cells:
                raise ConfigError(f"{what}: cell {_cell_text(c)} is not an input cell of module "
                                  f"{mod.name!r} (its input cells: "
                                  f"{_some([_cell_text(v) for v in cfg.input_cells])})")
            return m, cfg.input_cells.index(c)
        raise FileFormatError(f"{what}: 'input' must be an input index or an [x, y, z] cell, not {_brief(i)}")

    def _connection(self, k, c):
        what = f"connections[{k}]"
        if not isinstance(c, dict):
            raise FileFormatError(f"{what} must be an object")
        try:
            what = f"{what} ({c['from']['module']}.{c['from']['channel']} -> " \
                   f"{c['to']['module']} input {c['to']['input']})"
        except (KeyError, TypeError):
            pass
        unknown = sorted(set(c) - {"from", "to", "mode", "level"})
        if unknown:
            raise FileFormatError(f"{what}: unknown field {unknown[0]!r}")
        for key in ("from", "to"):
            if key not in c:
                raise FileFormatError(f"{what} lacks {key!r}")
        src, ch = self._channel(c["from"], f"{what} 'from'")
        dst, i = self._target(c["to"], f"{what} 'to'")
        mode = c.get("mode", "spike")
        if mode not in [m.value for m in DriveMode]:
            raise ConfigError(f"{what}: mode must be one of spike, clamp, not {_brief(mode)}")
        mode = DriveMode(mode)
        if "level" in c and mode is not DriveMode.SPIKE:
            raise ConfigError(f"{what}: 'level' is for mode spike only")
        hi = self.modules[dst].config.drive_max
        level = check_int(c.get("level", 1), f"{what}: level", 0, hi)
        return Connection(src, ch, dst, i, mode, level)

    def _input(self, k, d):
        what = f"inputs[{k}]"
        if not isinstance(d, dict) or set(d) != {"name", "to"}:
            raise FileFormatError(f"{what} must be an object {{\"name\": NAME, \"to\": [...]}}")
        name = self._name(d["name"], what)
        what = f"external input {name!r}"
        if not isinstance(d["to"], list) or not d["to"]:
            raise FileFormatError(f"{what}: 'to' must be a non-empty list of "
                                  f"{{\"module\": NAME, \"input\": ...}}")
        return ExternalInput(name, tuple(self._target(t, f"{what} to[{j}]") for j, t in enumerate(d["to"])))

    def _output(self, k, d):
        what = f"outputs[{k}]"
        if not isinstance(d, dict) or set(d) != {"name", "from"}:
            raise FileFormatError(f"{what} must be an object {{\"name\": NAME, \"from\": {{...}}}}")
        name = self._name(d["name"], what)
        m, ch = self._channel(d["from"], f"external output {name!r}")
        return ExternalOutput(name, m, ch)


def _has_mapping(v):
    return isinstance(v, dict) or isinstance(v, list) and any(_has_mapping(x) for x in v)


def _json_text(v, depth=0):
    """JSON text with objects one field a line, except short ones without objects inside,
    and lists without objects on one line."""
    pad = " " * depth
    if not _has_mapping(list(v.values()) if isinstance(v, dict) else v):
        short = json.dumps(v, separators=(", ", ": "))
        if not isinstance(v, dict) or len(short) <= 72:
            return short
    if isinstance(v, dict) and v:
        items = [f"{pad} {json.dumps(k)}: {_json_text(x, depth + 1)}" for k, x in v.items()]
        return "{\n" + ",\n".join(items) + f"\n{pad}}}"
    if isinstance(v, list) and v and _has_mapping(v):
        items = [f"{pad} {_json_text(x, depth + 1)}" for x in v]
        return "[\n" + ",\n".join(items) + f"\n{pad}]"
    return json.dumps(v, separators=(", ", ": "))


def _brief(v, limit=40):
    text = repr(v)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _some(names, limit=8):
    names = list(names)
    text = ", ".join(str(n) for n in names[:limit])
    return (text + f", ... ({len(names)} in all)" if len(names) > limit else text) or "none"
