"""Each mode's decay in the time domain against its Floquet exponent: the check that an integrator adds or removes
no damping.

A small perturbation along the Floquet eigenvector v_j of the linearized monodromy Phi_N (Eqs. 30-34) is added to
the periodic solution's start q0 (Eq. 29) and both runs are stepped by the nonlinear simulator, one revolution at a
time. Their difference d_k after k revolutions, projected on the left eigenvector (row j of V^-1), is
c_k = Lambda_j^k c_0 as long as the perturbation stays linear, so the slope of ln|c_k| against 2 pi k is the
time-domain zeta of the mode, to compare with ln|Lambda_j| / (2 pi) (``blade_sim.stability``). The projection
separates the modes, so a coupled or heavily damped neighbour does not bias the fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import BladeModel, Inputs
from .simulate import Simulator
from .stability import StabilityResult

__all__ = ["ModeDecay", "mode_decay"]


@dataclass(frozen=True)
class ModeDecay:
    """One mode: ``zeta_floquet`` (linearized Floquet), ``zeta_time`` (fitted to the simulated decay, units of
    Omega), the revolutions fitted, the method and the step (rad)."""

    label: str
    zeta_floquet: float
    zeta_time: float
    revolutions: int
    method: str
    max_substep: float

    @property
    def error(self) -> float:
        """zeta_time - zeta_floquet: the damping the integrator adds (< 0) or removes (> 0)."""
        return self.zeta_time - self.zeta_floquet


def _revolutions(zeta: float, eps: float) -> int:
    """Enough revolutions to measure zeta (the amplitude changes by e^-1 or 20 revolutions), but the decay stays
    above roundoff (ln(eps / 1e-13) of amplitude at most)."""
    span = 2 * math.pi * max(abs(zeta), 1e-9)
    return int(max(2, min(20, 1.0 / span, math.log(eps / 1e-13) / span)))


def mode_decay(model: BladeModel, inputs: Inputs, result: StabilityResult, *, method: str = "etd",
               max_substep: float = math.radians(1.0), eps: float = 1e-5, labels=None) -> dict[str, ModeDecay]:
    """The time-domain zeta of each mode (or of ``labels``) of the linearized system of ``result`` (from
    ``stability(model, inputs)``), simulated by ``method`` at ``max_substep`` with the inputs held (induced velocity
    fixed at the inputs' nu). eps: the perturbation's largest state component."""
    F = result.linearized
    if F is None:
        raise ValueError("mode_decay needs the linearized exponents: stability(..., linearized=True)")
    V = F.eigenvectors
    W = np.linalg.inv(V)
    T = 2 * math.pi / model.Omega
    out = {}
    for lab in (sorted(set(F.labels)) if labels is None else labels):
        idx = [i for i, lb in enumerate(F.labels) if lb == lab]
        if not idx:
            raise KeyError(lab)
        i = max(idx, key=lambda j: (F.omega[j] >= 0, F.zeta[j]))
        v = V[:, i]
        d0 = np.real(v) if np.abs(np.real(v)).max() > 1e-3 * np.abs(v).max() else np.imag(v)
        d0 = eps * d0 / np.abs(d0).max()
        runs = [Simulator(model, inputs, q0=result.q0 + d, induced="fixed", max_substep=max_substep, method=method)
                for d in (np.zeros_like(d0), d0)]
        K = _revolutions(float(F.zeta[i]), eps)
        c = [W[i] @ d0]
        for _ in range(K):
            for s in runs:
                s.step(T)
            c.append(W[i] @ (runs[1].q - runs[0].q))
        slope = np.polyfit(np.arange(K + 1), np.log(np.abs(np.array(c))), 1)[0]
        out[lab] = ModeDecay(lab, float(F.zeta[i]), float(slope / (2 * math.pi)), K, method, float(max_substep))
    return out
