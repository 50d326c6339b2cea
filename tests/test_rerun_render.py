"""The default blueprint of a rerun recording, rendered by a headless viewer (``rerun --headless``, software
rendering: Mesa's lavapipe, Debian's mesa-vulkan-drivers, with WGPU_BACKEND=vulkan) and checked in the picture: the
3D view shows the blade, each time-series view its curves and labels on its y-axis. The viewer is driven through
rerun's viewer-control API (``rr.Viewer``: open the file, wait for it to load, pause the time cursor, screenshot the
window and each view); ``--screenshot-to`` would shoot before the recording's chunks have arrived. Skipped where no
graphics adapter exists, unless BLADE_SIM_REQUIRE_RENDER=1 (.ci/run sets it where the driver is installed); the
screenshots go to a temporary directory."""

from __future__ import annotations

import io
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

rr = pytest.importorskip("rerun")
Image = pytest.importorskip("PIL.Image")  # a dependency of rerun-sdk and of matplotlib

from blade_sim.scenario import load_scenario  # noqa: E402
from blade_sim.simulate import simulate_scenario  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from viewers.rerun_sink import SCALAR_ENTITIES, SERIES_COLORS, VIEWS, RerunSink  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "mod0_rated.toml"
DURATION = 3.0  # s of the run recorded
T_SHOT = 1.0  # s: the time cursor of the screenshots (the blade up and to the side)
WINDOWS = ((1600, 1000), (1920, 1080))  # the viewer's sizes in points
BLADE = (230, 120, 20)  # the colour of blade/elastic_axis
NO_RENDERER = ("No graphics adapter was found", "Failed to create render state", "Failed to get render context")
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _no_renderer(reason: str):
    if os.environ.get("BLADE_SIM_REQUIRE_RENDER") == "1":
        pytest.fail(f"BLADE_SIM_REQUIRE_RENDER=1, but {reason}")
    pytest.skip(reason)


def _rerun_cli():
    exe = Path(sys.executable).with_name("rerun")
    return str(exe) if exe.exists() else shutil.which("rerun")


def _log(path) -> str:
    return ANSI.sub("", Path(path).read_text(errors="replace"))


def _stop(proc, timeout=10.0):
    """End the viewer and wait for it: its whole process group (``rerun`` is a Python shim that starts the viewer's
    binary as its child, which ending the shim alone would leave running)."""
    if os.name != "posix":
        proc.terminate()
        proc.wait(timeout)
        return
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            proc.poll()  # reaps the shim
            try:
                os.killpg(proc.pid, 0)  # anyone left in the group?
            except ProcessLookupError:
                return
            time.sleep(0.1)


def _connect(proc, log_path, timeout=90.0):
    """The rr.Viewer of the started viewer once it answers; a skip if it found no graphics adapter."""
    t0 = time.monotonic()
    viewer = None
    while time.monotonic() - t0 < timeout:
        if proc.poll() is not None:
            text = _log(log_path)
            reason = next((line.strip() for line in text.splitlines() if any(k in line for k in NO_RENDERER)), None)
            if reason:
                _no_renderer(f"no renderer here (install mesa-vulkan-drivers, WGPU_BACKEND=vulkan): {reason}")
            pytest.fail(f"rerun --headless exited with {proc.returncode}:\n{text[-3000:]}")
        if viewer is None:
            m = re.search(r"Listening for gRPC connections on [^\s:]+:(\d+)", _log(log_path))
            if m:
                viewer = rr.Viewer(f"rerun+http://127.0.0.1:{m.group(1)}/proxy")
        if viewer is not None:
            try:
                viewer.get_state()
                return viewer
            except Exception:
                pass
        time.sleep(0.2)
    pytest.fail(f"rerun --headless did not answer within {timeout:g} s:\n{_log(log_path)[-3000:]}")


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """DURATION s of the default scenario recorded by RerunSink."""
    rrd = tmp_path_factory.mktemp("recording") / "run.rrd"
    simulate_scenario(load_scenario(SCENARIO), duration=DURATION, progress=False, sinks=(RerunSink(rrd),))
    return rrd


@pytest.fixture(scope="module", params=WINDOWS, ids=lambda wh: f"{wh[0]}x{wh[1]}")
def rendered(request, recording, tmp_path_factory):
    """The recording in a headless viewer of the given size: its state, the window's screenshot (saved as
    window.png) and each view's, as arrays, by view name."""
    cli = _rerun_cli()
    if cli is None:
        _no_renderer("no rerun CLI")
    size = request.param
    d = tmp_path_factory.mktemp(f"render_{size[0]}x{size[1]}")
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    env.setdefault("WGPU_BACKEND", "vulkan")
    log_path = d / "viewer.log"
    with open(log_path, "wb") as log:
        proc = subprocess.Popen([cli, "--headless", "--bind", "127.0.0.1", "--port", "0", "--window-size",
                                 f"{size[0]}x{size[1]}", "--hide-welcome-screen"], stdin=subprocess.DEVNULL,
                                stdout=log, stderr=subprocess.STDOUT, env=env, cwd=d,
                                start_new_session=os.name == "posix")
    try:
        viewer = _connect(proc, log_path)
        viewer.open(str(recording.resolve()))
        t0 = time.monotonic()
        while viewer.get_state().loading and time.monotonic() - t0 < 60:
            time.sleep(0.1)
        viewer.set_time("sim_time", duration=T_SHOT, play_state="paused")
        png, prev, t0 = None, None, time.monotonic()
        while time.monotonic() - t0 < 60:  # until two screenshots in a row are the same: all drawn
            png = viewer.take_screenshot()
            if png == prev:
                break
            prev = png
            time.sleep(0.3)
        (d / "window.png").write_bytes(png)
        state = viewer.get_state()
        views = {v.name: np.asarray(Image.open(io.BytesIO(viewer.take_screenshot(v.view_id))).convert("RGB"))
                 for v in state.views}
        return {"size": size, "state": state, "window": np.asarray(Image.open(io.BytesIO(png)).convert("RGB")),
                "views": views, "dir": d}
    finally:
        _stop(proc)


def near(img, rgb, tol=40):
    """Pixels within tol of colour rgb in every channel."""
    return (np.abs(img.astype(np.int16) - np.asarray(rgb, dtype=np.int16)) <= tol).all(-1)


def text_rows(img):
    """The runs of rows holding light grey pixels (text) in the image: (first, last) row of each."""
    img = img.astype(np.int16)
    grey = (img.max(-1) - img.min(-1) < 30) & (img.mean(-1) > 110)
    rows = np.flatnonzero(grey.any(1))
    if len(rows) == 0:
        return []
    breaks = np.flatnonzero(np.diff(rows) > 1)
    return [(int(a), int(b)) for a, b in zip(np.r_[rows[0], rows[breaks + 1]], np.r_[rows[breaks], rows[-1]])]


def test_the_views_of_the_default_blueprint(rendered):
    state = rendered["state"]
    assert state.recordings and state.active_recording
    kinds = {v.name: v.view_class for v in state.views}
    assert sorted(kinds.values()) == ["3D", "TimeSeries", "TimeSeries", "TimeSeries", "TimeSeries"], kinds
    assert {name for name, _, _ in VIEWS} <= set(kinds)
    for v in state.views:
        assert v.visible and not [r for r in v.reports if r.severity == "error"], (v.name, v.reports)
    h, w, _ = rendered["window"].shape
    W, H = rendered["size"]
    assert w * H == h * W and w >= W  # the whole window, at its pixels per point
    assert (rendered["dir"] / "window.png").stat().st_size > 0


def test_the_3d_view_shows_the_blade(rendered):
    (img,) = [rendered["views"][v.name] for v in rendered["state"].views if v.view_class == "3D"]
    h, w, _ = img.shape
    assert img.std() > 5, "the 3D view is blank"
    ys, xs = np.nonzero(near(img, BLADE))
    assert len(xs) > 0.2 * w, f"the blade is not drawn ({len(xs)} pixels of its colour)"
    assert xs.max() - xs.min() > 0.15 * w or ys.max() - ys.min() > 0.15 * h  # a blade, not a dot


@pytest.mark.parametrize("name,entity", [v[:2] for v in VIEWS])
def test_each_plot_shows_its_curves_and_y_labels(rendered, name, entity):
    img = rendered["views"][name]
    h, w, _ = img.shape
    assert img.std() > 5, f"{name}: blank"
    for k, _ in enumerate(SCALAR_ENTITIES[entity]):  # a curve across the plot, not the legend's dot only
        n = int(near(img, SERIES_COLORS[k]).sum())
        assert n > 0.5 * w, f"{name}: series {k} has {n} pixels of its colour"
    # the y-axis labels: text at two heights at least in the left strip, above the x-axis labels
    labels = [r for r in text_rows(img[: int(0.94 * h), : int(0.07 * w)]) if r[1] - r[0] >= 3]
    assert len(labels) >= 2, f"{name}: y-axis labels at {labels}"
    # the legend in the lower right corner: a line of text per series of the view; none for a single series
    legend = [r for r in text_rows(img[int(0.6 * h): int(0.94 * h), int(0.6 * w):]) if r[1] - r[0] >= 3]
    n = len(SCALAR_ENTITIES[entity])
    assert len(legend) == (n if n > 1 else 0), f"{name}: legend lines at {legend}"
