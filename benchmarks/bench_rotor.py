"""Speed of the rotor on its tower (blade_sim.rotor): one coupled Floquet stability point and a Campbell diagram.

Targets (issue 14, "Speed, in benchmarks/"): one coupled stability point (two blades N = 1 and a two-mode tower,
scenarios/mod0_rotor_tower.toml) at most 20 ms; a 30-point Campbell diagram of it at most 2 s on 2 cores. Prints
the point (linear + linearized, and linear only), the build of the system from its scenario (with a new blade
model, and with the blade model shared by the scenarios that differ in operating values or the tower), and
30-point diagrams over V0_over_tip_speed and over the tower's fore-aft frequency on a 2-process pool (its start
included) and in this process; writes the figures to a JSON report (benchmarks/_report.py).
Run: python benchmarks/bench_rotor.py [--points 30] [--repeats 20] [--workers 2] [--json PATH | --no-json]
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import math
import multiprocessing
import time
import warnings

import _report
import numpy as np

POINT_MS = 20.0  # one coupled stability point, linear + linearized
DIAGRAM_S = 2.0  # a 30-point Campbell diagram on 2 cores
SWEEPS = {"V0_over_tip_speed": ("operating", (0.05, 0.20)), "f_fa": ("tower", (1.0, 3.0))}


def point(args):
    """One point of a diagram from the scenario file: (value, zeta of the linear system by label) or (value, the
    error's message). Module level: the pool's workers call it."""
    path, table, key, value = args
    from blade_sim.errors import NumericalError
    from blade_sim.rotor import rotor_of_scenario, rotor_stability

    warnings.simplefilter("ignore")
    try:
        st = rotor_stability(rotor_of_scenario(_report.load_scenario_with(path, {table: {key: value}})))
    except NumericalError as e:
        return value, str(e)
    return value, st.summary()["zeta_linear"]


def diagram(path, name, n, workers):
    """A diagram of n points over the range of SWEEPS[name], on a pool of ``workers`` processes (its start and end
    included) or in this process (workers = 0): (seconds, rows)."""
    table, (lo, hi) = SWEEPS[name]
    tasks = [(path, table, name, float(v)) for v in np.linspace(lo, hi, n)]
    t = time.perf_counter()
    if workers:
        with cf.ProcessPoolExecutor(max_workers=workers) as ex:
            rows = list(ex.map(point, tasks, chunksize=max(1, math.ceil(n / (2 * workers)))))
    else:
        rows = [point(x) for x in tasks]
    return time.perf_counter() - t, rows


def verdict(value, target, unit):
    return f"target {target:g} {unit}: {'met' if value <= target else 'missed'}, {target / value:.2f}x"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=30, help="points of each diagram (default 30)")
    ap.add_argument("--repeats", type=int, default=20, help="repetitions of the one-point timings (default 20; "
                    "the builds: as many, the diagrams: 3 or --repeats when smaller)")
    ap.add_argument("--workers", type=int, default=2, help="processes of the diagrams' pool (default 2)")
    a = _report.parse(ap, argv)
    from blade_sim.model import build_model
    from blade_sim.rotor import rotor_of_scenario, rotor_stability
    from blade_sim.scenario import load_scenario

    opts = {"points": a.points, "repeats": a.repeats, "workers": a.workers}
    with _report.Report("bench_rotor", a, opts) as rep:
        warnings.simplefilter("ignore")  # the paper's rated point: its torsion is (just) unstable, a warning
        path = _report.scenario_path("mod0_rotor_tower")
        sc = load_scenario(path)
        system = rotor_of_scenario(sc)
        st = rotor_stability(system)  # warm-up: the compiled kernels load from numba's cache
        rotor_stability(system, linearized=False)
        r, few = a.repeats, min(3, a.repeats)
        rep.note("kernel backend", _report.kernel_backend())
        rep.note("states", system.n_states)
        rep.note("Magnus steps per revolution (with the shadow sectors' refinement)", st.n_steps)
        rep.note("pool start method", multiprocessing.get_start_method())
        print(f"the rotor on its tower ({system.n_blades} blades, N = {system.model.n_modes}, {system.n_states} "
              f"states; {st.n_steps} Magnus steps/rev), {_report.kernel_backend()} kernels")
        for label, kw in (("linear + linearized", {}), ("linear only", {"linearized": False})):
            best, med = _report.timed(lambda kw=kw: rotor_stability(system, **kw), r)
            tail = f" ({verdict(1e3 * best, POINT_MS, 'ms')})" if not kw else ""
            print(f"  one point, {label}: {1e3 * best:.2f} ms (median {1e3 * med:.2f}){tail}")
            rep.figure(f"one point, {label}", 1e3 * best, "ms")
            rep.figure(f"one point, {label}: median", 1e3 * med, "ms")
        best, med = _report.timed(lambda: rotor_of_scenario(sc, build_model(sc.blade, sc.options, sc.turbine)), r)
        print(f"  build scenario -> RotorTower with a new blade model: {1e3 * best:.2f} ms (median {1e3 * med:.2f})")
        rep.figure("build with a new blade model", 1e3 * best, "ms")
        best, med = _report.timed(lambda: rotor_of_scenario(load_scenario(path)), r)
        print(f"  load + build, the blade model shared (operating values or tower changed): {1e3 * best:.2f} ms "
              f"(median {1e3 * med:.2f})")
        rep.figure("load + build, shared blade model", 1e3 * best, "ms")
        best, med = _report.timed(lambda: rotor_stability(rotor_of_scenario(load_scenario(path))).summary(), r)
        print(f"  one point end to end (load, build, stability, summary): {1e3 * best:.2f} ms (median "
              f"{1e3 * med:.2f})")
        rep.figure("one point end to end", 1e3 * best, "ms")
        target = DIAGRAM_S * a.points / 30
        for name in SWEEPS:
            for workers in (a.workers, 0):
                best, rows = min((diagram(path, name, a.points, workers) for _ in range(few)), key=lambda x: x[0])
                failed = sum(isinstance(z, str) for _, z in rows)
                where = f"{workers}-process pool (its start included)" if workers else "in this process"
                tail = f" ({verdict(best, target, 's')})" if workers == 2 else ""
                print(f"  {a.points}-point diagram over {name}, {where}: {best:.3f} s{tail}"
                      + (f" ({failed} points without a periodic solution)" if failed else ""))
                rep.figure(f"{a.points}-point diagram over {name}, {where}", best, "s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
