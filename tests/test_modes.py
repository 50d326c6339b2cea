"""The modal solver against published numbers and exact limit cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_sim.blade import BUILTIN_BLADES, Blade, load_blade, uniform_blade
from blade_sim.constants import PAPER
from blade_sim.modes import solve_modes

# Uniform rotating cantilever, zero hub radius: omega / sqrt(EI/(m L^4)) of flap modes 1-3 at
# lambda = Omega sqrt(m L^4 / EI) = 0..12. Wright, Smith, Thresher & Wang, "Vibration modes of centrifugally
# stiffened beams", J. Appl. Mech. 49 (1982) 197-202, as reproduced by G. Bir, "Blades and towers modal analysis
# code (BModes): verification of blade modal analysis capability", AIAA 2009-1035 / NREL/CP-500-44749, Table 3a
# (transcribed to 3 decimals in SMI-Lab-Inha/pybmodes, tests/fem/test_rotating_uniform_blade.py).
LAMBDAS = range(13)
WRIGHT_1982 = np.array([  # mode k: omega at lambda = 0, 1, ..., 12
    [3.516, 3.682, 4.137, 4.797, 5.585, 6.450, 7.360, 8.300, 9.257, 10.226, 11.202, 12.184, 13.170],
    [22.035, 22.181, 22.615, 23.320, 24.273, 25.446, 26.809, 28.334, 29.995, 31.771, 33.640, 35.589, 37.603],
    [61.697, 61.842, 62.273, 62.985, 63.967, 65.205, 66.684, 68.386, 70.293, 72.387, 74.649, 77.064, 79.615],
]).T
# Nonrotating clamped-free beam: (beta_k L)^2, beta_k L roots of cos(x) cosh(x) = -1.
CANTILEVER = np.array([1.8751040687, 4.6940911330, 7.8547574382]) ** 2


def unit_beam(**kw) -> Blade:
    """Uniform beam with m = EI = L = 1, so omega is in units of sqrt(EI / (m L^4)) and Omega equals lambda."""
    args = dict(length=1.0, mass=1.0, EI_flap=1.0, GJ=1.0, k_m=0.1)
    args.update(kw)
    return uniform_blade(**args)


@pytest.mark.parametrize("lam", LAMBDAS)
def test_uniform_rotating_flap_matches_wright_1982(lam):
    r = solve_modes(unit_beam(), float(lam), 3, tol=1e-7)
    ref = WRIGHT_1982[lam]
    # the table is printed to 3 decimals: its own rounding is <= 1.4e-4 relative
    np.testing.assert_allclose(r.flap.frequencies, ref, rtol=5e-4)


def test_nonrotating_flap_is_the_exact_cantilever():
    r = solve_modes(unit_beam(), 0.0, 3, tol=1e-8)
    np.testing.assert_allclose(r.flap.frequencies, CANTILEVER, rtol=5e-8)


def nonuniform_blade(EI_lag_equal: bool = True, hub_offset: float = 0.7, precone: float = 0.0) -> Blade:
    x = np.linspace(0.0, 10.0, 6)
    taper = 1.0 - 0.06 * x
    EI = 2e6 * taper**3
    return Blade(name="t", r=x, mass=40.0 * taper, EI_flap=EI, EI_lag=EI if EI_lag_equal else 3 * EI,
                 GJ=5e5 * taper**2, k_m=np.full(6, 0.2), k_m1=np.zeros(6), chord=np.full(6, 0.8),
                 twist=np.zeros(6), x_A=np.zeros(6), x_II=np.zeros(6), hub_offset=hub_offset, precone=precone)


@pytest.mark.parametrize("hub_offset", [0.0, 0.7, 3.0])
@pytest.mark.parametrize("omega", [2.0, 6.0])
def test_lag_is_flap_minus_omega_squared_for_equal_stiffness(hub_offset, omega):
    """With EI_flap = EI_lag, no twist and zero precone the lag operator is the flap operator minus m Omega^2."""
    r = solve_modes(nonuniform_blade(hub_offset=hub_offset), omega, 4, tol=1e-7)
    wf, wl = r.flap.frequencies, r.lag.frequencies
    np.testing.assert_allclose(wl**2, wf**2 - omega**2, rtol=1e-7)  # eigen-solver roundoff ~1e-8
    # the shapes are the same too
    np.testing.assert_allclose(r.lag.shapes, r.flap.shapes, atol=1e-7)


def test_spinning_cable_limit():
    """lambda -> infinity: omega_k / Omega -> sqrt(k (2k - 1)) (spinning string), error falling like 1/lambda."""
    exact = np.sqrt([1.0, 6.0, 15.0])
    lams = [25.0, 50.0, 100.0, 200.0]
    err = np.array([solve_modes(unit_beam(), lam, 3, tol=1e-6).flap.frequencies / lam / exact - 1 for lam in lams])
    print("\nspinning cable: lambda, relative error of omega_k/Omega (k = 1..3), error x lambda")
    for lam, e in zip(lams, err):
        print(f"  {lam:6.0f}  {e}  {e * lam}")
    assert np.all(err > 0) and np.all(np.diff(err, axis=0) < 0)
    ratio = err[:-1] / err[1:]  # error at lambda over error at 2 lambda: 2 for a 1/lambda law
    assert np.all(np.abs(ratio[1:, 0] - 2.0) < 0.05), ratio
    assert 1.9 < ratio[-1, 1] < 2.5 and 1.9 < ratio[-1, 2] < 3.0, ratio
    assert err[-1, 0] * lams[-1] == pytest.approx(err[-2, 0] * lams[-2], rel=0.01)


def test_nonrotating_torsion_of_uniform_shaft():
    GJ, m, km, L = 3.0e5, 20.0, 0.25, 8.0
    b = uniform_blade(length=L, mass=m, EI_flap=1e6, GJ=GJ, k_m=km)
    r = solve_modes(b, 0.0, 4, tol=1e-7)  # the loop converges all DOFs; torsion is then far finer
    exact = (2 * np.arange(1, 5) - 1) * math.pi / 2 * math.sqrt(GJ / (m * km**2 * L**2))
    np.testing.assert_allclose(r.torsion.frequencies, exact, rtol=1e-9)


@pytest.mark.parametrize("omega", [1.0, 4.0, 20.0])
def test_rotating_thin_plate_torsion_propeller_moment(omega):
    """Thin plate (k_m1 = 0) at zero pitch: omega_T^2 = omega_T0^2 + Omega^2, for every mode."""
    GJ, m, km, L = 3.0e5, 20.0, 0.25, 8.0
    b = uniform_blade(length=L, mass=m, EI_flap=1e6, GJ=GJ, k_m=km, hub_offset=1.0)
    w0 = solve_modes(b, 0.0, 3, tol=1e-7).torsion.frequencies
    w = solve_modes(b, omega, 3, tol=1e-7).torsion.frequencies
    np.testing.assert_allclose(w**2, w0**2 + omega**2, rtol=1e-10)


def test_convergence_under_mesh_refinement():
    """Cubic Hermite elements: bending frequency errors fall like h^4; the error estimate bounds the error."""
    b = nonuniform_blade(EI_lag_equal=False)
    ref = solve_modes(b, 5.0, 3, n_elements=320)
    errs = []
    for n in (5, 10, 20, 40):
        r = solve_modes(b, 5.0, 3, n_elements=n)
        errs.append(np.abs(r.flap.frequencies / ref.flap.frequencies - 1))
    errs = np.array(errs)
    order = np.log2(errs[:-1] / errs[1:])
    print("\nflap frequency errors for 5, 10, 20, 40 elements:\n", errs, "\nobserved orders:\n", order)
    # h^4 once in the asymptotic range (10 elements and more), where the error is above roundoff (~1e-8)
    resolved = errs[1:] > 1e-7
    assert resolved[1:].sum() >= 4 and np.all(order[1:][resolved[1:]] > 3.7)
    conv = solve_modes(b, 5.0, 3, tol=1e-6)
    true = np.abs(conv.flap.frequencies / ref.flap.frequencies - 1)
    assert np.all(true <= 3 * conv.flap.error_estimate + 1e-8)  # 1e-8: roundoff of the eigen-solver
    assert np.all(conv.flap.error_estimate < 1e-6)


def test_mode_normalization_and_generalized_quantities():
    b = nonuniform_blade(EI_lag_equal=False, precone=math.radians(5))
    r = solve_modes(b, 6.0, 3, tol=1e-8)
    g, l = r.grid, b.length
    assert g.weights.sum() == pytest.approx(1.0)
    m, T = g.props["mass"], g.props["tension"]
    for dof, EI in (("flap", g.props["EI_flap"]), ("lag", g.props["EI_lag"])):
        ms = r[dof]
        np.testing.assert_allclose(r.evaluate(dof, [1.0])[:, 0], 1.0, atol=1e-12)
        Mg = l * g.integrate(m * ms.shapes[:, None] * ms.shapes[None, :])
        np.testing.assert_allclose(np.diag(Mg), ms.generalized_mass, rtol=1e-12)
        np.testing.assert_allclose(Mg - np.diag(np.diag(Mg)), 0.0, atol=1e-9 * Mg.max())  # M-orthogonal
        # generalized stiffness from the grid's shape derivatives (xbar derivatives: d/dx = (1/l) d/dxbar)
        soft = m * 6.0**2 * (math.sin(b.precone) ** 2 if dof == "flap" else 1.0)
        K = l * g.integrate(EI * ms.d2**2 / l**4 + T * ms.d1**2 / l**2 - soft * ms.shapes**2)
        np.testing.assert_allclose(K, ms.generalized_stiffness, rtol=1e-8)
    # the tension: T(0) = Omega^2 cos(bp) int m (e1 + x cos bp) dx for the linear mass law, by hand
    x = np.linspace(0, l, 200001)
    mass = np.interp(x, b.r, b.mass)
    T0 = 36.0 * math.cos(b.precone) * np.trapezoid(mass * (b.hub_offset + x * math.cos(b.precone)), x)
    assert r.evaluate("flap", [0.0])[:, 0] == pytest.approx(0.0, abs=1e-14)
    from blade_sim.modes import centrifugal_tension

    assert centrifugal_tension(b, 6.0, b.precone, np.array([0.0]))[0] == pytest.approx(T0, rel=1e-9)


def test_mod0_frequencies_match_the_paper():
    """The paper's computed first rotating frequencies: 2.89 flap, 4.36 lag, 29.61 torsion per rev."""
    b = load_blade(BUILTIN_BLADES["mod0"])
    assert b.total_mass == pytest.approx(PAPER.M_b, rel=1e-4)
    assert b.length == pytest.approx(PAPER.l, rel=1e-6)
    assert b.hub_offset == pytest.approx(PAPER.e1, rel=1e-4)
    for beta in (0.0, 7.0):  # the paper does not say at which precone; both hold
        r = solve_modes(b, PAPER.Omega, 1, precone=math.radians(beta))
        for dof, ref in (("flap", 2.89), ("lag", 4.36), ("torsion", 29.61)):
            assert r.per_rev(dof)[0] == pytest.approx(ref, rel=5e-3), (beta, dof)


def test_bad_modal_requests():
    from blade_sim.errors import InputError

    with pytest.raises(InputError, match="n_modes"):
        solve_modes(unit_beam(), 1.0, 0)
    with pytest.raises(InputError, match="rotor_speed"):
        solve_modes(unit_beam(), float("nan"), 1)
