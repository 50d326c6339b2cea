"""The optional pitch-rate and apparent-mass aerodynamics (``[model] pitch_rate_terms``, beyond the paper).

- Limits where the new terms are exact: a rigid section at zero pitch in uniform flow against Theodorsen's
  quasi-steady L and M_EA (C(k) = 1) written out here independently, and the whole kernel in the same limit (an
  untwisted, unpreconed blade in still air, each strip a section in the uniform flow Omega r): the generalized
  forces of a pure pitch rate and the apparent-mass matrix against a quadrature of the closed form on the modes.
- rhs_jac against central differences of rhs with the option on (q' stays an exact quadratic polynomial).
- The option off is the paper's model bit for bit (stored values of the commit before the option).
- Torsion is damped: zeta negative at every point of the paper's sweeps; its zeta against a back-of-envelope strip
  estimate of the pitch-damping moment (``torsion_zeta_estimate``); Liouville with an independent trace.
- The scenario key and the FMU parameter reach the model.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from blade_sim.errors import InputError
from blade_sim.model import build_model
from blade_sim.model.aero import pitch_rate_loads, strip
from blade_sim.model.jit import plain
from blade_sim.model.kernel import aero_forces, mass_matrix, rhs, rhs_jac, section_aero, section_loads_setup, stiff_part
from blade_sim.model.kinematics import section_motion
from blade_sim.scenario import load_scenario, scenario_from_dict
from blade_sim.stability import stability

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "scenarios" / "mod0_rated.toml"


def _with_option(sc, on=True, **kw):
    return replace(sc, options=replace(sc.options, pitch_rate_terms=on, **kw))


# ------------------------------------------------------------------------------------------- exact limits

def _theodorsen(rho, aL, b, a, U, hd, alpha, alphad, hdd, alphadd):
    """Theodorsen's quasi-steady (C(k) = 1) lift (up) and moment about the elastic axis (nose up) of a section
    with semichord b, elastic axis a b behind mid-chord, h down, in a uniform stream U; lift slope aL in the
    circulatory part (2 pi in Theodorsen's)."""
    w34 = hd + U * alpha + b * (0.5 - a) * alphad  # normal velocity at the three-quarter chord
    Lc = aL * rho * U * b * w34
    L = math.pi * rho * b**2 * (hdd + U * alphad - b * a * alphadd) + Lc
    M = math.pi * rho * b**2 * (b * a * hdd - U * b * (0.5 - a) * alphad - b**2 * (1 / 8 + a**2) * alphadd) \
        + Lc * b * (a + 0.5)
    return L, M


@pytest.mark.parametrize("xA", [0.0, 0.02, -0.05, 0.1])
def test_rigid_section_in_uniform_flow_is_theodorsens_quasi_steady_section(xA):
    """Zero pitch, U_T = -U, U_P = 0: the model's p_z and q_x (``strip`` + ``pitch_rate_loads``) are Theodorsen's
    L and M_EA for any plunge (h down: w = -h) and pitch (phi = alpha) motion, with a = x_A/b - 1/2."""
    rho, aL, b, U = 1.235, 2 * math.pi, 0.4, 47.0
    kL, kD = rho * aL * b, rho * 0.01 * b
    a = xA / b - 0.5
    rng = np.random.default_rng(3)
    for _ in range(20):
        hd, alpha, alphad, hdd, alphadd = rng.normal(size=5) * (1.0, 0.02, 0.5, 30.0, 20.0)
        for nl in (0.0, 1.0):
            # w = -h: dU_P = -w_dot = h_dot, w_dd = -h_dd
            py, pz, qx = plain(strip)(-U, 0.0, 0.0, hd, alpha, 0.0, 1.0, kL, kD, xA, nl)
            ry, rz, rx = plain(pitch_rate_loads)(-U, 0.0, alphad, -hdd, 0.0, alphadd, 0.0, 1.0, kL, rho, b, xA)
            L, M = _theodorsen(rho, aL, b, a, U, hd, alpha, alphad, hdd, alphadd)
            assert pz + rz == pytest.approx(L, rel=1e-12, abs=1e-12)
            assert qx + rx == pytest.approx(M, rel=1e-12, abs=1e-12)
    # the compiled kernel gives the same numbers
    args = (-U, 0.0, 0.3, 2.0, 0.5, -1.0, 0.1, 0.99, kL, rho, b, xA)
    np.testing.assert_allclose(pitch_rate_loads(*args), plain(pitch_rate_loads)(*args), rtol=1e-14)


@pytest.fixture(scope="module")
def still_air():
    """An untwisted, unpreconed Mod-0 blade without gravity in still air (V0 = 0, no induced velocity): every
    strip is a section at the collective pitch in the uniform flow U_T = -Omega r, U_P = 0."""
    sc = load_scenario(DEFAULT)
    blade = sc.blade.with_(twist=np.zeros_like(sc.blade.r), precone=0.0)
    opts = replace(sc.options, precone=0.0, gravity=False, x_A=0.05, pitch_rate_terms=True, n_modes=2)
    m = build_model(blade, opts, sc.turbine)
    return m, replace(sc.inputs, V0=0.0, nu=0.0)


def _modal_columns(m, xb):
    """Shapes at x/l: flap eta, lag gamma, torsion phi (each (N, P))."""
    return (m.modes.evaluate(d, xb) for d in ("flap", "lag", "torsion"))


def test_kernel_pitch_rate_forces_in_the_limit(still_air):
    """A pure pitch rate x'_f = 1 (each torsion mode) in still air at zero pitch: the generalized forces the option
    adds (``aero_forces`` with and without it) are the quadrature of Theodorsen's L, M_EA (alpha_dot = Omega
    phi_i(x), U = Omega r) on the modes."""
    m, inp = still_air
    kd = m.data
    off = kd._replace(pitch_rate=False)
    N = m.n_modes
    Om, l, D = m.Omega, m.blade.length, kd.force_scale
    u = m.input_vector(inp, 0.3)
    # the limit holds: U_T0 = -Omega r, U_P0 = 0 at every point
    setup = plain(section_loads_setup)(0.3, u, kd.precone, kd.shadow_amplitude, kd.shadow_half_width, kd.gust)
    for p in range(len(kd.xa)):
        a = plain(section_aero)(plain(section_motion)(np.zeros(6 * N), p, kd), p, kd, setup)
        assert a[0] == pytest.approx(-Om * kd.ra[p], rel=1e-14) and abs(a[1]) < 1e-12 and a[5] == 0.0
    x, w = m.blade.quadrature(m.options.n_aero)
    xb = x / l
    eta, gam, phs = _modal_columns(m, xb)
    props = m.blade.at(x)
    b, xA, U = 0.5 * props["chord"], props["x_A"], Om * (m.blade.hub_offset + x)
    for i in range(N):
        q = np.zeros(6 * N)
        q[5 * N + i] = 1.0
        dF = aero_forces(0.3, q, u, 0.0, kd) - aero_forces(0.3, q, u, 0.0, off)
        L, M = np.array([_theodorsen(m.turbine.rho, m.turbine.lift_slope, bb, xx / bb - 0.5, UU, 0, 0,
                                     Om * ph, 0, 0) for bb, xx, UU, ph in zip(b, xA, U, phs[i])]).T
        np.testing.assert_allclose(dF[:N], l * (w * L) @ eta.T / D, rtol=1e-10)
        np.testing.assert_allclose(dF[N:2 * N], 0.0, atol=1e-15)
        np.testing.assert_allclose(dF[2 * N:], (w * M) @ phs.T / D, rtol=1e-10)


@pytest.mark.parametrize("theta", [0.0, 0.3, -0.7])
def test_kernel_apparent_mass_matrix_in_the_limit(still_air, theta):
    """M - M_bar is Theodorsen's noncirculatory inertia pi rho b^2 [[1, -a b], [-a b, b^2 (1/8 + a^2)]] on
    (h, alpha), h down along the chord normal of the pitched section (h = w cos theta - v sin theta with v along
    the rotation), by the quadrature on the modes; and it is what rhs, rhs_jac and stiff_part solve with."""
    m, inp = still_air
    kd = m.data
    N, Om, l, D, rho = m.n_modes, m.Omega, m.blade.length, kd.force_scale, m.turbine.rho
    u = m.input_vector(replace(inp, theta_GS=theta), 0.0)
    x, w = m.blade.quadrature(m.options.n_aero)
    eta, gam, phs = _modal_columns(m, x / l)
    props = m.blade.at(x)
    b, xA = 0.5 * props["chord"], props["x_A"]
    ab = xA - 0.5 * b
    z = np.zeros_like(eta)
    # h = -(w cos theta - v sin theta) with w = l eta g, v = -l gamma h_lag; alpha = phi f
    H = np.vstack([-l * math.cos(theta) * eta, -l * math.sin(theta) * gam, z])
    A = np.vstack([z, z, phs])
    mA = math.pi * rho * b**2
    Ma = (np.einsum("p,ip,jp->ij", w * mA, H, H) - np.einsum("p,ip,jp->ij", w * mA * ab, H, A)
          - np.einsum("p,ip,jp->ij", w * mA * ab, A, H)
          + np.einsum("p,ip,jp->ij", w * mA * (b**2 / 8 + ab**2), A, A)) * Om**2 / D
    M = mass_matrix(u, kd)
    Mbar = np.diag(1.0 / kd.Minv)
    np.testing.assert_allclose(M - Mbar, Ma, rtol=1e-10, atol=1e-12 * np.abs(Ma).max())
    assert np.all(np.linalg.eigvalsh(M) > 0)
    # rhs: M x'' = F, with F the forces of the paper's diagonal path times M_bar
    rng = np.random.default_rng(5)
    q = rng.normal(size=6 * N) * 0.01
    off = kd._replace(pitch_rate=False)
    F_off = Mbar @ rhs(0.0, q, u, 1.0, off)[3 * N:]
    qd = rhs(0.0, q, u, 1.0, kd)
    F_on = F_off + aero_forces(0.0, q, u, 1.0, kd) - aero_forces(0.0, q, u, 1.0, off)
    np.testing.assert_allclose(M @ qd[3 * N:], F_on, rtol=1e-10, atol=1e-13)
    S = np.zeros((6 * N, 6 * N))
    stiff_part(u, kd, S)
    S_off = np.zeros_like(S)
    stiff_part(u, off, S_off)
    np.testing.assert_allclose(M @ S[3 * N:], Mbar @ S_off[3 * N:], rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(S[:3 * N], S_off[:3 * N])


# ------------------------------------------------------------------------------------------- one definition

@pytest.mark.parametrize("N", [1, 2])
def test_rhs_jac_is_the_exact_jacobian_with_the_option(N):
    sc = load_scenario(DEFAULT)
    m = build_model(sc.blade, replace(sc.options, n_modes=N, pitch_rate_terms=True), sc.turbine)
    assert m.data.pitch_rate
    kd = m.data
    rng = np.random.default_rng(11)
    n = 6 * N
    for psi, th in ((0.1, 0.0), (2.9, 0.2), (5.0, -0.3)):  # inside the tower shadow too
        u = m.input_vector(replace(sc.inputs, theta_GS=th), psi)
        q = rng.normal(size=n) * 0.02
        for nl in (0.0, 1.0):
            J = np.zeros((n, n))
            f = rhs_jac(psi, q, u, nl, kd, J)
            np.testing.assert_array_equal(f, rhs(psi, q, u, nl, kd))
            np.testing.assert_allclose(plain(rhs)(psi, q, u, nl, kd), f, rtol=1e-12, atol=1e-14)
            Jfd = np.empty((n, n))
            for j in range(n):  # quadratic: central differences are exact up to rounding
                e = np.zeros(n)
                e[j] = 0.5
                Jfd[:, j] = (rhs(psi, q + e, u, nl, kd) - rhs(psi, q - e, u, nl, kd)) / 1.0
            np.testing.assert_allclose(J, Jfd, rtol=1e-9, atol=1e-9 * np.abs(J).max())


# The paper model's rhs and rhs_jac at one state of the rated scenario (N = 1, theta_GS = 0.05), computed at commit
# dacd263, before the option existed (float.hex). They move only with a deliberate change of the paper's model.
_PSI = "0x1.4dbaccb0c1578p+2"
_Q = ["0x1.c4f6d00f04216p-9", "0x1.0d3a5347db347p-7", "0x1.b11c48b63d1f8p-9", "-0x1.ab04c074d8cd6p-7",
      "0x1.28aac131695bap-7", "0x1.248939e693e42p-8"]
_U = ["0x1.fd5b5d123280dp+2", "0x1.3333333333333p-3", "0x0.0p+0", "0x1.999999999999ap-5", "0x0.0p+0", "0x0.0p+0",
      "0x0.0p+0", "0x0.0p+0", "0x0.0p+0", "0x1.3eb03956fff75p+0"]
_RHS_LINEAR = ["-0x1.ab04c074d8cd6p-7", "0x1.28aac131695bap-7", "0x1.248939e693e42p-8", "0x1.c746070574e40p-6",
               "-0x1.d91153af106c9p-3", "-0x1.3addf8a7f416cp+1"]
_RHS = ["-0x1.ab04c074d8cd6p-7", "0x1.28aac131695bap-7", "0x1.248939e693e42p-8", "0x1.c69942509202fp-6",
        "-0x1.d92e610d6f72ap-3", "-0x1.3ae4312abd098p+1"]
_JAC_ROW_SUMS = ["0x1.0000000000000p+0", "0x1.0000000000000p+0", "0x1.0000000000000p+0", "-0x1.6630a669f9b5cp+3",
                 "-0x1.405d74b654b9fp+4", "-0x1.b66f7bd9a2693p+9"]


def _hex(v):
    return np.array([float.fromhex(s) for s in v])


@pytest.mark.parametrize("explicit", [False, True])
def test_option_off_is_the_paper_model_bit_for_bit(explicit):
    sc = load_scenario(DEFAULT)
    opts = replace(sc.options, pitch_rate_terms=False) if explicit else sc.options
    assert opts.pitch_rate_terms is False
    m = build_model(sc.blade, opts, sc.turbine)
    kd = m.data
    assert not kd.pitch_rate
    psi, q, u = float.fromhex(_PSI), _hex(_Q), _hex(_U)
    for f in (rhs, plain(rhs)):
        np.testing.assert_array_equal(f(psi, q, u, 0.0, kd), _hex(_RHS_LINEAR))
        np.testing.assert_array_equal(f(psi, q, u, 1.0, kd), _hex(_RHS))
    J = np.zeros((6, 6))
    np.testing.assert_array_equal(rhs_jac(psi, q, u, 1.0, kd, J), _hex(_RHS))
    np.testing.assert_array_equal(J.sum(axis=1), _hex(_JAC_ROW_SUMS))
    # the (unused) full mass matrix is M_bar itself
    np.testing.assert_array_equal(mass_matrix(u, kd), np.diag(1.0 / kd.Minv))


# ------------------------------------------------------------------------------------------- torsion damping

def torsion_zeta_estimate(model) -> float:
    """Back-of-envelope strip estimate of the torsion zeta (per rev) from the pitch-damping moment alone.

    The A3 moment per length proportional to the pitch rate is q_x = -c(x) phi_dot with
    c = C0 (b - x_A) (pi rho b^2 - rho a b x_A) (the noncirculatory pitch damping less the circulatory lift of the
    three-quarter-chord velocity acting at x_A ahead of the elastic axis); take C0 = Omega r (no inflow, no pitch).
    One torsion mode phi(x) with the structural inertia I = int m k_m^2 phi^2 dx: I phi_dd + C phi_dot + K phi = 0,
    C = int c phi^2 dx, decays as exp(-C t / (2 I)), so its exponent in units of Omega is zeta = -C / (2 I Omega),
    independent of the frequency. Dropped: the x_A stiffness (+0.001 at x_A/l = 0.001: the paper model's torsion
    zeta), the inflow and pitch in C0, the apparent inertia (+0.5 % of I) and the couplings to flap and lag."""
    bl, T = model.blade, model.turbine
    x, w = bl.quadrature(40)
    p = bl.at(x)
    phi = model.modes.evaluate("torsion", x / bl.length)[0]
    b, xA = 0.5 * p["chord"], p["x_A"]
    c = T.Omega * (bl.hub_offset + x * math.cos(model.precone)) * (b - xA) \
        * (math.pi * T.rho * b**2 - T.rho * T.lift_slope * b * xA)
    I_ = np.sum(w * p["mass"] * p["k_m"] ** 2 * phi**2)
    return -float(np.sum(w * c * phi**2)) / (2.0 * I_ * T.Omega)


def _point(sc, V_bar, trimmed=False):
    """The Floquet stability of a scenario at V0/(Omega R) = V_bar (its pitch or trimmed), or None untrimmable."""
    from blade_sim.operating import operating_point, trim_scenario

    sc = replace(sc, inputs=replace(sc.inputs, V0=V_bar * sc.turbine.tip_speed))
    if trimmed:
        sc, tp = trim_scenario(sc)
        if tp.status != "trimmed":
            return None, None
    m = build_model(sc.blade, sc.options, sc.turbine)
    inputs, _ = operating_point(sc, m)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return m, stability(m, inputs)


@pytest.fixture(scope="module")
def rated_points():
    """The rated scenario (precone 7 deg, x_A/l = 0.001, shadow 0.3, untrimmed) at V0/(Omega R) = 0.10 and 0.30,
    with and without the option."""
    sc = load_scenario(DEFAULT)
    return {(vb, on): _point(_with_option(sc, on), vb) for vb in (0.10, 0.30) for on in (False, True)}


def test_torsion_is_damped_as_the_pitch_damping_estimate_says(rated_points):
    """Floquet torsion zeta with the option against the strip estimate (within 3 %: the estimate drops the x_A
    stiffness, the inflow and the couplings); flap and lag move by less than 0.01 (apparent mass about 1 % of the
    flap mass; the bending-torsion couplings of the new terms)."""
    for vb in (0.10, 0.30):
        m, st = rated_points[(vb, True)]
        _, st0 = rated_points[(vb, False)]
        z, est = st.zeta("torsion 1"), torsion_zeta_estimate(m)
        assert z < -0.15 and est < -0.15
        assert z == pytest.approx(est, rel=0.03)
        assert st0.zeta("torsion 1") > 0  # the paper's model: weakly unstable at x_A/l = 0.001
        for lab in ("flap 1", "lag 1"):
            assert abs(st.zeta(lab) - st0.zeta(lab)) < 0.01
        # the linearized system agrees (torsion is nearly linear)
        assert st.zeta("torsion 1", "linearized") == pytest.approx(z, abs=1e-4)


def test_liouville_with_an_independent_trace(rated_points):
    """det Phi_L = exp(int_0^2pi tr L dpsi) with tr L from central differences of rhs (``BladeModel.L``, not
    rhs_jac), by the trapezoidal rule over the revolution; and the stability's own Liouville check."""
    for vb in (0.10, 0.30):
        m, st = rated_points[(vb, True)]
        assert st.linear.liouville_error < 1e-6 and st.linearized.liouville_error < 1e-6
        inputs = st.inputs
        psis = np.linspace(0.0, 2 * math.pi, 1441)[:-1]
        tr = np.array([np.trace(m.L(p, inputs)) for p in psis])
        integral = tr.mean() * 2 * math.pi
        det = np.linalg.det(st.linear.Phi)
        assert det == pytest.approx(math.exp(integral), rel=1e-5)
        # the trace's change from the paper model's is mostly the torsion pair's pitch damping, 2 d(zeta_torsion)
        _, st0 = rated_points[(vb, False)]
        gap = (integral - math.log(np.linalg.det(st0.linear.Phi))) / (2 * math.pi)
        assert gap == pytest.approx(np.sum(st.linear.zeta) - np.sum(st0.linear.zeta), rel=1e-5)
        assert gap == pytest.approx(2 * (st.zeta("torsion 1") - st0.zeta("torsion 1")), rel=0.05)


def _paper_scenario(precone):
    text_model = {"n_modes": 1, "x_A_over_l": 0.001, "pitch_rate_terms": True}
    data = {"name": "paper", "blade": "builtin:mod0", "rotor": {"speed_rpm": 40.0, "precone_deg": precone},
            "model": text_model, "operating": {"V0_over_tip_speed": 0.10, "theta_GS_deg": 0.0},
            "tower_shadow": {"amplitude": 0.0, "half_width_deg": 15.0}}
    return scenario_from_dict(data, "paper sweep")


@pytest.mark.parametrize("trimmed", [False, True])
@pytest.mark.parametrize("precone", [0.0, 3.5, 7.0])
def test_torsion_zeta_negative_at_every_point_of_the_paper_sweeps(precone, trimmed):
    """The paper's Figs. 6 (theta_GS = 0) and 7 (trimmed to 133 kW) cases, V0/(Omega R) = 0.05 .. 0.40 in steps of
    0.025, x_A/l = 0.001, N = 1, no shadow: with the option the torsion zeta is negative (about -0.18 .. -0.22)
    at every (trimmable) point, linear and linearized."""
    sc = _paper_scenario(precone)
    assert sc.options.pitch_rate_terms
    n_done = 0
    for vb in np.round(np.arange(0.05, 0.4001, 0.025), 4):
        m, st = _point(sc, float(vb), trimmed)
        if st is None:
            continue
        n_done += 1
        assert st.zeta("torsion 1") < -0.15
        assert st.zeta("torsion 1", "linearized") < -0.15
        assert st.linear.liouville_error < 1e-6
    assert n_done >= (13 if trimmed else 15)


@pytest.mark.slow
def test_simulated_torsion_perturbation_decays_at_the_floquet_rate(rated_points):
    """The nonlinear simulator with the option: a small torsion perturbation of the periodic state, sampled once a
    revolution and projected on the torsion eigenvector of Phi_N, decays at the linearized Floquet zeta."""
    from blade_sim.simulate import Simulator

    m, st = rated_points[(0.10, True)]
    res = st.linearized
    k = [i for i, lab in enumerate(res.labels) if lab == "torsion 1"][0]
    v = np.real(res.eigenvectors[:, k])
    W = np.linalg.inv(res.eigenvectors)
    T = 2 * math.pi / m.Omega
    runs = []
    for d in (np.zeros(m.n_states), 1e-4 * v / np.max(np.abs(v))):
        sim = Simulator(m, st.inputs, q0=st.q0 + d, induced="fixed", max_substep=math.radians(0.25))
        qs = [sim.q]
        for _ in range(3):
            sim.step(T)
            qs.append(sim.q)
        runs.append(np.array(qs))
    c = np.abs((W @ (runs[1] - runs[0]).T)[k])
    rate = np.log(c[-1] / c[1]) / (2 * math.pi * (len(c) - 2))
    assert rate == pytest.approx(res.zeta[k], rel=0.05, abs=5e-4)


# ------------------------------------------------------------------------------------------- inputs

def test_scenario_key_and_fmu_parameter():
    sc = scenario_from_dict({"blade": "builtin:mod0", "model": {"pitch_rate_terms": True}}, "s")
    assert sc.options.pitch_rate_terms
    assert not scenario_from_dict({"blade": "builtin:mod0"}, "s").options.pitch_rate_terms
    with pytest.raises(InputError, match="model.pitch_rate_terms"):
        scenario_from_dict({"blade": "builtin:mod0", "model": {"pitch_rate_terms": 1}}, "s")
    from fmu.blade_sim_fmu import fmu_scenario
    from fmu.defaults import DEFAULTS

    p = dict(DEFAULTS.parameters)
    assert p["pitch_rate_terms"] is False
    start = {"V0": 8.0, "shear_exponent": 0.15, "inclination": 0.0, "theta_GS": 0.0}
    assert not fmu_scenario(p, start).options.pitch_rate_terms
    assert fmu_scenario(dict(p, pitch_rate_terms=True), start).options.pitch_rate_terms


@pytest.mark.slow
def test_fmu_parameter_runs_the_pitch_rate_model(bladesim_fmu):
    """BladeSim.fmu with pitch_rate_terms = true: its outputs are those of the direct simulator of its scenario
    with the option (and differ from the paper model's)."""
    fmpy = pytest.importorskip("fmpy")
    import shutil

    from blade_sim.model import Inputs
    from blade_sim.model.signals import OUTPUT_NAMES
    from blade_sim.simulate import simulator_for
    from fmu.blade_sim_fmu import fmu_scenario
    from fmu.defaults import DEFAULTS

    p = DEFAULTS.parameters
    start = Inputs(**DEFAULTS.inputs)
    refs = {}
    for on in (False, True):
        sc = fmu_scenario(dict(p, pitch_rate_terms=on), {n: getattr(start, n) for n in
                                                         ("V0", "shear_exponent", "inclination", "theta_GS")})
        assert sc.options.pitch_rate_terms is on
        sim = simulator_for(sc, psi0=math.radians(p["azimuth_offset_deg"]), induced=p["induced"], inputs=start)
        refs[on] = np.array([sim.step(0.01, start).values.copy() for _ in range(10)])
    unz = fmpy.extract(str(bladesim_fmu))
    md = fmpy.read_model_description(unz)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = fmpy.fmi2.FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="BladeSim", instanceName="pr")
    s.instantiate()
    s.setBoolean([vr["pitch_rate_terms"], vr["use_numba"]], [True, True])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    got = []
    for k in range(10):
        s.doStep(0.01 * k, 0.01)
        got.append(s.getReal([vr[n] for n in OUTPUT_NAMES]))
    s.terminate()
    s.freeInstance()
    shutil.rmtree(unz, ignore_errors=True)
    got = np.array(got)
    scale = np.maximum(np.abs(refs[True]).max(axis=0), 1e-30)
    assert np.max(np.abs(got - refs[True]) / scale) < 1e-12
    i = OUTPUT_NAMES.index("tip_torsion")
    assert np.max(np.abs(refs[True][:, i] - refs[False][:, i])) > 1e-3 * np.max(np.abs(refs[False][:, i]))
