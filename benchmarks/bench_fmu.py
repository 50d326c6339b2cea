"""BladeSim.fmu in fmpy: 10 ms communication steps, inputs set every step, 100 revolutions (150 s of turbine time).

Target (issue "The FMU"): at least 200x real time, i.e. at most 50 us a doStep, for the FMU's default settings.
pythonfmu and fmpy alone cost about 12 us a step, 29 us with inputs, on a trivial slave (issue text).

Each FMU run is a fresh interpreter that has not imported blade_sim, as a host is: the FMU runs its own copy of the
package (from the per-user cache, see fmu/blade_sim_fmu.py). A step is setReal of 4 inputs, doStep, getReal of 5
outputs. Printed for the default (use_numba = true) and for use_numba = false (numpy kernels): the time a step
(best of --repeats runs), the ratio to real time, the model itself (Simulator.step_values with the same inputs,
in the same process after the FMU run, the FMU's copy of blade_sim) and the rest, the per-doStep overhead beyond
the model (fmpy, pythonfmu, the slave's Python). With --compile also the first instantiation on a machine (empty
cache: numba compiles) and a later one (loads from the cache). The figures also go to a JSON report
(benchmarks/_report.py).
Run: python benchmarks/bench_fmu.py [--revs N] [--repeats K] [--compile] [--json PATH | --no-json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _report  # the standard library only at import: the child must import blade_sim through the FMU alone

STEP = 0.01
INS = ("V0", "theta_GS", "hub_acc_fa", "hub_acc_ss")
OUTS = ("tip_flap", "tip_lag", "hub_FZ", "hub_FY", "aero_power")


def inputs(k):
    """The inputs of step k: wind and hub acceleration varying every step."""
    return [7.96 + 0.1 * math.sin(0.01 * k), 0.0, 0.01 * math.sin(0.3 * k), 0.0]


def child(fmu, n_steps, repeats, use_numba):
    """In a fresh interpreter: instantiate, initialize, run; prints a JSON line."""
    import shutil

    t0 = time.perf_counter()
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    unz = extract(fmu)
    md = read_model_description(unz)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="BladeSim", instanceName="bench")
    s.instantiate()
    if use_numba is not None:
        s.setBoolean([vr["use_numba"]], [use_numba])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    t_init = time.perf_counter() - t0
    ins = [vr[k] for k in INS]
    outs = [vr[k] for k in OUTS]
    t = 0.0
    for k in range(50):  # warm-up
        s.setReal(ins, inputs(k))
        s.doStep(t, STEP)
        s.getReal(outs)
        t += STEP
    best = math.inf
    for _ in range(repeats):
        t1 = time.perf_counter()
        for k in range(n_steps):
            s.setReal(ins, inputs(k))
            s.doStep(t, STEP)
            s.getReal(outs)
            t += STEP
        best = min(best, time.perf_counter() - t1)
    s.terminate()
    s.freeInstance()
    # the model alone in the same process, with the FMU's copy of blade_sim (already imported by the FMU)
    mo = model_only(n_steps, repeats, use_numba is not False)
    shutil.rmtree(unz, ignore_errors=True)
    import blade_sim

    print(json.dumps({"init": t_init, "run": best, "model": mo, "package": blade_sim.__file__}), flush=True)
    os._exit(0)  # skip pythonfmu's interpreter teardown (a double release there, see fmu/host/README.md)


def run_child(fmu, n_steps, repeats, use_numba, env=None):
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_fmu; "
            f"bench_fmu.child({str(fmu)!r}, {n_steps}, {repeats}, {use_numba!r})")
    e = dict(os.environ)
    e.update(env or {})
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, cwd=tempfile.gettempdir())
    if r.returncode != 0:
        raise RuntimeError(r.stderr)
    return json.loads(r.stdout.strip().splitlines()[-1])


def model_only(n_steps, repeats, use_numba):
    """Simulator.step_values as the FMU calls it (its default scenario and parameters)."""
    sim = _report.fmu_like_simulator(use_numba)
    vals = [7.96, 0.15, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    for _ in range(50):
        sim.step_values(STEP, vals)
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(n_steps):
            V0, th, afa, ass = inputs(k)
            vals = [V0, 0.15, 0.0, th, 0.0, afa, ass, 0.0, 0.0]
            sim.step_values(STEP, vals)
            sim.outputs.values.tolist()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=float, default=100.0, help="revolutions of the default run (default 100; the "
                    "numpy kernels run a tenth of it)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of the default case (default 3; numpy: 2, or "
                    "--repeats when smaller)")
    ap.add_argument("--compile", action="store_true", help="also time the first instantiation on a machine (empty "
                    "cache) and a later one")
    a = _report.parse(ap, argv)
    with _report.Report("bench_fmu", a, {"revs": a.revs, "repeats": a.repeats, "compile": a.compile}) as rep:
        revs, repeats = a.revs, a.repeats
        T = 2 * math.pi / (4 * math.pi / 3)
        n = int(round(revs * T / STEP))

        with tempfile.TemporaryDirectory() as d:
            fmu = _report.build_fmu(Path(d) / "BladeSim.fmu")
            if a.compile:  # an empty cache: the first instantiation on a machine, then a later one
                env = {"BLADE_SIM_CACHE_DIR": str(Path(d) / "cache")}
                first = run_child(fmu, 10, 1, None, env)
                later = run_child(fmu, 10, 1, None, env)
                print(f"instantiation and initialization (default, use_numba = true): first on a machine (numba "
                      f"compiles into the cache) {first['init']:.1f} s, later ones (loaded from it) "
                      f"{later['init']:.2f} s")
                rep.figure("instantiation + initialization, first on a machine", first["init"], "s")
                rep.figure("instantiation + initialization, later", later["init"], "s")
            for use_numba, label, key in ((None, "default (use_numba = true)", "default"),
                                          (False, "use_numba = false (numpy)", "numpy")):
                reps = repeats if use_numba is None else min(2, repeats)
                nn = n if use_numba is None else max(1, n // 10)  # the numpy kernels: a tenth of the run
                r = run_child(fmu, nn, reps, use_numba)
                mo = r["model"]
                el, us, us_model = r["run"], 1e6 * r["run"] / nn, 1e6 * mo / nn
                x = nn * STEP / el
                print(f"{label:27s}: {nn * STEP / T:g} revolutions, {nn} doSteps of 10 ms in {el:.2f} s = "
                      f"{us:.1f} us a step, {x:.0f}x real time (target 200x: {'met' if x >= 200 else 'NOT met'}, "
                      f"{x / 200:.2f} of it); "
                      f"the model alone (Simulator.step_values) {us_model:.1f} us, the overhead beyond the model "
                      f"(fmpy, pythonfmu, the slave) {us - us_model:.1f} us a doStep; instantiation + initialization "
                      f"{r['init']:.2f} s")
                rep.figure(f"{key}: doStep", us, "us")
                rep.figure(f"{key}: x real time", x, "x", "higher")
                rep.figure(f"{key}: the model alone (Simulator.step_values)", us_model, "us")
                rep.figure(f"{key}: overhead beyond the model", us - us_model, "us")
                rep.figure(f"{key}: instantiation + initialization", r["init"], "s")
                rep.note(f"{key}: package run by the FMU", r["package"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
