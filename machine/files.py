"""Reading and writing the toolkit's files: one JSON reader, one ``.npz`` reader, one atomic writer.

``read_json`` turns every way a file can be unreadable (missing, not UTF-8, not JSON,
``NaN``, not the expected kind of value) into one ``FileFormatError`` line naming the file;
``read_jsonl`` does the same for JSON-lines files, line by line.  ``read_npz`` reads the
``.npz`` files ``write_npz`` writes, refusing any that holds Python objects.

Every file the toolkit writes goes through ``write_atomic`` (or ``atomic_output`` for a
tool that wants a file name): a temporary file beside the target, synced, renamed over the
target, and the folder synced, so a reader (or a crash, or a power loss) sees the old file
or the new one, never a part.  The temporaries are named ``.NAME.tmpPID``;
``remove_stale_temporaries`` deletes those a killed process left behind.

Crash tests: each atomic write has two *write points*, one with the temporary written but
not yet renamed and one with the file renamed but its folder not yet synced.  With the
environment variable ``CBM_KILL_AT_WRITE_POINT=N`` the process kills itself (SIGKILL) at
the N-th write point it reaches, so a test can stop a run at every one of them
(``write_points()`` counts them).
"""

import contextlib
import io
import json
import math
import os
import re
import signal
import zipfile
import zlib

import numpy as np

from .errors import CbmError, FileFormatError

__all__ = ["read_json", "parse_json", "read_jsonl", "read_npz", "write_atomic", "write_json",
           "write_npz", "atomic_output", "remove_stale_temporaries", "check_output_file",
           "check_output_folder", "write_points", "KILL_ENV"]

#: environment variable: SIGKILL this process at the N-th write point (crash tests)
KILL_ENV = "CBM_KILL_AT_WRITE_POINT"
#: the largest array member ``read_npz`` reads (a crafted header cannot make it allocate more)
MAX_NPZ_MEMBER = 1 << 30

_TMP_RE = re.compile(r"^\..+\.tmp(\d+)$")
_points = 0


# --- reading -------------------------------------------------------------------------------

def _no_constants(name):
    raise ValueError(f"{name} is not a JSON number")


def parse_json(text, source, mapping=True, error=FileFormatError, what="JSON"):
    """The value of JSON ``text`` (from ``source``, named in errors); a mapping unless told."""
    try:
        value = json.loads(text, parse_constant=_no_constants)
    except (json.JSONDecodeError, ValueError, RecursionError) as e:
        raise error(f"{source} is corrupt: not a JSON file ({_short(e)})") from None
    if mapping and not isinstance(value, dict):
        raise error(f"{source} is not a {what} file (not a JSON object)")
    return value


def _short(e, limit=120):
    """An exception's message on one line, cut to ``limit`` characters."""
    text = " ".join(str(e).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _read_bytes(path, what, error, limit=-1):
    path = os.fspath(path)
    if not os.path.exists(path):
        raise error(f"{what} file {path} does not exist")
    try:
        with open(path, "rb") as f:
            return f.read(limit)
    except IsADirectoryError:
        raise error(f"{what} file {path} is a folder") from None
    except OSError as e:
        raise error(f"{path}: cannot read the {what} file ({e.strerror or e})") from None


def read_json(path, what, mapping=True, error=FileFormatError):
    """The JSON document in ``path`` (``what`` names the kind of file in errors)."""
    data = _read_bytes(path, what, error)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise error(f"{path} is corrupt: not a JSON file (not UTF-8 text: {_short(e)})") from None
    return parse_json(text, os.fspath(path), mapping, error, what)


def read_jsonl(path, what, error=FileFormatError):
    """The JSON objects of a JSON-lines file, one per line; ``[]`` for a missing file.

    A last line without its newline is a write a kill cut short and is left out; any other
    line that is not UTF-8 JSON text holding an object is an ``error`` naming the file and
    the line.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        return []
    data = _read_bytes(path, what, error)
    lines = data.split(b"\n")[:-1]          # the piece after the last newline is torn or empty
    rows = []
    for n, line in enumerate(lines, 1):
        try:
            text = line.decode("utf-8")
        except UnicodeDecodeError:
            raise error(f"{path} is corrupt: line {n} is not UTF-8 text") from None
        rows.append(parse_json(text, f"{path} line {n}", True, error, what))
    return rows


def _npz_member(zf, info):
    """One ``.npy`` member of an open zip, checked before anything is allocated."""
    fmt = np.lib.format
    with zf.open(info) as f:
        try:
            version = fmt.read_magic(f)
        except ValueError:
            raise ValueError(f"member {info.filename!r} is not a numpy array") from None
        if version == (1, 0):
            shape, fortran, dtype = fmt.read_array_header_1_0(f)
        elif version == (2, 0):
            shape, fortran, dtype = fmt.read_array_header_2_0(f)
        else:
            raise ValueError(f"member {info.filename!r} has unsupported array format {version}")
        if dtype.hasobject:
            raise ValueError("it holds Python objects, which are never loaded")
        count = math.prod(shape)
        nbytes = count * dtype.itemsize
        if nbytes > MAX_NPZ_MEMBER:
            raise ValueError(f"member {info.filename!r} declares {nbytes} bytes")
        data = f.read(nbytes + 1)
    if len(data) != nbytes:
        raise ValueError(f"member {info.filename!r} holds {len(data)} bytes of data, "
                         f"its header declares {nbytes}")
    return np.frombuffer(data, dtype, count).reshape(shape, order="F" if fortran else "C").copy()


def read_npz(path, what, arrays, error=FileFormatError):
    """``(meta, {name: array})`` from an ``.npz`` written by ``write_npz``.

    ``arrays`` names the arrays to read besides the JSON ``meta``; a file that is missing,
    truncated, not a zip, holds objects (pickles are never loaded) or lacks a member is one
    ``error`` naming the file.
    """
    path = os.fspath(path)
    head = _read_bytes(path, what, error, 6)
    bad = f"{path} is corrupt or truncated: not a {what} .npz file"
    try:
        if head[:4] != b"PK\x03\x04":
            kind = " (a .npy array file)" if head == b"\x93NUMPY" else ""
            raise ValueError(f"not an .npz archive{kind}")
        out = {}
        with zipfile.ZipFile(path) as zf:
            members = {i.filename[:-4]: i for i in zf.infolist() if i.filename.endswith(".npy")}
            for k in ("meta", *arrays):
                if k not in members:
                    raise ValueError(f"no {k!r} member")
                if members[k].file_size > MAX_NPZ_MEMBER:
                    raise ValueError(f"member {k!r} is {members[k].file_size} bytes")
                out[k] = _npz_member(zf, members[k])
        meta = out.pop("meta")
        if meta.shape != () or meta.dtype.kind != "U":
            raise ValueError("its 'meta' member is not a text")
        meta_text = str(meta[()])
    except (ValueError, TypeError, OSError, EOFError, KeyError, IndexError, OverflowError,
            NotImplementedError, zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error,
            UnicodeDecodeError, SyntaxError, MemoryError) as e:
        name = "" if isinstance(e, ValueError) else f"{type(e).__name__}: "
        raise error(f"{bad} ({name}{_short(e)})") from None
    return parse_json(meta_text, f"{path} (meta)", True, error, what), out


# --- writing -------------------------------------------------------------------------------

def write_points(reset=False):
    """How many write points this process has passed (``reset`` sets the count to 0)."""
    global _points
    n = _points
    if reset:
        _points = 0
    return n


def _write_point():
    """A place where a crash test may kill the process (see the module's docstring)."""
    global _points
    _points += 1
    at = os.environ.get(KILL_ENV)
    if at and at.strip().isdigit() and int(at) == _points:
        os.kill(os.getpid(), getattr(signal, "SIGKILL", signal.SIGTERM))


def _sync_folder(folder):
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _temporary(path):
    folder = os.path.dirname(os.path.abspath(path))
    return folder, os.path.join(folder, f".{os.path.basename(path)}.tmp{os.getpid()}")


@contextlib.contextmanager
def atomic_output(path):
    """A temporary file name to write ``path`` through (for tools that want a file name).

    When the block ends without an exception the temporary is synced and renamed over
    ``path`` and the folder synced; otherwise it is removed and ``path`` left as it was.
    """
    path = os.fspath(path)
    folder, tmp = _temporary(path)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        _write_point()
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    _write_point()
    _sync_folder(folder)


def write_atomic(path, data):
    """Replace ``path`` with ``data`` (bytes or str) all at once, durably."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    with atomic_output(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)


def write_npz(path, meta, **arrays):
    """``arrays`` and the JSON-able mapping ``meta`` as one ``.npz``, written atomically."""
    buf = io.BytesIO()
    np.savez(buf, **arrays, meta=np.array(json.dumps(meta)))
    write_atomic(path, buf.getvalue())


def write_json(path, obj, indent=None):
    """``obj`` as JSON text (one trailing newline), written atomically."""
    sep = (",", ":") if indent is None else (",", ": ")
    write_atomic(path, json.dumps(obj, indent=indent, separators=sep) + "\n")


def remove_stale_temporaries(folder):
    """Delete the temporaries of killed writers in ``folder``; returns the names removed.

    A temporary whose writer is still running (or is this process) is kept.
    """
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in sorted(names):
        m = _TMP_RE.match(name)
        if not m:
            continue
        pid = int(m.group(1))
        if pid == os.getpid() or _alive(pid):
            continue
        try:
            os.unlink(os.path.join(folder, name))
            removed.append(name)
        except OSError:
            pass
    return removed


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True
    return True


# --- checking outputs before anything is written -------------------------------------------

def _nearest_existing(path):
    p = os.path.abspath(path)
    while not os.path.exists(p):
        parent = os.path.dirname(p)
        if parent == p:
            break
        p = parent
    return p


def check_output_folder(path, what, error=CbmError):
    """Refuse (``error`` naming ``what``) an output folder that cannot be created or written.

    Nothing is created: a folder that does not exist yet must be creatable under its
    nearest existing ancestor.
    """
    path = os.fspath(path)
    if os.path.exists(path) and not os.path.isdir(path):
        raise error(f"{what} {path} exists and is not a folder")
    base = _nearest_existing(path)
    if not os.path.isdir(base):
        raise error(f"{what}: cannot write to output folder {path}: {base} is not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise error(f"{what}: cannot write to output folder {path}: {base} is not writable")
    return path


def check_output_file(path, what, suffixes=None, error=CbmError):
    """Refuse an output file that could not be written (its folder must exist), or, with
    ``suffixes``, whose name does not end in one of them."""
    path = os.fspath(path)
    if suffixes is not None and not path.lower().endswith(tuple(suffixes)):
        raise error(f"{what} {path} must be a {' or '.join(suffixes)} file")
    if os.path.isdir(path):
        raise error(f"{what} {path} is a folder")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise error(f"cannot write {what} {path}: folder {os.path.dirname(path) or '.'} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise error(f"cannot write {what} {path}: folder {os.path.dirname(path) or '.'} is not writable")
    return path
