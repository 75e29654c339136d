"""Hand-worked growth cases shared by test_growth and test_local_rule.

Each expected cell is (type, gate, tick index on which it grows; -1 = the initial neuron),
worked out by hand from shared/spec/codi-model.md.
"""

from emu_spec import NEURON, AXON, DENDRITE, E, W, N, S, T, B, bit

# Box 9x9x9, neuron at (4,4,4) with G = 8 (gate 8 mod 6 = 2, +y).  Axons toward +y and -y,
# dendrites toward +x, -x, +z, -z; then each trail follows its own cells' growth masks.
LONE_SIZE = (9, 9, 9)
LONE_SEGMENTS = {
    (4, 4, 4): (8, 1),            # neuron, gate 2
    (4, 5, 4): (bit(N), 0),       # +y axon continues north
    (4, 6, 4): (bit(N), 0),
    (4, 7, 4): (bit(E), 0),       # ... then turns east
    (4, 3, 4): (bit(S), 0),       # -y axon continues south once
    (5, 4, 4): (bit(E, N), 0),    # +x dendrite branches east and north
    (4, 4, 5): (bit(T), 0),       # +z dendrite continues up twice
    (4, 4, 6): (bit(T), 0),
}
# cell: (type, gate, tick index at which it grows; -1 = initial)
LONE_EXPECTED = {
    (4, 4, 4): (NEURON, 2, -1),
    (4, 5, 4): (AXON, S, 0), (4, 6, 4): (AXON, S, 1), (4, 7, 4): (AXON, S, 2),
    (5, 7, 4): (AXON, W, 3),
    (4, 3, 4): (AXON, N, 0), (4, 2, 4): (AXON, N, 1),
    (5, 4, 4): (DENDRITE, W, 0), (6, 4, 4): (DENDRITE, W, 1), (5, 5, 4): (DENDRITE, S, 1),
    (3, 4, 4): (DENDRITE, E, 0),
    (4, 4, 5): (DENDRITE, B, 0), (4, 4, 6): (DENDRITE, B, 1), (4, 4, 7): (DENDRITE, B, 2),
    (4, 4, 3): (DENDRITE, T, 0),
}


# Box 12x12x4 (wraps in x and y, seed lattice x%4 = y%4 = 0, z%2 = 0), neuron at (4,4,2) with
# G = 6 (gate 0, +x).  One axon (+x) grows on ticks 0, 1, 2 of each period; the five
# dendrites appear on tick 3 of the first period and continue only on ticks 3, 7, 11, ...
CODI_SIZE = (12, 12, 4)
CODI_SEGMENTS = {
    (4, 4, 2): (6, 1, 0b101010),
    (5, 4, 2): (bit(E), 0), (6, 4, 2): (bit(E), 0), (7, 4, 2): (bit(E), 0),
    (8, 4, 2): (bit(E), 0),
    (4, 5, 2): (bit(N), 0), (4, 6, 2): (bit(N), 0),
}
CODI_EXPECTED = {
    (4, 4, 2): (NEURON, E, -1),
    (5, 4, 2): (AXON, W, 0), (6, 4, 2): (AXON, W, 1), (7, 4, 2): (AXON, W, 2),
    (8, 4, 2): (AXON, W, 4), (9, 4, 2): (AXON, W, 5),
    (3, 4, 2): (DENDRITE, E, 3), (4, 5, 2): (DENDRITE, S, 3), (4, 3, 2): (DENDRITE, N, 3),
    (4, 4, 3): (DENDRITE, B, 3), (4, 4, 1): (DENDRITE, T, 3),
    (4, 6, 2): (DENDRITE, S, 7), (4, 7, 2): (DENDRITE, S, 11),
}
