"""Screw (Mozzi–Chasles) parameters of displacements: the axis is fixed by R and
moves with a change of frame, the dual Rodrigues formula (Theorem 5) and the
invariants (eq. 27–29), round trips, pure translations, the identity and tiny
rotations."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_displacement import make, np_rodrigues, np_skew, poses, unit

import dualkin as dk
from strategies import SCALES, over_shapes, seeds

EPS = np.finfo(np.float64).eps
D = dk.Displacement


@st.composite
def screws(draw: Any, shape: tuple[int, ...], lo: float = 1e-3, hi: float = np.pi - 1e-3
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(point, unit direction, angle, slide) arrays of batch ``shape``."""
    rng = np.random.default_rng(draw(seeds))
    sc = draw(st.sampled_from(SCALES))
    return (sc * rng.standard_normal(shape + (3,)), unit(rng, shape),
            rng.uniform(lo, hi, shape), sc * rng.standard_normal(shape))


def np_screw_pose(p: np.ndarray, u: np.ndarray, a: np.ndarray, d: np.ndarray
                  ) -> dk.Displacement:
    """x ↦ Q(x − p) + p + d u (numpy only).

    ρ = (I − Q) p + d u with I − Q = −sin α ũ − 2 sin²(α/2) ũ² written out, so that
    ρ has no cancellation for tiny α (p − Qp would lose ‖p‖ eps/α of the axis point).
    """
    Q = np_rodrigues(u, a)
    up = np.cross(u, p)
    uup = np.cross(u, up)
    rho = (-np.sin(a)[..., None] * up - 2 * np.sin(a / 2)[..., None] ** 2 * uup
           + d[..., None] * u)
    return make(Q, rho)


def rho_scale(R: dk.Displacement) -> np.ndarray:
    return 1.0 + np.linalg.norm(R.translation, axis=-1)


# ------------------------------------------------------------------ the axis
class TestAxis:
    @over_shapes
    @given(data=st.data())
    def test_axis_is_fixed_by_R(self, shape: tuple[int, ...], data: Any) -> None:
        """R u = u (Remark 3): the screw axis is the fixed line of R."""
        R = data.draw(poses(shape, kinds=("uniform", "near_pi", "special")))
        s = R.screw()
        moving = ~s.is_identity & ~s.is_translation
        ax = s.axis
        img = R @ ax
        m = 1 + np.linalg.norm(ax.dual, axis=-1, keepdims=True)
        tol_r = 16 * EPS
        tol_d = 1e-14 * m * rho_scale(R)[..., None]
        ok_r = np.abs(img.real - ax.real) <= tol_r
        ok_d = np.abs(img.dual - ax.dual) <= tol_d
        assert np.all((ok_r & ok_d) | ~moving[..., None]), np.max(np.abs(img.dual - ax.dual))
        # pure translations: R moves the (through-origin) axis along itself, direction fixed
        tr = s.is_translation
        if np.any(tr):
            assert np.all(np.abs(img.real - ax.real)[tr] <= tol_r)
            assert np.all(np.abs(img.dual - ax.dual)[tr] <= tol_d[tr])

    @over_shapes
    @given(data=st.data())
    def test_change_of_frame(self, shape: tuple[int, ...], data: Any) -> None:
        """screw(C R C⁻¹) = screw(R).transform(C): the axis moves as a line, α and d stay."""
        p, u, a, d = data.draw(screws(shape, lo=0.05, hi=np.pi - 0.05))
        R = np_screw_pose(p, u, a, d)
        C = data.draw(poses(shape))
        got = (C @ R @ C.inv()).screw()
        want = R.screw().transform(C)
        assert isinstance(want, dk.Screw) and want.shape == shape
        sc = (rho_scale(R) * rho_scale(C) ** 2)[..., None]
        np.testing.assert_allclose(got.angle, want.angle, rtol=1e-13)
        np.testing.assert_allclose(got.angle, a, rtol=1e-13)
        assert np.all(np.abs(got.slide - want.slide) <= 1e-13 * sc[..., 0])
        assert np.all(np.abs(got.direction - want.direction) <= 1e-13)
        assert np.all(np.abs(got.moment - want.moment) <= 1e-12 * sc)
        # and want's axis really is C applied to the axis: it passes through C(p)
        Cp = C.apply(p)
        assert np.all(want.distance_to(Cp) <= 1e-12 * sc[..., 0])

    @over_shapes
    @given(data=st.data())
    def test_round_trip_from_point_direction(self, shape: tuple[int, ...], data: Any) -> None:
        """Screw.from_point_direction → Displacement.from_screw → screw() gives it back."""
        p, u, a, d = data.draw(screws(shape))
        length = np.exp(np.random.default_rng(0).uniform(-3, 3, shape))[..., None]
        s = dk.Screw.from_point_direction(p, u * length, a, d)
        np.testing.assert_allclose(s.direction, u, rtol=0, atol=4 * EPS)
        np.testing.assert_allclose(s.moment, np.cross(p, u), rtol=0,
                                   atol=4 * EPS * (1 + np.abs(p).max()))
        R = D.from_screw(s)
        # the pose is x ↦ Q(x − p) + p + d u
        assert np.all(np.abs(R.as_matrix() - np_screw_pose(p, u, a, d).as_matrix())
                      <= 1e-13 * (1 + np.abs(p).max() + np.abs(d).max()))
        back = R.screw()
        sc = 1 + np.linalg.norm(p, axis=-1) + np.abs(d)
        np.testing.assert_allclose(back.angle, a, rtol=1e-13)
        assert np.all(np.abs(back.slide - d) <= 1e-13 * sc)
        assert np.all(np.abs(back.direction - u) <= 1e-12 / np.minimum(a, np.pi - a)[..., None])
        assert np.all(back.distance_to(p) <= 1e-12 * sc / np.minimum(a, 1.0))
        np.testing.assert_allclose(back.pitch, d / a, rtol=1e-10, atol=1e-13 * np.max(sc / a))
        # ψ = α u = αu + ε(d u + α u0)
        psi = back.as_dual_vector()
        log = R.log()
        assert np.all(np.abs(psi.real - log.real) <= 1e-14)
        assert np.all(np.abs(psi.dual - log.dual) <= 1e-13 * sc[..., None])

    def test_equivalent_screws(self) -> None:
        """(−α, d) about u is (α, −d) about −u; α + 2π is α."""
        p, u = np.array([0.3, -1.0, 2.0]), np.array([0.0, 0.6, 0.8])
        R = D.from_screw(dk.Screw.from_point_direction(p, u, 1.1, 0.4))
        for s in (dk.Screw.from_point_direction(p, -u, -1.1, -0.4),
                  dk.Screw.from_point_direction(p, u, 1.1 + 2 * np.pi, 0.4)):
            np.testing.assert_allclose(D.from_screw(s).as_matrix(), R.as_matrix(), atol=1e-14)
        back = D.from_screw(dk.Screw.from_point_direction(p, u, -1.1, 0.4)).screw()
        np.testing.assert_allclose(back.direction, -u, atol=1e-15)
        assert back.angle == pytest.approx(1.1) and back.slide == pytest.approx(-0.4)

    def test_inverse_reverses_the_axis(self, rng: np.random.Generator) -> None:
        p, u = rng.standard_normal((6, 3)), unit(rng, (6,))
        a, d = rng.uniform(0.1, 3.0, 6), rng.standard_normal(6)
        R = np_screw_pose(p, u, a, d)
        s, si = R.screw(), R.inv().screw()
        np.testing.assert_allclose(si.direction, -s.direction, atol=1e-14)
        np.testing.assert_allclose(si.moment, -s.moment, atol=1e-13)
        np.testing.assert_allclose(si.angle, s.angle, rtol=1e-14)
        np.testing.assert_allclose(si.slide, s.slide, atol=1e-13)

    def test_screw_at_pi(self) -> None:
        """α = π: u0 = ½ ρ×u; the axis is the same line for either sign."""
        u = np.array([0.3, -0.8, 0.52])
        u /= np.linalg.norm(u)
        p, d = np.array([0.7, -1.3, 0.4]), 0.45
        Q = 2 * np.outer(u, u) - np.eye(3)
        rho = p - Q @ p + d * u
        s = make(Q[None], rho[None])[0].screw()
        assert s.angle == pytest.approx(np.pi, abs=4 * EPS)
        sign = np.sign(s.direction @ u)
        np.testing.assert_allclose(s.direction, sign * u, atol=4 * EPS)
        np.testing.assert_allclose(s.slide, sign * d, atol=1e-15)
        np.testing.assert_allclose(s.moment, 0.5 * np.cross(rho, s.direction), atol=1e-15)
        assert s.distance_to(p) <= 1e-15


# ----------------------------------------------------------- Theorem 5, eq. 27–29
class TestDualRodrigues:
    @over_shapes
    @given(data=st.data())
    def test_theorem_5(self, shape: tuple[int, ...], data: Any) -> None:
        """R = I + sin α ũ + (1 − cos α) ũ² on the dual angle α + ε d and the axis line."""
        R = data.draw(poses(shape, kinds=("uniform", "near_pi", "special")))
        s = R.screw()
        keep = ~s.is_identity
        alpha = s.dual_angle
        U = dk.dual.spin(s.axis)
        rhs = (dk.DualTensor.identity(shape) + U * dk.dual.sin(alpha)
               + (U @ U) * (1 - dk.dual.cos(alpha)))
        sc = (rho_scale(R) * (1 + np.linalg.norm(s.moment, axis=-1)))[..., None, None]
        er = np.abs(rhs.real - R.real)
        ed = np.abs(rhs.dual - R.dual)
        assert np.all((er <= 16 * EPS) | ~keep[..., None, None])
        assert np.all((ed <= 1e-14 * sc) | ~keep[..., None, None]), np.max(ed / sc)

    @over_shapes
    @given(data=st.data())
    def test_invariants(self, shape: tuple[int, ...], data: Any) -> None:
        """vect R = sin α u and trace R = 1 + 2 cos α, both as dual quantities."""
        R = data.draw(poses(shape))
        s = R.screw()
        keep = ~s.is_identity
        v = R.vect()
        want = s.axis * dk.dual.sin(s.dual_angle)
        sc = (rho_scale(R) * (1 + np.linalg.norm(s.moment, axis=-1)))[..., None]
        assert np.all((np.abs(v.real - want.real) <= 16 * EPS) | ~keep[..., None])
        assert np.all((np.abs(v.dual - want.dual) <= 1e-14 * sc) | ~keep[..., None])
        tr = R.trace()
        want_t = 1 + 2 * dk.dual.cos(s.dual_angle)
        np.testing.assert_allclose(tr.real, want_t.real, rtol=0, atol=16 * EPS)
        assert np.all(np.abs(tr.dual - want_t.dual) <= 1e-14 * rho_scale(R))
        # trace Du R = −2 d sin α: the slide enters the trace only with the rotation
        np.testing.assert_allclose(tr.dual, -2 * s.slide * np.sin(s.angle), rtol=0,
                                   atol=1e-14 * float(np.max(rho_scale(R))))

    def test_theorem_5_formulas_for_d_and_u0(self, rng: np.random.Generator) -> None:
        """d = ρ·u and u0 = ½ ρ×u + ½ cot(α/2) u×(ρ×u)."""
        p, u = rng.standard_normal((8, 3)), unit(rng, (8,))
        a, d = rng.uniform(0.1, 3.0, 8), rng.standard_normal(8)
        R = np_screw_pose(p, u, a, d)
        s = R.screw()
        rho = R.translation
        np.testing.assert_allclose(s.slide, np.sum(rho * s.direction, -1), atol=1e-14)
        rxu = np.cross(rho, s.direction)
        u0 = 0.5 * rxu + 0.5 / np.tan(a / 2)[:, None] * np.cross(s.direction, rxu)
        np.testing.assert_allclose(s.moment, u0, atol=1e-13)
        np.testing.assert_allclose(s.moment, np.cross(p, u), atol=1e-13)


# ------------------------------------------------------- special displacements
class TestSpecial:
    @pytest.mark.parametrize("rho", [[1.0, 2.0, 3.0], [0.0, 0.0, -1e-12], [1e3, -2e3, 5.0]])
    def test_pure_translation(self, rho: list[float]) -> None:
        r = np.asarray(rho)
        for R in (make(np.eye(3)[None], r[None])[0],
                  D.from_matrix(np.block([[np.eye(3), r[:, None]], [np.zeros((1, 3)), 1.0]])),
                  D.exp(dk.DualVector(np.zeros(3), r))):
            s = R.screw()
            assert bool(s.is_translation) and not bool(s.is_identity)
            assert s.angle == 0.0
            assert s.slide == pytest.approx(np.linalg.norm(r), rel=4 * EPS)
            np.testing.assert_allclose(s.direction, r / np.linalg.norm(r), rtol=0, atol=4 * EPS)
            np.testing.assert_array_equal(s.point, np.zeros(3))  # axis through the origin
            np.testing.assert_array_equal(s.moment, np.zeros(3))
            assert s.pitch == np.inf
            np.testing.assert_array_equal(R.log().real, np.zeros(3))
            np.testing.assert_array_equal(R.log().dual, r)
            back = D.from_screw(s)
            np.testing.assert_allclose(back.translation, r, rtol=4 * EPS)
            np.testing.assert_array_equal(back.rotation, np.eye(3))

    def test_identity(self) -> None:
        for R in (D.identity(), D.identity((2, 1))[1, 0], D.exp(dk.DualVector(np.zeros(3))),
                  D.from_matrix(np.eye(4))):
            s = R.screw()
            assert bool(s.is_identity) and not bool(s.is_translation)
            assert s.angle == 0.0 and s.slide == 0.0
            assert np.all(np.isnan(s.direction)) and np.all(np.isnan(s.moment))
            assert np.isnan(s.pitch)
            np.testing.assert_array_equal(s.as_dual_vector().real, np.zeros(3))
            np.testing.assert_array_equal(s.as_dual_vector().dual, np.zeros(3))
            np.testing.assert_array_equal(D.from_screw(s).as_matrix(), np.eye(4))

    def test_identity_and_translation_in_a_batch(self) -> None:
        T = np.tile(np.eye(4), (3, 1, 1))
        T[1, :3, 3] = [0.0, 3.0, 4.0]
        T[2, :3, :3] = np_rodrigues(np.array([0.0, 0.0, 1.0]), np.array(0.5))
        s = D.from_matrix(T).screw()
        assert s.is_identity.tolist() == [True, False, False]
        assert s.is_translation.tolist() == [False, True, False]
        np.testing.assert_allclose(s.direction[1], [0.0, 0.6, 0.8])
        np.testing.assert_allclose(s.direction[2], [0.0, 0.0, 1.0])
        assert s.pitch[1] == np.inf and np.isnan(s.pitch[0]) and s.pitch[2] == 0.0

    @pytest.mark.parametrize("alpha", [1e-12, 1e-10, 1e-8])
    @pytest.mark.parametrize("axis", [[0.0, 0.0, 1.0], [0.3, -0.8, 0.52]], ids=str)
    def test_tiny_rotation_is_not_a_translation(self, alpha: float, axis: list[float]) -> None:
        u = np.asarray(axis) / np.linalg.norm(axis)
        p = np.cross(u, [1.0, 2.0, 0.5])  # a point of the axis, off the origin
        R = np_screw_pose(p[None], u[None], np.array([alpha]), np.array([0.0]))[0]
        s = R.screw()
        assert not bool(s.is_translation) and not bool(s.is_identity)
        assert s.angle == pytest.approx(alpha, rel=1e-14)
        np.testing.assert_allclose(s.direction, u, rtol=0, atol=1e-14)
        assert np.isfinite(s.pitch) and abs(s.pitch) <= 1e-3
        # the axis point is well conditioned here (d = 0): eps · |ρ| / α
        assert s.distance_to(p) <= 64 * EPS * (1 + np.linalg.norm(p))
        np.testing.assert_allclose(R.log().real, alpha * u, rtol=1e-14, atol=0)

    def test_tiny_rotation_with_large_slide(self) -> None:
        """α = 1e-10 with d = 1e3 along the axis: pitch 1e13, not ∞."""
        u = np.array([0.0, 0.6, 0.8])
        R = np_screw_pose(np.zeros((1, 3)), u[None], np.array([1e-10]), np.array([1e3]))[0]
        s = R.screw()
        assert not bool(s.is_translation)
        assert s.angle == pytest.approx(1e-10, rel=1e-13)
        assert s.slide == pytest.approx(1e3, rel=1e-14)
        assert s.pitch == pytest.approx(1e13, rel=1e-13)

    def test_screw_shapes_and_indexing(self, rng: np.random.Generator) -> None:
        R = np_screw_pose(rng.standard_normal((3, 2, 3)), unit(rng, (3, 2)),
                          rng.uniform(0.1, 3, (3, 2)), rng.standard_normal((3, 2)))
        s = R.screw()
        assert s.shape == (3, 2) and len(s) == 3
        assert s.direction.shape == (3, 2, 3) and s.angle.shape == (3, 2)
        one = s[1, 0]
        np.testing.assert_array_equal(one.direction, s.direction[1, 0])
        np.testing.assert_array_equal(one.angle, s.angle[1, 0])
        with pytest.raises(AttributeError):
            s.foo = 1  # type: ignore[attr-defined]
        assert not s.direction.flags.writeable
        assert "Screw" in repr(s[0, 0])

    def test_from_point_direction_broadcasts(self) -> None:
        s = dk.Screw.from_point_direction([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [0.0, 0.0, 2.0],
                                          np.array([0.5, 1.0]), 0.2)
        assert s.shape == (2,)
        np.testing.assert_allclose(s.moment[1], np.cross([1.0, 0, 0], [0, 0, 1.0]))
        with pytest.raises(ValueError):
            dk.Screw.from_point_direction([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 1.0, 0.0)

    def test_dual_angle_and_pitch(self) -> None:
        s = dk.Screw.from_point_direction([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2, 0.3)
        assert float(s.dual_angle.real) == pytest.approx(np.pi / 2)
        assert float(s.dual_angle.dual) == pytest.approx(0.3)
        assert float(s.pitch) == pytest.approx(0.3 / (np.pi / 2))
        np.testing.assert_allclose(s.point, [1.0, 0.0, 0.0], atol=1e-15)
        R = D.from_screw(s)
        np.testing.assert_allclose(R.apply([1.0, 0.0, 5.0]), [1.0, 0.0, 5.3], atol=1e-15)
        np.testing.assert_allclose(R.apply([2.0, 0.0, 0.0]), [1.0, 1.0, 0.3], atol=1e-15)


def test_skew_helper_matches_library() -> None:
    """The test suite's own skew (used to build ρ̃Q) agrees with dk.dual.spin."""
    a = np.array([[1.0, -2.0, 0.5]])
    np.testing.assert_array_equal(np_skew(a), dk.dual.spin(dk.DualVector(a)).real)
