"""machine.files: one JSON reader (every failure one FileFormatError naming the file), one
.npz reader that never loads pickles, one atomic writer."""

import io
import json
import os
import re
import signal
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from machine.errors import CbmError, FileFormatError
from machine.files import (KILL_ENV, atomic_output, check_output_file, check_output_folder,
                           read_json, read_jsonl, read_npz, remove_stale_temporaries, write_atomic,
                           write_json, write_npz, write_points)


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


# --- the .npz reader never allocates what a crafted header declares, never loads a pickle ---

def _zip(path, members):
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)


def _npy(a):
    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


def test_npz_with_a_member_that_is_not_an_array(tmp_path):
    p = tmp_path / "c.npz"
    _zip(p, {"meta.npy": os.urandom(64), "a.npy": _npy(np.arange(3))})
    with pytest.raises(FileFormatError, match="member 'meta.npy' is not a numpy array") as e:
        read_npz(p, "test", ["a"])
    assert "pickle" not in str(e.value)


def test_npz_whose_header_declares_more_than_it_holds(tmp_path):
    p = tmp_path / "c.npz"
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<u2", "fortran_order": False,
                                               "shape": (10 ** 13,)})
    huge = buf.getvalue() + b"\0" * 6
    _zip(p, {"meta.npy": _npy(np.array(json.dumps({}))), "a.npy": huge})
    with pytest.raises(FileFormatError, match="declares 20000000000000 bytes"):
        read_npz(p, "test", ["a"])
    short = _npy(np.zeros(30, np.uint16))[:-10]
    _zip(p, {"meta.npy": _npy(np.array(json.dumps({}))), "a.npy": short})
    with pytest.raises(FileFormatError, match="holds 50 bytes of data, its header declares 60"):
        read_npz(p, "test", ["a"])


def test_npz_with_a_meta_that_is_not_text(tmp_path):
    p = tmp_path / "c.npz"
    _zip(p, {"meta.npy": _npy(np.arange(3)), "a.npy": _npy(np.arange(3))})
    with pytest.raises(FileFormatError, match="'meta' member is not a text"):
        read_npz(p, "test", ["a"])


def test_npz_with_random_bytes_never_mentions_pickles(tmp_path):
    p = tmp_path / "r.npz"
    for data in (os.urandom(300), b"PK\x03\x04" + os.urandom(300), b"\x80\x04" + os.urandom(50)):
        p.write_bytes(data)
        with pytest.raises(FileFormatError) as e:
            read_npz(p, "test", ["a"])
        assert "pickle" not in str(e.value).lower() and "\n" not in str(e.value)


# --- JSON lines -------------------------------------------------------------------------------

def test_read_jsonl_leaves_out_a_torn_last_line_and_names_a_bad_one(tmp_path):
    p = tmp_path / "s.jsonl"
    p.write_bytes(b'{"a": 1}\n{"a": 2}\n{"a": ')
    assert read_jsonl(p, "stats") == [{"a": 1}, {"a": 2}]
    p.write_bytes(b'{"a": 1}\n{"a": \xff2}\n')
    with pytest.raises(FileFormatError, match=r"s.jsonl is corrupt: line 2 is not UTF-8 text"):
        read_jsonl(p, "stats")
    p.write_bytes(b'{"a": 1}\n[1]\n{"a": 3}\n')
    with pytest.raises(FileFormatError, match=r"s.jsonl line 2 is not a stats file"):
        read_jsonl(p, "stats")
    assert read_jsonl(tmp_path / "none.jsonl", "stats") == []


# --- atomic writes, their write points, the crash-test hook, stale temporaries ------------------

def test_each_atomic_write_has_two_write_points(tmp_path):
    write_points(reset=True)
    write_atomic(tmp_path / "a", b"1")
    write_json(tmp_path / "b.json", {})
    write_npz(tmp_path / "c.npz", {}, a=np.zeros(1))
    assert write_points() == 6


def test_atomic_output_for_tools_that_want_a_file_name(tmp_path):
    p = tmp_path / "w.vcd"
    p.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_output(p) as tmp:
            with open(tmp, "w") as f:
                f.write("half")
            raise RuntimeError("the tool failed")
    assert p.read_text() == "old" and os.listdir(tmp_path) == ["w.vcd"]
    with atomic_output(p) as tmp:
        with open(tmp, "w") as f:
            f.write("new")
    assert p.read_text() == "new" and os.listdir(tmp_path) == ["w.vcd"]


@pytest.mark.parametrize("point, left", [(1, [".x.json.tmpPID", "x.json"]), (2, ["x.json"])])
def test_the_kill_hook_stops_the_process_at_a_write_point(tmp_path, point, left):
    p = tmp_path / "x.json"
    p.write_text("old")
    code = ("import sys; from machine.files import write_json; "
            f"write_json(sys.argv[1], {{'new': 1}}); print('not killed')")
    r = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True,
                       env=dict(os.environ, **{KILL_ENV: str(point)}))
    assert r.returncode == -signal.SIGKILL and "not killed" not in r.stdout
    names = sorted(re.sub(r"tmp\d+$", "tmpPID", n) for n in os.listdir(tmp_path))
    assert names == left
    assert p.read_text() == ("old" if point == 1 else '{"new":1}\n')
    stale = [n for n in os.listdir(tmp_path) if ".tmp" in n]
    assert remove_stale_temporaries(tmp_path) == stale
    assert os.listdir(tmp_path) == ["x.json"]


def test_stale_temporaries_of_live_writers_are_kept(tmp_path):
    (tmp_path / f".a.tmp{os.getpid()}").write_text("mine")
    (tmp_path / ".b.tmp999999999").write_text("dead")
    (tmp_path / ".c.tmpx").write_text("not a temporary")
    assert remove_stale_temporaries(tmp_path) == [".b.tmp999999999"]
    assert sorted(os.listdir(tmp_path)) == [".a.tmp" + str(os.getpid()), ".c.tmpx"]


def test_output_checks_create_nothing(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(CbmError, match="--out .* exists and is not a folder"):
        check_output_folder(f, "--out")
    with pytest.raises(CbmError, match="cannot write to output folder .*file/a/b: .*file is not a folder"):
        check_output_folder(f / "a" / "b", "--out")
    assert check_output_folder(tmp_path / "new" / "deeper", "--out")
    with pytest.raises(CbmError, match="folder .*nope does not exist"):
        check_output_file(tmp_path / "nope" / "x.v", "-o")
    with pytest.raises(CbmError, match="is a folder"):
        check_output_file(tmp_path, "-o")
    with pytest.raises(CbmError, match="must be a .png file"):
        check_output_file(tmp_path / "x.json", "--png", suffixes=[".png"])
    assert sorted(os.listdir(tmp_path)) == ["file"]
