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

Points on bodies other than femur/tibia/patella (DM's ITB starts on the pelvis, the
gastrocnemii insert on the calcaneus) are expressed in the nearest knee body (pelvis → femur,
foot → tibia) at the model's default coordinates (hip and ankle angles 0 in DM). That freezes
the hip and the ankle; each such fibre or muscle says so in its ``source``.

Not represented (recorded in ``source`` strings instead): ligament and muscle wrap
ellipsoids, wrap-cylinder length and quadrant axis, the contact force's min/max proximity and
``use_lumped_contact_model`` flag, per-mesh elastic properties (``Surface`` has no E or ν),
the model's SpringGeneralizedForce damping of the secondary coordinates, coordinate ranges,
muscle force–length parameters, markers.

What cannot be read is refused with a ``JamError`` that names the file, the line and the
element (``osim_xml``, shared with the musculoskeletal importer).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from units.knee.ligaments import LENHART_BUNDLES
from units.knee.model import (Body, ContactPair, Fiber, Frame, KneeModel, MusclePath, Surface,
                              WrapCylinder)
from units.errors import InputError

from .frames import apply, pose
from .jam_document import (JamCoordinate, JamDocument, JamError, JamJoint, TransformAxis,
                           xyz_body_fixed)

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

_ZERO = (0.0, 0.0, 0.0)

# keys of units/references.bib: the Grand Challenge, OpenSim-JAM's contact and ligament
# laws, the model files
_CITATIONS = ("Fregly2012", "Smith2018", "Blankevoort1991", "JamResources")


#: body name -> (knee body role, 4x4 pose of that body in the role's frame, note)
_ToRole = Callable[[str], tuple[str, np.ndarray, str]]


# ----------------------------------------------------------------------------------------
# Notes
# ----------------------------------------------------------------------------------------

def _num(text: str | None) -> str:
    # Notes quote the file's numbers without its 17-digit float noise.
    try:
        return f"{float(text):.6g}"
    except (TypeError, ValueError):
        return str(text)


# ----------------------------------------------------------------------------------------
# Public readers
# ----------------------------------------------------------------------------------------

def read_jam_joints(osim: Path) -> dict[str, JamJoint]:
    """Every joint of an OpenSim 4 model: bodies, offset frames (in body frames),
    coordinates with defaults and ranges, and SpatialTransform axes."""
    return dict(JamDocument(osim).joints)


def read_jam_frames(osim: Path) -> dict[str, tuple[str, np.ndarray]]:
    """Every PhysicalOffsetFrame of the model by absolute path (``/bodyset/femur_r/
    femur_implant``, ``/jointset/knee_r/femur_r_offset``): (OpenSim body name, 4x4 pose of the
    frame in that body's frame)."""
    return JamDocument(osim).frames()


def read_jam_model(osim: Path, *, geometry_dir: Path | None = None,
                   bodies: Mapping[str, str] | None = None) -> KneeModel:
    """Read an OpenSim-JAM knee (.osim) into a ``KneeModel`` in the femur, tibia and patella
    body frames (SI). Contact meshes are looked for in ``geometry_dir``, then next to the
    file and in its ``Geometry/`` folder, as named or with spaces turned into underscores.
    ``bodies`` maps "femur", "tibia", "patella" to OpenSim body names where the defaults
    (``BODY_CANDIDATES``) do not fit. See the module docstring for what is and is not read."""
    doc = JamDocument(osim)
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

def _knee_bodies(doc: JamDocument, bodies: Mapping[str, str] | None) -> dict[str, str]:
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


def _nearest_knee_body(doc: JamDocument, body: str, names: Mapping[str, str]) -> str:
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


def _joint_between(doc: JamDocument, a: str, b: str) -> JamJoint | None:
    return next((j for j in doc.joints.values()
                 if {j.parent_body, j.child_body} == {a, b}), None)


def _body(doc: JamDocument, role: str, name: str, knee: JamJoint | None,
          pf: JamJoint | None) -> Body:
    el = doc.bodies[name]
    mass = doc.number(el, "mass")
    com = doc.vector(el, "mass_center", _ZERO)
    if doc.text(el, "inertia") is not None:
        xx, yy, zz, xy, xz, yz = doc.numbers(el, "inertia", 6)
    else:   # pre-4.0 spelling, still accepted by OpenSim 4
        xx, yy, zz, xy, xz, yz = (doc.number(el, f"inertia_{k}", 0.0)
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


def _find_mesh(mesh_file: str, doc: JamDocument, geometry_dir: Path | None) -> Path:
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


def _surfaces(doc: JamDocument, role_of: Mapping[str, str],
              geometry_dir: Path | None) -> dict[str, _MeshInfo]:
    out = {}
    for el in doc.model.findall("ContactGeometrySet/objects/Smith2018ContactMesh"):
        name = el.get("name")
        owner = f"/contactgeometryset/{name}"
        body, X = doc.frame(doc.text(el, "socket_frame") or "/ground", owner, el)
        if body not in role_of:
            continue            # not on the femur, tibia or patella
        # ContactGeometry's own location/orientation (absent in DM, default zero).
        loc = doc.vector(el, "location", _ZERO)
        ori = doc.vector(el, "orientation", _ZERO)
        X = X @ pose(xyz_body_fixed(ori), loc)
        mesh_file = doc.text(el, "mesh_file")
        if not mesh_file:
            raise doc.error(el, "no mesh_file")
        path = _find_mesh(mesh_file, doc, geometry_dir)
        v, f = _load_stl(path)
        scale = doc.vector(el, "scale_factors", (1.0, 1.0, 1.0))
        v = apply(X, v * scale)
        notes = [f"{doc.path.name} Smith2018ContactMesh {name}: {path.name} in frame "
                 f"{doc.text(el, 'socket_frame')}"]
        if doc.flag(el, "use_variable_thickness", False):
            notes.append("use_variable_thickness=true in the file: NOT represented, the "
                         "constant thickness is used")
        out[name] = _MeshInfo(
            Surface(name=name, body=role_of[body], vertices=v, faces=f,
                    thickness=doc.number(el, "thickness"), source="; ".join(notes)),
            elastic_modulus=doc.number(el, "elastic_modulus"),
            poissons_ratio=doc.number(el, "poissons_ratio"))
    return out


def _contacts(doc: JamDocument, meshes: Mapping[str, _MeshInfo]) -> list[ContactPair]:
    pairs = []
    for el in doc.model.findall("ForceSet/objects/Smith2018ArticularContactForce"):
        name = el.get("name")
        label = f"{doc.path.name}: Smith2018ArticularContactForce {name}"
        target = (doc.text(el, "socket_target_mesh") or "").rstrip("/").split("/")[-1]
        casting = (doc.text(el, "socket_casting_mesh") or "").rstrip("/").split("/")[-1]
        if target not in meshes or casting not in meshes:
            continue            # a pair on bodies outside the knee
        t, c = meshes[target], meshes[casting]
        lumped = doc.flag(el, "use_lumped_contact_model", True)
        law = doc.text(el, "elastic_foundation_formulation") or "linear"
        # JAM's lumped model averages E and ν of the two meshes and adds their thicknesses;
        # ContactPair carries one E and ν, and the knee unit adds the Surface thicknesses.
        E = 0.5 * (t.elastic_modulus + c.elastic_modulus)
        nu = 0.5 * (t.poissons_ratio + c.poissons_ratio)
        note = (f"{label}: casting {casting}, target {target}; "
                f"min_proximity {doc.number(el, 'min_proximity', 0.0)} m, "
                f"max_proximity {doc.number(el, 'max_proximity', 0.01)} m; "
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


def _path_points(doc: JamDocument, el: ET.Element, owner: str, to_role: _ToRole
                 ) -> tuple[list[tuple[str, np.ndarray]], list[str]]:
    points, notes = [], []
    for pp in el.findall("GeometryPath/PathPointSet/objects/*"):
        pname = pp.get("name")
        if pp.tag == "MovingPathPoint":
            raise doc.error(pp, "MovingPathPoint is not supported")
        if pp.tag == "ConditionalPathPoint":
            notes.append(f"ConditionalPathPoint {pname} kept as a fixed point (its "
                         f"coordinate range is not represented)")
        frame_ref = doc.text(pp, "socket_parent_frame")
        if frame_ref is None:
            raise doc.error(pp, "no socket_parent_frame")
        body, X_bf = doc.frame(frame_ref, f"{owner}/geometrypath/{pname}", pp)
        loc = doc.vector(pp, "location")
        role, X_rb, note = to_role(body)
        points.append((role, apply(X_rb @ X_bf, loc)))
        if note and note not in notes:
            notes.append(note)
    return points, notes


def _wraps(doc: JamDocument, el: ET.Element) -> list[str]:
    return [doc.text(w, "wrap_object") or ""
            for w in el.findall("GeometryPath/PathWrapSet/objects/PathWrap")]


def _fibers(doc: JamDocument, to_role: _ToRole) -> list[Fiber]:
    fibers = []
    for el in doc.model.findall("ForceSet/objects/Blankevoort1991Ligament"):
        name = el.get("name")
        points, notes = _path_points(doc, el, f"/forceset/{name}", to_role)
        if len(points) < 2:
            raise doc.error(el, "fewer than two path points")
        wraps = _wraps(doc, el)
        if wraps:
            notes.append("wraps over " + ", ".join(wraps) + " (not represented)")
        prefix = name.rstrip("0123456789")
        fibers.append(Fiber(
            # the field's names (Lenhart 2015's) become ours, so the patellar tendon drives
            # the patellar_tendon outputs; others (DM's pMC, ITB) keep theirs
            bundle=LENHART_BUNDLES.get(prefix, prefix), name=name,
            origin_body=points[0][0], origin=points[0][1],
            insertion_body=points[-1][0], insertion=points[-1][1],
            stiffness=doc.number(el, "linear_stiffness"),
            slack_length=doc.number(el, "slack_length"),
            transition_strain=doc.number(el, "transition_strain", _DEFAULT_TRANSITION_STRAIN),
            damping=doc.number(el, "damping_coefficient", _DEFAULT_DAMPING),
            via=tuple(points[1:-1]),
            source="; ".join([f"{doc.path.name} Blankevoort1991Ligament {name}"] + notes)))
    return fibers


def _wrap_objects(doc: JamDocument) -> dict[str, tuple[str, ET.Element]]:
    out = {}
    for bname, body in doc.bodies.items():
        for w in body.findall("WrapObjectSet/objects/*"):
            out[w.get("name")] = (bname, w)
    return out


def _muscles(doc: JamDocument, to_role: _ToRole) -> list[MusclePath]:
    wraps = _wrap_objects(doc)
    muscles = []
    for el in doc.model.findall("ForceSet/objects/*"):
        if not el.tag.endswith("Muscle") or el.find("GeometryPath") is None:
            continue
        oname = el.get("name")
        points, notes = _path_points(doc, el, f"/forceset/{oname}", to_role)
        roles = {r for r, _ in points}
        # Only muscles acting across the knee: femur (or above) to tibia/patella (or below).
        if "femur" not in roles or not roles & {"tibia", "patella"}:
            continue
        cylinders, other = [], []
        for wname in _wraps(doc, el):
            if wname not in wraps:
                other.append(f"{wname} (not found)")
                continue
            wbody, w = wraps[wname]
            role, X_rb, _ = to_role(wbody)
            if w.tag != "WrapCylinder":
                other.append(f"{w.tag} {wname} on {wbody}")
                continue
            X_w = X_rb @ pose(xyz_body_fixed(doc.vector(w, "xyz_body_rotation", _ZERO)),
                              doc.vector(w, "translation", _ZERO))
            quadrant = doc.text(w, "quadrant") or "all"
            cylinders.append(WrapCylinder(
                # OpenSim's cylinder axis is the wrap object's local z
                body=role, centre=X_w[:3, 3].copy(), axis=X_w[:3, 2].copy(),
                radius=doc.number(w, "radius"),
                side=-1 if quadrant.startswith("-") else 1))
            notes.append(f"WrapCylinder {wname}: quadrant {quadrant!r}, length "
                         f"{_num(doc.text(w, 'length'))} m")
        if other:
            notes.append("wrap objects not represented: " + ", ".join(other))
        base = oname[:-2] if oname.endswith(("_r", "_l")) else oname
        notes.append(f"max_isometric_force {_num(doc.text(el, 'max_isometric_force'))} N, "
                     f"optimal_fiber_length {_num(doc.text(el, 'optimal_fiber_length'))} m, "
                     f"tendon_slack_length {_num(doc.text(el, 'tendon_slack_length'))} m, "
                     f"pennation_angle_at_optimal "
                     f"{_num(doc.text(el, 'pennation_angle_at_optimal'))} rad (not represented)")
        muscles.append(MusclePath(
            name=MUSCLE_NAMES.get(base, oname), points=tuple(points), wrap=tuple(cylinders),
            source="; ".join([f"{doc.path.name} {el.tag} {oname}"] + notes)))
    return muscles
