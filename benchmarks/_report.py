"""What the benchmarks share: the JSON report of their figures, and the few library calls that are not public API.

Report: every benchmark prints its figures and also writes them to a JSON file (``benchmarks/results/<bench>-
<short commit of the library>[-dirty]-<time>.json`` by default, ``--json PATH`` to choose, ``--no-json`` for none)
with the commit of the library it measured and of the benchmark scripts (and whether their trees had uncommitted
changes), the versions of Python, numpy, scipy, numba and blade_sim (and of rerun-sdk, mcap, fmpy, ... when
installed), the CPU model, the core count and the load average. ``benchmarks/compare.py`` compares two reports.

The library measured is the ``blade_sim`` that Python imports: ``PYTHONPATH=<checkout> python benchmarks/bench_x.py``
measures another checkout with these scripts (``benchmarks/run_side_by_side.sh``). The scripts therefore call the
library's public API (``blade_sim.scenario``, ``blade_sim.simulate``, ``blade_sim.stability``, ``blade_sim.sweep``,
``blade_sim.modes``, ``viewers``, ``fmu.build``) and take everything else from the shims at the end of this module,
which try the new module name first and the old one second.

This module imports nothing of the library at import time (``bench_fmu``'s child process must import blade_sim
only through the FMU).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
import tomllib
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent
RESULTS = BENCH_DIR / "results"
SCHEMA = 1  # the layout of the JSON report


# --- the report ---

def parse(ap, argv):
    """The benchmark's arguments, with the options every benchmark takes for its report; the library made
    importable (``ensure_importable``)."""
    ap.add_argument("--json", metavar="PATH", help="write the figures to PATH (default: benchmarks/results/<bench>-"
                    "<commit>-<time>.json)")
    ap.add_argument("--no-json", action="store_true", help="print only, write no JSON report")
    a = ap.parse_args(argv)
    ensure_importable()
    return a


class Report:
    """The figures of one benchmark run: ``figure(name, value, unit, better)`` for each number printed (better:
    "lower", "higher" or None for a figure that is not a cost, e.g. an error or a count), ``note(name, value)`` for
    anything else worth keeping (a backend, a setting); ``write()`` at the end, or use the report as a context
    manager (``with Report(...) as rep:``), which writes it also when the benchmark fails part-way."""

    def __init__(self, bench: str, args=None, options: dict | None = None):
        self.bench = bench
        self.args = args
        self.options = dict(options or {})
        self.figures: dict[str, dict] = {}
        self.notes: dict[str, object] = {}
        self.t0 = time.time()
        self.load0 = _loadavg()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        """Write the report also when the benchmark fails part-way (the figures so far, and the error)."""
        if exc_type is not None:
            self.note("error", f"{exc_type.__name__}: {exc}")
        self.write()
        return False

    def figure(self, name: str, value, unit: str, better: str | None = "lower") -> None:
        if better not in ("lower", "higher", None):
            raise ValueError(f"better must be 'lower', 'higher' or None, got {better!r}")
        v = None if value is None else float(value)
        self.figures[name] = {"value": v, "unit": unit, "better": better}

    def note(self, name: str, value) -> None:
        self.notes[name] = value

    def data(self) -> dict:
        lib = library_checkout()
        return {
            "schema": SCHEMA,
            "bench": self.bench,
            "argv": sys.argv[1:],
            "options": self.options,
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(self.t0)),
            "seconds": round(time.time() - self.t0, 3),
            "library": {"path": str(lib) if lib else None, **git_state(lib), "foreign_modules": foreign_modules(lib)},
            "benchmarks": {"path": str(BENCH_DIR.parent), **git_state(BENCH_DIR.parent)},
            "versions": versions(),
            "machine": {**machine(), "loadavg_start": self.load0, "loadavg_end": _loadavg()},
            "figures": self.figures,
            "notes": self.notes,
        }

    def write(self) -> Path | None:
        """Write the report (unless ``--no-json``) and print where; returns the path."""
        if self.args is not None and getattr(self.args, "no_json", False):
            return None
        d = self.data()
        path = getattr(self.args, "json", None) if self.args is not None else None
        if path:
            path = Path(path)
        else:
            c = d["library"].get("commit") or "nogit"
            tag = c[:10] + ("-dirty" if d["library"].get("dirty") else "")
            path = RESULTS / f"{self.bench}-{tag}-{time.strftime('%Y%m%d-%H%M%S', time.localtime(self.t0))}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(d, indent=1, default=str) + "\n", encoding="utf-8")
        print(f"(figures written to {path})")
        return path


def timed(f, repeats: int) -> tuple[float, float]:
    """(least, median) wall time in s of ``repeats`` calls of f()."""
    import statistics

    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return min(ts), statistics.median(ts)


def _loadavg():
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def library_checkout() -> Path | None:
    """The folder that holds the imported blade_sim package (a checkout, or site-packages)."""
    try:
        import blade_sim
    except ImportError:
        return None
    return Path(blade_sim.__file__).resolve().parent.parent


def foreign_modules(lib: Path | None) -> list[str]:
    """Modules of the product's packages loaded from outside the measured checkout (should be none)."""
    if lib is None:
        return []
    out = []
    for name, m in list(sys.modules.items()):
        f = getattr(m, "__file__", None)
        if name.split(".")[0] in ("blade_sim", "viewers", "fmu") and f and not Path(f).resolve().is_relative_to(lib):
            out.append(name)
    return sorted(out)


def git_state(path: Path | None) -> dict:
    """{"commit", "dirty" (tracked files changed), "changed" (their count)} of the git tree at path, or Nones."""
    out = {"commit": None, "dirty": None, "changed": None}
    if path is None:
        return out
    try:
        c = subprocess.run(["git", "-C", str(path), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=30)
        if c.returncode != 0:
            return out
        s = subprocess.run(["git", "-C", str(path), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return out
    changed = [ln for ln in s.stdout.splitlines() if ln.strip()]
    return {"commit": c.stdout.strip(), "dirty": bool(changed), "changed": len(changed)}


def versions() -> dict:
    """Python, numpy, scipy, numba, blade_sim as imported; the other packages the benchmarks touch as installed."""
    v = {"python": platform.python_version()}
    for mod in ("numpy", "scipy", "numba", "blade_sim"):
        try:
            v[mod] = getattr(__import__(mod), "__version__", "?")
        except ImportError:
            v[mod] = None
    from importlib.metadata import PackageNotFoundError, version

    for dist in ("rerun-sdk", "mcap", "zstandard", "pyarrow", "fmpy", "pythonfmu"):
        try:
            v[dist] = version(dist)
        except PackageNotFoundError:
            pass
    return v


def machine() -> dict:
    model = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = None
    return {"cpu": model or platform.processor() or None, "cores": os.cpu_count(), "usable_cores": usable,
            "platform": platform.platform()}


# --- the library under test ---

def ensure_importable() -> None:
    """Let a script run from an uninstalled checkout: its own checkout's packages are used when no blade_sim is
    importable otherwise (an installed or PYTHONPATH one comes first)."""
    import importlib.util

    if importlib.util.find_spec("blade_sim") is None:
        sys.path.insert(1, str(BENCH_DIR.parent))


def scenario_path(name: str = "mod0_rated") -> Path:
    """``scenarios/<name>.toml`` of the checkout whose library is measured (its scenario format), else of these
    scripts' checkout."""
    lib = library_checkout()
    for root in ([lib] if lib else []) + [BENCH_DIR.parent]:
        p = root / "scenarios" / f"{name}.toml"
        if p.is_file():
            return p
    raise FileNotFoundError(f"scenarios/{name}.toml")


def load_scenario_with(path: Path, changes: dict | None = None):
    """The scenario file at ``path`` with ``{table: {key: value}}`` changed (through the file format, the most
    stable interface: ``blade_sim.scenario.scenario_from_dict``)."""
    from blade_sim.scenario import load_scenario, scenario_from_dict

    if not changes:
        return load_scenario(path)
    text = Path(path).read_text(encoding="utf-8")
    data = tomllib.loads(text)
    for table, kv in changes.items():
        if table == "":
            data.update(kv)
        else:
            data.setdefault(table, {}).update(kv)
    return scenario_from_dict(data, str(path), text, Path(path).parent)


def SerialExecutor():
    """The sweep's executor that runs each call at once in this process (``blade_sim.sweep.SerialExecutor``; the
    private ``_Serial`` of older checkouts)."""
    from blade_sim import sweep

    return (getattr(sweep, "SerialExecutor", None) or sweep._Serial)()


# --- shims: names that are not public API, or that are being renamed (new name first, old name second) ---

def _in_library(mod: str) -> bool:
    """Whether module ``mod`` (e.g. "blade_sim.model.kernel") is a file of the package being measured, without
    importing it. An import of a name the measured checkout does not have could otherwise be served from another
    checkout: an editable install's finder (setuptools) maps every name under its packages to its own tree."""
    import importlib

    top, *rest = mod.split(".")
    try:
        pkg = importlib.import_module(top)
    except ImportError:
        return False
    base = Path(getattr(pkg, "__file__", "") or "").parent
    if not rest:
        return True
    p = base.joinpath(*rest)
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _first(*candidates):
    """The first (module, attribute) of candidates that the measured checkout has, or None."""
    import importlib

    for mod, attr in candidates:
        if not _in_library(mod):
            continue
        try:
            m = importlib.import_module(mod)
        except ImportError:
            continue
        if attr is None:
            return m
        if hasattr(m, attr):
            return getattr(m, attr)
    return None


def rotor_speed(sc) -> float:
    """Omega of a scenario, rad/s."""
    v = getattr(sc, "rotor_speed", None)
    return float(v if v is not None else sc.turbine.Omega)


def kernel_backend() -> str:
    """"numba" or "python": how the model's kernels run."""
    return _first(("blade_sim.model", "BACKEND"), ("blade_sim.equations", "KERNEL_BACKEND")) or "?"


def rhs_kernel_call(sim):
    """A callable that evaluates the compiled right-hand side once at the simulator's state and inputs, directly
    (no Python around it), or None when this library does not expose it."""
    import numpy as np

    k = _first(("blade_sim.model.kernel", "rhs"), ("blade_sim.equations", "_kernel_jit"))
    if k is None:
        return None
    q = np.ascontiguousarray(sim.q)
    u = sim.inputs.vector(0.0)
    data = sim.model.data
    try:
        k(0.1, q, u, 1.0, data)
    except Exception:  # noqa: BLE001 - another signature: no such figure for this library
        return None
    return lambda: k(0.1, q, u, 1.0, data)


def periodic():
    """The module of the periodic solution and the Floquet pair (``MAGNUS_STEPS``, ``floquet_pair``)."""
    m = _first(("blade_sim.periodic", None), ("blade_sim.equilibrium", None))
    if m is None:
        raise ImportError("neither blade_sim.periodic nor blade_sim.equilibrium")
    return m


def trimmed_point(sc, sim):
    """(trim(V) -> theta_GS, inputs(V, theta_GS) -> the simulator's Inputs at that operating point with its
    induced velocity) for the scenario's blade and turbine."""
    from dataclasses import replace

    trim = _first(("blade_sim.trim", "trim"))
    m = sim.model
    rotor = m.rigid_rotor
    inp = sim.inputs

    def theta(V):
        return trim(sc.blade, V, turbine=sc.turbine, rotor=rotor).theta_GS

    def inputs(V, th):
        return replace(inp, V0=V, theta_GS=th, nu=m.operating_point(V, th).nu)

    return theta, inputs


def run_info(sc, model):
    f = _first(("blade_sim.sinks", "run_info"))
    return f(sc, model)


def memory_sink():
    return _first(("blade_sim.sinks", "MemorySink"))()


def build_fmu(dest):
    f = _first(("fmu.build", "build_fmu"))
    return f(dest)


FMU_DEFAULT_SCENARIO = {"blade": "builtin:mod0", "rotor": {"precone_deg": 7.0}, "model": {"x_A_over_l": 0.001},
                        "tower_shadow": {"amplitude": 0.3}, "operating": {"V0": 7.96}}


def fmu_like_simulator(use_numba: bool = True):
    """The simulator BladeSim.fmu runs with its default parameters (built-in Mod-0, precone 7 deg, A = 0.3, x_A/l =
    0.001, start on the periodic solution, induced velocity fixed at the start operating point), ready to step
    (``step_values``); V0 = 7.96 m/s at the start, as bench_fmu's inputs."""
    from blade_sim.scenario import scenario_from_dict
    from blade_sim.simulate import simulator_for

    sc = scenario_from_dict(FMU_DEFAULT_SCENARIO, "bench (BladeSim.fmu defaults)")
    try:  # the FMU's induced = "initial": the start operating point's induced velocity, kept
        sim = simulator_for(sc, jit=use_numba, induced="initial")
    except TypeError:  # a simulator_for without the induced keyword: the same, set after construction
        sim = simulator_for(sc, jit=use_numba)
        sim.induced = "initial"
    sim.prepare()
    return sim
