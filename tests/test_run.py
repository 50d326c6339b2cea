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


@pytest.mark.filterwarnings("ignore:.*linear-lift range:RuntimeWarning")  # the simulator's, at high wind
@pytest.mark.parametrize("name, beyond", [("mod0_high_wind", True), ("mod0_rated", False)])
def test_run_summary_gives_the_angle_of_attack_and_the_span_beyond_the_linear_range(tmp_path, cli, name, beyond):
    """The run's summary (printed and in <name>_summary.txt) has the line of blade_sim.operating.lift_range: the
    numbers of ``blade-sim stability --json`` for the same scenario."""
    import json

    scenario = ROOT / "scenarios" / f"{name}.toml"
    rc, out, err = cli("run", scenario, "--out-dir", tmp_path, "--revs", "0.1", "--no-rrd", "--no-mcap")
    assert rc == 0, err
    summary = (tmp_path / f"{name}_summary.txt").read_text()
    rc, js, err = cli("stability", scenario, "--json", "--linear-only")
    d = json.loads(js)
    line = (f"max |alpha| {d['alpha_max_deg']:.2f} deg", f"{100 * d['span_fraction_beyond_linear']:.1f} % of the span "
            "beyond +-10 deg")
    for text in (out, summary):
        assert all(s in text for s in line), text
        assert ("beyond the linear-lift range" in text) == beyond
    assert (d["alpha_max_deg"] > 10.0) == beyond and (d["span_fraction_beyond_linear"] > 0) == beyond
