"""The ``blade-sim fmu`` and ``blade-sim cosim`` commands, registered with blade-sim's CLI through the entry point
group ``blade_sim.commands`` (the library itself never imports this package)."""

from __future__ import annotations

import sys
from pathlib import Path


def _build(args) -> int:
    from .build import build_fmu
    from .crosscheck import write_crosscheck

    p = build_fmu(args.output)
    print(f"wrote {p}")
    if args.warm_cache:
        from .build import warm_cache

        print(f"compiled kernels cached in {warm_cache(p)}")
    if not args.no_crosscheck:
        for f in write_crosscheck(p.parent):
            print(f"wrote {f}")
    if not args.no_validate:
        from fmpy.validation import validate_fmu

        problems = validate_fmu(str(p))
        if problems:
            for m in problems:
                print(f"validation: {m}")
            return 1
        print("fmpy validation: no messages")
    return 0


def _ssp(args) -> int:
    from .cosim import build_ssp

    p = build_ssp(args.output, stop_time=args.stop)
    print(f"wrote {p}")
    return 0


_DEFAULTS = {"step": 0.01, "stop": 6.0, "runner": "master", "scheme": "jacobi"}
_COSIM_KEYS = {"ssp", "step", "stop", "runner", "scheme", "parameters", "loop_iterations"}


def _cosim_scenario(path: Path, args):
    """Read a co-simulation scenario (TOML with a [cosimulation] table) into args; returns the SSP path."""
    from blade_sim.errors import InputError, read_toml

    data, _ = read_toml(path)
    unknown = sorted(set(data) - {"name", "description", "cosimulation"})
    if unknown:
        raise InputError(str(path), unknown[0], "unknown key (allowed: name, description, cosimulation)")
    cs = data.get("cosimulation")
    if not isinstance(cs, dict):
        raise InputError(str(path), "cosimulation", "missing table [cosimulation]")
    bad = sorted(set(cs) - _COSIM_KEYS)
    if bad:
        raise InputError(str(path), f"cosimulation.{bad[0]}", f"unknown key (allowed: {', '.join(sorted(_COSIM_KEYS))})")
    for k in ("step", "stop"):  # the command line wins over the scenario, the scenario over the defaults
        v = getattr(args, k) if getattr(args, k) is not None else cs.get(k, _DEFAULTS[k])
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise InputError(str(path), f"cosimulation.{k}", f"must be a number > 0 (s), got {v!r}")
        setattr(args, k, float(v))
    for k, allowed in (("runner", ("master", "fmpy")), ("scheme", ("jacobi", "gauss-seidel"))):
        v = getattr(args, k) if getattr(args, k) is not None else cs.get(k, _DEFAULTS[k])
        if v not in allowed:
            raise InputError(str(path), f"cosimulation.{k}", f"must be one of {', '.join(allowed)}, got {v!r}")
        setattr(args, k, v)
    params = cs.get("parameters", {})
    if not isinstance(params, dict) or not all(isinstance(v, (int, float)) for v in params.values()):
        raise InputError(str(path), "cosimulation.parameters", "must be a table of component.variable = number")
    args.parameters = {k: float(v) for k, v in params.items()}
    ref = cs.get("ssp", "build")
    if ref == "build":
        import tempfile

        from .cosim import build_ssp

        args._tmp = tempfile.TemporaryDirectory(prefix="cosim_ssp_")
        return build_ssp(Path(args._tmp.name) / "Mod0Rotor.ssp")
    p = Path(ref)
    return p if p.is_absolute() else path.parent / p


def _cosim(args) -> int:
    from blade_sim.errors import InputError

    from .cosim import COMPONENTS, cosimulate, read_parameters

    ssp = Path(args.ssp)
    args.parameters = {}
    if ssp.suffix == ".toml":
        try:
            ssp = _cosim_scenario(ssp, args)
        except InputError as e:
            print(f"blade-sim: error: {e}", file=sys.stderr)
            return 2
    else:
        for k, v in _DEFAULTS.items():
            if getattr(args, k) is None:
                setattr(args, k, v)
    if not ssp.is_file():
        print(f"blade-sim: error: {ssp}: file: no such file", file=sys.stderr)
        return 2
    if not (args.step > 0 and args.stop > args.step):
        print(f"blade-sim: error: --step and --stop: need 0 < step < stop, got {args.step}, {args.stop}",
              file=sys.stderr)
        return 2
    if args.runner == "fmpy":
        from fmpy.ssp.simulation import simulate_ssp
        from fmpy.ssp.ssd import ParameterSet, Parameter

        ps = ParameterSet(name="rotor")
        ps.parameters = [Parameter(name=k, type="Real", value=v)
                         for k, v in dict(read_parameters(ssp), **args.parameters).items()]
        res = simulate_ssp(str(ssp), stop_time=args.stop, step_size=args.step, parameter_set=ps)
        names = list(res.dtype.names)
        import numpy as np

        if args.out:
            np.savetxt(args.out, np.column_stack([res[n] for n in names]), delimiter=",", header=",".join(names),
                       comments="", fmt="%.10g")
        last = {n: float(res[n][-1]) for n in names}
    else:
        params = dict(args.parameters, **getattr(args, "extra_parameters", {}))
        r = cosimulate(ssp, args.stop, args.step, scheme=args.scheme, loop_iterations=args.loop_iterations,
                       parameters=params)
        if args.out:
            r.save_csv(args.out)
        last = {k: float(v[-1]) for k, v in r.signals.items()}
        last["time"] = float(r.t[-1])
    print(f"{ssp.name}: {args.runner} runner, step {args.step} s, {args.stop} s; components {', '.join(COMPONENTS)}")
    for k in ("b1.tip_flap", "b2.tip_flap", "tower.x_fa", "tower.x_ss", "controller.theta_GS", "b1.aero_power",
              "b2.aero_power"):
        key = k if k in last else "rotor." + k
        if key in last:
            print(f"  {k:22s} {last[key]: .6g}")
    if args.out:
        print(f"wrote {args.out}")
    return 0


def register(sub) -> None:
    fm = sub.add_parser("fmu", help="the FMI 2.0 co-simulation FMU of the blade")
    fsub = fm.add_subparsers(dest="fmu_command", required=True)
    b = fsub.add_parser("build", help="build BladeSim.fmu (blade_sim inside its resources) and its cross-check files")
    b.add_argument("-o", "--output", default="BladeSim.fmu", metavar="PATH", help="FMU file or folder")
    b.add_argument("--no-validate", action="store_true", help="skip fmpy's validation")
    b.add_argument("--no-crosscheck", action="store_true", help="skip BladeSim_in/_ref.csv, _ref.opt")
    b.add_argument("--warm-cache", action="store_true", help="instantiate the FMU once in a fresh interpreter, so "
                   "that the compiled kernels of this build are in this machine's cache (the first instantiation "
                   "of a host then takes about a second instead of compiling)")
    b.set_defaults(func=_build)
    s = fsub.add_parser("ssp", help="build the two-bladed rotor + tower + controller system (SSP)")
    s.add_argument("-o", "--output", default="Mod0Rotor.ssp", metavar="PATH", help="SSP file")
    s.add_argument("--stop", type=float, default=6.0, help="default experiment stop time, s")
    s.set_defaults(func=_ssp)
    c = sub.add_parser("cosim", help="co-simulate an SSP (our master, or fmpy's SSP runner)")
    c.add_argument("ssp", help="an .ssp file (e.g. from 'blade-sim fmu ssp') or a co-simulation scenario (.toml)")
    c.add_argument("--step", type=float, default=None, help="communication step, s (0.01)")
    c.add_argument("--stop", type=float, default=None, help="stop time, s (6)")
    c.add_argument("--runner", choices=("master", "fmpy"), default=None, help="our master (default) or fmpy's")
    c.add_argument("--scheme", choices=("jacobi", "gauss-seidel"), default=None, help="master's coupling order")
    c.add_argument("--loop-iterations", type=int, default=0, help="fixed-point iterations of the added-mass loop")
    c.add_argument("--out", metavar="CSV", help="write every signal")
    c.set_defaults(func=_cosim)
