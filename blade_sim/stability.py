"""Floquet stability of the blade about its time-dependent equilibrium (the paper's Eqs. 25-34).

At an operating point: the monodromy Phi_L of the linear homogeneous system (Eq. 26), the periodic solution of the
linear system from Urabe's closed form (Eqs. 27 and 29, q0 = (I - Phi_L)^-1 q_p(2 pi)), and the monodromy Phi_N of
the system linearized about that periodic solution (Eqs. 30-34). The paper calls the exponents of Phi_L "linear"
and those of Phi_N "nonlinear". zeta = ln|Lambda| / (2 pi) is in units of Omega (time is psi).

The periodic solution is refused (NumericalError) when a multiplier of Phi_L is within ``min_distance`` of 1: Eq. 27
then has no unique solution; the test is on the multipliers, not on zeta. When the linear system is unstable the
periodic solution exists but "is of no practical significance" (the paper): a warning says so.
"""

from __future__ import annotations

import math
import warnings
import weakref
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .errors import InputError
from .floquet import FloquetResult, floquet
from .model import BladeModel, Inputs
from .periodic import MAGNUS_STEPS, floquet_pair, fundamental, linearized_along, periodic_solution

__all__ = ["StabilityResult", "stability", "mode_groups"]

DOF_NAMES = ("flap", "lag", "torsion")


def mode_groups(model: BladeModel):
    """State indices of each mode ("flap 1", ..., both displacement and rate) and its rotating natural frequency
    per rev (the hint that resolves the frequency ambiguity of the exponents). Read-only mappings, built once per
    model (``blade_sim.floquet`` then parses the groups once too)."""
    cached = _MODE_GROUPS.get(model)
    if cached is not None:
        return cached
    N = model.n_modes
    n3 = 3 * N
    groups, hints = {}, {}
    for d, dof in enumerate(DOF_NAMES):
        for i in range(N):
            k = d * N + i
            label = f"{dof} {i + 1}"
            groups[label] = ((k,), (n3 + k,))  # displacement and rate states: also gives omega's sign
            hints[label] = float(model.modes[dof].frequencies[i] / model.Omega)
    out = (MappingProxyType(groups), MappingProxyType(hints))
    _MODE_GROUPS[model] = out
    return out


_MODE_GROUPS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()  # model -> mode_groups(model)


@dataclass(frozen=True)
class StabilityResult:
    """Stability at one operating point. ``linear`` / ``linearized``: FloquetResult of Phi_L / Phi_N (exponents in
    units of Omega). q0: the periodic solution's state at psi = 0; periodic_residual: with method "rk4",
    |q(2 pi) - q0| of the orbit integrated once more; with "magnus", |(I - Phi) q0 - q_p| / |q_p| of Eq. 29's
    solve; step_error: max change of zeta when the steps were halved (when measured); n_steps: steps per
    revolution of ``method``; notes: warnings issued."""

    inputs: Inputs
    q0: np.ndarray
    periodic_residual: float
    linear: FloquetResult
    linearized: FloquetResult | None
    n_steps: int
    step_error: float | None
    notes: tuple[str, ...] = field(default_factory=tuple)
    method: str = "magnus"

    def zeta(self, label: str, kind: str = "linear") -> float:
        """The largest real part among the exponents labelled ``label`` (e.g. "lag 1")."""
        res = self.linear if kind == "linear" else self.linearized
        z = [zz for zz, lab in zip(res.zeta, res.labels) if lab == label]
        if not z:
            raise KeyError(label)
        return float(max(z))

    def least_stable(self, kind: str = "linear") -> str:
        res = self.linear if kind == "linear" else self.linearized
        return res.labels[int(np.argmax(res.zeta))]

    def summary(self) -> dict:
        """Plain numbers: zeta per label, linear and linearized, and the diagnostics."""
        labels = sorted(set(self.linear.labels), key=lambda s: (DOF_NAMES.index(s.split()[0]), s))
        out = {"theta_GS_deg": math.degrees(self.inputs.theta_GS), "V0": self.inputs.V0,
               "zeta_linear": {lab: self.zeta(lab, "linear") for lab in labels},
               "min_distance_to_one": float(self.linear.min_distance_to_one),
               "periodic_residual": self.periodic_residual, "n_steps": self.n_steps, "method": self.method,
               "liouville_error_linear": self.linear.liouville_error, "notes": list(self.notes)}
        if self.linearized is not None:
            out["zeta_linearized"] = {lab: self.zeta(lab, "linearized") for lab in labels}
            out["liouville_error_linearized"] = self.linearized.liouville_error
        if self.step_error is not None:
            out["step_error"] = self.step_error
        return out


def _floquet(model: BladeModel, F) -> FloquetResult:
    groups, hints = mode_groups(model)
    return floquet(F.Phi, 2 * math.pi, trace_integral=F.trace_integral, frequency_hint=hints, groups=groups)


def stability(model: BladeModel, inputs: Inputs, *, linearized: bool = True, n_steps: int | None = None,
              check_steps: bool = False, min_distance: float = 1e-6, method: str = "magnus") -> StabilityResult:
    """Linear and linearized Floquet stability at the operating point ``inputs`` (its nu already set).

    method: "magnus" (default: fourth-order Magnus steps, ``blade_sim.periodic.floquet_pair``; n_steps per
    revolution, default 48, resolve the Mod-0 exponents to about 1e-8) or "rk4" (the classical RK4 fundamental
    matrix, the independent reference; n_steps default 1440, which resolve the 29.6/rev torsion mode's zeta to about
    1e-5). check_steps: repeat with twice the steps and report the largest change of zeta as ``step_error``.
    """
    if method not in ("magnus", "rk4"):
        raise InputError("stability", "method", f"must be 'magnus' or 'rk4', got {method!r}")
    if n_steps is None:
        n_steps = MAGNUS_STEPS if method == "magnus" else 1440
    notes = []
    groups, hints = mode_groups(model)
    if method == "magnus":
        fp = floquet_pair(model, inputs, linearized=linearized, n_steps=n_steps, min_distance=min_distance)
        Phi_L, tr_L, q0, resid = fp.Phi_L, fp.trace_L, fp.q0, fp.residual
    else:
        ps = periodic_solution(model, inputs, n_steps=n_steps, min_distance=min_distance, trace=True)  # Eqs. 26-29
        Phi_L, tr_L, q0, resid = ps.Phi, ps.trace_integral, ps.q0, ps.residual
    lin = floquet(Phi_L, 2 * math.pi, trace_integral=tr_L, frequency_hint=hints, groups=groups)
    if np.max(lin.zeta) > 0:
        worst = lin.labels[int(np.argmax(lin.zeta))]
        msg = (f"the linear system is unstable (zeta = {np.max(lin.zeta):.4g} in {worst}):"
               " its periodic solution exists but has no practical meaning")
        notes.append(msg)
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    nl = None
    if linearized:
        if method == "magnus":
            Phi_N, tr_N = fp.Phi_N, fp.trace_N
        else:
            FN = fundamental(model, inputs, q0, linearized=True, n_steps=n_steps)
            Phi_N, tr_N = FN.Phi, FN.trace_integral
        nl = floquet(Phi_N, 2 * math.pi, trace_integral=tr_N, frequency_hint=hints, groups=groups)
    step_error = None
    if check_steps:
        fine = stability(model, inputs, linearized=linearized, n_steps=2 * n_steps, check_steps=False,
                         min_distance=min_distance, method=method)
        step_error = float(np.max(np.abs(np.sort(fine.linear.zeta) - np.sort(lin.zeta))))
        if nl is not None:
            step_error = max(step_error, float(np.max(np.abs(np.sort(fine.linearized.zeta) - np.sort(nl.zeta)))))
    return StabilityResult(inputs=inputs, q0=q0, periodic_residual=resid, linear=lin, linearized=nl,
                           n_steps=n_steps, step_error=step_error, notes=tuple(notes), method=method)


def stability_along(model: BladeModel, inputs: Inputs, psi: np.ndarray, states: np.ndarray, *,
                    n_steps: int = MAGNUS_STEPS) -> FloquetResult:
    """Floquet exponents of the model linearized along a recorded periodic trajectory (the paper's Eqs. 30-34
    with a measured or simulated orbit in place of Eq. 27's).

    psi: azimuths (rad) covering one revolution, increasing, psi[-1] - psi[0] = 2 pi (closed orbit; the last
    state is the first one again, within the recording's periodicity); states: (len(psi), 6N). The orbit is
    interpolated by a periodic cubic spline to the Gauss points of the Magnus steps (n_steps per revolution).
    """
    import scipy.interpolate

    psi = np.asarray(psi, dtype=float)
    Q = np.asarray(states, dtype=float)
    n = model.n_states
    if psi.ndim != 1 or Q.shape != (len(psi), n):
        raise InputError("stability_along", "states", f"must have shape ({len(psi)}, {n}), got {Q.shape}")
    if len(psi) < 8 or not np.all(np.diff(psi) > 0) or abs(psi[-1] - psi[0] - 2 * math.pi) > 1e-9:
        raise InputError("stability_along", "psi", "must increase over exactly one revolution (2 pi), >= 8 samples")
    if not np.all(np.isfinite(Q)):
        raise InputError("stability_along", "states", "must be finite")
    Qp = Q.copy()
    Qp[-1] = Q[0]  # close the orbit exactly for the periodic spline
    spl = scipy.interpolate.CubicSpline(psi, Qp, bc_type="periodic")
    Phi, tr = linearized_along(model, inputs, spl, psi0=float(psi[0]), n_steps=n_steps)
    groups, hints = mode_groups(model)
    return floquet(Phi, 2 * math.pi, trace_integral=tr, frequency_hint=hints, groups=groups)
