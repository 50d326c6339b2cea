"""blade-sim run: a standalone scenario writes .rrd, .mcap, a table and a summary (the command's smoke test, in a
fresh process); the co-simulation scenario records both blade FMUs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mcap")
pytest.importorskip("rerun")

ROOT = Path(__file__).resolve().parents[1]


def blade_sim(*args):
    return subprocess.run([sys.executable, "-m", "blade_sim", *args], capture_output=True, text=True, timeout=600)


def test_run_writes_recordings_table_and_summary(tmp_path):
    r = blade_sim("run", str(ROOT / "scenarios" / "mod0_full_shadow.toml"), "--out-dir", str(tmp_path), "--revs", "1")
    assert r.returncode == 0, r.stderr
    for suffix in (".rrd", ".mcap", "_outputs.csv", "_summary.txt"):
        assert (tmp_path / f"mod0_full_shadow{suffix}").stat().st_size > 100, suffix
    v = subprocess.run([str(Path(sys.executable).parent / "rerun"), "rrd", "verify",
                        str(tmp_path / "mod0_full_shadow.rrd")], capture_output=True, text=True, timeout=120)
    assert v.returncode == 0, v.stderr
    from viewers.mcap_reader import read_recording

    rec = read_recording(tmp_path / "mod0_full_shadow.mcap")
    assert rec.complete and len(rec.batch) == 361
    assert "cyclic root moments" in (tmp_path / "mod0_full_shadow_summary.txt").read_text()


def test_run_of_the_cosimulation_scenario_records_both_blades(cosim_scenario_run):
    """The co-simulation scenario run (tests/conftest.py: one revolution, in this process, on the session's SSP)."""
    from viewers.mcap_reader import read_recording

    out = cosim_scenario_run
    a = read_recording(out / "mod0_rotor_cosim_b1.mcap")
    b = read_recording(out / "mod0_rotor_cosim_b2.mcap")
    assert len(a.batch) == len(b.batch) == 151  # 1.5 s at 10 ms, with the start
    assert abs(b.batch.psi[0] - a.batch.psi[0] - 3.141592653589793) < 1e-12  # 180 deg apart
    assert (out / "mod0_rotor_cosim_b1.rrd").exists() and (out / "mod0_rotor_cosim_cosim.csv").exists()
    assert "b2: 151 samples" in (out / "mod0_rotor_cosim_summary.txt").read_text()
