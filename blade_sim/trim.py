"""Trim to constant shaft power: the collective pitch theta_GS that gives the design power (133 kW for the two
Mod-0 blades) at each wind speed, from rigid-blade quasi-steady aerodynamics, as the paper does (its Fig. 4).

Power against pitch rises with theta_GS (theta_GS > 0 raises the angle of attack) up to a maximum set by the
momentum balance (the Betz limit with uniform inflow) and falls beyond it. The trim follows the feather branch,
the root below that maximum: the one through theta_GS = 0 at V0/(Omega R) = 0.10, where theta_GS < 0 above and > 0
below (the paper's text around Fig. 7). Where the maximum power is below the target (with momentum inflow, below
about V0/(Omega R) = 0.086 for this rotor, where 16/27 of the wind's power through the disc is 133 kW) the point
is "untrimmable" and reports the maximum power and its pitch. ``induced=False`` trims without induced velocity,
a separately labelled comparison with the paper's curve, which continues below 0.086.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .blade import Blade
from .constants import PAPER, TurbineConstants
from .errors import InputError
from .rigid import RigidRotor

__all__ = ["TrimPoint", "TrimCurve", "trim", "trim_curve", "THETA_RANGE"]

THETA_RANGE = (math.radians(-45.0), math.radians(30.0))  # pitch searched, rad


@dataclass(frozen=True)
class TrimPoint:
    """One trim point, SI (rad, W, m/s). status: "trimmed" or "untrimmable"; theta_GS is nan when untrimmable.
    max_power and theta_at_max: the largest power over THETA_RANGE and its pitch. induced: inflow model used."""

    V0: float
    V0_bar: float
    target_power: float
    theta_GS: float
    power: float
    status: str
    max_power: float
    theta_at_max: float
    residual: float
    induced: bool


@dataclass(frozen=True)
class TrimCurve:
    """Trim points along V0/(Omega R) as arrays (nan where untrimmable)."""

    V0_bar: np.ndarray
    theta_GS: np.ndarray
    power: np.ndarray
    max_power: np.ndarray
    status: tuple[str, ...]
    induced: bool
    points: tuple[TrimPoint, ...]


def trim(blade: Blade, V0: float, power: float | None = None, *, turbine: TurbineConstants = PAPER,
         precone: float | None = None, induced: bool = True, rotor: RigidRotor | None = None,
         rtol: float = 1e-9) -> TrimPoint:
    """Collective pitch for ``power`` (W, all blades; default the turbine's design shaft power) at V0 (m/s)."""
    target = turbine.design_shaft_power if power is None else float(power)
    if not (math.isfinite(V0) and V0 > 0):
        raise InputError("trim", "V0", f"must be a finite wind speed > 0 m/s, got {V0!r}")
    R = rotor or RigidRotor(blade, turbine, precone)
    lo, hi = THETA_RANGE
    # The power curve on a 1-deg grid of the pitch range, evaluated at once (``RigidRotor.power_curve``); then the
    # maximum on three zooms of 11 points (to 0.008 deg) refined by the parabola through the best three points, and
    # the feather-branch root by four zooms of 11 points (a bracket of 1e-4 deg) and linear interpolation in it.
    curve = lambda th: R.power_curve(V0, th, induced)[0]  # noqa: E731
    grid = np.linspace(lo, hi, int(round(math.degrees(hi - lo))) + 1)
    Pg = curve(grid)
    i = int(np.argmax(Pg))
    a_, b_ = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    for _ in range(3):
        fine = np.linspace(a_, b_, 11)
        Pf = curve(fine)
        k = int(np.argmax(Pf))
        a_, b_ = fine[max(k - 1, 0)], fine[min(k + 1, len(fine) - 1)]
    th_max = float(fine[k])
    if 0 < k < len(fine) - 1:
        y0, y1, y2 = Pf[k - 1], Pf[k], Pf[k + 1]
        den = y0 - 2.0 * y1 + y2
        if den < 0:
            th_max += 0.5 * (fine[1] - fine[0]) * (y0 - y2) / den
    P_max = max(float(curve(np.array([th_max]))[0]), float(Pf[k]))
    if P_max < target:
        return TrimPoint(V0, V0 / turbine.tip_speed, target, math.nan, math.nan, "untrimmable", P_max, th_max,
                         math.nan, induced)
    if Pg[0] > target:
        raise InputError("trim", f"V0 = {V0:.4g} m/s", f"power at theta_GS = {math.degrees(lo):.0f} deg already "
                         f"exceeds {target / 1e3:.1f} kW: outside the feather branch searched")
    below = np.nonzero((grid < th_max) & (Pg < target))[0]  # the last grid point below the target before the max
    j = int(below[-1])
    a_, b_ = float(grid[j]), min(float(grid[j + 1]) if j + 1 < len(grid) else th_max, th_max)
    for _ in range(4):
        z = np.linspace(a_, b_, 11)
        Pz = curve(z) - target
        up = np.nonzero(Pz >= 0)[0]
        if up.size == 0 or up[0] == 0:
            raise InputError("trim", f"V0 = {V0:.4g} m/s", "did not converge: no sign change of the power "
                             f"residual in [{math.degrees(a_):.6f}, {math.degrees(b_):.6f}] deg")
        m_ = int(up[0])
        a_, b_, fa, fb = float(z[m_ - 1]), float(z[m_]), float(Pz[m_ - 1]), float(Pz[m_])
    th = a_ + (b_ - a_) * (-fa) / (fb - fa)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the induction warnings are the operating point's business
        pt = R.point(V0, th, induced)
    resid = abs(pt.power - target) / target
    if resid > rtol:
        raise InputError("trim", f"V0 = {V0:.4g} m/s", f"did not converge: power residual {resid:.2e} of the target")
    return TrimPoint(V0, V0 / turbine.tip_speed, target, th, pt.power, "trimmed", P_max, th_max, resid, induced)


def trim_curve(blade: Blade, V0_bar, power: float | None = None, *, turbine: TurbineConstants = PAPER,
               precone: float | None = None, induced: bool = True) -> TrimCurve:
    """Trim at each V0/(Omega R) in V0_bar (see ``trim``)."""
    R = RigidRotor(blade, turbine, precone)
    pts = tuple(trim(blade, float(v) * turbine.tip_speed, power, turbine=turbine, induced=induced, rotor=R)
                for v in np.atleast_1d(V0_bar))
    return TrimCurve(V0_bar=np.array([p.V0_bar for p in pts]), theta_GS=np.array([p.theta_GS for p in pts]),
                     power=np.array([p.power for p in pts]), max_power=np.array([p.max_power for p in pts]),
                     status=tuple(p.status for p in pts), induced=induced, points=pts)
