"""Outputs of a blade state: tip deflections, root loads by force summation and by moment-curvature, power.

Force summation integrates the blade's distributed loads (the terms the equations of motion keep: inertial with the
accelerations of the state, gravity, hub motion, aerodynamic; plus the centrifugal axial load of the flap
deflection under precone, -m Omega^2 w sin(bp) cos(bp), which the equations drop from the tension as third order
but which is a first-order part of the hub force) over the span:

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

from .aero import strip as _strip
from .equations import (_U_AFA, _U_ALPHA, _U_ASS, _U_THETA, _S_A, _S_AERO, _S_BETA, _S_CD0, _S_G, _S_H, _S_L, _S_N,
                        _S_OMEGA, _S_RHO, _S_TAYLOR, _inflow, _section_elastic, _section_rigid, numba, with_globals)

if numba is not None:
    from .equations import _inflow_jit, _section_elastic_jit, _section_rigid_jit, _strip_jit

__all__ = ["OUTPUT_NAMES", "OUTPUT_UNITS", "outputs"]

OUTPUT_NAMES = (
    "tip_flap", "tip_lag", "tip_torsion",
    "root_Fx", "root_Fy", "root_Fz", "root_Mx", "root_M_out", "root_M_in",
    "mc_M_out", "mc_M_in", "mc_Mx",
    "hub_FX", "hub_FY", "hub_FZ", "hub_MX", "hub_MY", "hub_MZ",
    "azimuth", "aero_power",
)
OUTPUT_UNITS = (
    "m", "m", "rad",
    "N", "N", "N", "N m", "N m", "N m",
    "N m", "N m", "N m",
    "N", "N", "N", "N m", "N m", "N m",
    "rad", "W",
)
# tip_lag is positive against the rotation (the paper's h); root forces in the blade frame; hub loads in the
# ground frame X down, Y side-side, Z fore-aft (downwind).


def _outputs(psi, q, qd, u, nl, kd):
    """The OUTPUT_NAMES vector for state q with q' = qd (from the equations), inputs u (see module docstring).

    One pass over the spanwise points with scalar sums (no array temporaries): the same function runs as plain
    Python without numba and compiles with numba (about 1 us a sample there)."""
    sc = kd.sc
    N = int(sc[_S_N])
    n3 = 3 * N
    l = sc[_S_L]
    Om = sc[_S_OMEGA]
    beta = sc[_S_BETA]
    cb = math.cos(beta)
    sb = math.sin(beta)
    cp = math.cos(psi)
    sp = math.sin(psi)
    # field accelerations (gravity m g X and -a_hub) per unit mass, blade frame, m/s^2
    g = sc[_S_G] * Om * Om * l
    afa = u[_U_AFA]
    ass = u[_U_ASS]
    ax = g * cp * cb - ass * sp * cb - afa * sb
    ay = -g * sp - ass * cp
    az = -g * cp * sb + ass * sp * sb - afa * cb
    theta = u[_U_THETA]
    sth = math.sin(theta)
    cth = math.cos(theta)
    aero = sc[_S_AERO] != 0.0
    VmB, dx, dy, dz, Ux, Uy, Uz = _inflow(psi, u, sc, kd.gust)
    alpha = u[_U_ALPHA]
    H = sc[_S_H]
    taylor = sc[_S_TAYLOR]
    rhoa = sc[_S_RHO] * sc[_S_A]
    rhocd = sc[_S_RHO] * sc[_S_CD0]
    OOl = Om * Om * l
    Fx = 0.0
    Fy = 0.0
    Fz = 0.0
    Mx = 0.0
    M_out = 0.0
    M_in = 0.0
    cor0 = 0.0
    cor1 = 0.0
    power = 0.0
    for p in range(kd.xa.shape[0]):
        # the deflections at the point: w, v, phi, their rates, accelerations and slopes
        w = 0.0
        dw = 0.0
        wdot = 0.0
        dwdot = 0.0
        wdd = 0.0
        v = 0.0
        dv = 0.0
        vdot = 0.0
        dvdot = 0.0
        vdd = 0.0
        ph = 0.0
        phdd = 0.0
        for j in range(N):
            e = kd.eta[j, p]
            de = kd.deta[j, p]
            ga = kd.gam[j, p]
            dg = kd.dgam[j, p]
            f = kd.phs[j, p]
            w += q[j] * e
            dw += q[j] * de
            wdot += q[n3 + j] * e
            dwdot += q[n3 + j] * de
            wdd += qd[n3 + j] * e
            v += q[N + j] * ga
            dv += q[N + j] * dg
            vdot += q[n3 + N + j] * ga
            dvdot += q[n3 + N + j] * dg
            vdd += qd[n3 + N + j] * ga
            ph += q[2 * N + j] * f
            phdd += qd[n3 + 2 * N + j] * f
        w = l * w
        v = -l * v
        wdot = Om * l * wdot
        vdot = -Om * l * vdot
        wdd = OOl * wdd
        vdd = -OOl * vdd
        phdd = Om * Om * phdd
        dw = l * dw
        dv = -l * dv
        dwdot = Om * l * dwdot
        dvdot = -Om * l * dvdot
        X = kd.xa[p]
        W = kd.wa[p]
        m = kd.ma[p]
        r = kd.ra[p]
        th = theta + kd.tw[p]
        px = m * (Om * Om * (r - w * sb) * cb + nl * 2.0 * Om * vdot * cb + ax)
        py = -m * (vdd - Om * Om * v - 2.0 * Om * wdot * sb) + m * ay
        pz = -m * (wdd + 2.0 * Om * vdot * sb + Om * Om * r * sb - Om * Om * w * sb * sb) + m * az
        qx = -m * kd.kma[p] * phdd - m * kd.kka[p] * (Om * cb) ** 2 * (0.5 * math.sin(2.0 * th)
                                                                         + ph * math.cos(2.0 * th))
        pya = 0.0
        if aero:  # the section velocities and loads of the equations of motion (blade_sim.equations, A1-A2)
            Vx, UT0, UP0, s_th, c_th = _section_rigid(p, kd, VmB, dx, dy, dz, Ux, Uy, Uz, cp, alpha, H, taylor, Om,
                                                      sth, cth)
            dUT, dUP, _ = _section_elastic(q, p, kd, N, l, Om, sb, Vx)
            ba = kd.ba[p]
            pya, pza, qxa = _strip(UT0, UP0, dUT, dUP, ph, s_th, c_th, rhoa * ba, rhocd * ba, kd.xA[p], nl)
            py = py + pya
            pz = pz + pza
            qx = qx + qxa
        # Coriolis of the foreshortening in the lag load, p_y = -2 m Omega cb u_dot, u_dot = -int_0^x c(s) ds
        # with c = v'v_dot' + w'w_dot': its integrals int p_y dx and int x p_y dx by exchanging the order of
        # integration
        c = dv * dvdot + dw * dwdot
        cor0 += W * (c * kd.Wm0[p])
        cor1 += W * (c * kd.Wm1[p])
        Fx += W * px
        Fy += W * py
        Fz += W * pz
        Mx += W * qx
        M_out += W * (X * pz - w * px)
        M_in += W * (X * py - v * px)
        power += W * (pya * r)
    Fy = Fy + nl * 2.0 * Om * cb * cor0
    M_in = M_in + nl * 2.0 * Om * cb * cor1
    power = Om * power
    # moment-curvature at the root
    rt = kd.root
    th0 = theta + rt[3]
    s0 = math.sin(th0)
    c0 = math.cos(th0)
    dEI = rt[1] - rt[0]
    EIyy = rt[0] + dEI * s0 * s0
    EIzz = rt[1] - dEI * s0 * s0
    EIyz = dEI * s0 * c0
    w2 = 0.0
    v2 = 0.0
    f1 = 0.0
    tf = 0.0
    tl = 0.0
    tt = 0.0
    for j in range(N):
        w2 += q[j] * kd.d2eta0[j]
        v2 += q[N + j] * kd.d2gam0[j]
        f1 += q[2 * N + j] * kd.dphs0[j]
        tf += q[j]
        tl += q[N + j]
        tt += q[2 * N + j]
    w2 = l * w2
    v2 = -l * v2
    mc_out = EIyy * w2 + EIyz * v2 - rt[5] * rt[4] * s0
    mc_in = EIzz * v2 + EIyz * w2 - rt[5] * rt[4] * c0
    mc_x = rt[2] * f1
    # hub frame (ground X, Y, Z): blade-frame vector -> ground, and the moment about the hub centre
    FX = Fx * cp * cb - Fy * sp - Fz * cp * sb
    FY = Fx * sp * cb + Fy * cp - Fz * sp * sb
    FZ = Fx * sb + Fz * cb
    mx, my, mz = Mx, -M_out, M_in  # root moment vector of the loads in the blade frame
    MX = mx * cp * cb - my * sp - mz * cp * sb
    MY = mx * sp * cb + my * cp - mz * sp * sb
    MZ = mx * sb + mz * cb
    e1 = kd.ra[0] - kd.xa[0] * cb
    rX = e1 * cp
    rY = e1 * sp
    MX = MX + rY * FZ
    MY = MY - rX * FZ
    MZ = MZ + rX * FY - rY * FX
    out = np.empty(20)
    out[0] = l * tf
    out[1] = l * tl
    out[2] = tt
    out[3] = Fx
    out[4] = Fy
    out[5] = Fz
    out[6] = Mx
    out[7] = M_out
    out[8] = M_in
    out[9] = mc_out
    out[10] = mc_in
    out[11] = mc_x
    out[12] = FX
    out[13] = FY
    out[14] = FZ
    out[15] = MX
    out[16] = MY
    out[17] = MZ
    out[18] = psi % (2.0 * math.pi)
    out[19] = power
    return out


if numba is not None:
    # the per-point helpers inlined (as in the compiled kernel); _outputs_inline for the compiled integrators, which
    # would pay reference counting on every array of the kernel data at a call boundary
    _bound = dict(_inflow=_inflow_jit, _strip=_strip_jit, _section_rigid=_section_rigid_jit,
                  _section_elastic=_section_elastic_jit)
    _outputs_jit = numba.njit(cache=True)(with_globals(_outputs, **_bound))
    _outputs_inline = numba.njit(cache=True, inline="always")(with_globals(_outputs, **_bound))
else:  # pragma: no cover
    _outputs_jit = _outputs_inline = _outputs


def outputs(model, psi: float, q: np.ndarray, inputs, t: float | None = None, linear: bool = False) -> dict:
    """The outputs of one state as a dict {name: value} in SI units (see OUTPUT_NAMES, OUTPUT_UNITS)."""
    u = model._u(inputs, psi, t)
    nl = 0.0 if linear else 1.0
    qd = model._call(psi, q, u, nl)
    f = _outputs_jit if model.jit else _outputs
    vals = f(float(psi), np.ascontiguousarray(q, dtype=float), qd, u, nl, model.data)
    return dict(zip(OUTPUT_NAMES, map(float, vals)))
