"""ScrewInterpolator: keyframes, constant twists, continuity at the knots, and the peers
(scipy's Slerp and RotationSpline on the rotation part, CubicSpline on translations)."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk

KINDS = ["linear", "cubic"]


def uneven_times(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 1.0, n - 1))])


def random_keyframes(
    rng: np.random.Generator, n: int, step: float = 0.8, batch: tuple[int, ...] = ()
) -> dk.Displacement:
    """A random walk of poses: consecutive rotations about `step` rad apart (< π)."""
    steps = dk.Displacement.exp(
        dk.DualVector(
            step / np.sqrt(3) * rng.standard_normal((n, *batch, 3)),
            rng.standard_normal((n, *batch, 3)),
        )
    )
    return dk.Displacement.random(rng, batch) @ steps.accumulate()


def tight_rotation_spline() -> type:
    sst = pytest.importorskip("scipy.spatial.transform")
    RotationSpline = sst.RotationSpline

    class Tight(RotationSpline):  # scipy's iteration run to convergence, for a strict comparison
        MAX_ITER = 500
        TOL = 1e-15

    return Tight


class TestKeyframesAndScrews:
    @pytest.mark.parametrize("kind", KINDS)
    def test_keyframes_hit(self, rng: np.random.Generator, kind: str) -> None:
        t = uneven_times(rng, 12)
        R = random_keyframes(rng, 12)
        s = dk.ScrewInterpolator(t, R, kind=kind)
        assert np.abs(s(t).as_matrix() - R.as_matrix()).max() < 1e-12
        assert s(t[:-1]) == R[:-1]  # the start of each segment exactly

    @pytest.mark.parametrize("kind", KINDS)
    def test_constant_twist_reproduced(self, rng: np.random.Generator, kind: str) -> None:
        xi = dk.DualVector([0.4, -0.3, 1.5], [0.5, 0.2, -0.7])  # spatial twist of exp(t ξ) R0
        R0 = dk.Displacement.random(rng, (), translation_scale=2.0)
        t = uneven_times(rng, 9)
        s = dk.ScrewInterpolator(t, dk.Displacement.exp(xi * t) @ R0, kind=kind)
        tt = np.linspace(t[0], t[-1], 777)
        truth = dk.Displacement.exp(xi * tt) @ R0
        assert np.abs(s(tt).as_matrix() - truth.as_matrix()).max() < 1e-9
        tw = s.twist(tt)
        assert np.abs(tw.real - xi.real).max() < 1e-9 and np.abs(tw.dual - xi.dual).max() < 1e-9
        body = R0.inv() @ xi
        tb = s.twist(tt, frame="body")
        assert np.abs(tb.real - body.real).max() < 1e-9
        assert np.abs(tb.dual - body.dual).max() < 1e-9
        acc = s.acceleration(tt)
        assert np.abs(acc.real).max() < 1e-9 and np.abs(acc.dual).max() < 1e-9

    def test_linear_is_piecewise_sclerp(self, rng: np.random.Generator) -> None:
        t = uneven_times(rng, 6)
        R = random_keyframes(rng, 6)
        s = dk.ScrewInterpolator(t, R)
        for k in range(5):
            u = rng.uniform(0, 1, 7)
            got = s(t[k] + u * (t[k + 1] - t[k]))
            assert got.allclose(dk.kinematics.sclerp(R[k], R[k + 1], u), rtol=0, atol=1e-13)
            tw = s.twist(t[k] + u * (t[k + 1] - t[k]))
            want = (R[k + 1] @ R[k].inv()).log() * (1.0 / (t[k + 1] - t[k]))
            assert np.allclose(tw.real, want.real, atol=1e-13) and np.allclose(
                tw.dual, want.dual, atol=1e-12
            )

    def test_two_keyframes_cubic_is_linear(self, rng: np.random.Generator) -> None:
        R = random_keyframes(rng, 2)
        tt = np.linspace(0, 2, 11)
        a = dk.ScrewInterpolator([0.0, 2.0], R, kind="cubic")
        b = dk.ScrewInterpolator([0.0, 2.0], R, kind="linear")
        assert a(tt).allclose(b(tt), rtol=0, atol=1e-15)


class TestPeers:
    def test_linear_rotation_is_slerp(self, rng: np.random.Generator) -> None:
        sst = pytest.importorskip("scipy.spatial.transform")
        Rotation = sst.Rotation
        Slerp = sst.Slerp

        t = uneven_times(rng, 15)
        R = random_keyframes(rng, 15, step=1.5)
        tt = np.linspace(t[0], t[-1], 501)
        ref = Slerp(t, Rotation.from_matrix(R.rotation))(tt).as_matrix()
        assert np.abs(dk.ScrewInterpolator(t, R)(tt).rotation - ref).max() < 1e-12

    @pytest.mark.parametrize("step", [0.3, 1.2, 2.5])
    def test_cubic_rotation_is_rotation_spline(self, rng: np.random.Generator, step: float) -> None:
        sst = pytest.importorskip("scipy.spatial.transform")
        Rotation = sst.Rotation

        t = uneven_times(rng, 14)
        R = random_keyframes(rng, 14, step=step)
        s = dk.ScrewInterpolator(t, R, kind="cubic")
        ref = tight_rotation_spline()(t, Rotation.from_matrix(R.rotation))
        tt = np.linspace(t[0], t[-1], 999)
        assert np.abs(s(tt).rotation - ref(tt).as_matrix()).max() < 1e-10
        # scipy's rates are body-frame angular velocity and its derivative
        assert np.abs(s.twist(tt, frame="body").real - ref(tt, 1)).max() < 1e-9
        assert np.abs(s.acceleration(tt, frame="body").real - ref(tt, 2)).max() < 1e-8

    def test_cubic_rotation_against_default_scipy(self, rng: np.random.Generator) -> None:
        sst = pytest.importorskip("scipy.spatial.transform")
        Rotation = sst.Rotation
        RotationSpline = sst.RotationSpline

        t = uneven_times(rng, 10)
        R = random_keyframes(rng, 10, step=0.5)
        tt = np.linspace(t[0], t[-1], 99)
        ref = RotationSpline(t, Rotation.from_matrix(R.rotation))(tt).as_matrix()
        assert np.abs(dk.ScrewInterpolator(t, R, kind="cubic")(tt).rotation - ref).max() < 1e-8

    def test_cubic_translation_is_a_clamped_cubic_spline(self, rng: np.random.Generator) -> None:
        """With Q = I at every keyframe the dual system is the Euclidean cubic spline."""
        CubicSpline = pytest.importorskip("scipy.interpolate").CubicSpline

        t = uneven_times(rng, 11)
        rho = np.cumsum(rng.standard_normal((11, 3)), axis=0)
        R = dk.Displacement.from_rotation_translation(np.eye(3), rho)
        d0 = (rho[1] - rho[0]) / (t[1] - t[0])
        d1 = (rho[-1] - rho[-2]) / (t[-1] - t[-2])
        ref = CubicSpline(t, rho, bc_type=((1, d0), (1, d1)))
        tt = np.linspace(t[0], t[-1], 500)
        s = dk.ScrewInterpolator(t, R, kind="cubic")
        assert np.abs(s(tt).translation - ref(tt)).max() < 1e-12 * (1 + np.abs(rho).max())
        assert np.abs(s.twist(tt, frame="body").dual - ref(tt, 1)).max() < 1e-11
        assert np.abs(s.acceleration(tt, frame="body").dual - ref(tt, 2)).max() < 1e-10


class TestContinuity:
    @pytest.mark.parametrize("step", [0.3, 1.5])
    def test_cubic_is_c2_at_the_knots(self, rng: np.random.Generator, step: float) -> None:
        t = uneven_times(rng, 12)
        R = random_keyframes(rng, 12, step=step)
        s = dk.ScrewInterpolator(t, R, kind="cubic")
        k = t[1:-1]
        d = 1e-6
        acc = s.acceleration(k)
        for part in ("real", "dual"):
            tp, tm = getattr(s.twist(k + d), part), getattr(s.twist(k - d), part)
            a = getattr(acc, part)
            scale = 1 + np.abs(a).max()
            # twist(k ± d) = twist(k) ± d acc(k) + O(d²): a jump would show as an O(1) residual
            assert np.abs(tp - tm - 2 * d * a).max() < 1e-9 * scale
        d = 1e-9
        for part in ("real", "dual"):
            ap, am = getattr(s.acceleration(k + d), part), getattr(s.acceleration(k - d), part)
            assert np.abs(ap - am).max() < 1e-6 * (1 + np.abs(ap).max())

    def test_linear_twist_jumps(self, rng: np.random.Generator) -> None:
        t = uneven_times(rng, 5)
        R = random_keyframes(rng, 5)
        s = dk.ScrewInterpolator(t, R)
        jump = np.abs(s.twist(t[1:-1] + 1e-9).real - s.twist(t[1:-1] - 1e-9).real).max()
        assert jump > 1e-3  # piecewise constant twists: a jump, as documented
        assert np.array_equal(s.acceleration(t).real, np.zeros((5, 3)))

    @pytest.mark.parametrize("kind", KINDS)
    def test_twist_is_the_derivative_of_the_poses(
        self, rng: np.random.Generator, kind: str
    ) -> None:
        t = uneven_times(rng, 8)
        R = random_keyframes(rng, 8, step=1.0)
        s = dk.ScrewInterpolator(t, R, kind=kind)
        # interior of the segments (for "linear" the twist jumps at the knots)
        tt = (t[:-1] + np.diff(t) * rng.uniform(0.2, 0.8, (5, 7))).ravel()
        h = 1e-5
        fd = (s(tt + h) @ s(tt - h).inv()).log() * (1 / (2 * h))
        tw = s.twist(tt)
        assert np.abs(tw.real - fd.real).max() < 1e-7 * (1 + np.abs(tw.real).max())
        assert np.abs(tw.dual - fd.dual).max() < 1e-7 * (1 + np.abs(tw.dual).max())
        fa = (s.twist(tt + h) - s.twist(tt - h)) * (1 / (2 * h))
        acc = s.acceleration(tt)
        assert np.abs(acc.real - fa.real).max() < 1e-6 * (1 + np.abs(acc.real).max())
        assert np.abs(acc.dual - fa.dual).max() < 1e-6 * (1 + np.abs(acc.dual).max())
        # and the spatial acceleration is vect(R̈ R⁻¹) (conventions): the body one moved by R
        assert s.acceleration(tt).allclose(
            s(tt) @ s.acceleration(tt, frame="body"), rtol=1e-12, atol=1e-12
        )


@pytest.mark.parametrize("m", [1, 2, 3, 4, 5, 7, 8, 16, 33])
def test_block_cyclic_reduction(rng: np.random.Generator, m: int) -> None:
    """The spline's block-tridiagonal solver against a dense solve (2 systems at once)."""
    from dualkin.kinematics.interpolate import _BlockTridiagonal

    L, U = rng.standard_normal((2, m, 3, 3)), rng.standard_normal((2, m, 3, 3))
    D = rng.standard_normal((2, m, 3, 3)) + 8.0 * np.eye(3)  # block diagonally dominant
    b = rng.standard_normal((2, m, 3))
    x = _BlockTridiagonal(L, D, U).solve(b)
    for i in range(2):
        A = np.zeros((3 * m, 3 * m))
        for j in range(m):
            A[3 * j : 3 * j + 3, 3 * j : 3 * j + 3] = D[i, j]
            if j > 0:
                A[3 * j : 3 * j + 3, 3 * j - 3 : 3 * j] = L[i, j]
            if j < m - 1:
                A[3 * j : 3 * j + 3, 3 * j + 3 : 3 * j + 6] = U[i, j]
        assert np.allclose(x[i].ravel(), np.linalg.solve(A, b[i].ravel()), rtol=0, atol=1e-13)


class TestApi:
    def test_shapes(self, rng: np.random.Generator) -> None:
        t = uneven_times(rng, 6)
        s = dk.ScrewInterpolator(t, random_keyframes(rng, 6), kind="cubic")
        assert s(0.3).shape == ()
        assert s(np.full((3, 4), 0.3)).shape == (3, 4)
        assert s.twist(np.full((2,), 0.3)).shape == (2,)
        assert s.kind == "cubic" and s.extrapolate is False and s.poses.shape == (6,)
        assert np.array_equal(s.times, t)
        assert "cubic" in repr(s)

    @pytest.mark.parametrize("seed", [0, 1, 2])
    def test_batch_of_trajectories(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        t = uneven_times(rng, 7)
        R = random_keyframes(rng, 7, batch=(2, 3))
        tt = np.linspace(t[0], t[-1], 13)
        for kind in KINDS:
            s = dk.ScrewInterpolator(t, R, kind=kind)
            out = s(tt)
            assert out.shape == (13, 2, 3)
            acc = s.acceleration(tt)
            for i, j in ((0, 0), (1, 2)):
                one = dk.ScrewInterpolator(t, R[:, i, j], kind=kind)
                assert out[:, i, j].allclose(one(tt), rtol=0, atol=1e-12)
                assert acc[:, i, j].allclose(one.acceleration(tt), rtol=1e-9, atol=1e-9)

    def test_bad_times(self, rng: np.random.Generator) -> None:
        R = random_keyframes(rng, 4)
        for bad in ([0.0, 1.0, 1.0, 2.0], [0.0, 2.0, 1.0, 3.0], [0.0, 1.0, np.nan, 2.0]):
            with pytest.raises(ValueError, match=r"increasing|finite"):
                dk.ScrewInterpolator(bad, R)
        with pytest.raises(ValueError, match="length"):
            dk.ScrewInterpolator([0.0, 1.0, 2.0], R)
        with pytest.raises(ValueError, match="1-D"):
            dk.ScrewInterpolator(np.zeros((2, 2)), R)
        with pytest.raises(ValueError, match="at least 2"):
            dk.ScrewInterpolator([0.0], R[:1])
        with pytest.raises(ValueError, match="kind"):
            dk.ScrewInterpolator([0, 1, 2, 3], R, kind="quadratic")  # type: ignore[arg-type]
        with pytest.raises(TypeError):
            dk.ScrewInterpolator([0, 1, 2, 3], R.as_matrix())  # type: ignore[arg-type]

    def test_nan_keyframe(self, rng: np.random.Generator) -> None:
        R = random_keyframes(rng, 4)
        rho = np.array(R.translation)
        rho[2, 0] = np.nan
        with pytest.raises(ValueError, match="finite"):
            dk.ScrewInterpolator([0, 1, 2, 3], dk.Displacement._new(np.array(R.rotation), rho))

    @pytest.mark.parametrize("kind", KINDS)
    def test_outside_the_range(self, rng: np.random.Generator, kind: str) -> None:
        xi = dk.DualVector([0.0, 0.2, 1.0], [0.3, 0.0, 0.1])
        t = uneven_times(rng, 5)
        s = dk.ScrewInterpolator(t, dk.Displacement.exp(xi * t), kind=kind)
        for bad in (t[0] - 1e-9, t[-1] + 0.5):
            with pytest.raises(ValueError, match="outside"):
                s(bad)
            with pytest.raises(ValueError, match="outside"):
                s.twist([t[1], bad])
        e = dk.ScrewInterpolator(t, dk.Displacement.exp(xi * t), kind=kind, extrapolate=True)
        tt = np.array([t[0] - 0.5, t[-1] + 0.7])
        assert e(tt).allclose(dk.Displacement.exp(xi * tt), rtol=0, atol=1e-12)  # continued screws

    def test_immutable_and_float32(self, rng: np.random.Generator) -> None:
        R = random_keyframes(rng, 5).astype(np.float32)
        s = dk.ScrewInterpolator(np.arange(5.0), R, kind="cubic")
        with pytest.raises(AttributeError):
            s.kind = "linear"  # type: ignore[misc]
        with pytest.raises(ValueError):
            s.times[0] = 3.0
        assert s(1.5).dtype == np.float32 and s.twist(1.5).dtype == np.float32
