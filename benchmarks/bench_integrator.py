"""The time integrators (ETDRK4, the default, and the classical RK4): numerical damping of every mode against the
step, accuracy against DOP853, speed, and where the time of one ETD step goes.

Issue 13 ("Torsion a specialist would accept"): at the default 1 deg step every mode (flap, lag, torsion) of the
nonlinear simulation must decay at its linearized Floquet zeta within 5 % of |zeta| + 0.0005, for N = 1 and 3;
the simulator's speed at least 767x real time for N = 1 (the RK4's of the commit before; target 2000x).

1. Numerical damping: ``blade_sim.decay.mode_decay`` (a small perturbation along each Floquet eigenvector of the
   rated scenario, untrimmed, precone 7 deg, x_A/l = 0.001, its shear and shadow, started at rest, the induced
   velocity fixed) for N = 1 at V0/(Omega R) = 0.10 and 0.30 and N = 3 at 0.10, both methods, steps 0.25 to 4 deg:
   the table of zeta_time - zeta_floquet (rows: method and step, columns: modes), '!' on a value outside the
   criterion, 'unstable' where the run diverged (RK4 for N = 3 at 2 and 4 deg: the third torsion mode leaves its
   stability interval). ETD is within the criterion at every step (the torsion exactly: its error grows from 1e-9
   to 1e-5 with the step, against RK4's -0.007 at 1 deg); RK4 fails it in torsion at 1 deg and, for N = 3, in the
   higher torsion and lag modes down to 0.25 deg.
2. Accuracy: one revolution from the periodic start of the rated scenario (with its tower shadow, and without:
   smooth wind) against scipy's DOP853 at rtol 1e-12, atol 1e-14: max |q - q_ref| / max |q_ref| per method and step.
3. Speed: 100 revolutions at the default 1 deg step, no outputs, best of 5 (as bench_simulate), N = 1 and 3, both
   methods: the run time, x real time, the time of one step.
4. Where the time goes (N = 1, ``benchmarks/_profile_step.py``): a step of the compiled integrator with and without
   the aerodynamics (the kernel data's switch) splits it, in place, into the 4 aerodynamic force evaluations, the
   rest of the 4 right-hand sides (timed alone without aerodynamics) and the integrator's own work (stage sums,
   update, divergence check; for ETD also 13 6 x 6 matrix-vector products: 4 for the remainder g = q' - L0 q, 9 for
   the stages and the update, 10 of them on half the matrix since 154d6e5); compiled loops around each kernel
   alone (rhs, aero_forces, structural_forces, the parts of the aerodynamic quadrature, one small allocation, the
   matrix-vector products) split a right-hand side and the quadrature further.

   What it showed (December 2026, on a loaded 2-core machine, where the shares moved by several points from run to
   run; the run prints today's), at 24b09ab and again at 2211e65 (after the allocation-free inner loop of 154d6e5):
   the aerodynamic forces take 50-65 % of an ETD step, the rest of the four right-hand sides (all but the
   aerodynamics, in place) 30-40 %, the integrator's own work 4-16 % (ETD 0.3-0.7 us a step more than RK4 for
   N = 1, 5-15 %; N = 3: 15-30 %, its products growing as n^2). The loops around one kernel alone do not add up to
   the whole: structural_forces alone (0.1-0.3 us) is far cheaper than the 0.4-0.55 us of a right-hand side without
   aerodynamics in place (in a loop of its own parts of it are loop-invariant), so read them as the cost of the
   arithmetic, not of the kernel in place. In the quadrature (20 points, 45-55 ns a point) the strip loads and the
   projection of the loads on the modes take 40-50 % each, the section kinematics and air velocity about a tenth.
   So the 2000x target (a step in about 2.1 us) needs the right-hand side about 3x cheaper (0.5 us, against about
   0.8-0.9 us of aerodynamics and 0.4-0.55 us of the rest now), not the integrator.

Run: python benchmarks/bench_integrator.py [--quick] [--revs 100] [--repeats 5] [--no-profile]
                                           [--json PATH | --no-json]
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from dataclasses import replace

import _report
import numpy as np

STEPS_DEG = (0.25, 0.5, 1.0, 2.0, 4.0)
METHODS = ("etd", "rk4")
CASES = ((1, 0.10), (1, 0.30), (3, 0.10))  # (N, V0 / (Omega R)) of the damping table
BASELINE_N1 = 767.0  # x real time of N = 1 at 1 deg before the ETD (RK4, commit 1881b0b; issue 13)
TARGET_N1 = 2000.0


def tolerance(zeta_floquet: float) -> float:
    """The issue's criterion on zeta_time - zeta_floquet."""
    return 0.05 * abs(zeta_floquet) + 0.0005


def _scenario(n_modes: int, V_bar: float | None = None, shadow: float | None = None):
    from blade_sim.scenario import load_scenario

    sc = load_scenario(_report.scenario_path())
    opts = replace(sc.options, n_modes=n_modes)
    if shadow is not None:
        opts = replace(opts, shadow_amplitude=shadow)
    sc = replace(sc, options=opts)
    if V_bar is not None:
        sc = replace(sc, inputs=replace(sc.inputs, V0=V_bar * sc.turbine.tip_speed))
    return sc


def damping_table(rep, cases, steps, methods) -> None:
    from blade_sim.decay import mode_decay
    from blade_sim.errors import NumericalError
    from blade_sim.simulate import simulator_for
    from blade_sim.stability import stability

    print("1. Numerical damping: zeta_time - zeta_floquet of each mode (blade_sim.decay.mode_decay; '!': outside "
          "5 % |zeta| + 0.0005)")
    for n, V_bar in cases:
        sc = _scenario(n, V_bar)
        with warnings.catch_warnings():  # the expected warnings of the untrimmed cases: the angle of attack beyond
            # the linear range at 0.30, "the linear system is unstable" (torsion, from x_A alone)
            warnings.simplefilter("ignore", RuntimeWarning)
            sim = simulator_for(replace(sc, initial="rest"))
            st = stability(sim.model, sim.inputs)
        t0 = time.perf_counter()
        rows = {}
        labels = None
        for m in methods:
            for deg in steps:
                try:
                    res = mode_decay(sim.model, sim.inputs, st, method=m, max_substep=math.radians(deg))
                except NumericalError:  # SimulationDiverged: the method is unstable at this step
                    res = None
                except (np.linalg.LinAlgError, ValueError, FloatingPointError) as e:
                    res = f"failed ({type(e).__name__})"
                rows[(m, deg)] = res
                if isinstance(res, dict) and labels is None:
                    labels = list(res)
        if labels is None:
            print(f"   N = {n}, V0/(Omega R) = {V_bar:.2f}: every run failed")
            continue
        ref = next(r for r in rows.values() if isinstance(r, dict))
        w = 11
        print(f"\n   N = {n}, V0/(Omega R) = {V_bar:.2f} ({time.perf_counter() - t0:.1f} s)")
        print("   " + f"{'':12}" + "".join(f"{lb:>{w}}" for lb in labels))
        print("   " + f"{'zeta Floquet':12}" + "".join(f"{ref[lb].zeta_floquet:>{w}.5f}" for lb in labels))
        print("   " + f"{'criterion':12}" + "".join(f"{tolerance(ref[lb].zeta_floquet):>{w}.5f}" for lb in labels))
        print("   " + f"{'revolutions':12}" + "".join(f"{ref[lb].revolutions:>{w}d}" for lb in labels))
        tag = f"N = {n}, V/OR = {V_bar:.2f}"
        for (m, deg), res in rows.items():
            name = f"{m} {deg:g} deg"
            if res is None or isinstance(res, str):
                print("   " + f"{name:12}" + f"{'unstable' if res is None else res:>{w}}")
                rep.note(f"damping {tag}, {name}", "unstable" if res is None else res)
                continue
            cells = []
            for lb in labels:
                d = res[lb]
                bad = abs(d.error) >= tolerance(d.zeta_floquet)
                cells.append(f"{d.error:+.2e}" + ("!" if bad else " "))
                rep.figure(f"damping {tag}, {name}, {lb}: zeta error", d.error, "1", None)
            print("   " + f"{name:12}" + "".join(f"{c:>{w}}" for c in cells))
            if deg == 1.0:
                ok = all(abs(res[lb].error) < tolerance(res[lb].zeta_floquet) for lb in labels)
                rep.note(f"damping {tag}, {m} 1 deg: every mode within the criterion", ok)
    print()


def dop853_errors(rep, n_list, steps, methods) -> None:
    from blade_sim.errors import NumericalError
    from blade_sim.simulate import Simulator, simulator_for

    print("2. One revolution from the periodic start against DOP853 (rtol 1e-12, atol 1e-14): "
          "max |q - q_ref| / max |q_ref|")
    w = 10
    print("   " + f"{'':26}" + "".join(f"{f'{d:g} deg':>{w}}" for d in steps))
    for n in n_list:
        for shadow, wind in ((None, "rated shadow"), (0.0, "smooth")):
            base = simulator_for(_scenario(n, shadow=shadow))
            T = 2 * math.pi / base.model.Omega
            ref = base.solve_ivp(T, rtol=1e-12, atol=1e-14).y[:, -1]
            for m in methods:
                cells = []
                for deg in steps:
                    s = Simulator(base.model, base.inputs, q0=base.q, max_substep=math.radians(deg), induced="fixed",
                                  method=m)
                    name = f"DOP853 N = {n}, {wind}, {m} {deg:g} deg: state error"
                    try:
                        s.step(T)
                    except NumericalError:
                        cells.append("unstable")
                        rep.note(name, "unstable")
                        continue
                    e = float(np.max(np.abs(s.q - ref)) / np.max(np.abs(ref)))
                    cells.append(f"{e:.2e}")
                    rep.figure(name, e, "1", None)
                print("   " + f"{f'N = {n}, {wind}, {m}':26}" + "".join(f"{c:>{w}}" for c in cells))
    print()


def speed(rep, revs, repeats, n_list) -> None:
    """x real time at the default step, each method, N in n_list."""
    from blade_sim.simulate import Simulator, simulator_for

    print(f"3. Speed: {revs:g} revolutions at the default step, no outputs, best of {repeats}")
    for n in n_list:
        per_step = {}
        sc = _scenario(n)
        base = simulator_for(sc)
        T = 2 * math.pi / base.model.Omega
        turbine_time = revs * T
        for m in METHODS:
            sim = Simulator(base.model, base.inputs, q0=base.q, max_substep=base.max_substep, induced=base.induced,
                            method=m)
            state = sim.get_state()
            sim.step(T)  # warm-up (compilation is cached on disk), the exponentials of the step
            steps = math.ceil(base.model.Omega * turbine_time / base.max_substep - 1e-9)

            def run(sim=sim, state=state, turbine_time=turbine_time):
                sim.set_state(state)
                sim.step(turbine_time)

            t = _report.timed(run, repeats)[0]
            per_step[m] = t / steps
            x = turbine_time / t
            extra = ""
            if n == 1:
                extra = f"   {x / BASELINE_N1:.2f} of the RK4 before (767x), {x / TARGET_N1:.2f} of the 2000x target"
            print(f"   N = {n}, {m}: {1e3 * t:7.1f} ms  {x:7.0f}x real time  {1e6 * t / steps:6.2f} us a step{extra}")
            rep.figure(f"N = {n}, {m}: {revs:g} revolutions, best", 1e3 * t, "ms")
            rep.figure(f"N = {n}, {m}: x real time", x, "x", "higher")
            rep.figure(f"N = {n}, {m}: one step", 1e6 * t / steps, "us")
        print(f"   N = {n}: ETD / RK4 time a step {per_step['etd'] / per_step['rk4']:.2f}")
    print()


def where_the_time_goes(rep, calls: int) -> None:
    import _profile_step

    from blade_sim.simulate import simulator_for

    print("4. Where the time goes: one step, N = 1 (benchmarks/_profile_step.py; target 2000x = 2.1 us a step, "
          "0.5 us a right-hand side)")
    sim = simulator_for(_scenario(1))
    sim.step(2 * math.pi / sim.model.Omega / 36)  # the exponentials of the step
    t0 = time.perf_counter()
    p = _profile_step.profile(sim, calls)
    # the steps after the loops' compilation, next to their timing (the same load of the machine): 10 revolutions of
    # the compiled integrator, with and without the aerodynamics (the kernel data's switch)
    st = {(m, aero): _profile_step.integrator_step(sim, m, aero) for m in METHODS for aero in (True, False)}
    print(f"   (the loops compiled and ran in {time.perf_counter() - t0:.1f} s; "
          f"{sim.model.data.xa.shape[0]} aerodynamic points)")
    for k, v in p.items():
        rep.figure(f"profile N = 1: {k}", None if v is None else 1e9 * v, "ns")
    for (m, aero), v in st.items():
        rep.figure(f"profile N = 1: one {m} step{'' if aero else ' without aerodynamics'}",
                   None if v is None else 1e9 * v, "ns")
    e, e0, r, r0 = st[("etd", True)], st[("etd", False)], st[("rk4", True)], st[("rk4", False)]
    h0, mv = p.get("rhs without aerodynamics"), p.get("matrix-vector product")
    mv_c, mv_r = p.get("matrix-vector product, half the columns"), p.get("matrix-vector product, half the rows")
    mvs = None
    if mv is not None:  # the 13 products of a step: all full before 154d6e5, then 3 full, 6 + 4 on half the matrix
        mvs = 3 * mv + 6 * mv_c + 4 * mv_r if None not in (mv_c, mv_r) else 13 * mv
    if None in (e, e0, r, r0, h0):
        print("   (a figure is missing in this checkout: no split)")
        return

    def line(name, t, of, note=""):
        print(f"   {name:55} {1e9 * t:7.0f} ns  {100 * t / of:5.1f} %{note}")

    # the split of a step: aerodynamics in place (the step with it minus without), the rest of the 4 right-hand
    # sides (their loop without aerodynamics), the integrator's own work (the step without aerodynamics minus that)
    print("   a step of the integrator (in place: with and without the aerodynamics):")
    for m, full, bare in (("ETD", e, e0), ("RK4", r, r0)):
        own = bare - 4 * h0
        line(f"one {m} step", full, full, "   (target ~2100 ns)" if m == "ETD" else f"   ({full / e:.2f} of ETD)")
        line("  4 x aerodynamic forces (step - step without them)", full - bare, full)
        line("  4 x the rest of a right-hand side (structure, arrays)", 4 * h0, full)
        line("  the integrator's own work (stages, update, checks)", own, full)
        if m == "ETD" and mv is not None:
            line("    13 matrix-vector products (6 x 6), timed alone", mvs, full)
        rep.figure(f"profile N = 1: {m} step share, aerodynamics", 100 * (full - bare) / full, "%", None)
        rep.figure(f"profile N = 1: {m} step share, rest of the right-hand sides", 100 * 4 * h0 / full, "%", None)
        rep.figure(f"profile N = 1: {m} step share, integrator", 100 * own / full, "%", None)
    rhs, a, s = p.get("rhs"), p.get("aero_forces"), p.get("structural_forces")
    if None not in (rhs, a, s):
        print("   one right-hand side (loops around each kernel alone: their arithmetic, not their cost in place):")
        line("one right-hand side", rhs, rhs, "   (target ~500 ns)")
        line("  aero_forces", a, rhs)
        line("  structural_forces (+ field acceleration)", s, rhs)
        line("  the rest (its arrays, the sum, q' = [x', M^-1 F])", rhs - a - s, rhs)
    mo, se, sp = p.get("section_motion (all points)"), p.get("+ section_aero (all points)"), \
        p.get("+ strip (all points)")
    if a is not None and None not in (mo, se, sp):
        n_pts = sim.model.data.xa.shape[0]
        line("aero_forces", a, a, f"   ({1e9 * a / n_pts:.0f} ns a point)")
        line("  section_motion (the modal sums at the points)", mo, a)
        line("  section_aero (air velocity with shear, elastic)", se - mo, a)
        line("  strip (the section loads)", sp - se, a)
        line("  projection on the modes, the forces' array", a - sp, a)
    al = p.get("allocation")
    if al is not None:
        print(f"   {'one small array (np.empty and its release)':55} {1e9 * al:7.0f} ns")
    print()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a check that everything runs: N = 1 at 0.10 only, steps "
                    "1 and 4 deg, 10 revolutions once, a short profile")
    ap.add_argument("--revs", type=float, default=None, help="revolutions of the speed runs (default 100)")
    ap.add_argument("--repeats", type=int, default=None, help="speed runs, the best kept (default 5)")
    ap.add_argument("--calls", type=int, default=None, help="calls of each profiled kernel (default 200000)")
    ap.add_argument("--no-profile", action="store_true", help="skip part 4 (its loops compile in 10-20 s)")
    ap.add_argument("--parts", default="1234", help="which parts to run (default 1234)")
    a = _report.parse(ap, argv)
    q = a.quick
    revs = a.revs if a.revs is not None else (10.0 if q else 100.0)
    repeats = a.repeats if a.repeats is not None else (1 if q else 5)
    calls = a.calls if a.calls is not None else (20_000 if q else 200_000)
    cases = CASES[:1] if q else CASES
    steps = (1.0, 4.0) if q else STEPS_DEG
    n_list = (1,) if q else (1, 3)
    opts = {"quick": q, "revs": revs, "repeats": repeats, "calls": calls, "parts": a.parts}
    with _report.Report("bench_integrator", a, opts) as rep:
        backend = _report.kernel_backend()
        rep.note("kernel backend", backend)
        print(f"kernel backend: {backend}\n")
        if "1" in a.parts:
            damping_table(rep, cases, steps, METHODS)
        if "2" in a.parts:
            dop853_errors(rep, n_list, steps, METHODS)
        if "3" in a.parts:
            speed(rep, revs, repeats, n_list)
        if "4" in a.parts and not a.no_profile:
            where_the_time_goes(rep, calls)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
