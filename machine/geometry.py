"""The 3-D cell box: directions, raster order, neighbours and boundaries.

Cell index in raster order is ``i = x + X*(y + Y*z)`` (x fastest).  Directions are numbered
``0:+x (E) 1:-x (W) 2:+y (N) 3:-y (S) 4:+z (T) 5:-z (B)`` and ``opp(d) = d ^ 1``.
"""

import re
from enum import IntEnum

import numpy as np

from .errors import ConfigError

__all__ = ["Direction", "E", "W", "N", "S", "T", "B", "DIR_NAMES", "DIR_VECTORS", "opp", "Box",
           "parse_size", "MAX_CELLS"]


class Direction(IntEnum):
    """The six directions of a cell's neighbours (``opp(d) = d ^ 1``)."""

    E = 0       # +x
    W = 1       # -x
    N = 2       # +y
    S = 3       # -y
    T = 4       # +z
    B = 5       # -z


#: the directions as plain ints, for array code
E, W, N, S, T, B = (int(d) for d in Direction)
DIR_NAMES = tuple(d.name for d in Direction)
DIR_VECTORS = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
#: largest box the toolkit accepts (the CBM's module was 24**3 = 13,824 cells)
MAX_CELLS = 1 << 20


def opp(d: int) -> int:
    return d ^ 1


def parse_size(size, name="size"):
    """``(X, Y, Z)`` from ``"8x8x8"``, a sequence of three ints, or a single int (a cube)."""
    if isinstance(size, str):
        m = re.fullmatch(r"\s*(-?\d+)\s*[xX×]\s*(-?\d+)\s*[xX×]\s*(-?\d+)\s*", size)
        if m:
            size = tuple(int(v) for v in m.groups())
        elif re.fullmatch(r"\s*-?\d+\s*", size):
            size = (int(size),) * 3
        else:
            raise ConfigError(f"{name} must look like 8x8x8, not {size!r}")
    elif isinstance(size, (int, np.integer)) and not isinstance(size, bool):
        size = (int(size),) * 3
    try:
        size = tuple(size)
    except TypeError:
        raise ConfigError(f"{name} must be three positive integers, not {size!r}") from None
    if len(size) != 3 or any(isinstance(v, bool) or not isinstance(v, (int, np.integer)) for v in size):
        raise ConfigError(f"{name} must be three positive integers, not {size!r}")
    size = tuple(int(v) for v in size)
    if any(v <= 0 for v in size):
        raise ConfigError(f"{name} must be positive in every dimension, not {'x'.join(map(str, size))}")
    if size[0] * size[1] * size[2] > MAX_CELLS:
        raise ConfigError(f"{name} {'x'.join(map(str, size))} has more than {MAX_CELLS} cells")
    return size


class Box:
    """A box of ``X x Y x Z`` cells with closed or wrapped x and y boundaries."""

    def __init__(self, size, wrap=(False, False, False)):
        self._size = parse_size(size)
        wrap = tuple(bool(w) for w in wrap)
        if len(wrap) != 3 or wrap[2]:
            raise ConfigError("wrap must be (wrap_x, wrap_y, False): z is always closed")
        self._wrap = wrap

    @property
    def size(self):
        return self._size

    @property
    def wrap(self):
        return self._wrap

    @property
    def X(self):
        return self._size[0]

    @property
    def Y(self):
        return self._size[1]

    @property
    def Z(self):
        return self._size[2]

    @property
    def n_cells(self):
        return self.X * self.Y * self.Z

    def __repr__(self):
        w = "".join(a for a, f in zip("xy", self._wrap) if f)
        return f"Box({self.X}x{self.Y}x{self.Z}{', wrap ' + w if w else ''})"

    def __eq__(self, other):
        return isinstance(other, Box) and self._size == other._size and self._wrap == other._wrap

    def __hash__(self):
        return hash((self._size, self._wrap))

    def index(self, x, y, z):
        return x + self.X * (y + self.Y * z)

    def coords(self, i):
        """``(x, y, z)`` of cell index ``i`` (array or int)."""
        return i % self.X, (i // self.X) % self.Y, i // (self.X * self.Y)

    def contains(self, cell) -> bool:
        x, y, z = cell
        return 0 <= x < self.X and 0 <= y < self.Y and 0 <= z < self.Z

    def coord_arrays(self):
        """Three ``(N,)`` arrays x, y, z in raster order."""
        return self.coords(np.arange(self.n_cells))

    def neighbour_table(self):
        """``(N, 6)`` int array: index of ``nbr(c, d)``, or -1 outside a closed boundary."""
        x, y, z = self.coord_arrays()
        size = self._size
        out = np.empty((self.n_cells, 6), np.int64)
        for d, vec in enumerate(DIR_VECTORS):
            c = [x + vec[0], y + vec[1], z + vec[2]]
            inside = np.ones(self.n_cells, bool)
            for a in range(3):
                if self._wrap[a]:
                    c[a] = c[a] % size[a]
                else:
                    inside &= (c[a] >= 0) & (c[a] < size[a])
            out[:, d] = np.where(inside, self.index(*c), -1)
        return out

    def shift_terms(self):
        """The neighbour relation as flat shifts, for the batched model.

        Returns a list of ``(d, delta, mask)``: for every cell c with ``mask[c]`` true,
        ``nbr(c, d) = c + delta``.  ``mask`` is ``None`` when it holds for every cell whose
        neighbour lies inside (closed axes are then handled by the caller masking emissions
        toward the outside).  Wrapped axes give two terms per direction (inside and across
        the wrap), each with an explicit mask.
        """
        x, y, z = self.coord_arrays()
        pos = (x, y, z)
        stride = (1, self.X, self.X * self.Y)
        terms = []
        for d, vec in enumerate(DIR_VECTORS):
            a = d // 2
            step = vec[a]
            delta = step * stride[a]
            if not self._wrap[a]:
                terms.append((d, delta, None))
                continue
            edge = (pos[a] == self._size[a] - 1) if step > 0 else (pos[a] == 0)
            wrap_delta = delta - step * self._size[a] * stride[a]
            if (~edge).any():
                terms.append((d, delta, ~edge))
            terms.append((d, wrap_delta, edge))
        return terms

    def outside_mask(self):
        """``(N,)`` uint8: bit d set where ``nbr(c, d)`` lies outside a closed boundary."""
        x, y, z = self.coord_arrays()
        pos = (x, y, z)
        m = np.zeros(self.n_cells, np.uint8)
        for d, vec in enumerate(DIR_VECTORS):
            a = d // 2
            if self._wrap[a]:
                continue
            edge = (pos[a] == self._size[a] - 1) if vec[a] > 0 else (pos[a] == 0)
            m |= (edge.astype(np.uint8) << d)
        return m
