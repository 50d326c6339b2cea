"""``blade-sim paper``: the rotor on its tower against the isolated blade, the paper's assumption 9 with numbers.

The paper analyses the isolated blade, "a valid assumption when the tower stiffness is high" (its assumption 9,
after its refs. 11-12). Here the rated two-bladed rotor on its tower (``blade_sim.rotor``; the Fig. 8 case on
the tower of scenarios/mod0_rotor_tower.toml) with the tower's frequency f_fa = f_ss swept at several modal
masses (its damping ratios kept), against the isolated blade at the same operating point (``blade_sim.stability``).

Per point: the symmetric and antisymmetric lag and flap exponents, each the exponent with the largest
participation of its group (near a resonance the label can pass to a tower mode: the share says how mixed it is),
their difference from the isolated blade's relative to it, and the tower frequency with the rotor's mass added
(``RotorTower.tower_frequencies``), per rev and over the lag frequency. The symmetric lag meets the fore-aft mode
at the lag frequency, the antisymmetric the side-side mode at the lag frequency +- 1/rev (a rotating in-plane force
seen from the ground). For a stiff tower the difference falls as the compliance 1 / (m w^2) (first-order
perturbation): the stiff, heavy limit is the isolated blade. The finding per mass (``TowerSweep.threshold``): the
swept tower frequency from which on, at every stiffer point, both lag zetas are within ``TOLERANCE`` of the
isolated blade's.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .errors import InputError, NumericalError

__all__ = ["FREQUENCIES_HZ", "MASSES_KG", "TOLERANCE", "COLUMNS", "TowerSweep", "tower_sweep", "section", "rotor_case",
           "section_lines"]

FREQUENCIES_HZ = tuple(0.5 * 2.0 ** (k / 4) for k in range(21))  # 0.5 .. 16 Hz, four a doubling, 2 Hz included
MASSES_KG = (3000.0, 9000.0, 30000.0)  # around the illustrative 9000 kg of mod0_rotor_tower.toml
TOLERANCE = 0.10  # relative: 10 % of the isolated lag zeta (-0.0225 at the rated point, i.e. about 0.002)
HALVES = ("sym", "antisym")
COLUMNS = ("m_kg", "f_hz", "f_rotor_per_rev", "f_rotor_over_lag", "n_steps",
           "sym_lag_L", "antisym_lag_L", "sym_lag_N", "antisym_lag_N", "sym_lag_share", "antisym_lag_share",
           "sym_flap_L", "antisym_flap_L", "iso_lag_L", "iso_lag_N", "iso_flap_L",
           "dev_lag_L", "dev_lag_N", "dev_flap_L", "step_error")


@dataclass(frozen=True)
class TowerSweep:
    """The sweep's table (rows of ``COLUMNS``: per mass, per tower frequency), the isolated blade's zeta (linear,
    linearized) and frequency per rev by label ("flap 1", "lag 1"), Omega (rad/s) and the rotor's mass (kg).
    dev_* columns: (coupled - isolated) / |isolated| of the half (sym, antisym) that differs more, signed."""

    table: np.ndarray
    isolated: dict
    Omega: float
    rotor_mass: float
    tolerance: float = TOLERANCE

    def col(self, name: str, mass: float | None = None) -> np.ndarray:
        """A column (rows of one mass when given, by increasing frequency)."""
        c = self.table[:, COLUMNS.index(name)]
        return c if mass is None else c[self.table[:, 0] == mass]

    @property
    def masses(self) -> tuple[float, ...]:
        return tuple(dict.fromkeys(float(m) for m in self.table[:, 0]))

    def off(self, mass: float, kind: str = "linear") -> np.ndarray:
        """Per frequency of ``mass``: the isolated lag zeta is off by more than the tolerance (or undefined)."""
        dev = self.col("dev_lag_L" if kind == "linear" else "dev_lag_N", mass)
        return ~(np.abs(dev) <= self.tolerance)

    def threshold(self, mass: float, kind: str = "linear") -> float:
        """The lowest swept tower frequency (Hz) from which on, at every stiffer point, the isolated blade's lag
        zeta is within the tolerance of both halves' (nan: not even at the stiffest point)."""
        f, off = self.col("f_hz", mass), self.off(mass, kind)
        if off[-1]:
            return math.nan
        return float(f[np.nonzero(off)[0][-1] + 1]) if off.any() else float(f[0])

    def write_csv(self, path) -> Path:
        path = Path(path)
        np.savetxt(path, self.table, delimiter=",", fmt="%.8g", header=",".join(COLUMNS), comments="")
        return path


def _lag_like(res, group: str):
    """zeta and participation share of the exponent with the largest participation in ``group``."""
    g = list(res.group_names).index(group)
    j = int(np.argmax(res.participation[g]))
    return float(res.zeta[j]), float(res.participation[g, j])


def _rows(scenario, mass: float, frequencies, linearized: bool, iso: dict) -> list[list[float]]:
    """The table's rows of one tower mass (one model for all its frequencies)."""
    from .rotor import MAGNUS_STEPS, RotorTower, rotor_of_scenario, rotor_stability

    base = rotor_of_scenario(scenario)
    rows = []
    for k, f in enumerate(frequencies):
        tower = replace(scenario.tower, m_fa=mass, f_fa=f, m_ss=mass, f_ss=f)
        system = RotorTower(base.model, base.inputs, tower, base.n_blades)
        w = system.tower_frequencies() / system.Omega
        n = max(MAGNUS_STEPS, 4 * math.ceil(float(np.max(w))))  # four steps a period of the tower mode
        vals = dict.fromkeys(COLUMNS, math.nan)
        vals.update(m_kg=mass, f_hz=f, f_rotor_per_rev=float(w[0]), f_rotor_over_lag=float(w[0]) / iso["lag 1"][2],
                    n_steps=n, iso_lag_L=iso["lag 1"][0], iso_lag_N=iso["lag 1"][1], iso_flap_L=iso["flap 1"][0])
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # the torsion of x_A/l = 0.001 is (just) unstable
                st = rotor_stability(system, linearized=linearized, n_steps=n,
                                     check_steps=k == len(frequencies) - 1)
        except NumericalError:  # a per-rev crossing: no periodic solution, the row stays nan
            rows.append([vals[c] for c in COLUMNS])
            continue
        for h in HALVES:
            vals[f"{h}_lag_L"], vals[f"{h}_lag_share"] = _lag_like(st.linear, f"{h} lag 1")
            vals[f"{h}_flap_L"] = _lag_like(st.linear, f"{h} flap 1")[0]
            if linearized:
                vals[f"{h}_lag_N"] = _lag_like(st.linearized, f"{h} lag 1")[0]
        for dev, col, ref in (("dev_lag_L", "lag_L", "iso_lag_L"), ("dev_lag_N", "lag_N", "iso_lag_N"),
                              ("dev_flap_L", "flap_L", "iso_flap_L")):
            d = [(vals[f"{h}_{col}"] - vals[ref]) / abs(vals[ref]) for h in HALVES]
            vals[dev] = max(d, key=abs)
        if st.step_error is not None:
            vals["step_error"] = st.step_error
        rows.append([vals[c] for c in COLUMNS])
    return rows


def tower_sweep(scenario, frequencies=FREQUENCIES_HZ, masses=MASSES_KG, *, linearized: bool = True) -> TowerSweep:
    """The rotor on its tower of ``scenario`` (a two-bladed scenario with a [tower] table) at each tower frequency
    (Hz, fore-aft = side-side) and modal mass (kg), against the isolated blade at its operating point. The stiffest
    point of each mass is repeated with twice the steps (the step_error column)."""
    from .rotor import rotor_of_scenario
    from .stability import stability

    if scenario.tower is None or scenario.n_blades != 2:
        raise InputError(scenario.source, "tower" if scenario.tower is None else "rotor.blades",
                         "the tower sweep needs a [tower] table and two blades (the symmetric and antisymmetric "
                         "motions)")
    frequencies = sorted(float(f) for f in frequencies)
    base = rotor_of_scenario(scenario)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        st = stability(base.model, base.inputs)
    iso = {lab: (st.zeta(lab), st.zeta(lab, "linearized"),
                 max(abs(o) for o, lb in zip(st.linear.omega, st.linear.labels) if lb == lab))
           for lab in ("flap 1", "lag 1")}
    rows = [r for m in masses for r in _rows(scenario, float(m), frequencies, linearized, iso)]
    return TowerSweep(table=np.array(rows, dtype=float), isolated=iso, Omega=base.Omega, rotor_mass=base.rotor_mass)


# ------------------------------------------------------------------------------------------------ the report

def rotor_case(case):
    """The paper's Fig. 8 case (``case``: ``blade_sim.paper.case_text``; shadow A = 0.3) on the Tower FMU's
    default tower, two blades: scenarios/mod0_rotor_tower.toml."""
    import tomllib

    from .scenario import scenario_from_dict
    from .tower import Tower

    text = case(V_bar=0.10, shadow=0.3) + "[tower]\n" + "".join(f"{k} = {v!r}\n" for k, v in Tower().to_dict().items())
    return scenario_from_dict(tomllib.loads(text), "paper_rotor_tower.toml", "", Path("."))


def _resonances(sw: TowerSweep, mass: float) -> dict:
    """The tower parameter f (Hz) at which the tower with the rotor's mass (the table's f_rotor_per_rev, in
    proportion to f) is at 1P, 2P and the lag's fixed-frame frequencies."""
    lag = sw.isolated["lag 1"][2]
    per_rev = {"1P": 1.0, "2P": 2.0, "lag - 1P": lag - 1.0, "lag": lag, "lag + 1P": lag + 1.0}
    scale = sw.col("f_hz", mass)[0] / sw.col("f_rotor_per_rev", mass)[0]
    return {k: v * scale for k, v in per_rev.items()}


def plot_tower_sweep(sw: TowerSweep, path) -> Path:
    """Lag zeta against the tower frequency, one panel a mass: both halves (linear solid, linearized dashed), the
    isolated blade's as a line with its tolerance band, shaded where the isolated zeta is off, the resonances."""
    from .plotting import pyplot, save_figure

    plt = pyplot()
    ms = sw.masses
    fig, axes = plt.subplots(1, len(ms), figsize=(5.2 * len(ms), 4.6), sharey=True, squeeze=False)
    iso, isoN = sw.isolated["lag 1"][:2]
    for ax, m in zip(axes[0], ms):
        f = sw.col("f_hz", m)
        edges = np.sqrt(f[:-1] * f[1:])
        lo = np.concatenate([[f[0]], edges])
        hi = np.concatenate([edges, [f[-1]]])
        for a, b, o in zip(lo, hi, sw.off(m)):
            if o:
                ax.axvspan(a, b, color="C3", alpha=0.12, lw=0)
        ax.axhspan(iso * (1 + sw.tolerance), iso * (1 - sw.tolerance), color="0.85", zorder=0)
        ax.axhline(iso, color="k", lw=1.2, label=f"isolated blade, linear {iso:.4f}")
        ax.axhline(isoN, color="k", lw=0.8, ls="--", label=f"isolated, linearized {isoN:.4f}")
        for i, h in enumerate(HALVES):
            ax.plot(f, sw.col(f"{h}_lag_L", m), "o-", ms=3, color=f"C{i}", label=f"{h} lag 1, linear")
            ax.plot(f, sw.col(f"{h}_lag_N", m), "--", color=f"C{i}", lw=1, label=f"{h} lag 1, linearized")
        for name, fr in _resonances(sw, m).items():
            if f[0] <= fr <= f[-1]:
                ax.axvline(fr, color="0.5", lw=0.7, ls=":")
                ax.annotate(name, (fr, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -10),
                            textcoords="offset points", fontsize=7, color="0.35", rotation=90, va="top")
        ax.set_xscale("log")
        ax.set_xlabel("tower frequency f_fa = f_ss (Hz, without the rotor)")
        ax.set_title(f"tower modal mass {m:g} kg (rotor {sw.rotor_mass:.0f} kg)", fontsize=10)
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("lag zeta (units of Omega)")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Lag zeta of the rotor on its tower and of the isolated blade; shaded: off by more than "
                 f"{100 * sw.tolerance:.0f} %, grey band: within it", fontsize=10)
    return save_figure(fig, path)


def section(case, out: Path, *, quick: bool = False) -> list[str]:
    """Run the sweep on the paper's rotor-tower case (``rotor_case``), write rotor_tower_sweep.csv/.png into
    out and return the report's lines. quick: every other frequency."""
    sc = rotor_case(case)
    freqs = FREQUENCIES_HZ[::2] if quick else FREQUENCIES_HZ
    sw = tower_sweep(sc, freqs, MASSES_KG)
    sw.write_csv(out / "rotor_tower_sweep.csv")
    plot_tower_sweep(sw, out / "rotor_tower_sweep.png")
    return section_lines(sw, sc.tower, quick)


def section_lines(sw: TowerSweep, tower, quick: bool) -> list[str]:
    """The report's lines on a tower sweep: the setting, the table, the thresholds per mass, the limits."""
    (iso, isoN, lag_rev), flap = sw.isolated["lag 1"], sw.isolated["flap 1"][0]
    ms = sw.masses
    freqs = sw.col("f_hz", ms[0])
    L = []
    w = L.append
    w("## The rotor on its tower\n")
    w("The paper's assumption 9 (no blade-tower coupling, 'valid when the tower stiffness is high', after its refs. "
      "11-12) checked: the two Mod-0 blades at the Fig. 8 case (V0/(Omega R) = 0.10, theta_GS = 0, A = 0.3) on the "
      "tower top's fore-aft and side-side modes as one periodic system (blade_sim.rotor, docs/rotor.md), the tower's "
      f"frequency f_fa = f_ss swept from {freqs[0]:g} to {freqs[-1]:.3g} Hz at modal masses "
      + ", ".join(f"{m:g}" for m in ms) + f" kg (damping ratio {tower.zeta_fa:g}; the rotor's mass "
      f"{sw.rotor_mass:.0f} kg moves with the tower top). The isolated blade at the same point: lag zeta {iso:.5f} "
      f"(linearized {isoN:.5f}) at {lag_rev:.3f}/rev, flap {flap:.4f}. Per point the symmetric and antisymmetric "
      "lag exponents (each the exponent with the largest lag participation: near a resonance it is shared with a "
      "tower mode). The symmetric lag meets the fore-aft mode at the lag frequency, the antisymmetric the "
      "side-side mode at the lag frequency +- 1/rev. Columns below: the tower frequency with the rotor's mass "
      "(per rev), the two lag zetas (linear) and the isolated lag zeta's difference from the farther one. "
      "![rotor_tower_sweep](rotor_tower_sweep.png) Table: rotor_tower_sweep.csv.\n")
    w("| tower f (Hz) | " + " | ".join(f"{m:g} kg: /rev, lag sym, antisym, difference" for m in ms)
      + " |\n|---|" + "---|" * len(ms) + "\n")
    for i, f in enumerate(freqs):
        cells = []
        for m in ms:
            def r(c, m=m, i=i):
                return sw.col(c, m)[i]
            cells.append(f"{r('f_rotor_per_rev'):.2f}, {r('sym_lag_L'):.4f}, {r('antisym_lag_L'):.4f}, "
                         f"{100 * r('dev_lag_L'):+.1f} %")
        w(f"| {f:.3g} | " + " | ".join(cells) + " |\n")
    w(f"\nThe finding, off meaning by more than {100 * sw.tolerance:.0f} % of the isolated lag zeta "
      f"({sw.tolerance * abs(iso):.4f} in zeta), in either half:\n")
    for m in ms:
        fs, fn = sw.threshold(m), sw.threshold(m, "linearized")
        f = sw.col("f_hz", m)
        dev = np.abs(sw.col("dev_lag_L", m))
        k = int(np.nanargmax(dev))
        res = _resonances(sw, m)
        fl = np.abs(sw.col("dev_flap_L", m))
        stiff = f >= fs if math.isfinite(fs) else np.zeros(len(f), bool)
        if math.isnan(fs):
            head = f"- {m:g} kg: off even at the stiffest tower swept ({f[-1]:.3g} Hz)"
        else:
            r = sw.col("f_rotor_per_rev", m)[list(f).index(fs)]
            head = (f"- {m:g} kg: the isolated blade's lag zeta represents the coupled system's from a tower of "
                    f"{fs:.3g} Hz on ({fn:.3g} Hz for the linearized system), where the tower with the rotor's mass "
                    f"is at {r:.2f}/rev, {r / lag_rev:.2f} times the lag frequency")
        below = (f"; within {100 * sw.tolerance:.0f} % everywhere in the sweep (at most {100 * dev[k]:.1f} %)"
                 if fs == f[0] else f"; off below, by up to {100 * dev[k]:.0f} % (at {f[k]:.3g} Hz) and by "
                 f"{100 * dev[0]:.0f} % at the softest tower")
        w(head + below + f"; the tower meets 1P at {res['1P']:.2f} Hz, 2P at {res['2P']:.2f} Hz, the lag at "
          f"{res['lag']:.2f} Hz and lag + 1P at {res['lag + 1P']:.2f} Hz; flap within "
          f"{100 * np.nanmax(fl[stiff], initial=0.0):.1f} % from the threshold on (up to {100 * np.nanmax(fl):.0f} % "
          f"anywhere); step error at {f[-1]:.3g} Hz {sw.col('step_error', m)[-1]:.1e}\n")
    m0 = ms[0]
    d1, d2 = (np.abs(sw.col("dev_lag_L", m0)[j]) * sw.col("f_hz", m0)[j] ** 2 for j in (-2, -1))
    text = (f"\nThe stiff end is the limit of the isolated blade: the difference falls as the tower's compliance "
            f"1 / (m w^2) (at {m0:g} kg, the difference times f^2 at the two stiffest points: {d1:.3g} and "
            f"{d2:.3g} Hz^2). The soft end is not: there the hub is a free mass m, and the blades' "
            f"{sw.rotor_mass:.0f} kg against it matter, less so for a heavier tower. ")
    zs = {h: sw.table[:, COLUMNS.index(f"{h}_lag_L")] for h in HALVES}
    h, j = max(((h, int(np.nanargmax(z))) for h, z in zs.items()), key=lambda hj: zs[hj[0]][hj[1]])
    if zs[h][j] > 0:
        text += (f"The coupled system is unstable where the isolated blade is not: {h} lag zeta up to "
                 f"{zs[h][j]:+.4f} at {sw.table[j, 0]:g} kg, {sw.table[j, 1]:.3g} Hz (near the "
                 f"{'fore-aft' if h == 'sym' else 'side-side'} mode's resonance with it). ")
    own = [j for j in range(len(sw.table)) if sw.table[j, 0] == tower.m_fa and abs(sw.table[j, 1] - tower.f_fa) < 1e-9]
    if own:
        d = sw.table[own[0], COLUMNS.index("dev_lag_L")]
        text += (f"On the scenario's own illustrative tower ({tower.m_fa:g} kg, {tower.f_fa:g} Hz) the isolated lag "
                 f"zeta is off by {100 * d:+.0f} %" + (": there the coupling is not minor. " if abs(d) > sw.tolerance
                                                       else ". "))
    w(text + "The paper's statement holds for a stiff tower in the sense of the thresholds above, which depend on the "
      "tower's mass" + (" (quick mode: every other frequency)" if quick else "") + ".\n")
    return L
