"""Campbell diagrams: the frequency and damping of every labelled mode against a swept scenario parameter, beside
the rotor's harmonics nP.

The points are a stability sweep (``blade_sim.sweep``: the same evaluation, executor and per-process model cache as
``blade-sim stability --sweep``) of the isolated blade, or of the rotor on its tower when the scenario has a
``[tower]`` table. The branches are followed by continuity (``SweepResult.tracked``, ``blade_sim.floquet.track``)
and named by their labels at the first point, so that a mode keeps its name through veerings. At each point a
label's frequency is |omega| of its least damped branch as that point's own Floquet analysis resolved it (a
multiplier gives omega only up to multiples of Omega; the mode's rotating frequency as hint and its eigenvector's
sign pick the branch, as ``blade-sim stability`` reports it), its zeta that branch's ln|Lambda| / (2 pi).

Units: omega and zeta per rev (units of Omega: time is the azimuth psi); f = omega Omega / (2 pi) in Hz at each
point's rotor speed; the damping ratio -zeta / |zeta + i omega| of the exponent (dimensionless, > 0 damped); the
harmonics nP at n Omega / (2 pi) Hz. The files: docs/campbell.md.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .errors import InputError
from .sweep import SweepResult, sweep

__all__ = ["Campbell", "campbell", "campbell_of", "write_csv", "KINDS"]

KINDS = ("linear", "linearized")  # Phi_L and Phi_N (the paper's "linear" and "nonlinear")


@dataclass(frozen=True, eq=False)
class Campbell:
    """A Campbell table: the swept parameter ``name`` at ``values`` (K points), the rotor speed ``speed_rpm`` there,
    the mode ``labels`` (M), and per kind ("linear", "linearized" when computed) ``per_rev`` and ``zeta``: (K, M)
    arrays of the frequency (per rev) and zeta (units of Omega), nan where a point has no result. system: "blade"
    or "rotor-tower"; sweep: the underlying SweepResult (trim, notes, the FloquetResults)."""

    scenario: str
    name: str
    values: np.ndarray
    speed_rpm: np.ndarray
    labels: tuple[str, ...]
    per_rev: MappingProxyType
    zeta: MappingProxyType
    system: str
    sweep: SweepResult

    @property
    def kinds(self) -> tuple[str, ...]:
        return tuple(self.per_rev)

    @property
    def trimmed(self) -> bool:
        return self.sweep.trimmed

    def rev_hz(self) -> np.ndarray:
        """The rotor's frequency Omega / (2 pi), Hz, at each point (the 1P line)."""
        return self.speed_rpm / 60.0

    def hz(self, kind: str = "linear") -> np.ndarray:
        """(K, M) frequencies, Hz."""
        return self.per_rev[kind] * self.rev_hz()[:, None]

    def damping_ratio(self, kind: str = "linear") -> np.ndarray:
        """(K, M) damping ratios -zeta / |zeta + i omega| (dimensionless, > 0 damped)."""
        z, w = self.zeta[kind], self.per_rev[kind]
        with np.errstate(invalid="ignore", divide="ignore"):
            return -z / np.hypot(z, w)

    def harmonic_hz(self, n: int) -> np.ndarray:
        """The nP line: n Omega / (2 pi), Hz, at each point."""
        return n * self.rev_hz()

    def crossings(self, kind: str = "linear", harmonics: int = 8) -> list[tuple[str, int, float]]:
        """Where a mode's frequency meets one of the harmonics 1P .. ``harmonics``P: (label, n, swept value),
        f - n Omega / (2 pi) interpolated linearly between the two points where it changes sign."""
        out = []
        f = self.hz(kind)
        x = self.values
        for m, lab in enumerate(self.labels):
            for n in range(1, harmonics + 1):
                d = f[:, m] - self.harmonic_hz(n)
                for k in range(len(x) - 1):
                    a, b = d[k], d[k + 1]
                    if np.isfinite(a) and np.isfinite(b) and (a == 0.0 or a * b < 0.0):
                        out.append((lab, n, float(x[k] + (x[k + 1] - x[k]) * a / (a - b))))
        return sorted(out, key=lambda c: (c[2], c[0]))


def _branches(res: SweepResult, labels, kind: str):
    """(K, M) frequency per rev and zeta of each label's least damped tracked branch (see the module docstring)."""
    K = len(res.rows)
    f = np.full((K, len(labels)), np.nan)
    z = np.full((K, len(labels)), np.nan)
    idx, tr = res.tracked(kind)
    if tr is None or tr.labels is None:
        return f, z
    for m, lab in enumerate(labels):
        cols = np.array([j for j, lb in enumerate(tr.labels) if lb == lab], dtype=int)
        if cols.size == 0:
            continue
        for k, i in enumerate(idx):
            j = cols[int(np.argmax(tr.zeta[k, cols]))]
            own = res.rows[i]["_floquet_" + kind]  # the point's own result: omega as its hint resolved it
            f[i, m] = abs(own.omega[tr.order[k, j]])
            z[i, m] = tr.zeta[k, j]
    return f, z


ALIAS_COST = 0.05  # per point and per rev moved off the point's own resolution, against 1 per rev of a jump


def continuous(per_rev: np.ndarray, rev_hz: np.ndarray, shifts: int = 3) -> np.ndarray:
    """One mode's frequencies per rev along the sweep made continuous in Hz: at each point |omega| + n, n integer
    in [-shifts, shifts] (the multiplier's own ambiguity), the path that minimizes the jumps between neighbours
    (in revs) plus ``ALIAS_COST`` per rev that a point is moved off its own resolution (dynamic programming). A
    hint halfway between two aliases resolves a strongly coupled mode 1/rev off over a stretch of points; the
    majority of the points and continuity settle it. nan points are skipped."""
    out = np.array(per_rev, dtype=float)
    ok = np.nonzero(np.isfinite(out))[0]
    if ok.size < 2:
        return out
    n = np.arange(-shifts, shifts + 1)
    cand = np.abs(out[ok][:, None] + n[None, :])  # (P, S) candidates per rev
    hz = cand * rev_hz[ok][:, None]
    own = ALIAS_COST * np.abs(n)
    cost = own.astype(float)
    back = np.zeros((ok.size, n.size), dtype=int)
    for p in range(1, ok.size):
        r = 0.5 * (rev_hz[ok[p]] + rev_hz[ok[p - 1]])
        step = cost[:, None] + np.abs(hz[p][None, :] - hz[p - 1][:, None]) / r  # (from, to)
        back[p] = np.argmin(step, axis=0)
        cost = step[back[p], np.arange(n.size)] + own
    j = int(np.argmin(cost))
    for p in range(ok.size - 1, -1, -1):
        out[ok[p]] = cand[p, j]
        j = back[p, j]
    return out


def campbell_of(res: SweepResult, scenario: str = "") -> Campbell:
    """The Campbell table of a sweep (``blade_sim.sweep.sweep``)."""
    labels = tuple(res.labels())
    kinds = [k for k in KINDS if any(r.get("_floquet_" + k) is not None for r in res.rows)] or ["linear"]
    rev_hz = np.array([r["speed_rpm"] for r in res.rows]) / 60.0
    per_rev, zeta = {}, {}
    for k in kinds:
        f, zeta[k] = _branches(res, labels, k)
        per_rev[k] = np.column_stack([continuous(f[:, m], rev_hz) for m in range(len(labels))]) if labels else f
    return Campbell(scenario=scenario, name=res.name, values=res.values(), speed_rpm=60.0 * rev_hz, labels=labels,
                    per_rev=MappingProxyType(per_rev), zeta=MappingProxyType(zeta),
                    system=res.rows[0]["system"] if res.rows else "blade", sweep=res)


def campbell(scenario_path, name: str, values, *, trimmed: bool = False, linearized: bool = True, executor=None,
             progress: bool = True, n_steps: int | None = None, workers: int | None = None) -> Campbell:
    """The Campbell table of the scenario file at ``scenario_path`` along ``name`` (a ``blade_sim.sweep`` name, in
    scenario units) at ``values`` (at least two); the keywords are ``sweep``'s."""
    from .errors import read_toml
    from .scenario import scenario_name

    vals = np.atleast_1d(np.asarray(values, dtype=float))
    if vals.size < 2:
        raise InputError("campbell", "values", f"a Campbell diagram needs at least 2 points, got {vals.size}")
    if name in ("n_modes", "model.n_modes"):
        raise InputError("--sweep", name, "changes the number of modes; a Campbell diagram follows a fixed set")
    res = sweep(scenario_path, name, vals, trimmed=trimmed, linearized=linearized, executor=executor,
                progress=progress, n_steps=n_steps, workers=workers)
    data, _ = read_toml(scenario_path)
    return campbell_of(res, scenario_name(data, str(scenario_path)))


_POINT = ("speed_rpm", "V0_over_tip_speed", "theta_GS_deg", "trim")  # the point's operating columns


def columns(c: Campbell) -> list[str]:
    """The header of ``write_csv``, units in parentheses."""
    cols = [c.name] + [k for k in _POINT if k != c.name]
    for k in c.kinds:
        for lab in c.labels:
            cols += [f"f_{k}[{lab}] (Hz)", f"f_{k}[{lab}] (per rev)", f"zeta_{k}[{lab}] (units of Omega)",
                     f"damping_ratio_{k}[{lab}] (-)"]
    return cols + ["min_distance_to_one", "notes"]


def write_csv(c: Campbell, path) -> None:
    """campbell.csv: one row per point, the columns of ``columns`` (docs/campbell.md)."""
    def num(v):
        return f"{v:.10g}" if math.isfinite(v) else "nan"

    tables = {k: (c.hz(k), c.per_rev[k], c.zeta[k], c.damping_ratio(k)) for k in c.kinds}
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns(c))
        for i, r in enumerate(c.sweep.rows):
            row = [num(r["value"])] + [num(r[k]) if k != "trim" else r[k] for k in _POINT if k != c.name]
            for k in c.kinds:
                hz, pr, ze, dr = tables[k]
                for m in range(len(c.labels)):
                    row += [num(hz[i, m]), num(pr[i, m]), num(ze[i, m]), num(dr[i, m])]
            row += [num(r.get("min_distance_to_one", math.nan)), "; ".join(r["notes"])]
            w.writerow(row)
