"""``blade-sim paper``: the paper's Figs. 4-10 and its five conclusions, recomputed on the reconstructed Mod-0 blade.

Every figure is a PNG with its CSV table; ``report.md`` states each conclusion, whether our numbers support it and
the numbers, the mode-convergence study (1 to 4 modes per DOF), the sensitivity of the trends to the
reconstructed blade data (chord, twist, stiffness +-10 %) and the isolated blade against the rotor on its tower
(``blade_sim.rotor_report``). Stability points run on a process pool.

Cases (the paper's where it gives them): beta_p = 7 deg, x_A/l = 0.001, gamma = 0, 30 deg shadow sector, N = 1,
V0/(Omega R) = 0.05 .. 0.40. Where the paper leaves a value out we choose and say so: precones 0, 3.5 and 7 deg
(Figs. 6-7), x_A/l from -0.002 to 0.01 at V0/(Omega R) = 0.10 trimmed (Fig. 5), shadow A = 0, 0.5, 1 (Fig. 8).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

__all__ = ["reproduce", "case_text", "case_point"]

V_BARS = np.round(np.arange(0.05, 0.4001, 0.025), 4)
PRECONES = (0.0, 3.5, 7.0)
SHADOWS = (0.0, 0.25, 0.5, 0.75, 1.0)


def case_text(V_bar=0.10, precone=7.0, x_A_over_l=0.001, shadow=0.0, theta=0.0, n_modes=1, blade="builtin:mod0",
              initial="periodic", pitch_rate=False):
    """One of the paper's cases as scenario-file text (V_bar = V0 / (Omega R), angles in degrees)."""
    return f"""name = "paper"
blade = "{blade}"
[rotor]
speed_rpm = 40.0
precone_deg = {precone}
[model]
n_modes = {n_modes}
x_A_over_l = {x_A_over_l}
{"pitch_rate_terms = true" + chr(10) if pitch_rate else ""}[operating]
V0_over_tip_speed = {V_bar}
theta_GS_deg = {theta}
[tower_shadow]
amplitude = {shadow}
half_width_deg = 15.0
[simulation]
revolutions = 4
initial = "{initial}"
"""


def case_point(kw: dict, trimmed: bool, n_steps: int | None = None) -> dict:
    """Stability of one case (plain numbers); kw are case_text arguments."""
    from .sweep import analyze_point

    text = case_text(**kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return analyze_point(text, str(_WORK / "paper.toml"), "V0_over_tip_speed", kw.get("V_bar", 0.10), trimmed,
                             True, n_steps)


_WORK = Path(".")


def _response(kw: dict, trimmed: bool = False) -> dict:
    """The linear periodic response (Eq. 27) over one revolution at 1 deg, its cyclic root moments by
    moment-curvature and force summation, and the nonlinear transient from Eq. 29 over four revolutions."""
    import tomllib

    from .operating import trim_scenario
    from .scenario import scenario_from_dict
    from .simulate import simulator_for

    sc = scenario_from_dict(tomllib.loads(case_text(**kw)), "paper.toml", "", _WORK)
    if trimmed:
        sc, tp = trim_scenario(sc)
        if tp.status != "trimmed":
            return {"status": "untrimmable"}
    T = 2 * math.pi / sc.turbine.Omega
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lin = simulator_for(replace(sc, linear=True))
        q0 = lin.get_state()
        t, v = lin.run(T, T / 360)
        nl = simulator_for(sc)
        nl.set_state(q0)
        t4, v4 = nl.run(4 * T, T / 360)
    from .model.signals import OUTPUT_NAMES as names

    col = {n: i for i, n in enumerate(names)}
    s = sc.turbine.M_b * sc.turbine.Omega**2 * sc.blade.length**2
    cyc = lambda a: 0.5 * (a.max() - a.min())  # noqa: E731
    last = v4[-361:]
    out = {"status": "ok", "theta_GS_deg": math.degrees(sc.inputs.theta_GS),
           "psi_deg": np.degrees(sc.turbine.Omega * t), "g": v[:, col["tip_flap"]] / sc.blade.length,
           "h": v[:, col["tip_lag"]] / sc.blade.length, "f": v[:, col["tip_torsion"]]}
    for k in ("mc_M_out", "mc_M_in", "root_M_out", "root_M_in"):
        out["d" + k] = cyc(v[:, col[k]]) / s
        out["nl_d" + k] = cyc(last[:, col[k]]) / s
        # largest deviation of the four-revolution nonlinear transient from the linear steady state
        lin_rep = np.tile(v[:-1, col[k]], 4)
        out["nl_dev_" + k] = float(np.max(np.abs(v4[:-1, col[k]] - lin_rep)) / max(cyc(v[:, col[k]]), 1e-12))
    return out


def reproduce(out_dir, *, workers: int | None = None, quick: bool = False, progress: bool = True) -> Path:
    """Compute everything and write the figures, tables and report.md into out_dir. Returns the report path."""
    from . import paper_zeta, plotting, rotor_report
    from .blade import BUILTIN_BLADES, load_blade
    from .trim import trim_curve

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    V = V_BARS[::2] if quick else V_BARS
    mod0 = load_blade(BUILTIN_BLADES["mod0"])

    # Fig. 4: trim curve
    tc = trim_curve(mod0, V)
    tc0 = trim_curve(mod0, V, induced=False)
    np.savetxt(out / "fig4_trim.csv", np.column_stack([V, np.degrees(tc.theta_GS), tc.max_power / 1e3,
                                                        np.degrees(tc0.theta_GS)]), delimiter=",", fmt="%.6g",
               header="V0_bar,theta_GS_deg (momentum),max_power_kW (momentum),theta_GS_deg (no induced velocity)",
               comments="")
    plotting.plot_trim(tc, tc0, out / "fig4_trim.png")

    # stability cases, on a pool
    jobs = {}
    xa = np.array([-0.002, 0.0, 0.001, 0.0025, 0.005, 0.0075, 0.01])
    for x in xa:
        jobs[("fig5", x)] = (dict(V_bar=0.10, x_A_over_l=float(x)), True)
    for b in PRECONES:
        for vb in V:
            jobs[("fig6", b, vb)] = (dict(V_bar=float(vb), precone=b), False)
            jobs[("fig7", b, vb)] = (dict(V_bar=float(vb), precone=b), True)
    for A in SHADOWS:
        for vb in (0.05, 0.10, 0.20, 0.40):
            jobs[("shadow", A, vb)] = (dict(V_bar=vb, shadow=A), False)
    for n in (1, 2, 3, 4):
        jobs[("modes", n)] = (dict(V_bar=0.10, n_modes=n, shadow=0.3), False)
    jobs.update(paper_zeta.pitch_rate_jobs(V, PRECONES))  # Figs. 6-7 with the pitch-rate terms (paper_zeta)
    results = {}
    n_workers = workers or os.cpu_count() or 1
    with cf.ProcessPoolExecutor(max_workers=n_workers) as ex:
        futs = {ex.submit(case_point, kw, tr): key for key, (kw, tr) in jobs.items()}
        for i, f in enumerate(cf.as_completed(futs)):
            results[futs[f]] = f.result()
            if progress:
                print(f"\rstability points {i + 1}/{len(futs)}", end="", flush=True)
    if progress:
        print()

    from .sweep import SweepResult

    # modes followed by continuity along each sweep (labels of the first point), see SweepResult.tracked
    sw = {"fig5": SweepResult("x_A_over_l", tuple(results[("fig5", x)] for x in xa), True)}
    for b in PRECONES:
        sw[("fig6", b)] = SweepResult("V0_over_tip_speed", tuple(results[("fig6", b, v)] for v in V), False)
        sw[("fig7", b)] = SweepResult("V0_over_tip_speed", tuple(results[("fig7", b, v)] for v in V), True)
    for vb in (0.05, 0.10, 0.20, 0.40):
        sw[("shadow", vb)] = SweepResult("shadow_amplitude", tuple(results[("shadow", A, vb)] for A in SHADOWS), False)

    # Fig. 5
    rows = np.column_stack([xa] + [sw["fig5"].zeta(f"{d} 1", k) for d in ("flap", "lag", "torsion")
                                   for k in ("linear", "linearized")])
    np.savetxt(out / "fig5_xA.csv", rows, delimiter=",", fmt="%.6g", comments="",
               header="x_A_over_l,flap_L,flap_N,lag_L,lag_N,torsion_L,torsion_N")
    plotting.plot_paper_fig5(rows, out / "fig5_xA.png")
    # Figs. 6, 7
    for fig in ("fig6", "fig7"):
        rows = np.column_stack([V] + [sw[(fig, b)].zeta("lag 1", k) for b in PRECONES
                                      for k in ("linear", "linearized")])
        np.savetxt(out / f"{fig}_lag.csv", rows, delimiter=",", fmt="%.6g", comments="",
                   header="V0_bar," + ",".join(f"lag_{k}_beta{b}" for b in PRECONES for k in ("L", "N")))
        plotting.plot_paper_lag(rows, PRECONES, out / f"{fig}_lag.png",
                                "untrimmed, theta_GS = 0" if fig == "fig6" else "trimmed to 133 kW")
    # responses (Figs. 8-10) in this process (cheap)
    resp = {}
    for A in (0.0, 0.5, 1.0):
        resp[("fig8", A)] = _response(dict(V_bar=0.10, shadow=A))
    for n in (1, 2, 3, 4):
        resp[("modes", n)] = _response(dict(V_bar=0.10, n_modes=n, shadow=0.3))
    plotting.plot_paper_fig8(resp, out / "fig8_shadow_response.png")
    np.savetxt(out / "fig8_shadow_response.csv",
               np.column_stack([resp[("fig8", 0.0)]["psi_deg"]] + [resp[("fig8", A)][k] for A in (0.0, 0.5, 1.0)
                                                                    for k in ("g", "h")]),
               delimiter=",", fmt="%.6g", comments="", header="psi_deg,g_A0,h_A0,g_A0.5,h_A0.5,g_A1,h_A1")
    cyc_rows = []
    for vb in V:
        row = [vb]
        for tr in (False, True):
            for A in (0.0, 1.0):
                r = _response(dict(V_bar=float(vb), shadow=A), trimmed=tr)
                resp[("cyc", vb, tr, A)] = r
                row += [r.get("dmc_M_out", np.nan), r.get("dmc_M_in", np.nan), r.get("droot_M_out", np.nan),
                        r.get("droot_M_in", np.nan)]
        cyc_rows.append(row)
        if progress:
            print(f"\rcyclic moments {len(cyc_rows)}/{len(V)}", end="", flush=True)
    if progress:
        print()
    cyc_rows = np.array(cyc_rows)
    hdr = ["V0_bar"] + [f"{q}_{'trim' if tr else 'theta0'}_A{A}" for tr in (False, True) for A in (0.0, 1.0)
                        for q in ("dMy_mc", "dMz_mc", "dMy_fs", "dMz_fs")]
    np.savetxt(out / "fig9_10_cyclic_moments.csv", cyc_rows, delimiter=",", fmt="%.6g", comments="",
               header=",".join(hdr))
    plotting.plot_paper_cyclic(cyc_rows, out / "fig9_out_of_plane.png", out / "fig10_in_plane.png")

    # sensitivity to the reconstructed data (linear lag zeta and cyclic moment at the Fig. 8 case, and the trend
    # of lag zeta between V0_bar = 0.10 and 0.30 untrimmed)
    sens = _sensitivity(mod0, out, n_workers)
    # the "zeta near -1" explained
    zeta_section = paper_zeta.section(case_text, out, V, PRECONES, results, sw, quick)
    # the paper's assumption 9 (no blade-tower coupling) against the rotor on its tower
    rotor_section = rotor_report.section(case_text, out, quick=quick)
    elapsed = time.perf_counter() - t0
    report = _report(out, V, tc, tc0, results, sw, resp, cyc_rows, sens, xa, elapsed, quick,
                     zeta_section + rotor_section)
    return report


def _sensitivity(mod0, out: Path, workers: int) -> dict:
    """Lag zeta (untrimmed, 7 deg precone) at V0_bar = 0.1 and 0.3 and the cyclic out-of-plane moment at 0.1
    for the Mod-0 data with chord, twist and stiffness (EI_flap, EI_lag, GJ together) scaled by 0.9 and 1.1."""
    import tomllib  # noqa: F401

    variants = {"base": {}}
    for f in (0.9, 1.1):
        variants[f"chord x{f}"] = {"chord": f}
        variants[f"twist x{f}"] = {"twist": f}
        variants[f"stiffness x{f}"] = {"EI_flap": f, "EI_lag": f, "GJ": f}
    files = {}
    for name, fac in variants.items():
        b = mod0.scaled(**fac) if fac else mod0
        p = out / f"_sens_{name.replace(' ', '_')}.toml"
        p.write_text(_blade_toml(b))
        files[name] = p
    jobs = {}
    for name, p in files.items():
        for vb in (0.10, 0.30):
            jobs[(name, vb)] = dict(V_bar=vb, blade=str(p))
    res = {}
    with cf.ProcessPoolExecutor(max_workers=workers) as ex:
        futs = {ex.submit(case_point, kw, False): key for key, kw in jobs.items()}
        for f in cf.as_completed(futs):
            res[futs[f]] = f.result()
    table = {}
    for name, p in files.items():
        r = _response(dict(V_bar=0.10, blade=str(p), shadow=0.3))
        table[name] = {"lag_0.10": res[(name, 0.10)].get("zeta_linear", {}).get("lag 1", np.nan),
                       "lag_0.30": res[(name, 0.30)].get("zeta_linear", {}).get("lag 1", np.nan),
                       "lagN_0.30": res[(name, 0.30)].get("zeta_linearized", {}).get("lag 1", np.nan),
                       "dMy_fs_0.10": r["droot_M_out"]}
        p.unlink()
    return table


def _blade_toml(b) -> str:
    f = lambda a: "[" + ", ".join(f"{v:.9g}" for v in a) + "]"  # noqa: E731
    return (f'[blade]\nname = "{b.name}"\nhub_offset = {b.hub_offset!r}\nprecone_deg = 0.0\n[stations]\n'
            f"r = {f(b.r)}\nmass = {f(b.mass)}\nEI_flap = {f(b.EI_flap)}\nEI_lag = {f(b.EI_lag)}\nGJ = {f(b.GJ)}\n"
            f"k_m = {f(b.k_m)}\nchord = {f(b.chord)}\ntwist_deg = {f(np.degrees(b.twist))}\n")


def _report(out, V, tc, tc0, results, sw, resp, cyc, sens, xa, elapsed, quick, zeta_section=()) -> Path:
    def z(key, label, kind="linear"):
        """zeta of a tracked mode at one case of a sweep (key as in the jobs)."""
        if key[0] == "fig5":
            return sw["fig5"].zeta(label, kind)[list(xa).index(key[1])]
        if key[0] in ("fig6", "fig7"):
            return sw[(key[0], key[1])].zeta(label, kind)[list(V).index(key[2])]
        if key[0] == "shadow":
            return sw[("shadow", key[2])].zeta(label, kind)[list(SHADOWS).index(key[1])]
        return results[key].get("zeta_" + kind, {}).get(label, np.nan)

    L = []
    w = L.append
    w("# The paper's results recomputed: Kottapalli, Friedmann & Rosen on the reconstructed Mod-0 blade\n")
    w(f"Computed by `blade-sim paper` in {elapsed:.1f} s{' (quick mode: every other wind speed)' if quick else ''}. "
      "zeta is the real part of a characteristic exponent in units of Omega (ln|Lambda| / 2 pi); 'linear' is the "
      "homogeneous linear system (Eq. 26), 'linearized' (the paper's 'nonlinear') the system linearized about the "
      "periodic solution of Eq. 27 (Eqs. 30-34). N = 1 mode per DOF, beta_p = 7 deg and x_A/l = 0.001 unless said. "
      "The blade data are a reconstruction (blade_sim/data/mod0.toml); the paper's own figures are not at hand, so "
      "comparisons are with its text.\n")
    # trim
    ok = [i for i, s in enumerate(tc.status) if s == "trimmed"]
    w("## Fig. 4: trim curve\n")
    w(f"theta_GS = {math.degrees(tc.theta_GS[list(V).index(0.1)]) if 0.1 in list(V) else float('nan'):.4f} deg at "
      f"V0/(Omega R) = 0.10 (the paper: 0). With momentum inflow the rotor is untrimmable below "
      f"V0/(Omega R) = {V[ok[0]]:.3f} (first trimmed point; Betz bound 0.086); at 0.05 it gives at most "
      f"{tc.max_power[0] / 1e3:.1f} kW. theta_GS falls to {math.degrees(tc.theta_GS[-1]):.1f} deg at 0.40. Without "
      f"induced velocity (the separately labelled curve) theta_GS = {math.degrees(tc0.theta_GS[0]):.2f} deg at 0.05. "
      "![fig4](fig4_trim.png)\n")
    # fig 5
    w("## Fig. 5: aerodynamic offset (trimmed, V0/(Omega R) = 0.10)\n")
    lagz = [z(("fig5", x), "lag 1") for x in xa]
    w(f"Lag zeta ranges {min(lagz):.5f} .. {max(lagz):.5f} over x_A/l = {xa[0]} .. {xa[-1]} (the paper: lag "
      f"practically insensitive to x_A); flap zeta {z(('fig5', 0.001), 'flap 1'):.3f}, torsion zeta "
      f"{z(('fig5', 0.0), 'torsion 1'):.2e} at x_A = 0 and {z(('fig5', 0.01), 'torsion 1'):.4f} at x_A/l = 0.01. "
      "![fig5](fig5_xA.png)\n")
    w("Flap and torsion: the paper says their zeta 'stayed close to minus one'. Ours: flap about "
      f"{z(('fig6', 7.0, 0.1), 'flap 1'):.2f}, torsion about 0, proportional to x_A (positive, i.e. weakly "
      "unstable, for x_A > 0). The gap is the model as written: quasi-steady strip theory without pitch-rate "
      "terms gives no aerodynamic damping in torsion (only the coupling of the lift at the offset aerodynamic centre "
      "with flap), and the flap damping scales with the Lock number, i.e. with the chord, which we had to "
      "reconstruct from the 133 kW design point. We did not tune it away; the section 'The paper's zeta close to "
      "minus one' below explains both numbers.\n")
    # figs 6, 7
    for fig, label in (("fig6", "untrimmed (theta_GS = 0)"), ("fig7", "trimmed (133 kW)")):
        w(f"## {'Fig. 6' if fig == 'fig6' else 'Fig. 7'}: lag stability, {label}\n")
        for b in PRECONES:
            zl = np.array([z((fig, b, v), "lag 1") for v in V])
            zn = np.array([z((fig, b, v), "lag 1", "linearized") for v in V])
            fin = np.isfinite(zl)
            if not fin.any():
                w(f"- beta_p = {b}: no trimmable point\n")
                continue
            w(f"- beta_p = {b} deg: lag zeta linear {np.nanmin(zl):.5f} .. {np.nanmax(zl):.5f}, linearized "
              f"{np.nanmin(zn):.5f} .. {np.nanmax(zn):.5f}; max |linear - linearized| "
              f"{np.nanmax(np.abs(zl - zn)):.5f} at V0/(Omega R) = {V[int(np.nanargmax(np.abs(zl - zn)))]:.3f}; "
              f"stable everywhere: {bool(np.all(zl[fin] < 0) and np.all(zn[fin] < 0))}\n")
        w(f"![{fig}]({fig}_lag.png)\n")
    # shadow
    w("## Tower shadow and stability\n")
    for vb in (0.05, 0.10, 0.20, 0.40):
        zs = sw[("shadow", vb)].zeta("lag 1")
        w(f"- V0/(Omega R) = {vb}: lag zeta {zs[0]:.5f} at A = 0, {zs[-1]:.5f} at A = 1: largest change "
          f"{np.max(np.abs(zs - zs[0])):.5f} in zeta, {100 * np.max(np.abs(zs / zs[0] - 1)):.1f} % of its A = 0 value "
          "(the paper: at most 4.5 %; a percentage of a zeta near 0 is large for a small absolute change)\n")
    # fig 8
    w("## Fig. 8: tower shadow and the steady-state response\n")
    for A in (0.0, 0.5, 1.0):
        r = resp[("fig8", A)]
        w(f"- A = {A}: flap g = w_tip/l {r['g'].min():.5f} .. {r['g'].max():.5f}, lag h {r['h'].min():.5f} .. "
          f"{r['h'].max():.5f}, torsion {np.abs(r['f']).max():.2e} rad\n")
    g0, g1 = resp[("fig8", 0.0)]["g"], resp[("fig8", 1.0)]["g"]
    h0, h1 = resp[("fig8", 0.0)]["h"], resp[("fig8", 1.0)]["h"]
    w(f"Full shadow changes the flap response by {np.max(np.abs(g1 - g0)):.5f} (of a range {np.ptp(g0):.5f}) and the "
      f"lag response by {np.max(np.abs(h1 - h0)):.5f} (of {np.ptp(h0):.5f}): flap is the more sensitive (paper). "
      "![fig8](fig8_shadow_response.png)\n")
    # figs 9-10
    w("## Figs. 9-10: cyclic root moments (nondimensional by M_b Omega^2 l^2)\n")
    w("Columns of fig9_10_cyclic_moments.csv: moment-curvature (the paper's method) and force summation. "
      "![fig9](fig9_out_of_plane.png) ![fig10](fig10_in_plane.png)\n")
    i10 = list(V).index(0.1) if 0.1 in list(V) else 0
    w(f"At V0/(Omega R) = 0.10 theta_GS = 0, A = 0: dMy = {cyc[i10, 1]:.5f} (moment-curvature) vs {cyc[i10, 3]:.5f} "
      f"(force summation); dMz = {cyc[i10, 2]:.5f} vs {cyc[i10, 4]:.5f}. The one-mode moment-curvature estimate "
      "differs from the summed loads as the paper warns.\n")
    # nonlinear response
    w("## Nonlinear transient from the Eq. 29 initial condition (four revolutions)\n")
    def dev(pred, kind):
        return [max(r.get(f"nl_dev_{kind}_M_out", np.nan), r.get(f"nl_dev_{kind}_M_in", np.nan))
                for k, r in resp.items() if k[0] == "cyc" and r.get("status") == "ok" and pred(k)]

    paper_case = lambda k: (not k[2]) and k[3] == 0.0  # noqa: E731  theta_GS = 0, no shadow (the paper's cases)
    devs_p_mc, devs_p_fs = dev(paper_case, "mc"), dev(paper_case, "root")
    devs = dev(lambda k: True, "root")
    devs_mc = dev(lambda k: True, "mc")
    w(f"Largest deviation of the nonlinear root moments from the linear steady state over four revolutions, "
      f"relative to the cyclic amplitude, for the paper's cases (0.05 <= V0/(Omega R) <= 0.40, theta_GS = 0, "
      f"beta_p = 7 deg, x_A/l = 0.001, no shadow): {100 * np.nanmax(devs_p_mc):.2f} % by moment-curvature, "
      f"{100 * np.nanmax(devs_p_fs):.2f} % by force summation (the paper: within 5 %). Over all our cases, "
      f"trimmed and with full shadow too: {100 * np.nanmax(devs_mc):.1f} % and {100 * np.nanmax(devs):.1f} %, the "
      "largest in-plane with full shadow at high wind, where the lightly damped lag transient of the nonlinear "
      "orbit has not died out in four revolutions.\n")
    # modes
    w("## Convergence with the number of modes (V0/(Omega R) = 0.10, A = 0.3)\n")
    w("Exponents (linear) of every mode, and the cyclic root moments (nondimensional) by moment-curvature (mc) "
      "and force summation (fs); the paper warns that one mode is inadequate for root moments.\n")
    for n in (1, 2, 3, 4):
        r = results[("modes", n)]
        zl = r.get("zeta_linear", {})
        c = resp[("modes", n)]
        w(f"- N = {n}: dMy mc {c['dmc_M_out']:.5f} fs {c['droot_M_out']:.5f}, dMz mc {c['dmc_M_in']:.5f} fs "
          f"{c['droot_M_in']:.5f}; zeta: " + ", ".join(f"{k} {v:.5f}" for k, v in zl.items()) + "\n")
    # sensitivity
    w("## Sensitivity to the reconstructed Mod-0 data (untrimmed, beta_p = 7 deg)\n")
    w("| variant | lag zeta at 0.10 | lag zeta at 0.30 | linearized at 0.30 | dMy (force summation) at 0.10 |\n"
      "|---|---|---|---|---|\n")
    for name, t in sens.items():
        w(f"| {name} | {t['lag_0.10']:.5f} | {t['lag_0.30']:.5f} | {t['lagN_0.30']:.5f} | {t['dMy_fs_0.10']:.5f} |\n")
    L.extend(zeta_section)
    # conclusions
    w("\n## The paper's five conclusions\n")
    all_lag = np.concatenate([sw[(f, b)].zeta("lag 1") for f in ("fig6", "fig7") for b in PRECONES])
    all_lagN = np.concatenate([sw[(f, b)].zeta("lag 1", "linearized") for f in ("fig6", "fig7") for b in PRECONES])
    w(f"1. *The Mod-0 configuration is a basically stable design.* Lag (the least stable elastic mode after "
      f"torsion) stays at zeta <= {np.nanmax(all_lag):.5f} (linear) and {np.nanmax(all_lagN):.5f} (linearized) over "
      "all cases; flap is strongly damped. Torsion is neutral to weakly unstable for x_A > 0 in this model (no "
      "torsional aerodynamic damping), so we support the conclusion for flap and lag and cannot confirm it for "
      "torsion.\n")
    z6 = np.array([z(("fig6", 7.0, v), "lag 1") for v in V])
    z7 = np.array([z(("fig7", 7.0, v), "lag 1") for v in V])
    w(f"2. *Stability and response are sensitive to the mode of operation.* Lag zeta at V0/(Omega R) = 0.40: "
      f"{z6[-1]:.5f} untrimmed vs {z7[-1]:.5f} trimmed; the cyclic out-of-plane moment at 0.40 without shadow: "
      f"{cyc[-1, 3]:.5f} (theta_GS = 0) vs {cyc[-1, 11]:.5f} (trimmed), force summation.\n")
    zb = {b: np.array([z(("fig6", b, v), "lag 1") for v in V]) for b in PRECONES}
    w("3. *Stability can be sensitive to precone depending on the mode of operation.* Untrimmed lag zeta at 0.40: "
      + ", ".join(f"{zb[b][-1]:.5f} (beta_p = {b})" for b in PRECONES) + ".\n")
    w(f"4. *The tower shadow changes the out-of-plane response considerably but leaves stability unchanged.* "
      f"See the shadow section: the flap response changes by {np.max(np.abs(g1 - g0)):.4f} l at the tip, lag zeta "
      "by the percentages listed.\n")
    dz = np.nanmax(np.abs(np.array(all_lag) - np.array(all_lagN)))
    w(f"5. *Nonlinear terms can affect the linearized stability boundaries but hardly the response.* Largest "
      f"|zeta_linear - zeta_linearized| for lag: {dz:.5f} (against lag zeta values of order 0.02); root moments of "
      f"the nonlinear transient within {100 * np.nanmax(devs_p_mc):.2f} % of the linear steady state for the "
      "paper's cases.\n")
    p = out / "report.md"
    p.write_text("".join(s if s.endswith("\n") else s + "\n" for s in L))
    return p
