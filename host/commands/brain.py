"""Check or run a brain: a cbm-brain file of many CoDi modules and their connections.

``cbm brain check FILE [--grow]`` validates the brain (and every chromosome file it names)
and prints a summary; ``--grow`` also grows every module and counts its cells.
``cbm brain run FILE --steps N [--device engine|emulator|sim|verilator|serial:PORT,...]
[--inputs FILE] [--channels] [--resident] [--state STATE] --out DIR`` runs N brain steps and writes
``DIR/trains.json`` (every external output's value per brain step; with ``--channels`` every
module channel's too) and ``DIR/trains.png``.  On the gateware devices the brain is paged
through one machine per configuration (``host.device.brain``) and the run prints the machine
cycles per brain step; with ``--resident`` (sim, verilator, serial:PORT) the brain is resident
on one chip instead (``host.device.resident``).  Every device gives the same bytes; everything is checked (and the
gateware devices opened, the modules grown) before DIR is created (docs/brain.md).
``cbm brain grow FILE -o STATE.npz`` grows every module into a brain state file that ``run
--state`` starts from; ``cbm brain show FILE --out DIR`` draws the module graph
(``DIR/brain.png``); ``cbm brain set FILE --module NAME --chromosome CHROM -o NEW`` writes a
copy of the brain with one module's chromosome replaced.
"""

import json
import os

from machine.brain import Brain, DriveMode
from machine.checks import check_int
from machine.errors import ConfigError
from machine.files import check_output_folder, write_atomic

__all__ = ["configure", "main", "summary", "trains_document", "trains_text", "TRAINS_FORMAT",
           "TRAINS_FILE", "FIGURE_FILE", "GRAPH_FILE", "DEVICES", "MAX_BRAIN_STEPS", "cycle_lines",
           "resident_lines"]

TRAINS_FORMAT = "cbm-brain-trains"
TRAINS_FILE = "trains.json"
FIGURE_FILE = "trains.png"
GRAPH_FILE = "brain.png"
#: where a brain runs as a whole (the models' run modes); any other device of
#: ``host.device`` (sim, verilator, serial:PORT,...) pages it through the gateware
DEVICES = ("engine", "emulator")
#: the gateware devices whose STATUS cycle counters count the run's commands alone
COUNTED = ("sim", "verilator")
#: the devices a brain can be resident on (on a serial line BRAIN_STATUS times each command)
RESIDENT = COUNTED + ("serial",)
MAX_BRAIN_STEPS = 10_000_000


def configure(p):
    sub = p.add_subparsers(dest="action", metavar="ACTION", parser_class=type(p), required=True)
    c = sub.add_parser("check", help="validate a brain file and print its summary",
                       description="Validate a brain file (and the chromosome files it names) "
                                   "and print a summary.")
    c.add_argument("brain", metavar="FILE", help="the cbm-brain file")
    c.add_argument("--grow", action="store_true",
                   help="also grow every module (compiled engine) and count its cells")
    r = sub.add_parser("run", help="run a brain and write its output trains",
                       description="Run a brain for --steps brain steps and write the external "
                                   "outputs' trains (trains.json, trains.png) into --out.")
    r.add_argument("brain", metavar="FILE", help="the cbm-brain file")
    r.add_argument("--steps", type=int, required=True, help="brain steps to run")
    r.add_argument("--device", default="engine",
                   help="engine (the compiled model, default), emulator (the numpy golden "
                        "model), or a gateware device the brain is paged through, one machine "
                        "per configuration: sim, verilator, serial:PORT[,PORT...][@BAUD] (one "
                        "board per configuration); the same bits")
    r.add_argument("--inputs", metavar="FILE", default=None,
                   help="the external inputs' drives per brain step, a cbm-brain-inputs file "
                        "(default: every input 0)")
    r.add_argument("--channels", action="store_true",
                   help="also record every module channel's value in trains.json")
    r.add_argument("--resident", action="store_true",
                   help="with --device sim, verilator or serial:PORT (a board built with cbm "
                        "build --resident): the brain resident on one chip, a module array of "
                        "one machine per module with the connection table on the chip (every "
                        "module of one configuration), brain steps run without the host")
    r.add_argument("--state", metavar="FILE", default=None,
                   help="start from this brain state (cbm brain grow) instead of growing")
    r.add_argument("--out", required=True, help="output folder")
    v = sub.add_parser("show", help="draw the brain's module graph",
                       description="Grow every module and draw the module graph (modules with "
                                   "their neuron counts, connections, external inputs and "
                                   "outputs) as DIR/brain.png.")
    v.add_argument("brain", metavar="FILE", help="the cbm-brain file")
    v.add_argument("--out", required=True, help="output folder")
    g = sub.add_parser("grow", help="grow every module into a brain state file",
                       description="Grow every module (compiled engine) and write the grown brain "
                                   "as a cbm-brain-state file that cbm brain run --state starts from.")
    g.add_argument("brain", metavar="FILE", help="the cbm-brain file")
    g.add_argument("-o", "--output", required=True, help="the state file to write (.npz)")
    st = sub.add_parser("set", help="write a copy of a brain with one module's chromosome replaced",
                        description="Write a copy of the brain file whose module --module has the "
                                    "chromosome of --chromosome (inline), e.g. an evolved best.json.")
    st.add_argument("brain", metavar="FILE", help="the cbm-brain file")
    st.add_argument("--module", required=True, help="the module's name")
    st.add_argument("--chromosome", required=True, help="a cbm-chromosome file (.json or .npz)")
    st.add_argument("-o", "--output", required=True, help="the new brain file")
    for q in (c, r, v, g, st):
        p.subparsers.append(q)


def main(args):
    return {"check": _check, "run": _run, "show": _show, "grow": _grow, "set": _set}[args.action](args)


# --- check -------------------------------------------------------------------------------------

def _cell(c):
    return "(" + ", ".join(map(str, c)) + ")"


def _plural(n, word):
    return f"{n} {word}{'' if n == 1 else 's'}"


def summary(brain: Brain, source, growth=None):
    """The lines ``cbm brain check`` prints (``growth``: each module's ``GrowthResult``)."""
    from engine.brain import config_groups
    mods = brain.modules
    lines = [f"brain {source}: {_plural(len(mods), 'module')} "
             f"({_plural(len(config_groups(brain)), 'configuration')}, "
             f"{sum(m.config.n_cells for m in mods)} cells), "
             f"{_plural(len(brain.connections), 'connection')}, "
             f"{_plural(len(brain.inputs), 'external input')}, "
             f"{_plural(len(brain.outputs), 'external output')}, "
             f"{brain.steps} signaling steps per brain step"]
    if brain.description:
        lines.append(f"  {brain.description}")
    for k, m in enumerate(mods):
        cfg = m.config
        X, Y, Z = cfg.size
        text = (f"module {m.name}: {X}x{Y}x{Z} {cfg.preset.name}, {cfg.n_cells} cells, "
                f"{_plural(cfg.n_inputs, 'input cell')}, channels {', '.join(cfg.channel_names) or 'none'}, "
                f"drive_max {cfg.drive_max}, neuron activity {cfg.neuron_activity.value}, "
                f"chromosome {m.chromosome or 'inline'}")
        if growth is not None:
            g = growth[k]
            n = {key: int(v[0]) for key, v in g.phenotype.counts().items()}
            text += (f"; grown in {int(g.ticks[0])} ticks{'' if g.stable[0] else ' (tick limit)'}: "
                     f"{n['neurons']} neurons, {n['axons']} axons, {n['dendrites']} dendrites")
        lines.append(text)
    for c in brain.connections:
        how = f"spike, level {c.level}" if c.mode is DriveMode.SPIKE else "clamp"
        cell = mods[c.target].config.input_cells[c.input]
        lines.append(f"connection {brain.describe(c)} {_cell(cell)} ({how})")
    for k, inp in enumerate(brain.inputs):
        to = ", ".join(f"{mods[m].name} input {i} {_cell(mods[m].config.input_cells[i])}"
                       for m, i in inp.targets)
        lines.append(f"external input {inp.name} -> {to} (drives 0..{brain.input_drive_max(k)})")
    for out in brain.outputs:
        lines.append(f"external output {out.name} <- {mods[out.module].name}."
                     f"{mods[out.module].config.channel_names[out.channel]}")
    return lines


def _check(args):
    brain = Brain.load(args.brain)
    growth = None
    if args.grow:
        from engine.brain import BrainState
        growth = BrainState(brain).growth
    for line in summary(brain, args.brain, growth):
        print(line)
    return 0


# --- run ---------------------------------------------------------------------------------------

def _device(text):
    """``text`` if it names a model, else the ``DeviceSpec`` of a gateware device."""
    if text in DEVICES:
        return text
    from host.device import DeviceSpec
    spec = DeviceSpec.parse(text, None)
    if spec.kind.value in DEVICES:
        return spec.kind.value
    return spec


def _box(config):
    return "x".join(map(str, config.size)) + " " + config.preset.name


def cycle_lines(state, n_steps, before=None, after=None):
    """What a paged run prints about its machine cycles: the timing model's count per brain
    step (each machine's, and their sum), and, given the machines' STATUS counters
    ``before`` and ``after`` the run, the cycles they counted."""
    from host.device.brain import command_period
    per = ", ".join(f"{_box(state.brain.modules[mac.members[0]].config)} "
                    f"{len(mac.members)} module{'s' if len(mac.members) != 1 else ''} {mac.cycles}"
                    for mac in state.machines)
    lines = [f"gateware (paged, {len(state.machines)} machine{'s' if len(state.machines) != 1 else ''}): "
             f"{state.cycles_per_step} machine cycles per brain step by the timing model ({per}); "
             f"growth {state.growth_cycles} cycles"]
    if before is not None:
        counted = sum(a - b - command_period(mac.device.timing, "status")
                      for a, b, mac in zip(after, before, state.machines))
        verdict = "as predicted" if counted == n_steps * state.cycles_per_step else "NOT as predicted"
        lines.append(f"gateware counted {counted} cycles in {n_steps} brain steps "
                     f"({n_steps} x {state.cycles_per_step}: {verdict})")
    return lines


def resident_lines(state, n_steps, counted=None):
    """What a resident run prints about its cycles: the timing model's per brain step, the
    table's and the growth's, and, given the cycles module 0's counter counted over the
    run, the verdict."""
    from host.device.resident import RUN_CHUNK, run_cycles
    cfg, K = state.design.config, state.modules
    lines = [f"gateware (resident, one array of {K} {_box(cfg)} module{'s' if K != 1 else ''}): "
             f"{state.cycles_per_step} machine cycles per brain step by the timing model; table "
             f"{state.chip.timing.brain_table(K)} cycles, growth {state.growth_cycles} cycles"]
    if counted is None:
        lines.append("every BRAIN_RUN's cycles checked against the timing model by BRAIN_STATUS "
                     "(done - accepted - the cycles it waited on the line)")
    else:
        want = run_cycles(state, n_steps)
        runs = -(-n_steps // RUN_CHUNK)
        lines.append(f"gateware counted {counted} cycles in {n_steps} brain steps ({n_steps} x "
                     f"{state.cycles_per_step} + 2 x {runs} BRAIN_RUN{'s' if runs != 1 else ''}: "
                     f"{'as predicted' if counted == want else 'NOT as predicted'})")
    return lines


def trains_document(brain: Brain, trace, n_steps):
    """The mapping of ``trains.json``: the run's shape and every external output's values
    per brain step (and with channels, every module channel's as ``MODULE.CHANNEL``)."""
    doc = {"format": TRAINS_FORMAT, "version": 1, "brain_steps": int(n_steps),
           "signal_steps": brain.steps,
           "outputs": {name: [int(v) for v in trace.outputs[:, k]]
                       for k, name in enumerate(brain.output_names)}}
    if trace.channels is not None:
        doc["channels"] = {f"{m.name}.{ch}": [int(v) for v in values[:, j]]
                           for m, values in zip(brain.modules, trace.channels)
                           for j, ch in enumerate(m.config.channel_names)}
    return doc


def trains_text(doc):
    """``trains.json``'s text: one line per field and per train (deterministic)."""
    lines = []
    for key, value in doc.items():
        if isinstance(value, dict):
            inner = [f"  {json.dumps(k)}: {json.dumps(v, separators=(',', ':'))}" for k, v in value.items()]
            body = "{\n" + ",\n".join(inner) + "\n }" if inner else "{}"
            lines.append(f" {json.dumps(key)}: {body}")
        else:
            lines.append(f" {json.dumps(key)}: {json.dumps(value)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def _run(args):
    # every argument and input file is checked before --out is created or touched
    n_steps = check_int(args.steps, "--steps", 1, MAX_BRAIN_STEPS)
    device = _device(args.device)
    check_output_folder(args.out, "--out")
    brain = Brain.load(args.brain)
    inputs = brain.load_inputs(args.inputs, n_steps) if args.inputs else brain.check_inputs(None, n_steps)
    growth = None
    if args.state:
        if not isinstance(device, str):
            mode = "resident" if args.resident else "paged"
            raise ConfigError(f"--state: a {mode} gateware run grows its modules on the device; "
                              "--state starts the engine or the emulator")
        from machine.brain_state import load_brain_state
        growth = load_brain_state(args.state, brain)
    paged = None
    if args.resident and (isinstance(device, str) or device.kind.value not in RESIDENT):
        raise ConfigError(f"--resident: a resident brain runs on --device sim, verilator or "
                          f"serial:PORT, not {device if isinstance(device, str) else device.name}")
    if device == "engine":
        from engine.brain import run_brain
    elif device == "emulator":
        from emulator.brain import run_brain
    elif args.resident:         # opened, grown and its table loaded before --out is created
        from host.device.resident import BrainState, run_brain
        paged = BrainState(brain, device)
    else:                       # opened and grown before --out is created
        from host.device.brain import BrainState, run_brain
        paged = BrainState(brain, device)
    from host.evolution.progress import Progress
    name = device if paged is None else device.name
    bar = Progress(n_steps, label=f"brain {name}")
    try:
        kw = {} if paged is None else {"state": paged}
        if growth is not None:
            kw["state"] = (engine_brain_state if device == "engine" else emulator_brain_state)(brain, growth)
        # the gateware's own cycle counters over the run, where they count it alone
        counted = paged is not None and device.kind.value in COUNTED
        before = after = None
        if counted and args.resident:   # module 0's counter: twice, to take out the reading's own cycles
            first = paged.counter()
            before = [paged.counter()]
            base = before[0] - first
        elif counted:
            before = paged.counters()
        trace = run_brain(brain, inputs, n_steps, channels=args.channels,
                          progress=lambda done: bar.update(done) if done % 16 == 0 or done == n_steps else None,
                          **kw)
        if counted:
            after = [paged.counter()] if args.resident else paged.counters()
    finally:
        bar.close()
        if paged is not None:
            paged.close()
    from host.plots.brain import plot_brain_trains
    os.makedirs(args.out, exist_ok=True)
    trains = os.path.join(args.out, TRAINS_FILE)
    figure = os.path.join(args.out, FIGURE_FILE)
    write_atomic(trains, trains_text(trains_document(brain, trace, n_steps)))
    plot_brain_trains(brain.output_names, trace.outputs, figure,
                      title=f"{os.path.basename(args.brain)}: external outputs per brain step "
                            f"({brain.steps} signaling steps each; red: the 1-bit train)")
    active = ", ".join(f"{n} {int((trace.outputs[:, k] > 0).sum())}/{n_steps}"
                       for k, n in enumerate(brain.output_names)) or "no external outputs"
    print(f"brain {args.brain}, device {name}: {n_steps} brain steps of {brain.steps} signaling "
          f"steps; active steps: {active}")
    if args.resident:
        for line in resident_lines(paged, n_steps, after[0] - before[0] - base if counted else None):
            print(line)
    elif paged is not None:
        for line in cycle_lines(paged, n_steps, before, after):
            print(line)
    print(f"wrote {trains}, {figure}")
    return 0


# --- show --------------------------------------------------------------------------------------

def _show(args):
    check_output_folder(args.out, "--out")
    brain = Brain.load(args.brain)
    from engine.brain import BrainState
    from host.plots.brain import plot_brain_graph
    neurons = [int(g.phenotype.counts()["neurons"][0]) for g in BrainState(brain).growth]
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, GRAPH_FILE)
    plot_brain_graph(brain, neurons, path, title=f"{os.path.basename(args.brain)}: "
                     f"{_plural(len(brain.modules), 'module')}, "
                     f"{_plural(len(brain.connections), 'connection')} (channel→input cell)")
    print(f"brain {args.brain}: {_plural(len(brain.modules), 'module')}, "
          f"{sum(neurons)} neurons grown; wrote {path}")
    return 0


# --- set ---------------------------------------------------------------------------------------

def _set(args):
    from machine import Chromosome
    from machine.brain import BrainModule
    from machine.files import check_output_file

    brain = Brain.load(args.brain)
    names = brain.module_names
    if args.module not in names:
        raise ConfigError(f"--module {args.module!r}: the brain has no such module "
                          f"(its modules: {', '.join(names)})")
    k = names.index(args.module)
    old = brain.modules[k]
    chrom = Chromosome.load(args.chromosome)
    cfg = old.config
    if tuple(chrom.size) != tuple(cfg.size) or chrom.preset != cfg.preset.name:
        X, Y, Z = chrom.size
        raise ConfigError(f"--chromosome {args.chromosome}: a {X}x{Y}x{Z} {chrom.preset} "
                          f"chromosome, but module {old.name!r} is "
                          f"{'x'.join(map(str, cfg.size))} {cfg.preset.name}")
    check_output_file(args.output, "--output", error=ConfigError)
    if os.path.abspath(args.output) == os.path.abspath(args.brain):
        raise ConfigError("--output must not be the brain file itself (write a copy)")
    mods = list(brain.modules)
    mods[k] = BrainModule(old.name, cfg, chrom.segments)
    new = Brain(mods, brain.connections, brain.inputs, brain.outputs, brain.steps, brain.description)
    _save_beside(new, args.brain, args.output)
    print(f"wrote {args.output}: brain {args.brain} with module {old.name}'s chromosome from "
          f"{args.chromosome} (inline)")
    return 0


def _save_beside(brain, source, path):
    """Save ``brain`` at ``path``: the other modules' chromosome files named as the source
    brain named them where the new file sits beside it, else inline."""
    same = os.path.abspath(os.path.dirname(path) or ".") == os.path.abspath(os.path.dirname(source) or ".")
    brain.save(path, inline=not same)


def engine_brain_state(brain, growth):
    from engine.brain import BrainState
    return BrainState(brain, growth)


def emulator_brain_state(brain, growth):
    from emulator.brain import BrainState
    return BrainState(brain, growth)


# --- grow --------------------------------------------------------------------------------------

#: modules grown at once (the progress bar moves between batches)
GROW_BATCH = 256


def grow_brain(brain, progress=None):
    """Every module's ``GrowthResult`` (compiled engine, modules of one configuration in
    batches of ``GROW_BATCH``); ``progress(done)`` after each batch."""
    import numpy as np
    from engine import grow
    from machine.brain import config_groups
    out, done = [None] * len(brain.modules), 0
    for cfg, members in config_groups(brain):
        for at in range(0, len(members), GROW_BATCH):
            part = members[at:at + GROW_BATCH]
            res = grow(cfg, np.stack([brain.modules[m].segments for m in part]))
            for b, m in enumerate(part):
                out[m] = res.select([b])
            done += len(part)
            if progress is not None:
                progress(done)
    return out


def _grow(args):
    from machine.brain_state import save_brain_state
    from machine.files import check_output_file
    from host.evolution.progress import Progress

    brain = Brain.load(args.brain)
    check_output_file(args.output, "--output", suffixes=(".npz",), error=ConfigError)
    bar = Progress(len(brain.modules), label="growing modules")
    try:
        growth = grow_brain(brain, progress=bar.update)
    finally:
        bar.close()
    save_brain_state(args.output, brain, growth)
    neurons = sum(int(g.phenotype.counts()["neurons"][0]) for g in growth)
    ticks = max(int(g.ticks[0]) for g in growth)
    print(f"brain {args.brain}: {_plural(len(brain.modules), 'module')} grown (at most {ticks} "
          f"ticks), {neurons} neurons; wrote {args.output}")
    return 0
