"""Speed of the stability analysis on the Mod-0 blade (N = 1).

Targets (issue "Floquet stability, periodic equilibrium, trim, and the paper's results in one command"): one
operating point (trim + periodic equilibrium + linear and linearized stability) at most 5 ms; a 100-point sweep at
most 0.2 s; ``blade-sim paper`` end to end at most 60 s on 2 cores. Prints each with its parts; writes the figures
to a JSON report (benchmarks/_report.py).
Run: python benchmarks/bench_stability.py [--paper] [--points 100] [--repeats 20] [--json PATH | --no-json]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
import warnings

import _report
import numpy as np


def timed(f, repeats=5):
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paper", action="store_true", help="also time 'blade-sim paper' end to end")
    ap.add_argument("--points", type=int, default=100, help="points of the sweep (default 100)")
    ap.add_argument("--repeats", type=int, default=20, help="repetitions of the one-point timings (default 20; "
                    "the RK4 reference and the sweeps: 3, or --repeats when smaller)")
    a = _report.parse(ap, argv)
    from blade_sim.simulate import simulator_for
    from blade_sim.stability import stability
    from blade_sim.sweep import sweep

    with _report.Report("bench_stability", a, {"paper": a.paper, "points": a.points, "repeats": a.repeats}) as rep:
        periodic = _report.periodic()
        warnings.simplefilter("ignore")
        path = _report.scenario_path()
        sc = _report.load_scenario_with(path)
        sim = simulator_for(_report.load_scenario_with(path, {"simulation": {"initial": "rest"}}))
        m, inp = sim.model, sim.inputs
        theta_at, inputs_at = _report.trimmed_point(sc, sim)
        V = 1.5 * inp.V0  # V0/(Omega R) = 0.15: a trimmed point (theta_GS = -7.8 deg)

        def point():
            th = theta_at(V)
            return stability(m, inputs_at(V, th))

        point()  # warm-up (compiled kernels load from numba's cache)
        r, few = a.repeats, min(3, a.repeats)
        t_trim = timed(lambda: theta_at(V), r)
        st = point()
        t_pair = timed(lambda: periodic.floquet_pair(m, st.inputs), r)
        t_stab = timed(lambda: stability(m, st.inputs), r)
        t_all = timed(point, r)
        print(f"one operating point (N = 1, V0/(Omega R) = 0.15, trimmed; Magnus, {periodic.MAGNUS_STEPS} "
              f"steps/rev): trim {1e3 * t_trim:.2f} ms, monodromies + periodic solution {1e3 * t_pair:.2f} ms, "
              f"stability() with the Floquet analysis {1e3 * t_stab:.2f} ms; total {1e3 * t_all:.2f} ms (target 5 ms: "
              f"{'met' if t_all <= 5e-3 else 'missed'}, {5e-3 / t_all:.2f}x)")
        rep.note("Magnus steps per revolution", periodic.MAGNUS_STEPS)
        rep.figure("one point: trim", 1e3 * t_trim, "ms")
        rep.figure("one point: monodromies + periodic solution", 1e3 * t_pair, "ms")
        rep.figure("one point: stability()", 1e3 * t_stab, "ms")
        rep.figure("one point: total", 1e3 * t_all, "ms")
        ref = stability(m, st.inputs, method="rk4", n_steps=1440)
        t_rk4 = timed(lambda: stability(m, st.inputs, method="rk4", n_steps=1440), few)
        dz = max(float(np.max(np.abs(np.sort(a_.zeta) - np.sort(b.zeta))))
                 for a_, b in ((ref.linear, st.linear), (ref.linearized, st.linearized)))
        print(f"  for comparison, RK4 with 1440 steps/rev: {1e3 * t_rk4:.1f} ms ({t_rk4 / t_stab:.0f}x slower); "
              f"largest zeta difference {dz:.1e} (RK4's own error on the 29.6/rev torsion)")
        rep.figure("one point: stability(), RK4 1440 steps/rev", 1e3 * t_rk4, "ms")
        rep.figure("one point: largest zeta difference Magnus - RK4", dz, "", None)
        vals = np.linspace(0.05, 0.40, a.points)
        for label, kw in (("default executor", {}),
                          ("in this process", {"executor": _report.SerialExecutor(), "chunk": a.points})):
            best = math.inf
            for _ in range(few):
                t = time.perf_counter()
                sweep(path, "V0_over_tip_speed", vals, progress=False, **kw)
                best = min(best, time.perf_counter() - t)
            target = 0.2 * a.points / 100
            print(f"{a.points}-point sweep of V0_over_tip_speed (linear + linearized), {label}: {best:.3f} s (target "
                  f"{target:g} s: {'met' if best <= target else 'missed'}, {target / best:.2f}x)")
            rep.figure(f"{a.points}-point sweep, {label}", best, "s")
        if a.paper:
            # the blade_sim measured here, first on the subprocess's path (its cwd: a folder with no package in it)
            lib = _report.library_checkout()
            env = dict(os.environ, PYTHONPATH=os.pathsep.join(
                [str(lib)] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])))
            with tempfile.TemporaryDirectory() as d:
                t = time.perf_counter()
                subprocess.run([sys.executable, "-m", "blade_sim", "paper", "--out", d], check=True,
                               capture_output=True, cwd=d, env=env)
                tp = time.perf_counter() - t
            print(f"blade-sim paper end to end: {tp:.1f} s (target 60 s: {'met' if tp <= 60 else 'missed'})")
            rep.figure("blade-sim paper end to end", tp, "s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
