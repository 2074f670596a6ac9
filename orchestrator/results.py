"""HDF5 results, written as the run goes so nothing computed is ever lost.

Layout (h5py):
- ``/time`` (s), and ``/<instance>/<variable>`` per recorded variable, each with ``unit``
  and ``description`` attributes; all 1-D, chunked and resizable, same length as ``/time``;
- root attributes: ``scenario`` (the resolved scenario as JSON), ``versions``,
  ``fmu_hashes``, ``git_revision``, ``status`` (running | completed | failed |
  interrupted), ``stopped_at`` (last time written), ``error`` (why it stopped) and, when
  kneecosim itself failed rather than the input, ``traceback``.

Rows are buffered and flushed to disk every ``flush_every`` steps or ``flush_seconds`` of
wall time, whichever comes first, and always when the run ends, however it ends.
"""
from __future__ import annotations

import importlib.metadata
import json
import subprocess
import time as wallclock
import traceback
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from units.errors import InputError

_PACKAGES = ("kneecosim", "numpy", "scipy", "fmpy", "pythonfmu", "h5py")


def package_version(name: str) -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def package_versions() -> dict[str, str]:
    return {name: package_version(name) for name in _PACKAGES}


def git_revision(where: Path | None = None) -> str:
    where = where or Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True,
                             text=True, timeout=5)
        rev = out.stdout.strip()
        if out.returncode != 0 or not rev:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=where, capture_output=True, text=True, timeout=5).stdout
        return rev + ("+dirty" if dirty.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


class Recorder:
    """An observer of an ``Execution`` that writes the chosen variables to HDF5."""

    def __init__(self, path: Path | str, variables: list[tuple[str, str]], *,
                 metadata: dict[str, Any] | None = None, every: int = 1,
                 flush_every: int = 1000, flush_seconds: float = 1.0,
                 pressure: list[tuple[str, str]] = ()) -> None:
        self.path = Path(path)
        self.variables = list(variables)
        # per-face pressure maps (instance, pair): a row of Pa per recorded sample, read from
        # the in-process unit's pressure_map(pair); the face centroids once
        self.pressure = list(pressure)
        self._maps: dict[tuple[str, str], list[np.ndarray]] = {key: [] for key in self.pressure}
        self.metadata = dict(metadata or {})
        self.every = max(1, int(every))
        self.flush_every, self.flush_seconds = flush_every, flush_seconds
        self._rows: list[np.ndarray] = []
        self._times: list[float] = []
        self._file: h5py.File | None = None
        self.written = 0

    # -- observer protocol --------------------------------------------------------------------
    def start(self, execution: Any) -> None:
        for instance, variable in self.variables:
            info = execution.simulators[instance].variables.get(variable)
            if info is not None and info.causality == "output":
                execution.request_outputs(instance, [variable])
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = f = h5py.File(self.path, "w")
        self._create(f, "time", "s", "simulation time")
        for instance, variable in self.variables:
            info = execution.simulators[instance].variables[variable]
            self._create(f, f"{instance}/{variable}", info.unit or "1", info.description)
        for key, value in self.metadata.items():
            f.attrs[key] = value if isinstance(value, str) else json.dumps(value, default=str)
        f.attrs["variables"] = json.dumps([f"{i}/{v}" for i, v in self.variables])
        f.attrs["versions"] = json.dumps(package_versions())
        f.attrs["git_revision"] = git_revision()
        f.attrs["status"] = "running"
        f.attrs["stopped_at"] = float("nan")
        f.attrs["error"] = ""
        f.flush()
        self._last_flush = wallclock.monotonic()

    def observe(self, execution: Any, n: int) -> None:
        if n % self.every:
            return
        self._times.append(execution.time(n))
        self._rows.append(np.fromiter(
            (execution.value(i, v) for i, v in self.variables), float, len(self.variables)))
        for instance, pair in self.pressure:
            centroids, pressure = execution.simulators[instance].unit.pressure_map(pair)
            name = f"{instance}/pressure.{pair}"
            if name not in self._file:
                maps = self._file.create_dataset(
                    name, shape=(0, pressure.size), maxshape=(None, pressure.size),
                    dtype="f4", chunks=(16, pressure.size), compression="gzip")
                maps.attrs["unit"] = "Pa"
                maps.attrs["description"] = (f"contact pressure on each face of the {pair} "
                                             "pair's casting surface, one row per sample")
                where = self._file.create_dataset(f"{name}.centroids", data=centroids)
                where.attrs["unit"] = "m"
                where.attrs["description"] = "face centroids, casting body frame"
            self._maps[instance, pair].append(pressure)
        if len(self._rows) >= self.flush_every or \
                wallclock.monotonic() - self._last_flush > self.flush_seconds:
            self.flush()

    def finish(self, execution: Any, status: str, error: BaseException | None) -> None:
        if self._file is None:
            return
        try:
            self.flush()
            f = self._file
            f.attrs["status"] = status
            f.attrs["stopped_at"] = float(f["time"][-1]) if len(f["time"]) else float("nan")
            f.attrs["error"] = "" if error is None else (
                f"{type(error).__name__}: {error}" if str(error) else type(error).__name__)
            cause = getattr(error, "cause", None) or error  # RunFailed wraps the cause
            if status == "failed" and not isinstance(cause, InputError):
                f.attrs["traceback"] = "".join(traceback.format_exception(cause))
            stats = getattr(execution, "stats", None)
            if stats is not None:
                f.attrs["statistics"] = json.dumps(vars(stats))
        finally:
            self._file.close()
            self._file = None

    # -- writing ------------------------------------------------------------------------------
    @staticmethod
    def _create(f: h5py.File, name: str, unit: str, description: str) -> None:
        ds = f.create_dataset(name, shape=(0,), maxshape=(None,), dtype="f8", chunks=(4096,))
        ds.attrs["unit"] = unit
        ds.attrs["description"] = description or ""

    def flush(self) -> None:
        if self._file is None or not self._rows:
            return
        f, k = self._file, len(self._rows)
        block = np.vstack(self._rows)
        start = f["time"].shape[0]
        f["time"].resize((start + k,))
        f["time"][start:] = self._times
        for j, (instance, variable) in enumerate(self.variables):
            ds = f[f"{instance}/{variable}"]
            ds.resize((start + k,))
            ds[start:] = block[:, j]
        for (instance, pair), rows in self._maps.items():
            maps = f[f"{instance}/pressure.{pair}"]
            maps.resize((start + k, maps.shape[1]))
            maps[start:] = np.vstack(rows)
            rows.clear()
        f.attrs["stopped_at"] = self._times[-1]
        f.flush()
        self.written += k
        self._rows.clear()
        self._times.clear()
        self._last_flush = wallclock.monotonic()


def open_results(path: Path | str, what: str = "results") -> h5py.File:
    """A kneecosim results file opened for reading, or an InputError naming the file and
    what it is instead (absent, not HDF5, HDF5 without a ``time`` dataset)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such {what} file")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise InputError(f"{path}: not a kneecosim {what} file (not HDF5; a results file "
                         "is what 'kneecosim run' writes)") from None
    if "time" not in f:
        f.close()
        raise InputError(f"{path}: not a kneecosim {what} file (HDF5 without a 'time' "
                         "dataset)")
    return f


def read_results(path: Path | str) -> dict[str, Any]:
    """Everything in a results file as numpy arrays: ``{"time": ..., "inst/var": ...,
    "attrs": {...}, "units": {...}}``."""
    out: dict[str, Any] = {"units": {}}
    with open_results(path) as f:
        out["attrs"] = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}

        def visit(name: str, obj: Any) -> None:
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
                out["units"][name] = obj.attrs.get("unit", "1")
        f.visititems(visit)
    return out
