"""Signed distance field of a triangulated surface on a regular grid, for penalty contact.

The contact model asks "how far inside the target surface is this point, and which way is
out?" for every casting triangle at every step. Answering that against the mesh itself costs
a spatial search per point; a field precomputed once on a grid fixed to the target body turns
it into one trilinear interpolation (8 gathers) per point.

The sign convention and the exact distances at the nodes are ``mesh_distance``'s.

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
from pathlib import Path

import numpy as np
from scipy import ndimage

from .mesh_distance import ExactQuery

#: Bump whenever the field's content for the same inputs would change (cache key).
FORMAT_VERSION = 1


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
        exact = ExactQuery(vertices, faces, sample_spacing=0.5 * spacing)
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
