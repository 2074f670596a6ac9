"""The compiled ligament loop (``units.knee.ligament_kernel``) against the whole-array law of
``units.knee.ligaments.FiberSet`` it replaced, on the embedded knee's fibres at perturbed
poses and velocities: tensions (toe, linear, slack and damped fibres), unit vectors,
per-body wrenches, stiffness and elastic energy."""
from __future__ import annotations

import numpy as np
import pytest

from units.knee.dynamics import N_Q
from units.knee.mechanisms.base import Evaluation


def reference(lig, ev: Evaluation) -> dict:
    """The mechanism's loads as whole-array numpy (kneecosim before the kernel)."""
    qd = ev.qd
    tp, pp = ev.poses["tibia"], ev.poses["patella"]
    R = np.stack([np.eye(3), tp.R, pp.R])
    o = np.stack([np.zeros(3), tp.o, pp.o])
    w = np.stack([np.zeros(3), tp.Jw @ qd, pp.Jw @ qd])
    v = np.stack([np.zeros(3), tp.Jv @ qd, pp.Jv @ qd])
    ob, ib = lig.f_org_body, lig.f_ins_body
    ro = np.einsum("nij,nj->ni", R[ob], lig.f_org)
    ri = np.einsum("nij,nj->ni", R[ib], lig.f_ins)
    d = (ri + o[ib]) - (ro + o[ob])
    length = np.linalg.norm(d, axis=1)
    u = d / length[:, None]
    rate = np.einsum("ij,ij->i", u, (v[ib] + np.cross(w[ib], ri)) - (v[ob] + np.cross(w[ob], ro)))
    force = lig.fibers.forces(length, rate)
    spring = lig.fibers.spring_forces(length)
    fu = force[:, None] * u
    F, M, K = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3)
    k_fib = lig.fibers.stiffness(length)
    np.add.at(F, ob, fu)
    np.add.at(F, ib, -fu)
    np.add.at(M, ob, np.cross(ro, fu))
    np.add.at(M, ib, -np.cross(ri, fu))
    np.add.at(K, ob, k_fib)
    np.add.at(K, ib, k_fib)
    return dict(force=force, spring=spring, u=u, F=F, M=M, K=K,
                energy=float(np.sum(lig.fibers.energy(length))))


@pytest.fixture(scope="module")
def knee(knee_at_30):
    return knee_at_30


def test_kernel_matches_whole_array_ligaments(knee):
    lig = knee.mechanism("ligaments")
    rng = np.random.default_rng(11)
    taut = slack = damped = 0
    for _ in range(20):
        q = knee.q.copy()
        q[[1, 2, 7, 8]] += rng.normal(0.0, 0.05, 4)
        q[[3, 4, 5, 9, 10, 11]] += rng.normal(0.0, 2e-3, 6)
        qd = rng.normal(0.0, 0.2, N_Q)
        poses = knee.mb.poses(q)
        ev = Evaluation(poses, q, qd, knee.mb.mass_matrix(poses), knee.u)
        lig.apply(ev)
        ref = reference(lig, ev)
        np.testing.assert_allclose(ev.fiber_force, ref["force"], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(ev.fiber_u, ref["u"], rtol=1e-12, atol=1e-15)
        for b, name in ((1, "tibia"), (2, "patella")):
            np.testing.assert_allclose(ev.wrench[name][0], ref["F"][b], rtol=1e-11, atol=1e-9)
            np.testing.assert_allclose(ev.wrench[name][1], ref["M"][b], rtol=1e-11, atol=1e-10)
            assert ev.stiffness[name] == pytest.approx(ref["K"][b], rel=1e-12)
        assert ev.internal == pytest.approx(ref["energy"], rel=1e-12)
        taut += int(np.sum(ref["force"] > 0))
        slack += int(np.sum(ref["force"] == 0))
        damped += int(np.sum(ref["force"] > ref["spring"] + 1e-9))
    # every branch of the law was exercised: slack, taut, and damped while lengthening
    assert taut > 100 and slack > 20 and damped > 20
