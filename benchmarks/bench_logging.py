"""Cost of logging a run at 1 deg output: RerunSink (.rrd file) and McapSink (.mcap file) against the simulation.

Target (docs/recording.md): both sinks together at 1 deg output cost at most as much per sample as the simulation
itself (a share of 100 %); printed in microseconds per sample for each sink, as a share of the simulation's cost,
with the file sizes per sample. ``--profile mcap`` shows where the time goes.

The default scenario (scenarios/mod0_rated.toml, 360 samples a revolution) is run by ``simulate_scenario`` for
``--revs`` revolutions (default 100: the full and the short run then differ by 28800 samples, so that the
scatter of a run's fixed costs, several ms on a shared machine, is a few tenths of a microsecond a sample at
most). The JIT kernels, the recorders' imports and first calls are warmed up first.
Two measurements, each repeated ``--repeats`` times (default 9: the median of a shared machine scatters less), the cases
interleaved (each repetition runs every case once):

1. The recorders on their own (the figures the target is checked on): the samples of one run (a revolution per
   batch, as ``simulate_scenario`` gives them) are recorded once, then written by RerunSink, by McapSink and by
   both, the way a run calls them (open, a write per revolution, close), into files in a temporary directory:
   all the run's batches ("full"), its first fifth ("short", ``--revs`` / 5 revolutions) and none ("empty":
   open, close). A recorder's cost is a + b n for n samples: per sample, b = (time of the full run - time of the
   short one) / (the samples between them), everything the samples cost, the writes and what close() does with
   them (rerun encodes and writes its chunks on its own threads: close() waits for them); per run, a = time of
   the short run - b n_short: what a run costs whatever its length, the empty run's time (rerun's
   RecordingStream, file sink, blueprint, static entities and its closing; MCAP's header, metadata, summary and
   footer) and what the first samples cost once. Wall time and CPU time (``time.process_time``:
   every thread of the process); the target is checked on the larger of the two (rerun's threads run beside
   the caller on an idle second core and are hidden from the wall clock, not on a busy machine). Without the
   simulation in between, these differences are steady to a few hundredths of a microsecond in a quiet phase of
   the machine, where a difference of two simulation loops is not (below).
2. In the run (a cross-check): ``simulate_scenario`` with no recorder, with each and with both; every run gets,
   after the recorders, a probe sink, opened after theirs and closed after theirs, so that the time from its
   open to its close is the revolution loop (simulation and the recorders' writes) and the recorders' close; the
   recorders' open is timed around their own calls and added. This leaves out what simulate_scenario does before
   the loop, once per run, whatever the sinks (simulator_for) and what it does only with sinks
   (blade_sim.sinks.run_info: metadata, mode shapes; printed on its own). Printed: what the recorders
   add to the loop, over the run, per-run costs included, as a share of the loop without them; and the time
   inside their write calls per sample. These are differences of two simulation runs: on a shared machine they
   scatter by several microseconds a sample.

The target is checked per repetition on the cost per sample: each repetition runs the simulation alone first,
then the recorders, then the runs with them, and the recorders' cost of that repetition is divided by its own
simulation loop (the speed of a shared machine drifts by tens of percent within a minute; the two sides of one
repetition see about the same machine); the median over the repetitions is the figure. Printed beside it: the
best of the repetitions (the least full run less the least short run against the best simulation loop, as
``timeit`` takes the least time) and the median cost against the best simulation loop. ``--against US`` also
prints the shares against a simulation of US microseconds a sample (e.g. a faster simulator's). The file sizes
per sample are printed too.

The figures also go to a JSON report (benchmarks/_report.py).

Run: python benchmarks/bench_logging.py [--revs 100] [--repeats 9] [--against US] [--profile rerun|mcap|both]
                                        [--rerun-opt NAME=VALUE ...] [--mcap-opt NAME=VALUE ...]
                                        [--json PATH | --no-json]
(``--profile`` prints the cProfile of one ``--revs`` run with that recorder, sorted by internal time, and exits;
``--rerun-opt strip_every=1``, ``--mcap-opt scene_per_rev=36`` etc. measure other settings than the defaults.)
"""

from __future__ import annotations

import argparse
import ast
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import _report

TARGET = 1.0  # all sinks together: at most the simulation's own cost per sample
KINDS = ("none", "rerun", "mcap", "both")
LABEL = {"rerun": "RerunSink", "mcap": "McapSink", "both": "both"}
EXT = {"none": (), "rerun": (".rrd",), "mcap": (".mcap",), "both": (".rrd", ".mcap")}
OPTIONS = {"rerun": {}, "mcap": {}}  # keyword arguments of the sinks (--rerun-opt, --mcap-opt)


class Timed:
    """Wraps a sink and adds up the wall time of its open, write and close calls (s)."""

    def __init__(self, sink):
        self.sink = sink
        self.t_open = self.t_write = self.t_close = 0.0

    def open(self, info):
        t0 = time.perf_counter()
        self.sink.open(info)
        self.t_open += time.perf_counter() - t0

    def write(self, batch):
        t0 = time.perf_counter()
        self.sink.write(batch)
        self.t_write += time.perf_counter() - t0

    def close(self):
        t0 = time.perf_counter()
        self.sink.close()
        self.t_close += time.perf_counter() - t0


class Probe:
    """The last sink of a run: the time from its open (after the other sinks' open) to its close (after theirs),
    wall and CPU (``time.process_time``: every thread of the process, rerun's included)."""

    def open(self, info):
        self.t0, self.c0 = time.perf_counter(), time.process_time()

    def write(self, batch):
        pass

    def close(self):
        self.span, self.cpu = time.perf_counter() - self.t0, time.process_time() - self.c0


def _sinks(kind: str, d: Path, tag: str):
    from viewers.mcap_sink import McapSink
    from viewers.rerun_sink import RerunSink

    out = []
    if kind in ("rerun", "both"):
        out.append(RerunSink(d / f"run_{tag}.rrd", **OPTIONS["rerun"]))
    if kind in ("mcap", "both"):
        out.append(McapSink(d / f"run_{tag}.mcap", **OPTIONS["mcap"]))
    return out


def run_once(sc, duration: float, kind: str, d: Path, tag: str) -> dict:
    """One run in the simulation: loop time (s, the recorders' open included; wall), samples, the recorders' write
    times (s)."""
    from blade_sim.simulate import simulate_scenario

    timed = [Timed(s) for s in _sinks(kind, d, tag)]
    probe = Probe()
    r = simulate_scenario(sc, duration=duration, progress=False, sinks=(*timed, probe))
    for f in d.glob(f"run_{tag}.*"):
        f.unlink()
    return {"loop": probe.span + sum(s.t_open for s in timed), "n": len(r.t),
            "write": sum(s.t_write for s in timed)}



def record_once(info, batches, kind: str, d: Path, tag: str) -> dict:
    """The recorders of ``kind`` given info and batches as a run gives them: wall and CPU time (s) from their open
    to their close, file sizes {ext: bytes}."""
    sinks = _sinks(kind, d, tag)
    c0, t0 = time.process_time(), time.perf_counter()
    for s in sinks:
        s.open(info)
    for b in batches:
        for s in sinks:
            s.write(b)
    for s in sinks:
        s.close()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    sizes = {ext: os.path.getsize(d / f"run_{tag}{ext}") for ext in EXT[kind]}
    for f in d.glob(f"run_{tag}.*"):
        f.unlink()
    return {"wall": wall, "cpu": cpu, "sizes": sizes}


def measure(sc, revs: int, repeats: int, d: Path) -> tuple[list, list, int, int]:
    """([{kind: recorders on the recorded batches, "short " + kind: on the first fifth of them, "empty " + kind:
    without samples}], [{kind: run in the simulation}], samples, samples of the short run) per repetition, every
    case once in each, interleaved."""
    from blade_sim.simulate import simulate_scenario

    T = 2 * math.pi / _report.rotor_speed(sc)
    keep = _report.memory_sink()
    simulate_scenario(sc, duration=revs * T, progress=False, sinks=(keep,))
    n = sum(len(b) for b in keep.batches)
    short = max(1, len(keep.batches) // 5)
    n_short = sum(len(b) for b in keep.batches[:short])
    rec, loops = [], []
    for rep in range(repeats):  # each repetition: the simulation alone, the recorders, the runs with them
        loop = {"none": run_once(sc, revs * T, "none", d, f"none_{rep}")}
        rec.append({**{k: record_once(keep.info, keep.batches, k, d, f"r{k}_{rep}") for k in KINDS[1:]},
                    **{"short " + k: record_once(keep.info, keep.batches[:short], k, d, f"s{k}_{rep}")
                       for k in KINDS[1:]},
                    **{"empty " + k: record_once(keep.info, [], k, d, f"e{k}_{rep}") for k in KINDS[1:]}})
        loop.update({kind: run_once(sc, revs * T, kind, d, f"{kind}_{rep}") for kind in KINDS[1:]})
        loops.append(loop)
    return rec, loops, n, n_short


def profile(sc, duration: float, kind: str, d: Path) -> None:
    import cProfile
    import pstats

    from blade_sim.simulate import simulate_scenario

    pr = cProfile.Profile()
    sinks = _sinks(kind, d, "prof")
    pr.enable()
    simulate_scenario(sc, duration=duration, progress=False, sinks=sinks)
    pr.disable()
    pstats.Stats(pr).sort_stats("tottime").print_stats(30)


def run_info_time(sc, repeats: int) -> float:
    from blade_sim.simulate import simulator_for

    sim = simulator_for(sc)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _report.run_info(sc, sim.model)
        ts.append(time.perf_counter() - t0)
    return min(ts)


def report(sc, rec: list, loops: list, n: int, n_short: int, revs: int, per_rev: int, t_info: float,
           against: float | None = None, rep=None) -> bool:
    rep = rep or _report.Report("bench_logging")
    med = statistics.median
    assert all(r["none"]["n"] == n for r in loops)
    sim = min(r["none"]["loop"] for r in loops) / n
    print(f"{sc.name} at {360 / per_rev:g} deg output ({per_rev} samples/rev): {revs} revolutions, {n} samples "
          f"(short run: {n_short}); {len(rec)} repetitions, every case once in each (medians [min, max] over the "
          f"repetitions)")
    for key, label in (("rerun", "RerunSink"), ("mcap", "McapSink")):
        if OPTIONS[key]:
            print(f"  {label} options: " + ", ".join(f"{k}={v!r}" for k, v in OPTIONS[key].items()))
    print(f"  simulation alone: {1e6 * sim:.2f} us/sample (its revolution loop, best run: {1e3 * sim * n:.1f} ms)")
    rep.figure("simulation alone", 1e6 * sim, "us/sample")
    print("  the recorders on the samples of a run, cost = per run + per sample x samples:")
    print(f"  {'':<10} {'per sample, wall':>33} {'CPU':>9}  {'per run (wall, CPU)':>21} {'empty run':>10}  "
          f"{'over the run':>12}  file")
    per_rep, best = {}, {}
    both = both_run = None
    for kind in KINDS[1:]:
        dn = n - n_short
        pw = [(r[kind]["wall"] - r["short " + kind]["wall"]) / dn for r in rec]
        pc = [(r[kind]["cpu"] - r["short " + kind]["cpu"]) / dn for r in rec]
        per_rep[kind] = [max(w, c) for w, c in zip(pw, pc)]  # per sample, the larger of wall and CPU
        aw = [r["short " + kind]["wall"] - w * n_short for r, w in zip(rec, pw)]  # per run: the intercept
        ac = [r["short " + kind]["cpu"] - c * n_short for r, c in zip(rec, pc)]
        empty = med(max(r["empty " + kind]["wall"], r["empty " + kind]["cpu"]) for r in rec)
        cost, run = med(per_rep[kind]), med(max(w, c) for w, c in zip(aw, ac))
        over = med(max(r[kind]["wall"], r[kind]["cpu"]) / lp["none"]["loop"] for r, lp in zip(rec, loops))
        size = ", ".join(f"{ext} {b / n:.0f} B" for ext, b in rec[0][kind]["sizes"].items())
        print(f"  {LABEL[kind]:<10} {1e6 * med(pw):5.2f} us [{1e6 * min(pw):4.2f}, {1e6 * max(pw):4.2f}] "
              f"{100 * med(pw) / sim:5.1f} %  {1e6 * med(pc):5.2f} us  {1e3 * med(aw):5.1f} ms "
              f"[{1e3 * min(aw):4.1f}, {1e3 * max(aw):4.1f}] {1e3 * med(ac):4.1f} ms {1e3 * empty:7.1f} ms  "
              f"{100 * over:10.1f} %  {size}/sample")
        lb = LABEL[kind]
        rep.figure(f"{lb}: per sample, wall (median)", 1e6 * med(pw), "us")
        rep.figure(f"{lb}: per sample, CPU (median)", 1e6 * med(pc), "us")
        rep.figure(f"{lb}: per run, wall (median)", 1e3 * med(aw), "ms")
        rep.figure(f"{lb}: per run, CPU (median)", 1e3 * med(ac), "ms")
        rep.figure(f"{lb}: empty run", 1e3 * empty, "ms")
        rep.figure(f"{lb}: over the run, share of the simulation loop", 100 * over, "%")
        for ext, b in rec[0][kind]["sizes"].items():
            rep.figure(f"{lb}: file {ext} per sample", b / n, "B")
        # best of the repetitions (as timeit: the cost of the code with the least interference): the least full
        # run against the least short run, each the larger of its wall and CPU time, and the best simulation loop
        best[kind] = (min(max(r[kind]["wall"], r[kind]["cpu"]) for r in rec)
                      - min(max(r["short " + kind]["wall"], r["short " + kind]["cpu"]) for r in rec)) / dn
        if kind == "both":
            both, both_run, both_over = cost, run, over
    # the share in each repetition: the recorders' cost against the simulation loop of the same repetition, run
    # just before them (a shared machine's speed drifts by tens of percent within a minute; the two sides of one
    # repetition see about the same machine)
    shares = {kind: [c * n / lp["none"]["loop"] for c, lp in zip(per_rep[kind], loops)] for kind in KINDS[1:]}
    print("  per sample, share of the simulation loop of the same repetition (the larger of wall and CPU), median "
          "[min, max]: " + "; ".join(f"{LABEL[k]} {100 * med(v):.1f} % [{100 * min(v):.1f}, {100 * max(v):.1f}]"
                                      for k, v in shares.items()))
    print("  per sample, best of the repetitions (the least full run less the least short run, against the best "
          "simulation loop): " + "; ".join(f"{LABEL[k]} {1e6 * v:.2f} us = {100 * v / sim:.1f} %"
                                           for k, v in best.items()))
    for k, v in shares.items():
        rep.figure(f"{LABEL[k]}: per sample, share of the simulation loop (median)", 100 * med(v), "%")
    for k, v in best.items():
        rep.figure(f"{LABEL[k]}: per sample, best of the repetitions", 1e6 * v, "us")
    share, share_best = med(shares["both"]), best["both"] / sim
    ok = share <= TARGET
    left = TARGET * sim - both  # the per-sample budget the per-run costs can be paid from
    whole = (f"a whole run, per-run costs included, stays within it from {both_run / left:.0f} samples "
             f"({both_run / left / per_rev:.0f} revolutions) on" if left > 0 else "no run length brings a whole run "
             "within it")
    print(f"  target, all sinks together <= {100 * TARGET:.0f} % of the simulation time: per sample "
          f"{'MET' if ok else 'NOT MET'}: {100 * share:.1f} % (the median share above; best of the repetitions "
          f"{100 * share_best:.1f} %, {'met' if share_best <= TARGET else 'not met'}; the median cost against the "
          f"best simulation loop, {100 * both / sim:.1f} %: {1e6 * both:.2f} us against {1e6 * TARGET * sim:.2f} "
          f"us); over the {revs}-revolution run, per-run costs included: {100 * both_over:.1f} %; {whole}")
    rep.note("target (all sinks together, per sample) met", ok)
    if against:
        t_sim = 1e-6 * against
        over = (n * both + both_run) / (n * t_sim)
        print(f"  against a simulation of {against:g} us/sample: per sample {100 * both / t_sim:.1f} %, over the "
              f"{revs}-revolution run {100 * over:.1f} % ({1e3 * both_run:.1f} ms per run included)")
    print(f"  (and once per run with sinks, outside them: blade_sim.sinks.run_info {1e3 * t_info:.1f} ms)")
    rep.figure("blade_sim.sinks.run_info", 1e3 * t_info, "ms")
    print("  in the run (cross-check: differences of two simulation runs, noisy on a shared machine):")
    for kind in KINDS[1:]:
        sh = [(r[kind]["loop"] - r["none"]["loop"]) / r["none"]["loop"] for r in loops]
        wr = med(r[kind]["write"] for r in loops) / n
        print(f"  {LABEL[kind]:<10} adds {100 * med(sh):+5.1f} % [{100 * min(sh):+5.1f}, {100 * max(sh):+5.1f}] to "
              f"the loop, per-run costs included; {1e6 * wr:5.2f} us/sample in its write calls")
        rep.figure(f"{LABEL[kind]}: in the run, adds to the loop (median)", 100 * med(sh), "%")
        rep.figure(f"{LABEL[kind]}: in the run, in its write calls", 1e6 * wr, "us/sample")
    return ok


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=int, default=100, help="revolutions per run (default 100, at least 5)")
    ap.add_argument("--repeats", type=int, default=9, help="runs per case (default 9)")
    ap.add_argument("--profile", choices=("rerun", "mcap", "both"), help="print a cProfile of one run and exit")
    ap.add_argument("--against", type=float, metavar="US",
                    help="also print the shares against a simulation of US microseconds a sample")
    ap.add_argument("--rerun-opt", action="append", default=[], metavar="NAME=VALUE",
                    help="a RerunSink keyword argument, e.g. strip_every=1 (repeatable)")
    ap.add_argument("--mcap-opt", action="append", default=[], metavar="NAME=VALUE",
                    help="a McapSink keyword argument, e.g. scene_per_rev=36 (repeatable)")
    a = _report.parse(ap, argv)
    if a.revs < 5 or a.repeats < 1:
        ap.error("--revs must be >= 5 (the short run is a fifth of it) and --repeats >= 1")
    for key, opts in (("rerun", a.rerun_opt), ("mcap", a.mcap_opt)):
        for o in opts:
            name, _, val = o.partition("=")
            try:
                OPTIONS[key][name.strip()] = ast.literal_eval(val.strip())
            except (ValueError, SyntaxError):
                OPTIONS[key][name.strip()] = val.strip()
    from blade_sim.simulate import simulate_scenario

    sc = _report.load_scenario_with(_report.scenario_path())
    T = 2 * math.pi / _report.rotor_speed(sc)
    per_rev = round(T / sc.output_dt)
    with tempfile.TemporaryDirectory(prefix="bench_logging_") as tmp:
        d = Path(tmp)
        simulate_scenario(sc, duration=T, progress=False)  # JIT warm-up
        for kind in KINDS[1:]:  # the recorders' imports and first calls (and their compiled kernels)
            run_once(sc, 2 * T, kind, d, f"warm_{kind}")
        if a.profile:
            profile(sc, a.revs * T, a.profile, d)
            return 0
        with _report.Report("bench_logging", a, {"revs": a.revs, "repeats": a.repeats, "against": a.against,
                                                  "rerun_opt": OPTIONS["rerun"], "mcap_opt": OPTIONS["mcap"]}) as rep:
            rec, loops, n, n_short = measure(sc, a.revs, a.repeats, d)
            report(sc, rec, loops, n, n_short, a.revs, per_rev, run_info_time(sc, 3), a.against, rep)
    return 0


if __name__ == "__main__":
    sys.exit(main())
