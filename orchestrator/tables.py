"""Time-series input tables for co-simulation scenarios.

A scenario feeds measured or published profiles (knee flexion, joint loads, muscle forces)
into the co-simulation through tables: time mapped to named columns, sampled by the master
at every macro step and fed to unit inputs.

Reading and using a table are two steps:

* a reader of ``table_files`` (``read_csv``, ``read_hdf5``, ``read_sto``, ``read_trc``, or
  ``read_table`` which picks one from the file extension) returns a :class:`RawTable`: the
  numbers, and the units and header the *file* declares;
* :class:`Table` combines a RawTable with the scenario's declarations (units, time unit,
  interpolation, extrapolation) and samples it.

Values stay in the table's declared unit; the master converts units at connections, as it
does between any two units of the co-simulation. Every malformed file raises
:class:`TableError` naming the file and, for text files, the line.
"""
from __future__ import annotations

import difflib
import math
from bisect import bisect_right
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from units.quantities import UnitError, conversion, lookup

from .table_files import RawTable, TableError, listing

INTERPOLATIONS = ("linear", "previous", "nearest", "cubic")
EXTRAPOLATIONS = ("hold", "error")
TIME_UNITS = {"s": 1.0, "ms": 1e-3}



class Table:
    """A RawTable with the scenario's declarations, ready to be sampled every macro step.

    ``units`` declares column units; they complete the file's own (a declared unit that
    contradicts the file's is an error) and a column neither gives is ``"1"``. Time is
    converted to seconds from ``time_unit`` ("s" or "ms"); values are not converted.

    Interpolation: ``linear``; ``previous`` (zero-order hold: the value at the last sample
    at or before t); ``nearest`` (a time exactly halfway goes to the later sample);
    ``cubic`` (scipy CubicSpline with not-a-knot ends, which reproduces any cubic exactly and
    does not force the zero end curvature of a natural spline onto a profile cut mid-motion).
    Every mode returns the file's value exactly at a sample time.

    Extrapolation: ``hold`` (the end values before the first and after the last sample) or
    ``error`` (TableError naming the table and the time). Either way, a time beyond an end
    by at most 1e-9 of the table's time scale counts as the end: macro-step times summed
    step by step overshoot a table that ends exactly at the stop time by a few ulps.
    """

    def __init__(self, raw: RawTable, *, units: Mapping[str, str] | None = None,
                 time_unit: str = "s", interpolation: str = "linear",
                 extrapolation: str = "hold", name: str = "") -> None:
        self.name = name or Path(raw.source).stem or "table"
        self.source = raw.source
        file = Path(raw.source).name
        self._label = f"table '{self.name}' ({file})" if file else f"table '{self.name}'"
        if interpolation not in INTERPOLATIONS:
            raise TableError(f"{self._label}: interpolation '{interpolation}' is not one of "
                             f"{', '.join(INTERPOLATIONS)}")
        if extrapolation not in EXTRAPOLATIONS:
            raise TableError(f"{self._label}: extrapolation '{extrapolation}' is not one of "
                             f"{', '.join(EXTRAPOLATIONS)}")
        self.interpolation = interpolation
        self.extrapolation = extrapolation
        self._names = tuple(raw.columns)
        self._index = {column: j for j, column in enumerate(self._names)}
        self._units = self._resolve_units(raw, dict(units or {}))

        time = raw.time * self._time_scale(raw, time_unit)
        time.setflags(write=False)
        self._time = time
        self._times = time.tolist()  # bisect on a list beats np.searchsorted on one scalar
        self._last = len(self._times) - 1
        self._t0, self._t1 = self._times[0], self._times[-1]
        self._slack = 1e-9 * max(1.0, abs(self._t0), abs(self._t1))
        self._hold = extrapolation == "hold"
        data = np.empty((time.size, len(self._names)))
        for j, column in enumerate(self._names):
            data[:, j] = raw.columns[column]
        data.setflags(write=False)
        self._data = data  # row-major: sample_many gathers from one or two rows
        self._lists: list[list[float] | None] = [None] * len(self._names)
        self._coefficient_lists: list[list[list[float]] | None] = [None] * len(self._names)
        self._selections: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray | None]] = {}

        mode = self._mode = interpolation if self._last > 0 else "previous"  # one sample: constant
        if mode == "cubic":
            self._coefficients = self._spline()
        self._scalar = getattr(self, f"_{mode}")
        self._vector = getattr(self, f"_{mode}_many")

    # ----------------------------------------------------------------- public

    def profile_problems(self, column: str, start: float, stop: float,
                         hold: bool) -> list[str]:
        """Why ``column`` cannot drive a unit input over [start, stop] s: a gap (a missing
        or non-finite value), or a time range shorter than the run unless ``hold`` (the
        scenario asked for the end values to be held)."""
        problems = []
        values = self._data[:, self._column_index(column)]
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            times = ", ".join(f"{self._time[k]:g} s" for k in bad[:3])
            more = f" and {bad.size - 3} more" if bad.size > 3 else ""
            problems.append(f"{self._label}: column '{column}' has a gap (no finite value) "
                            f"at t = {times}{more}")
        if not hold and (self._t0 > start + self._slack or self._t1 < stop - self._slack):
            problems.append(f"{self._label}: covers [{self._t0:g}, {self._t1:g}] s, shorter "
                            f"than the run [{start:g}, {stop:g}] s; extend it, or set "
                            "'extrapolation: hold' to hold its end values")
        return problems

    @property
    def column_names(self) -> tuple[str, ...]:
        return self._names

    @property
    def time(self) -> np.ndarray:
        """Sample times in seconds (read-only)."""
        return self._time

    @property
    def start(self) -> float:
        return self._t0

    @property
    def stop(self) -> float:
        return self._t1

    def unit(self, column: str) -> str:
        """The unit of ``column``'s values: declared, else the file's, else "1"."""
        self._column_index(column)
        return self._units[column]

    def sample(self, column: str, t: float) -> float:
        """The value of ``column`` at time ``t`` in seconds."""
        j = self._index.get(column)
        if j is None:
            raise self._missing(column)
        return self._scalar(j, self._clamp(t))

    def sample_many(self, columns: Sequence[str], t: float) -> np.ndarray:
        """The values of ``columns``, in that order, at time ``t`` in seconds (a new array)."""
        key = tuple(columns)
        selection = self._selections.get(key)
        if selection is None:
            selection = self._select(columns)
            self._selections[key] = selection
        return self._vector(*selection, self._clamp(t))

    def __contains__(self, column: object) -> bool:
        return column in self._index

    def __repr__(self) -> str:
        return (f"Table({self.name!r}, {len(self._names)} columns, {len(self._times)} rows, "
                f"[{self._t0!r}, {self._t1!r}] s, {self.interpolation}, {self.extrapolation})")

    # ----------------------------------------------------------------- declarations

    def _resolve_units(self, raw: RawTable, declared: dict[str, str]) -> dict[str, str]:
        for column in declared:
            self._column_index(column)
        resolved = {}
        for column in self._names:
            from_file, wanted = raw.units.get(column), declared.get(column)
            try:
                if from_file and wanted and not _same_unit(from_file, wanted):
                    raise TableError(f"{self._label}: column '{column}' is in '{from_file}' "
                                     f"according to the file but declared '{wanted}'")
                unit = wanted or from_file or "1"
                definition = lookup(unit)
            except UnitError as exc:
                raise TableError(f"{self._label}: column '{column}': {exc}") from None
            self._check_degrees(raw.in_degrees, column, unit, definition.exponents.get("rad", 0),
                                definition.factor)
            resolved[column] = unit
        return resolved

    def _check_degrees(self, in_degrees: bool | None, column: str, unit: str, rad: int,
                       factor: float) -> None:
        # the file cannot say which columns are angles, but a declared angular unit can
        # contradict its inDegrees flag, and that mistake is a factor of 57
        if in_degrees is None or rad == 0:
            return
        degrees = math.isclose(factor, (math.pi / 180.0) ** rad, rel_tol=1e-9)
        if degrees != in_degrees:
            flag = "yes" if in_degrees else "no"
            raise TableError(f"{self._label}: column '{column}' is declared '{unit}' but the "
                             f"file says inDegrees={flag}")

    def _time_scale(self, raw: RawTable, time_unit: str) -> float:
        if time_unit not in TIME_UNITS:
            hint = (" (a table over percent of a cycle needs the cycle duration: convert its "
                    "time to seconds first)") if time_unit in ("percent", "%") else ""
            raise TableError(f"{self._label}: time_unit '{time_unit}' is not supported; use "
                             f"one of: {', '.join(TIME_UNITS)}{hint}")
        from_file = raw.header.get("time_unit")
        if from_file and from_file != time_unit:
            raise TableError(f"{self._label}: the file gives time in '{from_file}' but the "
                             f"scenario declares time_unit='{time_unit}'")
        return TIME_UNITS[time_unit]

    def _spline(self) -> np.ndarray:
        from scipy.interpolate import CubicSpline  # here: only cubic tables need scipy

        gaps = [c for j, c in enumerate(self._names) if not np.isfinite(self._data[:, j]).all()]
        if gaps:
            raise TableError(f"{self._label}: cubic interpolation needs every value, and "
                             f"these columns have gaps: {listing(gaps)}; use 'linear'")
        spline = CubicSpline(self._time, self._data, axis=0, bc_type="not-a-knot")
        return np.ascontiguousarray(spline.c)  # (4, intervals, columns), highest power first

    # ----------------------------------------------------------------- lookup

    def _column_index(self, column: str) -> int:
        j = self._index.get(column)
        if j is None:
            raise self._missing(column)
        return j

    def _missing(self, column: str) -> TableError:
        close = difflib.get_close_matches(column, self._names, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        return TableError(f"{self._label} has no column '{column}'{hint}; it has: "
                          f"{listing(self._names)}")

    def _clamp(self, t: float) -> float:
        if self._t0 <= t <= self._t1:
            return t
        if t != t:
            raise TableError(f"{self._label}: cannot sample at time nan")
        if self._hold or self._t0 - self._slack <= t <= self._t1 + self._slack:
            return self._t0 if t < self._t0 else self._t1
        raise TableError(f"{self._label}: time {float(t)!r} s is outside the table, which "
                         f"covers [{self._t0!r}, {self._t1!r}] s (extrapolation='error')")

    def _select(self, columns: Sequence[str]) -> tuple[np.ndarray, np.ndarray | None]:
        # the master asks for the same columns every step, so each selection gets its own
        # contiguous copy of values (and spline coefficients): fancy indexing every step
        # would cost more than the interpolation itself
        if isinstance(columns, str):
            raise TypeError("sample_many takes a sequence of column names, not one name")
        picked = np.array([self._column_index(c) for c in columns], dtype=np.intp)
        values = np.ascontiguousarray(self._data[:, picked])
        coefficients = None
        if self._mode == "cubic":
            # (interval, power, column): one interval's 4 x m block is contiguous for np.dot
            coefficients = np.ascontiguousarray(
                self._coefficients[:, :, picked].transpose(1, 0, 2))
        return values, coefficients

    def _column(self, j: int) -> list[float]:
        # built on first use: a results file may hold hundreds of columns, a scenario
        # samples a few, and Python floats make the scalar path several times faster
        values = self._lists[j]
        if values is None:
            values = self._lists[j] = self._data[:, j].tolist()
        return values

    def _coefficient_rows(self, j: int) -> list[list[float]]:
        rows = self._coefficient_lists[j]
        if rows is None:
            rows = self._coefficient_lists[j] = self._coefficients[:, :, j].T.tolist()
        return rows

    # ----------------------------------------------------------------- interpolation

    def _linear(self, j: int, t: float) -> float:
        times = self._times
        k = bisect_right(times, t) - 1
        values = self._column(j)
        t0, y0 = times[k], values[k]
        if t == t0:  # exact at a sample, even one next to a gap (NaN) in a marker track
            return y0
        return y0 + (values[k + 1] - y0) * (t - t0) / (times[k + 1] - t0)

    def _linear_many(self, values: np.ndarray, _: None, t: float) -> np.ndarray:
        times = self._times
        k = bisect_right(times, t) - 1
        if t == times[k]:
            return values[k].copy()
        weight = (t - times[k]) / (times[k + 1] - times[k])
        # one small matrix product costs less than three array operations with a scalar
        return np.dot(np.array((1.0 - weight, weight)), values[k:k + 2])

    def _previous(self, j: int, t: float) -> float:
        return self._column(j)[bisect_right(self._times, t) - 1]

    def _previous_many(self, values: np.ndarray, _: None, t: float) -> np.ndarray:
        return values[bisect_right(self._times, t) - 1].copy()

    def _nearest_index(self, t: float) -> int:
        times = self._times
        k = bisect_right(times, t) - 1
        if k < self._last and times[k + 1] - t <= t - times[k]:
            return k + 1
        return k

    def _nearest(self, j: int, t: float) -> float:
        return self._column(j)[self._nearest_index(t)]

    def _nearest_many(self, values: np.ndarray, _: None, t: float) -> np.ndarray:
        return values[self._nearest_index(t)].copy()

    def _cubic(self, j: int, t: float) -> float:
        times = self._times
        k = bisect_right(times, t) - 1
        if k == self._last:
            return float(self._data[k, j])
        c3, c2, c1, c0 = self._coefficient_rows(j)[k]
        dt = t - times[k]
        return ((c3 * dt + c2) * dt + c1) * dt + c0

    def _cubic_many(self, values: np.ndarray, coefficients: np.ndarray, t: float) -> np.ndarray:
        times = self._times
        k = bisect_right(times, t) - 1
        if k == self._last:
            return values[k].copy()
        dt = t - times[k]
        return np.dot(np.array((dt * dt * dt, dt * dt, dt, 1.0)), coefficients[k])


def _same_unit(a: str, b: str) -> bool:
    """Whether two unit strings name the same unit, spelled alike or not ("N.m", "m.N")."""
    if a == b:
        return True
    factor_offset = conversion(lookup(a), lookup(b))
    return factor_offset is not None and math.isclose(factor_offset[0], 1.0, rel_tol=1e-12) \
        and factor_offset[1] == 0.0
