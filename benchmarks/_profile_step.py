"""Compiled timing loops for bench_integrator's 'where the time goes': one ETDRK4 step of the simulator split into
the kernels it calls (``blade_sim.model.kernel``: rhs, aero_forces, structural_forces and the parts of the
aerodynamic quadrature; the integrator's matrix-vector products).

Each loop is a numba function that calls one kernel n times with a slowly changing azimuth and state (so nothing
is hoisted out of the loop; the state is a copy) and sums one component of the result (so nothing is dropped);
the switch of the quadratic terms (nl = 1) is an argument, as in the integrator, not a constant numba could fold.
The kernels are inlined into the loops as into the integrator, so the figures are those of the same code, but
outside the integrator's loop (its register allocation and scheduling differ): the parts need not add up exactly
to the whole step.

The loops are compiled on every run (no numba cache: the kernels live in other files, which numba's cache does not
check), about 10-20 s. Imported only when the profile is run (it imports blade_sim and numba).
"""

from __future__ import annotations

import time

import numba
import numpy as np

from blade_sim.model import kernel as K
from blade_sim.model.kinematics import field_acceleration, section_motion

try:  # the integrator's matrix-vector product (a private helper: absent in other checkouts)
    from blade_sim.integrators import _mv
except ImportError:  # pragma: no cover
    _mv = None

_rhs = K.rhs
_aero = K.aero_forces
_struct = K.structural_forces
# the forms without allocation that the integrator's loop calls since 154d6e5, where this checkout has them
_rhs_into = getattr(K, "rhs_into", None)
_aero_into = getattr(K, "aero_forces_into", None)
_STRUCT_INTO = _struct.py_func.__code__.co_varnames[0] == "q"  # structural_forces(q, ..., kd, F)
_MV5 = _mv is not None and _mv.py_func.__code__.co_argcount == 5  # _mv(A, x, y, i0, j0): a block of rows/columns
_setup = K.section_loads_setup
_section_aero = K.section_aero
_pitch = K._pitch
_strip = K.strip if hasattr(K, "strip") else None
if _strip is None:
    from blade_sim.model.aero import strip as _strip


@numba.njit
def loop_rhs(n, q, u, kd, nl):
    s = 0.0
    for i in range(n):
        q[0] += 1e-15
        s += _rhs(0.1 + 1e-9 * i, q, u, nl, kd)[0]
    return s


_RHS_CODE = None if _rhs_into is None else _rhs_into.py_func.__code__
_RHS_ARGS = () if _RHS_CODE is None else _RHS_CODE.co_varnames[5:_RHS_CODE.co_argcount]
_RHS_R = _RHS_ARGS == ("F", "Mi", "R", "out")  # rhs_into(.., F, Mi, R, out) with the rigid-blade aerodynamics R
_AERO_R = _aero_into is not None and _aero_into.py_func.__code__.co_varnames[0] == "q"  # aero_forces_into(q, .., R..)
_NO_NRT = numba.njit(_nrt=False)  # as the integrator's stage loop is compiled where rhs_into takes R


def loop_rhs_into(n, q, u, kd, nl):
    """rhs_into with its work space, as the integrator calls it (no allocation; no reference counting where the
    integrator's loop has none)."""
    F = np.empty((q.shape[0] // 2, 2))
    out = np.empty(q.shape[0])
    if _RHS_R:
        R = np.empty((kd.xa.shape[0], K.RIGID))
        return _loop_rhs_into_r(n, q, u, kd, nl, F, K.inverse_mass(u, kd), R, out)
    return _loop_rhs_into(n, q, u, kd, nl, F, out)


@numba.njit
def _loop_rhs_into(n, q, u, kd, nl, F, out):
    s = 0.0
    for i in range(n):
        q[0] += 1e-15
        _rhs_into(0.1 + 1e-9 * i, q, u, nl, kd, F, out)
        s += out[-1]
    return s


@_NO_NRT
def _loop_rhs_into_r(n, q, u, kd, nl, F, Mi, R, out):
    """At a new azimuth every call: the rigid-blade aerodynamics included (the integrator shares it between the
    two stages of each azimuth)."""
    s = 0.0
    for i in range(n):
        q[0] += 1e-15
        if kd.aero:
            K.rigid_aero_into(0.1 + 1e-9 * i, u, kd, R)
        _rhs_into(0.1 + 1e-9 * i, q, u, nl, kd, F, Mi, R, out)
        s += out[-1]
    return s


def loop_aero_into(n, q, u, kd, nl):
    """aero_forces_into as the integrator calls it (with the rigid-blade part, at a new azimuth every call, where
    the checkout splits it off)."""
    F = np.empty((q.shape[0] // 2, 1))
    if _AERO_R:
        return _loop_aero_into_r(n, q, u, kd, nl, F, np.empty((kd.xa.shape[0], K.RIGID)))
    return _loop_aero_into(n, q, u, kd, nl, F)


@numba.njit
def _loop_aero_into(n, q, u, kd, nl, F):
    s = 0.0
    for i in range(n):
        q[0] += 1e-15
        for j in range(F.shape[0]):
            F[j, 0] = 0.0
        _aero_into(0.1 + 1e-9 * i, q, u, nl, kd, F, 0)
        s += F[0, 0]
    return s


@_NO_NRT
def _loop_aero_into_r(n, q, u, kd, nl, F, R):
    s = 0.0
    for i in range(n):
        q[0] += 1e-15
        for j in range(F.shape[0]):
            F[j, 0] = 0.0
        K.rigid_aero_into(0.1 + 1e-9 * i, u, kd, R)
        _aero_into(q, nl, kd, R, F, 0)
        s += F[0, 0]
    return s


@numba.njit
def loop_struct_into(n, q, u, kd, nl):
    """structural_forces(q, ..., F) with its field acceleration and pitch terms, as rhs_into calls it."""
    s = 0.0
    F = np.empty((q.shape[0] // 2, 2))
    c2t, s2t = _pitch(u)
    for i in range(n):
        q[0] += 1e-15
        ax, ay, az = field_acceleration(0.1 + 1e-9 * i, u, kd.gravity, kd.Omega, kd.length, kd.precone)
        _struct(q, c2t, s2t, ax, ay, az, nl, kd, F)
        s += F[0, 0]
    return s


@numba.njit
def loop_aero(n, q, u, kd, nl):
    s = 0.0
    for i in range(n):
        q[0] += 1e-15
        s += _aero(0.1 + 1e-9 * i, q, u, nl, kd)[0]
    return s


@numba.njit
def loop_struct(n, q, u, kd, nl):
    """structural_forces with its field acceleration and pitch terms, as rhs calls it."""
    s = 0.0
    n3 = q.shape[0] // 2
    c2t, s2t = _pitch(u)
    for i in range(n):
        q[0] += 1e-15
        ax, ay, az = field_acceleration(0.1 + 1e-9 * i, u, kd.gravity, kd.Omega, kd.length, kd.precone)
        s += _struct(q[:n3], q[n3:], c2t, s2t, ax, ay, az, nl, kd)[0]
    return s


@numba.njit
def loop_motion(n, q, u, kd, nl):
    """section_motion at every aerodynamic point (the modal sums of the deflections)."""
    s = 0.0
    for _ in range(n):
        q[0] += 1e-15
        for p in range(kd.xa.shape[0]):
            s += section_motion(q, p, kd)[0]
    return s


@numba.njit
def loop_section(n, q, u, kd, nl):
    """section_motion and section_aero (the air velocity with its shear, the elastic velocities) at every point."""
    s = 0.0
    for i in range(n):
        q[0] += 1e-15
        setup = _setup(0.1 + 1e-9 * i, u, kd.precone, kd.shadow_amplitude, kd.shadow_half_width, kd.gust)
        for p in range(kd.xa.shape[0]):
            s += _section_aero(section_motion(q, p, kd), p, kd, setup)[0]
    return s


@numba.njit
def loop_strip(n, q, u, kd, nl):
    """As loop_section, and the strip loads (``strip``) at every point: aero_forces without the projection on the
    modes and its array."""
    s = 0.0
    for i in range(n):
        q[0] += 1e-15
        setup = _setup(0.1 + 1e-9 * i, u, kd.precone, kd.shadow_amplitude, kd.shadow_half_width, kd.gust)
        for p in range(kd.xa.shape[0]):
            a = _section_aero(section_motion(q, p, kd), p, kd, setup)
            py, pz, qx = _strip(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], nl)
            s += py + pz + qx
    return s


@numba.njit
def loop_alloc(n, m):
    """One small array allocated (and freed) per iteration, as the kernels do for their results."""
    s = 0.0
    for i in range(n):
        a = np.empty(m)
        a[0] = 1e-9 * i
        s += a[0]
    return s


if _MV5:
    @numba.njit
    def loop_mv(n, A, x, i0, j0):
        """n products of the integrator's ``_mv`` on rows i0.. and columns j0.. (alternating two vectors)."""
        y = x.copy()
        z = x.copy()
        for i in range(n):
            if i % 2 == 0:
                _mv(A, z, y, i0, j0)
            else:
                _mv(A, y, z, i0, j0)
        return z[0] + y[0]
elif _mv is not None:
    @numba.njit
    def loop_mv(n, A, x):
        """n matrix-vector products y = A x of the integrator's ``_mv`` (alternating between two vectors)."""
        y = np.empty_like(x)
        z = x.copy()
        for i in range(n):
            if i % 2 == 0:
                _mv(A, z, y)
            else:
                _mv(A, y, z)
        return z[0] + y[0]
else:  # pragma: no cover
    loop_mv = None


def per_call(f, n, *args, repeats=3):
    """Seconds per iteration of compiled loop f(n, *args) (best of repeats, after one compiling call)."""
    f(10, *args)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        f(n, *args)
        best = min(best, time.perf_counter() - t)
    return best / n


def profile(sim, n: int = 200_000) -> dict[str, float | None]:
    """Seconds per call of each part for the simulator's model, state and inputs: rhs (rhs_into where the checkout
    has it, as the integrator calls it), aero_forces (aero_forces_into),
    structural_forces (with field_acceleration), the aerodynamic points' section_motion, section_motion +
    section_aero, + strip, one small allocation, one matrix-vector product of the state's size, rhs without
    aerodynamics; None where a kernel has another signature in this checkout."""
    q = np.array(sim.q)  # a copy: the loops change q[0] by 1e-15 a call
    u = sim._u() if hasattr(sim, "_u") else sim.inputs.vector(0.0)
    kd = sim.model.data
    out: dict[str, float | None] = {}
    a = (q, u, kd, 1.0)
    cases = {"rhs": (loop_rhs_into if _rhs_into is not None else loop_rhs, a),
             "aero_forces": (loop_aero_into if _aero_into is not None else loop_aero, a),
             "structural_forces": (loop_struct_into if _STRUCT_INTO else loop_struct, a),
             "section_motion (all points)": (loop_motion, a), "+ section_aero (all points)": (loop_section, a),
             "+ strip (all points)": (loop_strip, a), "allocation": (loop_alloc, (q.shape[0] // 2,))}
    if hasattr(kd, "_replace") and hasattr(kd, "aero"):  # the right-hand side without aerodynamics
        cases["rhs without aerodynamics"] = (loop_rhs_into if _rhs_into is not None else loop_rhs,
                                             (q, u, kd._replace(aero=False), 1.0))
    if loop_mv is not None:
        A = np.ascontiguousarray(sim._expo[3]) if getattr(sim, "_expo", np.empty(0)).shape[0] > 3 else \
            np.eye(q.shape[0])
        if _MV5:  # the integrator's 13 products: 3 full, 6 on the right half of the columns, 4 on the lower rows
            h3 = q.shape[0] // 2
            cases["matrix-vector product"] = (loop_mv, (A, q.copy(), 0, 0))
            cases["matrix-vector product, half the columns"] = (loop_mv, (A, q.copy(), 0, h3))
            cases["matrix-vector product, half the rows"] = (loop_mv, (A, q.copy(), h3, 0))
        else:
            cases["matrix-vector product"] = (loop_mv, (A, q.copy()))
    for name, (f, args) in cases.items():
        try:
            out[name] = per_call(f, n, *args)
        except Exception:  # noqa: BLE001 - another kernel signature in this checkout: no figure
            out[name] = None
    return out


def integrator_step(sim, method: str, aero: bool = True, n: int = 3600, repeats: int = 7) -> float | None:
    """Seconds per step of the compiled ``blade_sim.integrators.integrate`` (no outputs) at the simulator's state,
    inputs and step, by ``method``; aero False: with the aerodynamics switched off in the kernel data (the
    integrator's own cost then stands out against a cheap right-hand side). None when this checkout has no such
    integrator."""
    try:
        from blade_sim.integrators import integrate, workspace
    except ImportError:  # pragma: no cover
        return None
    kd = sim.model.data if aero else sim.model.data._replace(aero=False)
    expo, key = workspace(method, sim.model.n_states)
    u = sim._u()
    out = np.empty((0, 1))
    q = np.array(sim.q)
    h = sim.max_substep
    integrate(0.0, 0.0, q, h, 10, u, 1.0, kd, 0, out, expo, key)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        integrate(0.0, 0.0, q, h, n, u, 1.0, kd, 0, out, expo, key)
        best = min(best, time.perf_counter() - t)
    return best / n
