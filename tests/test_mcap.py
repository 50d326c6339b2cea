"""MCAP recordings: what McapSink writes (schemas, channels, metadata, chunks bounded in simulated time), what
read_recording gives back (the same samples; files cut short by Ctrl-C or kill -9) and its errors for bad files."""

from __future__ import annotations

import base64
import inspect
import json
import math
import os
import signal
import struct
import subprocess
import sys
import textwrap
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer

import blade_sim
from blade_sim.errors import InputError
from blade_sim.model.signals import OUTPUT_NAMES
from blade_sim.scenario import load_scenario
from blade_sim.simulate import simulate_scenario, simulator_for
from blade_sim.sinks import MemorySink, run_info
from viewers.mcap_reader import decode_f8, read_recording
from viewers.mcap_sink import SCENE_UPDATE_SCHEMA, TOPICS, McapSink, _fixed_text, encode_f8, scene_stations

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "scenarios" / "mod0_rated.toml"
DURATION = 3.0  # s of simulated time: 2 revolutions at 40 rpm, 721 samples at 1 deg
SCHEMA_NAMES = {"/modal_state": "blade_sim.ModalState", "/tip": "blade_sim.Tip", "/root_loads": "blade_sim.RootLoads",
                "/wind_inputs": "blade_sim.WindInputs", "/blade_scene": "foxglove.SceneUpdate",
                "/plot": "blade_sim.PlotSample"}
FIELDS = ("t", "psi", "outputs", "states", "inputs")
# the sink's defaults: message window, display decimation
_DEF = {k: v.default for k, v in inspect.signature(McapSink).parameters.items()}
BATCH, SCENE_PER_REV, PLOT_PER_REV = _DEF["batch_seconds"], _DEF["scene_per_rev"], _DEF["plot_per_rev"]


class Interrupter:
    """Raises KeyboardInterrupt (as Ctrl-C would) in its n-th write."""

    def __init__(self, n):
        self.n, self.k = n, 0

    def open(self, info):
        pass

    def write(self, batch):
        self.k += 1
        if self.k == self.n:
            raise KeyboardInterrupt

    def close(self):
        pass


def expected_counts(t, psi, batch_seconds=BATCH, scene_per_rev=SCENE_PER_REV, plot_per_rev=PLOT_PER_REV):
    tn = np.rint(np.asarray(t) * 1e9).astype(np.int64)
    n = len(np.unique(tn // int(round(batch_seconds * 1e9))))

    def frames(per_rev):
        sec = np.floor(np.asarray(psi) * per_rev / (2 * math.pi) + 1e-9)
        return 1 + int(np.count_nonzero(np.diff(sec)))

    return {**{tp: n for tp in TOPICS[:4]}, "/blade_scene": frames(scene_per_rev), "/plot": frames(plot_per_rev)}


def message_times(data: bytes) -> list:
    """The sample times in a message: the base64 float64 array t of a sample message, the number t of a /plot
    message, none for a scene."""
    t = json.loads(data).get("t", [])
    return decode_f8(t).tolist() if isinstance(t, str) else [t] if isinstance(t, (int, float)) else list(t)


def complete_chunks(path) -> int:
    """Chunk records lying wholly in the file (walking the record framing: opcode u8, length u64)."""
    data = Path(path).read_bytes()
    pos, n = 8, 0
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > len(data):
            break
        n += op == 0x06
        pos += 9 + length
    return n


def assert_same(a, b, tol=1e-12):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert np.all(np.abs(x - y) <= tol * np.maximum(1.0, np.abs(y))), name


def head(batch, n):
    from blade_sim.sinks import SampleBatch

    return SampleBatch(*(getattr(batch, f)[:n] for f in FIELDS))


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """3 s of the default scenario recorded to MCAP, and the batches that were written."""
    path = tmp_path_factory.mktemp("mcap") / "run.mcap"
    sc = load_scenario(DEFAULT)
    mem = MemorySink()
    simulate_scenario(sc, duration=DURATION, progress=False, sinks=(mem, McapSink(path)))
    return path, mem, sc


def test_schemas_channels_counts_and_metadata(recording):
    path, mem, sc = recording
    with open(path, "rb") as f:
        r = make_reader(f)
        s = r.get_summary()
        assert s is not None
        chans = {c.topic: c for c in s.channels.values()}
        assert set(chans) == set(TOPICS)
        for topic, c in chans.items():
            sch = s.schemas[c.schema_id]
            assert sch.name == SCHEMA_NAMES[topic]
            assert sch.encoding == "jsonschema" and c.message_encoding == "json"
            json.loads(sch.data)
        scene = s.schemas[chans["/blade_scene"].schema_id]
        assert scene.data.decode() == SCENE_UPDATE_SCHEMA
        assert json.loads(scene.data)["title"] == "foxglove.SceneUpdate"
        props = {tp: json.loads(s.schemas[chans[tp].schema_id].data)["properties"] for tp in TOPICS[:4]}
        units = {"tip_flap": "m", "tip_torsion": "rad", "root_Fx": "N", "root_M_out": "N m", "mc_M_in": "N m",
                 "hub_FZ": "N", "hub_MY": "N m", "aero_power": "W", "azimuth": "rad", "psi": "rad", "t": "s"}
        for name, unit in units.items():
            p = next(pr[name] for pr in props.values() if name in pr)
            assert p["unit"] == unit and p["description"].endswith(f"[{unit}]"), name
        assert "m/s" in props["/wind_inputs"]["inputs"]["description"]
        assert set(OUTPUT_NAMES) <= set().union(*props.values())

        expect = expected_counts(mem.cat("t"), mem.cat("psi"))
        # 1 s messages (t = 0 .. 3 s), a scene every 30 deg and a plot sample every 10 deg over 2 revolutions
        assert (BATCH, SCENE_PER_REV, PLOT_PER_REV) == (1.0, 12, 36)
        assert expect["/modal_state"] == 4 and expect["/blade_scene"] == 25 and expect["/plot"] == 73
        stats = {s.channels[cid].topic: n for cid, n in s.statistics.channel_message_counts.items()}
        assert stats == expect
        assert Counter(c.topic for _, c, _ in r.iter_messages()) == expect

        meta = {m.name: dict(m.metadata) for m in r.iter_metadata()}
        assert set(meta) == {"scenario", "blade", "versions", "run_info"}
        assert meta["scenario"] == {"name": "mod0_rated", "text": DEFAULT.read_text(encoding="utf-8")}
        assert meta["blade"]["text"] == Path(sc.blade.source).read_text(encoding="utf-8")
        assert meta["versions"]["blade-sim"] == blade_sim.__version__
        assert {"numpy", "scipy", "mcap"} <= set(meta["versions"])
        ri, info = meta["run_info"], mem.info
        assert all(isinstance(v, str) for v in ri.values())
        assert ri["scenario_text"] == info.scenario_text and ri["scenario_name"] == "mod0_rated"
        assert json.loads(ri["output_names"]) == list(OUTPUT_NAMES)
        assert json.loads(ri["state_names"]) == list(info.state_names)
        assert float(ri["precone"]) == info.precone and float(ri["hub_height"]) == info.hub_height
        assert int(ri["n_modes"]) == info.n_modes
        assert json.loads(ri["xbar"]) == info.xbar.tolist() and json.loads(ri["flap"]) == info.flap.tolist()
        assert "blade-sim" in r.get_header().library


def test_messages_follow_their_schemas(recording):
    jsonschema = pytest.importorskip("jsonschema")
    path = recording[0]
    validators, seen = {}, Counter()
    with open(path, "rb") as f:
        for sch, ch, msg in make_reader(f).iter_messages():
            if seen[ch.topic] >= 4:
                continue
            seen[ch.topic] += 1
            if ch.topic not in validators:
                validators[ch.topic] = jsonschema.validators.validator_for({})(json.loads(sch.data))
            validators[ch.topic].validate(json.loads(msg.data))
    assert set(seen) == set(TOPICS)


def test_scene_draws_the_deflected_blade(recording):
    """The line strip is the elastic axis r = e1 x + x0 e_x + v y + w e_z at the sample's azimuth, in the hub frame
    (X down, Y lateral, Z downwind) placed at the hub height of a Z-up world frame."""
    path, mem, _ = recording
    info = mem.info
    t, psi, q = mem.cat("t"), mem.cat("psi"), mem.cat("states")
    with open(path, "rb") as f:
        scenes = [(m.log_time, json.loads(m.data)) for _, _, m in make_reader(f).iter_messages("/blade_scene")]
    N, l, e1, bp, H = info.n_modes, info.length, info.hub_offset, info.precone, info.hub_height
    sel = scene_stations(len(info.xbar), _DEF["scene_points"])  # the scene's points: 11 of the 41 stations
    assert len(sel) == 11 and sel[0] == 0 and sel[-1] == len(info.xbar) - 1
    xbar, flap, lag = info.xbar[sel], info.flap[:, sel], info.lag[:, sel]
    for log_time, m in (scenes[0], scenes[17], scenes[-1]):
        i = int(np.flatnonzero(np.rint(t * 1e9).astype(np.int64) == log_time)[0])
        (ent,) = m["entities"]
        assert ent["frame_id"] == "world" and ent["timestamp"] == {"sec": log_time // 10**9,
                                                                  "nsec": log_time % 10**9}
        line = ent["lines"][0]
        pts = np.array([[p["x"], p["y"], p["z"]] for p in line["points"]])
        c, s = math.cos(psi[i]), math.sin(psi[i])
        x, y, Z = np.array([c, s, 0.0]), np.array([-s, c, 0.0]), np.array([0.0, 0.0, 1.0])
        ex, ez = math.cos(bp) * x + math.sin(bp) * Z, -math.sin(bp) * x + math.cos(bp) * Z
        w = l * (q[i, :N] @ flap)
        v = -l * (q[i, N:2 * N] @ lag)
        r = e1 * x + np.outer(xbar * l, ex) + np.outer(v, y) + np.outer(w, ez)
        np.testing.assert_allclose(pts, r, atol=5.1e-5)  # 4 decimals (0.1 mm)
        # the pose takes the hub frame into the world frame: X (down) -> -Z, Z (downwind) -> +X, hub at z = H
        o = line["pose"]["orientation"]
        qv, qw = np.array([o["x"], o["y"], o["z"]]), o["w"]

        def rot(p, qv=qv, qw=qw):
            return p + 2 * qw * np.cross(qv, p) + 2 * np.cross(qv, np.cross(qv, p))

        np.testing.assert_allclose(rot(np.array([1.0, 0, 0])), [0, 0, -1], atol=1e-12)
        np.testing.assert_allclose(rot(np.array([0, 0, 1.0])), [1, 0, 0], atol=1e-12)
        assert line["pose"]["position"] == {"x": 0.0, "y": 0.0, "z": H}
        assert ent["spheres"][0]["pose"]["position"]["z"] == H
        assert ent["cylinders"][0]["size"]["z"] == H and ent["cylinders"][0]["pose"]["position"]["z"] == H / 2
    # one frame at the first sample of every 360 / scene_per_rev deg sector
    sec = np.floor(psi * SCENE_PER_REV / (2 * math.pi) + 1e-9)
    first = np.concatenate([[0], np.flatnonzero(np.diff(sec)) + 1])
    assert [lt for lt, _ in scenes] == np.rint(t[first] * 1e9).astype(np.int64).tolist()


def test_each_chunk_holds_at_most_one_second(recording):
    path = recording[0]
    with open(path, "rb") as f:
        idx = make_reader(f).get_summary().chunk_indexes
    assert len(idx) == 4  # [0, 1), [1, 2), [2, 3) s and the last sample at 3 s
    for k, c in enumerate(idx):
        assert c.compression == "zstd" and c.compressed_size < c.uncompressed_size
        assert c.message_end_time - c.message_start_time <= 1_000_000_000
        assert k * 10**9 <= c.message_start_time and c.message_end_time < (k + 1) * 10**9
    # the samples inside each chunk (not only the messages' log times) span less than 1 s
    with open(path, "rb") as f:
        for rec in StreamReader(f, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                ts = [x for m in breakup_chunk(rec) if isinstance(m, Message) for x in message_times(m.data)]
                assert ts and max(ts) - min(ts) < 1.0


def test_chunk_and_message_windows_that_do_not_nest(recording, tmp_path):
    """chunk_seconds = 0.25 with 0.1 s messages: messages are cut at the chunk boundaries too."""
    _, mem, _ = recording
    path = tmp_path / "q.mcap"
    sink = McapSink(path, chunk_seconds=0.25, batch_seconds=0.1, compression="lz4" if _has_lz4() else "none")
    sink.open(mem.info)
    for b in mem.batches:
        sink.write(b)
    sink.close()
    with open(path, "rb") as f:
        idx = make_reader(f).get_summary().chunk_indexes
    assert len(idx) == 13
    assert all(c.message_end_time - c.message_start_time < 250_000_000 for c in idx)
    rec = read_recording(path)
    assert rec.complete
    assert_same(rec.batch, _concat(mem.batches))


def _has_lz4():
    try:
        import lz4.frame  # noqa: F401
    except ImportError:
        return False
    return True


def _concat(batches):
    from blade_sim.sinks import SampleBatch

    return SampleBatch(*(np.concatenate([getattr(b, f) for b in batches]) for f in FIELDS))


def test_round_trip(recording):
    path, mem, _ = recording
    rec = read_recording(path)
    assert rec.complete
    assert len(rec.batch) == 721
    assert_same(rec.batch, _concat(mem.batches))
    assert rec.n_messages == expected_counts(mem.cat("t"), mem.cat("psi"))
    a, b = rec.info, mem.info
    for k in ("scenario_name", "scenario_text", "blade_text", "output_names", "output_units", "state_names",
              "input_names", "input_units", "length", "hub_offset", "precone", "hub_height", "Omega", "n_modes",
              "extra"):
        assert getattr(a, k) == getattr(b, k), k
    assert a.versions == b.versions
    for k in ("xbar", "flap", "lag", "torsion"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))


def test_writes_are_queued_then_written_in_chunks(recording, tmp_path):
    """write() queues batches until they span buffer_seconds of simulated time (or flush_wall of wall time since
    the first was queued); then every complete chunk goes to disk at once. flush() and close() write the queue."""
    _, mem, _ = recording
    path = tmp_path / "queued.mcap"
    sink = McapSink(path, buffer_seconds=1e9, flush_wall=1e9)
    sink.open(mem.info)
    size0 = path.stat().st_size  # header and metadata
    for b in mem.batches:
        sink.write(b)
    assert path.stat().st_size == size0 and complete_chunks(path) == 0  # all queued
    sink.flush()
    assert complete_chunks(path) == 3  # [0, 1), [1, 2), [2, 3) s; the sample at 3 s waits for its window
    sink.close()
    assert_same(read_recording(path).batch, _concat(mem.batches), tol=0)
    # the default: written every buffer_seconds (4 s) of samples; with 0, at every write
    chunks = []
    sink = McapSink(tmp_path / "each.mcap", buffer_seconds=0.0)
    sink.open(mem.info)
    for b in mem.batches:
        sink.write(b)
        chunks.append(complete_chunks(tmp_path / "each.mcap"))
    sink.close()
    assert len(mem.batches) == 2 and chunks == [1, 3]  # samples 0-1.5 s: [0, 1) s complete; then up to 3 s
    assert McapSink(tmp_path / "x.mcap").buffer_seconds == 4.0


def test_ctrl_c_still_finishes_the_file(tmp_path):
    sc = load_scenario(DEFAULT)
    path = tmp_path / "int.mcap"
    mem = MemorySink()
    res = simulate_scenario(sc, duration=30.0, progress=False, sinks=(mem, McapSink(path), Interrupter(2)))
    assert res.interrupted and len(mem.batches) == 2
    rec = read_recording(path)
    assert rec.complete
    assert_same(rec.batch, _concat(mem.batches))


def test_cut_files_read_up_to_their_last_complete_chunk(recording, tmp_path):
    path, mem, _ = recording
    data = path.read_bytes()
    with open(path, "rb") as f:
        idx = make_reader(f).get_summary().chunk_indexes
    ref = _concat(mem.batches)
    # cut in the middle of the third chunk: the first two chunks, 2 s of samples
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:idx[2].chunk_start_offset + idx[2].chunk_length // 2])
    rec = read_recording(cut)
    assert not rec.complete and len(rec.batch) == 480
    assert_same(rec.batch, head(ref, 480), tol=0)
    assert rec.n_messages["/modal_state"] == 2 * round(1.0 / BATCH)
    # only the footer missing: every sample
    cut.write_bytes(data[:-12])
    rec = read_recording(cut)
    assert not rec.complete
    assert_same(rec.batch, ref, tol=0)


KILLED_RUN = textwrap.dedent("""
    import sys, time
    from blade_sim.scenario import load_scenario
    from blade_sim.simulate import simulate_scenario
    from viewers.mcap_sink import McapSink

    class SlowSink(McapSink):  # a slow disk: the run lasts long enough to be killed in the middle
        def write(self, batch):
            super().write(batch)
            time.sleep(0.1)

    simulate_scenario(load_scenario(sys.argv[1]), duration=60.0, progress=False, sinks=(SlowSink(sys.argv[2]),))
""")


def test_killed_recording_reads_up_to_its_last_complete_chunk(tmp_path):
    path = tmp_path / "killed.mcap"
    script = tmp_path / "run.py"
    script.write_text(KILLED_RUN)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, str(script), str(DEFAULT), str(path)], cwd=str(ROOT), env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline, size = time.monotonic() + 60.0, -1
        while True:
            assert proc.poll() is None, f"the run ended before it was killed: {proc.stderr.read().decode()[-2000:]}"
            assert time.monotonic() < deadline, "no chunks written within 60 s"
            if path.exists() and path.stat().st_size != size:  # poll the size; count chunks when it grows
                size = path.stat().st_size
                if complete_chunks(path) >= 2:
                    break
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    n_chunks = complete_chunks(path)
    assert n_chunks >= 2
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89MCAP0\r\n"
    rec = read_recording(path)
    assert not rec.complete
    sc = load_scenario(DEFAULT)
    dt = sc.output_dt
    b = rec.batch
    # every sample of the complete chunks (1 s each) and none of the one cut off
    assert len(b) == round(n_chunks / dt)
    assert np.all(np.diff(b.t) > 0)
    np.testing.assert_allclose(b.t, dt * np.arange(len(b)), rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.psi, sc.turbine.Omega * b.t, rtol=1e-12, atol=1e-9)
    assert rec.n_messages == {**{tp: round(1.0 / BATCH) * n_chunks for tp in TOPICS[:4]},
                              "/blade_scene": rec.n_messages["/blade_scene"], "/plot": rec.n_messages["/plot"]}
    # the same samples as a run of the same revolutions in this process
    T = 2 * math.pi / sc.turbine.Omega
    mem = MemorySink()
    simulate_scenario(sc, duration=math.ceil(n_chunks / T) * T, progress=False, sinks=(mem,))
    assert_same(b, head(_concat(mem.batches), len(b)))


def _foreign_mcap(path):
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("robot", {"name": "rover"})
        sid = w.register_schema("Pose", "jsonschema", b'{"type": "object"}')
        cid = w.register_channel("/pose", "json", sid)
        w.add_message(cid, log_time=0, data=b'{"x": 1}', publish_time=0)
        w.finish()


def test_bad_files_give_one_line_input_errors(recording, tmp_path):
    path = recording[0]
    data = path.read_bytes()
    with open(path, "rb") as f:
        c0 = make_reader(f).get_summary().chunk_indexes[0]
    png = b"\x89PNG\r\n\x1a\n" + b"\x00\x00\x00\rIHDR" + bytes(64)
    cases = {
        "truncated.mcap": (data[:c0.chunk_start_offset + c0.chunk_length // 2], "cut short before its first complete"),
        "header_only.mcap": (data[:12], "cut short before its metadata"),
        "notes.mcap": (b"these are my notes, not a recording\n", "not an MCAP file"),
        "image.mcap": (png, "not an MCAP file"),
        "tiny.mcap": (b"\x89MC", "not an MCAP file"),
        "empty.mcap": (b"", "is empty"),
    }
    for name, (content, words) in cases.items():
        p = tmp_path / name
        p.write_bytes(content)
        with pytest.raises(InputError) as e:
            read_recording(p)
        msg = str(e.value)
        assert msg.startswith(f"{p}: ") and "\n" not in msg and words in msg, (name, msg)
    p = tmp_path / "foreign.mcap"
    _foreign_mcap(p)
    with pytest.raises(InputError, match="not a blade-sim recording"):
        read_recording(p)
    with pytest.raises(InputError, match="no such file"):
        read_recording(tmp_path / "missing.mcap")


def test_sink_arguments_are_checked():
    for kw in ({"chunk_seconds": 0.0}, {"batch_seconds": float("nan")}, {"compression": "gzip"},
               {"scene_per_rev": -1}, {"plot_per_rev": 1.5}, {"zstd_level": 99}, {"chunk_bytes": 10},
               {"scene_points": 1}, {"scene_points": 3.0}, {"buffer_seconds": -1.0}, {"flush_wall": float("inf")}):
        with pytest.raises(InputError):
            McapSink("x.mcap", **kw)


# --- format 2: the compact encoding of the sample channels ---

def _bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def _special_floats(rng, n):
    """n float64 values including every awkward kind: signed zeros, subnormals, extremes, infinities and NaNs with
    distinct payloads."""
    special = np.array([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
                        -1.7976931348623157e308, np.inf, -np.inf, np.nan, 1.0 / 3.0, -2.0 ** -1074 * 3])
    nan_payloads = (np.uint64(0x7FF0000000000001) + rng.integers(0, 2**51, 4, dtype=np.uint64)).view(np.float64)
    bits = rng.integers(0, 2**63, n, dtype=np.uint64) | (rng.integers(0, 2, n, dtype=np.uint64) << np.uint64(63))
    return np.concatenate([special, -nan_payloads, bits.view(np.float64)])


def test_encoded_arrays_round_trip_bit_identically():
    rng = np.random.default_rng(7)
    for shape in ((0,), (1,), (2,), (3,), (7,), (240,), (241, 6), (5, 9)):
        a = _special_floats(rng, int(np.prod(shape)))[: int(np.prod(shape))].reshape(shape)
        text = encode_f8(a)
        assert isinstance(text, bytes) and b"\n" not in text
        assert text == base64.b64encode(a.astype("<f8").tobytes())  # standard base64 of little-endian float64
        back = decode_f8(text.decode())
        assert back.dtype == np.float64 and back.shape == (a.size,)
        np.testing.assert_array_equal(_bits(back), _bits(a).reshape(-1))
    # a strided (non-contiguous) view encodes its values in C order
    m = rng.normal(size=(6, 4))
    np.testing.assert_array_equal(decode_f8(encode_f8(m.T)), m.T.reshape(-1))
    for bad in ("not base64!", "AAAA", b"AAAAAAAAAA=="):  # bad alphabet; 3 and 7 bytes: not whole float64s
        with pytest.raises(ValueError):
            decode_f8(bad)


def test_recording_round_trips_every_float_bit_identically(tmp_path):
    """Samples with NaNs, infinities, signed zeros and subnormals in every field, inputs that change within a
    message (and others that do not), and batches of odd sizes (groups whose byte length is no multiple of 3)
    come back bit for bit; the display channels skip or json-encode what they cannot draw."""
    sc = load_scenario(DEFAULT)
    sim = simulator_for(sc)
    info = run_info(sc, sim.model)
    from blade_sim.sinks import SampleBatch

    rng = np.random.default_rng(3)
    n = 1000
    dt = sc.output_dt
    t = dt * np.arange(n)
    psi = sc.turbine.Omega * t
    no, ns, ni = len(info.output_names), len(info.state_names), len(info.input_names)
    outputs = rng.normal(size=(n, no)) * 1e3
    states = rng.normal(size=(n, ns)) * 1e-2
    inputs = np.tile(rng.normal(size=ni), (n, 1))
    inputs[500:] += 1.0  # a step in the inputs in the middle of a message
    inputs[700:, 3] = 0.0
    inputs[701, 3] = -0.0  # equal to its neighbours as a number, not as bits
    inputs[100, :] = _special_floats(rng, ni)[:ni]
    inputs[101:103] = np.nan  # NaN rows equal bit for bit (the same NaN), but not as numbers
    for arr in (outputs, states):
        idx = rng.integers(0, arr.size, 40)
        arr.flat[idx] = _special_floats(rng, 40)[:40]
    psi[10] = np.nan  # no scene frame there
    ref = SampleBatch(t=t, psi=psi, outputs=outputs, states=states, inputs=inputs)
    path = tmp_path / "special.mcap"
    sink = McapSink(path, batch_seconds=0.25)
    sink.open(info)
    for a, b in ((0, 1), (1, 8), (8, 331), (331, 600), (600, n)):
        sink.write(SampleBatch(*(getattr(ref, f)[a:b] for f in FIELDS)))
    sink.close()
    rec = read_recording(path)
    assert rec.complete and len(rec.batch) == n
    for f in FIELDS:
        np.testing.assert_array_equal(_bits(getattr(rec.batch, f)), _bits(getattr(ref, f)), err_msg=f)
    # the one-row inputs: in the messages whose samples share them, not in the one with the step
    with open(path, "rb") as fh:
        msgs = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=["/wind_inputs"])]
    rows = [len(decode_f8(m["inputs"])) // ni for m in msgs]
    t0 = [decode_f8(m["t"])[0] for m in msgs]
    mixed = [k for k, m in enumerate(msgs) if any(t0[k] <= t[i] <= decode_f8(m["t"])[-1] for i in (100, 500, 701))]
    assert len(mixed) == 3
    assert [r for k, r in enumerate(rows) if k not in mixed] == [1] * (len(msgs) - 3)
    assert all(rows[k] == msgs[k]["n"] > 1 for k in mixed)


def test_plot_channel_holds_decimated_samples(recording):
    path, mem, _ = recording
    t, out = mem.cat("t"), mem.cat("outputs")
    psi = mem.cat("psi")
    names = list(mem.info.output_names)
    with open(path, "rb") as f:
        msgs = [(m.log_time, json.loads(m.data)) for _, _, m in make_reader(f).iter_messages(topics=["/plot"])]
    sec = np.floor(psi * PLOT_PER_REV / (2 * math.pi) + 1e-9)
    rows = np.concatenate([[0], np.flatnonzero(np.diff(sec)) + 1])
    assert [lt for lt, _ in msgs] == np.rint(t[rows] * 1e9).astype(np.int64).tolist()
    for (_, m), r in zip(msgs, rows):
        assert abs(m["t"] - t[r]) <= 1e-9
        for k in ("tip_flap", "tip_lag", "tip_torsion", "root_M_out", "root_M_in"):
            assert abs(m[k] - out[r, names.index(k)]) <= 1e-9 * max(1.0, abs(out[r, names.index(k)])), k


def test_fixed_width_numbers():
    """The display channels' numbers: the numpy and the compiled renderer agree with each other and with %.*f (up
    to a last-digit tie), are valid JSON, and refuse what does not fit."""
    from viewers.mcap_sink import _SLOT, _render_jit, _Template

    rng = np.random.default_rng(5)
    v = np.concatenate([rng.normal(size=3000) * 10.0 ** rng.integers(-9, 4, 3000),
                        [0.0, -0.0, -4e-7, -5e-7, 5e-7, 1.0, -1.0, 9.9999995, -123.4567895, -9999.9999994, 10.0]])
    c = _fixed_text(v, 6, 12)
    for x, row in zip(v, c):
        s = bytes(row).decode()
        assert len(s) == 12 and json.loads(s) == pytest.approx(x, abs=1.000001e-6)
        ref = "%.6f" % x
        assert s.strip() == ref or s.strip() == ref.lstrip("-") or abs(float(s) - float(ref)) <= 1.000001e-6
    assert _fixed_text(np.array([1e4]), 6, 12) is None and _fixed_text(np.array([np.nan]), 6, 12) is None
    tpl = _Template('{"a":' + _SLOT + ',"b":[' + _SLOT + "," + _SLOT + "]}", 12, cid=3)
    vals = np.stack([np.rint(rng.uniform(0, 1e9, 50)), rng.normal(size=50) * 100, rng.normal(size=50)], axis=1)
    decs = np.array([0, 6, 6])
    tl = rng.integers(0, 2**62, 50)
    recs = tpl.render(vals, decs, tl, jit=False)  # whole message records: head, then the JSON text
    assert recs.shape == (50, tpl.HEAD + tpl.text_len)
    for rec, v, lt in zip(recs, vals, tl):
        op, length, cid, seq, log_time, publish_time = struct.unpack_from("<BQHIQQ", rec.tobytes())
        assert (op, length, cid, seq, log_time, publish_time) == (5, 22 + tpl.text_len, 3, 0, lt, lt)
        m = json.loads(rec[tpl.HEAD:].tobytes())
        assert m["a"] == int(v[0]) and np.allclose(m["b"], v[1:], rtol=0, atol=1.000001e-6)
    if _render_jit is not None:
        np.testing.assert_array_equal(tpl.render(vals, decs, tl), recs)
        assert tpl.render(np.array([[1.0, np.inf, 0.0]]), decs, tl[:1]) is None
    assert tpl.render(np.array([[1.0, 1e5, 0.0]]), decs, tl[:1], jit=False) is None


def test_reads_format_1_recordings(tmp_path):
    """A recording of format 1 (JSON arrays of %.17g numbers, 0.1 s messages) is still read."""
    from blade_sim.sinks import SampleBatch
    from viewers.mcap_sink import SAMPLE_TOPICS, _info_metadata

    sc = load_scenario(DEFAULT)
    sim = simulator_for(sc)
    info = run_info(sc, sim.model)
    b = sim.record(0.5, sc.output_dt)
    names = list(info.output_names)
    tip = [i for i, n in enumerate(names) if n.startswith("tip_")]
    wind = [names.index("azimuth"), names.index("aero_power")]
    root = [i for i in range(len(names)) if i not in tip + wind]
    path = tmp_path / "v1.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("run_info", {**_info_metadata(info), "format_version": "1"})
        ch = {tp: w.register_channel(tp, "json", w.register_schema(tp, "jsonschema", b"{}")) for tp in SAMPLE_TOPICS}
        for a in range(0, len(b), 24):
            s = slice(a, a + 24)
            tl, oc = b.t[s].tolist(), b.outputs[s].T.tolist()
            msgs = {"/modal_state": {"t": tl, "psi": b.psi[s].tolist(), "state_names": list(info.state_names),
                                     "q": b.states[s].tolist()},
                    "/tip": {"t": tl, **{names[i]: oc[i] for i in tip}},
                    "/root_loads": {"t": tl, **{names[i]: oc[i] for i in root}},
                    "/wind_inputs": {"t": tl, **{names[i]: oc[i] for i in wind}, "input_names": list(info.input_names),
                                     "inputs": b.inputs[s].tolist()}}
            lt = round(tl[0] * 1e9)
            for tp, m in msgs.items():
                w.add_message(ch[tp], log_time=lt, data=json.dumps(m).encode(), publish_time=lt)
        w.finish()
    rec = read_recording(path)
    assert rec.complete
    assert_same(rec.batch, SampleBatch(b.t, b.psi, b.outputs, b.states, b.inputs), tol=0)


def test_damaged_chunk_ends_the_read(recording, tmp_path):
    """A flipped bit inside a zstd chunk fails zstd's content checksum: the reader keeps the chunks before it."""
    path, mem, _ = recording
    data = bytearray(path.read_bytes())
    with open(path, "rb") as f:
        idx = make_reader(f).get_summary().chunk_indexes
    c = idx[2]
    data[c.chunk_start_offset + c.chunk_length - 100] ^= 0x10  # in the compressed records of the third chunk
    bad = tmp_path / "damaged.mcap"
    bad.write_bytes(bytes(data[:c.chunk_start_offset + c.chunk_length + 1000]))  # and no summary
    rec = read_recording(bad)
    assert not rec.complete and len(rec.batch) == 480
    assert_same(rec.batch, head(_concat(mem.batches), 480), tol=0)


def test_message_index_records_follow_the_spec():
    """The message index records of a chunk (``_index_records``; its numba version where present): one per channel
    in ascending id order (opcode 0x07, record length, channel id, the entries' byte length, then (log_time,
    offset) pairs in the order the messages were added), as the MCAP spec lays them out, against a dict-built
    reference."""
    from viewers.mcap_sink import _index_records, _index_records_jit

    rng = np.random.default_rng(3)
    E = 57
    ent = np.stack([rng.integers(1, 7, E), rng.integers(0, 10**12, E), np.cumsum(rng.integers(31, 900, E))], axis=1)
    ref = {}
    for c, t, o in ent.tolist():
        ref.setdefault(c, []).append((t, o))
    expect = b"".join(struct.pack("<BQHI", 0x07, 2 + 4 + 16 * len(v), c, 16 * len(v)) +
                      b"".join(struct.pack("<QQ", t, o) for t, o in v) for c, v in sorted(ref.items()))
    for fn in (_index_records, _index_records_jit):
        if fn is None:
            continue
        out = np.zeros(31 * E, dtype=np.uint8)
        chans, span = np.zeros((E, 3), dtype=np.int64), np.zeros(3, dtype=np.int64)
        C = fn(ent, out, chans, span)
        assert C == len(ref)
        assert bytes(out[:span[2]]) == expect
        assert span[0] == ent[:, 1].min() and span[1] == ent[:, 1].max()
        starts = [0]
        for _, v in sorted(ref.items()):
            starts.append(starts[-1] + 15 + 16 * len(v))
        assert chans[:C].tolist() == [[c, len(v), s] for (c, v), s in zip(sorted(ref.items()), starts)]


def _check_message_indexes(path) -> int:
    """Every chunk's message index records, read with mcap's stream reader, against the chunk's records: each
    entry points at a message record of its channel and log time, and every message of the chunk has one entry.
    Returns the number of messages."""
    import zstandard
    from mcap.records import MessageIndex

    chunk, seen, total = None, {}, 0

    def done():
        if chunk is not None:
            msgs = [r for r in breakup_chunk(chunk) if isinstance(r, Message)]
            assert sorted(seen.items()) == sorted(Counter(m.channel_id for m in msgs).items())

    with open(path, "rb") as f:
        for rec in StreamReader(f, skip_magic=False, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                done()
                chunk, seen = rec, {}
                assert rec.compression in ("zstd", "")
                data = zstandard.ZstdDecompressor().decompress(rec.data) if rec.compression else rec.data
            elif isinstance(rec, MessageIndex):
                for log_time, off in rec.records:
                    op, length, cid, seq, lt = struct.unpack_from("<BQHIQ", data, off)
                    assert (op, cid, lt) == (0x05, rec.channel_id, log_time)
                    assert off + 9 + length <= len(data)
                seen[rec.channel_id] = len(rec.records)
                total += len(rec.records)
    done()
    return total


@pytest.mark.parametrize("mode", ["alternating", "small chunks"])
def test_message_indexes_point_at_their_messages(recording, tmp_path, mode):
    """The message indexes of chunks made by both paths in turn (numba blocks and messages added one by one, mixed
    in one chunk: batch_seconds < chunk_seconds, every write processed at once) and of chunks cut by a small byte
    limit: every entry points at its message, every message is indexed, and the file reads back."""
    _, mem, _ = recording
    path = tmp_path / "m.mcap"
    if mode == "alternating":
        sink = McapSink(path, chunk_seconds=1.0, batch_seconds=0.25, buffer_seconds=0.0)
    else:
        sink = McapSink(path, chunk_bytes=4096)
    sink.open(mem.info)
    parts = [tuple(getattr(b, f) for f in FIELDS) for b in mem.batches]
    whole = [np.concatenate(c) for c in zip(*parts)]
    from blade_sim.sinks import SampleBatch

    for k, a in enumerate(range(0, len(whole[0]), 100)):  # 100-sample batches, the path switched at each
        sink._jit = mode != "alternating" or k % 2 == 0
        sink.write(SampleBatch(*(x[a:a + 100] for x in whole)))
    sink.close()
    n = _check_message_indexes(path)
    with open(path, "rb") as f:
        assert n == make_reader(f).get_summary().statistics.message_count == sum(sink.n_messages.values())
    rec = read_recording(path)
    assert rec.complete
    assert_same(rec.batch, _concat(mem.batches))
