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
    if not (math.isfinite(target) and target > 0):
        raise InputError("trim", "power", f"must be a finite shaft power > 0 W, got {power!r}")
    R = rotor or RigidRotor(blade, turbine, precone)
    lo, hi = THETA_RANGE
    where = f"V0 = {V0:.4g} m/s"
    curve = lambda th: R.power_curve(V0, np.asarray(th, dtype=float), induced)[0]  # noqa: E731
    # 1. the power curve on a 1-deg grid of the pitch range, at once (``RigidRotor.power_curve``)
    grid = np.linspace(lo, hi, int(round(math.degrees(hi - lo))) + 1)
    Pg = curve(grid)
    if Pg[0] > target:
        raise InputError("trim", where, f"power at theta_GS = {math.degrees(lo):.0f} deg already exceeds "
                         f"{target / 1e3:.1f} kW: outside the feather branch searched")
    i = int(np.argmax(Pg))
    # 2. in one evaluation: 21 points over the two grid cells around the maximum and 21 over the grid cell where
    # the power crosses the target below it (the feather branch), when that cell is not the maximum's own
    zmax = np.linspace(grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)], 21)
    cross = np.nonzero((Pg[:i] < target) & (Pg[1:i + 1] >= target))[0]
    zroot = np.linspace(grid[cross[-1]], grid[cross[-1] + 1], 21) if cross.size else np.empty(0)
    Pz = curve(np.concatenate([zmax, zroot]))
    Pmax_z, Proot_z = Pz[:21], Pz[21:]
    th_max = _vertex(zmax, Pmax_z)
    if cross.size:
        th = _inverse_interpolation(zroot, Proot_z - target, where)
        P_th, P_vertex = curve(np.array([th, th_max]))
    else:  # no grid point reaches the target: untrimmable, or the crossing is in the maximum's cell
        P_vertex = float(curve(np.array([th_max]))[0])
        th, P_th = math.nan, math.nan
    P_max = max(float(P_vertex), float(np.max(Pmax_z)))
    if P_max < target:
        return TrimPoint(V0, V0 / turbine.tip_speed, target, math.nan, math.nan, "untrimmable", P_max, th_max,
                         math.nan, induced)
    if not cross.size:  # the crossing lies below the refined maximum, within a grid cell of it
        a_ = float(grid[max(i - 1, 0)]) if th_max > grid[i] or i == 0 else float(grid[max(i - 2, 0)])
        z = np.linspace(a_, th_max, 41)
        th = _inverse_interpolation(z, curve(z) - target, where)
        P_th = float(curve(np.array([th]))[0])
    for _ in range(3):  # secant polish where the interpolation was not enough (rarely)
        if abs(P_th - target) <= rtol * target:
            break
        dth = 1e-7
        slope = (float(curve(np.array([th + dth]))[0]) - P_th) / dth
        th -= (P_th - target) / slope
        P_th = float(curve(np.array([th]))[0])
    resid = abs(P_th - target) / target
    if not (resid <= rtol):
        raise InputError("trim", where, f"did not converge: power residual {resid:.2e} of the target")
    return TrimPoint(V0, V0 / turbine.tip_speed, target, float(th), float(P_th), "trimmed", P_max, th_max, resid,
                     induced)


def _vertex(z: np.ndarray, P: np.ndarray) -> float:
    """The pitch of the largest power from samples on a uniform grid: the stationary point of the quartic through
    the best five samples (error of order h^4), or the best sample at the ends of the range."""
    k = int(np.argmax(P))
    if k < 2 or k > len(z) - 3:
        if 0 < k < len(z) - 1:  # near an end: the parabola through three
            y0, y1, y2 = P[k - 1], P[k], P[k + 1]
            den = y0 - 2.0 * y1 + y2
            if den < 0:
                return float(z[k] + 0.5 * (z[1] - z[0]) * (y0 - y2) / den)
        return float(z[k])
    h = z[1] - z[0]
    c = np.polyfit((z[k - 2:k + 3] - z[k]) / h, P[k - 2:k + 3], 4)
    roots = np.roots(np.polyder(c))
    best = [r.real for r in roots if abs(r.imag) < 1e-9 and -1.0 <= r.real <= 1.0]
    if not best:
        return float(z[k])
    r = max(best, key=lambda x: np.polyval(c, x))
    return float(z[k] + r * h)


def _inverse_interpolation(z: np.ndarray, f: np.ndarray, where: str) -> float:
    """The first sign change of f from below on the grid z: the cubic through four samples around it inverted
    (z as a cubic in f, error of order h^4), or the secant with fewer samples."""
    up = np.nonzero(f >= 0)[0]
    if up.size == 0 or up[0] == 0:
        raise InputError("trim", where, "did not converge: no sign change of the power residual in "
                         f"[{math.degrees(z[0]):.6f}, {math.degrees(z[-1]):.6f}] deg")
    m = int(up[0])
    lo, hi = max(m - 2, 0), min(m + 2, len(z))
    fs, zs = f[lo:hi], z[lo:hi]
    if len(fs) >= 4 and np.all(np.diff(fs) > 0):
        c = np.polyfit(fs / abs(f[m] - f[m - 1]), zs, len(fs) - 1)
        th = float(np.polyval(c, 0.0))
        if z[m - 1] <= th <= z[m]:
            return th
    return float(z[m - 1] + (z[m] - z[m - 1]) * (-f[m - 1]) / (f[m] - f[m - 1]))


def trim_curve(blade: Blade, V0_bar, power: float | None = None, *, turbine: TurbineConstants = PAPER,
               precone: float | None = None, induced: bool = True) -> TrimCurve:
    """Trim at each V0/(Omega R) in V0_bar (see ``trim``)."""
    R = RigidRotor(blade, turbine, precone)
    pts = tuple(trim(blade, float(v) * turbine.tip_speed, power, turbine=turbine, induced=induced, rotor=R)
                for v in np.atleast_1d(V0_bar))
    return TrimCurve(V0_bar=np.array([p.V0_bar for p in pts]), theta_GS=np.array([p.theta_GS for p in pts]),
                     power=np.array([p.power for p in pts]), max_power=np.array([p.max_power for p in pts]),
                     status=tuple(p.status for p in pts), induced=induced, points=pts)
