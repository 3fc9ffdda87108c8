"""URDFs of example-robot-data for the chain tests (skipped, with the reason, when absent),
synthetic URDFs for what no arm there has (mimic joints, skewed axes), and a Pinocchio oracle."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

#: (file under robots/, base, tip, what it exercises)
ROBOTS = [
    ("panda_description/urdf/panda.urdf", "panda_link0", "panda_hand_tcp", "7R, fingers"),
    ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0", "6R"),
    ("ur_description/urdf/ur10_robot.urdf", "base_link", "tool0", "6R"),
    ("tiago_description/robots/tiago.urdf", "base_link", "arm_tool_link",
     "prismatic torso, wheels and head beside the arm"),
    ("talos_data/robots/talos_reduced.urdf", "base_link", "gripper_left_base_link",
     "humanoid tree, arm of 9 joints"),
    ("baxter_description/urdf/baxter.urdf", "base", "left_gripper", "two arms"),
    ("kinova_description/robots/kinova.urdf", "base", "j2s6s200_end_effector",
     "continuous joints"),
    ("xarm_description/urdf/xarm7.urdf", None, None, "7R"),
    ("z1_description/urdf/z1.urdf", None, None, "6R"),
]


def robots_dir() -> Path | None:
    """example-robot-data's robots/ folder, or None."""
    for p in [*sys.path, sys.prefix]:
        for cand in (Path(p) / "cmeel.prefix/share/example-robot-data/robots",
                     Path(p) / "share/example-robot-data/robots"):
            if cand.is_dir():
                return cand
    return None


def robot_path(rel: str) -> Path:
    root = robots_dir()
    if root is None:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    path = root / rel
    if not path.is_file():
        pytest.skip(f"example-robot-data has no {rel}")
    return path


SKEWED = """<robot name="skewed">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="l5"/><link name="tool"/><link name="side"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.7 1.1"/><axis xyz="0.3 -0.5 0.8"/>
    <limit lower="-2.5" upper="2.5" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.0 0.4 0.1" rpy="-1.2 0.2 0.4"/><axis xyz="1 2 -2"/>
    <limit lower="-0.3" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="fixed" type="fixed"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.2 0.0 -0.1" rpy="0.5 0.5 -0.5"/></joint>
  <joint name="j3" type="continuous"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.3 0.1 0.0" rpy="2.0 -0.1 0.3"/><axis xyz="-0.6 0.0 0.8"/></joint>
  <joint name="j4" type="revolute"><parent link="l4"/><child link="l5"/>
    <origin xyz="0.0 0.0 0.35" rpy="0 1.5707963267948966 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j_side" type="revolute"><parent link="l4"/><child link="side"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l5"/><child link="tool"/>
    <origin xyz="0.05 0.02 0.12" rpy="0.1 0.2 0.3"/></joint>
</robot>"""

MIMIC = """<robot name="mimic">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.5 0 0.1" rpy="0.2 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="j3" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="0.4 0 0" rpy="0 0 0.3"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="j2" multiplier="-0.5" offset="0.25"/></joint>
  <joint name="j4" type="prismatic"><parent link="c"/><child link="tip"/>
    <origin xyz="0.3 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.2" effort="1" velocity="1"/>
    <mimic joint="j1" multiplier="0.1"/></joint>
</robot>"""


class PinOracle:
    """Pinocchio's FK and frame Jacobians of one chain of a URDF (relative to ``base``)."""

    def __init__(self, source: str | Path, base: str, tip: str, names: tuple[str, ...],
                 mimic: dict[str, tuple[str, float, float]] | None = None) -> None:
        pin = pytest.importorskip("pinocchio", reason="Pinocchio is the oracle (pip install pin)")
        self.pin = pin
        if isinstance(source, Path):
            self.model = pin.buildModelFromUrdf(str(source))
        else:
            self.model = pin.buildModelFromXML(source)
        self.data = self.model.createData()
        self.fid = self.model.getFrameId(tip)
        self.bid = self.model.getFrameId(base)
        self.names = names
        self.mimic = mimic or {}
        self.cols = [self.model.joints[self.model.getJointId(n)].idx_v for n in names]

    def _q(self, q: np.ndarray) -> np.ndarray:
        model = self.model
        qp = self.pin.neutral(model)
        values = dict(zip(self.names, q, strict=True))
        for name, (src, m, o) in self.mimic.items():
            values[name] = m * values[src] + o
        for name, qi in values.items():
            j = model.joints[model.getJointId(name)]
            if j.nq == 2:  # continuous: (cos, sin)
                qp[j.idx_q], qp[j.idx_q + 1] = np.cos(qi), np.sin(qi)
            else:
                qp[j.idx_q] = qi
        return qp

    def fk_jac(self, q: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """4×4 pose in the base frame and the Jacobians (v, ω) rows, per frame name."""
        pin, model, data = self.pin, self.model, self.data
        qp = self._q(q)
        pin.framesForwardKinematics(model, data, qp)
        pin.computeJointJacobians(model, data, qp)
        B = data.oMf[self.bid]
        M = (B.inverse() * data.oMf[self.fid]).homogeneous
        Rb = np.kron(np.eye(2), B.rotation.T)
        out = {}
        for rf, name in ((pin.WORLD, "spatial"), (pin.LOCAL, "body"),
                         (pin.LOCAL_WORLD_ALIGNED, "hybrid")):
            J = pin.getFrameJacobian(model, data, self.fid, rf)
            if rf == pin.WORLD:
                J = B.inverse().action @ J
            elif rf == pin.LOCAL_WORLD_ALIGNED:
                J = Rb @ J
            out[name] = self._columns(J)
        return M, out

    def _columns(self, J: np.ndarray) -> np.ndarray:
        cols = J[:, self.cols].copy()
        for name, (src, m, _) in self.mimic.items():
            k = self.names.index(src)
            cols[:, k] += m * J[:, self.model.joints[self.model.getJointId(name)].idx_v]
        return cols

    def jacobian_derivative(self, q: np.ndarray, dq: np.ndarray) -> dict[str, np.ndarray]:
        pin, model, data = self.pin, self.model, self.data
        qp = self._q(q)
        vp = np.zeros(model.nv)
        for name, v in zip(self.names, dq, strict=True):
            vp[model.joints[model.getJointId(name)].idx_v] = v
        pin.computeJointJacobiansTimeVariation(model, data, qp, vp)
        pin.updateFramePlacements(model, data)
        B = data.oMf[self.bid]
        Rb = np.kron(np.eye(2), B.rotation.T)
        out = {}
        for rf, name in ((pin.WORLD, "spatial"), (pin.LOCAL, "body"),
                         (pin.LOCAL_WORLD_ALIGNED, "hybrid")):
            dJ = pin.getFrameJacobianTimeVariation(model, data, self.fid, rf)
            if rf == pin.WORLD:
                dJ = B.inverse().action @ dJ
            elif rf == pin.LOCAL_WORLD_ALIGNED:
                dJ = Rb @ dJ
            out[name] = dJ[:, self.cols]
        return out


def random_q(chain, rng: np.random.Generator, shape: tuple[int, ...] = ()) -> np.ndarray:
    """Configurations uniformly within the limits (continuous joints in [-π, π])."""
    lo = np.where(np.isfinite(chain.limits[:, 0]), chain.limits[:, 0], -np.pi)
    hi = np.where(np.isfinite(chain.limits[:, 1]), chain.limits[:, 1], np.pi)
    return lo + (hi - lo) * rng.random((*shape, chain.dof))
