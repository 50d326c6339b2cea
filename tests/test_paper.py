"""blade-sim paper: the command's smoke test, in a fresh process (--quick: every other wind speed)."""

from __future__ import annotations

import subprocess
import sys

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
