"""Tension-only ligament and tendon fibres: the Blankevoort (1991) law as OpenSim implements it.

Force law (Blankevoort1991, as opensim-core's ``Blankevoort1991Ligament`` by C. Smith writes
it), with strain ε = (l − l0)/l0 and strain rate ε̇ = l̇/l0:

    F_spring = 0                         ε ≤ 0            (slack)
             = ½ (k/ε_t) ε²              0 < ε < ε_t      (toe region)
             = k (ε − ε_t/2)             ε ≥ ε_t          (linear region)
    F_damp   = c ε̇ · S(ε)                only while ε > 0 and ε̇ > 0, else 0
    F        = max(0, F_spring + F_damp)

k is the slope of the linear region in N per unit strain, per fibre; c is in N·s per unit
strain rate (OpenSim's "normalized" damping coefficient, default 0.003); ε_t defaults to 0.06.

Smooth step. OpenSim phases the damping in with ``SimTK::Function::Step(0, 1, 0, 0.01)``
evaluated at the strain (Blankevoort1991Ligament::calcDampingForce). That Step is Simbody's
quintic ``stepUp``: with u = ε/0.01 clipped to [0, 1],

    S(ε) = 10u³ − 15u⁴ + 6u⁵,

so S and its first and second derivatives are 0 at ε = 0 and S = 1, S' = S'' = 0 at ε = 0.01.
The damping force is therefore continuous (C2 in strain) as a fibre goes taut, instead of
jumping to c ε̇ at ε = 0+. This module implements exactly that step (``smooth_step``).

Reference strain. A fibre's slack length follows from its strain ε_ref in a reference pose in
which it has length l_ref: l0 = l_ref/(1 + ε_ref) (OpenSim's
setSlackLengthFromReferenceStrain). The dissertation (Ali 2017, Table 6.1) writes the same
quantity as EREF = l_ref/l0 = 1 + ε_ref; values above 1 mean the fibre is pre-tensioned in
the reference pose.

Energy and stiffness. ``spring_energy`` is ∫F_spring dl (J): k l0 ε³/(6 ε_t) in the toe
region and k l0 [ε_t²/6 + ε(ε − ε_t)/2] in the linear region (the same expression as
OpenSim's computePotentialEnergy), continuous at ε_t. ``spring_stiffness`` is dF_spring/dl
(N/m): (k/l0)(ε/ε_t) in the toe, k/l0 in the linear region; force is C1 across ε_t, so the
stiffness is continuous there and is what a stable-time-step estimate needs.

Bundles and names. Fibres carry kneecosim / dissertation bundle names (Ali 2017, Ch4.3.3 and
Ch6.2.3): ACLam, ACLpl, PCLal, PCLpm, MCL (superficial), dMCL (deep), POL, LCL, PFL, ALS,
PCAPm, PCAPl, MPFL, LPFL, patellar_tendon, quadriceps_tendon. ``LENHART_BUNDLES`` maps the
fibre names of OpenSim-JAM's lenhart2015.osim onto them:

- MCLs → MCL, MCLd → dMCL.
- MCLp → POL: Lenhart's "posterior MCL" fibres run from the posterior medial epicondyle to
  the posteromedial tibia over their own wrap surface (Med_LigP_r), which is where the
  posterior oblique ligament lies; the dissertation has no separate posterior MCL, so we
  identify the two. This is our anatomical judgement, not a statement of either source.
- pCAP (8 fibres) → PCAPm / PCAPl split by the side of the femoral attachment in
  lenhart2015.osim (z < 0 is medial for the right knee): pCAP1, 3, 5, 7 are medial, pCAP2,
  4, 6, 8 lateral. pCAP3 and pCAP4 cross to the opposite side on the tibia (oblique
  fibres); they are assigned by their femoral end.
- PT → patellar_tendon, mPFL → MPFL, lPFL → LPFL; ACL/PCL bundles and LCL, PFL keep their
  names.
- ALS and quadriceps_tendon do not exist in Lenhart 2015 (see parameter_sets.lenhart2015 for
  the sources used), and Lenhart's ITB (pelvis to tibia) is not a knee-unit fibre.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from .model import Fiber

#: OpenSim's damping phase-in window: the step goes 0 → 1 as strain goes 0 → 0.01.
DAMPING_STEP_STRAIN = 0.01

BUNDLES = ("ACLam", "ACLpl", "PCLal", "PCLpm", "MCL", "dMCL", "POL", "LCL", "PFL", "ALS",
           "PCAPm", "PCAPl", "MPFL", "LPFL", "patellar_tendon", "quadriceps_tendon")
#: the bundles that do not span the tibiofemoral joint (patellar retinacula and tendons)
PF_BUNDLES = ("MPFL", "LPFL", "patellar_tendon", "quadriceps_tendon")
#: the tibiofemoral bundles: their tensions are the ligament totals a TF laxity test reads
TF_BUNDLES = tuple(b for b in BUNDLES if b not in PF_BUNDLES)

#: lenhart2015.osim fibre-name prefix → kneecosim bundle (pCAP is split by fibre index).
LENHART_BUNDLES: Mapping[str, str] = {
    "ACLam": "ACLam", "ACLpl": "ACLpl", "PCLal": "PCLal", "PCLpm": "PCLpm",
    "MCLs": "MCL", "MCLd": "dMCL", "MCLp": "POL", "LCL": "LCL", "PFL": "PFL",
    "PT": "patellar_tendon", "mPFL": "MPFL", "lPFL": "LPFL",
}
#: pCAP fibres with a medial femoral attachment in lenhart2015.osim; the others are lateral.
LENHART_PCAP_MEDIAL = (1, 3, 5, 7)

CONDITIONS: Mapping[str, tuple[str, ...]] = {
    "intact": (),
    "acl_deficient": ("ACLam", "ACLpl"),
    "pcl_deficient": ("PCLal", "PCLpm"),
    "acl_pcl_deficient": ("ACLam", "ACLpl", "PCLal", "PCLpm"),
}


def lenhart_bundle(fiber_name: str) -> str:
    """The kneecosim bundle of a lenhart2015.osim ligament name ("MCLs3" → "MCL")."""
    prefix = fiber_name.rstrip("0123456789")
    index = fiber_name[len(prefix):]
    if prefix == "pCAP" and index:
        return "PCAPm" if int(index) in LENHART_PCAP_MEDIAL else "PCAPl"
    try:
        return LENHART_BUNDLES[prefix]
    except KeyError:
        raise KeyError(f"'{fiber_name}' is not a knee fibre of lenhart2015.osim") from None


# -- the law, elementwise ---------------------------------------------------------------------

def smooth_step(x: np.ndarray | float, x0: float = 0.0,
                x1: float = DAMPING_STEP_STRAIN) -> np.ndarray:
    """Simbody's quintic step from 0 at ``x0`` to 1 at ``x1`` (10u³ − 15u⁴ + 6u⁵)."""
    u = np.clip((np.asarray(x, dtype=float) - x0) / (x1 - x0), 0.0, 1.0)
    return u * u * u * (10.0 + u * (6.0 * u - 15.0))


def spring_force(strain: np.ndarray | float, k: np.ndarray | float,
                 transition_strain: np.ndarray | float) -> np.ndarray:
    """F_spring (N) of the Blankevoort law; all arguments broadcast."""
    e = np.asarray(strain, dtype=float)
    k = np.asarray(k, dtype=float)
    et = np.asarray(transition_strain, dtype=float)
    # ε_t = 0 is legal in OpenSim (no toe region): divide only where a toe region exists
    et_safe = np.where(et > 0.0, et, 1.0)
    toe = 0.5 * k / et_safe * e * e
    linear = k * (e - 0.5 * et)
    return np.where(e <= 0.0, 0.0, np.where(e < et, toe, linear))


def damping_force(strain: np.ndarray | float, strain_rate: np.ndarray | float,
                  c: np.ndarray | float) -> np.ndarray:
    """F_damp (N): c·ε̇·S(ε) while the fibre is taut and lengthening, else 0."""
    e = np.asarray(strain, dtype=float)
    rate = np.asarray(strain_rate, dtype=float)
    active = (e > 0.0) & (rate > 0.0)
    return np.where(active, np.asarray(c, dtype=float) * rate * smooth_step(e), 0.0)


def total_force(strain: np.ndarray | float, strain_rate: np.ndarray | float,
                k: np.ndarray | float, transition_strain: np.ndarray | float,
                c: np.ndarray | float) -> np.ndarray:
    """F = max(0, F_spring + F_damp) (N)."""
    f = spring_force(strain, k, transition_strain) + damping_force(strain, strain_rate, c)
    # damping is never negative here, so the clamp only guards round-off; OpenSim keeps it
    return np.maximum(f, 0.0)


def spring_energy(strain: np.ndarray | float, k: np.ndarray | float,
                  slack_length: np.ndarray | float,
                  transition_strain: np.ndarray | float) -> np.ndarray:
    """Elastic energy ∫F_spring dl (J) stored at ``strain``."""
    e = np.asarray(strain, dtype=float)
    kl0 = np.asarray(k, dtype=float) * np.asarray(slack_length, dtype=float)
    et = np.asarray(transition_strain, dtype=float)
    et_safe = np.where(et > 0.0, et, 1.0)
    toe = kl0 * e ** 3 / (6.0 * et_safe)
    linear = kl0 * (et * et / 6.0 + 0.5 * e * (e - et))
    return np.where(e <= 0.0, 0.0, np.where(e < et, toe, linear))


def spring_stiffness(strain: np.ndarray | float, k: np.ndarray | float,
                     slack_length: np.ndarray | float,
                     transition_strain: np.ndarray | float) -> np.ndarray:
    """dF_spring/dl (N/m) at ``strain``."""
    e = np.asarray(strain, dtype=float)
    k_l = np.asarray(k, dtype=float) / np.asarray(slack_length, dtype=float)
    et = np.asarray(transition_strain, dtype=float)
    et_safe = np.where(et > 0.0, et, 1.0)
    return np.where(e <= 0.0, 0.0, np.where(e < et, k_l * e / et_safe, k_l))


def slack_length_from_reference_strain(reference_length: np.ndarray | float,
                                       reference_strain: np.ndarray | float) -> np.ndarray:
    """l0 = l_ref/(1 + ε_ref): the slack length of a fibre that has strain ε_ref at l_ref."""
    return np.asarray(reference_length, dtype=float) / (
        1.0 + np.asarray(reference_strain, dtype=float))


def slack_length_from_eref(reference_length: np.ndarray | float,
                           eref: np.ndarray | float) -> np.ndarray:
    """l0 = l_ref/EREF with the dissertation's EREF = l_ref/l0 (Ali 2017, Table 6.1)."""
    return np.asarray(reference_length, dtype=float) / np.asarray(eref, dtype=float)


def eref_from_reference_strain(reference_strain: np.ndarray | float) -> np.ndarray:
    """EREF = 1 + ε_ref."""
    return 1.0 + np.asarray(reference_strain, dtype=float)


def reference_strain_from_eref(eref: np.ndarray | float) -> np.ndarray:
    """ε_ref = EREF − 1."""
    return np.asarray(eref, dtype=float) - 1.0


# -- many fibres at once ----------------------------------------------------------------------

class FiberSet:
    """The material constants of many fibres as arrays, so forces, energies and stiffnesses
    of a whole knee are a handful of numpy operations. Geometry (attachment points, paths)
    stays with the caller: every method takes the current fibre lengths (m) and, where
    needed, lengthening speeds (m/s), in the order of ``fibers``."""

    def __init__(self, fibers: Sequence[Fiber]) -> None:
        self.fibers = tuple(fibers)
        self.names = tuple(f.name for f in self.fibers)
        self.bundles = tuple(f.bundle for f in self.fibers)
        self.k = np.array([f.stiffness for f in self.fibers], dtype=float)
        self.l0 = np.array([f.slack_length for f in self.fibers], dtype=float)
        self.eps_t = np.array([f.transition_strain for f in self.fibers], dtype=float)
        self.c = np.array([f.damping for f in self.fibers], dtype=float)
        if np.any(self.l0 <= 0.0):
            bad = [n for n, l in zip(self.names, self.l0) if l <= 0.0]
            raise ValueError(f"fibres with non-positive slack length: {', '.join(bad)}")
        if np.any(self.k < 0.0) or np.any(self.eps_t < 0.0) or np.any(self.c < 0.0):
            raise ValueError("stiffness, transition strain and damping must be >= 0")
        # bundle order = first appearance, so reports list bundles as the model does
        self.bundle_names = tuple(dict.fromkeys(self.bundles))
        index = {b: i for i, b in enumerate(self.bundle_names)}
        self.bundle_index = np.array([index[b] for b in self.bundles], dtype=np.intp)
        # constants of the hot path, computed once
        self._inv_l0 = 1.0 / self.l0
        self._has_toe = self.eps_t > 0.0
        self._k_over_2et = np.where(self._has_toe, 0.5 * self.k / np.where(
            self._has_toe, self.eps_t, 1.0), 0.0)
        self._k_half_et = 0.5 * self.k * self.eps_t

    def __len__(self) -> int:
        return len(self.fibers)

    def law_constants(self) -> tuple[np.ndarray, ...]:
        """k, 1/l0, ε_t, k/(2ε_t) (0 without a toe region), k·ε_t/2, k·l0 and c per fibre:
        what a compiled loop over the fibres (``ligament_kernel``) reads."""
        return (self.k, self._inv_l0, self.eps_t, self._k_over_2et, self._k_half_et,
                self.k * self.l0, self.c)

    def _check(self, values: np.ndarray | Sequence[float], what: str) -> np.ndarray:
        a = np.asarray(values, dtype=float)
        if a.shape != self.l0.shape:
            raise ValueError(f"{what}: expected shape {self.l0.shape}, got {a.shape}")
        return a

    def strains(self, lengths: np.ndarray | Sequence[float]) -> np.ndarray:
        return self._check(lengths, "lengths") * self._inv_l0 - 1.0

    def strain_rates(self, rates: np.ndarray | Sequence[float]) -> np.ndarray:
        return self._check(rates, "rates") * self._inv_l0

    def spring_forces(self, lengths: np.ndarray | Sequence[float]) -> np.ndarray:
        e = self.strains(lengths)
        toe = self._k_over_2et * e * e
        linear = self.k * e - self._k_half_et
        return np.where(e <= 0.0, 0.0, np.where(e < self.eps_t, toe, linear))

    def damping_forces(self, lengths: np.ndarray | Sequence[float],
                       rates: np.ndarray | Sequence[float]) -> np.ndarray:
        return damping_force(self.strains(lengths), self.strain_rates(rates), self.c)

    def forces(self, lengths: np.ndarray | Sequence[float],
               rates: np.ndarray | Sequence[float]) -> np.ndarray:
        """Total tension of every fibre (N), never negative."""
        e = self.strains(lengths)
        rate = self.strain_rates(rates)
        toe = self._k_over_2et * e * e
        linear = self.k * e - self._k_half_et
        f = np.where(e <= 0.0, 0.0, np.where(e < self.eps_t, toe, linear))
        f = f + np.where((e > 0.0) & (rate > 0.0), self.c * rate * smooth_step(e), 0.0)
        return np.maximum(f, 0.0)

    def energy(self, lengths: np.ndarray | Sequence[float]) -> np.ndarray:
        """Elastic energy of every fibre (J); damping dissipates and stores nothing."""
        return spring_energy(self.strains(lengths), self.k, self.l0, self.eps_t)

    def stiffness(self, lengths: np.ndarray | Sequence[float]) -> np.ndarray:
        """dF_spring/dl of every fibre (N/m), for stable-time-step estimates."""
        return spring_stiffness(self.strains(lengths), self.k, self.l0, self.eps_t)

    def damping_derivative(self, lengths: np.ndarray | Sequence[float],
                           rates: np.ndarray | Sequence[float]) -> np.ndarray:
        """dF/dl̇ of every fibre (N·s/m): c·S(ε)/l0 while the damper is active, else 0."""
        e = self.strains(lengths)
        active = (e > 0.0) & (self.strain_rates(rates) > 0.0)
        return np.where(active, self.c * smooth_step(e) * self._inv_l0, 0.0)

    def bundle_totals(self, values: np.ndarray | Sequence[float]) -> np.ndarray:
        """Per-bundle sums of a per-fibre quantity, in ``bundle_names`` order."""
        v = self._check(values, "values")
        return np.bincount(self.bundle_index, weights=v, minlength=len(self.bundle_names))

    def bundle_forces(self, forces: np.ndarray | Sequence[float]) -> dict[str, float]:
        """Total tension per bundle (N): the scalar sum of its fibres' tensions."""
        return dict(zip(self.bundle_names, self.bundle_totals(forces).tolist()))


# -- pathological conditions ------------------------------------------------------------------

def resected_bundles(condition: str) -> tuple[str, ...]:
    try:
        return CONDITIONS[condition]
    except KeyError:
        raise ValueError(f"unknown condition '{condition}'; expected one of "
                         f"{', '.join(CONDITIONS)}") from None


def apply_condition(fibers: Iterable[Fiber], condition: str) -> list[Fiber]:
    """The fibres that remain after the resection that ``condition`` names, in order."""
    removed = set(resected_bundles(condition))
    return [f for f in fibers if f.bundle not in removed]
