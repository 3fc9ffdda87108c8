"""Real-array kernels shared by every module (batched over leading axes).

Everything here takes and returns plain ndarrays; the dual classes are built
on top.  Singular factors (functions of an angle with a removable singularity
at 0) are all in this file, each with its series branch and the reason for its
threshold; their derivatives at a dual angle (D f = f′(x)/x, with their own
series) are in :mod:`dualkin._dseries`, built on these.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = [
    "cross",
    "dot",
    "matmul",
    "matvec",
    "norm",
    "skew",
    "vee",
]


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis, shape (...)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _safe_range(dtype: np.dtype) -> tuple[float, float]:
    """Norms inside this range have squares that neither under- nor overflow."""
    fi = np.finfo(dtype)
    return float(np.sqrt(fi.tiny)) * 4.0, float(np.sqrt(fi.max)) / 4.0


def norm(a: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis, shape (...).

    The fast sum of squares is used where it is safe; elements whose norm is
    outside about [1e-154, 1e154] in float64 ([1e-19, 1e19] in float32), where the
    squares could under- or overflow, are recomputed with ``hypot``.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    with np.errstate(over="ignore", under="ignore"):
        n = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    tiny, huge = _safe_range(n.dtype if n.dtype.kind == "f" else np.dtype(np.float64))
    risky = ((n < tiny) & (n != 0)) | (n > huge) | ((n == 0) & np.any(a != 0, axis=-1))
    if np.any(risky):
        n = np.array(n)
        n[risky] = np.hypot(np.hypot(a0[risky], a1[risky]), a2[risky])
    return n


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis, shape (..., 3)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def skew(a: np.ndarray) -> np.ndarray:
    """The skew matrix ã with ã b = a × b, shape (..., 3, 3)."""
    out = np.zeros(a.shape[:-1] + (3, 3), dtype=a.dtype)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    out[..., 0, 1] = -a2
    out[..., 0, 2] = a1
    out[..., 1, 0] = a2
    out[..., 1, 2] = -a0
    out[..., 2, 0] = -a1
    out[..., 2, 1] = a0
    return out


def vee(m: np.ndarray) -> np.ndarray:
    """Axial vector of the skew part of m: ½(m32 − m23, m13 − m31, m21 − m12)."""
    return 0.5 * np.stack(
        [m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]],
        axis=-1,
    )


def matvec(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """m @ v over batch axes, shape (..., 3) (component form: faster than matmul)."""
    v0, v1, v2 = v[..., None, 0], v[..., None, 1], v[..., None, 2]
    return m[..., 0] * v0 + m[..., 1] * v1 + m[..., 2] * v2


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b over batch axes, shape (..., 3, 3)."""
    return np.matmul(a, b)


# ----------------------------------------------------------------------------
# Singular factors.  Each is evaluated by its closed form above a threshold and
# by its Taylor series below it.  The thresholds are where the truncated series
# error (first omitted term) falls below one ulp of the factor's value in
# float64, while the closed form still has relative error ≲ 1e-12 there
# (its cancellation loses ~ eps/x² relative).
# ----------------------------------------------------------------------------

_SMALL = 2e-3  # x⁶ term of each series below is < 1e-19 relative at x = 2e-3


def _patch(x: np.ndarray, threshold: float | tuple[float, float],
           closed: Callable[[np.ndarray], np.ndarray],
           series: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """closed(x) where |x| >= threshold, series(x²) below (computed only where needed).

    ``threshold`` may be a pair (float64, float32): a closed form that cancels
    needs a larger series range in float32.
    """
    if isinstance(threshold, tuple):
        threshold = threshold[1] if x.dtype == np.float32 else threshold[0]
    small = np.abs(x) < threshold
    if not np.any(small):
        with np.errstate(invalid="ignore", divide="ignore"):
            return closed(x)
    if x.ndim == 0:
        return np.asarray(series(x * x))
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.array(closed(x))
    xs = x[small]
    out[small] = series(xs * xs)
    return out


def sinc(x: np.ndarray) -> np.ndarray:
    """sin(x)/x, 1 at 0 (:func:`sinc_series` below :data:`SMALL`)."""
    x = np.asarray(x)
    return _patch(x, _SMALL, sinc_closed, sinc_series)


def cosc(x: np.ndarray) -> np.ndarray:
    """(1 − cos x)/x², ½ at 0.  Closed form written as 2 sin²(x/2)/x² (no cancellation)."""
    x = np.asarray(x)
    return _patch(x, _SMALL, cosc_closed, cosc_series)


def sinc3(x: np.ndarray) -> np.ndarray:
    """(x − sin x)/x³, 1/6 at 0.

    The closed form cancels badly: relative error ≈ eps/x² · 6, so the series
    (1/6 − x²/120 + x⁴/5040 − x⁶/362880) is used below 0.05 in float64, where
    its first omitted term x⁸/39916800 is < 1e-18 relative and the closed form
    would already lose ~2e-12; in float32 below 1.0 (omitted term 1.5e-7
    relative there, the closed form ~7e-7).
    """
    x = np.asarray(x)
    return _patch(x, (SMALL_CANCEL, SMALL_CANCEL_F32), sinc3_closed, sinc3_series)


def log_coeff(x: np.ndarray) -> np.ndarray:
    """(1/x²)(1 − (x/2) cot(x/2)), 1/12 at 0: the ω̃² coefficient of V⁻¹.

    (x/2)cot(x/2) is written x sin x / (2(1 − cos x)) = (x/2) cos(x/2)/sin(x/2),
    which is exact near π (never (1 + cos x)/sin x: docs/theory.md, "Numerics").  The difference
    1 − (x/2)cot(x/2) cancels near 0, so the series
    1/12 + x²/720 + x⁴/30240 + x⁶/1209600 is used below 0.05 in float64 (first
    omitted term x⁸/47900160 < 1e-18 relative), below 1.0 in float32 (2.5e-7).
    """
    x = np.asarray(x)
    return _patch(x, (SMALL_CANCEL, SMALL_CANCEL_F32), log_coeff_closed, log_coeff_series)


def dot4(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product of 4-vectors (quaternions) over the last axis, shape (...)."""
    return (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]
            + a[..., 2] * b[..., 2] + a[..., 3] * b[..., 3])


# ----------------------------------------------------------------------------
# Shared constants and formulas of the numpy path and the compiled kernels
# (dualkin._numba).  The formulas below are plain arithmetic on arrays or
# scalars (no branches), so the numpy code calls them on whole arrays and the
# numba kernels compile the very same functions for one pose at a time; the
# branch rules (which formula where) use the thresholds named here, in both.
# ----------------------------------------------------------------------------

#: Series threshold of sinc, cosc and arc_ratio (float64).
SMALL = _SMALL
#: Series threshold of sinc3 and log_coeff in float64 (their closed forms cancel).
SMALL_CANCEL = 0.05
#: The same in float32.
SMALL_CANCEL_F32 = 1.0
#: Below this sin α the rotation is π within rounding (the sign rule of the log applies).
PI_NOISE = 4 * float(np.finfo(np.float64).eps)

#: Marker fit (QCP): Newton on the characteristic quartic stops after a step
#: smaller than this × λ (quadratic convergence: the next step would be ~1e-20).
QCP_NEWTON_RTOL = 1e-10
#: Marker fit (QCP): most Newton steps (a frame still moving then goes to the SVD).
QCP_MAX_ITER = 60
#: Marker fit: the Newton step of the rotation after QCP is taken on the frames where
#: either cloud is not surely spread at this s₂/s₁ (:func:`cloud_surely_spread`, a
#: sufficient test: the clouds it passes have s₂/s₁ ≥ 0.12 (rods) to 0.18 (flat)).  QCP's
#: rotation error grows like eps·(s₁/s₂)⁴: ≤ 5e-13 rad at s₂/s₁ = 0.1 on noise-free
#: clusters (worst of 120), ~1e-13 at 0.12, 3e-5 at 1e-3; the step brings it to the data's
#: rounding, ~eps·s₁/s₂.  Round clusters (most marker plates) skip the step.
QCP_REFINE_RATIO = 0.1
#: Marker fit (QCP): the pivot of the adjugate, relative to λ₀³, below which the
#: top eigenvalue of Horn's matrix is (nearly) double and the frame goes to the SVD.
QCP_FALLBACK = 1e-10


def sinc_closed(y: Any) -> Any:
    """sin x / x (closed form, above :data:`SMALL`)."""
    return np.sin(y) / y


def sinc_series(y2: Any) -> Any:
    """sin x / x from x², below :data:`SMALL`."""
    return 1.0 - y2 / 6.0 + y2 * y2 / 120.0


def cosc_closed(y: Any) -> Any:
    """(1 − cos x)/x² as 2 sin²(x/2)/x²."""
    h = np.sin(0.5 * y) / y
    return 2.0 * h * h


def cosc_series(y2: Any) -> Any:
    """(1 − cos x)/x² from x², below :data:`SMALL`."""
    return 0.5 - y2 / 24.0 + y2 * y2 / 720.0


def sinc3_closed(y: Any) -> Any:
    """(x − sin x)/x³ (closed form; cancels below :data:`SMALL_CANCEL`)."""
    return (y - np.sin(y)) / (y * y * y)


def sinc3_series(y2: Any) -> Any:
    """(x − sin x)/x³ from x², below :data:`SMALL_CANCEL`."""
    return 1.0 / 6.0 - y2 / 120.0 + y2 * y2 / 5040.0 - y2 * y2 * y2 / 362880.0


def log_coeff_closed(y: Any) -> Any:
    """(1/x²)(1 − (x/2)cot(x/2)) (closed form; cancels below :data:`SMALL_CANCEL`)."""
    h = 0.5 * y
    return (1.0 - h * np.cos(h) / np.sin(h)) / (y * y)


def log_coeff_series(y2: Any) -> Any:
    """(1/x²)(1 − (x/2)cot(x/2)) from x², below :data:`SMALL_CANCEL`."""
    return 1.0 / 12.0 + y2 / 720.0 + y2 * y2 / 30240.0 + y2 * y2 * y2 / 1209600.0


def sym3_top_eigenvalues(c00: Any, c11: Any, c22: Any, c01: Any, c02: Any,
                         c12: Any) -> tuple[Any, Any, Any]:
    """(p, l1, l2): mean eigenvalue and the two largest eigenvalues of a symmetric 3×3.

    The trigonometric closed form (B = (C − p I)/q, q = √(tr (C − pI)²/6),
    λ = p + 2q cos(φ + 2πk/3), φ = acos(det B / 2)/3) is used for the isolated root
    only — λ₁ where det B ≥ 0, λ₃ otherwise — where it is well conditioned
    (|dλ/d det B| ≤ 2q/9); its other roots lose √eps where two of them are close
    (7e-9·λ₁ on thin rods).  The other two come from deflation: v, the unit
    eigenvector of the isolated root (the largest cross product of two rows of
    C − λI, chosen with :func:`pick_where`), completed to an orthonormal basis
    (v, e, f) without a branch (Duff et al. 2017); they are the eigenvalues of the 2×2
    compression [e, f]ᵀ C [e, f] (stable closed form).  By interlacing these are right
    to θ²·gap for a v off by θ, so the absolute error of l1 and l2 is a few eps · λ₁
    (tested against mpmath).  Where q = 0 (C = p I) the closed form is 0/0 and the
    deflation falls back to v = e₀: l1 = l2 = p.
    """
    p = (c00 + c11 + c22) / 3.0
    d0, d1, d2 = c00 - p, c11 - p, c22 - p
    q = np.sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * (c01 * c01 + c02 * c02 + c12 * c12)) / 6.0)
    det = (d0 * (d1 * d2 - c12 * c12) - c01 * (c01 * d2 - c12 * c02)
           + c02 * (c01 * c12 - d1 * c02))
    r = 0.5 * det / (q * q * q)
    r = np.minimum(np.maximum(r, -1.0), 1.0)
    phi = np.arccos(r) / 3.0
    top = r >= 0.0  # λ₁ is the isolated root (else λ₃ is): its closed form is well conditioned
    iso = p + 2.0 * q * np.cos(phi + pick_where(top, 0.0, top, 0.0, 2.0943951023931953))  # + 2π/3
    # the eigenvector of the isolated root: the largest cross product of two rows of C − iso I
    a0, a1, a2 = c00 - iso, c11 - iso, c22 - iso
    x0, x1, x2 = c01 * c12 - c02 * a1, c02 * c01 - a0 * c12, a0 * a1 - c01 * c01  # r0 × r1
    y0, y1, y2 = c01 * a2 - c02 * c12, c02 * c02 - a0 * a2, a0 * c12 - c01 * c02  # r0 × r2
    z0, z1, z2 = a1 * a2 - c12 * c12, c12 * c02 - c01 * a2, c01 * c12 - a1 * c02  # r1 × r2
    nx = x0 * x0 + x1 * x1 + x2 * x2
    ny = y0 * y0 + y1 * y1 + y2 * y2
    nz = z0 * z0 + z1 * z1 + z2 * z2
    kx = (nx >= ny) & (nx >= nz)
    ky = ny >= nz  # consulted only where kx is False
    v0 = pick_where(kx, x0, ky, y0, z0)
    v1 = pick_where(kx, x1, ky, y1, z1)
    v2 = pick_where(kx, x2, ky, y2, z2)
    n = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    ok = n > 0.0  # v = 0: the root is (numerically) double; any unit v is then as good
    n = pick_where(ok, n, ok, 1.0, 1.0)
    v0 = pick_where(ok, v0 / n, ok, 1.0, 1.0)
    v1 = pick_where(ok, v1 / n, ok, 0.0, 0.0)
    v2 = pick_where(ok, v2 / n, ok, 0.0, 0.0)
    # (e, f): an orthonormal basis of v⊥ without a branch (Duff et al. 2017)
    sg = np.copysign(1.0, v2)
    h = -1.0 / (sg + v2)
    g = v0 * v1 * h
    e0, e1, e2 = 1.0 + sg * v0 * v0 * h, sg * g, -sg * v0
    f0, f1, f2 = g, sg + v1 * v1 * h, -v1
    ce0 = c00 * e0 + c01 * e1 + c02 * e2
    ce1 = c01 * e0 + c11 * e1 + c12 * e2
    ce2 = c02 * e0 + c12 * e1 + c22 * e2
    m11 = e0 * ce0 + e1 * ce1 + e2 * ce2
    m12 = f0 * ce0 + f1 * ce1 + f2 * ce2
    m22 = (f0 * (c00 * f0 + c01 * f1 + c02 * f2) + f1 * (c01 * f0 + c11 * f1 + c12 * f2)
           + f2 * (c02 * f0 + c12 * f1 + c22 * f2))
    hd = 0.5 * (m11 - m22)
    mid = 0.5 * (m11 + m22)
    rad = np.sqrt(hd * hd + m12 * m12)
    l1 = pick_where(top, iso, top, iso, mid + rad)
    l2 = pick_where(top, mid + rad, top, mid + rad, mid - rad)
    l2 = np.minimum(l2, l1)
    return p, l1, l2


def pick_where(k0: Any, a: Any, k1: Any, b: Any, c: Any) -> Any:
    """Per element: a where k0, else b where k1, else c.

    The selection of the branch-free formulas.  The numba backend compiles them with
    this name bound to :func:`pick_scalar` (its one-pose form); a plain bool ``k0``
    (one pose on plain floats) takes that form too.
    """
    if isinstance(k0, (bool, np.bool_)):
        return pick_scalar(k0, a, k1, b, c)
    return np.where(k0, a, np.where(k1, b, c))


def horn_quartic(sxx: Any, sxy: Any, sxz: Any, syx: Any, syy: Any, syz: Any, szx: Any,
                 szy: Any, szz: Any) -> tuple[Any, Any, Any]:
    """(c2, c1, c0) of det(λI − N) = λ⁴ + c2 λ² + c1 λ + c0, N Horn's matrix of S.

    S = Σ w x0 x1ᵀ (S_ab = Σ w x0_a x1_b); c2 = −2‖S‖², c1 = −8 det S,
    c0 = det N (written, as in the QCP method, through the 2×2 minors of S).
    """
    sxx2, syy2, szz2 = sxx * sxx, syy * syy, szz * szz
    sxy2, syz2, sxz2 = sxy * sxy, syz * syz, sxz * sxz
    syx2, szy2, szx2 = syx * syx, szy * szy, szx * szx
    c2 = -2.0 * (sxx2 + syy2 + szz2 + sxy2 + syx2 + sxz2 + szx2 + syz2 + szy2)
    c1 = 8.0 * (sxx * syz * szy + syy * szx * sxz + szz * sxy * syx
                - sxx * syy * szz - syz * szx * sxy - szy * syx * sxz)
    syzszymsyyszz2 = 2.0 * (syz * szy - syy * szz)
    sxx2syy2szz2syz2szy2 = syy2 + szz2 - sxx2 + syz2 + szy2
    sxzpszx = sxz + szx
    syzpszy = syz + szy
    sxypsyx = sxy + syx
    syzmszy = syz - szy
    sxzmszx = sxz - szx
    sxymsyx = sxy - syx
    sxxpsyy = sxx + syy
    sxxmsyy = sxx - syy
    sxy2sxz2syx2szx2 = sxy2 + sxz2 - syx2 - szx2
    c0 = (sxy2sxz2syx2szx2 * sxy2sxz2syx2szx2
          + (sxx2syy2szz2syz2szy2 + syzszymsyyszz2) * (sxx2syy2szz2syz2szy2 - syzszymsyyszz2)
          + (-(sxzpszx) * (syzmszy) + (sxymsyx) * (sxxmsyy - szz))
          * (-(sxzmszx) * (syzpszy) + (sxymsyx) * (sxxmsyy + szz))
          + (-(sxzpszx) * (syzpszy) - (sxypsyx) * (sxxpsyy - szz))
          * (-(sxzmszx) * (syzmszy) - (sxypsyx) * (sxxpsyy + szz))
          + (+(sxypsyx) * (syzpszy) + (sxzpszx) * (sxxmsyy + szz))
          * (-(sxymsyx) * (syzmszy) + (sxzpszx) * (sxxpsyy + szz))
          + (+(sxypsyx) * (syzmszy) + (sxzmszx) * (sxxmsyy - szz))
          * (-(sxymsyx) * (syzpszy) + (sxzmszx) * (sxxpsyy - szz)))
    return c2, c1, c0


def newton_step(lam: Any, c2: Any, c1: Any, c0: Any) -> Any:
    """One Newton step on λ⁴ + c2 λ² + c1 λ + c0 (the step to subtract)."""
    a = lam * lam
    b = (a + c2) * lam
    f = a * a + c2 * a + c1 * lam + c0
    fp = 2.0 * (b + a * lam) + c1  # 4λ³ + 2 c2 λ + c1
    return f / fp


def horn_adjugate_diagonal(a00: Any, a01: Any, a02: Any, a03: Any, a11: Any, a12: Any,
                           a13: Any, a22: Any, a23: Any, a33: Any) -> tuple[Any, Any, Any, Any]:
    """The diagonal cofactors of the symmetric 4×4 A = N − λI (the adjugate's diagonal)."""
    m23 = a22 * a33 - a23 * a23
    m13 = a12 * a33 - a13 * a23
    m12 = a12 * a23 - a13 * a22
    m03 = a02 * a33 - a03 * a23
    m02 = a02 * a23 - a03 * a22
    d0 = a11 * m23 - a12 * m13 + a13 * m12
    d1 = a00 * m23 - a02 * m03 + a03 * m02
    n13 = a11 * a33 - a13 * a13
    n01 = a01 * a33 - a03 * a13
    n03 = a01 * a13 - a03 * a11
    d2 = a00 * n13 - a01 * n01 + a03 * n03
    p12 = a11 * a22 - a12 * a12
    p01 = a01 * a22 - a02 * a12
    p02 = a01 * a12 - a02 * a11
    d3 = a00 * p12 - a01 * p01 + a02 * p02
    return d0, d1, d2, d3


def quat_to_matrix_entries(w: Any, x: Any, y: Any, z: Any) -> tuple[Any, ...]:
    """The 9 entries (row major) of the rotation of the quaternion (w, x, y, z) / |q|²."""
    n = 2.0 / (w * w + x * x + y * y + z * z)
    xx, yy, zz = x * x * n, y * y * n, z * z * n
    xy, xz, yz = x * y * n, x * z * n, y * z * n
    wx, wy, wz = w * x * n, w * y * n, w * z * n
    return (1.0 - (yy + zz), xy - wz, xz + wy,
            xy + wz, 1.0 - (xx + zz), yz - wx,
            xz - wy, yz + wx, 1.0 - (xx + yy))


def cross4(a0: Any, a1: Any, a2: Any, a3: Any, b0: Any, b1: Any, b2: Any, b3: Any,
           c0: Any, c1: Any, c2: Any, c3: Any) -> tuple[Any, Any, Any, Any]:
    """The 4-vector orthogonal to a, b, c (their generalised cross product).

    For the three rows of A = N − λI other than the pivot row, this is the
    pivot row of adj A (up to sign): the top eigenvector of Horn's matrix.
    """
    m01 = a0 * b1 - a1 * b0
    m02 = a0 * b2 - a2 * b0
    m03 = a0 * b3 - a3 * b0
    m12 = a1 * b2 - a2 * b1
    m13 = a1 * b3 - a3 * b1
    m23 = a2 * b3 - a3 * b2
    return (c1 * m23 - c2 * m13 + c3 * m12,
            -(c0 * m23 - c2 * m03 + c3 * m02),
            c0 * m13 - c1 * m03 + c3 * m01,
            -(c0 * m12 - c1 * m02 + c2 * m01))


def horn_matrix(sxx: Any, sxy: Any, sxz: Any, syx: Any, syy: Any, syz: Any, szx: Any,
                szy: Any, szz: Any) -> tuple[Any, ...]:
    """The 10 entries n00, n01, n02, n03, n11, n12, n13, n22, n23, n33 of Horn's matrix N.

    The top eigenvector of N is the quaternion (w, x, y, z) of the rotation Q
    maximising Σ w x1ᵀ Q x0, for S_ab = Σ w x0_a x1_b.
    """
    return (sxx + syy + szz, syz - szy, szx - sxz, sxy - syx,
            sxx - syy - szz, sxy + syx, szx + sxz,
            syy - sxx - szz, syz + szy,
            szz - sxx - syy)


#: Below this cos α the rotation axis is taken from the symmetric part of Q
#: (vect Q = sin α u has lost too much of it: relative error ~ eps / sin α,
#: here ≤ 2.3 eps); above it, ω = vect Q · α / sin α.
NEAR_PI_COS = -0.9


def half_angle(t: Any) -> tuple[Any, Any]:
    """(sin(α/2), cos(α/2)) from t = tan(α/4): (2t/(1 + t²), (1 − t²)/(1 + t²)).

    One transcendental call per pose (tan is a vectorised numpy loop; sin and
    cos are not).  For α ≤ π, t ∈ [0, 1]: sin(α/2) is accurate to a few ulp
    relative, cos(α/2) to a few ulp absolute.
    """
    tt = t * t  # in place on fresh temporaries (see rodrigues_entries); same arithmetic
    u = tt + 1.0
    h = 2.0 * t
    h /= u
    tt *= -1.0
    tt += 1.0  # 1 − t²
    tt /= u
    return h, tt


def exp_cos(h: Any) -> Any:
    """cos α = 1 − 2 sin²(α/2) from h = sin(α/2)."""
    c = -2.0 * h  # −(2h)h + 1 = 1 − 2h·h to the bit, in place on the temporary
    c *= h
    c += 1.0
    return c


def exp_factors(alpha: Any, h: Any, k: Any) -> tuple[Any, Any, Any, Any]:
    """(sin α/α, (1 − cos α)/α², cos α, (α − sin α)/α³) from h, k = :func:`half_angle`.

    sin α = 2hk, cos α = 1 − 2h², 1 − cos α = 2h² (no cancellation).  The first
    two factors need their series below :data:`SMALL`, the last below
    :data:`SMALL_CANCEL` (where cos α alone is :func:`exp_cos`).
    """
    s = 2.0 * h
    s *= k
    r = h / alpha
    sa = s / alpha
    cb = 2.0 * r
    cb *= r
    a3 = alpha * alpha
    a3 *= alpha
    s *= -1.0
    s += alpha  # α − sin α
    s /= a3
    return sa, cb, exp_cos(h), s


def log_half_cot_pos(alpha: Any, s: Any, c: Any, r: Any) -> Any:
    """(α/2) cot(α/2) = (α/2)(r + c)/s, for c > 0 (r = √(s² + c²)).

    From s = ‖vect Q‖ ∝ sin α and c = ½(tr Q − 1) ∝ cos α, with no
    transcendental call: cot(α/2) = (r + c)/s = s/(r − c).  The rule: this
    form where c > 0 (both terms add), :func:`log_half_cot_neg` where c ≤ 0.
    """
    return 0.5 * alpha * (r + c) / s


def log_half_cot_neg(alpha: Any, s: Any, c: Any, r: Any) -> Any:
    """(α/2) cot(α/2) = (α/2) s/(r − c), for c ≤ 0 (see :func:`log_half_cot_pos`)."""
    return 0.5 * alpha * s / (r - c)


def log_coeff_from_half_cot(alpha: Any, hch: Any) -> Any:
    """(1/α²)(1 − (α/2)cot(α/2)) (closed form for α ≥ :data:`SMALL_CANCEL`)."""
    return (1.0 - hch) / (alpha * alpha)


def near_pi_omega(q00: Any, q01: Any, q02: Any, q10: Any, q11: Any, q12: Any, q20: Any,
                  q21: Any, q22: Any, c: Any, alpha: Any, x0: Any, x1: Any, x2: Any,
                  signed: Any) -> tuple[Any, Any, Any]:
    """ω near π from the symmetric part ½(Q + Qᵀ) − cos α I = (1 − cos α) u uᵀ.

    The column of the largest diagonal pivot gives ±u (first of equal pivots);
    its sign follows vect Q = (x0, x1, x2) where ``signed`` (sin α above
    :data:`PI_NOISE`), else the largest-magnitude component of u is made
    positive (the column's pivot is positive, which is that rule).  The column is
    selected with :func:`pick_where`.
    """
    d0, d1, d2 = q00 - c, q11 - c, q22 - c
    s01, s02, s12 = 0.5 * (q01 + q10), 0.5 * (q02 + q20), 0.5 * (q12 + q21)
    k0 = (d0 >= d1) & (d0 >= d2)
    k1 = d1 >= d2  # consulted only where k0 is False
    c0 = pick_where(k0, d0, k1, s01, s02)
    c1 = pick_where(k0, s01, k1, d1, s12)
    c2 = pick_where(k0, s02, k1, s12, d2)
    f = alpha / np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    flip = (c0 * x0 + c1 * x1 + c2 * x2 < 0) & signed
    f = f * (1.0 - 2.0 * flip)
    return c0 * f, c1 * f, c2 * f


def cloud_surely_spread(c00: Any, c11: Any, c22: Any, c01: Any, c02: Any, c12: Any,
                        tol: Any) -> Any:
    """True where a covariance's λ₂/λ₁ ≥ tol² is certain without its eigenvalues.

    With p₁ = tr C = Σλ and p₂ = Σ of the principal 2×2 minors = λ₁λ₂ + λ₃(λ₁ + λ₂)
    ≤ 3λ₁λ₂ and p₁² ≥ λ₁², p₂ ≥ 3 tol² p₁² implies λ₂/λ₁ ≥ tol².  The rule, in both
    backends: the closed-form eigenvalues (:func:`sym3_top_eigenvalues`) only where this
    is False.
    """
    p1 = c00 + c11 + c22
    p2 = (c00 * c11 - c01 * c01) + (c00 * c22 - c02 * c02) + (c11 * c22 - c12 * c12)
    # p1 > 0: a cloud of coincident markers (all at one point, e.g. zeros written for missing
    # markers) has no spread at all; 0 >= 0 must not pass it as spread.
    return (p2 >= 3.0 * tol * tol * (p1 * p1)) & (p1 > 0.0)


def rotation_newton_step(m00: Any, m01: Any, m02: Any, m10: Any, m11: Any, m12: Any,
                         m20: Any, m21: Any, m22: Any, g0: Any, g1: Any,
                         g2: Any) -> tuple[Any, Any, Any]:
    """The Newton step δ of a rotation fit: (tr B I − B) δ = g, B = sym M.

    For the fit maximising Σ w x1ᵀ Q x0 from a rotation Q₀ (a = Q₀ x0): with
    M = Q₀ S (S = Σ w x0 x1ᵀ) and g = Σ w a × (x1 − a), exp(δ̃) Q₀ is the
    Newton iterate (the Hessian of Σ w x1ᵀ exp(δ̃) a at 0 is −(tr B I − B)).
    Solved by the adjugate (the matrix is positive definite where the
    optimum is unique); NaN or inf where it is singular.
    """
    b01, b02, b12 = 0.5 * (m01 + m10), 0.5 * (m02 + m20), 0.5 * (m12 + m21)
    h00, h11, h22 = m11 + m22, m00 + m22, m00 + m11
    a00 = h11 * h22 - b12 * b12
    a01 = b01 * h22 + b02 * b12  # H = tr B I − B: off-diagonal entries −b_ij
    a02 = b01 * b12 + b02 * h11
    a11 = h00 * h22 - b02 * b02
    a12 = h00 * b12 + b01 * b02
    a22 = h00 * h11 - b01 * b01
    det = h00 * a00 - b01 * a01 - b02 * a02
    return ((a00 * g0 + a01 * g1 + a02 * g2) / det,
            (a01 * g0 + a11 * g1 + a12 * g2) / det,
            (a02 * g0 + a12 * g1 + a22 * g2) / det)


# ----------------------------------------------------------------------------
# One pose at a time: the SE(3) exponential and logarithm of a single pose, on
# plain Python floats (math, no numpy call on the way), compiled as they are by
# dualkin._numba for the batch kernels of the numba backend.  They are assembled
# from the branch-free formulas above and below — the very ones the numpy batch
# path (dualkin._so3, dualkin._se3) evaluates on whole arrays — with the same
# thresholds and branch rules, in the same order of operations.
# ----------------------------------------------------------------------------


def rodrigues_entries(sa: Any, cb: Any, ca: Any, w0: Any, w1: Any,
                      w2: Any) -> tuple[Any, ...]:
    """The 9 entries (row major) of cos α I + sinc α ω̃ + cosc α ω ωᵀ (from sa, cb, ca)."""
    # Written with augmented assignments on fresh temporaries: in place on arrays (the numpy
    # batch path allocates no more than it must), plain rebinding on floats; same arithmetic.
    bw0, bw1, bw2 = cb * w0, cb * w1, cb * w2
    aw0, aw1, aw2 = sa * w0, sa * w1, sa * w2
    t01, t02, t12 = bw0 * w1, bw0 * w2, bw1 * w2
    q01, q02, q12 = t01 - aw2, t02 + aw1, t12 - aw0
    t01 += aw2
    t02 -= aw1
    t12 += aw0
    bw0 *= w0
    bw0 += ca
    bw1 *= w1
    bw1 += ca
    bw2 *= w2
    bw2 += ca
    return (bw0, q01, q02,
            t01, bw1, q12,
            t02, t12, bw2)


def series_cross_terms(b: Any, c: Any, w0: Any, w1: Any, w2: Any, v0: Any, v1: Any,
                       v2: Any) -> tuple[Any, Any, Any]:
    """v + b ω × v + c ω × (ω × v): ρ = V v (b = cosc, c = sinc3), v = V⁻¹ρ (b = −½, c = k)."""
    x0 = w1 * v2 - w2 * v1
    x1 = w2 * v0 - w0 * v2
    x2 = w0 * v1 - w1 * v0
    y0 = w1 * x2 - w2 * x1
    y1 = w2 * x0 - w0 * x2
    y2 = w0 * x1 - w1 * x0
    # v + (b x + c y), in place on the fresh temporaries x, y (see rodrigues_entries)
    x0 *= b
    y0 *= c
    x0 += y0
    x0 += v0
    x1 *= b
    y1 *= c
    x1 += y1
    x1 += v1
    x2 *= b
    y2 *= c
    x2 += y2
    x2 += v2
    return x0, x1, x2


def pick_scalar(k0: Any, a: Any, k1: Any, b: Any, c: Any) -> Any:
    """a if k0, else b if k1, else c: :func:`pick_where` for one pose (the numba backend)."""
    if k0:
        return a
    if k1:
        return b
    return c


def exp_pose_factors(a2: float) -> tuple[float, float, float, float, float]:
    """(α, sinc α, cosc α, cos α, sinc3 α) of one pose from α² (the series branches included).

    The closed forms everywhere, then the series where they apply (a branch-free body the
    compiler vectorises); below :data:`SMALL` the closed forms are evaluated at α = 1 (their
    values are replaced: on plain floats a division by α = 0 would raise).
    """
    alpha = math.sqrt(a2)
    h, k = half_angle(math.tan(0.25 * alpha))
    sa, cb, ca, sc3 = exp_factors(alpha if alpha >= SMALL else 1.0, h, k)
    if alpha < SMALL_CANCEL:
        sc3 = sinc3_series(a2)
        if alpha < SMALL:
            sa = sinc_series(a2)
            cb = cosc_series(a2)
    return alpha, sa, cb, ca, sc3


def so3_exp_entries(w0: float, w1: float, w2: float) -> tuple[float, ...]:
    """The 9 entries (row major) of exp(ω̃) for one ω (floats)."""
    a2 = w0 * w0
    a2 += w1 * w1
    a2 += w2 * w2
    _, sa, cb, ca, _ = exp_pose_factors(a2)
    return rodrigues_entries(sa, cb, ca, w0, w1, w2)


def se3_exp_entries(w0: float, w1: float, w2: float, v0: float, v1: float,
                    v2: float) -> tuple[float, ...]:
    """exp(ω + ε v) of one pose: the 9 entries of Q (row major), then ρ (12 floats)."""
    a2 = w0 * w0
    a2 += w1 * w1
    a2 += w2 * w2
    _, sa, cb, ca, sc3 = exp_pose_factors(a2)
    q = rodrigues_entries(sa, cb, ca, w0, w1, w2)
    r0, r1, r2 = series_cross_terms(cb, sc3, w0, w1, w2, v0, v1, v2)
    return (q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8], r0, r1, r2)


def so3_log_entries(q00: float, q01: float, q02: float, q10: float, q11: float, q12: float,
                    q20: float, q21: float, q22: float
                    ) -> tuple[float, float, float, float, float, float]:
    """(ω0, ω1, ω2, α, s, c) of one rotation: ω = log Q, s = ‖vect Q‖, c = ½(tr Q − 1).

    The rule of :func:`dualkin._so3.log_rotation`: α = atan2(s, c); ω = vect Q · α/s
    where c ≥ :data:`NEAR_PI_COS`, the axis of the symmetric part below (and the
    sign rule at π where s ≤ :data:`PI_NOISE`).  NaN in, NaN out.
    """
    c = q00 + q11
    c += q22
    c -= 1.0
    c *= 0.5
    c = min(max(c, -1.0), 1.0)
    x0 = (q21 - q12) * 0.5
    x1 = (q02 - q20) * 0.5
    x2 = (q10 - q01) * 0.5
    t = x0 * x0
    t += x1 * x1
    t += x2 * x2
    s = math.sqrt(t)
    alpha = math.atan2(s, c)
    if s == 0:
        ratio = alpha if math.isnan(alpha) else 1.0  # α = 0: ω = 0; NaN stays NaN
    else:
        ratio = alpha / s
    o0, o1, o2 = x0 * ratio, x1 * ratio, x2 * ratio
    if c < NEAR_PI_COS:
        o0, o1, o2 = near_pi_omega(q00, q01, q02, q10, q11, q12, q20, q21, q22, c, alpha,
                                   o0, o1, o2, s > PI_NOISE)
        o0, o1, o2 = float(o0), float(o1), float(o2)
    return o0, o1, o2, alpha, s, c


def log_translation_coeff(alpha: float, s: float, c: float) -> float:
    """k = (1/α²)(1 − (α/2)cot(α/2)) of one pose, from α and (s, c) of :func:`so3_log_entries`."""
    if not alpha >= SMALL_CANCEL:
        return alpha if math.isnan(alpha) else log_coeff_series(alpha * alpha)
    r = math.sqrt(s * s + c * c)
    if c > 0:
        hch = log_half_cot_pos(alpha, s, c, r)
    else:
        hch = log_half_cot_neg(alpha, s, c, r)
    return log_coeff_from_half_cot(alpha, hch)


def se3_log_entries(q00: float, q01: float, q02: float, q10: float, q11: float, q12: float,
                    q20: float, q21: float, q22: float, r0: float, r1: float,
                    r2: float) -> tuple[float, ...]:
    """log(Q, ρ) of one pose: (ω0, ω1, ω2, v0, v1, v2, α), v = V⁻¹ρ."""
    w0, w1, w2, alpha, s, c = so3_log_entries(q00, q01, q02, q10, q11, q12, q20, q21, q22)
    k = log_translation_coeff(alpha, s, c)
    v0, v1, v2 = series_cross_terms(-0.5, k, w0, w1, w2, r0, r1, r2)
    return w0, w1, w2, v0, v1, v2, alpha


def se3_exp_pose(w: Any, v: Any) -> tuple[np.ndarray, np.ndarray]:
    """exp(ω + ε v) of one pose: (Q (3, 3), ρ (3,)) float64, from ω, v of 3 numbers each.

    The single-pose formula of the library (:func:`se3_exp_entries`, the one that
    the batch paths evaluate too), for callers that hold one pose (inner loops of
    solvers).
    """
    e = se3_exp_entries(*(float(x) for x in w), *(float(x) for x in v))
    return np.array(e[:9]).reshape(3, 3), np.array(e[9:])


def se3_log_pose(R: Any, t: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """log of one pose (Q (3, 3), ρ (3,)): (ω (3,), v (3,), α) float64.

    The single-pose formula of the library (:func:`se3_log_entries`).
    """
    q = np.asarray(R, dtype=np.float64).ravel().tolist()
    r = np.asarray(t, dtype=np.float64).ravel().tolist()
    e = se3_log_entries(*q, *r)
    return np.array(e[:3]), np.array(e[3:6]), e[6]


def so3_exp_pose(w: Any) -> np.ndarray:
    """exp(ω̃) of one rotation vector: Q (3, 3) float64 (:func:`so3_exp_entries`)."""
    return np.array(so3_exp_entries(*(float(x) for x in w))).reshape(3, 3)


def so3_log_pose(R: Any) -> tuple[np.ndarray, float]:
    """log of one rotation Q (3, 3): (ω (3,), α) float64 (:func:`so3_log_entries`)."""
    e = so3_log_entries(*np.asarray(R, dtype=np.float64).ravel().tolist())
    return np.array(e[:3]), e[3]
