"""The error model of a serial chain in dual form: joint lines, base and tool perturbed.

The chain's pose in the measurement frame at station k is

    T_k = B · exp(q_k1 S_1) ⋯ exp(q_kn S_n) · N

with S_j the joint screws at q = 0 in the robot's base frame, B the base's pose in the
measurement frame and N the measured frame (the tool) at q = 0 in the base frame (the home
pose times the tool offset).  Each unknown is perturbed on the left:

* joint j (``model="lines"``): its line moves rigidly, S_j ← Ad(exp ηⱼ) S_j with ηⱼ a twist
  in the base frame; exp(q S') = exp(η) exp(q S) exp(−η), so the pose moves by
  δ = Ad_B (Ad_{P_{j−1}} − Ad_{P_j}) ηⱼ with P_j = exp(q₁S₁)⋯exp(q_jS_j).  Motions of the
  line along and about itself (the twists that commute with S_j: 2 for a revolute joint,
  4 for a prismatic one) change nothing and are left out, so a revolute joint has 4
  parameters and a prismatic one 2;
* joint j (``model="twists"``): S_j ← S_j + ΔS_j (6 parameters: also the pitch and the
  joint's gain), δ = Ad_B Ad_{P_{j−1}} J_l(q_j S_j) q_j ΔS_j;
* base: B ← exp(β) B, δ = β;
* tool: N ← exp(τ) N, δ = Ad_B Ad_{P_n} τ (a measured point: x ← x + τ_v).

δ is the left perturbation of T_k in the measurement frame (T ← exp(δ) T).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...algebra.vector import DualVector
from ...kinematics.displacement import Displacement
from ...kinematics.jacobians import left_jacobian


def adjoint(Q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Ad of (Q, t) on (ω, v): [[Q, 0], [t̃Q, Q]], shape (..., 6, 6)."""
    out = np.zeros(Q.shape[:-2] + (6, 6))
    out[..., :3, :3] = Q
    out[..., 3:, 3:] = Q
    tx = np.zeros(t.shape[:-1] + (3, 3))
    tx[..., 0, 1], tx[..., 0, 2], tx[..., 1, 2] = -t[..., 2], t[..., 1], -t[..., 0]
    tx[..., 1, 0], tx[..., 2, 0], tx[..., 2, 1] = t[..., 2], -t[..., 1], t[..., 0]
    out[..., 3:, :3] = tx @ Q
    return out


def skew(a: np.ndarray) -> np.ndarray:
    out = np.zeros(a.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -a[..., 2], a[..., 1], -a[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = a[..., 2], -a[..., 1], a[..., 0]
    return out


@dataclass
class State:
    """The current estimate: screws (n, 6) in the base frame, base B, tool N (or point x)."""

    S: np.ndarray  # (n, 6) (ω, v)
    B: Displacement
    N: Displacement  # the measured frame at q = 0, in the base frame
    x: np.ndarray | None  # the measured point at q = 0 in the base frame (kind "position")
    G: list[Displacement]  # per joint: S_j = Ad(G_j) S_j(nominal) (model "lines")

    def copy(self) -> State:
        return State(self.S.copy(), self.B, self.N, None if self.x is None else self.x.copy(),
                     list(self.G))


def products(S: np.ndarray, q: np.ndarray) -> list[Displacement]:
    """P_0 = I, P_j = exp(q₁S₁)⋯exp(q_jS_j), each batch (N,)."""
    N = q.shape[0]
    out = [Displacement.identity((N,))]
    for j in range(S.shape[0]):
        E = Displacement.exp(DualVector(S[j, :3] * q[:, j, None], S[j, 3:] * q[:, j, None]))
        out.append(out[-1] @ E)
    return out


def commuting_complement(s: np.ndarray, revolute: bool, L: float) -> np.ndarray:
    """Orthonormal basis (6, m) of the perturbations that move the line s (scaled metric).

    In the scaled coordinates (ω, v/L) the twists that commute with s — for a revolute
    joint s itself and (0, u), for a prismatic one (u, ·) and (0, ·) — are removed.
    """
    if revolute:
        u = s[:3] / np.linalg.norm(s[:3])
        C = np.stack([np.concatenate([u, s[3:] / np.linalg.norm(s[:3]) / L]),
                      np.concatenate([np.zeros(3), u])], axis=1)
    else:
        u = s[3:] / np.linalg.norm(s[3:])
        C = np.concatenate([np.concatenate([u, np.zeros(3)])[:, None],
                            np.vstack([np.zeros((3, 3)), np.eye(3)])], axis=1)
    Uc, sv, _ = np.linalg.svd(C, full_matrices=True)
    r = int(np.sum(sv > 1e-12))
    return Uc[:, r:]


def pose_effects(state: State, q: np.ndarray, model: str, kinds: tuple[str, ...],
                 point: bool) -> tuple[list[np.ndarray], np.ndarray, np.ndarray,
                                       Displacement]:
    """δ per parameter block: joints [(N, 6, 6)], base (N, 6, 6), tool (N, 6, 6 or 3).

    Returns the blocks and the predicted poses T_k (measurement frame).  For a point
    measurement the tool block maps τ_v (3) to the point's displacement (N, 3, 3).
    """
    P = products(state.S, q)
    AdB = adjoint(state.B.rotation, state.B.translation)
    Ad = [adjoint(p.rotation, p.translation) for p in P]
    joints = []
    for j in range(state.S.shape[0]):
        if model == "lines":
            M = Ad[j] - Ad[j + 1]
        else:
            xi = DualVector(state.S[j, :3] * q[:, j, None], state.S[j, 3:] * q[:, j, None])
            Jl = left_jacobian(xi).as_block_matrix()
            M = Ad[j] @ Jl * q[:, j, None, None]
        joints.append(AdB @ M)
    base = np.broadcast_to(np.eye(6), (q.shape[0], 6, 6))
    T = state.B @ P[-1] @ state.N
    if point:
        assert state.x is not None
        Rn = (state.B @ P[-1]).rotation
        tool = Rn  # x ← x + τ_v moves the point by R_{B P_n} τ_v
    else:
        tool = AdB @ Ad[-1]
    return joints, base, tool, T


def point_rows(p: np.ndarray) -> np.ndarray:
    """d p / d δ for a point p moved by the left perturbation δ: [−p̃, I], (N, 3, 6)."""
    out = np.zeros(p.shape[:-1] + (3, 6))
    out[..., :, :3] = -skew(p)
    out[..., :, 3:] = np.eye(3)
    return out
