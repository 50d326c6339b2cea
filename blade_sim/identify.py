"""Model-free Floquet identification: the one-period map fitted to responses sampled once per period.

A linear periodic system sampled once per period at a fixed phase is a constant linear map, x_{k+1} = M x_k with
M the monodromy matrix (about a periodic orbit of a forced system: x_{k+1} = M x_k + c, an affine map, because
x - x_p obeys the homogeneous one). Responses from runs started at different perturbations (a simulator, a test
rig) give M by least squares over all consecutive sample pairs, and its eigenvalues are the Floquet multipliers,
without a model of A(t).

Which multipliers the data determine: a mode that has decayed below the data's resolution one sample later, or
that no run excites, is set by roundoff and noise. A multiplier counts as identified when its standard error (from
first-order perturbation of the least-squares fit and of the eigenvalue) is at most ``rel_tol`` |Lambda|; the
criterion, its noise model and why it is invariant under the states' units: docs/identify.md.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .errors import InputError

__all__ = ["IdentifiedMap", "identify_one_rev_map"]

_SRC = "identify"
_EPS = np.finfo(float).eps
_SQRT_EPS = math.sqrt(_EPS)


@dataclass(frozen=True, eq=False)
class IdentifiedMap:
    """The one-period map x_{k+1} = M x_k (+ c) fitted to sampled responses.

    M: (n, n), the identified monodromy matrix; c: (n,) offset when forced, else None; fixed_point: x* = M x* + c
    (the periodic orbit's state at the sampling phase) when forced and I - M is invertible to working accuracy,
    else None; multipliers: eigenvalues of M, ordered by |Lambda| descending, positive angle first;
    exponents: zeta + i omega, zeta = ln|Lambda| / T (1/time), omega = arg(Lambda) / T on the principal branch
    (-pi/T, pi/T]; multiplier_se: the standard error of each multiplier (module docstring); identifiable: per
    multiplier, se <= rel_tol |Lambda|; eigenvectors: columns of M's, unit 2-norm; residual: rms of the fit
    residual relative to the rms of the fitted samples; singular_values: of the regression matrix with each
    regressor column scaled to unit 2-norm (unit-free; s_max / s_min is its condition number); rank: the number
    of singular values above rcond s_max; n_pairs: the sample pairs used; T: period (time units).
    """

    M: np.ndarray
    c: np.ndarray | None
    fixed_point: np.ndarray | None
    multipliers: np.ndarray
    exponents: np.ndarray
    zeta: np.ndarray
    omega: np.ndarray
    multiplier_se: np.ndarray
    identifiable: np.ndarray
    eigenvectors: np.ndarray
    residual: float
    singular_values: np.ndarray
    rank: int
    n_pairs: int
    T: float


def _runs(samples) -> list[np.ndarray]:
    if isinstance(samples, np.ndarray):
        if samples.ndim == 3:
            seq = list(samples)
        elif samples.ndim == 2:
            seq = [samples]
        else:
            raise InputError(_SRC, "samples", f"must be a list of (n_k, n) arrays, got an array of shape "
                             f"{samples.shape}")
    elif isinstance(samples, Sequence) and not isinstance(samples, (str, bytes)) and len(samples) > 0:
        seq = list(samples)
    else:
        raise InputError(_SRC, "samples", "must be a non-empty list of (n_k, n) arrays, one per run")
    runs, n = [], None
    for k, s in enumerate(seq):
        try:
            a = np.asarray(s, dtype=float)
        except (TypeError, ValueError):
            raise InputError(_SRC, f"samples[{k}]", "must be a real numeric (n_k, n) array") from None
        if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1:
            raise InputError(_SRC, f"samples[{k}]", f"must be a 2-D (n_k, n) array, one state per row, got shape "
                             f"{a.shape}")
        if n is None:
            n = a.shape[1]
        elif a.shape[1] != n:
            raise InputError(_SRC, f"samples[{k}]", f"has {a.shape[1]} states per sample, samples[0] has {n}")
        if not np.all(np.isfinite(a)):
            raise InputError(_SRC, f"samples[{k}]", "contains non-finite values (nan or inf)")
        runs.append(a)
    return runs


def identify_one_rev_map(samples, *, T: float = 2 * math.pi, forced: bool = False, rcond: float | None = None,
                         rel_tol: float = 1e-3, resolution: float = _EPS) -> IdentifiedMap:
    """Fit x_{k+1} = M x_k (+ c when ``forced``) to per-period samples and report M's Floquet multipliers.

    samples: list of (n_k, n) arrays, one per run, row k the state at the sampling phase after k periods (float64);
    runs from different perturbations, together at least n (+1 when forced) sample pairs, and for M to be
    determined they must span the state space. T: the period (time units, 2 pi for psi). forced: fit the affine
    map of a forced system about its unknown periodic orbit. rcond: singular values of the (equilibrated)
    regression below rcond * s_max are cut; default max(pairs, unknowns) * eps. rel_tol: the identifiability
    threshold on se / |Lambda|; resolution: relative resolution of each recorded state with respect to its full
    scale (eps for exact float64 data, about the integrator's rtol for simulated data, the sensor's for measured
    data); both enter only the ``identifiable`` flags and ``multiplier_se`` (module docstring).
    """
    if isinstance(T, bool) or not isinstance(T, numbers.Real) or not math.isfinite(T) or T <= 0:
        raise InputError(_SRC, "T", f"the period must be a finite number > 0, got {T!r}")
    if not isinstance(forced, bool):
        raise InputError(_SRC, "forced", f"must be True or False, got {forced!r}")
    if isinstance(rel_tol, bool) or not isinstance(rel_tol, numbers.Real) or not rel_tol > 0:
        raise InputError(_SRC, "rel_tol", f"must be a number > 0, got {rel_tol!r}")
    if isinstance(resolution, bool) or not isinstance(resolution, numbers.Real) or not (0 < resolution < 1):
        raise InputError(_SRC, "resolution", f"must be a number in (0, 1), got {resolution!r}")
    runs = _runs(samples)
    n = runs[0].shape[1]
    X = np.concatenate([r[:-1] for r in runs], axis=0)
    Y = np.concatenate([r[1:] for r in runs], axis=0)
    m = X.shape[0]
    p = n + (1 if forced else 0)
    if m < p:
        raise InputError(_SRC, "samples", f"{m} sample pairs for {p} unknowns per state: need at least {p} "
                         "(more runs or more periods per run)")
    if rcond is None:
        rcond = max(m, p) * _EPS
    elif isinstance(rcond, bool) or not isinstance(rcond, numbers.Real) or not (0 <= rcond < 1):
        raise InputError(_SRC, "rcond", f"must be a number in [0, 1), got {rcond!r}")

    R = np.concatenate([X, np.ones((m, 1))], axis=1) if forced else X
    scale = np.linalg.norm(R, axis=0)
    if not np.any(scale > 0):
        raise InputError(_SRC, "samples", "all samples are zero: nothing to identify")
    scale = np.where(scale > 0, scale, 1.0)
    U, s, Vt = np.linalg.svd(R / scale, full_matrices=False)
    cut = rcond * s[0]
    keep = s > cut
    rank = int(np.count_nonzero(keep))
    Bs = Vt[keep].T @ ((U[:, keep].T @ Y) / s[keep, None])  # (p, n): Y ~ (R / scale) Bs
    B = Bs / scale[:, None]
    M = B[:n].T.copy()
    c = B[n].copy() if forced else None

    E = Y - R @ B
    ynorm = np.linalg.norm(Y)
    residual = float(np.linalg.norm(E) / ynorm) if ynorm > 0 else 0.0
    dof = m - rank
    sigma = np.sqrt(np.sum(E**2, axis=0) / dof) if dof > 0 else np.zeros(n)
    full_scale = np.max(np.concatenate([np.abs(r) for r in runs], axis=0), axis=0)
    sigma = np.maximum(sigma, resolution * full_scale)

    lam, W, V = scipy.linalg.eig(M, left=True, right=True)
    V = V / np.linalg.norm(V, axis=0, keepdims=True)
    s_eff = np.maximum(s, cut if cut > 0 else _EPS * s[0])
    se = np.empty(n)
    for j in range(n):
        z = np.concatenate([V[:, j], [0.0]]) if forced else V[:, j]
        z = z / scale
        y = Vt @ z
        if np.linalg.norm(y[~keep]) > _SQRT_EPS * np.linalg.norm(y):  # a direction the data do not excite
            se[j] = math.inf
            continue
        g = np.sum(np.abs(y) ** 2 / s_eff**2)
        wv = abs(np.vdot(W[:, j], V[:, j]))
        num = math.sqrt(float(np.sum(np.abs(W[:, j]) ** 2 * sigma**2)) * g)
        se[j] = num / wv if wv > 0 else math.inf
    absl = np.abs(lam)
    ident = (se <= rel_tol * absl) & (absl > 0)

    ang = np.angle(lam)
    ang = np.where(ang <= -math.pi, math.pi, ang)
    order = np.lexsort((-ang, -absl))
    lam, V, se, ident, ang, absl = lam[order], V[:, order], se[order], ident[order], ang[order], absl[order]
    with np.errstate(divide="ignore"):
        zeta = np.log(absl) / T
    omega = ang / T

    fixed = None
    if forced:
        IM = np.eye(n) - M
        if np.linalg.cond(IM) < 1.0 / (1e3 * _EPS):
            fixed = np.linalg.solve(IM, c)
    return IdentifiedMap(M=M, c=c, fixed_point=fixed, multipliers=lam, exponents=zeta + 1j * omega, zeta=zeta,
                         omega=omega, multiplier_se=se, identifiable=ident, eigenvectors=V, residual=residual,
                         singular_values=s, rank=rank, n_pairs=m, T=float(T))
