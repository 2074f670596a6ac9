"""Read an OpenSim-JAM knee model (.osim, OpenSim 4 XML) into a ``units.knee.model.KneeModel``.

Proven on the Grand Challenge subject DM (``shared/data/grand_challenge_dm/DM.osim``, Fregly
et al., J Orthop Res 2012; packaged by opensim-jam-org/jam-resources, Apache-2.0).

What is read
------------
* Bodies femur, tibia, patella (``femur_distal_r`` / ``femur_r``, ``tibia_proximal_r`` /
  ``tibia_r``, ``patella_r`` unless ``bodies=`` says otherwise): mass, mass_center and inertia
  (OpenSim order Ixx Iyy Izz Ixy Ixz Iyz, about the COM in body axes; the products are the
  off-diagonal matrix entries, as ``SimTK::Inertia`` takes them).
* Every ``PhysicalOffsetFrame`` (in bodies, nested, in joints, in the model), resolved to
  (body, 4x4 pose in the body frame). Orientation is OpenSim's body-fixed X-Y-Z sequence,
  ``R = Rx(a) Ry(b) Rz(c)``; translation is in the parent frame.
* ``Smith2018ContactMesh`` → ``Surface`` in the body frame of the mesh's socket frame;
  ``Smith2018ArticularContactForce`` → ``ContactPair`` named ``tf`` (femur–tibia) or ``pf``
  (femur–patella).
* ``Blankevoort1991Ligament`` → ``Fiber`` (first path point = origin, last = insertion, the
  others via points); missing ``transition_strain`` / ``damping_coefficient`` take OpenSim's
  defaults 0.06 and 0.003.
* Muscles whose path crosses the knee → ``MusclePath`` (wrap cylinders kept, ellipsoids noted).
* ``CustomJoint`` s: ``read_jam_joints`` gives their coordinates, defaults and
  SpatialTransform axes; ``KneeModel.neutral`` holds the tibia and patella poses in the femur
  frame at the joints' default coordinate values.

Joint semantics (Simbody's function-based mobilizer, which CustomJoint builds): the child
offset frame M relative to the parent offset frame F has ``R_FM = R1 R2 R3`` with
``R_i = rot(axis_i, f_i(q))`` (body-fixed, each about the axis of the frame rotated by the
previous ones) and ``p_FM = Σ f_j(q) axis_j`` along the *parent* frame's axes. For DM's
knee_r that is ``R = Rz(-flex) Rx(add) Ry(rot)``, exactly ``units.knee.kinematics``'
Grood & Suntay sequence, so ``tf_coordinates`` of the neutral pose returns DM's own default
knee_flex_r, knee_add_r and knee_rot_r.

Points on bodies other than femur/tibia/patella (DM's ITB starts on the pelvis, the
gastrocnemii insert on the calcaneus) are expressed in the nearest knee body (pelvis → femur,
foot → tibia) at the model's default coordinates (hip and ankle angles 0 in DM). That freezes
the hip and the ankle; each such fibre or muscle says so in its ``source``.

Not represented (recorded in ``source`` strings instead): ligament and muscle wrap
ellipsoids, wrap-cylinder length and quadrant axis, the contact force's min/max proximity and
``use_lumped_contact_model`` flag, per-mesh elastic properties (``Surface`` has no E or ν),
the model's SpringGeneralizedForce damping of the secondary coordinates, coordinate ranges,
muscle force–length parameters, markers.
"""
from __future__ import annotations

import math
import posixpath
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from units.knee.kinematics import rotation_x, rotation_y, rotation_z
from units.knee.ligaments import LENHART_BUNDLES
from units.knee.model import (Body, ContactPair, Fiber, Frame, KneeModel, MusclePath, Surface,
                              WrapCylinder)
from units.errors import InputError

from .frames import apply, inverse, pose

__all__ = [
    "JamError", "TransformAxis", "JamCoordinate", "JamJoint",
    "read_jam_model", "read_jam_joints", "read_jam_frames",
]

#: Body names tried, in order, for each knee body (OpenSim-JAM's knee models, then full-body).
BODY_CANDIDATES: Mapping[str, tuple[str, ...]] = {
    "femur": ("femur_distal_r", "femur_r", "femur_distal_l", "femur_l"),
    "tibia": ("tibia_proximal_r", "tibia_r", "tibia_proximal_l", "tibia_l"),
    "patella": ("patella_r", "patella_l"),
}

#: OpenSim muscle names (side suffix removed) → the knee unit's muscle names (MusclePath).
MUSCLE_NAMES: Mapping[str, str] = {
    "recfem": "RF", "vasint": "VI", "vaslat": "VL", "vasmed": "VM",
    "semimem": "SM", "bflh": "BF", "gasmed": "Gmed", "gaslat": "Glat",
}

#: Pair names by the set of bodies the two meshes are fixed to.
_PAIR_NAMES = {frozenset(("femur", "tibia")): "tf", frozenset(("femur", "patella")): "pf"}

# OpenSim's Blankevoort1991Ligament property defaults, used when the file omits them.
_DEFAULT_TRANSITION_STRAIN = 0.06
_DEFAULT_DAMPING = 0.003

# keys of units/references.bib: the Grand Challenge, OpenSim-JAM's contact and ligament
# laws, the model files
_CITATIONS = ("Fregly2012", "Smith2018", "Blankevoort1991", "JamResources")


#: body name -> (knee body role, 4x4 pose of that body in the role's frame, note)
_ToRole = Callable[[str], tuple[str, np.ndarray, str]]


class JamError(InputError):
    """An .osim file this importer cannot read, with the file and the element named."""


# ----------------------------------------------------------------------------------------
# Small geometry helpers
# ----------------------------------------------------------------------------------------

def _xyz_body_fixed(angles: np.ndarray) -> np.ndarray:
    return rotation_x(angles[0]) @ rotation_y(angles[1]) @ rotation_z(angles[2])


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    # Rodrigues: CustomJoint axes need not be coordinate axes.
    n = np.asarray(axis, dtype=float)
    n = n / np.linalg.norm(n)
    K = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


# ----------------------------------------------------------------------------------------
# XML helpers
# ----------------------------------------------------------------------------------------

def _text(el: ET.Element, tag: str, default: str | None = None) -> str | None:
    child = el.find(tag)
    if child is None or child.text is None:
        return default
    return child.text.strip()


def _floats(text: str | None, n: int | None, where: str) -> np.ndarray:
    if text is None:
        raise JamError(f"{where}: missing value")
    try:
        values = np.array([float(t) for t in text.split()])
    except ValueError:
        raise JamError(f"{where}: not numbers: {text!r}") from None
    if n is not None and values.size != n:
        raise JamError(f"{where}: expected {n} numbers, got {values.size}: {text!r}")
    return values


def _float(el: ET.Element, tag: str, default: float | None, where: str) -> float:
    text = _text(el, tag)
    if text is None:
        if default is None:
            raise JamError(f"{where}: no <{tag}>")
        return default
    return float(_floats(text, 1, f"{where} <{tag}>")[0])


def _bool(el: ET.Element, tag: str, default: bool) -> bool:
    text = _text(el, tag)
    return default if text is None else text.lower() == "true"


def _num(text: str | None) -> str:
    # Notes quote the file's numbers without its 17-digit float noise.
    try:
        return f"{float(text):.6g}"
    except (TypeError, ValueError):
        return str(text)


def _resolve_path(ref: str, owner: str) -> str:
    # OpenSim socket paths are absolute ("/bodyset/femur_r") or relative to the component
    # that owns the socket ("..", "femur_r_offset").
    joined = ref if ref.startswith("/") else posixpath.join(owner, ref)
    norm = posixpath.normpath(joined)
    return "/" + norm.lstrip("/")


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

class _Osim:
    """The parts of an .osim file the importer uses, with frames resolved to bodies."""

    def __init__(self, osim: Path) -> None:
        self.path = Path(osim)
        try:
            root = ET.parse(self.path).getroot()
        except (OSError, ET.ParseError) as exc:
            raise JamError(f"{self.path}: cannot read as XML: {exc}") from exc
        version = int(root.get("Version", "0") or 0)
        model = root.find("Model")
        if model is None:
            raise JamError(f"{self.path}: no <Model> element")
        if version < 40000:
            # 3.x files nest joints inside bodies and have no socket paths.
            raise JamError(f"{self.path}: OpenSim document version {version}; this importer "
                           f"reads OpenSim 4 files (Version >= 40000)")
        self.model = model
        self.name = model.get("name", self.path.stem)
        units = _text(model, "length_units", "meters")
        if units not in ("m", "meters", "meter"):
            raise JamError(f"{self.path}: length_units {units!r}; only metres are supported")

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

    # -- frames --------------------------------------------------------------------------
    def _collect_frames(self, el: ET.Element, owner: str) -> None:
        for fr in el.findall("components/PhysicalOffsetFrame"):
            path = self._add_offset(fr, owner)
            self._collect_frames(fr, path)

    def _add_offset(self, fr: ET.Element, owner: str) -> str:
        path = f"{owner}/{fr.get('name')}"
        where = f"{self.path.name}: PhysicalOffsetFrame {path}"
        parent = _text(fr, "socket_parent") or ".."
        t = _floats(_text(fr, "translation", "0 0 0"), 3, f"{where} translation")
        o = _floats(_text(fr, "orientation", "0 0 0"), 3, f"{where} orientation")
        # A frame's relative socket path starts at the frame itself: ".." is its owner.
        self._offsets[path] = (_resolve_path(parent, path), pose(_xyz_body_fixed(o), t))
        return path

    def _lookup(self, path: str) -> str:
        if path in self._base or path in self._offsets:
            return path
        # Some writers use bare or differently rooted names; accept a unique name match.
        leaf = path.rstrip("/").split("/")[-1]
        hits = [p for p in list(self._base) + list(self._offsets) if p.split("/")[-1] == leaf]
        if len(hits) == 1:
            return hits[0]
        raise JamError(f"{self.path.name}: frame {path!r} not found"
                       + (f" (ambiguous: {hits})" if hits else ""))

    def frame(self, ref: str, owner: str = "") -> tuple[str, np.ndarray]:
        """(body name, 4x4 pose in that body's frame) of the frame at socket path ``ref``."""
        path = self._lookup(_resolve_path(ref, owner or "/"))
        X = np.eye(4)
        seen = set()
        while path not in self._base:
            if path in seen:
                raise JamError(f"{self.path.name}: frame {ref!r} has a cyclic parent chain")
            seen.add(path)
            parent, X_parent = self._offsets[path]
            X = X_parent @ X
            path = self._lookup(parent)
        return self._base[path], X

    def frames(self) -> dict[str, tuple[str, np.ndarray]]:
        return {p: self.frame(p) for p in self._offsets}

    # -- joints --------------------------------------------------------------------------
    def _joint(self, el: ET.Element) -> JamJoint:
        jname = el.get("name")
        owner = f"/jointset/{jname}"
        where = f"{self.path.name}: {el.tag} {jname}"
        parent_ref = _text(el, "socket_parent_frame")
        child_ref = _text(el, "socket_child_frame")
        if parent_ref is None or child_ref is None:
            raise JamError(f"{where}: no socket_parent_frame / socket_child_frame")
        parent_body, X_p = self.frame(parent_ref, owner)
        child_body, X_c = self.frame(child_ref, owner)
        coords: dict[str, JamCoordinate] = {}
        for c in el.findall(".//Coordinate"):
            rng = _floats(_text(c, "range", "-inf inf"), 2, f"{where} {c.get('name')} range")
            coords[c.get("name")] = JamCoordinate(
                name=c.get("name"),
                default=_float(c, "default_value", 0.0, f"{where} {c.get('name')}"),
                range=(float(rng[0]), float(rng[1])),
                locked=_bool(c, "locked", False), clamped=_bool(c, "clamped", True))
        axes = []
        for ta in el.findall("SpatialTransform/TransformAxis"):
            names = tuple((_text(ta, "coordinates", "") or "").split())
            axis = _floats(_text(ta, "axis"), 3, f"{where} {ta.get('name')} axis")
            fn = next((c for c in ta if c.tag not in ("coordinates", "axis")), None)
            if fn is None:
                # No function: OpenSim uses the identity of the coordinate.
                fname, coefs = "LinearFunction", (1.0, 0.0)
            elif fn.tag == "Constant":
                fname, coefs = "Constant", (_float(fn, "value", 0.0, where),)
            elif fn.tag in ("LinearFunction", "PolynomialFunction"):
                fname = fn.tag
                coefs = tuple(_floats(_text(fn, "coefficients"), None, f"{where} coefficients"))
            else:
                fname, coefs = fn.tag, ()
            axes.append(TransformAxis(ta.get("name"), names, axis, fname, coefs))
        return JamJoint(jname, el.tag, parent_body, child_body, X_p, X_c, coords, tuple(axes))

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


# ----------------------------------------------------------------------------------------
# Public readers
# ----------------------------------------------------------------------------------------

def read_jam_joints(osim: Path) -> dict[str, JamJoint]:
    """Every joint of an OpenSim 4 model: bodies, offset frames (in body frames),
    coordinates with defaults and ranges, and SpatialTransform axes."""
    return dict(_Osim(osim).joints)


def read_jam_frames(osim: Path) -> dict[str, tuple[str, np.ndarray]]:
    """Every PhysicalOffsetFrame of the model by absolute path (``/bodyset/femur_r/
    femur_implant``, ``/jointset/knee_r/femur_r_offset``): (OpenSim body name, 4x4 pose of the
    frame in that body's frame)."""
    return _Osim(osim).frames()


def read_jam_model(osim: Path, *, geometry_dir: Path | None = None,
                   bodies: Mapping[str, str] | None = None) -> KneeModel:
    """Read an OpenSim-JAM knee (.osim) into a ``KneeModel`` in the femur, tibia and patella
    body frames (SI). Contact meshes are looked for in ``geometry_dir``, then next to the
    file and in its ``Geometry/`` folder, as named or with spaces turned into underscores.
    ``bodies`` maps "femur", "tibia", "patella" to OpenSim body names where the defaults
    (``BODY_CANDIDATES``) do not fit. See the module docstring for what is and is not read."""
    doc = _Osim(osim)
    names = _knee_bodies(doc, bodies)
    role_of = {v: k for k, v in names.items()}
    side = "left" if all(n.endswith("_l") for n in names.values()) else "right"

    def to_role(body: str) -> tuple[str, np.ndarray, str]:
        # (knee body role, 4x4 pose of `body` in that role's body frame, note)
        if body in role_of:
            return role_of[body], np.eye(4), ""
        role = _nearest_knee_body(doc, body, names)
        note = (f"points on {body} expressed in the {names[role]} frame at the model's "
                f"default coordinates")
        return role, doc.relative(names[role], body), note

    knee_joint = _joint_between(doc, names["femur"], names["tibia"])
    pf_joint = _joint_between(doc, names["femur"], names["patella"])

    model_bodies = {
        role: _body(doc, role, names[role], knee_joint, pf_joint) for role in ("femur", "tibia",
                                                                             "patella")}
    surfaces = _surfaces(doc, role_of, geometry_dir)
    contacts = _contacts(doc, surfaces)
    fibers = _fibers(doc, to_role)
    muscles = _muscles(doc, to_role)

    neutral = {
        "tibia": doc.relative(names["femur"], names["tibia"]),
        "patella": doc.relative(names["femur"], names["patella"]),
    }
    return KneeModel(name=doc.name, bodies=model_bodies, contacts=contacts, fibers=fibers,
                     muscles=muscles, side=side, neutral=neutral, citations=_CITATIONS)


# ----------------------------------------------------------------------------------------
# Builders
# ----------------------------------------------------------------------------------------

def _knee_bodies(doc: _Osim, bodies: Mapping[str, str] | None) -> dict[str, str]:
    names = {}
    for role, candidates in BODY_CANDIDATES.items():
        if bodies and role in bodies:
            if bodies[role] not in doc.bodies:
                raise JamError(f"{doc.path.name}: no body {bodies[role]!r} (given for {role})")
            names[role] = bodies[role]
            continue
        found = next((c for c in candidates if c in doc.bodies), None)
        if found is None:
            raise JamError(f"{doc.path.name}: no {role} body among {candidates}; pass "
                           f"bodies={{'{role}': ...}} (bodies in the file: {sorted(doc.bodies)})")
        names[role] = found
    return names


def _nearest_knee_body(doc: _Osim, body: str, names: Mapping[str, str]) -> str:
    # A distal body (talus, calcaneus) hangs below the tibia: its nearest knee ancestor.
    for anc in doc.ancestors(body):
        for role, name in names.items():
            if anc == name:
                return role
    # A proximal body (pelvis) is an ancestor of the knee bodies: the closest one.
    best, best_depth = "femur", math.inf
    for role, name in names.items():
        chain = doc.ancestors(name)
        if body in chain and chain.index(body) < best_depth:
            best, best_depth = role, chain.index(body)
    return best


def _joint_between(doc: _Osim, a: str, b: str) -> JamJoint | None:
    return next((j for j in doc.joints.values()
                 if {j.parent_body, j.child_body} == {a, b}), None)


def _body(doc: _Osim, role: str, name: str, knee: JamJoint | None,
          pf: JamJoint | None) -> Body:
    el = doc.bodies[name]
    where = f"{doc.path.name}: Body {name}"
    mass = _float(el, "mass", None, where)
    com = _floats(_text(el, "mass_center", "0 0 0"), 3, f"{where} mass_center")
    inertia_text = _text(el, "inertia")
    if inertia_text is not None:
        xx, yy, zz, xy, xz, yz = _floats(inertia_text, 6, f"{where} inertia")
    else:   # pre-4.0 spelling, still accepted by OpenSim 4
        xx, yy, zz, xy, xz, yz = (_float(el, f"inertia_{k}", 0.0, where)
                                  for k in ("xx", "yy", "zz", "xy", "xz", "yz"))
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])

    # Anatomical frame: the knee joint's offset frame on this body. OpenSim-JAM places the
    # joint frames at the joint centre with the body's own (anatomical) axes, so this is the
    # frame the CustomJoint's flexion/adduction/rotation are measured in.
    X = np.eye(4)
    how = "body frame (no knee joint frame found)"
    if role == "femur" and knee is not None:
        X = knee.parent_offset if knee.parent_body == name else knee.child_offset
        how = f"{knee.name} joint frame on {name}"
    elif role == "tibia" and knee is not None:
        X = knee.child_offset if knee.child_body == name else knee.parent_offset
        how = f"{knee.name} joint frame on {name}"
    elif role == "patella" and pf is not None:
        X = pf.child_offset if pf.child_body == name else pf.parent_offset
        how = f"{pf.name} joint frame on {name}"

    landmarks = {}
    for path, (body, Xf) in doc.frames().items():
        if body == name:
            # "femur_implant" for a body's own frames, "knee_r/femur_r_offset" for a joint's
            key = path.split("/", 3 if path.startswith("/bodyset/") else 2)[-1]
            landmarks[key] = Xf[:3, 3].copy()
    attached = dict.fromkeys(m.findtext("mesh_file", "").strip() for m in el.iter("Mesh"))
    source = (f"{doc.path.name} Body {name}: mass, mass_center, inertia (about the COM, body "
              f"axes); anatomical frame = {how}; landmarks = origins of the offset frames "
              f"fixed to it; visual meshes not loaded: {', '.join(a for a in attached if a)}")
    return Body(name=role, mass=mass, com=com, inertia=inertia,
                frame=Frame(R=X[:3, :3].copy(), origin=X[:3, 3].copy()),
                landmarks=landmarks, source=source)


def _find_mesh(mesh_file: str, doc: _Osim, geometry_dir: Path | None) -> Path:
    folders = [geometry_dir] if geometry_dir is not None else []
    folders += [doc.path.parent, doc.path.parent / "Geometry"]
    names = [mesh_file, mesh_file.replace(" ", "_")]
    tried = []
    for folder in folders:
        for n in dict.fromkeys(names):
            p = Path(folder) / n
            tried.append(str(p))
            if p.is_file():
                return p
    raise InputError(f"{doc.path.name}: mesh {mesh_file!r} not found; tried "
                            + ", ".join(tried))


def _load_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        import trimesh
    except ImportError as exc:   # only contact meshes need it
        raise ImportError("reading OpenSim-JAM contact meshes needs trimesh "
                          "(pip install trimesh)") from exc
    # process=True merges the STL's per-face duplicate vertices into a connected mesh; it
    # keeps every face and its winding, so face i is the file's triangle i.
    mesh = trimesh.load(path, force="mesh", process=True)
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)


@dataclass
class _MeshInfo:
    surface: Surface
    elastic_modulus: float
    poissons_ratio: float


def _surfaces(doc: _Osim, role_of: Mapping[str, str],
              geometry_dir: Path | None) -> dict[str, _MeshInfo]:
    out = {}
    for el in doc.model.findall("ContactGeometrySet/objects/Smith2018ContactMesh"):
        name = el.get("name")
        owner = f"/contactgeometryset/{name}"
        where = f"{doc.path.name}: Smith2018ContactMesh {name}"
        body, X = doc.frame(_text(el, "socket_frame") or "/ground", owner)
        if body not in role_of:
            continue            # not on the femur, tibia or patella
        # ContactGeometry's own location/orientation (absent in DM, default zero).
        loc = _floats(_text(el, "location", "0 0 0"), 3, f"{where} location")
        ori = _floats(_text(el, "orientation", "0 0 0"), 3, f"{where} orientation")
        X = X @ pose(_xyz_body_fixed(ori), loc)
        mesh_file = _text(el, "mesh_file")
        if not mesh_file:
            raise JamError(f"{where}: no mesh_file")
        path = _find_mesh(mesh_file, doc, geometry_dir)
        v, f = _load_stl(path)
        scale = _floats(_text(el, "scale_factors", "1 1 1"), 3, f"{where} scale_factors")
        v = apply(X, v * scale)
        notes = [f"{doc.path.name} Smith2018ContactMesh {name}: {path.name} in frame "
                 f"{_text(el, 'socket_frame')}"]
        if _bool(el, "use_variable_thickness", False):
            notes.append("use_variable_thickness=true in the file: NOT represented, the "
                         "constant thickness is used")
        out[name] = _MeshInfo(
            Surface(name=name, body=role_of[body], vertices=v, faces=f,
                    thickness=_float(el, "thickness", None, where), source="; ".join(notes)),
            elastic_modulus=_float(el, "elastic_modulus", None, where),
            poissons_ratio=_float(el, "poissons_ratio", None, where))
    return out


def _contacts(doc: _Osim, meshes: Mapping[str, _MeshInfo]) -> list[ContactPair]:
    pairs = []
    for el in doc.model.findall("ForceSet/objects/Smith2018ArticularContactForce"):
        name = el.get("name")
        where = f"{doc.path.name}: Smith2018ArticularContactForce {name}"
        target = (_text(el, "socket_target_mesh") or "").rstrip("/").split("/")[-1]
        casting = (_text(el, "socket_casting_mesh") or "").rstrip("/").split("/")[-1]
        if target not in meshes or casting not in meshes:
            continue            # a pair on bodies outside the knee
        t, c = meshes[target], meshes[casting]
        lumped = _bool(el, "use_lumped_contact_model", True)
        law = _text(el, "elastic_foundation_formulation", "linear")
        # JAM's lumped model averages E and ν of the two meshes and adds their thicknesses;
        # ContactPair carries one E and ν, and the knee unit adds the Surface thicknesses.
        E = 0.5 * (t.elastic_modulus + c.elastic_modulus)
        nu = 0.5 * (t.poissons_ratio + c.poissons_ratio)
        note = (f"{where}: casting {casting}, target {target}; "
                f"min_proximity {_float(el, 'min_proximity', 0.0, where)} m, "
                f"max_proximity {_float(el, 'max_proximity', 0.01, where)} m; "
                f"use_lumped_contact_model={str(lumped).lower()} "
                f"(h = {c.surface.thickness + t.surface.thickness} m lumped); "
                f"E, nu = mean of the two meshes; no friction in the file (friction 0)")
        if not lumped and (t.elastic_modulus != c.elastic_modulus
                           or t.poissons_ratio != c.poissons_ratio):
            note += ("; NOTE the file uses the variable-property model with different mesh "
                     "properties, which ContactPair cannot represent")
        pair_name = _PAIR_NAMES.get(frozenset((t.surface.body, c.surface.body)), name)
        pairs.append(ContactPair(name=pair_name, casting=c.surface, target=t.surface,
                                 youngs_modulus=E, poissons_ratio=nu, law=law, friction=0.0,
                                 source=note))
    return pairs


def _path_points(doc: _Osim, el: ET.Element, owner: str, to_role: _ToRole,
                 where: str) -> tuple[list[tuple[str, np.ndarray]], list[str]]:
    points, notes = [], []
    for pp in el.findall("GeometryPath/PathPointSet/objects/*"):
        pname = pp.get("name")
        if pp.tag == "MovingPathPoint":
            raise NotImplementedError(f"{where}: MovingPathPoint {pname} is not supported")
        if pp.tag == "ConditionalPathPoint":
            notes.append(f"ConditionalPathPoint {pname} kept as a fixed point (its "
                         f"coordinate range is not represented)")
        frame_ref = _text(pp, "socket_parent_frame")
        if frame_ref is None:
            raise JamError(f"{where}: path point {pname} has no socket_parent_frame")
        body, X_bf = doc.frame(frame_ref, f"{owner}/geometrypath/{pname}")
        loc = _floats(_text(pp, "location"), 3, f"{where} {pname} location")
        role, X_rb, note = to_role(body)
        points.append((role, apply(X_rb @ X_bf, loc)))
        if note and note not in notes:
            notes.append(note)
    return points, notes


def _wraps(el: ET.Element) -> list[str]:
    return [(_text(w, "wrap_object") or "") for w in el.findall("GeometryPath/PathWrapSet/objects/"
                                                               "PathWrap")]


def _fibers(doc: _Osim, to_role: _ToRole) -> list[Fiber]:
    fibers = []
    for el in doc.model.findall("ForceSet/objects/Blankevoort1991Ligament"):
        name = el.get("name")
        where = f"{doc.path.name}: Blankevoort1991Ligament {name}"
        points, notes = _path_points(doc, el, f"/forceset/{name}", to_role, where)
        if len(points) < 2:
            raise JamError(f"{where}: fewer than two path points")
        wraps = _wraps(el)
        if wraps:
            notes.append("wraps over " + ", ".join(wraps) + " (not represented)")
        prefix = name.rstrip("0123456789")
        fibers.append(Fiber(
            # the field's names (Lenhart 2015's) become ours, so the patellar tendon drives
            # the patellar_tendon outputs; others (DM's pMC, ITB) keep theirs
            bundle=LENHART_BUNDLES.get(prefix, prefix), name=name,
            origin_body=points[0][0], origin=points[0][1],
            insertion_body=points[-1][0], insertion=points[-1][1],
            stiffness=_float(el, "linear_stiffness", None, where),
            slack_length=_float(el, "slack_length", None, where),
            transition_strain=_float(el, "transition_strain", _DEFAULT_TRANSITION_STRAIN,
                                     where),
            damping=_float(el, "damping_coefficient", _DEFAULT_DAMPING, where),
            via=tuple(points[1:-1]),
            source="; ".join([f"{doc.path.name} Blankevoort1991Ligament {name}"] + notes)))
    return fibers


def _wrap_objects(doc: _Osim) -> dict[str, tuple[str, ET.Element]]:
    out = {}
    for bname, body in doc.bodies.items():
        for w in body.findall("WrapObjectSet/objects/*"):
            out[w.get("name")] = (bname, w)
    return out


def _muscles(doc: _Osim, to_role: _ToRole) -> list[MusclePath]:
    wraps = _wrap_objects(doc)
    muscles = []
    for el in doc.model.findall("ForceSet/objects/*"):
        if not el.tag.endswith("Muscle") or el.find("GeometryPath") is None:
            continue
        oname = el.get("name")
        where = f"{doc.path.name}: {el.tag} {oname}"
        points, notes = _path_points(doc, el, f"/forceset/{oname}", to_role, where)
        roles = {r for r, _ in points}
        # Only muscles acting across the knee: femur (or above) to tibia/patella (or below).
        if "femur" not in roles or not roles & {"tibia", "patella"}:
            continue
        cylinders, other = [], []
        for wname in _wraps(el):
            if wname not in wraps:
                other.append(f"{wname} (not found)")
                continue
            wbody, w = wraps[wname]
            role, X_rb, _ = to_role(wbody)
            if w.tag != "WrapCylinder":
                other.append(f"{w.tag} {wname} on {wbody}")
                continue
            X_w = X_rb @ pose(
                _xyz_body_fixed(_floats(_text(w, "xyz_body_rotation", "0 0 0"), 3, where)),
                _floats(_text(w, "translation", "0 0 0"), 3, where))
            quadrant = (_text(w, "quadrant", "all") or "all").strip()
            cylinders.append(WrapCylinder(
                # OpenSim's cylinder axis is the wrap object's local z
                body=role, centre=X_w[:3, 3].copy(), axis=X_w[:3, 2].copy(),
                radius=_float(w, "radius", None, where),
                side=-1 if quadrant.startswith("-") else 1))
            notes.append(f"WrapCylinder {wname}: quadrant {quadrant!r}, length "
                         f"{_num(_text(w, 'length'))} m")
        if other:
            notes.append("wrap objects not represented: " + ", ".join(other))
        base = oname[:-2] if oname.endswith(("_r", "_l")) else oname
        notes.append(f"max_isometric_force {_num(_text(el, 'max_isometric_force'))} N, "
                     f"optimal_fiber_length {_num(_text(el, 'optimal_fiber_length'))} m, "
                     f"tendon_slack_length {_num(_text(el, 'tendon_slack_length'))} m, "
                     f"pennation_angle_at_optimal "
                     f"{_num(_text(el, 'pennation_angle_at_optimal'))} rad (not represented)")
        muscles.append(MusclePath(
            name=MUSCLE_NAMES.get(base, oname), points=tuple(points), wrap=tuple(cylinders),
            source="; ".join([f"{doc.path.name} {el.tag} {oname}"] + notes)))
    return muscles
