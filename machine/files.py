"""Reading and writing the toolkit's files: one JSON reader, one ``.npz`` reader, one atomic writer.

``read_json`` turns every way a file can be unreadable (missing, not UTF-8, not JSON,
``NaN``, not the expected kind of value) into one ``FileFormatError`` line naming the file;
``read_jsonl`` does the same for JSON-lines files, line by line.  ``read_npz`` reads the
``.npz`` files ``write_npz`` writes, refusing any that holds Python objects.  All three
read through ``read_bytes``, which reads regular files only (a FIFO, a socket, a device
such as ``/dev/zero`` or a folder, directly or through a symbolic link, is refused without
waiting on it) and at most ``limit`` bytes: every caller says how large its kind of file
can legitimately be (``json_bytes`` and ``npz_bytes`` help derive that), and a larger file
is refused without being read.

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
import stat
import zipfile
import zlib

import numpy as np

from .errors import CbmError, FileFormatError

__all__ = ["read_bytes", "read_json", "parse_json", "read_jsonl", "read_npz", "write_atomic", "write_json",
           "write_npz", "atomic_output", "remove_stale_temporaries", "check_output_file",
           "check_output_folder", "write_points", "KILL_ENV", "json_bytes", "npz_bytes",
           "JSON_NUMBER_BYTES", "JSON_SPACE_BYTES", "JSON_HEADER_BYTES", "sync_path"]

#: environment variable: SIGKILL this process at the N-th write point (crash tests)
KILL_ENV = "CBM_KILL_AT_WRITE_POINT"
#: the largest array member ``read_npz`` reads (a crafted header cannot make it allocate more)
MAX_NPZ_MEMBER = 1 << 30

_TMP_RE = re.compile(r"^\..+\.tmp(\d+)$")
_points = 0


# --- reading -------------------------------------------------------------------------------

def _no_constants(name):
    raise ValueError(f"{name} is not a JSON number")


class _DuplicateKey(ValueError):
    pass


def _unique_pairs(pairs):
    """An object's mapping, refusing a key given twice (JSON itself would keep the last)."""
    out = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKey(f"key {json.dumps(k)[:60]} appears twice in one object")
        out[k] = v
    return out


def parse_json(text, source, mapping=True, error=FileFormatError, what="JSON", unique_keys=False):
    """The value of JSON ``text`` (from ``source``, named in errors); a mapping unless told.

    ``unique_keys``: refuse an object that gives one key twice (for formats whose names
    are keys, where a silently dropped duplicate would be a lost definition).
    """
    hook = _unique_pairs if unique_keys else None
    try:
        value = json.loads(text, parse_constant=_no_constants, object_pairs_hook=hook)
    except _DuplicateKey as e:
        raise error(f"{source} is not a valid {what} file: {e}") from None
    except (json.JSONDecodeError, ValueError, RecursionError) as e:
        raise error(f"{source} is corrupt: not a JSON file ({_short(e)})") from None
    if mapping and not isinstance(value, dict):
        raise error(f"{source} is not a {what} file (not a JSON object)")
    return value


def _short(e, limit=120):
    """An exception's message on one line, cut to ``limit`` characters."""
    text = " ".join(str(e).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


# --- how large a kind of file can be ---------------------------------------------------------
#
# Every reader takes ``limit``: the most bytes the kind of file it reads can legitimately
# hold, which the module that defines the kind derives from what the file holds at most
# (``machine.chromosome``, ``host.robot.world``, ``host.evolution.runfolder``,
# ``emulator.vectors``), with these allowances for the text around the values.

#: the most characters one JSON number takes as Python writes it (a float's repr, sign and
#: exponent included: ``-2.2250738585072014e-308``); booleans and null are shorter
JSON_NUMBER_BYTES = len(repr(-2.2250738585072014e-308))
#: what may surround one value in a JSON file written by hand or by another tool: its
#: separator, a newline and eight levels of four-space indentation (enough for the brackets
#: and indentation of small lists, such as a point's two coordinates, on lines of their own)
JSON_SPACE_BYTES = len(",\n") + 8 * 4
#: the named fields around a file's bulk values (format, version, names, size, preset,
#: description, info ...)
JSON_HEADER_BYTES = 1 << 16
#: an ``.npy`` member's header at most (format 1.0: magic, version, a 2-byte length, and
#: the header text of at most 65535 bytes)
NPY_HEADER_BYTES = len(b"\x93NUMPY") + 2 + 2 + 0xFFFF
#: a zip member's records besides its data: the local header (30 bytes) and the central
#: directory entry (46), each with the name (at most 255 bytes) and a zip64 extra field (32)
ZIP_MEMBER_BYTES = 2 * (255 + 32) + 30 + 46
#: the zip's end records (zip64 end of central directory, its locator, the classic end)
ZIP_END_BYTES = 56 + 20 + 22


def json_bytes(values, value_bytes=JSON_NUMBER_BYTES, header=JSON_HEADER_BYTES):
    """The most bytes a JSON file of ``values`` values (each at most ``value_bytes``
    characters) and a header takes."""
    return int(values) * (int(value_bytes) + JSON_SPACE_BYTES) + int(header)


def npz_bytes(*array_bytes, meta=JSON_HEADER_BYTES):
    """The most bytes an ``.npz`` of ``write_npz`` takes: arrays of ``array_bytes`` data
    bytes each, and a JSON ``meta`` text of at most ``meta`` characters (stored as a numpy
    unicode string: four bytes a character)."""
    members = [int(n) for n in array_bytes] + [4 * int(meta)]
    return sum(n + NPY_HEADER_BYTES + ZIP_MEMBER_BYTES for n in members) + ZIP_END_BYTES


def _an(word):
    return f"an {word}" if word[:1].lower() in "aeiou" else f"a {word}"


def _file_kind(mode):
    """What a file that is not a regular file is, for an error message."""
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a named pipe (FIFO)"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "a special file"


def _check_regular(path, what, st, limit, error):
    """Refuse (``error``) a file that is not a regular file, or is larger than ``limit``."""
    if not stat.S_ISREG(st.st_mode):
        real = os.path.realpath(path)
        via = f" ({real})" if real != os.path.abspath(path) else ""
        raise error(f"{what} file {path} is {_file_kind(st.st_mode)}{via}, not a regular file")
    if st.st_size > limit:
        raise error(f"{path} is {st.st_size} bytes, more than {_an(what)} file can be ({limit})")


#: flags of the reader's open: never wait (a FIFO swapped in after the check would block an
#: open without O_NONBLOCK), never make a terminal the controlling one
_OPEN_FLAGS = (os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
               | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0))


def read_bytes(path, what, error=FileFormatError, *, limit):
    """The bytes of the regular file ``path``: at most ``limit`` of them, else ``error``.

    ``what`` names the kind of file in errors.  A missing file, one that is no regular file
    once symbolic links are followed (a folder, a FIFO, a socket, a device such as
    ``/dev/zero``), or one larger than ``limit`` is one ``error`` line naming it; nothing
    blocks (the file is checked before it is opened, opened without waiting and checked
    again through the open descriptor), and no more than ``limit + 1`` bytes are read even
    where the size the system reports is wrong (``/proc`` files report 0).
    """
    path = os.fspath(path)
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 0:
        raise TypeError(f"read limit must be a non-negative int, not {limit!r}")
    try:
        _check_regular(path, what, os.stat(path), limit, error)
        fd = os.open(path, _OPEN_FLAGS)
    except FileNotFoundError:
        raise error(f"{what} file {path} does not exist") from None
    except OSError as e:
        raise error(f"{path}: cannot read the {what} file ({e.strerror or e})") from None
    try:
        _check_regular(path, what, os.fstat(fd), limit, error)     # the file that was opened
        chunks, n = [], 0
        while n <= limit:            # a regular file never blocks, O_NONBLOCK or not
            chunk = os.read(fd, min(1 << 20, limit + 1 - n))
            if not chunk:
                break
            chunks.append(chunk)
            n += len(chunk)
    except OSError as e:
        raise error(f"{path}: cannot read the {what} file ({e.strerror or e})") from None
    finally:
        os.close(fd)
    if n > limit:
        raise error(f"{path} is more than {limit} bytes, more than {_an(what)} file can be "
                    f"({limit})")
    return b"".join(chunks)


def read_json(path, what, mapping=True, error=FileFormatError, *, limit, unique_keys=False):
    """The JSON document in ``path`` (``what`` names the kind of file in errors), a file of
    at most ``limit`` bytes (``read_bytes``); ``unique_keys`` as in ``parse_json``."""
    data = read_bytes(path, what, error, limit=limit)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise error(f"{path} is corrupt: not a JSON file (not UTF-8 text: {_short(e)})") from None
    return parse_json(text, os.fspath(path), mapping, error, what, unique_keys)


def read_jsonl(path, what, error=FileFormatError, *, limit):
    """The JSON objects of a JSON-lines file, one per line; ``[]`` for a missing file.

    A last line without its newline is a write a kill cut short and is left out; any other
    line that is not UTF-8 JSON text holding an object is an ``error`` naming the file and
    the line.  The file holds at most ``limit`` bytes (``read_bytes``).
    """
    path = os.fspath(path)
    if not os.path.lexists(path):
        return []
    data = read_bytes(path, what, error, limit=limit)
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


def read_npz(path, what, arrays, error=FileFormatError, *, limit):
    """``(meta, {name: array})`` from an ``.npz`` written by ``write_npz``.

    ``arrays`` names the arrays to read besides the JSON ``meta``; a file that is missing,
    truncated, not a zip, holds objects (pickles are never loaded) or lacks a member is one
    ``error`` naming the file.  The file holds at most ``limit`` bytes (``read_bytes``; it
    is read once, so the archive checked is the one read).
    """
    path = os.fspath(path)
    data = read_bytes(path, what, error, limit=limit)
    head = data[:6]
    bad = f"{path} is corrupt or truncated: not a {what} .npz file"
    try:
        if head[:4] != b"PK\x03\x04":
            kind = " (a .npy array file)" if head == b"\x93NUMPY" else ""
            raise ValueError(f"not an .npz archive{kind}")
        out = {}
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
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


def sync_path(path):
    """``fsync`` a file or a folder (its entries: a rename into it is then durable); a path
    that cannot be opened or synced is left as it is."""
    try:
        fd = os.open(path, os.O_RDONLY)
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
    sync_path(folder)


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
