"""Read a recording of ``viewers.mcap_sink.McapSink`` back into a RunInfo and one SampleBatch, bit for bit:

    rec = read_recording("run.mcap")
    rec.info, rec.batch    # blade_sim.sinks.RunInfo and SampleBatch (t, psi, outputs, states, inputs; time order)
    rec.complete           # False when the file has no summary (its process was killed): read up to its last chunk

The file is read linearly (``mcap.stream_reader.StreamReader``, CRCs checked) up to its footer, or up to its last
complete record when it was cut short. Errors are one line, ``blade_sim.errors.InputError``
naming the file; a recording of another format version says which. The format: docs/recording.md.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from blade_sim.errors import InputError
from blade_sim.sinks import RunInfo, SampleBatch

from .recording import FORMAT, FORMAT_VERSION, SAMPLE_TOPIC, info_from_metadata, sample_fields, schema_field_names

__all__ = ["Recording", "read_recording"]

MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True, eq=False)
class Recording:
    """A recording read back: its RunInfo, all samples (time order), whether the file was complete, and the
    number of messages per topic."""

    info: RunInfo
    batch: SampleBatch
    complete: bool
    n_messages: dict = field(default_factory=dict)
    path: str = ""

    def __len__(self) -> int:
        return len(self.batch)


def _read(f):
    """(metadata, channels {id: (topic, schema text)}, messages [(channel id, data)], whether the file ended with
    its footer), read linearly up to the first record that is cut off or damaged."""
    from mcap.records import Channel, Footer, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    meta, schemas, chans, msgs, complete = {}, {}, {}, [], False
    f.seek(0)
    try:
        for r in StreamReader(f, validate_crcs=True).records:
            if isinstance(r, Metadata):
                meta[r.name] = dict(r.metadata)
            elif isinstance(r, Schema):
                schemas[r.id] = r.data
            elif isinstance(r, Channel):
                chans[r.id] = (r.topic, schemas.get(r.schema_id, b""))
            elif isinstance(r, Message):
                msgs.append((r.channel_id, r.data))
            elif isinstance(r, Footer):
                complete = True
    except Exception:  # noqa: BLE001 - the end of the complete records, or a damaged one: keep what came before
        pass
    return meta, chans, msgs, complete


def _format(meta: dict, chans: dict) -> str:
    """The recording's format version ("?" when it says none)."""
    fmt = meta.get("versions", {}).get("format", meta.get("run_info", {}).get("format_version", ""))
    return fmt.removeprefix("blade-sim-mcap ") or ("1" if any(t == "/modal_state" for t, _ in chans.values()) else "?")


def read_recording(path) -> Recording:
    """Read a blade-sim MCAP recording (complete, or cut short: up to its last complete chunk)."""
    src = str(path)
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as f:
            if f.read(len(MAGIC)) != MAGIC:
                raise InputError(src, "file", "is empty" if size == 0 else
                                 "is not an MCAP file (bad magic bytes at the start)")
            meta, chans, msgs, complete = _read(f)
    except FileNotFoundError:
        raise InputError(src, "file", "no such file") from None
    except IsADirectoryError:
        raise InputError(src, "file", "is a directory, not an MCAP recording") from None
    except OSError as e:
        raise InputError(src, "file", f"cannot be read ({e.strerror})") from None
    if "run_info" not in meta:
        raise InputError(src, "recording", "is not a blade-sim recording (no 'run_info' metadata record)"
                         if complete else "was cut short before its metadata was written")
    version = _format(meta, chans)
    if version != FORMAT_VERSION:
        raise InputError(src, "format", f"is a blade-sim recording of format {version}; this version reads format "
                         f"{FORMAT_VERSION} ({FORMAT}) only: record the run again with blade-sim run")
    try:
        info = info_from_metadata(meta["run_info"])
    except (KeyError, ValueError, TypeError) as e:
        raise InputError(src, "run_info", f"metadata record is incomplete or malformed ({type(e).__name__}: "
                         f"{str(e).splitlines()[0] if str(e) else ''})") from None
    names = [n for n, _, _ in sample_fields(info)]
    sample_ids = [cid for cid, (t, _) in chans.items() if t == SAMPLE_TOPIC]
    for cid in sample_ids:
        try:
            ok = schema_field_names(bytes(chans[cid][1]).decode()) == names
        except (ValueError, UnicodeDecodeError):
            ok = False
        if not ok:
            raise InputError(src, SAMPLE_TOPIC, "the channel's schema does not list the fields of the run_info "
                             "metadata (t, psi, outputs, inputs, states) in order")
    n_messages = dict(Counter(chans.get(cid, ("?",))[0] for cid, _ in msgs))
    L = 8 * len(names)
    data = [d for cid, d in msgs if cid in sample_ids]
    if any(len(d) != L for d in data):
        raise InputError(src, SAMPLE_TOPIC, f"a message is not {L} bytes ({len(names)} float64 fields)")
    if not data:
        raise InputError(src, "recording", "holds no samples" + ("" if complete else ": cut short or damaged before "
                                                                   "its first complete chunk"))
    rows = np.frombuffer(b"".join(data), dtype="<f8").reshape(-1, len(names)).astype(float)
    rows = rows[np.unique(rows[:, 0], return_index=True)[1]]  # time order; a sample written twice counts once
    no, ni = len(info.output_names), len(info.input_names)
    batch = SampleBatch(t=rows[:, 0], psi=rows[:, 1], outputs=rows[:, 2:2 + no], inputs=rows[:, 2 + no:2 + no + ni],
                        states=rows[:, 2 + no + ni:])
    return Recording(info=info, batch=batch, complete=complete, n_messages=n_messages, path=src)
