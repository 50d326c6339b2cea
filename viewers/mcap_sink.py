"""A ``blade_sim.sinks.Sink`` that records a run to an MCAP file: JSON messages with JSON Schemas, for Foxglove and
for ``viewers.mcap_reader.read_recording``.

Usage::

    from viewers.mcap_sink import McapSink
    simulate_scenario(sc, sinks=(McapSink("run.mcap"),))

The log is the self-contained, crash-safe record of a run: metadata records hold the scenario and blade files,
the versions and the RunInfo, so that the model can be rebuilt from the file; four sample channels
(``/modal_state``, ``/tip``, ``/root_loads``, ``/wind_inputs``) hold every sample bit for bit (float64 arrays as
base64 text), two decimated channels are for display (``/blade_scene``, a foxglove.SceneUpdate of the deflected
blade, and ``/plot``). Message log times are the simulated time in ns. Chunks span at most ``chunk_seconds`` of
simulated time and are written as soon as they are complete, so a killed process leaves a file readable up to
its last complete chunk.

Why a writer of its own (``_McapWriter``, the records of the MCAP spec as mcap-python's ``Writer`` writes them):
logging must cost little beside the simulation, so the messages are made per queue of batches, not per message
(``write`` queues ``buffer_seconds`` of samples); with numba, compiled kernels render the display messages and
encode each group's records with their message index entries in one call, so that a few Python calls remain per
chunk; without numba the numpy versions write the same messages. ``benchmarks/bench_logging.py`` prints the cost.

The layout (channels, schemas, encoding, metadata, scene geometry, chunking, compression, options) is specified
in ``docs/recordings.md``.
"""

from __future__ import annotations

import binascii
import itertools
import json
import math
import os
import struct
import sys
import time
import types
import zlib
from pathlib import Path

import numpy as np

from blade_sim.model.frames import position
from blade_sim.model.jit import plain

__all__ = ["McapSink", "scene_stations", "TOPICS", "SAMPLE_TOPICS", "PLOT_FIELDS", "FORMAT_VERSION",
           "SCENE_UPDATE_SCHEMA", "SCENE_SCHEMA_SOURCE", "encode_f8"]

FORMAT_VERSION = "2"
SAMPLE_TOPICS = ("/modal_state", "/tip", "/root_loads", "/wind_inputs")
TOPICS = SAMPLE_TOPICS + ("/blade_scene", "/plot")
METADATA_NAMES = ("scenario", "blade", "versions", "run_info")
WIND_OUTPUTS = ("azimuth", "aero_power")
PLOT_FIELDS = ("tip_flap", "tip_lag", "tip_torsion", "root_M_out", "root_M_in")

_NS = 1_000_000_000
_Q45 = math.sqrt(0.5)
_SCENE_FRAME = ("world: Z up, X downwind, origin at the tower base; hub at z = H; blade points in the hub frame "
                "X down, Z downwind (see pose)")
_HUB_QUAT = {"x": 0.0, "y": _Q45, "z": 0.0, "w": _Q45}  # hub/ground frame (X down, Z downwind) in world (Z up)
_IDENT = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
_SCENE_W, _SCENE_D = 10, 4  # scene numbers: 10 characters, 4 decimals (0.1 mm; |x| < 1e4 m)
_PLOT_W, _PLOT_D = 17, 9  # plot numbers: 17 characters, 9 decimals (|x| < 1e6)
_SLOT = '"@#@"'  # a numeric slot in a template's JSON text
_MAGIC = b"\x89MCAP0\r\n"
_MSG = struct.Struct("<BQHIQQ")  # a Message record's head: opcode, length, channel_id, sequence, log/publish_time
_MSG_FIELDS = 2 + 4 + 8 + 8  # its fields before the data
_CHUNK = struct.Struct("<BQQQQI")  # a Chunk record's head: opcode, length, start, end, uncompressed size, crc
_INDEX = struct.Struct("<BQHI")  # a MessageIndex record's head: opcode, length, channel_id, records' byte length


def scene_stations(K: int, points: int) -> np.ndarray:
    """The indexes (into RunInfo.xbar, K stations) of the scene's points: ``points`` of them spread evenly from the
    root to the tip, both included (all K when points >= K)."""
    if points >= K:
        return np.arange(K)
    return np.unique(np.rint(np.linspace(0.0, K - 1, points)).astype(np.int64))


def _dumps(obj) -> bytes:
    return json.dumps(obj, separators=(",", ":")).encode()


def encode_f8(a) -> bytes:
    """The base64 text (ASCII bytes, no newline) of the float64 values of ``a`` in little-endian byte order, C
    (row-major) order: the encoding of the sample channels' arrays (``viewers.mcap_reader.decode_f8`` inverts it
    bit-identically)."""
    a = np.ascontiguousarray(a, dtype="<f8")  # no copy for a contiguous float64 array on a little-endian host
    return binascii.b2a_base64(a.reshape(-1).view(np.uint8), newline=False)


def _fixed_text(v, decimals: int, width: int):
    """Fixed-width decimal text of the numbers v (any shape) as uint8 (..., width): right-aligned, blank-padded on
    the left, ``decimals`` digits after the point (none and no point for 0), a minus sign before the first digit of
    a negative value that does not round to 0. None if a value is not finite or does not fit.

    The digits come from float64 arithmetic on r = rint(|v| 10^decimals) < 10^(width - 2): floor(r / 10^k) is
    exact there (r is an integer below 2^53, the division correctly rounded), so a few numpy operations do all
    the numbers and digits at once."""
    v = np.asarray(v, dtype=float)
    n_int = width - 1 - (decimals + 1 if decimals else 0)  # integer digits (one place kept for the sign)
    D = n_int + decimals
    if D > 15:
        raise ValueError("too many digits for exact float64 arithmetic")
    shape = v.shape
    if v.size == 0:
        return np.zeros(shape + (width,), dtype=np.uint8)
    v = v.reshape(-1)
    r = np.rint(np.abs(v) * float(10 ** decimals))
    with np.errstate(invalid="ignore"):
        if not (r.max() < 10.0 ** D):  # also False for NaN, inf
            return None
    # column-major work (one contiguous row per character place), transposed at the end
    q = np.floor(r[None, :] / _P10[15 - D:, None])  # (D, n): r // 10^k, most significant first
    q -= 10.0 * np.floor(q / 10.0)  # the digits (exact: integers below 2^53; np.fmod is much slower)
    q += 48.0
    out = np.empty((width, v.size), dtype=np.uint8)
    out[0] = 32  # the sign's place
    out[1:1 + n_int] = q[:n_int]
    # integer places left of the first digit are blank (the units digit is always written)
    np.putmask(out[1:n_int], r[None, :] < _P10[15 - D:15 - D + n_int - 1, None], 32)
    neg = np.flatnonzero((v < 0) & (r > 0))  # negative and not rounding to 0
    if len(neg):  # "-" just before the first digit
        out[(n_int - 1) - np.searchsorted(_P10[::-1][decimals + 1:decimals + n_int], r[neg], side="right"),
            neg] = 45
    if decimals:
        out[n_int + 1] = 46  # "."
        out[n_int + 2:] = q[n_int:]
    return out.T.reshape(shape + (width,))


_P10 = 10.0 ** np.arange(14, -1, -1)  # 1e14 .. 1e0


def _put(row, o, width, v, d) -> bool:
    """Write v into row[o:o + width]: right-aligned, blank-padded, d digits after the point (none and no point for
    d = 0), "-" before a negative value that does not round to 0; rint(|v| 10^d) as ``_fixed_text``. False if v is
    not finite or does not fit (row[o:o + width] unfinished)."""
    n_int = width - 1 - (d + 1 if d > 0 else 0)
    r = np.rint(abs(v) * _P10R[d])
    if not r < _P10R[n_int + d]:  # also False for NaN, inf
        return False
    ten = np.uint64(10)
    x = np.uint64(r)
    pos = o + width - 1
    for _ in range(d):
        row[pos] = np.uint8(48 + x % ten)
        x //= ten
        pos -= 1
    if d > 0:
        row[pos] = 46
        pos -= 1
    row[pos] = np.uint8(48 + x % ten)
    x //= ten
    pos -= 1
    while x > 0:
        row[pos] = np.uint8(48 + x % ten)
        x //= ten
        pos -= 1
    if v < 0 and r > 0:
        row[pos] = 45
        pos -= 1
    while pos >= o:
        row[pos] = 32
        pos -= 1
    return True


def _render(base, offs, vals, decs, width, out) -> bool:
    """out[f] = base with vals[f, j] written (``_put``) in the width characters at offs[j] with decs[j] decimals.
    False if a value is not finite or does not fit. The loop version of ``_fixed_text`` plus the template fill,
    compiled by numba where present (``_render_jit``)."""
    F, S = vals.shape
    for f in range(F):
        out[f, :] = base
        for j in range(S):
            if not _put(out[f], offs[j], width, vals[f, j], decs[j]):
                return False
    return True


def _render_scene(base, offs, width, d, psi, q, x0, flap, lag, e1, cb, sb, tn, lt_pos, out, ok) -> bool:
    """The SceneUpdate texts of F frames, compiled by numba where present (``_render_scene_jit``): out[f] = base
    with sec, nsec (integers), the K points of the deflected axis (x, y, z, d decimals) and the hub arm's end
    (x, y), ok[f] False for a frame with a non-finite point (out[f] unfinished). psi (F,) azimuths, q (F, 2N) the
    g and h of each frame, x0 (K,) stations, flap / lag (N, K) = display_scale l flap / -display_scale l lag: the
    geometry of ``McapSink._axis_points``; tn (F,) the log times (base is a message record, the times go to
    lt_pos). False if a finite value does not fit."""
    F = psi.shape[0]
    N, K = flap.shape
    ns = np.int64(1_000_000_000)
    for f in range(F):
        row = out[f]
        row[:] = base
        _put_time(row, lt_pos, tn[f])
        ok[f] = True
        cp, sp = np.cos(psi[f]), np.sin(psi[f])
        if not (_put(row, offs[0], width, float(tn[f] // ns), 0) and _put(row, offs[1], width, float(tn[f] % ns), 0)):
            return False
        for k in range(K):
            w = 0.0
            v = 0.0
            for i in range(N):
                w += q[f, i] * flap[i, k]
                v += q[f, N + i] * lag[i, k]
            px, py, pz = position(x0[k], v, w, cp, sp, cb, sb, e1)
            if not (np.isfinite(px) and np.isfinite(py) and np.isfinite(pz)):
                ok[f] = False
                break
            j = 2 + 3 * k
            if not (_put(row, offs[j], width, px, d) and _put(row, offs[j + 1], width, py, d)
                    and _put(row, offs[j + 2], width, pz, d)):
                return False
        if ok[f] and not (_put(row, offs[2 + 3 * K], width, e1 * cp, d)
                          and _put(row, offs[3 + 3 * K], width, e1 * sp, d)):
            return False
    return True


_P10R = 10.0 ** np.arange(19)  # 1e0 .. 1e18


_LITTLE = sys.byteorder == "little"
_B64 = np.frombuffer(b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/", dtype=np.uint8)
_B64 = np.concatenate([_B64, np.stack([np.repeat(_B64, 64), np.tile(_B64, 64)], axis=1).reshape(-1)])
_B64_PAIRS = (_B64[64::2].astype(np.int64) + 256 * _B64[65::2].astype(np.int64)).astype(np.uint16)


def _b64_into(src, i, j, tbl, pairs, out, pos) -> int:
    """Standard base64 (padded) of src[i:j] into out[pos:]; returns the end position. tbl: the 64 characters, then
    the 4096 character pairs of every 12 bits (``_B64``); pairs: those pairs as c0 + 256 c1 (``_B64_PAIRS``: one
    load a pair). Compiled by numba, the loop runs over views from 0 (``range``), so that no index can be
    negative and numba drops its wraparound checks (faster than a loop over i and pos themselves)."""
    n3 = (j - i) // 3
    s = src[i:i + 3 * n3]
    o = out[pos:pos + 4 * n3]
    for k in range(n3):
        x = (np.int64(s[3 * k]) << 16) | (np.int64(s[3 * k + 1]) << 8) | np.int64(s[3 * k + 2])
        h = pairs[x >> 12]
        lo = pairs[x & 4095]
        o[4 * k] = h & 255
        o[4 * k + 1] = h >> 8
        o[4 * k + 2] = lo & 255
        o[4 * k + 3] = lo >> 8
    i += 3 * n3
    pos += 4 * n3
    if j - i == 1:
        x = np.uint32(src[i]) << 16
        out[pos] = tbl[x >> 18]
        out[pos + 1] = tbl[(x >> 12) & 63]
        out[pos + 2] = 61
        out[pos + 3] = 61
        pos += 4
    elif j - i == 2:
        x = (np.uint32(src[i]) << 16) | (np.uint32(src[i + 1]) << 8)
        out[pos] = tbl[x >> 18]
        out[pos + 1] = tbl[(x >> 12) & 63]
        out[pos + 2] = tbl[(x >> 6) & 63]
        out[pos + 3] = 61
        pos += 4
    return pos


def _put_u64(out, pos, x) -> None:
    """x (an integer >= 0) as a little-endian u64 at out[pos:pos + 8]."""
    for i in range(8):
        out[pos + i] = (x >> (8 * i)) & 255


def _copy_records(recs, rows, times, f, b, cid, out, pos, g0, ent, e):
    """Copy the records recs[f], recs[f + 1], ... whose rows are below b to out[pos:], with their index entries
    (cid, times[f], offset from g0) at ent[e:]; returns the next f, pos and e (``_encode_block``)."""
    L = recs.shape[1]
    while f < recs.shape[0] and rows[f] < b:
        out[pos:pos + L] = recs[f]
        ent[e, 0] = cid
        ent[e, 1] = times[f]
        ent[e, 2] = pos - g0
        e += 1
        pos += L
        f += 1
    return f, pos, e


def _encode_block(rows, st, inp, ns8, ni8, bounds, const, kind, arg, start, lits, lit_off, tbl, pairs, cids, tg,
                  srec, srows, stimes, prec, prows, ptimes, out, gend, ent, eend) -> None:
    """The message records of every group bounds[g]:bounds[g + 1], group after group, into out: its four sample
    messages (topic after topic, log time tg[g]), then its display messages (the scene records srec (Fs, length)
    and the /plot records prec whose rows srows / prows fall in the group, log times stimes / ptimes); gend[g] the
    end of group g's records, ent[eend[g - 1]:eend[g]] their message index entries (channel id, log time, offset
    from the group's first record). cids: the channel ids of the four sample topics, the scene and the plot.

    A sample message's JSON text is made as the %-templates of ``McapSink._templates`` make it: each topic is a
    program of items (kind, arg): 0 literal lits[lit_off[arg]:lit_off[arg + 1]], 1 the group's sample count, 2 the
    base64 of row arg of rows (the float64 bytes of t, psi, the outputs: (R, 8 M)), 3 of the state rows (st: bytes,
    ns8 a row), 4 of the input rows (inp, ni8 a row; the first row only when const[g]); its record head (``_MSG``:
    opcode 5, length, channel id, sequence 0, log and publish time) is written in front of it. Compiled by numba
    where present (``_encode_block_jit``); used only then (the numpy path adds the template texts one by one)."""
    pos = 0
    e = 0
    fs = 0
    fp = 0
    for g in range(bounds.shape[0] - 1):
        a = bounds[g]
        b = bounds[g + 1]
        g0 = pos
        for p in range(4):
            r0 = pos
            pos += 31  # the record head, written below
            for it in range(start[p], start[p + 1]):
                k = kind[it]
                x = arg[it]
                if k == 0:
                    for c in range(lit_off[x], lit_off[x + 1]):
                        out[pos] = lits[c]
                        pos += 1
                elif k == 1:
                    n = b - a
                    nd = 1
                    while n >= 10 ** nd:
                        nd += 1
                    for c in range(nd):
                        out[pos + nd - 1 - c] = 48 + n % 10
                        n //= 10
                    pos += nd
                elif k == 2:
                    pos = _b64_into(rows[x], 8 * a, 8 * b, tbl, pairs, out, pos)
                elif k == 3:
                    pos = _b64_into(st, ns8 * a, ns8 * b, tbl, pairs, out, pos)
                else:
                    pos = _b64_into(inp, ni8 * a, ni8 * (a + 1 if const[g] else b), tbl, pairs, out, pos)
            out[r0] = 5
            _put_u64(out, r0 + 1, pos - r0 - 9)
            out[r0 + 9] = cids[p] & 255
            out[r0 + 10] = cids[p] >> 8
            for c in range(4):
                out[r0 + 11 + c] = 0
            _put_u64(out, r0 + 15, tg[g])
            _put_u64(out, r0 + 23, tg[g])
            ent[e, 0] = cids[p]
            ent[e, 1] = tg[g]
            ent[e, 2] = r0 - g0
            e += 1
        fs, pos, e = _copy_records(srec, srows, stimes, fs, b, cids[4], out, pos, g0, ent, e)
        fp, pos, e = _copy_records(prec, prows, ptimes, fp, b, cids[5], out, pos, g0, ent, e)
        gend[g] = pos
        eend[g] = e


def _index_records(ent, out, chans, span) -> int:
    """The message index records (opcode 0x07) of a chunk from its entries ent (E, 3: channel id, log time, offset
    in the chunk's records), one per channel in ascending id order, its entries in their order in ent, into out
    (at least 15 + 16 E bytes a channel); chans[c] = (channel id, messages, the record's offset from the first) for
    the C channels; span = (min log time, max log time, the records' length). Returns C. Compiled by numba where
    present; the same loops run in Python without it (a chunk has a few dozen entries)."""
    E = ent.shape[0]
    top = 0
    lo = ent[0, 1]
    hi = ent[0, 1]
    for i in range(E):
        if ent[i, 0] > top:
            top = ent[i, 0]
        if ent[i, 1] < lo:
            lo = ent[i, 1]
        if ent[i, 1] > hi:
            hi = ent[i, 1]
    count = np.zeros(top + 1, dtype=np.int64)
    for i in range(E):
        count[ent[i, 0]] += 1
    at = np.zeros(top + 1, dtype=np.int64)  # where each channel's next entry goes
    pos = 0
    C = 0
    for c in range(top + 1):
        if count[c] > 0:
            n = count[c]
            chans[C, 0] = c
            chans[C, 1] = n
            chans[C, 2] = pos
            C += 1
            out[pos] = 7
            _put_u64(out, pos + 1, 2 + 4 + 16 * n)
            out[pos + 9] = c & 255
            out[pos + 10] = c >> 8
            L = 16 * n
            for k in range(4):
                out[pos + 11 + k] = (L >> (8 * k)) & 255
            at[c] = pos + 15
            pos += 15 + 16 * n
    for i in range(E):
        c = ent[i, 0]
        _put_u64(out, at[c], ent[i, 1])
        _put_u64(out, at[c] + 8, ent[i, 2])
        at[c] += 16
    span[0] = lo
    span[1] = hi
    span[2] = pos
    return C


_NO_ROWS = np.zeros(0, dtype=np.int64)
_NO_RECS = np.zeros((0, 1), dtype=np.uint8)
_NO_SECTOR = -(2 ** 62)  # the sector of a non-finite azimuth


def _sectors(psi, per_rev, last, has_last):
    """Rows (of psi) at which a display message is due: the first sample of each azimuth sector of 2 pi / per_rev
    (sector = floor(psi per_rev / 2 pi + 1e-9), counted over the whole run: last is the sector of the sample before
    psi[0] when has_last). Returns (rows, the sector of psi[-1]). Compiled by numba where present."""
    n = psi.shape[0]
    rows = np.empty(n, dtype=np.int64)
    k = 0
    c = per_rev / (2.0 * np.pi)
    prev = last
    for i in range(n):
        x = np.floor(psi[i] * c + 1e-9)
        sec = np.int64(x) if np.isfinite(x) and abs(x) < 1e18 else np.int64(_NO_SECTOR)
        if (i == 0 and not has_last) or sec != prev:
            rows[k] = i
            k += 1
        prev = sec
    return rows[:k], prev


def _put_time(row, lt_pos, t) -> None:
    """The log and the publish time t (ns) of a message record (little-endian u64) at row[lt_pos:]."""
    x = np.uint64(t)
    for i in range(8):
        row[lt_pos + i] = np.uint8((x >> np.uint64(8 * i)) & np.uint64(255))
        row[lt_pos + 8 + i] = np.uint8((x >> np.uint64(8 * i)) & np.uint64(255))


def _render_rows(base, offs, width, d, rows, data, cols, tn, lt_pos, out) -> bool:
    """out[f] = base (a message record) with data[cols[j], rows[f]] written (``_put``, d decimals) at offs[j] and
    the log time tn[rows[f]] at lt_pos: the /plot messages (data: t, psi, the outputs, one row each). False if a
    value is not finite or does not fit."""
    for f in range(rows.shape[0]):
        out[f, :] = base
        _put_time(out[f], lt_pos, tn[rows[f]])
        for j in range(cols.shape[0]):
            if not _put(out[f], offs[j], width, data[cols[j], rows[f]], d):
                return False
    return True


def _const_groups(iv, bnd):
    """For each group bnd[g]:bnd[g + 1] of the rows of iv (the inputs' bits): are all its rows the same?"""
    G = bnd.shape[0] - 1
    res = np.ones(G, dtype=np.bool_)
    for g in range(G):
        for i in range(bnd[g] + 1, bnd[g + 1]):
            for j in range(iv.shape[1]):
                if iv[i, j] != iv[bnd[g], j]:
                    res[g] = False
                    break
            if not res[g]:
                break
    return res


try:  # compiled where numba is present (as blade_sim's kernels); else the numpy version (_fixed_text) is used
    import numba

    def with_globals(f, **names):
        """A copy of f whose global names are rebound (to call the compiled versions of its helpers)."""
        return types.FunctionType(f.__code__, {**f.__globals__, **names}, f.__name__, f.__defaults__, f.__closure__)

    _put_jit = numba.njit(cache=True, inline="always")(_put)
    _render_jit = numba.njit(cache=True)(with_globals(_render, _put=_put_jit))
    _render_scene_jit = numba.njit(cache=True)(with_globals(_render_scene, _put=_put_jit,
                                                            _put_time=numba.njit(cache=True, inline="always")(
                                                                _put_time)))
    _put_u64_jit = numba.njit(cache=True, inline="always")(_put_u64)
    _encode_block_jit = numba.njit(cache=True)(
        with_globals(_encode_block, _b64_into=numba.njit(cache=True, inline="always")(_b64_into),
                     _put_u64=_put_u64_jit, _copy_records=numba.njit(cache=True, inline="always")(_copy_records)))
    _index_records_jit = numba.njit(cache=True)(with_globals(_index_records, _put_u64=_put_u64_jit))
    _sectors_jit = numba.njit(cache=True)(_sectors)
    _put_time_jit = numba.njit(cache=True, inline="always")(_put_time)
    _render_rows_jit = numba.njit(cache=True)(with_globals(_render_rows, _put=_put_jit, _put_time=_put_time_jit))
    _const_groups_jit = numba.njit(cache=True)(_const_groups)
except ImportError:  # pragma: no cover - hosts without numba
    _render_jit = _render_scene_jit = _encode_block_jit = _sectors_jit = _render_rows_jit = None
    _index_records_jit = None
    _const_groups_jit = None


class _Template:
    """The MCAP message records of a display channel, made for many messages at once: a record head (opcode,
    length, channel id, sequence 0, log and publish time: ``_MSG``) and a JSON text with numeric slots of a fixed
    width (``text`` holds ``_SLOT`` once per number), so that every record has the same length. ``render(vals,
    decs, tl)`` writes vals (F, n_slots) with decs (n_slots) decimals and the log times tl (F) and returns the
    records as (F, length) uint8, or None if a value does not fit or is not finite."""

    HEAD = _MSG.size  # the record head in front of the text
    LT = 1 + 8 + 2 + 4  # where the log time starts in the head (the publish time follows)

    def __init__(self, text: str, width: int, cid: int = 0):
        parts = text.split(_SLOT)
        self.n_slots = len(parts) - 1
        self.width = width
        buf, offs = bytearray(), []
        for p in parts[:-1]:
            buf += p.encode()
            offs.append(len(buf))
            buf += b" " * width
        buf += parts[-1].encode()
        self.text_len = len(buf)
        head = _MSG.pack(0x05, _MSG_FIELDS + len(buf), cid, 0, 0, 0)
        self.base = np.frombuffer(head + bytes(buf), dtype=np.uint8)
        self.offs = np.asarray(offs, dtype=np.int64) + self.HEAD
        self.cols = (self.offs[:, None] + np.arange(width)).reshape(-1)

    def times(self, out: np.ndarray, tl: np.ndarray) -> None:
        """Write the log (= publish) times tl (F) into the records out (F, length)."""
        b = np.ascontiguousarray(tl, dtype="<u8").view(np.uint8).reshape(-1, 8)
        out[:, self.LT:self.LT + 8] = b
        out[:, self.LT + 8:self.LT + 16] = b

    def render(self, vals: np.ndarray, decs: np.ndarray, tl: np.ndarray, jit: bool = True):
        vals = np.ascontiguousarray(vals, dtype=float)
        F = vals.shape[0]
        out = np.empty((F, len(self.base)), dtype=np.uint8)
        if jit and _render_jit is not None:
            if not _render_jit(self.base, self.offs, vals, decs, self.width, out):
                return None
        else:
            chars = np.empty((F, self.n_slots, self.width), dtype=np.uint8)
            for d in np.unique(decs).tolist():
                sel = np.flatnonzero(decs == d)
                c = _fixed_text(vals[:, sel], d, self.width)
                if c is None:
                    return None
                chars[:, sel] = c
            out[:] = self.base
            out[:, self.cols] = chars.reshape(F, -1)
        self.times(out, tl)
        return out


def _b64_array(desc: str, unit: str, shape: list, extra: str = "") -> dict:
    """The schema of a base64 float64 array field."""
    dims = " x ".join(" or ".join(map(str, d)) if isinstance(d, list) else str(d) for d in shape)
    return {"type": "string", "contentEncoding": "base64", "contentMediaType": "application/octet-stream",
            "dtype": "<f8", "shape": shape, "byteOrder": "little-endian", "order": "row-major", "unit": unit,
            "description": f"{desc}{extra}; base64 of {dims} little-endian float64 values (row-major) [{unit}]"}


def _schema(title: str, desc: str, props: dict) -> bytes:
    return json.dumps({"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title,
                       "description": desc, "type": "object", "properties": props,
                       "required": list(props)}, separators=(",", ":")).encode()  # C encoder: no indent


def _field_desc(name: str) -> str:
    if name.startswith("tip_"):
        return f"{name}: tip deflection" if name != "tip_torsion" else "tip_torsion: tip twist"
    if name.startswith("root_"):
        return f"{name}: root load by force summation (blade frame e_x, e_y, e_z)"
    if name.startswith("mc_"):
        return f"{name}: root moment by moment-curvature"
    if name.startswith("hub_"):
        return f"{name}: load about the hub centre, ground frame X down, Y side-side, Z downwind"
    if name == "azimuth":
        return "azimuth output"
    if name == "aero_power":
        return "aerodynamic power of the blade"
    return name


def _info_metadata(info) -> dict:
    """The run_info metadata record: every RunInfo field as a string (floats as repr, the rest as JSON)."""
    d = {}
    for k in ("scenario_name", "scenario_text", "blade_text"):
        d[k] = str(getattr(info, k))
    d["versions"] = json.dumps(dict(info.versions), default=str)
    for k in ("output_names", "output_units", "state_names", "input_names", "input_units"):
        d[k] = json.dumps([str(x) for x in getattr(info, k)])
    for k in ("length", "hub_offset", "precone", "hub_height", "Omega"):
        d[k] = repr(float(getattr(info, k)))
    d["n_modes"] = str(int(info.n_modes))
    d["extra"] = json.dumps(dict(info.extra), default=str)
    for k in ("xbar", "flap", "lag", "torsion"):
        d[k] = json.dumps(np.asarray(getattr(info, k), dtype=float).tolist())
    d["format_version"] = FORMAT_VERSION
    return d




def _rec(record) -> bytes:
    """The bytes of one mcap.records record."""
    from mcap.data_stream import RecordBuilder

    rb = RecordBuilder()
    record.write(rb)
    return rb.end()


class _McapWriter:
    """A chunked, indexed MCAP writer (https://mcap.dev/spec) for the sink's hot path.

    It writes the records that mcap-python's ``Writer`` writes with ``use_chunking``, ``IndexType.ALL``,
    statistics and summary offsets: the header and the metadata records (with metadata indexes) before the first
    chunk; chunks holding the schema and channel records before their first message, then the messages; after
    each chunk its message index records, one per channel; at ``finish`` the data end record, the summary
    (schemas, channels, statistics, chunk indexes, metadata indexes), the summary offsets and the footer with the
    summary CRC. The rarely written records are serialised by ``mcap.records``; the hot path is done here, because
    mcap-python's ``Writer.add_message`` runs Python for every message and its chunks are compressed at zstd level
    3 and CRC-checked: a message is appended to the chunk buffer with one ``struct.pack`` (``add``),
    or many records of any channels at once with their index entries (``add_block``), the message index records
    are packed by ``_index_records``, the chunk is compressed with a reused compressor (zstd at ``zstd_level``,
    lz4 frames) and written with its indexes in one ``write``, then the file is flushed.

    Integrity: a zstd chunk carries zstd's own content checksum (XXH64 of the records, checked by every zstd
    decoder) and the chunk record's uncompressed_crc is 0 ("not computed", as the spec allows), which saves a CRC32
    pass over the records; lz4 and uncompressed chunks get the CRC32 of their records.

    Compression runs in the caller's thread: zstd releases the GIL, but the simulation's numba kernels hold it for
    a revolution at a time, so a compression thread gains little."""

    def __init__(self, f, *, compression: str, zstd_level: int, chunk_bytes: int):
        self.f = f
        self.pos = 0  # bytes written
        self.compression = "" if compression == "none" else compression
        self._cs = struct.pack("<I", len(self.compression)) + self.compression.encode()  # a chunk's compression field
        if self.compression == "zstd":
            import zstandard

            self._compress = zstandard.ZstdCompressor(level=zstd_level, write_checksum=True).compress
        elif self.compression == "lz4":
            import lz4.frame

            self._compress = lz4.frame.compress
        else:
            self._compress = None
        self.chunk_bytes = chunk_bytes
        self.schemas, self.channels = {}, {}
        self.metadata_indexes, self.chunk_indexes = [], []
        self.message_counts = {}
        self.n_messages = 0
        self.t_start, self.t_end = None, 0
        # the chunk in progress: its records are the buffers of parts, then buf (where small records collect),
        # size bytes in all; a block of records made elsewhere stays where it was made until the chunk is
        # written (not copied into buf: a chunk that is one block is compressed from it directly)
        self.parts, self.buf, self.size = [], bytearray(), 0
        self.index = {}  # its message index of add / add_records: channel id -> [log_time, offset, ...]
        self.blocks = []  # and of add_block: (entries (E, 3), the block's offset in the chunk)

    # --- before the first chunk ---
    def _write(self, data) -> None:
        self.f.write(data)
        self.pos += len(data)

    def start(self, profile: str, library: str) -> None:
        from mcap.records import Header

        self._write(_MAGIC)
        self._write(_rec(Header(profile=profile, library=library)))

    def add_metadata(self, name: str, data: dict) -> None:
        from mcap.records import Metadata, MetadataIndex

        rec = _rec(Metadata(name=name, metadata=data))
        self.metadata_indexes.append(MetadataIndex(offset=self.pos, length=len(rec), name=name))
        self._write(rec)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        from mcap.records import Schema

        sid = len(self.schemas) + 1
        self.schemas[sid] = sch = Schema(id=sid, data=data, encoding=encoding, name=name)
        self._small(_rec(sch))  # into the chunk that holds the first message
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict) -> int:
        from mcap.records import Channel

        cid = len(self.channels) + 1
        self.channels[cid] = ch = Channel(id=cid, topic=topic, message_encoding=message_encoding,
                                          metadata=metadata, schema_id=schema_id)
        self._small(_rec(ch))
        return cid

    # --- the hot path ---
    def _small(self, data) -> None:
        """Append bytes to the chunk in progress (copied into buf)."""
        self.buf += data
        self.size += len(data)

    def _large(self, block) -> None:
        """Append a buffer to the chunk in progress without copying it (it must not change until written)."""
        if self.buf:
            self.parts.append(self.buf)
            self.buf = bytearray()
        self.parts.append(block)
        self.size += memoryview(block).nbytes

    def add(self, cid: int, log_time: int, data: bytes) -> None:
        """Append a message (log_time = publish_time, sequence 0) to the chunk in progress."""
        lst = self.index.get(cid)
        if lst is None:
            self.index[cid] = lst = []
        lst += (log_time, self.size)
        self._small(_MSG.pack(0x05, _MSG_FIELDS + len(data), cid, 0, log_time, log_time))
        self._small(data)
        if self.size > self.chunk_bytes:
            self.flush()

    def add_records(self, cid: int, log_times: list, block, rec_len: int) -> None:
        """Append message records of one channel, all rec_len bytes long, made elsewhere (``_Template``)."""
        lst = self.index.get(cid)
        if lst is None:
            self.index[cid] = lst = []
        off = self.size
        lst += itertools.chain.from_iterable(zip(log_times, range(off, off + rec_len * len(log_times), rec_len)))
        self._large(block)
        if self.size > self.chunk_bytes:
            self.flush()

    def add_block(self, block, ent) -> None:
        """Append message records made elsewhere (``_encode_block``: any channels) to the chunk in progress;
        ent (E, 3) int64: their channel id, log time and offset from the block's start."""
        self.blocks.append((ent, self.size))
        self._large(block)
        if self.size > self.chunk_bytes:
            self.flush()

    def _entries(self) -> np.ndarray:
        """The chunk's message index entries (E, 3: channel id, log time, offset in the chunk's records) of
        ``add``/``add_records`` (per channel, in their order) and of ``add_block``."""
        parts = []
        for cid, lst in self.index.items():
            e = np.empty((len(lst) >> 1, 3), dtype=np.int64)
            e[:, 0] = cid
            e[:, 1:] = np.asarray(lst, dtype=np.int64).reshape(-1, 2)
            parts.append(e)
        for ent, off in self.blocks:
            parts.append(ent if off == 0 else ent + np.array([0, 0, off], dtype=np.int64))
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def flush(self) -> None:
        """Close the chunk in progress (if it holds a message) and write it with its message indexes; flush the
        file. The chunk's pieces go to the file in one ``os.writev`` (no copy of the compressed chunk)."""
        if self.index or self.blocks:
            ent = self._entries()
            parts = self.parts + [self.buf] if self.buf else self.parts
            data = parts[0] if len(parts) == 1 else b"".join(parts)
            size = self.size
            self.parts, self.buf, self.size, self.index, self.blocks = [], bytearray(), 0, {}, []
            E = len(ent)
            idx = np.empty(31 * E, dtype=np.uint8)  # at most E channels: 15 bytes each and 16 an entry
            chans = np.empty((E, 3), dtype=np.int64)
            span = np.empty(3, dtype=np.int64)
            C = (_index_records_jit or _index_records)(ent, idx, chans, span)
            lo, hi, idx_len = span.tolist()
            self.t_start = lo if self.t_start is None else min(self.t_start, lo)
            self.t_end = max(self.t_end, hi)
            counts = self.message_counts
            chans = chans[:C].tolist()
            for cid, n, _ in chans:
                counts[cid] = counts.get(cid, 0) + n
            self.n_messages += E
            comp = data if self._compress is None else self._compress(data)
            clen = memoryview(comp).nbytes
            crc = 0 if self.compression == "zstd" else zlib.crc32(data)
            cs = self._cs
            head = _CHUNK.pack(0x06, 8 + 8 + 8 + 4 + len(cs) + 8 + clen, lo, hi, size, crc) + cs + \
                struct.pack("<Q", clen)
            start = self.pos
            chunk_len = len(head) + clen
            at = start + chunk_len
            # message_start/end_time, chunk_start_offset, chunk_length, message_index_offsets, message_index_length,
            # compressed_size, uncompressed_size: the fields of its ChunkIndex record (written by finish)
            self.chunk_indexes.append((lo, hi, start, chunk_len, {cid: at + o for cid, _, o in chans}, idx_len,
                                       clen, size))
            self._writev([head, comp, idx[:idx_len].data])
        self.f.flush()

    def _writev(self, parts) -> None:
        """Write the byte strings ``parts`` in order with one system call, bypassing the file object's buffer
        (flushed first); a file object without a descriptor gets them joined."""
        total = sum(len(p) for p in parts)
        self.pos += total
        try:
            fd = self.f.fileno()
        except (AttributeError, OSError, ValueError):
            self.f.write(b"".join(parts))
            return
        self.f.flush()
        done = os.writev(fd, parts)
        while done < total:  # a short write (a signal, a full disk): the rest
            rest, skip = [], done
            for p in parts:
                if skip >= len(p):
                    skip -= len(p)
                else:
                    rest.append(memoryview(p)[skip:])
                    skip = 0
            parts, total = rest, total - done
            done = os.writev(fd, parts)

    # --- the end ---
    def finish(self) -> None:
        """Write the chunk in progress and every pending chunk, then the data end, the summary and the footer."""
        from mcap.data_stream import RecordBuilder
        from mcap.opcode import Opcode
        from mcap.records import DataEnd, Footer, Statistics, SummaryOffset

        self.flush()
        self._write(_rec(DataEnd(data_section_crc=0)))
        start = self.pos
        sb, offsets = RecordBuilder(), []

        def group(opcode, records):
            g0 = sb.count
            for r in records:
                r.write(sb)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=start + g0, group_length=sb.count - g0))

        group(Opcode.SCHEMA, self.schemas.values())
        group(Opcode.CHANNEL, self.channels.values())
        group(Opcode.STATISTICS, [Statistics(
            attachment_count=0, channel_count=len(self.channels), channel_message_counts=dict(self.message_counts),
            chunk_count=len(self.chunk_indexes), message_count=self.n_messages,
            message_end_time=self.t_end, message_start_time=self.t_start or 0,
            metadata_count=len(self.metadata_indexes), schema_count=len(self.schemas))])
        g0 = sb.count
        cs = self._cs
        for lo, hi, at, length, offs, idx_len, csize, usize in self.chunk_indexes:  # ChunkIndex records (op 0x08)
            m = struct.pack("<I", 10 * len(offs)) + b"".join(struct.pack("<HQ", c, o) for c, o in offs.items())
            body = struct.pack("<QQQQ", lo, hi, at, length) + m + struct.pack("<Q", idx_len) + cs + \
                struct.pack("<QQ", csize, usize)
            sb.write(struct.pack("<BQ", 0x08, len(body)) + body)
        offsets.append(SummaryOffset(group_opcode=Opcode.CHUNK_INDEX, group_start=start + g0,
                                     group_length=sb.count - g0))
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self.metadata_indexes)
        offset_start = start + sb.count
        for o in offsets:
            o.write(sb)
        summary = sb.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, start, offset_start), zlib.crc32(summary))
        self._write(summary)
        self._write(_rec(Footer(summary_start=start, summary_offset_start=offset_start, summary_crc=crc)))
        self._write(_MAGIC)
        self.f.flush()


class McapSink:
    """Records a run to the MCAP file ``path`` (the layout: docs/recordings.md).

    chunk_seconds: the most simulated time per chunk (s); compression: "zstd", "lz4" or "none";
    batch_seconds: simulated time per sample message (s); scene_per_rev: SceneUpdates per revolution (0: none);
    plot_per_rev: ``/plot`` messages per revolution (0: none); display_scale: factor on the deflections drawn in
    the scene (1: true scale); scene_points: points of the scene's elastic axis (11); chunk_bytes: the writer's
    byte limit per chunk (uncompressed); zstd_level: the zstd compression level, -100 to 22 (-20 by default: fast,
    a larger file than zstd's default level 3; ``bench_logging.py --mcap-opt zstd_level=N`` prints the sizes);
    buffer_seconds, flush_wall: write() queues batches until they span buffer_seconds of simulated time or the
    first waited flush_wall s of wall time (then the complete chunks go to disk).
    """

    def __init__(self, path, *, chunk_seconds: float = 1.0, compression: str = "zstd", batch_seconds: float = 1.0,
                 scene_per_rev: int = 12, plot_per_rev: int = 36, display_scale: float = 1.0,
                 chunk_bytes: int = 64 * 1024 * 1024, zstd_level: int = -20, scene_points: int = 11,
                 buffer_seconds: float = 4.0, flush_wall: float = 0.5):
        from blade_sim.errors import InputError

        def _pos(name, v, hi=None):
            if (not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0
                    or (hi is not None and v > hi)):
                bound = "" if hi is None else f" and <= {hi:g}"
                raise InputError("McapSink", name, f"must be a finite number > 0{bound}, got {v!r}")

        def _per_rev(name, v):
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 3600:
                raise InputError("McapSink", name, f"must be an integer in [0, 3600], got {v!r}")

        _pos("chunk_seconds", chunk_seconds, 1e6)
        _pos("batch_seconds", batch_seconds, 1e6)
        _pos("display_scale", display_scale)
        for name, v in (("buffer_seconds", buffer_seconds), ("flush_wall", flush_wall)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
                raise InputError("McapSink", name, f"must be a finite number >= 0, got {v!r}")
        if isinstance(scene_points, bool) or not isinstance(scene_points, int) or not 2 <= scene_points <= 10000:
            raise InputError("McapSink", "scene_points", f"must be an integer in [2, 10000], got {scene_points!r}")
        if compression not in ("zstd", "lz4", "none", ""):
            raise InputError("McapSink", "compression", f"must be 'zstd', 'lz4' or 'none', got {compression!r}")
        _per_rev("scene_per_rev", scene_per_rev)
        _per_rev("plot_per_rev", plot_per_rev)
        if isinstance(chunk_bytes, bool) or not isinstance(chunk_bytes, int) or chunk_bytes < 1024:
            raise InputError("McapSink", "chunk_bytes", f"must be an integer >= 1024, got {chunk_bytes!r}")
        if isinstance(zstd_level, bool) or not isinstance(zstd_level, int) or not -100 <= zstd_level <= 22:
            raise InputError("McapSink", "zstd_level", f"must be an integer in [-100, 22], got {zstd_level!r}")
        self.path = str(path)
        self.chunk_seconds = float(chunk_seconds)
        self.batch_seconds = float(batch_seconds)
        self.compression = "none" if compression == "" else compression
        self.scene_per_rev = scene_per_rev
        self.plot_per_rev = plot_per_rev
        self.display_scale = float(display_scale)
        self.scene_points = scene_points
        self.buffer_seconds = float(buffer_seconds)
        self.flush_wall = float(flush_wall)
        self.chunk_bytes = chunk_bytes
        self.zstd_level = zstd_level
        self._cs_ns = max(1, int(round(self.chunk_seconds * _NS)))
        self._bs_ns = max(1, int(round(self.batch_seconds * _NS)))
        self._writer = None
        self._file = None
        self._closed = False
        self._pending = None  # the open group: (t, psi, outputs, states, inputs) arrays
        self._queue = []  # batches given to write() and not yet processed (see buffer_seconds)
        self._queue_t0 = None  # simulated time of the first queued sample
        self._queue_wall = 0.0  # wall time (monotonic) when it was queued
        self._chunk_key = None  # chunk index of the last message written
        self._last_t = None
        self._last_sector = {"scene": None, "plot": None}
        self.n_messages = {t: 0 for t in TOPICS}
        self.n_samples = 0
        self._jit = True  # use the numba-compiled kernels where numba is present (False: the numpy versions)

    # --- Sink protocol ---
    def open(self, info) -> None:
        from mcap import __version__ as mcap_version

        if self._writer is not None or self._closed:
            raise RuntimeError("McapSink.open: the sink was already opened")
        self.info = info
        names = tuple(info.output_names)
        self._tip_idx = [i for i, n in enumerate(names) if n.startswith("tip_")]
        self._wind_idx = [names.index(n) for n in WIND_OUTPUTS if n in names]
        self._root_idx = [i for i in range(len(names)) if i not in self._tip_idx and i not in self._wind_idx]
        self._plot_idx = [names.index(n) for n in PLOT_FIELDS if n in names]
        self._names = names
        self._state_names = [str(s) for s in info.state_names]
        self._input_names = [str(s) for s in info.input_names]
        Path(self.path).parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")
        try:
            w = _McapWriter(self._file, compression=self.compression, zstd_level=self.zstd_level,
                            chunk_bytes=self.chunk_bytes)
        except ImportError as exc:
            self._file.close()
            raise RuntimeError(f"McapSink: compression {self.compression!r} needs a package that is not "
                               f"installed ({exc.name})") from None
        bsv = str(info.versions.get("blade-sim", "?"))
        w.start(profile="", library=f"blade-sim {bsv} viewers.mcap_sink {FORMAT_VERSION} (records: mcap-python "
                f"{mcap_version})")
        w.add_metadata("scenario", {"name": str(info.scenario_name), "text": str(info.scenario_text)})
        w.add_metadata("blade", {"text": str(info.blade_text)})
        versions = {str(k): str(v) for k, v in dict(info.versions).items()}
        versions.update({"mcap": str(mcap_version), "format": f"blade-sim-mcap {FORMAT_VERSION}"})
        w.add_metadata("versions", versions)
        w.add_metadata("run_info", _info_metadata(info))
        self._channels = {}
        for topic, name, data in self._schemas(info):
            sid = w.register_schema(name=name, encoding="jsonschema", data=data)
            if topic in SAMPLE_TOPICS:
                meta = {"producer": "blade-sim", "samples_per_message": f"{self.batch_seconds:g} s",
                        "array_encoding": "base64 of little-endian float64, row-major (see the schema)"}
            elif topic == "/blade_scene":
                meta = {"producer": "blade-sim", "scene_per_rev": str(self.scene_per_rev), "frame_id": "world",
                        "frame": _SCENE_FRAME}  # once here, not in every frame
            else:
                meta = {"producer": "blade-sim", "plot_per_rev": str(self.plot_per_rev)}
            self._channels[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid,
                                                       metadata=meta)
        self._cids = np.asarray([self._channels[t] for t in TOPICS], dtype=np.int64)  # sample topics, scene, plot
        self._file.flush()  # header and metadata to disk (no chunk yet: the schemas and channels wait for the first)
        self._writer = w
        self._templates()
        self._scene_setup(info)

    def write(self, batch) -> None:
        if self._writer is None:
            raise RuntimeError("McapSink.write: the sink is not open" if not self._closed else
                               "McapSink.write: the sink is closed")
        t = np.asarray(batch.t, dtype=float)
        n = len(t)
        if n == 0:
            return
        psi = np.asarray(batch.psi, dtype=float)
        out = np.asarray(batch.outputs, dtype=float)
        st = np.asarray(batch.states, dtype=float)
        inp = np.asarray(batch.inputs, dtype=float)
        no, ns, ni = len(self._names), len(self._state_names), len(self._input_names)
        if psi.shape != (n,) or out.shape != (n, no) or st.shape != (n, ns) or inp.shape != (n, ni):
            raise ValueError(f"McapSink.write: batch shapes t {t.shape}, psi {psi.shape}, outputs {out.shape}, states "
                             f"{st.shape}, inputs {inp.shape} do not match the RunInfo ({no} outputs, {ns} states, "
                             f"{ni} inputs)")
        if not (t[0] >= 0 and math.isfinite(t[-1]) and (n == 1 or bool((np.diff(t) > 0).all()))) or (
                self._last_t is not None and t[0] <= self._last_t):  # increasing between finite ends: all finite
            raise ValueError("McapSink.write: sample times must be finite, >= 0 and increasing across batches")
        self._last_t = float(t[-1])
        self._queue.append((t, psi, out, st, inp))
        now = time.monotonic()
        if self._queue_t0 is None:
            self._queue_t0, self._queue_wall = float(t[0]), now
        if float(t[-1]) - self._queue_t0 >= self.buffer_seconds or now - self._queue_wall >= self.flush_wall:
            self._process()

    def flush(self) -> None:
        """Write the queued samples now: every complete chunk to disk (the open message group waits for its
        window to end, or for close)."""
        if self._writer is not None and self._queue:
            self._process()

    def _take_queue(self) -> None:
        """Move the queued batches behind the rows not yet written (the open group; more after an
        interruption): self._pending, with self._done = 0 rows of it written."""
        parts, self._queue, self._queue_t0 = self._queue, [], None
        if self._pending is not None:
            parts = [tuple(x[self._done:] for x in self._pending)] + parts
        self._pending = parts[0] if len(parts) == 1 else tuple(np.concatenate(c) for c in zip(*parts))
        self._done = 0

    def _process(self) -> None:
        """Write the complete groups of the pending and queued rows; close the chunk in progress once the rows
        have passed its end."""
        self._take_queue()
        t = self._pending[0]
        bounds = self._bounds(t)
        # all groups but the last are complete; the last waits for later samples (or close)
        if len(bounds) > 2:
            self._emit(bounds[:-1])
        if self._chunk_key is not None and self._ck[self._done] != self._chunk_key:
            self._writer.flush()  # the chunk in progress is complete: to disk now
            self._chunk_key = None

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        w, f = self._writer, self._file
        if w is None:
            return
        try:
            if self._queue:
                self._take_queue()
            if self._pending is not None:
                t = self._pending[0]
                if self._done < len(t):
                    bounds = self._bounds(t)
                    self._emit(bounds[np.searchsorted(bounds, self._done):])
                self._pending = None
        finally:
            self._writer = None
            try:
                w.finish()
            finally:
                f.close()

    def _bounds(self, t: np.ndarray) -> np.ndarray:
        """Group boundaries of the pending rows t: a group ends where the message window (batch_seconds) or the
        chunk window (chunk_seconds) changes. Also sets the rows' times in ns and chunk indexes."""
        tn = np.rint(t * _NS).astype(np.int64)
        ck = tn // self._cs_ns
        self._tn, self._ck = tn, ck
        if self._bs_ns == self._cs_ns:  # the message window is the chunk window
            cuts = np.flatnonzero(np.diff(ck)) + 1
        else:
            cuts = np.flatnonzero((np.diff(tn // self._bs_ns) != 0) | (np.diff(ck) != 0)) + 1
        return np.concatenate([[0], cuts, [len(t)]])

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- messages ---
    def _emit(self, bounds) -> None:
        """Write the pending rows in groups bounds[k]:bounds[k+1] (each within one message window and one chunk);
        self._done counts the rows written (a group counts as written just before its messages are added).

        The messages of all the groups are made at once: the display messages by ``_scene_messages`` and
        ``_plot_messages``, the sample messages with them by ``_emit_blocks`` (numba), else by
        ``_sample_messages``; then they are added group by group."""
        i0, i1 = int(bounds[0]), int(bounds[-1])
        t, psi, out, st, inp = (x[i0:i1] for x in self._pending)
        tn, ck = self._tn[i0:i1], self._ck[i0:i1]
        bounds = (np.asarray(bounds) - i0).tolist()
        ckl = ck[bounds[:-1]].tolist()

        # a group whose rows have the same inputs (bit for bit) writes them once (1 x width)
        iv = np.ascontiguousarray(inp).view(np.uint64)
        bnd = np.asarray(bounds, dtype=np.int64)
        if self._jit and _const_groups_jit is not None:
            const = _const_groups_jit(iv, bnd)
        else:
            chg = np.concatenate([[0], np.cumsum(np.any(iv[1:] != iv[:-1], axis=1))])
            const = chg[bnd[1:] - 1] == chg[bnd[:-1]]
        data = np.empty((2 + out.shape[1], len(t)))  # t, psi, the outputs: one contiguous row each
        data[0], data[1], data[2:] = t, psi, out.T
        scene, plot = self._scene_messages(tn, psi, st), self._plot_messages(tn, data)
        if (self._jit and _encode_block_jit is not None and _LITTLE
                and all(isinstance(m[2], np.ndarray) or len(m[0]) == 0 for m in (scene, plot))):
            self._emit_blocks(i0, bounds, ckl, tn, data, st, inp, bnd, const, scene, plot)
            return
        # the numpy path: the %-templates' sample messages, added one by one
        w, ch = self._writer, self._channels
        add = w.add
        tnl = tn[bounds[:-1]].tolist()
        samples = self._sample_messages(data, st, inp, bnd, const)
        display = [("/blade_scene", *scene, [0]), ("/plot", *plot, [0])]
        for k in range(len(bounds) - 1):
            a, b = bounds[k], bounds[k + 1]
            self._enter_group(ckl[k], i0 + b)
            lt = tnl[k]
            m = b - a
            datas = samples[k]
            for topic, data in zip(SAMPLE_TOPICS, datas):
                add(ch[topic], lt, data)
                self.n_messages[topic] += 1
            for topic, rows, tls, recs, at in display:  # the display messages of the group's rows
                f0 = f1 = at[0]
                while f1 < len(rows) and rows[f1] < b:
                    f1 += 1
                if f1 > f0:
                    if isinstance(recs, np.ndarray):  # whole records
                        w.add_records(ch[topic], tls[f0:f1], recs[f0:f1].data, recs.shape[1])
                    else:
                        for f in range(f0, f1):
                            add(ch[topic], tls[f], recs[f])
                    self.n_messages[topic] += f1 - f0
                    at[0] = f1
            self.n_samples += m

    def _enter_group(self, chunk_key, done) -> None:
        """Before a group's messages are added: close the chunk in progress if the group starts the next one (the
        chunk boundary at the time grid: the chunk is written and the file flushed); the group's rows count as
        written (self._done = done)."""
        if self._chunk_key is not None and chunk_key != self._chunk_key:
            self._writer.flush()
        self._chunk_key = chunk_key
        self._done = done

    def _emit_blocks(self, i0, bounds, ckl, tn, data, st, inp, bnd, const, scene, plot) -> None:
        """``_emit`` with numba: one ``_encode_block`` call makes the records of every group (its sample messages
        and its display messages) and their message index entries; each group's block is added to the chunk in
        one ``add_block``."""
        w = self._writer
        G = len(bounds) - 1
        M = data.shape[1]
        ns8, ni8 = 8 * st.shape[1], 8 * inp.shape[1]
        st_u8 = np.ascontiguousarray(st).reshape(-1).view(np.uint8)
        inp_u8 = np.ascontiguousarray(inp).reshape(-1).view(np.uint8)
        kind, arg, start, lits, lit_off = self._prog

        def recs(msgs):  # rows, log times, records of a display channel (none: empty arrays)
            rows, tls, r = msgs
            if len(rows) == 0:
                return _NO_ROWS, _NO_ROWS, _NO_RECS
            return np.asarray(rows, dtype=np.int64), np.asarray(tls, dtype=np.int64), r

        srows, stimes, srec = recs(scene)
        prows, ptimes, prec = recs(plot)
        cap = (G * (self._lit_bytes + 4 * (20 + _MSG.size)) + self._n_row_fields * 4 * (8 * M // 3 + G + 1)
               + 4 * (ns8 * M // 3 + G + 1) + 4 * (ni8 * M // 3 + G + 1)
               + srec.size + prec.size)  # at least the records' size
        buf = np.empty(cap, dtype=np.uint8)
        gend, eend = np.empty(G, dtype=np.int64), np.empty(G, dtype=np.int64)
        ent = np.empty((4 * G + len(srows) + len(prows), 3), dtype=np.int64)
        _encode_block_jit(data.view(np.uint8), st_u8, inp_u8, ns8, ni8, bnd, const, kind, arg, start, lits, lit_off,
                          _B64, _B64_PAIRS, self._cids, tn[bnd[:-1]], srec, srows, stimes, prec, prows, ptimes, buf,
                          gend, ent, eend)
        raw = buf.data  # memoryview slices: appended to the chunk without another copy
        ge, ee = [0] + gend.tolist(), [0] + eend.tolist()
        sc, pc = np.searchsorted(srows, bnd).tolist(), np.searchsorted(prows, bnd).tolist()
        nm = self.n_messages
        for k in range(G):
            self._enter_group(ckl[k], i0 + bounds[k + 1])
            w.add_block(raw[ge[k]:ge[k + 1]], ent[ee[k]:ee[k + 1]])
            for topic in SAMPLE_TOPICS:
                nm[topic] += 1
            nm["/blade_scene"] += sc[k + 1] - sc[k]
            nm["/plot"] += pc[k + 1] - pc[k]
            self.n_samples += bounds[k + 1] - bounds[k]

    def _sample_messages(self, data, st, inp, bnd, const) -> list:
        """The four sample messages (bytes) of every group bnd[k]:bnd[k + 1] of these rows; const[k]: the group's
        inputs are one row. The %-templates, with one ``binascii.b2a_base64`` per field and message of memoryview
        slices (no numpy call per field): the path without numba (``_encode_block`` makes the same bytes)."""
        M = data.shape[1]
        ns8, ni8 = 8 * st.shape[1], 8 * inp.shape[1]
        def mv(a):  # the bytes of a C-contiguous little-endian float64 copy (or view) of a
            return memoryview(np.ascontiguousarray(a, dtype="<f8")).cast("B")

        t_b, psi_b, st_b, inp_b, cols_b = mv(data[0]), mv(data[1]), mv(st), mv(inp), mv(data[2:])
        tp_modal, tp_tip, tp_root, tp_wind = self._tp
        b64 = binascii.b2a_base64
        res = []
        for k, (a, b) in enumerate(zip(bnd[:-1].tolist(), bnd[1:].tolist())):
            def col(i, a=a, b=b):
                return b64(cols_b[8 * (i * M + a):8 * (i * M + b)], newline=False)

            m = b - a
            tb = b64(t_b[8 * a:8 * b], newline=False)
            res.append((
                tp_modal % (m, tb, b64(psi_b[8 * a:8 * b], newline=False), b64(st_b[ns8 * a:ns8 * b], newline=False)),
                tp_tip % (m, tb, *[col(i) for i in self._tip_idx]),
                tp_root % (m, tb, *[col(i) for i in self._root_idx]),
                tp_wind % (m, tb, *[col(i) for i in self._wind_idx],
                           b64(inp_b[ni8 * a:ni8 * (a + 1 if const[k] else b)], newline=False)),
            ))
        return res

    def _templates(self) -> None:
        """The four sample messages as pieces: literal JSON text, "n" (the sample count), ("row", i) (the base64 of
        row i of [t, psi, outputs...]), "st" (of the state rows), "inp" (of the input rows); made into %-templates
        (bytes: %d for n, %s for each base64 field) and into the programs of ``_encode_samples``."""

        def lit(obj):
            return json.dumps(obj, separators=(",", ":"))

        def fields(idx):
            out = []
            for i in idx:
                out += [f',{lit(self._names[i])}:"', ("row", 2 + i), '"']
            return out

        head = ['{"n":', "n", ',"t":"', ("row", 0), '"']
        topics = (
            head + [',"psi":"', ("row", 1), '","state_names":' + lit(self._state_names) + ',"q":"', "st", '"}'],
            head + fields(self._tip_idx) + ["}"],
            head + fields(self._root_idx) + ["}"],
            head + fields(self._wind_idx) + [',"input_names":' + lit(self._input_names) + ',"inputs":"', "inp",
                                             '"}'],
        )
        self._tp = tuple("".join(p.replace("%", "%%") if isinstance(p, str) and p not in ("n", "st", "inp")
                                 else "%d" if p == "n" else "%s" for p in pieces).encode() for pieces in topics)
        lits, lit_off, kind, arg, start = bytearray(), [0], [], [], [0]
        for pieces in topics:
            for p in pieces:
                if isinstance(p, tuple):
                    kind.append(2)
                    arg.append(p[1])
                elif p in ("n", "st", "inp"):
                    kind.append({"n": 1, "st": 3, "inp": 4}[p])
                    arg.append(0)
                else:
                    lits += p.encode()
                    lit_off.append(len(lits))
                    kind.append(0)
                    arg.append(len(lit_off) - 2)
            start.append(len(kind))
        self._prog = (np.asarray(kind, dtype=np.int64), np.asarray(arg, dtype=np.int64),
                      np.asarray(start, dtype=np.int64), np.frombuffer(bytes(lits), dtype=np.uint8),
                      np.asarray(lit_off, dtype=np.int64))
        self._lit_bytes = len(lits)
        self._n_row_fields = kind.count(2)
        plot_names = [self._names[i] for i in self._plot_idx]
        self._plot_names = plot_names
        self._plot_tpl = _Template('{"t":' + _SLOT + "".join(f',{json.dumps(n)}:{_SLOT}' for n in plot_names)
                                   + "}", _PLOT_W, self._channels["/plot"])
        self._plot_decs = np.full(self._plot_tpl.n_slots, _PLOT_D, dtype=np.int64)
        self._plot_cols = np.asarray([0] + [2 + i for i in self._plot_idx], dtype=np.int64)  # rows of data

    def _sector_rows(self, psi: np.ndarray, per_rev: int, key: str) -> np.ndarray:
        """Rows (of psi) at which a display message is due: the first sample of each azimuth sector of 2 pi /
        per_rev (sector = floor(psi per_rev / 2 pi + 1e-9), counted over the whole run)."""
        if per_rev == 0 or len(psi) == 0:
            return np.zeros(0, dtype=np.int64)
        last = self._last_sector[key]
        if _sectors_jit is not None and self._jit:
            rows, lst = _sectors_jit(psi, float(per_rev), _NO_SECTOR if last is None else last, last is not None)
            self._last_sector[key] = int(lst)
            return rows
        with np.errstate(invalid="ignore"):
            x = np.floor(psi * (per_rev / (2 * math.pi)) + 1e-9)
            sec = np.where(np.isfinite(x) & (np.abs(x) < 1e18), x, _NO_SECTOR).astype(np.int64)
        prev = np.concatenate([[last if last is not None else sec[0] - 1], sec[:-1]])
        self._last_sector[key] = int(sec[-1])
        return np.flatnonzero(sec != prev)

    def _plot_messages(self, tn, data):
        """The /plot messages of these rows (data: t, psi, the outputs, one row each): (rows, log times, records
        (F, length) uint8 | texts [bytes])."""
        rows = self._sector_rows(data[1], self.plot_per_rev, "plot")
        if len(rows) == 0 or not self._plot_idx:
            return [], [], []
        tpl = self._plot_tpl
        tr = tn[rows]
        recs = None
        if self._jit and _render_rows_jit is not None:
            recs = np.empty((len(rows), len(tpl.base)), dtype=np.uint8)
            if not _render_rows_jit(tpl.base, tpl.offs, tpl.width, _PLOT_D, rows, data, self._plot_cols, tn,
                                    tpl.LT, recs):
                recs = None
        vals = None
        if recs is None:
            vals = data[self._plot_cols][:, rows].T  # (F, 1 + fields)
            recs = tpl.render(vals, self._plot_decs, tr, jit=self._jit)
        if recs is None:  # a value too large or not finite: json.dumps, one message at a time (repr; NaN, Infinity)
            names = ["t"] + self._plot_names
            recs = [_dumps(dict(zip(names, row))) for row in vals.tolist()]
        return rows.tolist(), tr.tolist(), recs

    # --- scene ---
    def _scene_setup(self, info) -> None:
        self._N = int(info.n_modes)
        xbar = np.asarray(info.xbar, dtype=float)
        self._scene_stations = sel = scene_stations(len(xbar), self.scene_points)
        self._x0 = xbar[sel] * float(info.length)
        K = len(self._x0)
        self._flap = np.asarray(info.flap, dtype=float).reshape(self._N, -1)[:, sel]
        self._lag = np.asarray(info.lag, dtype=float).reshape(self._N, -1)[:, sel]
        l, e1, bp, H = float(info.length), float(info.hub_offset), float(info.precone), float(info.hub_height)
        self._l, self._e1, self._cb, self._sb = l, e1, math.cos(bp), math.sin(bp)
        self._flap_s = np.ascontiguousarray(self.display_scale * l * self._flap)  # w = g @ _flap_s
        self._lag_s = np.ascontiguousarray(-self.display_scale * l * self._lag)  # v = h @ _lag_s
        hub_pose = {"position": {"x": 0.0, "y": 0.0, "z": H}, "orientation": _HUB_QUAT}
        d_hub = max(1.2 * e1, 0.05 * l)
        d_tower = max(0.04 * H, 0.05 * l)
        thick = max(0.02 * l, 0.05)
        entity = {
            "timestamp": {"sec": "@SEC@", "nsec": "@NSEC@"}, "frame_id": "world", "id": "rotor",
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False,
            "metadata": [{"key": "scenario", "value": str(info.scenario_name)},
                         {"key": "display_scale", "value": f"{self.display_scale:g}"}],
            "arrows": [], "cubes": [],
            "spheres": [{"pose": hub_pose, "size": {"x": d_hub, "y": d_hub, "z": d_hub},
                         "color": {"r": 0.55, "g": 0.55, "b": 0.6, "a": 1.0}}],
            "cylinders": [{"pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.5 * H}, "orientation": _IDENT},
                           "size": {"x": d_tower, "y": d_tower, "z": H}, "bottom_scale": 1.0, "top_scale": 0.6,
                           "color": {"r": 0.7, "g": 0.7, "b": 0.7, "a": 1.0}}],
            "lines": [
                {"type": 0, "pose": hub_pose, "thickness": thick, "scale_invariant": False, "points": "@PTS@",
                 "color": {"r": 0.1, "g": 0.45, "b": 0.9, "a": 1.0}, "colors": [], "indices": []},
                {"type": 0, "pose": hub_pose, "thickness": thick, "scale_invariant": False,
                 "points": [{"x": 0.0, "y": 0.0, "z": 0.0}, {"x": "@AX@", "y": "@AY@", "z": 0.0}],
                 "color": {"r": 0.3, "g": 0.3, "b": 0.3, "a": 1.0}, "colors": [], "indices": []},
            ],
            "triangles": [], "texts": [], "models": [],
        }
        s = json.dumps({"deletions": [], "entities": [entity]}, separators=(",", ":"))
        # the fixed-width template (slots: sec, nsec, K points x, y, z, hub arm end x, y) ...
        pt = ",".join(['{"x":' + _SLOT + ',"y":' + _SLOT + ',"z":' + _SLOT + '}'] * K)
        fx = (s.replace('"@SEC@"', _SLOT).replace('"@NSEC@"', _SLOT).replace('"@PTS@"', "[" + pt + "]")
              .replace('"@AX@"', _SLOT).replace('"@AY@"', _SLOT))
        self._scene_tpl = _Template(fx, _SCENE_W, self._channels["/blade_scene"])
        self._scene_decs = np.full(self._scene_tpl.n_slots, _SCENE_D, dtype=np.int64)
        self._scene_decs[:2] = 0  # sec, nsec: integers
        # ... and the %-format one for values that do not fit
        s = s.replace("%", "%%")
        pt = ",".join(['{"x":%.6f,"y":%.6f,"z":%.6f}'] * K)
        s = (s.replace('"@SEC@"', "%d").replace('"@NSEC@"', "%d").replace('"@PTS@"', "[" + pt + "]")
             .replace('"@AX@"', "%.6f").replace('"@AY@"', "%.6f"))
        self._scene_template = s  # slots: sec, nsec, K points (x, y, z), hub arm end (x, y)

    def _scene_messages(self, tn, psi, st):
        """The SceneUpdates of these rows: (rows, log times, records (F, length) uint8 | texts [bytes]); frames
        with a non-finite point are skipped."""
        rows = self._sector_rows(psi, self.scene_per_rev, "scene")
        if len(rows) == 0:
            return [], [], []
        tpl = self._scene_tpl
        if self._jit and _render_scene_jit is not None:
            F = len(rows)
            recs, ok = np.empty((F, len(tpl.base)), dtype=np.uint8), np.empty(F, dtype=np.bool_)
            tr = np.ascontiguousarray(tn[rows])
            if _render_scene_jit(tpl.base, tpl.offs, tpl.width, _SCENE_D, np.ascontiguousarray(psi[rows]),
                                 np.ascontiguousarray(st[rows, :2 * self._N]), self._x0, self._flap_s,
                                 self._lag_s, self._e1, self._cb, self._sb, tr, tpl.LT, recs, ok):
                if not ok.all():
                    rows, tr, recs = rows[ok], tr[ok], recs[ok]
                return rows.tolist(), tr.tolist(), recs
        pts = self._axis_points(psi[rows], st[rows])  # (F, K, 3)
        ok = np.isfinite(pts).all(axis=(1, 2))
        if not ok.all():
            rows, pts = rows[ok], pts[ok]
            if len(rows) == 0:
                return [], [], []
        tr = tn[rows]
        pr = psi[rows]
        F = len(rows)
        vals = np.empty((F, tpl.n_slots))  # sec, nsec, the K points, the hub arm's end
        vals[:, 0] = tr // _NS
        vals[:, 1] = tr % _NS
        vals[:, 2:-2] = pts.reshape(F, -1)
        vals[:, -2] = self._e1 * np.cos(pr)
        vals[:, -1] = self._e1 * np.sin(pr)
        recs = tpl.render(vals, self._scene_decs, tr, jit=self._jit)
        trl = tr.tolist()
        if recs is None:  # a coordinate too large for the fixed width: %-format, one frame at a time
            recs = [(self._scene_template % (trl[f] // _NS, trl[f] % _NS, *vals[f, 2:].tolist())).encode()
                    for f in range(F)]
        return rows.tolist(), trl, recs

    def _axis_points(self, psi: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The deflected elastic axis at azimuths psi (n,) and states q (n, 6N): (n, K, 3) points in the ground
        frame (X down, Y lateral, Z downwind, hub centre at 0); deflections times display_scale."""
        N = self._N
        s = self.display_scale
        w = s * self._l * (q[:, :N] @ self._flap)  # (n, K)
        v = -s * self._l * (q[:, N:2 * N] @ self._lag)
        cp, sp = np.cos(psi)[:, None], np.sin(psi)[:, None]
        return np.stack(plain(position)(self._x0, v, w, cp, sp, self._cb, self._sb, self._e1), axis=-1)

    # --- schemas ---
    def _schemas(self, info):
        names, units = tuple(info.output_names), tuple(info.output_units)
        ns, ni = len(info.state_names), len(info.input_names)
        n = {"type": "integer", "minimum": 1, "description": "number of samples in this message (n)"}
        t = _b64_array("t: simulated time of each sample", "s", ["n"])
        q_desc = ("q: modal state per sample, one row of 6N in the order of state_names: g, h (tip flap, lag "
                  "deflection / l), f (tip twist), then their derivatives d/dpsi")
        modal = _schema("blade_sim.ModalState", "Modal state of the blade, the samples of batch_seconds", {
            "n": n, "t": t,
            "psi": _b64_array("psi: azimuth, unwrapped", "rad", ["n"]),
            "state_names": {"type": "array", "items": {"type": "string"}, "minItems": ns, "maxItems": ns,
                            "description": "names of the columns of q: " + ", ".join(info.state_names)},
            "q": _b64_array(q_desc, "1", ["n", ns], " (1: g, h nondimensional, f rad; *_dot per rad of azimuth)"),
        })

        def outs(idx):
            return {names[i]: _b64_array(_field_desc(names[i]), units[i], ["n"]) for i in idx}

        tip = _schema("blade_sim.Tip", "Tip deflections (flap, lag positive against the rotation, torsion)",
                      {"n": n, "t": t, **outs(self._tip_idx)})
        root = _schema("blade_sim.RootLoads", "Root loads: force summation (root_*, blade frame), moment-curvature "
                       "(mc_*), hub-centre forces and moments in the ground frame (hub_*)",
                       {"n": n, "t": t, **outs(self._root_idx)})
        in_units = ", ".join(f"{a} [{u}]" for a, u in zip(info.input_names, info.input_units))
        wind = _schema("blade_sim.WindInputs", "Inputs (wind, pitch, inflow, hub motion), azimuth and aerodynamic "
                       "power", {
                           "n": n, "t": t, **outs(self._wind_idx),
                           "input_names": {"type": "array", "items": {"type": "string"}, "minItems": ni,
                                           "maxItems": ni, "description": "names of the columns of inputs: "
                                           + in_units},
                           "inputs": _b64_array("inputs: input vector per sample, in the order of input_names, "
                                                "units " + in_units + "; n x " + str(ni) + ", or 1 x " + str(ni)
                                                + " when the n samples of the message have the same inputs "
                                                "(bit for bit: the one row holds for all n)",
                                                ", ".join(info.input_units), [["n", 1], ni]),
                       })
        plot = _schema("blade_sim.PlotSample", "One sample for plotting (decimated: plot_per_rev a revolution; "
                       "values rounded to 9 decimals)", {
                           "t": {"type": "number", "unit": "s", "description": "simulated time [s]"},
                           **{nm: {"type": "number", "unit": units[names.index(nm)],
                                   "description": f"{_field_desc(nm)} [{units[names.index(nm)]}]"}
                              for nm in PLOT_FIELDS if nm in names},
                       })
        return [("/modal_state", "blade_sim.ModalState", modal), ("/tip", "blade_sim.Tip", tip),
                ("/root_loads", "blade_sim.RootLoads", root), ("/wind_inputs", "blade_sim.WindInputs", wind),
                ("/blade_scene", "foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA.encode()),
                ("/plot", "blade_sim.PlotSample", plot)]


# Foxglove's JSON Schema of foxglove.SceneUpdate, verbatim: schemas/jsonschema/SceneUpdate.json of
# https://github.com/foxglove/schemas at commit dd8b4f38df88908e05f3ddee18ffddfa5ef7a4cd (MIT License,
# Copyright (c) Foxglove Technologies Inc; generated by https://github.com/foxglove/foxglove-sdk).
SCENE_SCHEMA_SOURCE = ("github.com/foxglove/schemas@dd8b4f38df88908e05f3ddee18ffddfa5ef7a4cd:"
                       "schemas/jsonschema/SceneUpdate.json")
# Foxglove's official JSON schema, verbatim (MIT licence), kept as a data file beside this module
SCENE_UPDATE_SCHEMA = (Path(__file__).parent / "schemas" / "foxglove.SceneUpdate.json").read_text(encoding="utf-8")
