"""pytest suite of the Python package: every function, every error class, shard/merge
identity, GIL release, agreement with the CLI, the dask example and the notebook."""
from __future__ import annotations

import csv
import io
import json
import os
import pickle
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import paradyn

ROOT = Path(__file__).resolve().parents[3]
SIRAC = ROOT / "configs" / "sirac.json"
CROSSWIND = ROOT / "configs" / "sirac-crosswind.json"
TUNNEL = ROOT / "tests" / "data" / "drag-chute-tunnel.csv"
DISP = [
    {"path": "store.mass", "distribution": "normal", "sd": "1 %"},
    {"path": "parachutes.drag.filling.c", "distribution": "triangular", "half_width": "10 %"},
    {"path": "sequence.timer1.trigger.time", "distribution": "uniform", "half_width": "20 ms"},
]
LIMITS = {"max_impact_velocity": "7 m/s", "max_opening_load": {"drag": "45 kN"}}


def cli() -> str:
    """The CLI binary built by `cargo test`/`cargo build` (PARADYN_BIN overrides)."""
    if os.environ.get("PARADYN_BIN"):
        return os.environ["PARADYN_BIN"]
    found = [p for p in (ROOT / "target" / "release" / "paradyn", ROOT / "target" / "debug" / "paradyn") if p.is_file()]
    if found:
        return str(max(found, key=lambda p: p.stat().st_mtime))  # the newest build
    pytest.fail("no paradyn binary: run `cargo build` first (scripts/test-all.sh does)")


# --- load -----------------------------------------------------------------------------------

def test_load_path_dict_and_overrides():
    s = paradyn.load(SIRAC)
    assert s.name and s.label == str(SIRAC)
    d = json.loads(SIRAC.read_text())
    s2 = paradyn.load(d, set={"release.altitude": "400 m"})
    assert json.loads(s2.doc_json())["release"]["altitude"] == "400 m"
    assert s2.label == "<dict>"


def test_input_error_names_file_and_field():
    with pytest.raises(paradyn.InputError) as e:
        paradyn.load(SIRAC, set={"parachutes.drag.area": "-5 m2"})
    assert isinstance(e.value, ValueError)
    assert e.value.path == "parachutes[1].area"
    assert str(SIRAC) in str(e.value) and "parachutes[1].area" in str(e.value)
    with pytest.raises(paradyn.InputError, match="cannot read"):
        paradyn.load(ROOT / "no-such-file.json")
    with pytest.raises(paradyn.InputError):
        paradyn.load({"store": {}})
    with pytest.raises(paradyn.InputError, match="expected a path"):
        paradyn.load(42)  # type: ignore[arg-type]


def test_computation_error_is_raised_for_a_failed_flight():
    # A time limit far below the flight's duration: the computation fails (CLI exit 1).
    with pytest.raises(paradyn.ComputationError, match="time limit"):
        paradyn.simulate(SIRAC, set={"solver.max_time": "1 s"})
    assert issubclass(paradyn.ComputationError, RuntimeError)


# --- simulate -------------------------------------------------------------------------------

def test_simulate_summary_trajectory_and_pandas():
    f = paradyn.simulate(SIRAC, output_interval="0.1 s")
    t = f.trajectory
    assert isinstance(t["time_s"], np.ndarray) and t["time_s"].dtype == np.float64
    assert t["time_s"][0] == 0.0
    assert t["time_s"][-1] == pytest.approx(f.summary["impact"]["time"], abs=0.0)
    assert abs(t["h_m"][-1]) < 1e-3
    # 0.1 s rows plus one per event and impact: about half the rows of the 0.05 s default.
    n_default = len(paradyn.simulate(SIRAC).trajectory["time_s"])
    assert len(t["time_s"]) < 0.6 * n_default
    assert set(t) >= {"time_s", "x_m", "h_m", "stage", "event"}
    df = f.to_pandas()
    assert list(df.columns) == list(t)
    assert len(df) == len(t["time_s"])


@pytest.mark.parametrize("config", sorted((ROOT / "configs").glob("*.json")), ids=lambda p: p.name)
def test_simulate_agrees_with_the_cli_json(config):
    if "review" in config.name:
        text = json.loads(config.read_text())
        config = (config.parent / text["scenario"]).resolve()
    out = subprocess.run([cli(), "simulate", str(config), "--format", "json"], capture_output=True, text=True, check=True)
    summary = paradyn.simulate(config, trajectory=False).summary
    assert summary == json.loads(out.stdout)
    # The summary is built as Python objects in Rust, not parsed from the JSON: the same keys
    # in the same order too (json.dumps walks dicts in insertion order).
    assert json.dumps(summary) == json.dumps(json.loads(out.stdout))


# --- designer -------------------------------------------------------------------------------

def test_min_altitude_agrees_with_the_cli():
    r = paradyn.min_altitude(SIRAC, max_impact_velocity="7 m/s", max_opening_load={"drag": "45 kN"})
    out = subprocess.run(
        [cli(), "design", str(SIRAC), "--min-altitude", "--max-impact-velocity", "7 m/s", "--max-opening-load", "drag=45 kN", "--format", "json"],
        capture_output=True, text=True,
    )
    assert out.returncode in (0, 3), out.stderr
    assert r == json.loads(out.stdout)
    # Numbers in SI are the same limits as unit strings.
    assert paradyn.min_altitude(SIRAC, max_impact_velocity=7.0, max_opening_load={"drag": 45000})["min_altitude"] == r["min_altitude"]


def test_design_errors():
    with pytest.raises(paradyn.InputError) as e:
        paradyn.min_altitude(SIRAC, max_opening_load={"nosuch": "1 kN"})
    assert "nosuch" in str(e.value)
    with pytest.raises(paradyn.InputError):
        paradyn.min_altitude(SIRAC, max_impact_velocity="7 kg")
    with pytest.raises(paradyn.InputError, match="no event"):
        paradyn.latest_opening(SIRAC, "nosuch", max_impact_velocity="7 m/s")
    with pytest.raises(paradyn.InputError, match="minimize"):
        paradyn.optimize(SIRAC, "nothing", {"parachutes.drag.area": ("30 m2", "80 m2")})
    with pytest.raises(paradyn.InputError):
        paradyn.sensitivity(SIRAC, ["no.such.path"])


def test_latest_opening():
    r = paradyn.latest_opening(SIRAC, "rocket", max_impact_velocity="7 m/s")
    assert r["event"] == "rocket" and r["feasible"] is True and r["latest"] > 0


def test_optimize_small():
    r = paradyn.optimize(
        SIRAC, "impact-velocity", {"parachutes.drag.area": ("30 m2", "80 m2")},
        max_opening_load={"drag": "45 kN"}, starts=1, max_iters=15,
    )
    assert r["feasible"] is True
    assert r["variables"][0]["optimum"] >= 30 - 1e-9


def test_sensitivity():
    r = paradyn.sensitivity(SIRAC, ["store.mass"], max_impact_velocity="7 m/s")
    assert r["rows"][0]["path"] == "store.mass"
    # Heavier store: faster landing.
    assert r["rows"][0]["d_impact_velocity"] > 0


# --- fit ------------------------------------------------------------------------------------

def test_fit_path_and_dataframe_agree_with_the_cli():
    pd = pytest.importorskip("pandas")
    r = paradyn.fit(TUNNEL)
    out = subprocess.run([cli(), "fit", str(TUNNEL), "--format", "json"], capture_output=True, text=True, check=True)
    assert r == json.loads(out.stdout)
    r2 = paradyn.fit(pd.read_csv(TUNNEL, dtype=str, keep_default_na=False))
    for k in ("a", "b", "c"):
        assert r2[k] == r[k]
    with pytest.raises(paradyn.InputError):
        paradyn.fit(pd.DataFrame({"run": ["x"], "time": ["0"]}))


# --- Monte Carlo ----------------------------------------------------------------------------

def test_shards_merge_to_the_whole_run_exactly():
    whole = paradyn.monte_carlo(SIRAC, DISP, 250, 5, limits=LIMITS)
    parts = [paradyn.monte_carlo(SIRAC, DISP, 250, 5, limits=LIMITS, sample_range=r) for r in [(120, 250), (0, 37), (37, 120)]]
    parts = [pickle.loads(pickle.dumps(p)) for p in parts]
    assert paradyn.merge_monte_carlo(parts) == whole
    assert whole["summary"]["samples"] == 250
    assert "samples" in whole["tables"] and whole["tables"]["samples"]["csv"].count("\n") == 251
    with pytest.raises(paradyn.InputError, match="missing"):
        paradyn.merge_monte_carlo(parts[:2])
    other = paradyn.monte_carlo(SIRAC, DISP, 250, 6, limits=LIMITS, sample_range=(0, 37))
    with pytest.raises(paradyn.InputError, match="another study"):
        paradyn.merge_monte_carlo([parts[0], other, parts[2]])
    with pytest.raises(paradyn.InputError) as e:
        paradyn.monte_carlo(SIRAC, DISP, 250, 5, sample_range=(10, 300))
    assert e.value.path == "sample_range"
    with pytest.raises(paradyn.InputError) as e:
        paradyn.monte_carlo(SIRAC, [{"path": "store.mass", "distribution": "weird"}], 10, 1)
    assert "dispersions" in (e.value.path or "")


def samples_csv(result) -> list:
    """The rows of a result's samples table, parsed by the csv module (exact floats)."""
    return list(csv.DictReader(io.StringIO(result["tables"]["samples"]["csv"])))


LANDING = ("downrange_m", "crossrange_m", "east_m", "north_m")


def test_landing_arrays_shard_merge_identity_and_the_samples_table():
    # In the veering crosswind, with a mass dispersion wide enough that the model rejects some
    # samples (a negative mass), so that failed samples are in the arrays too.
    disp = DISP + [{"path": "release.velocity", "distribution": "uniform", "half_width": "3 m/s"}]
    disp[0] = {"path": "store.mass", "distribution": "normal", "sd": "100 %"}
    whole = paradyn.monte_carlo(CROSSWIND, disp, 300, 3, limits=LIMITS)
    parts = [paradyn.monte_carlo(CROSSWIND, disp, 300, 3, limits=LIMITS, sample_range=r) for r in [(200, 300), (0, 77), (77, 200)]]
    merged = paradyn.merge_monte_carlo([pickle.loads(pickle.dumps(p)) for p in parts])
    assert isinstance(whole, paradyn.MonteCarloResult) and isinstance(whole, dict)
    a, b = whole["samples"], merged["samples"]
    assert set(a) == {"sample", "ok", *LANDING}
    for k in a:
        assert isinstance(a[k], np.ndarray) and len(a[k]) == 300
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k], equal_nan=True), k
    assert merged == whole and not merged != whole
    assert pickle.loads(pickle.dumps(whole)) == whole
    # == sees a difference in one coordinate of one sample.
    changed = paradyn.MonteCarloResult(whole)
    changed["samples"] = {**a, "east_m": a["east_m"].copy()}
    changed["samples"]["east_m"][int(np.argmax(a["ok"]))] += 1e-9
    assert changed != whole
    # The arrays are the samples table's rows: index, status and downrange (range_m).
    rows = samples_csv(whole)
    assert a["sample"].tolist() == [int(r["sample"]) for r in rows] == list(range(300))
    assert a["ok"].tolist() == [r["status"] == "ok" for r in rows]
    failed = ~a["ok"]
    assert 0 < failed.sum() < 300 and failed.sum() == whole["failed_samples"]
    for k in LANDING:
        assert np.isnan(a[k][failed]).all() and np.isfinite(a[k][a["ok"]]).all()
    assert a["downrange_m"][a["ok"]].tolist() == [float(r["range_m"]) for r in rows if r["status"] == "ok"]
    # A 2-D footprint: the crosswind spreads the landings across the track too.
    assert np.ptp(a["crossrange_m"][a["ok"]]) > 1.0
    # east/north is (downrange, crossrange) turned by the release heading (90 deg here):
    # east = x, north = -y; a rotation keeps the distance from the release point.
    ok = a["ok"]
    assert np.allclose(a["east_m"][ok], a["downrange_m"][ok], rtol=0, atol=1e-9)
    assert np.allclose(a["north_m"][ok], -a["crossrange_m"][ok], rtol=0, atol=1e-9)


def test_footprint_of_a_constant_crosswind_without_dispersion_is_the_simulated_point():
    # A wind of 6 m/s from the north across a track heading east. MODEL.md: w_y =
    # -6 sin(0 deg - 90 deg) = +6 m/s, toward the right of the track (+y, south).
    doc = json.loads(SIRAC.read_text())
    doc["release"]["heading"] = "90 deg"
    doc["wind"] = [{"height": "0 m", "speed": "6 m/s", "direction": "0 deg"}]
    mc = paradyn.monte_carlo(doc, [], 7, 1)
    impact = paradyn.simulate(doc, trajectory=False).summary["impact"]
    s = mc["samples"]
    assert s["ok"].all()
    for k, field in zip(LANDING, ("downrange", "crossrange", "east", "north")):
        assert (s[k] == impact[field]).all(), (k, s[k], impact[field])
    # The crossrange velocity relaxes toward w_y without reaching it (d(vy - w_y)/dt is
    # proportional to vy - w_y, which starts at -w_y): 0 < y < w_y * time of flight.
    assert 0 < impact["crossrange"] < 6.0 * impact["time"]
    assert impact["crossrange"] > 10.0
    # One point: every radius about the mean landing point is zero (to rounding).
    fp = mc["summary"]["footprint"]
    assert max(fp["radial_percentiles_m"].values()) < 1e-9
    assert fp["mean_m"] == pytest.approx([impact["downrange"], impact["crossrange"]], abs=1e-9)


def test_east_north_follow_each_samples_dispersed_heading():
    disp = [{"path": "release.heading", "distribution": "normal", "sd": "30 deg"}]
    mc = paradyn.monte_carlo(CROSSWIND, disp, 6, 2)
    rows, s = samples_csv(mc), mc["samples"]
    headings = [float(r["release.heading"]) for r in rows]
    assert len(set(headings)) == 6
    for i, psi in enumerate(headings):
        impact = paradyn.simulate(CROSSWIND, set={"release.heading": f"{psi!r} rad"}, trajectory=False).summary["impact"]
        got = [s[k][i] for k in LANDING]
        assert got == [impact[f] for f in ("downrange", "crossrange", "east", "north")], i


def test_ctrl_c_interrupts_a_monte_carlo():
    # The child says when its imports are done, so that the signal reaches the Monte Carlo
    # (what this test is about) and not the import of paradyn or numpy on a slow machine.
    # A process started in the background by a non-interactive shell (`sh -c 'cmd &'`, as CI
    # runners and nohup'd scripts do) inherits SIGINT *ignored*, and Python then installs no
    # KeyboardInterrupt handler, so the signal would be dropped by the kernel before paradyn
    # sees it (the "hang" once seen here). The child restores Python's own handler, which is
    # what an interactive user has.
    code = (
        "import signal\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "import paradyn, sys\n"
        "print('ready', file=sys.stderr, flush=True)\n"
        f"paradyn.monte_carlo({str(SIRAC)!r}, {DISP!r}, 10_000_000, 1)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
    assert p.stderr.readline().strip() == "ready"
    time.sleep(1.0)
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert "KeyboardInterrupt" in err, err
    assert time.perf_counter() - t0 < 30


def test_two_threads_fly_faster_than_serial():
    """The flights run with the GIL released: two threads finish 2n flights sooner than one
    thread does. Best of three timings of each (the machine may be shared).

    Whatever the machine's speed: each call is a long flight (steps of at most 2 ms, about
    11 000 of them), so the few microseconds of Python around each call, which hold the GIL,
    stay a small part of it however fast the flights get; and n is chosen so that one
    thread's n flights last about 0.1 s (one thread's share of the serial run)."""
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core")
    s = paradyn.load(SIRAC, set={"solver.max_step": "2 ms"})

    def work(n):
        for _ in range(n):
            paradyn.simulate(s, trajectory=False)

    def serial(n):
        t0 = time.perf_counter()
        work(n)
        work(n)
        return time.perf_counter() - t0

    def threaded(n):
        ts = [threading.Thread(target=work, args=(n,)) for _ in range(2)]
        t0 = time.perf_counter()
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        return time.perf_counter() - t0

    work(1)  # warm
    t0 = time.perf_counter()
    work(3)
    per_call = (time.perf_counter() - t0) / 3
    n = min(2000, max(3, round(0.1 / per_call)))
    load = os.getloadavg()[0]
    if load > (os.cpu_count() or 1) - 0.5:
        pytest.skip(f"the machine is busy (load {load:.1f}): no free second core to measure on; "
                    "test_long_calls_release_the_gil checks the release without timing")
    t_serial = min(serial(n) for _ in range(3))
    t_threaded = min(threaded(n) for _ in range(3))
    assert t_threaded < 0.85 * t_serial, (t_threaded, t_serial, n)


def test_long_calls_release_the_gil():
    """While one thread is inside a long Rust call, Python code keeps running in another
    (with the GIL held it could not run at all until the call returned).

    The call must last long enough to tell the two apart whatever the machine's speed: the
    sample count is doubled (at most eight times) until the call takes over 0.3 s. Each sample
    also searches its own minimum firing height (some 16 flights), so that a chunk of 1000
    samples lasts far longer than a tick of 1 ms even on a machine many times faster than
    this one: a call holding the GIL during each chunk would allow at most one tick per chunk."""
    n, elapsed, ticks_during = 100, 0.0, 0
    mh = {"probability": 0.9, "from": "100 m", "to": "1500 m"}
    for _ in range(9):
        done = threading.Event()
        ticks_during = 0

        def long_call():
            # ceil(n/1000) detached calls of at most 1000 samples (the GIL is taken only
            # between them).
            paradyn.monte_carlo(SIRAC, DISP, n, 1, limits=LIMITS, sample_range=(0, n), min_height=mh)
            done.set()

        t = threading.Thread(target=long_call)
        t0 = time.perf_counter()
        t.start()
        time.sleep(0.02)  # let the call enter Rust
        while not done.is_set():
            ticks_during += 1
            time.sleep(0.001)
        t.join()
        elapsed = time.perf_counter() - t0
        if elapsed > 0.3:
            break
        n *= 2
    assert elapsed > 0.3, f"even {n} samples took only {elapsed:.3f} s: too short to tell"
    # About one tick per ms of the call; with the GIL held during each chunk there would be at
    # most one per chunk of 1000 samples.
    chunks = -(-n // 1000)
    assert ticks_during > max(20, 3 * chunks), (ticks_during, chunks, elapsed)


# --- batch ----------------------------------------------------------------------------------

def test_batch_writes_the_report(tmp_path):
    b = tmp_path / "batch.json"
    b.write_text(json.dumps({
        "scenario": str(SIRAC), "limits": LIMITS,
        "studies": [{"name": "flight", "kind": "flight"},
                    {"name": "mc", "kind": "monte-carlo", "samples": 20, "seed": 1, "dispersions": DISP}],
    }))
    s = paradyn.batch(b, tmp_path / "out")
    assert [x["status"] for x in s["studies"]] == ["ok", "ok"]
    assert (tmp_path / "out" / "report.html").is_file()
    out2 = tmp_path / "cli"
    subprocess.run([cli(), "batch", str(b), "--out", str(out2)], check=True, capture_output=True)
    assert (out2 / "data" / "mc-samples.csv").read_text() == (tmp_path / "out" / "data" / "mc-samples.csv").read_text()
    with pytest.raises(paradyn.InputError, match="new or empty"):
        paradyn.batch(b, tmp_path / "out")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


# --- examples -------------------------------------------------------------------------------

def test_dask_local_cluster_shards_equal_single_process():
    pytest.importorskip("dask.distributed")
    sys.path.insert(0, str(ROOT / "examples" / "python"))
    import dask_monte_carlo

    r = dask_monte_carlo.run(samples=400, shards=16)
    assert r["identical"]
    assert r["merged"]["summary"]["samples"] == 400


def test_notebook_runs_headless():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb_path = ROOT / "examples" / "python" / "sirac.ipynb"
    nb = nbformat.read(nb_path, as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(nb_path.parent)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors


def test_benchmark_script_runs_and_reports_the_ratio_and_overhead():
    # A small run: that the script works and says what it measures, not how fast (the README
    # records the measured numbers).
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "python" / "benchmark.py"), "20"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    costs, end = json.JSONDecoder().raw_decode(out.stdout)
    assert costs["ratio_python_over_rust"] > 0 and costs["rust_per_flight_us"] > 0
    assert costs["ratio_python_over_rust"] == pytest.approx(costs["python_simulate_summary_only_us"] / costs["rust_per_flight_us"], rel=1e-2)
    assert costs["python_overhead_us"] == pytest.approx(costs["python_simulate_summary_only_us"] - costs["rust_per_flight_us"], abs=0.2)
    assert isinstance(costs["target_met"], bool)
    rest = out.stdout[end:].strip()
    assert rest.startswith("RocketPy is not installed") or json.loads(rest)["speedup_paradyn_over_rocketpy"] > 0, rest
