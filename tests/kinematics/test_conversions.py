"""Conversions of Displacement to and from the formats of scipy and pytransform3d."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk

_st = pytest.importorskip("scipy.spatial.transform")
if not hasattr(_st, "RigidTransform"):
    pytest.skip("scipy >= 1.16 (RigidTransform) is needed", allow_module_level=True)
RigidTransform = _st.RigidTransform
pt = pytest.importorskip("pytransform3d.transformations")


@pytest.fixture
def poses() -> dk.Displacement:
    R = dk.Displacement.random(np.random.default_rng(7), (6,), translation_scale=3.0)
    # include a half turn and the identity
    Q = np.array(R.rotation)
    Q[0] = np.diag([1.0, -1.0, -1.0])
    Q[1] = np.eye(3)
    return dk.Displacement.from_rotation_translation(Q, R.translation)


@pytest.mark.parametrize("scalar_first", [True, False])
def test_quaternion_translation_round_trip_and_scipy(poses, scalar_first):
    q, t = poses.as_quaternion_translation(scalar_first=scalar_first)
    back = dk.Displacement.from_quaternion_translation(q, t, scalar_first=scalar_first)
    assert np.allclose(back.as_matrix(), poses.as_matrix(), atol=1e-14)
    w = q[..., 0] if scalar_first else q[..., 3]
    assert np.all(w >= 0)
    rt = RigidTransform.from_matrix(poses.as_matrix())
    q_sp = rt.rotation.as_quat(scalar_first=scalar_first)
    sign = np.sign(np.sum(q_sp * q, axis=-1))[:, None]
    assert np.allclose(q_sp * sign, q, atol=1e-14)


def test_pq_matches_pytransform3d(poses):
    q, t = poses.as_quaternion_translation()
    for k in range(len(poses)):
        pq = pt.pq_from_transform(poses[k].as_matrix())
        s = np.sign(pq[3:] @ q[k])
        assert np.allclose(pq[:3], t[k]) and np.allclose(s * pq[3:], q[k], atol=1e-12)
        T = pt.transform_from_pq(np.concatenate([t[k], q[k]]))
        assert np.allclose(T, poses[k].as_matrix(), atol=1e-14)


def test_non_unit_quaternion_raises():
    q = np.array([[1.0, 0, 0, 0], [1.2, 0, 0, 0]])
    with pytest.raises(dk.errors.NotOrthogonalError, match=r"\(1,\).*1\.2"):
        dk.Displacement.from_quaternion_translation(q, np.zeros(3))
    with pytest.raises(ValueError, match=r"\(\.\.\., 4\)"):
        dk.Displacement.from_quaternion_translation(np.ones(3), np.zeros(3))


def test_exp_coords_match_scipy(poses):
    x = poses.as_exp_coords()
    assert x.shape == (6, 6)
    x_sp = RigidTransform.from_matrix(poses.as_matrix()).as_exp_coords()
    ok = np.arange(6) != 0  # the half turn: both signs are right, compare the displacement
    assert np.allclose(x[ok], x_sp[ok], atol=1e-13)
    back = dk.Displacement.from_exp_coords(x)
    assert np.allclose(back.as_matrix(), poses.as_matrix(), atol=1e-13)
    with pytest.raises(ValueError, match=r"\(\.\.\., 6\)"):
        dk.Displacement.from_exp_coords(np.zeros(5))


def test_scipy_round_trip(poses):
    rt = poses.as_scipy()
    assert isinstance(rt, RigidTransform)
    assert np.allclose(rt.as_matrix(), poses.as_matrix())
    back = dk.Displacement.from_scipy(rt)
    assert np.allclose(back.as_matrix(), poses.as_matrix())
    single = dk.Displacement.from_scipy(rt[2])
    assert single.shape == ()
    with pytest.raises(TypeError, match="RigidTransform"):
        dk.Displacement.from_scipy(np.eye(4))


def test_adjoint_matches_modern_robotics_and_the_dual_product(poses):
    mr = pytest.importorskip("modern_robotics")
    Ad = poses.as_adjoint_matrix()
    assert Ad.shape == (6, 6, 6)
    rng = np.random.default_rng(3)
    xi = dk.DualVector(rng.standard_normal((6, 3)), rng.standard_normal((6, 3)))
    moved = poses @ xi
    flat = np.einsum("kij,kj->ki", Ad, np.concatenate([xi.real, xi.dual], axis=-1))
    assert np.allclose(flat[:, :3], moved.real, atol=1e-13)
    assert np.allclose(flat[:, 3:], moved.dual, atol=1e-13)
    for k in range(len(poses)):
        assert np.allclose(Ad[k], mr.Adjoint(poses[k].as_matrix()), atol=1e-13)
