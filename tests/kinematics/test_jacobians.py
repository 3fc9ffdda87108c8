"""SE(3) Jacobians as dual tensors, checked against finite differences of exp, against
Barfoot & Furgale's closed-form 6×6 Jacobians (the manif/Sophus (v, ω) ordering, written
here independently), pytransform3d, and against mpmath for the new singular factors."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import dualkin as dk
from dualkin import _dseries as DS
from dualkin.kinematics.jacobians import body_acceleration_term
from strategies import BATCH_SHAPES, arrays, batch_shapes, dual_tensors, seeds

SWAP = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])


# --------------------------------------------------------------- references
def hat(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def so3_left(phi: np.ndarray) -> np.ndarray:
    """The SO(3) left Jacobian in closed form (angles > 1e-2 only)."""
    th = np.linalg.norm(phi)
    P = hat(phi)
    return np.eye(3) + (1 - np.cos(th)) / th**2 * P + (th - np.sin(th)) / th**3 * P @ P


def barfoot_Q(rho: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Barfoot & Furgale (2014), eq. 102: the off-diagonal block of the SE(3) left Jacobian."""
    th = np.linalg.norm(phi)
    r, p = hat(rho), hat(phi)
    c1 = (th - np.sin(th)) / th**3
    c2 = (th**2 + 2 * np.cos(th) - 2) / (2 * th**4)
    c3 = (2 * th - 3 * np.sin(th) + th * np.cos(th)) / (2 * th**5)
    return (
        0.5 * r
        + c1 * (p @ r + r @ p + p @ r @ p)
        + c2 * (p @ p @ r + r @ p @ p - 3 * p @ r @ p)
        + c3 * (p @ r @ p @ p + p @ p @ r @ p)
    )


def barfoot_left(xi_vw: np.ndarray) -> np.ndarray:
    """The 6×6 left Jacobian on (v, ω) (manif/Sophus/Barfoot order): [[J, Q], [0, J]]."""
    rho, phi = xi_vw[:3], xi_vw[3:]
    J = so3_left(phi)
    return np.block([[J, barfoot_Q(rho, phi)], [np.zeros((3, 3)), J]])


def barfoot_left_inv(xi_vw: np.ndarray) -> np.ndarray:
    rho, phi = xi_vw[:3], xi_vw[3:]
    Ji = np.linalg.inv(so3_left(phi))
    return np.block([[Ji, -Ji @ barfoot_Q(rho, phi) @ Ji], [np.zeros((3, 3)), Ji]])


def ad(x: np.ndarray) -> np.ndarray:
    """ad of (ω, v): [[ω̃, 0], [ṽ, ω̃]]."""
    out = np.zeros((6, 6))
    out[:3, :3] = out[3:, 3:] = hat(x[:3])
    out[3:, :3] = hat(x[3:])
    return out


def series_left(x: np.ndarray, terms: int = 60) -> np.ndarray:
    """Σ adⁿ/(n+1)! (for small angles, where the series converges fast)."""
    A = ad(x)
    out, term = np.eye(6), np.eye(6)
    for n in range(1, terms):
        term = term @ A / (n + 1)
        out = out + term
    return out


def coords(psi: dk.DualVector) -> np.ndarray:
    return np.concatenate([psi.real, psi.dual], axis=-1)


def random_psi(
    rng: np.random.Generator, n: int, angle: float | np.ndarray, vscale: float = 1.0
) -> dk.DualVector:
    u = rng.standard_normal((n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    a = np.asarray(angle, dtype=float)
    return dk.DualVector(u * (a[:, None] if a.ndim else a), vscale * rng.standard_normal((n, 3)))


def fd_jacobian(psi: dk.DualVector, side: str, h: float = 1e-6) -> np.ndarray:
    """Central differences of log(exp(ψ ± hδ) exp(ψ)⁻¹) (left) or log(exp(ψ)⁻¹ exp(ψ ± hδ))."""
    R = dk.Displacement.exp(psi)
    Ri = R.inv()
    out = np.zeros(psi.shape + (6, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        d = dk.DualVector(
            np.broadcast_to(e[:3], psi.real.shape), np.broadcast_to(e[3:], psi.dual.shape)
        )
        if side == "left":
            lp, lm = (
                (dk.Displacement.exp(psi + d) @ Ri).log(),
                (dk.Displacement.exp(psi - d) @ Ri).log(),
            )
        else:
            lp, lm = (
                (Ri @ dk.Displacement.exp(psi + d)).log(),
                (Ri @ dk.Displacement.exp(psi - d)).log(),
            )
        out[..., :, k] = (coords(lp) - coords(lm)) / (2 * h)
    return out


ANGLES = ["random", 1e-9, np.pi - 1e-6]


# ------------------------------------------------------ finite differences
class TestFiniteDifferences:
    @pytest.mark.parametrize("angle", ANGLES, ids=str)
    def test_left_jacobian(self, rng: np.random.Generator, angle: object) -> None:
        a = rng.uniform(0, np.pi, 30) if angle == "random" else angle
        psi = random_psi(rng, 30, a)  # type: ignore[arg-type]
        J = dk.kinematics.left_jacobian(psi).as_block_matrix()
        assert np.abs(J - fd_jacobian(psi, "left")).max() < 1e-8

    @pytest.mark.parametrize("angle", ANGLES, ids=str)
    def test_right_jacobian(self, rng: np.random.Generator, angle: object) -> None:
        a = rng.uniform(0, np.pi, 30) if angle == "random" else angle
        psi = random_psi(rng, 30, a)  # type: ignore[arg-type]
        J = dk.kinematics.right_jacobian(psi).as_block_matrix()
        assert np.abs(J - fd_jacobian(psi, "right")).max() < 1e-8

    @pytest.mark.parametrize("angle", ANGLES, ids=str)
    def test_inverse_jacobians(self, rng: np.random.Generator, angle: object) -> None:
        """log(exp(δ) exp(ψ)) = ψ + J_l⁻¹ δ: the derivative of log, by differences of log."""
        a = rng.uniform(0, np.pi - 0.05, 20) if angle == "random" else angle
        psi = random_psi(rng, 20, a)  # type: ignore[arg-type]
        R = dk.Displacement.exp(psi)
        h = 1e-7 if angle == np.pi - 1e-6 else 1e-6  # steps must not cross π, where log jumps
        for side, fn in (("left", dk.kinematics.left_jacobian_inv),
                         ("right", dk.kinematics.right_jacobian_inv)):
            Ji = fn(psi).as_block_matrix()
            for k in range(6):
                e = np.zeros((20, 6))
                e[:, k] = h
                dp = dk.Displacement.from_exp_coords(e)
                dm = dk.Displacement.from_exp_coords(-e)
                if side == "left":
                    lp, lm = (dp @ R).log(), (dm @ R).log()
                else:
                    lp, lm = (R @ dp).log(), (R @ dm).log()
                col = (coords(lp) - coords(lm)) / (2 * h)
                assert np.abs(Ji[:, :, k] - col).max() < 1e-6, (side, k)

    def test_pure_translation_and_identity(self) -> None:
        psi = dk.DualVector([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [[1.0, -2.0, 0.5], [0.0, 0.0, 0.0]])
        J = dk.kinematics.left_jacobian(psi).as_block_matrix()
        assert np.abs(J - fd_jacobian(psi, "left")).max() < 1e-8
        assert np.array_equal(J[1], np.eye(6))
        # ω = 0: J_l = I + ½ ad ψ exactly (every higher power of ad ψ vanishes)
        assert np.abs(J[0] - (np.eye(6) + 0.5 * ad(coords(psi)[0]))).max() < 1e-16


# --------------------------------------------------------- closed forms
class TestAgainstPeers:
    def test_barfoot_reordered(self, rng: np.random.Generator) -> None:
        """The 6×6 Jacobians of manif/Sophus/Barfoot act on (v, ω): P J P with P the block swap."""
        psi = random_psi(rng, 200, rng.uniform(0.05, np.pi - 1e-6, 200), vscale=3.0)
        Jl = dk.kinematics.left_jacobian(psi).as_block_matrix()
        Jli = dk.kinematics.left_jacobian_inv(psi).as_block_matrix()
        Jr = dk.kinematics.right_jacobian(psi).as_block_matrix()
        Jri = dk.kinematics.right_jacobian_inv(psi).as_block_matrix()
        for i in range(200):
            xvw = np.concatenate([psi.dual[i], psi.real[i]])
            ref = barfoot_left(xvw)
            scale = 1.0 + np.abs(ref).max()
            assert np.abs(SWAP @ Jl[i] @ SWAP - ref).max() < 1e-12 * scale
            assert np.abs(SWAP @ Jr[i] @ SWAP - barfoot_left(-xvw)).max() < 1e-12 * scale
            ref_i = barfoot_left_inv(xvw)
            scale_i = 1.0 + np.abs(ref_i).max()
            assert np.abs(SWAP @ Jli[i] @ SWAP - ref_i).max() < 1e-12 * scale_i
            assert np.abs(SWAP @ Jri[i] @ SWAP - barfoot_left_inv(-xvw)).max() < 1e-12 * scale_i

    @pytest.mark.parametrize("angle", [1e-12, 1e-8, 1e-5, 1e-3, 0.01])
    def test_small_angles_against_series(self, rng: np.random.Generator, angle: float) -> None:
        psi = random_psi(rng, 20, angle, vscale=2.0)
        J = dk.kinematics.left_jacobian(psi).as_block_matrix()
        Jr = dk.kinematics.right_jacobian(psi).as_block_matrix()
        for i in range(20):
            x = coords(psi[i])
            assert np.abs(J[i] - series_left(x)).max() < 1e-14
            assert np.abs(Jr[i] - series_left(-x)).max() < 1e-14

    def test_pytransform3d(self, rng: np.random.Generator) -> None:
        pt = pytest.importorskip("pytransform3d.transformations")
        angles = np.concatenate(
            [rng.uniform(0, np.pi, 40), [0.0, 1e-12, 1e-8, np.pi - 1e-8, np.pi]]
        )
        psi = random_psi(rng, angles.size, angles)
        J = dk.kinematics.left_jacobian(psi).as_block_matrix()
        Ji = dk.kinematics.left_jacobian_inv(psi).as_block_matrix()
        for i in range(angles.size):
            x = coords(psi[i])  # pytransform3d's exponential coordinates are (ω, v) too
            assert np.abs(J[i] - pt.left_jacobian_SE3(x)).max() < 1e-12
            assert np.abs(Ji[i] - pt.left_jacobian_SE3_inv(x)).max() < 1e-12 * (
                1 + np.abs(Ji[i]).max()
            )


# --------------------------------------------------------------- identities
class TestIdentities:
    @pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-8, 1e-4, 0.5, 2.0, np.pi - 1e-8, np.pi])
    def test_inverse_times_jacobian(self, rng: np.random.Generator, angle: float) -> None:
        psi = random_psi(rng, 50, angle, vscale=10.0)
        eye = np.eye(6)
        for J, Ji in (
            (dk.kinematics.left_jacobian(psi), dk.kinematics.left_jacobian_inv(psi)),
            (dk.kinematics.right_jacobian(psi), dk.kinematics.right_jacobian_inv(psi)),
        ):
            P = (Ji @ J).as_block_matrix()
            scale = np.abs(Ji.as_block_matrix()).max(axis=(-2, -1)) * np.abs(
                J.as_block_matrix()
            ).max(axis=(-2, -1))
            assert np.all(np.abs(P - eye).max(axis=(-2, -1)) < 1e-12 * np.maximum(scale, 1.0))
            assert np.abs((J @ Ji).as_block_matrix() - eye).max() < 1e-12 * max(1.0, scale.max())

    def test_inverse_to_1e12_at_unit_scale(self, rng: np.random.Generator) -> None:
        psi = random_psi(rng, 1000, rng.uniform(0, np.pi, 1000))
        P = (dk.kinematics.left_jacobian_inv(psi)
             @ dk.kinematics.left_jacobian(psi)).as_block_matrix()
        assert np.abs(P - np.eye(6)).max() < 1e-12

    def test_structure(self, rng: np.random.Generator) -> None:
        psi = random_psi(rng, 40, rng.uniform(0, np.pi, 40))
        R = dk.Displacement.exp(psi)
        Jl, Jr = dk.kinematics.left_jacobian(psi), dk.kinematics.right_jacobian(psi)
        assert (Jl @ psi).allclose(psi, rtol=0, atol=1e-14)  # J ψ = ψ
        assert (dk.kinematics.left_jacobian_inv(psi) @ psi).allclose(psi, rtol=0, atol=1e-14)
        assert np.allclose(
            np.einsum("nij,nj->ni", Jl.real, psi.dual), R.translation, rtol=0, atol=1e-14
        )  # ρ = V v
        assert (R @ Jr).allclose(Jl, rtol=0, atol=1e-14)  # J_l = Ad_R J_r
        # J_l(ψ) = J_l(−ψ)ᵀ as dual tensors (each part transposed) = J_r(ψ)ᵀ
        assert Jl.T.allclose(Jr, rtol=0, atol=1e-15)

    @given(batch_shapes, seeds)
    def test_batches(self, shape: tuple[int, ...], seed: int) -> None:
        rng = np.random.default_rng(seed)
        x = rng.standard_normal((*shape, 6))
        psi = dk.DualVector(x[..., :3], x[..., 3:])
        for fn in (
            dk.kinematics.left_jacobian,
            dk.kinematics.right_jacobian,
            dk.kinematics.left_jacobian_inv,
            dk.kinematics.right_jacobian_inv,
        ):
            J = fn(psi)
            assert J.shape == shape
            assert fn(x).allclose(J, rtol=0, atol=0)  # (..., 6) coordinates give the same
            flat = fn(psi.reshape(-1))
            assert np.array_equal(J.reshape(-1).real, flat.real)
            for i in range(flat.shape[0]):
                one = fn(psi.reshape(-1)[i])
                assert np.allclose(flat[i].real, one.real, rtol=0, atol=1e-15)
                assert np.allclose(flat[i].dual, one.dual, rtol=0, atol=1e-15)

    def test_rotation_vector_input(self) -> None:
        w = np.array([0.1, 0.2, 0.3])
        J = dk.kinematics.left_jacobian(w)
        assert np.array_equal(J.dual, np.zeros((3, 3)))
        assert np.allclose(J.real, so3_left(w), rtol=0, atol=1e-15)

    def test_bad_input(self) -> None:
        with pytest.raises(ValueError, match=r"\(\.\.\., 6\)"):
            dk.kinematics.left_jacobian(np.zeros(5))
        with pytest.raises(TypeError):
            dk.kinematics.right_jacobian("abc")

    def test_float32(self) -> None:
        psi = dk.DualVector(
            np.array([0.3, 0.1, -2.0], np.float32), np.array([1.0, 0.0, 2.0], np.float32)
        )
        J = dk.kinematics.left_jacobian(psi)
        assert J.dtype == np.float32
        ref = dk.kinematics.left_jacobian(psi.astype(np.float64)).as_block_matrix()
        assert np.abs(J.as_block_matrix() - ref).max() < 1e-6


# ------------------------------------------------------------ block matrix
class TestBlockMatrix:
    @given(batch_shapes, st.data())
    def test_homomorphism(self, shape: tuple[int, ...], data: st.DataObject) -> None:
        T = data.draw(
            dual_tensors(shape, real=arrays((*shape, 3, 3), 1.0), dual=arrays((*shape, 3, 3), 1.0))
        )
        S = data.draw(
            dual_tensors(shape, real=arrays((*shape, 3, 3), 1.0), dual=arrays((*shape, 3, 3), 1.0))
        )
        MT, MS = T.as_block_matrix(), S.as_block_matrix()
        assert MT.shape == (*shape, 6, 6)
        assert np.allclose((T @ S).as_block_matrix(), MT @ MS, rtol=1e-12, atol=1e-12)
        x = data.draw(arrays((*shape, 6), 1.0))
        y = T @ dk.DualVector(x[..., :3], x[..., 3:])
        assert np.allclose(
            np.concatenate([y.real, y.dual], -1),
            np.einsum("...ij,...j->...i", MT, x),
            rtol=1e-12,
            atol=1e-12,
        )

    def test_displacement_is_adjoint(self, rng: np.random.Generator) -> None:
        R = dk.Displacement.random(rng, (4, 2))
        assert np.array_equal(R.as_block_matrix(), R.as_adjoint_matrix())

    def test_inverse(self, rng: np.random.Generator) -> None:
        T = dk.DualTensor(
            np.eye(3) + 0.3 * rng.standard_normal((5, 3, 3)), rng.standard_normal((5, 3, 3))
        )
        assert np.allclose(
            T.inv().as_block_matrix(), np.linalg.inv(T.as_block_matrix()), atol=1e-12
        )

    def test_spin_is_ad(self, rng: np.random.Generator) -> None:
        x = rng.standard_normal(6)
        assert np.array_equal(dk.dual.spin(dk.DualVector(x[:3], x[3:])).as_block_matrix(), ad(x))


# ---------------------------------------------------- body acceleration term
def test_body_acceleration_term_by_differences(rng: np.random.Generator) -> None:
    """d/dt[J_r(p) ṗ] = J_r(p) p̈ + N(p, ṗ) along cubic curves p(t) (checks the D² factors)."""

    def p_of(c: np.ndarray, t: float) -> dk.DualVector:
        x = c[1] * t + c[2] * t**2 + c[3] * t**3
        return dk.DualVector(x[:, :3], x[:, 3:])

    def pd_of(c: np.ndarray, t: float) -> dk.DualVector:
        x = c[1] + 2 * c[2] * t + 3 * c[3] * t**2
        return dk.DualVector(x[:, :3], x[:, 3:])

    def body(c: np.ndarray, t: float) -> np.ndarray:
        return coords(dk.kinematics.right_jacobian(p_of(c, t)) @ pd_of(c, t))

    for scale in (1e-6, 1e-2, 0.5, 1.5):
        c = scale * rng.standard_normal((4, 40, 6))  # p(t) = c1 t + c2 t² + c3 t³ at t = 1

        h = 1e-5
        fd = (body(c, 1 + h) - body(c, 1 - h)) / (2 * h)
        x2 = 2 * c[2] + 6 * c[3]
        got = coords(
            dk.kinematics.right_jacobian(p_of(c, 1.0)) @ dk.DualVector(x2[:, :3], x2[:, 3:])
            + body_acceleration_term(p_of(c, 1.0), pd_of(c, 1.0))
        )
        assert np.abs(got - fd).max() < 1e-8 * max(1.0, np.abs(fd).max())


# -------------------------------------------------------------- kernels
def _mp_even(name: str, order: int, x: float) -> float:
    """D^order f(x) in 40-digit mpmath, D f = f′(x)/x, by differentiating g(y) = f(√y)."""
    mpmath.mp.dps = 40
    f = {
        "sinc": lambda t: mpmath.sin(t) / t,
        "cosc": lambda t: (1 - mpmath.cos(t)) / t**2,
        "sinc3": lambda t: (t - mpmath.sin(t)) / t**3,
        "log_coeff": lambda t: (1 - (t / 2) * mpmath.cot(t / 2)) / t**2,
    }[name]
    y = mpmath.mpf(x) ** 2
    g = lambda s: f(mpmath.sqrt(s))  # noqa: E731
    return float(2**order * mpmath.diff(g, y, order))


@pytest.mark.parametrize(
    "name,order,fn",
    [
        ("sinc", 1, DS.sinc_d1),
        ("cosc", 1, DS.cosc_d1),
        ("cosc", 2, DS.cosc_d2),
        ("sinc3", 1, DS.sinc3_d1),
        ("sinc3", 2, DS.sinc3_d2),
        ("log_coeff", 1, DS.log_coeff_d1),
    ],
)
def test_d_factors_against_mpmath(name: str, order: int, fn: object) -> None:
    xs = np.array([0.05, 0.3, 1.0, 1.99, 2.01, 2.49, 2.51, 3.0, np.pi - 1e-8, np.pi])
    got = fn(xs)  # type: ignore[operator]
    want = np.array([_mp_even(name, order, float(x)) for x in xs])
    assert np.all(np.abs(got - want) <= 5e-14 * np.abs(want))
    # series at 0 and tiny angles: the Taylor constant
    c0 = {
        ("sinc", 1): -1 / 3,
        ("cosc", 1): -1 / 12,
        ("cosc", 2): 1 / 90,
        ("sinc3", 1): -1 / 60,
        ("sinc3", 2): 1 / 630,
        ("log_coeff", 1): 1 / 360,
    }[(name, order)]
    tiny = fn(np.array([0.0, 1e-12, 1e-8]))  # type: ignore[operator]
    assert np.allclose(tiny, c0, rtol=1e-14, atol=0)
    f32 = fn(xs.astype(np.float32))  # type: ignore[operator]
    assert f32.dtype == np.float32
    assert np.all(np.abs(f32 - want) <= 2e-6 * np.abs(want))


def test_arc_ratio_factors() -> None:
    mpmath.mp.dps = 40
    xs = np.array([1e-10, 1e-4, 0.3, 0.49, 0.51, 1.0, 2.0, 3.0])
    for x, a, b in zip(xs, DS.arc_ratio(xs), DS.arc_ratio_dcos(xs), strict=True):
        t = mpmath.mpf(float(x))
        wa = t / mpmath.sin(t)
        wb = (t * mpmath.cos(t) - mpmath.sin(t)) / mpmath.sin(t) ** 3
        assert abs(a - float(wa)) <= 1e-15 * abs(float(wa))
        assert abs(b - float(wb)) <= 1e-14 * abs(float(wb))
    assert DS.arc_ratio(np.array(0.0)) == 1.0
    assert DS.arc_ratio_dcos(np.array(0.0)) == pytest.approx(-1 / 3, rel=1e-15)


@pytest.mark.parametrize("shape", BATCH_SHAPES, ids=str)
def test_derivatives_use_public_jacobian(shape: tuple[int, ...]) -> None:
    """The smoothed twist of a constant-twist motion is exact (the fit's J_l c′ term)."""
    xi = dk.DualVector([0.2, -0.4, 1.0], [0.3, 0.1, 0.0])
    t = np.linspace(0, 2, 120)
    R = dk.Displacement.exp(
        xi * t.reshape((-1,) + (1,) * len(shape)) + dk.DualVector(np.zeros((*shape, 3)))
    )
    tw = dk.kinematics.twists_from_displacements(R, t, smoothing=5.0)
    assert np.allclose(tw.real, np.broadcast_to(xi.real, tw.real.shape), atol=1e-10)
    assert np.allclose(tw.dual, np.broadcast_to(xi.dual, tw.dual.shape), atol=1e-10)
