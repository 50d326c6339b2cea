"""Blade and scenario files: reading, the short form, and clear errors on bad input (library and CLI)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blade_sim.blade import BUILTIN_BLADES, load_blade
from blade_sim.errors import InputError

GOOD = """
[blade]
name = "t"
hub_offset = 1.0
precone_deg = 2.5

[stations]
r         = [0.0, 5.0, 10.0]
mass      = [60.0, 45.0, 30.0]
EI_flap   = [8e7, 3e7, 1e7]
EI_lag    = [3e8, 1e8, 5e7]
GJ        = [2e7, 1e7, 4e6]
k_m       = [0.3, 0.3, 0.3]
chord     = [1.5, 1.0, 0.6]
twist_deg = [10.0, 5.0, 0.0]
x_A       = [0.01, 0.01, 0.01]
"""

UNIFORM = """
[blade]
hub_offset = 0.0

[uniform]
length = 10.0
mass = 10.0
EI_flap = 1e6
EI_lag = 2e6
GJ = 1e5
k_m = 0.2
chord = 0.5
twist_deg = 0.0
"""


def write(tmp_path: Path, text: str, name: str = "b.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_good_file_reads_in_si(tmp_path):
    b = load_blade(write(tmp_path, GOOD))
    assert b.length == 10.0 and b.hub_offset == 1.0
    assert b.precone == pytest.approx(math.radians(2.5))
    np.testing.assert_allclose(b.twist, np.radians([10, 5, 0]))
    np.testing.assert_allclose(b.x_II, 0.0)  # optional, zero when absent
    assert b.total_mass == pytest.approx(0.5 * (60 + 45) * 5 + 0.5 * (45 + 30) * 5)
    assert b.at(np.array([2.5]))["mass"][0] == pytest.approx(52.5)


def test_uniform_short_form(tmp_path):
    b = load_blade(write(tmp_path, UNIFORM))
    assert b.length == 10.0 and np.all(b.mass == 10.0) and np.all(b.EI_lag == 2e6)


def test_builtin_mod0_reads():
    b = load_blade(BUILTIN_BLADES["mod0"])
    assert b.name == "mod0" and len(b.r) == 11


BAD = [
    # (text of GOOD, what it is replaced by, the field the message names, the rule it states)
    ("GJ        = [2e7, 1e7, 4e6]\n", "", "stations.GJ", "missing required field"),
    ("EI_flap   = [8e7, 3e7, 1e7]", "EI_flap   = [8e7, -3e7, 1e7]", "stations.EI_flap[1]", "must be > 0"),
    ("EI_lag    = [3e8, 1e8, 5e7]", "EI_lag    = [3e8, 0.0, 5e7]", "stations.EI_lag[1]", "must be > 0"),
    ("r         = [0.0, 5.0, 10.0]", "r         = [0.0, 7.0, 5.0]", "stations.r[2]", "strictly increasing"),
    ("mass      = [60.0, 45.0, 30.0]", 'mass      = [60.0, "heavy", 30.0]', "stations.mass[1]", "must be a number"),
    ("chord     = [1.5, 1.0, 0.6]", "chord     = 1.5", "stations.chord", "must be a list"),
    ("x_A       = [0.01, 0.01, 0.01]", "x_A       = [0.01, 0.01]", "stations.x_A", "must have 3 values"),
    ("0.01, 0.01]\n", "0.01, 0.01]\n\ncolour = [1, 2, 3]\n", "stations.colour", "unknown key"),
    ('name = "t"', 'name = "t"\ncolour = "red"', "blade.colour", "unknown key"),
    ("hub_offset = 1.0", "hub_offset = -1.0", "blade.hub_offset", ">= 0"),
    ("precone_deg = 2.5", "precone_deg = 45.0", "blade.precone_deg", "[-30, 30]"),
    ("precone_deg = 2.5", "precone_deg = true", "blade.precone_deg", "must be a number"),
    ("r         = [0.0, 5.0, 10.0]", "r         = [1.0, 5.0, 10.0]", "stations.r[0]", "must be 0"),
    ("[stations]", "[stations\n", "toml", "not valid TOML"),
    # the equations of motion have no tension-centre offset terms (Eqs. 2, 3, 5): x_II must be 0
    ("x_A       = [0.01, 0.01, 0.01]", "x_A       = [0.01, 0.01, 0.01]\nx_II      = [0.0, 0.02, 0.0]",
     "stations.x_II[1]", "must be 0: the equations of motion have no tension-centre offset terms"),
]


def bad_blade(tmp_path: Path, old: str, new: str) -> Path:
    """GOOD with one edit, written to a file."""
    assert GOOD.count(old) == 1
    return write(tmp_path, GOOD.replace(old, new))




@pytest.mark.parametrize("old, new, field, rule", BAD, ids=[f"{f}: {r}" for _, _, f, r in BAD])
def test_bad_blade_file_names_file_field_and_rule(tmp_path, old, new, field, rule):
    p = bad_blade(tmp_path, old, new)
    with pytest.raises(InputError) as ei:
        load_blade(p)
    msg = str(ei.value)
    assert str(p) in msg and field in msg and rule in msg, msg
    assert "\n" not in msg


def test_uniform_short_form_errors_name_its_table(tmp_path):
    p = write(tmp_path, UNIFORM.replace("GJ = 1e5", "GJ = -1e5"))
    with pytest.raises(InputError, match=r"uniform\.GJ: must be > 0"):
        load_blade(p)
    p = write(tmp_path, UNIFORM.replace("k_m = 0.2\n", ""))
    with pytest.raises(InputError, match=r"uniform\.k_m: missing required field"):
        load_blade(p)


def test_x_II_zero_is_accepted_in_both_forms(tmp_path):
    b = load_blade(write(tmp_path, GOOD.replace("x_A       = [0.01, 0.01, 0.01]",
                                                "x_A       = [0.01, 0.01, 0.01]\nx_II      = [0.0, 0.0, -0.0]")))
    np.testing.assert_array_equal(b.x_II, 0.0)
    b = load_blade(write(tmp_path, UNIFORM + "x_II = 0.0\n", "u.toml"))
    np.testing.assert_array_equal(b.x_II, 0.0)


def test_nonzero_x_II_in_the_short_form_names_its_table(tmp_path):
    p = write(tmp_path, UNIFORM + "x_II = 0.01\n")
    with pytest.raises(InputError, match=r"uniform\.x_II: must be 0: the equations of motion") as ei:
        load_blade(p)
    assert str(p) in str(ei.value)


def test_nonzero_x_II_in_code_is_a_value_error_not_an_input_error():
    """Misuse of the Python API (a Blade built in code) raises a plain ValueError, naming x_II; x_II = 0 builds."""
    from blade_sim.blade import uniform_blade

    kw = dict(length=10.0, mass=10.0, EI_flap=1e6, GJ=1e5, k_m=0.2, chord=0.5)
    assert np.all(uniform_blade(**kw, x_II=0.0).x_II == 0.0)
    with pytest.raises(ValueError, match=r"x_II\[0\] = 0\.01: must be 0") as ei:
        uniform_blade(**kw, x_II=0.01)
    assert not isinstance(ei.value, InputError)
    mod0 = load_blade(BUILTIN_BLADES["mod0"])
    with pytest.raises(ValueError, match=r"x_II\[3\] = -0\.001: must be 0") as ei:
        mod0.with_(x_II=np.where(np.arange(len(mod0.r)) == 3, -0.001, 0.0))
    assert not isinstance(ei.value, InputError)
    assert np.all(mod0.scaled(x_II=2.0).x_II == 0.0)  # a scaled zero is still zero


def test_cli_nonzero_x_II_through_a_scenario_exits_2_naming_the_blade_file(tmp_path, cli):
    blade = write(tmp_path, GOOD.replace("x_A       = [0.01, 0.01, 0.01]",
                                         "x_A       = [0.01, 0.01, 0.01]\nx_II      = [0.001, 0.0, 0.0]"), "xii.toml")
    sc = write(tmp_path, 'blade = "xii.toml"\n', "s.toml")
    rc, _, err = cli("stability", sc, "--linear-only")
    assert rc == 2 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert str(blade) in err and "stations.x_II[0]" in err and "must be 0" in err, err


def run_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "blade_sim", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("old, new, field, rule", BAD[:8], ids=[f"{f}: {r}" for _, _, f, r in BAD[:8]])
def test_cli_bad_blade_file_exits_2_with_one_line(tmp_path, cli, old, new, field, rule):
    p = bad_blade(tmp_path, old, new)
    rc, _, err = cli("modes", p)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert str(p) in lines[0] and field in lines[0] and rule in lines[0]


def test_cli_missing_file_and_bad_scenario(tmp_path, cli):
    rc, _, err = cli("modes", tmp_path / "nope.toml")
    assert rc == 2 and "no such file" in err and "Traceback" not in err
    sc = write(tmp_path, 'blade = "builtin:mod0"\n[rotor]\nspeed_rpm = -4\n', "s.toml")
    rc, _, err = cli("modes", sc)
    assert rc == 2 and "rotor.speed_rpm" in err and "Traceback" not in err
    sc = write(tmp_path, 'blade = "missing_blade.toml"\n', "s2.toml")
    rc, _, err = cli("modes", sc)
    assert rc == 2 and str(tmp_path / "missing_blade.toml") in err


def test_cli_modes_json_and_plot(tmp_path):
    """The modes command's smoke test, in a fresh process."""
    png = tmp_path / "modes.png"
    root = Path(__file__).resolve().parents[1]
    res = run_cli("modes", str(root / "scenarios" / "mod0_rated.toml"), "--n-modes", "2", "--json", "--plot", str(png))
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert set(out) == {"flap", "lag", "torsion", "hz"}
    assert set(out["hz"]) == {"flap", "lag", "torsion"}
    assert all(len(out[d]) == 2 for d in ("flap", "lag", "torsion"))
    # per rev at the top level, Hz below: per_rev * (40 rpm / 60) = Hz
    for d in ("flap", "lag", "torsion"):
        np.testing.assert_allclose(np.array(out[d]) * 40.0 / 60.0, out["hz"][d], rtol=1e-12)
    assert out["flap"][0] == pytest.approx(2.89, rel=5e-3)  # precone 7 deg in this scenario
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_modes_blade_file_relative_scenario(tmp_path, cli):
    write(tmp_path, UNIFORM, "u.toml")
    sc = write(tmp_path, 'blade = "u.toml"\n[rotor]\nspeed_rpm = 30\n[model]\nn_modes = 3\n', "s.toml")
    rc, out, err = cli("modes", sc, "--json")
    assert rc == 0, err
    assert len(json.loads(out)["lag"]) == 3
