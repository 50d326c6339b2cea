"""The right-hand side q' = Z(psi) + L(psi) q + N(q, psi) of the coupled flap-lag-torsion equations (the paper's
Eq. 23) and its exact Jacobian: the one compiled home of the model's equations.

Degrees of freedom (Eq. 22): w = l eta_i(x) g_i, v = -l gamma_i(x) h_i, phi = phi_i(x) f_i with the uncoupled rotating
modes of ``blade_sim.modes`` (tip value 1; ``blade_sim.model.kinematics``): g is the tip flap deflection / l
(downwind positive), h the tip lag deflection / l (positive against the rotation), f the tip elastic twist (rad,
nose up, i.e. raising the angle of attack). The state is q = [g (N), h (N), f (N), g', h', f'] with ' = d/dpsi,
psi = Omega t.

Each generalized equation is the virtual work of the blade's loads on one mode, divided by M_b Omega^2 l^2, so
M_bar x'' = F(x, x', psi) with M_bar = diag(int m eta^2 dx / M_b, int m gamma^2 dx / M_b, int m k_m^2 phi^2 dx /
(M_b l^2)). The terms, with the loads of the paper's Eqs. 1-21 (blade frame e_x, e_y, e_z of
``blade_sim.model.frames``):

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
Aerodynamic (Eqs. 15-21), by spanwise Gauss quadrature of ``blade_sim.model.aero.strip`` at every evaluation:
  A1  U_T = V_y - Omega r - v_dot + Omega sin(bp) w - v' V_x, U_P = V_z - w_dot - Omega sin(bp) v - w' V_x, with
      r = e1 + x cos bp, V the wind (shear, shadow, inclination, gusts) plus the induced velocity -nu along the shaft
      minus the hub velocity, in the blade frame. These are the velocity components along the deformed e'_y, e'_z to
      first order in the slopes; the products of slopes with elastic velocities (v' Omega v, u_dot, ...) are third
      order in the loads and dropped.
  A2  lift, drag in the lag force with the rigid rotor's f2, and the x_A moment, quadratic in the elastic state, phi
      linear only (``blade_sim.model.aero``).
Aerodynamic beyond the paper, only with ``ModelOptions.pitch_rate_terms`` (KernelData.pitch_rate; off by default,
and then every number is the paper model's, bit for bit), ``blade_sim.model.aero.pitch_rate_loads``:
  A3  the quasi-steady pitch-rate loads, linear in the elastic twist rate phi_dot = Omega sum f_i' phi_i(x)
      (``kinematics.pitch_rate``) with the rigid blade's U_T0, U_P0, C0: the three-quarter-chord normal velocity in
      the circulatory lift and its x_A moment, the noncirculatory normal force pi rho b^2 C0 phi_dot and the
      pitch-damping moment -pi rho b^2 C0 (b - x_A) phi_dot (Theodorsen with C(k) = 1), by the same quadrature;
  A4  the apparent mass: the noncirculatory loads of the accelerations (h_dd, phi_dd) as a mass matrix, so that
      (M_bar + M_a(theta_GS)) x'' = F; M_a is symmetric, constant in psi and the state, of degree 2 in sin, cos of
      theta_GS (``apparent_mass``, its coefficients precomputed; ``mass_matrix``). The rhs then solves with the
      full mass matrix instead of the diagonal M_bar (``_minv_into``); so do rhs_jac and ``stiff_part``.
Dropped (order eps^3 or the paper's assumptions): nonlinear structural (Mil'-type) terms, products of phi with any
DOF, the cubic tension terms (u in the centrifugal tension, w sin bp), rotary inertia in bending (k_m^2/l^2 ~ eps^2
times bending), drag in the flap force, aerodynamic axial forces, unsteady (C(k) < 1, dynamic inflow) aerodynamics
and, in the paper's model, the pitch-rate and apparent-mass terms (A3, A4); in A3-A4 the blade frame's spin Omega
sin(bp) about e_x, the rotation of the section by bending and the non-acceleration parts of the rate of change of
the normal velocity (``blade_sim.model.aero``); the tension-centre offset x_II (Eqs. 2, 3, 5): the blade loader
refuses a nonzero x_II (``blade_sim.blade``), so the equations hold as written.

Every term of F is at most quadratic in q and the mass matrix does not depend on q, so q' is an exact quadratic
polynomial: Z = q'(0), L q = (q'(q) - q'(-q))/2 and the Jacobian of N follows by exact central differences
(``rhs_jac``); A3 is linear in q (its Jacobian is its load at the unit states).
"""

from __future__ import annotations

import math

import numpy as np

from .aero import pitch_rate_loads, strip, strip_rigid, strip_with
from .inflow import air_velocity, wind_at
from .jit import kernel, span, total
from .kinematics import elastic_velocity, field_acceleration, pitch_rate, section_motion
from .signals import Input

__all__ = ["rhs", "rhs_into", "inverse_mass", "rhs_jac", "stiff_part", "aero_forces", "aero_forces_into",
           "rigid_aero_into", "RIGID", "aero_jacobian", "section_aero", "section_rigid", "section_loads_setup",
           "apparent_mass", "mass_matrix"]

RIGID = 11  # the columns of ``rigid_aero_into``


@kernel
def structural_forces(q, c2t, s2t, ax, ay, az, nl, kd, F):
    """Generalized structural, inertial, gravity and hub forces at the state q = [x, x'] into F[:, 0] (3N) from the
    precomputed matrices (S1-S3, I1-I2, G1, H1, D1, and C1-C2 times nl); c2t, s2t: cos, sin of 2 theta_GS;
    ax, ay, az: ``field_acceleration``. (No allocation here or in ``aero_forces_into``: compiled, an allocation
    between two uses of the kernel data costs a reference count of each of its arrays per call.)"""
    n3 = q.shape[0] // 2
    cm = c2t - 1.0
    for i in range(n3):
        acc = kd.F0[i] + c2t * kd.Fc[i] + s2t * kd.Fs[i] + ay * kd.Fay[i] + az * kd.Faz[i]
        for j in range(n3):
            acc -= (kd.K0[i, j] + cm * kd.Kc[i, j] + s2t * kd.Ks[i, j] + ax * kd.KT[i, j]) * q[j] \
                + kd.G[i, j] * q[n3 + j]
            if nl != 0.0:
                cj = 0.0
                for k in range(n3):
                    cj += kd.Ccor[i, j, k] * q[n3 + k]
                acc += nl * cj * q[j]
        F[i, 0] = acc


@kernel
def structural_jacobian(x, xd, c2t, s2t, ax, nl, kd, Ja):
    """d/d(x, x') of ``structural_forces`` into Ja (3N, 6N): -K(theta_GS, a_x) + nl C x' and -G + nl C x."""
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


@kernel
def section_loads_setup(psi, u, precone, shadow_amplitude, shadow_half_width, gust):
    """What the strip loads of one azimuth share: the wind (``wind_at``), cos psi, the shear exponent, sin, cos of
    the collective pitch and sin of the precone."""
    th = u[Input.theta_GS]
    wind = wind_at(psi, u, precone, shadow_amplitude, shadow_half_width, gust)
    return wind, math.cos(psi), u[Input.shear_exponent], math.sin(th), math.cos(th), math.sin(precone)


@kernel
def section_aero(motion, p, kd, setup):
    """The arguments of ``strip`` at aerodynamic point p with the section's ``motion`` there (``section_motion``)
    (A1): U_T0, U_P0, dU_T, dU_P, phi, sin and cos of the total pitch, kL = rho a b, kD = rho Cd0 b, x_A; and the
    radius r and the axial air velocity V_x."""
    UT0, UP0, s_th, c_th, kL, kD, xA, r, Vx = section_rigid(p, kd, setup)
    w, dw, wdot, v, dv, vdot, ph = motion
    dUT, dUP = elastic_velocity(w, dw, wdot, v, dv, vdot, Vx, kd.Omega, setup[5])
    return UT0, UP0, dUT, dUP, ph, s_th, c_th, kL, kD, xA, r, Vx


@kernel
def section_rigid(p, kd, setup):
    """The rigid blade's part of ``section_aero`` at aerodynamic point p: U_T0, U_P0, sin and cos of the total
    pitch, kL, kD, x_A, r, V_x."""
    wind, cp, alpha, sth, cth, sb = setup
    r = kd.ra[p]
    Vx, UT0, UP0 = air_velocity(r, cp, alpha, wind, kd.hub_height, kd.taylor, kd.Omega)
    s_th = sth * kd.ctw[p] + cth * kd.stw[p]  # sin(theta_GS + theta0), cos(...)
    c_th = cth * kd.ctw[p] - sth * kd.stw[p]
    ba = kd.ba[p]
    return UT0, UP0, s_th, c_th, (kd.rho * kd.lift_slope) * ba, (kd.rho * kd.Cd0) * ba, kd.xA[p], r, Vx


@kernel(inline=False, nrt=False)
def rigid_aero_into(psi, u, kd, R):
    """The state-independent part of ``aero_forces`` at azimuth psi and inputs u into R (P, RIGID): at every
    aerodynamic point U_T0, U_P0, sin and cos of the total pitch, kL, kD, x_A, V_x (``section_rigid``) and f2, S0,
    C0 (``strip_rigid``). (The integrator's stages share azimuths: two of them a step.)"""
    setup = section_loads_setup(psi, u, kd.precone, kd.shadow_amplitude, kd.shadow_half_width, kd.gust)
    for p in span(kd.xa.shape[0]):
        UT0, UP0, s_th, c_th, kL, kD, xA, _, Vx = section_rigid(p, kd, setup)
        f2, S0, C0 = strip_rigid(UT0, UP0, s_th, c_th)
        R[p, 0] = UT0
        R[p, 1] = UP0
        R[p, 2] = s_th
        R[p, 3] = c_th
        R[p, 4] = kL
        R[p, 5] = kD
        R[p, 6] = xA
        R[p, 7] = Vx
        R[p, 8] = f2
        R[p, 9] = S0
        R[p, 10] = C0


@kernel
def _project(F, k, py, pz, qx, p, kd):
    """Add the virtual work of the section loads p_y, p_z, q_x at aerodynamic point p (or points, ``span``) on the
    modes to column k of F (the Gauss weight and the normalization included)."""
    N = kd.n_modes
    l = kd.length
    wp = kd.wa[p] / kd.force_scale
    for j in range(N):
        F[j, k] += total(l * wp * pz * kd.eta[j, p])
        F[N + j, k] -= total(l * wp * py * kd.gam[j, p])
        F[2 * N + j, k] += total(wp * qx * kd.phs[j, p])


@kernel
def aero_forces(psi, q, u, nl, kd):
    """The generalized aerodynamic forces (3N,) at q: the strip loads (A1-A3) projected on the modes."""
    F = np.zeros((q.shape[0] // 2, 1))
    R = np.empty((kd.xa.shape[0], RIGID))
    rigid_aero_into(psi, u, kd, R)
    aero_forces_into(q, nl, kd, R, F, 0)
    return F[:, 0]


@kernel
def aero_forces_into(q, nl, kd, R, F, k):
    """``aero_forces`` added into F[:, k], with R = ``rigid_aero_into`` at the azimuth and inputs."""
    sb = math.sin(kd.precone)
    for p in span(kd.xa.shape[0]):
        w, dw, wdot, v, dv, vdot, ph = section_motion(q, p, kd)
        UT0, UP0, s_th, c_th, kL, kD, xA, Vx = R[p, 0], R[p, 1], R[p, 2], R[p, 3], R[p, 4], R[p, 5], R[p, 6], R[p, 7]
        dUT, dUP = elastic_velocity(w, dw, wdot, v, dv, vdot, Vx, kd.Omega, sb)
        py, pz, qx = strip_with((R[p, 8], R[p, 9], R[p, 10]), UT0, UP0, dUT, dUP, ph, s_th, c_th, kL, kD, xA, nl)
        if kd.pitch_rate:  # A3: the pitch-rate loads (their accelerations are in the mass matrix, A4)
            ry, rz, rx = pitch_rate_loads(UT0, UP0, pitch_rate(q, p, kd), 0.0, 0.0, 0.0, s_th, c_th, kL, kd.rho,
                                          kd.ba[p], xA)
            py = py + ry
            pz = pz + rz
            qx = qx + rx
        _project(F, k, py, pz, qx, p, kd)


@kernel
def aero_jacobian(psi, q, u, nl, kd, J):
    """``aero_forces`` at q, and their Jacobian d/dq added into J (3N, 6N).

    The section loads are quadratic in (dU_T, dU_P) and linear in phi (``strip``), so their gradient is exact by
    central differences of ``strip`` with unit steps (forward ones for the affine linear loads, nl = 0); dU_T, dU_P,
    phi are linear in q, so their derivative along state k is their value at the unit state e_k."""
    n = q.shape[0]
    setup = section_loads_setup(psi, u, kd.precone, kd.shadow_amplitude, kd.shadow_half_width, kd.gust)
    F = np.zeros((n // 2, 1))
    e = np.zeros(n)
    for p in range(kd.xa.shape[0]):
        UT0, UP0, dUT, dUP, ph, s_th, c_th, kL, kD, xA, _, Vx = section_aero(section_motion(q, p, kd), p, kd, setup)
        py, pz, qx = strip(UT0, UP0, dUT, dUP, ph, s_th, c_th, kL, kD, xA, nl)
        gR1, gR2, gR3 = 0.0, 0.0, 0.0
        if kd.pitch_rate:  # A3 as in aero_forces, and its loads at a unit rate (linear and homogeneous in it)
            ry, rz, rx = pitch_rate_loads(UT0, UP0, pitch_rate(q, p, kd), 0.0, 0.0, 0.0, s_th, c_th, kL, kd.rho,
                                          kd.ba[p], xA)
            gR1, gR2, gR3 = pitch_rate_loads(UT0, UP0, 1.0, 0.0, 0.0, 0.0, s_th, c_th, kL, kd.rho, kd.ba[p], xA)
            _project(F, 0, py + ry, pz + rz, qx + rx, p, kd)
        else:
            _project(F, 0, py, pz, qx, p, kd)
        a1, a2, a3 = strip(UT0, UP0, dUT + 1.0, dUP, ph, s_th, c_th, kL, kD, xA, nl)
        if nl != 0.0:
            b1, b2, b3 = strip(UT0, UP0, dUT - 1.0, dUP, ph, s_th, c_th, kL, kD, xA, nl)
            gT1, gT2, gT3 = 0.5 * (a1 - b1), 0.5 * (a2 - b2), 0.5 * (a3 - b3)
        else:  # the linear loads are affine: the forward difference is exact
            gT1, gT2, gT3 = a1 - py, a2 - pz, a3 - qx
        a1, a2, a3 = strip(UT0, UP0, dUT, dUP + 1.0, ph, s_th, c_th, kL, kD, xA, nl)
        if nl != 0.0:
            b1, b2, b3 = strip(UT0, UP0, dUT, dUP - 1.0, ph, s_th, c_th, kL, kD, xA, nl)
            gP1, gP2, gP3 = 0.5 * (a1 - b1), 0.5 * (a2 - b2), 0.5 * (a3 - b3)
        else:
            gP1, gP2, gP3 = a1 - py, a2 - pz, a3 - qx
        a1, a2, a3 = strip(UT0, UP0, dUT, dUP, ph + 1.0, s_th, c_th, kL, kD, xA, nl)
        gF1, gF2, gF3 = a1 - py, a2 - pz, a3 - qx
        for k in range(n):
            e[k] = 1.0
            w, dw, wdot, v, dv, vdot, cF = section_motion(e, p, kd)
            cT, cP = elastic_velocity(w, dw, wdot, v, dv, vdot, Vx, kd.Omega, setup[5])
            if kd.pitch_rate:
                cR = pitch_rate(e, p, kd)
                if cR != 0.0:
                    _project(J, k, gR1 * cR, gR2 * cR, gR3 * cR, p, kd)
            e[k] = 0.0
            if cT != 0.0 or cP != 0.0 or cF != 0.0:
                _project(J, k, gT1 * cT + gP1 * cP + gF1 * cF, gT2 * cT + gP2 * cP + gF2 * cF,
                         gT3 * cT + gP3 * cP + gF3 * cF, p, kd)
    return F[:, 0]


@kernel
def _pitch(u):
    """cos and sin of twice the collective pitch (S2, S3)."""
    return math.cos(2.0 * u[Input.theta_GS]), math.sin(2.0 * u[Input.theta_GS])


@kernel
def apparent_mass(theta_GS, kd):
    """The apparent-mass matrix (3N, 3N) of A4 at the collective pitch theta_GS: minus the generalized forces of
    the acceleration terms of ``pitch_rate_loads`` at a unit acceleration x''_k = 1 of each DOF (column k), by the
    aerodynamic quadrature. The accelerations of x''_k = 1 are Omega times the velocities of x'_k = 1 (d/dt =
    Omega d/dpsi), so ``section_motion`` and ``pitch_rate`` of the unit rate state give them. Symmetric and
    positive semidefinite (Theodorsen's noncirculatory inertia); a trigonometric polynomial of degree 2 in
    theta_GS (``blade_sim.model.assembly`` stores its five coefficients)."""
    n3 = 3 * kd.n_modes
    M = np.zeros((n3, n3))
    e = np.zeros(2 * n3)
    sth = math.sin(theta_GS)
    cth = math.cos(theta_GS)
    Om = kd.Omega
    for p in range(kd.xa.shape[0]):
        s_th = sth * kd.ctw[p] + cth * kd.stw[p]  # as section_aero
        c_th = cth * kd.ctw[p] - sth * kd.stw[p]
        for k in range(n3):
            e[n3 + k] = 1.0
            w, dw, wdot, v, dv, vdot, ph = section_motion(e, p, kd)
            phd = pitch_rate(e, p, kd)
            e[n3 + k] = 0.0
            py, pz, qx = pitch_rate_loads(0.0, 0.0, 0.0, Om * wdot, Om * vdot, Om * phd, s_th, c_th, 0.0, kd.rho,
                                          kd.ba[p], kd.xA[p])
            _project(M, k, -py, -pz, -qx, p, kd)
    return M


@kernel
def mass_matrix(u, kd):
    """The mass matrix (3N, 3N) of the pitch-rate model at the inputs u: M_bar + M_a(theta_GS) (A4) from the
    stored coefficients, M_a0 + cos M_c1 + sin M_s1 + cos 2 M_c2 + sin 2 M_s2 of theta_GS (M_bar in M_a0)."""
    th = u[Input.theta_GS]
    c1 = math.cos(th)
    s1 = math.sin(th)
    c2 = math.cos(2.0 * th)
    s2 = math.sin(2.0 * th)
    Mq = kd.Mq
    n3 = Mq.shape[1]
    M = np.empty((n3, n3))
    for i in range(n3):
        for j in range(n3):
            M[i, j] = Mq[0, i, j] + c1 * Mq[1, i, j] + s1 * Mq[2, i, j] + c2 * Mq[3, i, j] + s2 * Mq[4, i, j]
    return M


@kernel
def _inverse(M):
    """The inverse of the small mass matrix M (Gauss-Jordan with partial pivoting)."""
    n = M.shape[0]
    A = M.copy()
    B = np.eye(n)
    for c in range(n):
        r = c
        for i in range(c + 1, n):
            if abs(A[i, c]) > abs(A[r, c]):
                r = i
        if r != c:
            for j in range(n):
                t = A[c, j]
                A[c, j] = A[r, j]
                A[r, j] = t
                t = B[c, j]
                B[c, j] = B[r, j]
                B[r, j] = t
        d = 1.0 / A[c, c]
        for j in range(n):
            A[c, j] *= d
            B[c, j] *= d
        for i in range(n):
            if i != c and A[i, c] != 0.0:
                f = A[i, c]
                for j in range(n):
                    A[i, j] -= f * A[c, j]
                    B[i, j] -= f * B[c, j]
    return B


@kernel
def _mass_inverse(u, kd):
    """M^-1 (3N, 3N) of the pitch-rate model at the inputs u."""
    return _inverse(mass_matrix(u, kd))


@kernel
def inverse_mass(u, kd):
    """The inverse mass matrix that ``rhs_into`` takes: the pitch-rate model's M^-1 (3N, 3N) at the inputs u (it
    depends on theta_GS only), an empty one for the paper model (its diagonal is kd.Minv)."""
    if kd.pitch_rate:
        return _mass_inverse(u, kd)
    return np.empty((0, 0))


@kernel
def _minv_into(kd, Mi, X, k, out, o):
    """out[o + i] = (M^-1 X)[i, k] for i < 3N: M diagonal in the paper model (kd.Minv its inverse), the full inverse
    Mi (3N, 3N) of ``inverse_mass`` in the pitch-rate model (A4)."""
    n3 = X.shape[0]
    if kd.pitch_rate:
        for i in range(n3):
            acc = 0.0
            for j in range(n3):
                acc += Mi[i, j] * X[j, k]
            out[o + i] = acc
    else:
        for i in range(n3):
            out[o + i] = kd.Minv[i] * X[i, k]


@kernel
def _rate(q, F, kd, Mi, out):
    """q' = [x', M^-1 F] into out, of the state q = [x, x'] and the generalized forces F[:, 0]."""
    n3 = F.shape[0]
    for i in range(n3):
        out[i] = q[n3 + i]
    _minv_into(kd, Mi, F, 0, out, n3)


@kernel
def rhs(psi, q, u, nl, kd):
    """q' = F(x, x', psi) for the state q and the input vector u (``Input``); ``nl`` = 1.0 keeps the quadratic
    terms, 0.0 drops them (the linear system)."""
    out = np.empty(q.shape[0])
    R = np.empty((kd.xa.shape[0], RIGID))
    if kd.aero:
        rigid_aero_into(psi, u, kd, R)
    rhs_into(psi, q, u, nl, kd, np.empty((q.shape[0] // 2, 2)), inverse_mass(u, kd), R, out)
    return out


@kernel
def rhs_into(psi, q, u, nl, kd, F, Mi, R, out):
    """``rhs`` into out, with F (3N, 2) as work space (the structural and the aerodynamic forces), Mi =
    ``inverse_mass`` at u and R = ``rigid_aero_into`` at (psi, u) (when kd.aero): no allocation (the integrators'
    inner loop)."""
    c2t, s2t = _pitch(u)
    ax, ay, az = field_acceleration(psi, u, kd.gravity, kd.Omega, kd.length, kd.precone)
    structural_forces(q, c2t, s2t, ax, ay, az, nl, kd, F)
    if kd.aero:
        for i in range(F.shape[0]):
            F[i, 1] = 0.0
        aero_forces_into(q, nl, kd, R, F, 1)
        for i in range(F.shape[0]):
            F[i, 0] += F[i, 1]
    _rate(q, F, kd, Mi, out)


@kernel
def rhs_jac(psi, q, u, nl, kd, J):
    """q' as ``rhs``, and its exact Jacobian d(q')/dq (6N x 6N) into J: L(psi) when nl = 0, L + dN/dq(q) when nl = 1
    (Eqs. 26 and 32)."""
    n = q.shape[0]
    n3 = n // 2
    c2t, s2t = _pitch(u)
    ax, ay, az = field_acceleration(psi, u, kd.gravity, kd.Omega, kd.length, kd.precone)
    F = np.empty((n3, 1))
    structural_forces(q, c2t, s2t, ax, ay, az, nl, kd, F)
    Ja = np.zeros((n3, n))
    structural_jacobian(q[:n3], q[n3:], c2t, s2t, ax, nl, kd, Ja)
    if kd.aero:
        F[:, 0] += aero_jacobian(psi, q, u, nl, kd, Ja)
    out = np.empty(n)
    Mi = inverse_mass(u, kd)
    _rate_jacobian(Ja, kd, Mi, J)
    _rate(q, F, kd, Mi, out)
    return out


@kernel
def _rate_jacobian(Ja, kd, Mi, J):
    """d(q')/dq into J from the Jacobian Ja (3N, 6N) of the generalized forces: [[0, I], M^-1 Ja]."""
    n3, n = Ja.shape
    for k in range(n):
        for i in range(n3):
            J[i, k] = 1.0 if k == n3 + i else 0.0
        _minv_into(kd, Mi, Ja, k, J[:, k], n3)


@kernel
def stiff_part(u, kd, J):
    """The constant-coefficient structural part of L at the inputs u into J (6N, 6N): [[0, I], -M^-1 [K, G]] with
    the stiffness and damping of S1-S3, I1 and D1 at the collective pitch, without the periodic tension of G1/H1
    and without aerodynamics (but for the pitch-rate model's apparent mass: M is the mass matrix of ``rhs``, M_bar
    or M_bar + M_a(theta_GS) of A4). It holds the stiff frequencies (torsion at 29.6/rev): the part that the
    exponential integrator (``blade_sim.integrators``) takes exactly; the rest of q' is rhs - stiff_part q."""
    n3 = kd.Minv.shape[0]
    c2t, s2t = _pitch(u)
    z = np.zeros(n3)
    Ja = np.zeros((n3, 2 * n3))
    structural_jacobian(z, z, c2t, s2t, 0.0, 0.0, kd, Ja)
    _rate_jacobian(Ja, kd, inverse_mass(u, kd), J)
