"""Read an MCAP recording made by ``viewers.mcap_sink.McapSink`` back into a RunInfo and one SampleBatch.

    rec = read_recording("run.mcap")
    rec.info      # blade_sim.sinks.RunInfo rebuilt from the metadata records (scenario and blade text, geometry)
    rec.batch     # blade_sim.sinks.SampleBatch: every sample in time order (t, psi, outputs, states, inputs)
    rec.complete  # False when the file has no usable summary (the recording process was killed)
    rec.n_messages  # messages per topic that were read

A complete file is read through its summary and chunk indexes (``mcap.reader.SeekingReader``). A file cut short
is read linearly (``mcap.stream_reader.StreamReader``) up to the end of its last complete record, so that a run
killed while recording is still read up to its last complete chunk; a damaged record ends the read there.

The sample channels are decoded per format (2: base64 float64, ``decode_f8``, bit-identical; 1: JSON numbers) and
matched by their sample time; the display channels are counted, not decoded. Errors are one-line
``blade_sim.errors.InputError(path, field, rule)``. The format and the reader's rules: ``docs/recordings.md``.
"""

from __future__ import annotations

import base64
import binascii
import json
import os
import struct
from dataclasses import dataclass, field

import numpy as np

from blade_sim.errors import InputError
from blade_sim.sinks import RunInfo, SampleBatch

__all__ = ["Recording", "read_recording", "decode_f8"]

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
SAMPLE_TOPICS = ("/modal_state", "/tip", "/root_loads", "/wind_inputs")
_FOOTER_OPCODE = 0x02
_CHUNK_OPCODE = 0x06
_FOOTER_RECORD = 1 + 8 + 20  # opcode, length, summary_start, summary_offset_start, summary_crc


@dataclass(frozen=True, eq=False)
class Recording:
    """A recording read back: its RunInfo, all samples (one SampleBatch, time order), whether the file was
    complete (had its summary), and the number of messages read per topic."""

    info: RunInfo
    batch: SampleBatch
    complete: bool
    n_messages: dict = field(default_factory=dict)
    path: str = ""

    def __len__(self) -> int:
        return len(self.batch)


class _Prefix:
    """The first ``end`` bytes of a file opened in binary mode (from where it stands), as a readable stream."""

    def __init__(self, f, end: int):
        self._f, self._left = f, end

    def read(self, n: int = -1) -> bytes:
        if n is None or n < 0:
            n = self._left
        n = min(n, self._left)
        data = self._f.read(n) if n > 0 else b""
        self._left -= len(data)
        return data


def _complete_prefix(f, size: int) -> tuple[int, int]:
    """Walk the record framing from after the magic; returns (end of the last record lying wholly in the file,
    number of complete chunk records)."""
    pos, chunks = len(MAGIC), 0
    while pos + 9 <= size:
        f.seek(pos)
        op, length = struct.unpack("<BQ", f.read(9))
        if pos + 9 + length > size:
            break
        pos += 9 + length
        chunks += op == _CHUNK_OPCODE
        if op == _FOOTER_OPCODE:
            break
    return pos, chunks


def _has_footer(f, size: int) -> bool:
    if size < 2 * len(MAGIC) + _FOOTER_RECORD:
        return False
    f.seek(size - len(MAGIC) - _FOOTER_RECORD)
    tail = f.read(_FOOTER_RECORD + len(MAGIC))
    op, length = struct.unpack("<BQ", tail[:9])
    return tail[-len(MAGIC):] == MAGIC and op == _FOOTER_OPCODE and length == 20


def _read_indexed(f):
    """(metadata, channels {id: (topic, schema name)}, messages [(channel id, log_time, data)]) or None when the
    file has no usable summary."""
    from mcap.reader import SeekingReader

    reader = SeekingReader(f)
    summary = reader.get_summary()
    if summary is None:
        return None
    meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    chans = {cid: (c.topic, summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else "")
             for cid, c in summary.channels.items()}
    msgs = [(m.channel_id, m.log_time, m.data) for _, _, m in reader.iter_messages(log_time_order=True)]
    return meta, chans, msgs


def _read_stream(f, end: int):
    """As _read_indexed, by a linear read of the first ``end`` bytes (complete records only)."""
    from mcap.exceptions import EndOfFile
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    f.seek(0)
    meta, schemas, chans, msgs = {}, {}, {}, []
    reader = StreamReader(_Prefix(f, end), validate_crcs=True)
    try:
        for r in reader.records:
            if isinstance(r, Metadata):
                meta[r.name] = dict(r.metadata)
            elif isinstance(r, Schema):
                schemas[r.id] = r.name
            elif isinstance(r, Channel):
                chans[r.id] = (r.topic, schemas.get(r.schema_id, ""))
            elif isinstance(r, Message):
                msgs.append((r.channel_id, r.log_time, r.data))
    except EndOfFile:
        pass  # the end of the complete records: no footer
    except Exception:  # noqa: BLE001 - a damaged record (bad CRC, undecodable chunk): keep what came before it
        pass
    msgs.sort(key=lambda m: m[1])  # stable: file order among equal times
    return meta, chans, msgs


def _run_info(src: str, meta: dict) -> RunInfo:
    if "run_info" not in meta:
        raise InputError(src, "recording", "is an MCAP file but not a blade-sim recording (it has no 'run_info' "
                         "metadata record)")
    d = meta["run_info"]
    try:
        N = int(d["n_modes"])

        def arr(k):
            a = np.asarray(json.loads(d[k]), dtype=float)
            return a.reshape(N, -1) if k != "xbar" else a

        return RunInfo(
            scenario_name=d["scenario_name"], scenario_text=d["scenario_text"], blade_text=d["blade_text"],
            versions=json.loads(d["versions"]), output_names=tuple(json.loads(d["output_names"])),
            output_units=tuple(json.loads(d["output_units"])), state_names=tuple(json.loads(d["state_names"])),
            input_names=tuple(json.loads(d["input_names"])), input_units=tuple(json.loads(d["input_units"])),
            length=float(d["length"]), hub_offset=float(d["hub_offset"]), precone=float(d["precone"]),
            hub_height=float(d["hub_height"]), Omega=float(d["Omega"]), n_modes=N, xbar=arr("xbar"),
            flap=arr("flap"), lag=arr("lag"), torsion=arr("torsion"), extra=json.loads(d.get("extra", "{}")))
    except (KeyError, ValueError, TypeError) as e:
        raise InputError(src, "run_info", f"metadata record is incomplete or malformed ({type(e).__name__}: "
                         f"{str(e).splitlines()[0] if str(e) else ''})") from None


def decode_f8(text) -> np.ndarray:
    """The float64 array (flat, native byte order) of a base64 text of little-endian float64 values (str or ASCII
    bytes; the encoding of ``viewers.mcap_sink.encode_f8``): bit-identical to what was encoded. ValueError if the
    text is not base64 or its length is not a whole number of float64 values."""
    try:
        raw = base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError, TypeError):
        raise ValueError("not base64 text") from None
    if len(raw) % 8:
        raise ValueError(f"{len(raw)} bytes: not a whole number of float64 values")
    return np.frombuffer(raw, dtype="<f8").astype(float)


def _columns(src: str, topic: str, payloads: list, rows: dict | None = None) -> dict:
    """Concatenate the per-message arrays of one topic: {field: flat array} (base64 float64 text or JSON numbers).
    rows: {field: width} of the row-per-sample fields that a message may hold once for all its n samples (format 2:
    the inputs, when they are the same for all of them); such a row is repeated n times."""
    rows = rows or {}
    cols: dict[str, list] = {}
    for data in payloads:
        try:
            m = json.loads(data)
        except ValueError:
            raise InputError(src, topic, "a message is not valid JSON") from None
        if not isinstance(m, dict):
            raise InputError(src, topic, "a message is not a JSON object")
        n = m.get("n")
        for k, v in m.items():
            if k in ("state_names", "input_names", "n"):
                continue
            cols.setdefault(k, []).append((v, n))
    out = {}
    for k, parts in cols.items():
        try:
            arrs = []
            for p, n in parts:
                a = decode_f8(p) if isinstance(p, str) else np.asarray(p, dtype=float).reshape(-1)
                if k in rows and isinstance(n, int) and n > 1 and a.size == rows[k]:
                    a = np.tile(a, n)  # one row for the n samples
                arrs.append(a)
            out[k] = np.concatenate(arrs)
        except (ValueError, TypeError):
            raise InputError(src, topic, f"field {k!r} is not an array of numbers of one shape (base64 float64 "
                             "or JSON numbers)") from None
    if "t" not in out:
        out["t"] = np.zeros(0)
    return out


def _match(t0: np.ndarray, tc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each time of t0: whether tc holds it, and where."""
    if len(tc) == 0:
        return np.zeros(len(t0), dtype=bool), np.zeros(len(t0), dtype=np.int64)
    order = np.argsort(tc, kind="stable")
    ts = tc[order]
    j = np.minimum(np.searchsorted(ts, t0), len(ts) - 1)
    return ts[j] == t0, order[j]


def read_recording(path) -> Recording:
    """Read a blade-sim MCAP recording (complete, or cut short: up to its last complete chunk)."""
    src = str(path)
    try:
        size = os.path.getsize(path)
        f = open(path, "rb")
    except FileNotFoundError:
        raise InputError(src, "file", "no such file") from None
    except IsADirectoryError:
        raise InputError(src, "file", "is a directory, not an MCAP recording") from None
    except OSError as e:
        raise InputError(src, "file", f"cannot be read ({e.strerror})") from None
    with f:
        if size == 0:
            raise InputError(src, "file", "is empty (0 bytes), not an MCAP recording")
        head = f.read(len(MAGIC))
        if head != MAGIC:
            raise InputError(src, "file", "is not an MCAP file (bad magic bytes at the start)")
        got = None
        complete = False
        if _has_footer(f, size):
            try:
                f.seek(0)
                got = _read_indexed(f)
                complete = got is not None
            except Exception:  # noqa: BLE001 - a damaged summary: read the data section linearly instead
                got = None
        if got is None:
            end, _ = _complete_prefix(f, size)
            got = _read_stream(f, end)
    meta, chans, msgs = got
    if "run_info" not in meta and not complete and not any(t in SAMPLE_TOPICS for t, _ in chans.values()):
        raise InputError(src, "recording", "was cut short before its metadata was complete (no 'run_info' record)")
    info = _run_info(src, meta)
    topic_of = {cid: t for cid, (t, _) in chans.items()}
    n_messages: dict[str, int] = {}
    payloads: dict[str, list] = {}
    for cid, _, data in msgs:
        t = topic_of.get(cid)
        if t is None:
            continue
        n_messages[t] = n_messages.get(t, 0) + 1
        payloads.setdefault(t, []).append(data)
    present = {t for t, _ in chans.values()}
    missing = [t for t in SAMPLE_TOPICS if t not in present]
    if missing:
        if not complete:
            raise InputError(src, "recording", "was cut short before its first complete chunk: it holds no samples")
        raise InputError(src, "recording", f"is not a blade-sim recording: channel(s) {', '.join(missing)} missing")
    cols = {t: _columns(src, t, payloads.get(t, []), {"inputs": len(info.input_names)}) for t in SAMPLE_TOPICS}
    # samples present in every channel, matched by t
    t0 = cols["/modal_state"]["t"]
    keep = np.zeros(len(t0), dtype=bool)
    keep[np.unique(t0, return_index=True)[1]] = True  # a time written twice (damaged file) counts once
    idx = {}
    for topic in SAMPLE_TOPICS:
        ok, idx[topic] = _match(t0, cols[topic]["t"])
        keep &= ok
    n = int(keep.sum())
    if n == 0 and not complete:
        raise InputError(src, "recording", "was cut short before its first complete chunk: it holds no samples")
    ns, ni = len(info.state_names), len(info.input_names)

    def take(topic, key, width=None):
        if n == 0:  # a complete recording without samples
            return np.zeros((0, width)) if width else np.zeros(0)
        c = cols[topic]
        if key not in c:
            raise InputError(src, topic, f"field {key!r} is missing")
        a = c[key]
        if width is not None:
            a = a.reshape(-1, width) if a.size else np.zeros((0, width))
        if len(a) != len(c["t"]):
            raise InputError(src, topic, f"field {key!r} has {len(a)} samples, t has {len(c['t'])}")
        return a[idx[topic][keep]]

    outputs = np.empty((n, len(info.output_names)))
    for k, name in enumerate(info.output_names):
        topic = next((tp for tp in ("/tip", "/root_loads", "/wind_inputs") if name in cols[tp]), None)
        if topic is None:
            if n == 0:
                continue
            raise InputError(src, "recording", f"output {name!r} is in no channel")
        outputs[:, k] = take(topic, name)
    t = t0[keep]
    batch = SampleBatch(t=t, psi=take("/modal_state", "psi"), outputs=outputs,
                        states=take("/modal_state", "q", ns), inputs=take("/wind_inputs", "inputs", ni))
    if n > 1 and np.any(np.diff(t) <= 0):
        order = np.argsort(t, kind="stable")
        batch = SampleBatch(t=t[order], psi=batch.psi[order], outputs=outputs[order], states=batch.states[order],
                            inputs=batch.inputs[order])
    return Recording(info=info, batch=batch, complete=complete, n_messages=n_messages, path=src)
