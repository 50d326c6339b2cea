"""Regenerate the golden recordings of the scenario replay tests (tests/test_golden.py). A deliberate step:

    python tests/golden/regenerate.py            # check every scenario, write tests/golden/<name>.npz
    python tests/golden/regenerate.py --check    # only print the checks

Each golden is one revolution of a scenario from its initial condition, every output and modal state at every
10 deg of azimuth. Before a file is written its run is compared with numbers computed independently of the
simulator, and the comparison is printed (a golden is only as good as the check behind it):
- the blade's mean aerodynamic power against rigid-blade strip theory (blade_sim.rigid) evaluated at each sample's
  uniform axial wind V0 cos(gamma) B(psi) + gust, at the same induced velocity and pitch: within 3 % (the elastic
  deflections and twist, wind shear and the in-plane wind component of the inclined case make up the rest);
- the mean out-of-plane root force against the rigid rotor's thrust share minus the centrifugal precone relief
  int m Omega^2 (e1 + x cos bp) sin bp dx: within 15 % of that relief (not for the gust case);
- the periodicity of the start (Eq. 29) for the steady scenarios: the end state within 2 % of the start's range.

The runs use the simulator's default integrator (ETDRK4) and its periodic start. After regenerating,
``python tests/golden/compare_goldens.py OLD_DIR NEW_DIR`` prints how far each channel moved.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SCENARIOS = ("mod0_rated", "mod0_cut_in", "mod0_high_wind", "mod0_full_shadow", "mod0_gust", "mod0_inclined")
COSIM = "mod0_rotor_cosim"  # golden: blade 1 of the co-simulation, one revolution (its own FMU recording)
COSIM_STOP = 1.5
PER_REV = 36


def run(name: str, sinks=()):
    """One revolution of a scenario, output every 10 deg: (t, outputs, states) arrays."""
    from dataclasses import replace

    from blade_sim.scenario import load_scenario
    from blade_sim.simulate import simulator_for

    sc = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    T = 2 * math.pi / sc.turbine.Omega
    sc = replace(sc, duration=T, output_dt=T / PER_REV)
    from blade_sim.simulate import simulate_scenario

    if sinks:
        simulate_scenario(sc, progress=False, sinks=sinks)
    sim = simulator_for(sc)
    b = sim.record(T, T / PER_REV)
    return sc, sim, b


def rigid_power(sim, t, psi):
    """Independent reference: rigid-blade strip theory (blade_sim.rigid) at each sample's uniform axial wind
    V0 cos(gamma) B(psi) + gust along Z, at the operating point's fixed induced velocity; power of one blade."""
    from blade_sim.model.inflow import shadow

    m, inp, o = sim.model, sim.inputs, sim.model.options
    R = m.rigid_rotor
    out = []
    for tk, pk in zip(t, psi):
        V = inp.V0 * math.cos(inp.inclination) * shadow(pk, o.shadow_amplitude, o.shadow_half_width)
        V += sum(g.amplitude * math.cos(g.frequency * tk + g.phase) * g.direction[2] for g in o.gusts)
        py, _, _ = R.section_loads(V, inp.nu, inp.theta_GS)
        out.append(m.Omega * float((py * R.r) @ R.w))
    return np.array(out)


def checks(name: str, sc, sim, b) -> list[tuple[str, float, float, bool]]:
    from blade_sim.model.signals import OUTPUT_NAMES

    col = {n: i for i, n in enumerate(OUTPUT_NAMES)}
    m = sim.model
    P_ref = rigid_power(sim, b.t[:-1], b.psi[:-1]).mean()
    P_mean = b.outputs[:-1, col["aero_power"]].mean()
    out = [("mean power vs rigid strip theory at the same winds", P_mean, P_ref, abs(P_mean / P_ref - 1) < 0.03)]
    bl = m.blade
    xg, wg = bl.quadrature(40)
    mass = bl.at(xg)["mass"]
    cb, sb = math.cos(m.precone), math.sin(m.precone)
    relief = float(np.sum(wg * mass * m.Omega**2 * (bl.hub_offset + xg * cb))) * sb
    pt = m.operating_point(sim.inputs.V0, sim.inputs.theta_GS, sim.inputs.inclination)
    Fz_rigid = pt.thrust / sc.turbine.n_blades * cb - relief
    Fz_mean = b.outputs[:-1, col["root_Fz"]].mean()
    if name != "mod0_gust":  # the gust changes the thrust over the revolution; the rigid reference is steady
        out.append(("mean out-of-plane root force vs rigid thrust - precone relief", Fz_mean, Fz_rigid,
                    abs(Fz_mean - Fz_rigid) < 0.15 * relief))
        rng = np.ptp(b.states[:, : m.n_states // 2], axis=0).max()
        d = np.abs(b.states[-1] - b.states[0])[: m.n_states // 2].max()
        out.append(("periodicity of the Eq. 29 start (end - start) / range", d / rng, 0.0, d / rng < 0.02))
    return out


def run_cosim(out_dir: Path):
    """Blade 1 of the rotor co-simulation scenario, recorded by its FMU: (recording, standalone sim for checks)."""
    import subprocess

    r = subprocess.run([sys.executable, "-m", "blade_sim", "run", str(ROOT / "scenarios" / f"{COSIM}.toml"),
                        "--out-dir", str(out_dir), "--revs", str(COSIM_STOP / 1.5), "--no-rrd"], capture_output=True,
                       text=True, timeout=600)
    if r.returncode != 0:
        raise RuntimeError(r.stderr)
    from viewers.mcap_reader import read_recording

    return read_recording(out_dir / f"{COSIM}_b1.mcap")


def cosim_checks(rec) -> list[tuple[str, float, float, bool]]:
    """Blade 1 of the co-simulation against rigid strip theory at the same winds (the FMU's defaults: precone
    7 deg, shadow 0.3; pitch from the controller, about 0)."""
    from blade_sim.model.signals import OUTPUT_NAMES
    from blade_sim.recorded import model_of_recording

    sc, model = model_of_recording(rec.info)
    from blade_sim.model import Inputs
    from blade_sim.simulate import Simulator

    u = rec.batch.inputs[0]
    sim = Simulator(model, Inputs(*[float(x) for x in u[:9]]), induced="fixed")
    P = rec.batch.outputs[:-1, OUTPUT_NAMES.index("aero_power")].mean()
    P_ref = rigid_power(sim, rec.batch.t[:-1], rec.batch.psi[:-1]).mean()
    return [("blade 1 mean power vs rigid strip theory at the same winds", P, P_ref, abs(P / P_ref - 1) < 0.03)]


def main(write: bool = True) -> int:
    ok = True
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        rec = run_cosim(Path(d))
        for what, got, ref, good in cosim_checks(rec):
            ok &= good
            print(f"{COSIM:18s} {what}: {got:.6g} vs {ref:.6g} {'ok' if good else 'FAILED'}")
        if write:
            b = rec.batch
            np.savez_compressed(HERE / f"{COSIM}.npz", t=b.t, psi=b.psi, outputs=b.outputs, states=b.states,
                                inputs=b.inputs)
    for name in SCENARIOS:
        sc, sim, b = run(name)
        for what, got, ref, good in checks(name, sc, sim, b):
            ok &= good
            print(f"{name:18s} {what}: {got:.6g} vs {ref:.6g} {'ok' if good else 'FAILED'}")
        if write:
            np.savez_compressed(HERE / f"{name}.npz", t=b.t, psi=b.psi, outputs=b.outputs, states=b.states,
                                inputs=b.inputs)
    if write:
        print("wrote", ", ".join(f"{n}.npz" for n in SCENARIOS) if ok else "(checks failed: files written anyway)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(write="--check" not in sys.argv))
