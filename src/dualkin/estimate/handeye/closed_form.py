"""Closed forms of AX = XB: the orthogonal dual tensor of the screw axes, and the lines.

For a pair of stations the relative motions A = Gⱼ⁻¹Gᵢ and B = CⱼCᵢ⁻¹ satisfy A X = X B, so
their screw vectors (labelled screw axes, dual vectors ψ = α u) satisfy ψ_A = X ψ_B: X is the
proper orthogonal dual tensor mapping one set of screw axes onto the other.  With
M = Σ ψ_A ⊗ ψ_B = X S (S symmetric), X is the orthogonal factor of the dual polar
decomposition of M: its real part Q the polar factor of Re M, its translation from the skew
part of Qᵀ Du M.  The pairs are the consecutive ones and the half-way ones (2N pairs: linear
in N).
"""

from __future__ import annotations

import numpy as np

from ... import _kernels as K
from ... import _se3, _so3
from ...kinematics.displacement import Displacement
from .model import DEGENERACY_TOL


def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Consecutive pairs (i, i+1) and half-way pairs (i, i + ⌊n/2⌋ mod n): at most 2n."""
    offsets = sorted({1, n // 2} - {0})
    i = np.concatenate([np.arange(n) for _ in offsets])
    j = np.concatenate([(np.arange(n) + s) % n for s in offsets])
    ij = np.unique(np.sort(np.stack([i, j], axis=1), axis=1), axis=0)
    ij = ij[ij[:, 0] != ij[:, 1]]
    return ij[:, 0], ij[:, 1]


def _relative(RG: np.ndarray, tG: np.ndarray, RC: np.ndarray, tC: np.ndarray,
              i: np.ndarray, j: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A = Gⱼ⁻¹ Gᵢ and B = Cⱼ Cᵢ⁻¹ of the loop model Z = G X C (so A X = X B)."""
    RA = RG[j].mT @ RG[i]
    tA = np.einsum("nji,nj->ni", RG[j], tG[i] - tG[j])
    RB = RC[j] @ RC[i].mT
    tB = tC[j] - K.matvec(RB, tC[i])
    return RA, tA, RB, tB


def _dual_polar_axxb(RA: np.ndarray, tA: np.ndarray, RB: np.ndarray, tB: np.ndarray,
                     w: np.ndarray | None = None, *, planar: bool = False
                     ) -> tuple[np.ndarray, np.ndarray, str]:
    """X with A X = X B from the screw vectors: the orthogonal factor of Σ w ψ_A ⊗ ψ_B.

    ``planar``: take the branch of motions about parallel axes even where the axes spread
    beyond ``DEGENERACY_TOL`` (the degeneracy analysis found them parallel within the
    noise: the polar factor's rotation about the axis would then be noise, while the
    translations determine it).

    Returns (Q, t, how); ``how`` names the branch taken ("dual-tensor", "planar",
    "translations").  Directions that the motions do not determine come out as 0
    (least-norm solutions).
    """
    wA, vA, _ = _se3.log(np.ascontiguousarray(RA), np.ascontiguousarray(tA))
    wB, vB, _ = _se3.log(np.ascontiguousarray(RB), np.ascontiguousarray(tB))
    n = len(RA)
    w = np.ones(n) if w is None else np.asarray(w, dtype=np.float64)
    S0 = np.einsum("k,ki,kj->ij", w, wB, wB)
    lam, U = np.linalg.eigh(S0)
    top = max(float(lam[2]), 0.0)
    # "well spread" rotation axes: at least two directions of rotation
    if top > 0 and lam[1] > DEGENERACY_TOL * top and not planar:
        M0 = np.einsum("k,ki,kj->ij", w, wA, wB)
        Q = _so3.nearest_rotation(M0)[0]
        # near a half turn the axis sign of A and B may disagree: re-orient those pairs
        flip = np.einsum("ki,ki->k", wA, K.matvec(Q, wB)) < 0
        if np.any(flip):
            sgn = np.where(flip, -1.0, 1.0)[:, None]
            wB, vB = wB * sgn, vB * sgn  # -ψ_B is the other log of B at α = π (d u kept ≈)
            Q = _so3.nearest_rotation(np.einsum("k,ki,kj->ij", w, wA, wB))[0]
        how = "dual-tensor"
        # translation: ψ_A.dual = Q ψ_B.dual + t × Q ψ_B.real  (dual part of X ψ_B)
        a = K.matvec(Q, wB)
        b = vA - K.matvec(Q, vB)
        Sa = K.skew(a)
        N = np.einsum("k,kji,kjl->il", w, Sa, Sa)
        rhs = -np.einsum("k,kji,kj->i", w, Sa, b)
        t = np.linalg.lstsq(N, rhs, rcond=DEGENERACY_TOL)[0]
        return Q, t, how
    if top > 0:
        # all rotation axes parallel (planar motion): align the axes, then the angle about
        # the axis and the in-plane translation from the translations (linear least squares)
        uB = U[:, 2]
        uA = np.einsum("k,ki->i", w * np.sign(wB @ uB), wA)
        uA = uA / np.linalg.norm(uA)
        Q0 = _align(uB, uA)
        bb = K.matvec(Q0, tB)                    # Q t_B = R_θ Q0 t_B
        P = np.eye(3) - np.outer(uA, uA)
        c1 = bb @ P                             # (I − u uᵀ) b
        c2 = np.cross(uA, bb)                   # u × b
        # (R_A − I) t − cosθ c1 − sinθ c2 = −(I − u uᵀ) t_A
        rows = np.concatenate([RA - np.eye(3), -c1[..., None], -c2[..., None]], axis=2)
        rhs = -(tA @ P)
        sw = np.sqrt(w)[:, None]
        sol = np.linalg.lstsq((rows * sw[..., None]).reshape(-1, 5), (rhs * sw).reshape(-1),
                              rcond=DEGENERACY_TOL)[0]
        th = np.arctan2(sol[4], sol[3])
        Q = _so3.exp_rotation(uA * th)[0] @ Q0
        t = sol[:3] - uA * (uA @ sol[:3])
        return Q, t, "planar"
    # no rotation at all: the translations map by Q (t_A = Q t_B)
    Q = _so3.nearest_rotation(np.einsum("k,ki,kj->ij", w, tA, tB))[0]
    return Q, np.zeros(3), "translations"


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A rotation taking unit a to unit b (the shortest one; any at a = −b)."""
    c = np.cross(a, b)
    s = np.linalg.norm(c)
    d = float(a @ b)
    if s < 1e-12:
        if d > 0:
            return np.eye(3)
        p = np.eye(3)[np.argmin(np.abs(a))]
        ax = np.cross(a, p)
        return _so3.exp_rotation(np.pi * ax / np.linalg.norm(ax))[0]
    return _so3.exp_rotation(c / s * np.arctan2(s, d))[0]


def _closed_form(RG: np.ndarray, tG: np.ndarray, RC: np.ndarray, tC: np.ndarray,
                 idx: np.ndarray | None = None, *, planar: bool = False
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str]:
    """Closed-form (X, Z) of Z = G X C from stations ``idx`` (default all); ``planar`` as
    in :func:`_dual_polar_axxb`."""
    if idx is None:
        idx = np.arange(len(RG))
    pi, pj = _pairs(len(idx))
    i, j = idx[pi], idx[pj]
    RA, tA, RB, tB = _relative(RG, tG, RC, tC, i, j)
    RX, tX, how = _dual_polar_axxb(RA, tA, RB, tB, planar=planar)
    RZ, tZ = _z_from_x(RG[idx], tG[idx], RC[idx], tC[idx], RX, tX)
    return RX, tX, RZ, tZ, how


def _mean_rotation(R: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """Chordal L2 mean of rotations (N, 3, 3)."""
    M = R.sum(axis=0) if w is None else np.einsum("n,nij->ij", w, R)
    return _so3.nearest_rotation(M)[0]


def _z_from_x(RG: np.ndarray, tG: np.ndarray, RC: np.ndarray, tC: np.ndarray,
              RX: np.ndarray, tX: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    RGX = RG @ RX
    RZ = _mean_rotation(RGX @ RC)
    tZ = (K.matvec(RGX, tC) + K.matvec(RG, tX) + tG).mean(axis=0)
    return RZ, tZ


def _solve_lines(RA: np.ndarray, tA: np.ndarray, RB: np.ndarray, tB: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """X with A X = X B from the screw axes of A and B as lines (weights sin²(α/2)).

    None when the lines do not determine X: fewer than two motions that rotate, or all
    their axes parallel (the scatter of the axis directions has a second eigenvalue of at
    most ``DEGENERACY_TOL`` times the first); the caller then uses the dual-tensor closed
    form.
    """
    from ...algebra.vector import DualVector
    from ...errors import DegenerateBasisError
    from ..lines import displacement_from_lines

    sA = Displacement._new(RA, tA).screw()
    sB = Displacement._new(RB, tB).screw()
    alpha = np.asarray(sA.angle)
    use = (alpha > 1e-9) & ~np.asarray(sA.is_translation) & ~np.asarray(sB.is_translation)
    if use.sum() < 2:
        return None
    dA, mA = np.asarray(sA.direction)[use], np.asarray(sA.moment)[use]
    dB, mB = np.asarray(sB.direction)[use], np.asarray(sB.moment)[use]
    # near a half turn the axis signs of A and B may disagree: orient B's by the first fit
    w = np.sin(0.5 * alpha[use]) ** 2
    lam = np.linalg.eigvalsh(np.einsum("k,ki,kj->ij", w, dA, dA))
    if not lam[1] > DEGENERACY_TOL * max(float(lam[2]), 1e-300):
        return None
    try:
        if use.sum() == 2:  # a third line: the common normal of the two axes, in both frames
            dA, mA = _with_normal(dA, mA)
            dB, mB = _with_normal(dB, mB)
            w = np.append(w, w.min())
        X = displacement_from_lines(DualVector(dB, mB), DualVector(dA, mA), weights=w)
        flip = np.einsum("ki,ki->k", dA, K.matvec(np.asarray(X.rotation), dB)) < 0
        if np.any(flip):
            sgn = np.where(flip, -1.0, 1.0)[:, None]
            X = displacement_from_lines(DualVector(dB * sgn, mB * sgn), DualVector(dA, mA),
                                        weights=w)
    except (DegenerateBasisError, np.linalg.LinAlgError):
        return None
    return np.array(X.rotation, dtype=np.float64), np.array(X.translation, dtype=np.float64)


def _with_normal(d: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Append the common normal of two lines (a line that moves with them)."""
    d1, d2 = d[0], d[1]
    n = np.cross(d1, d2)
    n = n / np.linalg.norm(n)
    p1, p2 = np.cross(d1, m[0]), np.cross(d2, m[1])
    # feet of the common normal on line 1: p1 + s d1 with s from the normal equations
    A = np.array([[d1 @ d1, -(d1 @ d2)], [d1 @ d2, -(d2 @ d2)]])
    rhs = np.array([(p2 - p1) @ d1, (p2 - p1) @ d2])
    s, _ = np.linalg.solve(A, rhs)
    foot = p1 + s * d1
    return np.vstack([d, n]), np.vstack([m, np.cross(foot, n)])
