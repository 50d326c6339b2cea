"""The Rerun sink (viewers/rerun_sink.py): record 3 s of the default scenario to an .rrd, read it back with
rerun's chunk reader (``rerun.chunk.RrdReader``), check entities, sample counts, timelines, values, the blueprint and
the 3D geometry, verify the file with ``rerun rrd verify``, convert one batch with ``write_rrd``, and check the
sink's buffering and arguments. (Its cost per sample: benchmarks/bench_logging.py.)"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

rr = pytest.importorskip("rerun")

from blade_sim.scenario import load_scenario  # noqa: E402
from blade_sim.simulate import simulate_scenario  # noqa: E402
from blade_sim.sinks import MemorySink as KeepSink  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from viewers.rerun_sink import SCALAR_ENTITIES, STATIC_ENTITIES, STRIP_ENTITIES, RerunSink, write_rrd  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "mod0_rated.toml"
DURATION = 3.0


def read_rrd(path):
    """entity path (no leading '/') -> {'rows': temporal rows, 'static': static rows, 'timelines': set,
    'chunks': temporal chunks}; and the number of blueprint stores in the file."""
    reader = rr.chunk.RrdReader(path)
    assert len(reader.recordings()) == 1
    ents = {}
    for c in reader.stream():
        e = ents.setdefault(c.entity_path.lstrip("/"), {"rows": 0, "static": 0, "timelines": set(), "chunks": []})
        if c.is_static:
            e["static"] += c.num_rows
        else:
            e["rows"] += c.num_rows
            e["timelines"] |= set(c.timeline_names)
            e["chunks"].append(c.to_record_batch())
    return ents, len(reader.blueprints())


def column(ent, name):
    """A temporal column of an entity, in row order (chunks sorted by sim_time)."""
    import pyarrow as pa
    import pyarrow.compute as pc

    chunks = sorted(ent["chunks"], key=lambda rb: rb.column("sim_time").cast(pa.int64())[0].as_py())
    cols = []
    for rb in chunks:
        col = rb.column(name)
        if pa.types.is_duration(col.type):
            cols.append(col.cast(pa.int64()).to_numpy() * 1e-9)
        elif pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type):
            while pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type):
                col = pc.list_flatten(col)  # rows -> strips -> points -> coordinates
            cols.append(col.to_numpy(zero_copy_only=False))
        else:
            cols.append(col.to_numpy(zero_copy_only=False))
    return np.concatenate(cols)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    sc = load_scenario(SCENARIO)
    path = tmp_path_factory.mktemp("rerun") / "run.rrd"
    keep = KeepSink()
    sink = RerunSink(path)
    simulate_scenario(sc, duration=DURATION, progress=False, sinks=(keep, sink))
    return {"scenario": sc, "path": path, "keep": keep, "sink": sink, "read": read_rrd(path)}


def test_needs_a_destination():
    with pytest.raises(ValueError):
        RerunSink()


def test_entities_counts_timelines(run):
    keep, sink = run["keep"], run["sink"]
    ents, n_blueprints = run["read"]
    n = keep.n
    assert keep.closed and sink.rec is None
    assert n == 1 + int(round(DURATION / run["scenario"].output_dt))  # the initial state and 720 samples
    assert sink.n_samples == n
    for e in list(SCALAR_ENTITIES) + list(STRIP_ENTITIES) + list(STATIC_ENTITIES):
        assert e in ents, f"{e} missing from the .rrd (has {sorted(ents)})"
    for e in SCALAR_ENTITIES:
        assert ents[e]["rows"] == n, e
        assert ents[e]["timelines"] == {"sim_time", "revolution"}, e
        assert ents[e]["static"] == 1  # the SeriesLines naming the series
    for e in STRIP_ENTITIES:
        assert ents[e]["rows"] == math.ceil(n / sink.strip_every) == sink.n_strips, e
        assert ents[e]["timelines"] == {"sim_time", "revolution"}
    for e in STATIC_ENTITIES:
        assert ents[e]["static"] >= 1 and ents[e]["rows"] == 0, e
    assert n_blueprints == 1  # the default blueprint travels with the file


def test_values_and_timelines(run):
    keep = run["keep"]
    ents, _ = run["read"]
    b = keep.joined()
    names = list(keep.info.output_names)
    for e, series in SCALAR_ENTITIES.items():  # one Scalars instance per series, in the order of SCALAR_ENTITIES
        cols = [names.index(out) for out, _ in series]
        np.testing.assert_allclose(column(ents[e], "Scalars:scalars").reshape(-1, len(cols)), b.outputs[:, cols],
                                   rtol=0, atol=0, err_msg=e)
    assert [o for series in SCALAR_ENTITIES.values() for o, _ in series] == [
        "tip_flap", "tip_lag", "tip_torsion", "root_M_out", "mc_M_out", "root_M_in", "mc_M_in"]
    for e in SCALAR_ENTITIES:
        np.testing.assert_allclose(column(ents[e], "sim_time"), b.t, rtol=0, atol=1e-9)
    rev = column(ents["signals"], "revolution")
    np.testing.assert_array_equal(rev, np.floor((b.psi - b.psi[0]) / (2 * math.pi) + 1e-9))
    assert rev[0] == 0 and rev[-1] == 2 and np.all(np.diff(rev) >= 0)  # 2 revolutions: the last sample starts #2


def test_tip_geometry(run):
    """The strips' tip points against the tip outputs: r_tip = e1 x + l e_x + s (-tip_lag y + tip_flap e_z)."""
    keep, sink = run["keep"], run["sink"]
    ents, _ = run["read"]
    info, b = keep.info, keep.joined()
    names = list(info.output_names)
    K = len(sink._stations)
    assert K == min(sink.strip_points, len(info.xbar)) and sink._stations[-1] == len(info.xbar) - 1  # tip included
    pts = column(ents["blade/elastic_axis"], "LineStrips3D:strips").reshape(-1, K, 3)
    k = np.arange(0, len(b), sink.strip_every)
    assert len(pts) == len(k)
    psi = b.psi[k]
    cb, sb, s, l, e1 = math.cos(info.precone), math.sin(info.precone), sink.display_scale, info.length, \
        info.hub_offset
    x = np.stack([np.cos(psi), np.sin(psi), 0 * psi], 1)
    y = np.stack([-np.sin(psi), np.cos(psi), 0 * psi], 1)
    Z = np.array([0.0, 0.0, 1.0])
    ex, ez = cb * x + sb * Z, -sb * x + cb * Z
    flap = b.outputs[k, names.index("tip_flap")][:, None]
    lag = b.outputs[k, names.index("tip_lag")][:, None]
    tip = e1 * x + l * ex + s * (-lag * y + flap * ez)
    np.testing.assert_allclose(pts[:, -1, :], tip, atol=1e-4 * l)  # float32 positions
    np.testing.assert_allclose(pts[:, 0, :], e1 * x, atol=1e-5 * l)  # the root does not move
    und = column(ents["blade/undeformed"], "LineStrips3D:strips").reshape(-1, 2, 3)
    np.testing.assert_allclose(und[:, 1, :], e1 * x + l * ex, atol=1e-4 * l)


def test_blueprint(run):
    """The default blueprint in the file: one 3D view of blade/ and scene/, four time-series views."""
    reader = rr.chunk.RrdReader(run["path"])
    (store,) = reader.blueprints()
    views = {}
    for c in reader.stream(store=store):
        rb = c.to_record_batch()
        ent = c.entity_path.removesuffix("/ViewContents")
        if "ViewBlueprint:class_identifier" in rb.schema.names:
            views.setdefault(ent, {})["kind"] = rb.column("ViewBlueprint:class_identifier").to_pylist()[0][0]
        if "ViewContents:query" in rb.schema.names:
            views.setdefault(ent, {})["query"] = set(rb.column("ViewContents:query").to_pylist()[0])
    kinds = sorted(v.get("kind") for v in views.values())
    assert kinds == ["3D", "TimeSeries", "TimeSeries", "TimeSeries", "TimeSeries"], views
    queries = [v["query"] for v in views.values()]
    assert {"/blade/**", "/scene/**"} in queries
    assert sorted(map(sorted, queries)).count(["/signals"]) == 4
    # each time-series view shows its series of the entity: flap and lag; torsion; M_out; M_in (two methods each)
    shown = {}
    for c in reader.stream(store=store):
        rb = c.to_record_batch()
        if "SeriesLines:visible_series" in rb.schema.names:
            ent = c.entity_path.split("/overrides/")[1].split("/visualizers")[0]
            shown.setdefault(ent, []).append(tuple(rb.column("SeriesLines:visible_series").to_pylist()[0]))
    labels = [label.split(" [")[0] for _, label in SCALAR_ENTITIES["signals"]]
    views = {tuple(lab for lab, on in zip(labels, v) if on) for v in shown["signals"]}
    assert views == {("tip flap", "tip lag"), ("tip torsion",),
                     ("M_out, force summation", "M_out, moment-curvature"),
                     ("M_in, force summation", "M_in, moment-curvature")}, views


def _rerun_cli():
    exe = Path(sys.executable).with_name("rerun")
    return str(exe) if exe.exists() else shutil.which("rerun")


def test_rrd_verify(run):
    cli = _rerun_cli()
    if cli is None:
        pytest.skip("no rerun CLI")
    p = subprocess.run([cli, "rrd", "verify", str(run["path"])], capture_output=True, text=True, timeout=60,
                       env={**os.environ, "RERUN_ANALYTICS": "0"})
    assert p.returncode == 0, p.stdout + p.stderr


def test_write_rrd(run, tmp_path):
    keep = run["keep"]
    b = keep.joined()
    path = tmp_path / "converted.rrd"
    write_rrd(keep.info, b, path)
    ents, n_bp = read_rrd(path)
    ref, _ = run["read"]
    assert n_bp == 1
    for e in list(SCALAR_ENTITIES) + list(STRIP_ENTITIES):
        assert ents[e]["rows"] == ref[e]["rows"], e
        assert ents[e]["timelines"] == {"sim_time", "revolution"}
    for e in SCALAR_ENTITIES:
        assert ents[e]["rows"] == len(b)
    np.testing.assert_array_equal(column(ents["signals"], "Scalars:scalars"),
                                  column(ref["signals"], "Scalars:scalars"))
    cli = _rerun_cli()
    if cli is not None:
        assert subprocess.run([cli, "rrd", "verify", str(path)], capture_output=True, timeout=60).returncode == 0


def test_writes_are_buffered_and_sent_in_columns(run, tmp_path):
    """write() buffers; the buffer goes to rerun when it holds flush_seconds of simulated time (or flush_wall of
    wall time, or 16384 samples), at flush() and at close(): the file holds every sample either way."""
    keep = run["keep"]
    path = tmp_path / "buffered.rrd"
    sink = RerunSink(path, flush_seconds=1e9, flush_wall=1e9)
    sink.open(keep.info)
    for b in keep.batches:
        sink.write(b)
    assert sink.n_samples == keep.n and sink.n_sent == 0  # all still in the buffer
    sink.flush()
    assert sink.n_sent == keep.n
    sink.close()
    ents, _ = read_rrd(path)
    for e in SCALAR_ENTITIES:
        assert ents[e]["rows"] == keep.n, e
    # a flush every 1 s of simulated time: sent as the run goes, in several chunks
    sink = RerunSink(tmp_path / "often.rrd", flush_seconds=1.0, flush_wall=1e9, strip_every=7)  # 7 does not divide 360
    sink.open(keep.info)
    sent = []
    for b in keep.batches:
        sink.write(b)
        sent.append(sink.n_sent)
    sink.close()
    assert sent == sorted(sent) and 0 < sent[0] < sent[-1] == keep.n  # each write of 1.5 s flushes
    ents, _ = read_rrd(tmp_path / "often.rrd")
    assert ents["signals"]["rows"] == keep.n and len(ents["signals"]["chunks"]) >= 2
    np.testing.assert_array_equal(column(ents["signals"], "Scalars:scalars").reshape(-1, 7)[:, 0],
                                  keep.joined().outputs[:, list(keep.info.output_names).index("tip_flap")])
    # the strips at every 7th sample of the run, across batches and flushes
    np.testing.assert_allclose(column(ents["blade/elastic_axis"], "sim_time"), keep.joined().t[::7], rtol=0,
                               atol=1e-9)


def test_sink_arguments_are_checked():
    for kw in ({"strip_every": 0}, {"display_scale": 0.0}, {"flush_seconds": -1.0}, {"flush_wall": float("nan")},
               {"strip_points": 1}, {"strip_points": 2.5}):
        with pytest.raises(ValueError):
            RerunSink("x.rrd", **kw)
