"""Muscle paths of the knee unit: geometry (via points, cylinder wrapping as ``wrapping``
gives it), lengths and lengthening rates, the wrench a tension puts on each body, the
quadriceps split among its heads, and the excursion-driven quadriceps servo of the Purdue
MLR rig.

Paths
-----
A ``MusclePath`` is an ordered list of *defined points* (origin first, insertion last), each
fixed to a body or to "ground", and optional ``WrapCylinder`` obstacles fixed to bodies. The
straight pieces between consecutive defined points are the *base segments*. Evaluated at
given body poses, the current path is the ordered ground points: the defined points and, on
every base segment that wraps, the two tangent points with samples of the arc between them.

Forces
------
The tension T is uniform along the path (massless, frictionless). Each straight piece pulls
both of its ends toward each other with T, so

- the origin and the insertion receive T times the unit vector toward their neighbour (for
  the insertion: toward the previous point of the path);
- a via point receives the sum of its two piece pulls;
- a cylinder's body receives, at the tangent points T1 and T2, T·u_P and T·u_S, with u_P and
  u_S the unit vectors from T1 toward the previous point and from T2 toward the next one.
  The wrapped arc is massless and in equilibrium, so the contact load it puts on the cylinder
  is statically equivalent to those two end forces: net force T(u_P + u_S), and moment the
  moment of the two forces at the tangent points. For a frictionless cylinder this is exact
  (not a lumped approximation), since only the resultant matters to a rigid body.

Wrenches are returned per body as (force, moment about the body's origin ``pose.o``), both in
ground: what ``dynamics.Multibody.generalized_forces`` expects. By the envelope theorem the
path length is stationary with respect to the tangent points sliding on the cylinder, so
these node forces are exactly −T ∂L/∂(body displacement): virtual work holds to rounding,
which the tests check by finite differences.

Lengthening rate
----------------
Analytic, not a finite difference: L̇ = −Σ_nodes f̂·v, where f̂ is the unit-tension force at a
path node and v the velocity of that node taken as a material point of its body (tangent
points move with the cylinder's body; their sliding does not change L to first order).
Bodies are given as twists (ω, velocity of ``pose.o``) in ground; ``twists_from_poses``
builds them from ``dynamics.Pose`` Jacobians and q̇.

Wrapped segments
----------------
Each cylinder wraps the segments of its own muscle as ``wrapping`` describes. A base segment
that may wrap always carries two tangent nodes; when it does not wrap both
sit at the segment's midpoint on the cylinder's body, where their two pulls cancel exactly
(zero force, zero moment). The topology is thus fixed at construction, and an evaluation is
a fixed sequence of small numpy operations over all muscles at once: on the development
container about 20 µs for eight straight paths and 70 µs for eight paths with six wrapped
segments (``wrenches`` adds about 7 µs, rates about 10 µs); numpy's per-call overhead, not
arithmetic, sets these numbers.

Use
---
    muscles = MuscleSet(model.muscles)
    poses = multibody.poses(q)                                  # tibia, patella
    state = muscles.evaluate(poses, {"femur": FixedPose(fR, fo)},
                             twists_from_poses(poses, qd))      # twists optional
    state.lengths, state.rates                                  # m, m/s, path order
    muscles.wrenches(state, tensions)      # {"tibia": (F, M), "patella": (F, M)}

Quadriceps split
----------------
The dissertation (Ali 2017, Ch6) splits the total quadriceps force among RF, VI, VL and VM
"from (Amis and Farahmand, 1996)" without listing the numbers. The same group's
physiological cross-section measurements were published as Farahmand, Senavongse & Amis
(1998), J Orthop Res 16(1):136–143 (doi:10.1002/jor.1100160123), whose abstract states: RF
and VI together 35 % of quadriceps strength, VL 40 %, VM 25 % (VL/VM ratio 0.90–2.18 across
specimens). Those three group fractions are used as published. The abstract does not divide
RF+VI between RF and VI; that 35 % is divided here in proportion to the in-vivo PCSAs of
Narici, Landoni & Minetti (1992), Eur J Appl Physiol 65:438–444 (RF 6.62, VI 8.35 ×10⁻³ m²),
a kneecosim choice, not a statement of either paper. The per-head lines of action of
Farahmand et al. (VMO, VML, VLL, VLO, RF+VI angles to the femoral axis) were not available
to us and are not encoded; each head's line of action is its ``MusclePath`` geometry.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from .model import MusclePath
from .wrapping import TINY, WrapGeometry, basis, wrap_local

if TYPE_CHECKING:
    from .dynamics import Pose

# -- quadriceps split --------------------------------------------------------------------------

#: Farahmand, Senavongse & Amis (1998) J Orthop Res 16:136–143, abstract: fractions of
#: quadriceps strength estimated from physiological cross-sectional areas.
QUADRICEPS_GROUPS_FARAHMAND1998: Mapping[str, float] = {"RF+VI": 0.35, "VL": 0.40, "VM": 0.25}

#: Narici, Landoni & Minetti (1992) Eur J Appl Physiol 65:438–444: in-vivo PCSA (m²), MRI.
QUADRICEPS_PCSA_NARICI1992: Mapping[str, float] = {
    "VL": 6.24e-3, "VI": 8.35e-3, "VM": 6.80e-3, "RF": 6.62e-3}


def _split_from_groups() -> dict[str, float]:
    g, a = QUADRICEPS_GROUPS_FARAHMAND1998, QUADRICEPS_PCSA_NARICI1992
    central = a["RF"] + a["VI"]
    return {"RF": g["RF+VI"] * a["RF"] / central, "VI": g["RF+VI"] * a["VI"] / central,
            "VL": g["VL"], "VM": g["VM"]}


#: Fraction of the total quadriceps force carried by each head (sums to 1).
QUADRICEPS_SPLIT: Mapping[str, float] = _split_from_groups()
QUADRICEPS_SPLIT_SOURCE = (
    "RF+VI 35 %, VL 40 %, VM 25 %: Farahmand F, Senavongse W, Amis AA (1998) Quantitative "
    "study of the quadriceps muscles and trochlear groove geometry related to instability of "
    "the patellofemoral joint. J Orthop Res 16(1):136-143, doi:10.1002/jor.1100160123 "
    "(PCSA-based; abstract). RF:VI within the 35 % in the ratio of in-vivo PCSA 6.62:8.35 "
    "from Narici MV, Landoni L, Minetti AE (1992) Eur J Appl Physiol 65:438-444 (kneecosim "
    "choice). The dissertation cites Amis & Farahmand (1996), whose numbers were not seen.")

#: The alternative that rests on one paper only: PCSA fractions of Narici et al. (1992).
QUADRICEPS_SPLIT_NARICI1992: Mapping[str, float] = {
    k: v / sum(QUADRICEPS_PCSA_NARICI1992.values()) for k, v in QUADRICEPS_PCSA_NARICI1992.items()}


def split_quadriceps(total: float,
                     split: Mapping[str, float] = QUADRICEPS_SPLIT) -> dict[str, float]:
    """Per-head forces (N) of a total quadriceps force ``total`` (N)."""
    return {name: float(total) * fraction for name, fraction in split.items()}


# -- poses -------------------------------------------------------------------------------------

class PoseLike(Protocol):
    """What a body pose must offer: ``point`` (body -> ground) and the origin ``o``."""
    o: np.ndarray

    def point(self, local: np.ndarray) -> np.ndarray: ...


class FixedPose:
    """A pose that does not move (ground, the rig's fixed femur)."""

    def __init__(self, R: np.ndarray | None = None, o: np.ndarray | None = None) -> None:
        self.R = np.eye(3) if R is None else np.asarray(R, dtype=float)
        self.o = np.zeros(3) if o is None else np.asarray(o, dtype=float)

    def point(self, local: np.ndarray) -> np.ndarray:
        return local @ self.R.T + self.o


GROUND = FixedPose()

Twist = tuple[np.ndarray, np.ndarray]     # (angular velocity, velocity of pose.o), ground


def twists_from_poses(poses: Mapping[str, Pose], qd: np.ndarray) -> dict[str, Twist]:
    """(ω, v_o) per body from ``dynamics.Pose`` Jacobians (``Jw``, ``Jv``) and q̇."""
    return {name: (p.Jw @ qd, p.Jv @ qd) for name, p in poses.items()}


# -- the muscle set ----------------------------------------------------------------------------

_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
_CROSS = _EPS.transpose(1, 2, 0).reshape(9, 3)     # (a ⊗ b) @ _CROSS = a × b


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross costs ~15 µs on arrays this small; an outer product and one matmul ~3 µs
    return (a[:, :, None] * b[:, None, :]).reshape(-1, 9) @ _CROSS


@dataclass
class MuscleState:
    """One evaluation of every path.

    ``lengths`` (m) and ``rates`` (m/s; None without twists) are in path order; ``wrapped``
    says which base segments (slots) wrap. Wrenches come from ``MuscleSet.wrenches``."""
    names: tuple[str, ...]
    bodies: tuple[str, ...]
    lengths: np.ndarray
    rates: np.ndarray | None
    moving: tuple[str, ...]
    wrapped: np.ndarray
    rows: np.ndarray             # node positions (ground), indexed by the set's rows
    origins: np.ndarray          # (n_bodies, 3) pose.o
    unit_ground: np.ndarray      # (n_muscles, n_bodies, 6): unit-tension wrench, moment
    #                              about the ground origin (shifted to pose.o on output)
    _set: "MuscleSet"
    _wrap: WrapGeometry | None
    _chosen: np.ndarray | None   # (n_slots,) pair used by each slot
    _centres: np.ndarray | None
    _frames: np.ndarray | None

    def length(self, name: str) -> float:
        return float(self.lengths[self._set.index[name]])

    def is_wrapping(self, name: str) -> bool:
        return bool(self.wrapped[self._set._slots_of[self._set.index[name]]].any())

    @property
    def unit_wrenches(self) -> np.ndarray:
        """(n_muscles, n_bodies, 6): (force, moment about ``pose.o``) per unit tension, in
        ground; equal to −∂L/∂(translation, rotation about pose.o) of each body."""
        out = self.unit_ground.copy()
        F = out[..., :3]
        o = np.broadcast_to(self.origins, F.shape)
        out[..., 3:] -= _cross(o.reshape(-1, 3), F.reshape(-1, 3)).reshape(F.shape)
        return out

    def path(self, name: str, arc_points: int = 8) -> np.ndarray:
        """Ordered ground points of a muscle's current path: defined points, and for each
        wrapped base segment its tangent points with ``arc_points`` helix samples between."""
        ms = self._set
        out = []
        for kind, row, slot in ms._path_layout[ms.index[name]]:
            if kind == "point":
                out.append(self.rows[row][None])
            elif self.wrapped[slot]:
                assert self._wrap is not None and self._chosen is not None
                w, k = self._wrap, int(self._chosen[slot])
                B, c = self._frames[k], self._centres[k]
                f = np.arange(1, arc_points + 1) / (arc_points + 1)
                t = w.t1[k] * np.exp(1j * w.dtheta[k] * f)
                loc = np.stack((t.real, t.imag, w.z1[k] + (w.z2[k] - w.z1[k]) * f), axis=1)
                out += [w.T1[k][None], c + loc @ B, w.T2[k][None]]
        return np.concatenate(out, axis=0)


class MuscleSet:
    """All muscle paths of a knee, evaluated together.

    ``body_of_point`` maps the body names used in the paths to the names of the poses that
    move them (e.g. {"pelvis": "ground"} when the hip is fixed to the rig); names it does
    not map are used as they are. It may also be a function of the name."""

    def __init__(self, paths: Sequence[MusclePath],
                 body_of_point: Mapping[str, str] | Callable[[str], str] | None = None) -> None:
        if body_of_point is None:
            resolve: Callable[[str], str] = lambda name: name
        elif callable(body_of_point):
            resolve = body_of_point
        else:
            mapping = dict(body_of_point)
            resolve = lambda name: mapping.get(name, name)
        self.paths = tuple(paths)
        self.names = tuple(p.name for p in self.paths)
        if len(set(self.names)) != len(self.names):
            raise ValueError("muscle names must be unique")
        self.index = {n: i for i, n in enumerate(self.names)}

        # Rows: every local point (defined points, cylinder centres and frame tips) grouped
        # by body, then a block of T1 rows and a block of T2 rows, one per slot. A path node
        # *is* a row, so transforming the bodies places the nodes without a gather.
        bodies: list[str] = []
        local: list[list[np.ndarray]] = []
        row_of: list[tuple[int, int]] = []          # (body, index in its block) per item

        def body_id(name: str) -> int:
            b = resolve(name)
            if b not in bodies:
                bodies.append(b)
                local.append([])
            return bodies.index(b)

        def add_local(b: int, v: np.ndarray) -> int:
            local[b].append(np.asarray(v, dtype=float).reshape(3))
            row_of.append((b, len(local[b]) - 1))
            return len(row_of) - 1                   # item id, mapped to a row below

        pieces: list[tuple[tuple[str, int], tuple[str, int]]] = []
        piece_muscle: list[int] = []
        slot_rows: list[list[int]] = []              # muscle, P item, S item
        slot_cyls: list[list[int]] = []
        cyl_items: list[tuple[int, int, int, int]] = []   # centre, e1, e2, axis tips
        cyl_body: list[int] = []
        cyl_radius: list[float] = []
        layouts: list[list[tuple[str, int, int]]] = []
        slots_of: list[list[int]] = []

        for m, path in enumerate(self.paths):
            if len(path.points) < 2:
                raise ValueError(f"muscle '{path.name}' needs an origin and an insertion")
            cyls = []
            for w in path.wrap:
                axis = np.asarray(w.axis, dtype=float).reshape(3)
                if not np.any(axis) or w.radius <= 0.0 or w.side not in (1, -1):
                    raise ValueError(f"muscle '{path.name}': a wrap cylinder needs a nonzero "
                                     "axis, a positive radius and side +1 or -1")
                b = body_id(w.body)
                centre = np.asarray(w.centre, dtype=float).reshape(3)
                # the frame travels as points so that poses need only ``point``; its
                # e2 is mirrored by the side so that every wrap is right-handed in it
                frame = basis(axis)
                frame[1] *= w.side
                cyl_items.append((add_local(b, centre), add_local(b, centre + frame[0]),
                                  add_local(b, centre + frame[1]),
                                  add_local(b, centre + frame[2])))
                cyl_body.append(b)
                cyl_radius.append(float(w.radius))
                cyls.append(len(cyl_body) - 1)
            layout: list[tuple[str, int, int]] = []
            point_items: list[int] = []
            slots_here: list[int] = []
            for j, (body, pt) in enumerate(path.points):
                item = add_local(body_id(body), pt)
                point_items.append(item)
                layout.append(("point", item, -1))
                if cyls and j < len(path.points) - 1:
                    slot_rows.append([m, item, -1])
                    slot_cyls.append(cyls)
                    slots_here.append(len(slot_rows) - 1)
                    layout.append(("slot", -1, len(slot_rows) - 1))
            for j in range(len(point_items) - 1):
                P, S = point_items[j], point_items[j + 1]
                if cyls:
                    s = slots_here[j]
                    slot_rows[s][2] = S
                    # the arc T1→T2 is no piece: it carries no force of its own
                    pieces += [(("item", P), ("t1", s)), (("t2", s), ("item", S))]
                    piece_muscle += [m, m]
                else:
                    pieces.append((("item", P), ("item", S)))
                    piece_muscle.append(m)
            layouts.append(layout)
            slots_of.append(slots_here)

        self.bodies = tuple(bodies)
        self.body_index = {b: i for i, b in enumerate(bodies)}
        nb = len(bodies)
        self._nb, self._n_m = nb, len(self.paths)
        offsets = np.cumsum([0] + [len(v) for v in local])
        n_local = int(offsets[-1])
        self._n_slots = n_slots = len(slot_rows)
        self._n_rows = n_local + 2 * n_slots
        self._t1 = slice(n_local, n_local + n_slots)
        self._t2 = slice(n_local + n_slots, n_local + 2 * n_slots)
        item_row = np.array([offsets[b] + k for b, k in row_of], dtype=np.intp)

        def row(ref: tuple[str, int]) -> int:
            kind, k = ref
            if kind == "item":
                return int(item_row[k])
            return n_local + k + (n_slots if kind == "t2" else 0)

        self._slots_of = [np.array(s, dtype=np.intp) for s in slots_of]
        self._poses = [(b, name, slice(int(offsets[b]), int(offsets[b + 1])),
                        np.array(local[b]).reshape(-1, 3)) for b, name in enumerate(bodies)]
        self._path_layout = [[(kind, int(item_row[it]) if kind == "point" else -1, s)
                              for kind, it, s in lay] for lay in layouts]
        # ground rows never move: place them once
        self._template = np.zeros((self._n_rows, 3))
        for b, name, sl, loc in self._poses:
            if name == "ground":
                self._template[sl] = loc

        row_body = np.repeat(np.arange(nb), np.diff(offsets)).astype(np.intp)
        rs = np.array(slot_rows, dtype=np.intp).reshape(-1, 3)
        self._slot_muscle = rs[:, 0]
        self._slot_P, self._slot_S = item_row[rs[:, 1]], item_row[rs[:, 2]]
        self._cyl_body = np.array(cyl_body, dtype=np.intp)
        ci = np.array(cyl_items, dtype=np.intp).reshape(-1, 4)
        self._cyl_c = item_row[ci[:, 0]]
        self._cyl_frame = item_row[ci[:, 1:]]                # (n_cyl, 3): e1, σe2, a tips
        # tangent rows sit on the body of the cylinder in use; that is static when all
        # candidate cylinders of a slot share one body (the usual case)
        first_body = np.array([cyl_body[c[0]] for c in slot_cyls], dtype=np.intp)
        self._row_body = np.concatenate([row_body, first_body, first_body])
        self._static_bodies = all(len({cyl_body[c] for c in cs}) == 1 for cs in slot_cyls)

        # (slot, candidate cylinder) pairs on a padded grid: the first engaged column wins
        width = max((len(c) for c in slot_cyls), default=0)
        self._width = width
        grid_cyl = np.zeros((n_slots, width), dtype=np.intp)
        valid = np.zeros((n_slots, width), dtype=bool)
        for s, cs in enumerate(slot_cyls):
            grid_cyl[s, :len(cs)] = cs
            valid[s, :len(cs)] = True
        pc = self._pair_cyl = grid_cyl.ravel()
        valid = valid.ravel()
        radius = np.array(cyl_radius)
        self._pair_radius = np.where(valid, radius[pc], 0.0) if pc.size else np.zeros(0)
        # one gather per evaluation: P, S, centre, e1, σe2, axis tips of every pair
        self._pair_rows = np.concatenate(
            (np.repeat(self._slot_P, width)[:, None], np.repeat(self._slot_S, width)[:, None],
             self._cyl_c[pc][:, None], self._cyl_frame[pc].reshape(-1, 3)), axis=1) \
            if pc.size else np.zeros((0, 6), np.intp)
        self._slot_first_pair = np.arange(n_slots) * width

        self._piece_a = np.array([row(p[0]) for p in pieces], dtype=np.intp)
        self._piece_b = np.array([row(p[1]) for p in pieces], dtype=np.intp)
        self._piece_muscle = np.array(piece_muscle, dtype=np.intp)
        self._signs = self._piece_signs(self._row_body)

    def _piece_signs(self, row_body: np.ndarray) -> np.ndarray:
        """(n_m·n_b, n_pieces): piece i pulls its start toward its end (+u_i on the start's
        body) and its end back (−u_i on the end's body). The end's moment is taken at the
        start too: (x_a + ℓu) × u = x_a × u, so one cross product per piece serves both."""
        n_p = len(self._piece_a)
        G = np.zeros((self._n_m, self._nb, n_p))
        cols = np.arange(n_p)
        np.add.at(G, (self._piece_muscle, row_body[self._piece_a], cols), 1.0)
        np.add.at(G, (self._piece_muscle, row_body[self._piece_b], cols), -1.0)
        return G.reshape(-1, n_p)

    def __len__(self) -> int:
        return len(self.paths)

    def evaluate(self, moving: Mapping[str, PoseLike],
                 fixed: Mapping[str, PoseLike] | None = None,
                 twists: Mapping[str, Twist] | None = None) -> MuscleState:
        """Paths, lengths, unit wrenches and (with ``twists`` of the moving bodies)
        lengthening rates. Bodies in ``moving`` get wrenches; those in ``fixed`` only place
        points; "ground" defaults to the identity pose."""
        fixed = fixed or {}
        X = self._template.copy()
        origins = np.zeros((self._nb, 3))
        for b, name, sl, loc in self._poses:
            pose = moving.get(name)
            if pose is None:
                pose = fixed.get(name)
                if pose is None:
                    if name == "ground":
                        continue                      # template rows, origin 0
                    raise KeyError(f"no pose given for body '{name}' (muscle paths use "
                                   f"{', '.join(self.bodies)})")
            X[sl] = pose.point(loc)
            origins[b] = pose.o

        n_slots = self._n_slots
        wrapped = np.zeros(n_slots, dtype=bool)
        wrap = chosen = centres = frames = None
        arc = None
        signs = self._signs
        if n_slots:
            G = X[self._pair_rows]                             # (K, 6, 3)
            cP = G[:, 2]
            BP = G[:, 3:] - cP[:, None, :]                     # rows e1, σe2, a (ground)
            L = (G[:, :2] - cP[:, None, :]) @ BP.transpose(0, 2, 1)
            # idle slots: both tangent rows at the midpoint, where their pulls cancel
            mid = 0.5 * (G[self._slot_first_pair, 0] + G[self._slot_first_pair, 1])
            engaged, wrap = wrap_local(L, cP, BP, self._pair_radius)
            if wrap is None:
                X[self._t1] = X[self._t2] = mid
            else:
                if self._width == 1:                           # pairs are the slots
                    wrapped, chosen = engaged, self._slot_first_pair
                    T1, T2, arcs = wrap.T1, wrap.T2, wrap.arc
                else:
                    grid = engaged.reshape(n_slots, self._width)
                    wrapped = grid.any(axis=1)
                    chosen = self._slot_first_pair + grid.argmax(axis=1)
                    T1, T2, arcs = wrap.T1[chosen], wrap.T2[chosen], wrap.arc[chosen]
                use = wrapped[:, None]
                X[self._t1] = np.where(use, T1, mid)
                X[self._t2] = np.where(use, T2, mid)
                arc = np.bincount(self._slot_muscle, np.where(wrapped, arcs, 0.0),
                                  minlength=self._n_m)
                if not self._static_bodies:
                    row_body = self._row_body.copy()
                    cb = self._cyl_body[self._pair_cyl[chosen]]
                    row_body[self._t1] = row_body[self._t2] = cb
                    signs = self._piece_signs(row_body)
                centres, frames = cP, BP                       # only to draw arcs

        Xa = X[self._piece_a]
        D = X[self._piece_b] - Xa
        ell = np.sqrt((D * D).sum(axis=1))
        U = D / np.maximum(ell, TINY)[:, None]
        lengths = np.bincount(self._piece_muscle, ell, minlength=self._n_m)
        if arc is not None:
            lengths += arc
        unit = (signs @ np.concatenate((U, _cross(Xa, U)), axis=1)).reshape(
            self._n_m, self._nb, 6)

        rates = None
        if twists is not None:
            # referred to the ground origin, as the unit moments are: v₀ = v_o − ω × o
            tw = np.zeros((self._nb, 6))
            for name, (omega, v_o) in twists.items():
                b = self.body_index.get(name)
                if b is not None and name in moving:
                    tw[b, :3], tw[b, 3:] = v_o, omega
            tw[:, :3] -= _cross(tw[:, 3:], origins)
            rates = -(unit.reshape(self._n_m, -1) @ tw.ravel())

        return MuscleState(self.names, self.bodies, lengths, rates, tuple(moving), wrapped,
                           X, origins, unit, self, wrap, chosen, centres, frames)

    def tensions(self, values: Mapping[str, float] | Sequence[float] | np.ndarray) -> np.ndarray:
        """Tension array in path order from an array or a name -> N mapping (missing = 0)."""
        if isinstance(values, Mapping):
            unknown = set(values) - set(self.index)
            if unknown:
                raise KeyError(f"unknown muscles: {', '.join(sorted(unknown))}")
            return np.array([float(values.get(n, 0.0)) for n in self.names])
        t = np.asarray(values, dtype=float)
        if t.shape != (len(self.paths),):
            raise ValueError(f"expected {len(self.paths)} tensions, got shape {t.shape}")
        return t

    def wrenches(self, state: MuscleState,
                 tensions: Mapping[str, float] | Sequence[float] | np.ndarray,
                 include_fixed: bool = False) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """(force, moment about ``pose.o``) in ground on every moving body; with
        ``include_fixed`` on every body the paths touch as well (reactions of fixed ones)."""
        W = (self.tensions(tensions) @ state.unit_ground.reshape(self._n_m, -1)).reshape(
            self._nb, 6)
        F = W[:, :3]
        M = W[:, 3:] - _cross(state.origins, F)      # about pose.o instead of ground 0
        out = {name: (np.zeros(3), np.zeros(3)) for name in state.moving}
        for b, name in enumerate(self.bodies):
            if include_fixed or name in out:
                out[name] = (F[b], M[b])
        return out


# -- quadriceps excursion and the MLR servo ------------------------------------------------------

#: Name of a combined quadriceps tendon path, if the model has one (the MLR pulls the combined
#: RF+VI tendon, Ali2017 Ch3.3.1); otherwise the mean of the RF and VI paths stands for it.
QUADRICEPS_TENDON = "RF+VI"


def quadriceps_length(state: MuscleState, tendon: str = QUADRICEPS_TENDON,
                      heads: tuple[str, ...] = ("RF", "VI")) -> float:
    """Length (m) of the quadriceps tendon path the rig pulls: the ``tendon`` path if it
    exists, else the mean length of the ``heads`` paths. A single clamp on RF+VI moves both
    heads together; their mean is the clamp's displacement when the two differ slightly."""
    names = state._set.index
    if tendon in names:
        return state.length(tendon)
    missing = [h for h in heads if h not in names]
    if missing:
        raise KeyError(f"no '{tendon}' path and no {', '.join(missing)} path")
    return float(np.mean([state.length(h) for h in heads]))


def quadriceps_excursion(length0: float, length: float | np.ndarray) -> float | np.ndarray:
    """Excursion (m) = L(t0) − L(t): positive when the quadriceps path shortens (the knee
    extends, or the MLR motor winds the tendon in)."""
    return length0 - length


def excursion_force(length: float | np.ndarray, rate: float | np.ndarray,
                    target_length: float | np.ndarray, stiffness: float,
                    damping: float) -> float | np.ndarray:
    """Quadriceps tension (N) of the MLR's stepper motor and in-line load cell, modelled as a
    stiff tension-only servo: max(0, k (L − L_target) + c L̇).

    The motor imposes the measured excursion, so the cable end sits where the path length
    would be L_target = L(t0) − excursion(t); if the knee holds the path longer than that, the
    cable (with the load cell in series) stretches by L − L_target and pulls with k times it,
    damped by c L̇. A slack cable (L < L_target) pulls nothing. The result is what the load
    cell reads, and is the output compared with it."""
    f = stiffness * (np.asarray(length, dtype=float) - target_length) + damping * np.asarray(
        rate, dtype=float)
    out = np.maximum(f, 0.0)
    return float(out) if out.ndim == 0 else out
