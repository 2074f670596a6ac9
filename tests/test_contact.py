"""Elastic-foundation contact and the signed distance field it runs on: analytic sphere
contacts (plane, conforming seat), mesh refinement, field accuracy and signs, caching,
Newton's third law, friction, damping, energy, stiffness and pass-through detection."""
from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.spatial import Delaunay

from units.knee.contact import ContactModel, confined_modulus, damping_estimate, stiffness_estimate
from units.knee.distance_field import DistanceField, cache_key
from units.knee.mesh_distance import mesh_signed_distance
from units.knee.model import ContactPair, Surface

E_CART, NU_CART = 10e6, 0.45          # Lenhart2015 cartilage
R_BALL = 0.02                         # m


# ------------------------------------------------------------------------------ meshes

def icosphere(subdivisions: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed sphere, faces counter-clockwise seen from outside."""
    t = (1 + 5 ** 0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 dtype=float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(subdivisions):
        e = np.sort(f[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        uniq, inv = np.unique(e, axis=0, return_inverse=True)
        mid = v[uniq].mean(axis=1)
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = len(v) + inv.reshape(-1, 3)                      # ab, bc, ca
        v = np.vstack([v, mid])
        a, b, c = f.T
        ab, bc, ca = m.T
        f = np.concatenate([np.stack(x, axis=1) for x in
                            ((a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca))])
    v = v * radius
    tri = v[f]
    if np.einsum("ij,ij->i", np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                 tri.mean(axis=1)).sum() < 0:
        f = f[:, ::-1]
    return v, f


def submesh(v: np.ndarray, f: np.ndarray, keep: np.ndarray, flip: bool = False):
    used, inv = np.unique(f[keep], return_inverse=True)
    g = inv.reshape(-1, 3)
    return v[used], (g[:, ::-1] if flip else g)


def ball_cap(edge: float, r_max: float = 0.008, radius: float = R_BALL):
    """Bottom cap of a sphere (centre (0, 0, radius), lowest point at the origin): a
    triangular lattice of the disk of radius ``r_max``, lifted vertically onto the sphere,
    faces facing down/outward."""
    n = int(np.ceil(r_max / edge)) + 1
    i, j = np.meshgrid(np.arange(-2 * n, 2 * n + 1), np.arange(-2 * n, 2 * n + 1))
    x, y = (i + 0.5 * j) * edge, j * edge * np.sqrt(3) / 2
    k = x ** 2 + y ** 2 <= r_max ** 2
    xy = np.stack([x[k], y[k]], axis=1)
    f = Delaunay(xy).simplices
    v = np.column_stack([xy, radius - np.sqrt(radius ** 2 - (xy ** 2).sum(axis=1))])
    nz = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])[:, 2]
    f[nz > 0] = f[nz > 0][:, ::-1]
    return v, f


def plane(half: float = 0.015):
    v = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0.0]])
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def pair(cast, target, law="linear", h_each=0.003, friction=0.01, name="test"):
    return ContactPair(name, Surface("casting", "a", cast[0], cast[1], h_each),
                       Surface("target", "b", target[0], target[1], h_each),
                       E_CART, NU_CART, law=law, friction=friction)


I3 = np.eye(3)
O3 = np.zeros(3)


def press(model: ContactModel, delta: float, **kw):
    """Ball bottom at depth ``delta`` below the plane z = 0."""
    return model.evaluate(I3, np.array([0.0, 0.0, -delta]), I3, O3, **kw)


def rotation(axis, angle):
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


@pytest.fixture(scope="module")
def plane_field():
    # A plane's distance is linear: any spacing reproduces it exactly.
    v, f = plane()
    return DistanceField.build(v, f, spacing=1e-3, padding=7e-3)


@pytest.fixture(scope="module")
def fine_ball():
    return ball_cap(2.5e-4)


# ------------------------------------------------------------------------------ laws

def test_confined_modulus_matches_reference():
    # Reference §3: E = 10 MPa, ν = 0.45 -> K ≈ 37.9 MPa; /6 mm ≈ 6.3 MPa per mm.
    K = confined_modulus(E_CART, NU_CART)
    assert K == pytest.approx(37.93e6, rel=1e-3)
    assert K / 6e-3 * 1e-3 == pytest.approx(6.3e6, rel=0.01)


@pytest.mark.parametrize("law", ["linear", "nonlinear"])
def test_pressure_law_slope_and_energy_consistent(law, plane_field, fine_ball):
    m = ContactModel(pair(fine_ball, plane(), law=law), field=plane_field)
    d = np.linspace(1e-5, 1.2 * m.h, 400)          # through the cap and beyond h
    P, dP, W = m.pressure_law(d)
    eps = 1e-9
    Pp, _, Wp = m.pressure_law(d + eps)
    Pm, _, Wm = m.pressure_law(d - eps)
    assert np.allclose((Wp - Wm) / (2 * eps), P, rtol=1e-5)
    assert np.allclose((Pp - Pm) / (2 * eps), dP, rtol=1e-4)
    assert np.all(np.isfinite(P)) and np.all(np.diff(P) > 0)
    if law == "nonlinear":
        small = d < 0.5 * m.h
        assert np.allclose(P[small], -m.K * np.log(1 - d[small] / m.h))


# ------------------------------------------------------------------------------ sphere on plane

@pytest.mark.parametrize("law", ["linear", "nonlinear"])
def test_sphere_on_plane_matches_elastic_foundation(law, plane_field, fine_ball, record_property):
    """Ball of radius R, bottom at depth δ below a plane foundation. A sphere's zone of
    height u has area 2πR·du (Archimedes), and the face at height u above the bottom is at
    depth δ − u, so F = ∫P dA = 2πR ∫₀^δ P(s) ds = 2πR·W(δ) exactly, W the energy per
    area: linear F = πKRδ²/h, non-linear F = 2πRK[(h − δ)ln(1 − δ/h) + δ]. Contact area
    2πRδ; centre of pressure on the axis."""
    h_each = 0.003 if law == "linear" else 0.001       # h = 2 mm: strongly non-linear
    m = ContactModel(pair(fine_ball, plane(), law=law, h_each=h_each), field=plane_field)
    K, h = m.K, m.h
    for delta in (0.3e-3, 0.6e-3, 1.0e-3):
        r = press(m, delta)
        if law == "linear":
            F = np.pi * K * R_BALL * delta ** 2 / h
        else:
            F = 2 * np.pi * R_BALL * K * ((h - delta) * np.log(1 - delta / h) + delta)
        record_property(f"{law}_F_{delta*1e3:.1f}mm", (float(r.force[2]), float(F)))
        print(f"\n{law} δ={delta*1e3:.1f} mm: F = {r.force[2]:.2f} N, analytic {F:.2f} N "
              f"({r.force[2]/F - 1:+.2%}); area {r.area*1e6:.2f} mm², "
              f"analytic {2*np.pi*R_BALL*delta*1e6:.2f} mm²")
        assert r.force[2] == pytest.approx(F, rel=0.015)
        assert np.hypot(r.force[0], r.force[1]) < 1e-9 * r.force[2]
        assert r.normal_force == pytest.approx(r.force[2], rel=1e-12)
        assert r.area == pytest.approx(2 * np.pi * R_BALL * delta, rel=0.02)
        assert np.hypot(*r.cop[:2]) < 2e-6                         # on the axis
        assert np.hypot(*r.cop_casting[:2]) < 2e-6
        assert r.cop_casting[2] - delta == pytest.approx(r.cop[2], abs=1e-12)
        assert r.max_depth == pytest.approx(delta, rel=0.01)
        assert r.max_pressure == pytest.approx(m.pressure_law(np.array([delta]))[0][0], rel=0.02)
        assert np.count_nonzero(r.pressure) == r.contact_faces.size
        assert not r.through


def test_mesh_refinement_sphere_on_plane(plane_field, record_property):
    """Halving the casting edge length from 0.5 mm (recommended) changes the force by
    < 5 % (the dissertation's mesh criterion, Ch3): ~1 % here. At 1 mm the criterion fails
    for small patches (6.5 % at δ = 0.25 mm, 72 faces in contact); the rule of thumb is
    ≥ ~4 edges across the contact radius √(2Rδ), ≥ ~250 faces in the patch."""
    deltas = (0.25e-3, 0.5e-3, 1.0e-3)
    edges = (1e-3, 0.5e-3, 0.25e-3, 0.125e-3)
    rows, forces = [], {}
    for edge in edges:
        m = ContactModel(pair(ball_cap(edge), plane()), field=plane_field)
        for delta in deltas:
            r = press(m, delta)
            F = np.pi * m.K * R_BALL * delta ** 2 / m.h
            prev = forces.get((edges[edges.index(edge) - 1], delta)) if edge != edges[0] else None
            forces[(edge, delta)] = r.force[2]
            change = (r.force[2] / prev - 1) if prev else float("nan")
            rows.append((edge, delta, r.contact_faces.size, r.force[2], r.force[2] / F - 1, change))
    lines = ["edge mm  δ mm  faces   F (N)   vs analytic  vs edge×2"]
    lines += [f"{e*1e3:7.3f} {d*1e3:5.2f} {n:6d} {F:8.2f} {err:+10.2%} {ch:+10.2%}"
              for e, d, n, F, err, ch in rows]
    print("\nsphere-on-plane mesh refinement (R = 20 mm, linear, h = 6 mm)\n" + "\n".join(lines))
    record_property("refinement", "\n".join(lines))
    for e, d, n, F, err, ch in rows:
        if e <= 0.25e-3:                       # halving from 0.5 mm and finer
            assert abs(ch) < 0.05, (e, d, ch)
        if e <= 0.25e-3:
            assert abs(err) < 0.01, (e, d, err)


# ------------------------------------------------------------------------------ conforming seat

SEAT_GAP = 0.3e-3          # ε: radial clearance of the concentric position
SEAT_PUSH = 0.6e-3         # c: ball centre moved toward the seat bottom


@pytest.fixture(scope="module")
def seat():
    """Ball of radius R (casting, bottom cap up to 72° from the pole) in a concave seat of
    radius R + ε (target, up to 75°, normals toward the centre)."""
    R_s = R_BALL + SEAT_GAP
    v, f = icosphere(6, R_s)
    zc = v[f].mean(axis=1)[:, 2] / R_s
    seat_mesh = submesh(v, f, zc < -np.cos(np.radians(75)), flip=True)
    bv, bf = icosphere(6, R_BALL)
    zb = bv[bf].mean(axis=1)[:, 2] / R_BALL
    ball_mesh = submesh(bv, bf, zb < -np.cos(np.radians(72)))
    t0 = time.perf_counter()
    field = DistanceField.build(*seat_mesh, spacing=5e-4, padding=2e-3)
    print(f"\nseat field: {len(seat_mesh[1])} faces, grid {field.shape}, "
          f"{time.perf_counter() - t0:.2f} s, {field.nbytes/1e6:.1f} MB")
    return ball_mesh, seat_mesh, field


def seat_force(P_of_d, R=R_BALL, R_s=R_BALL + SEAT_GAP, c=SEAT_PUSH):
    """Exact elastic-foundation force on a ball (radius R, centre displaced by c toward the
    pole of a spherical seat of radius R_s): the ball point at polar angle θ from the
    bottom is at ρ(θ) = √(R² + c² + 2Rc·cosθ) from the seat centre, depth d = ρ − R_s,
    pressed along the seat normal, whose axial part is (R cosθ + c)/ρ; dA = 2πR² sinθ dθ."""
    cos_c = (R_s ** 2 - R ** 2 - c ** 2) / (2 * R * c)
    theta_c = np.arccos(np.clip(cos_c, -1, 1))

    def integrand(th):
        rho = np.sqrt(R ** 2 + c ** 2 + 2 * R * c * np.cos(th))
        return P_of_d(rho - R_s) * (R * np.cos(th) + c) / rho * 2 * np.pi * R ** 2 * np.sin(th)
    return quad(integrand, 0.0, theta_c, epsabs=0, epsrel=1e-10)[0]


@pytest.mark.parametrize("law", ["linear", "nonlinear"])
def test_sphere_in_conforming_seat(seat, law, record_property):
    """To first order in c/R (linear law) the integral is
    F ≈ 2πR²(K/h)[c(1 − (ε/c)³)/3 − ε(1 − (ε/c)²)/2]; the test uses the exact quadrature."""
    ball_mesh, seat_mesh, field = seat
    m = ContactModel(pair(ball_mesh, seat_mesh, law=law), field=field)
    K, h = m.K, m.h
    r = m.evaluate(I3, np.array([0.0, 0.0, -SEAT_PUSH]), I3, O3)
    exact = seat_force(lambda d: m.pressure_law(np.atleast_1d(d))[0][0])
    first = 2 * np.pi * R_BALL ** 2 * K / h * (
        SEAT_PUSH * (1 - (SEAT_GAP / SEAT_PUSH) ** 3) / 3
        - SEAT_GAP * (1 - (SEAT_GAP / SEAT_PUSH) ** 2) / 2)
    print(f"\nseat {law}: F = {r.force[2]:.1f} N, exact {exact:.1f} N ({r.force[2]/exact-1:+.2%}), "
          f"first-order linear {first:.1f} N; area {r.area*1e6:.0f} mm², "
          f"{r.contact_faces.size} faces, max depth {r.max_depth*1e3:.3f} mm")
    record_property(f"seat_{law}", (float(r.force[2]), float(exact)))
    assert r.force[2] == pytest.approx(exact, rel=0.02)
    assert np.hypot(r.force[0], r.force[1]) < 1e-3 * r.force[2]
    if law == "linear":
        assert first == pytest.approx(exact, rel=0.05)
    theta_c = np.arccos(SEAT_GAP / SEAT_PUSH)             # first-order edge of the patch
    area = 2 * np.pi * R_BALL ** 2 * (1 - np.cos(theta_c))
    assert r.area == pytest.approx(area, rel=0.05)
    assert r.max_depth == pytest.approx(SEAT_PUSH - SEAT_GAP, rel=0.02)


def test_energy_is_potential_of_force_on_curved_target(seat):
    ball_mesh, seat_mesh, field = seat
    m = ContactModel(pair(ball_mesh, seat_mesh, law="nonlinear"), field=field)
    z, eps = -SEAT_PUSH, 2e-6
    e = [m.evaluate(I3, np.array([0, 0, z + s]), I3, O3).energy for s in (-eps, eps)]
    F = m.evaluate(I3, np.array([0, 0, z]), I3, O3).force[2]
    assert -(e[1] - e[0]) / (2 * eps) == pytest.approx(F, rel=0.01)


# ------------------------------------------------------------------------------ distance field

def box_sdf(p, half):
    q = np.abs(p) - half
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


def box_mesh(half):
    hx, hy, hz = half
    v = np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    tri = v[f]
    out = np.einsum("ij,ij->i", np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                    tri.mean(axis=1)) < 0
    f[out] = f[out][:, ::-1]
    return v, f


def test_field_nodes_exact_at_sharp_edges_and_corners():
    """A box: 12 large triangles, sharp edges and corners — where the closest-face normal
    gives wrong signs and where seeds from a few samples are far from the closest point."""
    half = np.array([0.01, 0.005, 0.015])
    v, f = box_mesh(half)
    field = DistanceField.build(v, f, spacing=5e-4, padding=3e-3)
    assert field.closed
    nodes = field.origin + field.spacing * np.stack(
        np.meshgrid(*[np.arange(n) for n in field.shape], indexing="ij"), axis=-1).reshape(-1, 3)
    exact = box_sdf(nodes, half)
    band = np.abs(exact) < field.padding
    stored = field.data.reshape(-1, 4)
    assert np.abs(stored[band, 0] - exact[band]).max() < 1e-8
    # Far nodes deep inside are clamped negative: the sign survives.
    assert np.all(np.sign(stored[exact < -field.band, 0]) < 0)
    # Outside, the gradient is the unit vector from the closest point.
    out = band & (exact > 1e-4)
    q = np.sign(nodes) * np.maximum(np.abs(nodes) - half, 0)
    g = q[out] / np.linalg.norm(q[out], axis=1, keepdims=True)
    assert np.abs(stored[out, 1:] - g).max() < 1e-6
    # Arbitrary points, exact routine: inside, outside, near edges and corners.
    rng = np.random.default_rng(0)
    p = rng.uniform(-1.3, 1.3, (4000, 3)) * half
    d, _ = mesh_signed_distance(v, f, p)
    assert np.abs(d - box_sdf(p, half)).max() < 1e-12


def test_exact_distance_matches_trimesh_outside():
    trimesh = pytest.importorskip("trimesh")
    v, f = icosphere(3, 0.01)
    mesh = trimesh.Trimesh(v, f, process=False)
    rng = np.random.default_rng(1)
    p = rng.normal(size=(600, 3))
    p *= rng.uniform(0.0102, 0.014, (600, 1)) / np.linalg.norm(p, axis=1, keepdims=True)
    d, _ = mesh_signed_distance(v, f, p)
    # trimesh: positive inside. Its candidate search misses the closest face for some
    # points inside a mesh (found: 2.8e-5 m too far at 1e-4 m depth), so compare outside.
    assert np.abs(d + trimesh.proximity.signed_distance(mesh, p)).max() < 1e-12


def test_field_interpolation_error(record_property):
    """Field vs the exact distance of the same mesh within the band: the error stays
    under the bound of the module doc, s²/(4ρ) + s·θ/4 (θ the dihedral angle between
    neighbouring faces: creases of the facetted sphere's inner distance)."""
    R, padding = 0.01, 2e-3
    v, f = icosphere(4, R)
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    # 5120 faces on a sphere: dihedral angle ≈ edge / R
    theta = np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1).max() / R
    rng = np.random.default_rng(2)
    u = rng.normal(size=(6000, 3))
    p = u / np.linalg.norm(u, axis=1, keepdims=True) * rng.uniform(R - padding, R + padding,
                                                                    (6000, 1))
    exact, g_exact = mesh_signed_distance(v, f, p)
    lines = []
    for s in (1e-3, 5e-4, 2.5e-4):
        field = DistanceField.build(v, f, spacing=s, padding=padding)
        d, g = field.query(p)
        err = np.abs(d - exact)
        bound = s ** 2 / (4 * (R - padding)) + s * theta / 4
        lines.append(f"s = {s*1e3:.2f} mm: max {err.max()*1e6:6.2f} µm, "
                     f"mean {err.mean()*1e6:5.2f} µm, bound {bound*1e6:6.2f} µm")
        assert err.max() < bound
        cosang = np.einsum("ij,ij->i", g, g_exact) / np.linalg.norm(g, axis=1)
        assert np.percentile(cosang, 1) > np.cos(theta)      # normal within a facet angle
    print("\nfield interpolation error, icosphere R = 10 mm (5120 faces)\n" + "\n".join(lines))
    record_property("interpolation", "\n".join(lines))


def test_field_sign_gradient_against_analytic_sphere():
    R = 0.01
    v, f = icosphere(5, R)                         # 20480 faces, edge ≈ 0.38 mm
    field = DistanceField.build(v, f, spacing=5e-4, padding=2e-3)
    tri = v[f]
    c = tri.mean(axis=1)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    inradius = np.min(np.abs(np.einsum("ij,ij->i", c, n)) / np.linalg.norm(n, axis=1))
    sag = R - inradius                                  # mesh inside the sphere by ≤ sag
    rng = np.random.default_rng(3)
    u = rng.normal(size=(5000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = rng.uniform(R - 1.8e-3, R + 1.8e-3, (5000, 1))
    d, g = field.query(u * r)
    analytic = r[:, 0] - R
    assert np.abs(d - analytic).max() < sag + 1e-5
    clear = np.abs(analytic) > sag + 1e-5
    assert np.all(np.sign(d[clear]) == np.sign(analytic[clear]))
    cosang = np.einsum("ij,ij->i", g, u) / np.linalg.norm(g, axis=1)
    assert cosang.min() > np.cos(np.radians(3.0))
    # Outside the grid: no contact.
    far = np.array([[0.5, 0, 0], [0, 0, -0.02]])
    d_far, g_far = field.query(far)
    assert np.all(np.isinf(d_far) & (d_far > 0)) and not g_far.any()
    assert np.all(np.isinf(field.distance(far)))


def test_open_sheet_sign():
    """Hemispherical sheet (open): behind it, where points project onto it, negative;
    past its rim, positive."""
    R = 0.01
    v, f = icosphere(4, R)
    sheet = submesh(v, f, v[f].mean(axis=1)[:, 2] < 0)
    field = DistanceField.build(*sheet, spacing=5e-4, padding=3e-3)
    assert not field.closed
    rng = np.random.default_rng(4)
    u = rng.normal(size=(4000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = rng.uniform(R - 2.5e-3, R + 2.5e-3, (4000, 1))
    p = u * r
    d = field.distance(p)
    below = u[:, 2] < -0.3                       # projects well inside the sheet
    depth = r[:, 0] - R
    clear = np.abs(depth) > 1e-4
    assert np.all(np.sign(d[below & clear]) == np.sign(depth[below & clear]))
    above = p[:, 2] > 1e-3                        # past the rim (z = 0)
    assert np.all(d[above] > 0)


def test_cache_round_trip(tmp_path):
    v, f = icosphere(4, 0.01)
    a = DistanceField.build(v, f, spacing=5e-4, padding=2e-3, cache_dir=tmp_path)
    files = list(tmp_path.glob("sdf-*.npz"))
    assert not a.from_cache and len(files) == 1
    assert files[0].name == f"sdf-{cache_key(v, f, 5e-4, 2e-3)}.npz"
    b = DistanceField.build(v, f, spacing=5e-4, padding=2e-3, cache_dir=tmp_path)
    assert b.from_cache and b.key == a.key
    assert np.array_equal(a.data, b.data) and np.array_equal(a.origin, b.origin)
    assert b.spacing == a.spacing and b.padding == a.padding and b.closed == a.closed
    print(f"\ncache: build {a.build_seconds*1e3:.0f} ms, load {b.build_seconds*1e3:.1f} ms")
    c = DistanceField.build(v, f, spacing=6e-4, padding=2e-3, cache_dir=tmp_path)
    assert not c.from_cache and len(list(tmp_path.glob("sdf-*.npz"))) == 2
    # A damaged file is rebuilt, not trusted.
    files[0].write_bytes(b"not an npz")
    d = DistanceField.build(v, f, spacing=5e-4, padding=2e-3, cache_dir=tmp_path)
    assert not d.from_cache and np.array_equal(d.data, a.data)


# ------------------------------------------------------------------------------ mechanics

def test_newtons_third_law_and_frame_invariance(plane_field, fine_ball):
    m = ContactModel(pair(fine_ball, plane(), friction=0.3), field=plane_field, damping=1.0)
    rng = np.random.default_rng(5)
    # A tilted, off-axis contact with sliding and spin, so every term contributes.
    R_c = rotation([1, 2, 0], 0.05)
    p_c = np.array([1e-3, -2e-3, -0.6e-3])
    vel = dict(v_c=np.array([0.03, -0.01, -0.02]), w_c=np.array([0.5, -1.0, 2.0]))
    base = m.evaluate(R_c, p_c, I3, O3, **vel)
    assert base.in_contact and np.abs(base.force[:2]).max() > 0.01 * base.force[2]
    for _ in range(3):
        G = rotation(rng.normal(size=3), rng.uniform(0, np.pi))
        g = rng.normal(scale=0.1, size=3)
        v_g, w_g = rng.normal(scale=0.1, size=3), rng.normal(size=3)
        # The same relative situation seen from a moving, rotated frame: both bodies
        # carried by the rigid motion (g + G·x, velocity v_g + w_g × x).
        Rc2, pc2, Rt2, pt2 = G @ R_c, G @ p_c + g, G, g
        vc2 = G @ vel["v_c"] + v_g + np.cross(w_g, pc2)
        wc2 = G @ vel["w_c"] + w_g
        vt2 = v_g + np.cross(w_g, pt2)
        r = m.evaluate(Rc2, pc2, Rt2, pt2, v_c=vc2, w_c=wc2, v_t=vt2, w_t=w_g)
        assert np.allclose(r.force, G @ base.force, rtol=1e-9, atol=1e-9)
        assert np.allclose(r.moment, G @ base.moment, rtol=1e-9, atol=1e-12)
        assert np.allclose(r.force_target, -r.force)
        Q = rng.normal(scale=0.05, size=3)
        Mc = r.moment + np.cross(pc2 - Q, r.force)
        Mt = r.moment_target + np.cross(pt2 - Q, r.force_target)
        assert np.allclose(Mc, -Mt, atol=1e-12)
        assert np.allclose(r.cop, G @ base.cop + g, atol=1e-12)
        assert np.allclose(r.cop_casting, base.cop_casting, atol=1e-12)
        assert r.energy == pytest.approx(base.energy, rel=1e-9)


def test_friction_opposes_sliding(plane_field, fine_ball):
    mu, delta = 0.01, 0.6e-3
    m = ContactModel(pair(fine_ball, plane(), friction=mu), field=plane_field)
    N = press(m, delta).force[2]
    v = 0.05
    r = press(m, delta, v_c=np.array([v, 0, 0]))
    assert r.force[0] == pytest.approx(-mu * N * np.tanh(v / m.v_ref), rel=1e-9)
    assert abs(r.force[1]) < 1e-9 * N and r.force[2] == pytest.approx(N, rel=1e-12)
    # The target sliding the other way is the same relative motion.
    r2 = press(m, delta, v_t=np.array([-v, 0, 0]))
    assert np.allclose(r2.force, r.force, rtol=1e-12)
    # Spin about the contact normal: no net force, a moment opposing the spin.
    r3 = press(m, delta, w_c=np.array([0, 0, 3.0]))
    assert np.hypot(*r3.force[:2]) < 1e-6 * N and r3.moment[2] < 0
    # Frictionless: purely normal force, whatever the velocity.
    m0 = ContactModel(pair(fine_ball, plane(), friction=0.0), field=plane_field)
    r0 = press(m0, delta, v_c=np.array([v, 0.02, 0]), w_c=np.array([0, 1.0, 0]))
    assert np.abs(r0.force[:2]).max() < 1e-12 * N          # float32 normals of the plane
    assert r0.force[2] == pytest.approx(N, rel=1e-12)
    assert damping_estimate(r) == pytest.approx(mu * N / m.v_ref, rel=1e-9)


def test_hunt_crossley_damping(plane_field, fine_ball):
    c, delta = 2.0, 0.6e-3
    m = ContactModel(pair(fine_ball, plane(), friction=0.0), field=plane_field, damping=c)
    N = press(m, delta).force[2]
    v = 0.05
    assert press(m, delta, v_c=np.array([0, 0, -v])).force[2] == pytest.approx(N * (1 + c * v))
    assert press(m, delta, v_c=np.array([0, 0, v])).force[2] == pytest.approx(N * (1 - c * v))
    assert press(m, delta, v_c=np.array([0, 0, 1.0])).force[2] == 0.0     # never pulls
    assert damping_estimate(press(m, delta)) == pytest.approx(c * N, rel=1e-9)


@pytest.mark.parametrize("law", ["linear", "nonlinear"])
def test_energy_and_stiffness_consistent_with_force(law, plane_field, fine_ball):
    m = ContactModel(pair(fine_ball, plane(), law=law, h_each=0.001), field=plane_field)
    for delta in (0.4e-3, 1.2e-3):
        eps = 1e-7
        r = press(m, delta)
        e_up, e_dn = press(m, delta + eps).energy, press(m, delta - eps).energy
        f_up, f_dn = press(m, delta + eps).force[2], press(m, delta - eps).force[2]
        # F = −dE/dz of the casting body = dE/dδ
        assert (e_up - e_dn) / (2 * eps) == pytest.approx(r.force[2], rel=1e-6)
        # Σ dP/dd·A = dF/dδ (faces entering the patch carry P = 0): up to discretisation.
        assert stiffness_estimate(r) == pytest.approx((f_up - f_dn) / (2 * eps), rel=0.03)
        if law == "linear":
            assert stiffness_estimate(r) == pytest.approx(m.K / m.h * r.area, rel=1e-12)


def test_bodies_passing_through_are_flagged(plane_field, fine_ball):
    m = ContactModel(pair(fine_ball, plane(), law="nonlinear", h_each=0.001), field=plane_field)
    assert m.h == pytest.approx(2e-3)
    assert not press(m, 1.95e-3).through             # beyond the 0.99 h cap, still < h
    r = press(m, 2.05e-3)
    assert r.through and np.isfinite(r.force).all() and r.force[2] > 0
    assert np.isfinite(r.energy) and np.isfinite(stiffness_estimate(r))


def test_no_contact_cases(plane_field, fine_ball):
    m = ContactModel(pair(fine_ball, plane()), field=plane_field)
    for p in ([0, 0, 1e-4], [0, 0, 0.2], [0.3, 0, 0]):        # above, far above, off-grid
        r = m.evaluate(I3, np.array(p, float), I3, O3, v_c=np.ones(3))
        assert not r.in_contact and r.area == 0.0 and not r.force.any()
        assert r.energy == 0.0 and np.isnan(r.cop).all() and not r.through
    # A casting surface facing away from the target does not touch it.
    flipped = (fine_ball[0], fine_ball[1][:, ::-1])
    assert not press(ContactModel(pair(flipped, plane()), field=plane_field), 5e-4).in_contact
    with pytest.raises(ValueError, match="non-finite"):
        m.evaluate(I3, np.array([np.nan, 0, 0]), I3, O3)
