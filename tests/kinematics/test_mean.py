"""Means of displacements: the bi-invariant mean is stationary and bi-equivariant; the
chordal rotation equals scipy's Rotation.mean; weights, NaN poses and errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

import dualkin as dk
from dualkin.kinematics import sclerp
from strategies import batch_shapes, seeds


def cluster(
    rng: np.random.Generator, n: int | tuple[int, ...], spread: float, tscale: float = 1.0
) -> dk.Displacement:
    shape = (n,) if isinstance(n, int) else n
    c = dk.Displacement.random(rng, (), translation_scale=2.0)
    psi = dk.DualVector(
        spread * rng.standard_normal((*shape, 3)), tscale * rng.standard_normal((*shape, 3))
    )
    return c @ dk.Displacement.exp(psi)


def residual(m: dk.Displacement, R: dk.Displacement, w: np.ndarray | None = None) -> float:
    psi = (m.inv() @ R).log()
    w = (np.ones(R.shape) if w is None else np.broadcast_to(w, R.shape)).reshape(-1)
    wr = w @ psi.real.reshape(-1, 3) / w.sum()
    wd = w @ psi.dual.reshape(-1, 3) / w.sum()
    return float(max(np.abs(wr).max(), np.abs(wd).max()))


class TestBiInvariant:
    @pytest.mark.parametrize("spread", [1e-3, 0.2, 0.6])
    def test_stationary(self, rng: np.random.Generator, spread: float) -> None:
        R = cluster(rng, 300, spread)
        w = rng.uniform(0.0, 3.0, 300)
        for weights in (None, w):
            m = R.mean(weights)
            assert m.shape == ()
            assert residual(m, R, weights) < 1e-10

    @pytest.mark.parametrize("spread", [0.05, 0.5])
    def test_equivariant(self, rng: np.random.Generator, spread: float) -> None:
        R = cluster(rng, 100, spread)
        w = rng.uniform(0.0, 1.0, 100)
        m = R.mean(w)
        for _ in range(3):
            A = dk.Displacement.random(rng, (), translation_scale=5.0)
            B = dk.Displacement.random(rng, (), translation_scale=5.0)
            assert np.abs((A @ R @ B).mean(w).as_matrix() - (A @ m @ B).as_matrix()).max() < 1e-10
            assert np.abs((A @ R).mean(w).as_matrix() - (A @ m).as_matrix()).max() < 1e-10
            assert np.abs((R @ B).mean(w).as_matrix() - (m @ B).as_matrix()).max() < 1e-10
        # and the inverse: mean(R⁻¹) = mean(R)⁻¹
        assert np.abs(R.inv().mean(w).as_matrix() - m.inv().as_matrix()).max() < 1e-10

    @pytest.mark.parametrize("n", [5, 30, 300])
    def test_widely_spread_data_reach_a_stationary_point(
        self, rng: np.random.Generator, n: int
    ) -> None:
        """Uniformly random rotations (no uniqueness guarantee): descent steps, then Newton."""
        R = dk.Displacement.random(rng, n, translation_scale=2.0)
        m = R.mean()
        assert residual(m, R) < 1e-10
        A = dk.Displacement.random(rng, (), translation_scale=2.0)
        B = dk.Displacement.random(rng, (), translation_scale=2.0)
        assert np.abs((A @ R @ B).mean().as_matrix() - (A @ m @ B).as_matrix()).max() < 1e-10

    def test_two_poses_give_the_screw_midpoint(self, rng: np.random.Generator) -> None:
        R0 = dk.Displacement.random(rng, (), translation_scale=3.0)
        step = dk.DualVector([0.4, -1.2, 2.0], [1.0, 3.0, -2.0])  # a 2.4 rad screw
        R = R0 @ dk.Displacement.exp(step * np.array([0.0, 1.0]))
        assert R.mean().allclose(sclerp(R[0], R[1], 0.5), rtol=0, atol=1e-12)
        # weights (1, 3): the point 3/4 along the screw
        assert R.mean([1.0, 3.0]).allclose(sclerp(R[0], R[1], 0.75), rtol=0, atol=1e-12)

    def test_poses_on_one_screw(self) -> None:
        xi = dk.DualVector([0.1, 0.5, -0.2], [1.0, 0.0, 2.0])
        t = np.array([0.0, 0.3, 0.4, 1.7, 2.2])
        w = np.array([1.0, 2.0, 0.5, 1.0, 3.0])
        R = dk.Displacement.exp(xi * t)
        assert R.mean(w).allclose(
            dk.Displacement.exp(xi * float(w @ t / w.sum())), rtol=0, atol=1e-13
        )

    def test_against_pytransform3d_frechet_mean(self, rng: np.random.Generator) -> None:
        pu = pytest.importorskip("pytransform3d.uncertainty")
        ptr = pytest.importorskip("pytransform3d.trajectories")
        pt = pytest.importorskip("pytransform3d.transformations")
        R = cluster(rng, 50, 0.3)
        mean, _ = pu.frechet_mean(
            R.as_matrix(),
            np.eye(4),
            ptr.transforms_from_exponential_coordinates,
            ptr.exponential_coordinates_from_transforms,
            pt.invert_transform,
            pt.concat,
            ptr.concat_one_to_many,
            n_iter=200,
        )
        assert np.abs(R.mean().as_matrix() - mean).max() < 1e-10

    def test_identical_and_single(self, rng: np.random.Generator) -> None:
        A = dk.Displacement.random(rng, ())
        assert A.broadcast_to(7).mean().allclose(A, rtol=0, atol=1e-14)
        assert A.mean().allclose(A, rtol=0, atol=1e-15)
        assert A.mean(method="chordal").allclose(A, rtol=0, atol=1e-15)

    def test_large_translations_and_pure_rotations(self, rng: np.random.Generator) -> None:
        R = cluster(rng, 100, 0.2, tscale=1e3)
        assert residual(R.mean(), R) < 1e-10 * 1e3
        Q = dk.Displacement.exp(dk.DualVector(0.3 * rng.standard_normal((40, 3))))  # no translation
        m = Q.mean()
        assert np.array_equal(m.translation, np.zeros(3)) or np.abs(m.translation).max() < 1e-15
        assert residual(m, Q) < 1e-12

    @given(batch_shapes, seeds)
    def test_over_batch_shapes(self, shape: tuple[int, ...], seed: int) -> None:
        rng = np.random.default_rng(seed)
        R = cluster(rng, shape, 0.3)
        m = R.mean()
        assert m.shape == ()
        assert m.allclose(R.reshape(-1).mean(), rtol=0, atol=1e-14)

    def test_float32(self, rng: np.random.Generator) -> None:
        R = cluster(rng, 20, 0.3).astype(np.float32)
        m = R.mean()
        assert m.dtype == np.float32
        assert m.astype(np.float64).allclose(R.astype(np.float64).mean(), rtol=0, atol=1e-6)


class TestChordal:
    def test_equals_scipy(self, rng: np.random.Generator) -> None:
        sst = pytest.importorskip("scipy.spatial.transform")
        Rotation = sst.Rotation

        for spread in (0.1, 1.0, 3.0):
            R = cluster(rng, 200, spread)
            w = rng.uniform(0.0, 2.0, 200)
            for weights in (None, w):
                m = R.mean(weights, method="chordal")
                ref = Rotation.from_matrix(R.rotation).mean(weights).as_matrix()
                assert np.abs(m.rotation - ref).max() < 1e-10
                ww = np.ones(200) if weights is None else weights
                assert np.allclose(m.translation, ww @ R.translation / ww.sum(), rtol=0, atol=1e-14)

    def test_uniformly_random_rotations(self, rng: np.random.Generator) -> None:
        sst = pytest.importorskip("scipy.spatial.transform")
        Rotation = sst.Rotation

        R = dk.Displacement.random(rng, 500)
        ref = Rotation.from_matrix(R.rotation).mean().as_matrix()
        assert np.abs(R.mean(method="chordal").rotation - ref).max() < 1e-10

    def test_left_equivariant(self, rng: np.random.Generator) -> None:
        R = cluster(rng, 50, 0.8)
        A = dk.Displacement.random(rng, (), translation_scale=3.0)
        assert (
            (A @ R)
            .mean(method="chordal")
            .allclose(A @ R.mean(method="chordal"), rtol=0, atol=1e-12)
        )

    def test_not_unique(self) -> None:
        half = dk.Displacement.from_rotation_translation(np.diag([-1.0, -1.0, 1.0]), np.zeros(3))
        R = dk.Displacement._new(np.stack([np.eye(3), half.rotation]), np.zeros((2, 3)))
        with pytest.raises(ValueError, match="not unique"):
            R.mean(method="chordal")
        with pytest.raises(ValueError, match="not unique"):
            R.mean()  # its starting point


class TestWeightsAndData:
    def test_zero_weights_drop_elements(self, rng: np.random.Generator) -> None:
        R = cluster(rng, 30, 0.4)
        w = rng.uniform(0.5, 1.0, 30)
        w[::3] = 0.0
        for method in ("bi-invariant", "chordal"):
            got = R.mean(w, method=method)
            keep = w > 0
            want = R[keep].mean(w[keep], method=method)
            assert got.allclose(want, rtol=0, atol=1e-14)

    def test_weights_scale_free(self, rng: np.random.Generator) -> None:
        R = cluster(rng, 30, 0.4)
        w = rng.uniform(0.5, 1.0, 30)
        assert R.mean(w).allclose(R.mean(1e3 * w), rtol=0, atol=1e-13)

    def test_broadcast_weights(self, rng: np.random.Generator) -> None:
        R = cluster(rng, (4, 3), 0.4)
        w = np.array([1.0, 2.0, 0.5])
        assert R.mean(w).allclose(R.mean(np.broadcast_to(w, (4, 3))), rtol=0, atol=0)

    def test_nan_poses_are_skipped(self, rng: np.random.Generator) -> None:
        R = cluster(rng, 10, 0.4)
        Q = np.array(R.rotation)
        rho = np.array(R.translation)
        Q[3] = np.nan
        rho[7, 1] = np.nan
        Rn = dk.Displacement._new(Q, rho)
        keep = np.ones(10, bool)
        keep[[3, 7]] = False
        for method in ("bi-invariant", "chordal"):
            assert Rn.mean(method=method).allclose(R[keep].mean(method=method), rtol=0, atol=1e-14)
        all_nan = dk.Displacement._new(np.full((2, 3, 3), np.nan), np.zeros((2, 3)))
        with pytest.raises(ValueError, match="no pose"):
            all_nan.mean()

    @pytest.mark.parametrize(
        "bad,match",
        [
            ([1.0, -1.0, 1.0], ">= 0"),
            ([1.0, np.nan, 1.0], "finite"),
            ([1.0, 1.0], "broadcast"),
            ([0.0, 0.0, 0.0], "no pose"),
        ],
    )
    def test_bad_weights(self, rng: np.random.Generator, bad: list[float], match: str) -> None:
        R = cluster(rng, 3, 0.1)
        with pytest.raises(ValueError, match=match):
            R.mean(bad)

    def test_bad_method(self, rng: np.random.Generator) -> None:
        with pytest.raises(ValueError, match="method"):
            cluster(rng, 3, 0.1).mean(method="karcher")

    def test_not_converged_is_an_error(
        self, rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch
    ) -> None:
        from dualkin.kinematics import mean as mean_module

        monkeypatch.setattr(mean_module, "_MAX_ITER", 1)
        R = cluster(rng, 50, 0.5)
        with pytest.raises(dk.errors.NotConvergedError, match="did not converge"):
            R.mean()
