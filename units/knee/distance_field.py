"""Signed distance field of a triangulated surface on a regular grid, for penalty contact.

The contact model asks "how far inside the target surface is this point, and which way is
out?" for every casting triangle at every step. Answering that against the mesh itself costs
a spatial search per point; a field precomputed once on a grid fixed to the target body turns
it into one trilinear interpolation (8 gathers) per point.

Sign convention
---------------
Positive in front of the surface (the side its outward normals point to), negative behind.
Faces are counter-clockwise seen from the front (``Surface``).

* Closed (watertight) meshes: the sign of (p − q)·n̂, where q is the closest point on the
  mesh and n̂ the angle-weighted pseudo-normal of the feature q lies on (face interior, edge
  or vertex). Bærentzen & Aanæs (IEEE TVCG 11(3), 2005) prove this sign is exact for any
  closed manifold mesh, including at edges and vertices, where the plain normal of the
  closest *face* fails.
* Open meshes (cartilage and implant contact sheets): "behind" is only defined where the
  point projects onto the sheet. A point whose closest feature is an interior face, edge
  or vertex gets the pseudo-normal sign as above; a point whose closest feature lies on the
  sheet's *boundary* (a boundary edge or vertex) is beyond the sheet's rim and is given a
  positive (unsigned) distance — no contact past the edge of the cartilage. The field is
  therefore discontinuous on the surface swept by the rim along its normals behind the
  sheet (between −d and +d over one grid cell after interpolation); contact forces ramp
  down over that cell, a property of any open-sheet elastic foundation.

Exact distances at the nodes
----------------------------
The closest point on a triangle is computed exactly (Ericson, Real-Time Collision
Detection, §5.1.5, with the Voronoi region — face, edge or vertex — it falls in). Which
triangle: (1) a seed, the triangle of the nearest of a dense lattice of surface samples
(≤ half the grid spacing apart, snapped to nodes, then a Euclidean distance transform);
(2) a walk: replace the triangle by the best of its vertex ring (all triangles sharing a
vertex with it) until that stops improving; (3) a propagation over the grid: every node
tries its six neighbours' triangles, repeated on the nodes next to a change, until none
improves. The walk alone stops in a local minimum on ~0.3 % of the band nodes of a
femoral component (behind tightly curved regions, or where two parts of the sheet are
about equally far); with the propagation, 0 of 2000 checked nodes differ from a brute
force over all triangles. Build cost is ~4 µs per band node on one core (femoral
component, 25k faces, 0.5 mm: see ``benchmarks/contact_scaling.py``).

Faces must share vertices (an STL triangle soup must be merged first), otherwise every
edge counts as a rim. Zero-area triangles are ignored for the distance.

Interpolation error
-------------------
Trilinear interpolation of a C² function has error ≤ (s²/8)·Σᵢ max|∂²f/∂xᵢ²| for grid
spacing s. For the distance to a smooth surface of principal radii ρ₁, ρ₂ the Hessian's
trace is ≤ 1/ρ₁ + 1/ρ₂, so |error| ≤ s²/8·(1/ρ₁ + 1/ρ₂) (≤ s²/(4ρ) for a sphere); a
plane is reproduced exactly. Example: s = 0.5 mm, ρ = 20 mm → ≤ 1.6 µm, against overlaps of
0.1–1 mm. A *mesh* adds creases: behind a facetted convex surface (inside it) the distance
is the minimum over face planes, with a kink of slope jump θ (the dihedral angle between
neighbouring faces, ≈ edge length / ρ) on the medial planes between faces, where the
error is up to ≈ s·θ/4. For edge 1 mm, ρ = 20 mm, s = 0.5 mm: ≈ 6 µm. Measured on
spheres in the tests (``test_field_interpolation_error``).

Gradients are the exact unit direction (p − q)/|p − q| · sign stored at the nodes and
interpolated trilinearly (not normalised): a continuous normal field, second-order
accurate, instead of the piecewise-constant derivative of the trilinear distance. The
price is that the normal equals the gradient of the interpolated distance only to O(s²);
energy bookkeeping is consistent to that order (exactly, for a plane).

Exact values are computed at the nodes within ``padding`` + 2 cells of the surface (the
band contact can reach); the nodes beyond hold ± that band distance, the sign of each
connected far region taken from the band nodes around it (negative deep inside a closed
bone), and a zero gradient. The grid spans the mesh's bounding box plus ``padding`` on
every side: padding must cover the deepest penetration to be resolved (behind an open
sheet the "inside" region extends past the box). Points outside the grid get distance
+inf and zero gradient (no contact).
"""
from __future__ import annotations

import hashlib
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage, sparse
from scipy.spatial import cKDTree

#: Bump whenever the field's content for the same inputs would change (cache key).
FORMAT_VERSION = 1

# Voronoi regions of a triangle (a, b, c) returned by the closest-point routine.
_FACE, _VA, _VB, _VC, _EAB, _EBC, _ECA = range(7)


# --------------------------------------------------------------------------- mesh topology

@dataclass
class _Topology:
    """Per-triangle data for exact closest points and pseudo-normals."""
    a: np.ndarray              # (m, 3) first vertex
    ab: np.ndarray             # (m, 3)
    ac: np.ndarray             # (m, 3)
    ab2: np.ndarray            # (m,) |ab|²
    ac2: np.ndarray            # (m,) |ac|²
    abac: np.ndarray           # (m,) ab·ac
    face_normal: np.ndarray    # (m, 3) unit
    edge_normal: np.ndarray    # (m, 3, 3) pseudo-normal of edges AB, BC, CA
    vertex_normal: np.ndarray  # (m, 3, 3) pseudo-normal of vertices A, B, C
    edge_open: np.ndarray      # (m, 3) bool, edge AB, BC, CA is on the boundary
    vertex_open: np.ndarray    # (m, 3) bool, vertex A, B, C is on the boundary
    degenerate: np.ndarray     # (m,) bool, zero area
    closed: bool


def _topology(vertices: np.ndarray, faces: np.ndarray) -> _Topology:
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    ab, ac = b - a, c - a
    cross = np.cross(ab, ac)
    norm = np.linalg.norm(cross, axis=1)
    degenerate = norm <= 1e-14 * np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    # A zero-area triangle keeps its place in the adjacency (its edges are not rims) but
    # adds nothing to pseudo-normals and is moved out of reach of the distance search.
    fn = np.where(degenerate[:, None], 0.0, cross / np.where(degenerate, 1.0, norm)[:, None])
    a = np.where(degenerate[:, None], 1e6, a)

    # Edge pseudo-normal = sum of the adjacent face normals (equal weights π each).
    e = np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1).reshape(-1, 2)
    e.sort(axis=1)
    _, edge_id, edge_count = np.unique(e, axis=0, return_inverse=True, return_counts=True)
    edge_id = edge_id.reshape(-1)
    edge_sum = np.zeros((edge_count.size, 3))
    np.add.at(edge_sum, edge_id, np.repeat(fn, 3, axis=0))
    boundary_edge = edge_count == 1

    # Vertex pseudo-normal = Σ (incident angle) × face normal.
    def angle(p, q, r):  # angle at p of triangle p q r
        u, w = q - p, r - p
        return np.arctan2(np.linalg.norm(np.cross(u, w), axis=1), np.einsum("ij,ij->i", u, w))
    ang = np.stack([angle(a, b, c), angle(b, c, a), angle(c, a, b)], axis=1)
    vert_sum = np.zeros((v.shape[0], 3))
    np.add.at(vert_sum, f.reshape(-1), (ang[:, :, None] * fn[:, None, :]).reshape(-1, 3))
    boundary_vertex = np.zeros(v.shape[0], dtype=bool)
    boundary_vertex[e[boundary_edge[edge_id]].reshape(-1)] = True

    return _Topology(
        a=a, ab=ab, ac=ac,
        ab2=np.einsum("ij,ij->i", ab, ab), ac2=np.einsum("ij,ij->i", ac, ac),
        abac=np.einsum("ij,ij->i", ab, ac), face_normal=fn,
        edge_normal=edge_sum[edge_id].reshape(-1, 3, 3),
        vertex_normal=vert_sum[f],
        edge_open=boundary_edge[edge_id].reshape(-1, 3),
        vertex_open=boundary_vertex[f],
        degenerate=degenerate,
        closed=not bool(boundary_edge.any()),
    )


def _vertex_rings(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(m, r) indices of the triangles sharing a vertex with each triangle (itself
    included), padded by repeating the triangle itself."""
    m = faces.shape[0]
    inc = sparse.csr_matrix((np.ones(3 * m), (np.repeat(np.arange(m), 3), faces.reshape(-1))),
                            shape=(m, n_vertices))
    adj = (inc @ inc.T).tocsr()
    counts = np.diff(adj.indptr)
    width = int(counts.max())
    ring = np.repeat(np.arange(m)[:, None], width, axis=1)
    col = np.arange(adj.indices.size) - np.repeat(adj.indptr[:-1], counts)
    ring[np.repeat(np.arange(m), counts), col] = adj.indices
    return ring


def _surface_samples(vertices: np.ndarray, faces: np.ndarray, spacing: float):
    """Points on every triangle, a barycentric lattice no coarser than ``spacing``, with the
    triangle each belongs to."""
    v = np.asarray(vertices, dtype=np.float64)
    tri = v[faces]
    longest = np.max(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2), axis=1)
    n_sub = np.maximum(1, np.ceil(longest / spacing)).astype(np.int64)
    points, owners = [], []
    for n in np.unique(n_sub):
        sel = np.nonzero(n_sub == n)[0]
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        bary = np.stack([1 - (i[keep] + j[keep]) / n, i[keep] / n, j[keep] / n], axis=1)
        points.append(np.einsum("kb,tbx->tkx", bary, tri[sel]).reshape(-1, 3))
        owners.append(np.repeat(sel, bary.shape[0]))
    return np.concatenate(points), np.concatenate(owners)


# --------------------------------------------------------------------------- exact distance

def _columns(topo: _Topology) -> np.ndarray:
    """(12, m) per-triangle constants, one contiguous row each: 1-D gathers are several
    times faster than gathering rows of an (m, 12) array."""
    return np.ascontiguousarray(np.vstack([topo.a.T, topo.ab.T, topo.ac.T,
                                           topo.ab2, topo.ac2, topo.abac]))


def _closest_bary(p: tuple, cols: np.ndarray, t: np.ndarray, with_region: bool = False):
    """Closest point on triangle ``t`` to point ``p`` (Ericson §5.1.5, vectorised, any
    broadcastable shapes), as barycentric (v, w) with q = a + v·ab + w·ac, the squared
    distance, the components of p − q and, optionally, the Voronoi region. Only the two dot
    products d1, d2 depend on the pair; Ericson's other four follow from per-triangle
    constants."""
    ax, ay, az, bx, by, bz, cx, cy, cz, ab2, ac2, abac = (c[t] for c in cols)
    px, py, pz = p
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = bx * apx + by * apy + bz * apz
    d2 = cx * apx + cy * apy + cz * apz
    d3, d4 = d1 - ab2, d2 - abac          # ab·bp, ac·bp
    d5, d6 = d1 - abac, d2 - ac2          # ab·cp, ac·cp
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4
    region = np.full(d1.shape, _FACE, dtype=np.int8) if with_region else None
    with np.errstate(divide="ignore", invalid="ignore"):
        den = 1.0 / (va + vb + vc)
        v, w = vb * den, vc * den
        # Ericson tests A, B, AB, C, CA, BC in that order, first match wins; applying the
        # overrides in reverse order gives the same result without branches.
        e43, e56 = d4 - d3, d5 - d6
        c = (va <= 0) & (e43 >= 0) & (e56 >= 0)
        s = e43 / (e43 + e56)
        v, w = np.where(c, 1.0 - s, v), np.where(c, s, w)
        if with_region:
            region[c] = _EBC
        c = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
        v, w = np.where(c, 0.0, v), np.where(c, d2 / (d2 - d6), w)
        if with_region:
            region[c] = _ECA
        c = (d6 >= 0) & (d5 <= d6)
        v, w = np.where(c, 0.0, v), np.where(c, 1.0, w)
        if with_region:
            region[c] = _VC
        c = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
        v, w = np.where(c, d1 / (d1 - d3), v), np.where(c, 0.0, w)
        if with_region:
            region[c] = _EAB
        c = (d3 >= 0) & (d4 <= d3)
        v, w = np.where(c, 1.0, v), np.where(c, 0.0, w)
        if with_region:
            region[c] = _VB
        c = (d1 <= 0) & (d2 <= 0)
        v, w = np.where(c, 0.0, v), np.where(c, 0.0, w)
        if with_region:
            region[c] = _VA
    # p − q = ap − v·ab − w·ac
    dx = apx - v * bx - w * cx
    dy = apy - v * by - w * cy
    dz = apz - v * bz - w * cz
    return dx * dx + dy * dy + dz * dz, (dx, dy, dz), region


def _pseudo_normal_and_open(topo: _Topology, t: np.ndarray, region: np.ndarray):
    n = topo.face_normal[t].copy()
    is_open = np.zeros(t.size, dtype=bool)
    for code, k in ((_VA, 0), (_VB, 1), (_VC, 2)):
        s = region == code
        n[s] = topo.vertex_normal[t[s], k]
        is_open[s] = topo.vertex_open[t[s], k]
    for code, k in ((_EAB, 0), (_EBC, 1), (_ECA, 2)):
        s = region == code
        n[s] = topo.edge_normal[t[s], k]
        is_open[s] = topo.edge_open[t[s], k]
    return n, is_open


class _ExactQuery:
    """Exact signed distance and its gradient to a mesh at arbitrary points or at the nodes
    of a grid.

    Closest triangle in three stages: a seed (the triangle of the nearest surface sample),
    a walk (repeatedly take the best triangle of the current one's vertex ring), and for
    grids a propagation (try each neighbour node's triangle, until nothing improves). The
    walk alone stops in local minima of the distance over the mesh — behind strongly
    curved regions, or where two parts of a sheet are about equally far — on ~0.3 % of the
    band nodes of a femoral component; the propagation repairs those from their neighbours.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, sample_spacing: float):
        faces = np.asarray(faces, dtype=np.int64)
        self.topo = _topology(vertices, faces)
        self.cols = _columns(self.topo)
        self.ring = _vertex_rings(faces, np.asarray(vertices).shape[0])
        live = np.nonzero(~self.topo.degenerate)[0]
        self.samples, owner = _surface_samples(vertices, faces[live], sample_spacing)
        self.owner = live[owner]
        self._tree: cKDTree | None = None
        self.edge = np.sqrt(self.topo.ab2)

    # ........................................................................ seeds
    def grid_owner(self, origin: np.ndarray, spacing: float, shape: tuple[int, int, int],
                   bound: float):
        """Seed triangle for every node of a grid, and whether the node is within
        ``bound`` of the surface. Samples snapped to their nearest node, then a Euclidean
        distance transform: O(nodes), where a KD-tree query costs ~3 µs a node."""
        ijk = np.rint((self.samples - origin) / spacing).astype(np.int64)
        ijk = np.clip(ijk, 0, np.array(shape) - 1)
        flat = np.ravel_multi_index(ijk.T, shape)
        seed_of = np.full(int(np.prod(shape)), -1, dtype=np.int64)
        seed_of[flat] = self.owner
        background = (seed_of < 0).reshape(shape)
        dist, idx = ndimage.distance_transform_edt(background, sampling=spacing,
                                                   return_indices=True)
        # Snapping moves a sample by ≤ √3/2 cell, so widen the band by that much.
        near = (dist <= bound + 0.87 * spacing).reshape(-1)
        nearest = np.ravel_multi_index(tuple(i.reshape(-1)[near] for i in idx), shape)
        owner = np.full(near.size, -1, dtype=np.int64)
        owner[near] = seed_of[nearest]
        return owner, near

    def nearest_owner(self, points: np.ndarray, k: int = 1) -> np.ndarray:
        """Triangles of the ``k`` nearest surface samples to each point, (n, k) (KD-tree)."""
        if self._tree is None:
            self._tree = cKDTree(self.samples)
        _, idx = self._tree.query(points, k=k, workers=-1)
        return self.owner[np.asarray(idx).reshape(len(points), k)]

    # ........................................................................ stages
    def _d2(self, p: np.ndarray, t: np.ndarray, chunk: int = 65536) -> np.ndarray:
        out = np.empty(len(p))
        for lo in range(0, len(p), chunk):
            q = p[lo:lo + chunk]
            out[lo:lo + chunk] = _closest_bary((q[:, 0], q[:, 1], q[:, 2]), self.cols,
                                               t[lo:lo + chunk])[0]
        return out

    def walk(self, p: np.ndarray, seed: np.ndarray, chunk: int = 2048) -> np.ndarray:
        """Closest triangle by descent over vertex rings from ``seed``."""
        t_best = np.array(seed, dtype=np.int64)
        # Chunks of ~2k points keep the (points × ring) temporaries in cache: measured
        # faster than larger chunks, and than threads (GIL hand-offs cost more than a
        # second core gains on arrays this small).
        for lo in range(0, len(p), chunk):
            q_all = p[lo:lo + chunk]
            t = t_best[lo:lo + chunk]
            todo = np.arange(len(q_all))
            for _ in range(16):
                cand = self.ring[t[todo]]                                     # (c, r)
                q = q_all[todo]
                d2, _, _ = _closest_bary((q[:, 0:1], q[:, 1:2], q[:, 2:3]), self.cols, cand)
                rows = np.arange(len(todo))
                k = np.argmin(d2, axis=1)
                # Move only on a strict improvement: triangles around a shared closest
                # vertex or edge tie, and chasing ties would never stop.
                here = np.min(np.where(cand == t[todo, None], d2, np.inf), axis=1)
                moved = d2[rows, k] < here * (1.0 - 1e-9)
                t[todo[moved]] = cand[rows[moved], k[moved]]
                todo = todo[moved]
                if todo.size == 0:
                    break
        return t_best

    def propagate(self, flat: np.ndarray, p: np.ndarray, t_best: np.ndarray,
                  shape: tuple[int, int, int], max_passes: int = 1000) -> np.ndarray:
        """Grid nodes ``flat`` (at ``p``) adopt a neighbour node's triangle while that is
        strictly closer; each pass only revisits nodes next to one that changed."""
        pos = np.full(int(np.prod(shape)), -1, dtype=np.int64)
        pos[flat] = np.arange(flat.size)
        ijk = np.stack(np.unravel_index(flat, shape), axis=1)
        strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
        t_best = t_best.copy()
        d2 = self._d2(p, t_best)

        def neighbours(a: np.ndarray):
            for axis in range(3):
                for step in (-1, 1):
                    c = ijk[a, axis] + step
                    ok = (c >= 0) & (c < shape[axis])
                    nb = np.full(a.size, -1, dtype=np.int64)
                    nb[ok] = pos[flat[a[ok]] + step * strides[axis]]
                    yield nb

        active = np.arange(flat.size)
        for _ in range(max_passes):
            changed = np.zeros(flat.size, dtype=bool)
            for lo in range(0, active.size, 131072):      # slices bound the temporaries
                part = active[lo:lo + 131072]
                for nb in neighbours(part):
                    ok = nb >= 0
                    a, cand = part[ok], t_best[nb[ok]]
                    diff = cand != t_best[a]
                    a, cand = a[diff], cand[diff]
                    d2c = self._d2(p[a], cand)
                    better = d2c < d2[a] * (1.0 - 1e-9)
                    a = a[better]
                    t_best[a], d2[a] = cand[better], d2c[better]
                    changed[a] = True
            ch = np.nonzero(changed)[0]
            if ch.size == 0:
                break
            around = [nb[nb >= 0] for nb in neighbours(ch)]
            active = np.unique(np.concatenate([ch] + around))
        return t_best

    def finish(self, p: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance and unit gradient of ``p`` given its closest triangle ``t``."""
        d2, diff, region = _closest_bary((p[:, 0], p[:, 1], p[:, 2]), self.cols, t,
                                         with_region=True)
        diff = np.stack(diff, axis=1)
        dist = np.sqrt(d2)
        pn, is_open = _pseudo_normal_and_open(self.topo, t, region)
        sign = np.where(np.einsum("ij,ij->i", diff, pn) < 0.0, -1.0, 1.0)
        sign[is_open] = 1.0        # beyond an open sheet's rim: outside (module doc)
        # On (or numerically on) the surface p − q has no direction: use the pseudo-normal,
        # the limit from either side.
        tiny = dist <= 1e-9 * self.edge[t]
        with np.errstate(divide="ignore", invalid="ignore"):
            g = diff / dist[:, None]
        g[tiny] = (pn[tiny] / np.linalg.norm(pn[tiny], axis=1, keepdims=True)) * sign[tiny, None]
        return sign * dist, sign[:, None] * g

    def __call__(self, points: np.ndarray, seeds: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """Arbitrary points have no grid neighbours to repair a walk stuck in a local
        minimum: walk from the triangles of several nearest samples, keep the best."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        owners = self.nearest_owner(p, k=seeds)
        best = self.walk(p, owners[:, 0])
        d2 = self._d2(p, best)
        for j in range(1, owners.shape[1]):
            fresh = owners[:, j] != best
            if not fresh.any():
                continue
            t = self.walk(p[fresh], owners[fresh, j])
            d2j = self._d2(p[fresh], t)
            better = d2j < d2[fresh]
            idx = np.nonzero(fresh)[0][better]
            best[idx], d2[idx] = t[better], d2j[better]
        return self.finish(p, best)


def mesh_signed_distance(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray,
                         sample_spacing: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (m) and unit gradient of the mesh at ``points`` (n, 3), with the
    sign convention of this module: exact closest points, the closest triangle found by
    walks from the triangles of the 8 nearest surface samples (``sample_spacing``, default
    half the median edge). Tens of µs a point; for reference, not for the contact loop."""
    v = np.asarray(vertices, dtype=np.float64)
    if sample_spacing is None:
        tri = v[np.asarray(faces)]
        sample_spacing = 0.5 * float(np.median(np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1)))
    return _ExactQuery(v, faces, sample_spacing)(points)


# --------------------------------------------------------------------------- the field

def _far_sign(dist: np.ndarray, near: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """Sign of the nodes outside the exact band: each connected far region takes the
    majority sign of the band nodes bordering it (inside a closed bone: negative)."""
    far3 = (~near).reshape(shape)
    labels, count = ndimage.label(far3)
    neighbour = ndimage.grey_dilation(labels, footprint=ndimage.generate_binary_structure(3, 1))
    border = near.reshape(shape) & (neighbour > 0)
    votes = np.bincount(neighbour[border], weights=np.sign(dist.reshape(shape)[border]),
                        minlength=count + 1)
    return np.where(votes < 0, -1.0, 1.0)[labels[far3]]



def cache_key(vertices: np.ndarray, faces: np.ndarray, spacing: float, padding: float) -> str:
    """SHA-256 of the inputs that determine the field's content."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    h.update(np.array([spacing, padding], dtype=np.float64).tobytes())
    h.update(f"kneecosim-sdf-v{FORMAT_VERSION}".encode())
    return h.hexdigest()


class DistanceField:
    """Signed distance and gradient of a surface, sampled on a grid in the surface's body
    frame. Build with :meth:`build`; query with :meth:`query` or :meth:`distance`."""

    def __init__(self, origin: np.ndarray, spacing: float, data: np.ndarray, closed: bool,
                 padding: float, key: str = "", build_seconds: float = 0.0,
                 from_cache: bool = False):
        self.origin = np.asarray(origin, dtype=np.float64)     # (3,) m, node (0, 0, 0)
        self.spacing = float(spacing)
        self.padding = float(padding)
        #: |distance| up to which node values are exact; beyond, they are clamped to ±band.
        self.band = self.padding + 2.0 * self.spacing
        # (nx, ny, nz, 4) float32: distance and gradient packed so one gather fetches both.
        self.data = np.ascontiguousarray(data, dtype=np.float32)
        self.shape = np.array(self.data.shape[:3], dtype=np.int64)
        self.closed = bool(closed)
        self.key = key
        self.build_seconds = build_seconds
        self.from_cache = from_cache
        self._flat = self.data.reshape(-1, 4)
        # Distances alone, contiguous: the first pass over all casting faces needs only
        # them, and a 1-D gather is several times faster than a strided one.
        self._dist = np.ascontiguousarray(self._flat[:, 0])
        # The 4 float32 of a node viewed as one 16-byte complex: a 1-D gather of those is
        # ~6x faster than fancy-indexing rows of the (N, 4) array.
        self._packed = self._flat.view(np.complex128).reshape(-1)
        nx, ny, nz = (int(s) for s in self.shape)
        sx, sy = ny * nz, nz
        self._corner = np.array([0, 1, sy, sy + 1, sx, sx + 1, sx + sy, sx + sy + 1],
                                dtype=np.int64)
        self._stride = np.array([sx, sy, 1], dtype=np.int64)
        self._upper = self.shape - 2   # last valid cell index per axis

    # ..................................................................... construction
    @classmethod
    def build(cls, vertices: np.ndarray, faces: np.ndarray, spacing: float = 5e-4,
              padding: float = 7e-3, cache_dir: str | os.PathLike | None = None) -> "DistanceField":
        """Field of the mesh (``vertices`` (n, 3) m, ``faces`` (m, 3), CCW from the front)
        on a grid of ``spacing`` (m) over its bounding box grown by ``padding`` (m) on every
        side. With ``cache_dir``, reuse ``sdf-<sha256>.npz`` there or write it."""
        vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        faces = np.ascontiguousarray(faces, dtype=np.int64)
        if spacing <= 0 or padding < 0:
            raise ValueError("spacing must be > 0 and padding >= 0")
        key = cache_key(vertices, faces, spacing, padding)
        path = Path(cache_dir) / f"sdf-{key}.npz" if cache_dir is not None else None
        if path is not None and path.is_file():
            t0 = time.perf_counter()
            try:
                with np.load(path) as z:
                    if str(z["key"]) == key:
                        return cls(z["origin"], float(z["spacing"]), z["data"],
                                   bool(z["closed"]), float(z["padding"]), key=key,
                                   build_seconds=time.perf_counter() - t0, from_cache=True)
            except (OSError, KeyError, ValueError):
                pass  # unreadable or foreign file: rebuild and overwrite
        t0 = time.perf_counter()
        used = np.unique(faces)
        lo = vertices[used].min(axis=0) - padding
        hi = vertices[used].max(axis=0) + padding
        shape = np.ceil((hi - lo) / spacing).astype(np.int64) + 1
        exact = _ExactQuery(vertices, faces, sample_spacing=0.5 * spacing)
        # Exact values only in the band that contact can reach; most of a padded box around
        # a curved sheet is farther than that (5x fewer nodes for a femoral component).
        band = padding + 2.0 * spacing
        owner, near = exact.grid_owner(lo, spacing, tuple(shape), bound=band)
        flat = np.nonzero(near)[0]
        p = lo + spacing * np.stack(np.unravel_index(flat, tuple(shape)), axis=1)
        t = exact.propagate(flat, p, exact.walk(p, owner[flat]), tuple(shape))
        n_nodes = int(np.prod(shape))
        data = np.zeros((n_nodes, 4), dtype=np.float32)     # written in place: peak memory
        for lo_ in range(0, flat.size, 65536):      # chunks bound the temporaries
            sl = slice(lo_, lo_ + 65536)
            d, g = exact.finish(p[sl], t[sl])
            data[flat[sl], 0] = d
            data[flat[sl], 1:] = g
        del p, t
        if flat.size < n_nodes:
            data[~near, 0] = band * _far_sign(data[:, 0], near, tuple(shape))
        data = data.reshape(*shape, 4)
        field = cls(lo, spacing, data, exact.topo.closed, padding, key=key,
                    build_seconds=time.perf_counter() - t0)
        if path is not None:
            _store(path, field)
        return field

    def lookup_arrays(self) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, np.ndarray]:
        """What a compiled lookup (``contact_kernel``) needs: the (n_nodes, 4) float32 nodes
        (distance, gradient; x slowest, z fastest), the origin, 1/spacing, the flat-index
        stride per axis and the last valid cell index per axis."""
        return (self._flat, np.ascontiguousarray(self.origin, dtype=np.float64),
                1.0 / self.spacing, self._stride, self._upper.astype(np.int64))

    @property
    def nbytes(self) -> int:
        return int(self.data.nbytes)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) lower and upper corner of the grid (m)."""
        return np.stack([self.origin, self.origin + self.spacing * (self.shape - 1)])

    # ..................................................................... queries
    def _locate(self, points: np.ndarray):
        """Flat indices of the 8 corners of each point's cell (x slowest, z fastest), their
        trilinear weights, and whether the cell is inside the grid."""
        u = (np.asarray(points, dtype=np.float64) - self.origin) * (1.0 / self.spacing)
        i = np.floor(u)
        f = u - i
        inside = np.all((i >= 0) & (i <= self._upper), axis=1)   # False for NaN too
        ii = np.where(inside[:, None], i, 0).astype(np.int64)
        base = ii[:, 0] * self._stride[0] + ii[:, 1] * self._stride[1] + ii[:, 2]
        fx, fy, fz = f.T
        gx, gy, gz = 1.0 - fx, 1.0 - fy, 1.0 - fz
        a, b, c, d = gx * gy, gx * fy, fx * gy, fx * fy
        w = np.stack([a * gz, a * fz, b * gz, b * fz, c * gz, c * fz, d * gz, d * fz], axis=1)
        return base[:, None] + self._corner, w, inside

    def _corners(self, idx: np.ndarray) -> np.ndarray:
        return self._packed[idx].view(np.float32).reshape(len(idx), 8, 4).astype(np.float64)

    def query(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (n,) m and gradient (n, 3) (interpolated, ≈ unit; not
        normalised) at ``points`` (n, 3) in the field's frame. Outside the grid: +inf and 0."""
        idx, w, inside = self._locate(points)
        vals = np.matmul(w[:, None, :], self._corners(idx))[:, 0, :]
        dist = np.where(inside, vals[:, 0], np.inf)
        grad = np.where(inside[:, None], vals[:, 1:], 0.0)
        return dist, grad

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (n,) m at ``points`` (n, 3); +inf outside the grid."""
        idx, w, inside = self._locate(points)
        d = np.einsum("nk,nk->n", w, self._dist[idx].astype(np.float64))
        return np.where(inside, d, np.inf)

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """Interpolated gradient (n, 3) at ``points``; 0 outside the grid."""
        return self.query(points)[1]


def _store(path: Path, field: DistanceField) -> None:
    """Write ``field`` to ``path`` through a temporary file and a rename, so a concurrent
    reader never sees half a file. A cache is an optimisation: a folder that cannot be
    written (read-only home, full disk) leaves the field in memory only."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, origin=field.origin, spacing=field.spacing, data=field.data,
                     closed=field.closed, padding=field.padding, key=field.key,
                     version=FORMAT_VERSION)
        os.replace(tmp, path)
    except OSError:
        Path(tmp).unlink(missing_ok=True)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
