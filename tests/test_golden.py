"""Scenario replay tests: every standalone scenario re-run through the MCAP recorder, read back, and compared
channel by channel with its golden recording (tests/golden/<name>.npz, made by tests/golden/regenerate.py, which
checks each run against rigid-blade strip theory before writing it).

Tolerance: every output and modal-state channel within 1e-8 of its range over the revolution. The computation is
deterministic; the tolerance leaves room only for floating-point differences between machines and between the
compiled and plain kernels (which agree to 1e-12).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap")

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "golden"))
import regenerate  # noqa: E402

TOL = 1e-8


@pytest.mark.parametrize("name", regenerate.SCENARIOS)
def test_scenario_replays_its_golden_recording(name, tmp_path):
    from viewers.mcap_reader import read_recording
    from viewers.mcap_sink import McapSink

    gold = np.load(HERE / "golden" / f"{name}.npz")
    path = tmp_path / f"{name}.mcap"
    regenerate.run(name, sinks=(McapSink(str(path)),))
    rec = read_recording(path)
    assert rec.complete and rec.info.scenario_name == name
    b = rec.batch
    np.testing.assert_allclose(b.t, gold["t"], rtol=0, atol=1e-12)
    for key in ("outputs", "states"):
        got, ref = getattr(b, key), gold[key]
        assert got.shape == ref.shape, key
        scale = np.maximum(np.ptp(ref, axis=0), np.abs(ref).max(axis=0) * 1e-6) + 1e-300
        err = np.abs(got - ref) / scale
        assert err.max() < TOL, (key, int(np.argmax(err.max(axis=0))), float(err.max()))


def test_goldens_pass_their_independent_checks():
    """The checks the goldens were accepted with still hold for the files as they are."""
    for name in regenerate.SCENARIOS:
        sc, sim, b = regenerate.run(name)
        gold = np.load(HERE / "golden" / f"{name}.npz")
        from blade_sim.sinks import SampleBatch

        g = SampleBatch(t=gold["t"], psi=gold["psi"], outputs=gold["outputs"], states=gold["states"],
                        inputs=gold["inputs"])
        for what, got, ref, ok in regenerate.checks(name, sc, sim, g):
            assert ok, (name, what, got, ref)


def test_cosimulation_scenario_replays_its_golden_recording(cosim_scenario_run):
    """Blade 1 of the rotor co-simulation (BladeSim FMUs, tower and controller FMUs), as its FMU records it: the
    run of regenerate.run_cosim (the scenario for COSIM_STOP), made once in tests/conftest.py."""
    from viewers.mcap_reader import read_recording

    assert regenerate.COSIM_STOP == 1.5  # the fixture's one revolution
    gold = np.load(HERE / "golden" / f"{regenerate.COSIM}.npz")
    rec = read_recording(cosim_scenario_run / f"{regenerate.COSIM}_b1.mcap")
    assert rec.complete
    np.testing.assert_allclose(rec.batch.t, gold["t"], rtol=0, atol=1e-12)
    for key in ("outputs", "states"):
        got, ref = getattr(rec.batch, key), gold[key]
        scale = np.maximum(np.ptp(ref, axis=0), np.abs(ref).max(axis=0) * 1e-6) + 1e-300
        assert (np.abs(got - ref) / scale).max() < TOL, key
    for what, got, ref, ok in regenerate.cosim_checks(rec):
        assert ok, (what, got, ref)
