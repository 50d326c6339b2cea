"""Uncoupled rotating free-vibration modes of a nonuniform cantilevered blade (the basis of the paper's Eq. 22).

Each elastic degree of freedom is solved on its own, as the paper does ("uncoupled rotating modes at zero twist
setting"), by finite elements with cubic Hermite shape functions (C1, nodal value and slope):

- flap w (out of plane, along e_z):  (EI_flap w'')'' - (T w')' - m Omega^2 sin^2(beta_p) w = m omega^2 w
- lag  v (in plane, along e_y):      (EI_lag v'')''  - (T v')' - m Omega^2 v              = m omega^2 v
- torsion phi:   -(GJ phi')' + m (k_m2^2 - k_m1^2) Omega^2 cos^2(beta_p) cos(2 theta) phi = m k_m^2 omega^2 phi

with the centrifugal tension of the preconed blade, T(x) = Omega^2 cos(beta_p) int_x^l m(s) (e1 + s cos beta_p) ds,
clamped root (w = w' = 0, v = v' = 0, phi = 0) and free tip. The -m Omega^2 v term is the in-plane centrifugal
softening, -m Omega^2 sin^2(beta_p) w its out-of-plane share under precone, and the torsion term the propeller
moment of the thin plate (k_m2^2 - k_m1^2 = k_m^2 for k_m1 = 0). theta is 0 ("zero twist setting", the paper's
choice) unless built-in twist and a pitch are asked for.

Properties are interpolated linearly between stations; element ends include every station, and 5-point Gauss
quadrature then integrates the element matrices exactly (integrands are polynomials of degree <= 9). The mesh is
doubled until the estimated relative error of every requested frequency is below ``tol``.

Normalization and units of the result: shapes are dimensionless with tip value 1 (the paper's eta(1) = gamma(1) =
phi(1) = 1), derivatives are taken with respect to xbar = x/l, frequencies are in rad/s, generalized masses are
int m eta^2 dx in kg for bending and int m k_m^2 phi^2 dx in kg m^2 for torsion, generalized stiffnesses are
omega^2 times those.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .blade import Blade
from .errors import InputError

__all__ = ["ModeSet", "RotatingModes", "SpanGrid", "solve_modes", "centrifugal_tension", "DOFS"]

DOFS = ("flap", "lag", "torsion")

# 5-point Gauss-Legendre rule on [0, 1]
_GX, _GW = np.polynomial.legendre.leggauss(5)
_GX = 0.5 * (_GX + 1.0)
_GW = 0.5 * _GW


def _hermite(xi: np.ndarray, h: np.ndarray | float, deriv: int) -> np.ndarray:
    """Cubic Hermite shape functions on an element of length h at local xi in [0, 1].

    Returns shape (..., 4) for the DOFs (value_a, slope_a, value_b, slope_b); derivatives are d/dx (physical).
    """
    xi = np.asarray(xi, dtype=float)
    h = np.asarray(h, dtype=float)
    if deriv == 0:
        n = [1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, h * (-xi**2 + xi**3)]
    elif deriv == 1:
        n = [(-6 * xi + 6 * xi**2) / h, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / h, -2 * xi + 3 * xi**2]
    elif deriv == 2:
        n = [(-6 + 12 * xi) / h**2, (-4 + 6 * xi) / h, (6 - 12 * xi) / h**2, (-2 + 6 * xi) / h]
    elif deriv == 3:
        n = [12 / h**3 + 0 * xi, 6 / h**2 + 0 * xi, -12 / h**3 + 0 * xi, 6 / h**2 + 0 * xi]
    else:
        raise ValueError("deriv must be 0..3")
    return np.stack(np.broadcast_arrays(*n), axis=-1)


@dataclass(frozen=True, eq=False)
class SpanGrid:
    """Spanwise quadrature points of the final mesh, for the integrals of the equations of motion.

    xbar: x/l at the points; weights: quadrature weights in xbar (they sum to 1, so int f dx = l sum(w f));
    x: positions, m; props: blade properties at the points (see Blade.FIELDS) plus ``tension`` (N, at the
    rotor speed of the solve); nodes: element ends, m.
    """

    xbar: np.ndarray
    weights: np.ndarray
    x: np.ndarray
    props: dict[str, np.ndarray]
    nodes: np.ndarray

    def integrate(self, f: np.ndarray) -> np.ndarray:
        """int_0^1 f dxbar over the last axis."""
        return np.asarray(f) @ self.weights


@dataclass(frozen=True, eq=False)
class ModeSet:
    """The modes of one degree of freedom, see the module docstring for units and normalization.

    frequencies: rad/s, ascending; shapes/d1/d2: (n_modes, n_points) at the SpanGrid points, value and first and
    second derivative with respect to xbar; generalized_mass and
    generalized_stiffness: per mode; error_estimate: estimated relative error of each frequency, its relative
    change in the last mesh doubling / 15 (Richardson, h^4 convergence); coefficients: FE nodal coefficients (value
    and slope d/dx in 1/m per node).
    """

    dof: str
    frequencies: np.ndarray
    shapes: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    generalized_mass: np.ndarray
    generalized_stiffness: np.ndarray
    error_estimate: np.ndarray
    coefficients: np.ndarray

    @property
    def n_modes(self) -> int:
        return len(self.frequencies)


@dataclass(frozen=True, eq=False)
class RotatingModes:
    """Result of solve_modes: the blade, the rotor speed, the span grid and one ModeSet per DOF."""

    blade: Blade
    rotor_speed: float  # rad/s
    precone: float  # rad
    grid: SpanGrid
    flap: ModeSet
    lag: ModeSet
    torsion: ModeSet
    n_elements: int
    info: dict = field(default_factory=dict)

    def __getitem__(self, dof: str) -> ModeSet:
        if dof not in DOFS:
            raise KeyError(dof)
        return getattr(self, dof)

    def per_rev(self, dof: str) -> np.ndarray:
        """Frequencies of one DOF divided by the rotor speed (per rev); nan at zero rotor speed."""
        w = self[dof].frequencies
        return w / self.rotor_speed if self.rotor_speed > 0 else np.full_like(w, np.nan)

    def hz(self, dof: str) -> np.ndarray:
        return self[dof].frequencies / (2 * math.pi)

    def evaluate(self, dof: str, xbar: np.ndarray, deriv: int = 0) -> np.ndarray:
        """Mode shapes of one DOF (n_modes, len(xbar)) at any xbar in [0, 1]; derivatives d^k/dxbar^k."""
        xbar = np.atleast_1d(np.asarray(xbar, dtype=float))
        nodes = self.grid.nodes
        l = self.blade.length
        x = np.clip(xbar, 0.0, 1.0) * l
        e = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
        h = nodes[e + 1] - nodes[e]
        xi = (x - nodes[e]) / h
        N = _hermite(xi, h, deriv) * l**deriv  # (npts, 4), d/dxbar
        c = self[dof].coefficients  # (n_modes, 2*(n_el+1))
        idx = 2 * e[:, None] + np.arange(4)[None, :]
        return np.einsum("pk,mpk->mp", N, c[:, idx])

    def to_dict(self) -> dict:
        """The CLI's JSON: per-rev frequencies at the top level and Hz under "hz"."""
        out = {d: [float(v) for v in self.per_rev(d)] for d in DOFS}
        out["hz"] = {d: [float(v) for v in self.hz(d)] for d in DOFS}
        return out


def _mesh(stations: np.ndarray, n_elements: int) -> np.ndarray:
    """Element ends: every station, each station interval split in proportion to its length."""
    L = stations[-1]
    nodes = [stations[:1]]
    for a, b in zip(stations[:-1], stations[1:]):
        k = max(1, int(round(n_elements * (b - a) / L)))
        nodes.append(np.linspace(a, b, k + 1)[1:])
    return np.concatenate(nodes)


def centrifugal_tension(blade: Blade, omega: float, precone: float, x: np.ndarray) -> np.ndarray:
    """Centrifugal tension T(x) = Omega^2 cos(bp) int_x^l m(s)(e1 + s cos bp) ds, N; exact for linear m(s).

    The integrand is quadratic on each station interval, so Simpson's rule per interval is exact.
    """
    r, m = blade.r, blade.mass
    c = math.cos(precone)
    e1 = blade.hub_offset
    f = lambda s: np.interp(s, r, m) * (e1 + s * c)  # noqa: E731

    def simpson(a, b):
        return (b - a) / 6.0 * (f(a) + 4.0 * f(0.5 * (a + b)) + f(b))

    seg = simpson(r[:-1], r[1:])
    cum_from_tip = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])  # int_{r_k}^{l}
    k = np.clip(np.searchsorted(r, x, side="right") - 1, 0, len(r) - 2)
    part = simpson(x, r[k + 1])  # int_x^{r_{k+1}}
    return omega**2 * c * (part + cum_from_tip[k + 1])


def _element_basis(nodes: np.ndarray):
    """Hermite shape functions and their x-derivatives at the Gauss points of every element, and the weights.

    Returns (N0, N1, N2, w): N* of shape (n_el, 5, 4), w of shape (n_el, 5) (quadrature weights in metres).
    """
    h = np.diff(nodes)
    N = [_hermite(_GX[None, :], h[:, None], k) for k in range(3)]
    return N[0], N[1], N[2], _GW[None, :] * h[:, None]


def _assemble(basis, p_stiff2, p_stiff1, p_stiff0, p_mass):
    """Global stiffness and mass matrices for int(p2 N''N'' + p1 N'N' + p0 N N) and int(pm N N).

    The coefficient arrays are given at the Gauss points, shape (n_el, 5).
    """
    N0, N1, N2, w = basis
    n_el = w.shape[0]
    Ke = (np.einsum("eq,eqa,eqb->eab", w * p_stiff2, N2, N2)
          + np.einsum("eq,eqa,eqb->eab", w * p_stiff1, N1, N1)
          + np.einsum("eq,eqa,eqb->eab", w * p_stiff0, N0, N0))
    Me = np.einsum("eq,eqa,eqb->eab", w * p_mass, N0, N0)
    ndof = 2 * (n_el + 1)
    flat = _scatter_index(n_el)
    K = np.bincount(flat, Ke.ravel(), ndof * ndof).reshape(ndof, ndof)
    M = np.bincount(flat, Me.ravel(), ndof * ndof).reshape(ndof, ndof)
    return K, M


def _scatter_index(n_el: int) -> np.ndarray:
    """Flat indices into the (ndof x ndof) global matrix of every element-matrix entry."""
    ndof = 2 * (n_el + 1)
    idx = 2 * np.arange(n_el)[:, None] + np.arange(4)[None, :]
    return (idx[:, :, None] * ndof + idx[:, None, :]).ravel()


_DENSE_MAX = 600  # free DOFs up to which the dense solver is used (every shipped blade's converged mesh)


def _lowest_sparse(K, M, n_modes):
    """(mu, vectors) as the dense branch gives them (mu = 1/lam ascending, the lowest lam last), by shift-invert
    Lanczos about lam = 0 on the banded K, M; LinAlgError if K is not positive definite."""
    import scipy.sparse
    import scipy.sparse.linalg

    Ks, Ms = scipy.sparse.csc_matrix(K), scipy.sparse.csc_matrix(M)
    lam, vec = scipy.sparse.linalg.eigsh(Ks, k=n_modes, M=Ms, sigma=0.0, which="LM")
    if np.any(lam <= 0):
        raise np.linalg.LinAlgError("K is not positive definite")
    order = np.argsort(lam)[::-1]  # descending lam: ascending mu
    return 1.0 / lam[order], vec[:, order]


def _solve_dof(dof, basis, props_q, tension_q, omega, precone, n_modes, theta_q):
    m = props_q["mass"]
    zero = np.zeros_like(m)
    if dof == "flap":
        K, M = _assemble(basis, props_q["EI_flap"], tension_q, -m * omega**2 * math.sin(precone) ** 2, m)
        fixed = 2
    elif dof == "lag":
        K, M = _assemble(basis, props_q["EI_lag"], tension_q, -m * omega**2, m)
        fixed = 2
    else:
        km2 = props_q["k_m"] ** 2
        k22_minus_k11 = km2 - 2.0 * props_q["k_m1"] ** 2  # k_m2^2 - k_m1^2 with k_m2^2 = k_m^2 - k_m1^2
        K, M = _assemble(basis, zero, props_q["GJ"],
                         m * k22_minus_k11 * (omega * math.cos(precone)) ** 2 * np.cos(2 * theta_q), m * km2)
        fixed = 1
    Kf, Mf = K[fixed:, fixed:], M[fixed:, fixed:]
    n_free = Kf.shape[0]
    if n_modes > n_free:
        raise InputError("modes", "n_modes", f"at most {n_free} modes on this mesh, asked for {n_modes}")
    # The lowest eigenvalues of K x = lam M x are found as the largest of M x = (1/lam) K x: far less roundoff on
    # fine meshes (K's condition number grows like n^4). It needs K positive definite, i.e. a stable blade. On a
    # large mesh (a finely tabulated blade) the same by sparse shift-invert Lanczos about 0: K and M are banded,
    # so that each doubling costs O(n), not a dense O(n^3) solve.
    try:
        if n_free <= _DENSE_MAX:
            mu, vec = scipy.linalg.eigh(Mf, Kf, subset_by_index=[n_free - n_modes, n_free - 1], driver="gvx",
                                        check_finite=False)
        else:
            mu, vec = _lowest_sparse(Kf, Mf, n_modes)
    except np.linalg.LinAlgError:
        lam0 = scipy.linalg.eigh(Kf, Mf, eigvals_only=True, subset_by_index=[0, 0])[0]
        raise InputError("modes", dof,
                         f"the rotating blade has no positive stiffness in {dof} (omega^2 = {lam0:.3g} rad^2/s^2): "
                         "centrifugal softening exceeds the elastic stiffness") from None
    lam, vec = 1.0 / mu[::-1], vec[:, ::-1]
    coef = np.zeros((n_modes, K.shape[0]))
    coef[:, fixed:] = vec.T
    tip = coef[:, -2].copy()
    if np.any(np.abs(tip) < 1e-8 * np.abs(coef[:, 0::2]).max(axis=1)):
        raise InputError("modes", dof, "a mode has a zero tip value and cannot be normalized to tip = 1")
    coef /= tip[:, None]
    gm = np.einsum("mi,ij,mj->m", coef, M, coef)
    return np.sqrt(lam), coef, gm


def solve_modes(blade: Blade, rotor_speed: float, n_modes: int = 1, *, precone: float | None = None,
                tol: float = 1e-6, n_elements: int | None = None, max_elements: int = 2048,
                pitch: float = 0.0, include_twist: bool = False) -> RotatingModes:
    """Uncoupled rotating modes of flap, lag and torsion (see the module docstring).

    Args:
        blade: the blade (SI).
        rotor_speed: Omega, rad/s (>= 0).
        n_modes: modes per DOF (>= 1).
        precone: beta_p in rad; the blade's own precone when None.
        tol: the mesh is doubled until the estimated relative error of every requested frequency,
            (change on the last doubling) / 15, is below tol; ignored when n_elements is given.
        n_elements: a fixed number of elements (no convergence loop).
        max_elements: the convergence loop stops with an error beyond this.
        pitch, include_twist: the torsion propeller moment uses cos(2 theta) with theta = pitch (+ built-in
            twist when include_twist); the default is the paper's zero twist setting, theta = 0.
    Returns:
        RotatingModes, with ``info["converged"]`` and the estimated relative frequency error per DOF.
    """
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise InputError("modes", "n_modes", f"must be an integer >= 1, got {n_modes!r}")
    if not (math.isfinite(rotor_speed) and rotor_speed >= 0):
        raise InputError("modes", "rotor_speed", f"must be a finite number >= 0 rad/s, got {rotor_speed!r}")
    if not (tol > 0):
        raise InputError("modes", "tol", f"must be > 0, got {tol!r}")
    beta = blade.precone if precone is None else float(precone)
    n_modes = int(n_modes)
    n_int = len(blade.r) - 1
    n_el = int(n_elements) if n_elements is not None else max(8, n_int, 2 * n_modes + 4)
    prev = None
    while True:
        nodes = _mesh(blade.r, n_el)
        h = np.diff(nodes)
        basis = _element_basis(nodes)
        xq = (nodes[:-1, None] + _GX[None, :] * h[:, None])  # (n_el, 5)
        props = blade.at(xq)
        T = centrifugal_tension(blade, rotor_speed, beta, xq)
        theta = pitch + (props["twist"] if include_twist else 0.0)
        theta = np.broadcast_to(theta, xq.shape)
        sols = {d: _solve_dof(d, basis, props, T, rotor_speed, beta, n_modes, theta) for d in DOFS}
        freqs = np.concatenate([sols[d][0] for d in DOFS])
        if n_elements is not None:
            change = {d: np.full(n_modes, np.nan) for d in DOFS}
            converged = None
            break
        if prev is not None and len(prev) == len(freqs):
            # Cubic Hermite elements converge like h^4 in bending frequency (faster in torsion): the error of the
            # finer mesh is estimated as (change on doubling) / (2^4 - 1), Richardson's estimate.
            rel = np.abs(freqs - prev) / freqs / 15.0
            if np.all(rel < tol):
                change = {d: rel[i * n_modes:(i + 1) * n_modes] for i, d in enumerate(DOFS)}
                converged = True
                break
        prev = freqs
        if 2 * (len(nodes) - 1) > max_elements:
            raise InputError("modes", "tol", f"frequencies not converged to {tol:g} with {len(nodes) - 1} elements; "
                             "raise tol or max_elements")
        n_el = 2 * (len(nodes) - 1)

    n_el = len(nodes) - 1
    l = blade.length
    xq_flat = xq.ravel()
    weights = (_GW[None, :] * h[:, None]).ravel() / l
    grid_props = {k: v.ravel() for k, v in props.items()}
    grid_props["tension"] = T.ravel()
    grid = SpanGrid(xbar=xq_flat / l, weights=weights, x=xq_flat, props=grid_props, nodes=nodes)

    # shapes at the grid points (the Gauss points of the mesh) and their xbar derivatives
    idx = 2 * np.arange(n_el)[:, None] + np.arange(4)[None, :]
    sets = {}
    for d in DOFS:
        w_rad, coef, gm = sols[d]
        ce = coef[:, idx]  # (n_modes, n_el, 4)
        vals = [np.einsum("eqk,mek->meq", basis[k], ce).reshape(n_modes, -1) * l**k for k in range(3)]
        sets[d] = ModeSet(dof=d, frequencies=w_rad, shapes=vals[0], d1=vals[1], d2=vals[2],
                          generalized_mass=gm, generalized_stiffness=w_rad**2 * gm, error_estimate=change[d],
                          coefficients=coef)
    info = {"converged": converged, "tol": tol if n_elements is None else None,
            "error_estimate": {d: change[d].tolist() for d in DOFS}}
    return RotatingModes(blade=blade, rotor_speed=float(rotor_speed), precone=beta, grid=grid,
                         n_elements=n_el, info=info, **sets)
