"""A run folder is the same, byte for byte, as the one an earlier version of the toolkit wrote.

Each ``tests/data/run_*_digests.json`` holds the SHA-256 of every file of a ``cbm evolve``
run (its command is in the file) as written by the commit the file names
(``tests/support/run_digests.py`` made them): a change that alters any result, any file's
encoding or any figure changes a digest.  ``run_seed5`` was recorded before the contract
layer was restructured (a short run, 150 samples); ``run_seed0`` (the default parameters
but 1500 samples, 4 individuals, 2 generations) and ``run_default_seed0`` (the default
experiment, slow) before the speed work of issue 22.  Only ``timing.jsonl`` (wall-clock
seconds) is left out.  The figures (PNG, GIF) are compared when matplotlib and Pillow are
the releases that drew them (another release may encode the same picture differently);
their presence always.
"""

import json
import pathlib

import matplotlib
import PIL
import pytest

from host.commands.cli import main as cbm
from run_digests import digests

DATA = pathlib.Path(__file__).resolve().parents[2] / "data"
IMAGES = (".png", ".gif")


@pytest.mark.parametrize("name", ["run_seed5", "run_seed0",
                                  pytest.param("run_default_seed0", marks=pytest.mark.slow)])
def test_a_run_is_byte_identical_to_the_recorded_one(tmp_path, name):
    ref = json.loads((DATA / f"{name}_digests.json").read_text())
    out = tmp_path / "run"
    assert cbm([*ref["command"], "--out", str(out)]) == 0
    got = digests(out)
    assert sorted(got) == sorted(ref["sha256"])
    same_libraries = ref["image_libraries"] == {"matplotlib": matplotlib.__version__,
                                                "pillow": PIL.__version__}
    for file, digest in ref["sha256"].items():
        if file.endswith(IMAGES) and not same_libraries:
            continue
        assert got[file] == digest, f"{file} differs from the recorded run"
