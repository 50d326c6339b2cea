"""A ``blade_sim.sinks.Sink`` that records a run to an MCAP file for Foxglove and ``viewers.mcap_reader``, and
can stream the same channels live to the Foxglove app:

    simulate_scenario(sc, sinks=(McapSink("run.mcap"),))                # a file
    simulate_scenario(sc, sinks=(McapSink("run.mcap", serve=8765),))    # and live: Foxglove, ws://localhost:8765

``/sample``: one message per output sample, every signal a float64 field; ``/blade_scene``: a foxglove.SceneUpdate
of the deflected blade; metadata records make the file self-contained. The format: docs/recording.md.

Written by the Foxglove SDK (Rust core): it logs a message in about a third of the time of mcap's Python Writer
(``benchmarks/bench_logging.py``), writes Foxglove's own SceneUpdate, and serves the channels over WebSocket. The
samples are ROS 1 messages: a message of float64 fields is the values' bytes as numpy holds them (no serializer
of ours), and the signal names stay as they are (ROS 2 allows only lowercase field names, e.g. not root_Fx).
"""

from __future__ import annotations

import errno
import math
from importlib.metadata import version
from pathlib import Path

import numpy as np

from blade_sim.errors import InputError

from .recording import FORMAT, SAMPLE_SCHEMA, SAMPLE_TOPIC, SCENE_TOPIC, info_metadata, sample_fields, sample_schema

__all__ = ["McapSink", "LAYOUT"]

LAYOUT = Path(__file__).with_name("foxglove_layout.json")  # the Foxglove layout for these recordings

_NS = 1_000_000_000
_Q45 = math.sqrt(0.5)
SCENE_FRAME = ("world: Z up, X downwind, origin at the tower base; hub at z = H; the blade is drawn in the hub "
               "frame (X down, Y lateral, Z downwind), rotated into the world by the lines' pose")


def _check(name, v, ok, rule):
    if isinstance(v, bool) or not ok(v):
        raise InputError("McapSink", name, f"{rule}, got {v!r}")


class McapSink:
    """Records a run to the MCAP file ``path`` (None: live only) and/or serves it on the Foxglove WebSocket port
    ``serve`` (None: no server; the app connects to ws://localhost:PORT).

    flush_seconds: simulated time between flushes to disk (a killed run loses at most that much; the chunk
    written then); compression: "lz4" (default: it costs about a fifth of zstd's time a sample), "zstd" or
    "none"; scene_per_rev: SceneUpdates per revolution (0: none);
    scene_points: points of the scene's elastic axis; display_scale: factor on the deflections drawn.
    """

    def __init__(self, path=None, *, serve: int | None = None, flush_seconds: float = 1.0,
                 compression: str = "lz4", scene_per_rev: int = 12, scene_points: int = 11,
                 display_scale: float = 1.0):
        number, integer = (lambda v: isinstance(v, (int, float))), (lambda v: isinstance(v, int))
        _check("flush_seconds", flush_seconds, lambda v: number(v) and 0 < v <= 1e6, "must be a number in (0, 1e6] s")
        _check("compression", compression, lambda v: v in ("zstd", "lz4", "none"), "must be 'zstd', 'lz4' or 'none'")
        for name, v, lo, hi in (("scene_per_rev", scene_per_rev, 0, 3600), ("scene_points", scene_points, 2, 10000)):
            _check(name, v, lambda v, lo=lo, hi=hi: integer(v) and lo <= v <= hi, f"must be an integer in [{lo}, {hi}]")
        _check("display_scale", display_scale, lambda v: number(v) and 0 < v < 1e6, "must be a number in (0, 1e6)")
        _check("serve", serve, lambda v: v is None or (integer(v) and 0 <= v <= 65535),
               "must be a TCP port in [0, 65535] or None")
        if path is None and serve is None:
            raise InputError("McapSink", "path", "a file path or a port to serve on is needed, got neither")
        self.path = None if path is None else str(path)
        self.serve, self.flush_seconds, self.compression = serve, float(flush_seconds), compression
        self.scene_per_rev, self.scene_points, self.display_scale = scene_per_rev, scene_points, float(display_scale)
        self.server = None  # the foxglove WebSocketServer while serving
        self._writer = self._last_t = None
        self._closed = self._failed = False

    # --- Sink protocol ---
    def open(self, info) -> None:
        import foxglove
        from foxglove.channels import SceneUpdateChannel
        from foxglove.mcap import MCAPCompression, MCAPWriteOptions

        if self._writer is not None or self.server is not None or self._closed:
            raise RuntimeError("McapSink.open: the sink was already opened")
        self.info = info
        self._ctx = ctx = foxglove.Context()  # this sink's own: instances side by side write their own files
        if self.path is not None:
            Path(self.path).parent.mkdir(parents=True, exist_ok=True)
            comp = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}[self.compression]
            opts = MCAPWriteOptions(compression=comp, profile="", chunk_size=None, compression_threads=0)
            self._writer = w = foxglove.open_mcap(self.path, allow_overwrite=True, context=ctx, writer_options=opts)
            w.write_metadata("scenario", {"name": str(info.scenario_name), "text": str(info.scenario_text)})
            w.write_metadata("blade", {"text": str(info.blade_text)})
            versions = {str(k): str(v) for k, v in dict(info.versions).items()}
            versions.update({"foxglove-sdk": version("foxglove-sdk"), "format": FORMAT})
            w.write_metadata("versions", versions)
            w.write_metadata("run_info", info_metadata(info))
        fields = sample_fields(info)
        self._width = len(fields)
        schema = foxglove.Schema(name=SAMPLE_SCHEMA, encoding="ros1msg", data=sample_schema(fields).encode())
        self._sample = foxglove.Channel(SAMPLE_TOPIC, schema=schema, message_encoding="ros1", context=ctx,
                                        metadata={"producer": "blade-sim", "format": FORMAT})
        self._scene = SceneUpdateChannel(SCENE_TOPIC, context=ctx, metadata={
            "producer": "blade-sim", "scene_per_rev": str(self.scene_per_rev), "frame": SCENE_FRAME,
            "display_scale": f"{self.display_scale:g}"})
        self._scene_setup(info)
        self._flush_ns = max(1, round(self.flush_seconds * _NS))
        self._flushed_key = self._sector = None
        if self._writer is not None:
            self._writer.flush()  # the metadata on disk before the first sample
        if self.serve is not None:
            self.server = foxglove.start_server(name=f"blade-sim {info.scenario_name}", port=self.serve, context=ctx)

    def write(self, batch) -> None:
        if self._writer is None and self.server is None:
            raise RuntimeError("McapSink.write: the sink is " + ("closed" if self._closed else "not open"))
        t = np.asarray(batch.t, dtype=float)
        n = len(t)
        if n == 0:
            return
        if not (t[0] >= 0 and math.isfinite(t[-1]) and (n == 1 or bool((np.diff(t) > 0).all()))) or (
                self._last_t is not None and t[0] <= self._last_t):  # increasing between finite ends: all finite
            raise ValueError("McapSink.write: sample times must be finite, >= 0 and increasing across batches")
        rows = np.column_stack([np.asarray(p, dtype="<f8").reshape(n, -1)
                                for p in (t, batch.psi, batch.outputs, batch.inputs, batch.states)])
        if rows.shape[1] != self._width:
            raise ValueError(f"McapSink.write: a sample has {rows.shape[1]} values, the RunInfo {self._width}")
        self._last_t = float(t[-1])
        tn = np.rint(t * _NS).astype(np.int64)
        scene = self._scene_rows(rows[:, 1]) if self.scene_per_rev else np.zeros(0, dtype=np.int64)
        axis = dict(zip(scene.tolist(), self._axis.points(rows[scene, 1], rows[scene, -self._n_states:])))
        # Channel.log only dispatches on the message's type to its base's log: for bytes, call that directly
        raw, L, log = rows.tobytes(), 8 * self._width, self._sample.base.log
        keys = tn // self._flush_ns  # a flush (the chunk to disk) as a new window of flush_seconds begins
        cuts = [0, *(np.flatnonzero(np.diff(keys)) + 1).tolist(), n]
        tl = tn.tolist()
        for a, b in zip(cuts[:-1], cuts[1:]):
            if self._writer is not None and self._flushed_key is not None and keys[a] != self._flushed_key:
                self._call(self._writer.flush)
            self._flushed_key = keys[a]
            for i in range(a, b):
                log(raw[i * L:(i + 1) * L], tl[i], None)
            for i in scene[(scene >= a) & (scene < b)].tolist():
                self._log_scene(tl[i], rows[i, 1], axis[i])

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        w, s, self._writer, self.server = self._writer, self.server, None, None
        try:
            if w is not None and self._failed:
                try:  # it fails again, but here rather than in the SDK's finalizer (which prints the error)
                    w.close()
                except RuntimeError:
                    pass
            elif w is not None:
                self._call(w.close)  # the summary, the footer
        finally:
            if s is not None:
                s.stop()

    def _call(self, f):
        """A call of the SDK's writer; its I/O failure (a full disk, a vanished folder) as one OSError naming the
        file. The file then reads back up to its last flushed chunk; close() does not write to it again."""
        try:
            return f()
        except RuntimeError as e:
            self._failed = True
            raise OSError(errno.EIO, f"cannot write the recording ({str(e).splitlines()[0]})", self.path) from None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- the scene ---
    def _scene_setup(self, info) -> None:
        import foxglove.messages as fm

        l, e1, H = float(info.length), float(info.hub_offset), float(info.hub_height)
        self._axis, self._e1 = info.axis(self.scene_points, self.display_scale), e1
        self._n_states = len(info.state_names)
        self._hub_pose = fm.Pose(position=fm.Vector3(z=H), orientation=fm.Quaternion(y=_Q45, w=_Q45))
        d_hub, d_tower, self._thick = max(1.2 * e1, 0.05 * l), max(0.04 * H, 0.05 * l), max(0.02 * l, 0.05)
        self._fixed = dict(
            spheres=[fm.SpherePrimitive(pose=self._hub_pose, size=fm.Vector3(x=d_hub, y=d_hub, z=d_hub),
                                        color=fm.Color(r=0.55, g=0.55, b=0.6, a=1.0))],
            cylinders=[fm.CylinderPrimitive(pose=fm.Pose(position=fm.Vector3(z=0.5 * H),
                                                         orientation=fm.Quaternion(w=1.0)),
                                            size=fm.Vector3(x=d_tower, y=d_tower, z=H), bottom_scale=1.0,
                                            top_scale=0.6, color=fm.Color(r=0.7, g=0.7, b=0.7, a=1.0))])
        self._fm = fm

    def _scene_rows(self, psi: np.ndarray) -> np.ndarray:
        """The rows that begin a new azimuth sector of 2 pi / scene_per_rev (counted over the whole run)."""
        k = np.floor(psi * self.scene_per_rev / (2 * math.pi) + 1e-9)
        prev = np.concatenate(([np.nan if self._sector is None else self._sector], k[:-1]))
        self._sector = k[-1]
        return np.flatnonzero(k != prev)

    def _log_scene(self, tn: int, psi: float, P: np.ndarray) -> None:
        """One SceneUpdate at log time tn (ns): the blade's axis points P (K, 3) at azimuth psi."""
        fm = self._fm
        if not np.isfinite(P).all():
            return
        cp, sp = math.cos(psi), math.sin(psi)
        pts = [fm.Point3(x=x, y=y, z=z) for x, y, z in P.tolist()]
        arm = [fm.Point3(), fm.Point3(x=self._e1 * cp, y=self._e1 * sp)]
        lines = [fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, pose=self._hub_pose,
                                  thickness=self._thick, points=p, color=fm.Color(r=r, g=g, b=b, a=1.0))
                 for p, (r, g, b) in ((pts, (0.1, 0.45, 0.9)), (arm, (0.3, 0.3, 0.3)))]
        entity = fm.SceneEntity(timestamp=fm.Timestamp(tn // _NS, tn % _NS), frame_id="world", id="rotor",
                                lines=lines, **self._fixed)
        self._scene.log(fm.SceneUpdate(entities=[entity]), log_time=tn)

