"""Mutation check of the gateware tests: plant typical gateware bugs one at a time and see
whether the default hdl tests catch each.

    python bench/verify/mutations.py                  # every mutant against tests/hdl (default run)
    python bench/verify/mutations.py --list           # the mutants
    python bench/verify/mutations.py --only 3,7       # some of them (ranges too: 29-50)

The working tree's tracked and untracked (not ignored) files are copied into a temporary
folder once; each mutant edits one file there (a fixed text replaced, which must be found
exactly once), runs ``python -m pytest -x -q`` on the default ``tests/hdl`` plus the tests
of the mutated module's own layer (``Mutant.tests``; the default selection, without ``-m
slow``) in that copy, and restores the file.  A mutant is *caught* when the tests fail; the
report names the first failing test and the seconds each mutant took.
The working tree itself is never touched, so this can run beside other work.  The last line
is a JSON object: ``{"mutants": n, "caught": k, "missed": [names]}`` (and ``"machine"``).
"""

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from typing import NamedTuple

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from bench import benchlib  # noqa: E402  (the repository first on sys.path)

ROOT = benchlib.ROOT

#: what every mutant runs against (``--tests`` replaces it)
DEFAULT_TESTS = ("tests/hdl",)


class Mutant(NamedTuple):
    """One planted bug: in ``path`` the text ``old`` (found exactly once) becomes ``new``;
    ``tests`` are run beside ``DEFAULT_TESTS`` (the mutated module's own tests outside
    ``tests/hdl``)."""
    name: str
    path: str
    old: str
    new: str
    what: str
    tests: tuple = ()


MUTANTS = [Mutant(*m) for m in [
    ("tap-off-by-one", "hdl/window.py", 'taps["n"] = R - P\n', 'taps["n"] = R - P + 1\n',
     "the +y neighbour taken one word late (off-by-one tap)"),
    ("dropped-x-wrap", "hdl/window.py", '"ew" if self._wrap[0] else None, 0)',
     'None, 0)', "+x across the x wrap dropped (blank instead of x = 0)"),
    ("dropped-y-wrap", "hdl/window.py", 'n_ = pick(~y_last, "n" if Y > 1 else None, l, "nw" if wy else None, l)',
     'n_ = pick(~y_last, "n" if Y > 1 else None, l, None, l)', "+y across the y wrap dropped"),
    ("wrong-lane-neighbour", "hdl/window.py", 'e = tap_nbr("c", l + 1)', 'e = tap_nbr("c", l)',
     "+x inside a word taken from the cell itself, not the next lane"),
    ("threshold-flipped", "hdl/cell.py", "    return raw >= bound\n", "    return raw > bound\n",
     "a comparison off by one (fire at acc > threshold + 1, keep at acc > reset_below)"),
    ("changed-not-gated", "hdl/cell.py", "self.changed.eq(x.valid & x.g_changed)",
     "self.changed.eq(x.g_changed)", "the growth-change flag not gated by valid"),
    ("dual-axon-dropped", "hdl/cell.py", "                neuron_axon = has(type=NEURON, gate_pair=e >> 1)\n",
     "                pass\n", "cho-song's second axon direction ignored in what a neighbour sends"),
    ("strobe-early", "hdl/sweep.py", 'delay(m, Cat(win_addr, win_last, self.io_masks), lanes[0].latency, "cell_tag")',
     'delay(m, Cat(win_addr, win_last, self.io_masks), lanes[0].latency - 1, "cell_tag")',
     "address, last flag (done) and masks a cycle ahead of the data"),
    ("last-word-change-lost", "hdl/sweep.py", "m.d.comb += ctl.changed.eq(changed_acc | wb_changed)",
     "m.d.comb += ctl.changed.eq(changed_acc)", "the pass's last word's growth change not counted"),
    ("lattice-lane-offset", "hdl/sweep.py", "(fe_xm == ((-l) % sx))", "(fe_xm == (l % sx))",
     "the seed lattice of lanes > 0 mirrored"),
    ("mod6-table-entry", "hdl/sweep.py", "init=[g % 6 for g in range(64)]",
     "init=[g % 6 if g != 63 else 0 for g in range(64)]", "one entry of the G mod 6 table wrong"),
    ("drive-not-gated", "hdl/io.py", "self.io_drive[l].eq(Mux(match, drv_rd.data[l * db:(l + 1) * db], 0))",
     "self.io_drive[l].eq(drv_rd.data[l * db:(l + 1) * db])", "drives applied to every word, not only the matched one"),
    ("channel-one-lane", "hdl/io.py", "for l in used)", "for l in used[:1])",
     "a channel sum takes only its first lane"),
    ("tick-limit-off-by-one", "hdl/controller.py", "g_at_limit.eq(g_tick == cfg.max_growth_ticks - 1)",
     "g_at_limit.eq(g_tick == cfg.max_growth_ticks)", "growth runs one tick past max_growth_ticks"),
    ("waits-inverted", "hdl/controller.py",
     "m.d.comb += s.wait_now.eq(~s.can_emit)\n            with m.If(s.can_emit):\n                # rd_row",
     "m.d.comb += s.wait_now.eq(s.can_emit)\n            with m.If(s.can_emit):\n                # rd_row",
     "STATUS's host-wait count counts the wrong cycles of READ_PHENOTYPE"),
    ("input-rule-ignored", "hdl/sweep.py", "return Mux(state.type == NEURON, inp_sum, state.sig)",
     "return Mux(state.type == 0, inp_sum, state.sig)",
     "neuron_activity 'input': a channel neuron counted by its sig, a blank by its input"),
    ("input-sum-sign", "hdl/cell.py", "self.inp_sum.eq(x.s_neuron),", "self.inp_sum.eq(-x.s_neuron),",
     "neuron_activity 'input': the neuron's input sum with its sign flipped"),
    ("crc-not-checked", "hdl/link.py", "crc_ok.eq(Cat(byte, crc_hi) == rx_crc)", "crc_ok.eq(1)",
     "the link hands frames with a bad CRC to the machine"),
    ("repeat-run-again", "hdl/link.py", "with m.Elif(r_seq == (exp_seq - 1)[:8]):",
     "with m.Elif(Const(0)):", "a repeated command frame is refused instead of acknowledged"),
    ("delay-line-short", "hdl/window.py", "self._mem = Memory(shape=width, depth=depth - 2, init=[])",
     "self._mem = Memory(shape=width, depth=depth - 3, init=[])", "a delay line one cycle short"),
    ("array-data-count", "hdl/modules.py", "m.d.sync += left.eq(left - 1)", "m.d.sync += left.eq(left - 2)",
     "module array: a command's data words counted twice as fast (the rest read as commands)"),
    ("array-answers-selected", "hdl/modules.py", "with m.Switch(head.module):", "with m.Switch(sel):",
     "module array: the answer taken from the selected module, not the order queue's head"),
    ("array-room-not-gated", "hdl/modules.py",
     "mach.cmd.valid.eq(self.cmd.valid & ~is_module & (sel == k) & room)",
     "mach.cmd.valid.eq(self.cmd.valid & ~is_module & (sel == k))",
     "module array: a machine offered a command word while the order queue is full"),
    ("array-module-ignored", "hdl/modules.py", "                    m.d.sync += sel.eq(arg[:idx_bits])",
     "                    m.d.sync += sel.eq(0)", "module array: MODULE acknowledged but not applied"),
    # serial link, UART and host protocol (issue 20)
    ("uart-stop-bit-ignored", "hdl/uart.py",
     "with m.If(line):\n                        m.d.sync += [self.data.payload.eq(shift)",
     "with m.If(1):\n                        m.d.sync += [self.data.payload.eq(shift)",
     "UART: a character with a bad stop bit taken as a byte"),
    ("uart-sample-off-middle", "hdl/uart.py", "m.d.sync += timer.eq(D // 2 - 1)",
     "m.d.sync += timer.eq(D // 4 - 1)", "UART: every bit sampled a quarter bit early"),
    ("uart-sample-late", "hdl/uart.py", "m.d.sync += timer.eq(D // 2 - 1)",
     "m.d.sync += timer.eq(3 * D // 4 - 1)", "UART: every bit sampled a quarter bit late"),
    ("uart-break-not-waited", "hdl/uart.py", 'm.next = "BREAK"', 'm.next = "IDLE"',
     "UART: after a bad stop bit, a line still low taken as the next start bit"),
    ("link-ack-early", "hdl/link.py",
     "            with m.If(self.cmd.ready):\n                with m.If(widx == s.r_n - 1):\n"
     "                    s.reply(fmt.CACK, s.r_seq)\n",
     "            with m.If(widx == s.r_n - 1):\n                s.reply(fmt.CACK, s.r_seq)\n"
     "            with m.If(self.cmd.ready):\n                with m.If(widx == s.r_n - 1):\n",
     "link: the CACK queued when the last word is offered, before the machine takes it"),
    ("link-timeout-off-by-one", "hdl/link.py", "s.timed_out = s.in_frame & (timer == T)",
     "s.timed_out = s.in_frame & (timer == T - 1)",
     "link: a frame refused one cycle early (a byte timeout cycles after the last)"),
    ("protocol-arg-overflow", "machine/protocol.py", "not 0 <= arg < (1 << 24)",
     "not 0 <= arg < (1 << 25)", "host protocol: a 25-bit argument accepted, into the opcode",
     ("tests/host/device/test_protocol.py",)),
    ("decoder-short-header", "machine/serial_format.py", "if len(self._buf) < 4:",
     "if len(self._buf) < 3:", "host frame decoder: the length byte read before it arrived",
     ("tests/host/device/test_serial.py",)),
    # cell sums, burst sequences, STATUS and the module array (issue 20)
    ("cell-sum-narrow", "hdl/cell.py", 's_neuron=cut.reg("sum", s_neuron, signed(INP_SUM_BITS)),',
     's_neuron=cut.reg("sum", s_neuron, signed(INP_SUM_BITS - 1)),',
     "the neuron's weighted sum registered one bit narrower (wraps at +-8 and beyond)"),
    ("dendrite-sum-narrow", "hdl/cell.py", "total = tree_sum(Mux(g == d, 0, inp[d]) for d in range(6))\n",
     "total = tree_sum(Mux(g == d, 0, inp[d]) for d in range(6))[:4].as_signed()\n",
     "the dendrite's input sum one bit too narrow (a -2 on five sides clamps to +1)"),
    ("acc-raw-narrow", "hdl/cell.py", 'raw=cut.reg("acc", raw, signed(self._acc_drive_bits + 2)),',
     'raw=cut.reg("acc", raw, signed(self._acc_drive_bits)),',
     "the accumulator's raw sum registered a bit too narrow (acc + drive + s wraps at its top)"),
    ("input-sum-reg-narrow", "hdl/sweep.py", "wb_inp = Signal(data.ArrayLayout(signed(INP_SUM_BITS), L))",
     "wb_inp = Signal(data.ArrayLayout(signed(INP_SUM_BITS - 1), L))",
     "neuron_activity 'input': the write-back register of a neuron's sum one bit narrower"),
    ("channels-cleared-by-grow", "hdl/controller.py",
     '                                     s.grown.eq(0)]\n                        m.next = "GROW_START"',
     '                                     s.grown.eq(0)]\n                        m.d.comb += self.io.clear.eq(1)\n'
     '                        m.next = "GROW_START"',
     "a GROW zeroes the channel sums (READ_OUTPUTS after it no longer gives the last burst's)"),
    ("status-high-half-dropped", "hdl/controller.py", "m.d.comb += s.emit_word.eq(s.status_cycles[32:])",
     "m.d.comb += s.emit_word.eq(0)", "STATUS word 2 (cycles[47:32]) always 0"),
    ("status-done-high-half", "hdl/controller.py",
     "m.d.comb += s.emit_word.eq(Cat(s.prev_acc[32:], s.prev_done[32:]))",
     "m.d.comb += s.emit_word.eq(Cat(s.prev_acc[32:], s.prev_acc[32:]))",
     "STATUS word 5: the previous command's done[47:32] replaced by its accepted[47:32]"),
    ("array-done-module-0-only", "hdl/modules.py",
     "self.done.eq(Cat(mach.done for mach in self._machines).any()),",
     "self.done.eq(self._machines[0].done),", "module array: done strobes only for module 0"),
    # the written -2 on an axon (issue 20: found by the ring test, also the cell proof's)
    ("axon-copies-minus-2", "hdl/cell.py", "        sig_axon = Mux(sig_axon == -2, -1, sig_axon)\n",
     "", "an axon copies a written sig -2 instead of clamping it to -1 (the bug the ring test found)",
     ("tests/host/toolchain/test_prove.py",)),
    # brain paged mode (issue 21)
    ("brain-drives-this-step", "host/device/brain.py", "        new = np.zeros_like(source)\n",
     "        new = source\n",
     "paged brain: a module's drives taken from this brain step's values of the modules paged "
     "before it, not the previous step's", ("tests/host/device/test_brain.py",)),
    ("brain-drives-wrong-module", "host/device/brain.py",
     "v = int(source[brain.channel_offsets[c.source] + c.channel])",
     "v = int(source[brain.channel_offsets[m] + c.channel])",
     "paged brain: a connection's value read from the receiving module's channel, not its source's",
     ("tests/host/device/test_brain.py",)),
    ("brain-genotype-not-paged", "host/device/brain.py",
     "    return bool(config.preset.sign_mask) and n_modules > 1\n", "    return False\n",
     "paged brain: codi-1bit modules sharing a machine signal with another module's sign masks",
     ("tests/host/device/test_brain.py",)),
    # brain resident mode (issue 21): the connection routing on the chip
    ("resident-wrong-source", "hdl/resident.py", "val_rd.addr.eq(source)", "val_rd.addr.eq(source + 1)",
     "resident brain: a connection reads the next channel's value, not its source channel's"),
    ("resident-spike-clamp-swapped", "hdl/resident.py", "kind, level, source = word[0:2], ",
     "kind, level, source = Cat(word[1], word[0]), ",
     "resident brain: spike connections routed as clamp ones and clamp ones as spike"),
    ("resident-level-ignored", "hdl/resident.py", "drive.eq(Mux(value > 0, level, 0))",
     "drive.eq(Mux(value > 0, 1, 0))", "resident brain: a spike connection drives 1, not its level"),
    ("resident-table-off-by-one", "hdl/resident.py", "tab_rd.addr.eq(j)", "tab_rd.addr.eq(j + 1)",
     "resident brain: each input cell routed by the next input cell's table entry"),
    ("resident-old-values-kept", "hdl/resident.py", "m.d.sync += [table_ok.eq(~refused), fresh.eq(1)]",
     "m.d.sync += [table_ok.eq(~refused), fresh.eq(0)]",
     "resident brain: a new table's first step sees the last run's values, not 0"),
    ("resident-clamp-unbounded", "hdl/resident.py", "Mux(value > cfg.drive_max, cfg.drive_max,",
     "Mux(0, cfg.drive_max,", "resident brain: a clamp connection's value not clamped at drive_max"),
    # the resident brain's timing over any link (BRAIN_STATUS)
    ("resident-out-wait-uncounted", "hdl/resident.py", "val_rd.addr.eq(va), wait_now.eq(~rsp.ready)",
     "val_rd.addr.eq(va), wait_now.eq(0)",
     "resident brain: a value the host does not take is not counted as a wait"),
    ("resident-done-latched-early", "hdl/resident.py", "done_cycles.eq(cycles + 1)",
     "done_cycles.eq(cycles)", "resident brain: BRAIN_STATUS's done cycle a cycle before done rises"),
]]


def _files():
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [f for f in out.split("\0") if f and os.path.isfile(os.path.join(ROOT, f))]


def _pytest(argv, cwd, env, timeout):
    """``(returncode, stdout)`` of one pytest run in a process group of its own, which is
    killed whole (pytest and its xdist workers) on a time-out or when this script stops."""
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        stdout, _ = proc.communicate(timeout=timeout)
        return proc.returncode, stdout
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _stop(signum, frame):
    """SIGTERM / SIGHUP: stop as after Ctrl-C, so the running pytest's group is killed."""
    raise KeyboardInterrupt


def run(selected, tests, timeout):
    tmp = tempfile.mkdtemp(prefix="cbm-mutants-")
    try:
        for f in _files():
            dst = os.path.join(tmp, f)
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            shutil.copy2(os.path.join(ROOT, f), dst)
        env = dict(os.environ, PYTHONPATH=tmp + os.pathsep + os.environ.get("PYTHONPATH", ""))
        results = []
        for n, (name, path, old, new, what, extra) in selected:
            full = os.path.join(tmp, path)
            original = open(full).read()
            if original.count(old) != 1:
                results.append((n, name, "stale", 0.0, f"text found {original.count(old)} times"))
                print(f"{n:>2} {name:<24} STALE (the text to replace is not found once)")
                continue
            with open(full, "w") as f:
                f.write(original.replace(old, new))
            t0 = time.perf_counter()
            try:
                rc, stdout = _pytest([sys.executable, "-m", "pytest", "-x", "-q", "-rf", "-p",
                                      "no:cacheprovider", *tests,
                                      *(t for t in extra if t not in tests)], tmp, env, timeout)
                caught = rc != 0
                lines = [ln for ln in stdout.splitlines() if ln.startswith("FAILED")
                         or ln.startswith("ERROR")]
                by = lines[0].split(" ", 1)[1].split(" - ")[0] if lines else ""
            except subprocess.TimeoutExpired:
                caught, by = True, f"timeout after {timeout} s"
            finally:
                with open(full, "w") as f:
                    f.write(original)
            dt = time.perf_counter() - t0
            results.append((n, name, "caught" if caught else "MISSED", dt, by))
            print(f"{n:>2} {name:<24} {'caught' if caught else 'MISSED':<7} {dt:6.0f} s  {what}"
                  + (f"  [{by}]" if by else ""))
            sys.stdout.flush()
        return results
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _numbers(text, most):
    """The set of ``1..most`` that ``3,7`` / ``29-50`` / ``1,4-6`` names, or None."""
    keep = set()
    for part in text.split(","):
        lo, sep, hi = part.strip().partition("-")
        if not (lo.isdigit() and (not sep or hi.isdigit())):
            return None
        a, b = int(lo), int(hi) if sep else int(lo)
        if not 1 <= a <= b <= most:
            return None
        keep.update(range(a, b + 1))
    return keep


def main(argv=None):
    ap = benchlib.parser(__doc__)
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--only", default=None, help="mutant numbers: 3,7 or 29-50 or 1,4-6")
    ap.add_argument("--tests", default=" ".join(DEFAULT_TESTS),
                    help="pytest arguments every mutant runs (default %(default)s; a mutant's own "
                         "tests are added)")
    ap.add_argument("--timeout", type=float, default=900, help="seconds per mutant")
    args = ap.parse_args(argv)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _stop)
    numbered = list(enumerate(MUTANTS, 1))
    if args.list:
        for n, (name, path, _, _, what, _) in numbered:
            print(f"{n:>2} {name:<24} {path:<18} {what}")
        return 0
    if args.only:
        keep = _numbers(args.only, len(MUTANTS))
        if keep is None:
            print(f"mutations: --only must be mutant numbers 1..{len(MUTANTS)} such as 3,7 or "
                  f"29-50, not {args.only!r}", file=sys.stderr)
            return 2
        numbered = [(n, m) for n, m in numbered if n in keep]
    print(f"{len(numbered)} mutants, each against: pytest -x -q {args.tests}")
    t0 = time.perf_counter()
    try:
        results = run(numbered, args.tests.split(), args.timeout)
    except KeyboardInterrupt:
        print("mutations: stopped (the running tests killed, the copy removed)", file=sys.stderr)
        return 130
    seconds = time.perf_counter() - t0
    caught = [r for r in results if r[2] == "caught"]
    missed = [r[1] for r in results if r[2] != "caught"]
    print(f"caught {len(caught)} of {len(results)} in {seconds:.0f} s"
          + (f"; missed: {', '.join(missed)}" if missed else ""))
    benchlib.print_result({"mutants": len(results), "caught": len(caught), "missed": missed,
                           "seconds": round(seconds), "caught_by": {r[1]: r[4] for r in caught}})
    return 0 if not missed else 1


if __name__ == "__main__":
    sys.exit(main())
