"""Run folders: refuse to overwrite, atomic checkpoints, torn files, foreign checkpoints."""

import os

import numpy as np
import pytest

from machine.errors import FileFormatError
from host.evolution.runfolder import RunFolder, RunFolderError, config_digest


def test_create_refuses_an_existing_run(tmp_path):
    rf = RunFolder(tmp_path / "run")
    rf.create({"a": 1})
    before = (tmp_path / "run" / "config.json").read_bytes()
    with pytest.raises(RunFolderError, match="already holds a run; continue it with --resume"):
        RunFolder(tmp_path / "run").create({"a": 2})
    assert (tmp_path / "run" / "config.json").read_bytes() == before


def test_unwritable_folder_is_reported(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    with pytest.raises(RunFolderError, match="exists and is not a folder"):
        RunFolder(target).create({})
    if os.geteuid() != 0:                     # root can write anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        with pytest.raises(RunFolderError, match="cannot write to output folder"):
            RunFolder(ro / "run").create({})


def test_checkpoint_round_trip_and_digest_check(tmp_path):
    rf = RunFolder(tmp_path)
    rf.create({"x": 1})
    pop = np.arange(12, dtype=np.uint16).reshape(3, 4)
    d = config_digest({"x": 1})
    rf.save_checkpoint(5, pop, d)
    g, p = rf.load_checkpoint(d, (3, 4))
    assert g == 5 and np.array_equal(p, pop)
    with pytest.raises(RunFolderError, match="belongs to another configuration"):
        rf.load_checkpoint(config_digest({"x": 2}), (3, 4))
    with pytest.raises(FileFormatError, match="population has shape"):
        rf.load_checkpoint(d, (4, 4))


def test_truncated_checkpoint_is_an_error(tmp_path):
    rf = RunFolder(tmp_path)
    rf.create({})
    rf.save_checkpoint(1, np.zeros((2, 2), np.uint16), "d")
    data = (tmp_path / "checkpoint.npz").read_bytes()
    (tmp_path / "checkpoint.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(FileFormatError, match="checkpoint.npz is corrupt or truncated"):
        rf.load_checkpoint("d", (2, 2))


def test_torn_stats_line_is_ignored_and_truncation_keeps_earlier_generations(tmp_path):
    rf = RunFolder(tmp_path)
    rf.create({})
    for g in range(4):
        rf.append_stats({"generation": g, "best": g / 10}, {"generation": g, "seconds": 1.0})
    with open(tmp_path / "stats.jsonl", "a") as f:
        f.write('{"generation": 4, "be')          # killed mid-write
    assert [r["generation"] for r in rf.read_stats()] == [0, 1, 2, 3]
    rf.truncate_stats(2)
    assert [r["generation"] for r in rf.read_stats()] == [0, 1]
    assert [r["generation"] for r in rf.read_stats("timing.jsonl")] == [0, 1]


def test_not_a_run_folder(tmp_path):
    with pytest.raises(RunFolderError, match="is not a run folder"):
        RunFolder(tmp_path / "nothing").read_config()
    (tmp_path / "config.json").write_text("{broken")
    with pytest.raises(FileFormatError, match="config.json is corrupt"):
        RunFolder(tmp_path).read_config()


def test_a_row_of_the_longest_numbers_fits_and_a_larger_file_is_refused(tmp_path, monkeypatch):
    import json
    from host.evolution import runfolder
    # every field at the longest number Python writes, pretty-printed: within one row's share
    for name, fields in (("stats.jsonl", runfolder.STATS_FIELDS), ("timing.jsonl", runfolder.TIMING_FIELDS)):
        row = json.dumps({k: -2.2250738585072014e-308 for k in fields}, indent=4) + "\n"
        assert len(row) * runfolder.MAX_GENERATIONS <= runfolder.JSONL_BYTES[name], name
    rf = RunFolder(tmp_path)
    rf.create({"x": 1})
    rf.append_stats({"generation": 0, "best": 0.5}, {"generation": 0, "seconds": 1.0})
    size = (tmp_path / "stats.jsonl").stat().st_size
    monkeypatch.setitem(runfolder.JSONL_BYTES, "stats.jsonl", size - 1)
    with pytest.raises(FileFormatError, match=rf"stats.jsonl is {size} bytes, more than a "
                                              rf"statistics file can be \({size - 1}\)"):
        rf.read_stats()
    before = (tmp_path / "stats.jsonl").read_bytes()
    with pytest.raises(FileFormatError, match="more than a statistics file can be"):
        rf.append_stats({"generation": 1, "best": 0.5})
    assert (tmp_path / "stats.jsonl").read_bytes() == before


def test_a_checkpoint_larger_than_its_population_can_be_is_refused(tmp_path):
    from host.evolution.runfolder import checkpoint_bytes
    rf = RunFolder(tmp_path)
    rf.create({"x": 1})
    d = config_digest({"x": 1})
    rf.save_checkpoint(0, np.zeros((3, 4), np.uint16), d)
    with open(tmp_path / "checkpoint.npz", "ab") as f:
        f.truncate(checkpoint_bytes((3, 4)) + 1)           # sparse: nothing written
    with pytest.raises(FileFormatError, match=r"checkpoint.npz is \d+ bytes, more than a "
                                              r"checkpoint file can be"):
        rf.load_checkpoint(d, (3, 4))
