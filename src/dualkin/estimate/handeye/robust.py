"""Outliers (``robust=True``): a screw-invariant screen, a least-median search and
iterative trimming of the loop residuals."""

from __future__ import annotations

import numpy as np

from ... import _so3
from .closed_form import _closed_form
from .fit import _solve
from .model import _CHI2_6_999, _GROUPS, _loop, _Problem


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
    RA = p.RG[j].mT @ p.RG[i]
    RB = p.RC[j] @ p.RC[i].mT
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
