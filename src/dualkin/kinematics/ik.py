"""Inverse kinematics of a :class:`~dualkin.Chain`: batched Levenberg–Marquardt with restarts.

Every target has its own state (configuration, damping, attempt); all advance together, one
FK + Jacobian per iteration for the whole batch.  The residual is r = (log(Q* Qᵀ), p* − p)
(rotation vector in base axes, tip position error), its Jacobian the hybrid one; the step
solves (JᵀWJ + μ I) Δq = JᵀW r with μ = λ ½ rᵀW r (Sugihara's damping) scaled by an adaptive λ
(halved after a step that lowers the error, quadrupled and the step undone otherwise), and
the configuration is projected onto the joint limits after every step, so no iterate ever
leaves them.  A target whose error stops falling (or whose attempt reaches
``max_iterations``) restarts from a fresh random configuration within the limits.  Once the
tolerances are met, up to POLISH_STEPS more steps polish the solution (kept only while the
error falls and the tolerances hold).  Success is decided at the end, independently, from a
fresh FK of the returned q: both errors within their tolerances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _se3
from .._backend import get_backend
from ..errors import ChainError
from .displacement import Displacement

__all__ = ["IKResult", "solve_ik"]

#: An attempt restarts after this many iterations without a 1 % fall of its best error
#: (a local minimum, often against a joint limit: a fresh start is cheaper than creeping).
STALL_ITERATIONS = 4

#: Once a target's tolerances are met, at most this many further steps polish the solution
#: (near it the steps converge quadratically: an error of 1e-5 becomes ~1e-12 in one or two),
#: each kept only if the error falls and both tolerances still hold; polishing stops when a
#: step lowers the squared error by less than POLISH_GAIN.
POLISH_STEPS = 2
POLISH_GAIN = 0.25

#: The least damping factor λ (μ = λ ½ rᵀW r): the polishing steps use it.
LAMBDA_MIN = 1e-6


@dataclass(frozen=True)
class IKResult:
    """Per-target results of :meth:`Chain.ik` (batch shape of the targets).

    Attributes
    ----------
    q : ndarray, shape (..., dof)
        The configuration found (within the limits); the best one tried where it failed.
    success : ndarray of bool, shape (...)
        Both errors of ``q`` (recomputed from its FK) within their tolerances.
    position_error : ndarray, shape (...)
        ‖p(q) − p*‖ (the masked components), in the unit of the URDF (metres).
    rotation_error : ndarray, shape (...)
        The angle of Q* Q(q)ᵀ (of its masked rotation-vector components), radians.
    iterations : ndarray of int, shape (...)
        Iterations used, over all attempts.
    reason : ndarray of str, shape (...)
        "converged", or why not.
    """

    q: np.ndarray
    success: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    iterations: np.ndarray
    reason: np.ndarray
    attempts: np.ndarray

    def summary(self) -> str:
        """One line: how many targets converged, and the largest errors of those.

        Examples
        --------
        >>> import dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0, 1, 0]] * 6, limits=[[-3, 3]] * 6)
        >>> arm.ik(arm.fk([0.1] * 6), seed=0, mask="position").summary()[:29]
        'IK: 1 of 1 targets converged '
        """
        ok = np.asarray(self.success)
        n, k = ok.size, int(np.count_nonzero(ok))
        text = f"IK: {k} of {n} targets converged"
        if k:
            text += (f" (max position error {float(np.max(self.position_error[ok])):.3g}, "
                     f"max rotation error {float(np.max(self.rotation_error[ok])):.3g} rad)")
        return text


def _mask(mask: Any) -> np.ndarray:
    if mask is None or (isinstance(mask, str) and mask == "full"):
        return np.ones(6)
    if isinstance(mask, str):
        table = {"position": [0, 0, 0, 1, 1, 1], "rotation": [1, 1, 1, 0, 0, 0]}
        if mask not in table:
            raise ChainError(f"ik: mask must be 'full', 'position', 'rotation' or 6 weights "
                             f"in (ω, v) order, got {mask!r}")
        return np.array(table[mask], dtype=float)
    w = np.asarray(mask, dtype=float).reshape(-1)
    if w.shape != (6,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.any(w > 0):
        raise ChainError("ik: mask must be 6 non-negative weights in (ω, v) order "
                         "(rotation x, y, z, position x, y, z), not all zero")
    return w


def _check_tol(name: str, v: float) -> float:
    v = float(v)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"ik: {name} must be a finite number > 0, got {v!r}")
    return v


def _sampling_box(limits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where random starts are drawn: the limits, [-π, π] for an unlimited joint, and a
    width of 2π beside the finite side of a one-sided limit ([5, inf]: [5, 5 + 2π])."""
    a, b = limits[:, 0], limits[:, 1]
    fa, fb = np.isfinite(a), np.isfinite(b)
    lo = np.where(fa, a, np.where(fb, b - 2.0 * math.pi, -math.pi))
    hi = np.where(fb, b, np.where(fa, a + 2.0 * math.pi, math.pi))
    return lo, hi


def residual(chain: Any, q: np.ndarray, Qt: np.ndarray, pt: np.ndarray,
             jac: bool) -> tuple[np.ndarray, Any]:
    """r (B, 6) = (log(Q* Qᵀ), p* − p) and, with ``jac``, the hybrid Jacobian (B, 6, n)."""
    if jac:
        from .chain_fk import columns

        w, v, Q, p = columns(chain, q, "hybrid")
        J = np.swapaxes(np.concatenate([w, v], axis=-1), -1, -2)  # (B, 6, n)
    else:
        *_, Q, p = chain._forward(q)
        J = None
    E = Qt @ np.swapaxes(Q, -1, -2)
    omega, *_ = _se3.log_rotation_flat(np.ascontiguousarray(E))
    return np.concatenate([omega, pt - p], axis=-1), J


def solve_ik(chain: Any, target: Any, q0: Any = None, *, position_tol: float = 1e-4,
             rotation_tol: float = 1e-3, limits: bool = True, restarts: int = 50,
             seed: Any = None, mask: Any = None, max_iterations: int = 100) -> IKResult:
    """Configurations q (within the joint limits) with ``chain.fk(q)`` ≈ ``target``.

    Parameters
    ----------
    chain : Chain
    target : Displacement
        Tip poses in the base frame, any batch shape (or an array of 4 × 4 matrices).
    q0 : array_like, shape (..., dof), optional
        First guess (broadcast to the targets); default a random configuration within
        the limits.
    position_tol, rotation_tol : float
        Success needs ‖p − p*‖ ≤ position_tol (metres) and the rotation angle ≤
        rotation_tol (radians).
    limits : bool
        Keep every iterate within the joint limits (default); False ignores them.
    restarts : int
        Fresh random starts (within the limits) after a stalled attempt, per target.
    seed : int or numpy Generator, optional
        Seeds the random starts (reproducible results).
    mask : {"full", "position", "rotation"} or array_like of 6, optional
        Weights of the residual's components in (ω, v) order; "position" ignores the
        orientation (and its error and tolerance).
    max_iterations : int
        Iterations per attempt.

    Returns
    -------
    IKResult

    Examples
    --------
    >>> import numpy as np, dualkin as dk
    >>> arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]], limits=[[-3, 3], [-3, 3]])
    >>> goal = arm.fk([0.4, 0.9])
    >>> sol = arm.ik(goal, mask=[0, 0, 1, 1, 1, 0], seed=1)
    >>> bool(sol.success), sol.reason.item()
    (True, 'converged')
    >>> bool(np.allclose(arm.fk(sol.q).translation, goal.translation, atol=1e-4))
    True
    """
    position_tol = _check_tol("position_tol", position_tol)
    rotation_tol = _check_tol("rotation_tol", rotation_tol)
    if not isinstance(restarts, (int, np.integer)) or restarts < 0:
        raise ValueError(f"ik: restarts must be an integer >= 0, got {restarts!r}")
    if not isinstance(max_iterations, (int, np.integer)) or max_iterations < 1:
        raise ValueError(f"ik: max_iterations must be an integer >= 1, got {max_iterations!r}")
    if not isinstance(target, Displacement):
        try:
            arr = np.asarray(target, dtype=float)
        except (TypeError, ValueError):  # e.g. a list of Displacements
            raise TypeError("ik: target must be a Displacement or an array (..., 4, 4) of "
                            f"matrices, got {type(target).__name__}") from None
        target = Displacement.from_matrix(arr)
    wmask = _mask(mask)
    shape = target.shape
    n = chain.dof
    B = int(np.prod(shape, dtype=np.int64))
    Qt = np.ascontiguousarray(np.asarray(target.rotation, dtype=float).reshape(B, 3, 3))
    pt = np.ascontiguousarray(np.asarray(target.translation, dtype=float).reshape(B, 3))
    lim = chain.limits if limits else np.tile([-np.inf, np.inf], (n, 1))
    lo_s, hi_s = _sampling_box(chain.limits)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    starts = lo_s + (hi_s - lo_s) * rng.random((restarts + 1, B, n))
    if q0 is not None:
        q0a = np.asarray(q0, dtype=float)
        if q0a.ndim == 0 or q0a.shape[-1] != n:
            raise ChainError(f"ik: q0 must have shape (..., {n}), got {q0a.shape}")
        if not np.isfinite(q0a).all():
            at = tuple(int(i) for i in np.argwhere(~np.isfinite(q0a))[0])
            raise ChainError(f"ik: q0 must be finite, got {q0a[at]} at index {at} (joint "
                             f"{chain.joint_names[at[-1]]!r}); leave q0 out for random starts")
        try:
            starts[0] = np.broadcast_to(q0a, (*shape, n)).reshape(B, n)
        except ValueError:
            raise ChainError(f"ik: q0 of shape {q0a.shape} does not broadcast to the "
                             f"targets' {shape}") from None
    np.clip(starts, lim[:, 0], lim[:, 1], out=starts)
    bad = ~(np.all(np.isfinite(Qt.reshape(B, 9)), axis=1) & np.all(np.isfinite(pt), axis=1))
    tol6 = np.array([rotation_tol] * 3 + [position_tol] * 3)
    if get_backend() == "numba":
        from .. import _numba_chain

        q, it, att = _numba_chain.ik(chain, Qt, pt, starts, lim, wmask, tol6, max_iterations,
                                     STALL_ITERATIONS, POLISH_STEPS, POLISH_GAIN, LAMBDA_MIN,
                                     bad)
    else:
        q, it, att = _solve_numpy(chain, Qt, pt, starts, lim, wmask, position_tol,
                                  rotation_tol, max_iterations, bad)
        _polish_numpy(chain, Qt, pt, q, lim, wmask, position_tol, rotation_tol, it, bad)
    # the verdict, from scratch
    q = np.clip(q, lim[:, 0], lim[:, 1])
    r, _ = residual(chain, q, Qt, pt, jac=False)
    _, _, pos, rot, ok = _errors(r, wmask, position_tol, rotation_tol)
    success = ok & ~bad
    reason = np.where(success, "converged", np.where(
        bad, "target has non-finite entries",
        f"not converged in {restarts + 1} attempts within the limits: best error above "
        "the tolerances (target out of reach, or at a joint limit)"))
    q[bad] = np.nan
    pos[bad] = np.nan
    rot[bad] = np.nan
    out = [q.reshape(*shape, n), success.reshape(shape), pos.reshape(shape),
           rot.reshape(shape), it.reshape(shape), reason.reshape(shape), att.reshape(shape)]
    for a in out:
        a.setflags(write=False)
    return IKResult(*out)


def _solve_numpy(chain: Any, Qt: np.ndarray, pt: np.ndarray, starts: np.ndarray,
                 lim: np.ndarray, wmask: np.ndarray, position_tol: float, rotation_tol: float,
                 max_iterations: int, bad: np.ndarray) -> tuple[np.ndarray, ...]:
    R1, B, n = starts.shape
    q = starts[0].copy()
    best_q = q.copy()
    best_cost = np.full(B, np.inf)
    lam = np.ones(B)
    attempt = np.zeros(B, dtype=np.int64)
    it_total = np.zeros(B, dtype=np.int64)
    it_attempt = np.zeros(B, dtype=np.int64)
    att_best = np.full(B, np.inf)  # best cost of the current attempt
    stall = np.zeros(B, dtype=np.int64)
    prev_q = q.copy()
    prev_cost = np.full(B, np.inf)
    prev_J = np.zeros((B, 6, n))
    prev_r = np.zeros((B, 6))
    done = bad.copy()
    sw = np.sqrt(wmask)
    eye = np.eye(n)
    while True:
        act = np.flatnonzero(~done)
        if act.size == 0:
            break
        qa = q[act]
        r, J = residual(chain, qa, Qt[act], pt[act], jac=True)
        rw, cost, _, _, ok = _errors(r, wmask, position_tol, rotation_tol)
        it_total[act] += 1
        it_attempt[act] += 1
        better = cost < best_cost[act]
        best_cost[act[better]] = cost[better]
        best_q[act[better]] = qa[better]
        done[act[ok]] = True
        best_q[act[ok]] = qa[ok]
        # a step that raised the error is undone (the damping grows)
        worse = (cost > prev_cost[act]) & ~ok
        improved = ~worse & ~ok
        lam[act[improved]] = np.maximum(lam[act[improved]] * 0.5, LAMBDA_MIN)
        lam[act[worse]] *= 4.0
        wa = act[worse]
        q[wa] = prev_q[wa]
        cost = np.where(worse, prev_cost[act], cost)
        prog = cost < 0.99 * att_best[act]
        att_best[act[prog]] = cost[prog]
        stall[act] = np.where(prog, 0, stall[act] + 1)
        # keep the last accepted point's residual and Jacobian (an undone step returns there)
        keep = act[~worse]
        prev_q[keep] = qa[~worse]
        prev_cost[keep] = cost[~worse]
        prev_J[keep] = J[~worse]
        prev_r[keep] = rw[~worse]
        # restarts
        over = ~ok & ((stall[act] >= STALL_ITERATIONS) | (it_attempt[act] >= max_iterations)
                      | (lam[act] > 1e8))
        ro = act[over]
        attempt[ro] += 1
        finished = ro[attempt[ro] >= R1]
        done[finished] = True
        fresh = ro[attempt[ro] < R1]
        if fresh.size:
            q[fresh] = starts[attempt[fresh], fresh]
            prev_cost[fresh] = np.inf
            att_best[fresh] = np.inf
            stall[fresh] = 0
            it_attempt[fresh] = 0
            lam[fresh] = 1.0
        step = ~ok & ~over
        sa = act[step]
        if sa.size == 0:
            continue
        q[sa] = _step(prev_J[sa] * sw[None, :, None], prev_r[sa], lam[sa] * cost[step] + 1e-12,
                      q[sa], lim, eye)
    return best_q, it_total, np.minimum(attempt + 1, R1)


def _errors(r: np.ndarray, wmask: np.ndarray, position_tol: float, rotation_tol: float
            ) -> tuple[np.ndarray, ...]:
    """Of residuals r (B, 6): √W r, the cost ½ rᵀW r, the position and rotation errors of
    the unmasked rows, and whether both are within their tolerances (the numba kernel's
    ``_errors``, batched)."""
    rw = r * np.sqrt(wmask)
    cost = 0.5 * np.sum(rw * rw, axis=1)
    pos = np.sqrt(np.sum((r[:, 3:] * (wmask[3:] > 0)) ** 2, axis=1))
    rot = np.sqrt(np.sum((r[:, :3] * (wmask[:3] > 0)) ** 2, axis=1))
    return rw, cost, pos, rot, (pos <= position_tol) & (rot <= rotation_tol)


def _step(Jw: np.ndarray, rs: np.ndarray, mu: np.ndarray, qs: np.ndarray, lim: np.ndarray,
          eye: np.ndarray) -> np.ndarray:
    """The damped step from qs (B, n), projected onto the limits: (JᵀWJ + μ I) Δq = JᵀW r
    with Jw = √W J (B, 6, n) and rs = √W r (B, 6)."""
    A = np.swapaxes(Jw, -1, -2) @ Jw + mu[:, None, None] * eye
    g = np.einsum("bki,bk->bi", Jw, rs)
    dq = np.linalg.solve(A, g[..., None])[..., 0]
    # joints at a limit that the step pushes out of are held (an active set), the
    # others solve again without them: a clipped full step would creep along the limit
    held = ((qs <= lim[:, 0]) & (dq < 0)) | ((qs >= lim[:, 1]) & (dq > 0))
    hr = np.flatnonzero(np.any(held, axis=1))
    if hr.size:
        free = ~held[hr]
        Jf = Jw[hr] * free[:, None, :]
        A2 = np.swapaxes(Jf, -1, -2) @ Jf + mu[hr, None, None] * eye
        g2 = np.einsum("bki,bk->bi", Jf, rs[hr])
        dq[hr] = np.linalg.solve(A2, g2[..., None])[..., 0] * free
    return np.clip(qs + dq, lim[:, 0], lim[:, 1])


def _polish_numpy(chain: Any, Qt: np.ndarray, pt: np.ndarray, q: np.ndarray, lim: np.ndarray,
                  wmask: np.ndarray, position_tol: float, rotation_tol: float,
                  it_total: np.ndarray, bad: np.ndarray) -> None:
    """POLISH_STEPS further steps (λ = LAMBDA_MIN) from each solution within the tolerances,
    in place on q and it_total: each kept if the error falls and both tolerances hold, the
    next taken only if it fell by POLISH_GAIN (as the numba kernel does, target by target)."""
    sw = np.sqrt(wmask)
    eye = np.eye(q.shape[1])
    act = np.flatnonzero(~bad)
    if not act.size:
        return
    r, J = residual(chain, q[act], Qt[act], pt[act], jac=True)
    _, cost, _, _, ok = _errors(r, wmask, position_tol, rotation_tol)
    act, r, J, cost = act[ok], r[ok], J[ok], cost[ok]
    for _ in range(POLISH_STEPS):
        if not act.size:
            return
        qn = _step(J * sw[None, :, None], r * sw, LAMBDA_MIN * cost + 1e-12, q[act], lim, eye)
        r, J = residual(chain, qn, Qt[act], pt[act], jac=True)
        it_total[act] += 1
        _, c2, _, _, ok = _errors(r, wmask, position_tol, rotation_tol)
        keep = ok & (c2 < cost)
        q[act[keep]] = qn[keep]
        go = keep & (c2 < POLISH_GAIN * cost)
        act, r, J, cost = act[go], r[go], J[go], c2[go]
