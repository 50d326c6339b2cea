"""The co-simulation as the check of the coupled Floquet model (fmu/rotor_check.py, issue 14): the FMUs start on
Eq. 29's periodic state, and the exponents identified from the perturbed co-simulations converge to the coupled
Floquet exponents with the communication step."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")
pytest.importorskip("mcap")


@pytest.fixture(scope="module")
def stability():
    from fmu.rotor_check import rotor_floquet

    return rotor_floquet()


def test_the_fmus_start_on_the_periodic_state_plus_the_perturbation(rotor_ssp, stability, tmp_path):
    """BladeSim's initial = "rest" plus initial_offset.*, the tower's x/v start values: the recorded blade states
    and the tower's outputs at t = 0 are z0 + the perturbation, to rounding; the blades' tip outputs follow."""
    from fmu.cosim import cosimulate
    from fmu.rotor_check import cosim_parameters
    from viewers.mcap_reader import read_recording

    system = stability.system
    dz = {"b1.h1": 1e-3, "v_ss": 0.01}
    p = cosim_parameters(stability, dz)
    rec = {b: tmp_path / f"{b}.mcap" for b in ("b1", "b2")}
    p.update({f"{b}.recording": str(f) for b, f in rec.items()})
    r = cosimulate(rotor_ssp, 0.01, 0.01, parameters=p, progress=False)
    z = np.concatenate([read_recording(rec["b1"]).batch.states[0], read_recording(rec["b2"]).batch.states[0],
                        [r[f"tower.{s}"][0] for s in ("x_fa", "x_ss", "v_fa", "v_ss")]])
    want = stability.z0.copy()
    names = system.state_names()
    for k, v in dz.items():
        want[names.index(k)] += v
    assert np.max(np.abs(z - want)) <= 1e-15 * np.max(np.abs(want))
    assert read_recording(rec["b1"]).batch.t[0] == 0.0


def test_bad_start_values_are_refused(bladesim_fmu, external_fmus):
    """An offset beyond the model's n_modes fails initialization naming it; |offset| > 1 and an unknown initial
    are refused when set; the tower's state start values cannot be set after initialization."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    def slave(fmu, name):
        unz = extract(str(fmu))
        md = read_model_description(unz)
        s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        s.instantiate()
        return s, {v.name: v.valueReference for v in md.modelVariables}

    s, vr = slave(bladesim_fmu, "b")
    with pytest.raises(FMICallException):
        s.setReal([vr["initial_offset.h1"]], [1.5])
    with pytest.raises(FMICallException):
        s.setString([vr["initial"]], ["sometimes"])
    s.setReal([vr["initial_offset.g2"]], [1e-3])  # n_modes = 1 has no g2
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    s.setReal([vr["initial_offset.g2"]], [0.0])
    s.exitInitializationMode()
    s.terminate()
    s.freeInstance()

    t, vt = slave(external_fmus["Tower"], "t")
    t.setReal([vt["x_fa"], vt["v_ss"]], [0.02, -0.1])
    t.setupExperiment(startTime=0.0)
    t.enterInitializationMode()
    t.exitInitializationMode()
    assert t.getReal([vt["x_fa"], vt["v_ss"]]) == [0.02, -0.1]
    with pytest.raises(FMICallException):
        t.setReal([vt["x_fa"]], [0.0])
    t.doStep(0.0, 0.01)  # free response of m x'' + c x' + k x = 0 from x0 (exact discretization)
    w = 2 * math.pi * 2.0
    wd = w * math.sqrt(1 - 0.01**2)
    x = 0.02 * math.exp(-0.01 * w * 0.01) * (math.cos(wd * 0.01) + 0.01 * w / wd * math.sin(wd * 0.01))
    assert t.getReal([vt["x_fa"]])[0] == pytest.approx(x, rel=1e-12)
    t.terminate()
    t.freeInstance()


@pytest.mark.slow
def test_identified_rates_converge_to_the_floquet_exponents(rotor_ssp, stability):
    """Gauss-Seidel at 5 and 2.5 ms: at 2.5 ms the three least-damped modes agree with the coupled Floquet
    exponents within 5 % |zeta| + 0.002, the step's own effect (the change from 5 ms) is below that, and the
    first-order extrapolation to step 0 lands on the Floquet exponents of the five least-damped modes (the error
    is the coupling's step, nothing else); the frequencies agree to 1e-3 per rev."""
    from fmu.rotor_check import extrapolated, identify_cosim

    runs = [identify_cosim(rotor_ssp, step=h, scheme="gauss-seidel", stability=stability) for h in (0.005, 0.0025)]
    coarse, fine = runs
    assert fine.passes(3), [(m.label, m.zeta, m.zeta_floquet) for m in fine.least_damped(3)]
    labels = [m.label for m in fine.least_damped(3)]
    assert set(labels) == {"sym torsion 1", "antisym torsion 1", "antisym lag 1"}
    zc = {m.label: m.zeta for m in coarse.modes}
    for m in fine.least_damped(3):
        assert abs(m.zeta - zc[m.label]) < m.tolerance
    ex = extrapolated(runs)[("gauss-seidel", 0)]
    for m in fine.least_damped(5):
        assert abs(ex[m.label][0] - m.zeta_floquet) < 0.1 * m.tolerance, m.label
        assert abs(m.omega - m.omega_floquet) < 1e-3, m.label
    assert fine.identified.residual < 1e-2


def test_explicit_jacobi_coupling_is_first_order_and_fails_the_check_at_5_ms(rotor_ssp, stability):
    """Jacobi (every FMU from the outputs at t, the inputs held over the step) shifts the antisymmetric lag mode's
    rate by an error proportional to the step: halving 10 -> 5 ms halves it, and at 5 ms it is still beyond the
    tolerance (the check can fail)."""
    from fmu.rotor_check import identify_cosim

    r = {h: identify_cosim(rotor_ssp, step=h, scheme="jacobi", stability=stability) for h in (0.01, 0.005)}
    e = {h: next(m for m in x.modes if m.label == "antisym lag 1").error for h, x in r.items()}
    assert 1.8 < e[0.01] / e[0.005] < 2.2
    assert not r[0.005].passes(3)


@pytest.mark.parametrize("args, needle", [
    (["--settings", "euler:1"], "argument --settings: 'euler:1': must be SCHEME[:N]"),
    (["--settings", "jacobi:-1"], "argument --settings: 'jacobi:-1': must be SCHEME[:N]"),
    (["--steps", "0.007"], "--steps: 0.007: must divide the revolution (1.5 s)"),
    (["--revs", "1"], "--revs: 1: must be an integer >= 2"),
    (["--ssp", "/nonexistent/rotor.ssp"], "/nonexistent/rotor.ssp: --ssp: no such file"),
])
def test_cli_rotor_check_refuses_bad_options_in_one_line(capsys, args, needle):
    """``blade-sim fmu rotor-check``: a bad option is one line naming it and its rule, exit 2, before any run."""
    from blade_sim.cli import main
    from fmu.rotor_check import ROTOR_SCENARIO

    try:
        rc = main(["fmu", "rotor-check", str(ROTOR_SCENARIO), *args])
    except SystemExit as e:  # argparse's own errors
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2 and needle in err, err
    assert "Traceback" not in err and [ln for ln in err.splitlines() if "error:" in ln] == [
        next(ln for ln in err.splitlines() if needle in ln)]
