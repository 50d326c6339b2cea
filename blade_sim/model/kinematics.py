"""Section kinematics: the deflections, slopes, velocities and accelerations of the blade at a span station from
the modal state, and the section's elastic velocity relative to the air.

The DOF layout (Eq. 22, modes of ``blade_sim.modes`` with tip value 1): w = l sum g_i eta_i(x) (flap, downwind),
v = -l sum h_i gamma_i(x) (lag; v along the rotation, h against it), phi = sum f_i phi_i(x) (elastic twist, nose
up); the state q = [g (N), h (N), f (N), g', h', f'] with ' = d/dpsi, psi = Omega t, so d/dt = Omega d/dpsi.
Slopes are d/dx (the shape arrays of the kernel data hold eta, d eta/dx, ... at the aerodynamic points p).
"""

from __future__ import annotations

import math

from .frames import ground_to_blade
from .jit import kernel
from .signals import Input

__all__ = ["section_motion", "section_rates", "pitch_rate", "elastic_velocity", "field_acceleration"]


@kernel
def section_motion(q, p, kd):
    """w, w', w_dot, v, v', v_dot (m, 1, m/s) and phi (rad) at aerodynamic point p of the state q.

    One loop over the modes (helpers called per DOF inside it would make numba count references on every array of
    the kernel data at each point)."""
    N = kd.n_modes
    n3 = 3 * N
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
        wdot += q[n3 + j] * kd.eta[j, p]
        v += q[N + j] * kd.gam[j, p]
        dv += q[N + j] * kd.dgam[j, p]
        vdot += q[n3 + N + j] * kd.gam[j, p]
        ph += q[2 * N + j] * kd.phs[j, p]
    l = kd.length
    Om = kd.Omega
    return l * w, l * dw, (Om * l) * wdot, -l * v, -l * dv, (-Om * l) * vdot, ph


@kernel
def section_rates(q, qd, p, kd):
    """The slopes of the velocities w_dot', v_dot' (1/s) and the accelerations w_ddot, v_ddot (m/s^2),
    phi_ddot (rad/s^2) at aerodynamic point p of the state q with q' = qd."""
    N = kd.n_modes
    n3 = 3 * N
    dwdot = 0.0
    dvdot = 0.0
    wdd = 0.0
    vdd = 0.0
    phdd = 0.0
    for j in range(N):
        dwdot += q[n3 + j] * kd.deta[j, p]
        dvdot += q[n3 + N + j] * kd.dgam[j, p]
        wdd += qd[n3 + j] * kd.eta[j, p]
        vdd += qd[n3 + N + j] * kd.gam[j, p]
        phdd += qd[n3 + 2 * N + j] * kd.phs[j, p]
    l = kd.length
    Om = kd.Omega
    OOl = Om * Om * l
    return (Om * l) * dwdot, (-Om * l) * dvdot, OOl * wdd, -OOl * vdd, (Om * Om) * phdd


@kernel
def pitch_rate(q, p, kd):
    """The section's pitch rate (rad/s) at aerodynamic point p of the state q for the pitch-rate aerodynamics
    (``blade_sim.model.aero.pitch_rate_loads``): the elastic twist rate phi_dot = Omega sum f_i' phi_i(x) only. The
    blade frame's own spin Omega sin(bp) about e_x (a constant rate: a forcing of order b/r of the lift, no
    stiffness or damping) and the rotation of the section by the bending (w' v_dot', ..., second order) are
    dropped."""
    N = kd.n_modes
    k = 5 * N
    phd = 0.0
    for j in range(N):
        phd += q[k + j] * kd.phs[j, p]
    return kd.Omega * phd


@kernel
def elastic_velocity(w, dw, wdot, v, dv, vdot, Vx, Om, sb):
    """The elastic parts dU_T, dU_P of the section's air velocity along the deformed e'_y, e'_z (A1 of
    ``blade_sim.model.kernel``): linear and homogeneous in the state."""
    dUT = -vdot + Om * sb * w - dv * Vx
    dUP = -wdot - Om * sb * v - dw * Vx
    return dUT, dUP


@kernel
def field_acceleration(psi, u, gravity, Om, l, precone):
    """The field acceleration per unit mass in the blade frame, normalized by Omega^2 l: gravity g X (``gravity`` =
    g / (Omega^2 l), zero when switched off) minus the hub (tower-top) acceleration a_ss Y + a_fa Z (G1, H1 of
    ``blade_sim.model.kernel``)."""
    OOl = Om * Om * l
    cp = math.cos(psi)
    sp = math.sin(psi)
    return ground_to_blade(gravity, -(u[Input.hub_acc_ss] / OOl), -(u[Input.hub_acc_fa] / OOl), cp, sp,
                           math.cos(precone), math.sin(precone))
