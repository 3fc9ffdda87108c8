"""Chains between two branches of a tree (a humanoid's foot to its hand, one gripper to the
other): the path climbs from the base to the common ancestor, the joints on the way up walked
backwards, then goes down to the tip.  FK, every link frame and the Jacobians in every frame
against Pinocchio's relative kinematics (the tip's and the base's frame Jacobians), the
derivative against central differences, IK within the limits, and the same with numba."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk
from robots import SKEWED, random_q, robot_path

FRAMES = ("spatial", "body", "hybrid")

ACROSS = [
    ("talos_data/robots/talos_reduced.urdf", "left_sole_link", "gripper_right_base_link"),
    ("baxter_description/urdf/baxter.urdf", "left_gripper", "right_gripper"),
    ("pr2_description/urdf/pr2.urdf", "l_gripper_tool_frame", "r_gripper_tool_frame"),
]


class RelativeOracle:
    """Pinocchio's pose and Jacobians of ``tip`` relative to ``base`` (any two frames)."""

    def __init__(self, source, base: str, tip: str, chain: dk.Chain) -> None:
        pin = pytest.importorskip("pinocchio", reason="Pinocchio is the oracle (pip install pin)")
        self.pin = pin
        self.model = (pin.buildModelFromXML(source) if isinstance(source, str)
                      else pin.buildModelFromUrdf(str(source)))
        self.data = self.model.createData()
        self.bid, self.fid = self.model.getFrameId(base), self.model.getFrameId(tip)
        self.chain = chain
        self.cols = [self.model.joints[self.model.getJointId(n)].idx_v
                     for n in chain.joint_names]

    def _q(self, q):
        qp = self.pin.neutral(self.model)
        for name, qi in zip(self.chain.joint_names, q, strict=True):
            j = self.model.joints[self.model.getJointId(name)]
            if j.nq == 2:  # continuous: (cos, sin)
                qp[j.idx_q], qp[j.idx_q + 1] = np.cos(qi), np.sin(qi)
            else:
                qp[j.idx_q] = qi
        return qp

    def frames(self, q):
        """(the tip in the base 4×4, each link frame in the base, {frame: J (v, ω) rows})."""
        pin, m, d = self.pin, self.model, self.data
        qp = self._q(q)
        pin.framesForwardKinematics(m, d, qp)
        pin.computeJointJacobians(m, d, qp)
        B = d.oMf[self.bid]
        M = B.inverse() * d.oMf[self.fid]
        links = [(B.inverse() * d.oMf[m.getFrameId(n)]).homogeneous
                 for n in self.chain.link_names]
        # the twist of the tip relative to the base, in the base frame: Ad(B⁻¹)(V_tip − V_base)
        Jw = (pin.getFrameJacobian(m, d, self.fid, pin.WORLD)
              - pin.getFrameJacobian(m, d, self.bid, pin.WORLD))
        Js = (B.inverse().action @ Jw)[:, self.cols]
        Jb = M.inverse().action @ Js
        Jh = Js.copy()
        Jh[:3] += np.cross(Js[3:].T, M.translation).T  # the tip point's velocity
        return M.homogeneous, links, {"spatial": Js, "body": Jb, "hybrid": Jh}


def _cases():
    for rel, base, tip in ACROSS:
        yield pytest.param(rel, base, tip, id=rel.split("/")[-1] + ":" + base + "-" + tip)
    yield pytest.param(None, "side", "tool", id="skewed:side-tool")


@pytest.mark.parametrize(("rel", "base", "tip"), list(_cases()))
def test_across_branches_equals_pinocchio(rel, base, tip, rng):
    source = SKEWED if rel is None else robot_path(rel)
    chain = dk.Chain.from_urdf(source, base=base, tip=tip)
    pin = RelativeOracle(source, base, tip, chain)
    q = random_q(chain, rng, (6,))
    T = chain.fk(q).as_matrix()
    Tl = chain.fk(q, links=True).as_matrix()
    Js = {f: chain.jacobian(q, f).as_array(linear_first=True) for f in FRAMES}
    for i in range(len(q)):
        M, links, Jp = pin.frames(q[i])
        np.testing.assert_allclose(T[i], M, rtol=0, atol=1e-12)
        for k, L in enumerate(links):
            np.testing.assert_allclose(Tl[i, k], L, rtol=0, atol=1e-12, err_msg=str(k))
        for f in FRAMES:
            np.testing.assert_allclose(Js[f][i], Jp[f], rtol=0, atol=1e-12, err_msg=f)
    # the derivative: central differences along q + t dq converge on it (O(h²))
    dq = rng.normal(size=chain.dof)
    for f in FRAMES:
        exact = chain.jacobian_derivative(q[0], dq, frame=f).as_array()
        errs = []
        for h in (2e-4, 1e-4):
            fd = (chain.jacobian(q[0] + h * dq, f).as_array()
                  - chain.jacobian(q[0] - h * dq, f).as_array()) / (2 * h)
            errs.append(np.abs(fd - exact).max())
        assert errs[1] < 1e-6 and errs[1] < 0.3 * errs[0], (f, errs)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_across_branches_ik_and_backends(backend, rng):
    if backend == "numba":
        pytest.importorskip("numba", reason="the numba backend needs numba")
    chain = dk.Chain.from_urdf(robot_path(ACROSS[0][0]), base=ACROSS[0][1], tip=ACROSS[0][2])
    assert chain.joint_names[0] == "leg_left_6_joint" and chain.dof == 15  # up the leg, …
    q = random_q(chain, rng, (40,))
    target = chain.fk(q)
    before = dk.get_backend()
    dk.set_backend(backend)
    try:
        T = chain.fk(q)
        J = chain.jacobian(q, "body").as_array()
        sol = chain.ik(target, seed=0)
    finally:
        dk.set_backend(before)
    np.testing.assert_allclose(T.as_matrix(), target.as_matrix(), atol=1e-14)
    np.testing.assert_allclose(J, chain.jacobian(q, "body").as_array(), atol=1e-14)
    assert sol.success.mean() >= 0.95
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    assert np.all((sol.q >= lo) & (sol.q <= hi))
    reached = chain.fk(sol.q)
    err = np.linalg.norm(reached.translation - target.translation, axis=-1)
    assert np.all(err[sol.success] <= 1e-4)


def test_across_branches_mimic_and_to_urdf(rng):
    from robots import MIMIC

    up = dk.Chain.from_urdf(MIMIC, base="tip", tip="base")  # every joint walked up
    down = dk.Chain.from_urdf(MIMIC, base="base", tip="tip")
    assert up.joint_names == ("j2", "j1")  # in the order of the path
    order = [down.joint_names.index(n) for n in up.joint_names]
    q = random_q(down, rng, (5,))
    assert up.fk(q[:, order]).allclose(down.fk(q).inv())
    # the twist of the inverse: −Ad(T⁻¹) J, column by column
    Ju = up.jacobian(q[:, order], "spatial")
    ref = up.fk(q[:, order])[:, None] @ down.jacobian(q, "spatial")[:, order]
    np.testing.assert_allclose(Ju.real, -ref.real, atol=1e-14)
    np.testing.assert_allclose(Ju.dual, -ref.dual, atol=1e-14)
    across = dk.Chain.from_urdf(SKEWED, base="side", tip="tool")
    again = dk.Chain.from_urdf(across.to_urdf())
    q = random_q(across, rng, (5,))
    np.testing.assert_allclose(again.fk(q).as_matrix(), across.fk(q).as_matrix(), atol=1e-14)
