"""One trial of a study as a model of its measured data: the trial's scenario run with a set
of overrides and read on the measured samples, and the comparison the diagnosis makes.

What is compared (the trial's ``compare``):
* ``rest`` (default): the model is compared where the measurement is at rest, one value per
  *rest segment* and channel (the segment's mean). A sample is at rest when, over the
  trailing ``REST_WINDOW``, no compared channel moves more than ``REST_SIGMAS`` of its noise
  (local linear fit); a segment is a run of at least ``REST_MIN_SAMPLES`` such samples.
  The diagnosis solves the knee quasi-statically, which claims nothing about transients: a
  specimen's (or the explicit solver's) dynamic lag and ringing in a ramp are not the misfit
  it looks for (measured: on a laxity protocol the explicit knee differs from the
  quasi-static one by 0.57 mm / 2.3 deg RMS over all samples, by ~0.02 mm / 0.02 deg at rest).
  A segment's noise is σ/√n (its samples' noise averages out) in quadrature with the
  model's resolution (which does not).
* ``all``: every sample, for trials that never rest (a slow passive flexion, compared by
  its ``align`` variable).

``align``: ``time`` (default) or a recorded variable, e.g. ``knee.tf.flexion``: the model's
channels are read at the measured values of that variable (the model's must be monotonic).
``relative`` channels are compared as changes from their first sample.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import h5py
import numpy as np

from units.errors import InputError
from units.quantities import conversion, lookup

from .measured import Measured, read_measured
from .results import package_version
from .scenario import Scenario, load_scenario
from .study import Trial
from .wall_limit import WallClockLimit

REST_WINDOW = 0.2          # s
REST_SIGMAS = 3.0
REST_MIN_SAMPLES = 5
#: the model's resolution by unit: what the quasi-static knee and a settled explicit one
#: disagree by at rest (tests/test_solver_agreement.py: within 0.02 mm / 0.02 deg at the
#: laxity points), kept in quadrature with the noise; forces: 0.5 % of the reading
RESOLUTION = {"m": 2e-5, "rad": np.radians(0.02)}
RELATIVE_RESOLUTION = {"N": 0.005, "N.m": 0.005}
#: the noise of a channel when the data give no estimate: the synthesize defaults
DEFAULT_NOISE = {"m": 3e-5, "rad": np.radians(0.04)}
DEFAULT_RELATIVE_NOISE = {"N": 0.01, "N.m": 0.01}


@dataclass
class Channel:
    trial: str
    name: str                  # instance.variable
    unit: str                  # the model's (SI) unit
    sigma: float               # noise, model unit
    noise_source: str          # given | estimated | default
    resolution: float


@dataclass
class Comparison:
    """The compared values of one trial: per channel the measured values (``y``) and their
    standard deviations (``s``), and where they come from (``x``: time or the align
    variable of each compared value)."""
    y: dict[str, np.ndarray]
    s: dict[str, np.ndarray]
    x: np.ndarray
    segments: list[tuple[int, int]] | None      # sample ranges of the rest segments


#: in every log key: a release's changed model is not read from an older release's log
_VERSION = package_version("kneecosim")


@functools.lru_cache(maxsize=None)
def _file_digest(path: Path, mtime_ns: int) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _digest(path: Path) -> str:
    return _file_digest(path, path.stat().st_mtime_ns)


@dataclass
class TrialModel:
    trial: Trial
    measured: Measured
    channels: list[Channel]
    align: str
    compare: Comparison
    overrides: list[str] = field(default_factory=list)    # the diagnosis's (solver, ...)
    stop_time: float = 0.0
    record: list[tuple[str, str]] = field(default_factory=list)
    #: wall-clock seconds an evaluation may take (None: no limit) and why that many
    time_limit: float | None = None
    time_limit_why: str = ""

    @property
    def name(self) -> str:
        return self.trial.name

    def key(self, overrides: Sequence[str]) -> str:
        """What an evaluation of this trial depends on (its cache key): the scenario file's
        content, not its path, so a log resumes in another checkout or on a cluster's
        worker; and the package's version, so a release's changed model is not read from
        an older log."""
        text = json.dumps({"trial": self.trial.name, "scenario": _digest(self.trial.scenario),
                           "version": _VERSION,
                           "sets": [*self.trial.overrides, *self.overrides, *overrides],
                           "stop": self.stop_time, "record": self.record,
                           "grid": hashlib.sha256(self.grid().tobytes()).hexdigest()})
        return hashlib.sha256(text.encode()).hexdigest()[:24]

    def grid(self) -> np.ndarray:
        if self.align == "time":
            return self.measured.time
        return self.measured.values[self.align]

    def simulate(self, overrides: Sequence[str]) -> dict[str, np.ndarray]:
        """The model's value of each channel at each measured sample (SI)."""
        scenario = load_scenario(self.trial.scenario,
                                 [*self.trial.overrides, *self.overrides, *overrides])
        scenario.stop_time = self.stop_time
        scenario.record = list(self.record)
        scenario.record_every = 1
        for spec in scenario.instances.values():
            if spec.unit is not None:
                spec.backend = "inprocess"
        from .run import build_execution
        limit = ([] if self.time_limit is None
                 else [WallClockLimit(self.time_limit, self.time_limit_why)])
        with tempfile.TemporaryDirectory(prefix="kneecosim-diagnose-") as tmp:
            path = Path(tmp) / "run.h5"
            execution, _ = build_execution(scenario, path, limit)
            execution.run()
            return self.read(path)

    def read(self, results: Path) -> dict[str, np.ndarray]:
        """The channels of a results file (of this trial's scenario) at each measured
        sample."""
        with h5py.File(results, "r") as f:
            t = f["time"][()]
            data = {f"{i}.{v}": f[f"{i}/{v}"][()].astype(float) for i, v in self.record}
        if self.align == "time":
            at, grid = t, self.measured.time
        else:
            at, grid = data[self.align], self.measured.values[self.align]
            order = np.argsort(at, kind="stable")
            if np.any(np.diff(at[order]) <= 0.0) or not (np.all(np.diff(at) > 0)
                                                         or np.all(np.diff(at) < 0)):
                raise InputError(f"trial {self.name}: the model's {self.align} is not "
                                 "monotonic, so it cannot align the channels")
            at = at[order]
            data = {k: v[order] for k, v in data.items()}
        out = {}
        for c in self.channels:
            values = np.interp(grid, at, data[c.name])
            if c.name in self.trial.relative:
                values = values - values[0]
            out[c.name] = values
        return out

    def reduce(self, values: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Per-sample channel values -> the compared values (segment means or samples)."""
        seg = self.compare.segments
        if seg is None:
            return {k: np.asarray(values[k], float) for k in self.compare.y}
        return {k: np.array([np.mean(values[k][a:b]) for a, b in seg]) for k in self.compare.y}

    def in_noise(self, a: dict[str, np.ndarray], b: dict[str, np.ndarray]
                 ) -> dict[str, np.ndarray]:
        """Per channel, the compared values of run ``a`` less those of run ``b``, in noise
        units (two predictions, not data: what would part them on this trial)."""
        ra, rb = self.reduce(a), self.reduce(b)
        return {c.name: (ra[c.name] - rb[c.name]) / self.compare.s[c.name]
                for c in self.channels}


def _estimated_noise(y: np.ndarray) -> float:
    """σ from second differences, robustly (1.4826 MAD; a second difference of white noise
    has variance 6σ²): the signal's own curvature and its steps barely enter."""
    if y.size < 8:
        return 0.0
    d2 = y[2:] - 2.0 * y[1:-1] + y[:-2]
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0))


def _rest_noise(t: np.ndarray, y: np.ndarray, segments: Sequence[tuple[int, int]]) -> float:
    """σ pooled over the rest segments, each about its own straight line (a slow creep is
    not noise)."""
    squares, dof = 0.0, 0
    for a, b in segments:
        if b - a < 4:
            continue
        coef = np.polyfit(t[a:b] - t[a], y[a:b], 1)
        squares += float(np.sum((y[a:b] - np.polyval(coef, t[a:b] - t[a])) ** 2))
        dof += b - a - 2
    return math.sqrt(squares / dof) if dof else 0.0


def _given_noise(text: Any, unit: str, where: str) -> tuple[float, float]:
    """(sigma, relative) from a study's ``noise`` entry: a number in the channel's unit, or
    '0.1 mm', '1 %'."""
    if isinstance(text, (int, float)):
        return float(text), 0.0
    parts = str(text).split()
    try:
        value = float(parts[0])
    except (ValueError, IndexError):
        raise InputError(f"{where}: noise '{text}' is not NUMBER [UNIT] or NUMBER %") from None
    if len(parts) == 1:
        return value, 0.0
    if parts[1] == "%":
        return 0.0, value / 100.0
    factor = conversion(lookup(parts[1]), lookup(unit))
    if factor is None:
        raise InputError(f"{where}: noise unit '{parts[1]}' is not one of '{unit}'")
    return value * factor[0], 0.0


def _rest_segments(t: np.ndarray, ys: Sequence[np.ndarray], sigmas: Sequence[float]
                   ) -> list[tuple[int, int]]:
    rest = np.ones(t.size, bool)
    rest[0] = False
    for y, sigma in zip(ys, sigmas):
        for k in range(t.size):
            a = np.searchsorted(t, t[k] - REST_WINDOW, side="left")
            if k - a + 1 < 3 or t[k] - t[a] < 0.5 * REST_WINDOW:
                rest[k] = False
                continue
            tt = t[a:k + 1] - t[a:k + 1].mean()
            slope = float(np.dot(tt, y[a:k + 1] - y[a:k + 1].mean()) / np.dot(tt, tt))
            if abs(slope) * (t[k] - t[a]) > REST_SIGMAS * sigma:
                rest[k] = False
    segments, k = [], 0
    while k < t.size:
        if rest[k]:
            j = k
            while j < t.size and rest[j]:
                j += 1
            if j - k >= REST_MIN_SAMPLES:
                segments.append((k, j))
            k = j
        else:
            k += 1
    return segments


def compared_noise(channels: Sequence[Channel], segments: Sequence[tuple[int, int]] | None,
                   size: int) -> dict[str, np.ndarray]:
    """Per channel the standard deviation of each of its ``size`` compared values: a rest
    segment's mean (σ/√n, the model's resolution in quadrature), or a sample's where
    ``segments`` is None."""
    if segments is not None:
        n = np.array([b - a for a, b in segments], float)
        return {c.name: np.sqrt(c.sigma ** 2 / n + c.resolution ** 2) for c in channels}
    return {c.name: np.full(size, np.hypot(c.sigma, c.resolution)) for c in channels}


def trial_model(trial: Trial, diagnosis_overrides: Sequence[str] = ()) -> TrialModel:
    """Read and check a trial's measured file against its scenario; InputError naming the
    file, channel or key otherwise. Nothing runs."""
    measured = read_measured(trial.measured)
    scenario: Scenario = load_scenario(trial.scenario, [*trial.overrides,
                                                        *diagnosis_overrides])
    where = f"{trial.measured}"
    names = trial.channels if trial.channels is not None else [
        c for c in measured.channels if c != trial.align]
    problems = []
    for name in [*names, *([] if trial.align == "time" else [trial.align])]:
        if name not in measured.values:
            problems.append(f"{where}: no channel {name} (the file has "
                            f"{', '.join(measured.channels)})")
            continue
        instance, _, variable = name.partition(".")
        info = scenario.variables.get(instance, {}).get(variable)
        if info is None:
            problems.append(f"{where}: channel {name}: the trial's scenario "
                            f"{trial.scenario.name} has no such variable")
            continue
        if conversion(lookup(measured.units[name]), lookup(info.unit or "1")) is None:
            problems.append(f"{where}: channel {name} is in '{measured.units[name]}', the "
                            f"model's in '{info.unit}'")
    for name in trial.relative:
        if name not in names:
            problems.append(f"{where}: 'relative' names {name}, not a compared channel")
    stop = float(trial.stop_time) if trial.stop_time is not None else scenario.stop_time
    if measured.time[-1] > stop + 1e-9 and trial.align == "time":
        problems.append(f"{where}: samples up to t = {measured.time[-1]:g} s, past the "
                        f"trial's stop time {stop:g} s (set stop_time)")
    if problems:
        raise InputError("\n".join(problems))
    channels = []
    for name in names:
        instance, _, variable = name.partition(".")
        unit = scenario.variables[instance][variable].unit or "1"
        y = measured.values[name]
        if name in trial.noise:
            sigma, relative = _given_noise(trial.noise[name], unit, f"{where}: noise of {name}")
            sigma = sigma + relative * float(np.median(np.abs(y)))
            source = "given"
        else:
            sigma, source = _estimated_noise(y), "estimated"
            floor = DEFAULT_NOISE.get(unit, DEFAULT_RELATIVE_NOISE.get(unit, 0.0)
                                      * float(np.median(np.abs(y))))
            if sigma < 0.1 * floor:     # clean data or a signal too coarse to say: defaults
                sigma, source = floor, "default"
        resolution = RESOLUTION.get(unit, RELATIVE_RESOLUTION.get(unit, 0.0)
                                    * float(np.median(np.abs(y))))
        if sigma <= 0.0 and resolution <= 0.0:
            sigma, source = max(1e-12, 1e-3 * float(np.std(y))), "default"
        channels.append(Channel(trial.name, name, unit, sigma, source, resolution))
    y = {c.name: measured.values[c.name] - (measured.values[c.name][0]
                                            if c.name in trial.relative else 0.0)
         for c in channels}
    if trial.compare == "rest":
        segments = _rest_segments(measured.time, [y[c.name] for c in channels],
                                  [c.sigma for c in channels])
        if segments and any(c.noise_source == "estimated" for c in channels):
            # the second-difference estimate takes in the ramps' kinks and a dynamic
            # specimen's ringing; at rest the scatter about each segment's trend is the noise
            for c in channels:
                if c.noise_source == "estimated":
                    c.sigma = max(_rest_noise(measured.time, y[c.name], segments),
                                  0.1 * c.sigma)
            segments = _rest_segments(measured.time, [y[c.name] for c in channels],
                                      [c.sigma for c in channels])
        if not segments:
            raise InputError(f"{where}: the data never rest (no run of "
                             f"{REST_MIN_SAMPLES} samples moving less than {REST_SIGMAS:g} σ "
                             f"in {REST_WINDOW:g} s); give the trial 'compare: all'")
        compare = Comparison(
            {c.name: np.array([np.mean(y[c.name][a:b]) for a, b in segments])
             for c in channels},
            compared_noise(channels, segments, len(segments)),
            np.array([measured.time[b - 1] for a, b in segments]), segments)
    else:
        grid = measured.time if trial.align == "time" else measured.values[trial.align]
        compare = Comparison(y, compared_noise(channels, None, grid.size), grid, None)
    record = sorted({tuple(c.name.split(".", 1)) for c in channels}
                    | ({tuple(trial.align.split(".", 1))} if trial.align != "time" else set()))
    return TrialModel(trial, measured, channels, trial.align, compare,
                      list(diagnosis_overrides), stop, record)


class EvaluationCache:
    """Every model evaluation of a diagnosis, in an HDF5 file, flushed as it arrives: group
    ``<key>`` with attributes ``trial``, ``overrides`` (JSON), ``status``, ``error``,
    ``wall`` and a dataset per channel. A diagnosis restarted on the same folder takes what
    is there instead of running it again."""

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.file = h5py.File(path, "a")
        except OSError as exc:
            raise InputError(f"{path}: cannot open the evaluation log ({exc}); is another "
                             "diagnosis writing it?") from None
        if len(self.file) and "kneecosim_diagnosis_log" not in self.file.attrs:
            self.file.close()
            raise InputError(f"{path}: an HDF5 file that is not a diagnosis log")
        self.file.attrs["kneecosim_diagnosis_log"] = 1
        self.hits = 0

    def get(self, key: str) -> tuple[dict[str, np.ndarray] | None, str, float] | None:
        """(values or None, error, wall s) of a logged evaluation; None if not logged."""
        if key not in self.file:
            return None
        g = self.file[key]
        self.hits += 1
        wall = float(g.attrs["wall"])
        if g.attrs["status"] != "ok":
            return None, str(g.attrs["error"]), wall
        return {name: g[name][()] for name in g}, "", wall

    def put(self, key: str, trial: str, overrides: Sequence[str],
            values: dict[str, np.ndarray] | None, error: str, wall: float) -> None:
        if key in self.file:
            del self.file[key]
        g = self.file.create_group(key)
        g.attrs.update({"trial": trial, "overrides": json.dumps(list(overrides)),
                        "status": "ok" if values is not None else "failed", "error": error,
                        "wall": wall})
        for name, v in (values or {}).items():
            g.create_dataset(name, data=v)
        self.file.flush()

    @property
    def count(self) -> int:
        return len(self.file)

    def close(self) -> None:
        self.file.close()


def evaluate(model: TrialModel, overrides: Sequence[str]
             ) -> tuple[dict[str, np.ndarray] | None, str, float]:
    """One evaluation where it runs (here or on a worker): (values, error, wall s)."""
    start = time.perf_counter()
    try:
        return model.simulate(overrides), "", time.perf_counter() - start
    except Exception as exc:    # a failed run removes a candidate, never the diagnosis
        return None, f"{type(exc).__name__}: {exc}", time.perf_counter() - start
