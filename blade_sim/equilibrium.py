"""Periodic equilibrium of the blade equations: monodromy matrix and the periodic solution of the linear system.

For the linear system q' = Z(psi) + L(psi) q (Eq. 25) with period 2 pi the monodromy matrix Phi(2 pi) is the
fundamental matrix of q' = L q (Eq. 28) after one revolution, and the unique periodic solution starts from
(Eq. 29 in the equivalent form that needs no inverse of Phi(s))

    q0 = (I - Phi(2 pi))^-1 q_p(2 pi),

q_p the forced response of Eq. 25 from rest: the general solution is q(2 pi) = Phi(2 pi) q0 + q_p(2 pi) and
periodicity asks q(2 pi) = q0. All columns are integrated together with the simulator's RK4 on the model's own
right-hand side (the linear switch of ``blade_sim.equations``), so nothing here repeats the physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .equations import (_S_SHA, _S_SHW, _U_T, BladeModel, Inputs, _kernel, _kernel_inline, _kernel_jac,
                        _kernel_jac_inline, numba, with_globals)
from .errors import InputError

__all__ = ["PeriodicSolution", "monodromy", "periodic_solution", "Fundamental", "fundamental", "floquet_pair",
           "MAGNUS_STEPS"]

MAGNUS_STEPS = 32  # default Magnus steps per revolution (see floquet_pair)


@dataclass(frozen=True)
class PeriodicSolution:
    """q0: initial state of the periodic solution at psi0; Phi: monodromy matrix of the linear system;
    multipliers: its eigenvalues; residual: |q(psi0 + 2 pi) - q0| of the periodic solution integrated once more;
    trace_integral: int tr L over the revolution (Liouville check; nan unless asked); n_steps: RK4 steps; psi0: start
    azimuth."""

    q0: np.ndarray
    Phi: np.ndarray
    multipliers: np.ndarray
    residual: float
    trace_integral: float
    n_steps: int
    psi0: float


def monodromy(model: BladeModel, inputs: Inputs, psi0: float = 0.0, n_steps: int = 720) -> np.ndarray:
    """Phi(2 pi) of the linear homogeneous system q' = L(psi) q (Eq. 28), by RK4 with n_steps per revolution."""
    return fundamental(model, inputs, psi0=psi0, n_steps=n_steps).Phi


def _eq29(Phi: np.ndarray, qp: np.ndarray, min_distance: float):
    """The multipliers of Phi and the periodic solution's start q0 = (I - Phi)^-1 q_p (Eq. 29); InputError when a
    multiplier is within min_distance of 1 (Eq. 27 has then no unique solution; the test is on the multipliers)."""
    lam = np.linalg.eigvals(Phi)
    dmin = float(np.min(np.abs(1.0 - lam)))
    if dmin < min_distance:
        raise InputError("floquet", "multipliers", f"a Floquet multiplier of the linear system is within {dmin:.2e} "
                         "of 1 (per-rev crossing): Eq. 27 has no unique periodic solution")
    return lam, np.linalg.solve(np.eye(Phi.shape[0]) - Phi, qp)


def periodic_solution(model: BladeModel, inputs: Inputs, psi0: float = 0.0, n_steps: int = 1440,
                      min_distance: float = 1e-6, trace: bool = False) -> PeriodicSolution:
    """The periodic solution of the linear system (Eqs. 27 and 29) of the simulator's RK4 with n_steps a
    revolution (the start from which a simulation at that step is periodic), see the module docstring.

    Phi and q_p come from the simulator's own compiled RK4 (``blade_sim.simulate._rk4``, nothing else to compile):
    the linear system is run one revolution from rest (q_p) and from each scaled unit state eps e_j (eps Phi e_j +
    q_p; RK4 is linear on a linear system, so this is the RK4 fundamental matrix to rounding). ``trace``: also
    int tr L dpsi (the trapezoid rule on the step starts, for the Liouville check). Raises InputError when a
    multiplier is within ``min_distance`` of 1 (Eq. 27 has then no unique solution; the test is on the multipliers,
    not on zeta).
    """
    from .simulate import _rk4, _rk4_jit

    f = _rk4_jit if model.jit else _rk4
    n = model.n_states
    h = 2 * math.pi / n_steps
    u = inputs.vector(psi0 / model.Omega)
    none = np.empty((0, 20))

    def rev(q):
        r = f(float(psi0), psi0 / model.Omega, q, h, int(n_steps), u, 0.0, model.data, 0, none)
        return r[2], r[4] < 0

    eps = 1e-3  # unit states scaled to stay far inside the simulator's divergence limit (|q| < 1)
    qp, ok = rev(np.zeros(n))
    Phi = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = eps
        qe, ok_j = rev(e)
        ok = ok and ok_j
        Phi[:, j] = (qe - qp) / eps
    if not ok:  # a growing linear system: the RK4 fundamental matrix directly (no divergence check)
        F = fundamental(model, inputs, psi0=psi0, n_steps=n_steps)
        Phi, qp = F.Phi, F.q_end
    lam, q0 = _eq29(Phi, qp, min_distance)
    # periodicity check, independent of the algebra above: the orbit from q0 integrated once more on its own
    qe = rev(q0.copy())[0]
    tr = math.nan
    if trace:
        from .equations import _kernel_jac_jit

        kj = _kernel_jac_jit if model.jit else _kernel_jac
        J = np.empty((n, n))
        tr = 0.0
        for k in range(n_steps):
            psi = psi0 + k * h
            u[_U_T] = psi / model.Omega
            kj(psi, np.zeros(n), u, 0.0, model.data, J)
            tr += h * float(np.trace(J))
    return PeriodicSolution(q0=q0, Phi=Phi, multipliers=lam, residual=float(np.max(np.abs(qe - q0))),
                            trace_integral=tr, n_steps=int(n_steps), psi0=float(psi0))


def _fundamental(psi0, t0, h, n, u, kd, q0, linearized, P, orbit):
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
    Om = kd.sc[2]
    dt = h / Om
    trace = 0.0
    e = np.zeros(ns)
    half = ns // 2
    for step in range(n):
        psi = psi0 + step * h
        t = t0 + step * dt
        # trace of A at the step start: only the rate block of q' = [x', x''] contributes
        uk[_U_T] = t
        if orbit.shape[0] > 0:
            qt = orbit[2 * step].copy()
        tr = 0.0
        for i in range(half, ns):
            e[:] = 0.0
            e[i] = 1.0
            if linearized:
                tr += 0.5 * (_kernel(psi, qt + e, uk, 1.0, kd)[i] - _kernel(psi, qt - e, uk, 1.0, kd)[i])
            else:
                tr += _kernel(psi, qt + e, uk, 0.0, kd)[i] - _kernel(psi, qt, uk, 0.0, kd)[i]
        trace += tr * h
        # RK4 stages of the pair (qt, P)
        kq = np.empty((4, ns))
        kP = np.empty((4, ns, m))
        for s in range(4):
            c = 0.0 if s == 0 else (0.5 if s < 3 else 1.0)
            ps = psi + c * h
            uk[_U_T] = t + c * dt
            if s == 0:
                qs = qt
                Ps = Pc
            else:
                qs = qt + c * h * kq[s - 1]
                Ps = Pc + c * h * kP[s - 1]
            if orbit.shape[0] > 0:
                qs = orbit[2 * step + (0 if s == 0 else (1 if s < 3 else 2))].copy()
            f0 = _kernel(ps, qs, uk, 0.0, kd)
            kq[s] = f0
            for j in range(m):
                pj = Ps[:, j].copy()
                if linearized:
                    kP[s, :, j] = 0.5 * (_kernel(ps, qs + pj, uk, 1.0, kd) - _kernel(ps, qs - pj, uk, 1.0, kd))
                else:
                    kP[s, :, j] = _kernel(ps, qs + pj, uk, 0.0, kd) - f0
        qt = qt + (h / 6.0) * (kq[0] + 2.0 * kq[1] + 2.0 * kq[2] + kq[3])
        if orbit.shape[0] > 0:
            qt = orbit[2 * step + 2].copy()
        Pc = Pc + (h / 6.0) * (kP[0] + 2.0 * kP[1] + 2.0 * kP[2] + kP[3])
    return qt, Pc, trace


if numba is not None:
    _fundamental_jit = numba.njit(cache=True)(with_globals(_fundamental, _kernel=_kernel_inline))
else:  # pragma: no cover
    _fundamental_jit = _fundamental


@dataclass(frozen=True)
class Fundamental:
    """One revolution of the fundamental matrix: Phi (monodromy, Eq. 28 or 34), the orbit's end state, the
    integral of tr A (for the Liouville check), the steps used and the start azimuth."""

    Phi: np.ndarray
    q_end: np.ndarray
    trace_integral: float
    n_steps: int
    psi0: float


def fundamental(model: BladeModel, inputs: Inputs, q0: np.ndarray | None = None, *, linearized: bool = False,
                psi0: float = 0.0, n_steps: int = 720, orbit: np.ndarray | None = None) -> Fundamental:
    """Monodromy of the linear (Eq. 26) or linearized (Eqs. 30-34, about the orbit from q0) system, one
    revolution from psi0 with n_steps RK4 steps; the orbit q0 (default 0) runs on the linear system (Eq. 25),
    or is given as ``orbit``, the states at psi0 + k pi / n_steps, k = 0 .. 2 n_steps (a recorded trajectory)."""
    n = model.n_states
    q0 = np.zeros(n) if q0 is None else np.ascontiguousarray(q0, dtype=float)
    if orbit is None:
        orbit = np.empty((0, n))
    else:
        orbit = np.ascontiguousarray(orbit, dtype=float)
        if orbit.shape != (2 * n_steps + 1, n) or not np.all(np.isfinite(orbit)):
            raise InputError("fundamental", "orbit", f"must be {2 * n_steps + 1} finite states of size {n}")
        q0 = orbit[0].copy()
    f = _fundamental_jit if model.jit else _fundamental
    u = inputs.vector(psi0 / model.Omega)
    qe, P, tr = f(float(psi0), psi0 / model.Omega, 2 * math.pi / n_steps, int(n_steps), u, model.data, q0,
                  1 if linearized else 0, np.eye(n), orbit)
    return Fundamental(Phi=P, q_end=qe, trace_integral=float(tr), n_steps=int(n_steps), psi0=float(psi0))


# --- Magnus integrator: the monodromy matrices of the linear and linearized systems with few, exact-exponential steps

def _check_steps(source: str, n_steps) -> int:
    if isinstance(n_steps, bool) or not (isinstance(n_steps, (int, np.integer)) and 4 <= n_steps <= 100000):
        raise InputError(source, "n_steps", f"must be an integer in [4, 100000] (Magnus steps a revolution), got "
                         f"{n_steps!r}")
    return int(n_steps)


def _mesh(psi0: float, n_steps: int, model: BladeModel) -> np.ndarray:
    """Step boundaries over [psi0, psi0 + 2 pi]: with a tower shadow, breakpoints at its edges +-psi_w (where the
    wind is only once differentiable) and steps three times finer inside the sector; uniform otherwise."""
    sc = model.data.sc
    two_pi = 2.0 * math.pi
    if sc[_S_SHA] == 0.0:
        return psi0 + two_pi * np.arange(n_steps + 1) / n_steps
    w = float(sc[_S_SHW])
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


def _mm(A, B):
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


def _expm(M):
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
    X2 = _mm(X, X)
    X3 = _mm(X2, X)
    X4 = _mm(X3, X)
    I = np.eye(n)
    f = np.empty(13)  # 1 / k!
    f[0] = 1.0
    for k in range(1, 13):
        f[k] = f[k - 1] / k
    E = f[12] * I  # sum_k X^k / k! = B0 + X4 (B1 + X4 (B2 + X4 B3)), B_j = sum_i f[4j + i] X^i, B3 = f[12] I
    for j in range(2, -1, -1):
        E = f[4 * j] * I + f[4 * j + 1] * X + f[4 * j + 2] * X2 + f[4 * j + 3] * X3 + _mm(X4, E)
    for _ in range(s):
        E = _mm(E, E)
    for i in range(n):  # undo the balancing: exp(M) = D exp(D^-1 M D) D^-1
        for j in range(n):
            E[i, j] *= d[i] / d[j]
    return E


_C1 = 0.5 - math.sqrt(3.0) / 6.0  # Gauss-Legendre nodes on [0, 1]
_C2 = 0.5 + math.sqrt(3.0) / 6.0


def _omega(A1, A2, tau, h):
    """Fourth-order Magnus exponent over [0, tau] of A(s) linear through A1 = A(c1 h), A2 = A(c2 h): with
    A(s) = a + b s, Omega = a tau + b tau^2 / 2 - tau^3 / 12 [a, b] (tau = h: the classical two-point Gauss form)."""
    a, b, c = _linear_parts(A1, A2, h)
    return _omega_of(a, b, c, tau)


def _linear_parts(A1, A2, h):
    """a, b of A(s) = a + b s through the Gauss points, and their commutator [a, b]."""
    b = (A2 - A1) / ((_C2 - _C1) * h)
    a = A1 - _C1 * h * b
    return a, b, _mm(a, b) - _mm(b, a)


def _omega_of(a, b, c, tau):
    return a * tau + b * (0.5 * tau * tau) - (tau ** 3 / 12.0) * c


def _magnus_linear(mesh, t0, u, kd):
    """One revolution of the linear system q' = Z + L q (Eq. 25) in the augmented form y = [q, 1], y' = [[L, Z],
    [0, 0]] y, by fourth-order Magnus steps on the mesh. Returns the augmented monodromy (n + 1, n + 1) (Phi of
    Eq. 26 and the forced response from rest q_p(2 pi) in its last column), the propagators of every step from its
    start to its two Gauss points and to its end, (steps, 3, n + 1, n + 1), and int tr L dpsi (Gauss rule)."""
    n = 6 * int(kd.sc[0])
    Om = kd.sc[2]
    ns = mesh.shape[0] - 1
    M = np.eye(n + 1)
    sub = np.empty((ns, 3, n + 1, n + 1))
    A1 = np.zeros((n + 1, n + 1))
    A2 = np.zeros((n + 1, n + 1))
    L = np.empty((n, n))
    zero = np.zeros(n)
    uk = u.copy()
    trace = 0.0
    for k in range(ns):
        a = mesh[k]
        h = mesh[k + 1] - a
        for g in range(2):
            ps = a + (_C1 if g == 0 else _C2) * h
            uk[_U_T] = t0 + (ps - mesh[0]) / Om
            z = _kernel_jac(ps, zero, uk, 0.0, kd, L)
            A = A1 if g == 0 else A2
            for i in range(n):
                A[i, n] = z[i]
                trace += 0.5 * h * L[i, i]
                for j in range(n):
                    A[i, j] = L[i, j]
        a_, b_, c_ = _linear_parts(A1, A2, h)
        sub[k, 0] = _expm(_omega_of(a_, b_, c_, _C1 * h))
        sub[k, 1] = _expm(_omega_of(a_, b_, c_, _C2 * h))
        sub[k, 2] = _expm(_omega_of(a_, b_, c_, h))
        M = _mm(sub[k, 2], M)
    return M, sub, trace


def _magnus_linearized(mesh, t0, u, kd, y0, sub, orbit):
    """One revolution of the system linearized about the periodic orbit (Eqs. 30-34), A = L + dN/dq(q*(psi)), by
    fourth-order Magnus steps on the mesh. The orbit at the Gauss points comes from the linear system's step
    propagators ``sub`` applied to the augmented state y0 = [q0, 1] (Eq. 29's orbit), or, when ``orbit`` has rows,
    from it ((steps, 2, n): a recorded trajectory at the Gauss points). Returns Phi (n, n), int tr A dpsi, and
    the orbit's states at the step starts (steps, n) when it was integrated."""
    n = 6 * int(kd.sc[0])
    Om = kd.sc[2]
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
        a = mesh[k]
        h = mesh[k + 1] - a
        starts[k] = y[:n]
        for g in range(2):
            ps = a + (_C1 if g == 0 else _C2) * h
            uk[_U_T] = t0 + (ps - mesh[0]) / Om
            qg = orbit[k, g].copy() if given else np.dot(sub[k, g], y)[:n]
            _kernel_jac(ps, qg, uk, 1.0, kd, A1 if g == 0 else A2)
        for i in range(n):
            trace += 0.5 * h * (A1[i, i] + A2[i, i])
        Phi = _mm(_expm(_omega(A1, A2, h, h)), Phi)
        if not given:
            y = np.dot(sub[k, 2], y)
    return Phi, trace, starts


if numba is not None:
    _mm_jit = numba.njit(cache=True)(_mm)
    _expm_jit = numba.njit(cache=True)(with_globals(_expm, _mm=_mm_jit))
    _lp_jit = numba.njit(cache=True)(with_globals(_linear_parts, _mm=_mm_jit))
    _oo_jit = numba.njit(cache=True)(_omega_of)
    _omega_jit = numba.njit(cache=True)(with_globals(_omega, _linear_parts=_lp_jit, _omega_of=_oo_jit))
    _mg = dict(_kernel_jac=_kernel_jac_inline, _expm=_expm_jit, _omega=_omega_jit, _mm=_mm_jit,
               _linear_parts=_lp_jit, _omega_of=_oo_jit)
    _magnus_linear_jit = numba.njit(cache=True)(with_globals(_magnus_linear, **_mg))
    _magnus_linearized_jit = numba.njit(cache=True)(with_globals(_magnus_linearized, **_mg))
else:  # pragma: no cover
    _magnus_linear_jit = _magnus_linear
    _magnus_linearized_jit = _magnus_linearized


@dataclass(frozen=True)
class FloquetPair:
    """The two monodromy matrices of one operating point (Magnus steps, see ``floquet_pair``).

    Phi_L: linear system (Eq. 26); q_p: forced response from rest after one revolution; q0: the periodic solution's
    initial state (Eq. 29); Phi_N: linearized about that periodic solution (Eq. 34), None when not asked;
    trace_L, trace_N: int tr A dpsi (Liouville); residual: |(I - Phi_L) q0 - q_p| / |q_p| of the solve;
    mesh: the step boundaries (rad); orbit: the periodic solution at the step starts (steps, 6N)."""

    Phi_L: np.ndarray
    q_p: np.ndarray
    q0: np.ndarray
    Phi_N: np.ndarray | None
    trace_L: float
    trace_N: float
    residual: float
    mesh: np.ndarray
    orbit: np.ndarray | None
    multipliers_L: np.ndarray


def floquet_pair(model: BladeModel, inputs: Inputs, *, linearized: bool = True, psi0: float = 0.0,
                 n_steps: int = MAGNUS_STEPS, min_distance: float = 1e-6) -> FloquetPair:
    """Monodromy of the linear system, its periodic solution (Eqs. 26-29) and the monodromy of the system
    linearized about it (Eqs. 30-34), one revolution from psi0, by fourth-order Magnus steps (exponentials of
    the Gauss-point Jacobians: exact for constant coefficients, so the 29.6/rev torsion needs no small steps).

    n_steps: steps per revolution, three times finer inside the tower-shadow sector (48 resolve the exponents of
    the Mod-0 blade to about 1e-8 and the periodic orbit to about 1e-3 of its range; ``stability(check_steps=True)``
    measures it). Raises InputError when a multiplier of Phi_L is within ``min_distance`` of 1.

    The Liouville identity holds here by construction (det exp(Omega) = exp(tr Omega), and tr Omega is the Gauss
    rule of int tr A): it checks the exponentials and products to rounding, not the step size; the step error is
    what halving the steps changes (``stability(check_steps=True)``) or the RK4 reference (method "rk4")."""
    n = model.n_states
    mesh = _mesh(float(psi0), _check_steps("floquet_pair", n_steps), model)
    u = inputs.vector(psi0 / model.Omega)
    lin = _magnus_linear_jit if model.jit else _magnus_linear
    M, sub, trL = lin(mesh, psi0 / model.Omega, u, model.data)
    Phi = M[:n, :n].copy()
    qp = M[:n, n].copy()
    lam, q0 = _eq29(Phi, qp, min_distance)
    res = float(np.max(np.abs((np.eye(n) - Phi) @ q0 - qp)) / max(np.max(np.abs(qp)), 1e-300))
    PhiN, trN, orbit = None, math.nan, None
    if linearized:
        f = _magnus_linearized_jit if model.jit else _magnus_linearized
        PhiN, trN, orbit = f(mesh, psi0 / model.Omega, u, model.data, np.append(q0, 1.0), sub, np.empty((0, 2, n)))
    return FloquetPair(Phi_L=Phi, q_p=qp, q0=q0, Phi_N=PhiN, trace_L=float(trL), trace_N=float(trN), residual=res,
                       mesh=mesh, orbit=orbit, multipliers_L=lam)


def linearized_along(model: BladeModel, inputs: Inputs, orbit, *, psi0: float = 0.0, n_steps: int = MAGNUS_STEPS):
    """Monodromy of the system linearized along a given orbit (a callable psi -> states (len(psi), 6N), periodic),
    by the Magnus steps of ``floquet_pair``. Returns (Phi, int tr A dpsi)."""
    n = model.n_states
    mesh = _mesh(float(psi0), _check_steps("stability_along", n_steps), model)
    h = np.diff(mesh)
    pts = np.stack([mesh[:-1] + _C1 * h, mesh[:-1] + _C2 * h], axis=1)
    Q = np.ascontiguousarray(np.asarray(orbit(pts.ravel()), dtype=float).reshape(len(h), 2, n))
    u = inputs.vector(psi0 / model.Omega)
    f = _magnus_linearized_jit if model.jit else _magnus_linearized
    Phi, tr, _ = f(mesh, psi0 / model.Omega, u, model.data, np.zeros(n + 1), np.empty((0, 3, n + 1, n + 1)), Q)
    return Phi, float(tr)
