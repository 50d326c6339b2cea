"""blade-sim paper: the command's smoke test, in a fresh process (--quick: every other wind speed), and the numbers
of its "zeta near -1" section (blade_sim.paper_zeta) against independent expectations."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest


@pytest.mark.slow
def test_cli_paper_quick_writes_the_figures_tables_and_report(tmp_path):
    out = tmp_path / "paper"
    r = subprocess.run([sys.executable, "-m", "blade_sim", "paper", "--out", str(out), "--quick"], capture_output=True,
                       text=True, timeout=1800)
    assert r.returncode == 0, r.stderr
    assert f"wrote {out / 'report.md'}" in r.stdout
    report = (out / "report.md").read_text()
    for fig in ("fig4_trim", "fig5_xA", "fig8_shadow_response", "fig9_out_of_plane", "fig10_in_plane"):
        assert (out / f"{fig}.png").read_bytes()[:4] == b"\x89PNG", fig
        assert f"({fig}.png)" in report, fig
    for table in ("fig4_trim", "fig5_xA", "fig8_shadow_response", "fig9_10_cyclic_moments"):
        assert len((out / f"{table}.csv").read_text().splitlines()) > 2, table
    # the paper's figures in the paper's model: rows of the quick run before the zeta section (commit dacd263)
    before = {"fig4_trim": (0.1, [3.51433e-07, 190.127, -2.266]),
              "fig5_xA": (0.001, [-0.502138, -0.5023, -0.0219286, -0.0218854, 0.00113752, 0.00113778]),
              "fig6_lag": (0.4, [-0.0201162, -0.00363855, -0.0077628, 0.00483175, 0.00319198, 0.0117647]),
              "fig7_lag": (0.4, [-0.0583065, -0.057957, -0.0601617, -0.0590799, -0.0630755, -0.0608176]),
              "fig9_10_cyclic_moments": (0.1, [0.00452511, 0.00799984, 0.00354002, 0.0137083, 0.0186142, 0.0102037,
                                               0.013403, 0.0155668, 0.00453626, 0.00801136, 0.0035482, 0.0137078,
                                               0.01865, 0.0101722, 0.0134382, 0.015494])}
    for name, (key, row) in before.items():
        t = np.loadtxt(out / f"{name}.csv", delimiter=",", skiprows=1)
        np.testing.assert_allclose(t[t[:, 0] == key][0, 1:], row, rtol=2e-6, atol=2e-12, err_msg=name)
    from blade_sim.paper import V_BARS

    nv = len(V_BARS[::2])  # the quick mode's wind speeds
    zeta = {"zeta_flap_chord": 5, "zeta_torsion_rk4": 7, "zeta_torsion_pitch_rate": nv, "fig6_lag_pitch_rate": nv,
            "fig7_lag_pitch_rate": nv}
    for name, n in zeta.items():  # the "zeta near -1" section (blade_sim.paper_zeta): its tables and figures
        assert len((out / f"{name}.csv").read_text().splitlines()) == n + 1, name
        assert (out / f"{name}.png").read_bytes()[:4] == b"\x89PNG", name
        assert f"({name}.png)" in report, name
    assert "## The paper's 'zeta close to minus one' for flap and torsion" in report
    # the paper's figures stay in the paper's model: the pitch-rate lag tables are other numbers
    assert (out / "fig6_lag.csv").read_text() != (out / "fig6_lag_pitch_rate.csv").read_text()
    tors = np.loadtxt(out / "zeta_torsion_pitch_rate.csv", delimiter=",", skiprows=1)[:, 1:]
    assert np.all(tors[np.isfinite(tors)] < 0)  # torsion damped at every point of the sweeps
    # the rotor on its tower against the isolated blade (blade_sim.rotor_report): quick, every other frequency
    from blade_sim.rotor_report import FREQUENCIES_HZ, MASSES_KG

    assert "## The rotor on its tower" in report and "(rotor_tower_sweep.png)" in report
    assert (out / "rotor_tower_sweep.png").read_bytes()[:4] == b"\x89PNG"
    rows = (out / "rotor_tower_sweep.csv").read_text().splitlines()
    assert len(rows) == 1 + len(FREQUENCIES_HZ[::2]) * len(MASSES_KG)


def test_paper_scenarios_are_the_papers_model_unless_asked():
    """Every paper figure's scenario has no pitch-rate key (the text as before, the option False); (c)'s has it."""
    import tomllib

    from blade_sim.paper import case_text
    from blade_sim.paper_zeta import case_scenario

    case = case_text
    assert "pitch_rate" not in case_text() and "pitch_rate" not in case_text(V_bar=0.4, precone=0.0)
    assert "x_A_over_l = 0.001\n[operating]" in case_text()
    assert tomllib.loads(case_text(pitch_rate=True))["model"]["pitch_rate_terms"] is True
    assert case_scenario(case).options.pitch_rate_terms is False
    assert case_scenario(case, pitch_rate=True).options.pitch_rate_terms is True


def test_rk4_torsion_zeta_against_the_rk4_stability_polynomial():
    """(b): the RK4 transition matrix with n steps a revolution shifts the torsion zeta by
    n ln|1 - x^2/2 + x^4/24 + i (x - x^3/6)| / (2 pi), x = omega 2 pi / n (the classical RK4 stability polynomial
    on the imaginary axis), omega the rotating torsion frequency of the modes (29.6/rev); flap and lag (2.9, 4.4/rev)
    hardly move."""
    from blade_sim.modes import solve_modes
    from blade_sim.paper import case_text as case
    from blade_sim.paper_zeta import RK4_STEPS, case_scenario, rk4_study

    sc = case_scenario(case)
    omega = solve_modes(sc.blade, sc.turbine.Omega, 1, precone=sc.blade.precone, tol=1e-7).per_rev("torsion")[0]
    assert omega == pytest.approx(29.61, abs=0.05)
    rows, ref = rk4_study(case)
    assert tuple(rows[:, 0]) == RK4_STEPS
    assert abs(ref["torsion 1"][0]) < 0.01 and ref["step_error"] < 1e-6  # the converged torsion: about 0
    for n, z_rk4, z_ref, _, _, dflap, dlag in rows:
        x = omega * 2 * math.pi / n
        expected = n * math.log(abs(complex(1 - x**2 / 2 + x**4 / 24, x - x**3 / 6))) / (2 * math.pi)
        assert z_rk4 - z_ref == pytest.approx(expected, rel=0.02, abs=2e-4), n
        assert abs(dflap) < 1e-4 and abs(dlag) < 1e-4, n
    by_n = dict(zip(rows[:, 0].astype(int), rows[:, 1]))
    assert by_n[128] == pytest.approx(-1.0, abs=0.1) and by_n[96] < -3.0 and abs(by_n[360]) < 0.01


def test_flap_zeta_against_the_chord_scales_with_the_lock_number():
    """(a): each chord scale trimmed to 133 kW at V0/(Omega R) = 0.10; the flap zeta grows with the chord as the
    Lock number gamma = rho a c(0.75 R) R^4 / I_b does (a rigid hinged blade: zeta = -gamma/16), the lift
    coefficient and the pitch at trim fall."""
    from blade_sim.paper import case_text as case
    from blade_sim.paper_zeta import CHORD_SCALES, case_scenario, chord_study

    rows = chord_study(case)
    assert tuple(rows[:, 0]) == CHORD_SCALES
    np.testing.assert_allclose(rows[:, 6], 133.0, rtol=1e-5)  # the design shaft power at each
    sc = case_scenario(case)
    b, t = sc.blade, sc.turbine
    R = b.hub_offset + b.length * math.cos(sc.blade.precone)
    x = np.linspace(0, b.length, 5001)
    Ib = np.trapezoid(np.interp(x, b.r, b.mass) * (b.hub_offset + x * math.cos(sc.blade.precone)) ** 2, x)
    c75 = np.interp((0.75 * R - b.hub_offset) / math.cos(sc.blade.precone), b.r, b.chord)
    lock = t.rho * t.lift_slope * c75 * R**4 / Ib
    np.testing.assert_allclose(rows[:, 1], lock * np.array(CHORD_SCALES), rtol=1e-3)
    flap = rows[:, 7]
    np.testing.assert_allclose(flap, -rows[:, 1] / 16, rtol=0.08)  # the rigid-blade estimate
    np.testing.assert_allclose(flap / flap[0], CHORD_SCALES, rtol=0.03)  # proportional to the chord
    assert flap[0] == pytest.approx(-0.50, abs=0.02) and flap[-1] < -0.95
    assert np.all(np.diff(rows[:, 5]) < 0) and np.all(np.diff(rows[:, 3]) < 0)  # C_L and theta_GS fall
    np.testing.assert_allclose(rows[:, 8], flap, atol=1e-3)  # linearized as linear


@pytest.mark.parametrize("V_bar, trimmed", [(0.10, False), (0.40, True)])
def test_torsion_is_damped_with_the_pitch_rate_terms(V_bar, trimmed):
    """(c) at the ends of the paper's sweep: torsion zeta negative with the pitch-rate terms, about +0.001 in the
    paper's model (set by x_A alone)."""
    from blade_sim.paper import case_point

    pr = case_point(dict(V_bar=V_bar, pitch_rate=True), trimmed)
    paper = case_point(dict(V_bar=V_bar), trimmed)
    assert pr["zeta_linear"]["torsion 1"] < -0.05 and pr["zeta_linearized"]["torsion 1"] < -0.05
    assert 0 < paper["zeta_linear"]["torsion 1"] < 0.005
