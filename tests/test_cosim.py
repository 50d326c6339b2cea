"""Co-simulation of the rotor SSP (two BladeSim, tower, controller) and the FMU's cross-check files."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

ROOT = Path(__file__).resolve().parents[1]
NO_CONTROL = {"controller.Kp": 0.0, "controller.Ki": 0.0}  # theta_GS stays 0


@pytest.fixture(scope="module")
def ssp(rotor_ssp):
    """The session's Mod0Rotor.ssp (tests/conftest.py)."""
    return rotor_ssp


def test_ssp_reads_in_fmpy_and_runs_in_its_runner(ssp):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    from fmu.cosim import cosimulate, read_parameters

    ssd = read_ssd(str(ssp), validate=True)  # against the SSP 1.0 schema
    assert {c.name for c in ssd.system.elements} == {"b1", "b2", "tower", "controller"}
    params = read_parameters(ssp)
    assert params["b2.azimuth_offset_deg"] == 180.0
    ps = ParameterSet(name="rotor")
    ps.parameters = [Parameter(name=k, type="Real", value=v) for k, v in params.items()]
    res = simulate_ssp(str(ssp), stop_time=0.5, step_size=0.01, parameter_set=ps)
    ours = cosimulate(ssp, 0.5, 0.01)
    # the two Jacobi loops differ only in the first step (fmpy's connectors start at 0): close after it
    x_fmpy = res[[n for n in res.dtype.names if n.endswith("tower.x_fa")][0]][-1]
    assert x_fmpy == pytest.approx(ours["tower.x_fa"][-1], rel=0.05)
    az2 = res[[n for n in res.dtype.names if n.endswith("b2.azimuth")][0]]
    assert az2[0] == pytest.approx(math.pi, abs=1e-9) or ours["b2.azimuth"][0] == pytest.approx(math.pi)


def test_stiff_tower_gives_the_standalone_blade(ssp):
    """A very stiff, well damped, heavy tower (200 Hz, damping ratio 0.7, 1e5 kg) hardly moves: the coupled blade
    follows the standalone one. (Stiffness alone is not enough: a lightly damped stiff tower rings after every force
    change with an acceleration of the force change over its modal mass, whatever its stiffness.)"""
    from dataclasses import replace

    from blade_sim.model import Inputs, build_model
    from blade_sim.periodic import periodic_solution
    from blade_sim.scenario import scenario_from_dict
    from blade_sim.simulate import Simulator
    from fmu.cosim import cosimulate

    stiff = dict(NO_CONTROL, **{"tower.f_fa": 200.0, "tower.f_ss": 200.0, "tower.zeta_fa": 0.7, "tower.zeta_ss": 0.7,
                                "tower.m_fa": 1e5, "tower.m_ss": 1e5})
    r = cosimulate(ssp, 1.0, 0.01, parameters=stiff)
    sc = scenario_from_dict({"blade": "builtin:mod0"}, "standalone")
    b = sc.blade.with_(precone=math.radians(7))
    m = build_model(b, replace(sc.options, precone=b.precone, shadow_amplitude=0.3, x_A=0.001 * b.length), sc.turbine)
    sim = Simulator(m, Inputs(V0=0.1 * 4 * math.pi / 3 * 19.0), induced="initial")
    ps = periodic_solution(m, sim.inputs, n_steps=360)
    st = sim.get_state()
    st[2:] = ps.q0
    sim.set_state(st)
    alone = [sim.outputs.values[0]] + [sim.step(0.01).values[0] for _ in range(100)]
    amp = np.ptp(alone)
    assert np.max(np.abs(r["b1.tip_flap"] - np.array(alone))) < 1e-3 * amp
    assert np.max(np.abs(r["tower.x_fa"])) < 1e-4


def test_halving_the_step_halves_the_coupling_error(ssp):
    """Explicit (Jacobi) coupling with inputs held over a step is first order: the change of the coupled tip
    deflection when the step is halved halves too."""
    from fmu.cosim import cosimulate

    steps = (0.02, 0.01, 0.005)
    tips = {h: cosimulate(ssp, 1.0, h, parameters=NO_CONTROL)["b1.tip_flap"][-1] for h in steps}
    d1, d2 = abs(tips[0.02] - tips[0.01]), abs(tips[0.01] - tips[0.005])
    print(f"\nstep study: tip flap {tips}, changes {d1:.3e} and {d2:.3e}, ratio {d1 / d2:.2f} (first order: 2)")
    assert 1.6 < d1 / d2 < 2.4


def test_added_mass_loop_limits_explicit_coupling(ssp):
    """The blades' root force depends directly on the hub acceleration and the tower's acceleration directly on
    the force: an algebraic loop whose gain is the blades' (residual) mass over the tower's modal mass. Explicit
    coupling is stable for the nominal 9000 kg tower at every step tried and diverges for an 800 kg one at any step
    (the loop is instantaneous, so a smaller step does not help)."""
    from fmpy.fmi1 import FMICallException

    from fmu.cosim import cosimulate

    for h in (0.02, 0.005):
        r = cosimulate(ssp, 1.0, h, parameters=NO_CONTROL)
        a = np.abs(r["tower.a_fa"])
        assert a[len(a) // 2:].max() < a[: len(a) // 2].max()  # the start transient decays
        light = dict(NO_CONTROL, **{"tower.m_fa": 800.0, "tower.m_ss": 800.0})
        with pytest.raises(FMICallException):  # the blade FMU discards the step that diverges
            cosimulate(ssp, 1.0, h, parameters=light)


def test_crosscheck_files_resimulate_within_tolerance(bladesim_fmu, tmp_path):
    from fmpy import simulate_fmu
    from fmpy.cross_check import validate_result
    from fmpy.util import read_csv, read_ref_opt_file

    from fmu.crosscheck import write_crosscheck

    fmu = bladesim_fmu
    write_crosscheck(tmp_path)
    opt = read_ref_opt_file(str(tmp_path / "BladeSim_ref.opt"))
    inputs = read_csv(str(tmp_path / "BladeSim_in.csv"))
    ref = read_csv(str(tmp_path / "BladeSim_ref.csv"))
    res = simulate_fmu(str(fmu), start_time=opt["StartTime"], stop_time=opt["StopTime"], step_size=opt["StepSize"],
                       output_interval=opt["StepSize"], input=inputs, output=list(ref.dtype.names[1:]))
    assert validate_result(res, ref, opt["StartTime"], opt["StopTime"]) is None
    for name in ref.dtype.names[1:]:
        scale = np.abs(ref[name]).max()
        assert np.max(np.abs(res[name] - ref[name])) <= opt["RelTol"] * scale, name


def _blade_sim(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "blade_sim", *args], capture_output=True, text=True, timeout=900,
                          cwd=cwd)


@pytest.mark.slow
def test_cli_fmu_ssp_builds_the_rotor_system(tmp_path):
    """The ``fmu ssp`` command in a fresh process: it builds the three FMUs there and zips the system."""
    from fmpy.ssp.ssd import read_ssd

    out = tmp_path / "rotor.ssp"
    r = _blade_sim("fmu", "ssp", "-o", str(out))
    assert r.returncode == 0, r.stderr
    ssd = read_ssd(str(out), validate=True)
    assert {c.name for c in ssd.system.elements} == {"b1", "b2", "tower", "controller"}


def test_cli_cosim_of_an_ssp(ssp, tmp_path):
    """The ``cosim`` command in a fresh process, on the session's SSP: a table of every signal and the summary."""
    out = tmp_path / "cosim.csv"
    r = _blade_sim("cosim", str(ssp), "--stop", "0.1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "master runner" in r.stdout and "b1.tip_flap" in r.stdout and "tower.x_fa" in r.stdout
    head = out.read_text().splitlines()
    assert len(head) == 12 and "b2.tip_flap" in head[0]  # the header and t = 0 .. 0.1 s at 10 ms


@pytest.mark.slow
def test_cli_cosim_of_the_cosimulation_scenario_builds_its_ssp(tmp_path):
    """``cosim`` on scenarios/mod0_rotor_cosim.toml as it is (ssp = "build": the FMUs and the SSP are built in that
    process), from a folder outside the checkout."""
    r = _blade_sim("cosim", str(ROOT / "scenarios" / "mod0_rotor_cosim.toml"), "--stop", "0.05", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Mod0Rotor.ssp: master runner" in r.stdout and "controller.theta_GS" in r.stdout
