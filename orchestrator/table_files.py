"""Time-series table files as they are written: the readers of CSV, HDF5, OpenSim storage
(.sto/.mot) and marker (.trc) files, and :class:`RawTable`, the numbers with the units and
header the *file* declares.

``read_table`` picks a reader from the file extension. Every malformed file raises
:class:`TableError` naming the file and, for text files, the line. What a scenario makes of
a RawTable (its declared units, interpolation, extrapolation) is ``tables.Table``.
"""
from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from units.errors import InputError


class TableError(InputError):
    """A table file that cannot be read, a declaration that contradicts it, or a table
    sampled at a column or time it does not hold."""


@dataclass(frozen=True, eq=False)
class RawTable:
    """A table as its file gives it: strictly increasing ``time``, one 1-D array per
    column, the unit the file declares for each column (None where it declares none), the
    file it came from, and the file's header entries (``header["time_unit"]`` where the file
    gives the time column a unit, OpenSim keys such as ``inDegrees`` verbatim).

    Arrays are copied to float64 and made read-only, so a RawTable can be shared."""
    time: np.ndarray
    columns: dict[str, np.ndarray]
    units: dict[str, str | None] = field(default_factory=dict)
    source: str = ""
    header: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = Path(self.source).name or "table"
        time = _read_only(self.time)
        if time.ndim != 1 or time.size == 0:
            raise TableError(f"{where}: time must be a non-empty 1-D array, got shape "
                             f"{time.shape}")
        columns = {}
        for name, values in self.columns.items():
            array = _read_only(values)
            if array.shape != time.shape:
                raise TableError(f"{where}: column '{name}' has shape {array.shape} but time "
                                 f"has {time.shape}")
            columns[name] = array
        strays = [name for name in self.units if name not in columns]
        if strays:
            raise TableError(f"{where}: units given for missing columns: {', '.join(strays)}")
        _check_time(time, where)
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "columns", columns)
        object.__setattr__(self, "units", {name: self.units.get(name) for name in columns})
        object.__setattr__(self, "header", {str(k): str(v) for k, v in self.header.items()})

    @property
    def in_degrees(self) -> bool | None:
        """OpenSim's ``inDegrees`` header flag: True when rotational columns are in degrees,
        False when in radians, None when the file does not say (OpenSim then assumes
        radians). Which columns are rotational the file does not say."""
        flag = self.header.get("inDegrees")
        return None if flag is None else flag.lower() == "yes"


# --------------------------------------------------------------------------- readers


def read_table(path: str | Path, format: str | None = None, **options: Any) -> RawTable:
    """Read a table file with the reader for ``format`` (csv, txt, h5, hdf5, sto, mot,
    trc) or, without it, for the file's extension; ``options`` go to that reader."""
    path = Path(path)
    key = (format or path.suffix.lstrip(".")).lower()
    reader = _READERS.get(key)
    if reader is None:
        known = ", ".join(sorted(_READERS))
        if format:
            raise TableError(f"{path.name}: unknown table format '{format}'; known: {known}")
        raise TableError(f"{path.name}: cannot tell the table format from the extension "
                         f"'{path.suffix}'; pass format= one of: {known}")
    return reader(path, **options)


_UNIT_IN_NAME = re.compile(r"^(?P<name>.*?)\s*\[(?P<unit>[^\[\]]*)\]$")


def read_csv(path: str | Path, *, delimiter: str | None = None,
             time_column: str = "time") -> RawTable:
    """Read a delimited text table: ``#`` comment lines and blank lines anywhere, then a
    header row of column names, each optionally ``name [unit]``, then one row of numbers per
    time. The delimiter (comma, semicolon or tab) is detected unless given. The time column
    is the one named ``time_column`` (case-insensitive), wherever it stands."""
    path = Path(path)
    where = path.name
    numbered, comments = [], []
    for number, text in enumerate(_read_lines(path), 1):
        if text.lstrip().startswith("#"):
            if not numbered:
                comments.append(text.lstrip()[1:].strip())
        elif text.strip():
            numbered.append((number, text))
    if not numbered:
        raise TableError(f"{where}: no header row (the file is empty or only comments)")
    texts = [text for _, text in numbered]
    separator = delimiter if delimiter is not None else _sniff_delimiter(texts[:20])
    reader = csv.reader(texts, delimiter=separator)
    # reader.line_num counts the lines fed to it, which maps back to the file's line numbers
    rows = [(numbered[reader.line_num - 1][0], [cell.strip() for cell in row]) for row in reader]

    header_line, labels = rows[0]
    names, units = [], {}
    for label in _drop_trailing_blanks(labels):
        name, unit = _split_unit(label)
        names.append(name)
        units[name] = unit
    _check_names(names, f"{where} line {header_line}")
    time_index = _find_time_column(names, time_column, f"{where} line {header_line}")
    header = {"comments": "\n".join(comments)} if comments else {}
    time_unit = units.pop(names[time_index])
    if time_unit:
        header["time_unit"] = time_unit
    return _assemble(path, names, time_index, [row for _, row in rows[1:]],
                     [line for line, _ in rows[1:]], units, header, header_line)


def read_sto(path: str | Path) -> RawTable:
    """Read an OpenSim Storage file (.sto or .mot, versions 1 and 2): header lines up to
    ``endheader`` (a name line, ``key=value`` lines such as ``nRows``, ``nColumns``,
    ``inDegrees``, free text), then a row of column labels starting with ``time``, then
    tab or whitespace separated rows. OpenSim files declare no per-column units, so every
    unit is None; ``RawTable.in_degrees`` tells whether rotational columns are in degrees.
    ``nRows`` and ``nColumns``, where given, must match the data: a mismatch usually means a
    truncated or hand-edited file."""
    path = Path(path)
    where = path.name
    lines = _read_lines(path)
    end = next((i for i, text in enumerate(lines) if text.strip() == "endheader"), None)
    if end is None:
        raise TableError(f"{where}: no 'endheader' line; an OpenSim Storage file (.sto, .mot) "
                         f"ends its header with one")
    header = _storage_header(lines[:end], where)
    body = [(number, text) for number, text in enumerate(lines[end + 1:], end + 2)
            if text.strip()]
    if not body:
        raise TableError(f"{where}: no column labels after 'endheader' (line {end + 1})")
    label_line, label_text = body[0]
    names = _drop_trailing_blanks(_split_cells(label_text))
    _check_names(names, f"{where} line {label_line}")
    if names[0].lower() != "time":
        raise TableError(f"{where} line {label_line}: the first column is '{names[0]}'; an "
                         f"OpenSim Storage file starts with 'time'")
    _check_count(header, "nColumns", len(names), where)
    _check_count(header, "nRows", len(body) - 1, where)
    return _assemble(path, names, 0, [_split_cells(text) for _, text in body[1:]],
                     [number for number, _ in body[1:]], {}, header, label_line)


def read_trc(path: str | Path) -> RawTable:
    """Read an OpenSim / Motion Analysis .trc marker file: the ``PathFileType`` line, the
    ``DataRate ... Units ...`` key and value lines, the label row (``Frame#``, ``Time``, one
    name per marker), the ``X1 Y1 Z1 ...`` row, then one row per frame. Columns are named
    ``<marker>.x``, ``<marker>.y``, ``<marker>.z`` in the file's Units; the frame number is
    dropped. An empty cell is a marker that was not seen and reads as NaN."""
    path = Path(path)
    where = path.name
    lines = _read_lines(path) + [""] * 5  # short files fail on content, not on indexing
    if not lines[0].startswith("PathFileType"):
        raise TableError(f"{where} line 1: expected 'PathFileType' (a .trc marker file "
                         f"starts with it)")
    header = {"PathFileType": " ".join(_split_cells(lines[0])[1:]).strip()}
    keys = _drop_trailing_blanks(_split_cells(lines[1]))
    values = _drop_trailing_blanks(_split_cells(lines[2]))
    if len(keys) != len(values):
        raise TableError(f"{where} line 3: {len(values)} values for the {len(keys)} header "
                         f"fields of line 2 ({', '.join(keys)})")
    header.update(zip(keys, values))
    unit = header.get("Units")
    if not unit:
        raise TableError(f"{where} line 2: no 'Units' field; fields: {', '.join(keys)}")

    labels = _split_cells(lines[3])
    if len(labels) < 2 or labels[0].lower() != "frame#" or labels[1].lower() != "time":
        raise TableError(f"{where} line 4: expected the labels 'Frame#' and 'Time' first, "
                         f"got {', '.join(labels[:2]) or 'nothing'}")
    markers = [label for label in labels[2:] if label]
    _check_names(markers, f"{where} line 4")
    axes = [cell for cell in _split_cells(lines[4]) if cell]
    if len(axes) != 3 * len(markers):
        raise TableError(f"{where} line 5: {len(axes)} X/Y/Z labels for {len(markers)} "
                         f"markers; expected {3 * len(markers)}")
    _check_count(header, "NumMarkers", len(markers), where)

    names = ["Frame#", labels[1]] + [f"{m}.{axis}" for m in markers for axis in "xyz"]
    body = [(number, text) for number, text in enumerate(lines[5:], 6) if text.strip()]
    _check_count(header, "NumFrames", len(body), where)
    # the frame number is a counter, not a signal
    return _assemble(path, names, 1, [_split_cells(text) for _, text in body],
                     [number for number, _ in body], {name: unit for name in names[2:]},
                     header, 5, blank=math.nan, skip=0)


def read_hdf5(path: str | Path, *, group: str = "/", columns: Sequence[str] | None = None,
              time: str = "time") -> RawTable:
    """Read a table from an HDF5 group holding a 1-D ``time`` dataset and one 1-D dataset
    per column, each optionally with a ``unit`` attribute: the layout kneecosim writes
    results in (``/time``, ``/<instance>/<variable>``). Columns are named by their path
    relative to ``group`` (``knee/tf.flexion``). Without ``columns`` every numeric 1-D
    dataset as long as ``time`` is read and the others are listed in
    ``header["skipped"]``; with ``columns`` exactly those are read, and any that is missing
    or of the wrong shape is an error."""
    import h5py  # here, not at module level: most scenarios never read HDF5

    path = Path(path)
    where = path.name
    try:
        handle = h5py.File(path, "r")
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise TableError(f"{where}: cannot open as HDF5 ({exc})") from None
    with handle:
        node = handle.get(group)
        if not isinstance(node, h5py.Group):
            raise TableError(f"{where} has no group '{group}'")
        time_set = node.get(time)
        if not isinstance(time_set, h5py.Dataset) or time_set.ndim != 1 or time_set.size == 0:
            raise TableError(f"{where}: group '{group}' has no non-empty 1-D '{time}' dataset")
        times = np.asarray(time_set[()], dtype=np.float64)
        _check_time(times, f"{where} {time_set.name}")
        found = _hdf5_datasets(node, exclude=time_set.name)
        chosen, skipped = _choose_datasets(found, columns, times.size, where, group)
        data = {name: np.asarray(found[name][()], dtype=np.float64) for name in chosen}
        units = {name: _attribute_text(found[name].attrs.get("unit")) for name in chosen}
        header = {key: text for key, value in node.attrs.items()
                  if (text := _attribute_text(value)) is not None}
        time_unit = _attribute_text(time_set.attrs.get("unit"))
    if time_unit:
        header["time_unit"] = time_unit
    if skipped:
        header["skipped"] = ", ".join(skipped)
    if not data:
        raise TableError(f"{where}: group '{group}' has no column datasets besides '{time}'")
    return RawTable(times, data, units, str(path), header)


_READERS: dict[str, Callable[..., RawTable]] = {
    "csv": read_csv, "txt": read_csv, "h5": read_hdf5, "hdf5": read_hdf5,
    "sto": read_sto, "mot": read_sto, "trc": read_trc,
}


# --------------------------------------------------------------------------- reader helpers


def _read_lines(path: Path) -> list[str]:
    try:
        # utf-8-sig: spreadsheet programs start CSV exports with a byte-order mark
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise TableError(f"{path.name}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    # split on newlines only (not str.splitlines) so line numbers match what editors show
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def _sniff_delimiter(lines: list[str]) -> str:
    try:
        return csv.Sniffer().sniff("\n".join(lines), delimiters=",;\t").delimiter
    except csv.Error:
        # the Sniffer gives up on one-column or irregular samples; the header row decides
        return next((d for d in "\t;," if d in lines[0]), ",")


def _split_unit(label: str) -> tuple[str, str | None]:
    match = _UNIT_IN_NAME.match(label)
    if match is None:
        return label, None
    return match["name"], match["unit"].strip() or None


def _split_cells(line: str) -> list[str]:
    # OpenSim writes tab separated cells padded with spaces; older hand-written files use
    # spaces only, which cannot hold empty cells
    if "\t" in line:
        return [cell.strip() for cell in line.split("\t")]
    return line.split()


def _drop_trailing_blanks(cells: list[str]) -> list[str]:
    while cells and not cells[-1]:
        cells.pop()
    return cells


def _check_names(names: Sequence[str], where: str) -> None:
    if not names:
        raise TableError(f"{where}: no column names")
    for position, name in enumerate(names, 1):
        if not name:
            raise TableError(f"{where}: column {position} has no name")
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise TableError(f"{where}: column '{name}' appears twice")
        seen.add(name)


def _find_time_column(names: Sequence[str], wanted: str, where: str) -> int:
    for index, name in enumerate(names):
        if name.lower() == wanted.lower():
            return index
    raise TableError(f"{where}: no '{wanted}' column; columns: {listing(names)}")


def _storage_header(lines: list[str], where: str) -> dict[str, str]:
    header: dict[str, str] = {}
    notes = []
    for number, text in enumerate(lines, 1):
        text = text.strip()  # OpenSim pads some header lines with tabs
        key, equals, value = text.partition("=")
        if equals and key.strip() and value.strip():
            key, value = key.strip(), value.strip()
            if key == "inDegrees" and value.lower() not in ("yes", "no"):
                raise TableError(f"{where} line {number}: inDegrees={value}; expected yes "
                                 f"or no")
            header[key] = value
        elif text and "name" not in header:
            header["name"] = text
        elif text:
            notes.append(text)
    if notes:
        header["notes"] = "\n".join(notes)
    data_type = header.get("DataType", "double")
    if data_type != "double":
        raise TableError(f"{where}: DataType={data_type}; only columns of plain numbers "
                         f"(DataType=double) are supported")
    return header


def _check_count(header: Mapping[str, str], key: str, actual: int, where: str) -> None:
    declared = header.get(key)
    if declared is None:
        return
    try:
        expected = int(float(declared))
    except ValueError:
        raise TableError(f"{where}: header {key}={declared} is not a count") from None
    if expected != actual:
        raise TableError(f"{where}: header says {key}={declared} but the file has {actual}")


def _assemble(path: Path, names: Sequence[str], time_index: int, rows: list[list[str]],
              lines: list[int], units: Mapping[str, str | None], header: dict[str, str],
              header_line: int, *, blank: float | None = None,
              skip: int | None = None) -> RawTable:
    """The RawTable of a text file's data rows (all columns but time and ``skip``), with
    errors located by file line."""
    where = path.name
    if not rows:
        raise TableError(f"{where}: no data rows after the column names (line {header_line})")
    if len(names) < 2:
        raise TableError(f"{where} line {header_line}: no columns besides '{names[time_index]}'")
    data = _numbers(rows, lines, names, where, blank)
    time = data[:, time_index]
    _check_time(time, where, lines)
    columns = {name: data[:, j] for j, name in enumerate(names) if j not in (time_index, skip)}
    return RawTable(time, columns, {name: units.get(name) for name in columns}, str(path), header)


def _numbers(rows: list[list[str]], lines: list[int], names: Sequence[str], where: str,
             blank: float | None) -> np.ndarray:
    width = len(names)
    for row, line in zip(rows, lines):
        if len(row) > width and not any(row[width:]):
            del row[width:]  # trailing delimiters, as spreadsheets and OpenSim write them
        if len(row) != width:
            raise TableError(f"{where} line {line}: {len(row)} values, expected {width} "
                             f"(one per column: {listing(names)})")
    if blank is not None:
        rows = [[cell or repr(blank) for cell in row] for row in rows]
    try:
        # numpy parses strings with float()'s rules, in C: fast for long files
        return np.array(rows, dtype=np.float64).reshape(len(rows), width)
    except ValueError:
        pass
    for row, line in zip(rows, lines):
        for name, cell in zip(names, row):
            try:
                float(cell)
            except ValueError:
                raise TableError(f"{where} line {line}, column '{name}': cannot read "
                                 f"'{cell}' as a number") from None
    raise AssertionError("numpy rejected a cell that float() accepts")  # pragma: no cover


def _check_time(time: np.ndarray, where: str, lines: Sequence[int] | None = None) -> None:
    def row(k: int) -> str:
        return f"line {lines[k]}" if lines is not None else f"index {k}"

    bad = np.flatnonzero(~np.isfinite(time))
    if bad.size:
        raise TableError(f"{where} {row(int(bad[0]))}: time is {float(time[bad[0]])!r}")
    steps = np.flatnonzero(np.diff(time) <= 0)
    if steps.size:
        k = int(steps[0])
        raise TableError(f"{where}: time must increase: {row(k + 1)} has "
                         f"{float(time[k + 1])!r} after {float(time[k])!r}")


def _hdf5_datasets(group: Any, exclude: str) -> dict[str, Any]:
    import h5py

    found: dict[str, Any] = {}

    def visit(name: str, node: Any) -> None:
        if isinstance(node, h5py.Dataset) and node.name != exclude:
            found[name] = node

    group.visititems(visit)
    return found


def _choose_datasets(found: Mapping[str, Any], wanted: Sequence[str] | None, length: int,
                     where: str, group: str) -> tuple[list[str], list[str]]:
    def fits(name: str) -> bool:
        node = found[name]
        return node.ndim == 1 and node.size == length and node.dtype.kind in "biuf"

    if wanted is None:
        chosen = [name for name in found if fits(name)]
        return chosen, [name for name in found if name not in chosen]
    for name in wanted:
        if name not in found:
            raise TableError(f"{where}: group '{group}' has no dataset '{name}'; it has: "
                             f"{listing(list(found))}")
        if not fits(name):
            node = found[name]
            raise TableError(f"{where}: dataset '{name}' has shape {node.shape} and type "
                             f"{node.dtype}; a column is 1-D numbers, {length} like time")
    return list(wanted), []


def _attribute_text(value: Any) -> str | None:
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(()).item()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    if value is None or value == "":
        return None
    return str(value)


def _read_only(values: Any) -> np.ndarray:
    array = np.array(values, dtype=np.float64)
    array.setflags(write=False)
    return array


def listing(names: Iterable[str], limit: int = 40) -> str:
    names = list(names)
    shown = ", ".join(names[:limit])
    return shown if len(names) <= limit else f"{shown}, ... ({len(names)} in all)"
