"""Read an OpenSim 4 model (.osim) into a ``units.musculoskeletal.model.MusculoskeletalModel``.

Proven on gait10dof18musc's ``subject01.osim`` (shared data): 12 bodies, Pin, Weld and
CustomJoint joints (SimmSpline knee translations inside MultiplierFunctions), 18
Millard2012EquilibriumMuscles with PathPoint, ConditionalPathPoint and MovingPathPoint paths.

What is read
------------
* ``gravity``, bodies (``mass``, ``mass_center``, ``inertia``), every PhysicalOffsetFrame
  (in a joint's ``<frames>``, a body's or the model's ``<components>``, nested ones composed)
  resolved to (body, translation, orientation in that body).
* Joints of the types ``units.musculoskeletal.model.JOINT_TYPES``, their coordinates
  (default, default speed, range, clamped, locked; absent properties take OpenSim's
  defaults: 0, 0, [-10, 10], false, false) and, for a CustomJoint, its SpatialTransform.
  A coordinate's kind follows OpenSim's motion type: a CustomJoint coordinate that is the
  argument of a slope-1 LinearFunction on a rotation axis is rotational, on a translation
  axis translational, otherwise coupled (``CustomJoint::constructCoordinates``).
* Functions: Constant, LinearFunction, PolynomialFunction, SimmSpline, NaturalCubicSpline
  (which OpenSim 4 reads as a SimmSpline), PiecewiseLinearFunction,
  PiecewiseConstantFunction, MultiplierFunction.
* Millard2012EquilibriumMuscle: ``appliesForce``, the GeometryPath's points, and
  ``MillardParameters`` with its nested curves, filled by introspecting
  ``dataclasses.fields`` so that every field is the XML property of the same name (each
  curve is the child element ``MillardParameters.CURVES`` names); properties absent from
  the file keep the dataclass defaults. Properties with no field (such as
  ``optimal_force``, which a Muscle ignores) are not read.

Everything else that would change the mechanics is refused with an ``OsimError`` naming the
file, the line and the element: constraints, forces other than Millard muscles, wrap
objects a path uses, joint types and functions not listed above, reversed joints, transform
axes driven by several coordinates, non-empty component sets.
Markers, contact geometry, controllers, probes and display properties are skipped.
"""
from __future__ import annotations

import dataclasses
import math
import typing
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from units.musculoskeletal.functions import (Constant, Function, LinearFunction,
                                             MultiplierFunction, PiecewiseConstantFunction,
                                             PiecewiseLinearFunction, PolynomialFunction,
                                             SimmSpline)
from units.musculoskeletal.kinematics import rotation_xyz
from units.musculoskeletal.model import (GROUND, JOINT_TYPES, AnyPathPoint, Body,
                                         ConditionalPathPoint, Coordinate, Frame, Joint,
                                         MovingPathPoint, Muscle, MusculoskeletalModel,
                                         PathPoint, TransformAxis)
from units.musculoskeletal.muscles import MillardParameters

from .osim_xml import OsimError, XmlDocument, socket_path

__all__ = ["OsimError", "read_osim_model"]

MUSCLE_TYPES = ("Millard2012EquilibriumMuscle",)
_POINT_TYPES = ("PathPoint", "ConditionalPathPoint", "MovingPathPoint")
# Sets whose content cannot change inverse dynamics or muscle paths.
_IGNORED_SETS = ("MarkerSet", "ContactGeometrySet", "ControllerSet", "ProbeSet")
# Joint types whose coordinates are all rotational / all translational.
_ROTATIONAL = ("PinJoint", "UniversalJoint", "GimbalJoint")
_TRANSLATIONAL = ("SliderJoint",)


# ----------------------------------------------------------------------------------------
# The model
# ----------------------------------------------------------------------------------------

def read_osim_model(path: str | Path) -> MusculoskeletalModel:
    """Read an OpenSim 4 .osim file (see the module docstring for what is supported)."""
    path = Path(path)
    doc = XmlDocument(path)
    root = doc.root
    model = root.find("Model")
    if model is None:
        raise doc.error(root, "no <Model> element")
    version = int(root.get("Version", "0") or 0)
    if version < 40000:
        raise doc.error(root, f"OpenSim document version {version}; this importer reads "
                              f"OpenSim 4 files (Version >= 40000)")
    units = doc.text(model, "length_units") or "meters"
    if units not in ("m", "meter", "meters"):
        raise doc.error(model.find("length_units"), f"length units {units!r}; only metres "
                                                    f"are supported")
    _refuse_unsupported(doc, model)
    frames = _Frames(doc, model)
    bodies = tuple(_body(doc, b) for b in model.findall("BodySet/objects/Body"))
    joints = tuple(_joint(doc, j, frames) for j in _objects(doc, model, "JointSet"))
    coordinates = {c.name for joint in joints for c in joint.coordinates}
    muscles = tuple(_muscle(doc, m, frames, coordinates) for m in _objects(doc, model, "ForceSet"))
    gravity = doc.numbers(model, "gravity", 3, (0.0, -9.80665, 0.0))
    return MusculoskeletalModel(name=model.get("name") or path.stem, bodies=bodies,
                                joints=joints, muscles=muscles, gravity=gravity,
                                source=str(path), credits=doc.text(model, "credits") or "")


def _objects(doc: XmlDocument, model: ET.Element, set_tag: str) -> list[ET.Element]:
    return list(model.findall(f"{set_tag}/objects/*"))


def _refuse_unsupported(doc: XmlDocument, model: ET.Element) -> None:
    for el in _objects(doc, model, "ConstraintSet"):
        raise doc.error(el, "constraints are not supported (the model must be an open tree)")
    for el in _objects(doc, model, "ComponentSet"):
        raise doc.error(el, "components in the ComponentSet are not supported")
    for el in model.findall("components/*"):
        if el.tag != "PhysicalOffsetFrame":
            raise doc.error(el, "model components other than PhysicalOffsetFrames are not "
                                "supported")
    for el in _objects(doc, model, "ForceSet"):
        if el.tag not in MUSCLE_TYPES:
            raise doc.error(el, f"force type {el.tag} is not supported (supported: "
                                f"{', '.join(MUSCLE_TYPES)}); it would change the dynamics")
    for el in _objects(doc, model, "JointSet"):
        if el.tag not in JOINT_TYPES:
            raise doc.error(el, f"joint type {el.tag} is not supported (supported: "
                                f"{', '.join(JOINT_TYPES)})")
    known = {"Ground", "BodySet", "JointSet", "ForceSet", "ConstraintSet", "ComponentSet",
             "components", *_IGNORED_SETS}
    for el in model:
        if el.tag.endswith("Set") and el.tag not in known and el.find("objects/*") is not None:
            raise doc.error(el, f"{el.tag} is not supported")


def _body(doc: XmlDocument, el: ET.Element) -> Body:
    return Body(name=el.get("name"), mass=doc.number(el, "mass"),
                mass_center=doc.numbers(el, "mass_center", 3, (0.0, 0.0, 0.0)),
                inertia=doc.numbers(el, "inertia", 6, (0.0,) * 6))


# ----------------------------------------------------------------------------------------
# Frames
# ----------------------------------------------------------------------------------------

class _Frames:
    """Every frame of the model by absolute component path, resolved to a body."""

    def __init__(self, doc: XmlDocument, model: ET.Element) -> None:
        self.doc = doc
        self.bodies = {f"/bodyset/{b.get('name')}": b.get("name")
                       for b in model.findall("BodySet/objects/Body")}
        self.bodies["/ground"] = GROUND
        # absolute path -> (element, parent reference resolved to a path)
        self.offsets: dict[str, tuple[ET.Element, str]] = {}
        for body in model.findall("BodySet/objects/Body"):
            self._collect(body, f"/bodyset/{body.get('name')}", "components")
        ground = model.find("Ground")
        if ground is not None:
            self._collect(ground, "/ground", "components")
        self._collect(model, "", "components")
        for joint in _objects(doc, model, "JointSet"):
            self._collect(joint, f"/jointset/{joint.get('name')}", "frames")

    def _collect(self, el: ET.Element, owner: str, holder: str) -> None:
        for fr in el.findall(f"{holder}/PhysicalOffsetFrame"):
            path = f"{owner}/{fr.get('name')}"
            # a frame's relative socket path starts at the frame itself: ".." is its owner
            parent = self.doc.text(fr, "socket_parent") or ".."
            self.offsets[path] = (fr, socket_path(parent, path))
            self._collect(fr, path, "components")

    def frame(self, ref: str, owner: str, el: ET.Element) -> Frame:
        """The frame at socket path ``ref`` (relative to ``owner``), as body + offset."""
        path = self._lookup(socket_path(ref, owner), el, ref)
        name = path.rsplit("/", 1)[-1]
        chain: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
        while path not in self.bodies:
            if len(chain) > len(self.offsets):
                raise self.doc.error(el, f"frame {ref!r} has a cyclic parent chain")
            fr, parent = self.offsets[path]
            chain.append((self.doc.numbers(fr, "translation", 3, (0.0,) * 3),
                          self.doc.numbers(fr, "orientation", 3, (0.0,) * 3)))
            path = self._lookup(parent, fr, parent)
        body = self.bodies[path]
        if len(chain) <= 1:                # the file's own numbers, not a round trip
            return Frame(name, body, *(chain[0] if chain else ((0.0,) * 3, (0.0,) * 3)))
        R, p = np.eye(3), np.zeros(3)
        for translation, orientation in chain:        # innermost frame first
            R_off = rotation_xyz(np.asarray(orientation))
            R, p = R_off @ R, R_off @ p + np.asarray(translation)
        return Frame(name, body, tuple(p), _xyz_angles(R))

    def _lookup(self, path: str, el: ET.Element, ref: str) -> str:
        if path in self.bodies or path in self.offsets:
            return path
        raise self.doc.error(el, f"frame {ref!r} (resolved to {path}) is not a body or a "
                                 f"PhysicalOffsetFrame of the model")


def _xyz_angles(R: np.ndarray) -> tuple[float, float, float]:
    """Body-fixed X-Y-Z angles of R = Rx(a)·Ry(b)·Rz(c): R[0,2] = sin b,
    R[1,2] = −sin a cos b, R[2,2] = cos a cos b, R[0,1] = −cos b sin c, R[0,0] = cos b cos c.
    At cos b = 0 only a + c (or a − c) is defined; c = 0 then, and a follows from
    R[2,1] = sin a, R[1,1] = cos a."""
    b = math.asin(max(-1.0, min(1.0, R[0, 2])))
    if math.hypot(R[0, 0], R[0, 1]) < 1e-12:
        return (math.atan2(R[2, 1], R[1, 1]), b, 0.0)
    return (math.atan2(-R[1, 2], R[2, 2]), b, math.atan2(-R[0, 1], R[0, 0]))


# ----------------------------------------------------------------------------------------
# Joints and functions
# ----------------------------------------------------------------------------------------

def _joint(doc: XmlDocument, el: ET.Element, frames: _Frames) -> Joint:
    name = el.get("name")
    owner, parent_ref, child_ref = doc.joint_sockets(el)
    if doc.flag(el, "reverse", False):
        raise doc.error(el, "reversed joints are not supported")
    axes = _spatial_transform(doc, el) if el.tag == "CustomJoint" else ()
    coordinate_els = el.findall("coordinates/Coordinate")
    kinds = _coordinate_kinds(el.tag, [c.get("name") for c in coordinate_els], axes)
    coordinates = tuple(_coordinate(doc, c, kind) for c, kind in zip(coordinate_els, kinds))
    if el.tag == "CustomJoint":
        declared = {c.name for c in coordinates}
        for ta in axes:
            if ta.coordinate is not None and ta.coordinate not in declared:
                raise doc.error(el, f"{ta.name} uses coordinate {ta.coordinate!r}, which the "
                                    f"joint does not declare")
    return Joint(name=name, type=el.tag, parent=frames.frame(parent_ref, owner, el),
                 child=frames.frame(child_ref, owner, el), coordinates=coordinates,
                 spatial_transform=axes)


def _coordinate_kinds(joint_type: str, names: list[str],
                      axes: tuple[TransformAxis, ...]) -> list[str]:
    """OpenSim's motion type of each coordinate of a joint."""
    if joint_type in _ROTATIONAL:
        return ["rotational"] * len(names)
    if joint_type in _TRANSLATIONAL:
        return ["translational"] * len(names)
    if joint_type == "PlanarJoint":                 # rz, tx, ty
        return ["rotational", "translational", "translational"][:len(names)]
    kinds = []
    for name in names:
        kind = "coupled"
        for ta in axes:
            f = ta.function
            if ta.coordinate == name and isinstance(f, LinearFunction) and f.slope == 1.0:
                kind = "rotational" if ta.name.startswith("rotation") else "translational"
                break
        kinds.append(kind)
    return kinds


def _coordinate(doc: XmlDocument, el: ET.Element, kind: str) -> Coordinate:
    return Coordinate(name=el.get("name"), kind=kind,
                      default_value=doc.number(el, "default_value", 0.0),
                      default_speed_value=doc.number(el, "default_speed_value", 0.0),
                      range=doc.numbers(el, "range", 2, (-10.0, 10.0)),
                      locked=doc.flag(el, "locked", False),
                      clamped=doc.flag(el, "clamped", False))


_AXIS_NAMES = ("rotation1", "rotation2", "rotation3",
               "translation1", "translation2", "translation3")


def _spatial_transform(doc: XmlDocument, joint: ET.Element) -> tuple[TransformAxis, ...]:
    """A CustomJoint's six axes; an axis the file omits is OpenSim's default (along x, y, z
    for rotation/translation 1, 2, 3, a Constant 0), as ``SpatialTransform`` constructs
    it."""
    given = {ta.get("name"): ta for ta in joint.findall("SpatialTransform/TransformAxis")}
    for name, ta in given.items():
        if name not in _AXIS_NAMES:
            raise doc.error(ta, f"not a SpatialTransform axis (expected one of "
                                f"{', '.join(_AXIS_NAMES)})")
    axes = []
    for k, name in enumerate(_AXIS_NAMES):
        default = tuple(float(i == k % 3) for i in range(3))
        if name in given:
            axes.append(_transform_axis(doc, given[name], default))
        else:
            axes.append(TransformAxis(name, default, Constant(0.0)))
    return tuple(axes)


def _transform_axis(doc: XmlDocument, el: ET.Element, default_axis: tuple) -> TransformAxis:
    names = (doc.text(el, "coordinates") or "").split()
    if len(names) > 1:
        raise doc.error(el, f"a function of {len(names)} coordinates ({', '.join(names)}) is "
                            f"not supported")
    fn_el = next((c for c in el if c.tag not in ("coordinates", "axis")), None)
    if fn_el is None:
        # SpatialTransform::connectToJoint: the coordinate itself, or 0 without one
        function: Function = LinearFunction(1.0, 0.0) if names else Constant(0.0)
    elif fn_el.tag == "function":           # pre-4.0 layout: <function><LinearFunction>
        function = _wrapped_function(doc, fn_el)
    else:
        function = _function(doc, fn_el)
    return TransformAxis(name=el.get("name"), axis=doc.numbers(el, "axis", 3, default_axis),
                         function=function, coordinate=names[0] if names else None)


def _wrapped_function(doc: XmlDocument, wrapper: ET.Element) -> Function:
    """The one function inside a property element such as ``<function>`` or
    ``<x_location>``."""
    inner = list(wrapper)
    if len(inner) != 1:
        raise doc.error(wrapper, f"expected one function element inside, found {len(inner)}")
    return _function(doc, inner[0])


def _function(doc: XmlDocument, el: ET.Element) -> Function:
    """An OpenSim function element (``<SimmSpline>``, ...)."""
    tag = el.tag
    if tag not in _FUNCTION_TAGS:
        raise doc.error(el, f"function type {tag} is not supported (supported: "
                            f"{', '.join(_FUNCTION_TAGS)})")
    if tag == "Constant":
        return Constant(doc.number(el, "value"))
    if tag == "LinearFunction":
        slope, intercept = doc.numbers(el, "coefficients", 2)
        return LinearFunction(slope, intercept)
    if tag == "PolynomialFunction":
        return PolynomialFunction(doc.numbers(el, "coefficients"))
    if tag == "MultiplierFunction":
        inner = el.find("function")
        if inner is None:
            raise doc.error(el, "no <function>")
        return MultiplierFunction(_wrapped_function(doc, inner), doc.number(el, "scale", 1.0))
    x, y = doc.numbers(el, "x"), doc.numbers(el, "y")
    kind = {"SimmSpline": SimmSpline, "NaturalCubicSpline": SimmSpline,
            "PiecewiseLinearFunction": PiecewiseLinearFunction,
            "PiecewiseConstantFunction": PiecewiseConstantFunction}[tag]
    try:
        return kind(x, y)
    except ValueError as exc:
        raise doc.error(el, str(exc)) from None


_FUNCTION_TAGS = ("Constant", "LinearFunction", "PolynomialFunction", "SimmSpline",
                  "NaturalCubicSpline", "PiecewiseLinearFunction", "PiecewiseConstantFunction",
                  "MultiplierFunction")


# ----------------------------------------------------------------------------------------
# Muscles
# ----------------------------------------------------------------------------------------

def _muscle(doc: XmlDocument, el: ET.Element, frames: _Frames, coordinates: set[str]) -> Muscle:
    name = el.get("name")
    owner = f"/forceset/{name}"
    path = el.find("GeometryPath")
    if path is None:
        raise doc.error(el, "no <GeometryPath>")
    for wrap in path.findall("PathWrapSet/objects/*"):
        raise doc.error(wrap, "path wrapping is not supported")
    points = []
    for pt in path.findall("PathPointSet/objects/*"):
        if pt.tag not in _POINT_TYPES:
            raise doc.error(pt, f"path point type {pt.tag} is not supported (supported: "
                                f"{', '.join(_POINT_TYPES)})")
        points.append(_path_point(doc, pt, frames, f"{owner}/geometrypath", coordinates))
    if len(points) < 2:
        raise doc.error(el, f"a path needs at least 2 points, found {len(points)}")
    return Muscle(name=name, type=el.tag, points=tuple(points),
                  mechanics=_dataclass_from_xml(doc, MillardParameters, el),
                  applies_force=doc.flag(el, "appliesForce", True)
                  and not doc.flag(el, "isDisabled", False))


def _path_point(doc: XmlDocument, el: ET.Element, frames: _Frames, owner: str,
                coordinates: set[str]) -> AnyPathPoint:
    ref = doc.text(el, "socket_parent_frame")
    if ref is None:
        raise doc.error(el, "no <socket_parent_frame>")
    frame = frames.frame(ref, f"{owner}/{el.get('name')}", el)

    def coordinate(tag: str, required: bool) -> str | None:
        text = doc.text(el, tag)
        if text is None:
            if required:
                raise doc.error(el, f"no <{tag}>")
            return None
        name = text.rstrip("/").rsplit("/", 1)[-1]
        if name not in coordinates:
            raise doc.error(el.find(tag), f"coordinate {text!r} is not in the model")
        return name

    if el.tag == "MovingPathPoint":
        functions = []
        for axis in "xyz":
            fn = el.find(f"{axis}_location")
            functions.append(Constant(0.0) if fn is None else _wrapped_function(doc, fn))
        return MovingPathPoint(el.get("name"), frame, *functions,
                               x_coordinate=coordinate("socket_x_coordinate", False),
                               y_coordinate=coordinate("socket_y_coordinate", False),
                               z_coordinate=coordinate("socket_z_coordinate", False))
    R = rotation_xyz(np.asarray(frame.orientation))
    location = R @ np.asarray(doc.numbers(el, "location", 3)) + np.asarray(frame.translation)
    if el.tag == "ConditionalPathPoint":
        return ConditionalPathPoint(el.get("name"), frame.body, tuple(location),
                                    coordinate("socket_coordinate", True),
                                    doc.numbers(el, "range", 2))
    return PathPoint(el.get("name"), frame.body, tuple(location))


def _dataclass_from_xml(doc: XmlDocument, cls: type, el: ET.Element) -> Any:
    """``cls`` built from the child elements of ``el`` named like its fields: nested curve
    dataclasses from the child element ``cls.CURVES`` names; fields the XML lacks keep the
    dataclass default."""
    hints = typing.get_type_hints(cls)
    curves = getattr(cls, "CURVES", {})
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        kind = hints[f.name]
        if f.name in curves:
            child = el.find(curves[f.name])
            if child is not None:
                values[f.name] = _dataclass_from_xml(doc, kind, child)
            continue
        text = doc.text(el, f.name)
        if text is None:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise doc.error(el, f"no <{f.name}>")
            continue
        if kind is bool:
            values[f.name] = doc.flag(el, f.name, False)
        else:
            values[f.name] = doc.number(el, f.name)
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise doc.error(el, f"{cls.__name__}: {exc}") from None
