"""A grown brain on disk: every module's state after growth, in one ``cbm-brain-state`` file.

``cbm brain grow`` writes it, ``cbm brain run --state`` starts from it instead of growing
again (a brain of many large modules takes a while to grow).  It is an ``.npz`` (never
loaded with pickle) holding a JSON ``meta`` (format, version, the brain's digest, the module
names, each module's growth ticks and whether it reached a fixed point) and ``words``: every
module's packed phenotype words (``machine.phenotype``) one after the other in module order.
The digest (SHA-256 of the brain's canonical JSON, chromosomes inline) ties the state to the
brain it was grown from: a state of another brain, or of an edited one, is refused.
"""

import hashlib
import json

import numpy as np

from .brain import Brain
from .errors import FileFormatError
from .files import npz_bytes, read_npz, write_npz
from .phenotype import Phenotype, word_bits
from .results import GrowthResult

__all__ = ["FORMAT", "VERSION", "brain_digest", "save_brain_state", "load_brain_state"]

FORMAT = "cbm-brain-state"
VERSION = 1


def brain_digest(brain: Brain):
    """SHA-256 (hex) of the brain's canonical JSON: modules, chromosomes, connections, I/O."""
    text = json.dumps(brain.to_dict(inline=True), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def save_brain_state(path, brain: Brain, growth):
    """Write ``growth`` (one ``GrowthResult`` of one module per module, in order) as the
    state of ``brain`` (atomically)."""
    if len(growth) != len(brain.modules):
        raise ValueError(f"{len(growth)} growth results for {len(brain.modules)} modules")
    words = np.concatenate([g.phenotype.words(m.config.preset.acc_bits).reshape(-1)
                            for g, m in zip(growth, brain.modules)]).astype(np.uint16)
    meta = {"format": FORMAT, "version": VERSION, "brain": brain_digest(brain),
            "modules": list(brain.module_names),
            "ticks": [int(g.ticks[0]) for g in growth],
            "stable": [bool(g.stable[0]) for g in growth]}
    write_npz(path, meta, words=words)


def load_brain_state(path, brain: Brain):
    """The per-module ``GrowthResult`` list of a state file written for ``brain``; one
    ``FileFormatError`` line naming the file for anything else."""
    cells = sum(m.config.n_cells for m in brain.modules)
    meta, arrays = read_npz(path, "brain state", ["words"],
                            limit=npz_bytes(cells * 2, meta=4096 + 256 * len(brain.modules)))
    if meta.get("format") != FORMAT:
        raise FileFormatError(f"{path} is not a brain state file (format is not {FORMAT!r})")
    if meta.get("version") != VERSION:
        raise FileFormatError(f"{path}: unsupported brain state version {meta.get('version')!r} "
                              f"(this toolkit reads version {VERSION})")
    if meta.get("brain") != brain_digest(brain):
        raise FileFormatError(f"{path} was grown from another brain (or this brain was edited "
                              f"since): grow it again with cbm brain grow")
    n = len(brain.modules)
    ticks, stable = meta.get("ticks"), meta.get("stable")
    if meta.get("modules") != list(brain.module_names) or not isinstance(ticks, list) \
            or not isinstance(stable, list) or len(ticks) != n or len(stable) != n \
            or not all(isinstance(t, int) and not isinstance(t, bool) and t >= 0 for t in ticks) \
            or not all(isinstance(s, bool) for s in stable):
        raise FileFormatError(f"{path}: its module list, ticks or stable flags do not fit the brain")
    words = arrays["words"]
    if words.dtype.kind not in "ui" or words.shape != (cells,):
        raise FileFormatError(f"{path}: 'words' must be {cells} integers, one per cell of the brain")
    out, at = [], 0
    for k, m in enumerate(brain.modules):
        N, bits = m.config.n_cells, m.config.preset.acc_bits
        w = words[at:at + N].astype(np.int64)
        at += N
        if (w < 0).any() or (w >> word_bits(bits)).any():
            raise FileFormatError(f"{path}: module {m.name!r}'s words are not {word_bits(bits)}-bit "
                                  f"state words")
        ph = Phenotype.from_words(w[None], bits)
        if (ph.gate > 5).any():
            raise FileFormatError(f"{path}: module {m.name!r} holds a gate beyond 5")
        out.append(GrowthResult(ph, np.array([ticks[k]], np.int64), np.array([stable[k]])))
    return out
