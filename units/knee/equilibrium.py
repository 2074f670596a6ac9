"""Static equilibrium of the knee's free coordinates: find q with Q(q)[free] = 0, the
prescribed coordinates held, inertia ignored (the numerical core of ``solver:
quasi_static``; each macro step calls it once, warm-started from the last step's q and,
optionally, its Jacobian).

Scaling. Coordinates mix radians and metres, generalized forces N and N·m. Everything is
done in scaled variables z = (q − q₀)/s and r = Q·s, with s = 1 rad for a rotation and
s = L = 0.05 m for a translation (L: the size of the knee's contact and ligament lever
arms — tibial plateau half-width, condylar radius — so a 1 mm slide and a 1° turn move
cartilage by about the same amount). r has the units of work (J) in every entry, so the
convergence test, the step cap and the damping compare like with like.

Method: Newton on the scaled residual with Levenberg–Marquardt damping of the *stiffness*
K = −∂r/∂z, a step cap, and a backtracking line search; the Jacobian is refreshed by
forward differences only when Broyden rank-one updates stop working. Per iteration:

* dz = (K + μI)⁻¹ r, μ = 0 (plain Newton) when the symmetric part of K is positive
  definite, else just enough to make it so (a soft or free direction — the patella out of
  contact — or an indefinite K); μ is then raised until ‖dz‖∞ ≤ the cap. Stiff directions
  keep their Newton step (k/(k+μ) ≈ 1) and soft ones get r/μ, i.e. they move *along the
  force*: a body out of contact under gravity falls towards contact instead of stalling.
* The step is accepted when the merit ½‖r‖² decreases sufficiently (Armijo) *or* the
  work done along it, ½(r₀ + r₁)·dz (trapezoid), is a sufficient fraction of the
  predicted r₀·dz — the potential energy decreases. The second test is what lets the
  solver cross a flat, contact-free region where the residual does not change; the first
  covers non-conservative loads. Otherwise the step is halved (one evaluation each).

Why not a least-squares solver (scipy.optimize.least_squares, 'lm' or 'trf')? Minimising
½‖r‖² uses the gradient Jᵀr, which is zero in a zero-stiffness direction however large
the force there: started out of contact (a body under gravity above its foundation, a
slack ligament) Gauss–Newton sees a flat minimum of the merit and stops. Measured on the
cases of tests/test_equilibrium.py (residual evaluations, finite differences included;
F = did not reach the tolerance):

    case                          this (broyden)  this (newton)   lm     trf
    foundation, start in contact       3–9            3–11        6–18   6–16
    foundation, start out of contact   7–13           7–14        2 F    2 F
    ligaments in series, from slack    14–18          21–25       3 F    3 F
    bar on two springs (3 starts)      21–38          18–36       66–85 (2 F)  69–119 (2 F)
    linear springs, 3 dof              5              5           12     8

and on the knee itself (11 free coordinates, tf.flexion prescribed, ~5 ms an evaluation):
98 evaluations from the reference pose, then 19 for a 2° flexion step warm-started with
the last ``jacobian`` (a fresh Jacobian every iteration: 137 and 121). Residual
evaluations are the cost, so Broyden updates (re-differencing only when the residual
stops halving or the line search fails) are the default.

Jacobian: ``jacobian(q)`` (∂Q/∂q, full 12×12 or free×free) if given; otherwise forward
differences over the free columns only, step 1e-6 in scaled units (50 nm, 1e-6 rad):
far below a cartilage penetration (~0.1 mm), so a difference rarely straddles a contact
or toe-region kink, yet large against roundoff in Q. Forward, not central: half the
evaluations, and Newton converges with the O(h) error. ``initial_jacobian`` (e.g. the
last step's ``result.jacobian``) skips even that first differencing.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ..contract import UnitFailure
from .dynamics import COORDINATES

#: characteristic length, m: knee lever arms are 2–5 cm (see the module docstring)
CHARACTERISTIC_LENGTH = 0.05
_ROTATIONS = frozenset(("flexion", "varus", "internal", "rotation", "tilt"))
#: tolerance on max |Q_i · s_i|, J: 5e-5 J = 1 mN on a translation, 0.05 mN·m on a
#: rotation — three orders below what a laxity test resolves (~1 N, ~0.1 N·m)
TOLERANCE = 1e-3 * CHARACTERISTIC_LENGTH
#: convergence on step size too: a full Newton step below 1e-9 scaled (0.05 nm, 1e-9 rad)
#: means Q is as small as floating point and the contact model's noise allow
STEP_TOLERANCE = 1e-9
#: cap on ‖dz‖∞ per iteration: 0.04 scaled = 2 mm of translation, 2.3° of rotation — less
#: than a cartilage thickness, so one step cannot jump through a contact
MAX_STEP = 0.04
FD_STEP = 1e-6
_ARMIJO = 1e-4
_MAX_BACKTRACKS = 12


@dataclass
class EquilibriumResult:
    q: np.ndarray                 # final coordinates (prescribed ones exactly as given)
    residual: np.ndarray          # Q(q), all coordinates (prescribed ones: the reactions)
    iterations: int
    evaluations: int              # calls of residual(), finite differences included
    converged: bool
    message: str
    #: ∂Q/∂q on the free block at (or near: Broyden-updated) q; pass it back as
    #: ``initial_jacobian`` on the next step
    jacobian: np.ndarray | None = field(default=None, repr=False)
    names: tuple[str, ...] = field(default=(), repr=False)


def default_scale(n: int) -> np.ndarray:
    """s per coordinate: the knee's 12 (1 rad for rotations, L for translations), else 1."""
    if n != len(COORDINATES):
        return np.ones(n)
    return np.array([1.0 if c.split(".")[1] in _ROTATIONS else CHARACTERISTIC_LENGTH
                     for c in COORDINATES])


def _unit(name: str) -> str:
    if "." in name:
        return "N·m" if name.split(".")[1] in _ROTATIONS else "N"
    return ""


def solve_equilibrium(residual: Callable[[np.ndarray], np.ndarray], q0: np.ndarray,
                      free: np.ndarray, *,
                      jacobian: Callable[[np.ndarray], np.ndarray] | None = None,
                      analytic: Callable[[np.ndarray], np.ndarray] | None = None,
                      initial_jacobian: np.ndarray | None = None,
                      scale: np.ndarray | None = None,
                      tolerance: float = TOLERANCE,
                      step_tolerance: float = STEP_TOLERANCE,
                      max_step: float = MAX_STEP,
                      max_iterations: int = 50,
                      update: str = "broyden",
                      names: Sequence[str] | None = None) -> EquilibriumResult:
    """Solve residual(q)[free] = 0 from q0, q[~free] held at q0[~free].

    ``residual``: the generalized forces Q(q) (N, N·m), same length as q. ``free``: bool
    mask (or indices). ``scale``: s per coordinate in q's units (default
    :func:`default_scale`); ``tolerance`` (J) bounds max |Q_i s_i| over the free ones;
    ``max_step`` bounds max |Δq_i / s_i| per iteration. ``update``: 'broyden' (rank-one
    updates, differencing only when they fail) or 'newton' (a fresh Jacobian every
    iteration). ``names``: coordinate names for messages (default: the knee's when q has
    12 entries). Never raises on a failed solve: see ``converged`` and ``message``.

    ``analytic``: ∂Q/∂q (full or free block) of the part of Q whose derivative is known
    (the knee's contact stiffness), called only at points already passed to ``residual``.
    Then the Jacobian is analytic(q) + B and only the remainder B is differenced and
    Broyden-updated (a structured secant method, Dennis & Walker 1981): the stiff, fast-
    changing part is exact at every iterate, the rest drifts slowly. ``initial_jacobian``
    and ``result.jacobian`` are then that remainder B.
    """
    q = np.array(q0, dtype=float)
    n = q.size
    mask = np.zeros(n, bool)
    mask[np.asarray(free)] = True
    f = np.flatnonzero(mask)
    s = (default_scale(n) if scale is None else np.broadcast_to(
        np.asarray(scale, float), (n,)))[f]
    names = tuple(names) if names is not None else (
        COORDINATES if n == len(COORDINATES) else tuple(f"q[{i}]" for i in range(n)))
    if update not in ("broyden", "newton"):
        raise ValueError(f"update must be 'broyden' or 'newton', not {update!r}")
    evaluations = 0

    def evaluate(qt: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        evaluations += 1
        return np.asarray(residual(qt), dtype=float).reshape(n)

    def done(converged: bool, why: str, it: int, Q: np.ndarray, J: np.ndarray | None
             ) -> EquilibriumResult:
        Jq = None if J is None else J / np.outer(s, s)      # back to ∂Q/∂q
        if not converged and f.size:
            rs = np.abs(Q[f] * s)
            rs = np.where(np.isfinite(rs), rs, np.inf)
            k = f[int(np.argmax(rs))]
            unit = _unit(names[k])
            why += (f"; largest residual on {names[k]}: {Q[k]:.4g}"
                    f"{' ' + unit if unit else ''}")
        return EquilibriumResult(q, Q, it, evaluations, converged, why, Jq, names)

    Q = evaluate(q)
    if not np.all(np.isfinite(Q[f])):
        return done(False, "the residual at the starting point is not finite", 0, Q, None)
    r = Q[f] * s
    if f.size == 0 or np.max(np.abs(r)) <= tolerance:
        return done(True, "converged (the starting point is in equilibrium)", 0, Q, None)

    def difference(qc: np.ndarray, rc: np.ndarray) -> np.ndarray:
        """Scaled ∂r/∂z, free block."""
        if jacobian is not None:
            Jfull = np.asarray(jacobian(qc), float)
            Jff = Jfull[np.ix_(f, f)] if Jfull.shape == (n, n) else Jfull
            return Jff * np.outer(s, s)
        J = np.empty((f.size, f.size))
        for j, i in enumerate(f):
            qj = qc.copy()
            qj[i] += FD_STEP * s[j]
            J[:, j] = (evaluate(qj)[f] * s - rc) / FD_STEP
        return J

    def exact(qc: np.ndarray) -> np.ndarray:
        """The scaled analytic part at qc (0 without ``analytic``)."""
        if analytic is None:
            return np.zeros((f.size, f.size))
        A = np.asarray(analytic(qc), float)
        return (A[np.ix_(f, f)] if A.shape == (n, n) else A) * np.outer(s, s)

    A = exact(q)
    J = None
    if initial_jacobian is not None and jacobian is None:
        J0 = np.asarray(initial_jacobian, float)
        J = (J0[np.ix_(f, f)] if J0.shape == (n, n) else J0) * np.outer(s, s)
    fresh = False
    for it in range(1, max_iterations + 1):
        if J is None:
            J = difference(q, r) - A
            fresh = True
        dz = _damped_step(-(J + A), r, max_step)
        predicted = float(r @ dz)                       # work along dz, > 0
        phi0 = 0.5 * float(r @ r)
        t, accepted = 1.0, False
        for _ in range(_MAX_BACKTRACKS):
            qt = q.copy()
            qt[f] += t * dz * s
            Qt = evaluate(qt)
            rt = Qt[f] * s
            if np.all(np.isfinite(rt)):
                merit_ok = 0.5 * float(rt @ rt) <= (1.0 - 2.0 * _ARMIJO * t) * phi0
                work_ok = 0.5 * t * float((r + rt) @ dz) >= _ARMIJO * t * predicted
                if merit_ok or work_ok:
                    accepted = True
                    break
            t *= 0.5
        if not accepted:
            if not fresh:                   # a stale Jacobian: difference and retry
                J = None
                continue
            return done(False, f"no acceptable step at iteration {it} (line search "
                        f"failed after {_MAX_BACKTRACKS} halvings)", it, Q, J)
        step = t * dz
        A_t = exact(qt)
        if jacobian is not None:
            J = None
        elif update == "broyden":
            J = J + np.outer((rt - r) - A_t @ step - J @ step, step) / float(step @ step)
            fresh = False
        else:
            J = None
        A = A_t
        old = np.max(np.abs(r))
        q, Q, r = qt, Qt, rt
        worst = np.max(np.abs(r))
        if worst <= tolerance:
            return done(True, f"converged in {it} iterations", it, Q, J)
        if t == 1.0 and np.max(np.abs(step)) <= step_tolerance:
            return done(True, f"converged on step size in {it} iterations (scaled "
                        f"residual {worst:.3g} J)", it, Q, J)
        capped = t == 1.0 and np.max(np.abs(dz)) >= 0.9 * max_step
        if worst > 0.5 * old and jacobian is None and not fresh and not capped:
            J = None                        # Broyden is not keeping up: re-difference
    return done(False, f"equilibrium not reached in {max_iterations} iterations "
                f"({evaluations} evaluations)", max_iterations, Q, J)


def _damped_step(K: np.ndarray, r: np.ndarray, cap: float) -> np.ndarray:
    """dz = (K + μI)⁻¹ r with the least μ ≥ 0 that makes the symmetric part of K + μI
    positive definite and ‖dz‖∞ ≤ cap."""
    n = r.size
    lam = np.linalg.eigvalsh(0.5 * (K + K.T))
    size = max(float(np.max(np.abs(lam))), 1e-300)
    floor = 1e-10 * size + 1e-300                       # "positive" relative to K
    mu_min = 0.0 if lam[0] > floor else floor - lam[0]
    eye = np.eye(n)

    def solve(mu: float) -> np.ndarray:
        try:
            return np.linalg.solve(K + mu * eye, r)
        except np.linalg.LinAlgError:
            return np.full(n, np.inf)

    dz = solve(mu_min)
    if np.all(np.isfinite(dz)) and np.max(np.abs(dz)) <= cap:
        return dz
    # ‖dz(μ)‖ falls like ‖r‖/μ for large μ: bracket, then bisect in log μ
    lo = max(mu_min, floor)
    hi = mu_min + size + 2.0 * float(np.max(np.abs(r))) / cap
    dz_hi = solve(hi)
    while not (np.all(np.isfinite(dz_hi)) and np.max(np.abs(dz_hi)) <= cap):
        hi *= 4.0
        dz_hi = solve(hi)
    for _ in range(40):
        if hi / lo < 1.05:
            break
        mid = np.sqrt(lo * hi)
        d = solve(mid)
        if np.all(np.isfinite(d)) and np.max(np.abs(d)) <= cap:
            hi, dz_hi = mid, d
        else:
            lo = mid
    return dz_hi


def failure(result: EquilibriumResult, t: float) -> UnitFailure:
    """The UnitFailure a quasi-static step raises for a failed solve: time, message,
    coordinates and residual (free and prescribed alike)."""
    names = result.names or tuple(f"q[{i}]" for i in range(result.q.size))
    rows = ", ".join(f"{nm} = {qv:.6g} (Q {Qv:.4g}{' ' + _unit(nm) if _unit(nm) else ''})"
                     for nm, qv, Qv in zip(names, result.q, result.residual))
    return UnitFailure(f"static equilibrium failed at t = {t:.6g} s after "
                       f"{result.iterations} iterations, {result.evaluations} evaluations: "
                       f"{result.message}. Coordinates: {rows}")
