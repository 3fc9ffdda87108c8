"""Chain.from_dh against every DH model of the Robotics Toolbox (with their flipped joints,
base and tool composed as docs/robots.md says) and manipulability at singularities."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import dualkin as dk

#: rtb.models.DH of roboticstoolbox 1.5 (a model missing from another version is skipped).
RTB_DH_MODELS = ("AL5D", "Ball", "Baxter", "Cobra600", "Coil", "Hyper", "Hyper3d", "IRB140",
                 "Jaco", "KR5", "LWR4", "Mico", "Orion5", "P8", "Panda", "Planar2", "Planar3",
                 "Puma560", "Sawyer", "Stanford", "TwoLink", "UR10", "UR3", "UR5")
PERM = [3, 4, 5, 0, 1, 2]  # (ω, v) rows <-> rtb's (v, ω)

PUMA = [[0, 0, 0, np.pi / 2], [0, 0, 0.4318, 0], [0, 0.15005, 0.0203, -np.pi / 2],
        [0, 0.4318, 0, np.pi / 2], [0, 0, 0, -np.pi / 2], [0, 0, 0, 0]]
PANDA = [[0, 0.333, 0, 0], [0, 0, 0, -np.pi / 2], [0, 0.316, 0, np.pi / 2],
         [0, 0, 0.0825, np.pi / 2], [0, 0.384, -0.0825, -np.pi / 2], [0, 0, 0, np.pi / 2],
         [0, 0, 0.088, np.pi / 2]]


def _rtb_model(name):
    rtb = pytest.importorskip("roboticstoolbox", reason="the Robotics Toolbox is the DH oracle")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        make = getattr(rtb.models.DH, name, None)
        if make is None:
            pytest.skip(f"rtb.models.DH has no {name}")
        return make()


def _as_user_would(robot):
    """The from_dh arguments of an rtb DHRobot, and the sign of each joint (flip: -q)."""
    rows, kinds = [], ""
    for link in robot.links:
        if link.isprismatic:  # rtb ignores a prismatic link's d: its offset is added to q
            rows.append([link.theta, link.offset, link.a, link.alpha])
            kinds += "P"
        else:
            rows.append([link.offset, link.d, link.a, link.alpha])
            kinds += "R"
    sign = np.array([-1.0 if link.isflip else 1.0 for link in robot.links])
    qlim = robot.qlim.T
    limits = np.where(sign[:, None] < 0, -qlim[:, ::-1], qlim)
    return np.array(rows), kinds, limits, sign


@pytest.mark.parametrize("name", RTB_DH_MODELS)
def test_every_rtb_dh_model(name):
    robot = _rtb_model(name)
    table, kinds, limits, sign = _as_user_would(robot)
    chain = dk.Chain.from_dh(table, convention="modified" if robot.mdh else "standard",
                             kinds=kinds, limits=limits)
    B, E = robot.base.A, robot.tool.A
    q = np.random.default_rng(len(name)).uniform(robot.qlim[0], robot.qlim[1],
                                                  (6, robot.n))
    T = chain.fk(q * sign).as_matrix()
    Jb = chain.jacobian(q * sign, "body").as_array() * sign
    Jh = chain.jacobian(q * sign, "hybrid").as_array() * sign
    links = chain.fk(q * sign, links=True).as_matrix()
    man = {axes: chain.manipulability(q * sign, axes=axes) for axes in ("all", "trans", "rot")}
    R, p = E[:3, :3], E[:3, 3]
    for i in range(len(q)):
        np.testing.assert_allclose(B @ T[i] @ E, robot.fkine(q[i]).A, rtol=0, atol=1e-12)
        # the tool frame's body Jacobian: Ad(E⁻¹) of the tip's; rtb's jacob0 rotates it
        w, v = Jb[i][:3], Jb[i][3:]
        Je = np.vstack([R.T @ w, R.T @ (v + np.cross(w.T, p).T)])
        np.testing.assert_allclose(Je[PERM], robot.jacobe(q[i]), rtol=0, atol=1e-12)
        Rw = (B @ T[i] @ E)[:3, :3]
        J0 = np.vstack([Rw @ Je[:3], Rw @ Je[3:]])
        np.testing.assert_allclose(J0[PERM], robot.jacob0(q[i]), rtol=0, atol=1e-12)
        # without a tool the hybrid Jacobian is rtb's, rotated by the base
        if np.array_equal(E, np.eye(4)):
            Jw = np.vstack([B[:3, :3] @ Jh[i][:3], B[:3, :3] @ Jh[i][3:]])
            np.testing.assert_allclose(Jw[PERM], robot.jacob0(q[i]), rtol=0, atol=1e-12)
            for axes, m in man.items():  # rtb's is √|det(J Jᵀ)|: ~1e-8 noise where it is 0
                np.testing.assert_allclose(m[i], robot.manipulability(q[i], axes=axes),
                                           rtol=1e-9, atol=1e-7, err_msg=axes)
        A = robot.fkine_all(q[i])  # base, then frames 1 … n (the tool not applied)
        for j in range(robot.n):
            np.testing.assert_allclose(B @ links[i, j], A[j + 1].A, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(links[i, -1], T[i])


# -------------------------------------------------------------- manipulability
def _exact(chain, q, rows):
    """The product of the singular values of the Jacobian's rows: √det(J Jᵀ) computed stably."""
    A = chain.jacobian(q, "hybrid").as_array()[..., rows, :]
    return np.prod(np.linalg.svd(A, compute_uv=False), axis=-1)


@pytest.mark.parametrize("batch", [1, 5, 40])  # the small-batch and the large-batch paths
def test_manipulability_is_zero_to_rounding_at_singularities(batch):
    """√ of the rounded det(J Jᵀ) was up to 3e-9 at a singularity (half the digits lost):
    Puma560's wrist (q5 = 0; square J), the same with a 7th joint coaxial with the 6th (7
    columns of rank 5), a 4-joint arm whose rotations span only a plane (axes="rot")."""
    rng = np.random.default_rng(5)

    def each(chain, q, axes="all"):  # 40 configurations, ``batch`` at a time
        return np.concatenate([chain.manipulability(q[i:i + batch], axes=axes)
                               for i in range(0, len(q), batch)])

    puma, puma7 = dk.Chain.from_dh(PUMA), dk.Chain.from_dh(PUMA + [[0, 0.1, 0, 0]])
    q = rng.uniform(-2, 2, (40, 7))
    q[:, 4] = 0.0
    arm4 = dk.Chain.from_dh([[0, 0.1, 0, 0], [0, 0, 0, np.pi / 2], [0, 0, 0.3, 0],
                             [0, 0, 0.3, 0]], "modified")
    q4 = rng.uniform(-2, 2, (40, 4))
    assert np.all(each(puma, q[:, :6]) < 1e-15)
    assert np.all(each(puma7, q) < 1e-15)
    assert np.all(each(arm4, q4, "rot") < 1e-15)
    # and off the singularities the values are the singular values' product
    panda = dk.Chain.from_dh(PANDA, "modified")
    for chain, n in ((puma, 6), (panda, 7), (arm4, 4)):
        qr = rng.uniform(-2, 2, (40, n))
        for axes, rows in (("all", slice(0, 6)), ("trans", slice(3, 6)), ("rot", slice(0, 3))):
            if n < 6 and axes == "all":
                continue
            np.testing.assert_allclose(each(chain, qr, axes), _exact(chain, qr, rows),
                                       rtol=1e-11, atol=1e-15, err_msg=axes)


@pytest.mark.parametrize("batch", [3, 40])
def test_manipulability_of_a_nan_configuration_is_nan_without_warnings(batch):
    for chain, n in ((dk.Chain.from_dh(PUMA), 6), (dk.Chain.from_dh(PANDA, "modified"), 7)):
        q = np.full((batch, n), 0.3)
        q[1, 2] = np.nan
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            for axes in ("all", "trans", "rot"):
                m = chain.manipulability(q, axes=axes)
                assert np.isnan(m[1]) and np.all(np.isfinite(np.delete(m, 1))), axes
                assert m[0] == pytest.approx(chain.manipulability(q[0], axes=axes), rel=1e-12)
