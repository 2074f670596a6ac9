"""Read trial data for the musculoskeletal unit: coordinates from an OpenSim motion or
storage file (.mot/.sto, e.g. an inverse-kinematics result) and ExternalLoads (.xml plus
its data file, e.g. ground reaction forces).

Coordinates come back in the model's coordinate order, rotational ones in radians
(OpenSim's ``inDegrees=yes`` files hold degrees; translations are metres either way, as in
``SimbodyEngine::convertDegreesToRadians``). Columns may be named by coordinate or by
OpenSim 4 state path (``/jointset/hip_r/hip_flexion_r/value``). Refused, with the file named:
a column that is not a coordinate, a coordinate the file lacks (OpenSim would silently use
its default value), and degrees in a file that says radians, which OpenSim would read as
radians without complaint. The last is recognised from values a rotational coordinate
cannot take in radians: beyond ±4π, or so far outside the coordinate's range that only
degrees (≈57 times smaller in radians) fit it.

An ExternalForce (OpenSim ``ExternalForce``) takes its force, point and torque columns from
the ExternalLoads data file (``datafile``, relative to the .xml) by identifier *prefix*:
the three columns whose labels start with it, in file order (``Storage::
getColumnIndicesForIdentifier``). Forces and points expressed in a body other than ground
need the model's kinematics over the trial and are not supported.
"""
from __future__ import annotations

import difflib
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from orchestrator.importers.osim_xml import XmlDocument
from orchestrator.table_files import RawTable, read_sto
from units.errors import InputError
from units.musculoskeletal.dynamics import ExternalLoad
from units.musculoskeletal.model import GROUND, MusculoskeletalModel

__all__ = ["MotionError", "read_osim_motion", "read_external_loads"]

#: |q| in rad beyond which a rotational coordinate's column must be in degrees (720°)
MAX_RADIANS = 4.0 * math.pi


class MotionError(InputError):
    """A coordinates file that does not fit the model; the message names the file."""


def read_osim_motion(path: str | Path, model: MusculoskeletalModel
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(time (n,), q (n, n_coordinates)) from a .mot/.sto file, in model coordinate order,
    rotational coordinates in rad and translational in m."""
    path = Path(path)
    raw = read_sto(path)
    names = model.coordinate_names
    by_column = {label: _coordinate_name(label) for label in raw.columns}
    unknown = [label for label, name in by_column.items() if name not in names]
    if unknown:
        raise MotionError(f"{path.name}: {_listing(unknown)} not a coordinate of model "
                          f"{model.name}{_suggest(unknown, names)}")
    column_of: dict[str, str] = {}
    for label, name in by_column.items():
        if name in column_of:
            raise MotionError(f"{path.name}: columns '{column_of[name]}' and '{label}' both "
                              f"hold coordinate {name}")
        column_of[name] = label
    missing = [name for name in names if name not in column_of]
    if missing:
        raise MotionError(f"{path.name}: no column for coordinate"
                          f"{'s' if len(missing) > 1 else ''} {', '.join(missing)} of model "
                          f"{model.name}{_suggest(missing, list(raw.columns))}")
    q = np.column_stack([raw.columns[column_of[name]] for name in names])
    rotational = [j for j, c in enumerate(model.coordinates) if c.kind == "rotational"]
    if raw.in_degrees:
        q[:, rotational] = np.deg2rad(q[:, rotational])
    else:
        _check_radians(path, model, q, rotational, column_of)
    return raw.time.copy(), q


def _coordinate_name(label: str) -> str:
    # OpenSim 4 states files name a coordinate's value /jointset/<joint>/<coordinate>/value
    parts = label.strip("/").split("/")
    if label.startswith("/") and len(parts) >= 2 and parts[-1] == "value":
        return parts[-2]
    return label


def _check_radians(path: Path, model: MusculoskeletalModel, q: np.ndarray,
                   rotational: list[int], column_of: dict[str, str]) -> None:
    for j in rotational:
        coordinate = model.coordinates[j]
        lo, hi = coordinate.range
        width = hi - lo
        values = q[:, j]
        worst = float(values[np.argmax(np.abs(values))])
        in_degrees = np.deg2rad(values)
        far_outside = ((values < lo - width) | (values > hi + width)).any()
        fits_as_degrees = ((in_degrees >= lo - 0.1 * width)
                           & (in_degrees <= hi + 0.1 * width)).all()
        if abs(worst) > MAX_RADIANS or (far_outside and fits_as_degrees):
            raise MotionError(
                f"{path.name}: column '{column_of[coordinate.name]}' reaches {worst:.6g}, "
                f"which cannot be radians for rotational coordinate {coordinate.name} (range "
                f"{lo:.4g} to {hi:.4g} rad) but fits it in degrees; {_degrees_line(path)} "
                f"(set inDegrees=yes if the file holds degrees)")


def _degrees_line(path: Path) -> str:
    lines = path.read_text(encoding="utf-8-sig").replace("\r\n", "\n").split("\n")
    for number, text in enumerate(lines, 1):
        if text.strip() == "endheader":
            break
        if text.strip().startswith("inDegrees"):
            return f"the header says {text.strip()} on line {number}"
    return "the header has no inDegrees line, so OpenSim reads radians"


def _listing(names: list[str]) -> str:
    quoted = ", ".join(f"'{n}'" for n in names)
    return f"column {quoted} is" if len(names) == 1 else f"columns {quoted} are"


def _suggest(names: list[str], candidates: list[str] | tuple[str, ...]) -> str:
    hints = []
    for name in names:
        close = difflib.get_close_matches(name, candidates, n=1)
        if close:
            hints.append(f"'{name}' → '{close[0]}'")
    return f" (did you mean {', '.join(hints)}?)" if hints else ""


def read_external_loads(path: str | Path, model: MusculoskeletalModel) -> list[ExternalLoad]:
    """The enabled ExternalForces of an ExternalLoads .xml file with their data, in ground."""
    path = Path(path)
    doc = XmlDocument(path)
    loads_el = doc.root.find("ExternalLoads")
    if loads_el is None:
        raise doc.error(doc.root, "no <ExternalLoads> element")
    datafile = doc.text(loads_el, "datafile")
    if datafile is None:
        raise doc.error(loads_el, "no <datafile>")
    data = read_sto(path.parent / datafile)
    loads = []
    for el in loads_el.findall("objects/ExternalForce"):
        if doc.flag(el, "isDisabled", False) or not doc.flag(el, "appliesForce", True):
            continue
        loads.append(_external_force(doc, el, data, model))
    return loads


def _external_force(doc: XmlDocument, el: ET.Element, data: RawTable,
                    model: MusculoskeletalModel) -> ExternalLoad:
    body = doc.text(el, "applied_to_body")
    if body not in model.body_names:
        raise doc.error(el, f"applied_to_body {body!r} is not a body of model {model.name}"
                            f"{_suggest([str(body)], model.body_names)}")
    for tag in ("force_expressed_in_body", "point_expressed_in_body"):
        frame = doc.text(el, tag) or GROUND
        if frame != GROUND:
            raise doc.error(el, f"{tag} {frame!r}: only loads expressed in ground are "
                                f"supported")

    def columns(tag: str, required: bool) -> np.ndarray:
        prefix = doc.text(el, tag)
        if prefix is None:
            if required:
                raise doc.error(el, f"no <{tag}>")
            return np.zeros((data.time.size, 3))
        found = [label for label in data.columns if label.startswith(prefix)]
        if len(found) != 3:
            raise doc.error(el, f"{tag} {prefix!r} matches {len(found)} columns of "
                                f"{Path(data.source).name} ({', '.join(found) or 'none'}); "
                                f"OpenSim needs exactly 3")
        return np.column_stack([data.columns[label] for label in found])

    return ExternalLoad(name=el.get("name") or body, body=body, time=data.time,
                        force=columns("force_identifier", True),
                        point=columns("point_identifier", True),
                        torque=columns("torque_identifier", False))

