"""The maximum-likelihood fit: Gauss–Newton on (X, Z) with variance components (Helmert).

Each station loop is weighted by its own first-order covariance (the weights depend on X and
Z and are recomputed each iteration); noise levels not given are estimated from the
residuals by variance-component estimation, which holds the degrees-of-freedom correction.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._pose import left_update
from .model import (
    DEGENERACY_TOL,
    _components,
    _floors,
    _initial_variances,
    _jacobian,
    _loop,
    _Problem,
    _scales,
)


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
    redundancy: float = 0.0
    vce_cov: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    serial: tuple[int, float] | None = None
    blocks: tuple[np.ndarray, float] | None = None


def _information(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray,
                 tZ: np.ndarray, var: np.ndarray, weights: np.ndarray | None) -> np.ndarray:
    """Σ Jᵢᵀ Σᵢ⁻¹ Jᵢ at (X, Z) for the variances ``var`` (unscaled coordinates)."""
    _, aux = _loop(p, RX, tX, RZ, tZ)
    S = np.einsum("k,knij->nij", var, _components(p, aux))
    W = np.linalg.inv(S)
    if weights is not None:
        W = W * np.asarray(weights, dtype=np.float64)[:, None, None]
    J = _jacobian(p, aux, tZ)
    return (J.mT @ W @ J).sum(axis=0)


def _state_update(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray, tZ: np.ndarray,
                  dx: np.ndarray) -> tuple[np.ndarray, ...]:
    RX, tX = left_update(RX, tX, dx[:6])
    if p.tied:
        return RX, tX, RX, tX
    RZ, tZ = left_update(RZ, tZ, dx[6:])
    return RX, tX, RZ, tZ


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
            JW = J.mT @ W
            H = proj @ (JW @ J).sum(axis=0) @ proj
            lam, U = np.linalg.eigh(H)
        WJ = JW.mT
        keep = lam > DEGENERACY_TOL * max(float(lam[-1]), 1e-300)
        Ui = U[:, keep]
        Hinv = (Ui / lam[keep]) @ Ui.T
        B = WJ @ Hinv @ JW                                # W J H⁻¹ Jᵀ W per station
        Wr = np.einsum("nij,nj->ni", W, r)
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
        JW = J.mT @ W
        H = proj @ (JW @ J).sum(axis=0) @ proj
        g = proj @ np.einsum("nij,nj->i", JW, r)
        lam, U = np.linalg.eigh(H)
        keep = lam > DEGENERACY_TOL * max(float(lam[-1]), 1e-300)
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
    H = (J.mT @ W @ J).sum(axis=0)
    rank = n_par - (0 if null is None else len(null))
    red = float(6 * np.count_nonzero(w_st > 0) - rank)
    return _Fit(RX, tX, RZ, tZ, var, H, r, chi2, it,
                red, vce_cov)
