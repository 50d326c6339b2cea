"""Galerkin form of the coupled flap-lag-torsion equations: q' = Z(psi) + L(psi) q + N(q, psi) (the paper's Eq. 23).

Degrees of freedom (Eq. 22): w = l eta_i(x) g_i, v = -l gamma_i(x) h_i, phi = phi_i(x) f_i with the uncoupled rotating
modes of ``blade_sim.modes`` (tip value 1): g is the tip flap deflection / l (downwind positive), h the tip lag
deflection / l (positive against the rotation), f the tip elastic twist (rad, nose up, i.e. raising the angle of
attack). The state is q = [g (N), h (N), f (N), g', h', f'] with ' = d/dpsi, psi = Omega t.

Each generalized equation is the virtual work of the blade's loads on one mode, divided by M_b Omega^2 l^2, so
M_bar x'' = F(x, x', psi) with M_bar = diag(int m eta^2 dx / M_b, int m gamma^2 dx / M_b, int m k_m^2 phi^2 dx /
(M_b l^2)). The terms, with the loads of the paper's Eqs. 1-21 (blade frame e_x, e_y, e_z; see ``blade_sim.wind``):

Linear, precomputed on the modal grid (exact integrals):
  S1  elastic + centrifugal stiffness of the zero-twist modes: M_bar omega_bar^2 (modal frequencies / Omega);
  S2  built-in twist and pitch in the bending stiffness (Eqs. 2-3): EI_yy = EI3 + (EI2 - EI3) sin^2 theta,
      EI_zz = EI2 - (EI2 - EI3) sin^2 theta, EI_yz = (EI2 - EI3) sin theta cos theta, theta = theta_GS + theta_G0(x)
      (EI2 = EI_lag, EI3 = EI_flap), the difference to the modes' operator as a coupled stiffness;
  S3  propeller moment: q_x = -m (k_m2^2 - k_m1^2) Omega^2 cos^2 beta_p (phi cos 2 theta + sin 2 theta / 2), the
      difference of its stiffness to the modes' (theta = 0) and its forcing;
  I1  Coriolis of the preconed blade: p_y = +2 m Omega sin(bp) w_dot, p_z = -2 m Omega sin(bp) v_dot (skew);
  I2  centrifugal precone relief: p_z = -m Omega^2 (e1 + x cos bp) sin bp (forcing);
  G1  gravity m g X: p_y = -m g sin psi, p_z = -m g cos psi sin bp, and its axial part in the tension,
      T_g = g cos psi cos bp int_x^l m ds, a periodic stiffness int T_g (w' dw' + v' dv');
  H1  hub (tower-top) acceleration a_fa (along Z), a_ss (along Y): p = -m a_hub and its axial part in the tension
      (same forms as gravity); the hub velocity enters the air velocity;
  D1  viscous structural damping 2 zeta_i omega_i per mode (zero by default, as in the paper).
Nonlinear (quadratic in bending), precomputed tensors:
  C1  Coriolis of the foreshortening u_dot = -int_0^x (v'v_dot' + w'w_dot') ds in the lag load, p_y = -2 m Omega
      cos(bp) u_dot, and C2 the Coriolis axial force 2 m Omega cos(bp) v_dot in the tension, T_c = 2 Omega cos bp
      int_x^l m v_dot ds, acting on int T_c (w' dw' + v' dv'). C1 and C2 together do no work (tested).
Aerodynamic (Eqs. 15-21), by spanwise Gauss quadrature of ``blade_sim.aero.strip`` at every evaluation:
  A1  U_T = V_y - Omega r - v_dot + Omega sin(bp) w - v' V_x, U_P = V_z - w_dot - Omega sin(bp) v - w' V_x, with
      r = e1 + x cos bp, V the wind (shear, shadow, inclination, gusts) plus the induced velocity -nu along the shaft
      minus the hub velocity, in the blade frame. These are the velocity components along the deformed e'_y, e'_z to
      first order in the slopes; the products of slopes with elastic velocities (v' Omega v, u_dot, ...) are third
      order in the loads and dropped.
  A2  lift, drag in the lag force with the rigid rotor's f2, and the x_A moment, quadratic in the elastic state, phi
      linear only (``blade_sim.aero``).
Dropped (order eps^3 or the paper's assumptions): nonlinear structural (Mil'-type) terms, products of phi with any
DOF, the cubic tension terms (u in the centrifugal tension, w sin bp), rotary inertia in bending (k_m^2/l^2 ~ eps^2
times bending), drag in the flap force, aerodynamic axial forces, unsteady and apparent-mass aerodynamics.

Every term is at most quadratic in q, so F is an exact quadratic polynomial: Z = F(0), L q = (F(q) - F(-q))/2 and
the Jacobian of N follows from F by exact central differences (``jacobian``).
"""

from __future__ import annotations

import math
import types
from collections import namedtuple
from dataclasses import dataclass, field, replace

import numpy as np

from .aero import strip as _strip
from .blade import Blade
from .constants import PAPER, TurbineConstants
from .errors import InputError
from .modes import RotatingModes, solve_modes
from .wind import Gust

__all__ = ["ModelOptions", "Inputs", "BladeModel", "build_model", "KERNEL_BACKEND"]


@dataclass(frozen=True)
class ModelOptions:
    """Model choices. Angles in rad, lengths in m.

    n_modes: modes per DOF. precone: beta_p (None: the blade's). x_A: aerodynamic-centre offset ahead of the
    elastic axis, m, replacing the blade file's when given (the paper's x_A/l times l). hub_height: H, m (None:
    l / (l/H) of the turbine constants). shear_form: "taylor" (the paper's) or "exact". shadow_amplitude A and
    shadow_half_width psi_w of the tower shadow. gusts: harmonic gusts. damping: viscous structural damping ratio
    per DOF (flap, lag, torsion). gravity, aero: switch those loads. n_aero: spanwise aerodynamic quadrature points.
    """

    n_modes: int = 1
    precone: float | None = None
    x_A: float | None = None
    hub_height: float | None = None
    shear_form: str = "taylor"
    shadow_amplitude: float = 0.0
    shadow_half_width: float = math.radians(15.0)
    gusts: tuple[Gust, ...] = ()
    damping: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity: bool = True
    aero: bool = True
    n_aero: int = 20


@dataclass(frozen=True)
class Inputs:
    """Inputs that may change during a run (SI, angles in rad).

    V0: wind speed at hub height, m/s; shear_exponent: alpha; inclination: gamma; theta_GS: collective pitch;
    nu: induced velocity along -Z, m/s (from momentum theory for the operating point, see ``BladeModel.induced``);
    hub_acc_fa, hub_acc_ss: hub acceleration along Z and Y, m/s^2; hub_vel_fa, hub_vel_ss: hub velocity, m/s.
    """

    V0: float = 0.0
    shear_exponent: float = 0.15
    inclination: float = 0.0
    theta_GS: float = 0.0
    nu: float = 0.0
    hub_acc_fa: float = 0.0
    hub_acc_ss: float = 0.0
    hub_vel_fa: float = 0.0
    hub_vel_ss: float = 0.0

    def vector(self, t_s: float = 0.0) -> np.ndarray:
        """The kernel's input vector (see _U_* indices)."""
        return np.array([self.V0, self.shear_exponent, self.inclination, self.theta_GS, self.nu, self.hub_acc_fa,
                         self.hub_acc_ss, self.hub_vel_fa, self.hub_vel_ss, t_s], dtype=float)


# indices of the kernel's input vector
_U_V0, _U_ALPHA, _U_GAMMA, _U_THETA, _U_NU, _U_AFA, _U_ASS, _U_VFA, _U_VSS, _U_T = range(10)

# Arrays of the kernel (all float64, precomputed by build_model). Scalars are packed in `sc`.
KernelData = namedtuple("KernelData", [
    "sc",        # scalars, see _S_* indices
    "Minv",      # (3N,) inverse modal masses
    "K0",        # (3N,3N) stiffness at theta_GS = 0 (S1 + S2 + S3 at zero pitch), normalized
    "Kc", "Ks",  # (3N,3N) parts of S2 + S3 multiplying cos 2theta_GS - 1 and sin 2theta_GS
    "Fc", "Fs",  # (3N,) S3 forcing multiplying cos 2theta_GS and sin 2theta_GS
    "F0",        # (3N,) constant forcing (I2)
    "G",         # (3N,3N) gyroscopic (I1) plus structural damping (D1), force = -G x'
    "Fay",       # (3N,) forcing of a unit field acceleration (force per mass / (Omega^2 l)) along e_y
    "Faz",       # (3N,) the same along e_z
    "KT",        # (3N,3N) tension stiffness for a unit axial acceleration field (T = a int_x^l m ds)
    "Ccor",      # (3N,3N,3N) quadratic Coriolis tensor: F_i += sum_jk Ccor[i,j,k] x_j x'_k
    "xa",        # (P,) aero points: x (m)
    "wa",        # (P,) quadrature weights (m)
    "ra",        # (P,) r = e1 + x cos bp
    "ba",        # (P,) semichord
    "tw",        # (P,) built-in twist
    "stw", "ctw",  # (P,) its sine and cosine
    "xA",        # (P,) aerodynamic offset
    "eta", "deta",   # (N,P) flap shapes and d/dx (1/m)
    "gam", "dgam",   # (N,P) lag shapes and d/dx
    "phs",           # (N,P) torsion shapes
    "gust",      # (n_g, 6): amplitude, frequency, phase, direction X, Y, Z
    # for the root loads (blade_sim.loads), at the aero points:
    "ma",        # (P,) mass per length
    "kma",       # (P,) k_m^2
    "kka",       # (P,) k_m2^2 - k_m1^2
    "Wm0",       # (P,) int_x^l m ds (kg)
    "Wm1",       # (P,) int_x^l m s ds (kg m)
    "root",      # (6,) EI_flap, EI_lag, GJ, built-in twist, x_II, centrifugal tension at the root
    "d2eta0", "d2gam0", "dphs0",  # (N,) root curvatures (1/m^2) and torsion slope (1/m) of the shapes
])
_S_N, _S_L, _S_OMEGA, _S_BETA, _S_RHO, _S_A, _S_CD0, _S_D, _S_H, _S_TAYLOR, _S_SHA, _S_SHW, _S_G, _S_AERO, _S_MB = \
    range(15)


def _inflow(psi, u, sc, gust):
    """Per-azimuth wind scalars: the air velocity at a point at distance r from the shaft is, in the blade frame,
    VmB * shear(r) * (dx, dy, dz) + (Ux, Uy, Uz): the mean wind V0 B(psi) along its inclined direction, plus the
    uniform gusts, the induced velocity -nu Z and minus the hub velocity (see ``blade_sim.wind``)."""
    cb = math.cos(sc[_S_BETA])
    sb = math.sin(sc[_S_BETA])
    cp = math.cos(psi)
    sp = math.sin(psi)
    pw = math.atan2(sp, cp)  # psi wrapped to (-pi, pi]
    B = 1.0
    if abs(pw) < sc[_S_SHW]:
        B = 1.0 - 0.5 * sc[_S_SHA] * (1.0 + math.cos(math.pi * pw / sc[_S_SHW]))
    GX = 0.0
    GY = -u[_U_VSS]
    GZ = -u[_U_NU] - u[_U_VFA]
    t = u[_U_T]
    for ig in range(gust.shape[0]):
        amp = gust[ig, 0] * math.cos(gust[ig, 1] * t + gust[ig, 2])
        GX += amp * gust[ig, 3]
        GY += amp * gust[ig, 4]
        GZ += amp * gust[ig, 5]
    sg = math.sin(u[_U_GAMMA])
    cg = math.cos(u[_U_GAMMA])
    # ground (X, Y, Z) -> blade (e_x, e_y, e_z), as blade_sim.wind.ground_to_blade
    dx = sg * sp * cb + cg * sb
    dy = sg * cp
    dz = cg * cb - sg * sp * sb
    Ux = GX * cp * cb + GY * sp * cb + GZ * sb
    Uy = -GX * sp + GY * cp
    Uz = -GX * cp * sb - GY * sp * sb + GZ * cb
    return u[_U_V0] * B, dx, dy, dz, Ux, Uy, Uz


def _shear(r, cp, alpha, H, taylor):
    """(h/H)^alpha at h = H - r cos(psi): the paper's 3-term Taylor form or the power law (Eq. 13)."""
    d = r * cp / H
    if taylor != 0.0:
        return 1.0 - alpha * d + 0.5 * alpha * (alpha - 1.0) * d * d
    return (1.0 - d) ** alpha


def _aero_loads(psi, q, u, nl, sc, ra, ba, tw, xA, eta, deta, gam, dgam, phs, gust):
    """Aerodynamic loads p_y, p_z (N/m), q_x (N m/m) at spanwise points (A1-A2 of the module docstring), as arrays.

    The points are given by r = e1 + x cos bp (ra), semichord (ba), twist (tw), x_A (xA) and the mode shapes there
    (eta, gam, phs and d/dx of eta, gam).
    """
    N = int(sc[_S_N])
    l = sc[_S_L]
    Om = sc[_S_OMEGA]
    sb = math.sin(sc[_S_BETA])
    x = q[:3 * N]
    xd = q[3 * N:]
    w = l * np.dot(x[:N], eta)
    dw = l * np.dot(x[:N], deta)
    wdot = Om * l * np.dot(xd[:N], eta)
    v = -l * np.dot(x[N:2 * N], gam)
    dv = -l * np.dot(x[N:2 * N], dgam)
    vdot = -Om * l * np.dot(xd[N:2 * N], gam)
    ph = np.dot(x[2 * N:], phs)
    VmB, dx, dy, dz, Ux, Uy, Uz = _inflow(psi, u, sc, gust)
    Vm = VmB * _shear(ra, math.cos(psi), u[_U_ALPHA], sc[_S_H], sc[_S_TAYLOR])
    Vx = Vm * dx + Ux
    UT0 = Vm * dy + Uy - Om * ra
    UP0 = Vm * dz + Uz
    dUT = -vdot + Om * sb * w - dv * Vx
    dUP = -wdot - Om * sb * v - dw * Vx
    thx = u[_U_THETA] + tw
    return _strip(UT0, UP0, dUT, dUP, ph, np.sin(thx), np.cos(thx), sc[_S_RHO] * sc[_S_A] * ba,
                  sc[_S_RHO] * sc[_S_CD0] * ba, xA, nl)


def _aero_forces(psi, q, u, nl, kd):
    """Generalized aerodynamic forces (3N,): Gauss quadrature of the strip loads against the modes (numpy)."""
    sc = kd.sc
    N = int(sc[_S_N])
    l = sc[_S_L]
    py, pz, qx = _aero_loads(psi, q, u, nl, sc, kd.ra, kd.ba, kd.tw, kd.xA, kd.eta, kd.deta, kd.gam, kd.dgam,
                             kd.phs, kd.gust)
    D = sc[_S_D]
    F = np.empty(3 * N)
    F[:N] = l * np.dot(kd.eta, kd.wa * pz) / D
    F[N:2 * N] = -l * np.dot(kd.gam, kd.wa * py) / D
    F[2 * N:] = np.dot(kd.phs, kd.wa * qx) / D
    return F


def _section_rigid(p, kd, VmB, dx, dy, dz, Ux, Uy, Uz, cp, alpha, H, taylor, Om, sth, cth):
    """Rigid-blade quantities at aero point p (A1): the axial air velocity V_x, U_T0, U_P0 and sin/cos of the total
    pitch theta_GS + theta0(x)."""
    r = kd.ra[p]
    Vm = VmB * _shear(r, cp, alpha, H, taylor)
    Vx = Vm * dx + Ux
    UT0 = Vm * dy + Uy - Om * r
    UP0 = Vm * dz + Uz
    s_th = sth * kd.ctw[p] + cth * kd.stw[p]  # sin(theta_GS + theta0), cos(...)
    c_th = cth * kd.ctw[p] - sth * kd.stw[p]
    return Vx, UT0, UP0, s_th, c_th


def _section_elastic(q, p, kd, N, l, Om, sb, Vx):
    """The elastic parts of the section velocities dU_T, dU_P and the elastic twist phi at aero point p (A1):
    linear and homogeneous in the state q."""
    w = 0.0
    dw = 0.0
    wdot = 0.0
    v = 0.0
    dv = 0.0
    vdot = 0.0
    ph = 0.0
    for j in range(N):
        w += q[j] * kd.eta[j, p]
        dw += q[j] * kd.deta[j, p]
        wdot += q[3 * N + j] * kd.eta[j, p]
        v += q[N + j] * kd.gam[j, p]
        dv += q[N + j] * kd.dgam[j, p]
        vdot += q[4 * N + j] * kd.gam[j, p]
        ph += q[2 * N + j] * kd.phs[j, p]
    w *= l
    dw *= l
    wdot *= Om * l
    v *= -l
    dv *= -l
    vdot *= -Om * l
    dUT = -vdot + Om * sb * w - dv * Vx
    dUP = -wdot - Om * sb * v - dw * Vx
    return dUT, dUP, ph


def _project(F, k, py, pz, qx, p, kd, N, l):
    """Add the virtual work of the section loads p_y, p_z, q_x at aero point p on the modes to column k of F
    (F[:, k]; the generalized forces, Gauss weight and normalization D included)."""
    wp = kd.wa[p] / kd.sc[_S_D]
    for j in range(N):
        F[j, k] += l * wp * pz * kd.eta[j, p]
        F[N + j, k] -= l * wp * py * kd.gam[j, p]
        F[2 * N + j, k] += wp * qx * kd.phs[j, p]


def _aero_setup(psi, u, kd):
    """Per-azimuth scalars of the aerodynamic quadrature."""
    sc = kd.sc
    VmB, dx, dy, dz, Ux, Uy, Uz = _inflow(psi, u, sc, kd.gust)
    th = u[_U_THETA]
    return (VmB, dx, dy, dz, Ux, Uy, Uz, math.cos(psi), u[_U_ALPHA], sc[_S_H], sc[_S_TAYLOR], math.sin(th),
            math.cos(th), sc[_S_RHO] * sc[_S_A], sc[_S_RHO] * sc[_S_CD0])


def _aero_forces_loop(psi, q, u, nl, kd):
    """The same as _aero_forces point by point (no temporaries), for the compiled kernel."""
    sc = kd.sc
    N = int(sc[_S_N])
    l = sc[_S_L]
    Om = sc[_S_OMEGA]
    sb = math.sin(sc[_S_BETA])
    VmB, dx, dy, dz, Ux, Uy, Uz, cp, alpha, H, taylor, sth, cth, rhoa, rhocd = _aero_setup(psi, u, kd)
    F = np.zeros((3 * N, 1))
    for p in range(kd.xa.shape[0]):
        Vx, UT0, UP0, s_th, c_th = _section_rigid(p, kd, VmB, dx, dy, dz, Ux, Uy, Uz, cp, alpha, H, taylor, Om,
                                                  sth, cth)
        dUT, dUP, ph = _section_elastic(q, p, kd, N, l, Om, sb, Vx)
        py, pz, qx = _strip(UT0, UP0, dUT, dUP, ph, s_th, c_th, rhoa * kd.ba[p], rhocd * kd.ba[p], kd.xA[p], nl)
        _project(F, 0, py, pz, qx, p, kd, N, l)
    return F[:, 0]


def _aero_jacobian_loop(psi, q, u, nl, kd, J):
    """The generalized aerodynamic forces (3N,) at q, and their Jacobian d/dq into J (3N, 6N), point by point.

    The section loads are quadratic in (dU_T, dU_P) and linear in phi (``blade_sim.aero.strip``), so their
    gradient is exact by central differences of ``strip`` with unit steps (forward ones for the affine linear
    loads, nl = 0); dU_T, dU_P, phi are linear in q, so
    their derivative along state k is ``_section_elastic`` of the unit state e_k. No derivative is written by hand.
    """
    sc = kd.sc
    N = int(sc[_S_N])
    n = 6 * N
    l = sc[_S_L]
    Om = sc[_S_OMEGA]
    sb = math.sin(sc[_S_BETA])
    VmB, dx, dy, dz, Ux, Uy, Uz, cp, alpha, H, taylor, sth, cth, rhoa, rhocd = _aero_setup(psi, u, kd)
    F = np.zeros((3 * N, 1))
    e = np.zeros(n)
    for p in range(kd.xa.shape[0]):
        Vx, UT0, UP0, s_th, c_th = _section_rigid(p, kd, VmB, dx, dy, dz, Ux, Uy, Uz, cp, alpha, H, taylor, Om,
                                                  sth, cth)
        dUT, dUP, ph = _section_elastic(q, p, kd, N, l, Om, sb, Vx)
        kL = rhoa * kd.ba[p]
        kD = rhocd * kd.ba[p]
        xA = kd.xA[p]
        py, pz, qx = _strip(UT0, UP0, dUT, dUP, ph, s_th, c_th, kL, kD, xA, nl)
        _project(F, 0, py, pz, qx, p, kd, N, l)
        a1, a2, a3 = _strip(UT0, UP0, dUT + 1.0, dUP, ph, s_th, c_th, kL, kD, xA, nl)
        if nl != 0.0:
            b1, b2, b3 = _strip(UT0, UP0, dUT - 1.0, dUP, ph, s_th, c_th, kL, kD, xA, nl)
            gT1, gT2, gT3 = 0.5 * (a1 - b1), 0.5 * (a2 - b2), 0.5 * (a3 - b3)
        else:  # the linear loads are affine: the forward difference is exact
            gT1, gT2, gT3 = a1 - py, a2 - pz, a3 - qx
        a1, a2, a3 = _strip(UT0, UP0, dUT, dUP + 1.0, ph, s_th, c_th, kL, kD, xA, nl)
        if nl != 0.0:
            b1, b2, b3 = _strip(UT0, UP0, dUT, dUP - 1.0, ph, s_th, c_th, kL, kD, xA, nl)
            gP1, gP2, gP3 = 0.5 * (a1 - b1), 0.5 * (a2 - b2), 0.5 * (a3 - b3)
        else:
            gP1, gP2, gP3 = a1 - py, a2 - pz, a3 - qx
        a1, a2, a3 = _strip(UT0, UP0, dUT, dUP, ph + 1.0, s_th, c_th, kL, kD, xA, nl)
        gF1, gF2, gF3 = a1 - py, a2 - pz, a3 - qx
        for k in range(n):
            e[k] = 1.0
            cT, cP, cF = _section_elastic(e, p, kd, N, l, Om, sb, Vx)
            e[k] = 0.0
            if cT != 0.0 or cP != 0.0 or cF != 0.0:
                _project(J, k, gT1 * cT + gP1 * cP + gF1 * cF, gT2 * cT + gP2 * cP + gF2 * cF,
                         gT3 * cT + gP3 * cP + gF3 * cF, p, kd, N, l)
    return F[:, 0]


def _structural_forces(x, xd, c2t, s2t, ax, ay, az, nl, kd):
    """Generalized structural, inertial, gravity and hub forces (3N,) from the precomputed matrices (numpy)."""
    K = kd.K0 + (c2t - 1.0) * kd.Kc + s2t * kd.Ks + ax * kd.KT
    F = -np.dot(K, x) - np.dot(kd.G, xd) + kd.F0 + c2t * kd.Fc + s2t * kd.Fs + ay * kd.Fay + az * kd.Faz
    if nl != 0.0:
        F = F + nl * np.dot(np.dot(kd.Ccor, xd), x)
    return F


def _structural_forces_loop(x, xd, c2t, s2t, ax, ay, az, nl, kd):
    """The same as _structural_forces with explicit loops, for the compiled kernel."""
    n3 = x.shape[0]
    F = np.empty(n3)
    cm = c2t - 1.0
    for i in range(n3):
        acc = kd.F0[i] + c2t * kd.Fc[i] + s2t * kd.Fs[i] + ay * kd.Fay[i] + az * kd.Faz[i]
        for j in range(n3):
            acc -= (kd.K0[i, j] + cm * kd.Kc[i, j] + s2t * kd.Ks[i, j] + ax * kd.KT[i, j]) * x[j] \
                + kd.G[i, j] * xd[j]
            if nl != 0.0:
                cj = 0.0
                for k in range(n3):
                    cj += kd.Ccor[i, j, k] * xd[k]
                acc += nl * cj * x[j]
        F[i] = acc
    return F


def _structural_jacobian(x, xd, c2t, s2t, ax, nl, kd, Ja):
    """d/d(x, x') of ``_structural_forces`` into Ja (3N, 6N): -K(theta_GS, a_x) + nl C x' and -G + nl C x, the
    matrices of the same expression (tested against central differences of the kernel)."""
    n3 = x.shape[0]
    cm = c2t - 1.0
    for i in range(n3):
        for j in range(n3):
            kx = -(kd.K0[i, j] + cm * kd.Kc[i, j] + s2t * kd.Ks[i, j] + ax * kd.KT[i, j])
            gx = -kd.G[i, j]
            if nl != 0.0:
                for k in range(n3):
                    kx += nl * kd.Ccor[i, j, k] * xd[k]  # d/dx_j of C_ijk x_j x'_k
                    gx += nl * kd.Ccor[i, k, j] * x[k]   # d/dx'_j of C_ikj x_k x'_j
            Ja[i, j] = kx
            Ja[i, n3 + j] = gx


def _fields(psi, u, kd):
    """cos 2theta_GS, sin 2theta_GS and the field accelerations (gravity g X and -a_hub) per unit mass in the blade
    frame, normalized by Omega^2 l: (c2t, s2t, a_x, a_y, a_z)."""
    sc = kd.sc
    l = sc[_S_L]
    Om = sc[_S_OMEGA]
    cb = math.cos(sc[_S_BETA])
    sb = math.sin(sc[_S_BETA])
    cp = math.cos(psi)
    sp = math.sin(psi)
    th = u[_U_THETA]
    g = sc[_S_G]  # g / (Omega^2 l), 0 without gravity
    afa = u[_U_AFA] / (Om * Om * l)
    ass = u[_U_ASS] / (Om * Om * l)
    ax = g * cp * cb - ass * sp * cb - afa * sb
    ay = -g * sp - ass * cp
    az = -g * cp * sb + ass * sp * sb - afa * cb
    return math.cos(2.0 * th), math.sin(2.0 * th), ax, ay, az


def _kernel(psi, q, u, nl, kd):
    """F(x, x', psi) -> q' for the state q; ``nl`` = 1.0 keeps the quadratic terms, 0.0 drops them (linear system).

    See the module docstring for every term.
    """
    sc = kd.sc
    n3 = 3 * int(sc[_S_N])
    c2t, s2t, ax, ay, az = _fields(psi, u, kd)
    F = _structural_forces(q[:n3], q[n3:], c2t, s2t, ax, ay, az, nl, kd)
    if sc[_S_AERO] != 0.0:
        F = F + _aero_forces(psi, q, u, nl, kd)
    out = np.empty(2 * n3)
    for i in range(n3):
        out[i] = q[n3 + i]
        out[n3 + i] = kd.Minv[i] * F[i]
    return out


def _kernel_jac(psi, q, u, nl, kd, J):
    """q' = F(q) as ``_kernel``, and its Jacobian d(q')/dq (6N x 6N) into J: L(psi) when nl = 0, L + dN/dq(q) when
    nl = 1 (Eqs. 26 and 32). Exact: the structural part from its matrices (``_structural_jacobian``), the
    aerodynamic part by ``_aero_jacobian``."""
    sc = kd.sc
    n3 = 3 * int(sc[_S_N])
    n = 2 * n3
    c2t, s2t, ax, ay, az = _fields(psi, u, kd)
    x = q[:n3].copy()
    xd = q[n3:].copy()
    F = _structural_forces(x, xd, c2t, s2t, ax, ay, az, nl, kd)
    Ja = np.zeros((n3, n))
    _structural_jacobian(x, xd, c2t, s2t, ax, nl, kd, Ja)
    if sc[_S_AERO] != 0.0:
        F = F + _aero_jacobian(psi, q, u, nl, kd, Ja)
    out = np.empty(n)
    for i in range(n3):
        out[i] = q[n3 + i]
        out[n3 + i] = kd.Minv[i] * F[i]
        for k in range(n):
            J[i, k] = 1.0 if k == n3 + i else 0.0
            J[n3 + i, k] = kd.Minv[i] * Ja[i, k]
    return out


def _aero_jacobian_numpy(psi, q, u, nl, kd, J):
    """Generalized aerodynamic forces and their Jacobian (added into J) by exact central differences of the numpy
    quadrature (the path without numba)."""
    n = q.shape[0]
    e = np.zeros(n)
    for k in range(n):
        e[k] = 1.0
        J[:, k] += 0.5 * (_aero_forces(psi, q + e, u, nl, kd) - _aero_forces(psi, q - e, u, nl, kd))
        e[k] = 0.0
    return _aero_forces(psi, q, u, nl, kd)


# rebound to the point-by-point _aero_jacobian_loop in the compiled kernel
_aero_jacobian = _aero_jacobian_numpy


def with_globals(f, **names):
    """A copy of function f whose global names are rebound (to call the compiled versions of its helpers)."""
    g = dict(f.__globals__)
    g.update(names)
    return types.FunctionType(f.__code__, g, f.__name__, f.__defaults__, f.__closure__)


try:  # the same physics, compiled where numba is present: the per-point functions are shared, the projections
    # run as loops (no array temporaries) in the compiled kernel and as numpy array operations in the plain one
    import numba

    _jit = numba.njit(cache=True)
    # helpers are inlined at numba's IR level: a call boundary would pay reference counting on every array of
    # the kernel data (about 0.8 us a call, measured)
    _inl = numba.njit(cache=True, inline="always")
    _inflow_jit = _inl(_inflow)
    _shear_jit = _inl(_shear)
    _strip_jit = _inl(_strip)
    _aero_loads_jit = _jit(with_globals(_aero_loads, _inflow=_inflow_jit, _shear=_shear_jit, _strip=_strip_jit))
    _point = dict(_inflow=_inflow_jit, _shear=_shear_jit, _strip=_strip_jit)
    _point["_section_rigid"] = _inl(with_globals(_section_rigid, **_point))
    _point["_section_elastic"] = _inl(_section_elastic)
    _point["_project"] = _inl(_project)
    _point["_aero_setup"] = _inl(with_globals(_aero_setup, **_point))
    _section_rigid_jit, _section_elastic_jit = _point["_section_rigid"], _point["_section_elastic"]
    _aero_forces_loop_jit = _inl(with_globals(_aero_forces_loop, **_point))
    _aero_jacobian_loop_jit = _inl(with_globals(_aero_jacobian_loop, **_point))
    _structural_loop_jit = _inl(_structural_forces_loop)
    _fields_jit = _inl(_fields)
    _compiled = dict(_aero_forces=_aero_forces_loop_jit, _structural_forces=_structural_loop_jit,
                     _fields=_fields_jit, _aero_jacobian=_aero_jacobian_loop_jit,
                     _structural_jacobian=_inl(_structural_jacobian))
    _kernel_inline = _inl(with_globals(_kernel, **_compiled))
    _kernel_jit = _jit(with_globals(_kernel, **_compiled))
    _kernel_jac_inline = _inl(with_globals(_kernel_jac, **_compiled))
    _kernel_jac_jit = _jit(with_globals(_kernel_jac, **_compiled))
    KERNEL_BACKEND = "numba"
except ImportError:  # pragma: no cover - exercised on hosts without numba
    numba = None
    _aero_loads_jit = _aero_loads
    _kernel_jit = _kernel_inline = _kernel
    _kernel_jac_jit = _kernel_jac_inline = _kernel_jac
    _section_rigid_jit, _section_elastic_jit = _section_rigid, _section_elastic
    KERNEL_BACKEND = "python"


@dataclass(frozen=True, eq=False)
class BladeModel:
    """The equations of motion of one blade, built by ``build_model``. Plain arrays in ``data``; no state.

    rhs(psi, q, inputs, t) is q' = Z + L q + N (inputs: ``Inputs``; t in s for gusts, default psi / Omega).
    """

    blade: Blade
    modes: RotatingModes
    turbine: TurbineConstants
    options: ModelOptions
    data: KernelData
    precone: float
    hub_height: float
    jit: bool = True

    @property
    def n_modes(self) -> int:
        return self.options.n_modes

    @property
    def n_states(self) -> int:
        return 6 * self.options.n_modes

    @property
    def Omega(self) -> float:
        return self.turbine.Omega

    def _u(self, inputs: Inputs, psi: float, t: float | None) -> np.ndarray:
        return inputs.vector(psi / self.Omega if t is None else t)

    def _call(self, psi, q, u, nl):
        f = _kernel_jit if self.jit else _kernel
        return f(float(psi), np.ascontiguousarray(q, dtype=float), u, float(nl), self.data)

    def rhs(self, psi: float, q: np.ndarray, inputs: Inputs, t: float | None = None, linear: bool = False):
        """q' (d/dpsi) of the nonlinear system, or of the linear one (N = 0) when ``linear``."""
        return self._call(psi, q, self._u(inputs, psi, t), 0.0 if linear else 1.0)

    def Z(self, psi, inputs, t=None):
        """Forcing Z(psi): q' at q = 0."""
        return self._call(psi, np.zeros(self.n_states), self._u(inputs, psi, t), 0.0)

    def L(self, psi, inputs, t=None):
        """L(psi) (6N x 6N): the linear part, exact by central differences of the affine linear system."""
        u = self._u(inputs, psi, t)
        n = self.n_states
        out = np.empty((n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = 1.0
            out[:, j] = 0.5 * (self._call(psi, e, u, 0.0) - self._call(psi, -e, u, 0.0))
        return out

    def N(self, psi, q, inputs, t=None):
        """N(q, psi): the nonlinear (quadratic) part, q' - Z - L q."""
        u = self._u(inputs, psi, t)
        q = np.asarray(q, dtype=float)
        return self._call(psi, q, u, 1.0) - self._call(psi, q, u, 0.0)

    def jacobian(self, psi, q, inputs, t=None, linear: bool = False):
        """d(q')/dq at q: L(psi) + dN/dq(q, psi) (exact: q' is quadratic in q)."""
        u = self._u(inputs, psi, t)
        n = self.n_states
        q = np.asarray(q, dtype=float)
        nl = 0.0 if linear else 1.0
        out = np.empty((n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = 1.0
            out[:, j] = 0.5 * (self._call(psi, q + e, u, nl) - self._call(psi, q - e, u, nl))
        return out

    def dN_dq(self, psi, q, inputs, t=None):
        """Jacobian of N(q, psi)."""
        return self.jacobian(psi, q, inputs, t) - self.L(psi, inputs, t)

    def operating_point(self, V0: float, theta_GS: float, inclination: float = 0.0, momentum: bool = True):
        """The rigid rotor at the operating point (``blade_sim.rigid``): induced velocity, power, angle-of-attack
        range. The induced velocity nu of uniform momentum theory solves B int p_z cos(bp) dx = C_T(nu / V)
        (1/2) rho A V^2 with V = V0 cos(gamma), the axial wind; nu = 0 when ``momentum`` is False."""
        Vax = max(V0 * math.cos(inclination), 0.0)
        return self.rigid_rotor.point(Vax, theta_GS, induced=momentum)

    @property
    def rigid_rotor(self):
        """The rigid rotor of this blade (``blade_sim.rigid.RigidRotor``), built once."""
        rr = self.__dict__.get("_rigid")
        if rr is None:
            from .rigid import RigidRotor

            rr = RigidRotor(self.blade, self.turbine, self.precone)
            object.__setattr__(self, "_rigid", rr)
        return rr

    def induced(self, V0: float, theta_GS: float, inclination: float = 0.0, momentum: bool = True) -> float:
        """Induced velocity nu (m/s) of uniform momentum theory for the rigid rotor (see ``operating_point``)."""
        if not momentum or V0 <= 0:
            return 0.0
        return self.operating_point(V0, theta_GS, inclination).nu

    def shapes_at(self, xbar: np.ndarray):
        """Mode shapes (flap, lag, torsion), each (N, len(xbar)), for reconstructing deflections."""
        return tuple(self.modes.evaluate(d, xbar) for d in ("flap", "lag", "torsion"))


def build_model(blade: Blade, options: ModelOptions = ModelOptions(), turbine: TurbineConstants = PAPER,
                modes: RotatingModes | None = None, jit: bool = True) -> BladeModel:
    """Precompute the modal matrices and the aerodynamic quadrature of one blade (see the module docstring)."""
    N = int(options.n_modes)
    if N < 1:
        raise InputError("model", "n_modes", f"must be >= 1, got {N}")
    beta = blade.precone if options.precone is None else float(options.precone)
    if options.x_A is not None:
        blade = blade.with_(x_A=np.full_like(blade.r, float(options.x_A)))
    blade = blade.with_(precone=beta)
    Om = turbine.Omega
    if modes is None:
        modes = solve_modes(blade, Om, N, precone=beta, tol=1e-7)
    if modes.flap.n_modes < N:
        raise InputError("model", "n_modes", f"the modes hold {modes.flap.n_modes} per DOF, asked for {N}")
    l = blade.length
    Mb = turbine.M_b
    D = Mb * Om**2 * l**2  # normalization of every generalized force
    cb, sb = math.cos(beta), math.sin(beta)
    g = modes.grid
    X = g.x
    W = g.weights * l  # quadrature weights in metres
    P = g.props
    m = P["mass"]
    sl = slice(0, N)
    eta, deta, d2eta = modes.flap.shapes[sl], modes.flap.d1[sl] / l, modes.flap.d2[sl] / l**2
    gam, dgam, d2gam = modes.lag.shapes[sl], modes.lag.d1[sl] / l, modes.lag.d2[sl] / l**2
    phs = modes.torsion.shapes[sl]
    kk = P["k_m"] ** 2 - 2.0 * P["k_m1"] ** 2  # k_m2^2 - k_m1^2
    n3 = 3 * N
    G_, H_, F_ = slice(0, N), slice(N, 2 * N), slice(2 * N, 3 * N)

    def integ(*fs):
        out = W.copy()
        for f in fs:
            out = out * f
        return out.sum(axis=-1)

    def outer(a_, b_, c):
        return np.einsum("p,ip,jp->ij", W * c, a_, b_)

    # mass
    Mg = outer(eta, eta, m) / Mb
    Mh = outer(gam, gam, m) / Mb
    Mf = outer(phs, phs, m * P["k_m"] ** 2) / (Mb * l**2)
    Mdiag = np.concatenate([np.diag(Mg), np.diag(Mh), np.diag(Mf)])
    # S1: the modes' stiffness (elastic + centrifugal + propeller at theta = 0)
    wbar = np.concatenate([modes.flap.frequencies[sl], modes.lag.frequencies[sl], modes.torsion.frequencies[sl]]) / Om
    K1 = np.diag(Mdiag * wbar**2)

    # S2 + S3: theta = theta_GS + theta0(x); s^2 = (1 - cos 2theta)/2, s c = sin 2theta / 2 with
    # cos 2theta = c2S cos2t0 - s2S sin2t0, sin 2theta = s2S cos2t0 + c2S sin2t0. For each of the three coefficient
    # patterns (constant, c2S, s2S) build the stiffness difference to the modes' operator.
    t0 = P["twist"]
    dEI = P["EI_lag"] - P["EI_flap"]  # EI2 - EI3
    prop = m * kk * (Om * cb) ** 2

    def twist_stiffness(ss, sc_, pc):
        """Stiffness difference to the modes' operator for sin^2(theta) = ss, sin(theta) cos(theta) = sc_ and
        cos(2 theta) - 1 = pc (arrays over the grid): S2 in bending, S3 in torsion."""
        K = np.zeros((n3, n3))
        K[G_, G_] = l**2 * outer(d2eta, d2eta, dEI * ss) / D
        K[H_, H_] = -l**2 * outer(d2gam, d2gam, dEI * ss) / D
        Kgh = -l**2 * outer(d2eta, d2gam, dEI * sc_) / D
        K[G_, H_] = Kgh
        K[H_, G_] = Kgh.T
        K[F_, F_] = outer(phs, phs, prop * pc) / D
        return K

    # with c2S = cos 2theta_GS, s2S = sin 2theta_GS and theta = theta_GS + theta0(x):
    #   sin^2 theta      = 1/2 - c2S cos(2 theta0)/2 + s2S sin(2 theta0)/2
    #   sin theta cos th = c2S sin(2 theta0)/2 + s2S cos(2 theta0)/2
    #   cos 2theta - 1   = -1 + c2S cos(2 theta0) - s2S sin(2 theta0)
    # so K(theta_GS) = Kconst + c2S Kc2 + s2S Ks2, and the propeller forcing -1/2 prop sin 2theta likewise.
    c2t0, s2t0 = np.cos(2 * t0), np.sin(2 * t0)
    one = np.ones_like(t0)
    Kconst = twist_stiffness(0.5 * one, 0.0 * one, -one)
    Kc2 = twist_stiffness(-0.5 * c2t0, 0.5 * s2t0, c2t0)
    Ks2 = twist_stiffness(0.5 * s2t0, 0.5 * c2t0, -s2t0)
    Fc = np.zeros(n3)
    Fs = np.zeros(n3)
    Fc[F_] = -0.5 * integ(prop * s2t0, phs) / D
    Fs[F_] = -0.5 * integ(prop * c2t0, phs) / D
    K0 = K1 + Kconst + Kc2  # at theta_GS = 0; the kernel adds (c2S - 1) Kc2 + s2S Ks2
    Kc = Kc2
    Ks = Ks2

    # I1 gyroscopic (force = -G x') and D1 structural damping
    Gm = np.zeros((n3, n3))
    Ggh = 2.0 * sb * outer(eta, gam, m) / Mb  # F_g += +2 sb int m eta gamma h'
    Gm[G_, H_] = -Ggh
    Gm[H_, G_] = Ggh.T  # F_h += -2 sb int m gamma eta g'
    zeta = np.repeat(np.asarray(options.damping, dtype=float), N)
    Gm += np.diag(2.0 * zeta * wbar * Mdiag)
    # I2 precone centrifugal relief
    F0 = np.zeros(n3)
    F0[G_] = -sb * integ(m * (blade.hub_offset + X * cb), eta) / (Mb * l)
    # G1/H1: unit normalized field acceleration (a / (Omega^2 l)) along e_y and e_z, and axial (tension)
    Fay = np.zeros(n3)
    Fay[H_] = -integ(m, gam) / Mb  # p_y = m a_y -> F_h = -l int p_y gamma / D
    Faz = np.zeros(n3)
    Faz[G_] = integ(m, eta) / Mb  # p_z = m a_z -> F_g = l int p_z eta / D
    Mcum = _cumulative_from_tip(X, W, m)  # int_x^l m ds at the grid points, kg
    KT = np.zeros((n3, n3))
    KT[G_, G_] = l * l * outer(deta, deta, Mcum) / (Mb * l)
    KT[H_, H_] = l * l * outer(dgam, dgam, Mcum) / (Mb * l)
    # C1 + C2: Coriolis of foreshortening and of the axial force; Gam_k(x) = int_x^l m gamma_k ds
    Gam = np.array([_cumulative_from_tip(X, W, m * gam[k]) for k in range(N)])
    C = np.zeros((n3, n3, n3))
    fac = 2.0 * cb * l / Mb
    A_ = np.einsum("p,ip,jp,kp->ijk", W, Gam, dgam, dgam)  # int Gam_i gamma_j' gamma_k'
    B_ = np.einsum("p,ip,jp,kp->ijk", W, Gam, deta, deta)  # int Gam_i eta_j' eta_k'
    # C1 (lag load): F_h_i -= fac [A_ijk h_j h'_k + B_ijk g_j g'_k]
    C[H_, H_, H_] -= fac * A_
    C[H_, G_, G_] -= fac * B_
    # C2 (tension): F_g_i += fac int Gam_k eta_j' eta_i' g_j h'_k ; F_h_i += fac int Gam_k gamma_j' gamma_i' h_j h'_k
    C[G_, G_, H_] += fac * np.einsum("p,kp,jp,ip->ijk", W, Gam, deta, deta)
    C[H_, H_, H_] += fac * np.einsum("p,kp,jp,ip->ijk", W, Gam, dgam, dgam)

    # aerodynamic grid
    xa, wa = blade.quadrature(options.n_aero)
    pa = blade.at(xa)
    xb = xa / l
    ev = lambda dof, k: modes.evaluate(dof, xb, k)[sl] / l**k  # noqa: E731  (d/dx)
    H = turbine.H if options.hub_height is None else float(options.hub_height)
    gust = np.array([[gu.amplitude, gu.frequency, gu.phase, *gu.direction] for gu in options.gusts],
                    dtype=float).reshape(-1, 6)
    sc = np.zeros(15)
    sc[_S_N], sc[_S_L], sc[_S_OMEGA], sc[_S_BETA] = N, l, Om, beta
    sc[_S_RHO], sc[_S_A], sc[_S_CD0], sc[_S_D], sc[_S_H] = turbine.rho, turbine.lift_slope, turbine.Cd0, D, H
    sc[_S_TAYLOR] = 1.0 if options.shear_form == "taylor" else 0.0
    sc[_S_SHA], sc[_S_SHW] = options.shadow_amplitude, options.shadow_half_width
    sc[_S_G] = turbine.g / (Om**2 * l) if options.gravity else 0.0
    sc[_S_AERO] = 1.0 if options.aero else 0.0
    sc[_S_MB] = Mb
    kd = KernelData(sc=sc, Minv=1.0 / Mdiag, K0=K0, Kc=Kc, Ks=Ks, Fc=Fc, Fs=Fs, F0=F0, G=Gm, Fay=Fay, Faz=Faz,
                    KT=KT, Ccor=C, xa=xa, wa=wa, ra=blade.hub_offset + xa * cb, ba=0.5 * pa["chord"],
                    tw=pa["twist"], stw=np.sin(pa["twist"]), ctw=np.cos(pa["twist"]), xA=pa["x_A"], eta=ev("flap", 0), deta=ev("flap", 1), gam=ev("lag", 0),
                    dgam=ev("lag", 1), phs=ev("torsion", 0), gust=gust, ma=None, kma=None, kka=None, Wm0=None,
                    Wm1=None, root=None, d2eta0=None, d2gam0=None, dphs0=None)
    Wm0 = _span_integral_from(blade, xa, lambda s: np.interp(s, blade.r, blade.mass))
    Wm1 = _span_integral_from(blade, xa, lambda s: np.interp(s, blade.r, blade.mass) * s)
    T0 = Om**2 * cb * _span_integral_from(blade, np.zeros(1), lambda s: np.interp(s, blade.r, blade.mass)
                                          * (blade.hub_offset + s * cb))[0]
    kd = kd._replace(ma=pa["mass"], kma=pa["k_m"] ** 2, kka=pa["k_m"] ** 2 - 2 * pa["k_m1"] ** 2, Wm0=Wm0, Wm1=Wm1,
                     root=np.array([blade.EI_flap[0], blade.EI_lag[0], blade.GJ[0], blade.twist[0], blade.x_II[0],
                                    T0]),
                     d2eta0=modes.evaluate("flap", [0.0], 2)[sl, 0] / l**2,
                     d2gam0=modes.evaluate("lag", [0.0], 2)[sl, 0] / l**2,
                     dphs0=modes.evaluate("torsion", [0.0], 1)[sl, 0] / l)
    kd = KernelData(*[np.ascontiguousarray(a_, dtype=float) for a_ in kd])
    return BladeModel(blade=blade, modes=modes, turbine=turbine, options=options, data=kd, precone=beta,
                      hub_height=H, jit=jit)


def _span_integral_from(blade: Blade, x: np.ndarray, f) -> np.ndarray:
    """int_x^l f(s) ds for a function f smooth within each station interval (5-point Gauss per piece)."""
    gx, gw = np.polynomial.legendre.leggauss(8)
    out = np.empty(len(x))
    r = blade.r
    for i, xi in enumerate(x):
        total = 0.0
        for a_, b_ in zip(r[:-1], r[1:]):
            lo = max(a_, xi)
            if b_ <= lo:
                continue
            s = lo + 0.5 * (b_ - lo) * (gx + 1)
            total += 0.5 * (b_ - lo) * float(gw @ f(s))
        out[i] = total
    return out


def _cumulative_from_tip(x: np.ndarray, w: np.ndarray, f: np.ndarray) -> np.ndarray:
    """int_x^l f ds at the Gauss points x of the modal grid (weights w), by the composite rule.

    The modal grid has 5 Gauss points per element; within an element the partial integral from a point to the
    element end is done with the element's Lagrange interpolant of f through its 5 points (exact for degree 4).
    """
    npts = len(x)
    k = 5
    ne = npts // k
    xg = np.polynomial.legendre.leggauss(k)[0]
    xg = 0.5 * (xg + 1.0)  # local nodes on [0, 1]
    # weights of int_{xi_a}^{1} l_b(xi) dxi for Lagrange basis l_b at the nodes
    V = np.vander(xg, k, increasing=True)  # V[a, p] = xi_a^p
    coef = np.linalg.inv(V)  # l_b(xi) = sum_p coef[p, b] xi^p
    p = np.arange(k)
    Ipart = (1.0 - xg[:, None] ** (p[None, :] + 1)) / (p[None, :] + 1)  # int_{xi_a}^1 xi^p
    Wpart = Ipart @ coef  # (a, b)
    fe = f.reshape(ne, k)
    he = w.reshape(ne, k).sum(axis=1)  # element lengths (weights sum to h)
    elem_int = (w.reshape(ne, k) * fe).sum(axis=1)
    tail = np.concatenate([np.cumsum(elem_int[::-1])[::-1][1:], [0.0]])  # integral over the elements after e
    return (he[:, None] * (fe @ Wpart.T) + tail[:, None]).ravel()
