"""Reading and writing the toolkit's files: one JSON reader, one atomic writer.

``read_json`` turns every way a file can be unreadable (missing, not UTF-8, not JSON,
``NaN``, not the expected kind of value) into one ``FileFormatError`` line naming the file.
``write_atomic`` writes a temporary file beside the target, syncs it, renames it over the
target and syncs the folder, so a reader (or a crash) sees the old file or the new one,
never a part.
"""

import io
import json
import os
import zipfile

import numpy as np

from .errors import FileFormatError

__all__ = ["read_json", "parse_json", "read_npz", "write_atomic", "write_json", "write_npz"]


def _no_constants(name):
    raise ValueError(f"{name} is not a JSON number")


def parse_json(text, source, mapping=True, error=FileFormatError, what="JSON"):
    """The value of JSON ``text`` (from ``source``, named in errors); a mapping unless told."""
    try:
        value = json.loads(text, parse_constant=_no_constants)
    except (json.JSONDecodeError, ValueError, RecursionError) as e:
        raise error(f"{source} is corrupt: not a JSON file ({e})") from None
    if mapping and not isinstance(value, dict):
        raise error(f"{source} is not a {what} file (not a JSON object)")
    return value


def read_json(path, what, mapping=True, error=FileFormatError):
    """The JSON document in ``path`` (``what`` names the kind of file in errors)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise error(f"{what} file {path} does not exist")
    try:
        with open(path, "rb") as f:
            text = f.read().decode("utf-8")
    except IsADirectoryError:
        raise error(f"{what} file {path} is a folder") from None
    except UnicodeDecodeError as e:
        raise error(f"{path} is corrupt: not a JSON file ({e})") from None
    except OSError as e:
        raise error(f"{path}: cannot read the {what} file ({e.strerror or e})") from None
    return parse_json(text, path, mapping, error, what)


def read_npz(path, what, arrays, error=FileFormatError):
    """``(meta, {name: array})`` from an ``.npz`` written by ``write_npz``.

    ``arrays`` names the arrays to read besides the JSON ``meta``; a file that is missing,
    truncated, not a zip, holds objects (pickles are never loaded) or lacks a member is one
    ``error`` naming the file.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise error(f"{what} file {path} does not exist")
    try:
        with open(path, "rb") as f:
            if f.read(4) != b"PK\x03\x04":
                raise ValueError("not an .npz archive")
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("meta", *arrays) if k not in z.files]
            if missing:
                raise ValueError(f"no {missing[0]!r} member")
            meta_text = str(z["meta"][()])
            out = {k: np.array(z[k]) for k in arrays}
    except ValueError as e:
        why = "it holds Python objects" if "pickle" in str(e) else str(e)
        raise error(f"{path} is corrupt or truncated: not a {what} .npz file ({why})") from None
    except (OSError, EOFError, KeyError, zipfile.BadZipFile, UnicodeDecodeError) as e:
        raise error(f"{path} is corrupt or truncated: not a {what} .npz file "
                    f"({type(e).__name__}: {e})") from None
    return parse_json(meta_text, f"{path} (meta)", True, error, what), out


def write_npz(path, meta, **arrays):
    """``arrays`` and the JSON-able mapping ``meta`` as one ``.npz``, written atomically."""
    buf = io.BytesIO()
    np.savez(buf, **arrays, meta=np.array(json.dumps(meta)))
    write_atomic(path, buf.getvalue())


def write_atomic(path, data):
    """Replace ``path`` with ``data`` (bytes or str) all at once, durably."""
    path = os.fspath(path)
    if isinstance(data, str):
        data = data.encode("utf-8")
    folder = os.path.dirname(os.path.abspath(path))
    tmp = os.path.join(folder, f".{os.path.basename(path)}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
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


def write_json(path, obj, indent=None):
    """``obj`` as JSON text (one trailing newline), written atomically."""
    sep = (",", ":") if indent is None else (",", ": ")
    write_atomic(path, json.dumps(obj, indent=indent, separators=sep) + "\n")
