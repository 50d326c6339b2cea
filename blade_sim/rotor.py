"""The rotor on its tower as one periodic system: B identical blades (the one blade model) on the tower top's
fore-aft and side-side modes (``blade_sim.tower``), coupled as the co-simulation couples them (the sums of the
blades' ``hub_FZ`` and ``hub_FY`` drive the tower; the tower top's acceleration and velocity are every blade's hub
inputs), at constant rotor speed. The state, stated once, with ' = d/dpsi and blade b at psi + 2 pi b / B:

    z = [q_1 (6N), ..., q_B (6N), x_fa, x_ss (m), v_fa, v_ss (m/s)],   x' = v / Omega,   v' = a / Omega.

The algebraic loop is solved exactly: at fixed states the blades' rates and hub forces are affine in the hub
acceleration a, F = F0 + D a (D from the model's own right-hand side at a = 0 and at unit a), so that
(diag(m) - D) a = F0 - k x - c v. Nothing of the blade equations is repeated: the model's compiled right-hand side
and outputs are called per blade, and the coupled system's rates, Jacobian and Magnus monodromies are compiled
around them (``blade_sim.rotor_kernel``; plain Python when the model's ``jit`` is False). Eq. 29 on the coupled
fundamental matrix gives the periodic solution, Eqs. 30-34 the linearized system; Floquet exponents labelled by
participation (sym/antisym for two blades, per blade otherwise, and the tower modes). The Jacobian's chain rule, the
linear system's definition and the labels: docs/rotor.md.
"""

from __future__ import annotations

import math
import warnings
import weakref
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType

import numpy as np

from . import rotor_kernel as _rk
from .errors import InputError, NumericalError
from .floquet import FloquetResult, floquet
from .model import BladeModel, Inputs
from .model.jit import entry_point, plain
from .model.kernel import rhs as _rhs
from .model.outputs import outputs as _outputs
from .model.signals import Input, Output
from .stability import DOF_NAMES, mode_groups
from .tower import Tower

__all__ = ["RotorTower", "RotorStability", "rotor_stability", "TOWER_STATES"]

TOWER_STATES = ("x_fa", "x_ss", "v_fa", "v_ss")  # after the blades' states, in this order
_FA, _SS = 0, 1  # tower directions: fore-aft (ground Z, hub_FZ), side-side (ground Y, hub_FY)
_HUB = (int(Output.hub_FZ), int(Output.hub_FY))  # the blade outputs that drive the tower, in direction order
_ACC = (int(Input.hub_acc_fa), int(Input.hub_acc_ss))
_VEL = (int(Input.hub_vel_fa), int(Input.hub_vel_ss))
MAGNUS_STEPS = 48  # default Magnus steps per revolution of the coupled system


class _Kernels:
    """The compiled kernels of one blade model: the model's own (``loads``, one blade at a time) and the coupled
    system's (``blade_sim.rotor_kernel``), as entry points for their argument types made on first use (no typing of
    the kernel data per call), or their plain-Python versions when the model's ``jit`` is False. One per model
    (``_kernels_of``)."""

    def __init__(self, model: BladeModel):
        self.kd = model.data
        self.jit = model.jit
        self.nb = model.n_states

    def __getstate__(self):  # the entry points are made again on first use after unpickling
        return {"kd": self.kd, "jit": self.jit, "nb": self.nb}

    def _entry(self, f, args):
        return entry_point(f, args) if self.jit else plain(f)

    def _example(self):
        """Arguments of the coupled kernels' types: (psi, z, nl, B, u0, tower, kd)."""
        return 0.0, np.zeros(self.nb + 4), 0.0, 1, Inputs().vector(0.0), np.zeros((3, 2)), self.kd

    @cached_property
    def rhs(self):
        return self._entry(_rhs, (0.0, np.zeros(self.nb), Inputs().vector(0.0), 0.0, self.kd))

    @cached_property
    def outputs(self):
        q = np.zeros(self.nb)
        return self._entry(_outputs, (0.0, q, q, Inputs().vector(0.0), 0.0, self.kd))

    def loads(self, psi, q, u, nl):
        """q' and the hub forces (F_fa, F_ss) = (hub_FZ, hub_FY), N, of the blade state q at azimuth psi."""
        qd = self.rhs(psi, q, u, nl, self.kd)
        out = self.outputs(psi, q, qd, u, nl, self.kd)
        return qd, out[list(_HUB)]

    @cached_property
    def coupled_affine(self):
        return self._entry(_rk.coupled_affine, self._example() + (np.empty((1, 1)), np.empty((1, 1, 2)),
                                                                   np.empty((2, 2))))

    @cached_property
    def coupled_rhs(self):
        return self._entry(_rk.coupled_rhs, self._example() + (np.empty(1),))

    @cached_property
    def coupled_jacobian(self):
        return self._entry(_rk.coupled_jacobian, self._example() + (np.empty(1), np.empty((1, 1))))

    @cached_property
    def magnus_linear(self):
        _, _, _, B, u0, tw, kd = self._example()
        return self._entry(_rk.magnus_linear, (np.zeros(2), B, u0, tw, kd, True))

    @cached_property
    def magnus_linearized(self):
        _, _, _, B, u0, tw, kd = self._example()
        return self._entry(_rk.magnus_linearized, (np.zeros(2), B, u0, tw, kd, np.zeros(2),
                                                   np.zeros((1, 3, 2, 2))))


_KERNELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _kernels_of(model: BladeModel) -> _Kernels:
    """The kernels of ``model`` (made once per model: RotorTowers of one model share them)."""
    k = _KERNELS.get(model)
    if k is None:
        k = _KERNELS[model] = _Kernels(model)
    return k


@dataclass(frozen=True, eq=False)
class RotorTower:
    """B identical blades of ``model`` at the operating point ``inputs`` (its nu set; its hub inputs are replaced
    by the tower's motion) on ``tower``; see the module docstring for the state and the coupling."""

    model: BladeModel
    inputs: Inputs
    tower: Tower
    n_blades: int = 2
    _k: _Kernels = field(init=False, repr=False)
    _u0: np.ndarray = field(init=False, repr=False)  # the kernels' input vector of the operating point
    _tw: np.ndarray = field(init=False, repr=False)  # the kernels' tower: rows mass, stiffness, damping

    def __post_init__(self):
        B = self.n_blades
        if isinstance(B, bool) or not isinstance(B, (int, np.integer)) or not 1 <= B <= 100:
            raise InputError("rotor", "blades", f"must be an integer in [1, 100], got {B!r}")
        object.__setattr__(self, "_k", _kernels_of(self.model))
        object.__setattr__(self, "_u0", self.inputs.vector(0.0))
        t = self.tower
        object.__setattr__(self, "_tw", np.array([t.mass, t.stiffness, t.damping], dtype=float))

    # --- layout
    @property
    def nb(self) -> int:
        """States of one blade (6N)."""
        return self.model.n_states

    @property
    def n_states(self) -> int:
        return self.n_blades * self.nb + 4

    @property
    def Omega(self) -> float:
        return self.model.Omega

    def blade(self, b: int) -> slice:
        """The states of blade b (0-based) in z."""
        return slice(b * self.nb, (b + 1) * self.nb)

    @property
    def i_x(self) -> int:
        """Index of x_fa (x_ss, v_fa, v_ss follow)."""
        return self.n_blades * self.nb

    def azimuth(self, psi: float, b: int) -> float:
        return psi + 2.0 * math.pi * b / self.n_blades

    def state_names(self) -> tuple[str, ...]:
        from .model.signals import state_names

        names = state_names(self.model.n_modes)
        return tuple(f"b{b + 1}.{s}" for b in range(self.n_blades) for s in names) + TOWER_STATES

    @property
    def rotor_mass(self) -> float:
        """The blades' mass that moves with the tower top, kg: B int m dx on the model's span quadrature (the mass
        the hub forces' inertial reaction integrates)."""
        kd = self.model.data
        return float(self.n_blades * np.dot(kd.wa, kd.ma))

    def tower_frequencies(self) -> np.ndarray:
        """The tower's natural frequencies (fore-aft, side-side) with the rigid rotor's mass added, rad/s:
        w sqrt(m / (m + B M_b)) (the hint that resolves their Floquet frequency)."""
        return np.sqrt(self.tower.stiffness / (self.tower.mass + self.rotor_mass))

    # --- the coupled right-hand side
    def _u(self, psi, v, a):
        u = self.inputs.vector(psi / self.Omega)
        for d in (_FA, _SS):
            u[_VEL[d]] = v[d]
            u[_ACC[d]] = a[d]
        return u

    def _state(self, z):
        z = np.ascontiguousarray(z, dtype=float)
        if z.shape != (self.n_states,):
            raise ValueError(f"rotor: the state has {self.n_states} entries, got shape {z.shape}")
        return z

    def _args(self, psi, z, linear):
        return float(psi), self._state(z), 0.0 if linear else 1.0, int(self.n_blades), self._u0, self._tw, self._k.kd

    def _affine(self, psi, z, nl):
        """Per blade the rates and hub forces at a = 0 and their (exact) derivatives in a, and the solved a:
        (a, D, [(q_b' at a = 0, d q_b'/da) per blade])."""
        B, nb = self.n_blades, self.nb
        QD0, DR, D = np.empty((B, nb)), np.empty((B, nb, 2)), np.empty((2, 2))
        a = self._k.coupled_affine(*self._args(psi, z, nl == 0.0), QD0, DR, D)
        return a, D, [(QD0[b], DR[b]) for b in range(B)]

    def rhs(self, psi: float, z: np.ndarray, linear: bool = False) -> np.ndarray:
        """z' (d/dpsi) of the coupled system (the blades' nonlinear model, or their linear one when ``linear``)."""
        out = np.empty(self.n_states)
        self._k.coupled_rhs(*self._args(psi, z, linear), out)
        return out

    def hub_acceleration(self, psi: float, z: np.ndarray, linear: bool = False) -> np.ndarray:
        """The tower-top acceleration (fore-aft, side-side), m/s^2, that solves the algebraic loop at z."""
        return self._affine(psi, z, 0.0 if linear else 1.0)[0]

    def jacobian(self, psi: float, z: np.ndarray, linear: bool = False):
        """z' and its Jacobian dz'/dz (n, n) at z (``blade_sim.rotor_kernel.coupled_jacobian``)."""
        n = self.n_states
        out, J = np.empty(n), np.empty((n, n))
        self._k.coupled_jacobian(*self._args(psi, z, linear), out, J)
        return out, J

    # --- labels
    def groups(self):
        """Mode groups (label -> (displacement indices, rate indices)) in the coordinates of ``floquet``'s
        labelling (``label_transform``), and their frequency hints (per rev); read-only, made once per system (so
        that ``floquet`` parses them once)."""
        cached = self.__dict__.get("_groups")
        if cached is not None:
            return cached
        bgroups, bhints = mode_groups(self.model)
        groups, hints = {}, {}
        names = ("sym", "antisym") if self.n_blades == 2 else tuple(f"blade {b + 1}" for b in range(self.n_blades))
        for b, pre in enumerate(names):
            o = b * self.nb
            for lab, (dd, rr) in bgroups.items():
                groups[f"{pre} {lab}"] = (tuple(o + i for i in dd), tuple(o + i for i in rr))
                hints[f"{pre} {lab}"] = bhints[lab]
        w = self.tower_frequencies() / self.Omega
        for d, name in ((_FA, "tower fa"), (_SS, "tower ss")):
            groups[name] = ((self.i_x + d,), (self.i_x + 2 + d,))
            hints[name] = float(w[d])
        cached = (MappingProxyType(groups), MappingProxyType(hints))
        object.__setattr__(self, "_groups", cached)
        return cached

    def __getstate__(self):  # the read-only label groups are made again after unpickling
        state = dict(self.__dict__)
        state.pop("_groups", None)
        return state

    def label_transform(self) -> np.ndarray:
        """The orthogonal T of the labelling coordinates y = T z: for two blades (q_1 + q_2)/sqrt 2 and
        (q_1 - q_2)/sqrt 2 (the symmetric and antisymmetric motions) in the blades' places; the identity else."""
        n = self.n_states
        T = np.eye(n)
        if self.n_blades == 2:
            nb = self.nb
            r = 1.0 / math.sqrt(2.0)
            I = np.eye(nb)
            T[:2 * nb, :2 * nb] = np.block([[r * I, r * I], [r * I, -r * I]])
        return T

    def floquet(self, Phi, trace_integral) -> FloquetResult:
        """Floquet exponents of a monodromy of this system, labelled by participation (``groups``)."""
        groups, hints = self.groups()
        T = self.label_transform()
        return floquet(T @ Phi @ T.T, 2 * math.pi, trace_integral=trace_integral, frequency_hint=hints,
                       groups=groups)

    # --- the mesh
    def mesh(self, psi0: float, n_steps: int) -> np.ndarray:
        """Step boundaries over [psi0, psi0 + 2 pi]: with a tower shadow, breakpoints at the edges of every blade's
        shadow sector and steps three times finer inside them (as ``blade_sim.integrators.mesh`` for one blade)."""
        two_pi = 2.0 * math.pi
        kd = self.model.data
        if kd.shadow_amplitude == 0.0:
            return psi0 + two_pi * np.arange(n_steps + 1) / n_steps
        w = float(kd.shadow_half_width)
        centres = [-2.0 * math.pi * b / self.n_blades for b in range(self.n_blades)]

        def inside(p):
            return any(abs(math.atan2(math.sin(p - c), math.cos(p - c))) < w for c in centres)

        pts = {psi0, psi0 + two_pi}
        for c in centres:
            for e in (c - w, c + w):
                x = e + two_pi * math.ceil((psi0 - e) / two_pi)
                if psi0 + 1e-12 < x < psi0 + two_pi - 1e-12:
                    pts.add(x)
        pts = sorted(pts)
        seg = [(a, b, inside(0.5 * (a + b))) for a, b in zip(pts[:-1], pts[1:])]
        L_in = sum(b - a for a, b, i in seg if i)
        L_out = two_pi - L_in
        h_out = (3.0 * L_in + L_out) / n_steps
        out = [pts[0]]
        for a, b, i in seg:
            hmax = h_out / 3.0 if i else h_out
            m = max(1, math.ceil((b - a) / hmax - 1e-9))
            out += list(a + (b - a) * np.arange(1, m + 1) / m)
        return np.array(out)


# ------------------------------------------------------------------------------------------ monodromy matrices

def _linear_aug(sys: RotorTower, psi):
    """The augmented matrix [[A0, G0], [0, 0]] of the linear system at psi."""
    n = sys.n_states
    G0, A0 = sys.jacobian(psi, np.zeros(n), linear=True)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A0
    M[:n, n] = G0
    return M


def _magnus_pair(sys: RotorTower, psi0, n_steps, linearized):
    """The Magnus monodromies (``blade_sim.rotor_kernel``), Eq. 29's periodic solution between them."""
    n = sys.n_states
    steps = sys.mesh(psi0, n_steps)
    k, B, u0, tw = sys._k, int(sys.n_blades), sys._u0, sys._tw
    M, sub, trL = k.magnus_linear(steps, B, u0, tw, k.kd, bool(linearized))
    Phi, qp = M[:n, :n].copy(), M[:n, n].copy()
    z0 = _eq29(Phi, qp)
    PhiN, trN = None, math.nan
    if linearized:
        PhiN, trN = k.magnus_linearized(steps, B, u0, tw, k.kd, np.append(z0, 1.0), sub)
    return Phi, qp, z0, trL, PhiN, trN, len(steps) - 1


def _rk4_linear(A0, Am, A1, X, h):
    """One classical RK4 step of X' = A(psi) X with A at the step's start, middle and end; and the step's
    integral of trace A by Simpson's rule (Liouville's check)."""
    k1 = A0 @ X
    k2 = Am @ (X + 0.5 * h * k1)
    k3 = Am @ (X + 0.5 * h * k2)
    k4 = A1 @ (X + h * k3)
    return X + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4), h / 6.0 * (np.trace(A0) + 4 * np.trace(Am) + np.trace(A1))


def _rk4_pair(sys: RotorTower, psi0, n_steps, linearized):
    """Classical RK4 of the augmented linear system and of the linearized one about its periodic orbit (the orbit
    integrated alongside by the same RK4 on the linear system); the traces by Simpson's rule on the stages."""
    n = sys.n_states
    h = 2.0 * math.pi / n_steps
    M = np.eye(n + 1)
    trL = 0.0
    cache = {}

    def aug(p):
        if p not in cache:
            cache[p] = _linear_aug(sys, p)
        return cache[p]

    for k in range(n_steps):
        p = psi0 + k * h
        A0, Am, A1 = aug(p), aug(p + 0.5 * h), aug(p + h)
        M, dtr = _rk4_linear(A0, Am, A1, M, h)
        trL += dtr
    Phi, qp = M[:n, :n].copy(), M[:n, n].copy()
    z0 = _eq29(Phi, qp)
    PhiN, trN = None, math.nan
    if linearized:
        y = np.append(z0, 1.0)
        P = np.eye(n)
        trN = 0.0
        for k in range(n_steps):
            p = psi0 + k * h
            A0, Am, A1 = aug(p), aug(p + 0.5 * h), aug(p + h)
            y1 = y + 0.5 * h * (A0 @ y)
            y2 = y + 0.5 * h * (Am @ y1)
            y3 = y + h * (Am @ y2)
            yn = y + h / 6.0 * (A0 @ y + 2 * Am @ y1 + 2 * Am @ y2 + A1 @ y3)
            f0, f1 = A0 @ y, A1 @ yn
            ym = 0.5 * (y + yn) + h / 8.0 * (f0 - f1)  # the orbit at the midpoint: cubic Hermite, O(h^4)
            J0 = sys.jacobian(p, y[:n])[1]
            Jm = sys.jacobian(p + 0.5 * h, ym[:n])[1]
            J1 = sys.jacobian(p + h, yn[:n])[1]
            P, dtr = _rk4_linear(J0, Jm, J1, P, h)
            trN += dtr
            y = yn
        PhiN = P
    return Phi, qp, z0, trL, PhiN, trN, n_steps


def _eq29(Phi, qp, min_distance: float = 1e-6):
    lam = np.linalg.eigvals(Phi)
    dmin = float(np.min(np.abs(1.0 - lam)))
    if dmin < min_distance:
        raise NumericalError(f"rotor: multipliers: a Floquet multiplier of the linear rotor-tower system is within "
                             f"{dmin:.2e} of 1 (per-rev crossing): Eq. 27 has no unique periodic solution")
    return np.linalg.solve(np.eye(Phi.shape[0]) - Phi, qp)


# ----------------------------------------------------------------------------------------------------- results

@dataclass(frozen=True)
class RotorStability:
    """Floquet stability of the rotor on its tower at one operating point: ``linear`` / ``linearized`` FloquetResult
    of Phi_L / Phi_N (exponents in units of Omega; labels by participation, ``RotorTower.groups``; eigenvectors in
    the labelling coordinates ``RotorTower.label_transform``), z0 the periodic solution at psi0 (Eq. 29),
    periodic_residual |(I - Phi_L) z0 - z_p| / |z_p|, step_error the largest change of zeta with twice the steps
    (when measured)."""

    system: RotorTower
    z0: np.ndarray
    periodic_residual: float
    linear: FloquetResult
    linearized: FloquetResult | None
    n_steps: int
    step_error: float | None
    psi0: float = 0.0
    method: str = "magnus"
    notes: tuple[str, ...] = ()

    @property
    def inputs(self) -> Inputs:
        return self.system.inputs

    def _res(self, kind):
        return self.linear if kind == "linear" else self.linearized

    def zeta(self, label: str, kind: str = "linear") -> float:
        """The largest real part among the exponents labelled ``label`` (e.g. "sym lag 1", "tower fa")."""
        res = self._res(kind)
        z = [zz for zz, lab in zip(res.zeta, res.labels) if lab == label]
        if not z:
            raise KeyError(label)
        return float(max(z))

    def frequency(self, label: str, kind: str = "linear") -> float:
        """|omega| (per rev) of the least damped exponent labelled ``label``."""
        res = self._res(kind)
        idx = [j for j, lab in enumerate(res.labels) if lab == label]
        if not idx:
            raise KeyError(label)
        j = max(idx, key=lambda j: res.zeta[j])
        return float(abs(res.omega[j]))

    def least_stable(self, kind: str = "linear") -> str:
        res = self._res(kind)
        return res.labels[int(np.argmax(res.zeta))]

    def labels(self) -> list[str]:
        """The labels present, in the groups' order."""
        present = set(self.linear.labels)
        return [g for g in self.system.groups()[0] if g in present]

    def summary(self) -> dict:
        """Plain numbers, the keys of the isolated blade's (``StabilityResult.summary``) and the frequencies (per
        rev and Hz), the labels, the blade count and the tower."""
        labels = self.labels()
        Om = self.system.Omega
        out = {"theta_GS_deg": math.degrees(self.inputs.theta_GS), "V0": self.inputs.V0,
               "n_blades": self.system.n_blades, "tower": self.system.tower.to_dict(), "labels": labels,
               "zeta_linear": {lab: self.zeta(lab) for lab in labels},
               "frequency_linear_per_rev": {lab: self.frequency(lab) for lab in labels},
               "frequency_linear_hz": {lab: self.frequency(lab) * Om / (2 * math.pi) for lab in labels},
               "min_distance_to_one": float(self.linear.min_distance_to_one),
               "periodic_residual": self.periodic_residual, "n_steps": self.n_steps, "method": self.method,
               "liouville_error_linear": self.linear.liouville_error, "notes": list(self.notes)}
        if self.linearized is not None:
            nl_labels = [lab for lab in labels if lab in set(self.linearized.labels)]
            out["zeta_linearized"] = {lab: self.zeta(lab, "linearized") for lab in nl_labels}
            out["frequency_linearized_per_rev"] = {lab: self.frequency(lab, "linearized") for lab in nl_labels}
            out["frequency_linearized_hz"] = {lab: self.frequency(lab, "linearized") * Om / (2 * math.pi)
                                              for lab in nl_labels}
            out["liouville_error_linearized"] = self.linearized.liouville_error
        if self.step_error is not None:
            out["step_error"] = self.step_error
        return out


def rotor_stability(system: RotorTower, *, linearized: bool = True, n_steps: int | None = None,
                    check_steps: bool = False, method: str = "magnus", psi0: float = 0.0) -> RotorStability:
    """Linear and linearized Floquet stability of the rotor on its tower (see the module docstring).

    method: "magnus" (n_steps default ``MAGNUS_STEPS`` a revolution, three times finer in the shadow sectors) or
    "rk4" (n_steps default 1440). psi0: the start azimuth of blade 1 (the exponents do not depend on it).
    check_steps: repeat with twice the steps and report the largest change of zeta as ``step_error``.
    """
    if method not in ("magnus", "rk4"):
        raise InputError("rotor_stability", "method", f"must be 'magnus' or 'rk4', got {method!r}")
    if n_steps is None:
        n_steps = MAGNUS_STEPS if method == "magnus" else 1440
    pair = _magnus_pair if method == "magnus" else _rk4_pair
    Phi, qp, z0, trL, PhiN, trN, steps = pair(system, float(psi0), int(n_steps), linearized)
    resid = float(np.max(np.abs((np.eye(len(z0)) - Phi) @ z0 - qp)) / max(np.max(np.abs(qp)), 1e-300))
    lin = system.floquet(Phi, trL)
    notes = []
    if np.max(lin.zeta) > 0:
        msg = (f"the linear rotor-tower system is unstable (zeta = {np.max(lin.zeta):.4g} in "
               f"{lin.labels[int(np.argmax(lin.zeta))]}): its periodic solution exists but has no practical meaning")
        notes.append(msg)
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    nl = system.floquet(PhiN, trN) if linearized else None
    step_error = None
    if check_steps:
        fine = rotor_stability(system, linearized=linearized, n_steps=2 * n_steps, method=method, psi0=psi0)
        step_error = float(np.max(np.abs(np.sort(fine.linear.zeta) - np.sort(lin.zeta))))
        if nl is not None:
            step_error = max(step_error, float(np.max(np.abs(np.sort(fine.linearized.zeta) - np.sort(nl.zeta)))))
    return RotorStability(system=system, z0=z0, periodic_residual=resid, linear=lin, linearized=nl,
                          n_steps=steps, step_error=step_error, psi0=float(psi0), method=method, notes=tuple(notes))


def dof_of(label: str) -> str:
    """The blade DOF of a blade label ("sym lag 1" -> "lag"), or "tower"."""
    for d in DOF_NAMES:
        if f" {d} " in f" {label} ":
            return d
    return "tower"


# ------------------------------------------------------------------------------------------------- scenarios

def rotor_of_scenario(scenario, model: BladeModel | None = None) -> RotorTower:
    """The rotor on its tower of a scenario with a ``[tower]`` table: its blades (``[rotor] blades``) at its
    operating point (``blade_sim.operating.operating_point``: the induced velocity of momentum theory for all the
    blades). Without ``model``, the blade model of the scenario's blade, options and turbine, shared with the
    recent scenarios that differ from it only in operating values or the tower (``_scenario_model``)."""
    from .operating import operating_point

    if scenario.tower is None:
        raise InputError(scenario.source, "tower", "missing: the rotor-tower model needs a [tower] table")
    if model is None:
        model = _scenario_model(scenario)
    inputs, _ = operating_point(scenario, model)
    return RotorTower(model=model, inputs=inputs, tower=scenario.tower, n_blades=scenario.n_blades)


_MODELS: dict = {}  # the blade models of recent scenarios, by ``blade_sim.scenario.model_key``


def _scenario_model(scenario) -> BladeModel:
    """The blade model of a scenario (its modes and modal matrices built once for the scenarios of a Campbell
    diagram or a sweep of the tower or the operating point: a model holds no state)."""
    from .model import build_model
    from .scenario import model_key

    key = (model_key(scenario), scenario.blade.name, scenario.blade.source)
    model = _MODELS.get(key)
    if model is None:
        if len(_MODELS) >= 8:
            _MODELS.clear()
        model = _MODELS[key] = build_model(scenario.blade, scenario.options, scenario.turbine)
    return model


def report_lines(name: str, st: RotorStability) -> list[str]:
    """The text report of ``blade-sim stability`` for the rotor on its tower."""
    s = st.system
    inp = st.inputs
    out = st.summary()
    lines = [f"{name}: {s.n_blades} blades on the tower (fore-aft {s.tower.f_fa:g} Hz, {s.tower.m_fa:g} kg, zeta "
             f"{s.tower.zeta_fa:g}; side-side {s.tower.f_ss:g} Hz, {s.tower.m_ss:g} kg, zeta {s.tower.zeta_ss:g}), "
             f"V0 = {inp.V0:.3f} m/s, theta_GS = {math.degrees(inp.theta_GS):.4f} deg",
             f"{'mode':18s} {'zeta linear':>12s} {'zeta linearized':>16s} {'freq /rev':>10s} {'Hz':>8s}   (zeta "
             f"in units of Omega; {st.n_steps} Magnus steps/rev"
             + (f", change with twice the steps {st.step_error:.1e}" if st.step_error is not None else "")
             + f"; min |1 - Lambda| {st.linear.min_distance_to_one:.3g})"]
    for lab in out["labels"]:
        zn = out.get("zeta_linearized", {}).get(lab, float("nan"))
        lines.append(f"{lab:18s} {out['zeta_linear'][lab]:12.6f} {zn:16.6f} "
                     f"{out['frequency_linear_per_rev'][lab]:10.4f} {out['frequency_linear_hz'][lab]:8.4f}")
    lines.append(f"least stable: {st.least_stable('linear')} (linear)"
                 + (f", {st.least_stable('linearized')} (linearized)" if st.linearized is not None else ""))
    lines += [f"note: {n}" for n in st.notes]
    return lines
