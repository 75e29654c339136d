"""What a folder holds, as a value a test compares before and after a command."""

import os

__all__ = ["snapshot"]


def snapshot(folder):
    """``{relative path: contents}`` of everything under ``folder``: folders as ``b""`` (under
    ``PATH/``), regular files by their bytes, a link by its target and any other special
    file (a FIFO, a socket) by its kind, so that taking the snapshot never opens one."""
    out = {}
    for base, dirs, names in os.walk(folder):
        for d in dirs:
            out[os.path.relpath(os.path.join(base, d), folder) + "/"] = b""
        for n in names:
            p = os.path.join(base, n)
            rel = os.path.relpath(p, folder)
            if os.path.islink(p):
                out[rel] = ("link", os.readlink(p))
            elif not os.path.isfile(p):
                out[rel] = ("special", os.lstat(p).st_mode)
            else:
                with open(p, "rb") as f:
                    out[rel] = f.read()
    return out
