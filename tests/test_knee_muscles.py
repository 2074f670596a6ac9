"""Muscle paths: straight and wrapped lengths, wrenches (Newton's third law, virtual work),
lengthening rates, the quadriceps split and the excursion servo."""
from __future__ import annotations

import math

import numpy as np
import pytest

from units.knee import muscles as mu
from units.knee.dynamics import Pose
from units.knee.model import MusclePath, WrapCylinder
from units.knee.wrapping import wrap_cylinder

RNG = np.random.default_rng(20240611)


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Right-hand rotation about ``axis`` by ``angle`` (Rodrigues)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def random_pose() -> mu.FixedPose:
    return mu.FixedPose(rotation(RNG.normal(size=3), RNG.uniform(0.2, 2.5)),
                        RNG.normal(scale=0.1, size=3))


def local(pose: mu.FixedPose, x: np.ndarray) -> np.ndarray:
    """Body coordinates of a ground point."""
    return (np.asarray(x, float) - pose.o) @ pose.R


def local_dir(pose: mu.FixedPose, v: np.ndarray) -> np.ndarray:
    return np.asarray(v, float) @ pose.R


def displaced(pose: mu.FixedPose, delta: np.ndarray, theta: np.ndarray) -> mu.FixedPose:
    """The pose moved rigidly: origin by ``delta``, rotated by ``theta`` about its origin."""
    n = float(np.linalg.norm(theta))
    Rt = rotation(theta, n) if n > 0 else np.eye(3)
    return mu.FixedPose(Rt @ pose.R, pose.o + delta)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


# -- straight paths ---------------------------------------------------------------------------

def test_straight_path_length_and_wrenches():
    tibia, patella = random_pose(), random_pose()
    x = np.array([[0.0, 0.3, 0.01], [0.05, 0.05, 0.0], [0.03, -0.04, 0.005]])  # ground
    path = MusclePath("RF", (("ground", x[0]), ("patella", local(patella, x[1])),
                             ("tibia", local(tibia, x[2]))))
    ms = mu.MuscleSet([path])
    st = ms.evaluate({"tibia": tibia, "patella": patella})
    np.testing.assert_allclose(st.path("RF"), x, atol=1e-14)
    expected = np.linalg.norm(x[1] - x[0]) + np.linalg.norm(x[2] - x[1])
    assert st.length("RF") == pytest.approx(expected, rel=1e-14)
    assert not st.is_wrapping("RF")

    T = 250.0
    w = ms.wrenches(st, {"RF": T})
    assert set(w) == {"tibia", "patella"}          # ground is fixed: no wrench returned
    F_ins = T * unit(x[1] - x[2])                  # insertion pulled toward the previous point
    np.testing.assert_allclose(w["tibia"][0], F_ins, rtol=1e-13)
    np.testing.assert_allclose(w["tibia"][1], np.cross(x[2] - tibia.o, F_ins), rtol=1e-12,
                               atol=1e-13)
    F_via = T * (unit(x[0] - x[1]) + unit(x[2] - x[1]))   # via point: sum of its two pulls
    np.testing.assert_allclose(w["patella"][0], F_via, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(w["patella"][1], np.cross(x[1] - patella.o, F_via), rtol=1e-12,
                               atol=1e-13)
    # the fixed origin's reaction, on request
    w_all = ms.wrenches(st, [T], include_fixed=True)
    np.testing.assert_allclose(w_all["ground"][0], T * unit(x[1] - x[0]), rtol=1e-13)


def test_moving_body_without_muscles_gets_a_zero_wrench_and_missing_pose_raises():
    path = MusclePath("VI", (("femur", np.zeros(3)), ("patella", np.array([0.0, -0.05, 0]))))
    ms = mu.MuscleSet([path])
    st = ms.evaluate({"tibia": random_pose(), "patella": random_pose()},
                     {"femur": random_pose()})
    w = ms.wrenches(st, [10.0])
    assert set(w) == {"tibia", "patella"}
    assert np.all(w["tibia"][0] == 0) and np.all(w["tibia"][1] == 0)
    with pytest.raises(KeyError, match="femur"):
        ms.evaluate({"patella": random_pose()})


def test_body_of_point_maps_path_bodies_onto_poses():
    pel = np.array([0.0, 0.4, 0.0])
    path = MusclePath("RF", (("pelvis", pel), ("patella", np.zeros(3))))
    patella = random_pose()
    ms = mu.MuscleSet([path], body_of_point={"pelvis": "ground"})
    st = ms.evaluate({"patella": patella})
    assert st.length("RF") == pytest.approx(np.linalg.norm(patella.o - pel), rel=1e-14)
    ms2 = mu.MuscleSet([path], body_of_point=lambda b: "ground" if b == "pelvis" else b)
    assert ms2.evaluate({"patella": patella}).length("RF") == pytest.approx(st.length("RF"))


# -- a small knee-like set for the mechanical checks ------------------------------------------

def knee_like_set(helical: bool = True):
    """Two moving bodies (tibia, patella), a fixed femur, and paths that wrap cylinders on
    each of them, built from ground positions so that the wraps are known to be engaged."""
    femur, tibia, patella = random_pose(), random_pose(), random_pose()
    dz = 0.02 if helical else 0.0
    # cylinder on the tibia, axis near ground z
    a1 = unit(np.array([0.2, 0.1, 1.0]))
    c1 = np.array([0.0, 0.0, 0.0])
    P1, S1 = np.array([-0.1, -0.012, -dz]), np.array([0.09, -0.011, dz])
    # cylinder on the femur (fixed), axis near ground x
    a2 = unit(np.array([1.0, -0.1, 0.15]))
    c2 = np.array([0.0, 0.2, 0.0])
    P2, S2 = np.array([-dz, 0.3, 0.011]), np.array([dz, 0.1, 0.013])
    # cylinder on the patella
    a3 = unit(np.array([0.1, 0.05, 1.0]))
    c3 = np.array([0.0, -0.2, 0.0])
    P3, S3 = np.array([-0.08, -0.215, -dz]), np.array([0.07, -0.213, 0.5 * dz])

    def side_that_wraps(P, S, c, a, r):
        sides = [s for s in (1, -1) if wrap_cylinder(P, S, c, a, r, s).engaged[0]]
        assert len(sides) == 1
        return sides[0]

    r = 0.02
    s1, s2, s3 = (side_that_wraps(*g, r) for g in ((P1, S1, c1, a1), (P2, S2, c2, a2),
                                                   (P3, S3, c3, a3)))
    paths = [
        MusclePath("A", (("femur", local(femur, P1)), ("patella", local(patella, S1)),
                         ("tibia", local(tibia, np.array([0.05, 0.1, 0.0])))),
                   (WrapCylinder("tibia", local(tibia, c1), local_dir(tibia, a1), r, s1),)),
        MusclePath("B", (("tibia", local(tibia, P2)), ("patella", local(patella, S2))),
                   (WrapCylinder("femur", local(femur, c2), local_dir(femur, a2), r, s2),)),
        MusclePath("C", (("ground", P3), ("tibia", local(tibia, S3))),
                   (WrapCylinder("patella", local(patella, c3), local_dir(patella, a3), r,
                                 s3),)),
        MusclePath("D", (("femur", local(femur, np.array([0.0, 0.1, 0.02]))),
                         ("tibia", local(tibia, np.array([0.01, -0.1, 0.0]))))),
    ]
    return mu.MuscleSet(paths), {"tibia": tibia, "patella": patella}, {"femur": femur}


def test_internal_path_obeys_newtons_third_law():
    ms, moving, fixed = knee_like_set()
    st = ms.evaluate(moving, fixed)
    assert st.is_wrapping("A") and st.is_wrapping("B") and st.is_wrapping("C")
    for name in ("A", "B", "D"):                     # paths between bodies, ground not involved
        w = ms.wrenches(st, {name: 321.0}, include_fixed=True)
        F = sum(f for f, _ in w.values())
        np.testing.assert_allclose(F, 0.0, atol=1e-11)
        for _ in range(3):
            q = RNG.normal(scale=0.3, size=3)
            origin = {"ground": mu.GROUND, **moving, **fixed}
            M = sum(m + np.cross(origin[b].o - q, f) for b, (f, m) in w.items())
            np.testing.assert_allclose(M, 0.0, atol=1e-11)


def test_virtual_work_matches_the_length_gradient():
    ms, moving, fixed = knee_like_set(helical=True)
    st = ms.evaluate(moving, fixed)
    assert all(st.is_wrapping(n) for n in "ABC")
    eps = 1e-6
    for m, name in enumerate(ms.names):
        w = ms.wrenches(st, np.eye(len(ms))[m])         # generalised force per unit tension
        for _ in range(4):
            dirs = {b: (RNG.normal(size=3) * 0.05, RNG.normal(size=3)) for b in moving}
            plus = {b: displaced(p, eps * dirs[b][0], eps * dirs[b][1]) for b, p in moving.items()}
            minus = {b: displaced(p, -eps * dirs[b][0], -eps * dirs[b][1])
                     for b, p in moving.items()}
            dL = (ms.evaluate(plus, fixed).length(name)
                  - ms.evaluate(minus, fixed).length(name)) / (2 * eps)
            work = sum(w[b][0] @ dirs[b][0] + w[b][1] @ dirs[b][1] for b in moving)
            assert dL == pytest.approx(-work, rel=1e-6, abs=1e-9), name


def test_lengthening_rate_is_the_time_derivative_of_length():
    ms, moving, fixed = knee_like_set()
    twists = {b: (RNG.normal(size=3), RNG.normal(scale=0.1, size=3)) for b in moving}
    st = ms.evaluate(moving, fixed, twists)
    h = 1e-6
    plus = {b: displaced(p, h * twists[b][1], h * twists[b][0]) for b, p in moving.items()}
    minus = {b: displaced(p, -h * twists[b][1], -h * twists[b][0]) for b, p in moving.items()}
    fd = (ms.evaluate(plus, fixed).lengths - ms.evaluate(minus, fixed).lengths) / (2 * h)
    np.testing.assert_allclose(st.rates, fd, rtol=1e-6, atol=1e-9)
    assert ms.evaluate(moving, fixed).rates is None


def test_works_with_dynamics_poses_and_their_jacobians():
    ms, moving, fixed = knee_like_set()
    qd = RNG.normal(size=12)
    poses = {}
    for k, (name, p) in enumerate(moving.items()):
        Jw, Jv = np.zeros((3, 12)), np.zeros((3, 12))
        Jw[:, 6 * k:6 * k + 3] = RNG.normal(size=(3, 3))
        Jv[:, 6 * k + 3:6 * k + 6] = RNG.normal(size=(3, 3))
        poses[name] = Pose(p.R, p.o, Jw, Jv)
    twists = mu.twists_from_poses(poses, qd)
    st_dyn = ms.evaluate(poses, fixed, twists)
    st_ref = ms.evaluate(moving, fixed, twists)
    np.testing.assert_allclose(st_dyn.lengths, st_ref.lengths, rtol=1e-14)
    np.testing.assert_allclose(st_dyn.rates, st_ref.rates, rtol=1e-12)


# -- cylinder wrapping ------------------------------------------------------------------------

R_CYL = 0.02


def planar_case(y: float, side: int = 1, z_s: float = 0.0, x_s: float = 0.1):
    cyl = WrapCylinder("femur", np.zeros(3), np.array([0.0, 0.0, 1.0]), R_CYL, side)
    path = MusclePath("G", (("femur", np.array([-0.1, y, 0.0])),
                            ("tibia", np.array([x_s, y, z_s]))), (cyl,))
    ms = mu.MuscleSet([path])
    return ms, ms.evaluate({"tibia": mu.FixedPose()}, {"femur": mu.FixedPose()})


def brute_force_planar(P: np.ndarray, S: np.ndarray, r: float, side: int) -> float:
    """Shortest P→arc→S around a circle at the origin in the σ sense whose straight pieces
    stay outside the circle, by dense search over the touch angles (no tangent formula)."""
    n = 1_000_001
    phi_p, phi_s = math.atan2(P[1], P[0]), math.atan2(S[1], S[0])
    th1 = phi_p + side * np.linspace(0.0, math.pi / 2, n)
    th2 = phi_s - side * np.linspace(0.0, math.pi / 2, n)

    def clear(E: np.ndarray, th: np.ndarray) -> np.ndarray:
        # the straight piece E→touch point may not pass through the cylinder
        T = r * np.stack((np.cos(th), np.sin(th)), axis=1)
        d = T - E
        t = np.clip(-(d @ E) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        return np.hypot(*(E + t[:, None] * d).T) >= r * (1 - 1e-12)

    f1 = np.hypot(P[0] - r * np.cos(th1), P[1] - r * np.sin(th1)) - side * r * th1
    f2 = np.hypot(S[0] - r * np.cos(th2), S[1] - r * np.sin(th2)) + side * r * th2
    f1[~clear(P, th1)] = np.inf
    f2[~clear(S, th2)] = np.inf
    i, j = int(np.argmin(f1)), int(np.argmin(f2))
    sweep = side * (th2[j] - th1[i])
    sweep %= 2 * math.pi                                # angles wrap around ±π
    return float(np.hypot(*(P - r * np.array([math.cos(th1[i]), math.sin(th1[i])])))
                 + r * sweep
                 + np.hypot(*(S - r * np.array([math.cos(th2[j]), math.sin(th2[j])]))))


def test_wrap_length_is_two_tangents_plus_arc():
    y = -0.01
    ms, st = planar_case(y)
    assert st.is_wrapping("G")
    d = math.hypot(0.1, y)
    tangent = math.sqrt(d * d - R_CYL ** 2)
    arc = R_CYL * (math.pi - 2 * math.atan(abs(y) / 0.1) - 2 * math.acos(R_CYL / d))
    assert st.length("G") == pytest.approx(2 * tangent + arc, abs=1e-12)
    # the arc is on the cylinder and runs under it (side +1 from -x to +x passes -y)
    pts = st.path("G", arc_points=16)
    np.testing.assert_allclose(np.hypot(pts[1:-1, 0], pts[1:-1, 1]), R_CYL, rtol=1e-12)
    assert np.all(pts[1:-1, 1] < 0)
    np.testing.assert_allclose(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)),
                               st.length("G"), rtol=1e-3)          # polyline ≈ path


def test_asymmetric_wrap_matches_a_brute_force_shortest_path():
    P, S = np.array([-0.07, 0.03, 0.0]), np.array([0.05, -0.045, 0.0])
    for side in (1, -1):
        wrap = wrap_cylinder(P, S, np.zeros(3), np.array([0.0, 0.0, 1.0]), R_CYL, side)
        if not wrap.engaged[0]:
            continue
        cyl = WrapCylinder("ground", np.zeros(3), np.array([0.0, 0.0, 1.0]), R_CYL, side)
        ms = mu.MuscleSet([MusclePath("X", (("ground", P), ("ground", S)), (cyl,))])
        L = ms.evaluate({}).length("X")
        assert L == pytest.approx(brute_force_planar(P[:2], S[:2], R_CYL, side), abs=1e-9)
        break
    else:
        pytest.fail("the test geometry should wrap on one side")


def test_helical_wrap_length():
    y, z_s = -0.01, 0.05
    _, flat = planar_case(y)
    ms, st = planar_case(y, z_s=z_s)
    assert st.length("G") == pytest.approx(math.hypot(flat.length("G"), z_s), abs=1e-12)
    pts = st.path("G", arc_points=8)
    T1, T2 = pts[1], pts[-2]
    for T, end in ((T1, pts[0]), (T2, pts[-1])):
        radial = np.array([T[0], T[1], 0.0])
        assert np.linalg.norm(radial) == pytest.approx(R_CYL, rel=1e-12)
        assert abs(unit(end - T) @ unit(radial)) < 1e-12      # tangent segments
    # heights rise linearly along the developed path: constant pitch everywhere
    seg = np.diff(pts, axis=0)
    slope = seg[:, 2] / np.linalg.norm(seg, axis=1)
    np.testing.assert_allclose(slope[0], z_s / st.length("G"), rtol=1e-12)
    np.testing.assert_allclose(slope[-1], z_s / st.length("G"), rtol=1e-12)


@pytest.mark.parametrize("case", ["clear", "other_side", "beyond_end", "end_inside"])
def test_no_wrap_cases_are_straight(case):
    if case == "clear":
        ms, st = planar_case(-0.03)
    elif case == "other_side":
        ms, st = planar_case(-0.01, side=-1)
    elif case == "beyond_end":          # the line cuts the cylinder, the segment does not
        cyl = WrapCylinder("femur", np.zeros(3), np.array([0.0, 0.0, 1.0]), R_CYL, 1)
        ms = mu.MuscleSet([MusclePath("G", (("femur", np.array([0.05, -0.01, 0.0])),
                                            ("tibia", np.array([0.1, -0.01, 0.0]))), (cyl,))])
        st = ms.evaluate({"tibia": mu.FixedPose()}, {"femur": mu.FixedPose()})
    else:
        cyl = WrapCylinder("femur", np.zeros(3), np.array([0.0, 0.0, 1.0]), R_CYL, 1)
        ms = mu.MuscleSet([MusclePath("G", (("femur", np.array([0.0, -0.015, 0.0])),
                                            ("tibia", np.array([0.1, -0.01, 0.0]))), (cyl,))])
        st = ms.evaluate({"tibia": mu.FixedPose()}, {"femur": mu.FixedPose()})
    assert not st.is_wrapping("G")
    pts = st.path("G")
    assert len(pts) == 2
    assert st.length("G") == pytest.approx(np.linalg.norm(pts[1] - pts[0]), rel=1e-15)
    # the idle cylinder takes no load at all
    w = ms.wrenches(st, [100.0], include_fixed=True)
    np.testing.assert_allclose(w["tibia"][0], 100.0 * unit(pts[0] - pts[1]), rtol=1e-14)
    np.testing.assert_allclose(w["femur"][0], 100.0 * unit(pts[1] - pts[0]), rtol=1e-14)


def test_length_is_continuous_when_wrapping_starts():
    y_on = -R_CYL                       # the straight line y = const touches the cylinder
    L = {}
    for eps in (1e-9, -1e-9):
        ms, st = planar_case(y_on + eps, z_s=0.03)
        L[eps] = (st.length("G"), st.is_wrapping("G"))
    assert L[1e-9][1] and not L[-1e-9][1]
    assert abs(L[1e-9][0] - L[-1e-9][0]) < 1e-10
    # and its slope too (the wrap is tangent at onset): one-sided differences agree
    h = 1e-6
    lo = [planar_case(y_on - k * h, z_s=0.03)[1].length("G") for k in (1, 2)]
    hi = [planar_case(y_on + k * h, z_s=0.03)[1].length("G") for k in (1, 2)]
    mid = planar_case(y_on, z_s=0.03)[1].length("G")
    assert (hi[0] - mid) / h == pytest.approx((mid - lo[0]) / h, abs=2e-3)
    # a sweep through onset has no jumps larger than the step's own contribution
    ys = np.linspace(-0.03, -0.005, 501)
    lengths = np.array([planar_case(y)[1].length("G") for y in ys])
    assert np.max(np.abs(np.diff(lengths))) < 2 * (ys[1] - ys[0])


def test_net_force_on_the_cylinder_body_is_the_sum_of_the_tangent_pulls():
    femur = random_pose()
    c_g, a_g = np.array([0.0, 0.0, 0.0]), unit(np.array([0.1, -0.2, 1.0]))
    P, S = np.array([-0.1, -0.012, -0.01]), np.array([0.1, -0.011, 0.03])
    side = next(s for s in (1, -1) if wrap_cylinder(P, S, c_g, a_g, R_CYL, s).engaged[0])
    cyl = WrapCylinder("femur", local(femur, c_g), local_dir(femur, a_g), R_CYL, side)
    ms = mu.MuscleSet([MusclePath("G", (("ground", P), ("tibia", S)), (cyl,))])
    st = ms.evaluate({"femur": femur, "tibia": mu.FixedPose()})
    pts = st.path("G")
    T1, T2 = pts[1], pts[-2]
    uP, uS = unit(P - T1), unit(S - T2)
    T = 80.0
    F, M = ms.wrenches(st, [T])["femur"]
    np.testing.assert_allclose(F, T * (uP + uS), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(M, np.cross(T1 - femur.o, T * uP) + np.cross(T2 - femur.o, T * uS),
                               rtol=1e-12, atol=1e-12)


def test_first_listed_cylinder_wins_and_each_may_wrap_its_own_segment():
    z = np.array([0.0, 0.0, 1.0])
    c_far = np.array([0.3, 0.0, 0.0])
    pts = (("ground", np.array([-0.1, -0.01, 0.0])), ("ground", np.array([0.1, -0.01, 0.0])),
           ("ground", np.array([0.5, -0.01, 0.0])))
    first = WrapCylinder("ground", np.zeros(3), z, R_CYL, 1)
    bigger = WrapCylinder("ground", np.zeros(3), z, 0.03, 1)
    far = WrapCylinder("ground", c_far, z, R_CYL, 1)
    st = mu.MuscleSet([MusclePath("X", pts, (first, bigger, far))]).evaluate({})
    st_ref = mu.MuscleSet([MusclePath("X", pts, (first, far))]).evaluate({})
    assert st.wrapped.tolist() == [True, True]
    assert st.length("X") == pytest.approx(st_ref.length("X"), rel=1e-15)
    st_big = mu.MuscleSet([MusclePath("X", pts, (bigger, first, far))]).evaluate({})
    assert st_big.length("X") > st.length("X")


def test_unit_wrenches_are_the_per_muscle_wrenches():
    ms, moving, fixed = knee_like_set()
    st = ms.evaluate(moving, fixed)
    uw = st.unit_wrenches
    for m in range(len(ms)):
        w = ms.wrenches(st, np.eye(len(ms))[m], include_fixed=True)
        for b, name in enumerate(ms.bodies):
            np.testing.assert_allclose(uw[m, b, :3], w[name][0], atol=1e-14)
            np.testing.assert_allclose(uw[m, b, 3:], w[name][1], atol=1e-14)


def test_candidate_cylinders_on_different_bodies():
    """A segment whose second candidate cylinder (on the moving tibia) is the one that
    engages: the tangent points then belong to the tibia, not to the first (femur) one."""
    femur, tibia = random_pose(), random_pose()
    z = unit(np.array([0.1, 0.2, 1.0]))
    P, S = np.array([-0.1, -0.012, -0.01]), np.array([0.1, -0.011, 0.02])
    side = next(s for s in (1, -1) if wrap_cylinder(P, S, np.zeros(3), z, R_CYL, s).engaged[0])
    idle = WrapCylinder("femur", local(femur, np.array([0.0, 0.5, 0.0])), local_dir(femur, z),
                        R_CYL, side)
    used = WrapCylinder("tibia", local(tibia, np.zeros(3)), local_dir(tibia, z), R_CYL, side)
    path = MusclePath("X", (("ground", P), ("femur", local(femur, S))), (idle, used))
    ms = mu.MuscleSet([path])
    fixed = {"femur": femur}
    st = ms.evaluate({"tibia": tibia}, fixed)
    assert st.is_wrapping("X")
    pts = st.path("X")
    T1, T2 = pts[1], pts[-2]
    F, M = ms.wrenches(st, [1.0])["tibia"]
    np.testing.assert_allclose(F, unit(P - T1) + unit(S - T2), atol=1e-13)
    # virtual work on the tibia, which holds the engaged cylinder
    eps = 1e-6
    for _ in range(3):
        d, th = RNG.normal(size=3) * 0.05, RNG.normal(size=3)
        Lp = ms.evaluate({"tibia": displaced(tibia, eps * d, eps * th)}, fixed).length("X")
        Lm = ms.evaluate({"tibia": displaced(tibia, -eps * d, -eps * th)}, fixed).length("X")
        assert (Lp - Lm) / (2 * eps) == pytest.approx(-(F @ d + M @ th), rel=1e-6, abs=1e-9)


# -- quadriceps -------------------------------------------------------------------------------

def test_quadriceps_split_is_the_cited_proportions():
    split = mu.QUADRICEPS_SPLIT
    assert set(split) == {"RF", "VI", "VL", "VM"}
    assert sum(split.values()) == pytest.approx(1.0, abs=1e-15)
    # Farahmand, Senavongse & Amis 1998: RF+VI 35 %, VL 40 %, VM 25 %
    assert split["RF"] + split["VI"] == pytest.approx(0.35, abs=1e-15)
    assert split["VL"] == 0.40 and split["VM"] == 0.25
    # RF:VI in Narici et al. 1992's in-vivo PCSA ratio 6.62 : 8.35
    assert split["RF"] / split["VI"] == pytest.approx(6.62 / 8.35, rel=1e-14)
    assert "Farahmand" in mu.QUADRICEPS_SPLIT_SOURCE and "Narici" in mu.QUADRICEPS_SPLIT_SOURCE
    forces = mu.split_quadriceps(1000.0)
    assert sum(forces.values()) == pytest.approx(1000.0, rel=1e-14)
    assert forces["VL"] == pytest.approx(400.0) and forces["VM"] == pytest.approx(250.0)
    narici = mu.split_quadriceps(500.0, mu.QUADRICEPS_SPLIT_NARICI1992)
    assert sum(narici.values()) == pytest.approx(500.0, rel=1e-14)
    assert narici["VI"] / 500.0 == pytest.approx(8.35 / (6.24 + 8.35 + 6.80 + 6.62))


def test_quadriceps_length_uses_the_combined_tendon():
    patella = random_pose()
    rf = MusclePath("RF", (("ground", np.array([0.0, 0.4, 0.0])), ("patella", np.zeros(3))))
    vi = MusclePath("VI", (("ground", np.array([0.01, 0.3, 0.0])), ("patella", np.zeros(3))))
    st = mu.MuscleSet([rf, vi]).evaluate({"patella": patella})
    assert mu.quadriceps_length(st) == pytest.approx(0.5 * (st.length("RF") + st.length("VI")))
    combined = MusclePath("RF+VI", (("ground", np.array([0.0, 0.35, 0.0])),
                                    ("patella", np.zeros(3))))
    st2 = mu.MuscleSet([rf, vi, combined]).evaluate({"patella": patella})
    assert mu.quadriceps_length(st2) == st2.length("RF+VI")
    with pytest.raises(KeyError):
        mu.quadriceps_length(mu.MuscleSet([rf]).evaluate({"patella": patella}))
    # excursion is positive when the quadriceps shortens
    assert mu.quadriceps_excursion(0.30, 0.28) == pytest.approx(0.02)


def test_excursion_servo_is_tension_only_and_linear_when_taut():
    k, c, target = 2.0e5, 500.0, 0.25
    assert mu.excursion_force(0.249, 0.0, target, k, c) == 0.0         # slack
    assert mu.excursion_force(target, 0.0, target, k, c) == 0.0
    assert mu.excursion_force(0.2501, -1.0, target, k, c) == 0.0       # damping cannot push
    lengths = target + np.linspace(1e-4, 5e-3, 7)
    f = mu.excursion_force(lengths, 0.0, target, k, c)
    np.testing.assert_allclose(f, k * (lengths - target), rtol=1e-12)
    np.testing.assert_allclose(np.diff(f) / np.diff(lengths), k, rtol=1e-9)
    assert mu.excursion_force(0.251, 0.01, target, k, c) == pytest.approx(k * 1e-3 + c * 0.01)
