"""Speed of the stability analysis on the Mod-0 blade (N = 1).

Targets (issue "Floquet stability, periodic equilibrium, trim, and the paper's results in one command"): one
operating point (trim + periodic equilibrium + linear and linearized stability) at most 5 ms; a 100-point sweep at
most 0.2 s; ``blade-sim paper`` end to end at most 60 s on 2 cores. Prints each with its parts.
Run: python benchmarks/bench_stability.py [--paper]
"""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from blade_sim.equilibrium import MAGNUS_STEPS, floquet_pair
from blade_sim.scenario import load_scenario
from blade_sim.simulate import simulator_for
from blade_sim.stability import stability
from blade_sim.sweep import _Serial, sweep
from blade_sim.trim import trim

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "mod0_rated.toml"


def timed(f, repeats=5):
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def main():
    warnings.simplefilter("ignore")
    sc = load_scenario(SCENARIO)
    sim = simulator_for(replace(sc, initial="rest"))
    m, inp = sim.model, sim.inputs
    rotor = m.rigid_rotor
    V = 1.5 * inp.V0  # V0/(Omega R) = 0.15: a trimmed point (theta_GS = -7.8 deg)

    def point():
        tp = trim(sc.blade, V, turbine=sc.turbine, rotor=rotor)
        nu = m.operating_point(V, tp.theta_GS).nu
        return stability(m, replace(inp, V0=V, theta_GS=tp.theta_GS, nu=nu))

    point()  # warm-up (compiled kernels load from numba's cache)
    t_trim = timed(lambda: trim(sc.blade, V, turbine=sc.turbine, rotor=rotor), 20)
    st = point()
    t_pair = timed(lambda: floquet_pair(m, st.inputs), 20)
    t_stab = timed(lambda: stability(m, st.inputs), 20)
    t_all = timed(point, 20)
    print(f"one operating point (N = 1, V0/(Omega R) = 0.15, trimmed; Magnus, {MAGNUS_STEPS} steps/rev): trim "
          f"{1e3 * t_trim:.2f} ms, monodromies + periodic solution {1e3 * t_pair:.2f} ms, stability() with the Floquet "
          f"analysis {1e3 * t_stab:.2f} ms; total {1e3 * t_all:.2f} ms (target 5 ms: {'met' if t_all <= 5e-3 else 'missed'}, "
          f"{5e-3 / t_all:.2f}x)")
    ref = stability(m, st.inputs, method="rk4", n_steps=1440)
    t_rk4 = timed(lambda: stability(m, st.inputs, method="rk4", n_steps=1440), 3)
    dz = max(float(np.max(np.abs(np.sort(a.zeta) - np.sort(b.zeta))))
             for a, b in ((ref.linear, st.linear), (ref.linearized, st.linearized)))
    print(f"  for comparison, RK4 with 1440 steps/rev: {1e3 * t_rk4:.1f} ms ({t_rk4 / t_stab:.0f}x slower); "
          f"largest zeta difference {dz:.1e} (RK4's own error on the 29.6/rev torsion)")
    vals = np.linspace(0.05, 0.40, 100)
    for label, kw in (("default executor", {}), ("in this process", {"executor": _Serial(), "chunk": 100})):
        best = math.inf
        for _ in range(3):
            t = time.perf_counter()
            sweep(SCENARIO, "V0_over_tip_speed", vals, progress=False, **kw)
            best = min(best, time.perf_counter() - t)
        print(f"100-point sweep of V0_over_tip_speed (linear + linearized), {label}: {best:.3f} s (target 0.2 s: "
              f"{'met' if best <= 0.2 else 'missed'}, {0.2 / best:.2f}x)")
    if "--paper" in sys.argv:
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "blade_sim", "paper", "--out", d], check=True,
                           capture_output=True)
            tp = time.perf_counter() - t
        print(f"blade-sim paper end to end: {tp:.1f} s (target 60 s: {'met' if tp <= 60 else 'missed'})")


if __name__ == "__main__":
    main()
