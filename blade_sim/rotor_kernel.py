"""The rotor on its tower compiled (``blade_sim.rotor``): the coupled right-hand side z' and its Jacobian dz'/dz at
(psi, z) for all blades in one call, and the fourth-order Magnus steps of the linear and linearized monodromies on
them (as ``blade_sim.integrators.magnus_linear`` and ``magnus_linearized`` for one blade).

The state, the algebraic loop in the hub acceleration and the Jacobian's chain rule: docs/rotor.md. Every blade
term is the model's compiled code, its right-hand side and outputs (``rhs_into``, ``outputs_into``), called per
blade at its azimuth psi + 2 pi b / B in one place (``blade_evaluations``: a table of evaluations per call, the
model's code inlined once); nothing of the blade equations is written here. ``tower`` is the (3, 2) array of the
rows mass, stiffness, damping (``blade_sim.tower.Tower``) and the columns fore-aft, side-side; u0 the operating
point's input vector (its time and hub inputs are set per evaluation). In plain Python
(``blade_sim.model.jit.plain``) the same functions run on the plain model kernels.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .integrators import augment_into, gauss_point, magnus_advance, magnus_stages_into, magnus_workspace, small_matmul
from .model.jit import kernel
from .model.kernel import RIGID, inverse_mass, rigid_aero_into
from .model.kernel import rhs_into as blade_rhs_into
from .model.outputs import outputs_into
from .model.signals import OUTPUTS, Input, Output

__all__ = ["H_VEL", "Work", "workspace", "blade_evaluations", "rhs_into", "jacobian_into", "coupled_affine",
           "coupled_rhs", "coupled_jacobian", "magnus_linear", "magnus_linearized"]

H_VEL = 0.02  # m/s: the step of the fourth-order difference in the hub velocity
_N_OUT = len(OUTPUTS)
_FOURTH = (1.0, -1.0, 2.0, -2.0)  # the hub-velocity steps of the fourth-order difference, in H_VEL


class Work(NamedTuple):
    """The arrays of the coupled system at one (psi, z).

    One blade evaluation: the input vector u, the inverse mass Mi (``inverse_mass``), the work space of the model's
    ``rhs_into`` (Fw, R) and ``outputs_into`` (o), the blade state q. The evaluation tables (``blade_evaluations``;
    rows: state index or -1, its step, the hub-velocity and hub-acceleration steps): EA the affine loop's (a = 0
    and the unit accelerations), EC the Jacobian's central differences in the state and in the hub velocity, EF the
    same with forward differences in the state (the linear model); their rates QE (rows, nb) and hub forces HE
    (rows, 2). Per blade b: rates QD0[b] and hub forces H0[b] at a = 0 and their derivatives DR[b] (nb, 2),
    DH[b] (2, 2) in a. F0, D their sums over the blades; S = diag(m) - D; the solved a; dF/dz at fixed a (2, n)."""

    u: np.ndarray
    Mi: np.ndarray
    Fw: np.ndarray
    R: np.ndarray
    o: np.ndarray
    q: np.ndarray
    EA: np.ndarray
    EC: np.ndarray
    EF: np.ndarray
    QE: np.ndarray
    HE: np.ndarray
    QD0: np.ndarray
    H0: np.ndarray
    DR: np.ndarray
    DH: np.ndarray
    F0: np.ndarray
    D: np.ndarray
    S: np.ndarray
    a: np.ndarray
    dF: np.ndarray


@kernel
def _table(nb, states, central, velocity, accelerations):
    """An evaluation table: with ``states`` the unit steps in each state (+1 then -1 when ``central``), with
    ``velocity`` the four steps of ``_FOURTH`` in each hub velocity, with ``accelerations`` the base and the unit
    accelerations."""
    rows = (nb * (2 if central else 1) if states else 0) + (8 if velocity else 0) + (3 if accelerations else 0)
    E = np.zeros((rows, 6))
    E[:, 0] = -1.0
    r = 0
    if accelerations:
        E[1, 4] = 1.0
        E[2, 5] = 1.0
        r = 3
    if states:
        for j in range(nb):
            for k in range(2 if central else 1):
                E[r, 0] = j
                E[r, 1] = 1.0 if k == 0 else -1.0
                r += 1
    if velocity:
        for d in range(2):
            for s in _FOURTH:
                E[r, 2 + d] = s * H_VEL
                r += 1
    return E


@kernel
def workspace(u0, B, nb, kd):
    """The ``Work`` of B blades of nb states each (u a copy of u0)."""
    u = u0.copy()
    EC = _table(nb, True, True, True, False)
    return Work(u, inverse_mass(u, kd), np.empty((nb // 2, 2)), np.empty((kd.xa.shape[0], RIGID)), np.empty(_N_OUT),
                np.empty(nb), _table(nb, False, False, False, True), EC, _table(nb, True, False, True, False),
                np.empty((EC.shape[0], nb)), np.empty((EC.shape[0], 2)), np.empty((B, nb)), np.empty((B, 2)),
                np.empty((B, nb, 2)), np.empty((B, 2, 2)), np.empty(2), np.empty((2, 2)), np.empty((2, 2)),
                np.empty(2), np.empty((2, B * nb + 4)))


@kernel
def _hub_inputs(u, t, v_fa, v_ss, a_fa, a_ss):
    """Set the input vector's time t (s), hub velocities and hub accelerations; whether they changed."""
    changed = (u[Input.t] != t or u[Input.hub_vel_fa] != v_fa or u[Input.hub_vel_ss] != v_ss
               or u[Input.hub_acc_fa] != a_fa or u[Input.hub_acc_ss] != a_ss)
    u[Input.t] = t
    u[Input.hub_vel_fa] = v_fa
    u[Input.hub_vel_ss] = v_ss
    u[Input.hub_acc_fa] = a_fa
    u[Input.hub_acc_ss] = a_ss
    return changed


@kernel(inline=False, nrt=False)
def blade_evaluations(psi, z, b, nl, kd, w, E, a_fa, a_ss):
    """Blade b of z at azimuth psi (the coupled system's azimuth; the blade's is psi + 2 pi b / B) for each row e
    of the table E: its rates q' into w.QE[e] and its hub forces (F_fa, F_ss) = (hub_FZ, hub_FY), N, into w.HE[e]
    (the model's ``rhs_into`` and ``outputs_into``, their only call), with the blade state plus E[e, 1] in its
    entry E[e, 0] (none when negative), the hub velocities of z plus E[e, 2:4] and the accelerations (a_fa, a_ss)
    plus E[e, 4:6]; the rigid blade's aerodynamics (``rigid_aero_into``) only when the inputs change."""
    nb = w.q.shape[0]
    B = (z.shape[0] - 4) // nb
    ix = B * nb
    pb = psi + 2.0 * math.pi * b / B
    t = psi / kd.Omega
    u = w.u
    for e in range(E.shape[0]):
        for i in range(nb):
            w.q[i] = z[b * nb + i]
        j = int(E[e, 0])
        if j >= 0:
            w.q[j] = w.q[j] + E[e, 1]
        changed = _hub_inputs(u, t, z[ix + 2] + E[e, 2], z[ix + 3] + E[e, 3], a_fa + E[e, 4], a_ss + E[e, 5])
        if kd.aero and (changed or e == 0):
            rigid_aero_into(pb, u, kd, w.R)
        blade_rhs_into(pb, w.q, u, nl, kd, w.Fw, w.Mi, w.R, w.QE[e])
        outputs_into(pb, w.q, w.QE[e], u, nl, kd, w.o)
        w.HE[e, 0] = w.o[Output.hub_FZ]
        w.HE[e, 1] = w.o[Output.hub_FY]


@kernel
def _solve2(S, Y):
    """Y (2, k) := S^-1 Y in place for the 2 x 2 S (Cramer's rule: S is diag(m) - D, the tower's modal masses plus
    the blades', far from singular)."""
    det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
    for k in range(Y.shape[1]):
        y0 = Y[0, k]
        y1 = Y[1, k]
        Y[0, k] = (S[1, 1] * y0 - S[0, 1] * y1) / det
        Y[1, k] = (S[0, 0] * y1 - S[1, 0] * y0) / det


@kernel
def _affine(psi, z, nl, B, tower, kd, w):
    """The loop's affine parts into w: per blade b its rates QD0[b] and hub forces H0[b] at a = 0 and their
    derivatives DR[b], DH[b] in the hub acceleration a (exact differences: they are affine in a), F0 and D their
    sums over the blades; then the a (w.a) of (diag(m) - D) a = F0 - k x - c v (w.S = diag(m) - D)."""
    nb = w.q.shape[0]
    ix = B * nb
    w.F0[:] = 0.0
    w.D[:, :] = 0.0
    for b in range(B):
        blade_evaluations(psi, z, b, nl, kd, w, w.EA, 0.0, 0.0)
        for i in range(nb):
            w.QD0[b, i] = w.QE[0, i]
            for d in range(2):
                w.DR[b, i, d] = w.QE[1 + d, i] - w.QE[0, i]
        for r in range(2):
            w.H0[b, r] = w.HE[0, r]
            for d in range(2):
                w.DH[b, r, d] = w.HE[1 + d, r] - w.HE[0, r]
                w.D[r, d] += w.DH[b, r, d]
            w.F0[r] += w.H0[b, r]
    for r in range(2):
        w.a[r] = w.F0[r] - tower[1, r] * z[ix + r] - tower[2, r] * z[ix + 2 + r]
        for d in range(2):
            w.S[r, d] = (tower[0, r] if r == d else 0.0) - w.D[r, d]
    _solve2(w.S, w.a.reshape((2, 1)))


@kernel
def _rates(z, B, kd, w, out):
    """z' at the solved a: q_b' = QD0[b] + DR[b] a, x' = v / Omega, v' = a / Omega."""
    nb = w.q.shape[0]
    ix = B * nb
    a = w.a
    for b in range(B):
        for i in range(nb):
            out[b * nb + i] = w.QD0[b, i] + (w.DR[b, i, 0] * a[0] + w.DR[b, i, 1] * a[1])
    Om = kd.Omega
    out[ix] = z[ix + 2] / Om
    out[ix + 1] = z[ix + 3] / Om
    out[ix + 2] = a[0] / Om
    out[ix + 3] = a[1] / Om


@kernel(inline=False, nrt=False)
def rhs_into(psi, z, nl, B, tower, kd, w, out):
    """z' (d/dpsi) of the coupled system into out (nl = 1: the blades' nonlinear model, 0: their linear one), with
    the work space w (``workspace``)."""
    _affine(psi, z, nl, B, tower, kd, w)
    _rates(z, B, kd, w, out)


@kernel(inline=False, nrt=False)
def jacobian_into(psi, z, nl, B, tower, kd, w, out, J):
    """z' into out and its Jacobian dz'/dz into J (n, n) (docs/rotor.md), with the work space w. Per blade at the
    solved a: the rates and hub forces in the blade state by central differences with unit steps (exact: quadratic in
    it at fixed inputs; forward ones for the linear model, nl = 0, affine in it, from its value at a by the affine
    parts), in the hub velocity by a fourth-order central difference (step H_VEL), in a exactly (affine); then
    da/dz = (diag(m) - D)^-1 (dF/dz at fixed a - [k, c])."""
    n = z.shape[0]
    nb = w.q.shape[0]
    ix = B * nb
    Om = kd.Omega
    _affine(psi, z, nl, B, tower, kd, w)
    a = w.a
    J[:, :] = 0.0
    dF = w.dF  # dF/dz at fixed a
    dF[:, :] = 0.0
    for d in range(2):
        dF[d, ix + d] = -tower[1, d]
        dF[d, ix + 2 + d] = -tower[2, d]
    QE, HE = w.QE, w.HE
    central = nl != 0.0
    for b in range(B):
        o = b * nb
        blade_evaluations(psi, z, b, nl, kd, w, w.EC if central else w.EF, a[0], a[1])
        for j in range(nb):
            if central:
                for i in range(nb):
                    J[o + i, o + j] = 0.5 * (QE[2 * j, i] - QE[2 * j + 1, i])
                for r in range(2):
                    dF[r, o + j] = 0.5 * (HE[2 * j, r] - HE[2 * j + 1, r])
            else:  # from the values at a: QD0 + DR a, H0 + DH a
                for i in range(nb):
                    J[o + i, o + j] = QE[j, i] - (w.QD0[b, i] + (w.DR[b, i, 0] * a[0] + w.DR[b, i, 1] * a[1]))
                for r in range(2):
                    dF[r, o + j] = HE[j, r] - (w.H0[b, r] + (w.DH[b, r, 0] * a[0] + w.DH[b, r, 1] * a[1]))
        e = 2 * nb if central else nb
        for d in range(2):  # hub velocity: (8 (f(h) - f(-h)) - (f(2h) - f(-2h))) / (12 h), rows h, -h, 2h, -2h
            r0 = e + 4 * d
            for i in range(nb):
                J[o + i, ix + 2 + d] = (8.0 * (QE[r0, i] - QE[r0 + 1, i]) - (QE[r0 + 2, i] - QE[r0 + 3, i])) \
                    / (12.0 * H_VEL)
            for r in range(2):
                dF[r, ix + 2 + d] += (8.0 * (HE[r0, r] - HE[r0 + 1, r]) - (HE[r0 + 2, r] - HE[r0 + 3, r])) \
                    / (12.0 * H_VEL)
    _solve2(w.S, dF)  # da/dz (2, n)
    for b in range(B):
        for i in range(nb):
            for k in range(n):
                J[b * nb + i, k] += w.DR[b, i, 0] * dF[0, k] + w.DR[b, i, 1] * dF[1, k]
    J[ix, ix + 2] = 1.0 / Om
    J[ix + 1, ix + 3] = 1.0 / Om
    for k in range(n):
        J[ix + 2, k] = dF[0, k] / Om
        J[ix + 3, k] = dF[1, k] / Om
    _rates(z, B, kd, w, out)


@kernel(inline=False)
def coupled_affine(psi, z, nl, B, u0, tower, kd, QD0, DR, D):
    """``_affine`` at (psi, z) into QD0 (B, nb), DR (B, nb, 2), D (2, 2); returns the solved hub acceleration a."""
    w = workspace(u0, B, QD0.shape[1], kd)
    _affine(psi, z, nl, B, tower, kd, w)
    QD0[:, :] = w.QD0
    DR[:, :, :] = w.DR
    D[:, :] = w.D
    return w.a.copy()


@kernel(inline=False)
def coupled_rhs(psi, z, nl, B, u0, tower, kd, out):
    """``rhs_into`` with its own work space."""
    rhs_into(psi, z, nl, B, tower, kd, workspace(u0, B, (z.shape[0] - 4) // B, kd), out)


@kernel(inline=False)
def coupled_jacobian(psi, z, nl, B, u0, tower, kd, out, J):
    """``jacobian_into`` with its own work space."""
    jacobian_into(psi, z, nl, B, tower, kd, workspace(u0, B, (z.shape[0] - 4) // B, kd), out, J)


@kernel(inline=False)
def magnus_linear(mesh, B, u0, tower, kd, stages):
    """One revolution of the linear coupled system z' = G0(psi) + A0(psi) z (docs/rotor.md) in the augmented form
    y = [z, 1], y' = [[A0, G0], [0, 0]] y, by fourth-order Magnus steps on the mesh. Returns the augmented monodromy
    (n + 1, n + 1) (Phi and the forced response from rest z_p in its last column), the propagators of every step
    from its start to its two Gauss points and to its end (steps, 3, n + 1, n + 1; only the end's unless
    ``stages``), and int tr A0 dpsi (Gauss rule)."""
    n = B * 6 * kd.n_modes + 4
    ns = mesh.shape[0] - 1
    M, sub, A1, A2, zero = magnus_workspace(n, ns)
    A0 = np.empty((n, n))
    G0 = np.empty(n)
    w = workspace(u0, B, 6 * kd.n_modes, kd)
    trace = 0.0
    for k in range(ns):
        for g in range(2):
            ps, h = gauss_point(mesh, k, g)
            jacobian_into(ps, zero, 0.0, B, tower, kd, w, G0, A0)
            trace = augment_into(A1 if g == 0 else A2, A0, G0, h, trace)
        magnus_stages_into(A1, A2, h, sub[k], stages)
        M = small_matmul(sub[k, 2], M)
    return M, sub, trace


@kernel(inline=False)
def magnus_linearized(mesh, B, u0, tower, kd, y0, sub):
    """One revolution of the coupled system linearized about the periodic orbit (Eqs. 30-34): A = dz'/dz of the
    nonlinear system along the orbit, whose states at the Gauss points are the linear system's step propagators
    ``sub`` (``magnus_linear`` with stages) applied to the augmented y0 = [z0, 1] (Eq. 29's orbit). Returns Phi
    (n, n) and int tr A dpsi."""
    n = y0.shape[0] - 1
    ns = mesh.shape[0] - 1
    Phi = np.eye(n)
    A1 = np.empty((n, n))
    A2 = np.empty((n, n))
    out = np.empty(n)
    zg = np.empty(n)
    w = workspace(u0, B, 6 * kd.n_modes, kd)
    y = y0.copy()
    trace = 0.0
    for k in range(ns):
        for g in range(2):
            zg[:] = np.dot(sub[k, g], y)[:n]
            ps, h = gauss_point(mesh, k, g)
            jacobian_into(ps, zg, 1.0, B, tower, kd, w, out, A1 if g == 0 else A2)
        Phi, trace = magnus_advance(A1, A2, h, Phi, trace)
        y = np.dot(sub[k, 2], y)
    return Phi, trace
