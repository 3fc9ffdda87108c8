"""DualQuaternion: algebra, the map to displacements, pytransform3d's dual quaternion
functions, exp/log/power, and dual-quaternion linear blending."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

import dualkin as dk
from strategies import batch_shapes, seeds

DQ = dk.DualQuaternion


def unit_dqs(
    rng: np.random.Generator, shape: int | tuple[int, ...], random_sign: bool = True
) -> tuple[dk.Displacement, dk.DualQuaternion]:
    R = dk.Displacement.random(rng, shape, translation_scale=2.0)
    q = DQ.from_displacement(R)
    if random_sign:
        q = q * np.where(rng.random(R.shape) < 0.5, -1.0, 1.0)
    return R, q


def general_dqs(rng: np.random.Generator, shape: tuple[int, ...]) -> dk.DualQuaternion:
    return DQ(rng.standard_normal((*shape, 4)), rng.standard_normal((*shape, 4)))


def close(a: dk.DualQuaternion, b: dk.DualQuaternion, tol: float = 1e-13) -> bool:
    return bool(np.abs(a.as_array() - b.as_array()).max() <= tol)


def same_pose(a: dk.DualQuaternion, b: dk.DualQuaternion, tol: float = 1e-13) -> bool:
    s = np.where(np.sum(a.real * b.real, axis=-1) < 0, -1.0, 1.0)
    return close(a, b * s, tol)


class TestPytransform3d:
    @pytest.fixture(autouse=True)
    def _pt(self) -> None:
        self.pt = pytest.importorskip("pytransform3d.transformations")

    def test_product(self, rng: np.random.Generator) -> None:
        _, p = unit_dqs(rng, 40)
        _, q = unit_dqs(rng, 40)
        ref = [
            self.pt.concatenate_dual_quaternions(a, b)
            for a, b in zip(p.as_array(), q.as_array(), strict=True)
        ]
        assert np.abs((p * q).as_array() - ref).max() < 1e-14

    def test_conjugate(self, rng: np.random.Generator) -> None:
        q = general_dqs(rng, (20,))
        ref = [self.pt.dq_q_conj(a, unit=False) for a in q.as_array()]
        assert np.array_equal(q.conjugate().as_array(), np.array(ref))
        both = [self.pt.dq_conj(a, unit=False) for a in q.as_array()]
        assert np.array_equal(q.conjugate().dual_conjugate().as_array(), np.array(both))

    def test_power(self, rng: np.random.Generator) -> None:
        _, q = unit_dqs(rng, 60)  # both signs: the power is that of the displacement
        t = rng.uniform(-1.5, 2.5, 60)
        ref = [self.pt.dual_quaternion_power(a, ti) for a, ti in zip(q.as_array(), t, strict=True)]
        assert np.abs((q**t).as_array() - ref).max() < 1e-13

    def test_apply(self, rng: np.random.Generator) -> None:
        R, q = unit_dqs(rng, 40)
        p = 3.0 * rng.standard_normal((40, 3))
        ref = [self.pt.dq_prod_vector(a, b) for a, b in zip(q.as_array(), p, strict=True)]
        assert np.abs(q.apply(p) - ref).max() < 1e-13
        assert np.abs(q.apply(p) - R.apply(p)).max() < 1e-13

    def test_sclerp(self, rng: np.random.Generator) -> None:
        _, p = unit_dqs(rng, 40)
        _, q = unit_dqs(rng, 40)
        t = rng.uniform(0, 1, 40)
        ours = p * (p.conjugate() * q) ** t
        ref = [
            self.pt.dual_quaternion_sclerp(a, b, ti)
            for a, b, ti in zip(p.as_array(), q.as_array(), t, strict=True)
        ]
        assert np.abs(ours.as_array() - ref).max() < 1e-13

    def test_from_transform(self, rng: np.random.Generator) -> None:
        R = dk.Displacement.random(rng, 10, translation_scale=2.0)
        q = DQ.from_displacement(R)
        for i in range(10):
            ref = self.pt.dual_quaternion_from_transform(R[i].as_matrix())
            assert same_pose(q[i], DQ.from_array(ref), 1e-14)


class TestDisplacements:
    def test_product_is_composition(self, rng: np.random.Generator) -> None:
        A, p = unit_dqs(rng, 30)
        B, q = unit_dqs(rng, 30)
        assert (p * q).as_displacement().allclose(A @ B, rtol=0, atol=1e-13)
        assert p.inv().as_displacement().allclose(A.inv(), rtol=0, atol=1e-13)
        assert close(p.inv(), p.conjugate(), 1e-15)  # unit: the inverse is the conjugate

    def test_round_trip(self, rng: np.random.Generator) -> None:
        R, q = unit_dqs(rng, (3, 4), random_sign=False)
        assert q.shape == (3, 4)
        assert q.as_displacement().allclose(R, rtol=0, atol=1e-14)
        assert np.all(q.real[..., 0] >= 0)
        assert (-q).as_displacement().allclose(R, rtol=0, atol=1e-14)

    def test_log_is_half_the_screw_vector(self, rng: np.random.Generator) -> None:
        R, q = unit_dqs(rng, 50, random_sign=False)
        psi = R.log()
        L = q.log()
        assert np.abs(L.real[..., 0]).max() < 1e-15 and np.abs(L.dual[..., 0]).max() < 1e-15
        assert np.allclose(L.real[..., 1:], psi.real / 2, rtol=0, atol=1e-14)
        assert np.allclose(L.dual[..., 1:], psi.dual / 2, rtol=0, atol=1e-13)

    def test_from_screw(self, rng: np.random.Generator) -> None:
        R, q = unit_dqs(rng, 30, random_sign=False)
        assert close(DQ.from_screw(R.screw()), q, 1e-14)
        ident = DQ.from_screw(dk.Displacement.identity().screw())
        assert ident == DQ.identity()
        trans = dk.Displacement.from_rotation_translation(np.eye(3), [0.0, 3.0, 4.0])
        assert close(DQ.from_screw(trans.screw()), DQ.from_displacement(trans), 1e-15)
        s = dk.Screw.from_point_direction([1.0, 0, 0], [0, 0, 1.0], 2 * np.pi, 0.0)
        assert close(DQ.from_screw(s), -DQ.identity(), 1e-15)  # a full turn is −1

    def test_power_and_sqrt(self, rng: np.random.Generator) -> None:
        R, q = unit_dqs(rng, 40)
        t = rng.uniform(-2, 2, 40)
        assert (q**t).as_displacement().allclose(R.power(t), rtol=0, atol=1e-12)
        r = q.sqrt()
        assert np.all(r.real[..., 0] >= 0)
        assert same_pose(r * r, q)
        assert (r.as_displacement()).allclose(R.power(0.5), rtol=0, atol=1e-13)
        assert close((-q) ** t, q**t, 1e-14)  # −q is the same displacement

    def test_pure_translation_and_identity(self) -> None:
        T = dk.Displacement.from_rotation_translation(np.eye(3), [1.0, 2.0, 3.0])
        q = DQ.from_displacement(T)
        assert np.array_equal(q.log().dual, [0.0, 0.5, 1.0, 1.5])
        assert close(q**0.5, DQ.from_displacement(T.power(0.5)), 1e-15)
        assert DQ.identity().log() == DQ(np.zeros(4), np.zeros(4))
        assert np.all(np.isnan(DQ([-1.0, 0, 0, 0]).log().real[1:]))  # a full turn: no principal log


class TestAlgebra:
    @given(batch_shapes, seeds)
    def test_ring_identities(self, shape: tuple[int, ...], seed: int) -> None:
        rng = np.random.default_rng(seed)
        p, q, r = general_dqs(rng, shape), general_dqs(rng, shape), general_dqs(rng, shape)
        scale = (
            1e-12
            * (1 + np.abs(p.as_array()).max() * np.abs(q.as_array()).max())
            * (1 + np.abs(r.as_array()).max())
        )
        assert np.abs(((p * q) * r - p * (q * r)).as_array()).max() < scale
        assert np.abs((p * (q + r) - (p * q + p * r)).as_array()).max() < scale
        assert close((p * q).conjugate(), q.conjugate() * p.conjugate(), 1e-12)
        assert close((p * q).dual_conjugate(), p.dual_conjugate() * q.dual_conjugate(), 1e-12)
        npq, n_p, n_q = (p * q).norm(), p.norm(), q.norm()
        prod = n_p * n_q
        assert np.allclose(npq.real, prod.real, rtol=1e-12) and np.allclose(
            npq.dual, prod.dual, rtol=1e-10, atol=1e-12
        )
        ident = DQ.identity(shape)
        assert close(p * p.inv(), ident, 1e-11) and close(p.inv() * p, ident, 1e-11)
        u = p.normalized()
        assert np.allclose(u.norm().real, 1.0, rtol=0, atol=1e-14)
        assert np.allclose(u.norm().dual, 0.0, rtol=0, atol=1e-14)
        assert (p * q).shape == shape and p.norm().shape == shape

    def test_scalars(self, rng: np.random.Generator) -> None:
        q = general_dqs(rng, (5,))
        c = rng.uniform(1, 2, 5)
        assert np.allclose((q * c).as_array(), q.as_array() * c[:, None])
        assert (c * q) == (q * c) and (2.0 * q) == (q * 2.0)
        d = dk.DualNumber(c, rng.standard_normal(5))
        qd = d * q
        assert np.allclose(qd.real, c[:, None] * q.real)
        assert np.allclose(qd.dual, c[:, None] * q.dual + d.dual[:, None] * q.real)
        assert close((q / d) * d, q, 1e-13)
        assert close(q + q, q * 2.0, 0.0) and close(q - q, q * 0.0, 0.0)

    def test_norm_of_a_unit(self, rng: np.random.Generator) -> None:
        _, q = unit_dqs(rng, 20)
        n = q.norm()
        assert np.allclose(n.real, 1, rtol=0, atol=1e-15) and np.allclose(
            n.dual, 0, rtol=0, atol=1e-15
        )

    def test_exp_log(self, rng: np.random.Generator) -> None:
        q = general_dqs(rng, (50,))
        assert close(q.log().exp(), q, 1e-12 * np.abs(q.as_array()).max())
        _, u = unit_dqs(rng, 50)
        assert close(u.log().exp(), u, 1e-13)
        # exp of pure dual quaternions of every size, including tiny and zero rotation parts
        for s in (0.0, 1e-12, 1e-6, 0.3, 1.4, 3.0):  # half angles below π
            x = rng.standard_normal((20, 3))
            x /= np.linalg.norm(x, axis=1, keepdims=True)
            pure = DQ(
                np.concatenate([np.zeros((20, 1)), s * x], -1),
                np.concatenate([np.zeros((20, 1)), rng.standard_normal((20, 3))], -1),
            )
            e = pure.exp()
            psi = dk.DualVector(2 * pure.real[:, 1:], 2 * pure.dual[:, 1:])
            assert e.as_displacement().allclose(dk.Displacement.exp(psi), rtol=0, atol=1e-13)
            assert close(e.log(), pure, 1e-13)

    def test_errors(self) -> None:
        z = DQ(np.zeros(4), [1.0, 0, 0, 0])
        for f in (z.inv, z.normalized, z.log):
            with pytest.raises(dk.errors.ZeroDivisorError):
                f()
        with pytest.raises(dk.errors.ZeroDivisorError):
            z**0.5
        with pytest.raises(dk.errors.NotOrthogonalError):
            DQ([2.0, 0, 0, 0]).apply([0.0, 0, 0])
        with pytest.raises(dk.errors.NotOrthogonalError):
            DQ([2.0, 0, 0, 0]).as_displacement()
        with pytest.raises(ValueError, match=r"\(\.\.\., 4\)"):
            DQ(np.zeros(3))
        with pytest.raises(ValueError, match="8"):
            DQ.from_array(np.zeros(7))
        with pytest.raises(TypeError):
            DQ.from_displacement(np.eye(4))  # type: ignore[arg-type]

    def test_immutable_and_batched(self, rng: np.random.Generator) -> None:
        q = general_dqs(rng, (3, 2))
        with pytest.raises(AttributeError):
            q.foo = 1  # type: ignore[attr-defined]
        with pytest.raises(ValueError):
            q.real[0, 0, 0] = 1.0
        assert q[1].shape == (2,) and q[:, 0].shape == (3,)
        assert q.reshape(6).shape == (6,)
        assert DQ.from_array(q.as_array(scalar_first=False), scalar_first=False) == q
        assert q.astype(np.float32).dtype == np.float32

    def test_float32(self, rng: np.random.Generator) -> None:
        _, q = unit_dqs(rng, 5)
        q32 = q.astype(np.float32)
        assert (q32 * q32).dtype == np.float32
        assert (q32**0.5).dtype == np.float32
        assert q32.apply(np.zeros((5, 3), np.float32)).dtype == np.float32


class TestBlend:
    def test_midpoint_is_sclerp(self, rng: np.random.Generator) -> None:
        A, p = unit_dqs(rng, 50)
        B, q = unit_dqs(rng, 50)
        stacked = DQ(np.stack([p.real, q.real], -2), np.stack([p.dual, q.dual], -2))
        mid = DQ.blend(stacked, [0.5, 0.5])
        assert mid.shape == (50,)
        n = mid.norm()  # exactly unit in the dual-number norm
        assert np.abs(n.real - 1).max() < 1e-15 and np.abs(n.dual).max() < 1e-15
        assert same_pose(mid, DQ.from_displacement(dk.kinematics.sclerp(A, B, 0.5)), 1e-14)
        assert mid.as_displacement().allclose(dk.kinematics.sclerp(A, B, 0.5), rtol=0, atol=1e-13)
        assert same_pose(DQ.blend([p, q]), mid, 0.0)  # a list, default equal weights

    def test_other_weights_stay_on_the_screw_axis(self, rng: np.random.Generator) -> None:
        """DLB of p and q is p·exp(φ̂ û) about the screw axis û of p* q (Kavan et al.).

        (1 − w) + w (cos(θ̂/2) + û sin(θ̂/2)) has its vector part along û, so after the
        dual-norm normalisation it is a screw about the same line, by a dual angle φ̂ =
        atan2(w sin(θ̂/2), 1 − w + w cos(θ̂/2)); only w = ½ gives φ̂ = θ̂/4 (ScLERP's midpoint).
        """
        A, p = unit_dqs(rng, 20)
        B, q = unit_dqs(rng, 20)
        w = 0.2
        b = DQ.blend([p, q], [1 - w, w])
        rel = (A.inv() @ b.as_displacement()).screw()
        full = (A.inv() @ B).screw()
        assert np.allclose(rel.direction, full.direction, atol=1e-12)
        assert np.allclose(rel.moment, full.moment, atol=1e-11)
        th = dk.DualNumber(full.angle, full.slide) * 0.5
        phi = dk.dual.arctan2(dk.dual.sin(th) * w, dk.dual.cos(th) * w + (1 - w))
        assert np.allclose(rel.angle, 2 * phi.real, atol=1e-12)
        assert np.allclose(rel.slide, 2 * phi.dual, atol=1e-12)

    def test_antipodal_and_one_hot(self, rng: np.random.Generator) -> None:
        _, q = unit_dqs(rng, (7, 4))
        w = rng.uniform(0, 1, (7, 4))
        flipped = q * np.where(rng.random((7, 4)) < 0.5, -1.0, 1.0)
        assert same_pose(DQ.blend(q, w), DQ.blend(flipped, w), 1e-14)
        one = np.zeros(4)
        one[2] = 1.0
        assert same_pose(DQ.blend(q, one), q[:, 2], 1e-15)
        assert same_pose(DQ.blend(q, 5 * w), DQ.blend(q, w), 1e-15)  # scale free

    def test_skinning_shapes(self, rng: np.random.Generator) -> None:
        _, bones = unit_dqs(rng, 5)  # 5 bone transforms
        w = rng.dirichlet(np.ones(5), 100)  # 100 vertices
        out = DQ.blend(bones, w)
        assert out.shape == (100,)
        assert np.allclose(out.norm().real, 1.0, atol=1e-15) and np.allclose(
            out.norm().dual, 0.0, atol=1e-15
        )
        v = rng.standard_normal((100, 3))
        assert out.apply(v).shape == (100, 3)

    def test_bad_blends(self, rng: np.random.Generator) -> None:
        _, q = unit_dqs(rng, 3)
        with pytest.raises(ValueError, match="weights"):
            DQ.blend(q, [1.0, 2.0])
        with pytest.raises(ValueError, match="finite"):
            DQ.blend(q, [1.0, np.nan, 1.0])
        with pytest.raises(dk.errors.ZeroDivisorError, match="cancel"):
            DQ.blend([q[0], q[0]], [1.0, -1.0])
        with pytest.raises(TypeError):
            DQ.blend([q[0], np.eye(4)], [1.0, 1.0])  # type: ignore[list-item]
        with pytest.raises(ValueError, match="batch axis"):
            DQ.blend(q[0], [1.0])
