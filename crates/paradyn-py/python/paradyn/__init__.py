"""paradyn from Python: simulate a store dropped under parachutes and design its recovery sequence.

The package is a thin layer over the paradyn Rust crates (the same code as the ``paradyn``
command line): arguments are converted at the boundary, results come back as the CLI's JSON
(as dicts) and NumPy arrays. Quantities are numbers in SI units or unit strings (``"7 m/s"``,
``"45 kN"``), exactly as in scenario files. Long calls release the GIL.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

__all__ = [
    "InputError",
    "ComputationError",
    "Scenario",
    "Flight",
    "MonteCarloPart",
    "MonteCarloResult",
    "load",
    "simulate",
    "min_altitude",
    "latest_opening",
    "optimize",
    "sensitivity",
    "fit",
    "monte_carlo",
    "merge_monte_carlo",
    "batch",
]


class InputError(ValueError):
    """Invalid input (the CLI's exit code 2). ``.path`` names the field, e.g. ``parachutes[1].area``."""

    def __init__(self, message: str, path: Optional[str] = None) -> None:
        super().__init__(message)
        self.path: Optional[str] = path


class ComputationError(RuntimeError):
    """The computation itself failed (the CLI's exit code 1): step collapse, time limit, solver failure."""


from . import _native  # noqa: E402  (the exceptions above must exist first: Rust raises them)

__version__: str = _native.__version__

Quantity = Union[float, int, str]
Scenario = _native.Scenario
ScenarioLike = Union[str, "os.PathLike[str]", Mapping[str, Any], "_native.Scenario"]


def _overrides(set: Optional[Mapping[str, Any]]) -> List[Tuple[str, str]]:
    if set is None:
        return []
    if not isinstance(set, Mapping):
        raise InputError(f"set: expected a dict {{path: value}}, got {type(set).__name__}", "set")
    return [(str(k), json.dumps(v)) for k, v in set.items()]


def load(path_or_dict: ScenarioLike, set: Optional[Mapping[str, Any]] = None) -> Scenario:
    """Read and validate a scenario.

    ``path_or_dict`` is a scenario file's path or the scenario as a dict (the file's JSON).
    ``set`` maps dotted paths to values, as ``paradyn simulate --set PATH=VALUE``
    (``{"parachutes.drag.area": "50 m2", "release.altitude": 400}``). Raises
    :class:`InputError` naming the file and field when the scenario is invalid.
    """
    if isinstance(path_or_dict, _native.Scenario):
        if not set:
            return path_or_dict
        return _native.load(path_or_dict.doc_json(), path_or_dict.label, _overrides(set))
    if isinstance(path_or_dict, Mapping):
        try:
            text = json.dumps(path_or_dict)
        except (TypeError, ValueError) as e:
            raise InputError(f"<dict>: not JSON-serialisable: {e}") from None
        return _native.load(text, "<dict>", _overrides(set))
    if isinstance(path_or_dict, (str, os.PathLike)):
        p = Path(path_or_dict)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as e:
            raise InputError(f"{p}: cannot read the scenario: {e.strerror or e}") from None
        return _native.load(text, str(p), _overrides(set))
    raise InputError(
        f"scenario: expected a path, a dict or a paradyn.Scenario, got {type(path_or_dict).__name__}"
    )


def _scenario(s: ScenarioLike, set: Optional[Mapping[str, Any]] = None) -> Scenario:
    return load(s, set)


class Flight:
    """One flown scenario.

    ``summary`` is the dict of ``paradyn simulate --format json``; ``trajectory`` maps the
    columns of ``trajectory.csv`` to NumPy arrays (``stage`` integer, ``event`` strings).
    """

    def __init__(self, summary: Dict[str, Any], trajectory: Dict[str, np.ndarray]) -> None:
        self.summary: Dict[str, Any] = summary
        self.trajectory: Dict[str, np.ndarray] = trajectory

    def to_pandas(self) -> "Any":
        """The trajectory as a ``pandas.DataFrame`` (needs pandas, which is optional)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Flight.to_pandas() needs pandas: pip install pandas") from None
        return pd.DataFrame(self.trajectory)

    def __repr__(self) -> str:
        i = self.summary.get("impact", {})
        return f"Flight(impact velocity {i.get('velocity', float('nan')):.3f} m/s at t = {i.get('time', float('nan')):.3f} s)"


def simulate(
    scenario: ScenarioLike,
    set: Optional[Mapping[str, Any]] = None,
    output_interval: Optional[Quantity] = None,
    trajectory: bool = True,
) -> Flight:
    """Fly one scenario from release to impact (``paradyn simulate``).

    ``output_interval`` (s, or a unit string) sets the trajectory's row spacing
    (``solver.output_interval``); ``trajectory=False`` skips the trajectory (faster).
    """
    ovr = dict(set or {})
    if output_interval is not None:
        ovr["solver.output_interval"] = output_interval
    sc = _scenario(scenario, ovr or None)
    summary, cols, data, stages, events = _native.simulate(sc, trajectory)
    traj: Dict[str, np.ndarray] = {}
    if trajectory and cols:
        numeric = [c for c in cols if c not in ("stage", "event")]
        a = np.frombuffer(data, dtype="<f8").reshape(-1, len(numeric))
        for j, c in enumerate(numeric):
            traj[c] = a[:, j].copy()
        traj["stage"] = np.asarray(stages, dtype=np.int64)
        traj["event"] = np.asarray(events, dtype=object)
    return Flight(summary, traj)


def _constraints(
    max_impact_velocity: Optional[Quantity],
    max_opening_load: Optional[Mapping[str, Quantity]],
    max_load_factor: Optional[float],
    impact_velocity: Optional[str],
    require_deployments: Optional[bool],
    extra: Optional[Mapping[str, Any]] = None,
) -> str:
    c: Dict[str, Any] = dict(extra or {})
    if max_impact_velocity is not None:
        c["max_impact_velocity"] = max_impact_velocity
    if max_opening_load is not None:
        if not isinstance(max_opening_load, Mapping):
            raise InputError("max_opening_load: expected a dict {parachute: force}", "max_opening_load")
        c["max_opening_load"] = dict(max_opening_load)
    if max_load_factor is not None:
        c["max_load_factor"] = max_load_factor
    if impact_velocity is not None:
        c["impact_velocity"] = impact_velocity
    if require_deployments is not None:
        c["require_deployments"] = require_deployments
    return json.dumps(c)


def _pair(r: Optional[Sequence[Quantity]]) -> Optional[str]:
    return None if r is None else json.dumps(list(r))


def _q(x: Optional[Quantity]) -> Optional[str]:
    return None if x is None else json.dumps(x)


def min_altitude(
    scenario: ScenarioLike,
    max_impact_velocity: Optional[Quantity] = None,
    max_opening_load: Optional[Mapping[str, Quantity]] = None,
    max_load_factor: Optional[float] = None,
    impact_velocity: Optional[str] = None,
    require_deployments: Optional[bool] = None,
    altitude_range: Optional[Tuple[Quantity, Quantity]] = None,
    tolerance: Optional[Quantity] = None,
    constraints: Optional[Mapping[str, Any]] = None,
    set: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Any]:
    """The lowest release height meeting every limit (``design --min-altitude --format json``).

    The limits default to the scenario's ``design`` section; the keyword arguments (or a
    ``constraints`` dict with the section's fields) override them, per parachute for
    ``max_opening_load``. ``result["feasible"]`` is False when no height in range works.
    """
    sc = _scenario(scenario, set)
    cj = _constraints(max_impact_velocity, max_opening_load, max_load_factor, impact_velocity, require_deployments, constraints)
    return json.loads(_native.min_altitude(sc, cj, _pair(altitude_range), _q(tolerance)))


def latest_opening(
    scenario: ScenarioLike,
    event: str,
    max_impact_velocity: Optional[Quantity] = None,
    max_opening_load: Optional[Mapping[str, Quantity]] = None,
    max_load_factor: Optional[float] = None,
    impact_velocity: Optional[str] = None,
    require_deployments: Optional[bool] = None,
    range: Optional[Tuple[Quantity, Quantity]] = None,
    tolerance: Optional[Quantity] = None,
    constraints: Optional[Mapping[str, Any]] = None,
    set: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Any]:
    """The latest trigger time/delay (or lowest trigger height) of ``event`` meeting the limits
    at the scenario's altitude (``design --latest-opening EVENT --format json``)."""
    sc = _scenario(scenario, set)
    cj = _constraints(max_impact_velocity, max_opening_load, max_load_factor, impact_velocity, require_deployments, constraints)
    return json.loads(_native.latest_opening(sc, event, cj, _pair(range), _q(tolerance)))


def optimize(
    scenario: ScenarioLike,
    minimize: str,
    vary: Union[Mapping[str, Tuple[Quantity, Quantity]], Sequence[str]],
    max_impact_velocity: Optional[Quantity] = None,
    max_opening_load: Optional[Mapping[str, Quantity]] = None,
    max_load_factor: Optional[float] = None,
    impact_velocity: Optional[str] = None,
    require_deployments: Optional[bool] = None,
    starts: Optional[int] = None,
    max_iters: Optional[int] = None,
    seed: Optional[int] = None,
    fixed_canopy_mass: bool = False,
    constraints: Optional[Mapping[str, Any]] = None,
    set: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Any]:
    """Optimise the design (``design --optimize --format json``).

    ``minimize``: ``"min-altitude"``, ``"canopy-area"``, ``"impact-velocity"`` or
    ``"opening-load"``; ``vary``: ``{"parachutes.drag.area": ("30 m2", "80 m2"), ...}`` or
    CLI-style strings ``"PATH=LO..HI"``.
    """
    sc = _scenario(scenario, set)
    if isinstance(vary, Mapping):
        specs = [f"{p}={_text(lo)}..{_text(hi)}" for p, (lo, hi) in vary.items()]
    else:
        specs = [str(v) for v in vary]
    cj = _constraints(max_impact_velocity, max_opening_load, max_load_factor, impact_velocity, require_deployments, constraints)
    return json.loads(_native.optimize(sc, minimize, specs, cj, starts, max_iters, seed, fixed_canopy_mass))


def _text(x: Quantity) -> str:
    return x if isinstance(x, str) else repr(float(x))


def sensitivity(
    scenario: ScenarioLike,
    params: Sequence[str],
    max_impact_velocity: Optional[Quantity] = None,
    max_opening_load: Optional[Mapping[str, Quantity]] = None,
    max_load_factor: Optional[float] = None,
    impact_velocity: Optional[str] = None,
    require_deployments: Optional[bool] = None,
    relative_step: Optional[float] = None,
    constraints: Optional[Mapping[str, Any]] = None,
    set: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Any]:
    """Central-difference derivatives of the minimum firing height, impact velocity and largest
    peak opening load with respect to each path of ``params`` (``design --sensitivity``)."""
    if isinstance(params, str):
        params = [params]
    sc = _scenario(scenario, set)
    cj = _constraints(max_impact_velocity, max_opening_load, max_load_factor, impact_velocity, require_deployments, constraints)
    return json.loads(_native.sensitivity(sc, list(params), cj, relative_step))


def fit(records: Union[str, "os.PathLike[str]", Any]) -> Dict[str, Any]:
    """Fit the filling constants A, B, C to wind-tunnel records (``paradyn fit --format json``).

    ``records`` is the CSV file's path or a ``pandas.DataFrame`` with the CSV's columns.
    """
    if isinstance(records, (str, os.PathLike)):
        p = Path(records)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as e:
            raise InputError(f"{p}: cannot open: {e.strerror or e}") from None
        label = str(p)
    elif hasattr(records, "to_csv"):
        text = records.to_csv(index=False)
        label = "<DataFrame>"
    else:
        raise InputError(f"records: expected a CSV path or a pandas DataFrame, got {type(records).__name__}")
    r = json.loads(_native.fit(text, label))
    r = {"file": label, **r}
    return r


@dataclass(frozen=True)
class MonteCarloPart:
    """Samples ``start..end`` of a Monte Carlo: plain data (picklable), merged by
    :func:`merge_monte_carlo`. It carries the study's inputs, so a merge needs nothing else."""

    scenario_json: str
    scenario_label: str
    study_json: str
    limits_json: Optional[str]
    start: int
    end: int
    part_json: str


def _same(a: Any, b: Any) -> bool:
    """Exact equality of results holding NumPy arrays (same dtype, shape and values; NaN
    equals NaN at the same place)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
        )
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return bool(a == b)


class MonteCarloResult(dict):
    """The result of a whole Monte Carlo: a dict with the study's ``summary``, ``findings``,
    ``failed_samples``, ``failure_examples`` and ``tables`` (each table's ``columns`` and
    ``csv`` text, as the batch report writes them), and ``samples``: every sample's landing
    point as NumPy arrays of length ``summary["samples"]``, in sample order:

    - ``sample`` (int64): the sample's index, ``0 .. samples-1``;
    - ``ok`` (bool): the sample flew (its model accepted the drawn values and its flight landed);
    - ``downrange_m``, ``crossrange_m`` (float64): the landing point along the release track
      and to its right (m), as ``Flight.summary["impact"]["downrange"]`` / ``["crossrange"]``;
    - ``east_m``, ``north_m`` (float64): the same point east and north of the release point (m),
      turned by the sample's own release heading (its drawn value when ``release.heading`` is
      dispersed), as ``Flight.summary["impact"]["east"]`` / ``["north"]``.

    Failed samples are NaN in the four coordinates. ``==`` compares everything exactly,
    arrays element by element; the ``samples`` arrays are not JSON (the other keys are).
    """

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Mapping) and _same(self, other)

    def __ne__(self, other: object) -> bool:
        return not self.__eq__(other)

    __hash__ = None  # type: ignore[assignment]


def _landing(columns: Sequence[str], data: bytes) -> Dict[str, np.ndarray]:
    """The per-sample arrays of :class:`MonteCarloResult` from the native buffer (the columns
    one after the other)."""
    a = np.frombuffer(data, dtype="<f8").reshape(len(columns), -1)
    n = a.shape[1]
    out: Dict[str, np.ndarray] = {"sample": np.arange(n, dtype=np.int64), "ok": ~np.isnan(a[0])}
    for c, col in zip(columns, a):
        out[c] = col.astype(np.float64)  # a writable copy in native byte order
    return out


def _study(dispersions: Sequence[Mapping[str, Any]], samples: int, seed: int, min_height: Optional[Mapping[str, Any]], confidence: Optional[float]) -> str:
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise InputError(f"samples: expected a positive integer, got {samples!r}", "samples")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed: expected a non-negative integer, got {seed!r}", "seed")
    st: Dict[str, Any] = {
        "name": "monte-carlo",
        "kind": "monte-carlo",
        "samples": samples,
        "seed": seed,
        "dispersions": [dict(d) for d in dispersions],
    }
    if min_height is not None:
        st["min_height"] = dict(min_height)
    if confidence is not None:
        st["confidence"] = confidence
    return json.dumps(st)


def monte_carlo(
    scenario: ScenarioLike,
    dispersions: Sequence[Mapping[str, Any]],
    samples: int,
    seed: int,
    limits: Optional[Mapping[str, Any]] = None,
    sample_range: Optional[Tuple[int, int]] = None,
    min_height: Optional[Mapping[str, Any]] = None,
    confidence: Optional[float] = None,
) -> Union["MonteCarloResult", MonteCarloPart]:
    """A Monte Carlo of ``samples`` dispersed flights (the batch's ``monte-carlo`` study).

    ``dispersions``: ``[{"path": "store.mass", "distribution": "normal", "sd": "1 %"}, ...]``
    as in a batch file; ``limits``: a ``design``-section dict (default: the scenario's).
    Sample ``i`` draws from its own random stream of ``seed``, so with
    ``sample_range=(a, b)`` only samples ``a..b`` are flown and a :class:`MonteCarloPart` is
    returned — identical to those samples of the whole run; :func:`merge_monte_carlo` of
    parts covering ``0..samples`` returns exactly the whole run's result. Without
    ``sample_range`` a :class:`MonteCarloResult` is returned: the dict of ``summary``,
    ``findings`` and ``tables``, and ``samples``, every sample's landing point (downrange,
    crossrange, east, north, in m) as NumPy arrays — the 2-D footprint.
    Ctrl-C interrupts between chunks of 1000 flights.
    """
    sc = _scenario(scenario)
    study = _study(dispersions, samples, seed, min_height, confidence)
    lj = None if limits is None else json.dumps(dict(limits))
    a, b = (0, samples) if sample_range is None else (int(sample_range[0]), int(sample_range[1]))
    part = MonteCarloPart(sc.doc_json(), sc.label, study, lj, a, b, _native.monte_carlo_part(sc, study, lj, a, b))
    if sample_range is not None:
        return part
    return merge_monte_carlo([part])


def merge_monte_carlo(parts: Iterable[MonteCarloPart]) -> MonteCarloResult:
    """The statistics of the whole Monte Carlo from parts that cover its samples exactly once
    (any order), with every sample's landing point (a :class:`MonteCarloResult`, equal to the
    single run's). Raises :class:`InputError` on gaps, overlaps or parts of another study."""
    parts = list(parts)
    if not parts:
        raise InputError("parts: nothing to merge", "parts")
    if not all(isinstance(p, MonteCarloPart) for p in parts):
        raise InputError("parts: expected paradyn.MonteCarloPart objects", "parts")
    p0 = parts[0]
    sc = _native.load(p0.scenario_json, p0.scenario_label, [])
    text, columns, data = _native.monte_carlo_merge(sc, p0.study_json, p0.limits_json, [p.part_json for p in parts])
    r = MonteCarloResult(json.loads(text))
    r["samples"] = _landing(columns, data)
    return r


def batch(batch_file: Union[str, "os.PathLike[str]"], out: Union[str, "os.PathLike[str]"]) -> Dict[str, Any]:
    """Run a design-review batch like ``paradyn batch BATCH --out OUT`` and return its
    ``summary.json`` as a dict. ``out`` must be new or empty; the files are staged in a
    hidden directory beside it and moved into place only when all are written."""
    import shutil
    import tempfile

    outp = Path(out)
    if outp.exists() and (not outp.is_dir() or any(outp.iterdir())):
        raise InputError(f"out {outp}: must be a new or empty directory", "out")
    files = _native.batch_files(os.fspath(batch_file))
    parent = outp.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{outp.name}.partial-", dir=parent))
    try:
        for name, data in files:
            f = stage / name
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_bytes(data)
        if outp.exists():
            outp.rmdir()
        os.replace(stage, outp)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return json.loads((outp / "summary.json").read_text(encoding="utf-8"))
