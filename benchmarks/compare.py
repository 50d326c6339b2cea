"""Compare two sets of benchmark reports: every figure side by side, the ratio new/old, and a flag on each figure
more than 10 % worse (``--threshold``).

OLD and NEW are each a JSON report written by a benchmark (``benchmarks/_report.py``) or a folder of them (e.g.
several rounds of ``benchmarks/run_side_by_side.sh``): the reports of one benchmark in a folder are combined figure
by figure by their median (and their range is printed). Figures that are not costs (errors, counts: ``better``
null) are shown without a flag, and so are costs that are zero or negative on either side (differences of two
timings, e.g. bench_logging's cross-check), which have no meaningful ratio. The exit status is 1 when a figure is
flagged, else 0.

Run: python benchmarks/compare.py OLD NEW [--threshold 0.10]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path


def load(path: Path) -> dict[str, list[dict]]:
    """{bench: [report, ...]} of a report file or of the reports in a folder (recursively)."""
    files = sorted(path.rglob("*.json")) if path.is_dir() else [path]
    out: dict[str, list[dict]] = {}
    for f in files:
        try:
            d = json.loads(f.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            print(f"compare: skipping {f}: {e}", file=sys.stderr)
            continue
        if not isinstance(d, dict) or "bench" not in d or "figures" not in d:
            continue
        d["_file"] = str(f)
        out.setdefault(d["bench"], []).append(d)
    return out


def combine(reports: list[dict]) -> dict[str, dict]:
    """{figure: {"values": [...], "unit", "better"}} over reports, in the order the figures first appear."""
    figs: dict[str, dict] = {}
    for r in reports:
        for name, f in r["figures"].items():
            e = figs.setdefault(name, {"values": [], "unit": f.get("unit", ""), "better": f.get("better")})
            if f.get("value") is not None:
                e["values"].append(float(f["value"]))
    return figs


def fmt(v: float | None) -> str:
    if v is None:
        return "-"
    a = abs(v)
    if a != 0 and (a >= 1e5 or a < 1e-3):
        return f"{v:.3g}"
    return f"{v:.4g}" if a < 100 else f"{v:.1f}"


def cell(values: list[float], unit: str) -> str:
    if not values:
        return "n/a"
    m = statistics.median(values)
    s = f"{fmt(m)} {unit}".strip()
    if len(values) > 1:
        s += f" [{fmt(min(values))}..{fmt(max(values))}]"
    return s


def side(reports: list[dict]) -> str:
    """A short description of where a set of reports comes from."""
    libs = sorted({(r["library"].get("path"), (r["library"].get("commit") or "?")[:10],
                    r["library"].get("dirty")) for r in reports}, key=str)
    return "; ".join(f"{p} @ {c}{' (dirty)' if d else ''}" for p, c, d in libs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path, help="a report or a folder of reports")
    ap.add_argument("new", type=Path, help="a report or a folder of reports")
    ap.add_argument("--threshold", type=float, default=0.10, help="flag a figure worse by more than this fraction "
                    "(default 0.10)")
    a = ap.parse_args(argv)
    old, new = load(a.old), load(a.new)
    if not old or not new:
        print(f"compare: no reports in {a.old if not old else a.new}", file=sys.stderr)
        return 2
    limit = 1.0 + a.threshold
    flagged, compared = [], 0
    for bench in sorted(set(old) | set(new)):
        ro, rn = old.get(bench, []), new.get(bench, [])
        print(f"\n{bench}: old {len(ro)} report(s), new {len(rn)}")
        if ro:
            print(f"  old: {side(ro)}")
        if rn:
            print(f"  new: {side(rn)}")
        for label, rs in (("old", ro), ("new", rn)):
            for r in rs:
                if r.get("notes", {}).get("error"):
                    print(f"  note: {label} run {r['_file']} failed part-way: {r['notes']['error']}")
                if r.get("library", {}).get("foreign_modules"):
                    print(f"  WARNING: {label} run {r['_file']} loaded modules from outside its checkout: "
                          f"{', '.join(r['library']['foreign_modules'])}")
        opts = {json.dumps(r.get("options", {}), sort_keys=True) for r in ro + rn}
        if len(opts) > 1:
            print(f"  note: the reports were made with different options: {' / '.join(sorted(opts))}")
        if not ro or not rn:
            continue
        for r in (ro[0], rn[0]):
            m, v = r.get("machine", {}), r.get("versions", {})
            print(f"  {'old' if r is ro[0] else 'new'} machine: {m.get('cpu')}, {m.get('cores')} cores; "
                  + ", ".join(f"{k} {v.get(k)}" for k in ("python", "numpy", "scipy", "numba", "blade_sim")))
        fo, fn = combine(ro), combine(rn)
        names = list(fn) + [k for k in fo if k not in fn]
        width = max(len(n) for n in names)
        print(f"  {'figure':<{width}}  {'old (median [range])':>30}  {'new (median [range])':>30}  new/old")
        for name in names:
            eo, en = fo.get(name), fn.get(name)
            unit = (en or eo)["unit"]
            better = (en or eo)["better"]
            vo, vn = (eo or {}).get("values", []), (en or {}).get("values", [])
            ratio = flag = ""
            if vo and vn:
                mo, mn = statistics.median(vo), statistics.median(vn)
                if better not in ("lower", "higher"):
                    ratio = f"{mn / mo:7.3f}" if mo != 0 else ""
                    flag = "  (not a cost)"
                elif mo > 0 and mn > 0:
                    q = mn / mo
                    ratio = f"{q:7.3f}"
                    worse = q if better == "lower" else 1 / q
                    compared += 1
                    if worse > limit:
                        flag = f"  WORSE ({100 * (worse - 1):+.0f} %)"
                        flagged.append(f"{bench}: {name}")
                    elif worse < 1 / limit:
                        flag = "  better"
                else:  # a difference of two timings near 0 (e.g. a cross-check): no ratio, compare the values
                    flag = "  (zero or negative: no ratio)"
            print(f"  {name:<{width}}  {cell(vo, unit):>30}  {cell(vn, unit):>30}  {ratio:>7}{flag}")
    print(f"\n{compared} cost figures compared; {len(flagged)} worse by more than {100 * a.threshold:.0f} %"
          + (":" if flagged else "."))
    for f in flagged:
        print(f"  {f}")
    return 1 if flagged else 0


if __name__ == "__main__":
    raise SystemExit(main())
