"""BladeSim: the blade simulator as an FMI 2.0 co-simulation slave (pythonfmu). It holds no physics of its own.

Everything is ``blade_sim.simulate.Simulator``: the parameters pick the scenario (a scenario file, by default the
bundled Mod-0 rated case) and override a few of its values; the inputs are the simulator's step inputs; the outputs
are its outputs (``blade_sim.model.signals.OUTPUTS``), computed from the current state and the current inputs when
read, so that the root loads respond to the hub acceleration at once (direct feedthrough, declared in the model
structure). The full numeric state (time, azimuth, modal state) is saved and restored by get/set FMU state.

The start values of the parameters and inputs and the default experiment are ``defaults.toml`` beside this file
(``fmu/defaults.toml``; in the FMU, in its resources folder).

Errors never raise out of a setter (pythonfmu turns that into fmi2Fatal): a bad value is logged and the next
doStep returns fmi2Discard with the reason; a step that would diverge returns fmi2Discard too.

The kernel cache. A host extracts the FMU to a new folder every time and numba keys its on-disk cache by the
source folder, so the packages of the resources are copied once per content to a cache folder and imported from
there, so that compiled kernels persist (``docs/fmu.md``; ``blade-sim fmu build --warm-cache`` compiles at build
time). Without numba, or when the cache folder cannot be written, or with use_numba = false, the plain-Python
kernels run (logged as a warning), with the same outputs; ``benchmarks/bench_fmu.py`` measures both.
"""

from __future__ import annotations

import hashlib
import math
import os
import sys
import tomllib
import warnings
from pathlib import Path
from xml.etree.ElementTree import SubElement

_PACKAGES = ("blade_sim", "viewers")  # the packages this FMU carries in its resources
_FIXED_MTIME = 946684800  # 2000-01-01: the file times of the cached copy do not depend on when it was made


def _cache_base() -> Path:
    env = os.environ.get("BLADE_SIM_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "blade-sim"


def _stable_copy(resources: Path):
    """Copy the packages of the resources folder, once per content, to <cache>/<version>-<hash>/ and return that
    folder, or (None, reason).

    Every instantiation extracts the FMU to a new folder; numba keys its on-disk cache by the source folder (the
    index sits in the folder's __pycache__, or under a hash of its path), so a compiled kernel would never be found
    again. The copy has a path that depends only on the content (blade_sim's version and a SHA-256 of every file of
    the packages), fixed file times, and is made atomically (a temporary folder renamed), so that concurrent
    instantiations agree and numba finds what an earlier one compiled."""
    try:
        h = hashlib.sha256()
        files = []
        for pkg in _PACKAGES:
            root = resources / pkg
            if not root.is_dir():
                continue
            for dirpath, dirnames, filenames in os.walk(root):
                dirnames[:] = sorted(d for d in dirnames if d != "__pycache__")
                for f in sorted(filenames):
                    if f.endswith((".pyc", ".nbi", ".nbc")):
                        continue
                    path = Path(dirpath) / f
                    rel = path.relative_to(resources).as_posix()
                    data = path.read_bytes()
                    h.update(rel.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
                    files.append((rel, data))
        version = "unknown"
        for line in (resources / "blade_sim" / "__init__.py").read_text().splitlines():
            if line.startswith("__version__"):
                version = line.split("=", 1)[1].strip().strip("\"'")
        base = _cache_base()
        target = base / f"{version}-{h.hexdigest()[:20]}"
        if (target / "COMPLETE").exists():
            return target, None
        base.mkdir(parents=True, exist_ok=True)
        import tempfile

        tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=base))
        try:
            for rel, data in files:
                path = tmp / rel
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(data)
                os.utime(path, (_FIXED_MTIME, _FIXED_MTIME))
            (tmp / "COMPLETE").write_text(f"blade_sim {version}, the packages of BladeSim.fmu's resources\n")
            try:
                os.rename(tmp, target)
            except OSError:  # another process made it first
                if not (target / "COMPLETE").exists():
                    raise
        finally:
            if tmp.exists():
                import shutil

                shutil.rmtree(tmp, ignore_errors=True)
        return target, None
    except (OSError, ValueError) as e:  # an unwritable cache: the resources folder, the plain-Python kernels
        return None, f"cannot write the kernel cache under {_cache_base()} ({e})"


_EXIT_GUARDED = set()  # the FMU binaries whose interpreter state this process resets at exit


def _guard_exit(resources) -> None:
    """Work around pythonfmu 0.7.0's double release at process exit (its issue #228; fmu/host/README.md).

    The FMU binary resets its global interpreter state twice when the process exits (a C++ static destructor, then an
    ELF destructor on the freed block); with numpy loaded that corrupts the heap and aborts the process at random
    ("corrupted double-linked list", status -6). Calling the binary's own ``finalizePythonInterpreter`` while the
    process is intact leaves both destructors a null pointer. In a Python host (fmpy) that is done by an atexit
    handler, which runs in Py_Finalize before the C exit handlers; the interpreter belongs to the host, so pythonfmu's
    reset only joins its finished worker thread. In an interpreter that pythonfmu created itself (a C host;
    ``sys.orig_argv`` is empty there) the host must call it after freeing its last instance (fmu/host/fmi2_host.c
    does)."""
    if not sys.orig_argv or not resources:
        return
    import ctypes

    lib = Path(resources).resolve().parent / "binaries" / "linux64" / "BladeSim.so"
    if str(lib) in _EXIT_GUARDED:
        return
    try:  # the binary is already loaded (it is the one importing this module); RTLD_NOLOAD never loads it again
        fn = ctypes.CDLL(str(lib), mode=os.RTLD_NOW | os.RTLD_NOLOAD).finalizePythonInterpreter
    except (OSError, AttributeError):
        return
    fn.restype, fn.argtypes = None, []
    _EXIT_GUARDED.add(str(lib))
    import atexit

    atexit.register(fn)


_CACHE_DIR, _CACHE_PROBLEM = None, None
if "blade_sim" not in sys.modules and not os.environ.get("BLADE_SIM_FMU_NO_CACHE"):
    # only when this module is the FMU's (resources/blade_sim beside it) and no blade_sim is loaded yet
    _res = Path(__file__).resolve().parent
    if (_res / "blade_sim" / "__init__.py").exists():
        _CACHE_DIR, _CACHE_PROBLEM = _stable_copy(_res)
        if _CACHE_DIR is not None:
            sys.path.insert(0, str(_CACHE_DIR))

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String  # noqa: E402
from pythonfmu.default_experiment import DefaultExperiment  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

# Everything is imported here, when the host loads the slave: a second FMU instance in the same process reuses
# these modules even after the first instance's resources folder is gone.
import blade_sim  # noqa: E402
from blade_sim.errors import InputError  # noqa: E402
from blade_sim.model import BACKEND as KERNEL_BACKEND  # noqa: E402
from blade_sim.model import Inputs  # noqa: E402
from blade_sim.model.signals import INPUT_NAMES, INPUTS, OUTPUT_NAMES, OUTPUT_UNITS, OUTPUTS  # noqa: E402
from blade_sim.scenario import load_scenario, scenario_from_dict, scenario_toml  # noqa: E402
from blade_sim.simulate import SimulationDiverged, simulator_for  # noqa: E402

# the start values of the parameters and inputs and the default experiment (fmu/defaults.toml), read once when the
# host loads the slave: a second instance reuses them after the first one's resources folder is gone
_DEFAULTS = tomllib.loads(Path(__file__).resolve().with_name("defaults.toml").read_text(encoding="utf-8"))
_START = _DEFAULTS["inputs"]
_STATE_ONLY = {"tip_flap", "tip_lag", "tip_torsion", "azimuth"}  # no direct dependency on the inputs
_COMPILE_S = 80  # s, about the first compilation of the kernels on a host (benchmarks/bench_fmu.py --compile)
# the model's inputs but the induced velocity (an instance computes it): name, FMI unit, start, description
_INPUTS = tuple((s.name, s.unit.replace("^", ""), _START[s.name], s.description) for s in INPUTS if s.name != "nu")
_INPUT_NAMES = INPUT_NAMES  # the order of the simulator's input values
_DESCR = {s.name: s.description for s in OUTPUTS}
_VAL_INDEX = {n: i for i, n in enumerate(_INPUT_NAMES)}


_SCENARIO_PARAMETERS = ("scenario", "precone_deg", "shadow_amplitude", "x_A_over_l", "n_modes", "max_substep_deg",
                        "induced", "pitch_rate_terms")


def fmu_scenario(params: dict, start: dict, resources: str | None = None):
    """The scenario an instance runs: its ``scenario`` parameter (a file; empty: the built-in Mod-0 blade, from the
    instance's own resources) with the other parameters of ``_SCENARIO_PARAMETERS`` and the start inputs ``start``
    (name -> SI value) written in, validated as a scenario file is; its text is what a recording stores to be
    self-contained."""
    if params["scenario"]:
        path = Path(params["scenario"])
        sc = load_scenario(path)
        data = tomllib.loads(sc.text)
        data["blade"] = ref = str(Path(sc.blade.source).resolve())
        source, base = str(path), path.parent
    else:
        mod0 = Path(resources) / "blade_sim" / "data" / "mod0.toml" if resources else None
        ref = str(mod0) if mod0 is not None and mod0.exists() else "builtin:mod0"
        data = {"name": "BladeSim", "blade": "builtin:mod0"}
        source, base = "BladeSim (built-in Mod-0)", None
    data.setdefault("name", "BladeSim")
    data.setdefault("rotor", {})["precone_deg"] = float(params["precone_deg"])
    m = data.setdefault("model", {})
    m.pop("x_A", None)
    m.update(n_modes=int(params["n_modes"]), x_A_over_l=float(params["x_A_over_l"]),
             pitch_rate_terms=bool(params["pitch_rate_terms"]))
    data.setdefault("tower_shadow", {})["amplitude"] = float(params["shadow_amplitude"])
    op = data.setdefault("operating", {})
    op.pop("V0_over_tip_speed", None)
    op.update(V0=float(start["V0"]), theta_GS_deg=math.degrees(start["theta_GS"]),
              inclination_deg=math.degrees(start["inclination"]),
              induced="none" if params["induced"] == "none" else "momentum")
    data.setdefault("wind", {})["shear_exponent"] = float(start["shear_exponent"])
    data.setdefault("simulation", {})["max_substep_deg"] = float(params["max_substep_deg"])
    return scenario_from_dict({**data, "blade": ref}, source, scenario_toml(data), base)


class BladeSim(Fmi2Slave):
    """Aeroelastic flap-lag-torsion blade (Kottapalli, Friedmann & Rosen), blade-sim inside."""

    author = "blade-sim"
    description = ("Aeroelastic flap-lag-torsion wind turbine blade (Mod-0), nonlinear Galerkin equations "
                   "q' = Z + L q + N, ETDRK4 with internal substeps; outputs tip deflections, root and hub loads, "
                   "power")
    version = blade_sim.__version__
    default_experiment = DefaultExperiment(start_time=_DEFAULTS["experiment"]["start"],
                                           stop_time=_DEFAULTS["experiment"]["stop"],
                                           step_size=_DEFAULTS["experiment"]["step"])

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _guard_exit(self.resources)
        for name, start in _DEFAULTS["parameters"].items():  # scenario, precone_deg, ..., recording, use_numba
            setattr(self, name, start)
        self._sink = None
        self._rows = []
        # the inputs in the order of the simulator's input values (blade_sim.model.Inputs, nu = 0 there)
        self._vals = [float(_START.get(n, 0.0)) for n in INPUT_NAMES]
        self._sim = None
        self._pending = []  # errors found by setters, reported by the next doStep
        self._out_cache = None
        self._catch_all = True
        self._t0 = 0.0
        self._units = {}
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(String("scenario", description="scenario file (TOML), its operating values replaced "
                                      "by the inputs and the parameters below; empty: the built-in Mod-0 blade "
                                      "with blade-sim's defaults (40 rpm, alpha = 0.15, Eq. 29 start)", **par))
        for name, unit, descr in (
                ("precone_deg", "deg", "precone beta_p (overrides the scenario)"),
                ("shadow_amplitude", "1", "tower-shadow amplitude A of Eq. 35, 0..1 (overrides the scenario)"),
                ("x_A_over_l", "1", "aerodynamic-centre offset / elastic length (overrides the scenario)"),
                ("max_substep_deg", "deg", "largest internal integrator step in azimuth"),
                ("azimuth_offset_deg", "deg", "azimuth at the start time (180 for the second blade)")):
            self._units[name] = unit
            self.register_variable(Real(name, description=descr, setter=self._param_setter(name), **par))
        self.register_variable(Integer("n_modes", description="uncoupled rotating modes per DOF (1..10)",
                                       setter=self._param_setter("n_modes"), **par))
        self.register_variable(String("induced", description="induced velocity: 'initial' (momentum theory at the "
                                      "operating point of the start inputs, then fixed: the default, fast), "
                                      "'momentum' (recomputed whenever V0, pitch or inclination change), 'none'",
                                      **par))
        self.register_variable(String("recording", description="MCAP file this instance logs its samples to "
                                      "(blade_sim's Sink interface, viewers.mcap_sink); empty: no recording", **par))
        self.register_variable(Boolean("pitch_rate_terms", description="quasi-steady pitch-rate and apparent-mass "
                                       "aerodynamics beyond the paper (Theodorsen with C(k) = 1; damps torsion); "
                                       "false: the paper's model (overrides the scenario)", **par))
        self.register_variable(Boolean("use_numba", description="compiled kernels (numba, if the host has it): "
                                       "compiled once per machine and blade-sim version into a cache (about "
                                       f"{_COMPILE_S} s), loaded from it later; false: the same kernels as plain "
                                       "Python, much slower", **par))
        self._in_index = {}  # value reference -> index in _vals
        self._out_index = {}  # value reference -> index in OUTPUT_NAMES
        for name, unit, _, descr in _INPUTS:
            self._units[name] = unit
            v = Real(name, description=descr, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                     getter=(lambda n=name: self._vals[_VAL_INDEX[n]]), setter=self._input_setter(name))
            self.register_variable(v)
            self._in_index[v.value_reference] = _VAL_INDEX[name]
        for i, (name, unit) in enumerate(zip(OUTPUT_NAMES, OUTPUT_UNITS)):
            self._units[name] = unit.replace(" ", ".")
            v = Real(name, description=_DESCR[name], causality=Fmi2Causality.output,
                     variability=Fmi2Variability.continuous, getter=(lambda n=name: self._output(n)))
            self.register_variable(v)
            self._out_index[v.value_reference] = i

    # --- setters that never raise ---
    def _param_setter(self, name):
        def setter(value):
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                self._pending.append(f"parameter {name} must be a finite number, got {value!r}")
                self.log(self._pending[-1], Fmi2Status.error)
                return
            setattr(self, name, value)
        return setter

    def _input_setter(self, name):
        i = _VAL_INDEX[name]

        def setter(value):
            self._vals[i] = value
            self._out_cache = None
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                self.log(f"input {name} must be a finite number, got {value!r}: the next doStep is discarded",
                         Fmi2Status.error)
        return setter

    @property
    def _in(self) -> dict:
        """The inputs by name (a copy)."""
        return {name: self._vals[_VAL_INDEX[name]] for name, *_ in _INPUTS}

    # fmi2SetReal / fmi2GetReal: the inputs and outputs directly (pythonfmu's generic versions call a getter or
    # setter per variable), everything else through pythonfmu
    def set_real(self, vrs, values):
        index = self._in_index
        vals = self._vals
        for vr, value in zip(vrs, values):
            i = index.get(vr)
            if i is None:
                super().set_real([vr], [value])
                continue
            vals[i] = value
            self._out_cache = None
            if not (type(value) is float and value - value == 0.0):  # noqa: E721 - not a finite float
                if not (isinstance(value, (int, float)) and math.isfinite(value)):
                    self.log(f"input {_INPUT_NAMES[i]} must be a finite number, got {value!r}: the next doStep is "
                             "discarded", Fmi2Status.error)

    def get_real(self, vrs):
        index = self._out_index
        try:
            ii = [index[vr] for vr in vrs]
        except KeyError:
            return super().get_real(vrs)
        out = self._outputs_list()
        return [out[i] for i in ii]

    def _outputs_list(self) -> list:
        if self._sim is None:
            return [0.0] * len(OUTPUT_NAMES)
        if self._out_cache is None:
            try:
                if self._catch_all or self._sim.needs_operating_point(self._vals):
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always")
                        out = self._sim.outputs_with_values(self._vals)
                    for w in caught:
                        self.log(str(w.message), Fmi2Status.warning)
                else:
                    out = self._sim.outputs_with_values(self._vals)
                self._out_cache = out.values.tolist()
            except InputError as e:
                self.log(f"outputs with the current inputs: {e}", Fmi2Status.warning)
                self._out_cache = self._sim.outputs.values.tolist()
        return self._out_cache

    # --- life cycle ---
    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = float(start_time)

    def exit_initialization_mode(self):
        try:
            self._build()
        except (InputError, OSError, ValueError) as e:
            self._pending.append(f"initialization failed: {e}")
            self.log(self._pending[-1], Fmi2Status.error)

    def _build(self):
        if self.induced not in ("initial", "momentum", "none"):
            raise InputError("BladeSim", "induced", f"must be 'initial', 'momentum' or 'none', got {self.induced!r}")
        sc = fmu_scenario({n: getattr(self, n) for n in _SCENARIO_PARAMETERS}, self._in, self.resources)
        self._effective = sc
        jit = bool(self.use_numba)
        if jit and KERNEL_BACKEND != "numba":
            self.log("use_numba: numba is not installed on this host, the plain-Python kernels run (much slower)",
                     Fmi2Status.warning)
            jit = False
        elif jit and _CACHE_PROBLEM:
            self.log(f"use_numba: {_CACHE_PROBLEM}; the plain-Python kernels run (much slower) instead of "
                     "compiling for about a minute at every instantiation", Fmi2Status.warning)
            jit = False
        self._catch_all = not jit  # plain kernels can issue floating-point warnings
        sim = simulator_for(sc, jit=jit, psi0=math.radians(self.azimuth_offset_deg), t0=self._t0,
                            induced=self.induced, inputs=self._inputs())
        model = sim.model
        sim.prepare()  # compiles (or loads) the step now, in initialization, not in the first doStep
        self._sim = sim
        self._out_cache = None
        if self.recording:
            self._open_recording(self._effective, model)

    # --- recording through blade_sim's Sink interface (the MCAP sink of viewers/, carried in the resources) ---
    def _open_recording(self, sc, model):
        from blade_sim.sinks import run_info
        from viewers.mcap_sink import McapSink

        self._sink = McapSink(str(self.recording))
        self._sink.open(run_info(sc, model))
        self._rows = [self._row()]

    def _row(self):
        sim = self._sim
        return (sim.t, sim.psi, sim.outputs.values.copy(), sim.q, sim.inputs.vector(0.0)[:-1])

    def _flush_recording(self):
        if self._sink is None or not self._rows:
            return
        import numpy as np

        from blade_sim.sinks import SampleBatch

        t, psi, o, q, u = zip(*self._rows)
        self._sink.write(SampleBatch(t=np.array(t), psi=np.array(psi), outputs=np.array(o), states=np.array(q),
                                     inputs=np.array(u)))
        self._rows = []

    def terminate(self):
        if self._sink is not None:
            self._flush_recording()
            self._sink.close()
            self._sink = None

    def _inputs(self) -> Inputs:
        return Inputs(*self._vals)

    def do_step(self, current_time, step_size):
        sim = self._sim
        if self._pending or sim is None or not (step_size > 0 and math.isfinite(step_size)):
            if self._pending:
                self.log("; ".join(self._pending), Fmi2Status.error)
            elif sim is None:
                self.log("not initialized", Fmi2Status.error)
            else:
                self.log(f"communication step must be > 0 s, got {step_size!r}", Fmi2Status.error)
            return False
        try:
            if self._catch_all or sim.needs_operating_point(self._vals):
                # a warning can occur (numpy's floating-point warnings, the operating point's): to the FMI logger,
                # not the host's stderr
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    out = sim.step_values(float(step_size), self._vals)
                for w in caught:
                    self.log(str(w.message), Fmi2Status.warning)
            else:  # compiled kernels and the operating point kept: nothing can warn
                out = sim.step_values(float(step_size), self._vals)
        except InputError as e:
            self.log(f"step at t = {current_time:g} s refused: {e}", Fmi2Status.error)
            return False
        except SimulationDiverged as e:
            self.log(str(e), Fmi2Status.error)
            return False
        self._out_cache = out.values.tolist()
        if self._sink is not None:
            self._rows.append(self._row())
            if self._rows[-1][0] - self._rows[0][0] >= 0.5:  # a batch every half second of simulated time
                self._flush_recording()
        return True

    def _output(self, name: str) -> float:
        return float(self._outputs_list()[OUTPUT_NAMES.index(name)])

    # --- FMU state: the full numeric state, not only the registered variables ---
    def _get_fmu_state(self):
        st = {"inputs": dict(self._in), "pending": list(self._pending)}
        if self._sim is not None:
            st["sim"] = [float(v) for v in self._sim.get_state()]
            st["sim_inputs"] = [float(v) for v in self._sim.inputs.vector(0.0)]
        return st

    def _set_fmu_state(self, state):
        for name, value in state["inputs"].items():
            self._vals[_VAL_INDEX[name]] = value
        self._pending = list(state["pending"])
        if self._sim is not None and "sim" in state:
            import numpy as np

            from blade_sim.model import Inputs as _I

            v = state["sim_inputs"]
            self._sim.inputs = _I(*v[:9])
            self._sim.set_state(np.array(state["sim"], dtype=float))
        self._out_cache = None

    # --- model structure: dependencies and initial unknowns (pythonfmu writes neither) ---
    def to_xml(self, model_options=dict()):  # noqa: B006 - pythonfmu's signature, passed on unchanged
        from xml.etree.ElementTree import Element

        root = super().to_xml(model_options)
        # units (pythonfmu's Real takes none): the unit attribute of each Real and the UnitDefinitions it needs
        for sv in root.find("ModelVariables"):
            unit = self._units.get(sv.get("name"))
            if unit and unit != "1":
                sv.find("Real").set("unit", unit)
        units = sorted({u for u in self._units.values() if u and u != "1"})
        ud = Element("UnitDefinitions")
        for u in units:
            SubElement(ud, "Unit", attrib={"name": u})
        root.insert(list(root).index(root.find("CoSimulation")) + 1, ud)
        names = list(self.vars.values())
        index = {v.name: i + 1 for i, v in enumerate(names)}
        inputs = " ".join(str(index[n]) for n, *_ in _INPUTS)
        structure = root.find("ModelStructure")
        for u in structure.find("Outputs"):
            name = names[int(u.get("index")) - 1].name
            u.set("dependencies", "" if name in _STATE_ONLY else inputs)
        init = SubElement(structure, "InitialUnknowns")
        for u in structure.find("Outputs"):
            SubElement(init, "Unknown", attrib={"index": u.get("index")})
        return root


if os.environ.get("BLADE_SIM_FMU_DEBUG"):  # pragma: no cover
    print("BladeSim module loaded from", __file__)
