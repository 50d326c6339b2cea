"""Quasi-steady strip-theory loads on a blade section (the paper's Eqs. 15-21), one definition for every user.

Inputs per section (SI): U_T, U_P the air velocity relative to the section along e'_y and e'_z (U_T < 0: the air
meets the blade from its direction of motion, Eq. 19's cos(phi_i) = -U_T / U), the same at zero deflection
(U_T0, U_P0, the rigid blade), the elastic twist phi, the total pitch theta_G = theta_GS + theta_G0(x) as
sin/cos, the semichord b and the aerodynamic-centre offset x_A (ahead of the elastic axis). ``strip`` is the one
definition (compiled into the equations of motion); ``strip_loads`` is its convenience form on arrays.

With alpha_e = theta_G + phi + phi_i small, sin(alpha_e) replaces alpha_e (the paper's statement after Eq. 19), so
the lift L = rho a b U^2 sin(alpha_e) and its components need no square root:
    S = U sin(alpha_e) = -U_T sin(theta) + U_P cos(theta),  C = U cos(alpha_e) = -U_T cos(theta) - U_P sin(theta)
    lift along e'_y: rho a b U_P S,  along e'_z: -rho a b U_T S,
    moment about e'_x: x_A L cos(alpha_e) = rho a b x_A S C.
The drag D = rho b U^2 Cd0 acts along the relative velocity; following the paper it is kept only in the lag force,
with the resultant speed U = f2 |U_T| (f2 from the rigid rotor): D_y = rho b Cd0 f2 |U_T| U_T = -rho b Cd0 f2 U_T^2.

Ordering (the paper's scheme): the elastic twist phi enters linearly only, "all nonlinear terms involving phi are
dropped": S = S(U_T, U_P) + phi C0 and C = C(U_T, U_P) - phi S0 with the rigid-blade C0, S0. With U_T, U_P linear in
the elastic state, the loads are then exact quadratic polynomials in it.

Beyond the paper (``ModelOptions.pitch_rate_terms``, default off): ``pitch_rate_loads``, the quasi-steady
pitch-rate and noncirculatory (apparent-mass) loads of Theodorsen's theory (NACA Rep. 496, 1935) with C(k) = 1
(Greenberg's quasi-steady form, NACA TN 1326, 1947), linear in the elastic twist rate and acceleration with the
rigid blade's velocities as coefficients, as the paper orders phi. Their derivation, the chord geometry (Theodorsen's
a = x_A/b - 1/2) and what is dropped: docs/aerodynamics.md.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel, plain

__all__ = ["strip", "strip_rigid", "strip_with", "strip_loads", "pitch_rate_loads", "angle_of_attack", "ALPHA_LINEAR"]

# NACA 230xx sections (Mod-0) stall near 14-16 deg at full-scale Reynolds numbers (Abbott & von Doenhoff,
# "Theory of Wing Sections", 1959, app. IV); lift is close to linear below about 10 deg.
# The model has no stall: callers warn beyond 10 deg.
ALPHA_LINEAR = math.radians(10.0)


@kernel
def strip(UT0, UP0, dUT, dUP, ph, s_th, c_th, kL, kD, xA, nl):
    """The section loads of the module docstring, written about the rigid blade (U = U0 + dU) so that ``nl``
    selects their quadratic part: every product P(U) = P0 + P1(dU) + nl P2(dU, dU). kL = rho a b, kD = rho b Cd0;
    the drag factor f2 = sqrt(1 + (U_P0/U_T0)^2) is the rigid blade's. Works on scalars and numpy arrays alike
    (and compiles with numba). Returns p_y, p_z (N/m), q_x (N m/m)."""
    return strip_with(strip_rigid(UT0, UP0, s_th, c_th), UT0, UP0, dUT, dUP, ph, s_th, c_th, kL, kD, xA, nl)


@kernel
def strip_rigid(UT0, UP0, s_th, c_th):
    """The rigid blade's factors of ``strip``: the drag factor f2 and S0, C0 (U sin, U cos of alpha_e at U0)."""
    f2 = (1.0 + (UP0 / UT0) ** 2) ** 0.5
    S0 = -UT0 * s_th + UP0 * c_th
    C0 = -UT0 * c_th - UP0 * s_th
    return f2, S0, C0


@kernel
def strip_with(rigid, UT0, UP0, dUT, dUP, ph, s_th, c_th, kL, kD, xA, nl):
    """``strip`` with its rigid factors ``strip_rigid`` given (rigid = (f2, S0, C0))."""
    f2, S0, C0 = rigid
    dS = -dUT * s_th + dUP * c_th
    dC = -dUT * c_th - dUP * s_th
    py = kL * (UP0 * S0 + UP0 * dS + dUP * S0 + nl * dUP * dS + ph * UP0 * C0) \
        - kD * f2 * (UT0 * UT0 + 2.0 * UT0 * dUT + nl * dUT * dUT)
    pz = -kL * (UT0 * S0 + UT0 * dS + dUT * S0 + nl * dUT * dS + ph * UT0 * C0)
    qx = kL * xA * (S0 * C0 + S0 * dC + dS * C0 + nl * dS * dC + ph * (C0 * C0 - S0 * S0))
    return py, pz, qx


@kernel
def pitch_rate_loads(UT0, UP0, phd, wdd, vdd, phdd, s_th, c_th, kL, rho, b, xA):
    """The quasi-steady pitch-rate and apparent-mass loads of the module docstring (beyond the paper), linear in
    the pitch rate phd (rad/s), the section's accelerations wdd (along e_z), vdd (along e_y, m/s^2) and the twist
    acceleration phdd (rad/s^2), with the rigid blade's U_T0, U_P0 (m/s); s_th, c_th: sin, cos of the total pitch;
    kL = rho a b; rho the air density; b the semichord; xA the AC offset ahead of the elastic axis. Scalars or
    numpy arrays. Returns p_y, p_z (N/m), q_x (N m/m) to add to ``strip``'s."""
    C0 = -UT0 * c_th - UP0 * s_th  # chordwise speed of the rigid blade
    d3 = b - xA  # the three-quarter chord behind the elastic axis
    ab = xA - 0.5 * b  # Theodorsen's a b: the elastic axis behind mid-chord
    mA = math.pi * rho * b * b  # apparent mass per length
    hdd = vdd * s_th - wdd * c_th  # the section's acceleration along -n (Theodorsen's h_dd)
    circ = kL * d3 * phd  # circulatory lift of the three-quarter-chord normal velocity, per unit speed
    Nn = mA * (hdd + C0 * phd - ab * phdd)  # noncirculatory normal force along n
    py = circ * UP0 - s_th * Nn
    pz = -circ * UT0 + c_th * Nn
    qx = xA * C0 * circ + mA * (ab * hdd - C0 * d3 * phd - (0.125 * b * b + ab * ab) * phdd)
    return py, pz, qx


def strip_loads(UT, UP, UT0, UP0, phi, s_th, c_th, b, x_A, rho, a, cd0):
    """Aerodynamic loads per length (N/m, N m/m): p_y (along e_y), p_z (along e_z), q_x (about e_x) at the air
    velocities U_T, U_P of a section whose rigid-blade velocities are U_T0, U_P0 (see the module docstring).
    All arguments broadcast."""
    return plain(strip)(UT0, UP0, UT - UT0, UP - UP0, phi, s_th, c_th, rho * a * b, rho * b * cd0, x_A, 1.0)


def angle_of_attack(UT, UP, theta, phi=0.0):
    """alpha_e = theta_G + phi + phi_i with phi_i = atan2(U_P, -U_T) (Eq. 19), rad."""
    return theta + phi + np.arctan2(UP, -UT)
