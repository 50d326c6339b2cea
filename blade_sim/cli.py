"""The ``blade-sim`` command line, the application layer on top of the library and of the packages above it: the
library's commands, ``run`` (a scenario recorded by the recorders of ``viewers/``; the co-simulation scenario run
by ``fmu/``, each blade FMU recording itself), and the commands that ``fmu.cli`` and ``viewers.cli`` register.
This is the only module of ``blade_sim`` that imports ``fmu`` or ``viewers``. Bad input prints one line naming
the file, field and rule, and exits 2; so does a command whose optional package is not installed."""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from contextlib import contextmanager
from pathlib import Path

from .errors import InputError, NumericalError
from .run_files import RunFiles, out_dir, out_file

__all__ = ["main"]








def cmd_modes(args) -> int:
    from .modes import DOFS, solve_modes
    from .scenario import load_blade_or_scenario

    sc = load_blade_or_scenario(args.file)
    n = args.n_modes if args.n_modes is not None else sc.options.n_modes
    modes = solve_modes(sc.blade, sc.rotor_speed, n, precone=sc.blade.precone, tol=args.tol)
    if args.json:
        print(json.dumps(modes.to_dict()))
    else:
        rpm = sc.rotor_speed * 30 / 3.141592653589793
        print(f"{sc.blade.name}: l = {sc.blade.length:.3f} m, e1 = {sc.blade.hub_offset:.3f} m, "
              f"mass {sc.blade.total_mass:.1f} kg, {rpm:.2f} rpm, precone {math.degrees(sc.blade.precone):.2f} deg, "
              f"{modes.n_elements} elements")
        print(f"{'dof':8s} {'mode':>4s} {'per rev':>10s} {'Hz':>10s} {'rad/s':>10s} {'est. error':>12s}")
        for d in DOFS:
            ms = modes[d]
            for k in range(ms.n_modes):
                print(f"{d:8s} {k + 1:4d} {modes.per_rev(d)[k]:10.4f} {modes.hz(d)[k]:10.4f} "
                      f"{ms.frequencies[k]:10.4f} {ms.error_estimate[k]:12.1e}")
    if args.plot:
        from .plotting import plot_modes

        plot_modes(modes, args.plot)
        if not args.json:
            print(f"wrote {args.plot}")
    return 0






def _number(kind, lo: float, hi: float, open_lo: bool = False):
    """An argparse type: a finite number of ``kind`` (int or float) in [lo, hi] ((lo, hi] when open_lo)."""
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {'an integer' if kind is int else 'a number'}, got "
                                             f"{text!r}") from None
        if not (math.isfinite(v) and (lo < v if open_lo else lo <= v) and v <= hi):
            raise argparse.ArgumentTypeError(f"must lie in {'(' if open_lo else '['}{lo:g}, {hi:g}], got {text!r}")
        return v

    return parse


_positive_int = _number(int, 1, 2**31)
_n_modes = _number(int, 1, 10)  # the range of the scenario key model.n_modes
_tol = _number(float, 1e-10, 0.1)  # modes --tol: below, the mesh would be refined past double precision
_revs = _number(float, 0.0, 1e5, open_lo=True)  # run and simulate: the range of simulation.revolutions
_port = _number(int, 1, 65535)


def _duration(args, sc):
    """The run's duration (s) from ``--revs`` (None: the scenario's), checked against the scenario's output step."""
    from .scenario import MAX_SAMPLES

    if args.revs is None:
        return None
    d = args.revs * 2 * math.pi / sc.turbine.Omega
    n = d / sc.output_dt
    if not 0.5 <= n <= MAX_SAMPLES + 0.5:
        raise InputError(sc.source, "--revs", f"{args.revs:g} revolutions give {n:.3g} output steps of "
                         f"{sc.output_dt:g} s; 1 to {MAX_SAMPLES:g} are allowed")
    return d


def cmd_simulate(args) -> int:
    from .stop import stop_on_signals

    with stop_on_signals():  # from the start: a signal during the set-up stops the run at its first revolution
        return _simulate(args)


def _simulate(args) -> int:
    from .scenario import load_scenario
    from .simulate import simulate_scenario

    sc = load_scenario(args.scenario)
    T = 2 * math.pi / sc.turbine.Omega
    duration = _duration(args, sc)
    out = Path(args.out or f"{sc.name}_outputs.csv")
    with RunFiles(out.parent, sc.name, "--out") as files:
        res = simulate_scenario(sc, duration)
        res.save_csv(files.part(out.name))
        files.commit()
    if res.status == -1:  # what was computed before the divergence is kept in the table
        print(f"blade-sim: {res.message}; {len(res.t)} samples -> {out}", file=sys.stderr)
        return 1
    Om = sc.turbine.Omega
    s = res.moment_scale
    n_rev = (res.t[-1] - res.t[0]) / T
    print(f"{sc.name}: {n_rev:.2f} revolutions, {len(res.t)} samples -> {out}"
          + (f"  ({res.message} at t = {res.t[-1]:.4f} s)" if res.interrupted else ""))
    last = res.last_revolution(Om)
    print(f"last revolution: tip flap mean {res['tip_flap'][last].mean():+.4f} m, "
          f"cyclic {res.cyclic('tip_flap', Om):.4f} m;"
          f" tip lag mean {res['tip_lag'][last].mean():+.4f} m, cyclic {res.cyclic('tip_lag', Om):.4f} m")
    print(f"cyclic root moments / (M_b Omega^2 l^2 = {s:.4g} N m): out-of-plane {res.cyclic('root_M_out', Om) / s:.5f} "
          f"(moment-curvature {res.cyclic('mc_M_out', Om) / s:.5f}), in-plane {res.cyclic('root_M_in', Om) / s:.5f} "
          f"(moment-curvature {res.cyclic('mc_M_in', Om) / s:.5f})")
    print(f"aerodynamic power (one blade) {res['aero_power'][last].mean() / 1e3:.2f} kW")
    print(_lift_range(sc).sentence())
    for line in _tower_note(sc):
        print(line)
    if args.plot:
        from .plotting import plot_response

        plot_response(res, Om, args.plot)
        print(f"wrote {args.plot}")
    return _exit_code(res.message)


def _trimmed(args, sc):
    """(scenario, note): with ``--trimmed`` the scenario at the pitch of constant power, else as it is."""
    if not args.trimmed:
        return sc, None
    from .operating import trim_scenario

    sc, tp = trim_scenario(sc)
    if tp.status != "trimmed":
        raise InputError(sc.source, "--trimmed", f"V0 = {sc.inputs.V0:.4g} m/s is untrimmable: at most "
                         f"{tp.max_power / 1e3:.1f} kW")
    return sc, f"trimmed theta_GS = {math.degrees(tp.theta_GS):.4f} deg"


def cmd_stability(args) -> int:
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    if (args.out or args.plot) and not args.sweep:
        raise InputError(sc.source, "--out" if args.out else "--plot", "writes a sweep's table or figure: give --sweep")
    if args.sweep:
        return _stability_sweep(args, sc)
    if sc.tower is not None:  # the rotor on its tower as one periodic system
        return _stability_rotor(args, sc)
    from .model import build_model
    from .operating import lift_range, operating_point
    from .stability import stability

    sc, trim_note = _trimmed(args, sc)
    model = build_model(sc.blade, sc.options, sc.turbine)
    inputs, _ = operating_point(sc, model)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # they are in st.notes, printed below
        st = stability(model, inputs, linearized=not args.linear_only, check_steps=True)
    out = st.summary()
    lr = lift_range(model, inputs)
    out.update(lr.summary())
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{sc.name}: V0 = {inputs.V0:.3f} m/s (V0/(Omega R) = {inputs.V0 / sc.turbine.tip_speed:.4f}), "
          f"theta_GS = {math.degrees(inputs.theta_GS):.4f} deg" + (f" ({trim_note})" if trim_note else ""))
    print(f"{'mode':10s} {'zeta linear':>12s} {'zeta linearized':>16s}   (units of Omega; {st.n_steps} Magnus "
          f"steps/rev, change with twice the steps {st.step_error:.1e}; min |1 - Lambda| "
          f"{st.linear.min_distance_to_one:.3g})")
    for lab, z in out["zeta_linear"].items():
        zn = out.get("zeta_linearized", {}).get(lab, float("nan"))
        print(f"{lab:10s} {z:12.6f} {zn:16.6f}")
    print(f"least stable: {st.least_stable('linear')} (linear), "
          + (f"{st.least_stable('linearized')} (linearized)" if st.linearized is not None else ""))
    print(lr.sentence())
    for n in st.notes:
        print(f"note: {n}")
    return 0


@contextmanager
def _written(path, option: str):
    """The temporary name (NAME.part) to write ``path`` under, renamed into place when the block ends normally and
    removed when it does not (``RunFiles``)."""
    p = Path(path)
    with RunFiles(p.parent, p.name, option) as files:
        part = files.part(p.name)
        try:
            yield part
        except BaseException:
            part.unlink(missing_ok=True)
            raise
        files.commit()


def _stability_sweep(args, sc) -> int:
    """``cmd_stability --sweep``: the isolated blade, or the rotor on its tower (``blade_sim.sweep``)."""
    from .sweep import parse_sweep, sweep

    name, values = parse_sweep(args.sweep)
    res = sweep(args.scenario, name, values, trimmed=args.trimmed, linearized=not args.linear_only,
                workers=args.workers)
    if args.out:
        with _written(args.out, "--out") as part:
            res.save_csv(part)
    if args.plot:
        from .plotting import plot_sweep

        with _written(args.plot, "--plot") as part:
            plot_sweep(res, part)
    if args.json:
        print(json.dumps({"parameter": name, "trimmed": args.trimmed, "points": res.public_rows()}))
        return 0
    labels = res.labels()
    what = "the rotor on its tower" if sc.tower is not None else "the isolated blade"
    trim = "trimmed to constant power" if args.trimmed else "theta_GS as given"
    print(f"{sc.name}: sweep of {name}, {what} ({trim}); zeta in units of Omega, linear / linearized")
    print(f"{name:>18s} {'theta_GS':>9s} " + " ".join(f"{lab:>19s}" for lab in labels))
    for r in res.public_rows():
        zl, zn = r.get("zeta_linear", {}), r.get("zeta_linearized", {})
        cells = " ".join(f"{zl.get(lab, float('nan')):9.5f}/{zn.get(lab, float('nan')):9.5f}" for lab in labels)
        print(f"{r['value']:18.6g} {r['theta_GS_deg']:9.3f} {cells}" + ("  " + "; ".join(r["notes"]) if r["notes"]
                                                                        else ""))
    return 0


def cmd_campbell(args) -> int:
    """``blade-sim campbell``: campbell.csv and campbell.png in the --out folder (``blade_sim.campbell``)."""
    import numpy as np

    from .campbell import campbell, write_csv
    from .plotting import plot_campbell
    from .scenario import load_scenario
    from .sweep import parse_sweep

    sc = load_scenario(args.scenario)
    name, values = parse_sweep(args.sweep, min_count=2)
    with RunFiles(args.out, "campbell", "--out") as files:  # the folder checked (and locked) before the work
        c = campbell(args.scenario, name, values, trimmed=args.trimmed, linearized=not args.linear_only,
                     workers=args.workers)
        parts = [files.part("campbell.csv"), files.part("campbell.png")]
        try:
            write_csv(c, parts[0])
            plot_campbell(c, parts[1], damping=args.damping, max_hz=args.max_hz, harmonics=args.harmonics)
        except BaseException:
            for part in parts:
                part.unlink(missing_ok=True)
            raise
        written = files.commit()
    if not c.labels:
        first = next((r["notes"][0] for r in c.sweep.rows if r["notes"]), "")
        print(f"blade-sim: error: no point of the sweep has a result ({first}); wrote {', '.join(map(str, written))}",
              file=sys.stderr)
        return 1
    kind = "linearized" if "linearized" in c.kinds else "linear"
    crossings = c.crossings(kind, args.harmonics)
    if args.json:
        def cells(a):
            return [None if not math.isfinite(v) else float(v) for v in a]

        tables = {k: {q: {lab: cells(t[:, m]) for m, lab in enumerate(c.labels)} for q, t in
                      (("f_hz", c.hz(k)), ("f_per_rev", c.per_rev[k]), ("zeta", c.zeta[k]),
                       ("damping_ratio", c.damping_ratio(k)))} for k in c.kinds}
        print(json.dumps({"scenario": c.scenario, "system": c.system, "parameter": name, "trimmed": c.trimmed,
                          "values": cells(c.values), "speed_rpm": cells(c.speed_rpm), "labels": list(c.labels),
                          **tables, "crossings": [{"label": lab, "harmonic": n, "value": v}
                                                  for lab, n, v in crossings],
                          "files": [str(f) for f in written]}))
        return 0
    what = "the rotor on its tower" if c.system == "rotor-tower" else "the isolated blade"
    print(f"{c.scenario}: Campbell diagram of {what} along {name}, {len(values)} points from {values[0]:g} to "
          f"{values[-1]:g} ({'trimmed to constant power' if c.trimmed else 'theta_GS as given'}; {kind})")
    hz, dr = c.hz(kind), c.damping_ratio(kind)
    print(f"{'mode':18s} {'f (Hz)':>17s} {'damping ratio':>17s}")
    for m, lab in enumerate(c.labels):
        f, d = hz[:, m], dr[:, m]
        if np.any(np.isfinite(f)):
            print(f"{lab:18s} {np.nanmin(f):8.4f}..{np.nanmax(f):<8.4f}{np.nanmin(d):8.4f}..{np.nanmax(d):<8.4f}")
    for lab, n, v in crossings:
        print(f"{lab} crosses {n}P at {name} = {v:.4g}")
    if name == "speed_rpm" and "V0" not in _operating_keys(sc):
        print("note: V0/(Omega R) is held (the scenario gives no V0): the wind speed changes with the rotor speed "
              "(give V0 in [operating] for a constant one)")
    noted = [r for r in c.sweep.rows if r["notes"]]
    if noted:
        print(f"note: {len(noted)} of {len(values)} points have notes (the notes column of campbell.csv), e.g. "
              f"{name} = {noted[0]['value']:g}: {noted[0]['notes'][0]}")
    for f in written:
        print(f"wrote {f}")
    return 0


def _operating_keys(sc) -> set:
    import tomllib

    op = tomllib.loads(sc.text).get("operating", {})
    return set(op) if isinstance(op, dict) else set()


def _stability_rotor(args, sc) -> int:
    """``cmd_stability`` of a scenario with a ``[tower]`` table (``blade_sim.rotor``)."""
    import warnings

    from .operating import lift_range
    from .rotor import report_lines, rotor_of_scenario, rotor_stability

    sc, trim_note = _trimmed(args, sc)
    system = rotor_of_scenario(sc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # they are in st.notes, printed below
        st = rotor_stability(system, linearized=not args.linear_only, check_steps=True)
    out = st.summary()
    lr = lift_range(system.model, system.inputs)
    out.update(lr.summary())
    if args.json:
        print(json.dumps(out))
        return 0
    lines = report_lines(sc.name, st)
    if trim_note:
        lines[0] += f" ({trim_note})"
    print("\n".join(lines[:-len(st.notes)] if st.notes else lines))
    print(lr.sentence())
    for n in st.notes:
        print(f"note: {n}")
    return 0


def cmd_run(args) -> int:
    """``blade-sim run``: a scenario recorded to .rrd and .mcap with its table and summary; the co-simulation
    scenario (a ``[cosimulation]`` table) through ``fmu.cosim.run_cosim_scenario``."""
    from .errors import read_toml
    from .stop import stop_on_signals

    path = Path(args.scenario)
    data, _ = read_toml(path)
    with stop_on_signals():  # from the start: a signal during the set-up stops the run at its first revolution
        if "cosimulation" in data:  # (the co-simulation at its next communication point)
            from .scenario import scenario_name

            return _run_cosim(args, path, scenario_name(data, str(path)))
        return _run(args, path)


def _run(args, path) -> int:
    from .scenario import load_scenario
    from .simulate import simulate_scenario

    sc = load_scenario(path)
    duration = _duration(args, sc)
    lift = _lift_range(sc)
    with RunFiles(args.out_dir, sc.name) as files:
        sinks = []
        if not args.no_rrd:
            from viewers.rerun_sink import RerunSink

            sinks.append(RerunSink(str(files.part(f"{sc.name}.rrd")), spawn=args.spawn, connect=args.connect))
        if not args.no_mcap or args.foxglove is not None:
            from viewers.mcap_sink import LAYOUT, McapSink

            if not args.no_mcap:
                shutil.copyfile(LAYOUT, files.part(LAYOUT.name))
            sinks.append(McapSink(None if args.no_mcap else files.part(f"{sc.name}.mcap"), serve=args.foxglove))
            if args.foxglove is not None:
                print(f"blade-sim: serving to Foxglove at ws://localhost:{args.foxglove} (Open connection, "
                      "Foxglove WebSocket)", file=sys.stderr)
        res = simulate_scenario(sc, duration, sinks=tuple(sinks))
        res.save_csv(files.part(f"{sc.name}_outputs.csv"))
        summary = _run_summary(sc, res, lift)
        written = [files.folder / f"{sc.name}_summary.txt", *(files.final[p] for p in files.final)]
        files.part(f"{sc.name}_summary.txt").write_text("\n".join(summary + [f"wrote {f}" for f in written]) + "\n")
        files.commit()
    print("\n".join(summary + [f"wrote {f}" for f in written]))
    if res.status == -1:  # the recordings and the table hold what was computed before the divergence
        print(f"blade-sim: {res.message}; {len(res.t)} samples", file=sys.stderr)
        return 1
    return _exit_code(res.message)


def _tower_note(sc) -> list[str]:
    if sc.tower is None:
        return []
    return ["note: the scenario's [tower] is analysed by blade-sim stability (the rotor on its tower as one Floquet "
            "system); this run integrates one blade on a rigid hub"]


def _run_summary(sc, res, lift) -> list[str]:
    T = 2 * math.pi / sc.turbine.Omega
    Om = sc.turbine.Omega
    s = res.moment_scale
    last = res.last_revolution(Om)
    stop = f" ({res.message} at t = {res.t[-1]:.4f} s)" if not res.success else ""
    return [f"scenario {sc.name}: {(res.t[-1] - res.t[0]) / T:.2f} revolutions, {len(res.t)} samples{stop}",
            f"tip flap mean {res['tip_flap'][last].mean():+.4f} m cyclic {res.cyclic('tip_flap', Om):.4f} m; "
            f"tip lag mean {res['tip_lag'][last].mean():+.4f} m cyclic {res.cyclic('tip_lag', Om):.4f} m",
            f"cyclic root moments / (M_b Omega^2 l^2): out-of-plane {res.cyclic('root_M_out', Om) / s:.5f}, "
            f"in-plane {res.cyclic('root_M_in', Om) / s:.5f} (force summation)",
            f"aerodynamic power of the blade {res['aero_power'][last].mean() / 1e3:.2f} kW", lift.sentence(),
            *_tower_note(sc)]




def _exit_code(message: str) -> int:
    """0 for a run that was not stopped by a signal; 128 + the signal's number (130 Ctrl-C, 143 SIGTERM) for one
    whose message is blade_sim.stop's "interrupted by SIGNAME"."""
    import signal

    if not message.startswith("interrupted by SIG"):
        return 0
    return 128 + int(getattr(signal, message.split()[2], signal.SIGINT))


def _lift_range(sc):
    """``blade_sim.operating.lift_range`` at the scenario's operating point (its start inputs)."""
    from .model import build_model
    from .operating import lift_range, operating_point

    model = build_model(sc.blade, sc.options, sc.turbine)
    return lift_range(model, operating_point(sc, model)[0])


def _run_cosim(args, path, name: str) -> int:
    """The co-simulation scenario: our master (it sets the String parameters fmpy's runner does not), each blade
    FMU recording itself to MCAP; the recordings converted to .rrd, a summary per blade."""
    from pathlib import Path


    out = Path(args.out_dir)
    with RunFiles(out, name):
        return _cosim_files(args, path, name, out)


def _cosim_files(args, path, name, out) -> int:
    from fmu.cosim import run_cosim_scenario
    from viewers.mcap_reader import read_recording
    from viewers.rerun_sink import write_rrd

    blades = ("b1", "b2")
    run = run_cosim_scenario(path, out=out / f"{name}_cosim.csv", revs=args.revs, runner="master",
                             recordings={b: out / f"{name}_{b}.mcap" for b in blades})
    print("\n".join(run.summary()))
    lines = [f"co-simulation scenario {run.name}: table {run.table}"]
    for b, mc in run.recordings.items():
        rec = read_recording(mc)
        if not args.no_rrd:
            write_rrd(rec.info, rec.batch, str(out / f"{name}_{b}.rrd"))
            lines.append(f"wrote {out / f'{name}_{b}.rrd'}")
        o = dict(zip(rec.info.output_names, rec.batch.outputs.T))
        lines.append(f"{b}: {len(rec.batch)} samples in {mc}; tip flap {o['tip_flap'].min():+.4f} .. "
                     f"{o['tip_flap'].max():+.4f} m, mean power {o['aero_power'].mean() / 1e3:.2f} kW")
    if run.result.message != "finished":
        lines.append(f"{run.result.message} at t = {run.result.t[-1]:.4f} s")
    (out / f"{name}_summary.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return _exit_code(run.result.message)


def cmd_paper(args) -> int:
    from .paper import reproduce

    report = reproduce(args.out, quick=args.quick, workers=args.workers)
    print(f"wrote {report} and the figures and tables beside it")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="blade-sim", description="Aeroelastic flap-lag-torsion wind turbine blade.")
    sub = p.add_subparsers(dest="command", required=True)
    m = sub.add_parser("modes", help="uncoupled rotating mode frequencies and shapes of a blade or scenario file")
    m.add_argument("file", help="blade file or scenario file (TOML)")
    m.add_argument("--n-modes", type=_n_modes, default=None, help="modes per DOF, 1 to 10 (default: scenario's, or 1)")
    m.add_argument("--json", action="store_true", help="print per-rev frequencies and Hz as JSON")
    m.add_argument("--plot", metavar="PNG", type=out_file, help="draw the mode shapes to a PNG file")
    m.add_argument("--tol", type=_tol, default=1e-6,
                   help="relative frequency convergence of the mesh, in [1e-10, 0.1] (1e-6)")
    m.set_defaults(func=cmd_modes)
    s = sub.add_parser("simulate", help="time-domain simulation of a scenario, writing a table of outputs")
    s.add_argument("scenario", help="scenario file (TOML)")
    s.add_argument("--revs", type=_revs, default=None, help="revolutions to run, in (0, 1e5] (default: the scenario's)")
    s.add_argument("--out", metavar="FILE", type=out_file,
                   help="output table (CSV; default <scenario name>_outputs.csv)")
    s.add_argument("--plot", metavar="PNG", type=out_file, help="plot tip flap and lag traces and root moments")
    s.set_defaults(func=cmd_simulate)
    st = sub.add_parser("stability", help="Floquet stability (linear and linearized) of a scenario, or a sweep")
    st.add_argument("scenario", help="scenario file (TOML)")
    st.add_argument("--sweep", metavar="NAME=START:STOP:COUNT", help="sweep a scenario parameter (scenario units)")
    st.add_argument("--trimmed", action="store_true", help="trim theta_GS to constant power (133 kW) at each point")
    st.add_argument("--linear-only", action="store_true", help="skip the linearized (nonlinear) system")
    st.add_argument("--json", action="store_true", help="print the results as JSON")
    st.add_argument("--out", metavar="CSV", type=out_file, help="write the sweep table (with --sweep)")
    st.add_argument("--plot", metavar="PNG", type=out_file, help="plot the sweep (with --sweep)")
    st.add_argument("--workers", type=_positive_int, default=None,
                    help="processes for a sweep (default: all cores when it pays; 1: this process only)")
    st.set_defaults(func=cmd_stability)
    c = sub.add_parser("campbell", help="Campbell diagram: frequencies and damping of every mode along a sweep, with "
                       "the harmonics nP (campbell.csv, campbell.png)")
    c.add_argument("scenario", help="scenario file (TOML); with a [tower] table the rotor on its tower")
    c.add_argument("--sweep", required=True, metavar="NAME=START:STOP:COUNT",
                   help="the swept scenario parameter (scenario units, e.g. speed_rpm=20:60:21), COUNT >= 2")
    c.add_argument("--out", required=True, metavar="DIR", type=out_dir, help="folder for campbell.csv and .png")
    c.add_argument("--trimmed", action="store_true", help="trim theta_GS to constant power (133 kW) at each point")
    c.add_argument("--linear-only", action="store_true", help="skip the linearized (nonlinear) system")
    c.add_argument("--json", action="store_true", help="print the table as JSON")
    c.add_argument("--workers", type=_positive_int, default=None,
                   help="processes (default: all cores when it pays; 1: this process only)")
    c.add_argument("--damping", choices=("ratio", "zeta"), default="ratio",
                   help="the figure's damping: the ratio -zeta/|lambda| (default) or zeta in units of Omega")
    c.add_argument("--max-hz", type=_number(float, 0.0, 1e4, open_lo=True), default=None,
                   help="top of the figure's frequency axis, Hz (default: above the highest mode)")
    c.add_argument("--harmonics", type=_number(int, 1, 100), default=8,
                   help="draw 1P .. NP and report the modes' crossings with them, N in [1, 100] (8)")
    c.set_defaults(func=cmd_campbell)
    pa = sub.add_parser("paper", help="reproduce the paper's Figs. 4-10 and its conclusions (PNG, CSV, report.md)")
    pa.add_argument("--out", required=True, metavar="DIR", type=out_dir, help="output folder")
    pa.add_argument("--quick", action="store_true", help="every other wind speed (for a fast look)")
    pa.add_argument("--workers", type=_positive_int, default=None, help="processes (default: all cores)")
    pa.set_defaults(func=cmd_paper)
    _register_layers(sub)
    return p


def _register_layers(sub) -> None:
    """The commands of the packages above the library: ``fmu`` and ``cosim`` (fmu/), ``run`` (here: it uses both),
    ``replay`` and ``floquet`` (viewers/). A package that cannot be imported leaves commands that say so."""
    try:
        from fmu.cli import register as register_fmu
    except ImportError as e:
        _unavailable_commands(sub, "fmu", ("fmu", "cosim"), e)
    else:
        register_fmu(sub)
    try:
        from viewers.cli import register as register_viewers
    except ImportError as e:
        _unavailable_commands(sub, "viewers", ("run", "replay", "floquet"), e)
        return
    r = sub.add_parser("run", help="run a scenario, recording it to .rrd (rerun) and .mcap, with a summary")
    r.add_argument("scenario", help="scenario file (TOML)")
    r.add_argument("--out-dir", default="out", type=out_dir,
                   help="folder for the recordings, the table and the summary (out)")
    r.add_argument("--revs", type=_revs, default=None, help="revolutions, in (0, 1e5] (default: the scenario's)")
    r.add_argument("--no-rrd", action="store_true", help="no rerun recording")
    r.add_argument("--no-mcap", action="store_true", help="no MCAP log")
    r.add_argument("--spawn", action="store_true", help="also stream to a rerun viewer it spawns")
    r.add_argument("--connect", metavar="URL", default=None, help="also stream to a running rerun viewer")
    r.add_argument("--foxglove", metavar="PORT", type=_port, nargs="?", const=8765, default=None,
                   help="also stream live to the Foxglove app over WebSocket on PORT (default 8765)")
    r.set_defaults(func=cmd_run)
    register_viewers(sub)


def _unavailable_commands(sub, package, names, e) -> None:
    for name in names:
        p = sub.add_parser(name, help=f"(unavailable: {e})")
        p.add_argument("args", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)  # whatever was meant for it
        p.set_defaults(func=lambda args, e=e: _unavailable(f"the {package} commands need", e))


def _unavailable(who, e) -> int:
    print(f"blade-sim: error: {who} a package that is not installed ({e})", file=sys.stderr)
    return 2


_OWN_PACKAGES = {"blade_sim", "fmu", "viewers"}


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"blade-sim: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    import warnings

    old, warnings.formatwarning = warnings.formatwarning, _one_line_warning  # one line, no Python source line
    try:
        return _main(argv)
    finally:
        warnings.formatwarning = old


def _main(argv) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except InputError as e:
        print(f"blade-sim: error: {e}", file=sys.stderr)
        return 2
    except NumericalError as e:
        print(f"blade-sim: error: {e}", file=sys.stderr)
        return 1
    except ModuleNotFoundError as e:  # an optional package (pythonfmu, fmpy, rerun, mcap, ...) this command needs
        if (e.name or "").split(".")[0] in _OWN_PACKAGES or not e.name:
            raise
        return _unavailable(f"the {args.command} command needs", e)
    except KeyboardInterrupt:
        print("blade-sim: interrupted", file=sys.stderr)
        return 130
    except OSError as e:  # the machine: a full disk, a read-only file system, a vanished folder
        where = f"{e.filename}: " if e.filename else ""
        print(f"blade-sim: error: {where}{e.strerror or e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
