"""Speed of the time-domain simulator on the Mod-0 blade (nonlinear, 1 deg steps, 100 revolutions).

The simulator's default integrator (ETDRK4 since b15b79a, the classical RK4 before; four right-hand sides a step
either way); bench_integrator.py compares the two methods on one checkout and splits a step's time.

Targets (issue "Aeroelastic equations of motion and the nonlinear time-domain simulator"): N = 1 at least 2000x
faster than real time (100 revolutions = 150 s of turbine time in at most 75 ms), N = 3 at least 300x.
Prints the run time without outputs, with all outputs recorded every step (1 deg), the cost of one right-hand
side, and the ratios to real time and to the targets; writes the figures to a JSON report (benchmarks/_report.py).
Run: python benchmarks/bench_simulate.py [--revs 100] [--repeats 5] [--json PATH | --no-json]
"""

from __future__ import annotations

import argparse
import math
import time

import _report

TARGET = {1: 2000.0, 3: 300.0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=float, default=100.0, help="revolutions per run (default 100)")
    ap.add_argument("--repeats", type=int, default=5, help="runs without outputs (default 5; with outputs: 3, "
                    "or --repeats when smaller)")
    ap.add_argument("--calls", type=int, default=20000, help="right-hand-side calls timed (default 20000)")
    a = _report.parse(ap, argv)
    from blade_sim.simulate import simulator_for

    with _report.Report("bench_simulate", a, {"revs": a.revs, "repeats": a.repeats, "calls": a.calls}) as rep:
        backend = _report.kernel_backend()
        rep.note("kernel backend", backend)
        print(f"kernel backend: {backend}")
        path = _report.scenario_path()
        revs = a.revs
        steps = int(round(360 * revs))
        for n in (1, 3):
            sc = _report.load_scenario_with(path, {"model": {"n_modes": n}})
            sim = simulator_for(sc)
            T = 2 * math.pi / _report.rotor_speed(sc)
            state = sim.get_state()
            sim.step(T)  # warm-up (compilation is cached on disk)
            turbine_time = revs * T

            def run_plain(sim=sim, state=state, turbine_time=turbine_time):
                sim.set_state(state)
                sim.step(turbine_time)

            def run_out(sim=sim, state=state, turbine_time=turbine_time, T=T):
                sim.set_state(state)
                sim.run(turbine_time, T / 360)

            t1, m1 = _report.timed(run_plain, a.repeats)
            t2, m2 = _report.timed(run_out, min(3, a.repeats))
            k = a.calls
            kernel = _report.rhs_kernel_call(sim)
            per_call = None
            if kernel is not None:
                t0 = time.perf_counter()
                for _ in range(k):
                    kernel()
                per_call = (time.perf_counter() - t0) / k
            q, inputs, model = sim.q, sim.inputs, sim.model
            t0 = time.perf_counter()
            for _ in range(k):
                model.rhs(0.1, q, inputs)
            per_rhs = (time.perf_counter() - t0) / k
            method = getattr(sim, "method", "rk4")  # a checkout without the choice: RK4
            rep.note("integrator", method)
            print(f"N = {n}: {revs:g} revolutions ({turbine_time:.1f} s turbine time, {steps} {method.upper()} steps)")
            print(f"   states only          {1e3 * t1:8.1f} ms (median {1e3 * m1:.1f})  "
                  f"{turbine_time / t1:7.0f}x real time"
                  f"  target {TARGET[n]:.0f}x -> {turbine_time / t1 / TARGET[n]:.2f} of target")
            print(f"   + outputs every 1 deg {1e3 * t2:8.1f} ms (median {1e3 * m2:.1f})  "
                  f"{turbine_time / t2:7.0f}x real time")
            call = "n/a (this library does not expose the compiled kernel)" if per_call is None else \
                f"{1e6 * per_call:.2f} us"
            print(f"   one right-hand side from Python {call} (call overhead included); "
                  f"inside the loop {1e6 * t1 / (4 * steps):.2f} us per evaluation")
            print(f"   one right-hand side through BladeModel.rhs (public API) {1e6 * per_rhs:.2f} us")
            p = f"N = {n}: "
            rep.figure(p + "states only, best", 1e3 * t1, "ms")
            rep.figure(p + "states only, median", 1e3 * m1, "ms")
            rep.figure(p + "states only, x real time", turbine_time / t1, "x", "higher")
            rep.figure(p + "+ outputs every 1 deg, best", 1e3 * t2, "ms")
            rep.figure(p + "+ outputs every 1 deg, median", 1e3 * m2, "ms")
            rep.figure(p + "right-hand side from Python", None if per_call is None else 1e6 * per_call, "us")
            rep.figure(p + "right-hand side inside the loop", 1e6 * t1 / (4 * steps), "us")
            rep.figure(p + "BladeModel.rhs call", 1e6 * per_rhs, "us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
