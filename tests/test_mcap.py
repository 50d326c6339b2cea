"""MCAP recordings (viewers/mcap_sink.py, viewers/mcap_reader.py): every output sample one message of plain numbers
that Foxglove's own decoders (mcap-ros1-support, mcap-protobuf-support) read from the file's schemas; the same
samples back bit for bit; files cut short, killed, interrupted by SIGINT or SIGTERM; one-line errors."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("foxglove")
from mcap.reader import make_reader  # noqa: E402
from mcap.writer import Writer  # noqa: E402

from blade_sim.errors import InputError  # noqa: E402
from blade_sim.model.signals import INPUTS, OUTPUTS  # noqa: E402
from blade_sim.scenario import load_scenario  # noqa: E402
from blade_sim.simulate import simulate_scenario  # noqa: E402
from blade_sim.sinks import MemorySink, SampleBatch  # noqa: E402
from viewers.mcap_reader import read_recording  # noqa: E402
from viewers.mcap_sink import LAYOUT, McapSink  # noqa: E402
from viewers.recording import info_metadata, sample_fields  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "scenarios" / "mod0_rated.toml"
DURATION = 3.0  # s: 2 revolutions at 40 rpm, 721 samples at 1 deg
FIELDS = ("t", "psi", "outputs", "states", "inputs")


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def assert_same(a, b):
    """Two SampleBatches equal bit for bit."""
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert np.array_equal(bits(x), bits(y)), name


def head(batch, n):
    return SampleBatch(*(getattr(batch, f)[:n] for f in FIELDS))


def chunk_ends(path):
    """The end offsets of the chunk records that lie wholly in the file (walking the record framing)."""
    data = Path(path).read_bytes()
    pos, ends = 8, []
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > len(data):
            break
        pos += 9 + length
        if op == 0x06:
            ends.append(pos)
    return ends


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """3 s of the default scenario recorded to MCAP, and the samples as the run handed them to its sinks."""
    path = tmp_path_factory.mktemp("mcap") / "run.mcap"
    mem = MemorySink()
    res = simulate_scenario(load_scenario(DEFAULT), duration=DURATION, progress=False, sinks=(mem, McapSink(path)))
    return path, mem, res


def decoded(path, topic):
    """(schema, channel, message, decoded) of every message on topic, decoded by Foxglove's decoders from the
    schema in the file."""
    from mcap_protobuf.decoder import DecoderFactory as Protobuf
    from mcap_ros1.decoder import DecoderFactory as Ros1

    with open(path, "rb") as f:
        return list(make_reader(f, decoder_factories=[Ros1(), Protobuf()]).iter_decoded_messages(topics=[topic]))


def test_every_output_sample_is_a_message_of_plain_numbers(recording):
    """A Foxglove user plots any output at every sample: one /sample message per row of the run's table, each
    field a number equal to the table's (bit for bit), decoded through the ROS 1 schema in the file."""
    path, mem, res = recording
    msgs = decoded(path, "/sample")
    assert len(msgs) == len(res.t) == mem.n == 721
    schema, channel = msgs[0][0], msgs[0][1]
    assert (schema.encoding, channel.message_encoding, schema.name) == ("ros1msg", "ros1", "blade_sim/Sample")
    b = mem.joined()
    table = {"t": b.t, "psi": b.psi, **dict(zip(mem.info.output_names, b.outputs.T)),
             **dict(zip(mem.info.input_names, b.inputs.T)), **dict(zip(mem.info.state_names, b.states.T))}
    for name, ref in table.items():
        got = np.array([getattr(d, name) for _, _, _, d in msgs])
        assert got.dtype == np.float64 and np.array_equal(bits(got), bits(ref)), name
    np.testing.assert_array_equal(np.array([d.tip_flap for *_, d in msgs]), res["tip_flap"])
    assert [m.log_time for _, _, m, _ in msgs] == np.rint(b.t * 1e9).astype(np.int64).tolist()


def test_the_schema_names_every_field_with_its_unit(recording):
    path, mem, _ = recording
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    ch = next(c for c in summary.channels.values() if c.topic == "/sample")
    lines = [ln for ln in summary.schemas[ch.schema_id].data.decode().splitlines() if not ln.startswith("#")]
    units = {s.name: s.unit for s in OUTPUTS + INPUTS}
    expected = ["t", "psi", *mem.info.output_names, *mem.info.input_names, *mem.info.state_names]
    assert [ln.split()[1] for ln in lines] == expected
    for ln in lines:
        name = ln.split()[1]
        assert ln.startswith(f"float64 {name}  # [")
        if name in units:
            assert f"# [{units[name]}] " in ln, ln
    assert "# [m] tip flap deflection" in "\n".join(lines)


def test_scene_updates_draw_the_blade_where_it_is(recording):
    """/blade_scene: foxglove.SceneUpdate (protobuf, the SDK's own schema) 12 times a revolution; the blade line
    runs from the root (e1 from the hub) to the tip (about e1 + l), at the sample's azimuth."""
    path, mem, _ = recording
    msgs = decoded(path, "/blade_scene")
    info, b = mem.info, mem.joined()
    sector = np.floor(b.psi * 12 / (2 * math.pi) + 1e-9)
    assert len(msgs) == 1 + np.count_nonzero(np.diff(sector)) == 25
    assert msgs[0][0].name == "foxglove.SceneUpdate" and msgs[0][0].encoding == "protobuf"
    times = np.rint(b.t * 1e9).astype(np.int64)
    for _, _, m, d in msgs:
        i = int(np.searchsorted(times, m.log_time))
        ent = d.entities[0]
        assert ent.frame_id == "world" and ent.timestamp.seconds * 10**9 + ent.timestamp.nanos == m.log_time
        pts = np.array([[p.x, p.y, p.z] for p in ent.lines[0].points])
        assert len(pts) == 11
        r = np.hypot(pts[:, 0], pts[:, 1])
        assert abs(r[0] - info.hub_offset) < 1e-9  # the root does not move
        assert abs(r[-1] - (info.hub_offset + info.length * math.cos(info.precone))) < 0.01 * info.length
        az = math.atan2(pts[-1, 1], pts[-1, 0])  # X down, Y lateral: psi = 0 points down
        assert abs(math.remainder(az - b.psi[i], 2 * math.pi)) < 0.01


def test_metadata_make_the_file_self_contained(recording):
    path, mem, _ = recording
    with open(path, "rb") as f:
        meta = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    assert set(meta) == {"scenario", "blade", "versions", "run_info"}
    assert meta["scenario"]["text"] == mem.info.scenario_text and meta["versions"]["format"] == "blade-sim-mcap 3"
    assert meta["run_info"] == info_metadata(mem.info)
    rec = read_recording(path)
    assert rec.complete and rec.info.output_names == mem.info.output_names
    np.testing.assert_array_equal(rec.info.flap, mem.info.flap)
    assert_same(rec.batch, mem.joined())
    assert rec.n_messages == {"/sample": 721, "/blade_scene": 25}


def test_every_float_reads_back_bit_identically(recording, tmp_path):
    """NaN payloads, infinities, signed zeros and subnormals in every field but t."""
    info = recording[1].info
    rng = np.random.default_rng(7)
    n, w = 500, len(sample_fields(info))
    special = np.array([0.0, -0.0, 5e-324, -5e-324, 1.7976931348623157e308, np.inf, -np.inf, np.nan, 1 / 3])
    raw = rng.integers(0, 2**64 - 1, (n, w - 1), dtype=np.uint64, endpoint=True).view(np.float64)
    raw[:len(special)] = special[:, None]
    t = np.arange(n) * 1e-3
    no, ni = len(info.output_names), len(info.input_names)
    batch = SampleBatch(t=t, psi=raw[:, 0], outputs=raw[:, 1:1 + no], inputs=raw[:, 1 + no:1 + no + ni],
                        states=raw[:, 1 + no + ni:])
    with McapSink(tmp_path / "bits.mcap", scene_per_rev=0) as sink:
        sink.open(info)
        sink.write(head(batch, 200))
        sink.write(SampleBatch(*(getattr(batch, f)[200:] for f in FIELDS)))
    assert_same(read_recording(tmp_path / "bits.mcap").batch, batch)


def test_a_file_cut_short_reads_up_to_its_last_complete_chunk(recording, tmp_path):
    """The sink flushes a chunk each second of simulated time: a cut in the third chunk keeps the first two
    seconds; without its footer, every sample."""
    path, mem, _ = recording
    data, ref = path.read_bytes(), mem.joined()
    ends = chunk_ends(path)
    assert len(ends) == 4  # [0, 1), [1, 2), [2, 3) s and the sample at 3 s
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:ends[1] + (ends[2] - ends[1]) // 2])
    rec = read_recording(cut)
    n = int(np.count_nonzero(ref.t < 2.0 - 1e-12))
    assert not rec.complete and len(rec) == n == 480
    assert_same(rec.batch, head(ref, n))
    cut.write_bytes(data[:-12])
    rec = read_recording(cut)
    assert not rec.complete
    assert_same(rec.batch, ref)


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


def chunk_ends_or_none(out):
    """The chunks of the run's .mcap, written under its temporary name (none before it exists)."""
    p = out / "mod0_rated.mcap.part"
    return chunk_ends(p) if p.exists() else []


def _env():
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def _wait_for_chunks(proc, path, n, timeout=120.0):
    deadline = time.monotonic() + timeout
    while not (path.exists() and len(chunk_ends(path)) >= n):
        assert proc.poll() is None, f"the run ended first: {proc.stderr.read().decode()[-2000:]}"
        assert time.monotonic() < deadline, f"no {n} chunks within {timeout} s"
        time.sleep(0.05)


def test_a_killed_run_reads_up_to_about_its_last_second(tmp_path):
    path, script = tmp_path / "killed.mcap", tmp_path / "run.py"
    script.write_text(KILLED_RUN)
    proc = subprocess.Popen([sys.executable, str(script), str(DEFAULT), str(path)], cwd=str(tmp_path), env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait_for_chunks(proc, path, 3)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    n_chunks = len(chunk_ends(path))
    rec = read_recording(path)
    assert not rec.complete
    sc = load_scenario(DEFAULT)
    b = rec.batch
    assert len(b) == round(n_chunks / sc.output_dt)  # every sample of the complete chunks, a second each
    mem = MemorySink()
    simulate_scenario(sc, duration=b.t[-1] + 0.5 * sc.output_dt, progress=False, sinks=(mem,))
    assert_same(b, head(mem.joined(), len(b)))


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_sigint_and_sigterm_close_the_file_with_its_summary(tmp_path, sig, code):
    """``blade-sim run`` stopped by Ctrl-C or SIGTERM: the .mcap complete (summary, footer), the same samples as
    the output table, exit 130 or 143."""
    from processes import signalled

    out = tmp_path / "out"
    code_, stdout, stderr = signalled(["-m", "blade_sim", "run", DEFAULT, "--revs", "2000", "--out-dir", out,
                                       "--no-rrd"], tmp_path, lambda: len(chunk_ends_or_none(out)) >= 3, sig)
    assert code_ == code, stderr[-2000:]
    assert f"(interrupted by {signal.Signals(sig).name} at t = " in stdout
    rec = read_recording(out / "mod0_rated.mcap")
    assert rec.complete
    table = np.loadtxt(out / "mod0_rated_outputs.csv", delimiter=",", skiprows=1)
    assert len(table) == len(rec) > 3 / load_scenario(DEFAULT).output_dt
    np.testing.assert_allclose(table[:, 0], rec.batch.t, rtol=1e-9, atol=1e-9)  # the table: 10 digits
    np.testing.assert_allclose(table[:, 1:], rec.batch.outputs, rtol=1e-6, atol=1e-9)


def _recording_of_format(path, fmt):
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        if fmt:
            w.add_metadata("versions", {"format": f"blade-sim-mcap {fmt}"})
            w.add_metadata("run_info", {"format_version": fmt})
        sid = w.register_schema("blade_sim.Tip", "jsonschema", b'{"type": "object"}')
        cid = w.register_channel("/tip", "json", sid)
        w.add_message(cid, log_time=0, data=b'{"n": 1}', publish_time=0)
        w.finish()


def test_bad_files_give_one_line_input_errors(recording, tmp_path):
    data = recording[0].read_bytes()
    cases = {
        "header_only.mcap": (data[:40], "cut short before its metadata"),
        "notes.mcap": (b"these are my notes, not a recording\n", "not an MCAP file"),
        "image.mcap": (b"\x89PNG\r\n\x1a\n" + bytes(64), "not an MCAP file"),
        "empty.mcap": (b"", "is empty"),
    }
    for name, (content, words) in cases.items():
        p = tmp_path / name
        p.write_bytes(content)
        with pytest.raises(InputError) as e:
            read_recording(p)
        msg = str(e.value)
        assert msg.startswith(f"{p}: ") and "\n" not in msg and words in msg, (name, msg)
    for fmt, words in (("2", "format 2; this version reads format 3"), ("", "not a blade-sim recording")):
        p = tmp_path / f"format{fmt}.mcap"
        _recording_of_format(p, fmt)
        with pytest.raises(InputError, match=words):
            read_recording(p)
    with pytest.raises(InputError, match="no such file"):
        read_recording(tmp_path / "missing.mcap")
    with pytest.raises(InputError, match="is a directory"):
        read_recording(tmp_path)


def test_sink_arguments_are_checked():
    for kw in ({"flush_seconds": 0.0}, {"flush_seconds": float("nan")}, {"compression": "gzip"},
               {"scene_per_rev": -1}, {"scene_per_rev": 1.5}, {"scene_points": 1}, {"display_scale": -1.0},
               {"serve": 70000}, {"serve": True}):
        with pytest.raises(InputError, match="McapSink: " + next(iter(kw))):
            McapSink("x.mcap", **kw)
    with pytest.raises(InputError, match="path"):
        McapSink(None)


def test_live_server_serves_while_the_run_records(recording, tmp_path):
    """McapSink(serve=PORT): Foxglove's WebSocket server listens during the run and is stopped at close."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    sink = McapSink(tmp_path / "live.mcap", serve=port)
    sink.open(recording[1].info)
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            pass
        sink.write(head(recording[1].joined(), 10))
    finally:
        sink.close()
    assert len(read_recording(tmp_path / "live.mcap")) == 10
    deadline = time.monotonic() + 10.0  # the SDK's server releases its port soon after stop(), not at once
    with pytest.raises(OSError):
        while time.monotonic() < deadline:
            socket.create_connection(("127.0.0.1", port), timeout=2).close()
            time.sleep(0.05)


def test_the_foxglove_layout_plots_fields_of_the_recording(recording):
    """The shipped layout: a 3D panel on the scene and plots whose paths are fields of /sample."""
    layout = json.loads(LAYOUT.read_text())
    names = {n for n, _, _ in sample_fields(recording[1].info)}
    panels = layout["configById"]
    assert any(k.startswith("3D!") and "/blade_scene" in v["topics"] for k, v in panels.items())
    paths = [p["value"] for k, v in panels.items() if k.startswith("Plot!") for p in v["paths"]]
    assert {"/sample.tip_flap", "/sample.tip_lag", "/sample.root_M_out", "/sample.root_M_in"} <= set(paths)
    assert all(p.split(".", 1)[0] == "/sample" and p.split(".", 1)[1] in names for p in paths)

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)
