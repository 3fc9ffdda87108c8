"""Covariances of (X, Z): the inverse information, widened for estimated noise levels,
or from the stations' serial correlation (autocorrelation, block dispersion)."""

from __future__ import annotations

import numpy as np

from ... import _kernels as K
from .fit import _Fit, _information
from .model import _GROUPS, DEGENERACY_TOL, _components, _jacobian, _loop, _Problem, _scales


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
    JW = J.mT @ W
    g = np.einsum("nij,nj->ni", JW, r[inl]) @ P
    Hn = JW @ J
    cg = np.concatenate([np.zeros((1, p.n_par)), np.cumsum(g, axis=0)])
    cH = np.concatenate([np.zeros((1, p.n_par, p.n_par)), np.cumsum(Hn, axis=0)])

    def rank_solve(H: np.ndarray, v: np.ndarray) -> tuple[float, int]:
        lam, V = np.linalg.eigh(P @ H @ P)
        keep = lam > DEGENERACY_TOL * max(float(lam[-1]), 1e-300)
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


def _translation_cov(C6: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Covariance of the translation vector t of exp(ξ)(R, t): δt = v − t̃ ω (first order)."""
    A = np.concatenate([-K.skew(t), np.eye(3)], axis=1)
    return A @ C6 @ A.T


def _covariance(p: _Problem, fit: _Fit, estimate: np.ndarray, weights: np.ndarray | None,
                null: np.ndarray | None, d: np.ndarray, *, model_only: bool = False
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The covariance of (X, Z) (n_par, n_par) at the fit, the noise model's covariance, and
    the directions (scaled coordinates, columns) the stations carry no information on.

    ``null``: unit rows (scaled coordinates) of the directions fixed to a reference (zero
    variance by design); ``d``: the scales of :func:`~.model._scales`.  The covariance is
    the model's (the inverse information on the determined subspace) widened for estimated
    noise levels, or for stations in sequence the autocorrelation sandwich or the block
    dispersion (which also set ``fit.serial`` and ``fit.blocks``).  ``model_only``: the
    model's covariance alone (for a closed form, whose fit is not the likelihood's optimum).
    """
    # covariance on the determined subspace (scaled coordinates for conditioning), widened
    # for the uncertainty of estimated noise levels
    P = np.eye(p.n_par) if null is None else np.eye(p.n_par) - null.T @ null

    def det_pinv(H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Ht = d[:, None] * H * d[None, :]
        lam, V = np.linalg.eigh(P @ Ht @ P)
        top = max(float(lam[-1]), 1e-300)
        keep = lam > DEGENERACY_TOL * top
        if null is not None:  # the constraint directions are zero by design: not "singular"
            keep &= np.abs(V.T @ null.T).max(axis=1, initial=0.0) < 0.5
        sing = V[:, (lam <= DEGENERACY_TOL * top)]
        if null is not None and sing.size:
            sing = sing[:, np.abs(sing.T @ null.T).max(axis=1) < 0.5]
        Ct = (V[:, keep] / lam[keep]) @ V[:, keep].T
        return d[:, None] * Ct * d[None, :], sing

    cov, sing = det_pinv(fit.H)
    cov_model = cov
    if model_only:
        return cov, cov_model, sing
    widen = _widening(fit, estimate)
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
    return cov, cov_model, sing
