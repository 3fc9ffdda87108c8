"""dualkin: rigid-body kinematics with dual numbers, dual vectors and dual tensors.

Conventions (storage, signs, orders) are stated once in ``docs/conventions.md``.

Examples
--------
>>> import dualkin as dk
>>> a = dk.DualNumber(1.0, 2.0)
>>> bool(np.isclose(dk.sin(a).dual, 2.0 * np.cos(1.0)))
True
"""

# ruff: noqa: E402  (the interrupt handlers go in before any other import)
from __future__ import annotations

from . import _interrupt

# first of all: when this process is the dualkin command, Ctrl-C during the imports
# below must print one line, not a traceback (a no-op for programs importing dualkin)
_interrupt.install_if_command()

import numpy as np  # noqa: F401  (used by the doctest above)

from . import dual
from ._backend import get_backend, set_backend
from .algebra import (
    DualNumber,
    DualTensor,
    DualVector,
    arccos,
    arcsin,
    arctan,
    arctan2,
    as_dual_number,
    cos,
    dyad,
    exp,
    line_dual_angle,
    log,
    reciprocal_basis,
    sin,
    spin,
    sqrt,
    tan,
    triple,
)
from .biomech import (
    AxesAnalysis,
    AxisUncertainty,
    HelicalAxes,
    InstantaneousHelicalAxes,
    MeanAxis,
    RelativePoses,
    analyse_axes,
    fha_error,
    finite_helical_axes,
    instantaneous_helical_axes,
    inverse_variance_weights,
    marker_spread,
    mean_axis,
    mean_axis_uncertainty,
    segment_poses,
)
from .errors import (
    ChainError,
    DataFileError,
    DataWarning,
    DegenerateBasisError,
    DegenerateMarkersError,
    DegenerateMotionError,
    DegenerateMotionWarning,
    DualkinError,
    FrameRangeError,
    LabelNotFoundError,
    LoopClosureWarning,
    NotConvergedError,
    NotOrthogonalError,
    URDFError,
    ZeroDivisorError,
)
from .estimate import (
    COLLINEAR_TOL,
    AlignedStreams,
    DegenerateFramesWarning,
    HandEyeResult,
    PoseFit,
    PoseStatus,
    align_streams,
    calibrate_chain,
    calibrate_hand_eye,
    displacement_from_lines,
    displacement_from_points,
    fit_displacement,
    joint_axes_from_motion,
    select_calibration_poses,
    solve_ax_xb,
    solve_ax_zb,
)
from .kinematics import (
    DEFAULT_TOL,
    Chain,
    ChainJacobian,
    Displacement,
    DualQuaternion,
    FrameGraph,
    IKResult,
    InstantaneousScrew,
    MotionJet,
    Screw,
    ScrewInterpolator,
    Singularity,
    acceleration_tensor,
    acceleration_tensor_from_velocity,
    body_to_spatial,
    body_twist,
    compose_covariance,
    derivative_weights,
    displacement_acceleration,
    displacement_rate,
    instantaneous_screw,
    invert_covariance,
    left_jacobian,
    left_jacobian_inv,
    planar_invariants,
    point_acceleration,
    point_velocity,
    right_jacobian,
    right_jacobian_inv,
    sclerp,
    spatial_to_body,
    spatial_twist,
    twists_from_displacements,
    velocity_tensor,
)

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    # Imported on first use: the file readers and writers (``dk.io``), the study runner
    # (``dk.study``, ``dk.batch_axes``, ``dk.BatchTable``), the demo data and the figures pull
    # in pathlib, csv, json, hashlib … which the maths does not need (``import dualkin`` stays
    # light).  ``dk.batch`` is the deprecated module of the study runner.
    import importlib

    if name in ("io", "batch", "demo", "plot", "study"):
        return importlib.import_module(f".{name}", __name__)
    if name in ("batch_axes", "BatchTable"):
        return getattr(importlib.import_module(".study", __name__), name)
    raise AttributeError(f"module 'dualkin' has no attribute {name!r}")

__all__ = [
    "COLLINEAR_TOL",
    "DEFAULT_TOL",
    "AlignedStreams",
    "AxesAnalysis",
    "AxisUncertainty",
    "BatchTable",
    "Chain",
    "ChainError",
    "ChainJacobian",
    "DataFileError",
    "DataWarning",
    "DegenerateBasisError",
    "DegenerateFramesWarning",
    "DegenerateMarkersError",
    "DegenerateMotionError",
    "DegenerateMotionWarning",
    "Displacement",
    "DualNumber",
    "DualQuaternion",
    "DualTensor",
    "DualVector",
    "DualkinError",
    "FrameGraph",
    "FrameRangeError",
    "HandEyeResult",
    "HelicalAxes",
    "IKResult",
    "InstantaneousHelicalAxes",
    "InstantaneousScrew",
    "LabelNotFoundError",
    "LoopClosureWarning",
    "MeanAxis",
    "MotionJet",
    "NotConvergedError",
    "NotOrthogonalError",
    "PoseFit",
    "PoseStatus",
    "RelativePoses",
    "Screw",
    "ScrewInterpolator",
    "Singularity",
    "URDFError",
    "ZeroDivisorError",
    "__version__",
    "acceleration_tensor",
    "acceleration_tensor_from_velocity",
    "align_streams",
    "analyse_axes",
    "arccos",
    "arcsin",
    "arctan",
    "arctan2",
    "as_dual_number",
    "batch_axes",
    "body_to_spatial",
    "body_twist",
    "calibrate_chain",
    "calibrate_hand_eye",
    "compose_covariance",
    "cos",
    "derivative_weights",
    "displacement_acceleration",
    "displacement_from_lines",
    "displacement_from_points",
    "displacement_rate",
    "dual",
    "dyad",
    "exp",
    "fha_error",
    "finite_helical_axes",
    "fit_displacement",
    "get_backend",
    "instantaneous_helical_axes",
    "instantaneous_screw",
    "inverse_variance_weights",
    "invert_covariance",
    "io",
    "joint_axes_from_motion",
    "left_jacobian",
    "left_jacobian_inv",
    "line_dual_angle",
    "log",
    "marker_spread",
    "mean_axis",
    "mean_axis_uncertainty",
    "planar_invariants",
    "point_acceleration",
    "point_velocity",
    "reciprocal_basis",
    "right_jacobian",
    "right_jacobian_inv",
    "sclerp",
    "segment_poses",
    "select_calibration_poses",
    "set_backend",
    "sin",
    "solve_ax_xb",
    "solve_ax_zb",
    "spatial_to_body",
    "spatial_twist",
    "spin",
    "sqrt",
    "tan",
    "triple",
    "twists_from_displacements",
    "velocity_tensor",
]
