"""An OpenSim 4 model file as the OpenSim-JAM importer reads it: every PhysicalOffsetFrame
resolved to (body, 4x4 pose in the body frame), every joint with its coordinates and
SpatialTransform, and the body tree between them at the default coordinates.

Joint semantics (Simbody's function-based mobilizer, which CustomJoint builds): the child
offset frame M relative to the parent offset frame F has ``R_FM = R1 R2 R3`` with
``R_i = rot(axis_i, f_i(q))`` (body-fixed, each about the axis of the frame rotated by the
previous ones) and ``p_FM = Σ f_j(q) axis_j`` along the *parent* frame's axes. For DM's
knee_r that is ``R = Rz(-flex) Rx(add) Ry(rot)``, exactly ``units.knee.kinematics``'
Grood & Suntay sequence, so ``tf_coordinates`` of the neutral pose returns DM's own default
knee_flex_r, knee_add_r and knee_rot_r.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from units.knee.kinematics import rotation_x, rotation_y, rotation_z

from .frames import inverse, pose
from .osim_xml import OsimError, XmlDocument, socket_path

__all__ = ["JamError", "TransformAxis", "JamCoordinate", "JamJoint", "JamDocument",
           "xyz_body_fixed"]

_ZERO = (0.0, 0.0, 0.0)


class JamError(OsimError):
    """An .osim file this importer cannot read: the message names file, line and element."""



# ----------------------------------------------------------------------------------------
# Small geometry helpers
# ----------------------------------------------------------------------------------------

def xyz_body_fixed(angles: np.ndarray) -> np.ndarray:
    """The rotation of an OpenSim ``orientation``: body-fixed X-Y-Z, Rx(a) Ry(b) Rz(c)."""
    return rotation_x(angles[0]) @ rotation_y(angles[1]) @ rotation_z(angles[2])


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    # Rodrigues: CustomJoint axes need not be coordinate axes.
    n = np.asarray(axis, dtype=float)
    n = n / np.linalg.norm(n)
    K = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


# ----------------------------------------------------------------------------------------
# Joints
# ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TransformAxis:
    """One of a CustomJoint's six SpatialTransform axes: ``value = f(coordinate)``."""
    name: str                          # rotation1..3, translation1..3
    coordinates: tuple[str, ...]       # usually one name; empty for a Constant
    axis: np.ndarray                   # (3,) in the parent offset frame (see module docstring)
    function: str                      # LinearFunction, Constant, ...
    coefficients: tuple[float, ...]    # Linear: (slope, intercept); Constant: (value,)

    def value(self, q: Mapping[str, float]) -> float:
        """The axis's rotation angle (rad) or translation (m) for coordinate values ``q``."""
        if self.function == "Constant":
            return self.coefficients[0]
        x = q[self.coordinates[0]] if self.coordinates else 0.0
        if self.function == "LinearFunction":
            slope, intercept = self.coefficients
            return slope * x + intercept
        if self.function == "PolynomialFunction":
            # OpenSim lists coefficients from the highest power down.
            return float(np.polyval(self.coefficients, x))
        raise NotImplementedError(
            f"TransformAxis {self.name}: {self.function} is not evaluated by this importer "
            f"(splines would need OpenSim's own interpolant to reproduce its poses)")


@dataclass(frozen=True)
class JamCoordinate:
    name: str
    default: float
    range: tuple[float, float]
    locked: bool
    clamped: bool


@dataclass
class JamJoint:
    """A CustomJoint (or any joint with a SpatialTransform) between two bodies."""
    name: str
    kind: str                          # XML tag: CustomJoint, WeldJoint, ...
    parent_body: str                   # OpenSim body names ("ground" for the ground)
    child_body: str
    parent_offset: np.ndarray          # 4x4: parent offset frame F in the parent body frame
    child_offset: np.ndarray           # 4x4: child offset frame M in the child body frame
    coordinates: dict[str, JamCoordinate] = field(default_factory=dict)
    axes: tuple[TransformAxis, ...] = ()

    def defaults(self) -> dict[str, float]:
        return {name: c.default for name, c in self.coordinates.items()}

    def mobilizer(self, q: Mapping[str, float] | None = None) -> np.ndarray:
        """4x4 pose of M in F for coordinate values ``q`` (defaults where not given)."""
        values = self.defaults()
        values.update(q or {})
        R = np.eye(3)
        p = np.zeros(3)
        for ax in self.axes:
            v = ax.value(values)
            if ax.name.startswith("rotation"):
                R = R @ _axis_rotation(ax.axis, v)      # body-fixed sequence
            else:
                p = p + v * np.asarray(ax.axis, dtype=float) / np.linalg.norm(ax.axis)
        return pose(R, p)

    def child_in_parent(self, q: Mapping[str, float] | None = None) -> np.ndarray:
        """4x4 pose of the child *body* frame in the parent *body* frame."""
        return self.parent_offset @ self.mobilizer(q) @ inverse(self.child_offset)


# ----------------------------------------------------------------------------------------
# The parsed document
# ----------------------------------------------------------------------------------------

class JamDocument(XmlDocument):
    """The parts of an .osim file the importer uses, with frames resolved to bodies."""

    def __init__(self, osim: Path) -> None:
        super().__init__(Path(osim), JamError)
        root = self.root
        version = int(root.get("Version", "0") or 0)
        model = root.find("Model")
        if model is None:
            raise self.error(root, "no <Model> element")
        if version < 40000:
            # 3.x files nest joints inside bodies and have no socket paths.
            raise self.error(root, f"OpenSim document version {version}; this importer "
                                   f"reads OpenSim 4 files (Version >= 40000)")
        self.model = model
        self.name = model.get("name", self.path.stem)
        units = self.text(model, "length_units") or "meters"
        if units not in ("m", "meters", "meter"):
            raise self.error(model.find("length_units"),
                             f"length units {units!r}; only metres are supported")

        self.bodies: dict[str, ET.Element] = {
            b.get("name"): b for b in model.findall("BodySet/objects/Body")}
        # Offset frames: absolute path -> (parent frame path, pose in parent).
        self._offsets: dict[str, tuple[str, np.ndarray]] = {}
        self._base: dict[str, str] = {"/ground": "ground"}
        for name in self.bodies:
            self._base[f"/bodyset/{name}"] = name
        for name, body in self.bodies.items():
            self._collect_frames(body, f"/bodyset/{name}")
        ground = model.find("Ground")
        if ground is not None:
            self._collect_frames(ground, "/ground")
        self._collect_frames(model, "")
        self.joints: dict[str, JamJoint] = {}
        for joint in model.findall("JointSet/objects/*"):
            jname = joint.get("name")
            for fr in joint.findall("frames/PhysicalOffsetFrame"):
                self._add_offset(fr, f"/jointset/{jname}")
        for joint in model.findall("JointSet/objects/*"):
            self.joints[joint.get("name")] = self._joint(joint)
        self._parent: dict[str, JamJoint] = {j.child_body: j for j in self.joints.values()}

    def vector(self, el: ET.Element, tag: str, default: tuple[float, ...] | None = None
               ) -> np.ndarray:
        """Three numbers of ``<tag>``, as an array."""
        return np.array(self.numbers(el, tag, 3, default))

    # -- frames --------------------------------------------------------------------------
    def _collect_frames(self, el: ET.Element, owner: str) -> None:
        for fr in el.findall("components/PhysicalOffsetFrame"):
            path = self._add_offset(fr, owner)
            self._collect_frames(fr, path)

    def _add_offset(self, fr: ET.Element, owner: str) -> str:
        path = f"{owner}/{fr.get('name')}"
        parent = self.text(fr, "socket_parent") or ".."
        t = self.vector(fr, "translation", _ZERO)
        o = self.vector(fr, "orientation", _ZERO)
        # A frame's relative socket path starts at the frame itself: ".." is its owner.
        self._offsets[path] = (socket_path(parent, path), pose(xyz_body_fixed(o), t))
        return path

    def _lookup(self, path: str, el: ET.Element | None) -> str:
        if path in self._base or path in self._offsets:
            return path
        # Some writers use bare or differently rooted names; accept a unique name match.
        leaf = path.rstrip("/").split("/")[-1]
        hits = [p for p in list(self._base) + list(self._offsets) if p.split("/")[-1] == leaf]
        if len(hits) == 1:
            return hits[0]
        raise self._error(el, f"frame {path!r} not found"
                          + (f" (ambiguous: {hits})" if hits else ""))

    def _error(self, el: ET.Element | None, message: str) -> JamError:
        return self.error(el, message) if el is not None else JamError(
            f"{self.path.name}: {message}")

    def frame(self, ref: str, owner: str = "", el: ET.Element | None = None
              ) -> tuple[str, np.ndarray]:
        """(body name, 4x4 pose in that body's frame) of the frame at socket path ``ref``
        (of the component ``owner``; ``el``, the element that names it, for errors)."""
        path = self._lookup(socket_path(ref, owner or "/"), el)
        X = np.eye(4)
        seen = set()
        while path not in self._base:
            if path in seen:
                raise self._error(el, f"frame {ref!r} has a cyclic parent chain")
            seen.add(path)
            parent, X_parent = self._offsets[path]
            X = X_parent @ X
            path = self._lookup(parent, el)
        return self._base[path], X

    def frames(self) -> dict[str, tuple[str, np.ndarray]]:
        return {p: self.frame(p) for p in self._offsets}

    # -- joints --------------------------------------------------------------------------
    def _joint(self, el: ET.Element) -> JamJoint:
        owner, parent_ref, child_ref = self.joint_sockets(el)
        parent_body, X_p = self.frame(parent_ref, owner, el)
        child_body, X_c = self.frame(child_ref, owner, el)
        coords: dict[str, JamCoordinate] = {}
        for c in el.findall(".//Coordinate"):
            rng = self.numbers(c, "range", 2, (-math.inf, math.inf))
            coords[c.get("name")] = JamCoordinate(
                name=c.get("name"), default=self.number(c, "default_value", 0.0),
                range=(float(rng[0]), float(rng[1])),
                locked=self.flag(c, "locked", False), clamped=self.flag(c, "clamped", True))
        axes = []
        for ta in el.findall("SpatialTransform/TransformAxis"):
            names = tuple((self.text(ta, "coordinates") or "").split())
            axis = self.vector(ta, "axis")
            fn = next((c for c in ta if c.tag not in ("coordinates", "axis")), None)
            if fn is None:
                # No function: OpenSim uses the identity of the coordinate.
                fname, coefs = "LinearFunction", (1.0, 0.0)
            elif fn.tag == "Constant":
                fname, coefs = "Constant", (self.number(fn, "value", 0.0),)
            elif fn.tag in ("LinearFunction", "PolynomialFunction"):
                fname, coefs = fn.tag, self.numbers(fn, "coefficients")
            else:
                fname, coefs = fn.tag, ()
            axes.append(TransformAxis(ta.get("name"), names, axis, fname, coefs))
        return JamJoint(el.get("name"), el.tag, parent_body, child_body, X_p, X_c, coords,
                        tuple(axes))

    # -- the body tree -------------------------------------------------------------------
    def ancestors(self, body: str) -> list[str]:
        chain: list[str] = []
        while body in self._parent:
            body = self._parent[body].parent_body
            if body in chain:
                raise JamError(f"{self.path.name}: the joints form a loop at {body!r}")
            chain.append(body)
        return chain

    def pose_in_ground(self, body: str) -> np.ndarray:
        """4x4 pose of ``body`` in ground at the joints' default coordinate values."""
        X = np.eye(4)
        seen = set()
        while body != "ground":
            if body in seen or body not in self._parent:
                raise JamError(f"{self.path.name}: body {body!r} is not connected to ground")
            seen.add(body)
            joint = self._parent[body]
            X = joint.child_in_parent() @ X
            body = joint.parent_body
        return X

    def relative(self, a: str, b: str) -> np.ndarray:
        """4x4 pose of body ``b`` in body ``a`` at default coordinates, through the tree."""
        if a == b:
            return np.eye(4)
        # Walk both chains to their common ancestor so only the joints between the two are
        # evaluated (the rest of a full-body model may use functions we do not evaluate).
        up_a = [a] + self.ancestors(a)
        up_b = [b] + self.ancestors(b)
        common = next((x for x in up_a if x in up_b), None)
        if common is None:
            raise JamError(f"{self.path.name}: bodies {a!r} and {b!r} are not connected")

        def down(body: str) -> np.ndarray:          # pose of body in the common ancestor
            X = np.eye(4)
            while body != common:
                joint = self._parent[body]
                X = joint.child_in_parent() @ X
                body = joint.parent_body
            return X

        return inverse(down(a)) @ down(b)
