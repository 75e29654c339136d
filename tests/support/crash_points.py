"""Kill a ``cbm evolve`` run at its write points and continue it: the crash-safety driver.

    python crash_points.py WORKDIR POINTS -- EVOLVE-ARGS...

Runs ``cbm evolve EVOLVE-ARGS --out WORKDIR/ref`` once uninterrupted, counting its write
points (``machine.files``), then for each point N in POINTS (``all`` or a comma list) a
forked child runs the same command into ``WORKDIR/kN`` with ``CBM_KILL_AT_WRITE_POINT=N``
and is killed there by SIGKILL; the run is then continued as a user would, with
``--resume`` when ``config.json`` exists and a plain restart otherwise.  Prints one JSON
line: ``{"points": total, "results": {N: {"killed": bool, "rc": int, "then": "resume" |
"restart", "left": [files left behind before continuing], "diff": [files that differ from
the reference], "stray": [temporaries after continuing]}}}``.

It runs in its own process (single-threaded, so forking is safe) to keep pytest's process
out of it.
"""

import json
import os
import signal
import sys


def _quiet_call(argv):
    from host.commands.cli import main
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    return main(argv)


def _fork(argv, env=None):
    """``(killed by SIGKILL, exit status)`` of ``cbm ARGV`` in a forked child."""
    pid = os.fork()
    if pid == 0:
        rc = 99
        try:
            from machine import files
            files.write_points(reset=True)
            if env:
                os.environ.update(env)
            rc = _quiet_call(argv)
        finally:
            os._exit(rc if isinstance(rc, int) else 98)
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        return os.WTERMSIG(status) == signal.SIGKILL, -os.WTERMSIG(status)
    return False, os.WEXITSTATUS(status)


def _files(folder):
    out = {}
    for root, _, names in os.walk(folder):
        for n in names:
            p = os.path.join(root, n)
            out[os.path.relpath(p, folder)] = p
    return out


def main():
    work, points = sys.argv[1], sys.argv[2]
    args = sys.argv[sys.argv.index("--") + 1:]
    from machine import files
    from machine.files import KILL_ENV
    os.environ.pop(KILL_ENV, None)
    ref = os.path.join(work, "ref")
    pid = os.fork()                          # the reference run, counting its write points
    if pid == 0:
        files.write_points(reset=True)
        rc = _quiet_call(["evolve", *args, "--out", ref])
        with open(os.path.join(work, "count.txt"), "w") as f:
            f.write(str(files.write_points()))
        os._exit(rc)
    _, status = os.waitpid(pid, 0)
    if status:
        raise SystemExit(f"the reference run failed ({status})")
    with open(os.path.join(work, "count.txt")) as f:
        total = int(f.read())
    wanted = range(1, total + 1) if points == "all" else [int(p) for p in points.split(",")]
    ref_files = {k: v for k, v in _files(ref).items() if k != "timing.jsonl"}
    results = {}
    for n in wanted:
        out = os.path.join(work, f"k{n}")
        killed, _ = _fork(["evolve", *args, "--out", out], {KILL_ENV: str(n)})
        left = sorted(_files(out)) if os.path.isdir(out) else []
        if os.path.exists(os.path.join(out, "config.json")):
            then, cmd = "resume", ["evolve", "--resume", out, "--workers", "1", "--no-progress"]
        else:
            then, cmd = "restart", ["evolve", *args, "--out", out]
        _, rc = _fork(cmd)
        got = _files(out)
        diff = [k for k, p in ref_files.items()
                if k not in got or open(p, "rb").read() != open(got[k], "rb").read()]
        extra = [k for k in got if k not in ref_files and k != "timing.jsonl"]
        stray = [k for k in got if ".tmp" in os.path.basename(k)]
        results[n] = {"killed": killed, "rc": rc, "then": then, "left": left,
                      "diff": diff + extra, "stray": stray}
    print(json.dumps({"points": total, "results": results}))


if __name__ == "__main__":
    main()
