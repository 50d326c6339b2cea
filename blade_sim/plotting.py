"""Plots (matplotlib, headless Agg backend) of library results."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_modes", "plot_sweep", "plot_campbell", "pyplot", "save_figure", "finish_axes"]


def pyplot():
    """matplotlib's pyplot on the Agg backend (files only, no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_modes(modes, path: str | Path, title: str | None = None) -> Path:
    """Draw the flap, lag and torsion mode shapes of a RotatingModes result (tip value 1) to a PNG file."""
    plt = pyplot()
    from .modes import DOFS

    xb = np.linspace(0.0, 1.0, 201)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    for ax, dof in zip(axes, DOFS):
        shapes = modes.evaluate(dof, xb)
        for k, (s, pr, hz) in enumerate(zip(shapes, modes.per_rev(dof), modes.hz(dof))):
            ax.plot(xb, s, label=f"mode {k + 1}: {pr:.3f}/rev, {hz:.3f} Hz")
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_title(dof)
        ax.set_xlabel("x / l")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mode shape (tip = 1)")
    rpm = modes.rotor_speed * 30 / np.pi
    fig.suptitle(title or f"{modes.blade.name}: uncoupled rotating modes at {rpm:.2f} rpm, "
                 f"precone {np.degrees(modes.precone):.1f} deg")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_response(result, Omega: float, path: str | Path, title: str | None = None) -> Path:
    """Tip flap and lag deflections against azimuth, one line per revolution (the settling shows), and the root
    moments of the last revolution by force summation and by moment-curvature (nondimensional, M_b Omega^2 l^2)."""
    plt = pyplot()
    t = result.t
    psi = Omega * (t - t[0])
    rev = np.maximum(np.floor(psi / (2 * np.pi) - 1e-9), 0).astype(int)  # the end of a revolution belongs to it
    fig, axes = plt.subplots(2, 2, figsize=(13, 8))
    n_rev = rev.max() + 1
    cmap = plt.get_cmap("viridis")
    for k in range(n_rev):
        sel = rev == k
        if sel.sum() < 2:
            continue
        az = np.degrees(psi[sel] - 2 * np.pi * k)
        col = cmap(k / max(1, n_rev - 1))
        lab = f"rev {k + 1}" if (k in (0, n_rev - 1) or n_rev <= 6) else None
        axes[0, 0].plot(az, result["tip_flap"][sel], color=col, label=lab)
        axes[0, 1].plot(az, result["tip_lag"][sel], color=col, label=lab)
    axes[0, 0].set_title("tip flap deflection (downwind +)")
    axes[0, 1].set_title("tip lag deflection (against rotation +)")
    for ax in axes[0]:
        ax.set_xlabel("azimuth psi (deg, 0 = blade down, tower shadow)")
        ax.set_ylabel("m")
        ax.set_xlim(0, 360)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    last = result.last_revolution(Omega)
    az = np.degrees(np.mod(psi[last], 2 * np.pi))
    order = np.argsort(az)
    s = result.moment_scale
    for ax, fs, mc, name in ((axes[1, 0], "root_M_out", "mc_M_out", "out-of-plane"),
                             (axes[1, 1], "root_M_in", "mc_M_in", "in-plane")):
        ax.plot(az[order], result[fs][last][order] / s, label="force summation")
        ax.plot(az[order], result[mc][last][order] / s, "--", label="moment-curvature")
        ax.set_title(f"{name} root bending moment, last revolution")
        ax.set_xlabel("azimuth psi (deg)")
        ax.set_ylabel("M / (M_b Omega^2 l^2)")
        ax.set_xlim(0, 360)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title or f"{result.scenario_name}: response over {n_rev} revolutions")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_sweep(res, path: str | Path, title: str | None = None) -> Path:
    """zeta (units of Omega) of every mode against the swept parameter, linear dashed, linearized solid."""
    plt = pyplot()
    x = res.values()
    labels = res.labels()
    fig, axes = plt.subplots(1, len(labels), figsize=(4.2 * max(1, len(labels)), 4), squeeze=False)
    for ax, lab in zip(axes[0], labels):
        ax.plot(x, res.zeta(lab, "linear"), "--o", ms=3, label="linear")
        zn = res.zeta(lab, "linearized")
        if np.any(np.isfinite(zn)):
            ax.plot(x, zn, "-s", ms=3, label="linearized ('nonlinear')")
        ax.axhline(0.0, color="0.5", lw=0.7)
        ax.set_title(lab)
        ax.set_xlabel(res.name)
        ax.set_ylabel("zeta / Omega")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title or f"Floquet exponents along {res.name}" + (" (trimmed)" if res.trimmed else ""))
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110, format="png")  # PNG whatever the name ends with (a .part file being written)
    plt.close(fig)
    return path


def plot_campbell(c, path: str | Path, damping: str = "ratio", max_hz: float | None = None, harmonics: int = 8,
                  title: str | None = None) -> Path:
    """A Campbell diagram (``blade_sim.campbell.Campbell``) as a PNG: frequency (Hz) of every mode against the swept
    value with the harmonics 1P .. ``harmonics``P (nP = n Omega / (2 pi)), and below it the damping, ``damping``
    "ratio" (-zeta / |lambda|) or "zeta" (units of Omega); linearized solid, linear dashed. max_hz: the frequency
    axis' top (default: above the highest mode and harmonic)."""
    plt = pyplot()
    from matplotlib.lines import Line2D

    x = c.values
    fig, (af, ad) = plt.subplots(2, 1, figsize=(10, 9), sharex=True, gridspec_kw={"height_ratios": (3, 2)})
    cmap = plt.get_cmap("tab10" if len(c.labels) <= 10 else "tab20")
    styles = {"linearized": ("-", "o"), "linear": ("--", None)}
    kinds = sorted(c.kinds, key=lambda k: k != "linearized")  # the linearized system first, when computed
    rev = c.rev_hz()
    f_top, off_scale = max_hz, []
    if f_top is None:  # above the harmonics and the modes among them; a mode far above them named at the top
        hz = np.nanmin(np.stack([c.hz(k) for k in kinds]), axis=(0, 1)) if len(x) else np.zeros(0)
        gap = 1.5 * harmonics * float(np.nanmax(rev, initial=0.0))
        off_scale = [m for m in range(len(c.labels)) if np.isfinite(hz[m]) and hz[m] > gap]
        keep = [m for m in range(len(c.labels)) if m not in off_scale]
        f_all = np.concatenate([c.hz(k)[:, keep].ravel() for k in kinds] + [harmonics * rev])
        f_top = 1.08 * float(np.nanmax(f_all, initial=0.0)) if np.any(np.isfinite(f_all)) else 1.0
    for n in range(1, harmonics + 1):
        y = n * rev
        af.plot(x, y, color="0.55", lw=0.8, zorder=1)
        above = np.nonzero(y > f_top)[0]
        if not above.size:  # the label at the right end, else where the line leaves the top
            af.annotate(f"{n}P", (x[-1], y[-1]), xytext=(3, 0), textcoords="offset points", fontsize=8,
                        color="0.35", va="center", annotation_clip=False)
        elif above[0] > 0:
            k = above[0]
            xt = x[k - 1] + (x[k] - x[k - 1]) * (f_top - y[k - 1]) / (y[k] - y[k - 1])
            af.annotate(f"{n}P", (xt, f_top), xytext=(0, 2), textcoords="offset points", fontsize=8,
                        color="0.35", ha="center", va="bottom", annotation_clip=False)
    for m in range(len(c.labels)):
        col = cmap(m % cmap.N)
        for k in kinds:
            ls, mk = styles[k]
            af.plot(x, c.hz(k)[:, m], ls=ls, marker=mk, ms=3, color=col, lw=1.6 if ls == "-" else 1.1, zorder=3)
            d = c.damping_ratio(k)[:, m] if damping == "ratio" else c.zeta[k][:, m]
            ad.plot(x, d, ls=ls, marker=mk, ms=3, color=col, lw=1.6 if ls == "-" else 1.1)
    af.set_ylim(0.0, f_top)
    if off_scale:
        af.text(0.01, 0.98, "off the scale (--max-hz to show): " + ", ".join(
            f"{c.labels[m]} {np.nanmedian(c.hz(kinds[0])[:, m]):.3g} Hz" for m in off_scale), transform=af.transAxes,
            ha="left", va="top", fontsize=9, color="0.25")
    af.set_ylabel("frequency (Hz)")
    ad.axhline(0.0, color="0.4", lw=0.8)
    ad.set_ylabel("damping ratio -zeta / |lambda| (> 0 damped)" if damping == "ratio"
                  else "zeta, units of Omega (< 0 damped)")
    ad.set_xlabel(c.name)
    for ax in (af, ad):
        ax.grid(alpha=0.3)
        ax.set_xlim(x.min(), x.max())
    handles = [Line2D([], [], color=cmap(m % cmap.N), lw=2, label=lab) for m, lab in enumerate(c.labels)]
    handles += [Line2D([], [], color="k", ls=styles[k][0], marker=styles[k][1], ms=3,
                       label="linearized ('nonlinear')" if k == "linearized" else "linear") for k in kinds]
    handles.append(Line2D([], [], color="0.55", lw=0.8, label="nP = n Omega / (2 pi)"))
    fig.legend(handles=handles, loc="center left", bbox_to_anchor=(0.99, 0.5), fontsize=9, frameon=False)
    system = "rotor on its tower" if c.system == "rotor-tower" else "isolated blade"
    fig.suptitle(title or f"{c.scenario}: Campbell diagram along {c.name}, {system}"
                 + (" (trimmed)" if c.trimmed else ""))
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110, format="png", bbox_inches="tight")
    plt.close(fig)
    return path


def save_figure(fig, path):
    """Lay out, write (PNG) and close a figure; returns the path."""
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def plot_trim(tc, tc0, path):
    """Fig. 4: collective pitch for constant power against V0/(Omega R); untrimmable points marked."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(tc.V0_bar, np.degrees(tc.theta_GS), "-o", ms=3, label="momentum inflow (trim)")
    ax.plot(tc0.V0_bar, np.degrees(tc0.theta_GS), "--", label="no induced velocity (comparison)")
    bad = np.array([s != "trimmed" for s in tc.status])
    if bad.any():
        ax.plot(tc.V0_bar[bad], np.zeros(bad.sum()), "rx", label="untrimmable (Betz): max power below 133 kW")
    ax.axvline(0.10, color="0.6", lw=0.7, ls=":")
    finish_axes(ax, "V0 / (Omega R)", "theta_GS (deg)", "Fig. 4: constant-power (133 kW) trim, rigid blade", 8)
    return save_figure(fig, path)


def finish_axes(ax, xlabel, ylabel, title, fontsize):
    """The zero line, labels, title, grid and legend of a paper figure's axes."""
    ax.axhline(0, color="0.6", lw=0.7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=fontsize)


def plot_paper_fig5(rows, path):
    """Fig. 5: zeta of flap, lag, torsion against x_A/l (trimmed)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, (i, name) in zip(axes, ((1, "flap"), (3, "lag"), (5, "torsion"))):
        ax.plot(rows[:, 0], rows[:, i], "--o", ms=3, label="linear")
        ax.plot(rows[:, 0], rows[:, i + 1], "-s", ms=3, label="linearized")
        finish_axes(ax, "x_A / l", "zeta / Omega", name, 8)
    fig.suptitle("Fig. 5: effect of the aerodynamic offset, V0/(Omega R) = 0.10, trimmed")
    return save_figure(fig, path)


def plot_paper_lag(rows, precones, path, what):
    """Figs. 6-7: lag zeta against V0/(Omega R) for several precones, linear and linearized."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.8))
    for k, b in enumerate(precones):
        c = f"C{k}"
        ax.plot(rows[:, 0], rows[:, 1 + 2 * k], "--", color=c, label=f"beta_p = {b} deg, linear")
        ax.plot(rows[:, 0], rows[:, 2 + 2 * k], "-", color=c, marker="o", ms=3, label=f"beta_p = {b} deg, linearized")
    finish_axes(ax, "V0 / (Omega R)", "lag zeta / Omega", f"lag stability, {what}", 7)
    return save_figure(fig, path)


def plot_paper_fig8(resp, path):
    """Fig. 8: steady-state flap and lag tip responses for shadow amplitudes A."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for A in (0.0, 0.5, 1.0):
        r = resp[("fig8", A)]
        axes[0].plot(r["psi_deg"], r["g"], label=f"A = {A}")
        axes[1].plot(r["psi_deg"], r["h"], label=f"A = {A}")
    for ax, name in zip(axes, ("flap g = w_tip / l", "lag h = lag_tip / l")):
        ax.set_xlabel("psi (deg)")
        ax.set_title(name)
        ax.set_xlim(0, 360)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 8: tower shadow and the steady-state response (beta_p = 7 deg, x_A/l = 0.001, "
                 "V0/(Omega R) = 0.10, theta_GS = 0, 30 deg sector)")
    return save_figure(fig, path)


def plot_paper_cyclic(rows, path_out, path_in):
    """Figs. 9-10: cyclic root moments against V0/(Omega R), theta_GS = 0 and trimmed, with and without shadow."""
    plt = pyplot()
    V = rows[:, 0]
    for path, off, name in ((path_out, 0, "out-of-plane dMy"), (path_in, 1, "in-plane dMz")):
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.3), sharey=True)
        for ax, (meth, moff) in zip(axes, (("moment-curvature (the paper's)", 0), ("force summation", 2))):
            for k, (tr, A) in enumerate(((False, 0.0), (False, 1.0), (True, 0.0), (True, 1.0))):
                col = 1 + 4 * k + moff + off
                ax.plot(V, rows[:, col], ("-" if tr else "--"), marker="o", ms=3,
                        label=f"{'133 kW trim' if tr else 'theta_GS = 0'}, {'shadow A = 1' if A else 'no shadow'}")
            ax.set_title(f"{name}, {meth}")
            ax.set_xlabel("V0 / (Omega R)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        axes[0].set_ylabel("cyclic moment / (M_b Omega^2 l^2)")
        fig.suptitle(f"Fig. {9 if off == 0 else 10}: {name} cyclic root moment")
        save_figure(fig, path)
    return path_out
