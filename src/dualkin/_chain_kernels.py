"""The FK and Jacobian of one configuration of a serial chain, in plain Python on scalars.

Written once: the numba backend compiles these very functions (:mod:`dualkin._numba_chain`),
and the numpy backend runs them on nested lists for batches of a few configurations, where
whole-array operations cost more in call overhead than in arithmetic.  The order of every
sum is that of the whole-array path (:mod:`dualkin.kinematics.chain_fk`), so the paths agree
to the last bit on the same inputs (up to the C library's ``tan``).
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["columns_one", "forward_one"]


def forward_one(q: Any, P: Any, XQ: Any, Xp: Any, Xa: Any, rev: Any, src: Any, mult: Any,
             off: Any, tipQ: Any, tipp: Any, Q: Any, p: Any, W: Any, PJ: Any) -> None:
    """FK of one configuration: Q (3, 3), p (3,) of the tip; W, PJ (m, 3) the joint axes and
    frame origins (written when W has m rows).  The rotation lives in nine scalars."""
    m = len(P)
    want = len(W) == m
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    p0, p1, p2 = 0.0, 0.0, 0.0
    for j in range(m):
        th = mult[j] * q[src[j]] + off[j]
        x0, x1, x2 = Xp[j][0], Xp[j][1], Xp[j][2]
        p0 += a00 * x0 + a01 * x1 + a02 * x2  # p += (Q x), as the whole-array path
        p1 += a10 * x0 + a11 * x1 + a12 * x2
        p2 += a20 * x0 + a21 * x1 + a22 * x2
        if want or not rev[j]:
            e0, e1, e2 = Xa[j][0], Xa[j][1], Xa[j][2]
            w0 = a00 * e0 + a01 * e1 + a02 * e2
            w1 = a10 * e0 + a11 * e1 + a12 * e2
            w2 = a20 * e0 + a21 * e1 + a22 * e2
        else:
            w0 = w1 = w2 = 0.0
        Pj = P[j]
        if rev[j]:
            t = math.tan(0.5 * th)  # as _half_angle (inlined: numba compiles this function)
            s = t * (2.0 / (1.0 + t * t))
            c1 = t * s
            m00 = s * Pj[0][3] + c1 * Pj[0][6] + Pj[0][0]
            m01 = s * Pj[0][4] + c1 * Pj[0][7] + Pj[0][1]
            m02 = s * Pj[0][5] + c1 * Pj[0][8] + Pj[0][2]
            m10 = s * Pj[1][3] + c1 * Pj[1][6] + Pj[1][0]
            m11 = s * Pj[1][4] + c1 * Pj[1][7] + Pj[1][1]
            m12 = s * Pj[1][5] + c1 * Pj[1][8] + Pj[1][2]
            m20 = s * Pj[2][3] + c1 * Pj[2][6] + Pj[2][0]
            m21 = s * Pj[2][4] + c1 * Pj[2][7] + Pj[2][1]
            m22 = s * Pj[2][5] + c1 * Pj[2][8] + Pj[2][2]
        else:
            p0 += th * w0
            p1 += th * w1
            p2 += th * w2
            m00, m01, m02 = Pj[0][0], Pj[0][1], Pj[0][2]
            m10, m11, m12 = Pj[1][0], Pj[1][1], Pj[1][2]
            m20, m21, m22 = Pj[2][0], Pj[2][1], Pj[2][2]
        a00, a01, a02 = (a00 * m00 + a01 * m10 + a02 * m20, a00 * m01 + a01 * m11 + a02 * m21,
                         a00 * m02 + a01 * m12 + a02 * m22)
        a10, a11, a12 = (a10 * m00 + a11 * m10 + a12 * m20, a10 * m01 + a11 * m11 + a12 * m21,
                         a10 * m02 + a11 * m12 + a12 * m22)
        a20, a21, a22 = (a20 * m00 + a21 * m10 + a22 * m20, a20 * m01 + a21 * m11 + a22 * m21,
                         a20 * m02 + a21 * m12 + a22 * m22)
        if want:
            W[j][0], W[j][1], W[j][2] = w0, w1, w2
            PJ[j][0], PJ[j][1], PJ[j][2] = p0, p1, p2
    x0, x1, x2 = tipp[0], tipp[1], tipp[2]
    p[0] = p0 + (a00 * x0 + a01 * x1 + a02 * x2)
    p[1] = p1 + (a10 * x0 + a11 * x1 + a12 * x2)
    p[2] = p2 + (a20 * x0 + a21 * x1 + a22 * x2)
    for b in range(3):
        t0, t1, t2 = tipQ[0][b], tipQ[1][b], tipQ[2][b]
        Q[0][b] = a00 * t0 + a01 * t1 + a02 * t2
        Q[1][b] = a10 * t0 + a11 * t1 + a12 * t2
        Q[2][b] = a20 * t0 + a21 * t1 + a22 * t2


def columns_one(W: Any, PJ: Any, rev: Any, src: Any, mult: Any, Q: Any, p: Any, frame: int,
             Jw: Any, Jv: Any) -> None:
    """Jacobian columns (n, 3) × 2 of one configuration from its joint axes and origins."""
    n = len(Jw)
    for i in range(n):
        for a in range(3):
            Jw[i][a] = 0.0
            Jv[i][a] = 0.0
    for j in range(len(W)):
        w0, w1, w2 = W[j][0], W[j][1], W[j][2]
        if rev[j]:
            if frame == 0:  # spatial: p_j × w
                r0, r1, r2 = PJ[j][0], PJ[j][1], PJ[j][2]
                v0, v1, v2 = r1 * w2 - r2 * w1, r2 * w0 - r0 * w2, r0 * w1 - r1 * w0
            else:  # w × (p_tip − p_j)
                r0, r1, r2 = p[0] - PJ[j][0], p[1] - PJ[j][1], p[2] - PJ[j][2]
                v0, v1, v2 = w1 * r2 - w2 * r1, w2 * r0 - w0 * r2, w0 * r1 - w1 * r0
        else:
            v0, v1, v2 = w0, w1, w2
            w0, w1, w2 = 0.0, 0.0, 0.0
        if frame == 1:  # body: Qᵀ
            w0, w1, w2 = (Q[0][0] * w0 + Q[1][0] * w1 + Q[2][0] * w2,
                          Q[0][1] * w0 + Q[1][1] * w1 + Q[2][1] * w2,
                          Q[0][2] * w0 + Q[1][2] * w1 + Q[2][2] * w2)
            v0, v1, v2 = (Q[0][0] * v0 + Q[1][0] * v1 + Q[2][0] * v2,
                          Q[0][1] * v0 + Q[1][1] * v1 + Q[2][1] * v2,
                          Q[0][2] * v0 + Q[1][2] * v1 + Q[2][2] * v2)
        k, f = src[j], mult[j]
        Jw[k][0] += f * w0
        Jw[k][1] += f * w1
        Jw[k][2] += f * w2
        Jv[k][0] += f * v0
        Jv[k][1] += f * v1
        Jv[k][2] += f * v2
