"""The ``blade-sim fmu`` and ``blade-sim cosim`` commands: ``register(subparsers)`` adds them to blade-sim's command
line (``blade_sim/cli.py``, the application layer; the library itself never imports this package)."""

from __future__ import annotations

from blade_sim.run_files import out_dir, out_file

from .defaults import DEFAULTS


def _fmu_dest(text: str) -> str:
    """``fmu build -o``: an .fmu file (its folder must exist) or a folder (made if need be)."""
    return out_file(text) if text.endswith(".fmu") else out_dir(text)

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


def _cosim(args) -> int:
    from .cosim import run_cosim_scenario

    run = run_cosim_scenario(args.ssp, out=args.out, step=args.step, stop=args.stop, runner=args.runner,
                             scheme=args.scheme, loop_iterations=args.loop_iterations)
    print("\n".join(run.summary()))
    return 0


def _rotor_check(args) -> int:
    from .rotor_check import run

    return run(args)


def register(sub) -> None:
    fm = sub.add_parser("fmu", help="the FMI 2.0 co-simulation FMU of the blade")
    fsub = fm.add_subparsers(dest="fmu_command", required=True)
    b = fsub.add_parser("build", help="build BladeSim.fmu (blade_sim inside its resources) and its cross-check files")
    b.add_argument("-o", "--output", default="BladeSim.fmu", metavar="PATH", type=_fmu_dest, help="FMU file or folder")
    b.add_argument("--no-validate", action="store_true", help="skip fmpy's validation")
    b.add_argument("--no-crosscheck", action="store_true", help="skip BladeSim_in/_ref.csv, _ref.opt")
    b.add_argument("--warm-cache", action="store_true", help="instantiate the FMU once in a fresh interpreter, so "
                   "that the compiled kernels of this build are in this machine's cache (the first instantiation "
                   "of a host then takes about a second instead of compiling)")
    b.set_defaults(func=_build)
    s = fsub.add_parser("ssp", help="build the two-bladed rotor + tower + controller system (SSP)")
    s.add_argument("-o", "--output", default="Mod0Rotor.ssp", metavar="PATH", type=out_file, help="SSP file")
    s.add_argument("--stop", type=float, default=DEFAULTS.experiment["stop"], help="default experiment stop time, s")
    s.set_defaults(func=_ssp)
    from .rotor_check import add_arguments

    r = fsub.add_parser("rotor-check", help="the co-simulation of the rotor on its tower against its Floquet "
                        "exponents: identified rates at each communication step and coupling scheme")
    add_arguments(r)
    r.set_defaults(func=_rotor_check)
    c = sub.add_parser("cosim", help="co-simulate an SSP (our master, or fmpy's SSP runner)")
    c.add_argument("ssp", help="an .ssp file (e.g. from 'blade-sim fmu ssp') or a co-simulation scenario (.toml)")
    c.add_argument("--step", type=float, default=None, help=f"communication step, s ({DEFAULTS.experiment['step']:g})")
    c.add_argument("--stop", type=float, default=None, help=f"stop time, s ({DEFAULTS.experiment['stop']:g})")
    c.add_argument("--runner", choices=("master", "fmpy"), default=None, help="our master (default) or fmpy's")
    c.add_argument("--scheme", choices=("jacobi", "gauss-seidel"), default=None, help="master's coupling order")
    c.add_argument("--loop-iterations", type=int, default=None, help="fixed-point iterations of the added-mass loop")
    c.add_argument("--out", metavar="CSV", type=out_file, help="write every signal")
    c.set_defaults(func=_cosim)
