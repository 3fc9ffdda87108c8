"""Kinematic calibration of serial chains: joint lines, base and tool from measurements."""

from __future__ import annotations

from .fit import calibrate_chain
from .result import CalibrationParameters, ChainCalibration, Identifiability, Observability
from .select import JointAxes, joint_axes_from_motion, select_calibration_poses

__all__ = ["CalibrationParameters", "ChainCalibration", "Identifiability", "JointAxes",
           "Observability", "calibrate_chain", "joint_axes_from_motion",
           "select_calibration_poses"]
