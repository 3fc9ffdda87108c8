"""Displacement: group laws, the dual-tensor view, exp/log, sclerp and power,
validation, NaN propagation, float32, and broadcasting equal to the per-element loop.

Poses are built here from (axis, angle, translation) by numpy's own Rodrigues
formula, independently of the library; accuracy against a 50-digit reference
and against other libraries is in test_oracles.py.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import dualkin as dk
from dualkin.kinematics import sclerp
from strategies import BATCH_SHAPES, SCALES, lines, over_shapes, seeds

EPS = np.finfo(np.float64).eps
D = dk.Displacement

# pyproject turns RuntimeWarnings raised in dualkin into errors: every test here also checks
# that no operation warns (e.g. the near-π branch on a batch that mixes tiny rotations).


# ------------------------------------------------------------------ builders
def np_skew(a: np.ndarray) -> np.ndarray:
    z = np.zeros_like(a[..., 0])
    return np.stack([np.stack([z, -a[..., 2], a[..., 1]], -1),
                     np.stack([a[..., 2], z, -a[..., 0]], -1),
                     np.stack([-a[..., 1], a[..., 0], z], -1)], -2)


def np_rodrigues(u: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """I + sin α ũ + (1 − cos α) ũ² (plain numpy, unit u)."""
    K = np_skew(u)
    s = np.sin(alpha)[..., None, None]
    c = np.cos(alpha)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def unit(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    v = rng.standard_normal(shape + (3,))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


#: Angle families: each element of a batch draws one (so branches mix in a batch).
SPECIAL_ANGLES = np.array([0.0, 1e-12, 1e-8, 1e-4, np.pi / 2, np.pi - 1e-8, np.pi])


def draw_angles(rng: np.random.Generator, shape: tuple[int, ...], kind: str,
                below: float = np.pi) -> np.ndarray:
    if kind == "uniform":
        return rng.uniform(0.0, below, shape)
    if kind == "special":
        a = rng.choice(SPECIAL_ANGLES, shape)
        return np.minimum(a, below)
    if kind == "small":
        return 10.0 ** rng.uniform(-12, -2, shape)
    if kind == "near_pi":
        return np.minimum(np.pi - 10.0 ** rng.uniform(-12, -2, shape), below)
    raise ValueError(kind)


def make(Q: np.ndarray, rho: np.ndarray) -> dk.Displacement:
    """A checked Displacement of batch shape Q.shape[:-2] (through a non-empty batch)."""
    shape = Q.shape[:-2]
    return D.from_rotation_translation(Q.reshape(-1, 3, 3), rho.reshape(-1, 3)).reshape(shape)


@st.composite
def pose_arrays(draw: Any, shape: tuple[int, ...], kinds: tuple[str, ...] = (
        "uniform", "special", "small", "near_pi"), below: float = np.pi
) -> tuple[np.ndarray, np.ndarray]:
    """(Q, ρ) of batch ``shape``: random axes, angles of one family, translations of one scale."""
    rng = np.random.default_rng(draw(seeds))
    kind = draw(st.sampled_from(kinds))
    tscale = draw(st.sampled_from(SCALES))
    u = unit(rng, shape)
    Q = np_rodrigues(u, draw_angles(rng, shape, kind, below))
    rho = tscale * rng.standard_normal(shape + (3,))
    return Q, rho


@st.composite
def poses(draw: Any, shape: tuple[int, ...], **kw: Any) -> dk.Displacement:
    Q, rho = draw(pose_arrays(shape, **kw))
    return make(Q, rho)


@st.composite
def psis(draw: Any, shape: tuple[int, ...], below: float = np.pi - 1e-6,
         kinds: tuple[str, ...] = ("uniform", "special", "small", "near_pi")) -> dk.DualVector:
    """ψ = ω + ε v with ‖ω‖ < ``below``."""
    rng = np.random.default_rng(draw(seeds))
    kind = draw(st.sampled_from(kinds))
    vscale = draw(st.sampled_from(SCALES))
    w = unit(rng, shape) * draw_angles(rng, shape, kind, below)[..., None]
    return dk.DualVector(w, vscale * rng.standard_normal(shape + (3,)))


def scale_of(*Rs: dk.Displacement) -> np.ndarray:
    """1 + Σ‖ρ‖ over the operands, batch-shaped: the error scale of composed poses."""
    return 1.0 + sum(np.linalg.norm(R.translation, axis=-1) for R in Rs)


def assert_pose_close(got: dk.Displacement, want: dk.Displacement, scale: Any,
                      tol: float = 1e-14, what: str = "") -> None:
    """Max-abs over the 4×4 matrix ≤ tol · scale, per batch element."""
    assert isinstance(got, dk.Displacement), type(got)
    assert got.shape == want.shape, (got.shape, want.shape)
    err = np.max(np.abs(got.as_matrix() - want.as_matrix()), axis=(-2, -1))
    bound = tol * np.asarray(scale)
    assert np.all(err <= bound), f"{what}: max err/scale = {np.max(err / np.asarray(scale)):.3g}"


def as_tensor(R: dk.Displacement) -> dk.DualTensor:
    """The plain DualTensor Q + ε ρ̃Q, built from Q and ρ without the library."""
    return dk.DualTensor(R.rotation, np_skew(R.translation) @ R.rotation)


# ------------------------------------------------------------------ group laws
class TestGroup:
    @over_shapes
    @given(data=st.data())
    def test_associativity(self, shape: tuple[int, ...], data: Any) -> None:
        a, b, c = (data.draw(poses(shape)) for _ in range(3))
        assert_pose_close((a @ b) @ c, a @ (b @ c), 4 * scale_of(a, b, c), what="assoc")

    @over_shapes
    @given(data=st.data())
    def test_composition_is_matrix_product(self, shape: tuple[int, ...], data: Any) -> None:
        a, b = data.draw(poses(shape)), data.draw(poses(shape))
        ab = (a @ b).as_matrix()
        want = a.as_matrix() @ b.as_matrix()
        assert np.max(np.abs(ab - want)) <= 4e-15 * np.max(scale_of(a, b))
        # and the product of the dual tensors (Theorem 4: displacements compose as tensors)
        prod = as_tensor(a) @ as_tensor(b)
        tol = 1e-14 * np.max(scale_of(a, b)) ** 2
        assert np.max(np.abs((a @ b).dual - prod.dual)) <= tol
        assert np.max(np.abs((a @ b).real - prod.real)) <= 1e-15

    @over_shapes
    @given(data=st.data())
    def test_identity_is_exact(self, shape: tuple[int, ...], data: Any) -> None:
        a = data.draw(poses(shape))
        eye = D.identity(shape)
        for g in (eye @ a, a @ eye):
            assert g.shape == shape
            np.testing.assert_array_equal(g.rotation, a.rotation)
            np.testing.assert_array_equal(g.translation, a.translation)
        np.testing.assert_array_equal(eye.as_matrix(), np.broadcast_to(np.eye(4), shape + (4, 4)))

    @over_shapes
    @given(data=st.data())
    def test_inverse(self, shape: tuple[int, ...], data: Any) -> None:
        a = data.draw(poses(shape))
        eye = D.identity(shape)
        s = scale_of(a)
        assert_pose_close(a @ a.inv(), eye, 2 * s, what="a a⁻¹")
        assert_pose_close(a.inv() @ a, eye, 2 * s, what="a⁻¹ a")
        assert_pose_close(a.inv().inv(), a, s, what="(a⁻¹)⁻¹")
        np.testing.assert_allclose(a.inv().as_matrix(), np.linalg.inv(a.as_matrix()),
                                   rtol=0, atol=1e-14 * float(np.max(s)))

    @over_shapes
    @given(data=st.data())
    def test_inverse_is_transpose_as_dual_tensor(self, shape: tuple[int, ...], data: Any) -> None:
        a = data.draw(poses(shape))
        inv, t = a.inv(), as_tensor(a).T
        assert isinstance(a.T, dk.Displacement)  # Rᵀ of a displacement is its inverse
        np.testing.assert_array_equal(inv.real, t.real)  # Qᵀ, exactly
        assert np.max(np.abs(inv.dual - t.dual)) <= 4e-15 * np.max(scale_of(a))
        np.testing.assert_array_equal(a.T.as_matrix(), inv.as_matrix())

    @over_shapes
    @given(data=st.data())
    def test_proper_orthogonal_dual_tensor(self, shape: tuple[int, ...], data: Any) -> None:
        """R Rᵀ = I and det R = 1 as dual tensors / dual numbers (Theorem 4)."""
        R = data.draw(poses(shape))
        assert isinstance(R, dk.DualTensor)
        s = float(np.max(scale_of(R)))
        T = dk.DualTensor(R.real, R.dual)  # the dual part the Displacement exposes
        np.testing.assert_allclose(T.dual, as_tensor(R).dual, rtol=0, atol=4e-15 * s)
        I = T @ T.T
        # the real parts test the input's own orthogonality (numpy Rodrigues: ~10 eps)
        np.testing.assert_allclose(I.real, np.broadcast_to(np.eye(3), shape + (3, 3)),
                                   rtol=0, atol=32 * EPS)
        np.testing.assert_allclose(I.dual, 0.0, rtol=0, atol=1e-14 * s)
        det = R.det()
        assert det.shape == shape
        np.testing.assert_allclose(det.real, 1.0, rtol=0, atol=32 * EPS)
        np.testing.assert_allclose(det.dual, 0.0, rtol=0, atol=1e-14 * s)

    @over_shapes
    @given(data=st.data())
    def test_exp_of_log(self, shape: tuple[int, ...], data: Any) -> None:
        R = data.draw(poses(shape))
        psi = R.log()
        assert psi.shape == shape
        assert np.all(np.isfinite(psi.real)) and np.all(np.isfinite(psi.dual))
        assert np.all(np.linalg.norm(psi.real, axis=-1) <= np.pi * (1 + 2 * EPS))
        assert_pose_close(D.exp(psi), R, 2 * scale_of(R), what="exp log")

    @over_shapes
    @given(data=st.data())
    def test_log_of_exp(self, shape: tuple[int, ...], data: Any) -> None:
        """log∘exp = id for ‖ω‖ < π (1e-6 below π at most)."""
        psi = data.draw(psis(shape))
        back = D.exp(psi).log()
        s = 1.0 + np.linalg.norm(psi.dual, axis=-1, keepdims=True)
        assert np.all(np.abs(back.real - psi.real) <= 8 * EPS * np.pi)
        # the relative accuracy of ω itself (tiny rotations are not lost)
        a = np.linalg.norm(psi.real, axis=-1, keepdims=True)
        assert np.all(np.abs(back.real - psi.real) <= 16 * EPS * a + 1e-300)
        assert np.all(np.abs(back.dual - psi.dual) <= 1e-13 * s)

    @given(data=st.data())
    def test_exp_wraps_beyond_pi(self, data: Any) -> None:
        """For π < ‖ω‖ < 2π log returns the equivalent angle 2π − ‖ω‖ about −u."""
        rng = np.random.default_rng(data.draw(seeds))
        u = unit(rng, (5,))
        a = rng.uniform(np.pi + 1e-3, 2 * np.pi - 1e-3, 5)
        R = D.exp(dk.DualVector(u * a[:, None], rng.standard_normal((5, 3))))
        w = R.log().real
        np.testing.assert_allclose(w, -u * (2 * np.pi - a)[:, None], rtol=0, atol=1e-13)
        assert_pose_close(D.exp(R.log()), R, 2 * scale_of(R))

    @over_shapes
    @given(data=st.data())
    def test_exp_is_rodrigues(self, shape: tuple[int, ...], data: Any) -> None:
        """Re exp(ω + ε v) is Rodrigues(ω) and ρ = V v (docs/theory.md, closed form)."""
        psi = data.draw(psis(shape, below=10.0, kinds=("uniform", "special")))
        w, v = psi.real, psi.dual
        a = np.linalg.norm(w, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.where(a[..., None] > 0, w / a[..., None], 0.0)
        R = D.exp(psi)
        np.testing.assert_allclose(R.rotation, np_rodrigues(u, a), rtol=0, atol=32 * EPS)
        W = np_skew(w)
        with np.errstate(invalid="ignore", divide="ignore"):
            b = np.where(a > 1e-3, (1 - np.cos(a)) / a**2, 0.5 - a**2 / 24)
            c = np.where(a > 1e-2, (a - np.sin(a)) / a**3, 1 / 6 - a**2 / 120)
        V = np.eye(3) + b[..., None, None] * W + c[..., None, None] * (W @ W)
        rho = (V @ v[..., None])[..., 0]
        s = 1 + np.linalg.norm(v, axis=-1, keepdims=True) * (1 + a[..., None])
        assert np.all(np.abs(R.translation - rho) <= 1e-13 * s)


# ------------------------------------------------------------ lines and points
class TestAction:
    @over_shapes
    @given(data=st.data())
    def test_line_image(self, shape: tuple[int, ...], data: Any) -> None:
        """R(h + ε h0) = Qh + ε(Q h0 + ρ × Qh): the line through Qp + ρ along Qh."""
        R = data.draw(poses(shape))
        ln = data.draw(lines(shape))
        img = R @ ln.line
        assert isinstance(img, dk.DualVector) and img.shape == shape
        p2 = (R.rotation @ ln.point[..., None])[..., 0] + R.translation
        h2 = (R.rotation @ ln.unit[..., None])[..., 0]
        s = (1 + np.linalg.norm(p2, axis=-1, keepdims=True)) * (
            1 + np.linalg.norm(ln.point, axis=-1, keepdims=True))
        assert np.all(np.abs(img.real - h2) <= 8 * EPS)
        assert np.all(np.abs(img.dual - np.cross(p2, h2)) <= 1e-14 * s)
        # a displacement acting as a plain dual tensor gives the same line
        t = as_tensor(R) @ ln.line
        assert np.all(np.abs(t.dual - img.dual) <= 1e-14 * s)

    @over_shapes
    @given(data=st.data())
    def test_apply_matches_homogeneous_matrix(self, shape: tuple[int, ...], data: Any) -> None:
        R = data.draw(poses(shape))
        rng = np.random.default_rng(data.draw(seeds))
        p = rng.standard_normal(shape + (3,)) * data.draw(st.sampled_from(SCALES))
        got = R.apply(p)
        ph = np.concatenate([p, np.ones(shape + (1,))], -1)
        want = (R.as_matrix() @ ph[..., None])[..., :3, 0]
        s = 1 + np.linalg.norm(p, axis=-1, keepdims=True) + np.linalg.norm(
            R.translation, axis=-1, keepdims=True)
        assert got.shape == shape + (3,)
        assert np.all(np.abs(got - want) <= 4 * EPS * s)

    def test_apply_many_points_per_pose(self, rng: np.random.Generator) -> None:
        R = make(np_rodrigues(unit(rng, (4,)), rng.uniform(0, 3, 4)), rng.standard_normal((4, 3)))
        p = rng.standard_normal((4, 7, 3))
        got = R[:, None].apply(p)
        for i in range(4):
            for j in range(7):
                np.testing.assert_array_equal(got[i, j], R[i].apply(p[i, j]))

    @over_shapes
    @given(data=st.data())
    def test_matrix_round_trip_is_exact(self, shape: tuple[int, ...], data: Any) -> None:
        R = data.draw(poses(shape))
        T = R.as_matrix()
        assert T.shape == shape + (4, 4)
        np.testing.assert_array_equal(T[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], shape + (4,)))
        back = D.from_matrix(T)
        np.testing.assert_array_equal(back.rotation, R.rotation)
        np.testing.assert_array_equal(back.translation, R.translation)

    @over_shapes
    @pytest.mark.parametrize("scalar_first", [True, False])
    @given(data=st.data())
    def test_dual_quaternion_round_trip(self, shape: tuple[int, ...], scalar_first: bool,
                                        data: Any) -> None:
        R = data.draw(poses(shape))
        q = R.as_dual_quaternion(scalar_first=scalar_first)
        assert q.shape == shape + (8,)
        qr, qd = q[..., :4], q[..., 4:]
        np.testing.assert_allclose(np.sum(qr * qr, -1), 1.0, rtol=0, atol=4 * EPS)
        assert np.all(np.abs(np.sum(qr * qd, -1)) <= 4 * EPS * scale_of(R))
        for sign in (1.0, -1.0):
            back = D.from_dual_quaternion(sign * q, scalar_first=scalar_first)
            assert_pose_close(back, R, 2 * scale_of(R), what="dq round trip")

    @over_shapes
    @given(data=st.data())
    def test_from_tensor_and_constructor(self, shape: tuple[int, ...], data: Any) -> None:
        R = data.draw(poses(shape))
        T = as_tensor(R)
        for back in (D.from_tensor(T), D(T.real, T.dual)):
            assert isinstance(back, dk.Displacement) and back.shape == shape
            np.testing.assert_array_equal(back.rotation, R.rotation)
            assert np.all(np.abs(back.translation - R.translation)
                          <= 16 * EPS * scale_of(R)[..., None])

    def test_unbatched_constructors(self) -> None:
        """Regression: the unbatched (3, 3)/(4, 4) inputs used to fail in _check_rotation."""
        Q = np_rodrigues(np.array([0.0, 0.6, 0.8]), np.array(1.0))
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = Q, [1.0, 2.0, 3.0]
        for R in (D.from_matrix(T), D.from_rotation_translation(Q, [1.0, 2.0, 3.0]),
                  D.from_tensor(dk.DualTensor(Q, np_skew(np.array([1.0, 2, 3])) @ Q)),
                  D(Q, np_skew(np.array([1.0, 2, 3])) @ Q)):
            assert R.shape == ()
            np.testing.assert_allclose(R.as_matrix(), T, rtol=0, atol=1e-15)

    def test_is_immutable(self, rng: np.random.Generator) -> None:
        R = make(np_rodrigues(unit(rng, (2,)), rng.uniform(0, 3, 2)), rng.standard_normal((2, 3)))
        with pytest.raises(ValueError):
            R.rotation[0, 0, 0] = 2.0
        with pytest.raises(ValueError):
            R.translation[0, 0] = 2.0
        T = R.as_matrix()
        T[0, 0, 3] = 99.0  # an exported copy: the pose is unchanged
        assert R.translation[0, 0] != 99.0


# ------------------------------------------------------------- sclerp and power
@st.composite
def screw_pair(draw: Any, shape: tuple[int, ...]) -> tuple[dk.Displacement, dk.Displacement,
                                                           dk.DualVector]:
    """(a, b, ψ) with b = a exp(ψ), 0.05 < ‖ω‖ < π − 0.05 (a well-defined relative screw)."""
    a = draw(poses(shape))
    rng = np.random.default_rng(draw(seeds))
    w = unit(rng, shape) * rng.uniform(0.05, np.pi - 0.05, shape)[..., None]
    v = draw(st.sampled_from(SCALES)) * rng.standard_normal(shape + (3,))
    psi = dk.DualVector(w, v)
    return a, a @ D.exp(psi), psi


class TestInterpolation:
    @over_shapes
    @given(data=st.data())
    def test_sclerp_end_points(self, shape: tuple[int, ...], data: Any) -> None:
        a, b, _ = data.draw(screw_pair(shape))
        s = 4 * scale_of(a, b)
        assert_pose_close(sclerp(a, b, 0.0), a, s, what="t=0")
        assert_pose_close(sclerp(a, b, 1.0), b, s, what="t=1")

    @over_shapes
    @given(data=st.data())
    def test_sclerp_halfway(self, shape: tuple[int, ...], data: Any) -> None:
        a, b, _ = data.draw(screw_pair(shape))
        want = a @ D.exp(0.5 * (a.inv() @ b).log())
        assert_pose_close(sclerp(a, b, 0.5), want, 4 * scale_of(a, b), what="t=½")
        # halfway twice is the whole way
        m = sclerp(a, b, 0.5)
        assert_pose_close(m @ (a.inv() @ m), b, 1e2 * scale_of(a, b), tol=1e-13)

    @over_shapes
    @given(data=st.data(), t=st.floats(0.0, 1.0))
    def test_sclerp_stays_on_the_screw(self, shape: tuple[int, ...], data: Any, t: float) -> None:
        """a⁻¹ sclerp(a, b, t) has the screw axis of a⁻¹b, angle tα and slide t d."""
        a, b, psi = data.draw(screw_pair(shape))
        rel = (a.inv() @ sclerp(a, b, t)).screw()
        full = (a.inv() @ b).screw()
        want_alpha = t * np.linalg.norm(psi.real, axis=-1)
        np.testing.assert_allclose(full.angle, np.linalg.norm(psi.real, axis=-1), rtol=1e-12)
        np.testing.assert_allclose(rel.angle, want_alpha, rtol=1e-11, atol=1e-15)
        s = float(np.max(scale_of(a, b)))
        np.testing.assert_allclose(rel.slide, t * full.slide, rtol=0, atol=1e-11 * s)
        if t > 1e-3:  # the axis of a (near-)identity is not defined
            np.testing.assert_allclose(rel.direction, full.direction, rtol=0, atol=1e-11 / t)
            np.testing.assert_allclose(rel.moment, full.moment, rtol=0, atol=1e-10 * s / t)

    @over_shapes
    @given(data=st.data())
    def test_power(self, shape: tuple[int, ...], data: Any) -> None:
        _, R, psi = data.draw(screw_pair(shape))
        R = D.exp(psi)
        s = 4 * scale_of(R)
        assert_pose_close(R.power(0.0), D.identity(shape), s, what="R^0")
        assert_pose_close(R.power(1.0), R, s, what="R^1")
        assert_pose_close(R.power(-1.0), R.inv(), s, what="R^-1")
        assert_pose_close(R.power(2.0), R @ R, 4 * s, what="R^2")
        assert_pose_close(R.power(0.3) @ R.power(0.45), R.power(0.75), 4 * s, what="R^s R^t")
        back = R.power(0.4).log()
        np.testing.assert_allclose(back.real, 0.4 * psi.real, rtol=0, atol=1e-14)
        np.testing.assert_allclose(back.dual, 0.4 * psi.dual, rtol=0,
                                   atol=1e-13 * float(np.max(s)))

    def test_power_broadcasts_t(self, rng: np.random.Generator) -> None:
        R = D.exp(dk.DualVector(unit(rng, (3, 1)) * 1.3, rng.standard_normal((3, 1, 3))))
        t = np.linspace(0.0, 1.0, 4)
        P = R.power(t)
        assert P.shape == (3, 4)
        for i in range(3):
            for j in range(4):
                np.testing.assert_array_equal(P[i, j].as_matrix(), R[i, 0].power(t[j]).as_matrix())

    def test_sclerp_rejects_non_displacements(self) -> None:
        with pytest.raises(TypeError):
            sclerp(dk.DualTensor(np.eye(3)), D.identity(), 0.5)  # type: ignore[arg-type]


# ------------------------------------------------------------------ validation
def _numbers(msg: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d*\.?\d+(?:[eE][-+]?\d+)?", msg)]


def _mentions(msg: str, value: float, rel: float = 0.02) -> bool:
    return any(abs(x - value) <= rel * abs(value) for x in _numbers(msg))


def _good_batch(shape: tuple[int, ...], seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return np_rodrigues(unit(rng, shape), rng.uniform(0, 3, shape)), rng.standard_normal(
        shape + (3,))


def _matrices(Q: np.ndarray, rho: np.ndarray) -> np.ndarray:
    T = np.zeros(Q.shape[:-2] + (4, 4))
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = Q, rho, 1.0
    return T


class TestValidation:
    def test_error_class(self) -> None:
        assert issubclass(dk.errors.NotOrthogonalError, ValueError)

    def _scaled(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Batch (2, 3) with Q scaled by 1.001 at (0, 1) and 1.05 at (1, 2): the worst."""
        Q, rho = _good_batch((2, 3))
        Q = Q.copy()
        Q[0, 1] *= 1.001
        Q[1, 2] *= 1.05
        return Q, rho, 1.05**2 - 1.0  # max |QᵀQ − I| of the worst

    @pytest.mark.parametrize("ctor", ["from_matrix", "from_rotation_translation", "from_tensor",
                                      "constructor"])
    def test_non_orthogonal(self, ctor: str) -> None:
        Q, rho, dev = self._scaled()
        with pytest.raises(dk.errors.NotOrthogonalError) as ei:
            if ctor == "from_matrix":
                D.from_matrix(_matrices(Q, rho))
            elif ctor == "from_rotation_translation":
                D.from_rotation_translation(Q, rho)
            elif ctor == "from_tensor":
                D.from_tensor(dk.DualTensor(Q, np_skew(rho) @ Q))
            else:
                D(Q, np_skew(rho) @ Q)
        msg = str(ei.value)
        assert "(1, 2)" in msg, msg
        assert re.search(r"worst[^()]*\(1, 2\)", msg), msg
        assert _mentions(msg, dev), msg

    @pytest.mark.parametrize("ctor", ["from_matrix", "from_rotation_translation", "from_tensor"])
    def test_reflection(self, ctor: str) -> None:
        Q, rho = _good_batch((4,))
        Q = Q.copy()
        Q[2] = -Q[2]  # orthogonal, det −1
        with pytest.raises(dk.errors.NotOrthogonalError) as ei:
            if ctor == "from_matrix":
                D.from_matrix(_matrices(Q, rho))
            elif ctor == "from_rotation_translation":
                D.from_rotation_translation(Q, rho)
            else:
                D.from_tensor(dk.DualTensor(Q, np_skew(rho) @ Q))
        msg = str(ei.value)
        assert "(2,)" in msg and "(0,)" not in msg and "(1,)" not in msg, msg
        assert _mentions(msg, -1.0) or _mentions(msg, 2.0), msg

    @pytest.mark.parametrize("ctor", ["from_matrix", "from_rotation_translation", "from_tensor"])
    def test_within_tol_is_projected_to_the_nearest_rotation(self, ctor: str) -> None:
        """A block 1e-7 off orthogonal (within tol) becomes its polar factor: R @ R.inv() = I to
        rounding (was 4e-7 off); blocks orthogonal to rounding are kept bit for bit."""
        Q, rho = _good_batch((5,))
        rng = np.random.default_rng(3)
        noisy = Q + 1e-7 * rng.uniform(-1, 1, Q.shape)
        noisy[1] = Q[1]  # exact: kept as given
        if ctor == "from_matrix":
            R = D.from_matrix(_matrices(noisy, rho))
        elif ctor == "from_rotation_translation":
            R = D.from_rotation_translation(noisy, rho)
        else:
            R = D.from_tensor(dk.DualTensor(noisy, np_skew(rho) @ noisy))
        G = np.swapaxes(R.rotation, -1, -2) @ R.rotation
        assert np.abs(G - np.eye(3)).max() <= 1e-15
        assert np.all(np.linalg.det(R.rotation) > 0)
        np.testing.assert_array_equal(R.rotation[1], Q[1])
        U, _, Vt = np.linalg.svd(noisy)
        np.testing.assert_allclose(R.rotation, U @ Vt, atol=2e-16)  # the polar factor
        # ρ is kept (from_tensor: ρ = vee(D Qᵀ) of the given, unprojected Q)
        atol = 1e-6 if ctor == "from_tensor" else 0.0
        np.testing.assert_allclose(R.translation, rho, rtol=0, atol=atol * np.abs(rho).max())
        I = (R @ R.inv()).as_matrix()
        assert np.abs(I - np.eye(4)).max() <= 2e-15 * (1 + np.abs(rho).max())

    def test_projection_keeps_nan_per_element(self) -> None:
        Q, rho = _good_batch((3,))
        noisy = Q + 1e-7
        noisy[0, 1, 2] = np.nan
        R = D.from_rotation_translation(noisy, rho)
        assert np.isnan(R.rotation[0, 1, 2]) and np.isfinite(np.delete(R.rotation[0], 5)).all()
        assert np.abs(R.rotation[1:].swapaxes(-1, -2) @ R.rotation[1:] - np.eye(3)).max() < 1e-15

    def test_projection_with_a_loose_tol_still_reaches_the_polar_factor(self) -> None:
        rng = np.random.default_rng(5)
        Q, rho = _good_batch((4,))
        noisy = Q + 0.2 * rng.uniform(-1, 1, Q.shape)
        R = D.from_rotation_translation(noisy, rho, tol=10.0)
        U, _, Vt = np.linalg.svd(noisy)
        np.testing.assert_allclose(R.rotation, U @ Vt, atol=1e-14)

    def test_det_message_is_not_misleading(self) -> None:
        """A matrix barely outside tol in det but inside in QᵀQ cannot exist; a reflection is
        named as one, never as "det Q = 1"."""
        with pytest.raises(dk.errors.NotOrthogonalError, match=r"a reflection.*det Q = -1 < 0"):
            D.from_matrix(np.diag([1.0, 1.0, -1.0, 1.0]))
        Q = np.diag([1.0 - 4.9e-7] * 3)  # |QᵀQ − I| ≤ 1e-6 but det = 1 − 1.5e-6: accepted
        R = D.from_rotation_translation(Q, [0.0, 0.0, 0.0])
        np.testing.assert_allclose(R.rotation, np.eye(3), atol=1e-16)

    def test_bad_bottom_row(self) -> None:
        T = _matrices(*_good_batch((3, 2)))
        T[1, 0, 3, 1] = 0.01
        T[2, 1, 3, 3] = 1.5  # the worst
        with pytest.raises(dk.errors.NotOrthogonalError) as ei:
            D.from_matrix(T)
        msg = str(ei.value)
        assert re.search(r"worst[^()]*\(2, 1\)", msg), msg
        assert "1.5" in msg, msg

    def test_non_skew_dual_part(self) -> None:
        Q, rho = _good_batch((5,))
        dual = np_skew(rho) @ Q
        S = np.array([[0.3, 0.1, 0.0], [0.1, -0.2, 0.05], [0.0, 0.05, 0.1]])
        dual = dual.copy()
        dual[3] = dual[3] + S @ Q[3]  # Du(R) Qᵀ = ρ̃ + S, S symmetric
        dual[1] = dual[1] + 1e-3 * S @ Q[1]
        with pytest.raises(dk.errors.NotOrthogonalError) as ei:
            D.from_tensor(dk.DualTensor(Q, dual))
        msg = str(ei.value)
        assert re.search(r"worst[^()]*\(3,\)", msg), msg
        assert _mentions(msg, 0.3 / (1 + np.linalg.norm(rho[3])), rel=0.05), msg
        with pytest.raises(dk.errors.NotOrthogonalError):
            D(Q, dual)

    def test_dual_quaternion_not_unit(self) -> None:
        q = D.from_rotation_translation(*_good_batch((5,))).as_dual_quaternion()
        q = q.copy()
        q[1, :4] *= 1.01
        q[3, :4] *= 1.5
        with pytest.raises(dk.errors.NotOrthogonalError) as ei:
            D.from_dual_quaternion(q)
        assert "(3,)" in str(ei.value)
        q2 = D.from_rotation_translation(*_good_batch((5,))).as_dual_quaternion().copy()
        q2[2, 4:] += 0.2 * q2[2, :4]  # q_r · q_d = 0.2: not a unit dual quaternion
        with pytest.raises(dk.errors.NotOrthogonalError) as ei:
            D.from_dual_quaternion(q2)
        assert "(2,)" in str(ei.value)

    def test_dual_quaternion_message_names_worst_deviation(self) -> None:
        """Regression: the message used to give |q_r| of the first bad element, and no q_r·q_d."""
        q = D.from_rotation_translation(*_good_batch((5,))).as_dual_quaternion().copy()
        q[1, :4] *= 1.01
        q[3, :4] *= 1.5
        with pytest.raises(dk.errors.NotOrthogonalError) as ei:
            D.from_dual_quaternion(q)
        msg = str(ei.value)
        assert re.search(r"worst[^()]*\(3,\)", msg), msg
        assert _mentions(msg, 1.5) or _mentions(msg, 0.5), msg
        q2 = D.from_rotation_translation(*_good_batch((5,))).as_dual_quaternion().copy()
        q2[2, 4:] += 0.2 * q2[2, :4]
        q2[4, 4:] += 0.01 * q2[4, :4]
        with pytest.raises(dk.errors.NotOrthogonalError) as ei:
            D.from_dual_quaternion(q2)
        msg = str(ei.value)
        assert re.search(r"worst[^()]*\(2,\)", msg), msg
        assert _mentions(msg, 0.2), msg

    def test_tolerance(self) -> None:
        Q, rho = _good_batch((2,))
        Q = Q * (1 + 5e-6)  # |QᵀQ − I| ≈ 1e-5
        with pytest.raises(dk.errors.NotOrthogonalError):
            D.from_rotation_translation(Q, rho)
        R = D.from_rotation_translation(Q, rho, tol=1e-4)
        assert R.shape == (2,)
        # rounding-level deviations always pass
        D.from_rotation_translation(_good_batch((2,))[0] * (1 + 1e-12), rho)

    @pytest.mark.parametrize("call, expected", [
        (lambda: D.from_matrix(np.eye(3)), "(..., 4, 4)"),
        (lambda: D.from_matrix(np.zeros((2, 4, 3))), "(..., 4, 4)"),
        (lambda: D.from_rotation_translation(np.eye(4), np.zeros(3)), "(..., 3, 3)"),
        (lambda: D.from_rotation_translation(np.eye(3), np.zeros(4)), "(..., 3)"),
        (lambda: D.from_rotation_translation(np.eye(3)[None].repeat(2, 0), np.zeros((3, 3))),
         "broadcast"),
        (lambda: D.from_dual_quaternion(np.zeros(7)), "(..., 8)"),
        (lambda: D.identity().apply(np.zeros(2)), "(..., 3)"),
        (lambda: D.exp(np.zeros(4)), "(..., 3)"),
        (lambda: D(np.eye(2)), "(..., 3, 3)"),
    ])
    def test_wrong_shapes(self, call: Any, expected: str) -> None:
        with pytest.raises(ValueError) as ei:
            call()
        assert not isinstance(ei.value, dk.errors.NotOrthogonalError)
        assert expected in str(ei.value), str(ei.value)

    def test_from_tensor_type(self) -> None:
        with pytest.raises(TypeError):
            D.from_tensor(np.eye(3))  # type: ignore[arg-type]


# ------------------------------------------------------------------------- NaN
NAN_AT = [("Q", i, j) for i in range(3) for j in range(3)] + [("rho", k, None) for k in range(3)]


def _nan_ids(p: tuple[str, int, int | None]) -> str:
    return f"{p[0]}[{p[1]}]" if p[2] is None else f"{p[0]}[{p[1]},{p[2]}]"


def _nan_params() -> list[Any]:
    """Every NaN position, with the NaN element's angle generic (2.0) or 0 (the identity).

    The identity with a NaN on the diagonal is the regression case: vect Q = 0 there, and
    _so3.log_rotation used to return ω = 0 instead of NaN.
    """
    return [pytest.param(p, angle, id=f"{_nan_ids(p)}-angle{angle:g}")
            for angle in (2.0, 0.0) for p in NAN_AT]


class TestNaN:
    """A NaN in one batch element gives NaN in that element only; the others are exact."""

    @staticmethod
    def _batches(where: tuple[str, int, int | None], angle: float
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Five poses (angles 0.3, 3.0, ``angle``, 1e-9, π) and a copy with one NaN in element 2."""
        rng = np.random.default_rng(1)
        a = np.array([0.3, 3.0, angle, 1e-9, np.pi])
        Q, rho = np_rodrigues(unit(rng, (5,)), a), rng.standard_normal((5, 3))
        T = _matrices(Q, rho)
        Tn = T.copy()
        name, i, j = where
        if name == "Q":
            Tn[2, i, j] = np.nan
        else:
            Tn[2, i, 3] = np.nan
        return T, Tn

    @staticmethod
    def _others_equal(a: np.ndarray, b: np.ndarray) -> None:
        keep = [0, 1, 3, 4]
        np.testing.assert_array_equal(a[keep], b[keep])

    @pytest.mark.parametrize("where, angle", _nan_params())
    def test_from_matrix(self, where: tuple[str, int, int | None], angle: float) -> None:
        T, Tn = self._batches(where, angle)
        R, Rn = D.from_matrix(T), D.from_matrix(Tn)
        assert Rn.isnan().tolist() == [False, False, True, False, False]
        self._others_equal(R.as_matrix(), Rn.as_matrix())

    @pytest.mark.parametrize("where, angle", _nan_params())
    def test_log(self, where: tuple[str, int, int | None], angle: float) -> None:
        T, Tn = self._batches(where, angle)
        psi, psin = D.from_matrix(T).log(), D.from_matrix(Tn).log()
        self._others_equal(psi.real, psin.real)
        self._others_equal(psi.dual, psin.dual)
        assert not np.any(np.isnan(psin.real[[0, 1, 3, 4]]))
        if where[0] == "Q":  # ω depends on Q only: all of it is unknown
            assert np.all(np.isnan(psin.real[2])), psin.real[2]
            assert np.all(np.isnan(psin.dual[2])), psin.dual[2]
        else:  # ρ only: ω is still right, v is not
            np.testing.assert_array_equal(psin.real[2], psi.real[2])
            assert np.any(np.isnan(psin.dual[2]))

    @pytest.mark.parametrize("where, angle", _nan_params())
    def test_screw(self, where: tuple[str, int, int | None], angle: float) -> None:
        T, Tn = self._batches(where, angle)
        s, sn = D.from_matrix(T).screw(), D.from_matrix(Tn).screw()
        for f in ("direction", "moment", "angle", "slide"):
            self._others_equal(getattr(s, f), getattr(sn, f))
        if where[0] == "Q":
            assert np.isnan(sn.angle[2]) and np.all(np.isnan(sn.direction[2]))
        else:
            assert sn.angle[2] == s.angle[2] and np.isnan(sn.slide[2])

    @pytest.mark.parametrize("part", ["real", "dual"])
    @pytest.mark.parametrize("k", [0, 1, 2])
    def test_exp(self, part: str, k: int) -> None:
        rng = np.random.default_rng(2)
        w = unit(rng, (5,)) * np.array([0.0, 1e-9, 1.0, 3.0, np.pi])[:, None]
        v = rng.standard_normal((5, 3))
        wn, vn = w.copy(), v.copy()
        (wn if part == "real" else vn)[2, k] = np.nan
        R, Rn = D.exp(dk.DualVector(w, v)), D.exp(dk.DualVector(wn, vn))
        self._others_equal(R.as_matrix(), Rn.as_matrix())
        if part == "real":
            assert np.all(np.isnan(Rn.rotation[2]))
        else:
            np.testing.assert_array_equal(Rn.rotation[2], R.rotation[2])
        assert np.any(np.isnan(Rn.translation[2]))

    def test_validation_lets_nan_through(self) -> None:
        T = np.full((4, 4), np.nan)
        for R in (D.from_matrix(T[None]),
                  D.from_rotation_translation(T[None, :3, :3], T[None, :3, 3]),
                  D.from_dual_quaternion(np.full((1, 8), np.nan))):
            assert R.isnan().tolist() == [True]


# --------------------------------------------------------------------- float32
class TestFloat32:
    def test_stays_float32(self, rng: np.random.Generator) -> None:
        Q, rho = _good_batch((3, 2))
        T = _matrices(Q, rho).astype(np.float32)
        R = D.from_matrix(T)
        assert R.dtype == np.float32 and R.rotation.dtype == np.float32
        assert R.translation.dtype == np.float32 and R.dual.dtype == np.float32
        R2 = D.from_rotation_translation(Q.astype(np.float32), rho.astype(np.float32))
        assert R2.dtype == np.float32
        psi = R.log()
        assert psi.real.dtype == np.float32 and psi.dual.dtype == np.float32
        E = D.exp(psi)
        assert E.dtype == np.float32 and E.translation.dtype == np.float32
        s = R.screw()
        for f in ("direction", "moment", "angle", "slide", "pitch"):
            assert getattr(s, f).dtype == np.float32, f
        for out in ((R @ R), R.inv(), R.power(0.5), sclerp(R, R2, 0.25),
                    D.from_dual_quaternion(R.as_dual_quaternion())):
            assert out.dtype == np.float32 and out.translation.dtype == np.float32
        assert R.apply(np.zeros((3, 2, 3), np.float32)).dtype == np.float32
        assert R.as_matrix().dtype == np.float32
        assert R.as_dual_quaternion().dtype == np.float32
        line = dk.DualVector(np.ones((3, 2, 3), np.float32) / np.sqrt(3).astype(np.float32))
        assert (R @ line).dtype == np.float32
        assert D.identity((2,), dtype=np.float32).dtype == np.float32
        # accuracy at float32 resolution
        np.testing.assert_allclose(E.as_matrix(), T, rtol=0, atol=2e-5 * (1 + np.abs(T).max()))
        np.testing.assert_allclose(psi.real, D.from_matrix(T.astype(np.float64)).log().real,
                                   rtol=0, atol=1e-5)

    def test_float32_tolerance_is_looser(self) -> None:
        Q, rho = _good_batch((2,))
        Q32 = (Q * (1 + 2e-6)).astype(np.float32)  # fails at 1e-6, passes float32's 1e-4
        D.from_rotation_translation(Q32, rho.astype(np.float32))
        with pytest.raises(dk.errors.NotOrthogonalError):
            D.from_rotation_translation(Q * (1 + 2e-6), rho)


# --------------------------------------------------------- broadcast == loop
def _rand_pose(rng: np.random.Generator, shape: tuple[int, ...]) -> dk.Displacement:
    a = rng.choice(np.concatenate([SPECIAL_ANGLES, rng.uniform(0, np.pi, 7)]), shape)
    return make(np_rodrigues(unit(rng, shape), a), rng.standard_normal(shape + (3,)))


class TestBroadcast:
    def test_compose(self, rng: np.random.Generator) -> None:
        a, b = _rand_pose(rng, (3, 1)), _rand_pose(rng, (4,))
        c = a @ b
        assert c.shape == (3, 4)
        for i in range(3):
            for j in range(4):
                np.testing.assert_array_equal(c[i, j].as_matrix(), (a[i, 0] @ b[j]).as_matrix())

    def test_apply(self, rng: np.random.Generator) -> None:
        R = _rand_pose(rng, (3, 1))
        p = rng.standard_normal((4, 3))
        got = R.apply(p)
        assert got.shape == (3, 4, 3)
        for i in range(3):
            for j in range(4):
                np.testing.assert_array_equal(got[i, j], R[i, 0].apply(p[j]))

    def test_line_image(self, rng: np.random.Generator) -> None:
        R = _rand_pose(rng, (3, 1))
        ln = dk.DualVector.from_line(rng.standard_normal((4, 3)), rng.standard_normal((4, 3)))
        img = R @ ln
        assert img.shape == (3, 4)
        for i in range(3):
            for j in range(4):
                one = R[i, 0] @ ln[j]
                np.testing.assert_array_equal(img.real[i, j], one.real)
                np.testing.assert_array_equal(img.dual[i, j], one.dual)

    def test_log_exp_screw(self, rng: np.random.Generator) -> None:
        R = _rand_pose(rng, (3, 4))
        psi, back, s = R.log(), D.exp(R.log()), R.screw()
        for i in range(3):
            for j in range(4):
                one = R[i, j].log()
                np.testing.assert_array_equal(psi.real[i, j], one.real)
                np.testing.assert_array_equal(psi.dual[i, j], one.dual)
                np.testing.assert_array_equal(back[i, j].as_matrix(), D.exp(one).as_matrix())
                s1 = R[i, j].screw()
                np.testing.assert_array_equal(s.direction[i, j], s1.direction)
                np.testing.assert_array_equal(s.angle[i, j], s1.angle)
                np.testing.assert_array_equal(s.slide[i, j], s1.slide)

    def test_sclerp(self, rng: np.random.Generator) -> None:
        a, b = _rand_pose(rng, (3, 1)), _rand_pose(rng, (1, 4))
        t = rng.uniform(0, 1, (3, 4))
        m = sclerp(a, b, t)
        assert m.shape == (3, 4)
        for i in range(3):
            for j in range(4):
                np.testing.assert_array_equal(m[i, j].as_matrix(),
                                              sclerp(a[i, 0], b[0, j], t[i, j]).as_matrix())
        # a scalar t against batched poses
        m2 = sclerp(a, b, 0.3)
        assert m2.shape == (3, 4)
        np.testing.assert_array_equal(m2[2, 1].as_matrix(), sclerp(a[2, 0], b[0, 1], 0.3)
                                      .as_matrix())

    @pytest.mark.parametrize("shape", BATCH_SHAPES, ids=str)
    def test_shapes_of_results(self, shape: tuple[int, ...]) -> None:
        rng = np.random.default_rng(0)
        R = make(*_good_batch(shape)) if shape else make(*_good_batch((1,)))[0]
        assert R.shape == shape
        assert R.log().shape == shape and R.screw().shape == shape
        assert R.as_matrix().shape == shape + (4, 4)
        assert R.as_dual_quaternion().shape == shape + (8,)
        assert R.apply(rng.standard_normal(shape + (3,))).shape == shape + (3,)
        assert (R @ R).shape == shape and R.inv().shape == shape
        assert R.power(0.5).shape == shape
        alpha, dist = R.magnitude()
        assert alpha.shape == shape and dist.shape == shape


# ------------------------------------------- small behaviours (docstring examples)
def test_magnitude_returns_arrays_for_a_single_pose():
    a, t = dk.Displacement.identity().magnitude()
    assert isinstance(a, np.ndarray) and isinstance(t, np.ndarray)
    assert a.shape == () and t.shape == ()


def test_apply_names_a_batch_mismatch():
    R = dk.Displacement.random(0, (2,))
    with pytest.raises(ValueError, match=r"batch shape \(3,\).*\(2,\).*R\[\.\.\., None\]"):
        R.apply(np.zeros((3, 3)))
    assert R[..., None].apply(np.zeros((3, 3))).shape == (2, 3, 3)


@pytest.mark.parametrize("shape", [(1,), (7,), (16, 2), (5, 3, 1)])
def test_accumulate_equals_the_running_product(shape):
    R = dk.Displacement.random(np.random.default_rng(11), shape, translation_scale=2.0)
    for axis in range(len(shape)):
        got = R.accumulate(axis)
        Rm = np.moveaxis(R.as_matrix(), axis, 0)
        run = Rm.copy()
        for k in range(1, Rm.shape[0]):
            run[k] = run[k - 1] @ Rm[k]
        want = np.moveaxis(run, 0, axis)
        assert np.allclose(got.as_matrix(), want, atol=1e-12)
    with pytest.raises(ValueError, match="unbatched"):
        dk.Displacement.identity().accumulate()


def test_float32_exp_log_round_trip():
    R = dk.Displacement.random(np.random.default_rng(2), (2000,))
    psi = R.log()
    small = dk.DualVector(psi.real * np.geomspace(1e-6, 1, 2000)[:, None], psi.dual)
    for v in (psi, small):
        R32 = dk.Displacement.exp(v.astype(np.float32))
        R64 = dk.Displacement.exp(v)
        assert R32.dtype == np.float32
        assert np.abs(R32.as_matrix() - R64.as_matrix()).max() < 2e-6
        back = R32.log()
        assert back.dtype == np.float32
        assert np.abs(back.real - v.real).max() < 5e-6
        assert np.abs(back.dual - v.dual).max() < 5e-5


# ------------------------------------------------ tolerances, infinities, NaN (issue 9)
def _constructors() -> dict[str, Any]:
    """Each validating constructor, called on a batch of 3 good poses with the ``tol`` given."""
    Q, rho = _good_batch((3,))
    T = _matrices(Q, rho)
    R = D.from_matrix(T)
    dq = R.as_dual_quaternion()
    qt = R.as_quaternion_translation()
    return {
        "from_matrix": lambda **kw: D.from_matrix(T, **kw),
        "from_rotation_translation": lambda **kw: D.from_rotation_translation(Q, rho, **kw),
        "from_tensor": lambda **kw: D.from_tensor(dk.DualTensor(Q, np_skew(rho) @ Q), **kw),
        "constructor": lambda **kw: D(Q, np_skew(rho) @ Q, **kw),
        "from_dual_quaternion": lambda **kw: D.from_dual_quaternion(dq, **kw),
        "from_quaternion_translation": lambda **kw: D.from_quaternion_translation(*qt, **kw),
    }


class TestTrust:
    @pytest.mark.parametrize("ctor", list(_constructors()))
    @pytest.mark.parametrize("tol", [float("nan"), float("inf"), -1e-6, 0.0, "abc"])
    def test_bad_tolerance_is_refused(self, ctor: str, tol: Any) -> None:
        with pytest.raises(ValueError, match="tol must be a"):
            _constructors()[ctor](tol=tol)

    def test_nan_tolerance_no_longer_accepts_2I(self) -> None:
        with pytest.raises(ValueError, match="tol must be a finite number > 0, got nan"):
            D.from_matrix(2 * np.eye(4), tol=float("nan"))
        with pytest.raises(dk.errors.NotOrthogonalError):
            D.from_matrix(2 * np.eye(4), tol=1e-6)

    @pytest.mark.parametrize("where", [(0, 0), (1, 2), (0, 3), (2, 3), (3, 0)])
    @pytest.mark.parametrize("sign", [1.0, -1.0])
    def test_infinite_entries_have_their_own_message(self, where: tuple[int, int],
                                                     sign: float) -> None:
        T = _matrices(*_good_batch((4,)))
        T[2, where[0], where[1]] = sign * np.inf
        with pytest.raises(dk.errors.NotOrthogonalError) as ei:
            D.from_matrix(T)
        msg = str(ei.value)
        assert "infinite entries at batch index (2,)" in msg, msg
        assert "proper" not in msg and "reflection" not in msg

    def test_infinite_entries_in_every_constructor(self) -> None:
        Q, rho = _good_batch((2,))
        Qi, rhoi = Q.copy(), rho.copy()
        Qi[1, 0, 0] = np.inf
        rhoi[0, 2] = -np.inf
        dq = D.from_rotation_translation(Q, rho).as_dual_quaternion()
        dq[1, 5] = np.inf
        q, t = D.from_rotation_translation(Q, rho).as_quaternion_translation()
        t[1, 0] = np.inf
        calls = [lambda: D.from_rotation_translation(Qi, rho),
                 lambda: D.from_rotation_translation(Q, rhoi),
                 lambda: D.from_tensor(dk.DualTensor(Qi, np.zeros_like(Qi))),
                 lambda: D.from_dual_quaternion(dq),
                 lambda: D.from_quaternion_translation(q, t)]
        for call in calls:
            with pytest.raises(dk.errors.NotOrthogonalError, match="infinite entries"):
                call()

    @pytest.mark.parametrize("value", [1e200, 1e300, -1e308])
    def test_huge_entries_are_refused_without_a_warning(self, value: float) -> None:
        """Overflow in QᵀQ is refused as 'not a rotation' (RuntimeWarnings are errors here)."""
        T = _matrices(*_good_batch((3,)))
        T[1, 1, 1] = value
        with pytest.raises(dk.errors.NotOrthogonalError, match="not a rotation at batch index"):
            D.from_matrix(T)
        dq = np.zeros(8)
        dq[0] = value
        with pytest.raises(dk.errors.NotOrthogonalError, match="not a unit dual quaternion"):
            D.from_dual_quaternion(dq)

    def test_huge_translation_is_a_displacement(self) -> None:
        T = np.eye(4)
        T[:3, 3] = 1e300
        assert D.from_matrix(T).translation.tolist() == [1e300] * 3

    @pytest.mark.parametrize("nan_at", [(0, 0), (1, 1), (2, 0), (0, 2)])
    def test_a_nan_entry_does_not_hide_a_wrong_matrix(self, nan_at: tuple[int, int]) -> None:
        """2I (or a shear) with one NaN entry: the entries not touched by the NaN are checked."""
        for Q in (2 * np.eye(3), np.array([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]])):
            T = np.eye(4)
            T[:3, :3] = Q
            T[nan_at] = np.nan
            with pytest.raises(dk.errors.NotOrthogonalError, match="not a rotation"):
                D.from_matrix(T)
            with pytest.raises(dk.errors.NotOrthogonalError, match="not a rotation"):
                D.from_rotation_translation(T[:3, :3], [0.0, 0.0, 0.0])

    def test_a_nan_entry_in_the_bottom_row_does_not_hide_the_others(self) -> None:
        T = np.eye(4)
        T[3, 0], T[3, 1] = np.nan, 5.0
        with pytest.raises(dk.errors.NotOrthogonalError, match="bottom row"):
            D.from_matrix(T)

    def test_a_nan_pose_is_nan_and_never_valid(self) -> None:
        """NaN stays per element: the pose is NaN; its screw is not an identity, not a
        translation, and its axis and angle are NaN; the other poses are exact."""
        T = _matrices(*_good_batch((3,)))
        T[1, 0, 1] = np.nan
        R = D.from_matrix(T)
        assert R.isnan().tolist() == [False, True, False]
        s = R.screw()
        assert not s.is_identity[1] and not s.is_translation[1]
        assert np.isnan(s.angle[1]) and np.isnan(s.direction[1]).all()
        np.testing.assert_array_equal(R[[0, 2]].as_matrix(), D.from_matrix(T[[0, 2]]).as_matrix())

    def test_a_nan_translation_is_not_a_pure_translation(self) -> None:
        """Q = I exactly with a NaN in ρ: the slide is unknown, so it is not reported as a
        translation (it used to be: NaN != 0 is True)."""
        R = D.from_rotation_translation(np.eye(3), [np.nan, 2.0, 3.0])
        s = R.screw()
        assert np.isnan(s.slide) and not s.is_translation and not s.is_identity
        twist = dk.DualVector([0.0, 0.0, 0.0], [np.nan, 0.0, 1.0])
        assert not dk.kinematics.instantaneous_screw(twist).is_translation


def test_one_private_constructor_broadcasts_copies_and_freezes():
    from dualkin import Displacement as D

    Q = np.eye(3)
    rho = np.zeros((4, 3))
    R = D._new(Q, rho, copy=True)
    assert R.shape == (4,) and not R.rotation.flags.writeable
    rho[0] = 5.0  # copy=True: the caller's array is not aliased
    assert R.translation[0, 0] == 0.0
    with pytest.raises(ValueError, match=r"batch shape \(2,\) .* batch shape \(4,\)"):
        D._new(np.broadcast_to(Q, (2, 3, 3)), rho)
    R32 = R.astype(np.float32)
    assert type(R32) is D and R32.dtype == np.float32 and R32.translation.dtype == np.float32
    assert type(R + R) is dk.DualTensor and type(-R) is dk.DualTensor
    assert type(2.0 * R) is dk.DualTensor


def test_raise_at_worst_names_the_worst_element():
    from dualkin._validate import check_core_shape, raise_at_worst

    dev = np.array([[0.0, 3.0], [5.0, 1.0]])
    with pytest.raises(dk.errors.NotOrthogonalError, match=r"worst \(1, 0\) at batch indices"):
        raise_at_worst(dev > 0.5, dev, lambda w, at: f"worst {w} {at}")
    raise_at_worst(dev > 10, dev, lambda w, at: "never")
    with pytest.raises(ValueError, match=r"x must have shape \(\.\.\., 3\), got \(2, 4\)"):
        check_core_shape(np.zeros((2, 4)), (3,), "x")
    bad = np.tile(np.eye(4), (3, 1, 1))
    bad[2, 3, 0] = 0.5
    bad[1, 3, 0] = 0.1
    with pytest.raises(dk.errors.NotOrthogonalError, match=r"worst at index \(2,\)"):
        dk.Displacement.from_matrix(bad)
