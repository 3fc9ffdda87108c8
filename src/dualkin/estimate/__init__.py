"""Estimation: rigid poses from measured points and lines.

Imports only :mod:`dualkin.algebra`, :mod:`dualkin.kinematics` and the private helpers at the root.
"""

from __future__ import annotations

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
    "DegenerateFramesWarning",
    "PoseFit",
    "PoseStatus",
    "displacement_from_lines",
    "displacement_from_points",
    "fit_displacement",
]
