"""The numpy FK and Jacobian of a :class:`~dualkin.Chain`, batch axis last.

Each joint j updates the running rotation Q and origin p of the batch as
Q ← Q (P0ⱼ + sin θ P1ⱼ + (1 − cos θ) P2ⱼ), p ← p + Q xⱼ (+ θ Q aⱼ for a prismatic joint),
with the constant blocks P0 = Xⱼ, P1 = Xⱼ K, P2 = Xⱼ K² (K = ãⱼ, the joint's axis in its
frame, so that Xⱼ exp(θ K) = P0 + sin θ P1 + (1 − cos θ) P2).  The arrays hold the batch on
their *last* axis — (3, 3, B), (3, B) — so every step is a few whole-array products with
contiguous operands (no small matrix products per element).  The compiled kernels in
``dualkin._numba_chain`` evaluate the same formulas per configuration
(``dualkin._chain_kernels``; the numpy path runs them too, for tiny batches).
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from .._chain_kernels import columns_one, forward_one

__all__ = ["SMALL", "columns", "forward", "small_batch"]

#: Batches up to this size take the per-configuration path on the numpy backend.
SMALL = 4

#: Configurations per chunk of the whole-array path (its temporaries stay in the caches).
CHUNK = 4096


_POOL = threading.local()


def _work(name: str, shape: tuple[int, ...]) -> np.ndarray:
    """A work buffer of this thread, reused from call to call (fresh arrays of a few hundred
    kB are mapped anew by the allocator each time, and their page faults cost more than the
    arithmetic).  Never returned to the caller."""
    pool = getattr(_POOL, "d", None)
    if pool is None or len(pool) > 64:
        pool = _POOL.d = {}
    a = pool.get((name, shape))
    if a is None:
        a = pool[(name, shape)] = np.empty(shape)
    return a


def _mv(Q: np.ndarray, x: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> None:
    """out = Q x for Q (3, 3, B) and a constant x (3,), summed as :func:`forward_one` sums."""
    np.multiply(Q[:, 0], x[0], out=out)
    np.multiply(Q[:, 1], x[1], out=tmp)
    out += tmp
    np.multiply(Q[:, 2], x[2], out=tmp)
    out += tmp


def _mm(Q: np.ndarray, M: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> None:
    """out = Q M for Q (3, 3, B) and M (3, 3, B) or (3, 3, 1)."""
    np.multiply(Q[:, 0, None, :], M[0], out=out)
    np.multiply(Q[:, 1, None, :], M[1], out=tmp)
    out += tmp
    np.multiply(Q[:, 2, None, :], M[2], out=tmp)
    out += tmp


def forward(chain: Any, q2: np.ndarray, *, joints: bool = False, links: bool = False,
            offsets: bool = True) -> tuple[Any, ...]:
    """(W, PJ, Q, p[, LQ, LP]) of a flat batch q2 (B, dof), batch axis last.

    ``W``, ``PJ`` (m, 3, B): each moving joint's axis in the base frame and its frame's
    origin (with ``joints``, else None); ``Q`` (3, 3, B), ``p`` (3, B): the tip; ``LQ``,
    ``LP``: lists of the child-link frames (with ``links``).  Every step writes into work
    buffers of this thread (:func:`_work`); only the results are fresh arrays.
    """
    B = q2.shape[0]
    m = len(chain._XQ)
    th, s, c1, t = (_work(k, (m, B)) for k in ("th", "s", "c1", "t"))
    for j in range(m):  # θⱼ = mult qₖ + off, batch last
        th[j] = q2[:, chain._src[j]]
    th *= chain._mult[:, None]
    if offsets:
        th += chain._off[:, None]
    # (sin θ, 1 − cos θ) as joint_sc of _chain_kernels computes them, in place
    np.multiply(th, 0.5, out=t)
    with np.errstate(invalid="ignore"):  # tan(±inf): NaN, said by the NaN results
        np.tan(t, out=t)
    np.multiply(t, t, out=s)
    s += 1.0
    np.divide(2.0, s, out=s)
    s *= t
    np.multiply(t, s, out=c1)
    W = np.empty((m, 3, B)) if joints else None
    PJ = np.empty((m, 3, B)) if joints else None
    LQ: list[np.ndarray] = []
    LP: list[np.ndarray] = []
    Q, Qn, M, T = (_work(k, (3, 3, B)) for k in ("Q", "Qn", "M", "T"))
    p, tv, w = (_work(k, (3, B)) for k in ("p", "tv", "w"))
    p[...] = 0.0
    first = True
    P, Xp, Xa, rev = chain._P, chain._Xp, chain._Xa, chain._rev

    for j in range(m):
        Pj = P[j]
        need_w = joints or not rev[j]  # the axis: for the Jacobian or a slide
        if first:
            p += Xp[j][:, None]
            if need_w:
                w[...] = Xa[j][:, None]
        else:
            _mv(Q, Xp[j], w, tv)
            p += w
            if need_w:
                _mv(Q, Xa[j], w, tv)
        if rev[j]:
            np.multiply(Pj[:, 3:6, None], s[j], out=M)
            np.multiply(Pj[:, 6:9, None], c1[j], out=T)
            M += T
            M += Pj[:, 0:3, None]
            if first:
                Q, M = M, Q
            else:
                _mm(Q, M, Qn, T)
                Q, Qn = Qn, Q
        else:
            np.multiply(w, th[j], out=tv)
            p += tv
            if first:
                Q[...] = Pj[:, 0:3, None]
            else:
                _mm(Q, Pj[:, 0:3, None], Qn, T)
                Q, Qn = Qn, Q
        first = False
        if joints:
            W[j] = w  # type: ignore[index]
            PJ[j] = p  # type: ignore[index]
        if links:
            _mm(Q, chain._L[0][j][:, :, None], Qn, T)
            LQ.append(Qn.copy())
            _mv(Q, chain._L[1][j], w, tv)
            LP.append(p + w)
    _mv(Q, chain._tipp, w, tv)
    p_out = p + w  # the results are fresh arrays (the work buffers are reused)
    Q_out = np.empty((3, 3, B))
    _mm(Q, chain._tipQ[:, :, None], Q_out, T)
    if links:
        return W, PJ, Q_out, p_out, LQ, LP
    return W, PJ, Q_out, p_out


def _cross_into(a: np.ndarray, b: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> None:
    """out = a × b over axis 1 of (m, 3, B) arrays (a1 b2 − a2 b1, …, as columns_one)."""
    for i, (j, k) in enumerate(((1, 2), (2, 0), (0, 1))):
        np.multiply(a[:, j], b[:, k], out=out[:, i])
        np.multiply(a[:, k], b[:, j], out=tmp)
        out[:, i] -= tmp


def columns(chain: Any, q2: np.ndarray, frame: str) -> tuple[np.ndarray, ...]:
    """(ω, v) Jacobian columns (B, n, 3) in ``frame`` and the tip (Q (B, 3, 3), p (B, 3))."""
    W, PJ, Q, p = forward(chain, q2, joints=True)
    m, B = W.shape[0], W.shape[2]
    rev = chain._rev
    v = np.empty((m, 3, B))
    tmp = _work("cross", (m, B))
    if frame == "spatial":
        _cross_into(PJ, W, v, tmp)
    else:
        np.subtract(p[None], PJ, out=PJ)  # PJ is ours: reuse it for p_tip − p_j
        _cross_into(W, PJ, v, tmp)
    if not rev.all():  # prismatic joints: (0, direction)
        pr = ~rev
        v[pr] = W[pr]
        W[pr] = 0.0
    w = W
    if frame == "body":  # Qᵀ applied to each column, summed as columns_one sums
        wb, vb = np.empty((m, 3, B)), np.empty((m, 3, B))
        for src, dst in ((w, wb), (v, vb)):
            for a in range(3):
                np.multiply(Q[0, a], src[:, 0], out=dst[:, a])
                np.multiply(Q[1, a], src[:, 1], out=tmp)
                dst[:, a] += tmp
                np.multiply(Q[2, a], src[:, 2], out=tmp)
                dst[:, a] += tmp
        w, v = wb, vb
    w, v = chain._aggregate(w, True), chain._aggregate(v, True)  # (n, 3, B)
    # views, batch axis first (no copy: the dual objects take strided arrays as they are)
    return w.transpose(2, 0, 1), v.transpose(2, 0, 1), Q.transpose(2, 0, 1), p.T


def _lists(chain: Any) -> tuple[Any, ...]:
    a = chain._cache.get("lists")
    if a is None:
        a = tuple(x.tolist() for x in (chain._P.reshape(len(chain._P), 27), chain._Xp,
                                        chain._Xa, chain._rev, chain._src, chain._mult,
                                        chain._off, chain._tipQ, chain._tipp))
        chain._cache["lists"] = a
    return a


def small_batch(chain: Any, q2: np.ndarray, frame: str | None) -> tuple[np.ndarray, np.ndarray]:
    """(Q (B, 3, 3), p (B, 3)) or, with a ``frame``, (ω, v) columns (B, n, 3), by
    :func:`forward_one` per configuration (a few configurations only)."""
    args = _lists(chain)
    m, n = len(args[0]), chain.dof
    B = q2.shape[0]
    frames = {"spatial": 0, "body": 1, "hybrid": 2}
    outs_a: list[Any] = []
    outs_b: list[Any] = []
    try:
        for qi in q2.tolist():
            Q = [[0.0] * 3 for _ in range(3)]
            p = [0.0] * 3
            W = [[0.0] * 3 for _ in range(m)] if frame is not None else []
            PJ = [[0.0] * 3 for _ in range(m)] if frame is not None else []
            forward_one(qi, *args, Q, p, W, PJ)  # type: ignore[call-arg]
            if frame is None:
                outs_a.append(Q)
                outs_b.append(p)
            else:
                Jw = [[0.0] * 3 for _ in range(n)]
                Jv = [[0.0] * 3 for _ in range(n)]
                columns_one(W, PJ, args[3], args[4], args[5], Q, p, frames[frame], Jw, Jv)
                outs_a.append(Jw)
                outs_b.append(Jv)
    except ValueError:  # math.tan(±inf): the whole-array path gives NaN, as for batches
        if frame is None:
            _, _, Qc, pc = forward(chain, q2)
            return Qc.transpose(2, 0, 1), pc.T
        w, v, _, _ = columns(chain, q2, frame)
        return w, v
    shape_a = (B, 3, 3) if frame is None else (B, n, 3)
    shape_b = (B, 3) if frame is None else (B, n, 3)
    return np.array(outs_a).reshape(shape_a), np.array(outs_b).reshape(shape_b)
