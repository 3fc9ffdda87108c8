"""The FK and Jacobian of one configuration of a serial chain, in plain Python on scalars.

Written once: the numba backend compiles these very functions (:mod:`dualkin._numba_chain`:
one configuration at a time for IK, and the per-joint steps below over blocks of
configurations for batches), and the numpy backend runs them on nested lists for batches of
a few configurations, where whole-array operations cost more in call overhead than in
arithmetic.  The order of every sum is that of the whole-array path
(:mod:`dualkin.kinematics.chain_fk`), so the paths agree to the last bit on the same inputs
(up to the C library's ``tan``).

Each joint j of the chain moves the running frame (rotation A, origin p) as
p ← p + A xⱼ (+ θ A aⱼ for a slide), A ← A (P0ⱼ + sin θ P1ⱼ + (1 − cos θ) P2ⱼ), with the
constant rows Pⱼ (3, 9) = [P0 | P1 | P2] of :class:`~dualkin.Chain`.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["columns_one", "forward_one", "joint_column", "joint_rotation", "joint_sc",
           "mat_vec", "row_times"]


def joint_sc(th: float) -> tuple[float, float]:
    """(sin θ, 1 − cos θ) from t = tan(θ/2): one transcendental call, no cancellation."""
    t = math.tan(0.5 * th)
    s = t * (2.0 / (1.0 + t * t))
    return s, t * s


def joint_rotation(s: float, c1: float, Pj: Any) -> tuple[float, ...]:
    """The nine entries (row major) of P0 + s P1 + c1 P2 from a joint's 27 constants Pj:
    row r of [P0 | P1 | P2] at Pj[9 r : 9 r + 9]."""
    return (s * Pj[3] + c1 * Pj[6] + Pj[0], s * Pj[4] + c1 * Pj[7] + Pj[1],
            s * Pj[5] + c1 * Pj[8] + Pj[2],
            s * Pj[12] + c1 * Pj[15] + Pj[9], s * Pj[13] + c1 * Pj[16] + Pj[10],
            s * Pj[14] + c1 * Pj[17] + Pj[11],
            s * Pj[21] + c1 * Pj[24] + Pj[18], s * Pj[22] + c1 * Pj[25] + Pj[19],
            s * Pj[23] + c1 * Pj[26] + Pj[20])


def row_times(b0: float, b1: float, b2: float, m00: float, m01: float, m02: float,
              m10: float, m11: float, m12: float, m20: float, m21: float,
              m22: float) -> tuple[float, float, float]:
    """The row (b0, b1, b2) times the 3 × 3 matrix m."""
    return (b0 * m00 + b1 * m10 + b2 * m20, b0 * m01 + b1 * m11 + b2 * m21,
            b0 * m02 + b1 * m12 + b2 * m22)


def mat_vec(a00: float, a01: float, a02: float, a10: float, a11: float, a12: float,
            a20: float, a21: float, a22: float, x0: float, x1: float,
            x2: float) -> tuple[float, float, float]:
    """A x for the 3 × 3 matrix A."""
    return (a00 * x0 + a01 * x1 + a02 * x2, a10 * x0 + a11 * x1 + a12 * x2,
            a20 * x0 + a21 * x1 + a22 * x2)


def forward_one(q: Any, P: Any, Xp: Any, Xa: Any, rev: Any, src: Any, mult: Any, off: Any,
                tipQ: Any, tipp: Any, Q: Any, p: Any, W: Any, PJ: Any) -> None:
    """FK of one configuration: Q (3, 3), p (3,) of the tip; W, PJ (m, 3) the joint axes and
    frame origins (written when W has m rows).  The rotation lives in nine scalars."""
    m = len(P)
    want = len(W) == m
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    p0, p1, p2 = 0.0, 0.0, 0.0
    for j in range(m):
        th = mult[j] * q[src[j]] + off[j]
        d0, d1, d2 = mat_vec(a00, a01, a02, a10, a11, a12, a20, a21, a22,
                             Xp[j][0], Xp[j][1], Xp[j][2])
        p0 += d0  # p += (Q x), as the whole-array path
        p1 += d1
        p2 += d2
        if want or not rev[j]:
            w0, w1, w2 = mat_vec(a00, a01, a02, a10, a11, a12, a20, a21, a22,
                                 Xa[j][0], Xa[j][1], Xa[j][2])
        else:
            w0 = w1 = w2 = 0.0
        if rev[j]:
            s, c1 = joint_sc(th)
        else:
            s = c1 = 0.0
            p0 += th * w0
            p1 += th * w1
            p2 += th * w2
        m00, m01, m02, m10, m11, m12, m20, m21, m22 = joint_rotation(s, c1, P[j])
        a00, a01, a02 = row_times(a00, a01, a02, m00, m01, m02, m10, m11, m12, m20, m21, m22)
        a10, a11, a12 = row_times(a10, a11, a12, m00, m01, m02, m10, m11, m12, m20, m21, m22)
        a20, a21, a22 = row_times(a20, a21, a22, m00, m01, m02, m10, m11, m12, m20, m21, m22)
        if want:
            W[j][0], W[j][1], W[j][2] = w0, w1, w2
            PJ[j][0], PJ[j][1], PJ[j][2] = p0, p1, p2
    d0, d1, d2 = mat_vec(a00, a01, a02, a10, a11, a12, a20, a21, a22,
                         tipp[0], tipp[1], tipp[2])
    p[0] = p0 + d0
    p[1] = p1 + d1
    p[2] = p2 + d2
    t0, t1, t2 = tipQ[0], tipQ[1], tipQ[2]
    Q[0][0], Q[0][1], Q[0][2] = row_times(a00, a01, a02, t0[0], t0[1], t0[2], t1[0], t1[1],
                                          t1[2], t2[0], t2[1], t2[2])
    Q[1][0], Q[1][1], Q[1][2] = row_times(a10, a11, a12, t0[0], t0[1], t0[2], t1[0], t1[1],
                                          t1[2], t2[0], t2[1], t2[2])
    Q[2][0], Q[2][1], Q[2][2] = row_times(a20, a21, a22, t0[0], t0[1], t0[2], t1[0], t1[1],
                                          t1[2], t2[0], t2[1], t2[2])


def joint_column(w0: float, w1: float, w2: float, j0: float, j1: float, j2: float,
                 t0: float, t1: float, t2: float, revolute: Any, frame: int, q00: float,
                 q01: float, q02: float, q10: float, q11: float, q12: float, q20: float,
                 q21: float, q22: float) -> tuple[float, ...]:
    """(ω, v) of the Jacobian column of one joint (axis w, frame origin j, both in the base;
    the tip at t with rotation q) in frame 0 spatial, 1 body, 2 hybrid."""
    if revolute:
        if frame == 0:  # spatial: p_j × w
            v0, v1, v2 = j1 * w2 - j2 * w1, j2 * w0 - j0 * w2, j0 * w1 - j1 * w0
        else:  # w × (p_tip − p_j)
            r0, r1, r2 = t0 - j0, t1 - j1, t2 - j2
            v0, v1, v2 = w1 * r2 - w2 * r1, w2 * r0 - w0 * r2, w0 * r1 - w1 * r0
    else:
        v0, v1, v2 = w0, w1, w2
        w0, w1, w2 = 0.0, 0.0, 0.0
    if frame == 1:  # body: Qᵀ
        w0, w1, w2 = (q00 * w0 + q10 * w1 + q20 * w2, q01 * w0 + q11 * w1 + q21 * w2,
                      q02 * w0 + q12 * w1 + q22 * w2)
        v0, v1, v2 = (q00 * v0 + q10 * v1 + q20 * v2, q01 * v0 + q11 * v1 + q21 * v2,
                      q02 * v0 + q12 * v1 + q22 * v2)
    return w0, w1, w2, v0, v1, v2


def columns_one(W: Any, PJ: Any, rev: Any, src: Any, mult: Any, Q: Any, p: Any, frame: int,
                Jw: Any, Jv: Any) -> None:
    """Jacobian columns (n, 3) × 2 of one configuration from its joint axes and origins."""
    n = len(Jw)
    for i in range(n):
        for a in range(3):
            Jw[i][a] = 0.0
            Jv[i][a] = 0.0
    Q0, Q1, Q2 = Q[0], Q[1], Q[2]
    for j in range(len(W)):
        w0, w1, w2, v0, v1, v2 = joint_column(
            W[j][0], W[j][1], W[j][2], PJ[j][0], PJ[j][1], PJ[j][2], p[0], p[1], p[2], rev[j],
            frame, Q0[0], Q0[1], Q0[2], Q1[0], Q1[1], Q1[2], Q2[0], Q2[1], Q2[2])
        k, f = src[j], mult[j]
        Jw[k][0] += f * w0
        Jw[k][1] += f * w1
        Jw[k][2] += f * w2
        Jv[k][0] += f * v0
        Jv[k][1] += f * v1
        Jv[k][2] += f * v2
