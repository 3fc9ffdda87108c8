"""Kinematic calibration of serial chains: joint lines, base and tool from measurements."""

from __future__ import annotations

from .fit import calibrate_chain
from .result import CalibrationParameters, ChainCalibration, Identifiability, Observability

__all__ = ["CalibrationParameters", "ChainCalibration", "Identifiability", "Observability",
           "calibrate_chain"]
