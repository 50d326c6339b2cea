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

__all__ = ["modal_sum", "section_motion", "section_rates", "elastic_velocity", "field_acceleration"]


@kernel
def modal_sum(q, start, shapes, p, N):
    """sum_j q[start + j] shapes[j, p]: one DOF's modal coordinates at point p."""
    s = 0.0
    for j in range(N):
        s += q[start + j] * shapes[j, p]
    return s


@kernel
def section_motion(q, p, kd):
    """w, w', w_dot, v, v', v_dot (m, 1, m/s) and phi (rad) at aerodynamic point p of the state q."""
    N = kd.n_modes
    l = kd.length
    Om = kd.Omega
    n3 = 3 * N
    w = l * modal_sum(q, 0, kd.eta, p, N)
    dw = l * modal_sum(q, 0, kd.deta, p, N)
    wdot = (Om * l) * modal_sum(q, n3, kd.eta, p, N)
    v = -l * modal_sum(q, N, kd.gam, p, N)
    dv = -l * modal_sum(q, N, kd.dgam, p, N)
    vdot = (-Om * l) * modal_sum(q, n3 + N, kd.gam, p, N)
    ph = modal_sum(q, 2 * N, kd.phs, p, N)
    return w, dw, wdot, v, dv, vdot, ph


@kernel
def section_rates(q, qd, p, kd):
    """The slopes of the velocities w_dot', v_dot' (1/s) and the accelerations w_ddot, v_ddot (m/s^2),
    phi_ddot (rad/s^2) at aerodynamic point p of the state q with q' = qd."""
    N = kd.n_modes
    l = kd.length
    Om = kd.Omega
    n3 = 3 * N
    OOl = Om * Om * l
    dwdot = (Om * l) * modal_sum(q, n3, kd.deta, p, N)
    dvdot = (-Om * l) * modal_sum(q, n3 + N, kd.dgam, p, N)
    wdd = OOl * modal_sum(qd, n3, kd.eta, p, N)
    vdd = -OOl * modal_sum(qd, n3 + N, kd.gam, p, N)
    phdd = (Om * Om) * modal_sum(qd, n3 + 2 * N, kd.phs, p, N)
    return dwdot, dvdot, wdd, vdd, phdd


@kernel
def elastic_velocity(w, dw, wdot, v, dv, vdot, Vx, Om, sb):
    """The elastic parts dU_T, dU_P of the section's air velocity along the deformed e'_y, e'_z (A1 of
    ``blade_sim.model.kernel``): linear and homogeneous in the state."""
    dUT = -vdot + Om * sb * w - dv * Vx
    dUP = -wdot - Om * sb * v - dw * Vx
    return dUT, dUP


@kernel
def field_acceleration(psi, u, kd):
    """The field acceleration per unit mass in the blade frame, normalized by Omega^2 l: gravity g X (zero when
    switched off) minus the hub (tower-top) acceleration a_ss Y + a_fa Z (G1, H1 of ``blade_sim.model.kernel``)."""
    OOl = kd.Omega * kd.Omega * kd.length
    cp = math.cos(psi)
    sp = math.sin(psi)
    return ground_to_blade(kd.gravity, -(u[Input.hub_acc_ss] / OOl), -(u[Input.hub_acc_fa] / OOl), cp, sp,
                           math.cos(kd.precone), math.sin(kd.precone))
