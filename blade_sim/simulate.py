"""The time-domain simulator: the nonlinear equations q' = Z + L q + N (``blade_sim.model``) stepped by the
fixed-step integrators of ``blade_sim.integrators``, for co-simulation steps and recorded runs, and scipy's
solve_ivp for reference runs.

The step is split into equal substeps of at most ``max_substep`` (rad of azimuth, 1 deg by default). The method is
ETDRK4 ("etd", the default, ``blade_sim.integrators``): it takes the structural oscillators exactly, so the
29.6/rev torsion is not damped numerically; the classical RK4 ("rk4") is the reference (at 1 deg it damps the
torsion by 0.007 in zeta). Inputs are held over a step (zero-order hold). Time: t in s, psi = psi0 + Omega t.
The state is a plain float64 array [t, psi, q (6N)], saved and restored exactly. A run that diverges or is
interrupted keeps what it computed (``SimulationResult.status``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import InputError, NumericalError
from .integrators import DIVERGENCE_LIMIT, METHODS, integrate, outputs_at, step_outputs, workspace
from .model import BladeModel, Inputs, build_model
from .model.aero import ALPHA_LINEAR
from .model.blade_model import input_values
from .model.jit import entry_point, plain
from .model.kernel import rhs
from .model.signals import INPUTS, OUTPUT_NAMES, OUTPUT_UNITS, Input
from .modes import DOFS
from .periodic import periodic_solution
from .scenario import MAX_SAMPLES

__all__ = ["Simulator", "SimulationDiverged", "SimulationResult", "simulate_scenario", "simulator_for", "check_inputs",
           "DIVERGENCE_LIMIT"]

_N_IN = len(INPUTS)
_LIMITS = tuple((s.low, s.high) for s in INPUTS)
_N_OUT = len(OUTPUT_NAMES)
_KEY = (Input.V0, Input.theta_GS, Input.inclination)  # the inputs of the operating point (induced velocity)


class SimulationDiverged(NumericalError):
    """The state left the physical range; the message says when and in which DOF. ``batch``: the samples recorded
    before it (a ``blade_sim.sinks.SampleBatch``), when it came from a recorded run."""

    def __init__(self, t: float, dof: str, value: float, batch=None):
        self.t, self.dof, self.value, self.batch = t, dof, value, batch
        super().__init__(f"simulation diverged at t = {t:.6g} s: {dof} = {value:.3g} (limit {DIVERGENCE_LIMIT:g})")


def check_inputs(inputs: Inputs, source: str = "inputs") -> None:
    """Raise InputError naming the quantity when an input is NaN, infinite or out of its range (``INPUTS``)."""
    for sig in INPUTS:
        v = getattr(inputs, sig.name)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise InputError(source, sig.name, f"must be a finite number, got {v!r}")
        if not sig.contains(v):
            raise InputError(source, sig.name, f"must lie in [{sig.low:g}, {sig.high:g}] (SI units, angles in rad), "
                             f"got {v!r}")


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
        model: the equations (``blade_sim.model.build_model``).
        inputs: initial inputs. ``induced``: "momentum" recomputes the induced velocity from momentum theory
            whenever V0, theta_GS or the inclination change (quasi-steady inflow); "initial" computes it once, for
            the operating point of the initial inputs, and keeps it (the paper's "fixed for an operating point";
            time-varying inputs are then perturbations with a frozen wake); "none" sets it to 0; "fixed" keeps the
            value given in the inputs.
        psi0: initial azimuth (rad); q0: initial state (zeros by default); t0: initial time (s).
        max_substep: largest step in azimuth, rad. linear: integrate the linear system (N = 0).
        method: "etd" (default) or "rk4" (``blade_sim.integrators``).
    """

    def __init__(self, model: BladeModel, inputs: Inputs, *, psi0: float = 0.0, q0: np.ndarray | None = None,
                 t0: float = 0.0, max_substep: float = math.radians(1.0), linear: bool = False,
                 induced: str = "momentum", jit: bool | None = None, method: str = "etd"):
        if induced not in ("momentum", "initial", "none", "fixed"):
            raise InputError("simulator", "induced", f"must be 'momentum', 'initial', 'none' or 'fixed', got "
                             f"{induced!r}")
        if not (math.isfinite(max_substep) and 0 < max_substep <= math.radians(10.0)):
            raise InputError("simulator", "max_substep", f"must lie in (0, 10 deg], got {max_substep!r} rad")
        if method not in METHODS:
            raise InputError("simulator", "method", f"must be one of {', '.join(METHODS)}, got {method!r}")
        self.model = model
        self.method = method
        self.induced = induced
        self.linear = linear
        self.max_substep = float(max_substep)
        self.jit = model.jit if jit is None else jit
        n = model.n_states
        q = np.zeros(n) if q0 is None else np.array(q0, dtype=float)
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            raise InputError("simulator", "q0", f"must be {n} finite numbers")
        self._state = np.concatenate([[float(t0), float(psi0)], q])
        self._expo, self._key = workspace(method, n)  # the method's exponentials, kept between steps
        self._nu_key = None
        self._nu = 0.0
        self._warned_alpha = False
        self._nl = 0.0 if linear else 1.0
        self._Om = float(model.Omega)
        self._uvec = np.zeros(_N_IN + 1)  # the resolved inputs in the kernel's order (Input), the time last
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
            self._inputs = Inputs(*self._uvec[:_N_IN].tolist())
        return self._inputs

    @inputs.setter
    def inputs(self, value: Inputs) -> None:
        self._uvec[:_N_IN] = self._values_of(value)
        self._inputs = value

    @staticmethod
    def _values_of(inputs: Inputs) -> list:
        return list(input_values(inputs))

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
            nu = vals[Input.nu]
        elif self.induced == "initial" and self._nu_key is not None:
            nu = self._nu
        else:
            key = tuple(vals[i] for i in _KEY)
            if key != self._nu_key:
                self._operating_point(*key)
                self._nu_key = key
            nu = self._nu
        u = self._uvec
        u[:_N_IN] = vals
        u[Input.nu] = nu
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
        return tuple(vals[i] for i in _KEY) != self._nu_key

    def prepare(self) -> None:
        """Compile (or load from numba's cache) what ``step`` runs, so that the first step does not pay for it."""
        if self.jit and self._step_fn is None:
            row = np.empty(_N_OUT)
            self._step_fn = entry_point(step_outputs, (self._state.copy(), 0.01, 1, self._uvec, self._nl,
                                                       self.model.data, row, self._expo, self._key))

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
        u[Input.t] = self._state[0]
        return u

    def _outputs_now(self) -> Outputs:
        row = np.empty(_N_OUT)
        if self.jit:
            f = self._outputs_fn
            if f is None:
                args = (self._state, self._uvec, self._nl, self.model.data, row)
                f = self._outputs_fn = entry_point(outputs_at, args)
        else:
            f = self._kernel(outputs_at)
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
        """``outputs_with`` for input values in the order of the Inputs fields (a sequence of one number per input)."""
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
        """``step`` for input values in the order of the Inputs fields (one number per input; nu is replaced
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
                args = (st, Om * dt / n, n, self._uvec, self._nl, self.model.data, row, self._expo, self._key)
                f = self._step_fn = entry_point(step_outputs, args)
            else:
                f = self._kernel(step_outputs)
        status = f(st, Om * dt / n, n, self._uvec, self._nl, self.model.data, row, self._expo, self._key)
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

    def sample(self):
        """The current state as a one-row ``blade_sim.sinks.SampleBatch`` (the first row ``record`` gives)."""
        from .sinks import SampleBatch

        return SampleBatch(t=np.array([self.t]), psi=np.array([self.psi]), outputs=self._last.values[None, :].copy(),
                           states=self._state[None, 2:].copy(), inputs=self.inputs.vector(0.0)[None, :-1].copy())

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
        rows, status, t_end, psi_end, q_end = self._integrate(h, n_rows * per, per, out[1:])
        k0 = 0 if first else 1
        t = (t0 + output_dt * np.arange(rows + 1))[k0:]
        out = out[k0:rows + 1]
        batch = SampleBatch(t=t, psi=out[:, no].copy(), outputs=out[:, :no].copy(), states=out[:, no + 1:].copy(),
                            inputs=np.tile(u, (len(t), 1)))
        if status >= 0:  # the state is left where the run started; the samples before the divergence are kept
            raise self._diverged(status, t_end, q_end, batch=batch)
        self._state = np.concatenate([[t_end, psi_end], q_end])
        self._last = self._outputs_now()
        return batch

    def _diverged(self, status, t, q, batch=None):
        N = self.model.n_modes
        dof = DOFS[status // N]
        return SimulationDiverged(t, f"{dof} mode {status % N + 1} (q[{status}])", float(q[status]), batch)

    def _check(self, status, t, q):
        if status >= 0:
            raise self._diverged(status, t, q)

    def _integrate(self, h, n, n_out, out):
        """n steps of h from the current state, outputs every n_out into out: (rows, status, t, psi, q)."""
        psi, t, q, rows, status = self._kernel(integrate)(self.psi, self.t, self._state[2:].copy(), h, n, self._u(),
                                                          self._nl, self.model.data, n_out, out, self._expo,
                                                          self._key)
        return rows, status, t, psi, q

    def _kernel(self, f):
        return f if self.jit else plain(f)

    # --- reference ---
    def solve_ivp(self, duration: float, t_eval=None, rtol: float = 1e-10, atol: float = 1e-12, method="DOP853"):
        """Reference run with scipy.integrate.solve_ivp (in psi) from the current state; does not change it."""
        import scipy.integrate

        Om = self.model.Omega
        u = self._u()
        nl = 0.0 if self.linear else 1.0
        k = self._kernel(rhs)
        t0, psi0 = self.t, self.psi

        def f(psi, q):
            uu = u.copy()
            uu[Input.t] = t0 + (psi - psi0) / Om
            return k(psi, q, uu, nl, self.model.data)

        te = None if t_eval is None else psi0 + Om * (np.asarray(t_eval) - t0)
        sol = scipy.integrate.solve_ivp(f, (psi0, psi0 + Om * duration), self._state[2:], method=method,
                                        t_eval=te, rtol=rtol, atol=atol)
        return sol


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A recorded run: t (s), values (rows in the order of ``names``, SI ``units``), and the scale
    M_b Omega^2 l^2 (N m) that makes root moments nondimensional. As scipy's ``solve_ivp`` result, a run that did
    not finish keeps the samples computed up to then: ``status`` 0 (finished), 1 (interrupted, Ctrl-C) or -1
    (diverged), with a one-line ``message``."""

    t: np.ndarray
    values: np.ndarray
    names: tuple[str, ...]
    units: tuple[str, ...]
    moment_scale: float
    scenario_name: str = ""
    status: int = 0
    message: str = "finished"

    @property
    def success(self) -> bool:
        return self.status == 0

    @property
    def interrupted(self) -> bool:
        return self.status == 1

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


def simulator_for(scenario, *, jit: bool = True, psi0: float = 0.0, t0: float = 0.0, induced: str | None = None,
                  inputs: Inputs | None = None) -> Simulator:
    """The one way from a scenario to a simulator: its model, and a simulator at the scenario's initial condition
    (rest, or Eq. 29's periodic solution of the simulator's own method and step) at azimuth psi0 (rad) and time t0
    (s).
    ``induced``: the simulator's induced-velocity model (``Simulator``; default the scenario's); ``inputs``: the
    start inputs (default the scenario's)."""
    model = build_model(scenario.blade, scenario.options, scenario.turbine, jit=jit)
    try:
        sim = Simulator(model, scenario.inputs if inputs is None else inputs, psi0=psi0, t0=t0,
                        linear=scenario.linear, induced=scenario.induced if induced is None else induced,
                        max_substep=scenario.max_substep, method=scenario.method)
    except InputError as e:  # an input of the operating point (e.g. the induced velocity): name the scenario
        if e.source != "inputs":
            raise
        raise InputError(scenario.source, f"operating point: {e.field}", e.rule) from None
    if scenario.initial == "periodic":
        ps = periodic_solution(model, sim.inputs, psi0=psi0, method=sim.method,
                               n_steps=max(360, int(round(2 * math.pi / scenario.max_substep))))
        sim.set_state(np.concatenate([[t0, psi0], ps.q0]))
    return sim


def _close_all(sinks) -> None:
    """Close every sink, also when one fails (then the first failure is raised after the others are closed)."""
    error = None
    for s in sinks:
        try:
            s.close()
        except Exception as e:  # noqa: BLE001 - re-raised below
            error = error or e
    if error is not None:
        raise error


def simulate_scenario(scenario, duration: float | None = None, progress: bool = True,
                      sinks: tuple = ()) -> SimulationResult:
    """Run a scenario (its duration, or ``duration`` s) and return the recorded outputs.

    The run advances one revolution at a time with a progress bar; a divergence, or Ctrl-C or SIGTERM (at the end
    of the revolution, ``blade_sim.stop``), stops it and the result holds what was done (``status``, ``message``).
    ``sinks`` (``blade_sim.sinks.Sink``) receive every sample, a revolution per batch, and are closed at the end,
    also after an interruption.
    """
    from .sinks import run_info
    from .stop import stop_on_signals

    sim = simulator_for(scenario)
    if sinks:
        info = run_info(scenario, sim.model)
        for s in sinks:
            s.open(info)
    duration = scenario.duration if duration is None else float(duration)
    T = 2 * math.pi / scenario.turbine.Omega
    dt = scenario.output_dt
    per_chunk = max(1, int(round(T / dt)))
    n = duration / dt if math.isfinite(duration) and duration > 0 else -1.0
    if not 0.5 <= n <= MAX_SAMPLES + 0.5:
        raise InputError(scenario.source, "duration", f"{duration:g} s must give 1 to {MAX_SAMPLES:g} output steps "
                         f"of {dt:g} s")
    n_total = int(round(n))
    ts, vals = [np.array([sim.t])], [sim.outputs.values[None, :]]
    bar = _Progress(n_total, f"{scenario.name}", enabled=progress)
    done = 0
    status, message = 0, "finished"

    def keep(b, first):
        for s in sinks:
            s.write(b)
        ts.append(b.t[1:] if first else b.t)
        vals.append(b.outputs[1:] if first else b.outputs)

    with stop_on_signals() as stop:
        try:
            first = True
            while done < n_total:
                if stop:
                    status, message = 1, f"interrupted by {stop.signal}"
                    if first:  # stopped before the first revolution: the sinks get the initial sample, as the table
                        for s in sinks:
                            s.write(sim.sample())
                    break
                k = min(per_chunk, n_total - done)
                try:
                    b = sim.record(k * dt, dt, first=first)
                except SimulationDiverged as e:
                    keep(e.batch, first)
                    status, message = -1, str(e)
                    break
                keep(b, first)
                first = False
                done += k
                bar.update(done)
        except KeyboardInterrupt:
            status, message = 1, "interrupted by SIGINT"  # KeyboardInterrupt: a second Ctrl-C
        finally:
            bar.close()
            _close_all(sinks)
    m = sim.model
    return SimulationResult(t=np.concatenate(ts), values=np.concatenate(vals), names=OUTPUT_NAMES,
                            units=OUTPUT_UNITS, moment_scale=m.turbine.M_b * m.Omega**2 * m.blade.length**2,
                            scenario_name=scenario.name, status=status, message=message)
