"""The committed golden vectors: reproducible byte for byte, replayable, and read safely."""

import filecmp
import os
import shutil

import numpy as np
import pytest

from machine.errors import FileFormatError
from emulator.vectors import load_vectors, load_case, check_case
from host.commands.cli import main as cbm
from repo_paths import VECTORS



def _tree(folder):
    out = []
    for root, _, files in os.walk(folder):
        for f in files:
            out.append(os.path.relpath(os.path.join(root, f), folder))
    return sorted(out)


def test_cbm_vectors_reproduces_committed_set_byte_for_byte(tmp_path):
    out = tmp_path / "v"
    assert cbm(["vectors", "--out", str(out)]) == 0
    committed = [f for f in _tree(VECTORS) if f != "README.md"]
    assert _tree(out) == committed
    match, mismatch, errors = filecmp.cmpfiles(VECTORS, out, committed, shallow=False)
    assert mismatch == [] and errors == []


def test_committed_set_is_small():
    total = sum(os.path.getsize(os.path.join(VECTORS, f)) for f in _tree(VECTORS))
    assert total < 2_000_000


def test_every_case_replays_on_the_emulator():
    cases = load_vectors(VECTORS)
    assert {c.config.preset.name for c in cases} >= {"cho-song", "codi-1bit"}
    assert any(c.config.preset.wrap_x for c in cases)
    assert any(len(set(c.config.size)) > 1 for c in cases)
    assert any(not c.stable for c in cases)
    for case in cases:
        assert check_case(case) == [], case.name
        # every case exercises the channel sums
        assert any(any(b.channels) for b in case.bursts), case.name


def test_check_detects_a_changed_word(tmp_path):
    case = load_vectors(VECTORS)[1]
    case.signal_words = case.signal_words.copy()
    case.signal_words[5, 7] ^= 1 << 5
    problems = check_case(case)
    assert problems and "step 6" in problems[0]


def test_growth_blocks_end_in_the_grown_phenotype():
    from emulator import grow
    for case in load_vectors(VECTORS):
        res = grow(case.config, case.segments[None])
        assert int(res.ticks[0]) == case.ticks == case.growth_words.shape[0]
        assert np.array_equal(res.phenotype.words()[0], case.growth_words[-1])


def _copy_case(tmp_path, name="cho-song-4x4x4"):
    dst = tmp_path / name
    shutil.copytree(os.path.join(VECTORS, name), dst)
    return dst


def test_missing_data_file_is_named(tmp_path):
    d = _copy_case(tmp_path)
    os.remove(d / "growth.hex")
    with pytest.raises(FileFormatError, match="growth.hex: growth file is missing"):
        load_case(d)


def test_truncated_data_file_is_named(tmp_path):
    d = _copy_case(tmp_path)
    lines = (d / "signal.hex").read_text().splitlines()
    (d / "signal.hex").write_text("\n".join(lines[:-3]) + "\n")
    with pytest.raises(FileFormatError, match=r"signal.hex: signal file has \d+ values, case.json expects \d+"):
        load_case(d)


def test_garbage_in_data_file(tmp_path):
    d = _copy_case(tmp_path)
    (d / "genotype.hex").write_text("zz\n" * 64)
    with pytest.raises(FileFormatError, match="genotype.hex: genotype file holds a line that is not a hex number"):
        load_case(d)


def test_foreign_json_and_version(tmp_path):
    d = _copy_case(tmp_path)
    (d / "case.json").write_text('{"format": "something-else"}')
    with pytest.raises(FileFormatError, match="not a vector case"):
        load_case(d)
    (d / "case.json").write_text('{"format": "cbm-vectors", "version": 99}')
    with pytest.raises(FileFormatError, match="unsupported vector format version 99"):
        load_case(d)
    (d / "case.json").write_text('not json')
    with pytest.raises(FileFormatError, match="not a JSON file"):
        load_case(d)


def test_cli_reports_bad_vector_folder(tmp_path, capsys):
    assert cbm(["vectors", "--check", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "index.json: vector index is missing" in err[0]
