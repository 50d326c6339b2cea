"""Floquet stability of the blade: consistency of the routes to the exponents, and the checks the paper asks for."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from blade_sim.constants import PAPER
from blade_sim.errors import InputError, NumericalError
from blade_sim.identify import identify_one_rev_map
from blade_sim.periodic import fundamental
from blade_sim.scenario import load_scenario
from blade_sim.simulate import Simulator, simulator_for
from blade_sim.stability import stability, stability_along

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "scenarios" / "mod0_rated.toml"


@pytest.fixture(scope="module")
def rated():
    """The Fig. 8 case with x_A = 0 (torsion then neutral, so the lag mode is the least stable damped one)."""
    sc = load_scenario(DEFAULT)
    sc = replace(sc, options=replace(sc.options, x_A=0.0))
    sim = simulator_for(replace(sc, initial="rest"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        st = stability(sim.model, sim.inputs, check_steps=True)
    return sim.model, sim.inputs, st


def test_periodic_solution_and_liouville(rated):
    m, inp, st = rated
    assert st.periodic_residual < 1e-12
    assert st.linear.liouville_error < 1e-3 and st.linearized.liouville_error < 1e-3
    assert st.step_error < 1e-4
    # flap strongly damped, lag lightly damped, torsion neutral without x_A
    assert st.zeta("flap 1") < -0.3
    assert -0.05 < st.zeta("lag 1") < 0
    assert abs(st.zeta("torsion 1")) < 1e-4
    # the exponents' frequencies sit near the rotating natural frequencies (per rev)
    for lab, dof in (("flap 1", "flap"), ("lag 1", "lag"), ("torsion 1", "torsion")):
        om = max(abs(o) for o, l_ in zip(st.linear.omega, st.linear.labels) if l_ == lab)
        assert om == pytest.approx(m.modes[dof].frequencies[0] / PAPER.Omega, rel=0.1)


def test_perturbed_nonlinear_simulation_decays_at_the_floquet_rate(rated):
    """Two nonlinear runs from the periodic state and from it plus a small lag perturbation: their difference,
    sampled once a revolution and projected on the lag eigenvector of Phi_N, shrinks by |Lambda_lag| a revolution."""
    m, inp, st = rated
    res = st.linearized
    lag = [i for i, lab in enumerate(res.labels) if lab == "lag 1"]
    v = res.eigenvectors[:, lag[0]]
    W = np.linalg.inv(res.eigenvectors)
    eps = 1e-4
    T = 2 * math.pi / PAPER.Omega
    runs = []
    for d in (np.zeros(m.n_states), eps * np.real(v) / np.max(np.abs(np.real(v)))):
        sim = Simulator(m, inp, q0=st.q0 + d, induced="fixed", max_substep=math.radians(0.25))
        qs = [sim.q]
        for _ in range(6):
            sim.step(T)
            qs.append(sim.q)
        runs.append(np.array(qs))
    diff = runs[1] - runs[0]
    c = np.abs((W @ diff.T)[lag[0]])
    rate = np.log(c[-1] / c[1]) / (2 * math.pi * (len(c) - 2))
    assert rate == pytest.approx(res.zeta[lag[0]], rel=0.02, abs=2e-4)


def test_trajectory_floquet_equals_the_monodromy(rated):
    """Linearizing along the periodic orbit recorded by the simulator gives the linearized exponents."""
    m, inp, st = rated
    sim = Simulator(m, inp, q0=st.q0, induced="fixed", linear=True, max_substep=math.radians(0.25))
    T = 2 * math.pi / PAPER.Omega
    psis, qs = [sim.psi], [sim.q]
    for _ in range(360):
        sim.step(T / 360)
        psis.append(sim.psi)
        qs.append(sim.q)
    res = stability_along(m, inp, np.array(psis), np.array(qs), n_steps=1440)
    np.testing.assert_allclose(np.sort(res.zeta), np.sort(st.linearized.zeta), atol=1e-6)


def test_model_free_identification_agrees_with_the_monodromy(rated):
    """One run per state of the linear system from perturbed initial states, sampled once a revolution at
    psi = 0: the least-squares one-revolution map gives the exponents of the identifiable modes to 1e-3."""
    m, inp, st = rated
    rng = np.random.default_rng(7)
    T = 2 * math.pi / PAPER.Omega
    samples = []
    for _ in range(m.n_states):
        q0 = st.q0 + 1e-3 * rng.normal(size=m.n_states)
        sim = Simulator(m, inp, q0=q0, induced="fixed", linear=True, max_substep=math.radians(0.25))
        xs = [sim.q]
        for _ in range(3):
            sim.step(T)
            xs.append(sim.q)
        samples.append(np.array(xs))
    idm = identify_one_rev_map(samples, forced=True, resolution=1e-12)
    assert idm.identifiable.sum() >= 4
    for z, ok in zip(idm.zeta, idm.identifiable):
        if ok:
            assert np.min(np.abs(st.linear.zeta - z)) < 1e-3
    # the lag mode, the one that matters, is among the identified ones
    lag = st.zeta("lag 1")
    assert np.any(idm.identifiable & (np.abs(idm.zeta - lag) < 1e-3))


def test_refuses_a_multiplier_near_one_and_warns_when_unstable():
    sc = load_scenario(DEFAULT)
    sim = simulator_for(replace(sc, initial="rest"))
    with pytest.raises(NumericalError, match="within .* of 1"):
        stability(sim.model, sim.inputs, min_distance=1.5)  # every multiplier is within 1.5 of 1 here
    with pytest.warns(RuntimeWarning, match="unstable"):  # x_A/l = 0.001: torsion is weakly unstable (no pitch damping)
        stability(sim.model, sim.inputs, linearized=False, n_steps=720)


def test_linear_and_linearized_monodromy_agree_without_nonlinear_terms():
    """No aero, gravity or precone: the linearized system about the (zero) equilibrium is the linear one."""
    sc = load_scenario(DEFAULT)
    sc = replace(sc, blade=sc.blade.with_(precone=0.0), options=replace(sc.options, aero=False, gravity=False,
                                                                         precone=0.0, damping=(0.01, 0.01, 0.01)))
    sim = simulator_for(replace(sc, initial="rest"))
    FL = fundamental(sim.model, sim.inputs, n_steps=360)
    FN = fundamental(sim.model, sim.inputs, np.zeros(sim.model.n_states), linearized=True, n_steps=360)
    np.testing.assert_allclose(FN.Phi, FL.Phi, atol=1e-12)


def test_cli_stability_json(tmp_path):
    """The stability command's smoke test, in a fresh process."""
    import json

    r = subprocess.run([sys.executable, "-m", "blade_sim", "stability", str(DEFAULT), "--json"], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert set(d["zeta_linear"]) == {"flap 1", "lag 1", "torsion 1"}


def test_cli_stability_sweep(tmp_path, cli):
    out = tmp_path / "s.csv"
    rc, _, err = cli("stability", DEFAULT, "--sweep", "precone_deg=0:7:2", "--out", out)
    assert rc == 0, err
    assert len(out.read_text().splitlines()) == 3


@pytest.mark.parametrize("spec, msg", [("precone_deg=0:7", "NAME=START:STOP:COUNT"),
                                       ("colour=0:1:3", "unknown parameter"),
                                       ("precone_deg=0:70:3", "precone_deg")])
def test_cli_bad_sweep(cli, spec, msg):
    rc, _, err = cli("stability", DEFAULT, "--sweep", spec)
    assert rc == 2 and msg in err and "Traceback" not in err


@pytest.fixture(scope="module")
def serial_sweep():
    """A sweep of two wind speeds in this process: the executors' reference."""
    from blade_sim.sweep import SerialExecutor, sweep

    vals = [0.08, 0.12]
    return vals, sweep(DEFAULT, "V0_over_tip_speed", vals, executor=SerialExecutor(), progress=False, n_steps=360)


@pytest.mark.parametrize("executor", ["process pool", pytest.param("dask", marks=pytest.mark.slow)])  # a cluster
def test_sweep_results_do_not_depend_on_the_executor(serial_sweep, executor):
    """The same numbers, bit for bit, from the worker processes of a concurrent.futures pool and of a
    dask.distributed cluster (its client's executor)."""
    import concurrent.futures as cf
    import contextlib

    from blade_sim.sweep import sweep

    vals, a = serial_sweep
    with contextlib.ExitStack() as stack:
        if executor == "dask":
            distributed = pytest.importorskip("distributed")
            cluster = stack.enter_context(distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                                                   dashboard_address=None))
            ex = stack.enter_context(distributed.Client(cluster)).get_executor()
        else:
            ex = stack.enter_context(cf.ProcessPoolExecutor(max_workers=2))
        b = sweep(DEFAULT, "V0_over_tip_speed", vals, executor=ex, progress=False, n_steps=360)
    for lab in a.labels():
        np.testing.assert_array_equal(a.zeta(lab), b.zeta(lab))
        np.testing.assert_array_equal(a.zeta(lab, "linearized"), b.zeta(lab, "linearized"))


def expm_test_matrices():
    """Matrices of norm 1e-3 to 30, badly scaled like the blade's q' = A q (the plain-Python expm is checked on
    them in test_numba.py)."""
    rng = np.random.default_rng(0)
    out = []
    for scale in (1e-3, 0.3, 3.0, 30.0):
        M = scale * rng.normal(size=(7, 7))
        M[3:6, :3] *= 30.0  # stiffness rows
        out.append(M)
    return out


def test_expm_against_scipy():
    """The compiled matrix exponential of the Magnus steps."""
    import scipy.linalg

    from blade_sim.integrators import expm

    for M in expm_test_matrices():
        E = scipy.linalg.expm(M)
        np.testing.assert_allclose(expm(M), E, rtol=0, atol=2e-12 * np.abs(E).max())


def test_magnus_is_exact_for_constant_coefficients():
    """No gravity, shear, shadow or inclination: L and Z are constant, so the monodromy is expm(2 pi L) and the
    forced response from rest (int_0^2pi expm(s L) ds) Z, whatever the number of Magnus steps."""
    import scipy.linalg

    from blade_sim.periodic import floquet_pair

    sc = load_scenario(DEFAULT)
    sc = replace(sc, options=replace(sc.options, gravity=False, shadow_amplitude=0.0))
    sim = simulator_for(replace(sc, initial="rest"))
    m = sim.model
    inp = replace(sim.inputs, shear_exponent=0.0)
    n = m.n_states
    A = np.zeros((n + 1, n + 1))
    A[:n, :n] = m.L(0.0, inp)
    A[:n, n] = m.Z(0.0, inp)
    E = scipy.linalg.expm(2 * math.pi * A)
    for steps in (4, 7, 32):
        fp = floquet_pair(m, inp, n_steps=steps, linearized=False)
        np.testing.assert_allclose(fp.Phi_L, E[:n, :n], rtol=0, atol=1e-10 * np.abs(E[:n, :n]).max())
        np.testing.assert_allclose(fp.q_p, E[:n, n], rtol=0, atol=1e-10 * np.abs(E[:n, n]).max())


def test_magnus_and_rk4_agree_on_the_mod0_blade():
    """The two integrators of the monodromy, independent but for the kernel: exponents to 3e-7 (RK4's own error
    at 2880 steps, from the 29.6/rev torsion: (omega h)^6 / 144 a step in |Lambda|), periodic solution to 1e-3 of
    its range, with full tower shadow."""
    from blade_sim.periodic import floquet_pair, periodic_solution

    sc = load_scenario(DEFAULT)
    sc = replace(sc, options=replace(sc.options, shadow_amplitude=1.0))
    sim = simulator_for(replace(sc, initial="rest"))
    m, inp = sim.model, sim.inputs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rk = stability(m, inp, method="rk4", n_steps=2880)
        mg = stability(m, inp)
    for a, b in ((rk.linear, mg.linear), (rk.linearized, mg.linearized)):
        assert a.labels == b.labels
        np.testing.assert_allclose(b.zeta, a.zeta, rtol=0, atol=3e-7)
        # RK4's phase error of the torsion, (omega h)^5 / 120 a step, is 4.2e-6 per rev in omega at 2880 steps
        np.testing.assert_allclose(b.omega, a.omega, rtol=0, atol=6e-6)
    ps = periodic_solution(m, inp, n_steps=2880)
    fp = floquet_pair(m, inp, n_steps=64)
    assert np.max(np.abs(fp.q0 - ps.q0)) < 1e-3 * np.max(np.abs(ps.q0))


@pytest.mark.parametrize("bad", [0, 3, 2.5, True, 10**6])
def test_bad_step_counts_are_refused(bad):
    sc = load_scenario(DEFAULT)
    sim = simulator_for(replace(sc, initial="rest"))
    with pytest.raises(InputError, match=r"^floquet_pair: n_steps: must be an integer in \[4, 100000\]"):
        stability(sim.model, sim.inputs, n_steps=bad)
    with pytest.raises(InputError, match="method"):
        stability(sim.model, sim.inputs, method="euler")


HIGH_WIND = ROOT / "scenarios" / "mod0_high_wind.toml"


@pytest.mark.parametrize("scenario, beyond", [(HIGH_WIND, True), (DEFAULT, False)], ids=["high wind", "rated"])
def test_cli_stability_gives_the_angle_of_attack_and_the_span_beyond_the_linear_range(cli, scenario, beyond):
    """blade-sim stability (text and --json): the largest |alpha| of the rigid blade over the revolution and the
    span fraction beyond +-10 deg; high wind (trimmed to 133 kW at V0/(Omega R) = 0.20) leaves the range, rated
    does not."""
    import json

    rc, out, err = cli("stability", scenario, "--json", "--linear-only")
    assert rc == 0, err
    d = json.loads(out)
    a, f = d["alpha_max_deg"], d["span_fraction_beyond_linear"]
    if beyond:
        assert 10.0 < a < 30.0 and 0.05 < f < 0.6
    else:
        assert 3.0 < a < 10.0 and f == 0.0
    rc, out, err = cli("stability", scenario, "--linear-only")
    assert rc == 0, err
    assert f"max |alpha| {a:.2f} deg" in out and f"{100 * f:.1f} % of the span beyond +-10 deg" in out
    assert ("beyond the linear-lift range" in out) == beyond


def test_lift_range_in_axial_uniform_wind_against_the_strip_angle_by_hand(tmp_path):
    """Without shear, shadow or inclination the angle of attack is the same at every azimuth:
    alpha(x) = theta_GS + theta_G0(x) + atan((V0 - nu) cos bp / (Omega (e1 + x cos bp))), nu from the rigid rotor's
    momentum theory. The largest |alpha| (on a fine grid) and the length where |alpha| > 10 deg (its crossings by
    root finding) by hand against blade_sim.operating.lift_range."""
    import scipy.optimize

    from blade_sim.model import build_model
    from blade_sim.operating import lift_range, operating_point

    text = HIGH_WIND.read_text().replace("shear_exponent = 0.15", "shear_exponent = 0.0")
    text = text.replace("amplitude = 0.3", "amplitude = 0.0")
    p = tmp_path / "axial.toml"
    p.write_text(text)
    sc = load_scenario(p)
    model = build_model(sc.blade, sc.options, sc.turbine)
    inputs, _ = operating_point(sc, model)
    b, bp, Om, th = sc.blade, sc.blade.precone, PAPER.Omega, sc.inputs.theta_GS
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        nu = model.rigid_rotor.point(sc.inputs.V0, th).nu
    tw = lambda x: np.interp(x, b.r, b.twist)  # noqa: E731
    UP = (sc.inputs.V0 - nu) * math.cos(bp)
    alpha = lambda x: th + tw(x) + np.arctan(UP / (Om * (b.hub_offset + x * math.cos(bp))))  # noqa: E731
    x = np.unique(np.concatenate([np.linspace(0, b.length, 20001), b.r]))
    a = np.abs(alpha(x))
    g = lambda s: abs(alpha(s)) - math.radians(10.0)  # noqa: E731
    sgn = np.sign(a - math.radians(10.0))
    crossings = [scipy.optimize.brentq(g, x[i], x[i + 1]) for i in np.nonzero(sgn[:-1] != sgn[1:])[0]]
    edges = np.concatenate([[0.0], crossings, [b.length]])
    beyond = sum(hi - lo for lo, hi in zip(edges[:-1], edges[1:]) if g(0.5 * (lo + hi)) > 0)
    lr = lift_range(model, inputs)
    assert lr.alpha_max_deg == pytest.approx(math.degrees(a.max()), abs=1e-3)
    assert lr.span_fraction_beyond_linear == pytest.approx(beyond / b.length, abs=2.0 / 400)
    assert 0.05 < beyond / b.length < 0.6 and len(crossings) >= 1
    # the rigid rotor's own angle range (on its span quadrature) lies within it
    pt = operating_point(sc, model)[1]
    assert math.degrees(max(abs(pt.alpha_min), abs(pt.alpha_max))) <= lr.alpha_max_deg + 1e-9
