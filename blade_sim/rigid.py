"""Rigid-blade quasi-steady strip theory with uniform momentum inflow: power, thrust and induced velocity.

This is what the paper uses for trim ("the theta_GS required to maintain a constant power output was obtained by
considering quasisteady aerodynamics of a rigid blade"). It is exact strip theory (Eqs. 15-19 without the
ordering scheme) for an undeformed blade in axial, uniform wind:

- U_T = -Omega (e1 + x cos beta_p)  (air meets the blade from its direction of motion), U_P = (V0 - nu) cos beta_p;
- the section loads of ``blade_sim.aero.strip_loads`` (the same definition the equations of motion use):
  lift rho a b U^2 sin(alpha_e) with alpha_e = theta_GS + theta_G0(x) + atan2(U_P, -U_T), drag rho b U^2 Cd0 in the
  plane of rotation, U = sqrt(U_T^2 + U_P^2);
- shaft power P = B Omega int p_y (e1 + x cos beta_p) dx, thrust T = B int p_z cos(beta_p) dx (p_y along the
  rotation, p_z downwind; drag is left out of p_z, as in the paper's equations);
- uniform momentum theory: T = C_T(a) (1/2) rho A V0^2 with the axial induction a = nu / V0 and
  A = pi (e1 + l cos beta_p)^2, C_T = 4 a (1 - a) (so T = 2 rho A nu (V0 - nu)) for a <= 0.4, solved for nu.
  Beyond a = 0.4 momentum theory is not valid (the turbulent-wake state): there Buhl's empirical continuation
  C_T = 8/9 + (4 - 40/9) a + (50/9 - 4) a^2 (Buhl, NREL/TP-500-36834, 2005, tip-loss factor F = 1), which meets
  momentum theory with value and slope at a = 0.4, is used and a warning is issued.

All inputs and outputs SI (angles in rad).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from .blade import Blade
from .constants import PAPER, TurbineConstants
from .model.aero import angle_of_attack, strip_loads

__all__ = ["RigidRotor", "RigidRotorPoint", "rigid_rotor", "thrust_coefficient", "INDUCTION_WARN"]

INDUCTION_WARN = 0.4  # axial induction beyond which momentum theory is not valid (turbulent wake state)


@dataclass(frozen=True)
class RigidRotorPoint:
    """Performance of the rigid rotor at one operating point, SI.

    power: shaft power of all blades, W; thrust: axial force of all blades, N; nu: induced velocity, m/s;
    induction: nu / V0; alpha_min, alpha_max: range of the effective angle of attack over the span, rad.
    """

    V0: float
    theta_GS: float
    power: float
    thrust: float
    nu: float
    induction: float
    alpha_min: float
    alpha_max: float


def thrust_coefficient(a: float) -> float:
    """Rotor thrust coefficient for axial induction a: momentum theory to 0.4, Buhl's continuation beyond."""
    if a <= INDUCTION_WARN:
        return 4.0 * a * (1.0 - a)
    return 8.0 / 9.0 + (4.0 - 40.0 / 9.0) * a + (50.0 / 9.0 - 4.0) * a * a


class RigidRotor:
    """The rigid rotor of one blade design: span quadrature and section data computed once (see module docstring).

    ``point(V0, theta_GS)`` evaluates an operating point; n_span is the number of composite Gauss points over the
    station intervals (40 give the Mod-0 power to 1e-6 of a 400-point rule).
    """

    def __init__(self, blade: Blade, turbine: TurbineConstants = PAPER, precone: float | None = None,
                 n_span: int = 40):
        self.blade, self.turbine = blade, turbine
        self.precone = blade.precone if precone is None else float(precone)
        self.cb = math.cos(self.precone)
        x, self.w = blade.quadrature(n_span)
        p = blade.at(x)
        self.r = blade.hub_offset + x * self.cb
        self.UT = -turbine.Omega * self.r
        self.b = 0.5 * p["chord"]
        self.twist = p["twist"]
        self.area = math.pi * (blade.hub_offset + blade.length * self.cb) ** 2

    def section_loads(self, V0, nu, theta_GS):
        """p_y, p_z (N/m) and the angle of attack (rad) at the span points, for axial wind V0 and induced velocity
        nu (m/s) at collective pitch theta_GS (rad)."""
        t = self.turbine
        UP = np.full_like(self.UT, (V0 - nu) * self.cb)
        th = theta_GS + self.twist
        py, pz, _ = strip_loads(self.UT, UP, self.UT, UP, 0.0, np.sin(th), np.cos(th), self.b, 0.0, t.rho,
                                t.lift_slope, t.Cd0)
        return py, pz, angle_of_attack(self.UT, UP, th)

    def induction(self, V0, theta_GS):
        """Axial induction a = nu / V0 of uniform momentum theory at each pitch in theta_GS (array), in closed form.

        With sin(alpha_e) for alpha_e (``blade_sim.aero``) p_z is linear in U_P = (V0 - nu) cos(beta_p), so the
        rotor thrust is affine in a: T(a) = T0 + T1 a (two evaluations of the loads give T0, T1 exactly), and
        T(a) = C_T(a) (1/2) rho A V0^2 is a quadratic on each piece of C_T (momentum theory to 0.4, Buhl beyond):
        the smallest root in [0, 1]. Returns (a, flag) with flag 0 normal, 1 no thrust into the wind (a = 0),
        2 clamped at 1 (more thrust than momentum theory with Buhl's continuation carries)."""
        t = self.turbine
        th = np.asarray(theta_GS, dtype=float)[..., None] + self.twist
        sth, cth = np.sin(th), np.cos(th)
        B, cb, w = t.n_blades, self.cb, self.w
        thrust = lambda UP: B * cb * (strip_loads(self.UT, UP, self.UT, UP, 0.0, sth, cth, self.b, 0.0, t.rho,  # noqa: E731
                                                  t.lift_slope, t.Cd0)[1] @ w)
        T0 = thrust(V0 * cb)
        T1 = thrust(0.0) - T0
        k = 0.5 * t.rho * self.area * V0**2
        res = lambda a: T0 + T1 * a - k * np.where(a <= INDUCTION_WARN, 4.0 * a * (1.0 - a),  # noqa: E731
                                                    8.0 / 9.0 + (4.0 - 40.0 / 9.0) * a + (50.0 / 9.0 - 4.0) * a * a)
        best = np.full(np.shape(T0), np.inf)
        # pieces: (c2, c1, c0) of k C_T(a) - T(a) = 0 and their a-ranges
        for c2, c1, c0, lo, hi in ((-4.0 * k, 4.0 * k - T1, -T0, 0.0, INDUCTION_WARN),
                                   ((50.0 / 9.0 - 4.0) * k, (4.0 - 40.0 / 9.0) * k - T1, 8.0 / 9.0 * k - T0,
                                    INDUCTION_WARN, 1.0)):
            disc = np.maximum(c1 * c1 - 4.0 * c2 * c0, 0.0)
            sq = np.sqrt(disc)
            for sgn in (-1.0, 1.0):
                with np.errstate(divide="ignore", invalid="ignore"):
                    # numerically stable roots of c2 a^2 + c1 a + c0
                    qq = -0.5 * (c1 + sgn * np.where(c1 >= 0, 1.0, -1.0) * sq)
                    r = np.where(sgn > 0, np.where(qq != 0, c0 / qq, np.inf), qq / c2)
                ok = np.isfinite(r) & (r >= lo - 1e-12) & (r <= hi + 1e-12)
                best = np.where(ok & (r < best), np.clip(r, 0.0, 1.0), best)
        flag = np.zeros(np.shape(T0), dtype=int)
        none = res(np.zeros_like(best)) <= 0
        clamp = ~none & (res(np.ones_like(best)) > 0)
        best = np.where(none, 0.0, np.where(clamp | ~np.isfinite(best), 1.0, best))
        flag = np.where(none, 1, np.where(clamp, 2, 0))
        return best, flag

    def power_curve(self, V0: float, theta_GS, induced: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Shaft power (W, all blades) and induced velocity (m/s) at V0 for every pitch in the array theta_GS, at
        once (no warnings; ``point`` warns)."""
        t = self.turbine
        th_GS = np.asarray(theta_GS, dtype=float)
        if induced and V0 > 0:
            a, _ = self.induction(V0, th_GS)
        else:
            a = np.zeros(th_GS.shape)
        nu = a * V0
        th = th_GS[..., None] + self.twist
        UP = ((V0 - nu) * self.cb)[..., None] * np.ones_like(self.UT)
        py, _, _ = strip_loads(self.UT, UP, self.UT, UP, 0.0, np.sin(th), np.cos(th), self.b, 0.0, t.rho,
                               t.lift_slope, t.Cd0)
        return t.n_blades * t.Omega * ((py * self.r) @ self.w), nu

    def point(self, V0: float, theta_GS: float = 0.0, induced: bool = True) -> "RigidRotorPoint":
        """Power, thrust and induced velocity at wind speed V0 (m/s) and collective pitch theta_GS (rad)."""
        t = self.turbine
        B, rho, cb, w = t.n_blades, t.rho, self.cb, self.w

        def residual(a_ind):
            _, pz, _ = self.section_loads(V0, a_ind * V0, theta_GS)
            return B * cb * (pz @ w) - thrust_coefficient(a_ind) * 0.5 * rho * self.area * V0**2

        nu = 0.0
        loads = None  # the loads at the final nu, when already computed
        if induced and V0 > 0:
            a_ind, flag = (float(v) for v in self.induction(V0, theta_GS))
            if flag == 2:
                warnings.warn(f"V0 = {V0:.4g} m/s: the rotor thrust exceeds what momentum theory with Buhl's "
                              "correction can carry (axial induction clamped at 1)", RuntimeWarning, stacklevel=2)
            if flag == 0:  # check the closed form on the loads at the root (needed below anyway)
                loads = self.section_loads(V0, a_ind * V0, theta_GS)
                k = 0.5 * rho * self.area * V0**2
                if abs(B * cb * (loads[1] @ w) - thrust_coefficient(a_ind) * k) > 1e-9 * max(k, 1.0):
                    a_ind = scipy.optimize.brentq(residual, 0.0, 1.0, xtol=1e-13)  # not affine: solve numerically
                    loads = None
            if a_ind > INDUCTION_WARN:
                warnings.warn(f"V0 = {V0:.4g} m/s: axial induction {a_ind:.3f} exceeds {INDUCTION_WARN}, beyond "
                              "momentum theory's validity (Buhl's empirical thrust used)", RuntimeWarning,
                              stacklevel=2)
            nu = a_ind * V0
        py, pz, alpha = loads if loads is not None else self.section_loads(V0, nu, theta_GS)
        return RigidRotorPoint(V0=float(V0), theta_GS=float(theta_GS), power=float(B * t.Omega * ((py * self.r) @ w)),
                               thrust=float(B * cb * (pz @ w)), nu=float(nu),
                               induction=float(nu / V0) if V0 > 0 else 0.0, alpha_min=float(alpha.min()),
                               alpha_max=float(alpha.max()))


def rigid_rotor(blade: Blade, V0: float, theta_GS: float = 0.0, *, turbine: TurbineConstants = PAPER,
                precone: float | None = None, induced: bool = True, n_span: int = 40) -> RigidRotorPoint:
    """Power and thrust of the rigid rotor in axial wind V0 (m/s) at collective pitch theta_GS (rad).

    ``induced=False`` sets nu = 0 (the comparison trim without induced velocity).
    """
    return RigidRotor(blade, turbine, precone, n_span).point(V0, theta_GS, induced)
