"""How far two sets of golden recordings differ, channel by channel (a note for a regeneration):

    python tests/golden/compare_goldens.py OLD_DIR NEW_DIR

For every <name>.npz in both folders: per output (blade_sim.model.signals.OUTPUT_NAMES) and modal state (state_names),
the largest |new - old| over the samples relative to the channel's range in the old recording (the replay test's
scale: max(range, 1e-6 max |old|)), the sample it occurs at, and for the states also the move of the start (sample 0)
alone; then the scenario's largest output and state moves.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def scale(ref: np.ndarray) -> np.ndarray:
    return np.maximum(np.ptp(ref, axis=0), np.abs(ref).max(axis=0) * 1e-6) + 1e-300


def moves(old: np.ndarray, new: np.ndarray) -> np.ndarray:
    """|new - old| / range of old, per sample and channel."""
    if old.shape != new.shape:
        raise ValueError(f"shapes differ: {old.shape} vs {new.shape}")
    return np.abs(new - old) / scale(old)


def compare(old_dir: Path, new_dir: Path, out=sys.stdout) -> int:
    from blade_sim.model.signals import OUTPUT_NAMES, state_names

    names = sorted(p.stem for p in Path(old_dir).glob("*.npz") if (Path(new_dir) / p.name).exists())
    if not names:
        print(f"no golden in both {old_dir} and {new_dir}", file=out)
        return 1
    for name in names:
        a, b = np.load(Path(old_dir) / f"{name}.npz"), np.load(Path(new_dir) / f"{name}.npz")
        dt = float(np.abs(a["t"] - b["t"]).max()) if a["t"].shape == b["t"].shape else float("nan")
        print(f"\n== {name}: {len(a['t'])} samples, max |t_new - t_old| = {dt:.3g} s", file=out)
        worst = {}
        for key, labels in (("outputs", OUTPUT_NAMES), ("states", state_names(a["states"].shape[1] // 6))):
            e = moves(a[key], b[key])
            emax = e.max(axis=0)
            print(f"  {key}: channel, max |new - old| / range, at sample, range (old)"
                  + (", start move / range" if key == "states" else ""), file=out)
            for j, n in enumerate(labels):
                line = f"    {n:12s} {emax[j]:10.3e}  @{int(e[:, j].argmax()):3d}  {scale(a[key])[j]:10.4g}"
                if key == "states":
                    line += f"  {e[0, j]:10.3e}"
                print(line, file=out)
            k = int(emax.argmax())
            worst[key] = (labels[k], float(emax[k]))
        print(f"  largest: output {worst['outputs'][0]} {worst['outputs'][1]:.3e}, state {worst['states'][0]} "
              f"{worst['states'][1]:.3e}", file=out)
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__)
        sys.exit(2)
    sys.exit(compare(Path(sys.argv[1]), Path(sys.argv[2])))
