"""Time stepping of the nonlinear equations q' = Z + L q + N (``blade_sim.equations``): a fixed-step integrator for
co-simulation steps and scipy's solve_ivp for reference runs.

The fixed-step integrator is the classical 4th-order Runge-Kutta method in psi with the step split into equal
substeps of at most ``max_substep`` (rad of azimuth, 1 deg by default; the torsion mode at 29.6/rev then has
omega h = 0.52, well inside RK4's stability limit of 2.8). Inputs are held over a step (zero-order hold). The
integration loop is compiled with numba where available; the same Python function runs uncompiled elsewhere.

Time: t in s, psi = psi0 + Omega t. The state is a plain float64 array [t, psi, q (6N)], saved and restored exactly.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .equations import (_S_OMEGA, _U_T, BladeModel, Inputs, _kernel, _kernel_inline, _kernel_jit, numba,
                        with_globals)
from .aero import ALPHA_LINEAR
from .errors import InputError
from .loads import OUTPUT_NAMES, OUTPUT_UNITS, _outputs, _outputs_inline

__all__ = ["Simulator", "SimulationDiverged", "SimulationResult", "simulate_scenario", "simulator_for", "check_inputs",
           "INPUT_LIMITS", "DIVERGENCE_LIMIT"]

DIVERGENCE_LIMIT = 1.0  # |generalized coordinate| (tip deflection / l, rad) beyond which a run has diverged

# allowed ranges of the step inputs (SI, rad): name -> (low, high)
INPUT_LIMITS = {
    "V0": (0.0, 80.0),
    "shear_exponent": (0.0, 1.0),
    "inclination": (-math.radians(89.0), math.radians(89.0)),
    "theta_GS": (-math.radians(45.0), math.radians(45.0)),
    "nu": (-40.0, 40.0),
    "hub_acc_fa": (-200.0, 200.0),
    "hub_acc_ss": (-200.0, 200.0),
    "hub_vel_fa": (-50.0, 50.0),
    "hub_vel_ss": (-50.0, 50.0),
}
_FIELDS = ("V0", "shear_exponent", "inclination", "theta_GS", "nu", "hub_acc_fa", "hub_acc_ss", "hub_vel_fa",
           "hub_vel_ss")  # the Inputs fields in the order of the kernel's input vector (_U_*)
_LIMITS = tuple(INPUT_LIMITS[n] for n in _FIELDS)
_N_OUT = len(OUTPUT_NAMES)


class SimulationDiverged(RuntimeError):
    """The state left the physical range; the message says when and in which DOF."""

    def __init__(self, t: float, dof: str, value: float):
        self.t, self.dof, self.value = t, dof, value
        super().__init__(f"simulation diverged at t = {t:.6g} s: {dof} = {value:.3g} (limit {DIVERGENCE_LIMIT:g})")


def check_inputs(inputs: Inputs, source: str = "inputs") -> None:
    """Raise InputError naming the quantity when an input is NaN, infinite or out of range."""
    for name, (lo, hi) in INPUT_LIMITS.items():
        v = getattr(inputs, name)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise InputError(source, name, f"must be a finite number, got {v!r}")
        if not (lo <= v <= hi):
            raise InputError(source, name, f"must lie in [{lo:g}, {hi:g}] (SI units, angles in rad), got {v!r}")


def _rk4(psi, t, q, h, n, u, nl, kd, n_out, out):
    """n RK4 steps of size h (rad); outputs every n_out steps into out (rows). Returns (psi, t, q, rows, status)
    with status = -1 when all went well, else the index of the first coordinate that left DIVERGENCE_LIMIT."""
    Om = kd.sc[_S_OMEGA]
    dt = h / Om
    rows = 0
    status = -1
    uk = u.copy()
    acc = np.empty(q.shape[0])
    k = q
    for i in range(n):
        # the four stages through one call of the kernel (compiled: one inlined copy of it, a quarter of the
        # compilation time); acc = k1 + 2 k2 + 2 k3 + k4 summed in that order
        for s in range(4):
            if s == 0:
                ps = psi
                qs = q
                uk[_U_T] = t
            elif s == 3:
                ps = psi + h
                qs = q + h * k
                uk[_U_T] = t + dt
            else:
                ps = psi + 0.5 * h
                qs = q + 0.5 * h * k
                uk[_U_T] = t + 0.5 * dt
            k = _kernel(ps, qs, uk, nl, kd)
            if s == 0:
                acc[:] = k
            elif s == 3:
                acc += k
            else:
                acc += 2.0 * k
        q = q + (h / 6.0) * acc
        psi = psi + h
        t = t + dt
        bad = -1
        for j in range(q.shape[0] // 2):
            if not (abs(q[j]) < DIVERGENCE_LIMIT):
                bad = j
                break
        if bad >= 0:
            status = bad
            break
        if n_out > 0 and (i + 1) % n_out == 0 and rows < out.shape[0]:
            qd = _kernel(psi, q, uk, nl, kd)
            o = _outputs(psi, q, qd, uk, nl, kd)
            no = o.shape[0]
            out[rows, :no] = o
            if out.shape[1] >= no + 1 + q.shape[0]:  # wide rows also hold the azimuth and the state
                out[rows, no] = psi
                out[rows, no + 1:no + 1 + q.shape[0]] = q
            rows += 1
    return psi, t, q, rows, status


def _step_outputs(state, h, n, u, nl, kd, out_row):
    """n RK4 steps (as _rk4) of the state [t, psi, q] in place and the outputs at the end state with the end time's
    inputs into out_row, in one call (one dispatch per co-simulation step). Returns the status of _rk4."""
    psi, t, q, rows, status = _rk4(state[1], state[0], state[2:], h, n, u, nl, kd, n, out_row.reshape(1, -1))
    state[0] = t
    state[1] = psi
    state[2:] = q
    return status


def _outputs_at(state, u, nl, kd, out_row):
    """The outputs of the state [t, psi, q] with the inputs u at its time into out_row (q' from the equations)."""
    uk = u.copy()
    uk[_U_T] = state[0]
    q = state[2:]
    qd = _kernel(state[1], q, uk, nl, kd)
    out_row[:] = _outputs(state[1], q, qd, uk, nl, kd)


if numba is not None:
    _rk4_jit = numba.njit(cache=True)(with_globals(_rk4, _kernel=_kernel_inline, _outputs=_outputs_inline))
    _rk4_inline = numba.njit(cache=True, inline="always")(
        with_globals(_rk4, _kernel=_kernel_inline, _outputs=_outputs_inline))
    _outputs_at_jit = numba.njit(cache=True)(with_globals(_outputs_at, _kernel=_kernel_inline,
                                                          _outputs=_outputs_inline))
    _step_outputs_jit = numba.njit(cache=True)(with_globals(_step_outputs, _rk4=_rk4_inline))
else:  # pragma: no cover
    _rk4_jit = _rk4
    _step_outputs_jit = _step_outputs
    _outputs_at_jit = _outputs_at


def _entry_point(f, args):
    """The compiled entry point of numba dispatcher f for the types of args, or f itself.

    Calling it skips the dispatcher's resolution of the argument types, which for the kernel data (a named tuple
    of 36 arrays) costs about 3 us a call; the caller must pass arguments of the same types every time."""
    if numba is None or not hasattr(f, "compile"):
        return f
    try:
        return f.compile(tuple(numba.typeof(a) for a in args))
    except Exception:  # pragma: no cover - any numba API difference: the plain dispatcher
        return f


class Outputs:
    """Outputs after a step: ``values`` in the order of OUTPUT_NAMES (SI), at time t (s)."""

    __slots__ = ("t", "values")

    def __init__(self, t: float, values: np.ndarray):
        self.t = t
        self.values = values

    def __getitem__(self, name: str) -> float:
        return float(self.values[OUTPUT_NAMES.index(name)])

    def as_dict(self) -> dict[str, float]:
        return dict(zip(OUTPUT_NAMES, map(float, self.values)))

    def __repr__(self) -> str:
        return f"Outputs(t={self.t!r}, values={self.values!r})"


class Simulator:
    """Steps one blade forward in time.

    Args:
        model: the equations (``blade_sim.equations.build_model``).
        inputs: initial inputs. ``induced``: "momentum" recomputes the induced velocity from momentum theory
            whenever V0, theta_GS or the inclination change (quasi-steady inflow); "initial" computes it once, for
            the operating point of the initial inputs, and keeps it (the paper's "fixed for an operating point";
            time-varying inputs are then perturbations with a frozen wake); "none" sets it to 0; "fixed" keeps the
            value given in the inputs.
        psi0: initial azimuth (rad); q0: initial state (zeros by default); t0: initial time (s).
        max_substep: largest RK4 step in azimuth, rad. linear: integrate the linear system (N = 0).
    """

    def __init__(self, model: BladeModel, inputs: Inputs, *, psi0: float = 0.0, q0: np.ndarray | None = None,
                 t0: float = 0.0, max_substep: float = math.radians(1.0), linear: bool = False,
                 induced: str = "momentum", jit: bool | None = None):
        if induced not in ("momentum", "initial", "none", "fixed"):
            raise InputError("simulator", "induced", f"must be 'momentum', 'initial', 'none' or 'fixed', got "
                             f"{induced!r}")
        if not (math.isfinite(max_substep) and 0 < max_substep <= math.radians(10.0)):
            raise InputError("simulator", "max_substep", f"must lie in (0, 10 deg], got {max_substep!r} rad")
        self.model = model
        self.induced = induced
        self.linear = linear
        self.max_substep = float(max_substep)
        self.jit = model.jit if jit is None else jit
        n = model.n_states
        q = np.zeros(n) if q0 is None else np.array(q0, dtype=float)
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            raise InputError("simulator", "q0", f"must be {n} finite numbers")
        self._state = np.concatenate([[float(t0), float(psi0)], q])
        self._nu_key = None
        self._nu = 0.0
        self._warned_alpha = False
        self._nl = 0.0 if linear else 1.0
        self._Om = float(model.Omega)
        self._uvec = np.zeros(10)  # the resolved inputs in the kernel's order (_U_*), the time slot last
        self._inputs = None  # the Inputs object of _uvec, made when asked for
        self._step_fn = self._outputs_fn = None  # compiled entry points, resolved at the first call
        self._set_values(self._values_of(inputs))
        self._last = self._outputs_now()

    # --- state ---
    @property
    def t(self) -> float:
        return float(self._state[0])

    @property
    def psi(self) -> float:
        return float(self._state[1])

    @property
    def q(self) -> np.ndarray:
        return self._state[2:].copy()

    def get_state(self) -> np.ndarray:
        """The full numeric state [t, psi, q] (a copy); with ``inputs`` it determines the future exactly."""
        return self._state.copy()

    def set_state(self, state: np.ndarray) -> None:
        s = np.asarray(state, dtype=float)
        if s.shape != self._state.shape or not np.all(np.isfinite(s)):
            raise InputError("simulator", "state", f"must be {self._state.size} finite numbers")
        self._state = s.copy()
        self._last = self._outputs_now()

    # --- inputs ---
    @property
    def inputs(self) -> Inputs:
        """The inputs of the next step, the induced velocity resolved. Assigning sets them as given (no checks, no
        induced-velocity model: what a saved state restores)."""
        if self._inputs is None:
            self._inputs = Inputs(*self._uvec[:9].tolist())
        return self._inputs

    @inputs.setter
    def inputs(self, value: Inputs) -> None:
        self._uvec[:9] = self._values_of(value)
        self._inputs = value

    @staticmethod
    def _values_of(inputs: Inputs) -> list:
        return [inputs.V0, inputs.shear_exponent, inputs.inclination, inputs.theta_GS, inputs.nu,
                inputs.hub_acc_fa, inputs.hub_acc_ss, inputs.hub_vel_fa, inputs.hub_vel_ss]

    def _set_values(self, vals) -> None:
        """Check the input values (the Inputs fields in order) and make them the inputs, with the induced velocity of
        the ``induced`` model (see ``check_inputs``; raises InputError naming the input)."""
        for v, (lo, hi) in zip(vals, _LIMITS):
            if type(v) is not float or not (lo <= v <= hi):  # noqa: E721 - the exact check, by check_inputs
                check_inputs(Inputs(*vals))  # raises with the name, or accepts (an int, a numpy float)
                break
        if self.induced == "none":
            nu = 0.0
        elif self.induced == "fixed":
            nu = vals[4]
        elif self.induced == "initial" and self._nu_key is not None:
            nu = self._nu
        else:
            key = (vals[0], vals[3], vals[2])
            if key != self._nu_key:
                self._operating_point(vals[0], vals[3], vals[2])
                self._nu_key = key
            nu = self._nu
        u = self._uvec
        u[:9] = vals
        u[4] = nu
        self._inputs = None

    def _operating_point(self, V0, theta_GS, inclination):
        pt = self.model.operating_point(V0, theta_GS, inclination)
        if (self.model.options.aero and not self._warned_alpha
                and max(abs(pt.alpha_min), abs(pt.alpha_max)) > ALPHA_LINEAR):
            self._warned_alpha = True  # once per simulator: a co-simulation would repeat it every step
            warnings.warn(f"V0 = {V0:.3g} m/s, theta_GS = {math.degrees(theta_GS):.2f} deg: the "
                          f"rigid blade's angle of attack spans {math.degrees(pt.alpha_min):.1f} to "
                          f"{math.degrees(pt.alpha_max):.1f} deg, beyond the linear-lift range of "
                          f"+-{math.degrees(ALPHA_LINEAR):.0f} deg (the model has no stall)", RuntimeWarning,
                          stacklevel=4)  # the caller of step, outputs_with or the constructor
        self._nu = pt.nu

    def needs_operating_point(self, vals) -> bool:
        """Whether stepping with these input values (the Inputs fields in order) recomputes the operating point
        (the induced velocity of momentum theory): the only part of a step with compiled kernels that can warn."""
        if self.induced in ("none", "fixed") or (self.induced == "initial" and self._nu_key is not None):
            return False
        return (vals[0], vals[3], vals[2]) != self._nu_key

    def prepare(self) -> None:
        """Compile (or load from numba's cache) what ``step`` runs, so that the first step does not pay for it."""
        if self.jit and self._step_fn is None:
            row = np.empty(_N_OUT)
            self._step_fn = _entry_point(_step_outputs_jit, (self._state.copy(), 0.01, 1, self._uvec, self._nl,
                                                             self.model.data, row))

    def _resolve(self, inputs: Inputs) -> Inputs:
        """The inputs with the induced velocity resolved, as they would be stepped (checked; the simulator's
        induced-velocity model is updated)."""
        saved = self._uvec.copy(), self._inputs
        self._set_values(self._values_of(inputs))
        out = self.inputs
        self._uvec[:], self._inputs = saved
        return out

    def _u(self) -> np.ndarray:
        u = self._uvec.copy()
        u[_U_T] = self._state[0]
        return u

    def _outputs_now(self) -> Outputs:
        row = np.empty(_N_OUT)
        if self.jit:
            f = self._outputs_fn
            if f is None:
                args = (self._state, self._uvec, self._nl, self.model.data, row)
                f = self._outputs_fn = _entry_point(_outputs_at_jit, args)
        else:
            f = _outputs_at
        f(self._state, self._uvec, self._nl, self.model.data, row)
        return Outputs(float(self._state[0]), row)

    @property
    def outputs(self) -> Outputs:
        """Outputs at the current state."""
        return self._last

    def outputs_with(self, inputs: Inputs) -> Outputs:
        """Outputs at the current state with other inputs, without stepping: the loads respond at once to the hub
        acceleration, the wind and the pitch (direct feedthrough). The inputs become the simulator's inputs."""
        self._set_values(self._values_of(inputs))
        self._last = self._outputs_now()
        return self._last

    def outputs_with_values(self, values) -> Outputs:
        """``outputs_with`` for input values in the order of the Inputs fields (a sequence of 9 numbers)."""
        self._set_values(values)
        self._last = self._outputs_now()
        return self._last

    def step(self, dt: float, inputs: Inputs | None = None) -> Outputs:
        """Advance by dt seconds with the given inputs (held over the step); returns the outputs at the end."""
        if type(dt) is not float or not (0 < dt <= 3600.0):  # noqa: E721
            self._check_dt(dt)
        if inputs is not None:
            self._set_values(self._values_of(inputs))
        return self._advance(dt)

    def step_values(self, dt: float, values) -> Outputs:
        """``step`` for input values in the order of the Inputs fields (a sequence of 9 numbers; nu is replaced
        unless induced = "fixed"), without building an Inputs object: the co-simulation route."""
        if type(dt) is not float or not (0 < dt <= 3600.0):  # noqa: E721
            self._check_dt(dt)
        self._set_values(values)
        return self._advance(dt)

    @staticmethod
    def _check_dt(dt):
        if not isinstance(dt, (int, float)) or not math.isfinite(dt) or not (0 < dt <= 3600.0):
            raise InputError("step", "dt", f"must be a finite number in (0, 3600] s, got {dt!r}")

    def _advance(self, dt: float) -> Outputs:
        Om = self._Om
        n = max(1, math.ceil(Om * dt / self.max_substep - 1e-9))
        row = np.empty(_N_OUT)
        st = self._state.copy()
        f = self._step_fn
        if f is None:
            if self.jit:
                args = (st, Om * dt / n, n, self._uvec, self._nl, self.model.data, row)
                f = self._step_fn = _entry_point(_step_outputs_jit, args)
            else:
                f = _step_outputs
        status = f(st, Om * dt / n, n, self._uvec, self._nl, self.model.data, row)
        if status >= 0:
            self._check(status, float(st[0]), st[2:])
        self._state = st
        self._last = Outputs(float(st[0]), row)
        return self._last

    def run(self, duration: float, output_dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance by ``duration`` s recording outputs every ``output_dt`` s (rounded to whole substeps).

        Returns (t, values) with values[k] in the order of OUTPUT_NAMES; the first row is the current state.
        """
        b = self.record(duration, output_dt)
        return b.t, b.outputs

    def record(self, duration: float, output_dt: float, first: bool = True):
        """As ``run``, returning a ``blade_sim.sinks.SampleBatch`` (outputs, azimuth, state and inputs per sample);
        ``first`` includes the current state as the first row."""
        from .sinks import SampleBatch

        if not (math.isfinite(duration) and duration > 0):
            raise InputError("run", "duration", f"must be > 0 s, got {duration!r}")
        if not (math.isfinite(output_dt) and 0 < output_dt <= duration):
            raise InputError("run", "output_dt", f"must lie in (0, duration], got {output_dt!r}")
        Om = self.model.Omega
        h_out = Om * output_dt
        per = max(1, math.ceil(h_out / self.max_substep - 1e-9))
        h = h_out / per
        n_rows = int(round(duration / output_dt))
        no, ns = len(OUTPUT_NAMES), self.model.n_states
        out = np.empty((n_rows + 1, no + 1 + ns))
        out[0, :no] = self._last.values
        out[0, no] = self.psi
        out[0, no + 1:] = self._state[2:]
        t0 = self.t
        u = self.inputs.vector(0.0)[:-1]
        rows = self._integrate(h, n_rows * per, per, out[1:])
        self._last = self._outputs_now()
        k0 = 0 if first else 1
        out = out[k0:rows + 1]
        t = (t0 + output_dt * np.arange(rows + 1))[k0:]
        return SampleBatch(t=t, psi=out[:, no].copy(), outputs=out[:, :no].copy(), states=out[:, no + 1:].copy(),
                           inputs=np.tile(u, (len(t), 1)))

    def _check(self, status, t, q):
        if status >= 0:
            N = self.model.n_modes
            dof = ("flap", "lag", "torsion")[status // N]
            raise SimulationDiverged(t, f"{dof} mode {status % N + 1} (q[{status}])", float(q[status]))

    def _integrate(self, h, n, n_out, out):
        f = _rk4_jit if self.jit else _rk4
        psi, t, q, rows, status = f(self.psi, self.t, self._state[2:].copy(), h, n, self._u(), self._nl,
                                    self.model.data, n_out, out)
        self._check(status, t, q)
        self._state = np.concatenate([[t, psi], q])
        return rows

    # --- reference ---
    def solve_ivp(self, duration: float, t_eval=None, rtol: float = 1e-10, atol: float = 1e-12, method="DOP853"):
        """Reference run with scipy.integrate.solve_ivp (in psi) from the current state; does not change it."""
        import scipy.integrate

        Om = self.model.Omega
        u = self._u()
        nl = 0.0 if self.linear else 1.0
        k = _kernel_jit if self.jit else _kernel
        t0, psi0 = self.t, self.psi

        def f(psi, q):
            uu = u.copy()
            uu[_U_T] = t0 + (psi - psi0) / Om
            return k(psi, q, uu, nl, self.model.data)

        te = None if t_eval is None else psi0 + Om * (np.asarray(t_eval) - t0)
        sol = scipy.integrate.solve_ivp(f, (psi0, psi0 + Om * duration), self._state[2:], method=method,
                                        t_eval=te, rtol=rtol, atol=atol)
        return sol


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A recorded run: t (s), values (rows in the order of ``names``, SI ``units``), and the scale
    M_b Omega^2 l^2 (N m) that makes root moments nondimensional. ``interrupted`` is True when a run was stopped
    (Ctrl-C) and holds what was computed up to then."""

    t: np.ndarray
    values: np.ndarray
    names: tuple[str, ...]
    units: tuple[str, ...]
    moment_scale: float
    scenario_name: str = ""
    interrupted: bool = False

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[:, self.names.index(name)]

    def save_csv(self, path) -> None:
        header = ",".join(["t [s]"] + [f"{n} [{u}]" for n, u in zip(self.names, self.units)])
        np.savetxt(path, np.column_stack([self.t, self.values]), delimiter=",", header=header, comments="",
                   fmt="%.10g")

    def last_revolution(self, Omega: float) -> slice:
        T = 2 * math.pi / Omega
        return slice(int(np.searchsorted(self.t, self.t[-1] - T + 1e-9)), len(self.t))

    def cyclic(self, name: str, Omega: float) -> float:
        """(max - min) / 2 of an output over the last revolution (the paper's cyclic component)."""
        v = self[name][self.last_revolution(Omega)]
        return 0.5 * float(v.max() - v.min())


class _Progress:
    """A one-line progress bar on stderr for runs longer than about a second."""

    def __init__(self, total: float, label: str, enabled: bool = True):
        import sys
        import time

        self.total, self.label, self.enabled = total, label, enabled and sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.shown = False
        self._time = time.perf_counter
        self._err = sys.stderr

    def update(self, done: float) -> None:
        if not self.enabled:
            return
        el = self._time() - self.t0
        if el < 1.0 and not self.shown:
            return
        self.shown = True
        frac = min(1.0, done / self.total)
        bar = "#" * int(30 * frac)
        eta = el / frac - el if frac > 0 else 0.0
        self._err.write(f"\r{self.label} [{bar:<30s}] {100 * frac:5.1f} %  {el:5.1f} s, {eta:5.1f} s left")
        self._err.flush()

    def close(self) -> None:
        if self.shown:
            self._err.write("\n")


def simulator_for(scenario, *, jit: bool = True) -> Simulator:
    """Build the model of a scenario and a simulator at its initial condition (rest, or Eq. 29's periodic one)."""
    from .equations import build_model
    from .equilibrium import periodic_solution

    model = build_model(scenario.blade, scenario.options, scenario.turbine, jit=jit)
    sim = Simulator(model, scenario.inputs, linear=scenario.linear, induced=scenario.induced,
                    max_substep=scenario.max_substep)
    if scenario.initial == "periodic":
        ps = periodic_solution(model, sim.inputs, n_steps=max(360, int(round(2 * math.pi / scenario.max_substep))))
        sim.set_state(np.concatenate([[0.0, 0.0], ps.q0]))
    return sim


def simulate_scenario(scenario, duration: float | None = None, progress: bool = True,
                      sinks: tuple = ()) -> SimulationResult:
    """Run a scenario (its duration, or ``duration`` s) and return the recorded outputs.

    The run advances one revolution at a time with a progress bar; Ctrl-C stops it and returns what was done.
    ``sinks`` (``blade_sim.sinks.Sink``) receive every sample, a revolution per batch, and are closed at the end,
    also after an interruption.
    """
    from .sinks import run_info

    sim = simulator_for(scenario)
    if sinks:
        info = run_info(scenario, sim.model)
        for s in sinks:
            s.open(info)
    duration = scenario.duration if duration is None else float(duration)
    T = 2 * math.pi / scenario.turbine.Omega
    dt = scenario.output_dt
    per_chunk = max(1, int(round(T / dt)))
    n_total = int(round(duration / dt))
    ts, vals = [np.array([sim.t])], [sim.outputs.values[None, :]]
    bar = _Progress(n_total, f"{scenario.name}", enabled=progress)
    done = 0
    interrupted = False
    try:
        first = True
        while done < n_total:
            k = min(per_chunk, n_total - done)
            b = sim.record(k * dt, dt, first=first)
            for s in sinks:
                s.write(b)
            ts.append(b.t[1:] if first else b.t)
            vals.append(b.outputs[1:] if first else b.outputs)
            first = False
            done += k
            bar.update(done)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        for s in sinks:
            s.close()
    m = sim.model
    return SimulationResult(t=np.concatenate(ts), values=np.concatenate(vals), names=OUTPUT_NAMES,
                            units=OUTPUT_UNITS, moment_scale=m.turbine.M_b * m.Omega**2 * m.blade.length**2,
                            scenario_name=scenario.name, interrupted=interrupted)
