"""The tower sweep of ``blade-sim paper`` (blade_sim.rotor_report): the stiff tower's limit (the isolated blade, the
difference falling as the tower's compliance), the table's columns and the threshold read from them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from blade_sim import rotor_report as rr
from blade_sim.errors import InputError
from blade_sim.paper import case_text
from blade_sim.rotor import rotor_of_scenario
from blade_sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def scenario():
    return rr.rotor_case(case_text)


@pytest.fixture(scope="module")
def small(scenario):
    """Four tower frequencies at the scenario's 9000 kg: soft, at the lag resonance, above, stiff."""
    return rr.tower_sweep(scenario, (1.0, 4.0, 8.0, 16.0), (9000.0,))


def test_the_papers_rotor_is_mod0_rotor_tower(scenario):
    """The report's case is scenarios/mod0_rotor_tower.toml: the same blades, operating point and tower."""
    a, b = rotor_of_scenario(scenario), rotor_of_scenario(load_scenario(ROOT / "scenarios" / "mod0_rotor_tower.toml"))
    assert a.inputs == b.inputs and a.tower == b.tower and a.n_blades == b.n_blades == 2
    assert a.model.options == b.model.options and a.Omega == b.Omega
    np.testing.assert_array_equal(a.model.data.ma, b.model.data.ma)


def test_a_stiff_tower_gives_the_isolated_blade(scenario):
    """A tower far stiffer and heavier than the rotor: the isolated blade's lag and flap zeta (1e-6 relative). Above
    the blades' fixed-frame frequencies the difference is first order in the tower's compliance 1 / (m w^2):
    4 times smaller at twice the frequency, 2 times at twice the mass (to the next order, (5.3/47)^2 at 40 Hz)."""
    rigid = rr.tower_sweep(scenario, (30.0,), (1e9,))
    for c in ("dev_lag_L", "dev_lag_N", "dev_flap_L"):
        assert abs(rigid.col(c)[0]) < 1e-6, (c, rigid.col(c)[0])
    sw = rr.tower_sweep(scenario, (40.0, 80.0), (3000.0, 6000.0), linearized=False)
    for h in rr.HALVES:
        d = sw.col(f"{h}_lag_L") - sw.col("iso_lag_L")  # rows: 3000 kg at 40, 80 Hz; 6000 kg at 40, 80 Hz
        assert abs(d[0]) > 1e-5, h  # (the tower does couple)
        assert d[0] / d[1] == pytest.approx(4.0, rel=0.02), h
        assert d[1] / d[3] == pytest.approx(2.0, rel=0.01), h
    assert np.nanmax(sw.col("step_error")) < 1e-6


def test_the_table_and_its_threshold(small, scenario, tmp_path):
    """The CSV has the columns; the threshold is the frequency after the last point where either lag zeta is off by
    more than 10 % of the isolated one, computed here from the CSV's own columns."""
    path = small.write_csv(tmp_path / "t.csv")
    lines = path.read_text().splitlines()
    assert lines[0].split(",") == list(rr.COLUMNS) and len(lines) == 5
    t = np.loadtxt(path, delimiter=",", skiprows=1)
    col = {c: t[:, i] for i, c in enumerate(rr.COLUMNS)}
    iso = col["iso_lag_L"]
    dev = np.maximum(np.abs(col["sym_lag_L"] - iso), np.abs(col["antisym_lag_L"] - iso)) / np.abs(iso)
    np.testing.assert_allclose(np.abs(col["dev_lag_L"]), dev, rtol=1e-5)  # the CSV: 8 digits
    off = np.nonzero(dev > 0.10)[0]
    assert list(off) == [0, 1]  # the soft tower and the resonance; within 10 % at 8 and 16 Hz
    assert small.threshold(9000.0) == col["f_hz"][off[-1] + 1] == 8.0
    # the tower with the rotor's mass (1814 kg of blades): f sqrt(m / (m + M)) per rev
    M = 2 * scenario.blade.total_mass
    np.testing.assert_allclose(col["f_rotor_per_rev"], col["f_hz"] * np.sqrt(9000 / (9000 + M)) * 60 / 40, rtol=1e-6)
    for h in rr.HALVES:
        assert np.all((0 < col[f"{h}_lag_share"]) & (col[f"{h}_lag_share"] <= 1)), h


def test_threshold_edge_cases(small):
    """All within: the softest frequency; the stiffest off: nan; a missing point (no periodic solution) is off."""
    t = small.table.copy()
    i = rr.COLUMNS.index("dev_lag_L")
    for devs, expected in (([0.0, 0.05, -0.09, 0.01], 1.0), ([0.5, 0.0, 0.0, 0.2], math.nan),
                           ([0.0, math.nan, 0.0, 0.0], 8.0), ([0.0, 0.3, -0.11, 0.1], 16.0)):
        t[:, i] = devs
        got = rr.TowerSweep(t, small.isolated, small.Omega, small.rotor_mass).threshold(9000.0)
        assert got == expected or (math.isnan(expected) and math.isnan(got)), (devs, got)


def test_the_report_lines_and_figure(small, scenario, tmp_path):
    lines = "".join(rr.section_lines(small, scenario.tower, quick=True))
    assert lines.startswith("## The rotor on its tower\n") and "(rotor_tower_sweep.png)" in lines
    assert "from a tower of 8 Hz on" in lines and "quick mode" in lines
    assert rr.plot_tower_sweep(small, tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"


def test_a_scenario_without_a_tower():
    sc = load_scenario(ROOT / "scenarios" / "mod0_rated.toml")
    with pytest.raises(InputError) as e:
        rr.tower_sweep(sc, (2.0,), (9000.0,))
    msg = str(e.value)
    assert msg.startswith(f"{sc.source}: tower: ") and "\n" not in msg
