"""Scenario files, the simulate command, and simulator behaviour that users rely on."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blade_sim.constants import PAPER
from blade_sim.errors import InputError
from blade_sim.scenario import load_scenario
from blade_sim.simulate import simulate_scenario, simulator_for

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "scenarios" / "mod0_rated.toml"


def test_default_scenario_is_the_papers_fig8_case():
    sc = load_scenario(DEFAULT)
    assert sc.blade.precone == pytest.approx(math.radians(7))
    assert sc.options.x_A == pytest.approx(0.001 * sc.blade.length)
    assert sc.inputs.V0 == pytest.approx(0.10 * PAPER.tip_speed)
    assert sc.inputs.theta_GS == 0.0 and sc.inputs.inclination == 0.0
    assert sc.options.shadow_half_width == pytest.approx(math.radians(15))
    assert sc.options.n_modes == 1


def test_periodic_response_settles():
    """From the Eq. 29 initial condition the nonlinear response repeats revolution after revolution."""
    sc = load_scenario(DEFAULT)
    res = simulate_scenario(sc, duration=3 * 2 * math.pi / PAPER.Omega, progress=False)
    n = 360
    for name in ("tip_flap", "tip_lag"):
        v = res[name]
        amp = v.max() - v.min()
        assert np.max(np.abs(v[2 * n:3 * n + 1] - v[n:2 * n + 1])) < 0.01 * amp, name


def test_cli_simulate_writes_table_and_plot(tmp_path):
    """The simulate command's smoke test, in a fresh process."""
    out, png = tmp_path / "o.csv", tmp_path / "r.png"
    res = subprocess.run([sys.executable, "-m", "blade_sim", "simulate", str(DEFAULT), "--revs", "2", "--out", str(out),
                          "--plot", str(png)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    head = out.read_text().splitlines()[0]
    assert head.startswith("t [s],tip_flap [m],tip_lag [m]")
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape == (721, 21)
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert "cyclic root moments" in res.stdout


BAD_SCENARIOS = [
    ('blade = "builtin:mod0"\n[operating]\nV0 = nan\n', "operating.V0", "finite"),
    ('blade = "builtin:mod0"\n[operating]\nV0 = 80.5\n', "operating.V0", "[0, 80]"),  # the input's range
    ('blade = "builtin:mod0"\n[operating]\nV0 = 8.0\nV0_over_tip_speed = 0.1\n', "operating.V0", "either"),
    ('blade = "builtin:mod0"\n[tower_shadow]\namplitude = 1.5\n', "tower_shadow.amplitude", "[0, 1]"),
    ('blade = "builtin:mod0"\n[model]\ndamping = [0.0, 2.0, 0.0]\n', "model.damping[1]", "[0, 1]"),
    ('blade = "builtin:mod0"\n[wind]\nshear_form = "log"\n', "wind.shear_form", "'taylor'"),
    ('blade = "builtin:mod0"\n[model]\nn_modes = 0\n', "model.n_modes", "[1, 10]"),
    ('blade = "builtin:mod0"\n[simulation]\nrevolutions = -1\n', "simulation.revolutions", "(0,"),
    ('blade = "builtin:mod0"\n[[gusts]]\namplitude = 1.0\n', "gusts[0].frequency_hz", "missing"),
    ('blade = "builtin:mod0"\n[[gusts]]\namplitude = 1.0\nfrequency_hz = 1\ndirection = [0, 0]\n',
     "gusts[0].direction", "3 numbers"),
    ('blade = "builtin:mod0"\n[operating]\nthrottle = 1\n', "operating.throttle", "unknown key"),
    ('blade = "builtin:mod0"\nexec = "import os"\n', "exec", "unknown key"),
    ('blade = "nope.toml"\n', "nope.toml", "no such file"),
]


@pytest.mark.parametrize("text, field, rule", BAD_SCENARIOS)
def test_bad_scenarios_give_one_clear_line(tmp_path, cli, text, field, rule):
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(InputError) as ei:
        load_scenario(p)
    msg = str(ei.value)
    assert field in msg and rule in msg and "\n" not in msg, msg
    rc, _, err = cli("simulate", p)
    assert rc == 2 and "Traceback" not in err and field in err


def test_gusts_and_shear_forms_change_the_response():
    sc = load_scenario(DEFAULT)
    from dataclasses import replace

    from blade_sim.model import Gust

    base = simulate_scenario(sc, duration=1.0, progress=False)
    g = replace(sc, options=replace(sc.options, gusts=(Gust(2.0, 2 * math.pi * 0.5, 0.0, (0, 0, 1)),)))
    gust = simulate_scenario(g, duration=1.0, progress=False)
    assert np.max(np.abs(gust["tip_flap"] - base["tip_flap"])) > 1e-3
    ex = replace(sc, options=replace(sc.options, shear_form="exact"))
    exact = simulate_scenario(ex, duration=1.0, progress=False)
    d = np.max(np.abs(exact["tip_flap"] - base["tip_flap"]))
    assert 0 < d < 0.1 * np.ptp(base["tip_flap"])  # the Taylor form is close to the power law, not equal


def test_warns_beyond_the_linear_lift_range():
    sc = load_scenario(DEFAULT)
    sim = simulator_for(sc)
    from dataclasses import replace

    with pytest.warns(RuntimeWarning, match="linear-lift range"):
        sim.step(0.01, replace(sim.inputs, V0=0.4 * PAPER.tip_speed))


@pytest.mark.parametrize("name", ["mod0_rated", "mod0_gust", "mod0_high_wind"])
def test_scenario_toml_round_trip(name):
    """scenario_toml writes scenario data back as TOML that reads to the same data and the same scenario."""
    import tomllib

    from blade_sim.scenario import scenario_from_dict, scenario_toml

    path = ROOT / "scenarios" / f"{name}.toml"
    data = tomllib.loads(path.read_text())
    text = scenario_toml(data)
    assert tomllib.loads(text) == data
    a = load_scenario(path)
    b = scenario_from_dict(tomllib.loads(text), "rt", text, path.parent)
    assert a.inputs == b.inputs and a.options == b.options and a.duration == b.duration


def test_a_diverging_run_keeps_its_samples(tmp_path, cli):
    """As scipy's solve_ivp result: a run that diverges returns what it computed before (status -1, a message naming
    the time and the DOF), recorded samples and sinks included; the command line writes that table and exits 1."""
    from blade_sim.errors import NumericalError
    from blade_sim.simulate import SimulationDiverged
    from blade_sim.sinks import MemorySink

    text = DEFAULT.read_text().replace("x_A_over_l = 0.001", "x_A_over_l = 0.1")  # torsion diverges in 13 revs
    text = text.replace("revolutions = 4 ", "revolutions = 40 ")
    assert text.count("0.1 ") and "revolutions = 40" in text
    path = tmp_path / "divergent.toml"
    path.write_text(text)
    sc = load_scenario(path)
    sink = MemorySink()
    res = simulate_scenario(sc, progress=False, sinks=(sink,))
    assert res.status == -1 and not res.success and "diverged" in res.message and "torsion" in res.message
    T = 2 * math.pi / sc.turbine.Omega
    assert 1 < len(res.t) < round(sc.duration / sc.output_dt) + 1  # some samples, not all
    assert np.all(np.isfinite(res.values)) and np.all(np.diff(res.t) > 0) and res.t[-1] < sc.duration
    assert sink.closed and sink.n == len(res.t) and np.array_equal(sink.cat("t"), res.t)
    assert issubclass(SimulationDiverged, NumericalError) and res.t[-1] > 0.1 * T
    out = tmp_path / "o.csv"
    code, _, err = cli("simulate", path, "--out", out)
    assert code == 1 and "diverged" in err and len(np.loadtxt(out, delimiter=",", skiprows=1)) == len(res.t)
