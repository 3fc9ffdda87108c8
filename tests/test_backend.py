"""The backend switch and the compiled kernels (dualkin._backend, dualkin._numba).

The numba kernels compile the formulas of dualkin._kernels that the numpy path evaluates on
whole arrays; here both paths run on the whole accuracy bank of tests/mpref.py (every edge
angle × axis × offset, pure translations, tiny rotations with huge translations, random
screws) and must agree to 1e-15 relative (to the scale 1 + |ρ| of each pose, as the accuracy
tests measure), with the same NaN/valid behaviour.  The kernel tests skip without numba.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator

import numpy as np
import pytest

import dualkin as dk
import mpref
from dualkin import _backend

REL = 1e-15


def test_set_backend_checks_its_argument() -> None:
    with pytest.raises(ValueError, match="'numpy' or 'numba'"):
        dk.set_backend("cuda")  # type: ignore[arg-type]
    assert dk.get_backend() == "numpy"


def test_default_backend_is_numpy_and_small_batches_stay_there() -> None:
    assert dk.get_backend() == "numpy"
    assert not _backend.use_numba(10**9)


def _run(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, **env})


def test_environment_variable_selects_the_backend_lazily() -> None:
    pytest.importorskip("numba")
    r = _run("import sys, dualkin as dk; assert dk.get_backend() == 'numba'; "
             "assert 'numba' not in sys.modules; print('ok')", DUALKIN_BACKEND="numba")
    assert r.returncode == 0 and "ok" in r.stdout, r.stderr


def test_unknown_environment_value_warns_and_uses_numpy() -> None:
    r = _run("import warnings; warnings.simplefilter('always')\n"
             "import dualkin as dk; print(dk.get_backend())", DUALKIN_BACKEND="gpu")
    assert r.returncode == 0 and r.stdout.strip() == "numpy", r.stderr
    assert "DUALKIN_BACKEND" in r.stderr


# ------------------------------------------------------------- the kernels
@pytest.fixture
def numba_backend(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The numba backend for every batch size (the bank is smaller than NUMBA_MIN_BATCH)."""
    pytest.importorskip("numba")
    monkeypatch.setattr(_backend, "NUMBA_MIN_BATCH", 1)
    dk.set_backend("numba")
    try:
        yield
    finally:
        dk.set_backend("numpy")


@pytest.fixture(scope="module")
def bank() -> dk.Displacement:
    cases = mpref.edge_bank() + mpref.random_cases()
    T = np.stack([c.matrix for c in cases])
    return dk.Displacement.from_matrix(T)


def _both(fn, numba_on: bool) -> list[np.ndarray]:
    out = []
    for be in ("numpy", "numba"):
        dk.set_backend(be)  # type: ignore[arg-type]
        out.append([np.array(x) for x in fn()])
    dk.set_backend("numba" if numba_on else "numpy")
    return out


def _agree(a: list[np.ndarray], b: list[np.ndarray], scale: np.ndarray) -> None:
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y))
        s = scale.reshape(scale.shape + (1,) * (x.ndim - scale.ndim))
        err = np.nan_to_num(np.abs(x - y)) / s
        assert float(err.max()) <= REL, float(err.max())


def _scale(R: dk.Displacement) -> np.ndarray:
    return 1.0 + np.nan_to_num(np.linalg.norm(R.translation, axis=-1))


def test_log_exp_on_the_whole_bank(numba_backend: None, bank: dk.Displacement) -> None:
    a, b = _both(lambda: (bank.log().real, bank.log().dual), True)
    _agree(a, b, _scale(bank))
    psi = bank.log()
    a, b = _both(lambda: (dk.Displacement.exp(psi).rotation,
                          dk.Displacement.exp(psi).translation), True)
    _agree(a, b, 1.0 + np.linalg.norm(psi.dual, axis=-1))


def test_log_exp_of_random_poses_and_nan(numba_backend: None) -> None:
    R = dk.Displacement.random(3, 5000, translation_scale=100.0)
    Q = np.array(R.rotation)
    rho = np.array(R.translation)
    Q[7, 1, 1] = np.nan
    rho[9, 0] = np.nan
    R = dk.Displacement._new(Q, rho)
    a, b = _both(lambda: (R.log().real, R.log().dual, R.screw().direction), True)
    _agree(a, b, _scale(R))
    psi = R.log()
    a, b = _both(lambda: (dk.Displacement.exp(psi).rotation,
                          dk.Displacement.exp(psi).translation), True)
    _agree(a, b, 1.0 + np.nan_to_num(np.linalg.norm(psi.dual, axis=-1)))
    big = dk.DualVector(np.array([[0.0, 0, 7.0], [0.0, 0, 2 * np.pi]]), np.ones((2, 3)))
    a, b = _both(lambda: (dk.Displacement.exp(big).rotation,
                          dk.Displacement.exp(big).translation), True)  # α > π
    _agree(a, b, np.full(2, 10.0))


def test_compose_apply_inv_on_the_whole_bank(numba_backend: None,
                                             bank: dk.Displacement) -> None:
    other = bank[::-1]
    p = np.random.default_rng(0).standard_normal(bank.shape + (3,))
    a, b = _both(lambda: ((bank @ other).rotation, (bank @ other).translation,
                          bank.apply(p), bank.inv().rotation, bank.inv().translation), True)
    _agree(a, b, _scale(bank) * _scale(other))


def test_float32_stays_on_numpy(numba_backend: None) -> None:
    R = dk.Displacement.random(0, 10).astype(np.float32)
    assert R.log().real.dtype == np.float32
    assert dk.Displacement.exp(R.log()).rotation.dtype == np.float32


def _fit_cases(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Frames of 3 to 6 markers: 180°, 1e-9 rad, huge noise, gaps, collinear, no markers."""
    tpl = rng.standard_normal((6, 3)) * 40.0
    frames = []
    axis = np.array([0.3, -0.8, 0.52]) / np.linalg.norm([0.3, -0.8, 0.52])
    for ang in (0.0, 1e-9, 1e-4, 1.0, np.pi - 1e-8, np.pi):
        for noise in (0.0, 1e-6, 0.5, 200.0):
            R = dk.Displacement.exp(dk.DualVector(axis * ang, [10.0, -5.0, 3.0]))
            frames.append(R.apply(tpl) + noise * rng.standard_normal(tpl.shape))
    R = dk.Displacement.random(rng, 400, translation_scale=100.0)
    frames += list(R[:, None].apply(tpl) + 0.3 * rng.standard_normal((400, 6, 3)))
    p1 = np.array(frames)
    p1[1::7, 2] = np.nan
    p1[2::11, 3:] = np.nan  # 3 markers left
    p1[3::13, 1:] = np.nan  # too few
    p1[5] = np.nan  # none
    line = np.linspace(0, 1, 6)[:, None] * [1.0, 2.0, 3.0]
    p0 = np.broadcast_to(tpl, p1.shape).copy()
    p0[4] = line  # collinear template
    p1[4] = line + 1.0
    return p0, p1


def test_marker_fit_agrees_frame_by_frame(numba_backend: None,
                                          rng: np.random.Generator) -> None:
    p0, p1 = _fit_cases(rng)
    w = rng.uniform(0.5, 2.0, p0.shape[:-1])
    fits = []
    for be in ("numpy", "numba"):
        dk.set_backend(be)  # type: ignore[arg-type]
        fits.append(dk.fit_displacement(p0, p1, weights=w))
    a, b = fits
    np.testing.assert_array_equal(a.reason, b.reason)
    np.testing.assert_array_equal(a.n_used, b.n_used)
    assert set(np.unique(a.reason)) == {0, 1, 2, 3}
    scale = 1.0 + np.nan_to_num(np.linalg.norm(a.displacement.translation, axis=-1))
    _agree([a.displacement.rotation, a.displacement.translation, a.rms],
           [b.displacement.rotation, b.displacement.translation, b.rms], scale)


def test_double_top_eigenvalue_falls_back_to_the_svd(numba_backend: None) -> None:
    tet = np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])
    p1 = np.broadcast_to(tet * [1.0, 1.0, -1.0], (3, 4, 3))
    fits = []
    for be in ("numpy", "numba"):
        dk.set_backend(be)  # type: ignore[arg-type]
        fits.append(dk.fit_displacement(tet, p1))
    np.testing.assert_array_equal(fits[0].displacement.rotation, fits[1].displacement.rotation)
    assert fits[1].valid.all()


@pytest.mark.parametrize("shape", [(), (1,), (3, 1, 2)], ids=str)
def test_batch_shapes_on_the_kernels(numba_backend: None, shape: tuple[int, ...]) -> None:
    """Every kernel keeps the batch shape and gives numpy's numbers, for () and broadcast
    batches (the marker fit with one template against frames of batch shape (3, 1, 2))."""
    R = dk.Displacement.random(5, shape, translation_scale=10.0)
    B = dk.Displacement.random(6, shape)
    p = np.random.default_rng(1).standard_normal(shape + (3,))
    tpl = np.random.default_rng(2).standard_normal((4, 3))
    frames = R[..., None].apply(tpl)

    def run():
        fit = dk.fit_displacement(tpl, frames)
        return (R.log().real, R.log().dual, dk.Displacement.exp(R.log()).rotation,
                (R @ B).translation, R.apply(p), R.inv().translation,
                fit.displacement.rotation, fit.rms)

    a, b = _both(run, True)
    for x, y in zip(a, b, strict=True):
        assert x.shape[:len(shape)] == shape and x.shape == y.shape
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-13)
