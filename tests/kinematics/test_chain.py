"""Serial chains: FK, Jacobians (every frame) and their derivatives against Pinocchio on
example-robot-data arms and synthetic URDFs; batch shapes; DH tables and manipulability
against the Robotics Toolbox; the PoE identities the chain reduces to."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk
from robots import MIMIC, ROBOTS, SKEWED, PinOracle, random_q, robot_path

FRAMES = ("spatial", "body", "hybrid")


def _chain(rel: str, base: str | None, tip: str | None) -> tuple[dk.Chain, PinOracle]:
    path = robot_path(rel)
    chain = dk.Chain.from_urdf(path, base=base, tip=tip)
    return chain, PinOracle(path, chain.base, chain.tip, chain.joint_names)


@pytest.mark.parametrize(("rel", "base", "tip", "what"), ROBOTS, ids=[r[0].split("/")[-1] + ":"
                         + str(r[2]) for r in ROBOTS])
def test_fk_and_jacobians_equal_pinocchio(rel, base, tip, what, rng):
    chain, pin = _chain(rel, base, tip)
    q = random_q(chain, rng, (12,))
    T = chain.fk(q).as_matrix()
    Js = {f: chain.jacobian(q, frame=f).as_array(linear_first=True) for f in FRAMES}
    for i in range(len(q)):
        M, Jp = pin.fk_jac(q[i])
        np.testing.assert_allclose(T[i], M, rtol=0, atol=1e-12)
        for f in FRAMES:
            np.testing.assert_allclose(Js[f][i], Jp[f], rtol=0, atol=1e-12, err_msg=f)


def test_pinocchio_jacobians_come_back_as_chain_jacobians(rng):
    """ChainJacobian.from_array of Pinocchio's (v, ω) frame Jacobians is dualkin's, frame and
    all; batches, dualkin's own order, and bad arrays."""
    chain, pin = _chain(*ROBOTS[0][:3])
    q = random_q(chain, rng, (3,))
    for f in FRAMES:
        Jp = np.stack([pin.fk_jac(qi)[1][f] for qi in q])  # (3, 6, n), rows (v, ω)
        J = dk.ChainJacobian.from_array(Jp, f, linear_first=True)
        assert isinstance(J, dk.ChainJacobian) and J.frame == f and J.shape == (3, chain.dof)
        mine = chain.jacobian(q, frame=f)
        np.testing.assert_allclose(J.real, mine.real, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J.dual, mine.dual, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J.singular_values(), mine.singular_values(), atol=1e-12)
        back = dk.ChainJacobian.from_array(mine.as_array(), f)
        np.testing.assert_array_equal(back.as_array(), mine.as_array())
    with pytest.raises(ValueError, match=r"\(\.\.\., 6, n\)"):
        dk.ChainJacobian.from_array(np.zeros((3, 7)))
    with pytest.raises(ValueError, match="frame is"):
        dk.ChainJacobian.from_array(np.zeros((6, 7)), "world")


def test_from_array_refuses_complex_and_says_transpose():
    """A complex Jacobian is refused (its imaginary part was dropped with only numpy's
    ComplexWarning); an (n, 6) array is a ChainError that asks for the transpose; a real or
    integer one is read."""
    arm = dk.Chain.from_dh([[0.1, 0.2, 0.3, 0.4]] * 3)
    J = arm.jacobian([0.1, 0.2, 0.3], frame="body").as_array()
    with pytest.raises(TypeError, match=r"real numbers.*complex128"):
        dk.ChainJacobian.from_array(J + 1e-3j, "body")
    for bad in ("abc", [[1.0, 2.0], [3.0]], np.array([["a"] * 3] * 6)):
        with pytest.raises(TypeError, match="real numbers"):
            dk.ChainJacobian.from_array(bad)
    with pytest.raises(dk.errors.ChainError, match=r"got \(3, 6\).*pass its transpose"):
        dk.ChainJacobian.from_array(J.T)
    np.testing.assert_array_equal(dk.ChainJacobian.from_array(J, "body").as_array(), J)
    assert dk.ChainJacobian.from_array(np.ones((6, 2), dtype=int)).as_array().dtype == float


@pytest.mark.parametrize(("rel", "base", "tip"), [r[:3] for r in ROBOTS[:4]],
                         ids=[r[0].split("/")[-1] for r in ROBOTS[:4]])
def test_jacobian_derivative_equals_pinocchio_and_differences(rel, base, tip, rng):
    chain, pin = _chain(rel, base, tip)
    q = random_q(chain, rng, (4,))
    dq = rng.normal(size=q.shape)
    h = 1e-6
    for f in FRAMES:
        dJ = chain.jacobian_derivative(q, dq, frame=f).as_array(linear_first=True)
        fd = (chain.jacobian(q + h * dq, f).as_array(linear_first=True)
              - chain.jacobian(q - h * dq, f).as_array(linear_first=True)) / (2 * h)
        np.testing.assert_allclose(dJ, fd, rtol=0, atol=1e-8, err_msg=f)
        for i in range(len(q)):
            np.testing.assert_allclose(dJ[i], pin.jacobian_derivative(q[i], dq[i])[f], rtol=0,
                                       atol=1e-12, err_msg=f)


@pytest.mark.parametrize("frame", FRAMES)
def test_higher_jacobian_derivatives_equal_differences_of_lower(frame, rng):
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    q, d1, d2, d3 = (rng.normal(size=(3, chain.dof)) for _ in range(4))
    h = 1e-5

    def along(t, order):  # the (order)-th derivative at time t of q(t) = q + t d1 + ...
        qt = q + t * d1 + t**2 / 2 * d2 + t**3 / 6 * d3
        ders = [d1 + t * d2 + t**2 / 2 * d3, d2 + t * d3, d3][:order]
        return chain.jacobian_derivative(qt, *ders, frame=frame, order=order).as_array()

    for order in (2, 3):
        exact = chain.jacobian_derivative(q, d1, d2, d3, frame=frame, order=order) \
            if order == 3 else chain.jacobian_derivative(q, d1, d2, frame=frame, order=2)
        fd = (along(h, order - 1) - along(-h, order - 1)) / (2 * h)
        np.testing.assert_allclose(exact.as_array(), fd, rtol=0, atol=1e-7)


def test_skewed_axes_prismatic_continuous_fixed_equal_pinocchio(rng):
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    assert chain.kinds == ("revolute", "prismatic", "continuous", "revolute")
    assert chain.link_names == ("l1", "l2", "l4", "l5", "tool")
    pin = PinOracle(SKEWED, "base", "tool", chain.joint_names)
    q = rng.normal(size=(10, 4))
    T = chain.fk(q).as_matrix()
    for i in range(10):
        M, Jp = pin.fk_jac(q[i])
        np.testing.assert_allclose(T[i], M, atol=1e-12)
        for f in FRAMES:
            np.testing.assert_allclose(chain.jacobian(q[i], f).as_array(linear_first=True),
                                       Jp[f], atol=1e-12)
        dq = rng.normal(size=4)
        dJp = pin.jacobian_derivative(q[i], dq)
        for f in FRAMES:
            np.testing.assert_allclose(
                chain.jacobian_derivative(q[i], dq, frame=f).as_array(linear_first=True),
                dJp[f], atol=1e-12)


def test_a_finger_that_mimics_the_other_finger_equals_pinocchio(rng):
    # the Panda's right finger mimics the left one's joint, which is off the path
    chain, _ = _chain("panda_description/urdf/panda.urdf", "panda_link0", "panda_rightfinger")
    assert chain.joint_names[-1] == "panda_finger_joint1"
    assert chain.moving_names[-1] == "panda_finger_joint2"
    pin = PinOracle(robot_path("panda_description/urdf/panda.urdf"), "panda_link0",
                    "panda_rightfinger", chain.joint_names,
                    mimic={"panda_finger_joint2": ("panda_finger_joint1", 1.0, 0.0)})
    q = random_q(chain, rng, (6,))
    T = chain.fk(q).as_matrix()
    for i in range(len(q)):
        M, Jp = pin.fk_jac(q[i])
        np.testing.assert_allclose(T[i], M, rtol=0, atol=1e-12)
        for f in FRAMES:
            np.testing.assert_allclose(chain.jacobian(q[i], f).as_array(linear_first=True),
                                       Jp[f], rtol=0, atol=1e-12, err_msg=f)
    sol = chain.ik(chain.fk(q), seed=0)
    assert sol.success.all()
    assert np.all((sol.q >= chain.limits[:, 0]) & (sol.q <= chain.limits[:, 1]))


def test_mimic_joints_follow_their_source(rng):
    chain = dk.Chain.from_urdf(MIMIC)
    assert chain.joint_names == ("j1", "j2") and chain.moving_names == ("j1", "j2", "j3", "j4")
    assert chain.kinds == ("revolute", "revolute")
    pin = PinOracle(MIMIC, "base", "tip", chain.joint_names,
                    mimic={"j3": ("j2", -0.5, 0.25), "j4": ("j1", 0.1, 0.0)})
    q = rng.uniform(-2, 2, size=(8, 2))
    T = chain.fk(q).as_matrix()
    for i in range(8):
        M, Jp = pin.fk_jac(q[i])
        np.testing.assert_allclose(T[i], M, atol=1e-12)
        for f in FRAMES:
            np.testing.assert_allclose(chain.jacobian(q[i], f).as_array(linear_first=True),
                                       Jp[f], atol=1e-12)
    # derivatives through the multipliers: finite differences
    dq = rng.normal(size=q.shape)
    h = 1e-6
    for f in FRAMES:
        fd = (chain.jacobian(q + h * dq, f).as_array() - chain.jacobian(q - h * dq, f).as_array())
        np.testing.assert_allclose(chain.jacobian_derivative(q, dq, frame=f).as_array(),
                                   fd / (2 * h), atol=1e-8)
    assert chain.fk(q, links=True).shape == (8, 5)


def test_batch_shapes_are_kept_and_equal_the_loop(batch_shape, rng):
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    q = rng.normal(size=(*batch_shape, 4))
    T = chain.fk(q)
    assert T.shape == batch_shape
    links = chain.fk(q, links=True)
    assert links.shape == (*batch_shape, 5)
    np.testing.assert_allclose(links[..., -1].as_matrix(), T.as_matrix(), atol=1e-15)
    for f in FRAMES:
        J = chain.jacobian(q, f)
        assert J.shape == (*batch_shape, 4) and J.frame == f
        assert J.as_array().shape == (*batch_shape, 6, 4)
        assert J.singular_values().shape == (*batch_shape, 4)
        dJ = chain.jacobian_derivative(q, q, frame=f)
        assert dJ.shape == (*batch_shape, 4)
        for idx in np.ndindex(batch_shape):
            np.testing.assert_array_equal(J.as_array()[idx], chain.jacobian(q[idx], f).as_array())
    assert chain.manipulability(q).shape == batch_shape
    assert chain.singularity(q).rank.shape == batch_shape


def test_screws_and_home_give_the_product_of_exponentials(rng):
    """fk(q) = exp(q1 S1) ... exp(qn Sn) M with the chain's own screws (dual tensors)."""
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    S, M = chain.screws, chain.home
    assert S.shape == (4,)
    np.testing.assert_allclose(S[0].real, chain.jacobian(np.zeros(4)).real[0], atol=1e-15)
    q = rng.normal(size=(5, 4))
    T = dk.Displacement.identity(5)
    for j in range(4):
        T = T @ dk.Displacement.exp(S[j] * q[:, j])
    np.testing.assert_allclose((T @ M).as_matrix(), chain.fk(q).as_matrix(), atol=1e-12)
    # and back: from_screws reproduces the chain
    again = dk.Chain.from_screws(S, M, kinds=chain.kinds, limits=chain.limits)
    np.testing.assert_allclose(again.fk(q).as_matrix(), chain.fk(q).as_matrix(), atol=1e-12)
    for f in FRAMES:
        np.testing.assert_allclose(again.jacobian(q, f).as_array(),
                                   chain.jacobian(q, f).as_array(), atol=1e-12)


def test_spatial_columns_are_the_moved_joint_lines(rng):
    """Column i of the spatial Jacobian = T_{i-1}(q) @ S_i (the adjoint moves the line)."""
    chain = dk.Chain.from_urdf(robot_path(ROBOTS[1][0]), base="base_link", tip="tool0")
    q = random_q(chain, rng, (3,))
    J = chain.jacobian(q)
    S = chain.screws
    for i in range(chain.dof):
        qi = q.copy()
        qi[:, i:] = 0.0  # the joints before i only
        P = chain.fk(qi) @ chain.home.inv()
        moved = P @ S[i]
        np.testing.assert_allclose(moved.real, J.real[:, i], atol=1e-12)
        np.testing.assert_allclose(moved.dual, J.dual[:, i], atol=1e-12)
        assert np.allclose(np.linalg.norm(J.real[:, i], axis=-1), 1.0)  # unit lines
        np.testing.assert_allclose(np.sum(J.real[:, i] * J.dual[:, i], axis=-1), 0, atol=1e-12)


def test_body_and_hybrid_are_the_spatial_moved(rng):
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    q = rng.normal(size=(6, 4))
    T = chain.fk(q)
    Js, Jb, Jh = (chain.jacobian(q, f) for f in FRAMES)
    Tinv = T.inv()[..., None]
    np.testing.assert_allclose((Tinv @ dk.DualVector(Js.real, Js.dual)).dual, Jb.dual, atol=1e-12)
    P = dk.Displacement.from_rotation_translation(np.eye(3), -T.translation)[..., None]
    np.testing.assert_allclose((P @ dk.DualVector(Js.real, Js.dual)).dual, Jh.dual, atol=1e-12)


# --------------------------------------------------------------------- DH, rtb
def _rtb_table(robot):
    rows, kinds = [], []
    for link in robot.links:
        if link.isprismatic:
            rows.append([link.theta, link.offset, link.a, link.alpha])
            kinds.append("prismatic")
        else:
            rows.append([link.offset, link.d, link.a, link.alpha])
            kinds.append("revolute")
    return np.array(rows), kinds


@pytest.mark.parametrize(("model", "convention"), [("Puma560", "standard"),
                                                    ("Panda", "modified"),
                                                    ("Stanford", "standard")])
def test_dh_equals_the_robotics_toolbox(model, convention, rng):
    rtb = pytest.importorskip("roboticstoolbox", reason="the Robotics Toolbox is the DH oracle")
    sm = pytest.importorskip("spatialmath")
    robot = getattr(rtb.models.DH, model)()
    robot.tool = sm.SE3()
    robot.base = sm.SE3()
    table, kinds = _rtb_table(robot)
    chain = dk.Chain.from_dh(table, convention=convention, kinds=kinds)
    q = rng.uniform(-1, 1, size=(5, chain.dof))
    for i in range(5):
        np.testing.assert_allclose(chain.fk(q[i]).as_matrix(), robot.fkine(q[i]).A, atol=1e-12)
        J0 = robot.jacob0(q[i])
        np.testing.assert_allclose(chain.jacobian(q[i], "hybrid").as_array(linear_first=True),
                                   J0, atol=1e-12)
        np.testing.assert_allclose(chain.jacobian(q[i], "body").as_array(linear_first=True),
                                   robot.jacobe(q[i]), atol=1e-12)
        for axes in ("all", "trans", "rot"):
            np.testing.assert_allclose(chain.manipulability(q[i], axes=axes),
                                       robot.manipulability(q[i], axes=axes),
                                       rtol=1e-10, atol=1e-14, err_msg=axes)
    # links: the DH frames of the table
    links = chain.fk(q[0], links=True).as_matrix()
    for j, A in enumerate(robot.fkine_all(q[0])[1:]):
        np.testing.assert_allclose(links[j], A.A, atol=1e-12)


def test_manipulability_is_zero_below_six_joints():
    arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]])
    assert arm.manipulability(np.ones((3, 2))).tolist() == [0.0, 0.0, 0.0]
    assert arm.manipulability(np.ones((3, 2)), axes="trans").tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="axes is 'all', 'trans' or 'rot'"):
        arm.manipulability(np.ones(2), axes="xyz")


def test_translational_manipulability_of_a_three_joint_arm_equals_rtb():
    rtb = pytest.importorskip("roboticstoolbox", reason="the Robotics Toolbox is the oracle")
    dh = [[0, 0.3, 0, np.pi / 2], [0, 0, 0.4, 0], [0, 0, 0.3, 0]]
    arm = dk.Chain.from_dh(dh)
    robot = rtb.DHRobot([rtb.RevoluteDH(d=d, a=a, alpha=al, offset=th) for th, d, a, al in dh])
    q = np.random.default_rng(3).uniform(-1.5, 1.5, (6, 3))
    got = arm.manipulability(q, axes="trans")
    want = [robot.manipulability(x, axes="trans") for x in q]
    np.testing.assert_allclose(got, want, rtol=1e-10)
    assert np.all(got > 1e-3)  # (the whole 6 × 3 Jacobian has no 6-D volume)


# ---------------------------------------------------------------- singularities
def test_ur5_wrist_and_elbow_singularities_name_the_lost_twist():
    chain = dk.Chain.from_urdf(robot_path(ROBOTS[1][0]), base="base_link", tip="tool0")
    q = np.array([0.3, -1.0, 1.2, 0.4, 0.0, 0.7])  # wrist: q5 = 0, axes 4 and 6 parallel
    s = chain.singularity(q)
    assert s.rank == 5 and s.is_singular
    J = chain.jacobian(q)
    t = s.twists[0]
    # the lost twist is orthogonal to every joint line, the wrench reciprocal to each
    A = J.as_array()
    np.testing.assert_allclose(np.concatenate([t.real, t.dual]) @ A, 0, atol=1e-9)
    w = s.wrenches[0]
    np.testing.assert_allclose(w.real @ J.dual.T + w.dual @ J.real.T, 0, atol=1e-9)
    assert "rank 5 of 6" in s.describe() and "lost twist 1" in s.describe()
    import re

    lines = s.describe().splitlines()
    body = [x for x in lines if "singular values" not in x]  # those are shown as they are
    assert not re.search(r"e-(1[3-9]|[2-9]\d)", "\n".join(body)), lines  # no rounding noise
    # elbow: q3 = 0 (arm stretched)
    s2 = chain.singularity(np.array([0.3, -1.0, 0.0, 0.4, 1.0, 0.7]))
    assert s2.rank == 5
    s3 = chain.singularity(np.array([0.3, -1.0, 1.0, 0.4, 1.0, 0.7]))
    assert s3.rank == 6 and not s3.is_singular and s3.twists.shape == (0,)


def test_panda_singularity_at_home():
    chain = dk.Chain.from_urdf(robot_path(ROBOTS[0][0]), base="panda_link0", tip="panda_hand_tcp")
    s = chain.singularity(np.zeros(7))  # joints 1, 3, 5, 7 on one vertical line
    assert s.rank < 6
    lost = s.twists[0]
    # the lost direction: rotation about a horizontal axis? It must be orthogonal to all lines
    A = chain.jacobian(np.zeros(7)).as_array()
    np.testing.assert_allclose(np.concatenate([lost.real, lost.dual]) @ A, 0, atol=1e-9)


# ------------------------------------------------------------------- errors
def test_bad_configurations_and_frames():
    arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]])
    with pytest.raises(dk.errors.ChainError, match=r"shape \(\.\.\., 2\)"):
        arm.fk(np.zeros(3))
    with pytest.raises(dk.errors.ChainError, match="frame"):
        arm.jacobian([0, 0], frame="world")
    with pytest.raises(dk.errors.ChainError, match="higher derivatives"):
        arm.jacobian_derivative([0, 0], [1, 1], order=2)
    with pytest.raises(dk.errors.ChainError, match="pitch"):
        dk.Chain.from_screws(dk.DualVector([[0, 0, 1]], [[0, 0, 1]]), dk.Displacement.identity())
    with pytest.raises(dk.errors.ChainError, match="table"):
        dk.Chain.from_dh(np.zeros((2, 3)))
    with pytest.raises(dk.errors.ChainError, match="convention"):
        dk.Chain.from_dh(np.zeros((2, 4)), convention="craig")
    nan = arm.fk([np.nan, 0.0])
    assert np.all(np.isnan(nan.translation))
    with pytest.raises(AttributeError):
        arm.kinds = ()  # type: ignore[misc]


def test_a_chain_pickles_and_copies_for_worker_processes():
    import copy
    import pickle

    arm = dk.Chain.from_dh([[0, 0.3, 0.1, 1.0], [0.2, 0, 0.5, -0.4], [0, 0.1, 0, 0.3]],
                           kinds="RPR", limits=[[-1, 1], [0, 0.5], [-2, 2]])
    q = np.random.default_rng(0).uniform(-0.4, 0.4, (5, 3))
    arm.fk(q)  # a filled cache is not pickled
    for other in (pickle.loads(pickle.dumps(arm)), copy.deepcopy(arm), copy.copy(arm)):
        assert other.joint_names == arm.joint_names and other.kinds == arm.kinds
        np.testing.assert_array_equal(other.fk(q).as_matrix(), arm.fk(q).as_matrix())
        np.testing.assert_array_equal(other.jacobian(q, "body").as_array(),
                                      arm.jacobian(q, "body").as_array())
        np.testing.assert_array_equal(other.limits, arm.limits)
        assert not other.limits.flags.writeable and not other._P.flags.writeable
        with pytest.raises(AttributeError, match="immutable"):
            other.name = "x"


def test_a_jacobian_stays_one_only_while_its_joint_axis_is_whole():
    """J[..., j], J[:, 1:], J[..., [2, 1, 0]] or J.reshape(12) are twists, not Jacobians: as
    ChainJacobians their as_array would take a batch axis for the joints."""
    import pickle

    arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0.2, 1, 0.3], [0.1, 0, 0.5, 0]])
    q = np.random.default_rng(2).normal(size=(4, 3))
    J = arm.jacobian(q, frame="body")
    kept = [J[1], J[1:3], J[::-1], J[None], J.reshape(2, 2, 3), J.broadcast_to((2, 4, 3)),
            J[..., [0, 1, 2]], J.astype(np.float32), pickle.loads(pickle.dumps(J))]
    for x in kept:
        assert type(x) is type(J) and x.frame == "body" and x.shape[-1] == 3
    np.testing.assert_array_equal(J[1].as_array(), J.as_array()[1])
    lost = [J[..., 0], J[:, 1:], J[..., [2, 1, 0]], J.reshape(12), J[1, 2]]
    for x in lost:
        assert type(x) is dk.DualVector
    np.testing.assert_array_equal(J[..., 0].real, J.real[:, 0])
    single = arm.jacobian(q[0], frame="hybrid")
    assert [type(c) for c in single] == [dk.DualVector] * 3  # its columns, one per joint
