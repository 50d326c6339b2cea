"""Outputs of a blade state: tip deflections, root loads by force summation and by moment-curvature, power.

Force summation integrates the blade's distributed loads (the terms the equations of motion keep: inertial with the
accelerations of the state, gravity, hub motion, aerodynamic, with the pitch-rate model's A3 and apparent mass A4
when it is on; plus the centrifugal axial load of the flap deflection under precone, -m Omega^2 w sin(bp) cos(bp),
which the equations drop from the tension as third order but which is a first-order part of the hub force) over
the span:

    F = int p dx (the force the blade puts on the hub, blade frame e_x, e_y, e_z)
    M_out = int (x p_z - w p_x) dx      out-of-plane root bending moment (= EI w''(0) for the exact solution)
    M_in  = int (x p_y - v p_x) dx      in-plane root bending moment (= EI v''(0)), v along the rotation
    M_x   = int q_x dx                  root torsion moment (= GJ phi'(0))

and the moment-curvature relations take EI_yy w''(0) + EI_yz v''(0) - T x_II sin(theta), EI_zz v''(0) + EI_yz w''(0)
- T x_II cos(theta), GJ phi'(0) of the modal solution at the root. The two agree only as far as the modes can
represent the load distribution (the paper warns that moment-curvature with one mode can mislead).

Hub frame: the root force and the moment about the hub centre (root moment plus e1 x F) in the ground frame
X (down), Y (side-side), Z (fore-aft, downwind). Aerodynamic power P = Omega int p_yA (e1 + x cos bp) dx (W).
Nondimensional moments divide by M_b Omega^2 l^2 (the paper prints M_b Omega l^2, which lacks a power of Omega).
"""

from __future__ import annotations

import math

import numpy as np

from .aero import pitch_rate_loads, strip
from .frames import blade_to_ground
from .jit import kernel, span, total
from .kernel import section_aero, section_loads_setup
from .kinematics import field_acceleration, pitch_rate, section_motion, section_rates
from .signals import OUTPUTS, Input, Output

_N_OUT = len(OUTPUTS)

__all__ = ["outputs", "outputs_into"]


@kernel
def outputs(psi, q, qd, u, nl, kd):
    """The output vector (``blade_sim.model.signals.Output``, SI) of state q with q' = qd from the equations and
    the input vector u."""
    out = np.empty(_N_OUT)
    outputs_into(psi, q, qd, u, nl, kd, out)
    return out


@kernel
def outputs_into(psi, q, qd, u, nl, kd, out):
    """``outputs`` into out[:len(OUTPUTS)] (no allocation); one pass over the spanwise points with scalar sums."""
    N = kd.n_modes
    l = kd.length
    Om = kd.Omega
    cb = math.cos(kd.precone)
    sb = math.sin(kd.precone)
    cp = math.cos(psi)
    sp = math.sin(psi)
    OOl = Om * Om * l
    axn, ayn, azn = field_acceleration(psi, u, kd.gravity, Om, l, kd.precone)  # per unit mass, m/s^2 after scaling
    ax = OOl * axn
    ay = OOl * ayn
    az = OOl * azn
    theta = u[Input.theta_GS]
    setup = section_loads_setup(psi, u, kd.precone, kd.shadow_amplitude, kd.shadow_half_width, kd.gust)
    Fx = 0.0
    Fy = 0.0
    Fz = 0.0
    Mx = 0.0
    M_out = 0.0
    M_in = 0.0
    cor0 = 0.0
    cor1 = 0.0
    power = 0.0
    for p in span(kd.xa.shape[0]):
        motion = section_motion(q, p, kd)
        w, dw, wdot, v, dv, vdot, ph = motion
        dwdot, dvdot, wdd, vdd, phdd = section_rates(q, qd, p, kd)
        X = kd.xa[p]
        W = kd.wa[p]
        m = kd.ma[p]
        r = kd.ra[p]
        th = theta + kd.tw[p]
        px = m * (Om * Om * (r - w * sb) * cb + nl * 2.0 * Om * vdot * cb + ax)
        py = -m * (vdd - Om * Om * v - 2.0 * Om * wdot * sb) + m * ay
        pz = -m * (wdd + 2.0 * Om * vdot * sb + Om * Om * r * sb - Om * Om * w * sb * sb) + m * az
        qx = -m * kd.kma[p] * phdd - m * kd.kka[p] * (Om * cb) ** 2 * (0.5 * np.sin(2.0 * th)
                                                                         + ph * np.cos(2.0 * th))
        pya = 0.0
        if kd.aero:  # the section loads of the equations of motion (A1-A2)
            UT0, UP0, dUT, dUP, ph_, s_th, c_th, kL, kD, xA, _, _ = section_aero(motion, p, kd, setup)
            pya, pza, qxa = strip(UT0, UP0, dUT, dUP, ph_, s_th, c_th, kL, kD, xA, nl)
            if kd.pitch_rate:  # A3 and the apparent mass A4 with the accelerations of the state
                ry, rz, rx = pitch_rate_loads(UT0, UP0, pitch_rate(q, p, kd), wdd, vdd, phdd, s_th, c_th, kL,
                                              kd.rho, kd.ba[p], xA)
                pya = pya + ry
                pza = pza + rz
                qxa = qxa + rx
            py = py + pya
            pz = pz + pza
            qx = qx + qxa
        # Coriolis of the foreshortening in the lag load, p_y = -2 m Omega cb u_dot, u_dot = -int_0^x c(s) ds
        # with c = v'v_dot' + w'w_dot': its integrals int p_y dx and int x p_y dx by exchanging the order of
        # integration
        c = dv * dvdot + dw * dwdot
        cor0 += total(W * (c * kd.Wm0[p]))
        cor1 += total(W * (c * kd.Wm1[p]))
        Fx += total(W * px)
        Fy += total(W * py)
        Fz += total(W * pz)
        Mx += total(W * qx)
        M_out += total(W * (X * pz - w * px))
        M_in += total(W * (X * py - v * px))
        power += total(W * (pya * r))
    Fy = Fy + nl * 2.0 * Om * cb * cor0
    M_in = M_in + nl * 2.0 * Om * cb * cor1
    # moment-curvature at the root
    th0 = theta + kd.root_twist
    s0 = math.sin(th0)
    c0 = math.cos(th0)
    dEI = kd.root_EI_lag - kd.root_EI_flap
    EIyy = kd.root_EI_flap + dEI * s0 * s0
    EIzz = kd.root_EI_lag - dEI * s0 * s0
    EIyz = dEI * s0 * c0
    w2 = 0.0
    v2 = 0.0
    f1 = 0.0
    for j in range(N):
        w2 += q[j] * kd.d2eta0[j]
        v2 += q[N + j] * kd.d2gam0[j]
        f1 += q[2 * N + j] * kd.dphs0[j]
    w2 = l * w2
    v2 = -l * v2
    Tx = kd.root_tension * kd.root_x_II
    # hub frame (ground X, Y, Z): the root force and the root moment plus e1 x F about the hub centre
    FX, FY, FZ = blade_to_ground(Fx, Fy, Fz, cp, sp, cb, sb)
    MX, MY, MZ = blade_to_ground(Mx, -M_out, M_in, cp, sp, cb, sb)  # the root moment vector of the loads
    rX = kd.hub_offset * cp
    rY = kd.hub_offset * sp
    out[Output.tip_flap] = l * _tip(q, 0, N)
    out[Output.tip_lag] = l * _tip(q, N, N)
    out[Output.tip_torsion] = _tip(q, 2 * N, N)
    out[Output.root_Fx] = Fx
    out[Output.root_Fy] = Fy
    out[Output.root_Fz] = Fz
    out[Output.root_Mx] = Mx
    out[Output.root_M_out] = M_out
    out[Output.root_M_in] = M_in
    out[Output.mc_M_out] = EIyy * w2 + EIyz * v2 - Tx * s0
    out[Output.mc_M_in] = EIzz * v2 + EIyz * w2 - Tx * c0
    out[Output.mc_Mx] = kd.root_GJ * f1
    out[Output.hub_FX] = FX
    out[Output.hub_FY] = FY
    out[Output.hub_FZ] = FZ
    out[Output.hub_MX] = MX + rY * FZ
    out[Output.hub_MY] = MY - rX * FZ
    out[Output.hub_MZ] = MZ + rX * FY - rY * FX
    out[Output.azimuth] = psi % (2.0 * math.pi)
    out[Output.aero_power] = Om * power


@kernel
def _tip(q, start, N):
    """One DOF's tip value: the sum of its modal coordinates (tip value 1 of every mode)."""
    s = 0.0
    for j in range(N):
        s += q[start + j]
    return s
