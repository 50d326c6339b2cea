"""``blade-sim replay`` and ``blade-sim floquet``: what can be done with a recording (MCAP). ``register(subparsers)``
adds them to blade-sim's command line (``blade_sim/cli.py``, which also holds ``blade-sim run``, the command that
records, and reports an ``InputError`` as one line with exit code 2)."""

from __future__ import annotations


def _replay(args) -> int:
    from .mcap_reader import read_recording
    from .rerun_sink import write_rrd

    rec = read_recording(args.recording)
    write_rrd(rec.info, rec.batch, args.rrd)
    print(f"{args.recording}: {len(rec.batch)} samples" + ("" if rec.complete else " (file cut short: read up to its "
                                                            "last complete chunk)") + f" -> {args.rrd}")
    return 0


def _floquet(args) -> int:
    from blade_sim.recorded import floquet_of_recording

    from .mcap_reader import read_recording

    rec = read_recording(args.recording)
    res, sc = floquet_of_recording(rec.info, rec.batch)
    print(f"{args.recording}: scenario {sc.name}, linearized along the last recorded revolution"
          + ("" if rec.complete else " (file cut short)"))
    print(f"{'mode':12s} {'zeta (1/Omega)':>15s} {'omega (per rev)':>16s}")
    seen = set()
    for z, w, lab in sorted(zip(res.zeta, res.omega, res.labels), key=lambda r: (str(r[2]), -r[1])):
        if (lab, round(z, 12)) not in seen:
            seen.add((lab, round(z, 12)))
            print(f"{str(lab):12s} {z:15.6f} {abs(w):16.4f}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("replay", help="convert an MCAP log of a run to a rerun recording")
    p.add_argument("recording", help="RUN.mcap")
    p.add_argument("--rrd", required=True, metavar="OUT.rrd", help="rerun recording to write")
    p.set_defaults(func=_replay)
    f = sub.add_parser("floquet", help="Floquet exponents of a recorded run (linearized along its last revolution)")
    f.add_argument("recording", help="RUN.mcap")
    f.set_defaults(func=_floquet)
