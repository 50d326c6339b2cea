"""Replay: an MCAP log converted to .rrd, and the Floquet analysis of a log, give the live run's numbers; bad
logs give one clear line."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap")
rr = pytest.importorskip("rerun")

from blade_sim.sinks import MemorySink as Keep  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "scenarios" / "mod0_rated.toml"


def rrd_scalars(path) -> dict[str, np.ndarray]:
    """Scalar series of an .rrd file (entity[instance]) and their values in time order (sim_time)."""
    import pyarrow as pa  # rerun's chunks are arrow record batches

    out = {}
    for chunk in rr.chunk.RrdReader(str(path)).stream():
        if chunk.is_static or "sim_time" not in chunk.timeline_names:
            continue
        rb = chunk.to_record_batch()
        names = rb.schema.names
        col = next((n for n in names if n.endswith("Scalars:scalars")), None)
        if col is None:
            continue
        tcol = rb.column(names.index("sim_time"))
        t = tcol.cast(pa.int64()).to_numpy(zero_copy_only=False).astype(float)  # durations in ns
        rows = rb.column(names.index(col)).to_pylist()  # a list of scalars per row (one per series)
        for k in range(len(rows[0]) if rows else 0):
            v = np.array([x[k] for x in rows], dtype=float)
            out.setdefault(f"{chunk.entity_path}[{k}]", []).append((t, v))
    res = {}
    for k, parts in out.items():
        t = np.concatenate([p[0] for p in parts])
        v = np.concatenate([p[1] for p in parts])
        res[k] = v[np.argsort(t, kind="stable")]
    return res


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    from blade_sim.scenario import load_scenario
    from blade_sim.simulate import simulate_scenario
    from viewers.mcap_sink import McapSink
    from viewers.rerun_sink import RerunSink

    d = tmp_path_factory.mktemp("live")
    sc = load_scenario(DEFAULT)
    keep = Keep()
    T = 2 * math.pi / sc.turbine.Omega
    simulate_scenario(sc, duration=2 * T, progress=False,
                      sinks=(keep, RerunSink(str(d / "live.rrd")), McapSink(str(d / "live.mcap"))))
    return d, keep


def test_replay_to_rrd_gives_the_live_recording(live):
    """The replay command's smoke test, in a fresh process."""
    d, keep = live
    r = subprocess.run([sys.executable, "-m", "blade_sim", "replay", str(d / "live.mcap"), "--rrd",
                        str(d / "replay.rrd")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    a, b = rrd_scalars(d / "live.rrd"), rrd_scalars(d / "replay.rrd")
    assert set(a) == set(b) and len(a) >= 7
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


def test_floquet_of_a_log_equals_the_live_run(live):
    from blade_sim.model import Inputs
    from blade_sim.recorded import floquet_of_recording, model_of_recording
    from blade_sim.stability import stability_along
    from viewers.mcap_reader import read_recording

    d, keep = live
    rec = read_recording(d / "live.mcap")
    res, _ = floquet_of_recording(rec.info, rec.batch)
    # the live run's own orbit, linearized directly
    _, model = model_of_recording(keep.info)
    t = np.concatenate([b.t for b in keep.batches])
    psi = np.concatenate([b.psi for b in keep.batches])
    q = np.concatenate([b.states for b in keep.batches])
    u = keep.batches[-1].inputs[-1]
    i0 = int(np.searchsorted(psi, psi[-1] - 2 * math.pi - 1e-9))
    live_res = stability_along(model, Inputs(*[float(x) for x in u[:9]]), psi[i0:], q[i0:], n_steps=1440)
    np.testing.assert_array_equal(np.sort(res.zeta), np.sort(live_res.zeta))
    assert len(t) == len(rec.batch)


def test_cli_floquet_of_a_log(live):
    """The floquet command's smoke test, in a fresh process: the exponents of the flap, lag and torsion modes."""
    d, _ = live
    r = subprocess.run([sys.executable, "-m", "blade_sim", "floquet", str(d / "live.mcap")], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert "scenario mod0_rated, linearized along the last recorded revolution" in lines[0]
    assert {line.split()[0] + " " + line.split()[1] for line in lines[2:]} == {"flap 1", "lag 1", "torsion 1"}


@pytest.mark.parametrize("kind", ["empty", "foreign", "truncated"])
@pytest.mark.parametrize("command", ["replay", "floquet"])
def test_bad_logs_give_one_clear_line(live, tmp_path, cli, kind, command):
    d, _ = live
    p = tmp_path / f"{kind}.mcap"
    if kind == "empty":
        p.write_bytes(b"")
    elif kind == "foreign":
        p.write_text("time,tip_flap\n0,0.1\n")
    else:
        data = (d / "live.mcap").read_bytes()
        p.write_bytes(data[: 600])  # cut inside the first chunk
    rc, _, err = cli(command, p, *(["--rrd", tmp_path / "o.rrd"] if command == "replay" else []))
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err and str(p) in lines[0], err
