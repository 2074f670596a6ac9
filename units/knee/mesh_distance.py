"""The exact signed distance of a triangulated surface at given points, which the contact
model's grid fields (``distance_field``) are built from and checked against.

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
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage, sparse
from scipy.spatial import cKDTree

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


class ExactQuery:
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
    return ExactQuery(v, faces, sample_spacing)(points)
