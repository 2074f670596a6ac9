"""Elastic-foundation contact between the articular surfaces of two rigid bodies.

Bei & Fregly (Med Eng Phys 26, 2004), as in OpenSim-JAM's Smith2018ArticularContactForce:
every triangle of the *casting* surface carries a pressure set by how far its centre has
sunk into the *target* surface, through an elastic layer of total thickness h
(h = h_casting + h_target, the two layers in series, unless the model says otherwise).

Geometry
--------
A casting face is in contact when its centroid lies inside (behind) the target surface:
depth d = max(0, −φ(x)), φ the target's signed distance field (``distance_field``), and
its normal faces the target's (n_cast · n_target < 0: a face seen from behind is an edge
or the far side of the sheet, not a contact). The face force acts at the centroid, along
the target's outward normal at that point (the normalised field gradient), with magnitude
w·P·A: pushing the casting body out of the target. The target receives the opposite force
at the same point, so Newton's third law holds for moments about any point.

The share w ∈ [0, 1] is 1 in any ordinary contact and makes the force continuous where it
would otherwise jump: w = S((|∇φ| − 0.25)/0.5) · S(−n_cast·n_target / 0.1), S the
smoothstep (``contact_kernel``). The first factor: in the cell at an open sheet's rim the
nodes' normals flip, the interpolated gradient shrinks to nothing and its direction turns
through 180°; the pressure fades there instead of acting along that direction (measured: a
meniscus face behind the femoral cartilage's rim, 0.42 N, turned from facing to culled in
a 2 µm slide, so the quasi-static solver stalled on the jump at 0.13 N). The second: a
face turning edge-on fades out instead of being culled at once. The depth, pressure,
energy and stiffness of a face are its law's × w (its depth is the field's).

The centre of pressure is ∫P·x dA / ∫P dA, i.e. the casting centroids weighted by their
face loads P·A.

Pressure laws (K = E(1−ν)/((1+ν)(1−2ν)), the confined-compression modulus)
--------------------------------------------------------------------------
* linear:     P = K·d/h,             energy density W = K·d²/(2h),  dP/dd = K/h
* nonlinear:  P = −K·ln(1 − d/h),    W = K·((h − d)·ln(1 − d/h) + d), dP/dd = K/(h − d)
  The log law is singular at d = h. Beyond d_cap = ``depth_cap``·h (default 0.99 h) it
  continues along its tangent at d_cap (P, W and dP/dd stay finite and continuous), so an
  integrator that overshoots gets a large restoring force instead of NaN. Any face with
  d ≥ h means the layers have been squeezed through — the bodies are passing through
  each other — and sets ``ContactResult.through`` so the caller can stop with a message.
  ``through`` is also set when the depth reaches what the target's field resolves
  (its padding), since deeper overlaps read as clamped values there.

Damping (optional, ``damping`` = c in s/m, default 0): Hunt–Crossley, P_total =
P_elastic·(1 + c·ḋ), ḋ the face's penetration rate; clipped at 0 so a fast separation
never pulls. Chosen over a linear c·ḋ·A because it vanishes with the pressure at the edge of
the contact patch (no force jump when a face enters contact) and scales with the load.
For small c·v the coefficient of restitution is about e ≈ 1 − (2/3)·c·v_impact (Hunt &
Crossley 1975; Marhefka & Orin 1999): c = 1 s/m loses ~7 % of a 0.1 m/s impact speed.

Friction (μ = ``ContactPair.friction``, 0.01 for cartilage): a regularised Coulomb force
on each face opposing its sliding velocity relative to the target, magnitude
μ·P_total·A·tanh(|v_t|/v_ref). With v_ref = 10 mm/s (default, ``friction_velocity``) the
force is 96 % of Coulomb's at 20 mm/s of sliding and 99.99 % at 50 mm/s, yet smooth
through zero velocity. Its slope μ·P·A/v_ref is a viscous coefficient an explicit
integrator must resolve — ``damping_estimate`` reports it with the normal damping; a
smaller v_ref is closer to Coulomb and stiffer.

Velocities are optional: without them (all None) only the elastic force is computed.
All vectors are in ground unless the name says otherwise; poses are body -> ground
(x_ground = R·x_body + p); angular velocities are in ground.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from . import contact_kernel
from .contact_kernel import (
    AREA,
    COP,
    COP_CASTING,
    DAMPING,
    ENERGY,
    FORCE,
    LOAD,
    MAX_DEPTH,
    MAX_PRESSURE,
    MOMENT,
    NORMAL,
    STIFFNESS,
)
from .distance_field import DistanceField
from .dynamics import _cross3
from .model import ContactPair


def confined_modulus(youngs_modulus: float, poissons_ratio: float) -> float:
    """K = E(1−ν)/((1+ν)(1−2ν)) (Pa): the elastic foundation's spring constant per unit
    relative compression."""
    nu = poissons_ratio
    if not (-1.0 < nu < 0.5):
        raise ValueError(f"Poisson's ratio {nu} outside (-1, 0.5)")
    return youngs_modulus * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))


@dataclass
class ContactResult:
    """What one contact pair does at one instant. Ground frame unless stated."""
    force: np.ndarray            # (3,) N, on the casting body
    moment: np.ndarray           # (3,) N·m, on the casting body about its origin
    force_target: np.ndarray     # (3,) N, on the target body (= −force)
    moment_target: np.ndarray    # (3,) N·m, on the target body about its origin
    normal_force: float          # N, |Σ normal face forces| (without friction)
    area: float                  # m², sum of the areas of the faces in contact
    cop: np.ndarray              # (3,) m, ∫P·x dA / ∫P dA over the casting faces; nan if none
    cop_casting: np.ndarray      # (3,) m, the same in the casting body frame
    max_pressure: float          # Pa
    max_depth: float             # m
    energy: float                # J, elastic energy stored in the layers
    stiffness: float             # N/m, Σ dP/dd·A over the faces in contact
    damping: float               # N·s/m, Σ of the faces' viscous slopes (normal + friction)
    through: bool                # some face at depth ≥ h: the bodies pass through
    contact_faces: np.ndarray    # (k,) indices of the casting faces in contact
    face_pressure: np.ndarray    # (k,) Pa, of the faces in contact
    face_depth: np.ndarray       # (k,) m, of the faces in contact
    n_faces: int                 # faces of the casting mesh
    #: (6, 6) −∂(force, moment about the casting origin)/∂(translation, rotation) of the
    #: casting body, normal part (when asked for)
    stiffness_matrix: np.ndarray | None = None

    @property
    def pressure(self) -> np.ndarray:
        """(n_faces,) Pa, per casting face (0 out of contact)."""
        out = np.zeros(self.n_faces)
        out[self.contact_faces] = self.face_pressure
        return out

    @property
    def depth(self) -> np.ndarray:
        """(n_faces,) m, per casting face (0 out of contact)."""
        out = np.zeros(self.n_faces)
        out[self.contact_faces] = self.face_depth
        return out

    @property
    def in_contact(self) -> bool:
        return self.contact_faces.size > 0


def stiffness_estimate(result: ContactResult) -> float:
    """Contact stiffness Σ dP/dd·A (N/m) over the faces in contact: with the lighter
    body's mass m, an explicit integrator needs dt < 2·sqrt(m/k) (less, in practice)."""
    return result.stiffness


def damping_estimate(result: ContactResult) -> float:
    """Equivalent viscous coefficient (N·s/m) of the contact's damping and regularised
    friction, Σ (c·P·A + μ·P·A/v_ref): explicit integration needs dt < 2·m/b."""
    return result.damping


class ContactModel:
    """Precomputed elastic-foundation contact of one ``ContactPair``; call
    :meth:`evaluate` every step.

    ``field``: a prebuilt ``DistanceField`` of the target (share one between pairs with
    the same target surface); otherwise built at ``spacing`` (m) with ``padding`` (m,
    default h + max(1 mm, 2 cells)), cached in ``cache_dir`` when given."""

    def __init__(self, pair: ContactPair, *, thickness: float | None = None,
                 spacing: float = 5e-4, padding: float | None = None,
                 cache_dir: str | os.PathLike | None = None,
                 field: DistanceField | None = None, damping: float = 0.0,
                 friction_velocity: float = 0.01, depth_cap: float = 0.99,
                 cull_backfaces: bool = True) -> None:
        self.pair = pair
        self.h = float(thickness if thickness is not None
                       else pair.casting.thickness + pair.target.thickness)
        if self.h <= 0:
            raise ValueError(f"{pair.name}: layer thickness must be > 0, got {self.h}")
        if pair.law not in ("linear", "nonlinear"):
            raise ValueError(f"{pair.name}: law must be 'linear' or 'nonlinear', got {pair.law!r}")
        if not (0.0 < depth_cap < 1.0):
            raise ValueError("depth_cap must be in (0, 1)")
        if friction_velocity <= 0:
            raise ValueError("friction_velocity must be > 0")
        self.law = pair.law
        self.K = confined_modulus(pair.youngs_modulus, pair.poissons_ratio)
        self.mu = float(pair.friction)
        self.c = float(damping)
        self.v_ref = float(friction_velocity)
        self.cull = bool(cull_backfaces)

        # Tangent continuation of the log law beyond d_cap (module doc).
        self.d_cap = depth_cap * self.h
        self._P_cap = -self.K * np.log1p(-depth_cap)
        self._k_cap = self.K / (self.h - self.d_cap)
        self._W_cap = self.K * ((self.h - self.d_cap) * np.log1p(-depth_cap) + self.d_cap)

        v = np.asarray(pair.casting.vertices, dtype=np.float64)
        f = np.asarray(pair.casting.faces, dtype=np.int64)
        tri = v[f]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        twice_area = np.linalg.norm(cross, axis=1)
        keep = twice_area > 0.0
        self.face_index = np.nonzero(keep)[0]    # casting faces that can carry pressure
        self.n_faces = f.shape[0]
        self.centroids = tri[keep].mean(axis=1)                       # (n, 3) casting frame
        self.areas = 0.5 * twice_area[keep]                           # (n,) m²
        self.normals = cross[keep] / twice_area[keep, None]           # (n, 3) unit

        if field is None:
            tv = np.asarray(pair.target.vertices, dtype=np.float64)
            pad = padding if padding is not None else self.h + max(1e-3, 2.0 * spacing)
            field = DistanceField.build(tv, pair.target.faces, spacing=spacing, padding=pad,
                                        cache_dir=cache_dir)
        self.field = field
        # Depth at which a face is reported as passing through: the layer thickness, or
        # the deepest overlap the field still resolves (clamped beyond its band).
        self.through_depth = min(self.h, field.band - field.spacing)
        # what the compiled loop reads and writes (contact_kernel), allocated once
        self._lookup = field.lookup_arrays()
        self._law = 0 if self.law == "linear" else 1
        self._velocity = np.zeros((4, 3))
        n = self.centroids.shape[0]
        self._faces = np.empty(n, dtype=np.int64)
        self._pressure, self._depth = np.empty(n), np.empty(n)
        self._stiffness = np.zeros((6, 6))

    # ........................................................................ laws
    def pressure_law(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pressure P (Pa), its slope dP/dd (Pa/m) and the energy per area W (J/m²) at
        depths ``d`` ≥ 0 (m)."""
        d = np.asarray(d, dtype=np.float64)
        if self.law == "linear":
            k = self.K / self.h
            return k * d, np.full_like(d, k), 0.5 * k * d * d
        lo = np.minimum(d, self.d_cap)
        r = np.log1p(-lo / self.h)
        P = -self.K * r
        dP = self.K / (self.h - lo)
        W = self.K * ((self.h - lo) * r + lo)
        over = d > self.d_cap
        if np.any(over):
            e = d[over] - self.d_cap
            P[over] = self._P_cap + self._k_cap * e
            dP[over] = self._k_cap
            W[over] = self._W_cap + self._P_cap * e + 0.5 * self._k_cap * e * e
        return P, dP, W

    # ........................................................................ step
    def evaluate(self, R_c: np.ndarray, p_c: np.ndarray, R_t: np.ndarray, p_t: np.ndarray,
                 v_c: np.ndarray | None = None, w_c: np.ndarray | None = None,
                 v_t: np.ndarray | None = None, w_t: np.ndarray | None = None,
                 want_stiffness: bool = False) -> ContactResult:
        """Contact of the casting body at pose (R_c, p_c) with the target at (R_t, p_t)
        (body -> ground). Optional ground-frame linear velocities of the body origins and
        angular velocities, for friction and damping (None: zero; all None: elastic only).
        ``want_stiffness``: also the casting body's 6×6 normal stiffness against a fixed
        target (``ContactResult.stiffness_matrix``, see ``contact_kernel``)."""
        R_c = np.asarray(R_c, dtype=np.float64)
        R_t = np.asarray(R_t, dtype=np.float64)
        p_c = np.asarray(p_c, dtype=np.float64)
        p_t = np.asarray(p_t, dtype=np.float64)
        if not (np.isfinite(R_c).all() and np.isfinite(R_t).all()
                and np.isfinite(p_c).all() and np.isfinite(p_t).all()):
            raise ValueError(f"{self.pair.name}: non-finite body pose")

        moving = any(v is not None for v in (v_c, w_c, v_t, w_t))
        velocity = self._velocity
        for row, v in enumerate((v_c, w_c, v_t, w_t)):
            velocity[row] = 0.0 if v is None else v
        totals = np.empty(contact_kernel.N_TOTALS)
        k = contact_kernel.contact_loads(
            self.centroids, self.normals, self.areas, R_c, p_c, R_t, p_t, velocity, moving,
            *self._lookup, self.cull, self._law, self.K, self.h, self.d_cap, self._P_cap,
            self._k_cap, self._W_cap, self.c, self.mu, self.v_ref,
            self._faces, self._pressure, self._depth, totals, self._stiffness,
            want_stiffness)
        sel = self._faces[:k]
        F = totals[FORCE:FORCE + 3].copy()
        T = totals[MOMENT:MOMENT + 3]                  # about the ground origin
        load = totals[LOAD]
        if load > 0.0:
            cop = totals[COP:COP + 3] / load
            cop_c = totals[COP_CASTING:COP_CASTING + 3] / load
        else:
            cop = np.full(3, np.nan)
            cop_c = np.full(3, np.nan)
        faces = self.face_index[sel]
        max_depth = float(totals[MAX_DEPTH])
        return ContactResult(
            force=F, moment=T - _cross3(p_c, F),
            force_target=-F, moment_target=-(T - _cross3(p_t, F)),
            normal_force=float(np.linalg.norm(totals[NORMAL:NORMAL + 3])),
            area=float(totals[AREA]), cop=cop, cop_casting=cop_c,
            max_pressure=float(totals[MAX_PRESSURE]), max_depth=max_depth,
            energy=float(totals[ENERGY]), stiffness=float(totals[STIFFNESS]),
            damping=float(totals[DAMPING]),
            through=max_depth >= self.through_depth, contact_faces=faces,
            face_pressure=self._pressure[:k].copy(), face_depth=self._depth[:k].copy(),
            n_faces=self.n_faces,
            stiffness_matrix=self._stiffness.copy() if want_stiffness else None,
        )
