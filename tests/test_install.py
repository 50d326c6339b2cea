"""The package as the README installs it: ``pip install <checkout>`` (not editable) into a fresh venv, then
``blade-sim run`` on the co-simulation scenario from a folder outside the checkout, which needs every package
datum the C FMUs' build and BladeSim.fmu use (sources, model descriptions, headers, the FMU's defaults)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# what the copy of the checkout leaves out: version control, environments, build products, outputs
_NOT_SOURCES = shutil.ignore_patterns(".git", ".venv*", "build", "dist", "*.egg-info", "__pycache__", ".*_cache",
                                      "out", "*.whl", "*.fmu", "*.ssp", "*.rrd", "*.mcap")


def _run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=1800, **kw)


@pytest.mark.slow
def test_installed_package_runs_the_cosimulation_scenario_from_another_folder(tmp_path):
    # setuptools builds in the source folder (build/, *.egg-info) and packages what is left in build/ from earlier
    # builds: the checkout is installed from a copy of its sources, so that it stays as it is
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=_NOT_SOURCES)
    venv = tmp_path / "venv"
    r = _run([sys.executable, "-m", "venv", venv])
    assert r.returncode == 0, r.stderr
    bin_dir = venv / "bin"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env.update(VIRTUAL_ENV=str(venv), PATH=f"{bin_dir}{os.pathsep}{env.get('PATH', '')}")  # as its activate does
    r = _run([bin_dir / "python", "-m", "pip", "install", "-q", src], env=env, cwd=tmp_path)  # pip's cache, PyPI
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    r = _run([bin_dir / "python", "-c", "import blade_sim, fmu, viewers; "
              "print(blade_sim.__file__, fmu.__file__, viewers.__file__)"], env=env, cwd=elsewhere)
    assert r.returncode == 0, r.stderr
    assert all(Path(f).is_relative_to(venv) for f in r.stdout.split()), r.stdout  # the installed packages

    out = tmp_path / "out"
    r = _run([bin_dir / "blade-sim", "run", ROOT / "scenarios" / "mod0_rotor_cosim.toml", "--out-dir", out,
              "--revs", "0.5"], env=env, cwd=elsewhere)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    name = "mod0_rotor_cosim"
    for suffix in ("_cosim.csv", "_b1.mcap", "_b2.mcap", "_b1.rrd", "_b2.rrd", "_summary.txt"):
        assert (out / f"{name}{suffix}").stat().st_size > 0, suffix
    summary = (out / f"{name}_summary.txt").read_text()
    assert "b1: 76 samples" in summary and "b2: 76 samples" in summary, summary  # 0.75 s at 10 ms, with the start
    assert len((out / f"{name}_cosim.csv").read_text().splitlines()) == 77  # the header and 76 rows
    assert not list(elsewhere.iterdir())  # nothing written to the working folder
