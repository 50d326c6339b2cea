"""The rotor on its tower compiled (``blade_sim.rotor``): the coupled right-hand side z' and its Jacobian dz'/dz at
(psi, z) for all blades in one call, and the fourth-order Magnus steps of the linear and linearized monodromies on
them (as ``blade_sim.integrators.magnus_linear`` and ``magnus_linearized`` for one blade).

The state, the algebraic loop in the hub acceleration and the Jacobian's chain rule: docs/rotor.md. Every blade
term is the model's compiled code called per blade at its azimuth psi + 2 pi b / B: ``rhs_into`` and
``outputs_into`` (``blade_loads``: the rates and the hub forces) and ``rhs_jac``; nothing of the blade equations
is written here. ``tower`` is the (3, 2) array of the rows mass, stiffness, damping (``blade_sim.tower.Tower``) and
the columns fore-aft, side-side; u0 the operating point's input vector (its time and hub inputs are set per call).
In plain Python (``blade_sim.model.jit.plain``) the same functions run on the plain model kernels.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .integrators import GAUSS_NODES, _linear_parts, _mm, _omega, _omega_of, expm
from .model.jit import kernel
from .model.kernel import RIGID, inverse_mass, rhs_into, rigid_aero_into
from .model.outputs import outputs_into
from .model.signals import OUTPUTS, Input, Output

__all__ = ["H_VEL", "blade_loads", "coupled_affine", "coupled_rhs", "coupled_jacobian", "magnus_linear",
           "magnus_linearized"]

H_VEL = 0.02  # m/s: the step of the fourth-order difference in the hub velocity
_C1, _C2 = GAUSS_NODES
_N_OUT = len(OUTPUTS)


class Work(NamedTuple):
    """The arrays of one blade evaluation: the input vector u, the inverse mass Mi (``inverse_mass``), the work
    space of ``rhs_into`` (Fw, R) and of ``outputs_into`` (o), the rates qd, the hub forces H, a blade state q."""

    u: np.ndarray
    Mi: np.ndarray
    Fw: np.ndarray
    R: np.ndarray
    o: np.ndarray
    qd: np.ndarray
    H: np.ndarray
    q: np.ndarray


@kernel
def workspace(u0, nb, kd):
    u = u0.copy()
    return Work(u, inverse_mass(u, kd), np.empty((nb // 2, 2)), np.empty((kd.xa.shape[0], RIGID)), np.empty(_N_OUT),
                np.empty(nb), np.empty(2), np.empty(nb))


@kernel(inline=False, nrt=False)
def blade_loads(psi, q, u, nl, kd, Mi, Fw, R, o, qd, H, rigid):
    """One blade at azimuth psi, state q, inputs u: its rates q' into qd and its hub forces (F_fa, F_ss) =
    (hub_FZ, hub_FY), N, into H: the model's ``rhs`` and ``outputs`` (Mi = ``inverse_mass``; Fw, R, o work space;
    ``rigid`` False: R holds ``rigid_aero_into`` at (psi, u) already, as for the states of one difference)."""
    if kd.aero and rigid:
        rigid_aero_into(psi, u, kd, R)
    rhs_into(psi, q, u, nl, kd, Fw, Mi, R, qd)
    outputs_into(psi, q, qd, u, nl, kd, o)
    H[0] = o[Output.hub_FZ]
    H[1] = o[Output.hub_FY]


@kernel
def _loads(psi, q, nl, kd, w, rigid=True):
    """``blade_loads`` at the inputs w.u into w.qd, w.H."""
    blade_loads(psi, q, w.u, nl, kd, w.Mi, w.Fw, w.R, w.o, w.qd, w.H, rigid)


@kernel
def _hub_inputs(u, t, v_fa, v_ss, a_fa, a_ss):
    """The input vector of a blade evaluation: the time t (s), the hub velocities and accelerations."""
    u[Input.t] = t
    u[Input.hub_vel_fa] = v_fa
    u[Input.hub_vel_ss] = v_ss
    u[Input.hub_acc_fa] = a_fa
    u[Input.hub_acc_ss] = a_ss


@kernel
def _blade_state(z, b, w):
    """Blade b's state (a copy of its part of z) into w.q."""
    nb = w.q.shape[0]
    for i in range(nb):
        w.q[i] = z[b * nb + i]


@kernel
def _affine(psi, z, nl, B, tower, kd, w, QD0, DR, D):
    """The loop's affine parts: per blade b its rates QD0[b] at a = 0 and their derivatives DR[b] (nb, 2) in the hub
    acceleration a, and D = sum_b dF_b/da (2, 2) of the hub forces (exact differences: they are affine in a);
    returns the a (2,) of (diag(m) - D) a = F0 - k x - c v."""
    nb = QD0.shape[1]
    ix = B * nb
    t = psi / kd.Omega
    v_fa, v_ss = z[ix + 2], z[ix + 3]
    F0 = np.zeros(2)
    D[:, :] = 0.0
    for b in range(B):
        pb = psi + 2.0 * math.pi * b / B
        _blade_state(z, b, w)
        _hub_inputs(w.u, t, v_fa, v_ss, 0.0, 0.0)
        _loads(pb, w.q, nl, kd, w)
        H0 = w.H.copy()
        QD0[b] = w.qd
        for d in range(2):
            _hub_inputs(w.u, t, v_fa, v_ss, 1.0 if d == 0 else 0.0, 1.0 if d == 1 else 0.0)
            _loads(pb, w.q, nl, kd, w)
            for i in range(nb):
                DR[b, i, d] = w.qd[i] - QD0[b, i]
            for r in range(2):
                D[r, d] += w.H[r] - H0[r]
        F0 += H0
    rhs = F0 - tower[1] * z[ix:ix + 2] - tower[2] * z[ix + 2:ix + 4]
    return np.linalg.solve(np.diag(tower[0]) - D, rhs)


@kernel
def _rates(a, B, QD0, DR, out):
    """The blades' rates at the solved a: q_b' = QD0[b] + DR[b] a."""
    nb = QD0.shape[1]
    for b in range(B):
        for i in range(nb):
            out[b * nb + i] = QD0[b, i] + (DR[b, i, 0] * a[0] + DR[b, i, 1] * a[1])


@kernel
def _tower_rates(z, a, ix, Om, out):
    """The tower's rates x' = v / Omega, v' = a / Omega."""
    out[ix] = z[ix + 2] / Om
    out[ix + 1] = z[ix + 3] / Om
    out[ix + 2] = a[0] / Om
    out[ix + 3] = a[1] / Om


@kernel(inline=False)
def coupled_affine(psi, z, nl, B, u0, tower, kd, QD0, DR, D):
    """``_affine`` (QD0 (B, nb), DR (B, nb, 2), D (2, 2) filled); returns the solved hub acceleration a (2,)."""
    return _affine(psi, z, nl, B, tower, kd, workspace(u0, QD0.shape[1], kd), QD0, DR, D)


@kernel(inline=False)
def coupled_rhs(psi, z, nl, B, u0, tower, kd, out):
    """z' (d/dpsi) of the coupled system into out (nl = 1: the blades' nonlinear model, 0: their linear one)."""
    nb = (z.shape[0] - 4) // B
    QD0 = np.empty((B, nb))
    DR = np.empty((B, nb, 2))
    D = np.empty((2, 2))
    a = _affine(psi, z, nl, B, tower, kd, workspace(u0, nb, kd), QD0, DR, D)
    _rates(a, B, QD0, DR, out)
    _tower_rates(z, a, B * nb, kd.Omega, out)


@kernel(inline=False)
def coupled_jacobian(psi, z, nl, B, u0, tower, kd, out, J):
    """z' into out and its Jacobian dz'/dz into J (n, n) (docs/rotor.md). Per blade at the solved a: the rates and
    hub forces in the blade state by central differences with unit steps (exact: quadratic in it at fixed inputs;
    forward ones for the linear model, nl = 0, which is affine in it), in the hub velocity by a fourth-order central
    difference (step H_VEL), in a exactly (affine); then da/dz = (diag(m) - D)^-1 (dF/dz at fixed a - [k, c])."""
    n = z.shape[0]
    nb = (n - 4) // B
    ix = B * nb
    Om = kd.Omega
    t = psi / Om
    w = workspace(u0, nb, kd)
    QD0 = np.empty((B, nb))
    DR = np.empty((B, nb, 2))
    D = np.empty((2, 2))
    a = _affine(psi, z, nl, B, tower, kd, w, QD0, DR, D)
    v_fa, v_ss = z[ix + 2], z[ix + 3]
    J[:, :] = 0.0
    dF = np.zeros((2, n))  # dF/dz at fixed a
    for d in range(2):
        dF[d, ix + d] -= tower[1, d]
        dF[d, ix + 2 + d] -= tower[2, d]
    qp = np.empty(nb)  # the rates and hub forces at the forward state of a difference
    Hp = np.empty(2)
    qs = np.empty((4, nb))  # ... and at the four hub velocities of a difference
    Hs = np.empty((4, 2))
    for b in range(B):
        pb = psi + 2.0 * math.pi * b / B
        o = b * nb
        _blade_state(z, b, w)
        _hub_inputs(w.u, t, v_fa, v_ss, a[0], a[1])
        if nl == 0.0:  # the base of the forward differences
            _loads(pb, w.q, nl, kd, w)
            qs[0] = w.qd
            Hs[0] = w.H
        elif kd.aero:  # the rigid blade's aerodynamics at these inputs, for every state of the differences
            rigid_aero_into(pb, w.u, kd, w.R)
        for j in range(nb):
            qj = w.q[j]
            w.q[j] = qj + 1.0
            _loads(pb, w.q, nl, kd, w, False)
            if nl == 0.0:
                w.q[j] = qj
                for i in range(nb):
                    J[o + i, o + j] = w.qd[i] - qs[0, i]
                for r in range(2):
                    dF[r, o + j] += w.H[r] - Hs[0, r]
            else:
                qp[:] = w.qd
                Hp[:] = w.H
                w.q[j] = qj - 1.0
                _loads(pb, w.q, nl, kd, w, False)
                w.q[j] = qj
                for i in range(nb):
                    J[o + i, o + j] = 0.5 * (qp[i] - w.qd[i])
                for r in range(2):
                    dF[r, o + j] += 0.5 * (Hp[r] - w.H[r])
        for d in range(2):  # hub velocity: (8 (f(h) - f(-h)) - (f(2h) - f(-2h))) / (12 h)
            for s in range(4):
                dv = (1.0 if s < 2 else 2.0) * (1.0 if s % 2 == 0 else -1.0) * H_VEL
                _hub_inputs(w.u, t, v_fa + (dv if d == 0 else 0.0), v_ss + (dv if d == 1 else 0.0), a[0], a[1])
                _loads(pb, w.q, nl, kd, w)
                qs[s] = w.qd
                Hs[s] = w.H
            for i in range(nb):
                J[o + i, ix + 2 + d] = (8.0 * (qs[0, i] - qs[1, i]) - (qs[2, i] - qs[3, i])) / (12.0 * H_VEL)
            for r in range(2):
                dF[r, ix + 2 + d] += (8.0 * (Hs[0, r] - Hs[1, r]) - (Hs[2, r] - Hs[3, r])) / (12.0 * H_VEL)
    da = np.linalg.solve(np.diag(tower[0]) - D, dF)  # (2, n)
    for b in range(B):
        for i in range(nb):
            for k in range(n):
                J[b * nb + i, k] += DR[b, i, 0] * da[0, k] + DR[b, i, 1] * da[1, k]
    _rates(a, B, QD0, DR, out)
    J[ix, ix + 2] = 1.0 / Om
    J[ix + 1, ix + 3] = 1.0 / Om
    for k in range(n):
        J[ix + 2, k] = da[0, k] / Om
        J[ix + 3, k] = da[1, k] / Om
    _tower_rates(z, a, ix, Om, out)


@kernel(inline=False)
def magnus_linear(mesh, B, u0, tower, kd, stages):
    """One revolution of the linear coupled system z' = G0(psi) + A0(psi) z (docs/rotor.md) in the augmented form
    y = [z, 1], y' = [[A0, G0], [0, 0]] y, by fourth-order Magnus steps on the mesh. Returns the augmented monodromy
    (n + 1, n + 1) (Phi and the forced response from rest z_p in its last column), the propagators of every step
    from its start to its two Gauss points and to its end (steps, 3, n + 1, n + 1; only the end's unless
    ``stages``), and int tr A0 dpsi (Gauss rule)."""
    n = B * 6 * kd.n_modes + 4
    ns = mesh.shape[0] - 1
    M = np.eye(n + 1)
    sub = np.zeros((ns, 3, n + 1, n + 1))
    A1 = np.zeros((n + 1, n + 1))
    A2 = np.zeros((n + 1, n + 1))
    A0 = np.empty((n, n))
    G0 = np.empty(n)
    zero = np.zeros(n)
    trace = 0.0
    for k in range(ns):
        a = mesh[k]
        h = mesh[k + 1] - a
        for g in range(2):
            coupled_jacobian(a + (_C1 if g == 0 else _C2) * h, zero, 0.0, B, u0, tower, kd, G0, A0)
            A = A1 if g == 0 else A2
            for i in range(n):
                A[i, n] = G0[i]
                trace += 0.5 * h * A0[i, i]
                for j in range(n):
                    A[i, j] = A0[i, j]
        a_, b_, c_ = _linear_parts(A1, A2, h)
        if stages:
            sub[k, 0] = expm(_omega_of(a_, b_, c_, _C1 * h))
            sub[k, 1] = expm(_omega_of(a_, b_, c_, _C2 * h))
        sub[k, 2] = expm(_omega_of(a_, b_, c_, h))
        M = _mm(sub[k, 2], M)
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
    y = y0.copy()
    trace = 0.0
    for k in range(ns):
        a = mesh[k]
        h = mesh[k + 1] - a
        for g in range(2):
            zg = np.dot(sub[k, g], y)[:n].copy()
            coupled_jacobian(a + (_C1 if g == 0 else _C2) * h, zg, 1.0, B, u0, tower, kd, out, A1 if g == 0 else A2)
        for i in range(n):
            trace += 0.5 * h * (A1[i, i] + A2[i, i])
        Phi = _mm(expm(_omega(A1, A2, h, h)), Phi)
        y = np.dot(sub[k, 2], y)
    return Phi, trace
