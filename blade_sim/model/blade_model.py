"""The blade model: options, inputs, and ``BladeModel``, the equations of one blade with their kernel data.

``build_model`` solves the rotating modes and assembles the kernel data (``blade_sim.model.assembly``); a
``BladeModel`` holds no state and evaluates the one right-hand side q' = Z + L q + N (``blade_sim.model.kernel``),
its parts and the outputs (``blade_sim.model.outputs``) for ``Inputs`` in SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, make_dataclass
from operator import attrgetter

import numpy as np

from ..blade import Blade
from ..constants import PAPER, TurbineConstants
from ..errors import InputError
from ..modes import RotatingModes, solve_modes
from .assembly import KernelData, assemble
from .inflow import Gust
from .jit import entry_point, plain
from .kernel import rhs as _rhs
from .outputs import outputs as _outputs
from .signals import INPUT_NAMES, INPUTS, OUTPUT_NAMES

__all__ = ["ModelOptions", "Inputs", "BladeModel", "build_model", "input_values"]


@dataclass(frozen=True)
class ModelOptions:
    """Model choices. Angles in rad, lengths in m.

    n_modes: modes per DOF. precone: beta_p (None: the blade's). x_A: aerodynamic-centre offset ahead of the
    elastic axis, m, replacing the blade file's when given (the paper's x_A/l times l). hub_height: H, m (None:
    l / (l/H) of the turbine constants). shear_form: "taylor" (the paper's) or "exact". shadow_amplitude A and
    shadow_half_width psi_w of the tower shadow. gusts: harmonic gusts. damping: viscous structural damping ratio
    per DOF (flap, lag, torsion). gravity, aero: switch those loads. n_aero: spanwise aerodynamic quadrature points.
    pitch_rate_terms: the quasi-steady pitch-rate and apparent-mass aerodynamics beyond the paper
    (``blade_sim.model.aero.pitch_rate_loads``; A3, A4 of ``blade_sim.model.kernel``); False: the paper's model.
    """

    n_modes: int = 1
    precone: float | None = None
    x_A: float | None = None
    hub_height: float | None = None
    shear_form: str = "taylor"
    shadow_amplitude: float = 0.0
    shadow_half_width: float = math.radians(15.0)
    gusts: tuple[Gust, ...] = ()
    damping: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity: bool = True
    aero: bool = True
    n_aero: int = 20
    pitch_rate_terms: bool = False


input_values = attrgetter(*INPUT_NAMES)  # the values of an Inputs in the kernel's order, as a tuple


def _vector(self, t_s: float = 0.0) -> np.ndarray:
    """The kernel's input vector: the inputs in order, then the time t (s) for the gusts."""
    return np.array(input_values(self) + (t_s,), dtype=float)


Inputs = make_dataclass("Inputs", [(s.name, float, field(default=s.default)) for s in INPUTS], frozen=True,
                        namespace={"vector": _vector})
Inputs.__module__ = __name__
Inputs.__doc__ = ("Inputs that may change during a run, SI with angles in rad: the signals of "
                  "``blade_sim.model.signals.INPUTS`` (" + ", ".join(INPUT_NAMES) + ").")


@dataclass(frozen=True, eq=False)
class BladeModel:
    """The equations of motion of one blade, built by ``build_model``. Plain arrays in ``data``; no state.

    rhs(psi, q, inputs, t) is q' = Z + L q + N (inputs: ``Inputs``; t in s for gusts, default psi / Omega).
    ``jit`` False evaluates the plain-Python kernels (``blade_sim.model.jit.plain``).
    """

    blade: Blade
    modes: RotatingModes
    turbine: TurbineConstants
    options: ModelOptions
    data: KernelData
    precone: float
    hub_height: float
    jit: bool = True

    @property
    def n_modes(self) -> int:
        return self.options.n_modes

    @property
    def n_states(self) -> int:
        return 6 * self.options.n_modes

    @property
    def Omega(self) -> float:
        return self.turbine.Omega

    def kernel(self, f):
        """The kernel f as this model evaluates it: compiled, or plain Python when ``jit`` is False."""
        return f if self.jit else plain(f)

    def input_vector(self, inputs, psi: float, t: float | None = None) -> np.ndarray:
        """The kernel's input vector of ``inputs`` at azimuth psi (t in s, default psi / Omega)."""
        return inputs.vector(psi / self.Omega if t is None else t)

    def _call(self, psi, q, u, nl):
        q = np.ascontiguousarray(q, dtype=float)
        f = self.__dict__.get("_rhs")
        if f is None:  # compiled: the entry point of these argument types (no typing of the kernel data per call)
            f = entry_point(_rhs, (float(psi), q, u, float(nl), self.data)) if self.jit else plain(_rhs)
            object.__setattr__(self, "_rhs", f)
        return f(float(psi), q, u, float(nl), self.data)

    def rhs(self, psi: float, q: np.ndarray, inputs, t: float | None = None, linear: bool = False):
        """q' (d/dpsi) of the nonlinear system, or of the linear one (N = 0) when ``linear``."""
        return self._call(psi, q, self.input_vector(inputs, psi, t), 0.0 if linear else 1.0)

    def Z(self, psi, inputs, t=None):
        """Forcing Z(psi): q' at q = 0."""
        return self._call(psi, np.zeros(self.n_states), self.input_vector(inputs, psi, t), 0.0)

    def L(self, psi, inputs, t=None):
        """L(psi) (6N x 6N): the linear part, exact by central differences of the affine linear system."""
        return self.jacobian(psi, np.zeros(self.n_states), inputs, t, linear=True)

    def N(self, psi, q, inputs, t=None):
        """N(q, psi): the nonlinear (quadratic) part, q' - Z - L q."""
        u = self.input_vector(inputs, psi, t)
        q = np.asarray(q, dtype=float)
        return self._call(psi, q, u, 1.0) - self._call(psi, q, u, 0.0)

    def jacobian(self, psi, q, inputs, t=None, linear: bool = False):
        """d(q')/dq at q: L(psi) + dN/dq(q, psi), exact by central differences (q' is quadratic in q)."""
        u = self.input_vector(inputs, psi, t)
        n = self.n_states
        q = np.asarray(q, dtype=float)
        nl = 0.0 if linear else 1.0
        out = np.empty((n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = 1.0
            out[:, j] = 0.5 * (self._call(psi, q + e, u, nl) - self._call(psi, q - e, u, nl))
        return out

    def dN_dq(self, psi, q, inputs, t=None):
        """Jacobian of N(q, psi)."""
        return self.jacobian(psi, q, inputs, t) - self.L(psi, inputs, t)

    def outputs(self, psi: float, q: np.ndarray, inputs, t: float | None = None, linear: bool = False) -> dict:
        """The outputs of one state as {name: value}, SI (``blade_sim.model.signals.OUTPUTS``)."""
        u = self.input_vector(inputs, psi, t)
        nl = 0.0 if linear else 1.0
        q = np.ascontiguousarray(q, dtype=float)
        qd = self._call(psi, q, u, nl)
        vals = self.kernel(_outputs)(float(psi), q, qd, u, nl, self.data)
        return dict(zip(OUTPUT_NAMES, map(float, vals)))

    def operating_point(self, V0: float, theta_GS: float, inclination: float = 0.0, momentum: bool = True):
        """The rigid rotor at the operating point (``blade_sim.rigid``): induced velocity, power, angle-of-attack
        range. The induced velocity nu of uniform momentum theory solves B int p_z cos(bp) dx = C_T(nu / V)
        (1/2) rho A V^2 with V = V0 cos(gamma), the axial wind; nu = 0 when ``momentum`` is False."""
        Vax = max(V0 * math.cos(inclination), 0.0)
        return self.rigid_rotor.point(Vax, theta_GS, induced=momentum)

    @property
    def rigid_rotor(self):
        """The rigid rotor of this blade (``blade_sim.rigid.RigidRotor``), built once."""
        rr = self.__dict__.get("_rigid")
        if rr is None:
            from ..rigid import RigidRotor

            rr = RigidRotor(self.blade, self.turbine, self.precone)
            object.__setattr__(self, "_rigid", rr)
        return rr

    def induced(self, V0: float, theta_GS: float, inclination: float = 0.0, momentum: bool = True) -> float:
        """Induced velocity nu (m/s) of uniform momentum theory for the rigid rotor (see ``operating_point``)."""
        if not momentum or V0 <= 0:
            return 0.0
        return self.operating_point(V0, theta_GS, inclination).nu

    def shapes_at(self, xbar: np.ndarray):
        """Mode shapes (flap, lag, torsion), each (N, len(xbar)), for reconstructing deflections."""
        return tuple(self.modes.evaluate(d, xbar) for d in ("flap", "lag", "torsion"))


def build_model(blade: Blade, options: ModelOptions = ModelOptions(), turbine: TurbineConstants = PAPER,
                modes: RotatingModes | None = None, jit: bool = True) -> BladeModel:
    """Solve the rotating modes (unless given) and assemble the kernel data of one blade."""
    N = int(options.n_modes)
    if N < 1:
        raise InputError("model", "n_modes", f"must be >= 1, got {N}")
    beta = blade.precone if options.precone is None else float(options.precone)
    if options.x_A is not None:
        blade = blade.with_(x_A=np.full_like(blade.r, float(options.x_A)))
    blade = blade.with_(precone=beta)
    if modes is None:
        modes = solve_modes(blade, turbine.Omega, N, precone=beta, tol=1e-7)
    if modes.flap.n_modes < N:
        raise InputError("model", "n_modes", f"the modes hold {modes.flap.n_modes} per DOF, asked for {N}")
    H = turbine.H if options.hub_height is None else float(options.hub_height)
    data = assemble(blade, options, turbine, modes, beta, H)
    return BladeModel(blade=blade, modes=modes, turbine=turbine, options=options, data=data, precone=beta,
                      hub_height=H, jit=jit)
