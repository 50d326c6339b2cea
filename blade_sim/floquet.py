"""Floquet analysis of a linear periodic system x' = A(t) x, A(t + T) = A(t): multipliers, exponents, tracking.

Model-independent: A is any callable t -> (n, n) array, in any time unit. For a blade, time is the azimuth psi and
T = 2 pi, so exponents come out in units of Omega (the paper's zeta in "per Omega").

- ``monodromy``: Phi = Phi(t0 + T), Phi' = A Phi, Phi(t0) = I, all n columns in one tolerance-controlled
  ``scipy.integrate.solve_ivp`` call.
- ``floquet``: multipliers Lambda = eig(Phi) and characteristic exponents lambda = zeta + i omega with
  Lambda = exp(lambda T): zeta = ln|Lambda| / T exactly, omega = (arg Lambda + 2 pi k) / T only up to the integer
  k. A frequency hint picks k (see ``floquet``); without one the principal branch omega in (-pi/T, pi/T] is kept.
- Liouville's formula det Phi(t0 + T) = exp(int tr A dt) is the accuracy diagnostic (``liouville_error``).
- ``track``: continuity of the branches along a parameter sweep.

What a multiplier cannot tell. Lambda and conj(Lambda) come from omega and also from k 2 pi/T - omega: from the
multipliers alone omega is known only inside one interval between consecutive multiples of pi/T (half the
fundamental frequency 2 pi/T). A hint picks that interval, so it must lie in the same one as the true frequency; a
flap mode of a blade at 0.97/rev with hint nu = 1.05/rev comes out at 1.03/rev. Two remedies are built in: groups
that name their displacement and rate states (then the eigenvector gives the sign of omega, which settles it), and
``track``, which follows the eigenvectors through such crossings along a sweep.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np
import scipy.integrate
import scipy.optimize

from .errors import InputError
from .model.jit import kernel

__all__ = ["FloquetResult", "Track", "monodromy", "floquet", "floquet_of", "track"]

_SRC = "floquet"
_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


@dataclass(frozen=True, eq=False)
class FloquetResult:
    """Floquet multipliers and exponents of one monodromy matrix, one entry per eigenvalue.

    Phi: monodromy matrix (n, n); T: period (time units); multipliers: eigenvalues Lambda of Phi (complex);
    exponents: lambda = zeta + i omega, Lambda = exp(lambda T); zeta: ln|Lambda| / T, 1/time (for a blade with
    time psi and T = 2 pi: units of Omega), > 0 unstable; omega: frequency, rad/time, on the branch chosen by the
    hint (else principal); eigenvectors: columns, unit 2-norm, largest entry real positive; labels: per eigenvalue,
    the group with the largest participation (None without groups); participation: (n_groups, n), each column's
    share per group (sums to <= 1), None without groups; group_names: the groups' labels in their order;
    trace_integral: int_{t0}^{t0+T} tr A dt if known; liouville_error: |det Phi - exp(trace_integral)| /
    exp(trace_integral), None without trace_integral; min_distance_to_one: min |1 - Lambda| (where the periodic
    solution of x' = A x + f, Eq. 27, stops being unique).

    Order: by group (in the groups' order, unlabeled last), then by |omega|, positive omega first, then by zeta
    descending.
    """

    Phi: np.ndarray
    T: float
    multipliers: np.ndarray
    exponents: np.ndarray
    zeta: np.ndarray
    omega: np.ndarray
    eigenvectors: np.ndarray
    labels: tuple | None
    liouville_error: float | None
    min_distance_to_one: float
    trace_integral: float | complex | None = None
    participation: np.ndarray | None = None
    group_names: tuple | None = None

    def least_stable(self) -> int:
        """Index of the eigenvalue with the largest zeta (the least stable one)."""
        return int(np.argmax(self.zeta))


@dataclass(frozen=True, eq=False)
class Track:
    """Branches followed along a sweep of K points.

    results: the K FloquetResults, each reordered so that entry i is branch i and with omega shifted by multiples
    of 2 pi/T to be continuous; zeta, omega: (K, n) arrays of the same; labels: the first point's labels (the
    branches' names; each result keeps its own labels, which may change at veerings); order: (K, n) ints,
    order[k, i] is the index of branch i in the k-th input result.
    """

    results: tuple
    zeta: np.ndarray
    omega: np.ndarray
    labels: tuple | None
    order: np.ndarray


# --------------------------------------------------------------------------------------------------- validation

def _period(T, field: str = "T") -> float:
    if isinstance(T, bool) or not isinstance(T, numbers.Real) or not math.isfinite(T) or T <= 0:
        raise InputError(_SRC, field, f"the period must be a finite number > 0, got {T!r}")
    return float(T)


def _square(M, field: str, n: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(M)
    except Exception:  # noqa: BLE001 - anything that numpy cannot turn into an array
        raise InputError(_SRC, field, "must be a square numeric array") from None
    if a.dtype.kind not in "iufc":
        raise InputError(_SRC, field, f"must be a square numeric array, got dtype {a.dtype}")
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] == 0:
        raise InputError(_SRC, field, f"must be a square (n, n) array with n >= 1, got shape {a.shape}")
    if n is not None and a.shape != (n, n):
        raise InputError(_SRC, field, f"must have shape ({n}, {n}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(_SRC, field, "contains non-finite values (nan or inf)")
    return a.astype(complex if a.dtype.kind == "c" else float)


# --------------------------------------------------------------------------------------------------- monodromy

def _integrate(A: Callable, T, n, rtol, atol, method, t0, max_step, with_trace: bool):
    T = _period(T)
    if isinstance(t0, bool) or not isinstance(t0, numbers.Real) or not math.isfinite(t0):
        raise InputError(_SRC, "t0", f"must be a finite number, got {t0!r}")
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if isinstance(tol, bool) or not isinstance(tol, numbers.Real) or not (0 < tol < 1):
            raise InputError(_SRC, name, f"must be a number in (0, 1), got {tol!r}")
    if isinstance(method, str) and method not in _METHODS:
        raise InputError(_SRC, "method", f"must be one of {', '.join(_METHODS)}, got {method!r}")
    if max_step is None:
        max_step = math.inf
    elif isinstance(max_step, bool) or not isinstance(max_step, numbers.Real) or not max_step > 0:
        raise InputError(_SRC, "max_step", f"must be a number > 0, got {max_step!r}")
    if not callable(A):
        raise InputError(_SRC, "A", "must be a callable t -> (n, n) array")
    if n is not None and (isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1):
        raise InputError(_SRC, "n", f"must be an integer >= 1, got {n!r}")
    A0 = _square(A(float(t0)), f"A(t0 = {t0!r})", n)
    n = A0.shape[0]
    nn = n * n
    dtype = A0.dtype

    def rhs(t, y):
        a = np.asarray(A(t))
        if a.shape != (n, n):
            raise InputError(_SRC, "A", f"A(t = {t!r}) has shape {a.shape}, expected ({n}, {n})")
        if not np.all(np.isfinite(a)):
            raise InputError(_SRC, "A", f"A(t = {t!r}) contains non-finite values")
        d = (a @ y[:nn].reshape(n, n)).ravel()
        return np.concatenate([d, [np.trace(a)]]) if with_trace else d

    y0 = np.eye(n, dtype=dtype).ravel()
    if with_trace:
        y0 = np.concatenate([y0, np.zeros(1, dtype=dtype)])
    sol = scipy.integrate.solve_ivp(rhs, (float(t0), float(t0) + T), y0, method=method, rtol=rtol, atol=atol,
                                    max_step=max_step)
    if sol.status != 0:
        raise InputError(_SRC, "A", f"the integration over one period failed ({sol.message})")
    y = sol.y[:, -1]
    if not np.all(np.isfinite(y)):
        raise InputError(_SRC, "A", "the fundamental matrix overflowed within one period")
    Phi = y[:nn].reshape(n, n)
    tr = y[nn] if with_trace else None
    if tr is not None and dtype.kind != "c":
        tr = float(np.real(tr))
    return Phi, T, tr


def monodromy(A: Callable, T: float, n: int | None = None, *, rtol: float = 1e-10, atol: float = 1e-12,
              method: str = "DOP853", t0: float = 0.0, max_step: float | None = None) -> np.ndarray:
    """Monodromy matrix Phi(t0 + T) of x' = A(t) x (Phi' = A Phi, Phi(t0) = I), by solve_ivp.

    A: callable t -> (n, n) array, real or complex; T: period (time units), > 0; n: checked against A's shape if
    given. rtol, atol: the integrator's tolerances on the entries of Phi (which start as the identity); a
    multiplier much smaller than the largest is resolved only to about rtol |Lambda_max| + atol absolutely, so
    its zeta to about that / (|Lambda| T). max_step
    caps the step, for A with short features (a tower-shadow pulse) that an adaptive step could jump over.
    """
    return _integrate(A, T, n, rtol, atol, method, t0, max_step, with_trace=False)[0]


# ----------------------------------------------------------------------------------------------------- floquet

def _groups_cached(groups, n: int):
    """_groups, remembered for read-only mappings of tuples (such as ``blade_sim.stability.mode_groups``): a sweep
    passes the same groups for every point."""
    if type(groups) is not MappingProxyType or not all(
            isinstance(v, tuple) and all(isinstance(x, tuple) for x in v) for v in groups.values()):
        return _groups(groups, n)
    hit = _PARSED.get(id(groups))
    if hit is not None and hit[0] is groups and hit[1] == n:
        return hit[2]
    parsed = _groups(groups, n)
    if len(_PARSED) > 64:
        _PARSED.clear()
    _PARSED[id(groups)] = (groups, n, parsed)
    return parsed


_PARSED: dict = {}


def _groups(groups, n: int):
    """Parse groups: label -> indices, or label -> (displacement indices, rate indices)."""
    if groups is None:
        return None
    if not isinstance(groups, Mapping) or len(groups) == 0:
        raise InputError(_SRC, "groups", "must be a non-empty dict label -> state indices")
    out, seen = [], {}

    def idx(seq, field):
        try:
            a = np.asarray(seq)
        except Exception:  # noqa: BLE001
            a = np.asarray([None])
        if a.ndim != 1 or a.size == 0 or a.dtype.kind not in "iu":
            raise InputError(_SRC, field, f"must be a non-empty list of integer state indices, got {seq!r}")
        if np.any(a < 0) or np.any(a >= n):
            raise InputError(_SRC, field, f"state indices must lie in [0, {n - 1}], got {a.tolist()}")
        return a.astype(int)

    for label, spec in groups.items():
        if not isinstance(label, str) or not label:
            raise InputError(_SRC, "groups", f"labels must be non-empty strings, got {label!r}")
        field = f"groups[{label!r}]"
        pairs = None
        if (isinstance(spec, (tuple, list)) and len(spec) == 2
                and all(isinstance(s, (tuple, list, np.ndarray)) for s in spec)):
            d, r = idx(spec[0], field + ".displacement"), idx(spec[1], field + ".rate")
            if d.size != r.size:
                raise InputError(_SRC, field, f"needs one rate per displacement, got {d.size} and {r.size}")
            pairs = (d, r)
            ind = np.concatenate([d, r])
        else:
            ind = idx(spec, field)
        for i in ind.tolist():
            if i in seen:
                raise InputError(_SRC, field, f"state {i} is already in group {seen[i]!r}")
            seen[i] = label
        out.append((label, ind, pairs))
    return out


@kernel(inline=False)
def _sinkhorn(P, iters, tol):
    """Row and column scales r, s of the Sinkhorn-Knopp iteration on P (see _balance); returns r. Compiled: a few
    hundred tiny steps."""
    floor = 1e-300
    n, m = P.shape
    r = np.ones(n)
    s = np.ones(m)
    s_new = np.empty(m)
    for _ in range(iters):
        for i in range(n):
            acc = 0.0
            for j in range(m):
                acc += P[i, j] * s[j]
            r[i] = 1.0 / max(acc, floor)
        lg = 0.0
        for j in range(m):
            acc = 0.0
            for i in range(n):
                acc += P[i, j] * r[i]
            s_new[j] = 1.0 / max(acc, floor)
            lg += math.log(s_new[j])
        g = math.exp(lg / m)  # keep the scales bounded (only ratios matter)
        change = 0.0
        for j in range(m):
            s_new[j] /= g
            change = max(change, abs(s_new[j] / s[j] - 1.0))
            s[j] = s_new[j]
        if change < tol:
            break
    for i in range(n):
        acc = 0.0
        for j in range(m):
            acc += P[i, j] * s[j]
        r[i] = 1.0 / max(acc, floor)
    return r


def _balance(V: np.ndarray, iters: int = 500, tol: float = 1e-10) -> np.ndarray:
    """State scale d (n,) such that |diag(d) V diag(s)|^2 has equal row and column sums (Sinkhorn-Knopp).

    Removes the units of the states from mode comparisons: at convergence, rescaling the states or the
    eigenvectors leaves diag(d) V unchanged up to column factors. The iteration converges fast within strongly
    coupled groups and slowly between nearly uncoupled ones, whose relative scale then stays near the start;
    that moves only small participations, not the labels.
    """
    P = np.abs(V) ** 2
    P = np.ascontiguousarray(P / np.max(P))
    r = _sinkhorn(P, iters, tol)
    return np.sqrt(r / np.max(r))


def _unit_columns(V: np.ndarray) -> np.ndarray:
    V = V / np.linalg.norm(V, axis=0, keepdims=True)
    k = np.argmax(np.abs(V), axis=0)
    ph = V[k, np.arange(V.shape[1])]
    return V * (np.abs(ph) / ph)[None, :]


def _hints(frequency_hint, parsed, labels, V, n):
    """Per eigenvalue: a tuple of hint magnitudes (empty: principal branch)."""
    if frequency_hint is None:
        return [()] * n

    def num(h, field):
        if h is None:
            return ()
        if isinstance(h, bool) or not isinstance(h, numbers.Real) or not math.isfinite(h):
            raise InputError(_SRC, field, f"must be a finite frequency (rad per time unit) or None, got {h!r}")
        return (abs(float(h)),)

    if callable(frequency_hint):
        return [num(frequency_hint(labels[j] if labels else None, V[:, j].copy()), "frequency_hint(...)")
                for j in range(n)]
    if isinstance(frequency_hint, Mapping):
        if parsed is None:
            raise InputError(_SRC, "frequency_hint", "a dict of hints needs groups (its keys are group labels)")
        names = [g[0] for g in parsed]
        for key in frequency_hint:
            if key not in names:
                raise InputError(_SRC, "frequency_hint", f"{key!r} is not a group label (known: {', '.join(names)})")
        table = {k: num(v, f"frequency_hint[{k!r}]") for k, v in frequency_hint.items()}
        return [table.get(labels[j], ()) if labels[j] is not None else () for j in range(n)]
    if isinstance(frequency_hint, numbers.Real) and not isinstance(frequency_hint, bool):
        return [num(frequency_hint, "frequency_hint")] * n
    try:
        h = np.asarray(frequency_hint, dtype=float)
    except (TypeError, ValueError):
        raise InputError(_SRC, "frequency_hint", "must be a number, a list of numbers, a dict or a callable") from None
    if h.ndim != 1 or h.size == 0 or not np.all(np.isfinite(h)):
        raise InputError(_SRC, "frequency_hint", "must be a non-empty 1-D list of finite frequencies")
    if parsed is not None:
        if h.size != len(parsed):
            raise InputError(_SRC, "frequency_hint", f"with groups, give one hint per group ({len(parsed)}), "
                             f"got {h.size}")
        table = {g[0]: (abs(float(v)),) for g, v in zip(parsed, h)}
        return [table[labels[j]] if labels[j] is not None else () for j in range(n)]
    return [tuple(np.abs(h).tolist())] * n


def _branch(p: float, w: float, hints: tuple, sign: int | None) -> float:
    """omega = p + k w closest to +-h (to sign*h when the sign is known) for the hints h; p principal."""
    if not hints:
        return p
    best, best_d = p, math.inf
    ties = []
    for h in hints:
        for tgt in ((h, -h) if sign is None else (sign * h,)):
            x = p + w * round((tgt - p) / w)
            d = abs(x - tgt)
            if d < best_d - 1e-9 * w:
                best, best_d, ties = x, d, [x]
            elif abs(d - best_d) <= 1e-9 * w:
                ties.append(x)
    if len(ties) > 1:  # mirror-symmetric tie: keep the sign of the principal value (positive for real Lambda)
        want = -1.0 if p < 0 else 1.0
        for x in ties:
            if x * want > 0:
                return x
    return best


def floquet(Phi, T: float, *, trace_integral: float | None = None, frequency_hint=None,
            groups: Mapping | None = None) -> FloquetResult:
    """Floquet multipliers, exponents and labels from a monodromy matrix Phi over period T.

    trace_integral: int_{t0}^{t0+T} tr A dt, enables ``liouville_error``.

    groups: dict label -> state indices of one degree of freedom (its displacement and rate states), e.g.
    {"flap 1": [0, 6], "lag 1": [1, 7]}, or label -> (displacement indices, rate indices) in matching order, e.g.
    {"flap 1": ([0], [6])}, which also gives the sign of omega from the eigenvector (Im of the rate/displacement
    quotient v_r . conj(v_d) / |v_d|^2: omega for constant coefficients, omega plus a weighted share of the
    eigenvector's harmonics for periodic ones, so its sign is reliable when one harmonic dominates, as it does
    for a mode labeled by its rotating frequency). Each eigenvector is labeled by
    the group with the largest participation, the share of sum |v_i|^2 over the group's states after the states
    are balanced: all states are scaled by one factor each so that |v_ij|^2 over all eigenvectors has equal row
    and column sums (Sinkhorn-Knopp, at most 500 sweeps). That makes the labels independent of the units of the
    states (m against rad, mm against m). The factor ~lambda between a rate and its displacement is common to all
    groups within one eigenvector, so it biases no group as long as each group holds both kinds of state.

    frequency_hint (rad per time unit; magnitudes): None -> principal omega in (-pi/T, pi/T]; a number -> one hint
    for all; a dict label -> hint (needs groups; unlisted labels stay principal); a list -> one per group in the
    groups' order, or, without groups, a set of expected frequencies (each eigenvalue takes the branch nearest to
    any of them); a callable f(label, eigenvector) -> hint or None. For each multiplier the branch k with
    omega = (arg Lambda + 2 pi k)/T closest to +hint or -hint is chosen (to sign * hint when the groups give the
    sign). For the blade the hint is the mode's rotating natural frequency (per rev when time is psi). A real
    positive multiplier then gets omega = a multiple of 2 pi/T near the hint (a frequency locked to the rotation);
    pass no hint (or 0) for it to stay at 0.
    """
    T = _period(T)
    Phi = _square(Phi, "Phi")
    n = Phi.shape[0]
    if trace_integral is not None:
        if isinstance(trace_integral, bool) or not isinstance(trace_integral, numbers.Number) \
                or not np.isfinite(trace_integral):
            raise InputError(_SRC, "trace_integral", f"must be a finite number, got {trace_integral!r}")
    parsed = _groups_cached(groups, n)

    lam, V = np.linalg.eig(Phi)  # LAPACK geev, as scipy.linalg.eig, without its checks' overhead
    V = _unit_columns(V)
    w = 2.0 * math.pi / T
    with np.errstate(divide="ignore"):
        zeta = np.log(np.abs(lam)) / T
    ang = np.angle(lam)
    ang = np.where(ang <= -math.pi, math.pi, ang)  # principal branch (-pi, pi]
    p = ang / T

    labels = part = names = None
    signs = [None] * n
    if parsed is not None:
        d = _balance(V)
        W = d[:, None] * V
        W2 = np.abs(W) ** 2
        W2 = W2 / np.sum(W2, axis=0, keepdims=True)
        part = np.array([np.sum(W2[g[1], :], axis=0) for g in parsed])
        names = tuple(g[0] for g in parsed)
        best = np.argmax(part, axis=0)
        labels = tuple(names[b] if part[b, j] > 0 else None for j, b in enumerate(best))
        # the sign of omega from each labelled column's rate/displacement ratio over the rows of its group
        qi = np.zeros(n)  # imaginary part of q_j = <v_d, v_r> / |v_d|^2 (0: no sign)
        for b, g in enumerate(parsed):
            pairs = g[2]
            cols = best == b
            if pairs is None or not cols.any():
                continue
            vd, vr = V[pairs[0]], V[pairs[1]]  # the group's displacement and rate rows, every column
            den = np.sum(vd.real ** 2 + vd.imag ** 2, axis=0)
            num = np.sum(np.conj(vd) * vr, axis=0).imag
            ok = cols & (den > 0)
            qi[ok] = num[ok] / den[ok]
        for j in range(n):
            if labels[j] is not None and abs(qi[j]) > 1e-6 * w:
                signs[j] = 1 if qi[j] > 0 else -1
    hints = _hints(frequency_hint, parsed, labels, V, n)
    omega = np.array([_branch(float(p[j]), w, hints[j], signs[j]) for j in range(n)])

    rank = {nm: i for i, nm in enumerate(names)} if names else {}
    order = sorted(range(n), key=lambda j: (rank.get(labels[j], len(rank)) if labels else 0, abs(omega[j]),
                                            -omega[j], -zeta[j]))
    order = np.array(order, dtype=int)
    lam, V, zeta, omega = lam[order], V[:, order], zeta[order], omega[order]
    if labels is not None:
        labels = tuple(labels[j] for j in order)
        part = part[:, order]

    err = None
    if trace_integral is not None:
        sign, logdet = np.linalg.slogdet(Phi)
        with np.errstate(over="ignore", invalid="ignore"):
            err = float(abs(sign * np.exp(logdet - trace_integral) - 1.0)) if sign != 0 else 1.0
        if not math.isfinite(err):
            err = math.inf
    return FloquetResult(Phi=Phi, T=T, multipliers=lam, exponents=zeta + 1j * omega, zeta=zeta, omega=omega,
                         eigenvectors=V, labels=labels, liouville_error=err,
                         min_distance_to_one=float(np.min(np.abs(1.0 - lam))), trace_integral=trace_integral,
                         participation=part, group_names=names)


def floquet_of(A: Callable, T: float, n: int | None = None, *, rtol: float = 1e-10, atol: float = 1e-12,
               method: str = "DOP853", t0: float = 0.0, max_step: float | None = None, frequency_hint=None,
               groups: Mapping | None = None) -> FloquetResult:
    """``monodromy`` and ``floquet`` in one: the trace integral rides along in the same solve_ivp call as one
    extra state (x_{n^2}' = tr A), so the Liouville diagnostic comes for free."""
    Phi, T, tr = _integrate(A, T, n, rtol, atol, method, t0, max_step, with_trace=True)
    return floquet(Phi, T, trace_integral=tr, frequency_hint=frequency_hint, groups=groups)


# ------------------------------------------------------------------------------------------------------- track

def track(results_sequence: Sequence[FloquetResult]) -> Track:
    """Follow the eigenvalue branches along a sweep of FloquetResults (consecutive sweep points).

    Each point is matched to the previous one by the Hungarian algorithm (scipy linear_sum_assignment) on the cost
    (1 - MAC_ij) + d_ij / (2 pi/T): MAC the modal assurance criterion |a_i^H b_j|^2 / (|a_i|^2 |b_j|^2) of the
    eigenvectors in the previous point's balanced state scaling (see ``floquet``), d_ij the distance of the
    exponents with omega taken modulo 2 pi/T. The eigenvector term is what carries a branch through a multiple of
    pi/T, where the multipliers alone cannot tell omega from 2 pi k/T - omega. Then each matched omega is shifted
    by the multiple of 2 pi/T that brings it closest to the previous point's. The first point is kept as it is
    (its branches as its own hint chose them). The sweep must be fine enough for both to change little per step.
    """
    if isinstance(results_sequence, FloquetResult) or not isinstance(results_sequence, Sequence) \
            or len(results_sequence) == 0:
        raise InputError(_SRC, "results_sequence", "must be a non-empty list of FloquetResult")
    for k, r in enumerate(results_sequence):
        if not isinstance(r, FloquetResult):
            raise InputError(_SRC, f"results_sequence[{k}]", f"must be a FloquetResult, got {type(r).__name__}")
    n = results_sequence[0].multipliers.size
    for k, r in enumerate(results_sequence):
        if r.multipliers.size != n:
            raise InputError(_SRC, f"results_sequence[{k}]", f"has {r.multipliers.size} eigenvalues, the first "
                             f"point {n}")
    prev = results_sequence[0]
    out, orders = [prev], [np.arange(n)]
    for cur in results_sequence[1:]:
        w = 2.0 * math.pi / cur.T
        d = _balance(prev.eigenvectors)
        a = d[:, None] * prev.eigenvectors
        b = d[:, None] * cur.eigenvectors
        a = a / np.linalg.norm(a, axis=0, keepdims=True)
        b = b / np.linalg.norm(b, axis=0, keepdims=True)
        mac = np.abs(a.conj().T @ b) ** 2
        with np.errstate(invalid="ignore"):
            dz = prev.zeta[:, None] - cur.zeta[None, :]
            dz = np.where(np.isnan(dz), 0.0, dz)  # both -inf (Lambda = 0): same place
            dw = prev.omega[:, None] - cur.omega[None, :]
            dw = dw - w * np.round(dw / w)
            cost = (1.0 - mac) + np.hypot(dz, dw) / w
        cost = np.where(np.isfinite(cost), cost, 1e6)
        rows, cols = scipy.optimize.linear_sum_assignment(cost)
        perm = cols[np.argsort(rows)]
        om = cur.omega[perm]
        om = om + w * np.round((prev.omega - om) / w)
        ze = cur.zeta[perm]
        new = replace(cur, multipliers=cur.multipliers[perm], exponents=ze + 1j * om, zeta=ze, omega=om,
                      eigenvectors=cur.eigenvectors[:, perm],
                      labels=tuple(cur.labels[j] for j in perm) if cur.labels is not None else None,
                      participation=cur.participation[:, perm] if cur.participation is not None else None)
        out.append(new)
        orders.append(perm)
        prev = new
    # orders are relative to each (unpermuted) input, since perm indexes cur as given
    return Track(results=tuple(out), zeta=np.array([r.zeta for r in out]), omega=np.array([r.omega for r in out]),
                 labels=results_sequence[0].labels, order=np.array(orders, dtype=int))
