"""Rigid motion on dual tensors: displacements R = Q + ε ρ̃ Q, screws, motion (Φ, Ψ, ISA),
sampled derivatives.

Imports only :mod:`dualkin.algebra` and the private helpers at the package root.
"""

from __future__ import annotations

from .chain import Chain
from .chain_jacobian import ChainJacobian, Singularity
from .covariance import compose_covariance, invert_covariance
from .derivatives import derivative_weights, twists_from_displacements
from .displacement import DEFAULT_TOL, Displacement, sclerp
from .dualquat import DualQuaternion
from .frames import FrameGraph, FrameGraphError
from .ik import IKResult
from .interpolate import ScrewInterpolator
from .jacobians import left_jacobian, left_jacobian_inv, right_jacobian, right_jacobian_inv
from .jet import IsaMotion, MotionJet
from .motion import (
    acceleration_tensor,
    acceleration_tensor_from_velocity,
    body_to_spatial,
    body_twist,
    displacement_acceleration,
    displacement_rate,
    instantaneous_screw,
    point_acceleration,
    point_velocity,
    spatial_to_body,
    spatial_twist,
    velocity_tensor,
)
from .planar import PlanarInvariants, planar_invariants
from .screw import InstantaneousScrew, Screw

__all__ = [
    "DEFAULT_TOL",
    "Chain",
    "ChainJacobian",
    "Displacement",
    "DualQuaternion",
    "FrameGraph",
    "FrameGraphError",
    "IKResult",
    "InstantaneousScrew",
    "IsaMotion",
    "MotionJet",
    "PlanarInvariants",
    "Screw",
    "ScrewInterpolator",
    "Singularity",
    "acceleration_tensor",
    "acceleration_tensor_from_velocity",
    "body_to_spatial",
    "body_twist",
    "compose_covariance",
    "derivative_weights",
    "displacement_acceleration",
    "displacement_rate",
    "instantaneous_screw",
    "invert_covariance",
    "left_jacobian",
    "left_jacobian_inv",
    "planar_invariants",
    "point_acceleration",
    "point_velocity",
    "right_jacobian",
    "right_jacobian_inv",
    "sclerp",
    "spatial_to_body",
    "spatial_twist",
    "twists_from_displacements",
    "velocity_tensor",
]
