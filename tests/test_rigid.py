"""Rigid-blade strip theory with momentum inflow: exact identities, the Betz bound and the Mod-0 design point."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from blade_sim.blade import BUILTIN_BLADES, load_blade, uniform_blade
from blade_sim.constants import PAPER
from blade_sim.rigid import rigid_rotor


def test_without_drag_power_is_thrust_times_through_flow():
    """Cd0 = 0, zero precone: dP = Omega r dF_y = U_P dT on every strip, so P = T (V0 - nu) exactly."""
    b = uniform_blade(length=18.0, mass=50.0, EI_flap=1e7, chord=1.0, twist=math.radians(2), hub_offset=1.0)
    turb = replace(PAPER, Cd0=0.0)
    for V0 in (5.0, 8.0, 12.0):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # V0 = 5 is beyond momentum theory: Buhl's branch
            pt = rigid_rotor(b, V0, 0.0, turbine=turb)
        assert pt.power == pytest.approx(pt.thrust * (V0 - pt.nu), rel=1e-10)
        A = math.pi * 19.0**2
        if pt.induction <= 0.4:  # momentum: T = 2 rho A nu (V0 - nu)
            assert pt.thrust == pytest.approx(2 * turb.rho * A * pt.nu * (V0 - pt.nu), rel=1e-8)
        else:  # Buhl (2005): C_T = 8/9 - (4/9) a + (14/9) a^2
            a = pt.induction
            ct = 8 / 9 - 4 / 9 * a + 14 / 9 * a * a
            assert pt.thrust == pytest.approx(ct * 0.5 * turb.rho * A * V0**2, rel=1e-8)


def test_buhl_continuation_meets_momentum_theory():
    from blade_sim.rigid import thrust_coefficient as ct

    h = 1e-7
    assert ct(0.4 + h) == pytest.approx(ct(0.4 - h), abs=1e-6)
    assert (ct(0.4 + 2 * h) - ct(0.4 + h)) / h == pytest.approx((ct(0.4 - h) - ct(0.4 - 2 * h)) / h, abs=1e-5)
    assert ct(1.0) == pytest.approx(2.0)


def test_power_never_exceeds_betz():
    b = load_blade(BUILTIN_BLADES["mod0"])
    V0 = 0.07 * PAPER.tip_speed
    A = math.pi * (b.hub_offset + b.length) ** 2
    betz = 16 / 27 * 0.5 * PAPER.rho * A * V0**3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # high pitch drives the rotor beyond momentum theory: warned, not tested
        best = max(rigid_rotor(b, V0, math.radians(t)).power for t in np.linspace(-6, 10, 33))
    assert best < betz
    assert best > 0.5 * betz  # and the rotor is not far from it


def test_mod0_gives_133kW_at_the_trim_point():
    """The paper's trim curve passes through theta_GS = 0 at V0/(Omega R) = 0.10 with 133 kW (two blades)."""
    b = load_blade(BUILTIN_BLADES["mod0"])
    pt = rigid_rotor(b, 0.10 * PAPER.tip_speed, 0.0)
    assert pt.power == pytest.approx(133e3, rel=2e-3)
    assert pt.induction < 0.4
    assert math.degrees(pt.alpha_max) < 10.0  # the design point is in the linear-lift range
    # and raising the pitch raises the angle of attack, hence the power at this point
    assert rigid_rotor(b, 0.10 * PAPER.tip_speed, math.radians(1.0)).power > pt.power


def test_no_induced_velocity_option():
    b = load_blade(BUILTIN_BLADES["mod0"])
    pt = rigid_rotor(b, 8.0, 0.0, induced=False)
    assert pt.nu == 0.0 and pt.power > rigid_rotor(b, 8.0, 0.0).power


def test_closed_form_induction_solves_the_momentum_balance():
    """The induced velocity from the affine thrust and the quadratic C_T pieces (RigidRotor.induction) is the root of
    the momentum balance that a bracketing solver finds, at low and high induction (Buhl's branch beyond 0.4) and
    on the vectorized power curve."""
    import scipy.optimize

    from blade_sim.rigid import RigidRotor, thrust_coefficient

    blade = load_blade(BUILTIN_BLADES["mod0"])
    R = RigidRotor(blade, PAPER)
    B, cb, w = PAPER.n_blades, R.cb, R.w
    seen_buhl = False
    for V0 in (3.0, 6.0, 8.0, 14.0):
        for th in np.radians([-20.0, -5.0, 0.0, 5.0, 12.0]):
            def residual(a, V0=V0, th=th):
                _, pz, _ = R.section_loads(V0, a * V0, th)
                return B * cb * (pz @ w) - thrust_coefficient(a) * 0.5 * PAPER.rho * R.area * V0**2

            a, flag = (float(v) for v in R.induction(V0, th))
            if flag == 0:
                ref = scipy.optimize.brentq(residual, 0.0, 1.0, xtol=1e-14)
                assert a == pytest.approx(ref, abs=1e-11)
                seen_buhl |= a > 0.4
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                pt = R.point(V0, th)
            P, nu = R.power_curve(V0, np.array([th, th]))
            assert P[0] == pytest.approx(pt.power, rel=1e-12) and nu[1] == pytest.approx(pt.nu, abs=1e-12)
    assert seen_buhl
