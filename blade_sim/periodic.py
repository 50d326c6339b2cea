"""The periodic equilibrium and the monodromy matrices of the blade equations (the paper's Eqs. 25-34).

For the linear system q' = Z(psi) + L(psi) q (Eq. 25) with period 2 pi the monodromy matrix Phi(2 pi) is the
fundamental matrix of q' = L q (Eq. 28) after one revolution, and the unique periodic solution starts from
(Eq. 29 in the equivalent form that needs no inverse of Phi(s))

    q0 = (I - Phi(2 pi))^-1 q_p(2 pi),

q_p the forced response of Eq. 25 from rest: the general solution is q(2 pi) = Phi(2 pi) q0 + q_p(2 pi) and
periodicity asks q(2 pi) = q0. The linearized system about that orbit (Eqs. 30-34) has the monodromy Phi_N. The
integration is the model's own (``blade_sim.integrators``: the simulator's steps, or Magnus steps) on the one
right-hand side, so nothing here repeats the physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError, NumericalError
from .integrators import GAUSS_NODES, integrate, magnus_linear, magnus_linearized, mesh, rk4_fundamental, workspace
from .model import BladeModel, Inputs
from .model.kernel import rhs_jac
from .model.signals import OUTPUTS, Input

__all__ = ["PeriodicSolution", "monodromy", "periodic_solution", "Fundamental", "fundamental", "FloquetPair",
           "floquet_pair", "linearized_along", "MAGNUS_STEPS"]

MAGNUS_STEPS = 32  # default Magnus steps per revolution (see floquet_pair)


@dataclass(frozen=True)
class PeriodicSolution:
    """q0: initial state of the periodic solution at psi0; Phi: monodromy matrix of the linear system;
    multipliers: its eigenvalues; residual: |q(psi0 + 2 pi) - q0| of the periodic solution integrated once more;
    trace_integral: int tr L over the revolution (Liouville check; nan unless asked); n_steps: steps; psi0: start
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
    """The multipliers of Phi and the periodic solution's start q0 = (I - Phi)^-1 q_p (Eq. 29); NumericalError when a
    multiplier is within min_distance of 1 (Eq. 27 has then no unique solution; the test is on the multipliers)."""
    lam = np.linalg.eigvals(Phi)
    dmin = float(np.min(np.abs(1.0 - lam)))
    if dmin < min_distance:
        raise NumericalError(f"floquet: multipliers: a Floquet multiplier of the linear system is within {dmin:.2e} "
                             "of 1 (per-rev crossing): Eq. 27 has no unique periodic solution")
    return lam, np.linalg.solve(np.eye(Phi.shape[0]) - Phi, qp)


def periodic_solution(model: BladeModel, inputs: Inputs, psi0: float = 0.0, n_steps: int = 1440,
                      min_distance: float = 1e-6, trace: bool = False, method: str = "rk4") -> PeriodicSolution:
    """The periodic solution of the linear system (Eqs. 27 and 29) of the simulator's ``method`` with n_steps a
    revolution (the start from which a simulation at that step is periodic), see the module docstring.

    Phi and q_p come from the simulator's own compiled steps (``blade_sim.integrators.integrate``): the linear
    system is run one revolution from rest (q_p) and from each scaled unit state eps e_j (eps Phi e_j + q_p; both
    methods are linear on a linear system, so this is their fundamental matrix to rounding). ``trace``: also
    int tr L dpsi (the trapezoid rule on the step starts, for the Liouville check). Raises NumericalError when a
    multiplier is within ``min_distance`` of 1 (Eq. 27 has then no unique solution; the test is on the multipliers,
    not on zeta).
    """
    f = model.kernel(integrate)
    n = model.n_states
    expo, key = workspace(method, n)
    h = 2 * math.pi / n_steps
    u = inputs.vector(psi0 / model.Omega)
    none = np.empty((0, len(OUTPUTS)))

    def rev(q):
        r = f(float(psi0), psi0 / model.Omega, q, h, int(n_steps), u, 0.0, model.data, 0, none, expo, key)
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
    if not ok:  # a growing linear system: the RK4 fundamental matrix directly (no divergence check; the ETD
        # start differs from it by the step error, ~1e-7 at 1 deg)
        F = fundamental(model, inputs, psi0=psi0, n_steps=n_steps)
        Phi, qp = F.Phi, F.q_end
    lam, q0 = _eq29(Phi, qp, min_distance)
    # periodicity check, independent of the algebra above: the orbit from q0 integrated once more on its own
    qe = rev(q0.copy())[0]
    tr = math.nan
    if trace:
        kj = model.kernel(rhs_jac)
        J = np.empty((n, n))
        tr = 0.0
        for k in range(n_steps):
            psi = psi0 + k * h
            u[Input.t] = psi / model.Omega
            kj(psi, np.zeros(n), u, 0.0, model.data, J)
            tr += h * float(np.trace(J))
    return PeriodicSolution(q0=q0, Phi=Phi, multipliers=lam, residual=float(np.max(np.abs(qe - q0))),
                            trace_integral=tr, n_steps=int(n_steps), psi0=float(psi0))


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
    f = model.kernel(rk4_fundamental)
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

    n_steps: steps per revolution (default ``MAGNUS_STEPS``), three times finer inside the tower-shadow sector; the
    step error is what doubling them changes (``stability(check_steps=True)`` measures it). Raises NumericalError
    when a multiplier of Phi_L is within ``min_distance`` of 1.

    The Liouville identity holds here by construction (det exp(Omega) = exp(tr Omega), and tr Omega is the Gauss
    rule of int tr A): it checks the exponentials and products to rounding, not the step size; the step error is
    what halving the steps changes (``stability(check_steps=True)``) or the RK4 reference (method "rk4")."""
    n = model.n_states
    steps = mesh(float(psi0), _check_steps("floquet_pair", n_steps), model.data)
    u = inputs.vector(psi0 / model.Omega)
    M, sub, trL = model.kernel(magnus_linear)(steps, psi0 / model.Omega, u, model.data)
    Phi = M[:n, :n].copy()
    qp = M[:n, n].copy()
    lam, q0 = _eq29(Phi, qp, min_distance)
    res = float(np.max(np.abs((np.eye(n) - Phi) @ q0 - qp)) / max(np.max(np.abs(qp)), 1e-300))
    PhiN, trN, orbit = None, math.nan, None
    if linearized:
        PhiN, trN, orbit = model.kernel(magnus_linearized)(steps, psi0 / model.Omega, u, model.data,
                                                           np.append(q0, 1.0), sub, np.empty((0, 2, n)))
    return FloquetPair(Phi_L=Phi, q_p=qp, q0=q0, Phi_N=PhiN, trace_L=float(trL), trace_N=float(trN), residual=res,
                       mesh=steps, orbit=orbit, multipliers_L=lam)


def linearized_along(model: BladeModel, inputs: Inputs, orbit, *, psi0: float = 0.0, n_steps: int = MAGNUS_STEPS):
    """Monodromy of the system linearized along a given orbit (a callable psi -> states (len(psi), 6N), periodic),
    by the Magnus steps of ``floquet_pair``. Returns (Phi, int tr A dpsi)."""
    n = model.n_states
    steps = mesh(float(psi0), _check_steps("stability_along", n_steps), model.data)
    h = np.diff(steps)
    c1, c2 = GAUSS_NODES
    pts = np.stack([steps[:-1] + c1 * h, steps[:-1] + c2 * h], axis=1)
    Q = np.ascontiguousarray(np.asarray(orbit(pts.ravel()), dtype=float).reshape(len(h), 2, n))
    u = inputs.vector(psi0 / model.Omega)
    Phi, tr, _ = model.kernel(magnus_linearized)(steps, psi0 / model.Omega, u, model.data, np.zeros(n + 1),
                                                 np.empty((0, 3, n + 1, n + 1)), Q)
    return Phi, float(tr)
