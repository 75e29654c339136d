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
                           json_bytes, npz_bytes, read_bytes, read_json, read_jsonl, read_npz,
                           remove_stale_temporaries, write_atomic, write_json, write_npz,
                           write_points)

#: a read limit above every file these tests write
LIMIT = 1 << 20


def test_read_json_reads_a_mapping(tmp_path):
    p = tmp_path / "a.json"
    p.write_text('{"x": [1, 2]}')
    assert read_json(p, "test", limit=LIMIT) == {"x": [1, 2]}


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
        read_json(p, "test", limit=LIMIT)
    assert str(e.value).startswith(str(p)) and msg in str(e.value)
    assert "\n" not in str(e.value)


def test_read_json_missing_file_and_folder(tmp_path):
    with pytest.raises(FileFormatError, match="world file .*nope.json does not exist"):
        read_json(tmp_path / "nope.json", "world", limit=LIMIT)
    with pytest.raises(FileFormatError, match="is a folder"):
        read_json(tmp_path, "world", limit=LIMIT)


def test_npz_round_trip_and_damage(tmp_path):
    p = tmp_path / "c.npz"
    write_npz(p, {"format": "t"}, a=np.arange(4, dtype=np.uint16))
    meta, arrays = read_npz(p, "test", ["a"], limit=LIMIT)
    assert meta == {"format": "t"} and arrays["a"].tolist() == [0, 1, 2, 3]
    with pytest.raises(FileFormatError, match="no 'b' member"):
        read_npz(p, "test", ["b"], limit=LIMIT)
    p.write_bytes(os.urandom(200))
    with pytest.raises(FileFormatError, match="is corrupt or truncated"):
        read_npz(p, "test", ["a"], limit=LIMIT)


def test_npz_holding_objects_is_refused_without_suggesting_pickle(tmp_path):
    p = tmp_path / "o.npz"
    np.savez(p, meta=np.array(json.dumps({})), a=np.array([{"x": 1}], dtype=object))
    with pytest.raises(FileFormatError) as e:
        read_npz(p, "test", ["a"], limit=LIMIT)
    assert "holds Python objects" in str(e.value) and "allow_pickle" not in str(e.value)


def test_an_npy_file_named_npz_is_a_clean_error(tmp_path):
    p = tmp_path / "x.npz"
    with open(p, "wb") as f:
        np.save(f, np.arange(3))
    with pytest.raises(FileFormatError, match="not an .npz archive"):
        read_npz(p, "test", ["a"], limit=LIMIT)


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
        read_npz(p, "test", ["a"], limit=LIMIT)
    assert "pickle" not in str(e.value)


def test_npz_whose_header_declares_more_than_it_holds(tmp_path):
    p = tmp_path / "c.npz"
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<u2", "fortran_order": False,
                                               "shape": (10 ** 13,)})
    huge = buf.getvalue() + b"\0" * 6
    _zip(p, {"meta.npy": _npy(np.array(json.dumps({}))), "a.npy": huge})
    with pytest.raises(FileFormatError, match="declares 20000000000000 bytes"):
        read_npz(p, "test", ["a"], limit=LIMIT)
    short = _npy(np.zeros(30, np.uint16))[:-10]
    _zip(p, {"meta.npy": _npy(np.array(json.dumps({}))), "a.npy": short})
    with pytest.raises(FileFormatError, match="holds 50 bytes of data, its header declares 60"):
        read_npz(p, "test", ["a"], limit=LIMIT)


def test_npz_with_a_meta_that_is_not_text(tmp_path):
    p = tmp_path / "c.npz"
    _zip(p, {"meta.npy": _npy(np.arange(3)), "a.npy": _npy(np.arange(3))})
    with pytest.raises(FileFormatError, match="'meta' member is not a text"):
        read_npz(p, "test", ["a"], limit=LIMIT)


def test_npz_with_random_bytes_never_mentions_pickles(tmp_path):
    p = tmp_path / "r.npz"
    for data in (os.urandom(300), b"PK\x03\x04" + os.urandom(300), b"\x80\x04" + os.urandom(50)):
        p.write_bytes(data)
        with pytest.raises(FileFormatError) as e:
            read_npz(p, "test", ["a"], limit=LIMIT)
        assert "pickle" not in str(e.value).lower() and "\n" not in str(e.value)


# --- JSON lines -------------------------------------------------------------------------------

def test_read_jsonl_leaves_out_a_torn_last_line_and_names_a_bad_one(tmp_path):
    p = tmp_path / "s.jsonl"
    p.write_bytes(b'{"a": 1}\n{"a": 2}\n{"a": ')
    assert read_jsonl(p, "stats", limit=LIMIT) == [{"a": 1}, {"a": 2}]
    p.write_bytes(b'{"a": 1}\n{"a": \xff2}\n')
    with pytest.raises(FileFormatError, match=r"s.jsonl is corrupt: line 2 is not UTF-8 text"):
        read_jsonl(p, "stats", limit=LIMIT)
    p.write_bytes(b'{"a": 1}\n[1]\n{"a": 3}\n')
    with pytest.raises(FileFormatError, match=r"s.jsonl line 2 is not a stats file"):
        read_jsonl(p, "stats", limit=LIMIT)
    assert read_jsonl(tmp_path / "none.jsonl", "stats", limit=LIMIT) == []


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
            "write_json(sys.argv[1], {'new': 1}); print('not killed')")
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


# --- the reader reads regular files only, and no more than its limit ----------------------------
#
# Each of these runs the reader in a child process with a timeout and a memory cap, so that a
# reader that blocks on a FIFO or reads /dev/zero without end fails the test instead of
# hanging it (or eating the machine's memory).

from repo_paths import REPO    # noqa: E402

_CHILD = """
import os, resource, sys
resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
from machine import files
from machine.errors import FileFormatError
path, kind, limit = sys.argv[1], sys.argv[2], int(sys.argv[3])
if len(sys.argv) > 4:                  # the race: the check before the open sees a regular file
    regular = os.stat(sys.argv[4])
    real_stat = os.stat
    files.os.stat = lambda p, *a, **k: regular if os.fspath(p) == path else real_stat(p, *a, **k)
try:
    if kind == "json":
        got = files.read_json(path, "test", limit=limit)
    elif kind == "jsonl":
        got = files.read_jsonl(path, "test", limit=limit)
    elif kind == "npz":
        got = files.read_npz(path, "test", [], limit=limit)
    else:
        got = files.read_bytes(path, "test", limit=limit)
    print("read", len(got))
except FileFormatError as e:
    print("refused", e)
"""


def _read_in_child(path, kind="bytes", limit=LIMIT, *extra):
    """What the reader did with ``path`` in a child process: ``("read", n)`` or
    ``("refused", message)``; it must finish within seconds."""
    r = subprocess.run([sys.executable, "-c", _CHILD, str(path), kind, str(limit), *map(str, extra)],
                       capture_output=True, text=True, timeout=30, cwd=REPO,
                       env=dict(os.environ, PYTHONPATH=str(REPO), OPENBLAS_NUM_THREADS="1"))
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 1, r.stdout
    verdict, _, rest = lines[0].partition(" ")
    return verdict, rest


@pytest.fixture
def fifo(tmp_path):
    p = tmp_path / "pipe.json"
    os.mkfifo(p)
    return p


needs_posix = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX FIFOs and devices")


@needs_posix
@pytest.mark.parametrize("kind", ["bytes", "json", "jsonl", "npz"])
def test_a_fifo_is_refused_without_waiting_for_a_writer(fifo, kind):
    verdict, msg = _read_in_child(fifo, kind)
    assert verdict == "refused"
    assert msg == f"test file {fifo} is a named pipe (FIFO), not a regular file"


@needs_posix
@pytest.mark.parametrize("kind", ["bytes", "json", "jsonl", "npz"])
def test_a_link_to_dev_zero_is_refused_and_names_the_device(tmp_path, kind):
    link = tmp_path / "zero.json"
    os.symlink("/dev/zero", link)
    verdict, msg = _read_in_child(link, kind)
    assert (verdict, msg) == ("refused", f"test file {link} is a character device (/dev/zero), "
                                         f"not a regular file")


@needs_posix
def test_links_to_a_fifo_a_socket_a_folder_and_dev_null_are_refused(tmp_path, fifo):
    import socket
    sock_path = tmp_path / "s.sock"
    s = socket.socket(socket.AF_UNIX)
    try:
        s.bind(str(sock_path))
        cases = {"to-fifo": (fifo, "a named pipe (FIFO)"), "to-socket": (sock_path, "a socket"),
                 "to-folder": (tmp_path, "a folder"), "to-null": ("/dev/null", "a character device")}
        for name, (target, what) in cases.items():
            link = tmp_path / name
            os.symlink(target, link)
            verdict, msg = _read_in_child(link)
            assert (verdict, msg) == ("refused", f"test file {link} is {what} "
                                                 f"({os.path.realpath(target)}), not a regular file")
        verdict, msg = _read_in_child(sock_path)
        assert (verdict, msg) == ("refused", f"test file {sock_path} is a socket, not a regular file")
    finally:
        s.close()


def test_a_link_to_a_regular_file_is_read(tmp_path):
    p = tmp_path / "real.json"
    p.write_text('{"a": 1}')
    link = tmp_path / "link.json"
    os.symlink(p, link)
    assert read_json(link, "test", limit=LIMIT) == {"a": 1}


def test_the_limit_is_inclusive_and_a_larger_file_is_refused(tmp_path):
    p = tmp_path / "x.json"
    p.write_bytes(b'{"a": "' + b"x" * 100 + b'"}')
    size = p.stat().st_size
    assert read_json(p, "test", limit=size) == {"a": "x" * 100}
    with pytest.raises(FileFormatError) as e:
        read_json(p, "statistics", limit=size - 1)
    assert str(e.value) == f"{p} is {size} bytes, more than a statistics file can be ({size - 1})"
    with pytest.raises(FileFormatError, match=rf"is {size} bytes, more than an index file can be"):
        read_jsonl(p, "index", limit=size - 1)


@needs_posix
def test_a_huge_file_is_refused_by_its_size_without_being_read(tmp_path):
    p = tmp_path / "huge.npz"
    with open(p, "wb") as f:
        f.truncate(1 << 40)                  # sparse: a terabyte that takes no disk
    for kind in ("bytes", "npz"):
        assert _read_in_child(p, kind, LIMIT) == (
            "refused", f"{p} is {1 << 40} bytes, more than a test file can be ({LIMIT})")


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs Linux /proc")
def test_a_file_whose_size_reads_as_zero_is_still_cut_at_the_limit():
    assert os.stat("/proc/self/status").st_size == 0          # the size the system reports lies
    verdict, msg = _read_in_child("/proc/self/status", "bytes", 100)
    assert (verdict, msg) == ("refused", "/proc/self/status is more than 100 bytes, more than a "
                                         "test file can be (100)")
    verdict, n = _read_in_child("/proc/self/status", "bytes", LIMIT)
    assert verdict == "read" and 100 < int(n) < LIMIT


@needs_posix
def test_a_fifo_swapped_in_after_the_check_is_refused_through_the_open_file(tmp_path, fifo):
    # the check before the open is fooled (it sees a regular file): the open must not wait
    # for a writer, and the check of the opened file must refuse it
    decoy = tmp_path / "decoy.json"
    decoy.write_text("{}")
    verdict, msg = _read_in_child(fifo, "json", LIMIT, decoy)
    assert (verdict, msg) == ("refused", f"test file {fifo} is a named pipe (FIFO), not a regular file")


def test_a_missing_file_a_dangling_link_and_a_bad_limit(tmp_path):
    with pytest.raises(FileFormatError, match=r"^test file .*nope does not exist$"):
        read_bytes(tmp_path / "nope", "test", limit=LIMIT)
    os.symlink(tmp_path / "nowhere", tmp_path / "dangling")
    with pytest.raises(FileFormatError, match=r"^test file .*dangling does not exist$"):
        read_jsonl(tmp_path / "dangling", "test", limit=LIMIT)
    for bad in (-1, None, 1.5, True):
        with pytest.raises(TypeError, match="read limit must be a non-negative int"):
            read_bytes(tmp_path, "test", limit=bad)


def test_the_sizing_helpers_bound_what_they_describe(tmp_path):
    # a JSON file of n numbers, each as long as JSON_NUMBER_BYTES, written with json's
    # widest usual layout (one value a line, indented), fits json_bytes(n) ...
    n = 1000
    doc = {"format": "x", "version": 1, "values": [[-2.2250738585072014e-308] * 10] * (n // 10)}
    text = json.dumps(doc, indent=4)
    assert len(text) <= json_bytes(n)
    # ... an npz of write_npz fits npz_bytes of its arrays' data
    arrays = {"a": np.zeros((7, 100), np.uint16), "b": np.zeros(33, np.int64)}
    write_npz(tmp_path / "x.npz", {"k": "v" * 1000}, **arrays)
    size = (tmp_path / "x.npz").stat().st_size
    assert size <= npz_bytes(*(a.nbytes for a in arrays.values()), meta=1100)
    assert npz_bytes(*(a.nbytes for a in arrays.values()), meta=1100) < size + 4 * (1 << 17)
