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
from viewers.rerun_sink import (  # noqa: E402
    SCALAR_ENTITIES,
    SERIES_COLORS,
    STATIC_ENTITIES,
    STRIP_ENTITIES,
    VIEWS,
    RerunSink,
    write_rrd,
)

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
    rev = column(ents["signals/tip_deflection"], "revolution")
    for e in SCALAR_ENTITIES:
        np.testing.assert_array_equal(column(ents[e], "revolution"), rev, err_msg=e)
    np.testing.assert_array_equal(rev, np.floor((b.psi - b.psi[0]) / (2 * math.pi) + 1e-9))
    assert rev[0] == 0 and rev[-1] == 2 and np.all(np.diff(rev) >= 0)  # 2 revolutions: the last sample starts #2


def test_series_names_and_colors(run):
    """Each scalar entity names its own series only (what its view's legend lists) and colours them blue,
    orange."""
    reader = rr.chunk.RrdReader(run["path"])
    names, colors = {}, {}
    for c in reader.stream():
        e = c.entity_path.lstrip("/")
        if c.is_static and e in SCALAR_ENTITIES:
            rb = c.to_record_batch()
            names[e] = rb.column("SeriesLines:names").to_pylist()[0]
            colors[e] = rb.column("SeriesLines:colors").to_pylist()[0]
    assert names == {e: [label for _, label in series] for e, series in SCALAR_ENTITIES.items()}
    assert names["signals/tip_deflection"] == ["flap", "lag"]
    assert names["signals/root_M_in"] == ["force summation", "moment-curvature"]
    rgba = [(r << 24) | (g << 16) | (b << 8) | 0xFF for r, g, b in SERIES_COLORS]
    for e, series in SCALAR_ENTITIES.items():
        assert colors[e] == rgba[:len(series)], e


def test_tip_geometry(run):
    """The strips' tip points against the tip outputs: r_tip = e1 x + l e_x + s (-tip_lag y + tip_flap e_z)."""
    keep, sink = run["keep"], run["sink"]
    ents, _ = run["read"]
    info, b = keep.info, keep.joined()
    names = list(info.output_names)
    K = min(sink.strip_points, len(info.xbar))  # points per strip, the root and the tip among them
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
    # the static tip path: the undeflected tip's circle about the shaft, (e1 + l cos beta_p) from it, l sin beta_p
    # downwind of the hub, closed
    reader = rr.chunk.RrdReader(run["path"])
    (path,) = [c for c in reader.stream() if c.entity_path == "/scene/tip_path"]
    import pyarrow.compute as pc

    col = path.to_record_batch().column("LineStrips3D:strips")
    p = pc.list_flatten(pc.list_flatten(pc.list_flatten(col))).to_numpy().reshape(-1, 3)
    assert len(p) > 60
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), e1 + l * cb, rtol=1e-5)
    np.testing.assert_allclose(p[:, 2], l * sb, rtol=1e-5)
    np.testing.assert_allclose(p[0], p[-1], atol=1e-5 * l)


def blueprint_chunks(path):
    """entity path of the default blueprint's store -> {component: its first value}."""
    reader = rr.chunk.RrdReader(path)
    (store,) = reader.blueprints()
    out = {}
    for c in reader.stream(store=store):
        rb = c.to_record_batch()
        out.setdefault(c.entity_path, {}).update(
            {n: rb.column(n).to_pylist()[0] for n in rb.schema.names if ":" in n})
    return out


def test_blueprint(run):
    """The default blueprint in the file: one 3D view of blade/ and scene/ (eye upwind, the grid on the ground),
    four time-series views of one scalar entity each (named with their units; a legend for two series, none for
    one), the blueprint and selection panels collapsed, the time panel on sim_time, looping."""
    bp = blueprint_chunks(run["path"])
    views = {e: v for e, v in bp.items() if "ViewBlueprint:class_identifier" in v}
    kinds = sorted(v["ViewBlueprint:class_identifier"][0] for v in views.values())
    assert kinds == ["3D", "TimeSeries", "TimeSeries", "TimeSeries", "TimeSeries"], views
    query = {e: set(bp[e + "/ViewContents"]["ViewContents:query"]) for e in views}
    name = {e: v["ViewBlueprint:display_name"][0] for e, v in views.items()}
    (v3d,) = [e for e, v in views.items() if v["ViewBlueprint:class_identifier"] == ["3D"]]
    assert query[v3d] == {"/blade/**", "/scene/**"}
    assert name[v3d] == "blade (deflections x10)"
    info = run["keep"].info
    eye = bp[v3d + "/EyeControls3D"]
    assert eye["EyeControls3D:eye_up"] == [[-1.0, 0.0, 0.0]]  # -X (up) up
    assert eye["EyeControls3D:position"][0][2] < -2 * (info.length + info.hub_offset)  # upwind
    np.testing.assert_allclose(bp[v3d + "/LineGrid3D"]["LineGrid3D:plane"][0], [1, 0, 0, info.hub_height],
                               rtol=1e-6)  # the ground, X = H
    # each time-series view: one scalar entity, its name with the unit, a legend for two series
    series_views = {name[e]: e for e in views if e != v3d}
    assert sorted(series_views) == sorted(n for n, _, _ in VIEWS)
    for n, ent, _ in VIEWS:
        e = series_views[n]
        assert query[e] == {f"/{ent}"}, (n, query[e])
        assert n.endswith(("[m]", "[rad]", "[N m]"))
        assert bp[e + "/PlotLegend"]["PlotLegend:visible"] == [len(SCALAR_ENTITIES[ent]) > 1], n
    assert sorted(ent for _, ent, _ in VIEWS) == sorted(SCALAR_ENTITIES)
    assert bp["/blueprint_panel"]["PanelBlueprint:state"] == bp["/selection_panel"]["PanelBlueprint:state"] == [2]
    tp = bp["/time_panel"]
    assert tp["TimePanelBlueprint:timeline"] == ["sim_time"] and tp["TimePanelBlueprint:loop_mode"] == [3]  # all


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
        np.testing.assert_array_equal(column(ents[e], "Scalars:scalars"), column(ref[e], "Scalars:scalars"))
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
    tip = ents["signals/tip_deflection"]
    assert tip["rows"] == keep.n and len(tip["chunks"]) >= 2
    np.testing.assert_array_equal(column(tip, "Scalars:scalars").reshape(-1, 2)[:, 0],
                                  keep.joined().outputs[:, list(keep.info.output_names).index("tip_flap")])
    for e in SCALAR_ENTITIES:
        assert ents[e]["rows"] == keep.n, e
    # the strips at every 7th sample of the run, across batches and flushes
    np.testing.assert_allclose(column(ents["blade/elastic_axis"], "sim_time"), keep.joined().t[::7], rtol=0,
                               atol=1e-9)


def test_sink_arguments_are_checked():
    for kw in ({"strip_every": 0}, {"display_scale": 0.0}, {"flush_seconds": -1.0}, {"flush_wall": float("nan")},
               {"strip_points": 1}, {"strip_points": 2.5}):
        with pytest.raises(ValueError):
            RerunSink("x.rrd", **kw)
