"""BladeSim: the blade simulator as an FMI 2.0 co-simulation slave (pythonfmu). It holds no physics of its own.

Everything is ``blade_sim.simulate.Simulator``: the parameters pick the scenario (a scenario file, by default the
bundled Mod-0 rated case) and override a few of its values; the inputs are the simulator's step inputs; the outputs
are its outputs (``blade_sim.model.signals.OUTPUTS``), computed from the current state and the current inputs when
read, so that the root loads respond to the hub acceleration at once (direct feedthrough, declared in the model
structure). The full numeric state (time, azimuth, modal state) is saved and restored by get/set FMU state.

The start values of the parameters and inputs and the default experiment are ``defaults.toml`` beside this file
(``fmu/defaults.toml``; in the FMU, in its resources folder).

Misuse by a host (docs/fmu.md, "Errors and state"): every refused call raises ``FmuError``, which the FMU's patched
export wrapper (fmu/pythonfmu_export, built by fmu/build.py) returns as fmi2Error (or the error's status) with its
message, naming the variable (name and value reference) or the file and the rule; the instance stays as it was.
Inputs out of their range (the signals table) warn when set and make the next doStep fmi2Discard; a step that
would diverge is fmi2Discard too. The life cycle follows FMI 2.0's state machine; serialized states carry a format
version, the model's identity and a checksum.

The kernel cache. A host extracts the FMU to a new folder every time and numba keys its on-disk cache by the
source folder, so the packages of the resources are copied once per content to a cache folder and imported from
there, so that compiled kernels persist (``docs/fmu.md``; ``blade-sim fmu build --warm-cache`` compiles at build
time). Without numba, or when the cache folder cannot be written, or with use_numba = false, the plain-Python
kernels run (logged as a warning), with the same outputs; ``benchmarks/bench_fmu.py`` measures both.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import tomllib
import warnings
from pathlib import Path
from xml.etree.ElementTree import SubElement

_PACKAGES = ("blade_sim", "viewers")  # the packages this FMU carries in its resources
_FIXED_MTIME = 946684800  # 2000-01-01: the file times of the cached copy do not depend on when it was made


def cache_base() -> Path:
    """The folder of the FMU's caches (its kernels, the compiled export): $BLADE_SIM_CACHE_DIR, else
    $XDG_CACHE_HOME/blade-sim or ~/.cache/blade-sim."""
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
        base = cache_base()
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
        return None, f"cannot write the kernel cache under {cache_base()} ({e})"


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
from blade_sim.model.signals import INPUT_NAMES, INPUTS, OUTPUT_NAMES, OUTPUT_UNITS, OUTPUTS, state_names  # noqa: E402
from blade_sim.scenario import load_scenario, scenario_from_dict, scenario_toml  # noqa: E402
from blade_sim.simulate import SimulationDiverged, simulator_for  # noqa: E402

# the start values of the parameters and inputs and the default experiment (fmu/defaults.toml), read once when the
# host loads the slave: a second instance reuses them after the first one's resources folder is gone. The export
# wrapper runs this module's code again at every instantiation in the namespace of the module first imported, whose
# __file__ (the first extraction) may be deleted by then: the values read the first time are kept.
_DEFAULTS = globals().get("_DEFAULTS") or tomllib.loads(
    Path(__file__).resolve().with_name("defaults.toml").read_text(encoding="utf-8"))
_START = _DEFAULTS["inputs"]
_STATE_ONLY = {"tip_flap", "tip_lag", "tip_torsion", "azimuth"}  # no direct dependency on the inputs
_COMPILE_S = 80  # s, about the first compilation of the kernels on a host (benchmarks/bench_fmu.py --compile)
# the model's inputs but the induced velocity (an instance computes it): name, FMI unit, start, description
_INPUTS = tuple((s.name, s.unit.replace("^", ""), _START[s.name], s.description) for s in INPUTS if s.name != "nu")
_INPUT_NAMES = INPUT_NAMES  # the order of the simulator's input values
_DESCR = {s.name: s.description for s in OUTPUTS}
_VAL_INDEX = {n: i for i, n in enumerate(_INPUT_NAMES)}


_SCENARIO_PARAMETERS = ("scenario", "precone_deg", "shadow_amplitude", "x_A_over_l", "n_modes", "max_substep_deg",
                        "induced", "pitch_rate_terms", "initial")
_MAX_MODES = 10  # the largest n_modes (the scenario's range): an initial_offset parameter for each of its states
_OFFSETS = tuple(f"initial_offset.{n}" for n in state_names(_MAX_MODES))
_OFFSET_LIMIT = 1.0  # |initial_offset.*|: a blade length (displacements / l), 1 rad (torsion), per rad of azimuth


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
    if params["initial"]:
        data["simulation"]["initial"] = str(params["initial"])
    return scenario_from_dict({**data, "blade": ref}, source, scenario_toml(data), base)


class FmuError(Exception):
    """A refused FMI call. The patched export wrapper (fmu/pythonfmu_export) logs the message as it is and returns
    ``fmi2_status`` (fmi2Error, or fmi2Discard); the instance stays as it was before the call."""

    def __init__(self, message: str, status: Fmi2Status = Fmi2Status.error):
        super().__init__(message)
        self.fmi2_status = int(status)


# the life cycle (FMI 2.0 co-simulation state machine)
_INSTANTIATED, _INIT, _STEP, _TERMINATED = "instantiated", "in initialization mode", "initialized", "terminated"
_OK, _WARNING, _DISCARD = int(Fmi2Status.ok), int(Fmi2Status.warning), int(Fmi2Status.discard)
_MAX_STEP = 3600.0  # s, the longest communication step (the simulator's limit)
_MAX_SUBSTEPS = 100_000  # internal integrator substeps in one doStep (about 0.3 s compiled): a bound, not a hang
_MAX_STRING = 4096  # characters of a String parameter (a file name)
_AZIMUTH_LIMIT = 360.0  # deg, |azimuth_offset_deg|
_TIME_TOLERANCE = 1e-9  # relative: currentCommunicationPoint against the instance's time
_STATE_MAGIC = b"BladeSim FMU state\n"
_STATE_FORMAT = 1
_STATE_MAX_BYTES = 1 << 20
# the scenario keys that the numeric parameters replace (an InputError names the key; the message names both)
_KEY_PARAMETER = {"rotor.precone_deg": "precone_deg", "tower_shadow.amplitude": "shadow_amplitude",
                  "model.x_A_over_l": "x_A_over_l", "model.n_modes": "n_modes",
                  "simulation.max_substep_deg": "max_substep_deg", "model.pitch_rate_terms": "pitch_rate_terms",
                  "simulation.initial": "initial"}
_PARAM_TYPES = {"scenario": str, "precone_deg": float, "shadow_amplitude": float, "x_A_over_l": float,
                "max_substep_deg": float, "azimuth_offset_deg": float, "n_modes": int, "induced": str,
                "recording": str, "pitch_rate_terms": bool, "use_numba": bool, "initial": str,
                **{n: float for n in _OFFSETS}}
_INDUCED = ("initial", "momentum", "none")
_INITIAL = ("", "periodic", "rest")
_INPUT_LIMITS = {s.name: (s.low, s.high) for s in INPUTS}  # the one signals table (blade_sim/model/signals.py)
_OPEN_RECORDINGS: dict[str, str] = {}  # this process's recordings being written: real path -> instance name


class _FmuState:
    """An FMU state (fmi2GetFMUstate): the model identity it belongs to, the life-cycle phase, the parameters, the
    inputs and the simulator's numeric state [t, psi, q] with its resolved inputs."""

    __slots__ = ("identity", "phase", "params", "vals", "sim", "sim_inputs")

    def __init__(self, identity, phase, params, vals, sim, sim_inputs):
        self.identity, self.phase, self.params, self.vals = identity, phase, params, vals
        self.sim, self.sim_inputs = sim, sim_inputs


def _finite_floats(v, n) -> bool:
    return (type(v) is list and len(v) == n  # noqa: E721
            and all(type(x) is float and math.isfinite(x) for x in v))  # noqa: E721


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
        self._units = {}
        self._init_runtime()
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
            self.register_variable(Real(name, description=descr, **par))
        self.register_variable(Integer("n_modes", description="uncoupled rotating modes per DOF (1..10)", **par))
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
                     getter=(lambda n=name: self._vals[_VAL_INDEX[n]]))
            self.register_variable(v)
            self._in_index[v.value_reference] = _VAL_INDEX[name]
        for i, (name, unit) in enumerate(zip(OUTPUT_NAMES, OUTPUT_UNITS)):
            self._units[name] = unit.replace(" ", ".")
            v = Real(name, description=_DESCR[name], causality=Fmi2Causality.output,
                     variability=Fmi2Variability.continuous, getter=(lambda n=name: self._output(n)))
            self.register_variable(v)
            self._out_index[v.value_reference] = i
        # after the outputs, so that the value references above stay as they were before these existed
        self.register_variable(String("initial", description="initial state: '' (the scenario's: Eq. 29's periodic "
                                      "solution at the start inputs, or rest), 'periodic', 'rest'; the "
                                      "initial_offset parameters are added to it", **par))
        for name in _OFFSETS:
            state = name.split(".", 1)[1]
            self._units[name] = "1"
            self.register_variable(Real(name, description=f"added to the initial value of the model state {state} "
                                        "(blade_sim.model.signals.state_names; nondimensional, d/dpsi for _dot), "
                                        f"|value| <= {_OFFSET_LIMIT:g}; nonzero only for the states of n_modes",
                                        getter=(lambda n=name: getattr(self, n)), **par), nested=False)
        # value reference -> (name, FMI type, role) of every variable; the parameters' value references by name
        self._var = {vr: (v.name, type(v).__name__, "input" if vr in self._in_index else
                          "output" if vr in self._out_index else "parameter") for vr, v in self.vars.items()}
        self._param_vr = {name: vr for vr, (name, _, role) in self._var.items() if role == "parameter"}
        self._offset_names = frozenset(_OFFSETS)
        self._in_limits = {vr: (_INPUT_NAMES[i], *_INPUT_LIMITS[_INPUT_NAMES[i]]) for vr, i in self._in_index.items()}

    def _init_runtime(self):
        """The instance's values and life-cycle state as after fmi2Instantiate (also fmi2Reset)."""
        for name, start in _DEFAULTS["parameters"].items():  # scenario, precone_deg, ..., recording, use_numba
            setattr(self, name, start)
        for name in _OFFSETS:
            setattr(self, name, 0.0)
        self._sink = None
        self._recording_path = None  # the real path registered in _OPEN_RECORDINGS
        self._rows = []
        self._rec_last_t = -math.inf  # the last sample time handed to the recording
        # the inputs in the order of the simulator's input values (blade_sim.model.Inputs, nu = 0 there)
        self._vals = [float(_START.get(n, 0.0)) for n in INPUT_NAMES]
        self._sim = None
        self._identity = None
        self._out_cache = None
        self._catch_all = True
        self._t0 = 0.0
        self._phase = _INSTANTIATED
        self._inputs_settable = True
        self._init_failure = None  # the reason of the last failed exitInitializationMode
        self._substeps_per_s = 0.0  # internal substeps per second of a communication step

    # --- messages ---
    def _describe(self, vr) -> str:
        info = self._var.get(vr)
        if info is None:
            return f"valueReference {vr} (no such variable: BladeSim's are 0..{len(self._var) - 1})"
        name, typ, role = info
        return f"{name} (valueReference {vr}, {typ} {role})"

    def _wrong_type(self, vr, call: str, typ: str) -> FmuError:
        info = self._var.get(vr)
        if info is None:
            return FmuError(f"{call}: {self._describe(vr)}: nothing was set or read")
        return FmuError(f"{call}: {self._describe(vr)} is not {'an' if typ == 'Integer' else 'a'} {typ}: use "
                        f"fmi2{'Set' if call.startswith('fmi2Set') else 'Get'}{info[1]}")

    def _settable_parameter(self, vr, call: str, typ: str) -> str:
        """The name of the parameter ``vr`` of type ``typ`` if it can be set now; raises FmuError otherwise."""
        info = self._var.get(vr)
        if info is None or info[1] != typ:
            raise self._wrong_type(vr, call, typ)
        name, _, role = info
        if role == "output":
            raise FmuError(f"{call}: {self._describe(vr)} is an output: it cannot be set")
        if self._phase not in (_INSTANTIATED, _INIT):
            raise FmuError(f"{call}: {self._describe(vr)} is a fixed parameter: it can be set before "
                           f"fmi2ExitInitializationMode only (the instance is {self._phase}); not set")
        return name

    # --- setters: a refused value raises FmuError (fmi2Error) and leaves the variable as it was ---
    def set_real(self, vrs, values):
        index = self._in_index
        vals = self._vals
        rest = None
        status = None
        if self._inputs_settable:
            for vr, value in zip(vrs, values):
                i = index.get(vr)
                if i is None:
                    rest = [] if rest is None else rest
                    rest.append((vr, value))
                    continue
                vals[i] = value
                name, lo, hi = self._in_limits[vr]
                if not (lo <= value <= hi):  # also NaN
                    status = _WARNING
                    self.log(f"fmi2SetReal: input {self._describe(vr)} = {value!r} is outside [{lo:.6g}, {hi:.6g}] "
                             "(blade_sim/model/signals.py): the next doStep is discarded unless it is set again",
                             Fmi2Status.warning)
            self._out_cache = None
        else:
            rest = list(zip(vrs, values))
        if rest:
            for vr, value in rest:
                if vr in index:
                    raise FmuError(f"fmi2SetReal: input {self._describe(vr)}: the instance is {self._phase}; not set")
                name = self._settable_parameter(vr, "fmi2SetReal", "Real")
                if not math.isfinite(value):
                    raise FmuError(f"fmi2SetReal: parameter {self._describe(vr)} must be a finite number, got "
                                   f"{value!r}; not set")
                if name in self._offset_names and not abs(value) <= _OFFSET_LIMIT:
                    raise FmuError(f"fmi2SetReal: parameter {self._describe(vr)} must lie in [-{_OFFSET_LIMIT:g}, "
                                   f"{_OFFSET_LIMIT:g}], got {value!r}; not set")
                if name == "azimuth_offset_deg" and not abs(value) <= _AZIMUTH_LIMIT:
                    raise FmuError(f"fmi2SetReal: parameter {self._describe(vr)} must lie in [-{_AZIMUTH_LIMIT:g}, "
                                   f"{_AZIMUTH_LIMIT:g}] deg, got {value!r}; not set")
                setattr(self, name, float(value))
        return status

    def set_integer(self, vrs, values):
        for vr, value in zip(vrs, values):
            name = self._settable_parameter(vr, "fmi2SetInteger", "Integer")
            setattr(self, name, int(value))  # the range: at fmi2ExitInitializationMode (the scenario's n_modes)

    def set_boolean(self, vrs, values):
        for vr, value in zip(vrs, values):
            name = self._settable_parameter(vr, "fmi2SetBoolean", "Boolean")
            setattr(self, name, bool(value))

    def set_string(self, vrs, values):
        for vr, value in zip(vrs, values):
            name = self._settable_parameter(vr, "fmi2SetString", "String")
            what = f"fmi2SetString: parameter {self._describe(vr)}"
            if isinstance(value, bytes):
                raise FmuError(f"{what}: the value is not UTF-8 text ({value[:60]!r}); not set")
            if not isinstance(value, str):
                raise FmuError(f"{what}: the value is NULL; not set")
            if len(value) > _MAX_STRING or "\0" in value:
                raise FmuError(f"{what}: at most {_MAX_STRING} characters and no NUL, got {len(value)} characters; "
                               "not set")
            if name == "initial" and value not in _INITIAL:
                raise FmuError(f"{what} must be '', 'periodic' or 'rest', got {value!r}; not set")
            if name == "induced" and value not in _INDUCED:
                raise FmuError(f"{what} must be 'initial', 'momentum' or 'none', got {value!r}; not set")
            if name == "recording" and value:
                owner = _OPEN_RECORDINGS.get(os.path.realpath(value))
                if owner is not None:
                    raise FmuError(f"{what} = {value!r}: instance {owner!r} of this process records to that file; "
                                   "not set")
            setattr(self, name, value)

    # --- getters ---
    def get_real(self, vrs):
        index = self._out_index
        try:
            ii = [index[vr] for vr in vrs]
        except KeyError:
            return self._get_any(vrs, "Real")
        out = self._outputs_list()
        return [out[i] for i in ii]

    def get_integer(self, vrs):
        return self._get_any(vrs, "Integer")

    def get_boolean(self, vrs):
        return self._get_any(vrs, "Boolean")

    def get_string(self, vrs):
        return self._get_any(vrs, "String")

    def _get_any(self, vrs, typ):
        conv = {"Real": float, "Integer": int, "Boolean": bool, "String": str}[typ]
        out = []
        for vr in vrs:
            info = self._var.get(vr)
            if info is None or info[1] != typ:
                raise self._wrong_type(vr, f"fmi2Get{typ}", typ)
            name, _, role = info
            if role == "output":
                out.append(self._outputs_list()[self._out_index[vr]])
            elif role == "input":
                out.append(float(self._vals[self._in_index[vr]]))
            else:
                out.append(conv(getattr(self, name)))
        return out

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
                values = out.values.tolist()
                if not all(map(math.isfinite, values)):
                    raise InputError("BladeSim", "outputs", "not finite with these inputs")
                self._out_cache = values
            except InputError as e:
                self.log(f"outputs with the current inputs: {e}; the outputs at the last valid inputs are returned",
                         Fmi2Status.warning)
                self._out_cache = self._sim.outputs.values.tolist()
        return self._out_cache

    # --- life cycle ---
    def _not_in(self, call, *phases):
        if self._phase not in phases:
            extra = f" (it failed: {self._init_failure})" if self._phase == _INIT and self._init_failure else ""
            raise FmuError(f"{call}: not allowed while the instance is {self._phase}{extra}; allowed when "
                           f"{' or '.join(phases)}")

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._not_in("fmi2SetupExperiment", _INSTANTIATED)
        if not (math.isfinite(start_time) and abs(start_time) <= 1e9):
            raise FmuError(f"fmi2SetupExperiment: startTime must be a finite number of at most 1e9 s, got "
                           f"{start_time!r}")
        if stop_time is not None and not (stop_time >= start_time):
            raise FmuError(f"fmi2SetupExperiment: stopTime {stop_time!r} is before startTime {start_time!r}")
        self._t0 = float(start_time)

    def enter_initialization_mode(self):
        self._not_in("fmi2EnterInitializationMode", _INSTANTIATED)
        self._phase = _INIT

    def exit_initialization_mode(self):
        self._not_in("fmi2ExitInitializationMode", _INIT)
        try:
            self._build()
        except Exception as e:  # noqa: BLE001 - every failure of the initialization is the host's to see
            self._sim = self._identity = None
            self._init_failure = self._initialization_message(e)
            raise FmuError(f"fmi2ExitInitializationMode: initialization failed: {self._init_failure}; the instance "
                           "stays in initialization mode (set the parameters again, or fmi2Reset)") from None
        self._init_failure = None
        self._phase = _STEP

    def _initialization_message(self, e: Exception) -> str:
        if isinstance(e, InputError):
            name = _KEY_PARAMETER.get(e.field, e.field if e.field in _OFFSETS else None)
            if name is not None:
                return f"parameter {self._describe(self._param_vr[name])} = {getattr(self, name)!r}: {e.rule}"
            if e.field == "recording":
                return f"parameter {self._describe(self._param_vr['recording'])}: {e.rule}"
            if self.scenario:
                return f"parameter {self._describe(self._param_vr['scenario'])} = {self.scenario!r}: {e}"
            return str(e)
        if isinstance(e, OSError):
            return f"{type(e).__name__}: {e}"
        return f"{type(e).__name__}: {e}"

    def _build(self):
        if self.induced not in _INDUCED:
            raise InputError("BladeSim", "induced", f"must be 'initial', 'momentum' or 'none', got {self.induced!r}")
        if self.initial not in _INITIAL:
            raise InputError("BladeSim", "simulation.initial", f"must be '', 'periodic' or 'rest', got "
                             f"{self.initial!r}")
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
        psi0 = math.radians(math.fmod(self.azimuth_offset_deg, 360.0))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            sim = simulator_for(sc, jit=jit, psi0=psi0, t0=self._t0, induced=self.induced, inputs=self._inputs())
        for w in caught:
            self.log(str(w.message), Fmi2Status.warning)
        self._apply_offsets(sim)
        model = sim.model
        sim.prepare()  # compiles (or loads) the step now, in initialization, not in the first doStep
        self._identity = self._model_identity(sim)
        self._substeps_per_s = float(model.Omega) / sim.max_substep
        if self.recording:
            self._open_recording(sc, model, sim)
        self._sim = sim
        self._out_cache = None

    def _apply_offsets(self, sim) -> None:
        """Add the initial_offset parameters to the simulator's initial state (those beyond its n_modes must be 0)."""
        own = {f"initial_offset.{n}": i for i, n in enumerate(state_names(sim.model.n_modes))}
        dq = [0.0] * len(own)
        for name in _OFFSETS:
            v = getattr(self, name)
            if name in own:
                dq[own[name]] = v
            elif v != 0.0:
                raise InputError("BladeSim", name, f"must be 0: the model has n_modes = {sim.model.n_modes} "
                                 f"(states {', '.join(n.split('.', 1)[1] for n in own)})")
        if any(dq):
            st = sim.get_state()
            st[2:] += dq
            sim.set_state(st)

    @staticmethod
    def _model_identity(sim) -> str:
        """A hash of what determines the dynamics: the model's data (the blade, n_modes, the options as the kernel
        sees them), the rotor speed, the induced-velocity model and its fixed value, the substep."""
        import numpy as np

        h = hashlib.sha256(f"BladeSim {_STATE_FORMAT}\0".encode())
        for a in sim.model.data:
            a = np.ascontiguousarray(a)
            h.update(repr((a.dtype.str, a.shape)).encode() + a.tobytes())
        h.update(repr((sim.model.options, float(sim.model.Omega), sim.induced, sim.max_substep, sim.linear,
                       sim.method, float(sim._nu) if sim.induced == "initial" else None)).encode())
        return h.hexdigest()

    def terminate(self):
        self._not_in("fmi2Terminate", _STEP)
        status = self._close_recording()
        self._phase = _TERMINATED
        self._inputs_settable = False
        return status

    def reset(self):
        """fmi2Reset: as after fmi2Instantiate (parameters and inputs at their start values), from any state."""
        self._close_recording()
        self._init_runtime()

    def free_instance(self):
        """fmi2FreeInstance (called by the patched wrapper): close the recording if the host did not terminate."""
        self._close_recording()

    @property
    def _in(self) -> dict:
        """The inputs by name (a copy)."""
        return {name: self._vals[_VAL_INDEX[name]] for name, *_ in _INPUTS}

    def _inputs(self) -> Inputs:
        return Inputs(*self._vals)

    def do_step(self, current_time, step_size):
        sim = self._sim
        if self._phase is not _STEP:
            self._not_in("fmi2DoStep", _STEP)
        if not (0.0 < step_size <= _MAX_STEP):
            raise FmuError(f"fmi2DoStep: communicationStepSize must lie in (0, {_MAX_STEP:g}] s, got {step_size!r}")
        t = sim.t
        if current_time != t and not abs(current_time - t) <= _TIME_TOLERANCE * (1.0 + abs(t)):
            raise FmuError(f"fmi2DoStep: currentCommunicationPoint {current_time!r} s is not the instance's time "
                           f"{t!r} s (a step must start where the last one ended, or at a restored FMU state)")
        n = step_size * self._substeps_per_s
        if n > _MAX_SUBSTEPS:
            self.log(f"fmi2DoStep: a step of {step_size:g} s takes {math.ceil(n)} internal substeps of at most "
                     f"max_substep_deg = {self.max_substep_deg:g} deg, more than the {_MAX_SUBSTEPS} allowed in "
                     f"one doStep: use steps of at most {_MAX_SUBSTEPS / self._substeps_per_s:.6g} s",
                     Fmi2Status.discard)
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
            self.log(f"fmi2DoStep: step at t = {current_time:g} s refused: {e}", Fmi2Status.discard)
            return False
        except SimulationDiverged as e:
            self.log(f"fmi2DoStep: {e}", Fmi2Status.discard)
            return False
        self._out_cache = out.values.tolist()
        if self._sink is not None:
            if sim.t > self._rec_last_t:
                self._rec_last_t = sim.t
                self._rows.append(self._row())
            if self._rows and self._rows[-1][0] - self._rows[0][0] >= 0.5:  # a batch every half second
                return self._flush_recording()
        return True

    def _output(self, name: str) -> float:
        return float(self._outputs_list()[OUTPUT_NAMES.index(name)])

    # --- recording through blade_sim's Sink interface (the MCAP sink of viewers/, carried in the resources) ---
    def _recording_name(self) -> str:
        return f"recording (valueReference {self._param_vr['recording']}) {str(self.recording)!r}"

    def _open_recording(self, sc, model, sim):
        from blade_sim.sinks import run_info
        from viewers.mcap_sink import McapSink

        path = os.path.realpath(str(self.recording))
        owner = _OPEN_RECORDINGS.get(path)
        if owner is not None:
            raise InputError("BladeSim", "recording", f"{str(self.recording)!r}: instance {owner!r} of this process "
                             "records to that file")
        sink = McapSink(str(self.recording))
        try:
            sink.open(run_info(sc, model))
        except Exception as e:  # noqa: BLE001 - the Foxglove SDK's errors, the OS's
            try:
                sink.close()
            except Exception:  # noqa: BLE001, S110 - what is closed stays closed
                pass
            raise InputError("BladeSim", "recording", f"{str(self.recording)!r}: cannot be written: "
                             f"{type(e).__name__}: {e}") from None
        _OPEN_RECORDINGS[path] = self.instance_name
        self._sink, self._recording_path = sink, path
        self._rows = [(sim.t, sim.psi, sim.outputs.values.copy(), sim.q, sim.inputs.vector(0.0)[:-1])]
        self._rec_last_t = sim.t

    def _row(self):
        sim = self._sim
        return (sim.t, sim.psi, sim.outputs.values.copy(), sim.q, sim.inputs.vector(0.0)[:-1])

    def _flush_recording(self):
        """Write the buffered samples; a failure stops the recording (one warning naming the file, what was
        written closed so that it reads back) and the step still succeeds: fmi2Warning."""
        if self._sink is None or not self._rows:
            return True
        import numpy as np

        from blade_sim.sinks import SampleBatch

        rows, self._rows = self._rows, []
        try:
            t, psi, o, q, u = zip(*rows)
            self._sink.write(SampleBatch(t=np.array(t), psi=np.array(psi), outputs=np.array(o), states=np.array(q),
                                         inputs=np.array(u)))
        except Exception as e:  # noqa: BLE001 - a full disk (OSError), the SDK's errors
            self._stop_recording(f"writing the samples from t = {rows[0][0]:.6g} s failed ({type(e).__name__}: {e})")
            return _WARNING
        return True

    def _stop_recording(self, why: str) -> None:
        sink, self._sink, self._rows = self._sink, None, []
        if self._recording_path is not None:
            _OPEN_RECORDINGS.pop(self._recording_path, None)
            self._recording_path = None
        closed = ""
        try:
            sink.close()
        except Exception as e:  # noqa: BLE001
            closed = f"; closing it failed too ({type(e).__name__}: {e})"
        self.log(f"{self._recording_name()}: {why}: recording stopped, the file holds the samples written before"
                 f"{closed}; the simulation goes on", Fmi2Status.warning)

    def _close_recording(self):
        """Flush and close the recording (if any): None, or fmi2Warning if that failed (logged)."""
        if self._sink is None:
            return None
        status = self._flush_recording()
        if self._sink is None:
            return status
        sink, self._sink = self._sink, None
        _OPEN_RECORDINGS.pop(self._recording_path, None)
        self._recording_path = None
        try:
            sink.close()
        except Exception as e:  # noqa: BLE001
            self.log(f"{self._recording_name()}: closing the file failed ({type(e).__name__}: {e}); it reads back "
                     "up to its last complete chunk", Fmi2Status.warning)
            return _WARNING
        return None

    # --- FMU state: the full numeric state, not only the registered variables ---
    def _get_fmu_state(self):
        sim = self._sim
        params = {n: getattr(self, n) for n in _PARAM_TYPES}
        if sim is None:
            return _FmuState(self._identity, self._phase, params, list(self._vals), None, None)
        return _FmuState(self._identity, self._phase, params, list(self._vals), sim.get_state().tolist(),
                         sim.inputs.vector(0.0).tolist())

    def _set_fmu_state(self, state):
        if type(state) is not _FmuState:
            raise FmuError("fmi2SetFMUstate: not an FMU state of BladeSim")
        if self._phase == _TERMINATED:
            raise FmuError("fmi2SetFMUstate: the instance is terminated (fmi2Reset first)")
        if state.identity != self._identity:
            raise FmuError("fmi2SetFMUstate: " + self._identity_mismatch(state.identity))
        if state.sim is None:  # before initialization: the parameters and inputs
            for name, value in state.params.items():
                setattr(self, name, value)
            self._phase = state.phase
        else:
            import numpy as np

            from blade_sim.model import Inputs as _I

            self._sim.inputs = _I(*state.sim_inputs[:len(INPUT_NAMES)])
            self._sim.set_state(np.array(state.sim, dtype=float))
            if self._sink is not None and self._sim.t <= self._rec_last_t:
                self.log(f"{self._recording_name()}: the FMU state set moves the time back from "
                         f"{self._rec_last_t:.6g} s to {self._sim.t:.6g} s: the recording goes on from "
                         f"t > {self._rec_last_t:.6g} s", Fmi2Status.warning)
        self._vals[:] = state.vals
        self._out_cache = None

    def _identity_mismatch(self, identity) -> str:
        if self._identity is None:
            return "the FMU state is of an initialized instance, this one is not initialized"
        if identity is None:
            return "the FMU state was taken before initialization, this instance is initialized"
        return (f"the FMU state is of another model (identity {str(identity)[:16]}..., this instance's "
                f"{self._identity[:16]}...: another blade, n_modes or options); nothing set")

    def _fmu_state_to_bytes(self, state):
        """The serialized state: a magic line, the SHA-256 of the payload, the payload (JSON: format version,
        model identity, phase, parameters, inputs, simulator state)."""
        if type(state) is not _FmuState:
            raise FmuError("fmi2SerializeFMUstate: not an FMU state of BladeSim")
        payload = json.dumps({"format": _STATE_FORMAT, "model": "BladeSim", "identity": state.identity,
                              "phase": state.phase, "params": state.params,
                              "inputs": dict(zip(INPUT_NAMES, state.vals)), "sim": state.sim,
                              "sim_inputs": state.sim_inputs}, separators=(",", ":")).encode()
        return _STATE_MAGIC + hashlib.sha256(payload).digest() + payload

    def _fmu_state_from_bytes(self, data):
        """The state of serialized bytes, checked (format, checksum, this instance's model, every value); anything
        else raises FmuError (fmi2Error) and nothing changes."""
        what = "fmi2DeSerializeFMUstate: "
        if not isinstance(data, bytes) or not data.startswith(_STATE_MAGIC):
            raise FmuError(what + "not a serialized BladeSim FMU state (no 'BladeSim FMU state' header)")
        if len(data) > _STATE_MAX_BYTES:
            raise FmuError(what + f"{len(data)} bytes, more than a state can have ({_STATE_MAX_BYTES})")
        n = len(_STATE_MAGIC)
        digest, payload = data[n:n + 32], data[n + 32:]
        if len(digest) < 32 or hashlib.sha256(payload).digest() != digest:
            raise FmuError(what + "the checksum does not match: the state is damaged or truncated")
        try:
            st = json.loads(payload.decode("utf-8"))
        except (ValueError, RecursionError) as e:
            raise FmuError(what + f"the payload is not a state ({type(e).__name__})") from None
        keys = {"format", "model", "identity", "phase", "params", "inputs", "sim", "sim_inputs"}
        if type(st) is not dict or set(st) != keys:  # noqa: E721
            raise FmuError(what + "the payload is not a state (its fields: " + ", ".join(sorted(keys)) + ")")
        if st["format"] != _STATE_FORMAT or st["model"] != "BladeSim":
            raise FmuError(what + f"state format {st['format']!r} of {st['model']!r}; this FMU reads format "
                           f"{_STATE_FORMAT} of BladeSim")
        if st["identity"] != self._identity:
            raise FmuError(what + self._identity_mismatch(st["identity"]))
        phases = (_STEP, _TERMINATED) if self._identity is not None else (_INSTANTIATED, _INIT)
        if st["phase"] not in phases:
            raise FmuError(what + f"phase {st['phase']!r} is not one of {', '.join(phases)}")
        params = st["params"]
        if type(params) is not dict or set(params) != set(_PARAM_TYPES) or any(  # noqa: E721
                type(params[k]) is not (float if t is float else t) and not (t is float and type(params[k]) is int)
                for k, t in _PARAM_TYPES.items()):
            raise FmuError(what + "the parameters are not BladeSim's")
        inputs = st["inputs"]
        if type(inputs) is not dict or set(inputs) != set(INPUT_NAMES) or any(  # noqa: E721
                type(v) is not float for v in inputs.values()):
            raise FmuError(what + "the inputs are not BladeSim's " + ", ".join(INPUT_NAMES) + " as numbers")
        if self._identity is None:
            if st["sim"] is not None or st["sim_inputs"] is not None:
                raise FmuError(what + "a state before initialization has no simulator state")
        else:
            n_state = self._sim.get_state().size
            if not _finite_floats(st["sim"], n_state):
                raise FmuError(what + f"the simulator state must be {n_state} finite numbers (t, psi, q)")
            if not _finite_floats(st["sim_inputs"], len(INPUT_NAMES) + 1):
                raise FmuError(what + f"the simulator inputs must be {len(INPUT_NAMES) + 1} finite numbers")
        return _FmuState(st["identity"], st["phase"], {k: _PARAM_TYPES[k](v) for k, v in params.items()},
                         [inputs[n] for n in INPUT_NAMES], st["sim"], st["sim_inputs"])

    # --- model structure: dependencies and initial unknowns (pythonfmu writes neither) ---
    def to_xml(self, model_options=dict()):  # noqa: B006 - pythonfmu's signature, passed on unchanged
        from xml.etree.ElementTree import Element

        root = super().to_xml(model_options)
        # units (pythonfmu's Real takes none): the unit attribute of each Real and the UnitDefinitions it needs
        for sv in root.find("ModelVariables"):
            unit = self._units.get(sv.get("name"))
            if unit and unit != "1":
                sv.find("Real").set("unit", unit)
            if sv.get("name") in _INPUT_LIMITS and sv.get("causality") == "input":  # the signals table's range
                lo, hi = _INPUT_LIMITS[sv.get("name")]
                sv.find("Real").set("min", repr(float(lo)))
                sv.find("Real").set("max", repr(float(hi)))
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
