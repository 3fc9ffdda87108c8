"""Estimation: rigid poses from measured points and lines; hand-eye and chain calibration.

Imports only :mod:`dualkin.algebra`, :mod:`dualkin.kinematics` and the private helpers at the root.
"""

from __future__ import annotations

from .align import AlignedStreams, align_streams
from .calibration import (
    ChainCalibration,
    JointAxes,
    calibrate_chain,
    joint_axes_from_motion,
    select_calibration_poses,
)
from .handeye import HandEyeResult, calibrate_hand_eye, solve_ax_xb, solve_ax_zb
from .lines import displacement_from_lines
from .points import (
    COLLINEAR_TOL,
    DegenerateFramesWarning,
    PoseFit,
    PoseStatus,
    displacement_from_points,
    fit_displacement,
)

__all__ = [
    "COLLINEAR_TOL",
    "AlignedStreams",
    "ChainCalibration",
    "DegenerateFramesWarning",
    "HandEyeResult",
    "JointAxes",
    "PoseFit",
    "PoseStatus",
    "align_streams",
    "calibrate_chain",
    "calibrate_hand_eye",
    "displacement_from_lines",
    "displacement_from_points",
    "fit_displacement",
    "joint_axes_from_motion",
    "select_calibration_poses",
    "solve_ax_xb",
    "solve_ax_zb",
]
