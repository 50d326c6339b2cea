"""Build BladeSim.fmu: the pythonfmu slave ``fmu/blade_sim_fmu.py`` with the ``blade_sim`` package and the slave's
start values (``fmu/defaults.toml``) in its resources.

A host needs a Python 3.11+ with numpy and scipy (and pythonfmu's runtime library, which the FMU carries); numba
is optional (parameter use_numba, true by default: the kernels are compiled once per machine and build into the
per-user cache, see fmu/blade_sim_fmu.py; ``warm_cache`` does that at build time). The model description is patched
by the slave itself (output dependencies, InitialUnknowns) and carries canGetAndSetFMUstate = true.

The FMU's binary is not pythonfmu's prebuilt export wrapper but ours: its C++ sources with our patch
(``fmu/pythonfmu_export``, see its PATCH.md and fmu/host/README.md), compiled here with the host's C++ compiler
(``$CXX`` or g++) against this Python's headers and stable ABI, once per content (kept in the kernel cache's
folder). pythonfmu's wrapper turns every Python exception into fmi2Fatal and then uses freed objects; the patched
one returns fmi2Error (or the status the slave gives) and keeps the instance. Only ``binaries/linux64`` is
carried: pythonfmu's win64 DLL is the unpatched wrapper and is left out.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

__all__ = ["build_fmu", "warm_cache", "build_export_wrapper", "SLAVE", "EXPORT_SOURCES"]

SLAVE = Path(__file__).with_name("blade_sim_fmu.py")
DEFAULTS_FILE = Path(__file__).with_name("defaults.toml")  # the slave's start values, beside it in the resources
EXPORT_SOURCES = Path(__file__).with_name("pythonfmu_export") / "src"  # pythonfmu 0.7.0's wrapper, patched
_PY_LIMITED_API = "0x030B0000"  # the stable ABI of Python 3.11, the oldest the FMU supports


def _export_files() -> list[Path]:
    return sorted(p for p in EXPORT_SOURCES.rglob("*") if p.suffix in (".cpp", ".hpp", ".h"))


def build_export_wrapper(out_dir: str | Path | None = None) -> Path:
    """Compile the patched export wrapper (``fmu/pythonfmu_export/src``) into a shared library and return its path.

    Compiled once per content (the sources, the compiler, the Python headers): the library is kept under the
    kernel cache's folder (``BLADE_SIM_CACHE_DIR``, ...; fmu/blade_sim_fmu.py) or in ``out_dir``. Needs a C++17
    compiler (``$CXX``, default g++); raises RuntimeError with the compiler's message otherwise."""
    cxx = os.environ.get("CXX", "g++")
    include = sysconfig.get_paths()["include"]
    flags = ["-std=c++17", "-O2", "-Wall", "-fPIC", "-shared", f"-DPy_LIMITED_API={_PY_LIMITED_API}"]
    h = hashlib.sha256()
    for p in _export_files():
        h.update(p.relative_to(EXPORT_SOURCES).as_posix().encode() + b"\0" + p.read_bytes())
    h.update(" ".join([cxx, include, *flags]).encode())
    if out_dir is None:
        from .blade_sim_fmu import cache_base

        out_dir = cache_base() / "pythonfmu-export"
    out = Path(out_dir) / f"pythonfmu-export-{h.hexdigest()[:20]}.so"
    if out.is_file():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    sources = [str(p) for p in _export_files() if p.suffix == ".cpp"]
    cmd = [cxx, *flags, "-I", str(EXPORT_SOURCES), "-I", include, *sources, "-o", str(tmp)]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise RuntimeError(f"compiling pythonfmu's patched export wrapper (fmu/pythonfmu_export) needs a C++17 "
                           f"compiler ({cxx}; set CXX): {e}") from None
    if r.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise RuntimeError(f"compiling pythonfmu's patched export wrapper failed ({' '.join(cmd)}):\n{r.stderr}")
    os.replace(tmp, out)
    return out


def _carry_patched_binary(fmu: Path, model_identifier: str = "BladeSim") -> None:
    """Rewrite the FMU with the patched wrapper as binaries/linux64/<id>.so and without pythonfmu's binaries."""
    if not sys.platform.startswith("linux"):
        raise RuntimeError("BladeSim.fmu is built on Linux (its binary: binaries/linux64)")
    lib = build_export_wrapper()
    tmp = fmu.with_name(f".{fmu.name}.tmp")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if item.filename.startswith("binaries/"):
                continue
            dst.writestr(item, src.read(item.filename))
        dst.write(lib, f"binaries/linux64/{model_identifier}.so")
    os.replace(tmp, fmu)


def build_fmu(dest: str | Path = "BladeSim.fmu") -> Path:
    """Write the FMU to ``dest`` (a .fmu file name or a folder) and return its path."""
    from pythonfmu.builder import FmuBuilder

    import blade_sim
    import viewers

    pkg = Path(blade_sim.__file__).parent
    dest = Path(dest)
    if dest.suffix != ".fmu":
        dest = dest / "BladeSim.fmu"
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="bladesim_fmu_") as tmp:
        # a clean copy of the package: no caches, no compiled files
        ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc")
        # blade_sim, and for the optional recording parameter the MCAP sink (viewers/, only its MCAP modules are
        # used; its writer, foxglove-sdk, is compiled: the host's Python has it, as it has numpy)
        clean = [Path(tmp) / "blade_sim", Path(tmp) / "viewers"]
        shutil.copytree(pkg, clean[0], ignore=ignore)
        shutil.copytree(Path(viewers.__file__).parent, clean[1], ignore=ignore)
        out = FmuBuilder.build_FMU(SLAVE, dest=dest, project_files=[*clean, DEFAULTS_FILE],
                                   canGetAndSetFMUstate=True, canSerializeFMUstate=True)
    _carry_patched_binary(Path(out))
    return Path(out)


def warm_cache(fmu: str | Path) -> str:
    """Instantiate and initialize the FMU once with its default parameters in a fresh interpreter (one that has not
    imported blade_sim, as a host), so that its copy of blade_sim and numba's compiled kernels are in this user's
    cache; returns the cached package folder."""
    code = f"""
import os
from fmpy import simulate_fmu
simulate_fmu({str(Path(fmu).resolve())!r}, stop_time=0.02, step_size=0.01, output=['hub_FZ'])
import blade_sim
print(os.path.dirname(os.path.dirname(blade_sim.__file__)), flush=True)
os._exit(0)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tempfile.gettempdir())
    if r.returncode != 0:
        raise RuntimeError(f"warming the kernel cache failed: {r.stderr.strip().splitlines()[-1:]}")
    return r.stdout.strip().splitlines()[-1]
