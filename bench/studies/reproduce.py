"""The reproduction table of docs/results.md: ``cbm evolve`` over several seeds, then, for
each run, the generation of its first lap, the generation from which the best stayed at 1,
and the controller it delivers (its champion, ``best.json``; host.evolution.champion)
replayed on fresh trials with its sensors and blinded.

Each seed runs in ``OUT/seed-S`` exactly as ``cbm evolve --seed S --out OUT/seed-S``
(with the extra ``cbm evolve`` options given after ``--``); a folder that already holds a
finished run is summarised without running it again, so the table of a long sweep can be
printed again at no cost.  "Fresh" trials are trial numbers from 1,000,000 (start poses
and noise the evolution never used; ``sensing_check``); blinded, every sensor reads "far".
The reproduction's targets: the final best (the last generation's champion) laps at
least 70 % of 100 fresh trials sighted and at most 10 % blind (the per-run target) in at
least 8 of 10 runs, and the median first lap no later than generation 23.  Every lap
count is printed with its 95 % Wilson interval (``host.evolution.rates``), and so is the
fraction of runs meeting the per-run target: on 10 seeds, 8 of 10 is 49–94 %.  ``--at G`` summarises each run as of its
first G generations (its result generation G - 1's champion): a run's first G
generations, their champions included when G is a multiple of 5, are exactly those of a
run of G generations with the same seed, so one sweep of 50 generations gives the
30-generation table too.  Generalisation: ``--worlds`` (default octagon, square and elbow)
adds each champion's laps in each of those worlds, sighted, on the same fresh trial
numbers from that world's start pose (``sensing_check(world=...)``: the run's episode
parameters, seeds and jitter), and how many champions lap at least 70 % there.  Prints one
markdown row per run; the last line is a JSON object.

    python bench/studies/reproduce.py [--seeds 0-9] [--out runs/reproduce] [--workers 2] [--at G]
                                      [--worlds octagon,square,elbow] [-- EVOLVE OPTIONS]
"""

import argparse
import os
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from bench import benchlib  # noqa: E402  (the repository first on sys.path)

from host.commands.cli import main as cbm  # noqa: E402
from host.evolution.experiment import SENSING_EVERY, EvolutionConfig, run_result, sensing_check  # noqa: E402
from host.evolution.rates import LapCount, percent_range, wilson  # noqa: E402
from host.evolution.runfolder import RunFolder  # noqa: E402
from host.robot.trials import TrialParams, check_trials  # noqa: E402
from host.robot.world import load_world  # noqa: E402

SIGHTED_TARGET, BLIND_TARGET, RUNS_TARGET, FIRST_LAP_TARGET = 0.7, 0.1, 0.8, 23
#: fresh trials of each run's champion, sighted and blind (the per-run target's sample)
FRESH_TRIALS = 100
#: the other shipped corridors, where each champion's generalisation is measured
WORLDS = ("octagon", "square", "elbow")


def meets_target(sighted: LapCount, blind: LapCount):
    """The per-run target on the champion's fresh trials: at least 70 % sighted and at most
    10 % blind (the point estimates; their intervals are reported beside them)."""
    return sighted.rate >= SIGHTED_TARGET and blind.rate <= BLIND_TARGET


def parse_seeds(text):
    """``"0-9"``, ``"3"`` or ``"0,2,5-7"`` -> a sorted list of distinct seeds."""
    seeds = set()
    for part in text.split(","):
        a, dash, b = (x.strip() for x in part.partition("-"))
        b = b if dash else a
        if not (a.isdigit() and b.isdigit()) or int(b) < int(a):
            raise ValueError(f"--seeds: {part!r} is not a seed or a range A-B")
        seeds.update(range(int(a), int(b) + 1))
    return sorted(seeds)


def parse_worlds(text):
    """``"octagon,square"`` (packaged names or world files; ``""``: none) -> the worlds,
    each loaded and checked (its start jitter clear of the walls) and named once."""
    worlds = []
    for spec in (w.strip() for w in text.split(",")) if text.strip() else ():
        try:
            w = load_world(spec)
            check_trials(w, TrialParams())      # (cbm evolve cannot change the jitter)
        except ValueError as e:
            raise ValueError(f"--worlds: {e}") from None
        if any(o.name == w.name for o in worlds):
            raise ValueError(f"--worlds names {w.name!r} twice")
        worlds.append(w)
    return worlds


def finished(folder, at=None):
    """True if ``folder`` holds a run with every generation and its end files; False if it
    holds nothing; a ValueError for a run that was stopped part way, or that has fewer
    generations than ``at``."""
    if not os.path.exists(os.path.join(folder, "config.json")):
        if os.path.exists(folder) and os.listdir(folder):
            raise ValueError(f"{folder} is not a run folder: remove it or choose another --out")
        return False
    rf = RunFolder(folder)
    gens = EvolutionConfig.from_dict(rf.read_config(), rf.file("config.json")).generations
    if len(rf.read_stats()) != gens or not os.path.exists(rf.file("best.json")):
        raise ValueError(f"{folder} holds an unfinished run: continue it with "
                         f"cbm evolve --resume {folder}, or remove it")
    if at is not None and at > gens:
        raise ValueError(f"--at {at}: {folder} ran {gens} generations")
    check_at(at, gens)
    return True


def check_at(at, gens):
    """Refuse an ``--at`` whose first ``at`` generations of a run of ``gens`` are not a run
    of ``at``: one whose last generation chose no champion."""
    if at is not None and gens is not None and at < gens and at % SENSING_EVERY:
        raise ValueError(f"--at {at}: a run chooses its champion at every {SENSING_EVERY}th "
                         f"generation, so its first {at} are not a run of {at}; give a multiple "
                         f"of {SENSING_EVERY}")


def _generations_to_run(extra):
    """The ``--generations`` that ``cbm evolve`` will get from the options after ``--``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--generations", default=str(EvolutionConfig.generations))
    text = p.parse_known_args(extra)[0].generations
    return int(text) if text.isdigit() else None        # not a count: cbm evolve refuses it


def summarise(folder, fresh, at=None, worlds=()):
    """One run's reproduction figures (as of its first ``at`` generations: all if None),
    with its champion's laps in each of ``worlds``."""
    rf = RunFolder(folder)
    cfg = EvolutionConfig.from_dict(rf.read_config(), rf.file("config.json"))
    rows = rf.read_stats()[:at]
    hit = [r["best"] >= 1.0 for r in rows]
    first = next((r["generation"] for r, h in zip(rows, hit) if h), None)
    stable = None
    if hit[-1]:
        k = len(hit) - 1
        while k > 0 and hit[k - 1]:
            k -= 1
        stable = rows[k]["generation"]
    last = rows[-1]
    g, k, _, chrom = run_result(rf, rows)
    sighted, blind = (LapCount.from_rate(r, fresh)
                      for r in sensing_check(cfg, chrom.segments, g, k, trials=fresh))
    elsewhere = {}
    for w in worlds:
        ws, wb = (LapCount.from_rate(r, fresh)
                  for r in sensing_check(cfg, chrom.segments, g, k, trials=fresh, world=w))
        elsewhere[w.name] = {"sighted": ws.to_dict(), "blind": wb.to_dict()}
    return {"seed": cfg.seed, "first_lap": first, "stable_from": stable,
            "result_generation": g, "result_index": k,
            "best_last": round(last["best"], 3), "lapping_last": last["laps"],
            "sighted": sighted.to_dict(), "blind": blind.to_dict(),
            "meets_target": meets_target(sighted, blind),
            "evaluation_s": round(sum(t["seconds"] for t in rf.read_stats("timing.jsonl")[:len(rows)]), 1),
            "line": "".join("#" if h else "." for h in hit), "worlds": elsewhere}


def _cell(d):
    """A table cell: ``laps (rate, low–high %)``."""
    return f"{d['laps']} ({100 * d['rate']:.0f} %, {percent_range(d['ci95'])})"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    ours = argv[:argv.index("--")] if "--" in argv else argv
    ap = benchlib.parser(__doc__)
    ap.add_argument("--seeds", default="0-9", help="seeds to run: 0-9, 3 or 0,2,5-7 (default 0-9)")
    ap.add_argument("--out", default=os.path.join("runs", "reproduce"),
                    help="folder of the run folders seed-S (default runs/reproduce)")
    ap.add_argument("--workers", type=int, default=2, help="cbm evolve --workers (default 2)")
    ap.add_argument("--fresh", type=int, default=FRESH_TRIALS,
                    help=f"fresh trials of each run's champion (default {FRESH_TRIALS})")
    ap.add_argument("--at", type=int, default=None, metavar="G",
                    help="summarise each run as of its first G generations (default all)")
    ap.add_argument("--worlds", default=",".join(WORLDS),
                    help="worlds each champion is also checked in, sighted, on the same fresh "
                         f"trials (default {','.join(WORLDS)}; \"\": none)")
    args = ap.parse_args(ours)
    for opt in ("--seed", "--out", "--resume", "--workers"):
        if any(a == opt or a.startswith(opt + "=") for a in extra):
            print(f"reproduce: error: {opt} is set by this script, not after --", file=sys.stderr)
            return 2
    try:
        seeds = parse_seeds(args.seeds)
        worlds = parse_worlds(args.worlds)
        if args.fresh < 1:
            raise ValueError(f"--fresh must be at least 1, not {args.fresh}")
        if args.at is not None and args.at < 1:
            raise ValueError(f"--at must be at least 1, not {args.at}")
        folders = {s: os.path.join(args.out, f"seed-{s}") for s in seeds}
        done = {s: finished(f, args.at) for s, f in folders.items()}      # every folder checked first
        gens = _generations_to_run(extra)
        if args.at is not None and not all(done.values()) and gens is not None:
            if args.at > gens:
                raise ValueError(f"--at {args.at}: the runs to make have {gens} generations")
            check_at(args.at, gens)
    except ValueError as e:
        print(f"reproduce: error: {e}", file=sys.stderr)
        return 2
    wall = {}
    for s in seeds:
        if done[s]:
            print(f"seed {s}: {folders[s]} holds a finished run, summarised as it is", flush=True)
            continue
        print(f"seed {s}: cbm evolve --seed {s} --out {folders[s]} --workers {args.workers} "
              f"{' '.join(extra)}", flush=True)
        seconds, rc = benchlib.timed(cbm, ["evolve", "--seed", str(s), "--out", folders[s],
                                           "--workers", str(args.workers), "--no-progress", *extra])
        if rc:
            print(f"reproduce: error: cbm evolve for seed {s} exited with status {rc}", file=sys.stderr)
            return rc
        wall[s] = round(seconds, 1)
    runs = []
    print("| seed | first lap | best ≥ 1 to the end | best fitness, last generation | lapping all "
          f"trials, last generation | wall time (s) | champion (generation) | laps of {args.fresh} "
          f"fresh trials, sighted (95 % CI) | blind (95 % CI) | target met | "
          + "".join(f"in {w.name}, sighted | " for w in worlds) + "best ≥ 1 per generation |")
    print("|---|---|---|---|---|---|---|---|---|---|" + "---|" * len(worlds) + "---|")
    for s in seeds:
        r = summarise(folders[s], args.fresh, args.at, worlds)
        r["wall_s"] = wall.get(s)
        runs.append(r)
        print(f"| {s} | {r['first_lap'] if r['first_lap'] is not None else '—'} | "
              f"{'yes, from %d' % r['stable_from'] if r['stable_from'] is not None else 'no'} | "
              f"{r['best_last']:.3f} | {r['lapping_last']} | "
              f"{r['wall_s'] if r['wall_s'] is not None else '—'} | {r['result_generation']} | "
              f"{_cell(r['sighted'])} | {_cell(r['blind'])} | {'yes' if r['meets_target'] else 'no'} | "
              + "".join(f"{_cell(r['worlds'][w.name]['sighted'])} | " for w in worlds)
              + f"`{r['line']}` |", flush=True)
    meet = sum(r["meets_target"] for r in runs)
    meet_ci = wilson(meet, len(runs))
    print(f"runs meeting the per-run target (≥ {SIGHTED_TARGET:.0%} of {args.fresh} fresh trials "
          f"sighted, ≤ {BLIND_TARGET:.0%} blind): {meet} of {len(runs)} ({meet / len(runs):.0%}, "
          f"95 % CI {percent_range(meet_ci)})")
    general = {}
    for w in worlds:
        k = sum(r["worlds"][w.name]["sighted"]["rate"] >= SIGHTED_TARGET for r in runs)
        ci = wilson(k, len(runs))
        general[w.name] = {"runs_lapping": k, "runs": len(runs), "ci95": [round(x, 4) for x in ci]}
        print(f"champions lapping ≥ {SIGHTED_TARGET:.0%} of {args.fresh} fresh trials in {w.name}, "
              f"sighted: {k} of {len(runs)} ({k / len(runs):.0%}, 95 % CI {percent_range(ci)})")
    firsts = [r["first_lap"] if r["first_lap"] is not None else float("inf") for r in runs]
    median_first = statistics.median_low(firsts)
    benchlib.print_result({"seeds": seeds, "extra": extra, "at": args.at, "fresh_trials": args.fresh,
                           "runs_meeting_target": meet, "runs": len(runs),
                           "runs_meeting_target_ci95": [round(x, 4) for x in meet_ci],
                           "median_first_lap": None if median_first == float("inf") else median_first,
                           "targets_met": meet >= RUNS_TARGET * len(runs) and median_first <= FIRST_LAP_TARGET,
                           "worlds": [w.name for w in worlds], "generalisation": general,
                           "per_run": runs})
    return 0


if __name__ == "__main__":
    sys.exit(main())
