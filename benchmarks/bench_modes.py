"""Time of a converged modal solve: Mod-0 and a uniform beam, 3 DOF x 4 modes, frequencies converged to 1e-4.

Target (issue "Blade structure"): at most 5 ms for the Mod-0 blade. Prints the median of repeated solves, the
mesh the convergence loop chose, and the true frequency error against a 640-element reference; writes the figures
to a JSON report (benchmarks/_report.py).
Run: python benchmarks/bench_modes.py [--repeats 200] [--json PATH | --no-json]
"""

from __future__ import annotations

import argparse
import statistics
import time

import _report
import numpy as np

TARGET_MS = 5.0
DOFS = ("flap", "lag", "torsion")


def bench(name, blade, omega, repeats, rep):
    from blade_sim.modes import solve_modes

    solve_modes(blade, omega, 4, tol=1e-4)  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        r = solve_modes(blade, omega, 4, tol=1e-4)
        times.append(time.perf_counter() - t)
    ref = solve_modes(blade, omega, 4, n_elements=640)
    err = max(np.max(np.abs(r[d].frequencies / ref[d].frequencies - 1)) for d in DOFS)
    ms = 1e3 * statistics.median(times)
    print(f"{name:28s} {ms:7.2f} ms (min {1e3 * min(times):.2f})  {r.n_elements:4d} elements  "
          f"max true freq error {err:.1e}  target {TARGET_MS} ms -> {TARGET_MS / ms:.1f}x margin")
    rep.figure(f"{name}: median", ms, "ms")
    rep.figure(f"{name}: min", 1e3 * min(times), "ms")
    rep.figure(f"{name}: elements", r.n_elements, "", None)
    rep.figure(f"{name}: max true freq error", err, "", None)
    return ms


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200, help="solves per blade (default 200)")
    a = _report.parse(ap, argv)
    from blade_sim.blade import BUILTIN_BLADES, load_blade, uniform_blade
    from blade_sim.constants import PAPER

    with _report.Report("bench_modes", a, {"repeats": a.repeats}) as rep:
        print(f"converged modal solve, 3 DOF x 4 modes, tol 1e-4 (median of {a.repeats})")
        bench("Mod-0 (11 stations, 40 rpm)", load_blade(BUILTIN_BLADES["mod0"]), PAPER.Omega, a.repeats, rep)
        bench("uniform beam (lambda = 6)", uniform_blade(length=1.0, mass=1.0, EI_flap=1.0, GJ=1.0, k_m=0.1), 6.0,
              a.repeats, rep)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
