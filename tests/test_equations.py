"""The equations of motion against limit cases with exact answers."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from blade_sim.blade import BUILTIN_BLADES, load_blade
from blade_sim.constants import PAPER
from blade_sim.model import Inputs, ModelOptions, build_model
from blade_sim.periodic import periodic_solution
from blade_sim.rigid import rigid_rotor
from blade_sim.simulate import SimulationDiverged, Simulator

MOD0 = load_blade(BUILTIN_BLADES["mod0"])
V_RATED = 0.10 * PAPER.tip_speed


def mod0(**kw):
    opts = dict(n_modes=1, precone=math.radians(7.0), x_A=0.001 * MOD0.length)
    opts.update(kw)
    return build_model(MOD0, ModelOptions(**opts))


def rated(model, **kw):
    inp = Inputs(V0=V_RATED, nu=model.induced(V_RATED, 0.0))
    return replace(inp, **kw)


@pytest.mark.parametrize("n_modes", [1, 3])
def test_free_vibration_at_the_modal_frequencies(n_modes):
    """No aero, no gravity, zero precone and zero twist: the eigenvalues of L are +-i omega/Omega of the modes."""
    b = MOD0.with_(twist=np.zeros_like(MOD0.r))
    m = build_model(b, ModelOptions(n_modes=n_modes, precone=0.0, aero=False, gravity=False))
    L = m.L(0.7, Inputs())
    ev = np.sort(np.abs(np.linalg.eigvals(L).imag))[::2]
    ref = np.sort(np.concatenate([m.modes[d].frequencies[:n_modes] for d in ("flap", "lag", "torsion")]))
    np.testing.assert_allclose(ev, ref / PAPER.Omega, rtol=1e-10)
    assert np.max(np.abs(np.linalg.eigvals(L).real)) < 1e-10
    # and the simulator reproduces cos(omega psi) of the first flap mode (linear: the quadratic Coriolis terms
    # would transfer energy to lag at second order)
    q0 = np.zeros(m.n_states)
    q0[0] = 0.01
    sim = Simulator(m, Inputs(), q0=q0, max_substep=math.radians(0.5), linear=True)
    T = 2 * math.pi / PAPER.Omega
    t, out = sim.run(2 * T, T / 72)
    wbar = m.modes.flap.frequencies[0] / PAPER.Omega
    np.testing.assert_allclose(out[:, 0], 0.01 * MOD0.length * np.cos(wbar * PAPER.Omega * t), atol=2e-7)


def test_gravity_alone_gives_the_hand_calculated_lag_response():
    """Zero precone, no aero: gravity p_y = -m g sin psi forces the lag mode; flap stays zero.

    Hand calculation (one mode, normalized by M_b Omega^2 l^2): M h'' + M wL^2 h = (g / (Omega^2 l)) sin(psi)
    int m gamma dx / M_b, so h = A sin(psi) with A = (g/(Omega^2 l)) int m gamma dx / (M_b M (wL^2 - 1)).
    The periodic gravity tension adds a parametric term of relative size ~(g/(Omega^2 l))^2 to the 1/rev
    amplitude, hence the 1e-3 tolerance.
    """
    # zero built-in twist: with twist the bending stiffness couples flap and lag (S2), which the hand
    # calculation of one uncoupled lag mode leaves out
    b = MOD0.with_(twist=np.zeros_like(MOD0.r))
    m = build_model(b, ModelOptions(n_modes=1, precone=0.0, aero=False))
    ps = periodic_solution(m, Inputs(), n_steps=720)
    assert ps.residual < 1e-10
    # sample the periodic solution over one revolution
    sim = Simulator(m, Inputs(), q0=ps.q0, max_substep=math.radians(0.5), linear=True)
    T = 2 * math.pi / PAPER.Omega
    t, out = sim.run(T, T / 360)
    psi = PAPER.Omega * t
    h = out[:, 1] / MOD0.length
    A1 = 2 * np.mean(h[:-1] * np.sin(psi[:-1]))
    grid = m.modes.grid
    l = MOD0.length
    int_m_gamma = l * grid.integrate(grid.props["mass"] * m.modes.lag.shapes[0])
    Mh = m.modes.lag.generalized_mass[0] / PAPER.M_b
    wL = m.modes.lag.frequencies[0] / PAPER.Omega
    A_hand = PAPER.g_over_omega2_l * int_m_gamma / PAPER.M_b / (Mh * (wL**2 - 1.0))
    assert A1 == pytest.approx(A_hand, rel=1e-3)
    assert np.max(np.abs(out[:, 0])) < 1e-12  # no flap forcing without precone


def test_axisymmetric_inflow_gives_constant_coefficients():
    """No gravity, shear, shadow or inclination: Z(psi), L(psi) do not depend on psi."""
    m = mod0(gravity=False, shadow_amplitude=0.0)
    inp = rated(m, shear_exponent=0.0)
    Z0, L0 = m.Z(0.0, inp), m.L(0.0, inp)
    for psi in (0.4, 2.0, 5.5):
        np.testing.assert_allclose(m.Z(psi, inp), Z0, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(m.L(psi, inp), L0, rtol=1e-12, atol=1e-14)
    # hence a psi-independent equilibrium: q' = 0 at the fixed point of the nonlinear system
    from scipy.optimize import fsolve

    n = m.n_states
    x = fsolve(lambda y: m.rhs(0.0, np.concatenate([y, np.zeros(n // 2)]), inp)[n // 2:], np.zeros(n // 2),
               xtol=1e-13)
    q = np.concatenate([x, np.zeros(n // 2)])
    for psi in (0.0, 1.0, 3.0):
        assert np.max(np.abs(m.rhs(psi, q, inp))) < 1e-11


def test_linear_and_nonlinear_differ_at_second_order_in_the_forcing():
    """Scale all forcing Z by s: the responses are s q1 + s^2 q2 + ..., the linear one exactly s q1."""
    m = mod0()
    inp = rated(m)
    import scipy.integrate

    T = 2 * math.pi
    diffs = []
    for s in (0.4, 0.2, 0.1):
        def f(psi, q, nl, s=s):
            Z = m.Z(psi, inp)
            return (m.rhs(psi, q, inp) if nl else m.rhs(psi, q, inp, linear=True)) - (1 - s) * Z

        ends = [scipy.integrate.solve_ivp(f, (0, 2 * T), np.zeros(m.n_states), args=(nl,), rtol=1e-11, atol=1e-14,
                                          method="DOP853").y[:, -1] for nl in (True, False)]
        diffs.append(np.max(np.abs(ends[0] - ends[1])))
    diffs = np.array(diffs)
    ratio = diffs[:-1] / diffs[1:]
    assert np.all(np.abs(ratio - 4.0) < 0.3), ratio  # halving s quarters the difference


def test_energy_of_the_structural_part_is_conserved():
    """No aero, gravity or damping: E = 1/2 x'^T M x' + 1/2 x^T K x - F^T x is constant (Jacobi integral of the
    rotating frame; the centrifugal potential is in K and in the constant precone and propeller-moment forcing F).
    The quadratic Coriolis terms do no work either."""
    m = build_model(MOD0, ModelOptions(n_modes=2, precone=math.radians(7), aero=False, gravity=False))
    M = 1.0 / m.data.Minv
    K = m.data.K0
    F = m.data.F0 + m.data.Fc  # theta_GS = 0
    n3 = m.n_states // 2
    assert np.allclose(K, K.T, atol=1e-12 * np.abs(K).max())
    rng = np.random.default_rng(3)
    q0 = np.concatenate([0.02 * rng.normal(size=n3), 0.05 * rng.normal(size=n3)])
    q0[2 * m.n_modes:n3] *= 0.01  # small torsion
    q0[n3 + 2 * m.n_modes:] *= 0.01

    def energy(q):
        x, xd = q[:n3], q[n3:]
        return 0.5 * xd @ (M * xd) + 0.5 * x @ K @ x - F @ x

    # the Coriolis terms do no work at any state: x'^T M (N(q)) = 0
    for _ in range(5):
        q = np.concatenate([0.05 * rng.normal(size=n3), 0.2 * rng.normal(size=n3)])
        Nq = m.N(0.3, q, Inputs())[n3:]
        assert abs(q[n3:] @ (M * Nq)) < 1e-14 * max(1.0, np.abs(M * Nq).max())
    T = 2 * math.pi / PAPER.Omega
    drift = {}
    for method in ("etd", "rk4"):
        for linear in (True, False):
            for deg in (1.0, 0.5):
                sim = Simulator(m, Inputs(), q0=q0, linear=linear, max_substep=math.radians(deg), method=method)
                e0 = energy(sim.q)
                sim.step(3 * T)
                drift[(method, linear, deg)] = abs(energy(sim.q) / e0 - 1)
    print("\nrelative energy drift over 3 revolutions (method, linear, step deg):", drift)
    for linear in (True, False):
        assert drift[("rk4", linear, 0.5)] < 1e-3
        # the classical RK4's drift is its own error (its numerical damping of the 29.6/rev torsion mode
        # dominates): it falls by 2^5 for half the step, so it is no physics
        assert drift[("rk4", linear, 0.5)] < drift[("rk4", linear, 1.0)] / 16
    # ETD takes the linear structural part exactly (the energy to rounding) and the Coriolis terms to 4th order
    assert drift[("etd", True, 1.0)] < 1e-11 and drift[("etd", True, 0.5)] < 1e-11
    assert drift[("etd", False, 1.0)] < 1e-6
    assert drift[("etd", False, 0.5)] < drift[("etd", False, 1.0)] / 16


def test_jacobian_of_N_against_finite_differences():
    m = mod0(n_modes=2, shadow_amplitude=1.0)
    inp = rated(m, inclination=0.3)
    rng = np.random.default_rng(5)
    q = 0.03 * rng.normal(size=m.n_states)
    J = m.dN_dq(0.2, q, inp)
    eps = 1e-6
    Jfd = np.empty_like(J)
    for j in range(m.n_states):
        e = np.zeros(m.n_states)
        e[j] = eps
        Jfd[:, j] = (m.N(0.2, q + e, inp) - m.N(0.2, q - e, inp)) / (2 * eps)
    np.testing.assert_allclose(J, Jfd, atol=1e-6 * max(1.0, np.abs(J).max()))
    assert np.abs(J).max() > 1e-3  # it is not trivially zero
    # N is the quadratic part: N(0) = 0, N(-q) = N(q)
    assert np.max(np.abs(m.N(0.2, np.zeros(m.n_states), inp))) == 0.0
    np.testing.assert_allclose(m.N(0.2, -q, inp), m.N(0.2, q, inp), atol=1e-14)


def _errors(method, steps):
    """Per-mode errors after half a revolution against a tight solve_ivp reference, in the oscillator norm
    sqrt((omega_bar e_x)^2 + e_x'^2), whose size varies smoothly in time (a single component can pass zero)."""
    m = mod0()
    inp = rated(m)
    T = 2 * math.pi / PAPER.Omega
    ref = Simulator(m, inp).solve_ivp(0.5 * T, rtol=1e-13, atol=1e-16).y[:, -1]
    n3 = m.n_states // 2
    wbar = np.array([m.modes[d].frequencies[0] for d in ("flap", "lag", "torsion")]) / PAPER.Omega
    errs = []
    for deg in steps:
        sim = Simulator(m, inp, max_substep=math.radians(deg), method=method)
        sim.step(0.5 * T)
        e = sim.q - ref
        errs.append(np.hypot(wbar * e[:n3], e[n3:]))
    errs = np.array(errs)
    order = np.log2(errs[:-1] / errs[1:])
    print(f"\n{method} errors (flap, lag, torsion) for steps", steps, "deg:\n", errs, "\norders:\n", order)
    return errs, order


def test_rk4_convergence_order():
    """The classical RK4 (the reference method) is fourth order. The torsion mode (29.6/rev) dominates: at 1 deg
    steps omega h = 0.52 and its error is far above the others."""
    errs, order = _errors("rk4", (0.5, 0.25, 0.125, 0.0625))
    assert np.all(order < 4.4)
    assert np.all(order[:, 1:] > 3.8)  # lag and torsion: 4th order from 0.5 deg down
    assert order[-1, 0] > 3.8  # flap carries the torsion error through the aerodynamic coupling until it is small


def test_etd_convergence_order():
    """ETDRK4 is fourth order too, with the torsion error no longer dominant (its oscillator is exact): at 1 deg
    every mode's error is below the classical RK4's torsion error at 0.25 deg."""
    errs, order = _errors("etd", (4.0, 2.0, 1.0, 0.5))
    assert np.all(order < 4.6)
    assert np.all(order[1:] > 3.5)
    rk4, _ = _errors("rk4", (0.25, 0.125))
    assert errs[2].max() < rk4[0, 2]


def test_aero_power_of_the_undeformed_blade_is_rigid_strip_theory():
    """At q = 0 in axial, uniform wind the equations' aerodynamic power is the rigid rotor's (per blade)."""
    for beta in (0.0, 7.0):
        m = mod0(precone=math.radians(beta), gravity=False)
        for V0, th in ((V_RATED, 0.0), (1.3 * V_RATED, -0.05)):
            pt = rigid_rotor(MOD0, V0, th, precone=math.radians(beta))
            o = m.outputs(0.3, np.zeros(m.n_states), Inputs(V0=V0, shear_exponent=0.0, theta_GS=th, nu=pt.nu))
            assert o["aero_power"] == pytest.approx(pt.power / PAPER.n_blades, rel=1e-4)


def test_hub_acceleration_reaction():
    """A constant fore-aft hub acceleration with no aero or gravity: the blade pushes on the hub with -M_b a."""
    m = build_model(MOD0, ModelOptions(n_modes=2, precone=math.radians(7), aero=False, gravity=False,
                                       damping=(0.2, 0.2, 0.2)))
    a = 0.5
    sim = Simulator(m, Inputs(hub_acc_fa=a))
    T = 2 * math.pi / PAPER.Omega
    sim.step(15 * T)
    o = sim.outputs.as_dict()
    assert o["hub_FZ"] == pytest.approx(-PAPER.M_b * a, rel=1e-6)


@pytest.mark.parametrize("field, value", [("V0", float("nan")), ("theta_GS", float("inf")), ("V0", -1.0),
                                          ("shear_exponent", 3.0), ("hub_acc_ss", 1e6)])
def test_bad_step_inputs_name_the_quantity(field, value):
    from blade_sim.errors import InputError

    m = mod0()
    sim = Simulator(m, rated(m))
    with pytest.raises(InputError, match=field):
        sim.step(0.01, replace(sim.inputs, **{field: value}))
    with pytest.raises(InputError, match="dt"):
        sim.step(float("nan"))


def test_divergence_stops_with_time_and_dof():
    """A torsionally divergent blade (x_A far ahead of the elastic axis): the run stops and says where."""
    m = mod0(x_A=0.6)
    sim = Simulator(m, rated(m))
    with pytest.raises(SimulationDiverged, match=r"t = .* s: torsion mode 1"):
        sim.step(60.0)


def test_state_save_restore_is_exact():
    m = mod0()
    sim = Simulator(m, rated(m))
    sim.step(0.7)
    s = sim.get_state()
    a = [sim.step(0.013).values.copy() for _ in range(20)]
    sim.set_state(s)
    b = [sim.step(0.013).values.copy() for _ in range(20)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_moment_curvature_converges_to_force_summation():
    """Two independent routes to the root moments of the static, axisymmetric equilibrium: force summation of the
    pointwise loads (blade_sim.model.outputs) and moment-curvature of the Galerkin solution (blade_sim.model). Without
    built-in twist the modes represent the root curvature well and the two converge with the number of modes;
    force summation is converged already at 2 modes (the paper's warning about moment-curvature, quantified)."""
    from scipy.optimize import fsolve

    b = MOD0.with_(twist=np.zeros_like(MOD0.r))
    fs, gap = [], []
    for N in (1, 2, 4, 6):
        m = build_model(b, ModelOptions(n_modes=N, precone=math.radians(7), gravity=False))
        inp = Inputs(V0=V_RATED, nu=m.induced(V_RATED, 0.0), shear_exponent=0.0)
        n = m.n_states
        x = fsolve(lambda y, m=m, n=n, inp=inp: m.rhs(0.0, np.concatenate([y, np.zeros(n // 2)]), inp)[n // 2:],
                   np.zeros(n // 2), xtol=1e-13)
        o = m.outputs(0.0, np.concatenate([x, np.zeros(n // 2)]), inp)
        fs.append([o["root_M_out"], o["root_M_in"]])
        gap.append([abs(o["mc_M_out"] / o["root_M_out"] - 1), abs(o["mc_M_in"] / o["root_M_in"] - 1)])
    fs, gap = np.array(fs), np.array(gap)
    print("\nforce summation (out, in):", fs, "\nrelative moment-curvature gap:", gap)
    assert np.all(np.abs(fs[1:] / fs[-1] - 1) < 1e-3)
    assert np.all(np.diff(gap, axis=0) < 0)
    assert gap[-1, 0] < 5e-3 and gap[-1, 1] < 2e-2


@pytest.mark.parametrize("n_modes", [1, 3])
def test_jacobian_kernel_is_exact(n_modes):
    """rhs_jac (one pass: strip gradients by exact central differences, projections by the unit states) gives
    the kernel's q' and the same Jacobian as central differences of whole right-hand sides (exact: F is quadratic),
    for the linear (L) and the nonlinear system (L + dN/dq); the plain-Python path: test_numba.py."""
    from blade_sim.model.kernel import rhs_jac

    m = mod0(n_modes=n_modes, shadow_amplitude=0.6)
    inp = rated(m, theta_GS=-0.2, inclination=0.2, hub_acc_fa=0.3, hub_vel_ss=0.2)
    rng = np.random.default_rng(3)
    n = m.n_states
    for psi in (0.05, 2.0):
        q = 0.02 * rng.normal(size=n)
        u = inp.vector(psi / m.Omega)
        for nl in (0.0, 1.0):
            ref = m.jacobian(psi, q, inp, linear=(nl == 0.0))
            f_ref = m.rhs(psi, q, inp, linear=(nl == 0.0))
            J = np.full((n, n), np.nan)
            qd = rhs_jac(psi, q, u, nl, m.data, J)
            np.testing.assert_allclose(qd, f_ref, rtol=0, atol=1e-13 * np.abs(f_ref).max())
            np.testing.assert_allclose(J, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
