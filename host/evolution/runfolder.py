"""An evolution run folder: configuration, statistics, best chromosomes, checkpoints.

Layout (every file written atomically by ``machine.files.write_atomic``: a temporary file,
synced, then renamed, so a kill -9 or a power loss at any moment leaves every file either
old or new, never torn):

    config.json         the full run configuration (machine, interface, world, GA, seed)
    checkpoint.npz      the population about to be evaluated and its generation number
    stats.jsonl         one JSON object per generation (fitness, neurons, laps); results only
    timing.jsonl        wall-clock figures per generation (kept apart: they differ run to run)
    best/gen_NNNN.json  the best chromosome (by fitness) of every generation
    champions/gen_NNNN.json  the champion of every check generation (host.evolution.champion)
    best.json, fitness.png, trajectory.png, activations.png, module.png, trace.json   at the end

The folder is a valid run at every instant: once ``config.json`` exists the run can be
resumed (a run killed before its first checkpoint starts again from generation 0, which
its configuration determines), and before that a fresh start into the same ``--out`` works.
Temporaries a killed run left behind are removed when the run starts or resumes.
"""

import hashlib
import json
import os

import numpy as np

from machine.errors import CbmError, FileFormatError
from machine.files import (JSON_HEADER_BYTES, check_output_folder, json_bytes, npz_bytes, read_bytes,
                           read_json, read_jsonl, read_npz, remove_stale_temporaries, write_atomic,
                           write_npz)
from machine.brain import BRAIN_JSON_BYTES
from host.robot.world import WORLD_FILE_BYTES

__all__ = ["RunFolder", "RunFolderError", "config_digest", "GENERATION_FOLDERS", "MAX_GENERATIONS",
           "STATS_FIELDS", "TIMING_FIELDS", "CONFIG_FILE_BYTES", "JSONL_BYTES", "checkpoint_bytes",
           "config_text"]

CHECKPOINT_FORMAT = "cbm-evolve-checkpoint"
CHECKPOINT_VERSION = 1
#: the most generations a run has (``EvolutionConfig.generations``)
MAX_GENERATIONS = 1_000_000

#: the fields of a generation's row in ``stats.jsonl`` (``host.evolution.experiment``: the
#: statistics, and at the check generations the champion's)
STATS_FIELDS = ("generation", "best", "mean", "worst", "median", "best_index", "laps", "trials",
                "best_lap_rate", "best_lap_rate_low", "best_lap_rate_high", "best_crash_rate",
                "neurons_best", "neurons_mean", "samples_mean", "champion_index",
                "champion_fitness", "champion_validation", "champion_validation_trials",
                "champion_validation_laps", "champion_validation_laps_low",
                "champion_validation_laps_high", "champion_sensing_trials",
                "champion_laps_sighted", "champion_laps_sighted_low", "champion_laps_sighted_high",
                "champion_laps_blind", "champion_laps_blind_low", "champion_laps_blind_high")
#: ... and in ``timing.jsonl``
TIMING_FIELDS = ("generation", "seconds", "robot_samples")


def _row_bytes(fields):
    """The most bytes one JSON-lines row of ``fields`` (each a number) takes."""
    return json_bytes(len(fields), max(map(len, fields)) + len('"": '), header=len("{}\n"))


#: the most bytes a run's JSON-lines files take: a row for every generation of the longest run
JSONL_BYTES = {"stats.jsonl": MAX_GENERATIONS * _row_bytes(STATS_FIELDS),
               "timing.jsonl": MAX_GENERATIONS * _row_bytes(TIMING_FIELDS)}
#: the most bytes ``config.json`` takes: its world (a world file's worth), for evolution in
#: place its brain (a brain file's worth, every chromosome inline: a larger one is refused
#: before the run starts) and the rest (the episode's, the GA's and the run's parameters)
CONFIG_FILE_BYTES = WORLD_FILE_BYTES + BRAIN_JSON_BYTES + JSON_HEADER_BYTES


def checkpoint_bytes(population_shape):
    """The most bytes the checkpoint of a run of ``population_shape`` (individuals, cells)
    takes: the population as ``uint16`` and the meta."""
    return npz_bytes(int(np.prod(population_shape)) * np.dtype(np.uint16).itemsize)


class RunFolderError(CbmError):
    """A run folder that cannot be created, resumed or read."""


def config_text(config: dict) -> bytes:
    """``config.json``'s bytes for a configuration's JSON form."""
    return (json.dumps(config, indent=1, sort_keys=True) + "\n").encode()


def config_digest(config: dict) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()


#: the subfolders that hold one chromosome file per generation
GENERATION_FOLDERS = ("best", "champions")


def _generation_file(folder, generation):
    return os.path.join(folder, f"gen_{generation:04d}.json")


def _jsonl(rows):
    return "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows).encode()


class RunFolder:
    def __init__(self, path):
        self.path = os.fspath(path)
        #: the files this object wrote, relative to the folder, in the order first written
        self.written = []

    def file(self, *parts):
        return os.path.join(self.path, *parts)

    def _write(self, rel, data):
        write_atomic(self.file(rel), data)
        self.note_written(rel)

    def note_written(self, *rels):
        for rel in rels:
            if rel not in self.written:
                self.written.append(rel)

    # --- creation and configuration -------------------------------------------------------
    def check_new(self):
        """Refuse a folder that cannot hold a new run, creating nothing."""
        check_output_folder(self.path, "--out", RunFolderError)
        if os.path.exists(self.file("config.json")):
            raise RunFolderError(
                f"{self.path} already holds a run; continue it with --resume {self.path} "
                f"or choose another --out")

    def create(self, config: dict):
        """Start a new run; refuses a folder that already holds one (nothing is overwritten)."""
        self.check_new()
        try:
            self.make_generation_folders()
        except OSError as e:
            raise RunFolderError(f"cannot write to output folder {self.path}: {e.strerror}") from None
        self.remove_temporaries()
        self._write("config.json", config_text(config))

    def read_config(self) -> dict:
        path = self.file("config.json")
        if not os.path.isdir(self.path):
            raise RunFolderError(f"{self.path} is not a run folder (no such folder)")
        if not os.path.exists(path):
            raise RunFolderError(f"{self.path} is not a run folder (no config.json)")
        return read_json(path, "configuration", limit=CONFIG_FILE_BYTES)

    def make_generation_folders(self):
        for sub in GENERATION_FOLDERS:
            os.makedirs(self.file(sub), exist_ok=True)

    def remove_temporaries(self):
        """Delete the temporary files a killed run left behind."""
        for sub in (self.path, *map(self.file, GENERATION_FOLDERS)):
            remove_stale_temporaries(sub)

    # --- per generation ---------------------------------------------------------------
    def append_stats(self, row: dict, timing: dict = None):
        """Add a generation's rows (each file rewritten atomically: never a torn line)."""
        for name, obj in (("stats.jsonl", row), ("timing.jsonl", timing)):
            if obj is None:
                continue
            path = self.file(name)
            old = b""
            if os.path.exists(path):
                old = read_bytes(path, "statistics", limit=JSONL_BYTES[name])
                if old and not old.endswith(b"\n"):
                    old = old[:old.rfind(b"\n") + 1]          # a torn last line (older runs)
            self._write(name, old + (json.dumps(obj, sort_keys=True) + "\n").encode())

    def read_stats(self, name="stats.jsonl"):
        """The rows of a JSON-lines file (a torn last line is left out); a line that is not
        UTF-8 JSON is a ``FileFormatError`` naming the file and line."""
        rows = read_jsonl(self.file(name), "statistics", limit=JSONL_BYTES[name])
        for n, r in enumerate(rows, 1):
            g = r.get("generation")
            if not isinstance(g, int) or isinstance(g, bool) or g < 0:
                raise FileFormatError(f"{self.file(name)} line {n} has no generation number")
        return rows

    def check_stats(self, generation):
        """Refuse statistics that cannot precede a resume at ``generation``; returns the
        rows of ``stats.jsonl`` and ``timing.jsonl`` that are kept."""
        kept = {}
        for name in ("stats.jsonl", "timing.jsonl"):
            rows = self.read_stats(name)
            gens = [r["generation"] for r in rows]
            if name == "stats.jsonl" and (gens != list(range(len(gens))) or len(gens) < generation):
                have = f"{len(gens)} rows, generations {gens[0]}..{gens[-1]}" if gens else "no rows"
                raise RunFolderError(
                    f"{self.file(name)} holds {have} but checkpoint.npz continues at generation "
                    f"{generation}; the run folder is damaged")
            kept[name] = [r for r in rows if r["generation"] < generation]
        return kept

    def truncate_stats(self, generation):
        """Keep only rows of generations before ``generation`` (before resuming there)."""
        for name, rows in self.check_stats(generation).items():
            data = _jsonl(rows)
            path = self.file(name)
            if os.path.exists(path):
                if read_bytes(path, "statistics", limit=JSONL_BYTES[name]) == data:
                    continue
            elif not rows:
                continue
            self._write(name, data)

    def best_path(self, generation):
        return self.file(self.best_rel(generation))

    def best_rel(self, generation):
        return _generation_file("best", generation)

    def champion_path(self, generation):
        return self.file(self.champion_rel(generation))

    def champion_rel(self, generation):
        return _generation_file("champions", generation)

    # --- checkpoints ----------------------------------------------------------------------
    def save_checkpoint(self, generation, population, digest):
        meta = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
                "generation": int(generation), "config_sha256": digest}
        write_npz(self.file("checkpoint.npz"), meta, population=np.asarray(population, np.uint16))
        self.note_written("checkpoint.npz")

    def has_checkpoint(self):
        return os.path.exists(self.file("checkpoint.npz"))

    def load_checkpoint(self, digest, population_shape):
        path = self.file("checkpoint.npz")
        if not os.path.exists(path):
            raise RunFolderError(f"{self.path} has no checkpoint.npz to resume from")
        meta, arrays = read_npz(path, "checkpoint", ["population"],
                                limit=checkpoint_bytes(population_shape))
        pop = arrays["population"]
        if meta.get("format") != CHECKPOINT_FORMAT:
            raise FileFormatError(f"{path} is not an evolution checkpoint")
        v = meta.get("version")
        if not isinstance(v, int) or isinstance(v, bool) or v != CHECKPOINT_VERSION:
            raise FileFormatError(f"{path}: unsupported checkpoint version {v!r}")
        if meta.get("config_sha256") != digest:
            raise RunFolderError(f"{path} belongs to another configuration than {self.file('config.json')}")
        if pop.shape != tuple(population_shape) or pop.dtype != np.uint16:
            raise FileFormatError(f"{path}: population has shape {pop.shape} and type {pop.dtype}, "
                                  f"expected {tuple(population_shape)} uint16")
        g = meta.get("generation")
        if not isinstance(g, int) or isinstance(g, bool) or g < 0:
            raise FileFormatError(f"{path}: bad generation number {g!r}")
        return g, pop
