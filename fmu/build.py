"""Build BladeSim.fmu: the pythonfmu slave ``fmu/blade_sim_fmu.py`` with the ``blade_sim`` package and the slave's
start values (``fmu/defaults.toml``) in its resources.

A host needs a Python 3.11+ with numpy and scipy (and pythonfmu's runtime library, which the FMU carries); numba
is optional (parameter use_numba, true by default: the kernels are compiled once per machine and build into the
per-user cache, see fmu/blade_sim_fmu.py; ``warm_cache`` does that at build time). The model description is patched
by the slave itself (output dependencies, InitialUnknowns) and carries canGetAndSetFMUstate = true.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

__all__ = ["build_fmu", "warm_cache", "SLAVE"]

SLAVE = Path(__file__).with_name("blade_sim_fmu.py")
DEFAULTS_FILE = Path(__file__).with_name("defaults.toml")  # the slave's start values, beside it in the resources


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
                                   canGetAndSetFMUstate=True)
    return Path(out)


def warm_cache(fmu: str | Path) -> str:
    """Instantiate and initialize the FMU once with its default parameters in a fresh interpreter (one that has not
    imported blade_sim, as a host), so that its copy of blade_sim and numba's compiled kernels are in this user's
    cache; returns the cached package folder."""
    import subprocess
    import sys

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
