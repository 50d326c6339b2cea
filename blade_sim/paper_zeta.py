"""``blade-sim paper``: the section on the paper's statement that flap and torsion zeta "stayed close to minus one".

In the paper's model on the reconstructed Mod-0 blade flap zeta is about -0.50 and torsion about 0. Two readings,
each with a table (CSV) and a figure (PNG), and the model beyond the paper:

(a) the chord: flap damping scales with the Lock number gamma = rho a c(0.75 R) R^4 / I_b (a rigid hinged blade:
    zeta = -gamma / 16), and the chord is a reconstruction; the chord scaled by 1 to 2, each point trimmed to
    133 kW at V0/(Omega R) = 0.10 (``CHORD_SCALES``);
(b) the integration: a classical RK4 transition matrix with n steps a revolution multiplies a mode
    exp(i omega psi) by R(i omega h) a step (h = 2 pi / n, R the RK4 stability polynomial), so it shifts zeta by
    n ln|R(i omega h)| / (2 pi): about -1 for the 29.6/rev torsion at n = 128 (``RK4_STEPS``);
(c) the quasi-steady pitch-rate and apparent-mass terms (``[model] pitch_rate_terms``): torsion zeta along the
    V0 sweep, and the lag figures 6-7 again with them.
"""

from __future__ import annotations

import math
import tomllib
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

__all__ = ["case_scenario", "CHORD_SCALES", "RK4_STEPS", "chord_study", "rk4_study", "rk4_zeta_shift", "lock_number",
           "pitch_rate_jobs", "section"]

CHORD_SCALES = (1.0, 1.25, 1.5, 1.75, 2.0)
RK4_STEPS = (96, 128, 160, 200, 250, 300, 360)
DOFS = ("flap 1", "lag 1", "torsion 1")


def case_scenario(case, **kw):
    """The paper's case as a Scenario: ``case`` the scenario text of keywords (``blade_sim.paper.case_text``,
    passed in: this module is below ``blade_sim.paper``)."""
    from .scenario import scenario_from_dict

    return scenario_from_dict(tomllib.loads(case(**kw)), "paper.toml", "", Path("."))


def lock_number(blade, turbine) -> float:
    """gamma = rho a c(0.75 R) R^4 / I_b, I_b = int m r^2 dx about the shaft (r = e1 + x cos beta_p)."""
    cb = math.cos(blade.precone)
    R = blade.hub_offset + blade.length * cb
    x = np.linspace(0.0, blade.length, 2001)
    Ib = float(np.trapezoid(np.interp(x, blade.r, blade.mass) * (blade.hub_offset + x * cb) ** 2, x))
    c75 = float(np.interp((0.75 * R - blade.hub_offset) / cb, blade.r, blade.chord))
    return turbine.rho * turbine.lift_slope * c75 * R**4 / Ib


def chord_study(case, scales=CHORD_SCALES, V_bar: float = 0.10) -> np.ndarray:
    """(a) Rows per chord scale: scale, Lock number, -gamma/16, trimmed theta_GS (deg), angle of attack (deg) and
    lift coefficient a sin(alpha_e) at 0.75 R, shaft power (kW), flap zeta linear and linearized, lag and torsion
    zeta (linear). The Fig. 8 case of ``case`` (see ``case_scenario``; beta_p = 7 deg, x_A/l = 0.001, no shadow),
    trimmed to 133 kW at V_bar."""
    from .model import build_model
    from .operating import operating_point, trim_scenario
    from .stability import stability

    base = case_scenario(case, V_bar=V_bar)
    rows = []
    for f in scales:
        sc, tp = trim_scenario(replace(base, blade=base.blade.scaled(chord=f)))
        if tp.status != "trimmed":
            rows.append([f] + [np.nan] * 10)
            continue
        model = build_model(sc.blade, sc.options, sc.turbine)
        inputs, pt = operating_point(sc, model)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the torsion of the paper's model is weakly unstable: noted elsewhere
            st = stability(model, inputs)
        rr = model.rigid_rotor
        _, _, alpha = rr.section_loads(inputs.V0, inputs.nu, inputs.theta_GS)
        a75 = float(np.interp(0.75 * (sc.blade.hub_offset + sc.blade.length * math.cos(sc.blade.precone)), rr.r, alpha))
        gam = lock_number(sc.blade, sc.turbine)
        rows.append([f, gam, -gam / 16, math.degrees(tp.theta_GS), math.degrees(a75),
                     sc.turbine.lift_slope * math.sin(a75), pt.power / 1e3, st.zeta("flap 1"),
                     st.zeta("flap 1", "linearized"), st.zeta("lag 1"), st.zeta("torsion 1")])
    return np.array(rows)


CHORD_HEADER = ("chord_scale,lock_number,minus_lock_over_16,theta_GS_deg,alpha_075R_deg,CL_075R,power_kW,flap_L,"
                "flap_N,lag_L,torsion_L")


def rk4_zeta_shift(omega: float, n: int) -> float:
    """The zeta shift (units of Omega) of a mode of frequency omega (per rev) under n classical RK4 steps a
    revolution: n ln|R(i x)| / (2 pi), x = omega 2 pi / n, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24."""
    x = omega * 2 * math.pi / n
    return n * math.log(abs(complex(1 - x**2 / 2 + x**4 / 24, x - x**3 / 6))) / (2 * math.pi)


def rk4_study(case, steps=RK4_STEPS, V_bar: float = 0.10):
    """(b) The linear system's exponents of the Fig. 8 case from the RK4 transition matrix with n steps a
    revolution against the converged Magnus ones. Returns (rows, reference): rows n, torsion zeta RK4, Magnus,
    RK4 - Magnus, the closed-form shift (``rk4_zeta_shift`` at the converged torsion frequency), and the flap and
    lag changes RK4 - Magnus; reference: {label: (zeta, omega)} of the converged exponents and "step_error"."""
    from .model import build_model
    from .operating import operating_point
    from .stability import stability

    sc = case_scenario(case, V_bar=V_bar)
    model = build_model(sc.blade, sc.options, sc.turbine)
    inputs, _ = operating_point(sc, model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = stability(model, inputs, linearized=False, check_steps=True)
        res = {n: stability(model, inputs, linearized=False, method="rk4", n_steps=n) for n in steps}
    lin = ref.linear
    om = {lab: max(abs(o) for o, lb in zip(lin.omega, lin.labels) if lb == lab) for lab in DOFS}
    z = {lab: ref.zeta(lab) for lab in DOFS}
    rows = [[n, res[n].zeta("torsion 1"), z["torsion 1"], res[n].zeta("torsion 1") - z["torsion 1"],
             rk4_zeta_shift(om["torsion 1"], n), res[n].zeta("flap 1") - z["flap 1"],
             res[n].zeta("lag 1") - z["lag 1"]] for n in steps]
    reference = {lab: (z[lab], om[lab]) for lab in DOFS}
    reference["step_error"] = ref.step_error
    reference["magnus_steps"] = ref.n_steps
    return np.array(rows), reference


RK4_HEADER = "steps_per_rev,torsion_rk4,torsion_magnus,torsion_shift,torsion_shift_predicted,flap_shift,lag_shift"


def pitch_rate_jobs(V, precones) -> dict:
    """The stability jobs of (c) for ``blade_sim.paper``'s pool: Figs. 6 (untrimmed) and 7 (trimmed) with the
    pitch-rate terms, keys ("pr_fig6" / "pr_fig7", precone, V_bar)."""
    jobs = {}
    for b in precones:
        for vb in V:
            jobs[("pr_fig6", b, vb)] = (dict(V_bar=float(vb), precone=b, pitch_rate=True), False)
            jobs[("pr_fig7", b, vb)] = (dict(V_bar=float(vb), precone=b, pitch_rate=True), True)
    return jobs


def _plot_chord(rows, path):
    from .plotting import finish_axes, pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    ax[0].plot(rows[:, 0], rows[:, 7], "o-", label="flap zeta, linear (this model)")
    ax[0].plot(rows[:, 0], rows[:, 2], "s--", label="-gamma/16 (rigid hinged blade)")
    ax[0].axhline(-1.0, color="k", ls=":", lw=1, label="the paper's 'close to minus one'")
    finish_axes(ax[0], "chord scale (x Mod-0 reconstruction)", "zeta / Omega", "flap, trimmed to 133 kW at 0.10", 8)
    ax[1].plot(rows[:, 0], rows[:, 5], "o-", label="C_L at 0.75 R")
    ax[1].plot(rows[:, 0], rows[:, 3] / 10, "s--", label="theta_GS / 10 deg")
    finish_axes(ax[1], "chord scale", "", "the trim: lift coefficient and pitch", 8)
    return save_figure(fig, path)


def _plot_rk4(rows, path):
    from .plotting import finish_axes, pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.6))
    ax.plot(rows[:, 0], rows[:, 1], "o-", label="torsion zeta, RK4 transition matrix")
    ax.plot(rows[:, 0], rows[:, 2] + rows[:, 4], "x--", label="converged + n ln|R(i omega h)| / 2 pi")
    ax.axhline(rows[0, 2], color="C2", lw=1, label=f"converged (Magnus) {rows[0, 2]:+.4f}")
    ax.axhline(-1.0, color="k", ls=":", lw=1, label="-1")
    finish_axes(ax, "RK4 steps per revolution", "zeta / Omega", "torsion: numerical damping of RK4", 8)
    return save_figure(fig, path)


def _plot_torsion(V, cols, path):
    from .plotting import finish_axes, pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.6))
    for k, (name, z) in enumerate(cols.items()):
        ax.plot(V, z, "o-" if "pitch-rate" in name else "--", color=f"C{k // 2}", ms=3, label=name)
    finish_axes(ax, "V0 / (Omega R)", "torsion zeta / Omega", "torsion, beta_p = 7 deg, x_A/l = 0.001", 7)
    return save_figure(fig, path)


def section(case, out: Path, V, precones, results: dict, sw: dict, quick: bool) -> list[str]:
    """Compute (a) and (b) on the scenarios of ``case`` (``case_scenario``), collect (c) from the pool's ``results``
    (``pitch_rate_jobs``) beside the paper's sweeps ``sw`` (``blade_sim.paper``), write the tables and figures into
    out and return the report's lines."""
    from . import plotting
    from .sweep import SweepResult

    L = []
    w = L.append
    w("## The paper's 'zeta close to minus one' for flap and torsion\n")
    w("The paper says the flap and torsion zeta 'stayed close to minus one'; in its model on our blade flap is "
      "about -0.50 and torsion about 0. Two readings explain it with numbers.\n")
    # (a)
    ch = chord_study(case)
    np.savetxt(out / "zeta_flap_chord.csv", ch, delimiter=",", fmt="%.6g", header=CHORD_HEADER, comments="")
    _plot_chord(ch, out / "zeta_flap_chord.png")
    w("### (a) The chord: flap damping scales with the Lock number\n")
    w("The Mod-0 chord is a reconstruction (blade_sim/data/mod0.toml, sized to the 133 kW design point). Scaled by "
      "a factor, each point trimmed to 133 kW at V0/(Omega R) = 0.10 (Fig. 8 case: beta_p = 7 deg, "
      "x_A/l = 0.001); gamma = rho a c(0.75 R) R^4 / I_b, C_L = a sin(alpha_e) of the rigid blade at 0.75 R. "
      "A rigid hinged blade has flap zeta = -gamma/16.\n")
    w("| chord scale | Lock number | -gamma/16 | theta_GS (deg) | alpha at 0.75 R (deg) | C_L at 0.75 R | "
      "flap zeta linear | linearized | lag zeta | torsion zeta |\n|---|---|---|---|---|---|---|---|---|---|\n")
    for r in ch:
        w(f"| {r[0]:.2f} | {r[1]:.2f} | {r[2]:.3f} | {r[3]:.3f} | {r[4]:.2f} | {r[5]:.3f} | {r[7]:.4f} | "
          f"{r[8]:.4f} | {r[9]:.5f} | {r[10]:.5f} |\n")
    ok = np.isfinite(ch[:, 7])
    f1 = float(np.interp(-1.0, ch[ok, 7][::-1], ch[ok, 0][::-1], left=np.nan, right=np.nan))
    w(f"Flap zeta goes from {ch[0, 7]:.3f} to {ch[-1, 7]:.3f} as the chord doubles (ratio "
      f"{ch[-1, 7] / ch[0, 7]:.3f}; -gamma/16 doubles exactly), at the same 133 kW with a lower lift coefficient "
      f"({ch[0, 5]:.3f} to {ch[-1, 5]:.3f} at 0.75 R) and pitch ({ch[0, 3]:.2f} to {ch[-1, 3]:.2f} deg). "
      + (f"Flap zeta = -1 at a chord about {f1:.2f} times ours (interpolated): " if np.isfinite(f1) else
         "Flap zeta does not reach -1 in this range: ")
      + "the paper's 'close to minus one' for flap is a matter of the chord (the Lock number), which the paper "
      f"does not give. Torsion stays near 0 at every chord ({np.nanmin(ch[:, 10]):.4f} .. "
      f"{np.nanmax(ch[:, 10]):.4f}): the chord does not explain it. ![zeta_flap_chord](zeta_flap_chord.png)\n")
    # (b)
    rk, ref = rk4_study(case)
    np.savetxt(out / "zeta_torsion_rk4.csv", rk, delimiter=",", fmt="%.6g", header=RK4_HEADER, comments="")
    _plot_rk4(rk, out / "zeta_torsion_rk4.png")
    zt, omt = ref["torsion 1"]
    w("### (b) The integration: an RK4 transition matrix damps the torsion mode\n")
    w(f"The linear system's monodromy at the Fig. 8 case from the classical RK4 fundamental matrix with n steps a "
      f"revolution, against the converged one (fourth-order Magnus, {ref['magnus_steps']} steps; change with twice "
      f"the steps {ref['step_error']:.1e}): torsion zeta {zt:+.6f} at omega = {omt:.3f}/rev. A mode "
      "exp(i omega psi) gains the factor |R(i omega h)| a step (R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24, "
      "h = 2 pi / n), so zeta shifts by n ln|R(i omega h)| / (2 pi), the column 'predicted shift'.\n")
    w("| steps/rev | torsion zeta RK4 | RK4 - converged | predicted shift (closed form) | flap change | lag change |\n"
      "|---|---|---|---|---|---|\n")
    for r in rk:
        w(f"| {int(r[0])} | {r[1]:.4f} | {r[3]:.4f} | {r[4]:.4f} | {r[5]:.1e} | {r[6]:.1e} |\n")
    i128 = int(np.argmin(np.abs(rk[:, 0] - 128)))
    w(f"At {int(rk[i128, 0])} steps a revolution (a 2.8 deg step) RK4 prints torsion zeta {rk[i128, 1]:.3f}, "
      f"while flap and lag change by at most {np.max(np.abs(rk[i128, 5:])):.0e}: an integration of the transition "
      "matrix at a step of that size (a plausible economy in 1979) could have printed torsion 'close to minus one' "
      "with flap and lag right. The damping is the "
      "integrator's, not the blade's. ![zeta_torsion_rk4](zeta_torsion_rk4.png)\n")
    # (c)
    w("### (c) Beyond the paper: the pitch-rate terms\n")
    if not any(k[0] == "pr_fig6" for k in results):
        w("(not computed in this run)\n")
        return L
    prs = {}
    for b in precones:
        for fig in ("fig6", "fig7"):
            prs[(fig, b)] = SweepResult("V0_over_tip_speed", tuple(results[(f"pr_{fig}", b, v)] for v in V),
                                        fig == "fig7")
    cols = {}
    for fig, lab in (("fig6", "untrimmed"), ("fig7", "trimmed")):
        cols[f"paper's model, {lab}"] = sw[(fig, 7.0)].zeta("torsion 1")
        cols[f"pitch-rate, {lab}"] = prs[(fig, 7.0)].zeta("torsion 1")
    trows = np.column_stack([V] + [prs[(f, b)].zeta("torsion 1", k) for f in ("fig6", "fig7") for b in precones
                                   for k in ("linear", "linearized")])
    np.savetxt(out / "zeta_torsion_pitch_rate.csv", trows, delimiter=",", fmt="%.6g", comments="",
               header="V0_bar," + ",".join(f"torsion_{k}_beta{b}_{'theta0' if f == 'fig6' else 'trim'}"
                                           for f in ("fig6", "fig7") for b in precones for k in ("L", "N")))
    _plot_torsion(V, cols, out / "zeta_torsion_pitch_rate.png")
    allt = trows[:, 1:]
    w("With the quasi-steady pitch-rate and apparent-mass terms (`[model] pitch_rate_terms = true`, "
      "blade_sim.model.aero), the same sweeps as Figs. 6-7 (beta_p = 0, 3.5, 7 deg; untrimmed and trimmed):\n")
    w("| V0/(Omega R) | torsion, paper's model (theta_GS = 0) | pitch-rate (theta_GS = 0) | paper's model "
      "(trimmed) | pitch-rate (trimmed) |\n|---|---|---|---|---|\n")
    c = list(cols.values())
    for i, v in enumerate(V):
        w(f"| {v:.3f} | {c[0][i]:.5f} | {c[1][i]:.4f} | {c[2][i]:.5f} | {c[3][i]:.4f} |\n")
    fin_t = allt[np.isfinite(allt)]
    w(f"Torsion zeta with the pitch-rate terms: {np.nanmin(allt):.3f} .. {np.nanmax(allt):.3f} over all precones and "
      f"both modes of operation (linear and linearized); negative at every point: {bool(np.all(fin_t < 0))}. The "
      "pitch-rate terms make torsion a damped mode (the paper's model leaves it at +0.001, set by x_A alone), at "
      f"about {abs(np.nanmean(allt)):.2f} in zeta, not 1: a physical reading of the paper's 'close to minus one' "
      f"for torsion would need about {1 / abs(np.nanmean(allt)):.0f} times this damping; the RK4 reading (b) "
      "needs none. "
      "![zeta_torsion_pitch_rate](zeta_torsion_pitch_rate.png)\n")
    # lag figures with the pitch-rate terms
    w("#### Figs. 6-7 with the pitch-rate terms: do the conclusions stand?\n")
    lag = {}
    for fig, label in (("fig6", "untrimmed (theta_GS = 0)"), ("fig7", "trimmed (133 kW)")):
        rows = np.column_stack([V] + [prs[(fig, b)].zeta("lag 1", k) for b in precones
                                      for k in ("linear", "linearized")])
        np.savetxt(out / f"{fig}_lag_pitch_rate.csv", rows, delimiter=",", fmt="%.6g", comments="",
                   header="V0_bar," + ",".join(f"lag_{k}_beta{b}" for b in precones for k in ("L", "N")))
        plotting.plot_paper_lag(rows, precones, out / f"{fig}_lag_pitch_rate.png", f"{label}, pitch-rate terms")
        base = np.column_stack([V] + [sw[(fig, b)].zeta("lag 1", k) for b in precones
                                      for k in ("linear", "linearized")])
        lag[fig] = (base, rows)
        d = rows[:, 1:] - base[:, 1:]
        w(f"- {'Fig. 6' if fig == 'fig6' else 'Fig. 7'}, {label}: lag zeta (linear and linearized, all precones) "
          f"{np.nanmin(rows[:, 1:]):.5f} .. {np.nanmax(rows[:, 1:]):.5f} with the pitch-rate terms, "
          f"{np.nanmin(base[:, 1:]):.5f} .. {np.nanmax(base[:, 1:]):.5f} in the paper's model; largest change "
          f"{np.nanmax(np.abs(d)):.5f} (mean {np.nanmean(d):+.5f}). ![{fig}_pr]({fig}_lag_pitch_rate.png)\n")
    w("| conclusion | the paper's model | with the pitch-rate terms |\n|---|---|---|\n")
    k7 = list(precones).index(7.0) if 7.0 in precones else len(precones) - 1

    def onset(rows, col):
        """The first V0_bar where the lag zeta of a column is positive (none: stable over the sweep)."""
        z = rows[:, col]
        i = np.nonzero(z > 0)[0]
        return f"{rows[i[0], 0]:.3f}" if len(i) else "none"

    cells = []
    for which in (0, 1):
        b6, b7 = lag["fig6"][which], lag["fig7"][which]
        cells.append((
            f"linear onset at V0_bar {onset(b6, 1 + 2 * k7)}, linearized {onset(b6, 2 + 2 * k7)} (untrimmed, "
            f"beta_p = {precones[k7]}); trimmed: {onset(b7, 1 + 2 * k7)} / {onset(b7, 2 + 2 * k7)}",
            f"{b6[-1, 1 + 2 * k7]:.5f} untrimmed vs {b7[-1, 1 + 2 * k7]:.5f} trimmed at {V[-1]:.2f}",
            ", ".join(f"{b6[-1, 1 + 2 * k]:.5f}" for k in range(len(precones)))
            + f" untrimmed at {V[-1]:.2f} (beta_p = " + ", ".join(str(b) for b in precones) + "); trimmed "
            + ", ".join(f"{b7[-1, 1 + 2 * k]:.5f}" for k in range(len(precones)))))
    for i, name in enumerate(("1. lag stability: first unstable point", "2. mode of operation: lag zeta",
                              "3. precone: lag zeta")):
        w(f"| {name} | {cells[0][i]} | {cells[1][i]} |\n")
    def dtrim(m):
        return lag["fig6"][m][-1, 1 + 2 * k7] - lag["fig7"][m][-1, 1 + 2 * k7]

    def spread(m):
        z = lag["fig6"][m][-1, 1::2]
        return np.nanmax(z) - np.nanmin(z)

    same = all(onset(lag[f][0], c) == onset(lag[f][1], c) for f in lag for c in range(1, 1 + 2 * len(precones)))
    w(f"\nWith the pitch-rate terms the lag exponents move by at most "
      f"{max(np.nanmax(np.abs(lag[f][1][:, 1:] - lag[f][0][:, 1:])) for f in lag):.4f}; the points where lag "
      + ("turns unstable are the same in every column" if same else "turns unstable move in some columns (table)")
      + f"; untrimmed minus trimmed at {V[-1]:.2f}: " + " vs ".join(f"{dtrim(m):.5f}" for m in (0, 1))
      + " (paper's model vs pitch-rate), the spread over precone untrimmed there: "
      + " vs ".join(f"{spread(m):.5f}" for m in (0, 1))
      + (" (quick mode: every other wind speed)" if quick else "") + ".\n")
    return L
