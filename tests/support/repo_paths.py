"""Paths of the repository's committed data, for tests wherever they live in the tree."""

import pathlib

REPO = pathlib.Path(__file__).resolve().parents[2]
#: the committed golden vectors (emulator/sim_vectors/, package data of emulator)
VECTORS = str(REPO / "emulator" / "sim_vectors")
#: the example brain (examples/brains/: loop3.json, its hub's chromosome and its inputs)
BRAINS = REPO / "examples" / "brains"
