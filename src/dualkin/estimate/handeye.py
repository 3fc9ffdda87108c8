"""Hand-eye calibration: AX = XB and AX = ZB with orthogonal dual tensors.

A robot carries a camera (eye-in-hand) or holds a calibration target in front of a
fixed camera (eye-to-hand).  At each *station* i the robot reports the gripper's
pose Gᵢ in its base frame and the camera reports the target's pose Cᵢ in the
camera frame.  The unknowns are two fixed displacements X and Z closing every
station's loop (eye-in-hand: Gᵢ X Cᵢ = Z, X = cam2gripper, Z = target2base).

The estimator (docs/hand-eye.md):

1. *Closed form* (the orthogonal dual tensor method).  For a pair of stations the
   relative motions A = Gⱼ⁻¹Gᵢ and B = CⱼCᵢ⁻¹ satisfy A X = X B, so their screw
   vectors (labelled screw axes, dual vectors ψ = α u) satisfy ψ_A = X ψ_B: X is
   the proper orthogonal dual tensor mapping one set of screw axes onto the
   other.  With M = Σ ψ_A ⊗ ψ_B = X S (S symmetric), X is the orthogonal factor
   of the dual polar decomposition of M: its real part Q the polar factor of
   Re M, its translation from the skew part of Qᵀ Du M.  The pairs are the
   consecutive ones and the half-way ones (2N pairs: linear in N).
2. *Maximum likelihood* (default).  Gauss–Newton on X and Z over the station
   loops, each weighted by its own first-order covariance: rotation noise
   R ← exp(w̃)R and translation noise t ← t + e on every robot and camera pose,
   propagated through the loop with the lever arms (so the weights depend on X
   and Z and are recomputed each iteration).  Noise levels not given are
   estimated from the residuals by variance-component estimation (which holds
   the degrees-of-freedom correction).  The covariance of (X, Z) is the inverse of
   the Gauss–Newton information matrix.
3. *Degeneracy* from the spectrum of the information matrix in ξ coordinates
   scaled to be unit-free; unobservable directions are fixed to a stated
   reference and reported (:class:`~dualkin.errors.DegenerateMotionWarning`).
4. *Outliers* (``robust=True``): screw invariants (the rotation angle of A and B
   must agree) screen pairs; a least-median search over small subsets and
   iterative trimming of the loop residuals find the inliers.

Imports only :mod:`dualkin.algebra`, :mod:`dualkin.kinematics` and the root helpers.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .. import _kernels as K
from .. import _se3, _so3
from .._validate import freeze
from ..errors import (
    DataWarning,
    DegenerateMotionError,
    DegenerateMotionWarning,
    LoopClosureWarning,
    NotConvergedError,
)
from ..kinematics.displacement import Displacement

__all__ = [
    "HandEyeResult",
    "calibrate_hand_eye",
    "solve_ax_xb",
    "solve_ax_zb",
]

Setup = Literal["eye-in-hand", "eye-to-hand"]

#: χ² quantiles used below (6 and 3 degrees of freedom).
_CHI2_6_95 = 12.591587243743977
_CHI2_6_999 = 22.457744484825323
_CHI2_6_MEDIAN = 5.348120627447116
_CHI2_3_95 = 7.814727903251178
_Z95 = 1.959963984540054

#: Relative eigenvalue (of the unit-free information matrix) below which a
#: direction of (X, Z) counts as not determined by the motions.
DEGENERACY_TOL = 1e-6


# ============================================================== small kernels
# The SO(3)/SE(3) arithmetic is the library's own (_kernels, _so3, _se3): one set of
# series factors and thresholds for every module.
_skew = K.skew


def _T(a: np.ndarray) -> np.ndarray:
    return np.swapaxes(a, -1, -2)


def _exp_so3(w: np.ndarray) -> np.ndarray:
    return _so3.exp_rotation(np.asarray(w, dtype=np.float64))[0]


def _log_so3(R: np.ndarray) -> np.ndarray:
    return _so3.log_rotation(np.asarray(R, dtype=np.float64))[2]


def _jl_inv(r: np.ndarray) -> np.ndarray:
    """Inverse left Jacobian of SO(3): d log(exp(δ) M)/dδ at δ = 0, log M = r."""
    a2 = np.einsum("...i,...i->...", r, r)
    S = _skew(r)
    if np.all(a2 < K.SMALL_CANCEL ** 2):  # all on the series branch (small loop residuals)
        c = np.asarray(K.log_coeff_series(a2))[..., None, None]
    else:
        c = np.asarray(K.log_coeff(np.sqrt(a2)))[..., None, None]
    return np.eye(3) - 0.5 * S + c * (S @ S)


def _V(w: np.ndarray) -> np.ndarray:
    """Left Jacobian of SO(3) (the V of the SE(3) exponential), shape (..., 3, 3)."""
    a = np.sqrt(np.einsum("...i,...i->...", w, w))
    S = _skew(w)
    b = np.asarray(K.cosc(a))[..., None, None]
    c = np.asarray(K.sinc3(a))[..., None, None]
    return np.eye(3) + b * S + c * (S @ S)


def _polar(M: np.ndarray) -> np.ndarray:
    """The rotation nearest to M (polar factor with the determinant fix)."""
    return _so3.nearest_rotation(np.asarray(M, dtype=np.float64))[0]


def _mean_rotation(R: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """Chordal L2 mean of rotations (N, 3, 3)."""
    M = R.sum(axis=0) if w is None else np.einsum("n,nij->ij", w, R)
    return _polar(M)


def _apply(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("...ij,...j->...i", R, v)


def _inverse(R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    Ri = _T(R)
    return Ri, -_apply(Ri, t)


def _left_update(R: np.ndarray, t: np.ndarray, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """exp(ξ) ∘ (R, t) with ξ = (ω, v) in dualkin's exp coordinates (one 6-vector).

    One pose, so scalar arithmetic with the library's factors and thresholds (the batch
    kernels' per-call overhead is 10× the work here)."""
    w, v = xi[:3], xi[3:]
    a2 = float(w @ w)
    a = math.sqrt(a2)
    if a < K.SMALL:
        s1, s2 = K.sinc_series(a2), K.cosc_series(a2)
    else:
        s1, s2 = math.sin(a) / a, float(K.cosc_closed(a))
    s3 = K.sinc3_series(a2) if a < K.SMALL_CANCEL else float(K.sinc3_closed(a))
    W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    W2 = W @ W
    E = np.eye(3) + s1 * W + s2 * W2
    V = np.eye(3) + s2 * W + s3 * W2
    return E @ R, E @ t + V @ v


def _xi_between(R1: np.ndarray, t1: np.ndarray, R0: np.ndarray,
                t0: np.ndarray) -> np.ndarray:
    """ξ = log((R1, t1) ∘ (R0, t0)⁻¹) as (ω, v), shape (6,)."""
    Rd = R1 @ R0.T
    td = t1 - Rd @ t0
    w, v, _ = _se3.log(np.ascontiguousarray(Rd[None], dtype=np.float64),
                       np.ascontiguousarray(td[None], dtype=np.float64))
    return np.concatenate([w[0], v[0]])


# ============================================================== inputs
def _as_rt(poses: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(R (N, 3, 3), t (N, 3)) float64 from a Displacement batch or (N, 4, 4) array."""
    if isinstance(poses, Displacement):
        D = poses
    else:
        arr = np.asarray(poses, dtype=np.float64)
        if arr.ndim != 3 or arr.shape[1:] != (4, 4):
            raise ValueError(
                f"{name}: expected a Displacement batch of shape (N,) or an array of shape "
                f"(N, 4, 4), got an array of shape {arr.shape}"
            )
        D = Displacement.from_matrix(arr)
    if D.ndim != 1:
        raise ValueError(f"{name}: expected a batch of shape (N,), got {D.shape}")
    R = np.array(D.rotation, dtype=np.float64)
    t = np.array(D.translation, dtype=np.float64)
    bad = ~(np.isfinite(R).all(axis=(1, 2)) & np.isfinite(t).all(axis=1))
    if np.any(bad):
        idx = np.flatnonzero(bad)
        shown = ", ".join(str(i) for i in idx[:8]) + (" …" if len(idx) > 8 else "")
        raise ValueError(f"{name}: {len(idx)} station(s) hold NaN or inf poses (index {shown}); "
                         "drop those stations first")
    big = float(np.max(np.abs(t))) if t.size else 0.0
    if big > _MAX_TRANSLATION:
        raise ValueError(f"{name}: a translation of {big:.3g} is too large to calibrate in "
                         f"float64 (above {_MAX_TRANSLATION:.0e}; its squares and products "
                         "overflow); express the poses in a larger length unit")
    return R, t


#: Largest translation magnitude accepted (the solver squares and multiplies lengths).
_MAX_TRANSLATION = 1e100


#: Most stations (or motions) one call takes: the solver holds about 10 kB per station
#: (1 GB at this count, ~20 s); stations sampled from streams are strongly correlated, so
#: thinning them loses little (the block-dispersion bounds say what is left).
MAX_STATIONS = 100_000


def _require_count(n: int, where: str, what: str) -> None:
    if n > MAX_STATIONS:
        k = -(-n // MAX_STATIONS)
        raise ValueError(
            f"{where}: {n} {what} is more than the {MAX_STATIONS} one calibration takes "
            f"(about {n * 10 / 1e6:.1f} GB of working memory); thin them, e.g. keep one in "
            f"{k} (`--every {k}` in `dualkin handeye`)")


def _require_motion(R: np.ndarray, t: np.ndarray, where: str, what: str,
                    from_identity: bool = False) -> None:
    """Raise DegenerateMotionError when the poses (or motions) do not move at all."""
    R0 = np.eye(3) if from_identity else R[0]
    t0 = np.zeros(3) if from_identity else t[0]
    scale = max(1.0, float(np.max(np.abs(t))))
    turn = float(np.max(np.abs(R - R0)))
    shift = float(np.max(np.abs(t - t0)))
    if turn <= 1e-12 and shift <= 1e-12 * scale:
        how = "the identity" if from_identity else "the same"
        raise DegenerateMotionError(
            f"{where}: all {len(R)} {what} are {how} (no motion to rounding): nothing about X "
            f"can be determined; the robot must move between stations, rotating about at "
            f"least two different axes")


def _sigma_pair(value: Any, name: str) -> tuple[float, float] | None:
    """None, or (robot, camera) from a scalar or a pair; must be > 0 and finite."""
    if value is None:
        return None
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.array([arr, arr])
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a scalar or a (robot, camera) pair, got shape "
                         f"{arr.shape}")
    if not (np.isfinite(arr).all() and (arr > 0).all()):
        raise ValueError(f"{name} must be finite and > 0, got {arr.tolist()}")
    return float(arr[0]), float(arr[1])


# ============================================================== closed forms
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Consecutive pairs (i, i+1) and half-way pairs (i, i + ⌊n/2⌋ mod n): at most 2n."""
    offsets = sorted({1, n // 2} - {0})
    i = np.concatenate([np.arange(n) for _ in offsets])
    j = np.concatenate([(np.arange(n) + s) % n for s in offsets])
    ij = np.unique(np.sort(np.stack([i, j], axis=1), axis=1), axis=0)
    ij = ij[ij[:, 0] != ij[:, 1]]
    return ij[:, 0], ij[:, 1]


def _screw_vectors(R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ψ = log(R, t) = (ω, v) and the angle α, batched."""
    _, alpha, w = _so3.log_rotation(R)
    k = np.asarray(K.log_coeff(alpha))[..., None]
    wr = np.cross(w, t)
    v = t - 0.5 * wr + k * np.cross(w, wr)
    return w, v, alpha


def _relative(RG: np.ndarray, tG: np.ndarray, RC: np.ndarray, tC: np.ndarray,
              i: np.ndarray, j: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A = Gⱼ⁻¹ Gᵢ and B = Cⱼ Cᵢ⁻¹ of the loop model Z = G X C (so A X = X B)."""
    RA = _T(RG[j]) @ RG[i]
    tA = np.einsum("nji,nj->ni", RG[j], tG[i] - tG[j])
    RB = RC[j] @ _T(RC[i])
    tB = tC[j] - _apply(RB, tC[i])
    return RA, tA, RB, tB


def _dual_polar_axxb(RA: np.ndarray, tA: np.ndarray, RB: np.ndarray, tB: np.ndarray,
                     w: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, str]:
    """X with A X = X B from the screw vectors: the orthogonal factor of Σ w ψ_A ⊗ ψ_B.

    Returns (Q, t, how); ``how`` names the branch taken ("dual-tensor", "planar",
    "translations").  Directions that the motions do not determine come out as 0
    (least-norm solutions).
    """
    wA, vA, _ = _screw_vectors(RA, tA)
    wB, vB, _ = _screw_vectors(RB, tB)
    n = len(RA)
    w = np.ones(n) if w is None else np.asarray(w, dtype=np.float64)
    S0 = np.einsum("k,ki,kj->ij", w, wB, wB)
    lam, U = np.linalg.eigh(S0)
    top = max(float(lam[2]), 0.0)
    # "well spread" rotation axes: at least two directions of rotation
    if top > 0 and lam[1] > 1e-8 * top:
        M0 = np.einsum("k,ki,kj->ij", w, wA, wB)
        Q = _polar(M0)
        # near a half turn the axis sign of A and B may disagree: re-orient those pairs
        flip = np.einsum("ki,ki->k", wA, _apply(Q, wB)) < 0
        if np.any(flip):
            sgn = np.where(flip, -1.0, 1.0)[:, None]
            wB, vB = wB * sgn, vB * sgn  # -ψ_B is the other log of B at α = π (d u kept ≈)
            Q = _polar(np.einsum("k,ki,kj->ij", w, wA, wB))
        how = "dual-tensor"
        # translation: ψ_A.dual = Q ψ_B.dual + t × Q ψ_B.real  (dual part of X ψ_B)
        a = _apply(Q, wB)
        b = vA - _apply(Q, vB)
        Sa = _skew(a)
        N = np.einsum("k,kji,kjl->il", w, Sa, Sa)
        rhs = -np.einsum("k,kji,kj->i", w, Sa, b)
        t = np.linalg.lstsq(N, rhs, rcond=1e-10)[0]
        return Q, t, how
    if top > 0:
        # all rotation axes parallel (planar motion): align the axes, then the angle about
        # the axis and the in-plane translation from the translations (linear least squares)
        uB = U[:, 2]
        uA = np.einsum("k,ki->i", w * np.sign(wB @ uB), wA)
        uA = uA / np.linalg.norm(uA)
        Q0 = _align(uB, uA)
        bb = _apply(Q0, tB)                    # Q t_B = R_θ Q0 t_B
        P = np.eye(3) - np.outer(uA, uA)
        c1 = bb @ P                             # (I − u uᵀ) b
        c2 = np.cross(uA, bb)                   # u × b
        # (R_A − I) t − cosθ c1 − sinθ c2 = −(I − u uᵀ) t_A
        rows = np.concatenate([RA - np.eye(3), -c1[..., None], -c2[..., None]], axis=2)
        rhs = -(tA @ P)
        sw = np.sqrt(w)[:, None]
        sol = np.linalg.lstsq((rows * sw[..., None]).reshape(-1, 5), (rhs * sw).reshape(-1),
                              rcond=1e-10)[0]
        th = np.arctan2(sol[4], sol[3])
        Q = _exp_so3(uA * th) @ Q0
        t = sol[:3] - uA * (uA @ sol[:3])
        return Q, t, "planar"
    # no rotation at all: the translations map by Q (t_A = Q t_B)
    Q = _polar(np.einsum("k,ki,kj->ij", w, tA, tB))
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
        return _exp_so3(np.pi * ax / np.linalg.norm(ax))
    return _exp_so3(c / s * np.arctan2(s, d))


def _closed_form(RG: np.ndarray, tG: np.ndarray, RC: np.ndarray, tC: np.ndarray,
                 idx: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str]:
    """Closed-form (X, Z) of Z = G X C from stations ``idx`` (default all)."""
    if idx is None:
        idx = np.arange(len(RG))
    pi, pj = _pairs(len(idx))
    i, j = idx[pi], idx[pj]
    RA, tA, RB, tB = _relative(RG, tG, RC, tC, i, j)
    RX, tX, how = _dual_polar_axxb(RA, tA, RB, tB)
    RZ, tZ = _z_from_x(RG[idx], tG[idx], RC[idx], tC[idx], RX, tX)
    return RX, tX, RZ, tZ, how


def _z_from_x(RG: np.ndarray, tG: np.ndarray, RC: np.ndarray, tC: np.ndarray,
              RX: np.ndarray, tX: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    RGX = RG @ RX
    RZ = _mean_rotation(RGX @ RC)
    tZ = (_apply(RGX, tC) + _apply(RG, tX) + tG).mean(axis=0)
    return RZ, tZ


# ============================================================== station model
@dataclass
class _Problem:
    """Stations of the loop model Z = G X C with their unit noise blocks.

    ``tied``: Z ≡ X (the AX = XB problem, 6 unknowns).  The robot-side and
    camera-side noise of each station is described by 6×6 covariances in (w, e)
    coordinates (R ← exp(w̃)R, t ← t + e) of the poses G and C as they enter
    the loop; ``G_map`` (N, 6, 6) maps the user's robot-pose noise to that of G
    (identity, or the inversion's Jacobian for eye-to-hand), same for ``C_map``.
    """

    RG: np.ndarray
    tG: np.ndarray
    RC: np.ndarray
    tC: np.ndarray
    G_map: np.ndarray
    C_map: np.ndarray
    tied: bool = False

    @property
    def n(self) -> int:
        return len(self.RG)

    @property
    def n_par(self) -> int:
        return 6 if self.tied else 12


def _inversion_map(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, 6, 6) Jacobian of (w, e) noise of a pose (R, t) onto that of its inverse."""
    Ri = _T(R)
    L = np.zeros((len(R), 6, 6))
    L[:, :3, :3] = -Ri
    L[:, 3:, :3] = -Ri @ _skew(t)
    L[:, 3:, 3:] = -Ri
    return L


def _loop(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray, tZ: np.ndarray
          ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Residuals r (N, 6) = (log(G X C Z_R⁻¹), translation of G X C − t_Z) in the Z parent frame."""
    RGX = p.RG @ RX
    M = RGX @ p.RC @ RZ.T
    rR = _log_so3(M)
    q = _apply(RX, p.tC) + tX            # target (C's origin) in the X parent frame
    lever = _apply(p.RG, q)               # from the gripper origin, in the base frame
    rt = lever + p.tG - tZ
    return np.concatenate([rR, rt], axis=1), {"M": M, "RGX": RGX, "q": q, "lever": lever,
                                               "rR": rR, "Jl": _jl_inv(rR)}


def _jacobian(p: _Problem, aux: dict[str, np.ndarray], tZ: np.ndarray) -> np.ndarray:
    """∂r/∂(ξ_X, ξ_Z) (N, 6, 12) for left perturbations X ← exp(ξ_X) X, Z ← exp(ξ_Z) Z."""
    n = p.n
    Jl = aux["Jl"]
    J = np.zeros((n, 6, 12))
    J[:, :3, 0:3] = Jl @ p.RG
    J[:, :3, 6:9] = -Jl @ aux["M"]
    J[:, 3:, 0:3] = -p.RG @ _skew(aux["q"])
    J[:, 3:, 3:6] = p.RG
    J[:, 3:, 6:9] = _skew(np.broadcast_to(tZ, (n, 3)))
    J[:, 3:, 9:12] = -np.eye(3)
    if p.tied:
        return J[:, :, :6] + J[:, :, 6:]
    return J


def _noise_jacobians(p: _Problem, aux: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """∂r/∂(robot-pose noise) and ∂r/∂(camera-pose noise), each (N, 6, 6), (w, e) order."""
    n = p.n
    Jl = aux["Jl"]
    Jg = np.zeros((n, 6, 6))
    Jg[:, :3, :3] = Jl
    Jg[:, 3:, :3] = -_skew(aux["lever"])
    Jg[:, 3:, 3:] = np.eye(3)
    Jc = np.zeros((n, 6, 6))
    Jc[:, :3, :3] = Jl @ aux["RGX"]
    Jc[:, 3:, 3:] = aux["RGX"]
    return Jg @ p.G_map, Jc @ p.C_map


def _components(p: _Problem, aux: dict[str, np.ndarray]) -> np.ndarray:
    """Station covariances of unit variances (4, N, 6, 6): robot rotation, robot translation,
    camera rotation, camera translation."""
    Jg, Jc = _noise_jacobians(p, aux)
    out = np.empty((4, p.n, 6, 6))
    out[0] = Jg[:, :, :3] @ _T(Jg[:, :, :3])
    out[1] = Jg[:, :, 3:] @ _T(Jg[:, :, 3:])
    out[2] = Jc[:, :, :3] @ _T(Jc[:, :, :3])
    out[3] = Jc[:, :, 3:] @ _T(Jc[:, :, 3:])
    return out


# ============================================================== solver
@dataclass
class _Fit:
    RX: np.ndarray
    tX: np.ndarray
    RZ: np.ndarray
    tZ: np.ndarray
    var: np.ndarray             # (4,) variances: robot rot, robot trans, camera rot, camera trans
    H: np.ndarray               # information (n_par, n_par) at the solution
    r: np.ndarray               # (N, 6) residuals
    chi2: np.ndarray            # (N,) Mahalanobis squared
    iterations: int
    converged: bool
    null: np.ndarray = field(default_factory=lambda: np.zeros((0, 12)))
    redundancy: float = 0.0
    vce_cov: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    serial: tuple[int, float] | None = None
    blocks: tuple[np.ndarray, float] | None = None


def _f_ratio(nu: np.ndarray) -> np.ndarray:
    """6·F₆,ν(0.95) / χ²₆(0.95): how much wider a 95 % ellipsoid in 6 dimensions must be
    when its scale is estimated with ν degrees of freedom (fit to 0.2 % for ν ≥ 4)."""
    x = 1.0 / np.clip(nu, 4.0, None)
    return 1.0 + x * (4.37358389 + x * (6.77678322 + x * 26.83001933))


def _widening(fit: _Fit, estimate: np.ndarray) -> np.ndarray:
    """Per-component factors (4,) for the covariance when noise levels were estimated.

    Each estimated variance ŝ has Satterthwaite degrees of freedom ν = 2ŝ²/Var(ŝ),
    with Var(ŝ) from the Helmert equations (``_Fit.vce_cov``); its components are
    widened by the F/χ² quantile ratio so that 95 % ellipsoids keep their coverage.
    """
    c = np.ones(4)
    est = [gi for gi in range(len(_GROUPS)) if estimate[gi]]
    cov_s = fit.vce_cov
    if not est or cov_s.size == 0 or not np.all(np.isfinite(cov_s)):
        return c
    # the rotation groups (robot, camera) together: their split can be poorly determined
    # (strongly anti-correlated estimates) while their total, which is what the
    # covariance of X mostly depends on, is well determined
    kinds = [[k for k, gi in enumerate(est) if set(_GROUPS[gi]) <= {0, 2}],
             [k for k, gi in enumerate(est) if not set(_GROUPS[gi]) <= {0, 2}]]
    for ks in kinds:
        if not ks:
            continue
        s = sum(float(fit.var[_GROUPS[est[k]][0]]) for k in ks)
        v = float(cov_s[np.ix_(ks, ks)].sum())
        nu = 2.0 * s * s / v if v > 0 else np.inf
        for k in ks:
            c[_GROUPS[est[k]]] = float(_f_ratio(np.array(nu)))
    return c


def _serial(p: _Problem, fit: _Fit, weights: np.ndarray | None
            ) -> tuple[np.ndarray, int, float] | None:
    """Serial correlation of the loop errors along the station order.

    The whitened residuals eᵢ = Lᵢᵀ rᵢ (Wᵢ = Lᵢ Lᵢᵀ) of consecutive inliers are
    pooled over their 6 components; when the lag-1 autocorrelation exceeds
    4/√(6m) + 0.05 (far beyond chance for independent stations), returns the
    Bartlett-weighted score covariance Ω = Σ_{|k|≤K} (1 − |k|/(K+1)) Σᵢ gᵢ gᵢ₊ₖᵀ
    (gᵢ = Jᵢᵀ Wᵢ rᵢ), the window K (first lag with autocorrelation < 0.05) and the
    integrated autocorrelation τ (the stations count as m/τ independent ones).
    Otherwise None.
    """
    inl = np.ones(p.n, dtype=bool) if weights is None else np.asarray(weights) > 0
    m = int(inl.sum())
    if m < 8:
        return None
    r, aux = _loop(p, fit.RX, fit.tX, fit.RZ, fit.tZ)
    W = np.linalg.inv(np.einsum("k,knij->nij", fit.var, _components(p, aux)))[inl]
    r = r[inl]
    try:
        Lc = np.linalg.cholesky(W)
    except np.linalg.LinAlgError:
        return None
    e = np.einsum("nji,nj->ni", Lc, r)
    e = e - e.mean(axis=0)
    den = float(np.sum(e * e))
    if den <= 0:
        return None
    rho1 = float(np.sum(e[:-1] * e[1:])) / den
    if rho1 <= 4.0 / np.sqrt(6.0 * m) + 0.05:
        return None
    kmax = max(m // 4, 1)
    K = kmax
    tau = 1.0
    rhos = []
    for k in range(1, kmax + 1):
        rk = float(np.sum(e[:-k] * e[k:])) / den
        if rk < 0.05:
            K = k - 1
            break
        rhos.append(rk)
    K = max(K, 1)
    for k, rk in enumerate(rhos[:K], start=1):
        tau += 2.0 * (1.0 - k / (K + 1)) * rk
    J = _jacobian(p, aux, fit.tZ)[inl]
    g = np.einsum("nji,njk,nk->ni", J, W, r)
    omega = g.T @ g
    for k in range(1, K + 1):
        c = g[:-k].T @ g[k:]
        omega += (1.0 - k / (K + 1)) * (c + c.T)
    return omega, K, tau


#: Block dispersion (stations from continuous streams): the inlier sequence is cut into
#: BLOCK_COUNTS contiguous blocks of equal length; used when serial correlation is found
#: and every block of the finest cut holds at least BLOCK_MIN_STATIONS stations.
BLOCK_COUNTS = (4, 8, 16)
BLOCK_MIN_STATIONS = 10


def _block_dispersion(p: _Problem, fit: _Fit, weights: np.ndarray | None,
                      null: np.ndarray | None) -> tuple[float, np.ndarray, float] | None:
    """How much more the stations' blocks disagree than the noise model says.

    For B contiguous blocks of the (inlier) station sequence, each block's score
    g_b = Σ_{i∈b} Jᵢᵀ Wᵢ rᵢ and information H_b = Σ_{i∈b} Jᵢᵀ Wᵢ Jᵢ at the joint
    estimate give φ_B = Σ_b g_bᵀ H_b⁺ g_b / (Σ_b rank H_b − rank H): the scatter of the
    blocks' own (one-step) estimates about the joint one in units of their
    model covariances (a Birge ratio; ≈ 1 for independent stations under the noise
    model).  When the errors do not average out within a block (correlated over time,
    geometry-dependent), φ grows with the block length ℓ like ℓ^β; β is fitted over
    the cuts in BLOCK_COUNTS (log–log least squares, clipped to [0, 1]) and φ is
    extrapolated from the coarsest cut (B₀ blocks) to the whole sequence:
    φ = max(1, φ_{B₀} B₀^β).  Returns (φ, the φ_B, β), or None when the blocks would
    be too short.
    """
    inl = np.ones(p.n, dtype=bool) if weights is None else np.asarray(weights) > 0
    m = int(inl.sum())
    if m < max(BLOCK_COUNTS) * BLOCK_MIN_STATIONS:
        return None
    _, d = _scales(p, fit.RX, fit.tX)
    r, aux = _loop(p, fit.RX, fit.tX, fit.RZ, fit.tZ)
    W = np.linalg.inv(np.einsum("k,knij->nij", fit.var, _components(p, aux)))[inl]
    J = (_jacobian(p, aux, fit.tZ) * d)[inl]
    P = np.eye(p.n_par) if null is None or not len(null) else np.eye(p.n_par) - null.T @ null
    JW = _T(J) @ W
    g = np.einsum("nij,nj->ni", JW, r[inl]) @ P
    Hn = JW @ J
    cg = np.concatenate([np.zeros((1, p.n_par)), np.cumsum(g, axis=0)])
    cH = np.concatenate([np.zeros((1, p.n_par, p.n_par)), np.cumsum(Hn, axis=0)])

    def rank_solve(H: np.ndarray, v: np.ndarray) -> tuple[float, int]:
        lam, V = np.linalg.eigh(P @ H @ P)
        keep = lam > 1e-9 * max(float(lam[-1]), 1e-300)
        return float(np.sum((V[:, keep].T @ v) ** 2 / lam[keep])), int(keep.sum())

    _, rank_all = rank_solve(cH[-1], np.zeros(p.n_par))
    phis = []
    for B in BLOCK_COUNTS:
        e = np.linspace(0, m, B + 1).round().astype(int)
        q, rank = 0.0, 0
        for b in range(B):
            qb, kb = rank_solve(cH[e[b + 1]] - cH[e[b]], cg[e[b + 1]] - cg[e[b]])
            q, rank = q + qb, rank + kb
        if rank <= rank_all:
            return None
        phis.append(q / (rank - rank_all))
    ph = np.array(phis)
    if not np.all(np.isfinite(ph)) or np.any(ph <= 0):
        return None
    x = -np.log(np.asarray(BLOCK_COUNTS, dtype=np.float64))   # log block length + const
    beta = float(np.polyfit(x, np.log(ph), 1)[0])
    beta_c = min(max(beta, 0.0), 1.0)
    phi = max(1.0, float(ph[0]) * float(BLOCK_COUNTS[0]) ** beta_c)
    return phi, ph, beta


def _misfit(phi0: float, n_par: int) -> bool:
    """Whether the coarsest cut's dispersion ratio φ rejects the noise model: ν φ above
    the 99.9 % quantile of χ²_ν, ν = n_par (B₀ − 1) (Wilson–Hilferty)."""
    nu = float(n_par * (BLOCK_COUNTS[0] - 1))
    a = 2.0 / (9.0 * nu)
    q = nu * (1.0 - a + 3.090232306167813 * np.sqrt(a)) ** 3
    return bool(nu * phi0 > q)


def _information(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray,
                 tZ: np.ndarray, var: np.ndarray, weights: np.ndarray | None) -> np.ndarray:
    """Σ Jᵢᵀ Σᵢ⁻¹ Jᵢ at (X, Z) for the variances ``var`` (unscaled coordinates)."""
    _, aux = _loop(p, RX, tX, RZ, tZ)
    S = np.einsum("k,knij->nij", var, _components(p, aux))
    W = np.linalg.inv(S)
    if weights is not None:
        W = W * np.asarray(weights, dtype=np.float64)[:, None, None]
    J = _jacobian(p, aux, tZ)
    return (_T(J) @ W @ J).sum(axis=0)


def _scales(p: _Problem, RX: np.ndarray, tX: np.ndarray) -> tuple[float, np.ndarray]:
    """A length L of the set-up and D = diag(1, L) per block: ξ = D ξ̃ makes ξ̃ unit-free."""
    L = float(np.sqrt(np.mean(np.einsum("ni,ni->n", p.tC, p.tC))))
    if not np.isfinite(L) or L <= 0:
        L = float(np.sqrt(np.mean(np.einsum("ni,ni->n", p.tG, p.tG))))
    if not np.isfinite(L) or L <= 0:
        L = 1.0
    d = np.array([1.0, 1.0, 1.0, L, L, L] * (1 if p.tied else 2))
    return L, d


def _state_update(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray, tZ: np.ndarray,
                  dx: np.ndarray) -> tuple[np.ndarray, ...]:
    RX, tX = _left_update(RX, tX, dx[:6])
    if p.tied:
        return RX, tX, RX, tX
    RZ, tZ = _left_update(RZ, tZ, dx[6:])
    return RX, tX, RZ, tZ


def _initial_variances(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray,
                       tZ: np.ndarray, var: np.ndarray, estimate: np.ndarray,
                       groups: list[list[int]]) -> np.ndarray:
    """A start for the variance groups to be estimated: rotation noise from the rotation
    residuals, translation noise 0.2 × rotation noise × the set-up's length L (only
    the ratio matters to the first Gauss–Newton run; Helmert's equations then fix both)."""
    r, _ = _loop(p, RX, tX, RZ, tZ)
    L, _ = _scales(p, RX, tX)
    var = np.array(var, dtype=np.float64)
    rot_est = [k for gi in range(len(groups)) if estimate[gi] for k in groups[gi] if k in (0, 2)]
    tra_est = [k for gi in range(len(groups)) if estimate[gi] for k in groups[gi] if k in (1, 3)]
    if rot_est:
        if tra_est:
            s_r = max(float(np.mean(np.einsum("ni,ni->n", r[:, :3], r[:, :3]))) / 6.0, 1e-24)
        else:
            s_r = 25.0 * max(var[1], var[3]) / (L * L)
        var[rot_est] = s_r
    if tra_est:
        var[tra_est] = 0.04 * max(var[0], var[2]) * L * L
    return var


def _floors(L: float) -> np.ndarray:
    """Smallest variance of each component: robot rotation, robot translation, camera
    rotation, camera translation (rad², length²; L the set-up's length)."""
    return np.array([1e-24, 1e-24 * L * L, 1e-24, 1e-24 * L * L])


#: Above this correlation of their rows of the Helmert matrix, the robot's and the camera's
#: rotation noise are estimated as one value (the stations cannot tell them apart) ...
ROTATION_SPLIT_CORRELATION = 0.95
#: ... and also when their separate estimates differ by less than this many standard
#: errors (the data do not support two levels: one is estimated better than two).
ROTATION_SPLIT_Z = 2.0
#: ... and always below this redundancy (6 × stations − unknowns): with few stations the
#: split is noise, and tying keeps the 95 % coverage.
ROTATION_SPLIT_MIN_DOF = 30


def _split_map(N: np.ndarray, q: np.ndarray, members: list[set[int]], dof: float = np.inf
               ) -> np.ndarray:
    """(m, m') map from the variance unknowns solved for to the m estimated groups: the
    identity, or with the robot's and the camera's rotation groups tied together when
    the Helmert matrix N cannot tell them apart, or the data (N s = q) do not show them
    to differ."""
    m = len(members)
    A = np.eye(m)
    a = next((k for k, g in enumerate(members) if 0 in g and 2 not in g), None)
    b = next((k for k, g in enumerate(members) if 2 in g and 0 not in g), None)
    if a is None or b is None:
        return A
    den = float(np.sqrt(N[a, a] * N[b, b]))
    c = float(N[a, b]) / den if den > 0 else 1.0
    tie = not c < ROTATION_SPLIT_CORRELATION or dof < ROTATION_SPLIT_MIN_DOF
    if not tie:
        try:
            Ninv = np.linalg.inv(N)
        except np.linalg.LinAlgError:
            tie = True
        else:
            s = Ninv @ q
            vd = 2.0 * float(Ninv[a, a] + Ninv[b, b] - 2.0 * Ninv[a, b])
            tie = not (vd > 0 and abs(float(s[a] - s[b])) > ROTATION_SPLIT_Z * np.sqrt(vd))
    if tie:
        A[b, a] = 1.0
        A = np.delete(A, b, axis=1)
    return A


def _helmert(J: np.ndarray, comps: np.ndarray, r: np.ndarray, var: np.ndarray,
             estimate: np.ndarray, groups: list[list[int]], w_st: np.ndarray,
             proj: np.ndarray, floor: np.ndarray, L: float,
             max_iter: int = 20, tol: float = 1e-7,
             start: tuple[np.ndarray, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Variance components at fixed (X, Z) by Helmert's equations, iterated.

    With W = Σ⁻¹ and P = W − W J H⁻¹ Jᵀ W (the residual projector), the estimates
    solve Σ_h tr(P T_g P T_h) s_h = r̂ᵀ W T_g W r̂ − tr(P T_g P Σ_fixed) for the
    groups g being estimated (the REML estimate, iterated because W depends on s;
    it holds the degrees-of-freedom correction).  Every trace is a sum over stations.
    The robot's and the camera's rotation noise are told apart only through the lever
    arm (a robot rotation error swings the target about the gripper); where the stations
    cannot tell them apart — their rows of the Helmert matrix correlate above
    ``ROTATION_SPLIT_CORRELATION``, e.g. eye-to-hand with the target close to the gripper
    origin — the two are estimated as one value.
    ``start``: (W, JW, eigenvalues, eigenvectors of H) at ``var``, when the caller has
    them (the Gauss–Newton iteration does): the first iteration reuses them.
    Returns the variances and the covariance of the estimates of the estimated groups
    (2 × the inverse Helmert matrix).
    """
    var = np.array(var, dtype=np.float64)
    est = [gi for gi in range(len(groups)) if estimate[gi]]
    mats = [comps[groups[gi]].sum(axis=0) for gi in est]
    cov_s = np.full((len(est), len(est)), np.nan)
    fixed_idx = [k for k in range(4) if not any(k in groups[gi] for gi in est)]
    m = len(est)
    N = np.full((m, m), np.nan)
    for _ in range(max_iter):
        allm = list(mats)
        if fixed_idx:
            allm.append(np.einsum("k,knij->nij", var[fixed_idx], comps[fixed_idx]))
        if start is not None:
            W, JW, lam, U = start
            start = None
        else:
            S = np.einsum("k,knij->nij", var, comps)
            W = np.linalg.inv(S) * w_st[:, None, None]
            JW = _T(J) @ W
            H = proj @ (JW @ J).sum(axis=0) @ proj
            lam, U = np.linalg.eigh(H)
        WJ = _T(JW)
        keep = lam > 1e-12 * max(float(lam[-1]), 1e-300)
        Ui = U[:, keep]
        Hinv = (Ui / lam[keep]) @ Ui.T
        B = WJ @ Hinv @ JW                                # W J H⁻¹ Jᵀ W per station
        Wr = _apply(W, r)
        Ts = np.stack(allm)                               # (groups, N, 6, 6)
        WT = W[None] @ Ts
        BT = B[None] @ Ts
        HA = Hinv[None] @ (JW[None] @ Ts @ WJ[None]).sum(axis=1)
        # tr(A_g A_h) summed over the stations, for every pair of groups at once
        WTt = np.swapaxes(WT, -1, -2).reshape(len(allm), -1)
        N = ((WT[:m].reshape(m, -1) - 2.0 * BT[:m].reshape(m, -1)) @ WTt.T
             + HA[:m].reshape(m, -1) @ np.swapaxes(HA, -1, -2).reshape(len(allm), -1).T)
        q = np.einsum("ni,gnij,nj->g", Wr, Ts[:m], Wr)
        if fixed_idx:
            q = q - N[:, m]
        A = _split_map(N[:, :m], q, [set(groups[gi]) for gi in est],
                       dof=6.0 * np.count_nonzero(w_st > 0) - J.shape[-1])
        try:
            Nr_inv = np.linalg.inv(A.T @ N[:, :m] @ A)
        except np.linalg.LinAlgError:
            return var, np.full((m, m), np.nan)
        s_new = A @ (Nr_inv @ (A.T @ q))
        cov_s = 2.0 * A @ Nr_inv @ A.T
        old = var.copy()
        for k, gi in enumerate(est):
            idx = groups[gi]
            var[idx] = max(float(s_new[k]), floor[idx[0]], 0.05 * var[idx[0]])
        # each kind of noise at least 1 % of what the other amounts to at the lever L
        rot = max(var[0], var[2])
        tra = max(var[1], var[3])
        for gi in est:
            for k in groups[gi]:
                if k in (0, 2):
                    var[k] = max(var[k], 1e-4 * tra / (L * L))
                else:
                    var[k] = max(var[k], 1e-4 * rot * L * L)
        if np.all(np.abs(var - old) <= tol * old):
            break
    return var, cov_s


def _solve(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray, tZ: np.ndarray,
           var: np.ndarray, estimate: np.ndarray, *, groups: list[list[int]],
           weights: np.ndarray | None = None, null: np.ndarray | None = None,
           max_iter: int = 100) -> _Fit:
    """Gauss–Newton on (X, Z) with station covariances Σᵢ = Σ_k var_k T_kᵢ.

    ``estimate``: which variance groups to estimate (variance-component estimation,
    Förstner's iteration, at fixed (X, Z) between Gauss–Newton runs); ``groups``:
    lists of component indices sharing one variance.  ``weights`` (N,) scales
    stations (0 = left out).  ``null`` (k, n_par) unit rows in the scaled coordinates:
    directions not updated.
    """
    n_par = p.n_par
    L, d = _scales(p, RX, tX)
    var = np.array(var, dtype=np.float64)
    estimate = np.asarray(estimate, dtype=bool)
    floor = _floors(L)
    w_st = np.ones(p.n) if weights is None else np.asarray(weights, dtype=np.float64)
    proj = np.eye(n_par)
    if null is not None and len(null):
        proj = proj - null.T @ null
    if np.any(estimate):
        var = _initial_variances(p, RX, tX, RZ, tZ, var, estimate, groups)
    converged = False
    it = 0
    estimating = bool(np.any(estimate))
    rounds = 0
    joint = 0
    vce_cov: np.ndarray | None = None
    final = not estimating
    while it < max_iter:
        it += 1
        r, aux = _loop(p, RX, tX, RZ, tZ)
        comps = _components(p, aux)
        S = np.einsum("k,knij->nij", var, comps)
        W = np.linalg.inv(S) * w_st[:, None, None]
        J = _jacobian(p, aux, tZ) * d                      # scaled coordinates
        JW = _T(J) @ W
        H = proj @ (JW @ J).sum(axis=0) @ proj
        g = proj @ np.einsum("nij,nj->i", JW, r)
        lam, U = np.linalg.eigh(H)
        keep = lam > 1e-12 * max(float(lam[-1]), 1e-300)
        Ui = U[:, keep]
        step = -(Ui / lam[keep]) @ (Ui.T @ g)
        # converged by the Newton decrement gᵀH⁺g (the cost still to gain, in χ² units):
        # invariant under a change of the base or target frame, unlike the step's size
        dec = float(-(g @ step))
        cost = float(np.einsum("ni,nij,nj->", r, W, r))
        if dec <= (1e-18 if final else 1e-8) * max(cost, 1.0):
            if final and estimating and joint < 12:
                # the joint fixed point of levels and estimate, converged tightly: levels
                # at this (X, Z), then (X, Z) at exactly those levels, until the levels stop
                # moving.  The estimate is then a function of the data alone, not of where
                # the alternation stopped (a change of the base frame, which changes nothing
                # in the model, changes X by ~1e-13 instead of ~1e-9).
                var_new, vce_cov = _helmert(J, comps, r, var, estimate, groups, w_st, proj,
                                            floor, L, max_iter=2, tol=1e-7,
                                            start=(W, JW, lam, U))
                joint += 1
                moved = not bool(np.all(np.abs(var_new - var) <= 1e-6 * var))
                var = var_new
                if moved:
                    continue
            if final:
                converged = True
                break
            # a round of variance components at this (X, Z), then Gauss–Newton again
            var_new, _ = _helmert(J, comps, r, var, estimate, groups, w_st, proj, floor, L,
                                  max_iter=1)
            rounds += 1
            final = bool(np.all(np.abs(var_new - var) <= 1e-2 * var)) or rounds >= 6
            var = var_new
            continue
        RX, tX, RZ, tZ = _state_update(p, RX, tX, RZ, tZ, d * step)
    if estimating and vce_cov is None:  # (iterations ran out) levels at the final (X, Z)
        r, aux = _loop(p, RX, tX, RZ, tZ)
        comps = _components(p, aux)
        J = _jacobian(p, aux, tZ) * d
        var, vce_cov = _helmert(J, comps, r, var, estimate, groups, w_st, proj, floor, L)
    if vce_cov is None:
        vce_cov = np.zeros((0, 0))
    r, aux = _loop(p, RX, tX, RZ, tZ)
    comps = _components(p, aux)
    S = np.einsum("k,knij->nij", var, comps)
    Winv = np.linalg.inv(S)
    chi2 = np.einsum("ni,nij,nj->n", r, Winv, r)
    W = Winv * w_st[:, None, None]
    J = _jacobian(p, aux, tZ)
    H = (_T(J) @ W @ J).sum(axis=0)
    rank = n_par - (0 if null is None else len(null))
    red = float(6 * np.count_nonzero(w_st > 0) - rank)
    return _Fit(RX, tX, RZ, tZ, var, H, r, chi2, it, converged,
                np.zeros((0, n_par)) if null is None else null, red, vce_cov)


# ============================================================== degeneracy
#: Thresholds of the degeneracy analysis (all unit-free).
#: Structural: the gripper's orientations spread about a direction u by less than
#: √STRUCTURAL_KAPPA times their noise (κ = λ(S)/(2σ²(N − 1)), S the scatter of
#: the rotations' action on u): all rotation axes (nearly) parallel to u.
STRUCTURAL_KAPPA = 4.0
#: Precision: a direction of X is poorly determined when the stations carry, per
#: station, less than this fraction of the information of one loop (in noise units:
#: the motions amplify the noise by more than 1/√(N · WEAK_INFORMATION)) ...
WEAK_INFORMATION = 1e-2
#: ... and its 95 % half-width is above this (deg) for a rotation ...
WEAK_ROTATION_DEG = 1.5
#: ... or above this fraction of the camera–target distance for a translation.
WEAK_TRANSLATION_FRACTION = 0.015


@dataclass
class _Degeneracy:
    reset: np.ndarray              # (k, 3) translation directions of X fixed to the reference
    weak_rot: np.ndarray           # (k, 3) rotation axes of X poorly determined
    weak_rot_bound: np.ndarray     # (k,) 95 % half-widths (rad)
    weak_trans: np.ndarray         # (k, 3) translation directions poorly determined
    weak_trans_bound: np.ndarray   # (k,) 95 % half-widths (length)
    singular: np.ndarray           # (k, 6) other directions with no information at all
    kappa: np.ndarray              # (3,) spread-to-noise of the three principal directions


def _structural(p: _Problem, var_rot_robot: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Principal directions u (X's parent frame) of the orientation scatter and κ_u.

    For stations the orientations are the robot poses Gᵢ; for the motions Aᵢ of the
    AX = XB problem (``p.tied``) they are the identity and the Aᵢ (each motion starts from
    the identity: two motions about different axes determine X, two stations do not)."""
    R = np.concatenate([np.eye(3)[None], p.RG]) if p.tied else p.RG
    Rm = R.mean(axis=0)
    D = R - Rm
    S = np.einsum("nji,njk->ik", D, D)       # Σ (Rᵢ − R̄)ᵀ(Rᵢ − R̄): |(Rᵢ − R̄) u|² summed
    lam, U = np.linalg.eigh(S)
    noise = 2.0 * max(var_rot_robot, 1e-24) * max(len(R) - 1, 1)   # 1e-12 rad: rounding
    kappa = np.clip(lam, 0.0, None) / noise
    return U.T, kappa, lam


def _robot_rotation_noise(fit: _Fit, estimate: np.ndarray, weights: np.ndarray | None
                          ) -> float:
    """The robot's rotation noise variance for the structural test: as given, or as
    estimated but at most what the median rotation residual allows (robot and camera
    alike), so that a few bad stations cannot inflate it and make general motions look
    planar."""
    if not estimate[0]:
        return float(fit.var[0])
    inl = np.ones(len(fit.r), dtype=bool) if weights is None else np.asarray(weights) > 0
    rr = np.einsum("ni,ni->n", fit.r[inl, :3], fit.r[inl, :3])
    robust = float(np.median(rr)) / 2.365973884375338 / 2.0   # χ²₃ median; robot = camera
    return min(float(fit.var[0]), max(robust, 1e-24))


def _weak(C6: np.ndarray, tX: np.ndarray, L: float, s_rot: float, s_tr: float, m: int,
          C6_model: np.ndarray | None = None
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Axes of X's rotation and translation that the stations determine poorly.

    Both tests must hold: the information per station along the axis, in units of
    one loop's noise (s_rot per rotation axis, s_tr per translation axis), is below
    WEAK_INFORMATION (the motions, not the noise, are to blame), and the 95 %
    half-width exceeds WEAK_ROTATION_DEG or WEAK_TRANSLATION_FRACTION · L (it matters).
    ``C6_model``: the noise model's covariance for the information test, when ``C6``
    (the bounds) also carries correlated or misfitting errors (those are not the
    motions' fault).
    """
    lr, Ur = np.linalg.eigh(C6[:3, :3])
    Ct = _translation_cov(C6, tX)
    lt, Ut = np.linalg.eigh(Ct)
    lr, lt = np.clip(lr, 1e-300, None), np.clip(lt, 1e-300, None)
    br = _Z95 * np.sqrt(lr)
    bt = _Z95 * np.sqrt(lt)
    if C6_model is None:
        ir, it = lr, lt
    else:
        ir = np.clip(np.einsum("ij,ik,kj->j", Ur, C6_model[:3, :3], Ur), 1e-300, None)
        it = np.clip(np.einsum("ij,ik,kj->j", Ut, _translation_cov(C6_model, tX), Ut),
                     1e-300, None)
    m = max(m, 1)
    kr = (s_rot / (ir * m) < WEAK_INFORMATION) & (br > np.radians(WEAK_ROTATION_DEG))
    kt = (s_tr / (it * m) < WEAK_INFORMATION) & (bt > WEAK_TRANSLATION_FRACTION * L)
    return Ur.T[kr], br[kr], Ut.T[kt], bt[kt]


def _loop_noise(p: _Problem, fit: _Fit, weights: np.ndarray | None) -> tuple[float, float]:
    """Per-axis noise variance of one loop: rotation, and translation (mean over stations)."""
    _, aux = _loop(p, fit.RX, fit.tX, fit.RZ, fit.tZ)
    S = np.einsum("k,knij->nij", fit.var, _components(p, aux))
    inl = np.ones(p.n, dtype=bool) if weights is None else np.asarray(weights) > 0
    s_rot = float(np.mean(np.einsum("nii->n", S[inl, :3, :3]))) / 3.0
    s_tr = float(np.mean(np.einsum("nii->n", S[inl, 3:, 3:]))) / 3.0
    return s_rot, s_tr


def _translation_cov(C6: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Covariance of the translation vector t of exp(ξ)(R, t): δt = v − t̃ ω (first order)."""
    A = np.concatenate([-_skew(t), np.eye(3)], axis=1)
    return A @ C6 @ A.T


def _fmt(v: np.ndarray, prec: int = 3) -> str:
    return "(" + ", ".join(f"{float(x):.{prec}f}" for x in v) + ")"


def _orient(u: np.ndarray) -> np.ndarray:
    """Sign convention for reported directions: the largest-magnitude component positive."""
    k = int(np.argmax(np.abs(u)))
    return u if u[k] >= 0 else -u


# ============================================================== result
@dataclass(frozen=True, eq=False)
class HandEyeResult:
    """The result of :func:`calibrate_hand_eye`.

    Which transform is which (``setup``):

    * ``"eye-in-hand"``: ``X`` = the camera's pose in the gripper frame
      (cam2gripper), ``Z`` = the target's pose in the robot base frame
      (target2base); every station closes base←target = Gᵢ X Cᵢ.
    * ``"eye-to-hand"``: ``X`` = the camera's pose in the base frame (cam2base),
      ``Z`` = the target's pose in the gripper frame (target2gripper); Gᵢ Z = X Cᵢ.

    Attributes
    ----------
    X, Z : Displacement, batch shape ()
        The two fixed transforms (see above), in the length unit of the input.
    X_covariance, Z_covariance : ndarray, shape (6, 6)
        Covariance of ξ = (X_true ∘ X̂⁻¹).log() written as (ξ.real, ξ.dual) —
        a left perturbation X_true = exp(ξ) X̂, rotation (rad) first, then the
        dual part (length).  Directions reset to a reference (see
        ``unobservable``) have zero variance.
    covariance : ndarray, shape (12, 12)
        Joint covariance of (ξ_X, ξ_Z) in the same coordinates.
    rotation_residuals, translation_residuals : ndarray, shape (N,)
        Angle (rad) and translation (length) of each station's loop
        Eᵢ = Z⁻¹ Gᵢ X Cᵢ (eye-in-hand) or Z⁻¹ Gᵢ⁻¹ X Cᵢ (eye-to-hand).
    station_chi2 : ndarray, shape (N,)
        Each loop's squared Mahalanobis distance under the noise model
        (≈ χ² with 6 degrees of freedom for inliers).
    inliers : ndarray of bool, shape (N,)
        Stations used in the final fit (all of them unless ``robust=True``).
    degenerate : bool
        Whether some direction of X is not (or only poorly) determined.
    unobservable : ndarray, shape (k, 6)
        Unit rows in the ξ coordinates of X: (u, 0) for a rotation axis, (0, u) for
        a translation direction; empty (0, 6) when everything is determined.
    rotation_sigma, translation_sigma : ndarray, shape (2,)
        Noise levels (robot, camera) used for the weights and the covariances:
        given, or estimated from the residuals (variance components, with the
        degrees-of-freedom correction).
    noise_estimated : tuple of bool
        (rotation, translation): whether each was estimated.
    dof : float
        Degrees of freedom of the fit (6 × inliers − number of determined unknowns).
    setup, method : str
        As requested.
    iterations : int
        Gauss–Newton iterations of the final fit (noise-level rounds included).
    effective_stations : float
        The number of inliers, or, when the loop errors are correlated along the station
        sequence (stations sampled from streams), the number of independent stations they
        are worth (inliers / the integrated autocorrelation); the covariances then come
        from the autocorrelation of the scores.
    correlation_lag : int
        0, or the window (in stations) of that autocorrelation.
    covariance_method : str
        How ``X_covariance`` and ``Z_covariance`` were obtained: ``"information"``
        (independent stations: the inverse information matrix of the noise model,
        widened for estimated noise levels), ``"autocorrelation"`` (stations in
        sequence with correlated loop errors: a sandwich with the scores'
        autocorrelation) or ``"block-dispersion"`` (at least 160 inliers in sequence,
        e.g. samples of continuous streams, whose loop errors are serially correlated or
        whose contiguous blocks disagree beyond the noise model: the information
        covariance scaled by that disagreement, extrapolated to the whole sequence;
        see docs/hand-eye.md).
    block_dispersion : ndarray, shape (3,)
        For ``"block-dispersion"``: the dispersion ratios φ_B of the sequence cut into
        4, 8 and 16 blocks (≈ 1 for independent stations); empty otherwise.
    messages : tuple of str
        The plain-words degeneracy messages (also issued as
        :class:`~dualkin.errors.DegenerateMotionWarning`).

    Examples
    --------
    >>> import dualkin as dk
    >>> rng = np.random.default_rng(1)
    >>> X = dk.Displacement.exp(dk.DualVector([0.1, -0.2, 0.3], [0.02, 0.05, 0.1]))
    >>> Z = dk.Displacement.exp(dk.DualVector([0.0, 0.5, 0.1], [0.6, 0.1, -0.2]))
    >>> G = dk.Displacement.random(rng, (8,))               # gripper2base
    >>> C = X.inv() @ G.inv() @ Z                          # target2cam: G X C = Z
    >>> res = dk.calibrate_hand_eye(G, C)
    >>> bool(res.X.allclose(X, atol=1e-9)), bool(res.Z.allclose(Z, atol=1e-9))
    (True, True)
    >>> res.degenerate, res.unobservable.shape
    (False, (0, 6))
    """

    X: Displacement
    Z: Displacement
    X_covariance: np.ndarray
    Z_covariance: np.ndarray
    covariance: np.ndarray
    rotation_residuals: np.ndarray
    translation_residuals: np.ndarray
    station_chi2: np.ndarray
    inliers: np.ndarray
    degenerate: bool
    unobservable: np.ndarray
    rotation_sigma: np.ndarray
    translation_sigma: np.ndarray
    noise_estimated: tuple[bool, bool]
    dof: float
    setup: str
    method: str
    iterations: int
    effective_stations: float = 0.0
    correlation_lag: int = 0
    messages: tuple[str, ...] = ()
    covariance_method: str = "information"
    block_dispersion: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        freeze(self)

    @property
    def n_stations(self) -> int:
        """Number of stations given (inliers and outliers)."""
        return int(self.inliers.size)

    def bounds(self, which: Literal["X", "Z"] = "X", level: float = 0.95
               ) -> tuple[np.ndarray, np.ndarray]:
        """Per-axis half-widths of the ``level`` confidence intervals of X (or Z).

        Returns
        -------
        rotation : ndarray, shape (3,)
            Half-widths (rad) of the rotation error about the parent frame's axes
            (the components of ξ.real).
        translation : ndarray, shape (3,)
            Half-widths (length) of the error of the translation vector.

        Examples
        --------
        >>> import dualkin as dk
        >>> rng = np.random.default_rng(1)
        >>> X = dk.Displacement.exp(dk.DualVector([0.1, -0.2, 0.3], [0.02, 0.05, 0.1]))
        >>> G = dk.Displacement.random(rng, (8,))
        >>> C = X.inv() @ G.inv()                          # target at the base origin
        >>> rot, trans = dk.calibrate_hand_eye(G, C, rotation_sigma=1e-3,
        ...                                    translation_sigma=1e-3).bounds()
        >>> rot.shape, bool(np.all(rot > 0)), bool(np.all(trans > 0))
        ((3,), True, True)
        """
        if which not in ("X", "Z"):
            raise ValueError(f"bounds: which must be 'X' or 'Z', got {which!r}")
        if not 0 < level < 1:
            raise ValueError(f"bounds: level must be in (0, 1), got {level}")
        from statistics import NormalDist

        z = NormalDist().inv_cdf(0.5 + level / 2)
        C = self.X_covariance if which == "X" else self.Z_covariance
        T = self.X if which == "X" else self.Z
        Ct = _translation_cov(C, np.asarray(T.translation))
        rot = z * np.sqrt(np.clip(np.diag(C)[:3], 0.0, None))
        trans = z * np.sqrt(np.clip(np.diag(Ct), 0.0, None))
        return rot, trans

    def summary(self, unit: str = "") -> str:
        """A plain-text report: X and Z with 95 % bounds, residuals, inliers, degeneracy.

        Parameters
        ----------
        unit : str
            Name of the length unit, for the text only (e.g. ``"mm"``).

        Examples
        --------
        >>> import dualkin as dk
        >>> rng = np.random.default_rng(1)
        >>> X = dk.Displacement.exp(dk.DualVector([0.1, -0.2, 0.3], [0.02, 0.05, 0.1]))
        >>> G = dk.Displacement.random(rng, (8,))
        >>> print(dk.calibrate_hand_eye(G, X.inv() @ G.inv()).summary("m").splitlines()[0])
        hand-eye calibration (eye-in-hand): 8 stations, 8 inliers
        """
        u = f" {unit}" if unit else ""
        names = (("X", "camera in gripper (cam2gripper)", "Z", "target in base (target2base)")
                 if self.setup == "eye-in-hand" else
                 ("X", "camera in base (cam2base)", "Z", "target in gripper (target2gripper)"))
        lines = [f"hand-eye calibration ({self.setup}): {self.n_stations} stations, "
                 f"{int(self.inliers.sum())} inliers"]
        for key, desc in (("X", names[1]), ("Z", names[3])):
            T = self.X if key == "X" else self.Z
            rot, trans = self.bounds("X" if key == "X" else "Z")
            q, t = T.as_quaternion_translation()
            ang = np.degrees(_so3.log_rotation(np.asarray(T.rotation))[1])
            axis = _so3.log_rotation(np.asarray(T.rotation))[0]
            lines.append(f"{key} = {desc}:")
            lines.append(f"  translation     {_fmt(t, 5)}{u}  ± {_fmt(trans, 5)}{u} (95 %)")
            if self.degenerate and np.any(self.unobservable[:, 3:]):
                lines.append("                  (along the directions that the motions do not "
                             "determine it is set by convention, with no bound: see below)")
            ax = "—" if not np.all(np.isfinite(axis)) else _fmt(axis, 4)
            lines.append(f"  rotation        {float(ang):.4f} deg about {ax}  "
                         f"± {_fmt(np.degrees(rot), 4)} deg (95 %, about the axes)")
            lines.append(f"  quaternion      (w, x, y, z) = {_fmt(q, 6)}")
        inl = self.inliers
        rr = np.degrees(self.rotation_residuals[inl])
        tr = self.translation_residuals[inl]
        lines.append("loop residuals of the inliers:")
        lines.append(f"  rotation        RMS {np.sqrt(np.mean(rr ** 2)):.4f} deg, "
                     f"median {np.median(rr):.4f}, max {np.max(rr):.4f}")
        lines.append(f"  translation     RMS {np.sqrt(np.mean(tr ** 2)):.5g}{u}, "
                     f"median {np.median(tr):.5g}, max {np.max(tr):.5g}")
        how = {(True, True): "estimated", (False, False): "given",
               (True, False): "rotation estimated, translation given",
               (False, True): "rotation given, translation estimated"}[self.noise_estimated]
        sr = np.degrees(self.rotation_sigma)
        ts = self.translation_sigma
        if self.noise_estimated[1]:  # one level for both: the loops cannot tell them apart
            tr_text = f"translation {ts[0]:.4g}{u} (robot and camera alike: one level)"
        else:
            tr_text = f"translation robot {ts[0]:.4g} / camera {ts[1]:.4g}{u}"
        lines.append(f"noise per axis ({how}): rotation robot {sr[0]:.4f} / camera "
                     f"{sr[1]:.4f} deg, {tr_text}")
        if self.covariance_method == "block-dispersion":
            ph = ", ".join(f"{float(v):.3g}" for v in self.block_dispersion)
            lines.append(f"loop errors are correlated along the station sequence (over "
                         f"{self.correlation_lag} stations) and do not average out: blocks of "
                         f"the sequence disagree {ph} times more than the noise model says "
                         f"(4, 8, 16 blocks); the bounds use that dispersion, extrapolated to "
                         f"the whole sequence (covariance: block-dispersion), worth about "
                         f"{self.effective_stations:.0f} independent stations")
        elif self.correlation_lag:
            lines.append(f"loop errors are correlated along the station sequence (over "
                         f"{self.correlation_lag} stations): the bounds use that correlation "
                         f"(covariance: autocorrelation), worth about "
                         f"{self.effective_stations:.0f} independent stations")
        if not inl.all():
            out = np.flatnonzero(~inl)
            shown = ", ".join(str(int(i)) for i in out[:20]) + (" …" if len(out) > 20 else "")
            lines.append(f"outliers ({len(out)}): stations {shown}")
        loops = [m for m in self.messages if m.startswith("the station loops do not close")]
        others = [m for m in self.messages if m not in loops]
        if self.degenerate:
            lines.append("degenerate motions:")
            lines.extend(f"  {m}" for m in others)
        else:
            lines.append("motions: every direction of X and Z is determined")
        lines.extend(f"loops: {m}" for m in loops)
        return "\n".join(lines)

    def __repr__(self) -> str:
        _, t = self.X.as_quaternion_translation()
        return (f"HandEyeResult(setup={self.setup!r}, stations={self.n_stations}, "
                f"inliers={int(self.inliers.sum())}, X translation={_fmt(t, 4)}, "
                f"degenerate={self.degenerate})")


# ============================================================== driver
#: The estimated variance groups (indices into robot rotation, robot translation, camera
#: rotation, camera translation).  The rotation noise of robot and camera is estimated
#: separately: a robot rotation error swings the target about the gripper (the lever
#: arm shows in the loops' translations) and a camera rotation error does not, so the
#: loops tell them apart, and real robots are usually far more precise than the camera.
#: The translation noise of robot and camera enters every loop alike (an isotropic
#: offset) and cannot be told apart: one value for both.
_GROUPS = [[0], [2], [1, 3]]


def _component_mask(estimate: np.ndarray) -> np.ndarray:
    """(4,) bool: which variance components belong to an estimated group."""
    mask = np.zeros(4, dtype=bool)
    for gi, g in enumerate(_GROUPS):
        mask[g] = bool(estimate[gi])
    return mask


def _noise_setup(rotation_sigma: Any, translation_sigma: Any
                 ) -> tuple[np.ndarray, np.ndarray]:
    rs = _sigma_pair(rotation_sigma, "rotation_sigma")
    ts = _sigma_pair(translation_sigma, "translation_sigma")
    var = np.ones(4)
    if rs is not None:
        var[0], var[2] = rs[0] ** 2, rs[1] ** 2
    if ts is not None:
        var[1], var[3] = ts[0] ** 2, ts[1] ** 2
    return var, np.array([rs is None, rs is None, ts is None])


def _constraint_rows(dirs: np.ndarray, tX: np.ndarray, L: float, n_par: int) -> np.ndarray:
    """Rows (scaled coordinates) of d(u·t_X)/dξ̃ for each direction u, orthonormalised."""
    rows = np.zeros((len(dirs), n_par))
    for k, u in enumerate(dirs):
        rows[k, :3] = np.cross(tX, u)
        rows[k, 3:6] = L * u
    q, _ = np.linalg.qr(rows.T)
    return np.ascontiguousarray(q.T)


def _reset(p: _Problem, fit: _Fit, dirs: np.ndarray) -> tuple[np.ndarray, ...]:
    """Move X along each u so that u·t_X = 0, and Z with it (the loops are unchanged)."""
    RX, tX, RZ, tZ = fit.RX, fit.tX.copy(), fit.RZ, fit.tZ.copy()
    for u in dirs:
        m = _apply(p.RG, u).mean(axis=0)        # the same direction seen in Z's frame
        s = -float(u @ tX)
        tX = tX + s * u
        if not p.tied:
            tZ = tZ + s * m
    if p.tied:
        RZ, tZ = RX, tX
    return RX, tX, RZ, tZ


def _analyse(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray, tZ: np.ndarray,
             var: np.ndarray, estimate: np.ndarray, weights: np.ndarray | None,
             reference: str) -> tuple[_Fit, _Degeneracy, np.ndarray]:
    """Fit, find the undetermined directions, fix them to the reference, refit.

    Returns the fit, the degeneracy record and the covariance (n_par, n_par).
    """
    fit = _solve(p, RX, tX, RZ, tZ, var, estimate, groups=_GROUPS, weights=weights)
    L, d = _scales(p, fit.RX, fit.tX)
    U, kappa, _ = _structural(p, _robot_rotation_noise(fit, estimate, weights))
    reset = U[kappa < STRUCTURAL_KAPPA]
    null = None
    if len(reset):
        RX, tX, RZ, tZ = _reset(p, fit, reset)
        for _ in range(3):
            null = _constraint_rows(reset, tX, L, p.n_par)
            fit = _solve(p, RX, tX, RZ, tZ, fit.var, estimate, groups=_GROUPS,
                         weights=weights, null=null)
            RX, tX, RZ, tZ = _reset(p, fit, reset)
            if np.max(np.abs([u @ fit.tX for u in reset])) <= 1e-12 * L:
                break
        fit.RX, fit.tX, fit.RZ, fit.tZ = RX, tX, RZ, tZ
        null = _constraint_rows(reset, tX, L, p.n_par)
    # covariance on the determined subspace (scaled coordinates for conditioning), widened
    # for the uncertainty of estimated noise levels
    P = np.eye(p.n_par) if null is None else np.eye(p.n_par) - null.T @ null

    def det_pinv(H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Ht = d[:, None] * H * d[None, :]
        lam, V = np.linalg.eigh(P @ Ht @ P)
        top = max(float(lam[-1]), 1e-300)
        keep = lam > 1e-10 * top
        if null is not None:  # the constraint directions are zero by design: not "singular"
            keep &= np.abs(V.T @ null.T).max(axis=1, initial=0.0) < 0.5
        sing = V[:, (lam <= 1e-10 * top)]
        if null is not None and sing.size:
            sing = sing[:, np.abs(sing.T @ null.T).max(axis=1) < 0.5]
        Ct = (V[:, keep] / lam[keep]) @ V[:, keep].T
        return d[:, None] * Ct * d[None, :], sing

    widen = _widening(fit, estimate)
    cov, sing = det_pinv(fit.H)
    cov_model = cov
    serial = _serial(p, fit, weights)
    blocks = _block_dispersion(p, fit, weights, null)
    if blocks is not None and serial is None and not _misfit(blocks[1][0], p.n_par):
        blocks = None
    if blocks is not None:
        # many stations from continuous streams whose errors do not average out (correlated
        # over time, geometry-dependent): the model covariance scaled by the blocks'
        # dispersion, extrapolated to the whole sequence; widened for the B₀ − 1 blocks'
        # worth of degrees of freedom of that scale
        phi, phis, beta = blocks
        nu = float(p.n_par * (BLOCK_COUNTS[0] - 1))
        cov = cov * phi * float(_f_ratio(np.array(nu)))
        fit.serial = (0 if serial is None else serial[1], phi)
        fit.blocks = (phis, beta)
    elif serial is not None:
        # stations in sequence with correlated loop errors (e.g. samples of two streams):
        # a sandwich covariance with the score autocorrelation (Bartlett window)
        omega, lag, tau = serial
        cov = cov @ omega @ cov * float(_f_ratio(np.array(fit.redundancy / (6.0 * (lag + 1)))))
        fit.serial = (lag, tau)
    elif not np.all(widen == 1.0):
        cov, _ = det_pinv(_information(p, fit.RX, fit.tX, fit.RZ, fit.tZ, fit.var * widen,
                                       weights))
    singular = np.zeros((0, 6))
    if sing.size:
        xs = (d[:6, None] * sing[:6]).T
        nrm = np.linalg.norm(xs, axis=1)
        singular = xs[nrm > 1e-8] / nrm[nrm > 1e-8, None]
    s_rot, s_tr = _loop_noise(p, fit, weights)
    m = p.n if weights is None else int(np.count_nonzero(weights))
    wr, br, wt, bt = _weak(cov[:6, :6], fit.tX, L, s_rot, s_tr, m,
                           None if fit.serial is None else cov_model[:6, :6])
    if len(reset) and len(wt):
        keep_t = np.abs(wt @ reset.T).max(axis=1) < 0.9
        wt, bt = wt[keep_t], bt[keep_t]
    deg = _Degeneracy(reset, wr, br, wt, bt, singular, kappa)
    del reference
    return fit, deg, cov


def _messages(deg: _Degeneracy, frame: str, origin: str, L: float, unit_hint: str = "",
              tied: bool = False) -> list[str]:
    """The degeneracy in words; ``tied``: for the motions of AX = XB (no robot, no Z)."""
    robot, robots, moves_z = ("the motions A", "the motions A's", "") if tied else \
        ("the robot", "the robot's", " and moves Z with it")
    stations = "motions" if tied else "stations"
    msgs = []
    k = len(deg.reset)
    if k == 1:
        u = _orient(deg.reset[0])
        msgs.append(
            f"all rotations of {robot} are about axes parallel to {_fmt(u)} ({frame}) "
            f"(planar or single-axis motion: orientation spread about it only "
            f"{np.sqrt(max(float(np.min(deg.kappa)), 0.0)):.1f} × the noise): the "
            f"translation of X along {_fmt(u)} is not determined; the estimate sets it to 0 "
            f"relative to the {origin} (X's origin is put in the plane through the {origin} "
            f"normal to that direction){moves_z}; add {stations} that rotate about "
            f"another axis to determine it")
    elif k == 2:
        msgs.append(
            f"{robots} orientation varies beyond the noise about one direction only: the "
            f"translation of X in the plane spanned by {_fmt(_orient(deg.reset[0]))} and "
            f"{_fmt(_orient(deg.reset[1]))} ({frame}) is not determined; the estimate sets it "
            f"to 0 relative to the {origin}{moves_z}")
    elif k == 3:
        msgs.append(
            f"{robot} do{'' if tied else 'es'} not rotate beyond the noise (pure "
            f"translations): the translation of X is not determined in any direction; the "
            f"estimate sets it to 0 (X's origin at the {origin}){moves_z}; the rotation of X "
            f"comes from the directions of the translations")
    for u, b in zip(deg.weak_rot, deg.weak_rot_bound, strict=True):
        msgs.append(
            f"the rotation of X about {_fmt(_orient(u))} ({frame}) is poorly determined: "
            f"± {np.degrees(b):.2f} deg (95 %) — the rotations between {stations} are small for "
            f"the noise; kept at the data's estimate")
    for u, b in zip(deg.weak_trans, deg.weak_trans_bound, strict=True):
        msgs.append(
            f"the translation of X along {_fmt(_orient(u))} ({frame}) is poorly determined: "
            f"± {b:.4g}{unit_hint} (95 %, {100 * b / L:.0f} % of the camera–target distance) — "
            f"the rotations between {stations} are small for the noise; kept at the data's "
            f"estimate")
    for row in deg.singular:
        msgs.append(
            f"the {stations} carry no information on the direction ξ = {_fmt(row)} of X; it is "
            f"left at the closed-form value")
    return msgs


def _unobservable_rows(deg: _Degeneracy) -> np.ndarray:
    rows = [np.concatenate([np.zeros(3), _orient(u)]) for u in deg.reset]
    rows += [np.concatenate([_orient(u), np.zeros(3)]) for u in deg.weak_rot]
    rows += [np.concatenate([np.zeros(3), _orient(u)]) for u in deg.weak_trans]
    rows += [_orient(r) for r in deg.singular]
    return np.array(rows).reshape(-1, 6)


# ---------------------------------------------------------------- robust
def _screw_screen(p: _Problem, n_partners: int = 10) -> np.ndarray:
    """Station scores from the screw invariant "A and B turn by the same angle".

    For each station i and up to ``n_partners`` others j spread over the set, the
    motion pair Aᵢⱼ = Gⱼ⁻¹Gᵢ, Bᵢⱼ = CⱼCᵢ⁻¹ must have equal rotation angles
    whatever X is.  Returns median_j |Δα| / (1.4826 · MAD over all pairs): large for
    a station inconsistent with most of the others.
    """
    n = p.n
    k = min(n - 1, n_partners)
    offs = np.unique(np.round(np.linspace(1, n - 1, k)).astype(int))
    i = np.repeat(np.arange(n), len(offs))
    j = (i + np.tile(offs, n)) % n
    RA = _T(p.RG[j]) @ p.RG[i]
    RB = p.RC[j] @ _T(p.RC[i])
    da = np.abs(_so3.log_rotation(RA)[1] - _so3.log_rotation(RB)[1]).reshape(n, len(offs))
    scale = max(1.4826 * float(np.median(da)), 1e-15)  # σ of Δα from the median of |Δα|
    return np.median(da, axis=1) / scale


def _robust_start(p: _Problem, var: np.ndarray, estimate: np.ndarray
                  ) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """A starting (X, Z) and a first inlier set from a least-median search."""
    n = p.n
    score = _screw_screen(p)
    ok = score <= 3.0
    if ok.sum() < max(3, n // 2):
        ok = score <= np.sort(score)[max(3, n // 2) - 1]
    idx = np.flatnonzero(ok)
    cands = [_closed_form(p.RG, p.tG, p.RC, p.tC, idx)[:4]]
    rng = np.random.default_rng(0)
    m = min(4, len(idx))
    for _ in range(40):
        sub = np.sort(rng.choice(idx, size=m, replace=False))
        try:
            cands.append(_closed_form(p.RG, p.tG, p.RC, p.tC, sub)[:4])
        except np.linalg.LinAlgError:
            continue
    r0, _ = _loop(p, *cands[0])
    a = max(float(np.median(np.einsum("ni,ni->n", r0[:, :3], r0[:, :3]))), 1e-300)
    b = max(float(np.median(np.einsum("ni,ni->n", r0[:, 3:], r0[:, 3:]))), 1e-300)
    best, best_score, best_e = cands[0], np.inf, None
    for c in cands:
        if not all(np.all(np.isfinite(x)) for x in c):
            continue
        r, _ = _loop(p, *c)
        e = np.einsum("ni,ni->n", r[:, :3], r[:, :3]) / a + \
            np.einsum("ni,ni->n", r[:, 3:], r[:, 3:]) / b
        s = float(np.median(e))
        if s < best_score:
            best, best_score, best_e = c, s, e
    assert best_e is not None
    # the better half, and never fewer than the 3 stations a calibration needs
    keep = max(3, -(-n // 2))
    first = np.zeros(n, dtype=bool)
    first[np.argsort(best_e, kind="stable")[:keep]] = True
    return best, first


def _robust_fit(p: _Problem, var: np.ndarray, estimate: np.ndarray
                ) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray]:
    """Iterative trimming of the loops: fit on the inliers, keep the consistent stations."""
    start, inl = _robust_start(p, var, estimate)
    state = start
    v = var
    for _ in range(12):
        w = inl.astype(float)
        fit = _solve(p, state[0], state[1], state[2], state[3], v, estimate, groups=_GROUPS,
                     weights=w)
        state = (fit.RX, fit.tX, fit.RZ, fit.tZ)
        v = fit.var
        new = fit.chi2 <= _CHI2_6_999
        if new.sum() < 3:
            break
        if np.array_equal(new, inl):
            break
        inl = new
    return state, inl, v


# ---------------------------------------------------------------- common entry
#: Given noise levels more than this factor away from what the loops show are said.
GIVEN_NOISE_FACTOR = 5.0


def _given_noise_note(p: _Problem, fit: _Fit, weights: np.ndarray, rotation: bool = True,
                      translation: bool = True) -> str:
    """A note when given noise levels disagree grossly with the loop residuals: the
    rotation and the translation parts of the loops, each in units of its own marginal
    covariance, against their degrees of freedom."""
    used = np.asarray(weights) > 0
    n = int(np.count_nonzero(used))
    if n * 3 <= fit.H.shape[0] // 2:
        return ""
    r, aux = _loop(p, fit.RX, fit.tX, fit.RZ, fit.tZ)
    S = np.einsum("k,knij->nij", fit.var, _components(p, aux))[used]
    r = r[used]
    dof = 3 * n - fit.H.shape[0] // 2
    parts = []
    for name, sl, given in (("rotation", slice(0, 3), rotation),
                            ("translation", slice(3, 6), translation)):
        if not given:
            continue
        chi = float(np.einsum("ni,nij,nj->", r[:, sl], np.linalg.inv(S[:, sl, sl]), r[:, sl]))
        ratio = float(np.sqrt(chi / dof))
        if np.isfinite(ratio) and not 1 / GIVEN_NOISE_FACTOR <= ratio <= GIVEN_NOISE_FACTOR:
            parts.append(f"the {name}s {ratio:.3g} ×")
    if not parts:
        return ""
    sr = np.degrees(np.sqrt(fit.var[[0, 2]]))
    st = np.sqrt(fit.var[[1, 3]])
    return (f"the loops scatter unlike the given noise levels ({' and '.join(parts)} what "
            f"they predict; given: rotation {sr[0]:.3g} / {sr[1]:.3g} deg, translation "
            f"{st[0]:.3g} / {st[1]:.3g} per axis for robot / camera — rotation_sigma is in "
            f"radians); the weights and the degeneracy tests rely on them: give levels that "
            f"fit, or leave them out to have them estimated")


def _run(p: _Problem, *, method: str, robust: bool, var: np.ndarray, estimate: np.ndarray,
         frame: str, origin: str, where: str) -> dict[str, Any]:
    try:
        return _run_checked(p, method=method, robust=robust, var=var, estimate=estimate,
                            frame=frame, origin=origin, where=where)
    except np.linalg.LinAlgError as e:
        raise NotConvergedError(
            f"{where}: the least-squares problem is numerically singular ({e}); check the "
            "poses (units, conventions, outliers: robust=True)") from e


def _run_checked(p: _Problem, *, method: str, robust: bool, var: np.ndarray,
                 estimate: np.ndarray, frame: str, origin: str, where: str) -> dict[str, Any]:
    if method not in ("ml", "dual-tensor"):
        raise ValueError(f"{where}: method must be 'ml' or 'dual-tensor', got {method!r}")
    if p.tied:
        RX, tX, how = _closed_form_tied(p)
        RZ, tZ = RX, tX
    else:
        RX, tX, RZ, tZ, how = _closed_form(p.RG, p.tG, p.RC, p.tC)
    inl = np.ones(p.n, dtype=bool)
    if robust:
        (RX, tX, RZ, tZ), inl, var_r = _robust_fit(p, var, estimate)
        var = np.where(_component_mask(estimate), var_r, var)
    weights = inl.astype(float)
    if method == "dual-tensor":
        # the closed form as it is; noise levels and covariances evaluated there
        r, aux = _loop(p, RX, tX, RZ, tZ)
        L, d = _scales(p, RX, tX)
        comps = _components(p, aux)
        if np.any(estimate):
            J = _jacobian(p, aux, tZ) * d
            var, _ = _helmert(J, comps, r, _initial_variances(p, RX, tX, RZ, tZ, var,
                                                              estimate, _GROUPS),
                           estimate, _GROUPS, weights, np.eye(p.n_par),
                           _floors(L), L)
        fit0 = _solve(p, RX, tX, RZ, tZ, var, np.zeros(len(_GROUPS), dtype=bool),
                      groups=_GROUPS,
                      weights=weights, max_iter=0)
        fit0.RX, fit0.tX, fit0.RZ, fit0.tZ = RX, tX, RZ, tZ
        H = fit0.H
        L, d = _scales(p, RX, tX)
        Ht = d[:, None] * H * d[None, :]
        cov = d[:, None] * np.linalg.pinv(Ht, rcond=1e-10) * d[None, :]
        U, kappa, _ = _structural(p, _robot_rotation_noise(fit0, estimate, weights))
        s_rot, s_tr = _loop_noise(p, fit0, weights)
        deg = _Degeneracy(U[kappa < STRUCTURAL_KAPPA],
                          *_weak(cov[:6, :6], tX, L, s_rot, s_tr, int(weights.sum())),
                          np.zeros((0, 6)), kappa)
        fit = fit0
    else:
        fit, deg, cov = _analyse(p, RX, tX, RZ, tZ, var, estimate, weights, origin)
    L, _ = _scales(p, fit.RX, fit.tX)
    # what is to be said, as (category, text): the caller warns (from its own frame, and
    # after adding what it knows, e.g. that the loops do not close)
    said: list[tuple[type[Warning], str]] = []
    if not np.all(estimate):
        note = _given_noise_note(p, fit, weights, rotation=not estimate[0],
                                 translation=not estimate[-1])
        if note:
            said.append((DataWarning, f"{where}: {note}"))
    msgs = _messages(deg, frame, origin, L, tied=p.tied)
    if msgs:
        said.append((DegenerateMotionWarning, f"{where}: " + "; ".join(msgs)))
    return {"fit": fit, "deg": deg, "cov": cov, "inliers": inl, "messages": msgs,
            "closed_form": how, "said": said}


def _closed_form_tied(p: _Problem) -> tuple[np.ndarray, np.ndarray, str]:
    """A X = X B with A = G, B = C⁻¹ given directly."""
    RB, tB = _inverse(p.RC, p.tC)
    return _dual_polar_axxb(p.RG, p.tG, RB, tB)


def _identity_maps(n: int) -> np.ndarray:
    return np.broadcast_to(np.eye(6), (n, 6, 6))


# ============================================================== public API
#: Loop residuals beyond which the stations are said not to close (pose noise of real set-ups
#: gives well under 1°; a wrong convention or gross outliers give tens of degrees).
LOOP_ROTATION_LIMIT = float(np.radians(5.0))
#: … or translation residuals (RMS) beyond this fraction of the median camera–target distance.
LOOP_TRANSLATION_FRACTION = 0.1


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def _loop_closure(robot: Any, camera: Any, setup: str, robust: bool, method: str,
                  rot: np.ndarray, tr: np.ndarray, tC: np.ndarray,
                  inliers: np.ndarray, noise_given: bool = False) -> str | None:
    """A plain-words note when the loops do not close, naming a convention that closes them
    (or, with noise levels given, saying that the given levels are what breaks the fit)."""
    use = inliers if np.any(inliers) else np.ones_like(inliers)
    scale = float(np.median(np.linalg.norm(tC, axis=-1)))
    r_rot, r_tr = _rms(rot[use]), _rms(tr[use])
    bad_tr = scale > 0 and r_tr > LOOP_TRANSLATION_FRACTION * scale
    if not (r_rot > LOOP_ROTATION_LIMIT or bad_tr):
        return None
    R = robot if isinstance(robot, Displacement) else Displacement.from_matrix(robot)
    C = camera if isinstance(camera, Displacement) else Displacement.from_matrix(camera)
    other = "eye-to-hand" if setup == "eye-in-hand" else "eye-in-hand"
    tries = [("the noise levels estimated instead of given", R, C, setup)] if noise_given else []
    if method == "dual-tensor":
        tries.insert(0, ("the maximum-likelihood refinement", R, C, setup))
    tries += [("the camera poses inverted (cam2target instead of target2cam)", R, C.inv(), setup),
             ("the robot poses inverted (base2gripper instead of gripper2base)", R.inv(), C,
              setup),
             ("both inverted", R.inv(), C.inv(), setup),
             (f"setup={other!r}", R, C, other)]
    closing = []
    for label, Ri, Ci, su in tries:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                alt = calibrate_hand_eye(Ri, Ci, setup=su, robust=robust,  # type: ignore[arg-type]
                                         _check_loops=False)
        except (ValueError, ArithmeticError):
            continue
        a_rot, a_tr = _rms(alt.rotation_residuals), _rms(alt.translation_residuals)
        if a_rot < LOOP_ROTATION_LIMIT and not (scale > 0 and
                                                a_tr > LOOP_TRANSLATION_FRACTION * scale):
            # rotation residuals alone often cannot tell an inverted robot from an inverted
            # camera: rank by rotation plus translation relative to the camera distance
            score = a_rot + (a_tr / scale if scale > 0 else 0.0)
            closing.append((score, label, a_rot, a_tr))
    closing.sort()
    text = (f"the station loops do not close: RMS residuals {np.degrees(r_rot):.3g} deg and "
            f"{r_tr:.3g} (length unit), far above what pose noise gives")
    ml = [c for c in closing if c[1] == "the maximum-likelihood refinement"]
    if ml:
        _, _, a_rot, a_tr = ml[0]
        return text + (f"; with the maximum-likelihood refinement (method='ml') they close "
                       f"({np.degrees(a_rot):.3g} deg, {a_tr:.3g}): the closed form alone does "
                       "not fit these motions")
    same = [c for c in closing if c[1].startswith("the noise levels estimated")]
    if same:
        _, _, a_rot, a_tr = same[0]
        return text + (f"; with the noise levels estimated instead of given they close "
                       f"({np.degrees(a_rot):.3g} deg, {a_tr:.3g}): the given noise levels "
                       "do not fit the poses (rotation_sigma is in radians)")
    if closing:
        _, label, a_rot, a_tr = closing[0]
        text += (f"; with {label} they close best ({np.degrees(a_rot):.3g} deg, {a_tr:.3g})")
        if len(closing) > 1:
            text += "; also, less well, with " + ", ".join(
                f"{lab} ({np.degrees(ar):.3g} deg, {at:.3g})" for _, lab, ar, at in closing[1:])
        return text + ": check the pose conventions"
    return text + ("; check the pose conventions (robot: gripper2base, camera: target2cam, "
                   "the setup) and look for outliers (robust=True)")


def calibrate_hand_eye(robot: Any, camera: Any, *, setup: Setup = "eye-in-hand",
                       robust: bool = False, rotation_sigma: Any = None,
                       translation_sigma: Any = None,
                       method: Literal["ml", "dual-tensor"] = "ml",
                       _check_loops: bool = True) -> HandEyeResult:
    """Hand-eye calibration from robot and camera poses at N stations.

    Parameters
    ----------
    robot : Displacement, batch shape (N,), or array_like, shape (N, 4, 4)
        The gripper's pose in the robot base frame at each station (OpenCV's
        gripper2base: it maps gripper coordinates to base coordinates).
    camera : Displacement, batch shape (N,), or array_like, shape (N, 4, 4)
        The calibration target's pose in the camera frame (target2cam), same
        stations, same length unit (any unit).
    setup : {"eye-in-hand", "eye-to-hand"}
        ``"eye-in-hand"`` (camera on the gripper): ``res.X`` = cam2gripper, ``res.Z``
        = target2base, and base←target = Gᵢ X Cᵢ.  ``"eye-to-hand"`` (camera fixed,
        target on the gripper): ``res.X`` = cam2base, ``res.Z`` = target2gripper,
        Gᵢ Z = X Cᵢ.
    robust : bool
        Find and leave out inconsistent stations (wrong camera poses, late robot
        poses, mis-detected targets): a screw-invariant screen, a least-median
        search and iterative trimming of the loop residuals; ``res.inliers`` says
        which stations were kept.
    rotation_sigma, translation_sigma : float or (float, float), optional
        Noise per axis of the rotations (rad) and translations (length unit) of
        the poses, one value for robot and camera alike or a (robot, camera) pair.
        Each one not given is estimated from the loop residuals (variance-component
        estimation with the degrees-of-freedom correction): the rotation noise of
        robot and camera separately (a robot rotation error swings the target about
        the gripper, a camera rotation error does not, so the loops tell them
        apart), the translation noise as one value for both (it enters the loops
        alike; the value is the root mean square of the two levels).
    method : {"ml", "dual-tensor"}
        ``"ml"`` (default, the most accurate): the closed form refined by maximum
        likelihood over the station loops, each loop weighted by its own
        covariance (rotation and translation noise of every pose, lever arms
        included).  ``"dual-tensor"``: the closed form alone (orthogonal dual tensor
        mapping the screw axes of the motion pairs; consecutive and half-way pairs).

    Returns
    -------
    HandEyeResult
        X and Z with their covariances (left perturbations, (ω, v) order),
        residuals, inliers, noise levels, degeneracy.

    Raises
    ------
    ValueError
        Wrong shapes, different numbers of stations, fewer than 3 stations, NaN
        poses, bad ``setup``/``method``/noise values.
    NotOrthogonalError
        A 4×4 input that is not a rigid displacement.
    DegenerateMotionError
        The robot poses are all the same (no motion): nothing can be determined.
    NotConvergedError
        The least-squares problem is numerically singular.

    Warns
    -----
    DegenerateMotionWarning
        When the motions do not determine some direction of X (e.g. planar motion:
        the translation along the common rotation axis), or only poorly; the
        message names the direction, the reason and the reference it is set to.

    Notes
    -----
    The noise model: every pose gets independent rotation noise R ← exp(w̃) R and
    translation noise t ← t + e (per axis σ).  Each station's loop residual is
    linearised in that noise, so its 6×6 covariance carries the lever arms (a
    robot rotation error moves the target by its distance from the gripper); the
    maximum-likelihood estimate minimises Σ rᵢᵀ Σᵢ⁻¹ rᵢ by Gauss–Newton on left
    perturbations of X and Z; the covariance is the inverse of the information
    matrix (the Cramér–Rao bound of this model at the estimate).  Cost is linear in
    N.  See docs/hand-eye.md.

    Examples
    --------
    >>> import dualkin as dk
    >>> rng = np.random.default_rng(0)
    >>> X = dk.Displacement.exp(dk.DualVector([0.2, 0.1, -0.3], [0.03, -0.02, 0.08]))
    >>> Z = dk.Displacement.exp(dk.DualVector([0.0, 0.0, 0.4], [0.7, 0.1, 0.0]))
    >>> G = dk.Displacement.random(rng, (10,))             # gripper2base
    >>> C = X.inv() @ G.inv() @ Z                          # target2cam
    >>> res = dk.calibrate_hand_eye(G.as_matrix(), C.as_matrix())
    >>> bool(res.X.allclose(X, atol=1e-9)), bool(res.Z.allclose(Z, atol=1e-9))
    (True, True)
    >>> res.X_covariance.shape, bool(res.inliers.all())
    ((6, 6), True)
    """
    if setup not in ("eye-in-hand", "eye-to-hand"):
        raise ValueError(f"calibrate_hand_eye: setup must be 'eye-in-hand' or 'eye-to-hand', "
                         f"got {setup!r}")
    RG, tG = _as_rt(robot, "calibrate_hand_eye: robot")
    RC, tC = _as_rt(camera, "calibrate_hand_eye: camera")
    if len(RG) != len(RC):
        raise ValueError(f"calibrate_hand_eye: robot has {len(RG)} stations but camera has "
                         f"{len(RC)}")
    if len(RG) < 3:
        raise ValueError(f"calibrate_hand_eye: need at least 3 stations, got {len(RG)}")
    _require_count(len(RG), "calibrate_hand_eye", "stations")
    _require_motion(RG, tG, "calibrate_hand_eye", "robot poses")
    var, estimate = _noise_setup(rotation_sigma, translation_sigma)
    n = len(RG)
    if setup == "eye-in-hand":
        p = _Problem(RG, tG, RC, tC, _identity_maps(n), _identity_maps(n))
        frame, origin = "gripper frame", "gripper origin"
    else:
        RGi, tGi = _inverse(RG, tG)
        p = _Problem(RGi, tGi, RC, tC, _inversion_map(RG, tG), _identity_maps(n))
        frame, origin = "base frame", "base origin"
    out = _run(p, method=method, robust=robust, var=var, estimate=estimate, frame=frame,
               origin=origin, where="calibrate_hand_eye")
    fit: _Fit = out["fit"]
    cov = out["cov"]
    r, _ = _loop(p, fit.RX, fit.tX, fit.RZ, fit.tZ)
    deg: _Degeneracy = out["deg"]
    rows = _unobservable_rows(deg)
    var_f = fit.var
    rot_res = np.sqrt(np.einsum("ni,ni->n", r[:, :3], r[:, :3]))
    tr_res = np.sqrt(np.einsum("ni,ni->n", r[:, 3:], r[:, 3:]))
    msgs = tuple(out["messages"])
    note = (_loop_closure(robot, camera, setup, robust, method, rot_res, tr_res, tC,
                          out["inliers"], noise_given=not bool(np.all(estimate))) or ""
            ) if _check_loops else ""
    if note:  # under a wrong convention the noise looks huge and the motions small
        caveat = ("(the loops do not close, so this may only be an effect of a wrong pose "
                  "convention or of wrong noise levels) ")
        msgs = tuple(caveat + m for m in msgs)
    for category, text in out["said"]:
        if note and issubclass(category, DegenerateMotionWarning):
            text = text.replace("calibrate_hand_eye: ", "calibrate_hand_eye: " + caveat, 1)
        warnings.warn(text, category, stacklevel=2)
    if note:
        warnings.warn(f"calibrate_hand_eye: {note}", LoopClosureWarning, stacklevel=2)
        msgs = (*msgs, note)
    return HandEyeResult(
        X=Displacement._new(np.ascontiguousarray(fit.RX), np.ascontiguousarray(fit.tX)),
        Z=Displacement._new(np.ascontiguousarray(fit.RZ), np.ascontiguousarray(fit.tZ)),
        X_covariance=cov[:6, :6].copy(),
        Z_covariance=cov[6:, 6:].copy(),
        covariance=cov,
        rotation_residuals=rot_res,
        translation_residuals=tr_res,
        station_chi2=fit.chi2,
        inliers=out["inliers"],
        degenerate=bool(len(rows)),
        unobservable=rows,
        rotation_sigma=np.sqrt(var_f[[0, 2]]),
        translation_sigma=np.sqrt(var_f[[1, 3]]),
        noise_estimated=(bool(estimate[0]), bool(estimate[2])),
        dof=fit.redundancy,
        setup=setup,
        method=method,
        iterations=fit.iterations,
        effective_stations=float(out["inliers"].sum() / (fit.serial[1] if fit.serial else 1.0)),
        correlation_lag=int(fit.serial[0]) if fit.serial else 0,
        messages=msgs,
        covariance_method=("block-dispersion" if fit.blocks is not None else
                           "autocorrelation" if fit.serial else "information"),
        block_dispersion=(np.array(fit.blocks[0], dtype=np.float64) if fit.blocks is not None
                          else np.zeros(0)),
    )


def solve_ax_xb(A: Any, B: Any, *, method: Literal["ml", "dual-tensor", "lines"] = "ml",
                rotation_sigma: Any = None, translation_sigma: Any = None) -> Displacement:
    """X with Aₖ X = X Bₖ for relative motions (Aₖ, Bₖ), k = 1 … K.

    Parameters
    ----------
    A, B : Displacement, batch shape (K,), or array_like, shape (K, 4, 4)
        Corresponding relative motions (e.g. Aₖ = Gⱼ⁻¹Gᵢ of a gripper and
        Bₖ = CⱼCᵢ⁻¹ of a camera), K ≥ 2 with non-parallel rotation axes.
    method : {"ml", "dual-tensor", "lines"}
        ``"dual-tensor"``: the closed form — the screw vectors ψ = α u = ω + ε v
        (labelled screw axes) satisfy ψ_A = X ψ_B, so X is the orthogonal factor of
        the dual polar decomposition of M = Σ ψ_A ⊗ ψ_B = X S: Re X = the polar
        factor of Re M, and the translation from the skew part of (Re X)ᵀ Du M.
        ``"lines"``: the unit screw axes of A and B as lines through
        :func:`~dualkin.displacement_from_lines` (weights sin²(α/2)); pure
        translations are left out.  ``"ml"`` (default): the closed form refined by
        Gauss–Newton on the residuals log(Aₖ X Bₖ⁻¹ X⁻¹), each weighted by its
        covariance under rotation and translation noise on every Aₖ and Bₖ
        (estimated unless given, as in :func:`calibrate_hand_eye`).
    rotation_sigma, translation_sigma : float or (float, float), optional
        Noise of the motions (A, B) for ``"ml"``.

    Returns
    -------
    Displacement, batch shape ()

    Warns
    -----
    DegenerateMotionWarning
        All rotation axes of A parallel (the translation of X along them is then
        set to 0), or X only poorly determined.

    Examples
    --------
    >>> import dualkin as dk
    >>> X = dk.Displacement.exp(dk.DualVector([0.3, -0.1, 0.2], [0.1, 0.0, -0.05]))
    >>> A = dk.Displacement.random(np.random.default_rng(3), (6,))
    >>> B = X.inv() @ A @ X
    >>> bool(dk.solve_ax_xb(A, B).allclose(X, atol=1e-9))
    True
    >>> bool(dk.solve_ax_xb(A, B, method="lines").allclose(X, atol=1e-9))
    True
    """
    RA, tA = _as_rt(A, "solve_ax_xb: A")
    RB, tB = _as_rt(B, "solve_ax_xb: B")
    if len(RA) != len(RB):
        raise ValueError(f"solve_ax_xb: A has {len(RA)} motions but B has {len(RB)}")
    if len(RA) < 2:
        raise ValueError(f"solve_ax_xb: need at least 2 motions, got {len(RA)}")
    _require_count(len(RA), "solve_ax_xb", "motions")
    _require_motion(RA, tA, "solve_ax_xb", "motions A", from_identity=True)
    if method == "lines":
        return _solve_lines(RA, tA, RB, tB)
    if method not in ("ml", "dual-tensor"):
        raise ValueError(f"solve_ax_xb: method must be 'ml', 'dual-tensor' or 'lines', "
                         f"got {method!r}")
    if method == "dual-tensor":
        Q, t, _ = _dual_polar_axxb(RA, tA, RB, tB)
        return Displacement._new(np.ascontiguousarray(Q), np.ascontiguousarray(t))
    var, estimate = _noise_setup(rotation_sigma, translation_sigma)
    RBi, tBi = _inverse(RB, tB)
    p = _Problem(RA, tA, RBi, tBi, _identity_maps(len(RA)), _inversion_map(RB, tB), tied=True)
    out = _run(p, method="ml", robust=False, var=var, estimate=estimate,
               frame="frame of A", origin="origin of A's frame", where="solve_ax_xb")
    for category, text in out["said"]:
        warnings.warn(text, category, stacklevel=2)
    fit: _Fit = out["fit"]
    return Displacement._new(np.ascontiguousarray(fit.RX), np.ascontiguousarray(fit.tX))


def _solve_lines(RA: np.ndarray, tA: np.ndarray, RB: np.ndarray, tB: np.ndarray
                 ) -> Displacement:
    from ..algebra.vector import DualVector
    from .lines import displacement_from_lines

    sA = Displacement._new(RA, tA).screw()
    sB = Displacement._new(RB, tB).screw()
    alpha = np.asarray(sA.angle)
    use = (alpha > 1e-9) & ~np.asarray(sA.is_translation) & ~np.asarray(sB.is_translation)
    if use.sum() < 2:
        raise ValueError("solve_ax_xb(method='lines'): need at least 2 motions that rotate")
    dA, mA = np.asarray(sA.direction)[use], np.asarray(sA.moment)[use]
    dB, mB = np.asarray(sB.direction)[use], np.asarray(sB.moment)[use]
    # near a half turn the axis signs of A and B may disagree: orient B's by the first fit
    w = np.sin(0.5 * alpha[use]) ** 2
    if use.sum() == 2:  # a third line: the common normal of the two axes, in both frames
        dA, mA = _with_normal(dA, mA)
        dB, mB = _with_normal(dB, mB)
        w = np.append(w, w.min())
    X = displacement_from_lines(DualVector(dB, mB), DualVector(dA, mA), weights=w)
    flip = np.einsum("ki,ki->k", dA, _apply(np.asarray(X.rotation), dB)) < 0
    if np.any(flip):
        sgn = np.where(flip, -1.0, 1.0)[:, None]
        X = displacement_from_lines(DualVector(dB * sgn, mB * sgn), DualVector(dA, mA),
                                    weights=w)
    return X


def _with_normal(d: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Append the common normal of two lines (a line that moves with them)."""
    from ..algebra.vector import DualVector, line_dual_angle  # noqa: F401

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


def solve_ax_zb(A: Any, B: Any, *, method: Literal["ml", "dual-tensor"] = "ml",
                rotation_sigma: Any = None, translation_sigma: Any = None
                ) -> tuple[Displacement, Displacement]:
    """X and Z with Aᵢ X = Z Bᵢ, i = 1 … N (robot–world / hand–eye form).

    Parameters
    ----------
    A, B : Displacement, batch shape (N,), or array_like, shape (N, 4, 4)
        N ≥ 3 corresponding poses.  Eye-in-hand calibration is Aᵢ = Gᵢ
        (gripper2base) and Bᵢ = Cᵢ⁻¹ (cam2target): then X = cam2gripper and Z =
        target2base.
    method : {"ml", "dual-tensor"}
        As in :func:`calibrate_hand_eye` (noise on every Aᵢ and Bᵢ).
    rotation_sigma, translation_sigma : float or (float, float), optional
        Noise of (A, B) for ``"ml"``; estimated when not given.

    Returns
    -------
    (X, Z) : tuple of Displacement, batch shape ()

    Examples
    --------
    >>> import dualkin as dk
    >>> rng = np.random.default_rng(2)
    >>> X = dk.Displacement.exp(dk.DualVector([0.3, -0.1, 0.2], [0.1, 0.0, -0.05]))
    >>> Z = dk.Displacement.exp(dk.DualVector([-0.2, 0.4, 0.1], [1.0, 0.5, 0.2]))
    >>> A = dk.Displacement.random(rng, (6,))
    >>> B = Z.inv() @ A @ X
    >>> Xh, Zh = dk.solve_ax_zb(A, B)
    >>> bool(Xh.allclose(X, atol=1e-9)), bool(Zh.allclose(Z, atol=1e-9))
    (True, True)
    """
    RA, tA = _as_rt(A, "solve_ax_zb: A")
    RB, tB = _as_rt(B, "solve_ax_zb: B")
    if len(RA) != len(RB):
        raise ValueError(f"solve_ax_zb: A has {len(RA)} poses but B has {len(RB)}")
    if len(RA) < 3:
        raise ValueError(f"solve_ax_zb: need at least 3 poses, got {len(RA)}")
    _require_count(len(RA), "solve_ax_zb", "poses")
    _require_motion(RA, tA, "solve_ax_zb", "poses A")
    var, estimate = _noise_setup(rotation_sigma, translation_sigma)
    RBi, tBi = _inverse(RB, tB)
    p = _Problem(RA, tA, RBi, tBi, _identity_maps(len(RA)), _inversion_map(RB, tB))
    out = _run(p, method=method, robust=False, var=var, estimate=estimate,
               frame="frame of A's moving body", origin="origin of A's moving frame",
               where="solve_ax_zb")
    for category, text in out["said"]:
        warnings.warn(text, category, stacklevel=2)
    fit: _Fit = out["fit"]
    return (Displacement._new(np.ascontiguousarray(fit.RX), np.ascontiguousarray(fit.tX)),
            Displacement._new(np.ascontiguousarray(fit.RZ), np.ascontiguousarray(fit.tZ)))
