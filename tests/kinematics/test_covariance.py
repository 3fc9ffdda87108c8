"""Pose covariances (left perturbations A = exp(ξ) Â, ξ = (ω, v)): Monte Carlo, pytransform3d,
exactness of the inverse, and input checks."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk
from dualkin.kinematics.covariance import (
    _G,
    _ad_sandwich_mean,
    _ad_sandwich_mean_generators,
    _ad_square_mean,
)

#: Monte Carlo samples in the tests (the benchmark uses 1e5); the sampling error of a
#: covariance entry is about √(2/n) ≈ 1 %, well inside the 4 % criterion.
N_MC = 20_000


def random_cov(rng: np.random.Generator, sigma: float) -> np.ndarray:
    L = np.eye(6) + 0.3 * rng.standard_normal((6, 6))
    S = L @ L.T
    d = np.sqrt(np.diag(S))
    return sigma**2 * S / np.outer(d, d)


def sample(rng: np.random.Generator, S: np.ndarray, n: int) -> dk.Displacement:
    return dk.Displacement.from_exp_coords(rng.multivariate_normal(np.zeros(6), S, n))


def mc_cov(X: dk.Displacement) -> np.ndarray:
    """Second moment of the left perturbations log(X_i) (their mean is O(σ²), negligible)."""
    x = X.as_exp_coords()
    return x.T @ x / x.shape[0]


def rel_error(S: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """(relative Frobenius error, worst relative error on the diagonal)."""
    return (
        float(np.linalg.norm(S - ref) / np.linalg.norm(ref)),
        float(np.max(np.abs(np.diag(S) / np.diag(ref) - 1))),
    )


class TestMonteCarlo:
    def test_compose_within_4_percent(self, rng: np.random.Generator) -> None:
        A = dk.Displacement.random(rng, (), translation_scale=1.0)
        B = dk.Displacement.random(rng, (), translation_scale=1.0)
        SA, SB = random_cov(rng, 0.02), random_cov(rng, 0.02)
        AB, S = dk.kinematics.compose_covariance(A, SA, B, SB)
        assert AB.allclose(A @ B, rtol=0, atol=0)
        X = (sample(rng, SA, N_MC) @ A) @ (sample(rng, SB, N_MC) @ B) @ AB.inv()
        fro, diag = rel_error(S, mc_cov(X))
        assert fro < 0.04 and diag < 0.04
        _, S2 = dk.kinematics.compose_covariance(A, SA, B, SB, second_order=True)
        fro2, diag2 = rel_error(S2, mc_cov(X))
        assert fro2 < 0.04 and diag2 < 0.04

    def test_invert_within_4_percent(self, rng: np.random.Generator) -> None:
        A = dk.Displacement.random(rng, (), translation_scale=2.0)
        SA = random_cov(rng, 0.02)
        Ai, S = dk.kinematics.invert_covariance(A, SA)
        assert Ai == A.inv()
        X = (sample(rng, SA, N_MC) @ A).inv() @ A  # the left perturbation of the inverse
        fro, diag = rel_error(S, mc_cov(X))
        assert fro < 0.04 and diag < 0.04

    def test_second_order_helps_with_large_noise(self, rng: np.random.Generator) -> None:
        """σ = 0.3 rad with a 2 m lever arm: first order is off, Barfoot–Furgale's terms fix it."""
        A = dk.Displacement.from_rotation_translation(np.eye(3), [2.0, 0.0, 0.0])
        B = dk.Displacement.from_rotation_translation(np.eye(3), [0.0, 2.0, 0.0])
        SA = SB = np.diag([0.3**2] * 3 + [0.05**2] * 3)
        X = (sample(rng, SA, N_MC) @ A) @ (sample(rng, SB, N_MC) @ B) @ (A @ B).inv()
        ref = mc_cov(X)
        _, S1 = dk.kinematics.compose_covariance(A, SA, B, SB)
        _, S2 = dk.kinematics.compose_covariance(A, SA, B, SB, second_order=True)
        e1, e2 = rel_error(S1, ref), rel_error(S2, ref)
        assert e2[0] < 0.5 * e1[0] and e2[1] < 0.5 * e1[1]
        assert e2[0] < 0.04

    def test_expected_ad_square(self, rng: np.random.Generator) -> None:
        S = random_cov(rng, 0.5)
        x = rng.multivariate_normal(np.zeros(6), S, 40_000)
        ad = np.einsum("nk,kab->nab", x, _G)
        mc = (ad @ ad).mean(axis=0)
        assert np.abs(_ad_square_mean(S) - mc).max() < 0.03 * np.abs(mc).max()
        M = random_cov(rng, 1.0)
        mc2 = np.einsum("nab,bc,ndc->ad", ad, M, ad, optimize=True) / x.shape[0]
        assert np.abs(_ad_sandwich_mean(S, M) - mc2).max() < 0.03 * np.abs(mc2).max()


def test_sandwich_closed_form_equals_generators(rng: np.random.Generator) -> None:
    S1 = np.stack([random_cov(rng, 1.0) for _ in range(4)])
    S2 = rng.standard_normal((4, 6, 6))  # any matrix, not only covariances
    assert np.allclose(
        _ad_sandwich_mean(S1, S2), _ad_sandwich_mean_generators(S1, S2), rtol=0, atol=1e-14
    )
    ad2 = np.einsum("kl,kab,lbc->ac", S1[0], _G, _G)  # E[ad(ξ)²] = Σ S_kl G_k G_l
    assert np.allclose(_ad_square_mean(S1[0]), ad2, rtol=0, atol=1e-15)


class TestPeers:
    def test_second_order_equals_pytransform3d(self, rng: np.random.Generator) -> None:
        pu = pytest.importorskip("pytransform3d.uncertainty")
        for _ in range(5):
            A = dk.Displacement.random(rng, (), translation_scale=2.0)
            B = dk.Displacement.random(rng, (), translation_scale=2.0)
            SA, SB = random_cov(rng, 0.1), random_cov(rng, 0.05)
            AB, S = dk.kinematics.compose_covariance(A, SA, B, SB, second_order=True)
            # pytransform3d: concat(A2B, B2C) = B2C @ A2B, both "globally uncertain"
            mean, ref = pu.concat_globally_uncertain_transforms(
                B.as_matrix(), SB, A.as_matrix(), SA
            )
            assert np.abs(AB.as_matrix() - mean).max() < 1e-14
            assert np.abs(S - ref).max() < 1e-14 * np.abs(ref).max()

    def test_invert_equals_pytransform3d(self, rng: np.random.Generator) -> None:
        pu = pytest.importorskip("pytransform3d.uncertainty")
        A = dk.Displacement.random(rng, (), translation_scale=2.0)
        SA = random_cov(rng, 0.1)
        Ai, S = dk.kinematics.invert_covariance(A, SA)
        mean, ref = pu.invert_uncertain_transform(A.as_matrix(), SA)
        assert np.abs(Ai.as_matrix() - mean).max() < 1e-14
        assert np.abs(S - ref).max() < 1e-14 * np.abs(ref).max()

    def test_first_order_is_the_adjoint(self, rng: np.random.Generator) -> None:
        A = dk.Displacement.random(rng, (), translation_scale=2.0)
        B = dk.Displacement.random(rng, ())
        SA, SB = random_cov(rng, 0.1), random_cov(rng, 0.1)
        Ad = A.as_adjoint_matrix()
        _, S = dk.kinematics.compose_covariance(A, SA, B, SB)
        assert np.allclose(S, SA + Ad @ SB @ Ad.T, rtol=1e-13, atol=0)


class TestAlgebra:
    def test_invert_twice(self, rng: np.random.Generator) -> None:
        A = dk.Displacement.random(rng, (), translation_scale=3.0)
        SA = random_cov(rng, 0.1)
        Ai, Si = dk.kinematics.invert_covariance(A, SA)
        A2, S2 = dk.kinematics.invert_covariance(Ai, Si)
        assert A2.allclose(A, rtol=0, atol=1e-14)
        assert np.allclose(S2, SA, rtol=1e-10, atol=1e-16)

    def test_first_order_is_associative(self, rng: np.random.Generator) -> None:
        P = [dk.Displacement.random(rng, (), translation_scale=1.0) for _ in range(3)]
        S = [random_cov(rng, 0.05) for _ in range(3)]
        ab, s_ab = dk.kinematics.compose_covariance(P[0], S[0], P[1], S[1])
        left = dk.kinematics.compose_covariance(ab, s_ab, P[2], S[2])
        bc, s_bc = dk.kinematics.compose_covariance(P[1], S[1], P[2], S[2])
        right = dk.kinematics.compose_covariance(P[0], S[0], bc, s_bc)
        assert left[0].allclose(right[0], rtol=0, atol=1e-14)
        assert np.allclose(left[1], right[1], rtol=1e-12, atol=1e-18)

    def test_identity_and_zero(self, rng: np.random.Generator) -> None:
        A = dk.Displacement.random(rng, ())
        SA = random_cov(rng, 0.1)
        _, S = dk.kinematics.compose_covariance(
            A, SA, dk.Displacement.identity(), np.zeros((6, 6)), second_order=True
        )
        assert np.allclose(S, SA, rtol=1e-14, atol=0)
        _, S = dk.kinematics.compose_covariance(dk.Displacement.identity(), np.zeros((6, 6)), A, SA)
        assert np.allclose(S, SA, rtol=1e-14, atol=0)

    def test_outputs_symmetric_psd(self, rng: np.random.Generator) -> None:
        A = dk.Displacement.random(rng, (), translation_scale=5.0)
        B = dk.Displacement.random(rng, (), translation_scale=5.0)
        for so in (False, True):
            _, S = dk.kinematics.compose_covariance(
                A, random_cov(rng, 0.3), B, random_cov(rng, 0.3), second_order=so
            )
            assert np.array_equal(S, S.T)
            assert np.linalg.eigvalsh(S).min() > 0

    @pytest.mark.parametrize("shape", [(), (1,), (3, 1, 2)], ids=str)
    def test_batches(self, rng: np.random.Generator, shape: tuple[int, ...]) -> None:
        A = dk.Displacement.random(rng, shape, translation_scale=2.0)
        B = dk.Displacement.random(rng, (), translation_scale=2.0)
        SA = np.broadcast_to(random_cov(rng, 0.1), (*shape, 6, 6))
        SB = random_cov(rng, 0.1)
        for so in (False, True):
            AB, S = dk.kinematics.compose_covariance(A, SA, B, SB, second_order=so)
            assert AB.shape == shape and S.shape == (*shape, 6, 6)
            flatA = A.reshape(-1)
            for i in range(flatA.size):
                _, Si = dk.kinematics.compose_covariance(
                    flatA[i], SA.reshape(-1, 6, 6)[i], B, SB, second_order=so
                )
                assert np.allclose(S.reshape(-1, 6, 6)[i], Si, rtol=1e-13, atol=1e-18)
        Ai, Si = dk.kinematics.invert_covariance(A, SA)
        assert Ai.shape == shape and Si.shape == (*shape, 6, 6)
        # one pose, many covariances: the pose is broadcast
        AB, S = dk.kinematics.compose_covariance(B, np.broadcast_to(SB, (4, 6, 6)), B, SB)
        assert AB.shape == (4,) and S.shape == (4, 6, 6)


class TestBadInput:
    def test_bad_covariances(self, rng: np.random.Generator) -> None:
        A = dk.Displacement.random(rng, ())
        good = random_cov(rng, 0.1)
        asym = good.copy()
        asym[0, 1] += 1e-3
        nonpsd = np.diag([1.0, 1.0, 1.0, 1.0, 1.0, -1e-3])
        nan = good.copy()
        nan[2, 2] = np.nan
        for bad, match in (
            (np.eye(3), "shape"),
            (asym, "symmetric"),
            (nonpsd, "positive semi-definite"),
            (nan, "finite"),
        ):
            with pytest.raises(ValueError, match=match):
                dk.kinematics.compose_covariance(A, bad, A, good)
            with pytest.raises(ValueError, match=match):
                dk.kinematics.invert_covariance(A, bad)

    def test_bad_poses(self) -> None:
        with pytest.raises(TypeError, match="Displacement"):
            dk.kinematics.compose_covariance(np.eye(4), np.eye(6), dk.Displacement.identity(),
                                             np.eye(6))
        with pytest.raises(TypeError, match="Displacement"):
            dk.kinematics.invert_covariance(np.eye(4), np.eye(6))


def test_worked_example_in_the_docs() -> None:
    """docs/se3-calculus.md: the camera-on-a-robot example runs and its Monte Carlo checks pass."""
    import doctest
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "docs" / "se3-calculus.md"
    result = doctest.testfile(str(path), module_relative=False,
                              optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert result.attempted > 20 and result.failed == 0
