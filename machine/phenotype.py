"""The phenotype: per-cell state (type, gate, acc, sig) and its packed memory word.

Packed word (the layout of the gateware's phenotype memory and of ``sim_vectors``):
bits 0..1 type, 2..4 gate, 5..6 sig (two's complement), 7.. acc (two's complement,
``acc_bits`` wide).  With the default 5-bit accumulator a word is 12 bits.
"""

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from .errors import InputError

__all__ = ["CellType", "BLANK", "NEURON", "AXON", "DENDRITE", "TYPE_NAMES", "Phenotype",
           "word_bits", "pack_words", "unpack_words"]


class CellType(IntEnum):
    """A cell's type: the 2-bit ``type`` field of the state word."""

    BLANK = 0
    NEURON = 1
    AXON = 2
    DENDRITE = 3


#: the types as plain ints, for array code and compiled kernels (compile-time constants)
BLANK, NEURON, AXON, DENDRITE = (int(t) for t in CellType)
TYPE_NAMES = tuple(t.name.lower() for t in CellType)
SIG_SHIFT = 5
ACC_SHIFT = 7


def word_bits(acc_bits=5):
    return ACC_SHIFT + acc_bits


def pack_words(type_, gate, acc, sig, acc_bits=5):
    """Packed state words (``uint16``) from the four fields."""
    t = np.asarray(type_, np.int64)
    g = np.asarray(gate, np.int64)
    a = np.asarray(acc, np.int64) & ((1 << acc_bits) - 1)
    s = np.asarray(sig, np.int64) & 3
    return (t | (g << 2) | (s << SIG_SHIFT) | (a << ACC_SHIFT)).astype(np.uint16)


def _signed(v, bits):
    v = v.astype(np.int16)
    return np.where(v >= (1 << (bits - 1)), v - (1 << bits), v).astype(np.int8)


def unpack_words(words, acc_bits=5):
    """``(type, gate, acc, sig)`` from packed words."""
    w = np.asarray(words, np.int64)
    if (w < 0).any() or (w >> word_bits(acc_bits)).any():
        raise InputError(f"state words must be {word_bits(acc_bits)}-bit values")
    t = (w & 3).astype(np.uint8)
    g = ((w >> 2) & 7).astype(np.uint8)
    s = _signed((w >> SIG_SHIFT) & 3, 2)
    a = _signed((w >> ACC_SHIFT) & ((1 << acc_bits) - 1), acc_bits)
    return t, g, a, s


@dataclass
class Phenotype:
    """State of ``B`` modules: four ``(B, N)`` arrays in raster order."""

    type: np.ndarray
    gate: np.ndarray
    acc: np.ndarray
    sig: np.ndarray

    @property
    def n_modules(self):
        return self.type.shape[0]

    @property
    def n_cells(self):
        return self.type.shape[1]

    def module(self, b):
        """Module ``b`` alone, as a batch of one."""
        return Phenotype(self.type[b:b + 1].copy(), self.gate[b:b + 1].copy(),
                         self.acc[b:b + 1].copy(), self.sig[b:b + 1].copy())

    def select(self, keep):
        return Phenotype(self.type[keep], self.gate[keep], self.acc[keep], self.sig[keep])

    @classmethod
    def concat(cls, parts):
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                     ("type", "gate", "acc", "sig")))

    def words(self, acc_bits=5):
        return pack_words(self.type, self.gate, self.acc, self.sig, acc_bits)

    @classmethod
    def from_words(cls, words, acc_bits=5):
        w = np.asarray(words)
        if w.ndim == 1:
            w = w[None]
        return cls(*unpack_words(w, acc_bits))

    def counts(self):
        """Per-module ``{"neurons", "axons", "dendrites", "blank"}`` counts, ``(B,)`` each."""
        return {name + ("s" if name != "blank" else ""): (self.type == k).sum(axis=1)
                for k, name in enumerate(TYPE_NAMES)}

    def grid(self, field="type", b=0, size=None):
        """One field of module ``b`` as a ``(Z, Y, X)`` array (``size`` = (X, Y, Z))."""
        X, Y, Z = size
        return getattr(self, field)[b].reshape(Z, Y, X)

    def __eq__(self, other):
        return isinstance(other, Phenotype) and all(
            np.array_equal(getattr(self, f), getattr(other, f)) for f in ("type", "gate", "acc", "sig"))

    def copy(self):
        return Phenotype(self.type.copy(), self.gate.copy(), self.acc.copy(), self.sig.copy())
