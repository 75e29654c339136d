"""A run folder is the same, byte for byte, as the one an earlier version of the toolkit wrote.

``tests/data/run_seed5_digests.json`` holds the SHA-256 of every file of a short ``cbm
evolve`` run (its command is in the file) as written by the commit the file names, before
the code was restructured: a restructuring that changes any result, any file's encoding or
any figure changes a digest.  Only ``timing.jsonl`` (wall-clock seconds) is left out.  The
figures (PNG, GIF) are compared when matplotlib and Pillow are the releases that drew them
(another release may encode the same picture differently); their presence always.
"""

import hashlib
import json
import os
import pathlib

import matplotlib
import PIL

from host.commands.cli import main as cbm

DIGESTS = pathlib.Path(__file__).resolve().parents[2] / "data" / "run_seed5_digests.json"
IMAGES = (".png", ".gif")


def _digests(folder):
    out = {}
    for root, _, files in os.walk(folder):
        for f in files:
            p = pathlib.Path(root) / f
            rel = p.relative_to(folder).as_posix()
            if rel != "timing.jsonl":
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def test_a_short_run_is_byte_identical_to_the_recorded_one(tmp_path):
    ref = json.loads(DIGESTS.read_text())
    out = tmp_path / "run"
    assert cbm([*ref["command"], "--out", str(out)]) == 0
    got = _digests(out)
    assert sorted(got) == sorted(ref["sha256"])
    same_libraries = ref["image_libraries"] == {"matplotlib": matplotlib.__version__,
                                                "pillow": PIL.__version__}
    for name, digest in ref["sha256"].items():
        if name.endswith(IMAGES) and not same_libraries:
            continue
        assert got[name] == digest, f"{name} differs from the recorded run"
