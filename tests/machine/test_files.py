"""machine.files: one JSON reader (every failure one FileFormatError naming the file), one
.npz reader that never loads pickles, one atomic writer."""

import json
import os

import numpy as np
import pytest

from machine.errors import FileFormatError
from machine.files import read_json, read_npz, write_atomic, write_json, write_npz


def test_read_json_reads_a_mapping(tmp_path):
    p = tmp_path / "a.json"
    p.write_text('{"x": [1, 2]}')
    assert read_json(p, "test") == {"x": [1, 2]}


@pytest.mark.parametrize("content,msg", [
    (b"{", "is corrupt: not a JSON file"),
    (b"\xff\xfe\x00", "is corrupt: not a JSON file"),
    (b'{"x": NaN}', "is corrupt: not a JSON file"),
    (b"[1, 2]", "is not a test file (not a JSON object)"),
])
def test_read_json_names_the_file_for_every_kind_of_damage(tmp_path, content, msg):
    p = tmp_path / "bad.json"
    p.write_bytes(content)
    with pytest.raises(FileFormatError) as e:
        read_json(p, "test")
    assert str(e.value).startswith(str(p)) and msg in str(e.value)
    assert "\n" not in str(e.value)


def test_read_json_missing_file_and_folder(tmp_path):
    with pytest.raises(FileFormatError, match="world file .*nope.json does not exist"):
        read_json(tmp_path / "nope.json", "world")
    with pytest.raises(FileFormatError, match="is a folder"):
        read_json(tmp_path, "world")


def test_npz_round_trip_and_damage(tmp_path):
    p = tmp_path / "c.npz"
    write_npz(p, {"format": "t"}, a=np.arange(4, dtype=np.uint16))
    meta, arrays = read_npz(p, "test", ["a"])
    assert meta == {"format": "t"} and arrays["a"].tolist() == [0, 1, 2, 3]
    with pytest.raises(FileFormatError, match="no 'b' member"):
        read_npz(p, "test", ["b"])
    p.write_bytes(os.urandom(200))
    with pytest.raises(FileFormatError, match="is corrupt or truncated"):
        read_npz(p, "test", ["a"])


def test_npz_holding_objects_is_refused_without_suggesting_pickle(tmp_path):
    p = tmp_path / "o.npz"
    np.savez(p, meta=np.array(json.dumps({})), a=np.array([{"x": 1}], dtype=object))
    with pytest.raises(FileFormatError) as e:
        read_npz(p, "test", ["a"])
    assert "holds Python objects" in str(e.value) and "allow_pickle" not in str(e.value)


def test_an_npy_file_named_npz_is_a_clean_error(tmp_path):
    p = tmp_path / "x.npz"
    with open(p, "wb") as f:
        np.save(f, np.arange(3))
    with pytest.raises(FileFormatError, match="not an .npz archive"):
        read_npz(p, "test", ["a"])


def test_write_atomic_replaces_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "out.txt"
    p.write_text("old")
    write_atomic(p, "new")
    assert p.read_text() == "new"
    write_json(tmp_path / "d.json", {"a": 1})
    assert (tmp_path / "d.json").read_text() == '{"a":1}\n'
    assert sorted(os.listdir(tmp_path)) == ["d.json", "out.txt"]


def test_write_atomic_keeps_the_old_file_when_writing_fails(tmp_path):
    p = tmp_path / "out.txt"
    p.write_text("old")

    class Boom:
        def encode(self, *_):
            raise RuntimeError("no")
    with pytest.raises(Exception):
        write_atomic(p, Boom())
    assert p.read_text() == "old" and os.listdir(tmp_path) == ["out.txt"]
