"""The kernels of ``dualkin._kernels``: singular factors, the per-pose SE(3) exp/log, eigenvalues.

The per-pose exp and log (``se3_exp_entries``, ``se3_log_entries``) are the library's one
formula for one pose: the numpy batch path (``dualkin._se3``) evaluates the same formula
functions on whole arrays and the numba backend compiles these very functions.  They are
tested here against 50-digit mpmath on the edge-case bank of tests/mpref.py (angles 0, 1e-12,
1e-8, the series thresholds, π − 1e-8, exactly π; pure translations; tiny rotations with huge
translations; random screws), and the batch paths against them.
"""

from __future__ import annotations

import functools

import mpmath
import numpy as np
import pytest

import mpref
from dualkin import _kernels as K
from dualkin import _se3

#: The accuracy bound of the oracle tests: max-abs error ≤ TOL · (1 + ‖ρ‖).
TOL = 1e-14
EPS = float(np.finfo(np.float64).eps)


def test_float32_singular_factors_are_accurate_to_float32():
    """The cancelling closed forms switch to their series over a wider range in float32."""
    x = np.linspace(1e-3, 1.5, 400)
    for f in (K.sinc3, K.log_coeff, K.cosc):
        r64 = f(x)
        r32 = f(x.astype(np.float32))
        assert r32.dtype == np.float32
        assert np.max(np.abs(r32 - r64) / np.abs(r64)) < 2e-6, f.__name__


@pytest.mark.parametrize("f, closed, series, threshold", [
    (K.sinc, K.sinc_closed, K.sinc_series, K.SMALL),
    (K.cosc, K.cosc_closed, K.cosc_series, K.SMALL),
    (K.sinc3, K.sinc3_closed, K.sinc3_series, K.SMALL_CANCEL),
    (K.log_coeff, K.log_coeff_closed, K.log_coeff_series, K.SMALL_CANCEL),
])
def test_each_factor_is_its_closed_form_above_and_its_series_below(f, closed, series,
                                                                   threshold) -> None:
    """One formula: the array factor is exactly the named closed form / series pair."""
    x = np.array([1e-9, 0.5 * threshold, 0.999 * threshold, threshold, 0.3, 1.7, 3.0])
    got = f(x)
    want = np.where(x < threshold, series(x * x), closed(x))
    assert np.array_equal(got, want)


# ------------------------------------------------------------- the per-pose exp and log
@functools.lru_cache(maxsize=1)
def bank() -> tuple[mpref.Case, ...]:
    return tuple(mpref.edge_bank() + mpref.random_cases(30))


NAMES = [c.name for c in bank()]


def case(name: str) -> mpref.Case:
    return {c.name: c for c in bank()}[name]


@functools.cache
def refs(name: str) -> list[mpref.RefLog]:
    c = case(name)
    return mpref.reference_logs(c.Q, c.rho)


def _log_entries(c: mpref.Case, f=K.se3_log_entries) -> np.ndarray:
    return np.array(f(*c.Q.ravel().tolist(), *c.rho.tolist()))


@pytest.mark.parametrize("name", NAMES)
def test_per_pose_log_against_mpmath(name: str) -> None:
    c = case(name)
    got = _log_entries(c)
    assert np.all(np.isfinite(got))
    assert all(type(x) is float for x in K.se3_log_entries(*c.Q.ravel().tolist(),
                                                           *c.rho.tolist()))
    err = min(float(np.max(np.abs(got[:6] - r.psi))) for r in refs(name)) / c.scale
    assert err <= TOL, f"{name}: |ψ − ψ_ref|/(1+|ρ|) = {err:.3g}"
    # ω = αu to a few ulp relative (a tiny rotation is not rounded away)
    rel = min(float(np.max(np.abs(got[:3] - r.psi[:3]))) / r.alpha if r.alpha > 0
              else float(np.max(np.abs(got[:3]))) for r in refs(name))
    assert rel <= 16 * EPS, f"{name}: relative error of ω = {rel:.3g}"
    assert abs(got[6] - refs(name)[0].alpha) <= 4 * EPS * max(1.0, got[6])


@pytest.mark.parametrize("name", NAMES)
def test_per_pose_exp_against_mpmath(name: str) -> None:
    c = case(name)
    for r in refs(name):
        e = K.se3_exp_entries(*r.psi.tolist())
        T = np.eye(4)
        T[:3, :3] = np.reshape(e[:9], (3, 3))
        T[:3, 3] = e[9:]
        err = float(np.max(np.abs(T - mpref.reference_exp(r.psi)))) / c.scale
        assert err <= TOL, f"{name}: |exp ψ − exp_ref ψ|/(1+|ρ|) = {err:.3g}"
        Q = K.so3_exp_pose(r.psi[:3])
        assert np.array_equal(Q, T[:3, :3])  # the rotation part is the same formula


def test_batch_path_equals_the_per_pose_formula_on_the_bank() -> None:
    """The numpy batch path evaluates the same formulas: equal to rounding (1e-15 relative)."""
    cases = bank()
    Q = np.stack([c.Q for c in cases])
    rho = np.stack([c.rho for c in cases])
    scale = np.array([c.scale for c in cases])
    w, v, alpha = _se3.log(Q, rho)
    per = np.array([_log_entries(c) for c in cases])
    assert np.max(np.abs(w - per[:, :3]) / scale[:, None]) <= 1e-15
    assert np.max(np.abs(v - per[:, 3:6]) / scale[:, None]) <= 1e-15
    assert np.max(np.abs(alpha - per[:, 6])) <= 1e-15
    Qe, re = _se3.exp(w, v)
    pe = np.array([K.se3_exp_entries(*x, *y) for x, y in zip(w.tolist(), v.tolist(),
                                                              strict=True)])
    assert np.max(np.abs(Qe.reshape(-1, 9) - pe[:, :9])) <= 1e-15
    assert np.max(np.abs(re - pe[:, 9:]) / scale[:, None]) <= 1e-15


def test_pose_wrappers() -> None:
    """se3_exp_pose / se3_log_pose: the array form of the per-pose formulas (for one pose)."""
    w, v = np.array([0.3, -0.2, 1.1]), np.array([1.0, 2.0, 3.0])
    Q, t = K.se3_exp_pose(w, v)
    assert Q.shape == (3, 3) and t.shape == (3,)
    w2, v2, a = K.se3_log_pose(Q, t)
    assert np.allclose(w2, w, atol=1e-15) and np.allclose(v2, v, atol=1e-14)
    assert a == pytest.approx(np.linalg.norm(w), abs=1e-15)
    wr, ar = K.so3_log_pose(Q)
    assert np.array_equal(wr, w2) and ar == a
    assert np.all(np.isnan(K.se3_log_pose(np.full((3, 3), np.nan), t)[0]))


def test_compiled_per_pose_formulas_equal_the_plain_ones() -> None:
    """The numba backend compiles these very functions: same results to rounding."""
    pytest.importorskip("numba")
    from dualkin import _numba

    for c in bank():
        plain = _log_entries(c)
        compiled = _log_entries(c, _numba._se3_log)
        assert np.max(np.abs(plain - compiled)) <= 1e-15 * c.scale, c.name
        psi = plain[:6].tolist()
        assert np.max(np.abs(np.subtract(K.se3_exp_entries(*psi), _numba._se3_exp(*psi)))
                      ) <= 1e-15 * c.scale, c.name


# ----------------------------------------------------------------- 3×3 eigenvalues
def _ill_conditioned(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Symmetric PSD 3×3 with eigenvalue pairs close at the top or the bottom (thin rods, discs)."""
    out = []
    for t in range(n):
        lam = np.sort(10.0 ** rng.uniform(-12, 0, 3))[::-1]
        lam[0] = 1.0
        if t % 3 == 0:  # a thin rod: the two small eigenvalues nearly equal
            lam[2] = lam[1] * (1 + 1e-9 * rng.standard_normal())
        elif t % 3 == 1:  # a disc: the two large ones nearly equal
            lam[1] = 1.0 - 1e-9 * abs(rng.standard_normal())
        U = np.linalg.qr(rng.standard_normal((3, 3)))[0]
        C = (U * lam) @ U.T
        out.append(0.5 * (C + C.T))
    return out + [np.diag([1.0, 1.0, 0.0]), np.diag([1.0, 0.0, 0.0]), np.diag([2.0, 1.0, 1.0]),
                  np.diag([1.0, 1.0, 1e-300])]


def _sym_args(C: np.ndarray) -> list[float]:
    return [C[0, 0], C[1, 1], C[2, 2], C[0, 1], C[0, 2], C[1, 2]]


def test_sym3_top_eigenvalues_to_eps_of_the_largest(rng: np.random.Generator) -> None:
    """Both top eigenvalues to a few eps · λ₁ (was 7e-9 · λ₁ for λ₂), scalar and array forms."""
    mpmath.mp.dps = 40
    mats = _ill_conditioned(rng, 150)
    got = K.sym3_top_eigenvalues(*np.array([_sym_args(C) for C in mats]).T)
    worst = 0.0
    for i, C in enumerate(mats):
        ev = sorted(mpmath.eigsy(mpmath.matrix(C.tolist()))[0], reverse=True)
        one = K.sym3_top_eigenvalues(*_sym_args(C))
        for k in (1, 2):
            assert float(one[k]) == got[k][i]
            worst = max(worst, abs(float(got[k][i] - ev[k - 1])) / float(ev[0]))
        np_ev = np.linalg.eigh(C)[0]
        assert abs(got[2][i] - np_ev[1]) <= 8 * EPS * np_ev[2]
    assert worst <= 4 * EPS, worst


@pytest.mark.parametrize("scale", [2.0, 0.0])
def test_sym3_isotropic_gives_the_mean(scale: float) -> None:
    """q = 0 (C = p I, or all markers at one point): l1 = l2 = p, in both forms."""
    with np.errstate(invalid="ignore", divide="ignore"):
        one = K.sym3_top_eigenvalues(*_sym_args(scale * np.eye(3)))
        arr = K.sym3_top_eigenvalues(*(np.array([x]) for x in _sym_args(scale * np.eye(3))))
    assert [float(x) for x in one] == [scale] * 3
    assert [float(x[0]) for x in arr] == [scale] * 3


def test_rotation_newton_step_solves_its_system(rng: np.random.Generator) -> None:
    """(tr B I − B) δ = g with B = sym M, against numpy.linalg.solve."""
    for _ in range(20):
        M = rng.standard_normal((3, 3)) + 3 * np.eye(3)
        g = rng.standard_normal(3)
        B = 0.5 * (M + M.T)
        want = np.linalg.solve(np.trace(B) * np.eye(3) - B, g)
        got = np.array(K.rotation_newton_step(*M.ravel().tolist(), *g.tolist()))
        assert np.allclose(got, want, rtol=1e-12, atol=1e-12)


# ------------------------------------------------ small batches: the per-pose path
@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_small_batches_equal_the_whole_array_path(backend: str,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """One pose, and batches below SMALL_BATCH, take the per-pose path: log, exp, compose,
    apply and inv equal the whole-array path's results on the bank to rounding."""
    import dualkin as dk
    from dualkin import _backend

    if backend == "numba":
        pytest.importorskip("numba")
        monkeypatch.setattr(_backend, "NUMBA_MIN_BATCH", 10**9)  # big batches: numpy
        dk.set_backend("numba")
    try:
        cases = bank()
        assert len(cases) > _backend.SMALL_BATCH
        big = dk.Displacement.from_rotation_translation(np.stack([c.Q for c in cases]),
                                                        np.stack([c.rho for c in cases]))
        other = big[::-1]
        scale = np.array([c.scale for c in cases])
        psi = big.log()
        E = dk.Displacement.exp(psi)
        C, I = big @ other, big.inv()
        p = np.random.default_rng(0).standard_normal((len(cases), 3))
        P = big.apply(p)
        for k in range(len(cases)):
            for one, ob in ((big[k], other[k]), (big[k:k + 1], other[k:k + 1])):
                s = scale[k]
                lg = one.log()
                assert np.max(np.abs(lg.real - psi.real[k])) <= 1e-15 * s
                assert np.max(np.abs(lg.dual - psi.dual[k])) <= 1e-15 * s
                e = dk.Displacement.exp(psi[k] if one.ndim == 0 else psi[k:k + 1])
                assert np.max(np.abs(e.as_matrix() - E[k].as_matrix())) <= 1e-15 * s
                # np.matmul's 3×3 products may round differently for one matrix and many
                assert np.max(np.abs(np.squeeze((one @ ob).as_matrix()) - C[k].as_matrix())
                              ) <= 4 * EPS * (s + scale[::-1][k])
                np.testing.assert_array_equal(np.squeeze(one.inv().as_matrix()),
                                              I[k].as_matrix())
                pk = p[k] if one.ndim == 0 else p[k:k + 1]
                np.testing.assert_array_equal(np.squeeze(one.apply(pk)), P[k])
    finally:
        dk.set_backend("numpy")
