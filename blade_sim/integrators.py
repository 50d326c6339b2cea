"""The integrators of the model's equations, on the one right-hand side of ``blade_sim.model.kernel``.

- ``integrate``: fixed steps in psi, inputs held over a call (zero-order hold), outputs every n_out steps and a
  divergence check: the time-domain simulator and the periodic solution. ETDRK4 (the structural part
  ``kernel.stiff_part`` through its exponential and phi functions, the rest by Runge-Kutta: no numerical damping
  of the stiff torsion, equilibria kept exactly) or the classical RK4 (a reference; at 1 deg steps its amplitude
  error at 29.6/rev, ln|R(i omega h)| ~ -(omega h)^6 / 144 a step, damps the torsion by 0.007 in zeta, six times
  its physical rate in the paper's model).
- ``rk4_fundamental``: RK4 of an orbit together with the columns of the fundamental matrix of the linear (Eq. 26)
  or linearized (Eq. 32) system: the independent reference for the monodromy matrices.
- ``magnus_linear``, ``magnus_linearized``: fourth-order Magnus steps (exponentials of the Gauss-point Jacobians,
  exact for constant coefficients, so the 29.6/rev torsion needs no small steps) on a ``mesh`` of one revolution.

All are compiled kernels (``blade_sim.model.jit``); psi in rad, t in s, states in the model's coordinates.
"""

from __future__ import annotations

import math

import numpy as np

from .model.jit import kernel
from .model.kernel import RIGID, inverse_mass, rhs, rhs_into, rhs_jac, rigid_aero_into, stiff_part
from .model.outputs import outputs, outputs_into
from .model.signals import OUTPUTS, Input

__all__ = ["DIVERGENCE_LIMIT", "METHODS", "workspace", "integrate", "step_outputs", "outputs_at", "rk4_fundamental",
           "mesh", "expm", "magnus_linear", "magnus_linearized", "GAUSS_NODES", "small_matmul", "magnus_exponent",
           "magnus_linear_parts", "magnus_exponent_of", "gauss_point", "magnus_workspace", "augment_into",
           "magnus_stages_into", "magnus_advance"]

DIVERGENCE_LIMIT = 1.0  # |generalized coordinate| (tip deflection / l, rad) beyond which a run has diverged
_N_OUT = len(OUTPUTS)  # the outputs' part of a row of ``integrate``


METHODS = ("etd", "rk4")  # the time integrators: the default, and the classical reference


def workspace(method: str, n_states: int) -> tuple[np.ndarray, np.ndarray]:
    """The arrays that select and hold a method's data for ``integrate``: (expo, key). "etd": expo (7, n, n) holds
    the stiff part L0 and its matrix functions (``_exponentials``), key (1,) the step they belong to (recomputed when
    it changes); "rk4": an empty expo."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    k = 7 if method == "etd" else 0
    return np.zeros((k, n_states, n_states)), np.full(1, np.nan)


@kernel
def _mv(A, x, y, i0, j0):
    """y[i] = sum_{j >= j0} A[i, j] x[j] for the rows i >= i0 (a loop: no BLAS call overhead, no allocation; two
    partial sums for a shorter dependency chain)."""
    n, m = A.shape
    for i in range(i0, n):
        a0 = 0.0
        a1 = 0.0
        j = j0
        while j + 1 < m:
            a0 += A[i, j] * x[j]
            a1 += A[i, j + 1] * x[j + 1]
            j += 2
        if j < m:
            a0 += A[i, j] * x[j]
        y[i] = a0 + a1


@kernel
def _phi(A, k):
    """exp(A) and phi_1(A) .. phi_k(A) (phi_j(z) = sum_i z^i / (i + j)!) as the first block row of the exponential
    of the block matrix [[A, I, 0 ..], [0, 0, I ..], .., [0 .. 0]] (Saad 1992; no inverse of A): (k + 1, n, n)."""
    n = A.shape[0]
    m = (k + 1) * n
    B = np.zeros((m, m))
    B[:n, :n] = A
    for j in range(k):
        for i in range(n):
            B[j * n + i, (j + 1) * n + i] = 1.0
    X = expm(B)
    out = np.empty((k + 1, n, n))
    for j in range(k + 1):
        out[j] = X[:n, j * n:(j + 1) * n]
    return out


@kernel
def _exponentials(u, h, kd, expo, key):
    """Fill expo with L0 = ``stiff_part`` at zero collective pitch (so that it depends on the model only; the pitch
    terms, a part in 900 of the torsion stiffness, stay in the remainder) and the matrices of the method for the
    step h, unless key says they are those of h already: [L0, exp(L0 h/2), (h/2) phi1(L0 h/2), exp(L0 h),
    h (phi1 - 3 phi2 + 4 phi3), 2 h (phi2 - 2 phi3), h (4 phi3 - phi2)] (phi_j of L0 h)."""
    if key[0] == h:
        return
    u0 = u.copy()
    u0[Input.theta_GS] = 0.0
    stiff_part(u0, kd, expo[0])
    half = _phi((0.5 * h) * expo[0], 1)
    expo[1] = half[0]
    expo[2] = (0.5 * h) * half[1]
    full = _phi(h * expo[0], 3)
    expo[3] = full[0]
    expo[4] = h * (full[1] - 3.0 * full[2] + 4.0 * full[3])
    expo[5] = (2.0 * h) * (full[2] - 2.0 * full[3])
    expo[6] = h * (4.0 * full[3] - full[2])
    key[0] = h


@kernel
def integrate(psi, t, q, h, n, u, nl, kd, n_out, out, expo, key):
    """n steps of size h (rad) from (psi, t, q); outputs every n_out steps into out (rows). Returns
    (psi, t, q, rows, status) with status = -1 when all went well, else the index of the first coordinate that left
    DIVERGENCE_LIMIT.

    The method follows ``expo`` (``workspace``). ETDRK4 (Cox & Matthews 2002) when it holds the matrix functions:
    with L0 = ``stiff_part`` (constant) and g = q' - L0 q,
        a = E q + P g(q),  b = E q + P g(a),  c = E a + P (2 g(b) - g(q)),
        q+ = exp(L0 h) q + F1 g(q) + F2 (g(a) + g(b)) + F3 g(c),   E = exp(L0 h / 2), P = (h / 2) phi1(L0 h / 2),
    (F1..F3 in ``_exponentials``; a, b at psi + h/2, c at psi + h): exact for the structural oscillators (no
    numerical damping of the 29.6/rev torsion), fourth order in the rest (aerodynamics, periodic gravity tension,
    the quadratic terms, the forcing), and a fixed point of q' stays one. Classical RK4 when expo is empty."""
    etd = expo.shape[0] > 0
    if etd:
        _exponentials(u, h, kd, expo, key)
    ns = q.shape[0]
    q = q.copy()
    uk = u.copy()
    Mi = inverse_mass(u, kd)
    work = np.empty((6, ns))  # the stage loop's vectors
    G = np.empty((4, ns))  # the stages' slopes
    Fw = np.empty((ns // 2, 2))  # the right-hand side's work space
    Rw = np.empty((2, kd.xa.shape[0], RIGID))  # its rigid-blade aerodynamics at the middle and the end of a step
    rows = 0
    status = -1
    i = 0
    while i < n:  # the steps up to each output in one call of the stage loop
        m = n - i if n_out <= 0 else min(n - i, n_out - i % n_out)
        psi, t, status = _steps(psi, t, q, h, m, uk, nl, kd, expo, Mi, work, G, Fw, Rw)
        i += m
        if status >= 0:
            break
        if n_out > 0 and i % n_out == 0 and rows < out.shape[0]:
            _output_row(psi, q, uk, nl, kd, out[rows], Fw, Mi, Rw[0], work[0])
            rows += 1
    return psi, t, q, rows, status


@kernel(inline=False, nrt=False)
def _steps(psi, t, q, h, n, uk, nl, kd, expo, Mi, work, G, Fw, Rw):
    """n steps of ``integrate`` of q in place with the inputs uk (their time set at each stage), Mi =
    ``inverse_mass``, expo = [L0, E, P, E2, F1, F2, F3] (``_exponentials``) and the work space work (6, ns), G
    (4, ns), Fw, Rw (2, P, RIGID). Returns (psi, t, status). Compiled without numba's runtime: no reference counts,
    no allocation."""
    dt = h / kd.Omega
    uk[Input.t] = t
    if kd.aero:  # the rigid-blade aerodynamics of a stage's azimuth, shared by the stages at the same one
        rigid_aero_into(psi, uk, kd, Rw[1])
    etd = expo.shape[0] > 0
    qs, w, Eq, a, sa, f = work[0], work[1], work[2], work[3], work[4], work[5]
    ns = q.shape[0]
    h3 = ns // 2  # the remainder g has a zero upper half: q' = [x', ..] and L0 = [[0, I], ..] exactly
    status = -1
    for _ in range(n):
        # the four stages through one call of the right-hand side (compiled: one inlined copy of it, a quarter of
        # the compilation time)
        for s in range(4):
            c = 0.0 if s == 0 else (1.0 if s == 3 else 0.5)
            if s == 0:
                for j in range(ns):
                    qs[j] = q[j]
                if etd:
                    _mv(expo[1], q, Eq, 0, 0)
            elif etd:
                if s == 3:  # c = E a + P (2 g(b) - g(q))
                    for j in range(h3, ns):
                        w[j] = 2.0 * G[2, j] - G[0, j]
                    _mv(expo[2], w, a, 0, h3)
                    _mv(expo[1], sa, w, 0, 0)
                    for j in range(ns):
                        qs[j] = w[j] + a[j]
                else:  # a = E q + P g(q), b = E q + P g(a)
                    for j in range(h3, ns):
                        w[j] = G[s - 1, j]
                    _mv(expo[2], w, a, 0, h3)
                    for j in range(ns):
                        qs[j] = Eq[j] + a[j]
                    if s == 1:
                        for j in range(ns):
                            sa[j] = qs[j]
            else:
                for j in range(ns):
                    qs[j] = q[j] + (c * h) * G[s - 1, j]
            uk[Input.t] = t + c * dt
            R = Rw[0] if s == 1 or s == 2 else Rw[1]  # psi + h/2, or psi + h (the next step's psi)
            if kd.aero and (s == 1 or s == 3):
                rigid_aero_into(psi + c * h, uk, kd, R)
            rhs_into(psi + c * h, qs, uk, nl, kd, Fw, Mi, R, f)
            if etd:  # the remainder g = q' - L0 q
                _mv(expo[0], qs, w, h3, 0)
                for j in range(h3):
                    G[s, j] = 0.0
                for j in range(h3, ns):
                    G[s, j] = f[j] - w[j]
            else:
                for j in range(ns):
                    G[s, j] = f[j]
        if etd:  # q+ = exp(L0 h) q + F1 g(q) + F2 (g(a) + g(b)) + F3 g(c)
            _mv(expo[3], q, a, 0, 0)
            for j in range(h3, ns):
                qs[j] = G[0, j]
            _mv(expo[4], qs, w, 0, h3)
            for j in range(ns):
                a[j] += w[j]
            for j in range(h3, ns):
                qs[j] = G[1, j] + G[2, j]
            _mv(expo[5], qs, w, 0, h3)
            for j in range(ns):
                a[j] += w[j]
            for j in range(h3, ns):
                qs[j] = G[3, j]
            _mv(expo[6], qs, w, 0, h3)
            for j in range(ns):
                q[j] = a[j] + w[j]
        else:  # q+ = q + h/6 (k1 + 2 k2 + 2 k3 + k4), summed in that order
            for j in range(ns):
                q[j] += (h / 6.0) * (G[0, j] + 2.0 * G[1, j] + 2.0 * G[2, j] + G[3, j])
        psi = psi + h
        t = t + dt
        bad = -1
        for j in range(q.shape[0] // 2):
            if not (abs(q[j]) < DIVERGENCE_LIMIT):
                bad = j
                break
        if bad >= 0:
            status = bad
            break
    return psi, t, status


@kernel(inline=False, nrt=False)
def _output_row(psi, q, u, nl, kd, row, Fw, Mi, R, qd):
    """The outputs at (psi, q) into row (``outputs_into``; Fw, Mi, R as ``rhs_into`` takes them, qd (ns,) work
    space); wide rows also hold the azimuth and the state."""
    if kd.aero:
        rigid_aero_into(psi, u, kd, R)
    rhs_into(psi, q, u, nl, kd, Fw, Mi, R, qd)
    outputs_into(psi, q, qd, u, nl, kd, row)
    no = _N_OUT
    if row.shape[0] >= no + 1 + q.shape[0]:
        row[no] = psi
        for j in range(q.shape[0]):
            row[no + 1 + j] = q[j]


@kernel
def step_outputs(state, h, n, u, nl, kd, out_row, expo, key):
    """n steps (as ``integrate``) of the state [t, psi, q] in place and the outputs at the end state with the end
    time's inputs into out_row, in one call (one dispatch per co-simulation step). Returns the status."""
    psi, t, q, rows, status = integrate(state[1], state[0], state[2:], h, n, u, nl, kd, n, out_row.reshape(1, -1),
                                        expo, key)
    state[0] = t
    state[1] = psi
    state[2:] = q
    return status


@kernel
def outputs_at(state, u, nl, kd, out_row):
    """The outputs of the state [t, psi, q] with the inputs u at its time into out_row (q' from the equations)."""
    uk = u.copy()
    uk[Input.t] = state[0]
    q = state[2:]
    qd = rhs(state[1], q, uk, nl, kd)
    out_row[:] = outputs(state[1], q, qd, uk, nl, kd)


@kernel
def rk4_fundamental(psi0, t0, h, n, u, kd, q0, linearized, P, orbit):
    """RK4 over n steps of size h (rad) of the periodic-orbit state qt (the linear system Eq. 25, from q0) and the
    columns of P with P' = A(psi) P: A = L(psi) (Eq. 26) when linearized == 0, A = L + dN/dq(qt) (Eq. 32) when 1.
    When ``orbit`` has rows (2n + 1 states at psi0 + k h / 2), the orbit is taken from it instead of integrated
    (a recorded trajectory).
    Because F is an exact quadratic polynomial, A p = F_lin(qt + p) - F_lin(qt) for the linear system and
    A p = (F(qt + p) - F(qt - p)) / 2 for the linearized one, exactly, for any size of p. Also returns
    int_0^{n h} tr A dpsi by the trapezoid rule on the step starts (spectrally accurate for a smooth periodic A).
    Returns (qt_end, P_end, trace_integral)."""
    ns = q0.shape[0]
    m = P.shape[1]
    qt = q0.copy()
    Pc = P.copy()
    uk = u.copy()
    Om = kd.Omega
    dt = h / Om
    trace = 0.0
    e = np.zeros(ns)
    half = ns // 2
    for step in range(n):
        psi = psi0 + step * h
        t = t0 + step * dt
        # trace of A at the step start: only the rate block of q' = [x', x''] contributes
        uk[Input.t] = t
        if orbit.shape[0] > 0:
            qt = orbit[2 * step].copy()
        tr = 0.0
        for i in range(half, ns):
            e[:] = 0.0
            e[i] = 1.0
            if linearized:
                tr += 0.5 * (rhs(psi, qt + e, uk, 1.0, kd)[i] - rhs(psi, qt - e, uk, 1.0, kd)[i])
            else:
                tr += rhs(psi, qt + e, uk, 0.0, kd)[i] - rhs(psi, qt, uk, 0.0, kd)[i]
        trace += tr * h
        # RK4 stages of the pair (qt, P)
        kq = np.empty((4, ns))
        kP = np.empty((4, ns, m))
        for s in range(4):
            c = 0.0 if s == 0 else (0.5 if s < 3 else 1.0)
            ps = psi + c * h
            uk[Input.t] = t + c * dt
            if s == 0:
                qs = qt
                Ps = Pc
            else:
                qs = qt + c * h * kq[s - 1]
                Ps = Pc + c * h * kP[s - 1]
            if orbit.shape[0] > 0:
                qs = orbit[2 * step + (0 if s == 0 else (1 if s < 3 else 2))].copy()
            f0 = rhs(ps, qs, uk, 0.0, kd)
            kq[s] = f0
            for j in range(m):
                pj = Ps[:, j].copy()
                if linearized:
                    kP[s, :, j] = 0.5 * (rhs(ps, qs + pj, uk, 1.0, kd) - rhs(ps, qs - pj, uk, 1.0, kd))
                else:
                    kP[s, :, j] = rhs(ps, qs + pj, uk, 0.0, kd) - f0
        qt = qt + (h / 6.0) * (kq[0] + 2.0 * kq[1] + 2.0 * kq[2] + kq[3])
        if orbit.shape[0] > 0:
            qt = orbit[2 * step + 2].copy()
        Pc = Pc + (h / 6.0) * (kP[0] + 2.0 * kP[1] + 2.0 * kP[2] + kP[3])
    return qt, Pc, trace



# --- Magnus steps: the monodromy matrices of the linear and linearized systems with few, exact-exponential steps

def mesh(psi0: float, n_steps: int, kd) -> np.ndarray:
    """Step boundaries over [psi0, psi0 + 2 pi]: with a tower shadow, breakpoints at its edges +-psi_w (where the
    wind is only once differentiable) and steps three times finer inside the sector; uniform otherwise."""
    two_pi = 2.0 * math.pi
    if kd.shadow_amplitude == 0.0:
        return psi0 + two_pi * np.arange(n_steps + 1) / n_steps
    w = float(kd.shadow_half_width)
    frac = min(0.75, 3.0 * 2.0 * w / (3.0 * 2.0 * w + two_pi - 2.0 * w))  # share of the steps inside the sector
    n_in = max(2, int(round(frac * n_steps)))
    n_out = max(2, n_steps - n_in)
    pts = [psi0, psi0 + two_pi]
    for c in (-w, w):
        x = c + two_pi * math.ceil((psi0 - c) / two_pi)
        if psi0 + 1e-12 < x < psi0 + two_pi - 1e-12:
            pts.append(x)
    pts.sort()
    out = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:]):
        mid = 0.5 * (a + b)
        inside = abs(math.atan2(math.sin(mid), math.cos(mid))) < w
        hmax = 2.0 * w / n_in if inside else (two_pi - 2.0 * w) / n_out
        k = max(1, math.ceil((b - a) / hmax - 1e-9))
        out += list(a + (b - a) * np.arange(1, k + 1) / k)
    return np.array(out)


@kernel(inline=False)
def small_matmul(A, B):
    """A @ B for small dense matrices (loops: no BLAS call overhead for a 6 x 6 in the compiled integrator)."""
    n, m, p = A.shape[0], A.shape[1], B.shape[1]
    C = np.zeros((n, p))
    for i in range(n):
        for k in range(m):
            a = A[i, k]
            if a != 0.0:
                for j in range(p):
                    C[i, j] += a * B[k, j]
    return C


@kernel(inline=False)
def expm(M):
    """exp(M) of a small dense matrix: diagonal balancing by powers of 2, scaling and squaring, and the Taylor
    polynomial of degree 12 for ||X||_1 <= 1/2 (truncation below 2e-14 of ||exp(X)||) in Paterson-Stockmeyer form
    (six products)."""
    n = M.shape[0]
    d = np.ones(n)
    X = M.copy()
    for _ in range(3):  # balance row and column norms (Parlett-Reinsch, powers of 2: no rounding)
        for i in range(n):
            c = 0.0
            r = 0.0
            for j in range(n):
                if j != i:
                    c += abs(X[j, i])
                    r += abs(X[i, j])
            if c > 0.0 and r > 0.0:
                f = 1.0
                while c < r / 4.0:
                    c *= 2.0
                    r /= 2.0
                    f *= 2.0
                while c > r * 4.0:
                    c /= 2.0
                    r *= 2.0
                    f /= 2.0
                if f != 1.0:
                    d[i] *= f
                    for j in range(n):
                        X[i, j] /= f
                        X[j, i] *= f
    nrm = 0.0
    for j in range(n):
        c = 0.0
        for i in range(n):
            c += abs(X[i, j])
        nrm = max(nrm, c)
    s = 0
    while nrm > 0.5:
        nrm *= 0.5
        s += 1
    X *= 0.5 ** s
    X2 = small_matmul(X, X)
    X3 = small_matmul(X2, X)
    X4 = small_matmul(X3, X)
    I = np.eye(n)
    f = np.empty(13)  # 1 / k!
    f[0] = 1.0
    for k in range(1, 13):
        f[k] = f[k - 1] / k
    E = f[12] * I  # sum_k X^k / k! = B0 + X4 (B1 + X4 (B2 + X4 B3)), B_j = sum_i f[4j + i] X^i, B3 = f[12] I
    for j in range(2, -1, -1):
        E = f[4 * j] * I + f[4 * j + 1] * X + f[4 * j + 2] * X2 + f[4 * j + 3] * X3 + small_matmul(X4, E)
    for _ in range(s):
        E = small_matmul(E, E)
    for i in range(n):  # undo the balancing: exp(M) = D exp(D^-1 M D) D^-1
        for j in range(n):
            E[i, j] *= d[i] / d[j]
    return E


_C1 = 0.5 - math.sqrt(3.0) / 6.0  # Gauss-Legendre nodes on [0, 1]
_C2 = 0.5 + math.sqrt(3.0) / 6.0
GAUSS_NODES = (_C1, _C2)


@kernel
def magnus_exponent(A1, A2, tau, h):
    """Fourth-order Magnus exponent over [0, tau] of A(s) linear through A1 = A(c1 h), A2 = A(c2 h): with
    A(s) = a + b s, Omega = a tau + b tau^2 / 2 - tau^3 / 12 [a, b] (tau = h: the classical two-point Gauss form)."""
    a, b, c = magnus_linear_parts(A1, A2, h)
    return magnus_exponent_of(a, b, c, tau)


@kernel
def magnus_linear_parts(A1, A2, h):
    """a, b of A(s) = a + b s through the Gauss points, and their commutator [a, b]."""
    b = (A2 - A1) / ((_C2 - _C1) * h)
    a = A1 - _C1 * h * b
    return a, b, small_matmul(a, b) - small_matmul(b, a)


@kernel
def magnus_exponent_of(a, b, c, tau):
    return a * tau + b * (0.5 * tau * tau) - (tau ** 3 / 12.0) * c


@kernel
def gauss_point(mesh, k, g):
    """The azimuth of Gauss point g (0, 1) of mesh step k, and the step's length."""
    h = mesh[k + 1] - mesh[k]
    return mesh[k] + (_C1 if g == 0 else _C2) * h, h


@kernel
def magnus_workspace(n, steps):
    """The arrays of one Magnus revolution of an affine system of n states in its augmented form: the monodromy
    (identity), the step propagators (steps, 3, n + 1, n + 1), A at the two Gauss points, the zero state."""
    m = n + 1
    return np.eye(m), np.zeros((steps, 3, m, m)), np.zeros((m, m)), np.zeros((m, m)), np.zeros(n)


@kernel
def augment_into(A, L, z, h, trace):
    """The augmented matrix [[L, z], [0, 0]] of the affine system q' = z + L q into A (its last row left as it is);
    returns trace + h/2 tr L (one Gauss point's share of int tr L over a step h)."""
    n = L.shape[0]
    for i in range(n):
        A[i, n] = z[i]
        trace += 0.5 * h * L[i, i]
        for j in range(n):
            A[i, j] = L[i, j]
    return trace


@kernel
def magnus_stages_into(A1, A2, h, sub, stages):
    """The fourth-order Magnus propagators of one step h (A at its Gauss points A1, A2) from its start to its end
    into sub[2], and to its two Gauss points into sub[0], sub[1] when ``stages`` (sub: (3, m, m))."""
    a, b, c = magnus_linear_parts(A1, A2, h)
    if stages:
        sub[0] = expm(magnus_exponent_of(a, b, c, _C1 * h))
        sub[1] = expm(magnus_exponent_of(a, b, c, _C2 * h))
    sub[2] = expm(magnus_exponent_of(a, b, c, h))


@kernel
def magnus_advance(A1, A2, h, Phi, trace):
    """Phi carried over one step h of the fourth-order Magnus method (A at its Gauss points A1, A2), and trace +
    int tr A over the step (Gauss rule)."""
    for i in range(Phi.shape[0]):
        trace += 0.5 * h * (A1[i, i] + A2[i, i])
    return small_matmul(expm(magnus_exponent(A1, A2, h, h)), Phi), trace


@kernel
def magnus_linear(mesh, t0, u, kd):
    """One revolution of the linear system q' = Z + L q (Eq. 25) in the augmented form y = [q, 1], y' = [[L, Z],
    [0, 0]] y, by fourth-order Magnus steps on the mesh. Returns the augmented monodromy (n + 1, n + 1) (Phi of
    Eq. 26 and the forced response from rest q_p(2 pi) in its last column), the propagators of every step from its
    start to its two Gauss points and to its end, (steps, 3, n + 1, n + 1), and int tr L dpsi (Gauss rule)."""
    n = 6 * kd.n_modes
    Om = kd.Omega
    ns = mesh.shape[0] - 1
    M, sub, A1, A2, zero = magnus_workspace(n, ns)
    L = np.empty((n, n))
    uk = u.copy()
    trace = 0.0
    for k in range(ns):
        for g in range(2):
            ps, h = gauss_point(mesh, k, g)
            uk[Input.t] = t0 + (ps - mesh[0]) / Om
            z = rhs_jac(ps, zero, uk, 0.0, kd, L)
            trace = augment_into(A1 if g == 0 else A2, L, z, h, trace)
        magnus_stages_into(A1, A2, h, sub[k], True)
        M = small_matmul(sub[k, 2], M)
    return M, sub, trace


@kernel
def magnus_linearized(mesh, t0, u, kd, y0, sub, orbit):
    """One revolution of the system linearized about the periodic orbit (Eqs. 30-34), A = L + dN/dq(q*(psi)), by
    fourth-order Magnus steps on the mesh. The orbit at the Gauss points comes from the linear system's step
    propagators ``sub`` applied to the augmented state y0 = [q0, 1] (Eq. 29's orbit), or, when ``orbit`` has rows,
    from it ((steps, 2, n): a recorded trajectory at the Gauss points). Returns Phi (n, n), int tr A dpsi, and
    the orbit's states at the step starts (steps, n) when it was integrated."""
    n = 6 * kd.n_modes
    Om = kd.Omega
    ns = mesh.shape[0] - 1
    Phi = np.eye(n)
    A1 = np.empty((n, n))
    A2 = np.empty((n, n))
    uk = u.copy()
    trace = 0.0
    y = y0.copy()
    starts = np.empty((ns, n))
    given = orbit.shape[0] > 0
    for k in range(ns):
        starts[k] = y[:n]
        for g in range(2):
            ps, h = gauss_point(mesh, k, g)
            uk[Input.t] = t0 + (ps - mesh[0]) / Om
            qg = orbit[k, g].copy() if given else np.dot(sub[k, g], y)[:n]
            rhs_jac(ps, qg, uk, 1.0, kd, A1 if g == 0 else A2)
        Phi, trace = magnus_advance(A1, A2, h, Phi, trace)
        if not given:
            y = np.dot(sub[k, 2], y)
    return Phi, trace, starts
