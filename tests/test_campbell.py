"""Campbell diagrams (blade_sim.campbell, blade-sim campbell): against the point-by-point analyses they are made of
(stability, rotor_stability), against the rotating modes of the finite-element solution in the limit without
aerodynamics and gravity (a conservative system: zeta = 0), the harmonics' definition, the continuity of the
frequencies along a sweep (the 1/rev aliases), the files and the command's errors."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from blade_sim.campbell import campbell, columns, continuous, write_csv
from blade_sim.errors import InputError, read_toml
from blade_sim.sweep import scenario_with

ROOT = Path(__file__).resolve().parents[1]
BLADE = ROOT / "scenarios" / "mod0_rated.toml"
ROTOR = ROOT / "scenarios" / "mod0_rotor_tower.toml"
SPEEDS = np.array([20.0, 30.0, 40.0, 50.0, 60.0])


def _quiet(f, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the paper's torsion is slightly unstable: noted, not tested
        return f(*a, **k)


@pytest.fixture(scope="module")
def blade_speed():
    return _quiet(campbell, BLADE, "speed_rpm", SPEEDS, progress=False)


def _point(path, name, value):
    from blade_sim.model import build_model
    from blade_sim.operating import operating_point

    data, text = read_toml(path)
    sc = scenario_with(text, str(path), name, value, data)
    model = build_model(sc.blade, sc.options, sc.turbine)
    return sc, model, operating_point(sc, model)[0]


def _own(res, label):
    """|omega| (per rev) and zeta of the least damped exponent labelled ``label`` of a FloquetResult."""
    j = max((j for j, lab in enumerate(res.labels) if lab == label), key=lambda j: res.zeta[j])
    return abs(res.omega[j]), res.zeta[j]


def test_blade_frequencies_are_the_stability_analysis_of_each_speed(blade_speed):
    """Every mode's Hz, per rev and zeta at each speed of the sweep are those of ``stability`` run at that speed
    alone (its own model, Omega and hint), linear and linearized; Hz = per rev * rpm / 60."""
    from blade_sim.stability import stability

    c = blade_speed
    assert c.system == "blade" and c.labels == ("flap 1", "lag 1", "torsion 1")
    for k, rpm in enumerate(SPEEDS):
        sc, model, inputs = _point(BLADE, "speed_rpm", rpm)
        st = _quiet(stability, model, inputs)
        for kind, res in (("linear", st.linear), ("linearized", st.linearized)):
            for m, lab in enumerate(c.labels):
                w, z = _own(res, lab)
                assert c.per_rev[kind][k, m] == pytest.approx(w, rel=1e-12)
                assert c.hz(kind)[k, m] == pytest.approx(w * sc.turbine.Omega / (2 * math.pi), rel=1e-12)
                assert c.zeta[kind][k, m] == pytest.approx(z, rel=1e-12, abs=1e-15)
    np.testing.assert_array_equal(c.zeta["linear"][:, 0], c.sweep.zeta("flap 1"))  # the sweep's tracked zeta


def test_without_aerodynamics_and_gravity_torsion_is_the_rotating_mode_and_undamped(tmp_path):
    """Without air and gravity the blade is conservative: every multiplier on the unit circle (zeta = 0, damping
    ratio 0) and the torsion mode, structurally uncoupled at N = 1 to 1e-5, at the rotating natural frequency of
    the finite-element modes (``solve_modes``, an independent method) at each speed."""
    from blade_sim.modes import solve_modes

    text = BLADE.read_text().replace("damping = [0.0, 0.0, 0.0]", "damping = [0.0, 0.0, 0.0]\naero = false\n"
                                     "gravity = false")
    p = tmp_path / "vacuum.toml"
    p.write_text(text)
    c = _quiet(campbell, p, "speed_rpm", [20.0, 60.0], progress=False, linearized=False)
    assert np.max(np.abs(c.zeta["linear"])) < 1e-7
    assert np.max(np.abs(c.damping_ratio("linear"))) < 1e-7
    for k, rpm in enumerate(c.values):
        sc, _, _ = _point(p, "speed_rpm", rpm)
        fem = solve_modes(sc.blade, sc.rotor_speed, 1, precone=sc.blade.precone).hz("torsion")[0]
        assert c.hz("linear")[k, c.labels.index("torsion 1")] == pytest.approx(fem, rel=1e-4)


def test_harmonics_are_n_times_the_rotor_speed(blade_speed):
    """nP = n rpm / 60 Hz (to rounding: the scenario keeps Omega in rad/s), varying along a speed sweep; constant
    along any other."""
    for n in (1, 2, 7):
        np.testing.assert_allclose(blade_speed.harmonic_hz(n), n * SPEEDS / 60.0, rtol=4e-16)
    c = _quiet(campbell, BLADE, "V0_over_tip_speed", [0.08, 0.12], progress=False, linearized=False)
    np.testing.assert_allclose(c.harmonic_hz(3), [3 * 40.0 / 60.0] * 2, rtol=4e-16)


def test_crossings_lie_where_a_mode_meets_a_harmonic(blade_speed):
    """Each reported crossing lies between two points where f - nP changes sign, at the linear interpolation."""
    c = blade_speed
    found = c.crossings("linear", harmonics=8)
    assert ("flap 1", 3, pytest.approx(38.7, abs=1.0)) in [(a, b, v) for a, b, v in found]
    for lab, n, v in found:
        f = c.hz("linear")[:, c.labels.index(lab)]
        d = f - c.harmonic_hz(n)
        k = int(np.searchsorted(c.values, v)) - 1
        assert d[k] * d[k + 1] <= 0
        assert np.interp(v, c.values[k:k + 2], d[k:k + 2]) == pytest.approx(0.0, abs=1e-12)


def test_continuous_takes_the_aliases_back_and_leaves_a_clean_branch():
    """A branch whose hint resolved a stretch of points 1/rev off (a strongly coupled mode) is put back by
    continuity, the majority of the points keeping their own resolution; a clean branch is left as it is."""
    rpm = np.linspace(20.0, 60.0, 13)
    rev = rpm / 60.0
    true_hz = 2.1 + 0.004 * (rpm - 20.0)
    per_rev = true_hz / rev
    aliased = per_rev.copy()
    aliased[:4] -= 1.0  # the first four points one rev low
    aliased[9] += 2.0  # one point two revs high
    np.testing.assert_allclose(continuous(aliased, rev), per_rev, rtol=1e-14)
    np.testing.assert_array_equal(continuous(per_rev, rev), per_rev)
    with_gap = per_rev.copy()
    with_gap[5] = np.nan
    np.testing.assert_array_equal(np.isnan(continuous(with_gap, rev)), np.isnan(with_gap))


def test_a_fine_speed_sweep_keeps_every_frequency_continuous():
    """Along 9 speeds every mode's frequency changes by far less than 1/rev (the size of an alias) per step."""
    c = _quiet(campbell, BLADE, "speed_rpm", np.linspace(20.0, 60.0, 9), progress=False, linearized=False)
    jumps = np.abs(np.diff(c.hz("linear"), axis=0))
    assert np.all(jumps < 0.1 * c.rev_hz()[1:, None])


@pytest.fixture(scope="module")
def rotor_speed():
    """The rotor on its tower at three speeds about the rated one (linear and linearized)."""
    return _quiet(campbell, ROTOR, "speed_rpm", [36.0, 40.0, 44.0], progress=False)


def test_rotor_tower_points_are_rotor_stability(rotor_speed):
    """Every label's Hz and zeta at each point are those of ``rotor_stability`` of that speed's system (its
    ``frequency`` and ``zeta``, linear and linearized): where the labels are clean, the continuity changes
    nothing."""
    from blade_sim.rotor import rotor_of_scenario, rotor_stability

    c = rotor_speed
    assert c.system == "rotor-tower" and len(c.labels) == 8 and {"tower fa", "tower ss"} <= set(c.labels)
    for k, rpm in enumerate(c.values):
        sc, model, _ = _point(ROTOR, "speed_rpm", rpm)
        st = _quiet(rotor_stability, rotor_of_scenario(sc, model))
        s = st.summary()
        for kind in ("linear", "linearized"):
            for m, lab in enumerate(c.labels):
                assert c.hz(kind)[k, m] == pytest.approx(s[f"frequency_{kind}_hz"][lab], rel=1e-9)
                assert c.zeta[kind][k, m] == pytest.approx(s[f"zeta_{kind}"][lab], rel=1e-9, abs=1e-12)


def test_rotor_tower_branches_named_where_every_label_is_present():
    """At 20 rpm the symmetric flap and the fore-aft tower mode share one label; the branches take their names at
    the first point where every label names a branch, and none is lost."""
    c = _quiet(campbell, ROTOR, "speed_rpm", [20.0, 24.0, 28.0], progress=False, linearized=False)
    first = c.sweep.rows[0]["_floquet_linear"].labels
    assert len(set(first)) < 8  # the premise: the first point alone would lose a mode
    assert len(c.labels) == 8 and np.all(np.isfinite(c.hz("linear")))
    sym, fa = c.labels.index("sym flap 1"), c.labels.index("tower fa")
    assert np.all(c.hz("linear")[:, sym] > c.hz("linear")[:, fa])  # the coupled pair repels, does not swap


def test_csv_columns_units_and_values(blade_speed, tmp_path):
    """campbell.csv: the swept value, the rotor speed, the operating point, then per kind and mode Hz, per rev,
    zeta (units of Omega) and the damping ratio; one row a point; the numbers are the table's."""
    c = blade_speed
    p = tmp_path / "campbell.csv"
    write_csv(c, p)
    with open(p, newline="") as f:
        rows = list(csv.reader(f))
    head = rows[0]
    assert head == columns(c)
    assert head[:4] == ["speed_rpm", "V0_over_tip_speed", "theta_GS_deg", "trim"]
    assert "f_linearized[lag 1] (Hz)" in head and "zeta_linear[torsion 1] (units of Omega)" in head
    assert "f_linear[flap 1] (per rev)" in head and "damping_ratio_linearized[flap 1] (-)" in head
    assert len(rows) == 1 + len(SPEEDS) and all(len(r) == len(head) for r in rows)
    col = {h: i for i, h in enumerate(head)}
    got = np.array([float(r[col["f_linear[flap 1] (Hz)"]]) for r in rows[1:]])
    np.testing.assert_allclose(got, c.hz("linear")[:, 0], rtol=1e-9)
    pr = np.array([float(r[col["f_linear[flap 1] (per rev)"]]) for r in rows[1:]])
    np.testing.assert_allclose(got, pr * SPEEDS / 60.0, rtol=1e-9)
    z = np.array([float(r[col["zeta_linear[flap 1] (units of Omega)"]]) for r in rows[1:]])
    dr = np.array([float(r[col["damping_ratio_linear[flap 1] (-)"]]) for r in rows[1:]])
    np.testing.assert_allclose(dr, -z / np.hypot(z, pr), rtol=1e-8)


def test_cli_campbell_writes_both_files(cli, tmp_path):
    """The command's files: the CSV and a PNG that is an image with something drawn on it; no .part or lock
    left."""
    import matplotlib.image

    out = tmp_path / "cb"
    rc, stdout, err = cli("campbell", BLADE, "--sweep", "speed_rpm=30:50:3", "--out", out, "--linear-only",
                          "--max-hz", "5")
    assert rc == 0, err
    assert sorted(f.name for f in out.iterdir()) == ["campbell.csv", "campbell.png"]
    assert "flap 1" in stdout and f"wrote {out / 'campbell.png'}" in stdout
    img = matplotlib.image.imread(out / "campbell.png")
    assert img.shape[0] > 400 and img.shape[1] > 600
    rgb = img[..., :3].reshape(-1, 3)
    assert rgb.std() > 0.05 and len(np.unique((rgb * 255).astype(int), axis=0)) > 50
    assert len((out / "campbell.csv").read_text().splitlines()) == 4


@pytest.mark.parametrize("spec, rule", [("speed_rpm=20:60", "NAME=START:STOP:COUNT"),
                                        ("colour=0:1:3", "unknown parameter"),
                                        ("speed_rpm=20:60:1", "COUNT must lie in [2,"),
                                        ("speed_rpm=0:60:3", "speed_rpm")])
def test_cli_bad_sweep_is_one_line(cli, tmp_path, spec, rule):
    rc, out, err = cli("campbell", BLADE, "--sweep", spec, "--out", tmp_path / "cb")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and rule in lines[0] and "Traceback" not in err
    assert "--sweep" in lines[0] or "speed_rpm" in lines[0]
    assert not (tmp_path / "cb" / "campbell.csv").exists()


def test_cli_out_under_a_file_is_refused(cli, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(SystemExit) as e:
        cli("campbell", BLADE, "--sweep", "speed_rpm=30:50:3", "--out", f / "cb")
    assert e.value.code == 2


def test_an_interrupted_campbell_leaves_no_files(cli, tmp_path, monkeypatch):
    """Ctrl-C while the files are written: exit 130, neither campbell.csv nor a .part left."""
    import blade_sim.plotting

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(blade_sim.plotting, "plot_campbell", interrupt)
    out = tmp_path / "cb"
    rc, _, err = cli("campbell", BLADE, "--sweep", "speed_rpm=30:50:2", "--out", out, "--linear-only")
    assert rc == 130 and "interrupted" in err
    assert [f.name for f in out.iterdir()] == []


def test_stability_sweep_of_the_rotor_on_its_tower(cli, tmp_path):
    """stability --sweep/--out/--plot of a [tower] scenario: the table's zeta are rotor_stability's, every label
    of the coupled system a column."""
    out, png = tmp_path / "s.csv", tmp_path / "s.png"
    rc, stdout, err = cli("stability", ROTOR, "--sweep", "speed_rpm=40:44:2", "--linear-only", "--out", out,
                          "--plot", png)
    assert rc == 0, err
    assert "the rotor on its tower" in stdout and png.stat().st_size > 10000
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and "zeta_linear[tower fa]" in rows[0] and "zeta_linear[antisym lag 1]" in rows[0]
    from blade_sim.rotor import rotor_of_scenario, rotor_stability

    sc, model, _ = _point(ROTOR, "speed_rpm", 44.0)
    st = _quiet(rotor_stability, rotor_of_scenario(sc, model), linearized=False)
    for lab in st.labels():
        assert float(rows[1][f"zeta_linear[{lab}]"]) == pytest.approx(st.zeta(lab), rel=1e-7, abs=1e-12)


def test_stability_out_without_sweep_is_one_line(cli, tmp_path):
    rc, _, err = cli("stability", ROTOR, "--out", tmp_path / "s.csv")
    assert rc == 2 and "--out" in err and "--sweep" in err and len(err.strip().splitlines()) == 1


def test_campbell_api_refuses_one_point_and_a_mode_count_sweep():
    with pytest.raises(InputError, match="at least 2"):
        campbell(BLADE, "speed_rpm", [40.0])
    with pytest.raises(InputError, match="number of modes"):
        campbell(BLADE, "n_modes", [1, 2])


def test_cli_campbell_in_a_fresh_process(tmp_path):
    """The command's smoke test: installed entry point path, JSON on stdout."""
    import json

    r = subprocess.run([sys.executable, "-m", "blade_sim", "campbell", str(BLADE), "--sweep",
                        "V0_over_tip_speed=0.08:0.12:2", "--out", str(tmp_path), "--json", "--linear-only"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["system"] == "blade" and d["labels"] == ["flap 1", "lag 1", "torsion 1"]
    assert len(d["linear"]["f_hz"]["flap 1"]) == 2 and "linearized" not in d
    assert (tmp_path / "campbell.png").exists()
