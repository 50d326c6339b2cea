"""The co-simulation as the check of the coupled Floquet model (``blade_sim.rotor``): the rotor SSP of
``fmu.cosim`` (two BladeSim FMUs, the tower FMU, the controller off: Kp = Ki = 0, theta_GS = 0, as the Floquet
model has it) started on the coupled periodic state z0 of Eq. 29 (``RotorStability.z0``) plus a perturbation,
several runs, the full state sampled once per revolution at blade 1's azimuth 0, and the one-revolution map fitted
to those samples (``blade_sim.identify.identify_one_rev_map``, the affine map of a forced system, so that the
co-simulation's own orbit, which differs from z0 by the nonlinear terms and the coupling, need not be known).
Its exponents are labelled and matched to the coupled Floquet exponents by ``blade_sim.floquet.track``
(eigenvectors and exponents; the identified frequency moved to the Floquet mode's branch, which once-per-rev
samples cannot tell).

The FMUs start where asked: BladeSim's ``initial = "rest"`` plus its ``initial_offset.<state>`` parameters, the
tower's x/v outputs' start values. The blades' states are read from their MCAP recordings (their ``recording``
parameter), the tower's x and v from the co-simulation's outputs. State layout: ``RotorTower.state_names``.

The criterion (issue 14): |zeta_cosim - zeta_Floquet| <= 5 % |zeta_Floquet| + 0.002 (units of Omega) for the
three least-damped modes (``CosimIdentification.passes``), at a communication step where the step's own effect is
below that (``convergence``). ``blade-sim fmu rotor-check`` runs the convergence study and prints its table.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["PERTURBATIONS", "ROTOR_SCENARIO", "ModeCheck", "CosimIdentification", "rotor_floquet",
           "cosim_parameters", "identify_cosim", "convergence", "extrapolated", "convergence_lines", "parse_setting",
           "add_arguments", "run", "main"]

ROTOR_SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "mod0_rotor_tower.toml"
# (name, {state name (RotorTower.state_names): change from z0}): the runs, one perturbation each
PERTURBATIONS = (
    ("periodic state", {}),
    ("tower v_fa +0.01 m/s", {"v_fa": 0.01}),
    ("tower v_ss +0.01 m/s", {"v_ss": 0.01}),
    ("b1 lag h1 +1e-3", {"b1.h1": 1e-3}),
    ("b2 lag h1_dot +1e-3", {"b2.h1_dot": 1e-3}),
    ("b1 flap g1 +1e-3", {"b1.g1": 1e-3}),
    ("b2 flap g1_dot -1e-3", {"b2.g1_dot": -1e-3}),
    ("b1 torsion f1 +1e-4", {"b1.f1": 1e-4}),
    ("b2 torsion f1_dot +1e-3", {"b2.f1_dot": 1e-3}),
)
NO_CONTROL = {"controller.Kp": 0.0, "controller.Ki": 0.0, "controller.theta0": 0.0}
_BLADES = ("b1", "b2")
_TOWER_STATES = ("x_fa", "x_ss", "v_fa", "v_ss")  # blade_sim.rotor.TOWER_STATES, the tower FMU's outputs


@dataclass(frozen=True)
class ModeCheck:
    """One coupled Floquet mode (the member with omega >= 0 of a pair) against the co-simulation's identified one.

    zeta, omega: identified (units of Omega; omega on the Floquet mode's branch); zeta_floquet, omega_floquet: the
    coupled model's (linearized about its orbit); tolerance: 5 % |zeta_floquet| + 0.002; identifiable: the fit's
    flag (``IdentifiedMap.identifiable``)."""

    label: str
    zeta: float
    omega: float
    zeta_floquet: float
    omega_floquet: float
    tolerance: float
    identifiable: bool

    @property
    def error(self) -> float:
        return abs(self.zeta - self.zeta_floquet)

    @property
    def ok(self) -> bool:
        return self.error <= self.tolerance


@dataclass(frozen=True, eq=False)
class CosimIdentification:
    """The identification of one co-simulation setting: step (s), scheme, loop_iterations, revolutions per run,
    the runs' perturbations (names); modes: every Floquet mode pair, least damped first; identified: the fitted
    map (``blade_sim.identify.IdentifiedMap``); orbit_difference: max |z* - z0| / max |z0| of the fitted map's
    fixed point (the co-simulation's orbit at psi = 0) against Eq. 29's z0; message: "finished" or why a run
    stopped (a diverged co-simulation: no modes)."""

    step: float
    scheme: str
    loop_iterations: int
    revolutions: int
    perturbations: tuple
    modes: tuple
    identified: object | None
    orbit_difference: float
    message: str = "finished"

    def least_damped(self, n: int = 3) -> tuple:
        return self.modes[:n]

    def passes(self, n: int = 3) -> bool:
        """The issue's criterion for the n least-damped modes."""
        return bool(self.modes) and all(m.ok for m in self.least_damped(n))

    def setting(self) -> str:
        it = f" + {self.loop_iterations} loop it." if self.loop_iterations else ""
        return f"{self.scheme}{it}, step {self.step:g} s"


def rotor_floquet(scenario: str | Path = ROTOR_SCENARIO):
    """The coupled Floquet model of the rotor scenario (``blade_sim.rotor``): its RotorStability (psi0 = 0)."""
    import warnings

    from blade_sim.rotor import rotor_of_scenario, rotor_stability
    from blade_sim.scenario import load_scenario

    system = rotor_of_scenario(load_scenario(Path(scenario)))
    with warnings.catch_warnings():  # the paper's undamped torsion is weakly unstable: a note of the result
        warnings.simplefilter("ignore", RuntimeWarning)
        return rotor_stability(system)


def cosim_parameters(stability, perturbation: dict | None = None) -> dict:
    """The co-simulation's parameters that start the FMUs on z0 + the perturbation (state name -> change) with
    the Floquet model's tower and the controller off."""
    from blade_sim.errors import InputError

    system = stability.system
    names = system.state_names()
    z = np.array(stability.z0, dtype=float)
    for k, v in (perturbation or {}).items():
        if k not in names:
            raise InputError("rotor_check", f"perturbation {k!r}", f"not a state (states: {', '.join(names)})")
        z[names.index(k)] += float(v)
    p = dict(NO_CONTROL, **system.tower.fmu_parameters("tower"))
    for name, value in zip(names, z):
        comp, _, state = name.rpartition(".")
        if comp:
            p[f"{comp}.initial_offset.{state}"] = float(value)
        else:
            p[f"tower.{state}"] = float(value)
    for b in _BLADES:
        p[f"{b}.initial"] = "rest"
    return p


def _check_fmu_matches(stability) -> None:
    """The blade FMU's defaults are the rotor scenario's blade (rotor speed, induced velocity, states)."""
    from blade_sim.errors import InputError

    from .defaults import default_simulator

    sim = default_simulator()
    system = stability.system
    if system.n_blades != len(_BLADES) or sim.model.n_states != system.nb or \
            not math.isclose(sim.model.Omega, system.Omega, rel_tol=1e-12) or \
            not math.isclose(sim.inputs.nu, system.inputs.nu, rel_tol=1e-9):
        raise InputError("rotor_check", "scenario", "the rotor scenario is not BladeSim.fmu's default blade on two "
                         "blades (rotor speed, n_modes, operating point)")


def _samples(result, recordings: dict, step: float, per_rev: int, revolutions: int) -> np.ndarray:
    """The coupled state [q_1, q_2, x_fa, x_ss, v_fa, v_ss] at t = k T, k = 0 .. revolutions."""
    from viewers.mcap_reader import read_recording

    k = per_rev * np.arange(revolutions + 1)
    t = result.t[k]
    parts = []
    for b in _BLADES:
        batch = read_recording(recordings[b]).batch
        i = np.searchsorted(batch.t, t - 0.25 * step)
        if np.any(i >= len(batch.t)) or np.any(np.abs(batch.t[np.minimum(i, len(batch.t) - 1)] - t) > 1e-6 * step):
            raise RuntimeError(f"{recordings[b]}: no samples at the revolutions' times")
        parts.append(batch.states[i])
    parts.append(np.column_stack([result[f"tower.{s}"][k] for s in _TOWER_STATES]))
    return np.concatenate(parts, axis=1)


def identify_cosim(ssp, *, step: float = 0.005, scheme: str = "gauss-seidel", loop_iterations: int = 0,
                   revolutions: int = 10, perturbations=PERTURBATIONS, stability=None,
                   workdir: str | Path | None = None) -> CosimIdentification:
    """Run the perturbed co-simulations of the rotor SSP (``fmu.cosim.cosimulate``: step s, scheme,
    loop_iterations), ``revolutions`` each from z0 + each perturbation, and identify and match the exponents
    (module docstring). stability: the coupled Floquet model (default ``rotor_floquet()``); workdir: where the
    recordings go (default a temporary folder)."""
    from blade_sim.errors import InputError
    from blade_sim.floquet import track
    from blade_sim.identify import identify_one_rev_map

    from .cosim import cosimulate

    st = rotor_floquet() if stability is None else stability
    _check_fmu_matches(st)
    system = st.system
    T = 2 * math.pi / system.Omega
    per_rev = int(round(T / step))
    if not (step > 0 and per_rev >= 1 and abs(per_rev * step - T) <= 1e-9 * T):
        raise InputError("rotor_check", "step", f"must divide the revolution ({T:.9g} s), got {step!r}")
    if isinstance(revolutions, bool) or not isinstance(revolutions, int) or revolutions < 2:
        raise InputError("rotor_check", "revolutions", f"must be an integer >= 2, got {revolutions!r}")
    runs = []
    names = tuple(n for n, _ in perturbations)
    with tempfile.TemporaryDirectory(prefix="rotor_check_") as tmp:
        folder = Path(workdir) if workdir is not None else Path(tmp)
        for r, (name, dz) in enumerate(perturbations):
            rec = {b: folder / f"run{r}_{b}.mcap" for b in _BLADES}
            p = cosim_parameters(st, dz)
            p.update({f"{b}.recording": str(f) for b, f in rec.items()})
            try:
                res = cosimulate(ssp, revolutions * T, step, scheme=scheme, loop_iterations=loop_iterations,
                                 parameters=p, progress=False)
            except Exception as e:  # noqa: BLE001 - a diverged co-simulation (the blade FMU discards the step)
                return CosimIdentification(step, scheme, loop_iterations, revolutions, names, (), None, math.nan,
                                           f"run {name!r} failed: {type(e).__name__}: {e}")
            if res.message != "finished":
                return CosimIdentification(step, scheme, loop_iterations, revolutions, names, (), None, math.nan,
                                           f"run {name!r}: {res.message}")
            runs.append(_samples(res, rec, step, per_rev, revolutions))
    fit = identify_one_rev_map(runs, T=2 * math.pi, forced=True)
    ref = st.linearized
    ident = system.floquet(fit.M, None)
    tr = track([ref, ident])
    matched = tr.results[1]
    order = tr.order[1]
    # identifiable flags of the fit, by eigenvalue: the labelled result reorders them
    flags = {complex(lam): bool(ok) for lam, ok in zip(fit.multipliers, fit.identifiable)}
    modes = []
    for j in range(len(ref.zeta)):
        if ref.omega[j] < 0:  # a pair once: its member with omega > 0 (a real multiplier: omega = 0)
            continue
        lam = complex(ident.multipliers[order[j]])
        ok = min(flags.items(), key=lambda kv: abs(kv[0] - lam))[1]
        zf = float(ref.zeta[j])
        modes.append(ModeCheck(label=str(ref.labels[j]), zeta=float(matched.zeta[j]), omega=float(matched.omega[j]),
                               zeta_floquet=zf, omega_floquet=float(ref.omega[j]), tolerance=0.05 * abs(zf) + 0.002,
                               identifiable=ok))
    modes.sort(key=lambda m: -m.zeta_floquet)
    orbit = math.nan
    if fit.fixed_point is not None:
        orbit = float(np.max(np.abs(fit.fixed_point - st.z0)) / np.max(np.abs(st.z0)))
    return CosimIdentification(step, scheme, loop_iterations, revolutions, names, tuple(modes), fit, orbit)


SETTINGS = (("jacobi", 0), ("gauss-seidel", 0), ("jacobi", 2), ("gauss-seidel", 2))
STEPS = (0.02, 0.01, 0.005, 0.0025)


def convergence(ssp, *, steps=STEPS, settings=SETTINGS, revolutions: int = 10, perturbations=PERTURBATIONS,
                stability=None, progress=None) -> tuple:
    """``identify_cosim`` at every step for every (scheme, loop_iterations) of ``settings``: the
    CosimIdentifications, settings outer, steps inner. progress: called with each result as it is done."""
    st = rotor_floquet() if stability is None else stability
    out = []
    for scheme, it in settings:
        for h in steps:
            r = identify_cosim(ssp, step=h, scheme=scheme, loop_iterations=it, revolutions=revolutions,
                               perturbations=perturbations, stability=st)
            out.append(r)
            if progress is not None:
                progress(r)
    return tuple(out)


def extrapolated(results, n: int = 5) -> dict:
    """Per setting (``CosimIdentification.setting`` without the step) with two or more steps: the n least-damped
    modes' zeta extrapolated to step 0 from its two finest steps h and h/2 as a first-order error (Richardson:
    2 zeta(h/2) - zeta(h)), and the step's own effect at the finest step, |zeta(h/2) - zeta(h)|: label ->
    (extrapolated zeta, effect)."""
    groups = {}
    for r in results:
        if r.modes:
            groups.setdefault((r.scheme, r.loop_iterations), []).append(r)
    out = {}
    for key, rs in groups.items():
        rs = sorted(rs, key=lambda r: r.step)
        if len(rs) < 2 or not math.isclose(rs[1].step, 2 * rs[0].step, rel_tol=1e-9):
            continue
        fine = {m.label: m.zeta for m in rs[0].modes}
        coarse = {m.label: m.zeta for m in rs[1].modes}
        out[key] = {m.label: (2 * fine[m.label] - coarse[m.label], abs(fine[m.label] - coarse[m.label]))
                    for m in rs[0].least_damped(n)}
    return out


def convergence_lines(results, n: int = 5) -> list[str]:
    """The convergence table: per setting the n least-damped modes' identified zeta and omega (per rev) against
    the Floquet model's, the error over the tolerance, and the criterion for the three least damped."""
    lines = []
    if not results:
        return lines
    ref = next((r for r in results if r.modes), None)
    if ref is not None:
        lines.append("Floquet (linearized, units of Omega): " + "; ".join(
            f"{m.label} zeta {m.zeta_floquet:.5f} omega {m.omega_floquet:.4f}" for m in ref.least_damped(n)))
    lines.append(f"{'setting':42s} " + " ".join(f"{'mode ' + str(i + 1):>27s}" for i in range(n))
                 + "  3 least damped")
    for r in results:
        if not r.modes:
            lines.append(f"{r.setting():42s} {r.message}")
            continue
        cells = [f"{m.zeta:9.5f} {m.omega:7.4f} ({m.error / m.tolerance:4.2f})" for m in r.least_damped(n)]
        lines.append(f"{r.setting():42s} " + " ".join(f"{c:>27s}" for c in cells)
                     + f"  {'pass' if r.passes(3) else 'FAIL'}")
    ex = extrapolated(results, n)
    if ex and ref is not None:
        lines.append("extrapolated to step 0 (2 zeta(h/2) - zeta(h), the two finest steps) and the step's effect "
                     "|zeta(h/2) - zeta(h)| there:")
        for (scheme, it), modes in ex.items():
            name = f"{scheme}{f' + {it} loop it.' if it else ''}"
            lines.append(f"{name:42s} " + " ".join(f"{f'{modes[m.label][0]:9.5f} ({modes[m.label][1]:.1e})':>27s}"
                                                   for m in ref.least_damped(n) if m.label in modes))
    lines.append("cells: identified zeta, omega (per rev, on the Floquet mode's branch) and (|d zeta| / tolerance, "
                 "tolerance 5 % |zeta| + 0.002)")
    return lines


def parse_setting(text: str) -> tuple[str, int]:
    """``SCHEME[:LOOP_ITERATIONS]`` (e.g. ``gauss-seidel:2``) -> (scheme, iterations), for argparse."""
    scheme, _, k = text.partition(":")
    if scheme not in ("jacobi", "gauss-seidel") or not (k or "0").isdigit() or int(k or 0) > 100:
        raise argparse.ArgumentTypeError(f"{text!r}: must be SCHEME[:N], SCHEME 'jacobi' or 'gauss-seidel', N an "
                                         "integer in [0, 100] (fixed-point iterations of the added-mass loop)")
    return scheme, int(k or 0)


def add_arguments(ap) -> None:
    """The options of the convergence study (``blade-sim fmu rotor-check`` and ``python -m fmu.rotor_check``)."""
    ap.add_argument("scenario", nargs="?", default=str(ROTOR_SCENARIO),
                    help="the rotor-tower scenario (its blades must be BladeSim.fmu's defaults; default: "
                         "scenarios/mod0_rotor_tower.toml of a checkout)")
    ap.add_argument("--ssp", help="the rotor SSP (default: build it, fmu.cosim.build_ssp)")
    ap.add_argument("--steps", type=float, nargs="+", default=list(STEPS),
                    help="communication steps, s (each must divide the revolution)")
    ap.add_argument("--settings", nargs="+", type=parse_setting, default=list(SETTINGS),
                    metavar="SCHEME[:N]", help="coupling schemes and loop iterations, e.g. jacobi:0 gauss-seidel:2")
    ap.add_argument("--revs", type=int, default=10, help="revolutions per run (>= 2)")


def run(args) -> int:
    """The convergence study of parsed ``add_arguments`` options: a line per result as it is done, then the table;
    exit status 1 when a setting's runs failed (their row says why)."""
    from blade_sim.errors import InputError

    st = rotor_floquet(args.scenario)
    T = 2 * math.pi / st.system.Omega
    for h in args.steps:
        if not (h > 0 and abs(round(T / h) * h - T) <= 1e-9 * T):
            raise InputError("--steps", repr(h), f"must divide the revolution ({T:.9g} s), e.g. {T / 300:g}")
    if args.revs < 2:
        raise InputError("--revs", repr(args.revs), "must be an integer >= 2")
    if args.ssp and not Path(args.ssp).is_file():
        raise InputError(str(args.ssp), "--ssp", "no such file (an .ssp from 'blade-sim fmu ssp', or leave it out)")
    with tempfile.TemporaryDirectory(prefix="rotor_check_ssp_") as tmp:
        if args.ssp:
            ssp = Path(args.ssp)
        else:
            from .cosim import build_ssp

            ssp = build_ssp(Path(tmp) / "Mod0Rotor.ssp")

        def show(r):
            print(convergence_lines([r])[2], flush=True)

        res = convergence(ssp, steps=args.steps, settings=args.settings, revolutions=args.revs, stability=st,
                          progress=show)
    print("\n".join(convergence_lines(res)))
    return 0 if all(r.modes for r in res) else 1  # a failed run is a row of the table and exit status 1


def main(argv=None) -> int:
    """``python -m fmu.rotor_check [SCENARIO] [--ssp FILE] [--steps ...] [--settings ...] [--revs N]``."""
    ap = argparse.ArgumentParser(prog="python -m fmu.rotor_check", description=__doc__.split("\n\n")[0])
    add_arguments(ap)
    return run(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
