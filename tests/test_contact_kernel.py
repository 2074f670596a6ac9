"""The compiled contact loop (``units.knee.contact_kernel``) against the whole-array numpy
version it replaced, written out here as the reference: the knee's own TF and PF pairs at
perturbed poses with velocities (rim cells, culling, friction), and a ball in a seat with
Hunt-Crossley damping, both pressure laws, culling on and off."""
from __future__ import annotations

import numpy as np
import pytest
from test_contact import I3, O3, ball_cap, icosphere, pair, plane, rotation, submesh

from units.knee.contact import ContactModel
from units.knee.contact_kernel import FACING_RAMP, RIM_RAMP
from units.knee.distance_field import DistanceField
from units.knee.dynamics import N_Q


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _rim_share(norm: np.ndarray) -> np.ndarray:
    return _smoothstep((norm - RIM_RAMP[0]) / (RIM_RAMP[1] - RIM_RAMP[0]))


def reference(cm: ContactModel, R_c, p_c, R_t, p_t, v_c=None, w_c=None, v_t=None, w_t=None):
    """ContactModel.evaluate as whole-array numpy (kneecosim before the kernel)."""
    R_rel = R_t.T @ R_c
    p_rel = R_t.T @ (p_c - p_t)
    x_t = cm.centroids @ R_rel.T + p_rel
    phi = cm.field.distance(x_t)
    sel = np.nonzero(phi < 0.0)[0]
    grad = cm.field.gradient(x_t[sel])
    norm = np.sqrt(np.einsum("ij,ij->i", grad, grad))
    n_cast_t = cm.normals[sel] @ R_rel.T
    share = _rim_share(norm)
    n_t = grad / np.maximum(norm, 1e-300)[:, None]
    if cm.cull:
        share = share * _smoothstep(-np.einsum("ij,ij->i", n_cast_t, n_t) / FACING_RAMP)
    on = share > 0.0
    sel, n_t, share = sel[on], n_t[on], share[on]
    depth = -phi[sel]
    P_el, dP, W = (share * v for v in cm.pressure_law(depth))
    A = cm.areas[sel]
    n_g = n_t @ R_t.T
    x_g = cm.centroids[sel] @ R_c.T + p_c
    P, slope, f_fric = P_el, dP, 0.0
    if sel.size and any(v is not None for v in (v_c, w_c, v_t, w_t)):
        z = np.zeros(3)
        v_c, w_c, v_t, w_t = (z if v is None else v for v in (v_c, w_c, v_t, w_t))
        v_rel = v_c + np.cross(w_c, x_g - p_c) - v_t - np.cross(w_t, x_g - p_t)
        vn = np.einsum("ij,ij->i", v_rel, n_g)
        if cm.c != 0.0:
            factor = np.maximum(0.0, 1.0 - cm.c * vn)
            P, slope = P_el * factor, dP * factor
        if cm.mu != 0.0:
            v_tan = v_rel - vn[:, None] * n_g
            speed = np.linalg.norm(v_tan, axis=1)
            scale = cm.mu * P * A * np.tanh(speed / cm.v_ref) / np.maximum(speed, 1e-300)
            f_fric = -scale[:, None] * v_tan
    load = P * A
    f_n = load[:, None] * n_g
    f_all = f_n + f_fric
    F = f_all.sum(axis=0)
    T = np.cross(x_g, f_all).sum(axis=0)
    # a face without a direction (share 0) still tells how deep a body has gone
    blind = -phi[np.nonzero(phi < 0.0)[0][_rim_share(norm) == 0.0]]
    return dict(max_depth=max(depth.max(initial=0.0), blind.max(initial=0.0)),
                force=F, moment=T - np.cross(p_c, F), normal_force=np.linalg.norm(f_n.sum(0)),
                area=A.sum(), faces=cm.face_index[sel], pressure=P, depth=depth,
                energy=W @ A, stiffness=slope @ A,
                damping=(cm.c * P_el + cm.mu * P / cm.v_ref) @ A,
                cop=load @ x_g / load.sum() if load.sum() > 0 else np.full(3, np.nan))


def same(r, ref) -> None:
    assert np.array_equal(r.contact_faces, ref["faces"])
    scale = max(1.0, float(np.abs(ref["force"]).max()))
    for key in ("force", "moment"):
        np.testing.assert_allclose(getattr(r, key), ref[key], rtol=1e-10, atol=1e-12 * scale)
    for key in ("normal_force", "area", "energy", "stiffness", "damping"):
        assert getattr(r, key) == pytest.approx(ref[key], rel=1e-10, abs=1e-300)
    # a shallow face's depth is a difference of interpolated distances: summed in
    # another order it differs by roundoff of the ~mm distances, not of the depth
    np.testing.assert_allclose(r.depth[ref["faces"]], ref["depth"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.pressure[ref["faces"]], ref["pressure"], rtol=1e-9)
    if ref["faces"].size:
        np.testing.assert_allclose(r.cop, ref["cop"], rtol=1e-10)
    assert r.max_depth == pytest.approx(ref["max_depth"], rel=1e-9)


@pytest.fixture(scope="module")
def knee(knee_at_30):
    return knee_at_30


def test_kernel_matches_whole_array_contact_on_the_knee(knee):
    contact = knee.mechanism("articular_contact")
    rng = np.random.default_rng(7)
    checked = 0
    for trial in range(12):
        q = knee.q.copy()
        q[[1, 2, 7, 8]] += rng.normal(0.0, 0.02, 4)        # rad
        q[[3, 4, 5, 9, 10, 11]] += rng.normal(0.0, 3e-4, 6)   # m: pressed in and out
        qd = rng.normal(0.0, 0.05, N_Q)
        poses = knee.mb.poses(q)
        for cm, body in contact.pairs:
            pose = poses[body]
            w, v = pose.Jw @ qd, pose.Jv @ qd
            r = cm.evaluate(pose.R, pose.o, I3, O3, v_c=v, w_c=w)
            same(r, reference(cm, pose.R, pose.o, I3, O3, v_c=v, w_c=w))
            r0 = cm.evaluate(pose.R, pose.o, I3, O3)                  # elastic only
            same(r0, reference(cm, pose.R, pose.o, I3, O3))
            checked += r.contact_faces.size
    assert checked > 1000          # the poses were in contact, not only out of it


@pytest.mark.parametrize("law", ["linear", "nonlinear"])
@pytest.mark.parametrize("cull", [True, False])
def test_kernel_matches_whole_array_contact_with_damping_and_a_moving_target(law, cull):
    v, f = icosphere(3, 0.021)
    seat = submesh(v, f, v[f].mean(axis=1)[:, 2] < -0.008, flip=True)  # inside of a bowl
    field = DistanceField.build(*seat, spacing=1e-3, padding=7e-3)
    ball = ball_cap(1e-3, r_max=0.012, radius=0.02)
    ball = (ball[0] - [0.0, 0.0, 0.02], ball[1])
    cm = ContactModel(pair(ball, seat, law=law, friction=0.3), field=field, damping=2.0,
                      cull_backfaces=cull)
    rng = np.random.default_rng(3)
    for _ in range(6):
        axis = rng.normal(size=3)
        angle = rng.normal(0.0, 0.05)
        n = axis / np.linalg.norm(axis)
        K = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
        R_c = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
        p_c = rng.normal(0.0, 3e-4, 3) - [0.0, 0.0, 1.5e-3]
        vel = rng.normal(0.0, 0.05, (4, 3))
        R_t = np.eye(3)
        p_t = rng.normal(0.0, 1e-4, 3)
        r = cm.evaluate(R_c, p_c, R_t, p_t, *vel)
        same(r, reference(cm, R_c, p_c, R_t, p_t, *vel))
        assert r.contact_faces.size > 20


def _plate(half: float) -> tuple[np.ndarray, np.ndarray]:
    """A square of two triangles facing −z."""
    v = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0.0]])
    return v, np.array([[0, 2, 1], [0, 3, 2]])


def test_the_force_fades_where_the_field_turns_round_at_an_open_sheets_rim():
    # the cell at a rim: 0.2 mm behind the sheet throughout, the nodes' normals +z on the
    # sheet's side and flipped beyond it (the meniscus face behind the femoral cartilage's
    # rim that stalled the quasi-static knee: |grad| 0.03 there, culled after 2 um)
    data = np.zeros((4, 3, 3, 4))
    data[..., 0] = -0.2e-3
    data[:2, ..., 3], data[2:, ..., 3] = 1.0, -1.0
    field = DistanceField(np.zeros(3), 1e-3, data, False, 7e-3)
    half = 1e-4
    cm = ContactModel(pair(_plate(half), plane()), field=field)
    full = float(cm.pressure_law(np.array([0.2e-3]))[0][0] * cm.areas.sum())
    xs = np.linspace(1e-3 + half, 2e-3 - half, 2001)          # 0.4 um steps across the cell
    F = np.array([cm.evaluate(I3, np.array([x, 1e-3, 1e-3]), I3, O3).force for x in xs])
    assert F[0, 2] == pytest.approx(full, rel=0.01) and not F[-1].any()
    assert np.abs(np.diff(F[:, 2])).max() < 0.005 * full       # before: all of it at once
    assert np.all(np.diff(F[:, 2]) <= 1e-12 * full)            # fading, never pushing back


def test_a_face_turning_edge_on_fades_out_of_contact(plane_field_1mm):
    cm = ContactModel(pair(_plate(1e-4), plane()), field=plane_field_1mm)
    full = float(cm.pressure_law(np.array([0.3e-3]))[0][0] * cm.areas.sum())
    angles = np.radians(np.linspace(80.0, 100.0, 2001))       # 0.01 deg steps
    F = np.array([cm.evaluate(rotation([0, 1, 0], a), np.array([0.0, 0.0, -0.3e-3]),
                              I3, O3).force[2] for a in angles])
    assert F[0] == pytest.approx(full, rel=1e-6) and F[-1] == 0.0
    assert np.abs(np.diff(F)).max() < 0.005 * full             # before: culled at 90 deg


@pytest.fixture(scope="module")
def plane_field_1mm():
    return DistanceField.build(*plane(), spacing=1e-3, padding=7e-3)
