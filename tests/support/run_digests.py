"""Record the SHA-256 of every file of a ``cbm evolve`` run, for ``tests/host/evolution/
test_run_bytes.py``: the run folder later code must write byte for byte.

    python tests/support/run_digests.py OUT.json "MADE_BY" -- EVOLVE-ARGS...

runs ``cbm evolve EVOLVE-ARGS --out <a temporary folder>`` with this checkout's code and
writes ``OUT.json`` (the command, who made it, the image libraries that drew the figures,
the digests; ``timing.jsonl``, wall-clock seconds, left out).  Only for recording what an
earlier version wrote, before a change that must not change it, or deliberately after one
that must.
"""

import hashlib
import json
import os
import pathlib
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2]))

#: files a run writes whose bytes are not results
UNRECORDED = ("timing.jsonl",)


def digests(folder):
    """``{relative path: sha256}`` of every file under ``folder`` but ``UNRECORDED``."""
    out = {}
    for root, _, files in os.walk(folder):
        for f in files:
            p = pathlib.Path(root) / f
            rel = p.relative_to(folder).as_posix()
            if rel not in UNRECORDED:
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return dict(sorted(out.items()))


def main(argv):
    if len(argv) < 3 or argv[2] != "--":
        print(__doc__.split("\n\n")[1].strip(), file=sys.stderr)
        return 2
    import matplotlib
    import PIL
    from host.commands.cli import main as cbm
    out, made_by, command = argv[0], argv[1], ["evolve", *argv[3:]]
    with tempfile.TemporaryDirectory() as tmp:
        run = os.path.join(tmp, "run")
        if cbm([*command, "--out", run]) != 0:
            return 1
        doc = {"made_by": made_by, "command": command,
               "image_libraries": {"matplotlib": matplotlib.__version__, "pillow": PIL.__version__},
               "sha256": digests(run)}
    pathlib.Path(out).write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
