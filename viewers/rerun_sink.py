"""A ``blade_sim.sinks.Sink`` that records a run for the Rerun viewer: an .rrd file and/or a live viewer.

    simulate_scenario(sc, sinks=(RerunSink("run.rrd"),))      # headless: an .rrd file (open: rerun run.rrd)
    simulate_scenario(sc, sinks=(RerunSink(spawn=True),))      # a viewer it spawns (or connect=URL: a running one)
    write_rrd(info, batch, "run.rrd")                          # one RunInfo and SampleBatch (e.g. from an .mcap)

Each sink has its own ``rr.RecordingStream`` with ``blueprint()`` as its default: the deflected blade in 3D over
its tip's circle, and one time-series view per scalar entity, so that a legend lists that view's series only.
``write`` buffers batches and sends them with one ``send_columns`` per entity. Entities, timelines and blueprint:
docs/recording.md (rerun-sdk 0.46); the cost: ``benchmarks/bench_logging.py``.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np

__all__ = ["RerunSink", "write_rrd", "blueprint", "SCALAR_ENTITIES", "STRIP_ENTITIES", "TIMELINES"]

# the time-series views, a 2 x 2 grid row by row: name (with the unit), its entity, the entity's series (output
# name, label: one instance of Scalars each); a sample is a row of each entity
VIEWS = (
    ("tip flap and lag [m]", "signals/tip_deflection", (("tip_flap", "flap"), ("tip_lag", "lag"))),
    ("tip torsion [rad]", "signals/tip_torsion", (("tip_torsion", "torsion"),)),
    ("root out-of-plane moment [N m]", "signals/root_M_out",
     (("root_M_out", "force summation"), ("mc_M_out", "moment-curvature"))),
    ("root in-plane moment [N m]", "signals/root_M_in",
     (("root_M_in", "force summation"), ("mc_M_in", "moment-curvature"))),
)
SCALAR_ENTITIES = {ent: series for _, ent, series in VIEWS}
SERIES_COLORS = ((31, 119, 180), (255, 127, 14))  # the first and the second series of an entity
STRIP_ENTITIES = ("blade/elastic_axis", "blade/undeformed")
STATIC_ENTITIES = ("scene/hub", "scene/tower", "scene/tip_path", "info/scenario", "info/blade")
TIMELINES = ("sim_time", "revolution")

_MAX_ROWS = 16384  # the buffer is sent when it holds this many samples (chunks of a sensible size)


def _rr():
    import rerun as rr

    return rr


def blueprint(display_scale: float = 10.0, length: float | None = None, hub_height: float | None = None):
    """The 3D blade on the left, the ``VIEWS`` in a 2 x 2 grid on the right. ``length`` (hub centre to tip, m)
    places the eye upwind, to the side and above, the whole rotor disc in view; ``hub_height`` (m) puts the 3D grid
    on the ground."""
    import rerun.blueprint as rrb

    eye = grid = None
    if length:
        eye = rrb.EyeControls3D(position=[-0.9 * length, -1.6 * length, -2.4 * length],
                                look_target=[0.3 * length, 0.0, 0.0], eye_up=[-1.0, 0.0, 0.0])
    if hub_height:
        grid = rrb.LineGrid3D(visible=True, plane=_rr().components.Plane3D([1.0, 0.0, 0.0], hub_height))
    scene = rrb.Spatial3DView(origin="/", contents=["/blade/**", "/scene/**"],
                              name=f"blade (deflections x{display_scale:g})", eye_controls=eye, line_grid=grid)
    plots = rrb.Grid(*(
        rrb.TimeSeriesView(origin=f"/{ent}", contents=[f"/{ent}"], name=name,
                           plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightBottom,
                                                      visible=len(SCALAR_ENTITIES[ent]) > 1))
        for name, ent, _ in VIEWS), grid_columns=2)
    return rrb.Blueprint(rrb.Horizontal(scene, plots, column_shares=[2, 3]),
                         rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(state="collapsed", timeline="sim_time", loop_mode="all"))


class RerunSink:
    """Records a run for Rerun: an .rrd file at ``path`` and/or live to a viewer (``spawn=True`` starts one on
    ``port``; ``connect`` is the URL of a running one, True for rerun's default URL).

    ``display_scale`` multiplies the deflections drawn in 3D (not the scalars); ``strip_every`` draws the 3D line
    strips at every n-th sample of the run; ``flush_seconds`` (simulated time) and ``flush_wall`` (wall time)
    bound how long samples wait in the sink's buffer before they are sent to rerun.
    """

    def __init__(self, path=None, *, spawn: bool = False, connect=None, application_id: str = "blade-sim",
                 display_scale: float = 10.0, strip_every: int = 12, port: int = 9876, recording_id=None,
                 flush_timeout: float = 60.0, flush_seconds: float = 30.0, flush_wall: float = 0.5,
                 strip_points: int = 11):
        if path is None and not spawn and not connect:
            raise ValueError("RerunSink needs a path (an .rrd file), spawn=True or a connect URL")
        for name, v, kind, lo in (("strip_every", strip_every, int, 1), ("strip_points", strip_points, int, 2),
                                  ("display_scale", display_scale, float, None),  # lo None: > 0
                                  ("flush_seconds", flush_seconds, float, 0), ("flush_wall", flush_wall, float, 0)):
            ok = not isinstance(v, bool) and isinstance(v, int if kind is int else (int, float)) and math.isfinite(v)
            if not ok or (v <= 0 if lo is None else v < lo):
                rule = ("an integer" if kind is int else "a finite number") + (" > 0" if lo is None else f" >= {lo}")
                raise ValueError(f"{name} must be {rule}, got {v!r}")
        self.path, self.spawn, self.port = None if path is None else str(path), bool(spawn), int(port)
        self.connect = "rerun+http://127.0.0.1:9876/proxy" if connect is True else connect
        self.application_id, self.recording_id = application_id, recording_id
        self.display_scale, self.strip_every, self.strip_points = float(display_scale), strip_every, strip_points
        self.flush_timeout, self.flush_seconds, self.flush_wall = float(flush_timeout), float(flush_seconds), \
            float(flush_wall)
        self.rec = None
        # samples given to write(), rows of blade/elastic_axis, samples sent to rerun so far (close() sends all)
        self.n_samples = self.n_strips = self.n_sent = 0

    # --- Sink protocol ---
    def open(self, info) -> None:
        rr = _rr()
        self.info = info
        self.n_samples = self.n_strips = self.n_sent = self._buf_rows = 0
        self._psi0 = self._buf_t0 = None  # the first azimuth; the simulated time of the first buffered sample
        self._buf, self._buf_wall = [], 0.0  # (the run's index of its first sample, a SampleBatch); when buffered
        rec = rr.RecordingStream(self.application_id, recording_id=self.recording_id)
        bp = blueprint(self.display_scale, info.length + info.hub_offset, info.hub_height)
        spawned = f"rerun+http://127.0.0.1:{self.port}/proxy"
        sinks = [rr.FileSink(self.path)] if self.path is not None else []
        if self.spawn:
            rr.spawn(port=self.port, connect=False, recording=rec)
            sinks.append(rr.GrpcSink(spawned))
        if self.connect and not (self.spawn and self.connect == spawned):
            sinks.append(rr.GrpcSink(self.connect))
        rec.set_sinks(*sinks, default_blueprint=bp)
        self.rec = rec
        rec.send_recording_name(info.scenario_name or "blade-sim run")
        names = list(info.output_names)
        self._cols = [names.index(o) for series in SCALAR_ENTITIES.values() for o, _ in series]
        self._axis, self._ends = info.axis(self.strip_points, self.display_scale), info.axis(2)
        self._static(info)

    def write(self, batch) -> None:
        """Buffer the batch; send the buffer when it is due (docs/recording.md, Batching)."""
        if self.rec is None:
            raise RuntimeError("RerunSink.write before open")
        n, t = len(batch), batch.t
        if n == 0:
            return
        if self._psi0 is None:
            self._psi0 = float(batch.psi[0])
        self._buf.append((self.n_samples, batch))  # the batch itself: its columns are taken at flush()
        if self._buf_t0 is None:
            self._buf_t0, self._buf_wall = float(t[0]), time.monotonic()
        self._buf_rows += n
        self.n_samples += n
        if (float(t[-1]) - self._buf_t0 >= self.flush_seconds or self._buf_rows >= _MAX_ROWS
                or time.monotonic() - self._buf_wall >= self.flush_wall):
            self.flush()

    def flush(self) -> None:
        """Send the buffered samples to rerun now (rerun's own batching and file writing follow)."""
        if self.rec is None or not self._buf:
            return
        buf, self._buf = self._buf, []
        self._buf_rows, self._buf_t0 = 0, None

        def cat(key, cols=slice(None)):
            arrays = [np.asarray(getattr(b, key), dtype=float)[..., cols] for _, b in buf]
            return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)

        t, psi, scal = cat("t"), cat("psi"), cat("outputs", self._cols)
        # decimated 3D strips: global sample indices k with k % strip_every == 0
        sel = np.arange((-buf[0][0]) % self.strip_every, len(t), self.strip_every)
        ts, ps, qs = t[sel], psi[sel], cat("states")[sel]
        for a in range(0, len(t), _MAX_ROWS):
            self._send_scalars(t[a:a + _MAX_ROWS], psi[a:a + _MAX_ROWS], scal[a:a + _MAX_ROWS])
        for a in range(0, len(ts), _MAX_ROWS):
            self._send_strips(ts[a:a + _MAX_ROWS], ps[a:a + _MAX_ROWS], qs[a:a + _MAX_ROWS])

    def close(self) -> None:
        """Send the buffer and close the file and the viewer connections (a viewer's waited for at most
        ``flush_timeout`` s). An unreachable viewer is warned about, not raised: close() also runs after Ctrl-C
        and must not lose the run's result."""
        if self.rec is None:
            return
        try:
            self.flush()
            if self.spawn or self.connect:  # bounded wait for a viewer (disconnect() flushes the file sink itself)
                self.rec.flush(timeout_sec=self.flush_timeout)
        except Exception as exc:  # e.g. "gRPC has been unable to connect": the file sink is flushed all the same
            warnings.warn(f"RerunSink: flushing the recording failed: {exc}", RuntimeWarning, stacklevel=2)
        finally:
            self._buf = []
            self.rec.disconnect()
            self.rec = None

    # --- internals ---
    def _static(self, info) -> None:
        rr = _rr()
        psi = np.linspace(0.0, 2.0 * math.pi, 97)  # the undeflected tip's circle: the rotor disc
        tip = info.axis(2).points(psi, np.zeros((len(psi), len(info.state_names))))[:, -1]
        static = {
            "/": rr.ViewCoordinates.DLF,
            "scene/hub": rr.Points3D([[0.0, 0.0, 0.0]], radii=[0.5 * info.hub_offset], colors=[[90, 90, 90]],
                                     labels=["hub"]),
            "scene/tower": rr.LineStrips3D([[[0.0, 0.0, 0.0], [info.hub_height, 0.0, 0.0]]], radii=[0.2],
                                           colors=[[110, 110, 110]], labels=["tower"]),
            "scene/tip_path": rr.LineStrips3D([tip.astype(np.float32)], radii=[0.04], colors=[[120, 120, 120]]),
            **{e: rr.SeriesLines(names=[label for _, label in series], colors=SERIES_COLORS[:len(series)],
                                 widths=[1.5] * len(series)) for e, series in SCALAR_ENTITIES.items()},
            "blade/elastic_axis": rr.LineStrips3D.from_fields(radii=[0.15], colors=[[230, 120, 20]], labels=[
                f"elastic axis, deflections x{self.display_scale:g}"]),
            "blade/undeformed": rr.LineStrips3D.from_fields(radii=[0.03], colors=[[120, 120, 200]]),
        }
        versions = "\n".join(f"- {k} {v}" for k, v in {**info.versions, "rerun-sdk": rr.__version__}.items())
        head = (f"# {info.scenario_name}\n\nblade length {info.length:g} m, hub offset {info.hub_offset:g} m, "
                f"precone {math.degrees(info.precone):g} deg, hub height {info.hub_height:g} m, "
                f"Omega {info.Omega:g} rad/s, {info.n_modes} mode(s) per direction. 3D deflections drawn "
                f"x{self.display_scale:g}, every {self.strip_every}th sample.\n\nVersions:\n{versions}\n\n"
                f"## Scenario file\n\n```toml\n{info.scenario_text}\n```\n")
        static["info/scenario"] = rr.TextDocument(head, media_type=rr.MediaType.MARKDOWN)
        static["info/blade"] = rr.TextDocument(info.blade_text or "(built-in blade: no file)")
        for entity, archetype in static.items():
            self.rec.log(entity, archetype, static=True, strict=True)

    def _rev(self, psi):
        return np.floor((psi - self._psi0) / (2.0 * math.pi) + 1e-9).astype(np.int64)

    def _send_scalars(self, t, psi, scal) -> None:
        """One send_columns per scalar entity: rows t, values scal[:, k]; the columns built from arrow arrays,
        which rerun takes as they are (from numpy arrays it would convert the values again)."""
        import pyarrow as pa

        rr = _rr()
        idx = [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("revolution", sequence=self._rev(psi))]
        desc, c0 = rr.Scalars.descriptor_scalars(), 0
        for e, series in SCALAR_ENTITIES.items():  # w instances a row: one list of w scalars per row
            w = len(series)
            col = rr.ComponentColumn(desc, rr.components.ScalarBatch(pa.array(
                np.ascontiguousarray(scal[:, c0:c0 + w]).reshape(-1))), lengths=np.full(len(t), w, dtype=np.int32))
            c0 += w
            self.rec.send_columns(e, indexes=idx, columns=[col], strict=True)
        self.n_sent += len(t)

    def _send_strips(self, ts, ps, q) -> None:
        """The deflected and the undeformed axis at the strip rows (azimuths ps, states q)."""
        m = len(ts)
        if m == 0:
            return
        rr = _rr()
        pts = self._axis.points(ps, q).astype(np.float32)
        ends = self._ends.points(ps, np.zeros_like(q)).astype(np.float32)  # the undeformed axis: root, tip
        sidx = [rr.TimeColumn("sim_time", duration=ts), rr.TimeColumn("revolution", sequence=self._rev(ps))]
        desc = rr.LineStrips3D.descriptor_strips()
        for e, p in (("blade/elastic_axis", pts), ("blade/undeformed", ends)):
            col = rr.ComponentColumn(desc, rr.components.LineStrip3DBatch(_strips_array(p)))
            self.rec.send_columns(e, indexes=sidx, columns=[col], strict=True)
        self.n_strips += m


def _strips_array(pts: np.ndarray):
    """(m, K, 3) float32 points -> rerun's LineStrip3D arrow array (m strips of K points), built without rerun's
    per-strip Python conversion."""
    import pyarrow as pa

    typ = _rr().components.LineStrip3DBatch._ARROW_DATATYPE
    m, K = pts.shape[:2]
    vals = pa.FixedSizeListArray.from_arrays(pa.array(pts.reshape(-1)), type=typ.value_type)
    return pa.ListArray.from_arrays(pa.array(np.arange(0, m * K + 1, K, dtype=np.int32)), vals, type=typ)


def write_rrd(info, batch, path, **kwargs) -> None:
    """Write a whole recording (entities as ``RerunSink``) from one RunInfo and one SampleBatch to ``path``."""
    sink = RerunSink(path, **kwargs)
    sink.open(info)
    try:
        sink.write(batch)
    finally:
        sink.close()
