"""Compiled per-pose kernels (numba): the ``"numba"`` backend of :mod:`dualkin._backend`.

Imported only by :func:`dualkin._backend.numba_kernels` (never by ``import
dualkin``).  Every kernel loops over the poses (or frames) of flat arrays
and evaluates, for one pose at a time, the very formulas of
:mod:`dualkin._kernels` that the numpy path evaluates on whole arrays
(``numba.njit`` of the same Python functions), with the same thresholds and
branch rules, in the same order of operations — so the two paths agree to
rounding (tan/arctan2 of the C library versus numpy's own loops).  Compiled
with ``cache=True`` (the first call in a new environment compiles, later
processes load the cache) and ``error_model="numpy"`` (a division by zero is
inf/NaN, as in numpy).
"""

from __future__ import annotations

import math
import types
from typing import Any

import numba
import numpy as np

from . import _kernels as K

__all__ = ["apply", "compile_functions", "compiled", "compose", "exp", "fit_points", "inverse",
           "log"]

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)
_jit_inline = numba.njit(cache=True, error_model="numpy", nogil=True, inline="always")


def compile_functions(module: types.ModuleType, names: tuple[str, ...]) -> dict[str, Any]:
    """numba.njit of the functions ``names`` of ``module``, as they are written.

    Each is compiled from its own code with a copy of the module's globals in which
    every function named here is replaced by its compiled version (and, for
    :mod:`dualkin._kernels`, ``pick_where``, the selection on whole arrays, by
    ``pick_scalar``), so that the per-pose functions (which call the formula functions)
    compile as one.
    """
    scope = dict(vars(module))
    out = {}
    for name in names:
        f = getattr(module, name)
        g = types.FunctionType(f.__code__, scope, name, f.__defaults__, f.__closure__)
        g.__qualname__ = f.__qualname__
        g.__module__ = f.__module__
        out[name] = scope[name] = _jit_inline(g)
    if "pick_scalar" in out:
        scope["pick_where"] = out["pick_scalar"]  # the selection of one pose
    return out


_C = compile_functions(K, (
    "half_angle", "exp_cos", "exp_factors", "sinc_series", "cosc_series", "sinc3_series",
    "log_half_cot_pos",
    "log_half_cot_neg", "log_coeff_from_half_cot", "log_coeff_series", "pick_scalar",
    "near_pi_omega", "rodrigues_entries", "series_cross_terms", "exp_pose_factors",
    "so3_exp_entries", "se3_exp_entries", "so3_log_entries", "log_translation_coeff",
    "se3_log_entries", "sym3_top_eigenvalues", "cloud_surely_spread", "horn_quartic",
    "horn_matrix", "newton_step", "horn_adjugate_diagonal", "cross4", "quat_to_matrix_entries",
    "rotation_newton_step",
))


def compiled(name: str) -> Any:
    """The compiled form of the :mod:`dualkin._kernels` function ``name`` (for other kernels)."""
    return _C[name]


_se3_exp = _C["se3_exp_entries"]
_se3_log = _C["se3_log_entries"]
_so3_exp = _C["so3_exp_entries"]
_sym3_top = _C["sym3_top_eigenvalues"]
_surely_spread = _C["cloud_surely_spread"]
_horn_quartic = _C["horn_quartic"]
_horn_matrix = _C["horn_matrix"]
_newton_step = _C["newton_step"]
_horn_adj_diag = _C["horn_adjugate_diagonal"]
_cross4 = _C["cross4"]
_quat_to_matrix = _C["quat_to_matrix_entries"]
_rotation_newton_step = _C["rotation_newton_step"]

_RTOL = K.QCP_NEWTON_RTOL
_MAX_ITER = K.QCP_MAX_ITER
_FALLBACK = K.QCP_FALLBACK
_REFINE = K.QCP_REFINE_RATIO
_OK, _NO_MARKERS, _TOO_FEW, _COLLINEAR = 0, 1, 2, 3


# ---------------------------------------------------------------- exp, log
@_jit
def exp(w: Any, v: Any, Q: Any, rho: Any) -> None:  # pragma: no cover - compiled
    """Q, ρ = exp(ω + ε v) per pose (float64, flat (N, 3) inputs): K.se3_exp_entries."""
    for n in range(w.shape[0]):
        (Q[n, 0, 0], Q[n, 0, 1], Q[n, 0, 2], Q[n, 1, 0], Q[n, 1, 1], Q[n, 1, 2], Q[n, 2, 0],
         Q[n, 2, 1], Q[n, 2, 2], rho[n, 0], rho[n, 1], rho[n, 2]) = _se3_exp(
            w[n, 0], w[n, 1], w[n, 2], v[n, 0], v[n, 1], v[n, 2])


@_jit
def log(Q: Any, rho: Any, omega: Any, v: Any, alpha_out: Any) -> None:  # pragma: no cover
    """ω, v, α = log(Q, ρ) per pose (float64): K.se3_log_entries."""
    for n in range(Q.shape[0]):
        (omega[n, 0], omega[n, 1], omega[n, 2], v[n, 0], v[n, 1], v[n, 2],
         alpha_out[n]) = _se3_log(Q[n, 0, 0], Q[n, 0, 1], Q[n, 0, 2], Q[n, 1, 0], Q[n, 1, 1],
                                  Q[n, 1, 2], Q[n, 2, 0], Q[n, 2, 1], Q[n, 2, 2], rho[n, 0],
                                  rho[n, 1], rho[n, 2])


# ------------------------------------------------------ compose, apply, inv
@_jit
def compose(QA: Any, rA: Any, QB: Any, rB: Any, Q: Any, rho: Any) -> None:  # pragma: no cover
    """Q = Q_A Q_B, ρ = ρ_A + Q_A ρ_B per pose."""
    for n in range(QA.shape[0]):
        for i in range(3):
            a0, a1, a2 = QA[n, i, 0], QA[n, i, 1], QA[n, i, 2]
            for j in range(3):
                Q[n, i, j] = a0 * QB[n, 0, j] + a1 * QB[n, 1, j] + a2 * QB[n, 2, j]
            rho[n, i] = rA[n, i] + (a0 * rB[n, 0] + a1 * rB[n, 1] + a2 * rB[n, 2])


@_jit
def apply(Q: Any, rho: Any, p: Any, out: Any) -> None:  # pragma: no cover
    """out = Q p + ρ per pose."""
    for n in range(Q.shape[0]):
        p0, p1, p2 = p[n, 0], p[n, 1], p[n, 2]
        for i in range(3):
            out[n, i] = Q[n, i, 0] * p0 + Q[n, i, 1] * p1 + Q[n, i, 2] * p2 + rho[n, i]


@_jit
def inverse(Q: Any, rho: Any, Qt: Any, r: Any) -> None:  # pragma: no cover
    """Qt = Qᵀ, r = −Qᵀ ρ per pose."""
    for n in range(Q.shape[0]):
        for i in range(3):
            for j in range(3):
                Qt[n, i, j] = Q[n, j, i]
            r[n, i] = -(Q[n, 0, i] * rho[n, 0] + Q[n, 1, i] * rho[n, 1] + Q[n, 2, i] * rho[n, 2])


# --------------------------------------------------------------- marker fit
@_jit
def _cloud_ratio(p: float, l1: float, l2: float) -> float:
    if math.isnan(l1):  # isotropic (q = 0): ratio 1, or 0 when all markers coincide (p = 0)
        l1, l2 = 1.0, (1.0 if p > 0.0 else 0.0)
    else:
        l2 = max(l2, 0.0)
    if l1 > 0:
        return math.sqrt(l2 / l1)
    return 0.0


@_jit
def fit_points(a: Any, b: Any, w: Any, min_markers: int, collinear_tol: float, Q: Any,
               rho: Any, rms: Any, n_used: Any, reason: Any) -> Any:  # pragma: no cover
    """The least-squares marker fit (QCP) per frame; returns the frames left for the SVD.

    a, b: (N, n, 3); w: (N, n).  The same steps as the numpy path of
    :func:`dualkin.estimate.points.fit_displacement`, frame by frame.
    """
    N, m = a.shape[0], a.shape[1]
    svd = np.zeros(N, dtype=np.bool_)
    x = np.empty((6, m))
    wt = np.empty(m)
    nan = np.nan
    present = np.empty(m, dtype=np.bool_)
    cen = np.empty(6)
    S = np.empty(9)
    C = np.empty(12)
    e = np.empty(9)
    M = np.empty(9)
    for f in range(N):
        used = 0
        W = 0.0
        for j in range(m):
            ok = True
            for i in range(3):
                if not (math.isfinite(a[f, j, i]) and math.isfinite(b[f, j, i])):
                    ok = False
            present[j] = ok
            wt[j] = w[f, j] if ok else 0.0
            if wt[j] > 0:
                used += 1
            W += wt[j]
        n_used[f] = used
        code = _OK
        if used < min_markers:
            code = _TOO_FEW
        if used == 0:
            code = _NO_MARKERS
        Ws = W if W > 0 else 1.0
        for i in range(6):
            cen[i] = 0.0
        for j in range(m):  # one pass: the weighted sums of both clouds
            if present[j]:
                for i in range(3):
                    cen[i] += wt[j] * a[f, j, i]
                    cen[3 + i] += wt[j] * b[f, j, i]
        for i in range(6):
            cen[i] = cen[i] / Ws
        for i in range(12):
            C[i] = 0.0
        for i in range(9):
            S[i] = 0.0
        for j in range(m):  # one pass: centred coordinates, covariances, cross-covariance
            if present[j]:
                for i in range(3):
                    x[i, j] = a[f, j, i] - cen[i]
                    x[3 + i, j] = b[f, j, i] - cen[3 + i]
            else:
                for i in range(6):
                    x[i, j] = 0.0
            wj = wt[j]
            for o in range(2):
                wx = wj * x[3 * o, j]
                wy = wj * x[3 * o + 1, j]
                C[6 * o] += wx * x[3 * o, j]
                C[6 * o + 1] += wy * x[3 * o + 1, j]
                C[6 * o + 2] += wj * x[3 * o + 2, j] * x[3 * o + 2, j]
                C[6 * o + 3] += wx * x[3 * o + 1, j]
                C[6 * o + 4] += wx * x[3 * o + 2, j]
                C[6 * o + 5] += wy * x[3 * o + 2, j]
            for i in range(3):
                wxi = wj * x[i, j]
                for k in range(3):
                    S[3 * i + k] += wxi * x[3 + k, j]
        collinear = False
        thin = False
        for o in range(2):
            c00, c11, c22 = C[6 * o], C[6 * o + 1], C[6 * o + 2]
            c01, c02, c12 = C[6 * o + 3], C[6 * o + 4], C[6 * o + 5]
            if not _surely_spread(c00, c11, c22, c01, c02, c12, _REFINE):
                thin = True
            if not _surely_spread(c00, c11, c22, c01, c02, c12, collinear_tol):
                pm, l1, l2 = _sym3_top(c00, c11, c22, c01, c02, c12)
                if not _cloud_ratio(pm, l1, l2) >= collinear_tol:
                    collinear = True
        if code == _OK and collinear:
            code = _COLLINEAR
        reason[f] = code
        if code != _OK:
            for i in range(3):
                rho[f, i] = nan
                for k in range(3):
                    Q[f, i, k] = nan
            rms[f] = nan
            continue
        g = 0.0
        for i in range(3):  # Σ w x0ᵢ² + Σ w x1ᵢ²: the covariances' diagonals
            g += C[i] + C[6 + i]
        g = 0.5 * g
        ss = 0.0
        for i in range(9):
            ss += S[i] * S[i]
        lam0 = min(g, math.sqrt(3.0 * ss))
        sxx, sxy, sxz, syx, syy, syz, szx, szy, szz = (S[0], S[1], S[2], S[3], S[4], S[5],
                                                       S[6], S[7], S[8])
        c2, c1, c0 = _horn_quartic(sxx, sxy, sxz, syx, syy, syz, szx, szy, szz)
        lam = lam0
        stuck = True
        for _ in range(_MAX_ITER):
            d = _newton_step(lam, c2, c1, c0)
            lam -= d
            if not abs(d) > _RTOL * abs(lam):
                stuck = False
                break
        n00, n01, n02, n03, n11, n12, n13, n22, n23, n33 = _horn_matrix(
            sxx, sxy, sxz, syx, syy, syz, szx, szy, szz)
        n00 -= lam
        n11 -= lam
        n22 -= lam
        n33 -= lam
        d0, d1, d2, d3 = _horn_adj_diag(n00, n01, n02, n03, n11, n12, n13, n22, n23, n33)
        e0, e1, e2, e3 = abs(d0), abs(d1), abs(d2), abs(d3)
        k = 0
        pivot = e0
        if e1 > pivot:
            k, pivot = 1, e1
        if e2 > pivot:
            k, pivot = 2, e2
        if e3 > pivot:
            k, pivot = 3, e3
        if k == 0:
            q0, q1, q2, q3 = _cross4(n01, n11, n12, n13, n02, n12, n22, n23, n03, n13, n23, n33)
        elif k == 1:
            q0, q1, q2, q3 = _cross4(n00, n01, n02, n03, n02, n12, n22, n23, n03, n13, n23, n33)
        elif k == 2:
            q0, q1, q2, q3 = _cross4(n00, n01, n02, n03, n01, n11, n12, n13, n03, n13, n23, n33)
        else:
            q0, q1, q2, q3 = _cross4(n00, n01, n02, n03, n01, n11, n12, n13, n02, n12, n22, n23)
        (e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7],
         e[8]) = _quat_to_matrix(q0, q1, q2, q3)
        if stuck or not pivot > _FALLBACK * lam0 * lam0 * lam0:
            svd[f] = True
        elif thin:  # one Newton step of the rotation, its gradient from the residuals
            g0, g1, g2 = 0.0, 0.0, 0.0
            for j in range(m):
                a0 = e[0] * x[0, j] + e[1] * x[1, j] + e[2] * x[2, j]
                a1 = e[3] * x[0, j] + e[4] * x[1, j] + e[5] * x[2, j]
                a2 = e[6] * x[0, j] + e[7] * x[1, j] + e[8] * x[2, j]
                r0, r1, r2 = x[3, j] - a0, x[4, j] - a1, x[5, j] - a2
                wj = wt[j]
                g0 += wj * (a1 * r2 - a2 * r1)
                g1 += wj * (a2 * r0 - a0 * r2)
                g2 += wj * (a0 * r1 - a1 * r0)
            for i in range(3):
                for kk in range(3):
                    M[3 * i + kk] = (e[3 * i] * S[kk] + e[3 * i + 1] * S[3 + kk]
                                     + e[3 * i + 2] * S[6 + kk])
            d0, d1, d2 = _rotation_newton_step(M[0], M[1], M[2], M[3], M[4], M[5], M[6], M[7],
                                               M[8], g0, g1, g2)
            if math.isfinite(d0) and math.isfinite(d1) and math.isfinite(d2):
                E = _so3_exp(d0, d1, d2)
                for i in range(3):
                    for kk in range(3):
                        M[3 * i + kk] = (E[3 * i] * e[kk] + E[3 * i + 1] * e[3 + kk]
                                         + E[3 * i + 2] * e[6 + kk])
                for i in range(9):
                    e[i] = M[i]
        for i in range(3):
            for kk in range(3):
                Q[f, i, kk] = e[3 * i + kk]
            rho[f, i] = cen[3 + i] - (e[3 * i] * cen[0] + e[3 * i + 1] * cen[1]
                                      + e[3 * i + 2] * cen[2])
        wsum = 0.0
        for j in range(m):
            r2 = 0.0
            for i in range(3):
                ri = e[3 * i] * x[0, j] + e[3 * i + 1] * x[1, j] + e[3 * i + 2] * x[2, j]
                ri -= x[3 + i, j]
                r2 += ri * ri
            wsum += wt[j] * r2
        rms[f] = math.sqrt(wsum / (W if W > 0 else 1.0))
    return svd
