"""An evolution run folder: configuration, statistics, best chromosomes, checkpoints.

Layout (all written atomically: a temporary file, then a rename, so a kill -9 at any
moment leaves every file either old or new, never torn):

    config.json         the full run configuration (machine, interface, world, GA, seed)
    stats.jsonl         one JSON object per generation (fitness, neurons, laps); results only
    timing.jsonl        wall-clock figures per generation (kept apart: they differ run to run)
    best/gen_NNNN.json  the best chromosome of every generation
    checkpoint.npz      the population about to be evaluated and its generation number
    best.json, fitness.png, trajectory.png, activations.png, trace.json   at the end
"""

import hashlib
import json
import os

import numpy as np

from machine.errors import CbmError, FileFormatError
from machine.files import read_json, read_npz, write_atomic, write_npz

__all__ = ["RunFolder", "RunFolderError", "config_digest"]

CHECKPOINT_FORMAT = "cbm-evolve-checkpoint"
CHECKPOINT_VERSION = 1


class RunFolderError(CbmError):
    """A run folder that cannot be created, resumed or read."""


def config_digest(config: dict) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()


class RunFolder:
    def __init__(self, path):
        self.path = os.fspath(path)

    def file(self, *parts):
        return os.path.join(self.path, *parts)

    # --- creation and configuration -------------------------------------------------------
    def create(self, config: dict):
        """Start a new run; refuses a folder that already holds one (nothing is overwritten)."""
        if os.path.exists(self.path) and not os.path.isdir(self.path):
            raise RunFolderError(f"--out {self.path} exists and is not a folder")
        if os.path.exists(self.file("config.json")):
            raise RunFolderError(
                f"{self.path} already holds a run; continue it with --resume {self.path} "
                f"or choose another --out")
        try:
            os.makedirs(self.file("best"), exist_ok=True)
            probe = self.file(".write-test")
            with open(probe, "w") as f:
                f.write("ok")
            os.remove(probe)
        except OSError as e:
            raise RunFolderError(f"cannot write to output folder {self.path}: {e.strerror}") from None
        write_atomic(self.file("config.json"), (json.dumps(config, indent=1, sort_keys=True) + "\n").encode())

    def read_config(self) -> dict:
        path = self.file("config.json")
        if not os.path.isdir(self.path):
            raise RunFolderError(f"{self.path} is not a run folder (no such folder)")
        if not os.path.exists(path):
            raise RunFolderError(f"{self.path} is not a run folder (no config.json)")
        return read_json(path, "configuration")

    # --- per generation ---------------------------------------------------------------
    def append_stats(self, row: dict, timing: dict = None):
        for name, obj in (("stats.jsonl", row), ("timing.jsonl", timing)):
            if obj is None:
                continue
            with open(self.file(name), "a") as f:
                f.write(json.dumps(obj, sort_keys=True) + "\n")
                f.flush()
                os.fsync(f.fileno())

    def read_stats(self, name="stats.jsonl"):
        """Complete rows of a JSON-lines file (a torn last line is ignored)."""
        rows = []
        path = self.file(name)
        if not os.path.exists(path):
            return rows
        with open(path) as f:
            for line in f:
                try:
                    obj = json.loads(line)
                except json.JSONDecodeError:
                    break
                if not line.endswith("\n") or not isinstance(obj, dict):
                    break
                rows.append(obj)
        return rows

    def truncate_stats(self, generation):
        """Keep only rows of generations before ``generation`` (before resuming there)."""
        for name in ("stats.jsonl", "timing.jsonl"):
            rows = [r for r in self.read_stats(name) if r.get("generation", -1) < generation]
            write_atomic(self.file(name), "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows).encode())

    def best_path(self, generation):
        return self.file("best", f"gen_{generation:04d}.json")

    # --- checkpoints ----------------------------------------------------------------------
    def save_checkpoint(self, generation, population, digest):
        meta = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
                "generation": int(generation), "config_sha256": digest}
        write_npz(self.file("checkpoint.npz"), meta, population=np.asarray(population, np.uint16))

    def load_checkpoint(self, digest, population_shape):
        path = self.file("checkpoint.npz")
        if not os.path.exists(path):
            raise RunFolderError(f"{self.path} has no checkpoint.npz to resume from")
        meta, arrays = read_npz(path, "checkpoint", ["population"])
        pop = arrays["population"]
        if meta.get("format") != CHECKPOINT_FORMAT:
            raise FileFormatError(f"{path} is not an evolution checkpoint")
        if meta.get("version") != CHECKPOINT_VERSION:
            raise FileFormatError(f"{path}: unsupported checkpoint version {meta.get('version')!r}")
        if meta.get("config_sha256") != digest:
            raise RunFolderError(f"{path} belongs to another configuration than {self.file('config.json')}")
        if pop.shape != tuple(population_shape) or pop.dtype != np.uint16:
            raise FileFormatError(f"{path}: population has shape {pop.shape}, expected {tuple(population_shape)}")
        g = meta.get("generation")
        if not isinstance(g, int) or g < 0:
            raise FileFormatError(f"{path}: bad generation number {g!r}")
        return g, pop
