"""The command line against damaged and hostile input: mutations of the shipped scenario and blade files (types,
ranges, nesting, encodings, sizes, special files, names) run through ``blade_sim.cli.main(argv)`` in one child
process under a memory limit and a time limit per case. Every case ends in exit 2 with one line naming the file
(and the key, for a key's mutation), or runs (exit 0; exit 1 with one line for a run that diverges); none prints a
traceback, hangs, or writes outside its output folder. Interrupted runs are in test_mcap.py and below."""

from __future__ import annotations

import copy
import json
import math
import os
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from blade_sim.scenario import scenario_toml

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "mod0_rated.toml"
BLADE = ROOT / "blade_sim" / "data" / "mod0.toml"
CASE_SECONDS = 60  # per case (a valid mutation runs 0.05 revolutions of the simulation)
MEMORY = 3 * 2**30  # address space of the child (numba and LLVM reserve some 1 GB of it)

# the child: every case through main(argv), with stdout/stderr captured, an alarm and a memory limit
CHILD = r"""
import contextlib, io, json, resource, signal, sys
resource.setrlimit(resource.RLIMIT_AS, ({memory}, {memory}))
from blade_sim.cli import main

class Hang(BaseException):
    pass

def alarm(signum, frame):
    raise Hang()

signal.signal(signal.SIGALRM, alarm)
cases = json.load(open(sys.argv[1]))
with open(sys.argv[2], "w") as out:
    for c in cases:
        err, so = io.StringIO(), io.StringIO()
        signal.alarm({seconds})
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(so):
                try:
                    code = main(c["argv"])
                except SystemExit as e:  # argparse
                    code = e.code
        except Hang:
            code = "hang"
        except BaseException as e:
            import traceback
            code, err = "exception", io.StringIO(traceback.format_exc())
        finally:
            signal.alarm(0)
        out.write(json.dumps(dict(c, code=code, stderr=err.getvalue())) + "\n")
        out.flush()
"""

SPECIAL_VALUES = ("text", True, [1.0, 2.0], {"a": 1}, math.nan, math.inf, -1e300, 1e300, 0, -1, 10**30, 1e-300)


def _scenario_data():
    data = tomllib.loads(SCENARIO.read_text())
    data["simulation"]["initial"] = "rest"  # no periodic start: each valid case runs in a fraction of a second
    data["blade"] = str(BLADE)
    return data


def _blade_data():
    return tomllib.loads(BLADE.read_text())


def _leaves(data, prefix=()):
    for k, v in data.items():
        if isinstance(v, dict):
            yield from _leaves(v, prefix + (k,))
        else:
            yield prefix + (k,), v


def _set(data, path, value):
    d = copy.deepcopy(data)
    t = d
    for k in path[:-1]:
        t = t[k]
    if value is _DELETE:
        del t[path[-1]]
    else:
        t[path[-1]] = value
    return d


_DELETE = object()


def _value_text(v):
    return scenario_toml({"x": v}).split("=", 1)[1].strip()


def cases(tmp: Path):
    """(case id, argv, the key the message must name or None, the file the message must name)."""
    out = []
    d = tmp / "out"
    d.mkdir()
    sc_base, bl_base = _scenario_data(), _blade_data()

    def scenario_case(cid, text, key, raw=None):
        p = tmp / f"{cid}.toml"
        if raw is not None:
            p.write_bytes(raw)
        else:
            p.write_text(text)
        out.append({"id": cid, "argv": ["simulate", str(p), "--revs", "0.05", "--out", str(d / f"{cid}.csv")],
                    "key": key, "file": str(p)})

    for path, _ in _leaves(sc_base):
        if path == ("blade",):
            continue
        for i, v in enumerate(SPECIAL_VALUES):
            text = _scenario_text(sc_base, path, v)
            if text is not None:
                scenario_case(f"sc_{'_'.join(path)}_{i}", text, path[-1])
        scenario_case(f"sc_{'_'.join(path)}_unknown", scenario_toml(_set(sc_base, path[:-1] + ("nonsense",), 1.0))
                      if len(path) > 1 else scenario_toml({**sc_base, "nonsense": 1.0}), "nonsense")
    scenario_case("sc_no_blade", scenario_toml(_set(sc_base, ("blade",), _DELETE)), "blade")
    for i, name in enumerate(("../escaped", "/tmp/abs", "", "a/b/c", "x" * 300, "nul\x00", ".hidden", "-dash")):
        scenario_case(f"sc_name_{i}", scenario_toml({**sc_base, "name": name}), "name")
    base_text = scenario_toml(sc_base)
    scenario_case("sc_latin1", None, None, raw=base_text.replace("Mod-0", "Mod-\u00e9").encode("latin-1"))
    scenario_case("sc_utf16", None, None, raw=base_text.encode("utf-16"))
    scenario_case("sc_garbage", None, None, raw=bytes(range(256)) * 8)
    scenario_case("sc_deep", base_text + "deep = " + "[" * 900 + "]" * 900 + "\n", None)
    scenario_case("sc_date", base_text.replace('name = "mod0_rated"', "name = 1979-05-27"), "name")
    scenario_case("sc_huge", base_text + "# " + "x" * (5 * 2**20) + "\n", None)
    fifo = tmp / "fifo.toml"
    os.mkfifo(fifo)
    for cid, p in (("sc_fifo", fifo), ("sc_dev_zero", Path("/dev/zero")), ("sc_dir", tmp), ("sc_missing", tmp / "no")):
        out.append({"id": cid, "argv": ["simulate", str(p), "--out", str(d / f"{cid}.csv")], "key": None,
                    "file": str(p)})
    # the blade file, through a scenario that names it
    def blade_case(cid, blade_text=None, raw=None, key=None):
        bp = tmp / f"{cid}_blade.toml"
        if raw is not None:
            bp.write_bytes(raw)
        else:
            bp.write_text(blade_text)
        sp = tmp / f"{cid}.toml"
        sp.write_text(scenario_toml({**sc_base, "blade": str(bp)}))
        out.append({"id": cid, "argv": ["simulate", str(sp), "--revs", "0.05", "--out", str(d / f"{cid}.csv")],
                    "key": key, "file": str(bp)})

    st = bl_base["stations"]
    for k in st:
        for i, v in enumerate((-1.0, math.nan, 1e300, 1e-300, "text")):
            vals = list(st[k])
            vals[3] = v
            blade_case(f"bl_{k}_{i}", _blade_text(bl_base, k, vals), key=k)
        blade_case(f"bl_{k}_short", _blade_text(bl_base, k, list(st[k])[:-1]), key=k)
    n = 20000
    fine = {**bl_base, "stations": {k: np.interp(np.linspace(0, st["r"][-1], n), st["r"], st[k]).tolist()
                                    for k in st}}
    blade_case("bl_20000_stations", _blade_text(fine, None, None), key="r")
    for i, (k, v) in enumerate((("length", 1e-300), ("length", 1e300), ("mass", 1e300), ("mass", 1e-300),
                                ("EI_flap", 1e300))):
        uni = {"blade": {"name": "u"}, "uniform": {"length": 10.0, "mass": 10.0, "EI_flap": 1e6, "EI_lag": 1e6,
                                                   "GJ": 1e5, "k_m": 0.2, "chord": 0.5, "twist_deg": 0.0}}
        uni["uniform"][k] = v
        blade_case(f"bl_uniform_{i}", scenario_toml(uni), key=k)
    blade_case("bl_dev_urandom_like", raw=os.urandom(1 << 16))
    # options of the command line
    for i, argv in enumerate((["run", str(SCENARIO), "--revs", v, "--out-dir", str(d / "r")]
                              for v in ("nan", "inf", "-1", "0", "1e9", "1e-9"))):
        out.append({"id": f"revs_{i}", "argv": argv, "key": "--revs", "file": None})
    for i, argv in enumerate((["modes", str(BLADE), "--n-modes", "1000"], ["modes", str(BLADE), "--tol", "1e-300"],
                              ["stability", str(SCENARIO), "--sweep", "V0_over_tip_speed=0.1:0.2:1000000000"],
                              ["stability", str(SCENARIO), "--sweep", "V0_over_tip_speed=0.1:0.2:1e20"],
                              ["run", str(SCENARIO), "--out-dir", str(SCENARIO)],
                              ["simulate", str(SCENARIO), "--out", str(tmp / "missing" / "x.csv")],
                              ["modes", str(BLADE), "--plot", str(tmp / "missing" / "x.png")],
                              ["paper", "--out", str(SCENARIO / "under")])):
        out.append({"id": f"opt_{i}", "argv": argv, "key": None, "file": None})
    return out


def _scenario_text(data, path, v):
    try:
        return scenario_toml(_set(data, path, v))
    except TypeError:  # a dict value inside a table: written as a sub-table by hand
        return None


def _blade_text(data, key, vals):
    d = copy.deepcopy(data)
    if key is not None:
        d["stations"][key] = vals
    lines = ["[blade]"] + [f"{k} = {_value_text(v)}" for k, v in d["blade"].items()] + ["", "[stations]"]
    lines += [f"{k} = {_value_text(v)}" for k, v in d["stations"].items()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fuzz")
    cs = cases(tmp)
    (tmp / "cases.json").write_text(json.dumps(cs))
    script = tmp / "child.py"
    script.write_text(CHILD.format(memory=MEMORY, seconds=CASE_SECONDS))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    r = subprocess.run([sys.executable, str(script), str(tmp / "cases.json"), str(tmp / "results.jsonl")],
                       cwd=str(tmp), env=env, capture_output=True, text=True, timeout=3600)
    assert r.returncode == 0, r.stderr[-3000:]
    res = [json.loads(line) for line in (tmp / "results.jsonl").read_text().splitlines()]
    assert len(res) == len(cs)
    return tmp, res


@pytest.mark.slow
def test_every_mutation_gives_one_line_or_runs(results):
    tmp, res = results
    bad = []
    for c in res:
        lines = [ln for ln in c["stderr"].splitlines() if ln.strip() and not ln.startswith("blade-sim: warning:")
                 and not ln.startswith("usage:") and not ln.startswith("  ")]
        if c["code"] in ("hang", "exception") or "Traceback" in c["stderr"]:
            bad.append((c["id"], c["code"], c["stderr"][-600:]))
        elif c["code"] == 2:
            msg = lines[-1] if lines else ""
            if len(lines) != 1 or (c["file"] and c["file"] not in msg and c["key"] is None) or (
                    c["key"] and c["key"] not in msg):
                bad.append((c["id"], "message", c["stderr"][-600:]))
        elif c["code"] == 1:
            if len(lines) != 1:
                bad.append((c["id"], "message", c["stderr"][-600:]))
        elif c["code"] != 0:
            bad.append((c["id"], c["code"], c["stderr"][-600:]))
    assert not bad, "\n".join(map(str, bad))
    # every mutation that breaks a rule was refused: hostile names, special files, sizes, nesting, encodings
    by_id = {c["id"]: c for c in res}
    for cid in [k for k in by_id if k.startswith(("sc_name_", "sc_fifo", "sc_dev", "sc_dir", "sc_missing", "sc_deep",
                                                 "sc_date", "sc_huge", "sc_latin1", "sc_utf16", "sc_garbage", "revs_",
                                                 "opt_", "bl_20000", "bl_uniform_", "bl_dev"))]:
        assert by_id[cid]["code"] == 2, (cid, by_id[cid]["stderr"][-400:])
    # nothing was written outside the output folder
    assert not (tmp.parent / "escaped_outputs.csv").exists() and not Path("/tmp/abs_outputs.csv").exists()
    written = {p.name for p in tmp.iterdir()}
    assert not any(n.endswith((".mcap", ".rrd")) for n in written)


def test_interrupted_simulate_keeps_a_table_that_ends_where_it_stopped(tmp_path):
    """``simulate`` stopped by SIGINT or SIGTERM at a random moment: exit 130 or 143, one line saying when, the table
    written and complete (its last row the last sample)."""
    from processes import signalled

    rng = np.random.default_rng(11)
    for k, sig in enumerate((signal.SIGINT, signal.SIGTERM, signal.SIGINT, signal.SIGTERM)):
        out = tmp_path / f"t{k}.csv"
        code, stdout, stderr = signalled(["-m", "blade_sim", "simulate", SCENARIO, "--revs", "2000", "--out", out],
                                         tmp_path, (tmp_path / ".mod0_rated.lock").exists, sig,
                                         delay=float(rng.uniform(0.5, 2.5)))
        assert code == 128 + sig, stderr[-2000:]
        assert f"interrupted by {signal.Signals(sig).name} at t = " in stdout
        table = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
        n = int(stdout.split(" samples")[0].rsplit(" ", 1)[-1])
        t_stop = float(stdout.split(" at t = ")[1].split(" s)")[0])
        assert len(table) == n >= 1 and abs(table[-1, 0] - t_stop) < 1e-4  # it ends where the run stopped


@pytest.mark.slow
def test_interrupted_runs_end_every_output_at_the_same_sample(tmp_path):
    """``run`` stopped by SIGINT or SIGTERM at random moments (set-up included): the table, the summary and the
    .mcap end at the same sample, the .mcap complete (read through its summary), the .rrd there."""
    from processes import signalled

    from viewers.mcap_reader import read_recording

    rng = np.random.default_rng(5)
    for k in range(6):
        sig = (signal.SIGINT, signal.SIGTERM)[k % 2]
        out = tmp_path / f"o{k}"
        code, stdout, stderr = signalled(["-m", "blade_sim", "run", SCENARIO, "--revs", "2000", "--out-dir", out],
                                         tmp_path, (out / ".mod0_rated.lock").exists, sig,
                                         delay=float(rng.uniform(0.0, 4.0)))
        assert code == 128 + sig, stderr[-2000:]
        summary = (out / "mod0_rated_summary.txt").read_text()
        n = int(summary.split(" samples")[0].rsplit(" ", 1)[-1])
        table = np.loadtxt(out / "mod0_rated_outputs.csv", delimiter=",", skiprows=1, ndmin=2)
        rec = read_recording(out / "mod0_rated.mcap")
        assert rec.complete and len(rec) == len(table) == n, (k, n, len(table), len(rec))
        assert (out / "mod0_rated.rrd").stat().st_size > 0
        assert not list(out.glob("*.part"))


@pytest.mark.slow
def test_damaged_recordings_give_one_line_through_replay_and_floquet(tmp_path):
    """65 damaged copies of a recording (bits flipped, cut, zeroed blocks, duplicated slices, garbage appended)
    through ``replay`` and ``floquet``: each reads what it can or gives one line, never a traceback."""
    import contextlib
    import io
    import random

    from blade_sim.cli import main
    from blade_sim.scenario import load_scenario
    from blade_sim.simulate import simulate_scenario
    from viewers.mcap_sink import McapSink

    good = tmp_path / "good.mcap"
    simulate_scenario(load_scenario(SCENARIO), duration=4.5, progress=False, sinks=(McapSink(good),))
    src, rng = good.read_bytes(), random.Random(3)
    for k in range(65):
        d = bytearray(src)
        kind = k % 5
        if kind == 0:
            for _ in range(rng.randint(1, 20)):
                i = rng.randrange(len(d))
                d[i] ^= 1 << rng.randrange(8)
        elif kind == 1:
            d = d[:rng.randrange(len(d))]
        elif kind == 2:
            i = rng.randrange(len(d))
            d[i:i + 5000] = bytes(len(d[i:i + 5000]))
        elif kind == 3:
            i = rng.randrange(len(d))
            j = min(len(d), i + rng.randint(1, 3000))
            d = d[:j] + d[i:j] + d[j:]
        else:
            d += rng.randbytes(rng.randint(1, 3000))
        p = tmp_path / f"d{k}.mcap"
        p.write_bytes(bytes(d))
        for argv in (["replay", str(p), "--rrd", str(tmp_path / f"d{k}.rrd")], ["floquet", str(p)]):
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = main(argv)
            lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
            assert code in (0, 1, 2) and "Traceback" not in err.getvalue(), (k, argv[0], err.getvalue()[-500:])
            assert code == 0 or len(lines) == 1, (k, argv[0], lines)
