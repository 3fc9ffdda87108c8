"""dualkin: rigid-body kinematics with dual numbers, dual vectors and dual tensors.

The top level holds the core objects and the main entry points; everything else is in a
namespace, one per layer (see ``docs/architecture.md``):

* :mod:`dualkin.dual` — the dual algebra: functions of dual numbers (``dk.dual.exp``,
  ``dk.dual.sin`` …), ``spin``, ``dyad``, ``triple``, bases;
* :mod:`dualkin.kinematics` — displacements, screws, twists and their derivatives, SE(3)
  Jacobians, covariances;
* :mod:`dualkin.estimate` — poses from points and lines, hand-eye calibration;
* :mod:`dualkin.biomech` — segments, helical axes, mean axes, error models, the bootstrap;
* :mod:`dualkin.io` — marker, pose and table files;
* :mod:`dualkin.study` — many recordings at once (imported on first use);
* :mod:`dualkin.errors` — the exception and warning classes.

Conventions (storage, signs, orders) are stated once in ``docs/conventions.md``.

Examples
--------
>>> import dualkin as dk
>>> a = dk.DualNumber(1.0, 2.0)
>>> bool(np.isclose(dk.dual.sin(a).dual, 2.0 * np.cos(1.0)))
True
"""

# ruff: noqa: E402  (the interrupt handlers go in before any other import)
from __future__ import annotations

from . import _interrupt

# first of all: when this process is the dualkin command, Ctrl-C during the imports
# below must print one line, not a traceback (a no-op for programs importing dualkin)
_interrupt.install_if_command()

import numpy as np  # noqa: F401  (used by the doctest above)

from . import biomech, dual, errors, estimate, kinematics
from ._backend import get_backend, set_backend
from ._markers import MarkerData
from .algebra import DualNumber, DualTensor, DualVector
from .biomech import (
    AxesAnalysis,
    HelicalAxes,
    InstantaneousHelicalAxes,
    MeanAxis,
    RelativePoses,
    analyse_axes,
    finite_helical_axes,
    instantaneous_helical_axes,
    mean_axis,
    segment_poses,
)
from .estimate import (
    HandEyeResult,
    PoseFit,
    calibrate_chain,
    calibrate_hand_eye,
    fit_displacement,
    joint_axes_from_motion,
    select_calibration_poses,
    solve_ax_xb,
    solve_ax_zb,
)
from .kinematics import (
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
    derivative_weights,
    planar_invariants,
    twists_from_displacements,
)

__version__ = "0.1.0"

#: Names imported on first use, from the namespace that holds them: the file readers and the
#: study runner pull in pathlib, csv, json, hashlib … which the maths does not need.
_LAZY = {"read_markers": "io", "batch_axes": "study", "BatchTable": "study"}

#: The modules imported on first use (``dk.io``, ``dk.study``, ``dk.plot``, ``dk.demo``;
#: ``dk.batch`` is the deprecated module of the study runner).
_LAZY_MODULES = ("io", "study", "plot", "demo", "batch")

#: Names of the first release that moved from the top level to a namespace: name → namespace.
#: ``dk.<name>`` still works, with a DualkinDeprecationWarning naming ``dk.<namespace>.<name>``.
_MOVED: dict[str, str] = {
    **dict.fromkeys(("arccos", "arcsin", "arctan", "arctan2", "as_dual_number", "cos", "dyad",
                     "exp", "line_dual_angle", "log", "reciprocal_basis", "sin", "spin", "sqrt",
                     "tan", "triple"), "dual"),
    **dict.fromkeys(("DataFileError", "DataWarning", "DegenerateBasisError",
                     "DegenerateMarkersError", "DegenerateMotionError",
                     "DegenerateMotionWarning", "DualkinError", "LabelNotFoundError",
                     "LoopClosureWarning", "NotConvergedError", "NotOrthogonalError",
                     "ZeroDivisorError"), "errors"),
    **dict.fromkeys(("DEFAULT_TOL", "acceleration_tensor", "acceleration_tensor_from_velocity",
                     "body_to_spatial", "body_twist", "compose_covariance",
                     "displacement_acceleration", "displacement_rate",
                     "instantaneous_screw", "invert_covariance", "left_jacobian",
                     "left_jacobian_inv", "point_acceleration", "point_velocity",
                     "right_jacobian", "right_jacobian_inv", "sclerp", "spatial_to_body",
                     "spatial_twist", "velocity_tensor"), "kinematics"),
    **dict.fromkeys(("COLLINEAR_TOL", "AlignedStreams", "DegenerateFramesWarning",
                     "PoseStatus", "align_streams", "displacement_from_lines",
                     "displacement_from_points"), "estimate"),
    **dict.fromkeys(("AxisUncertainty", "fha_error", "inverse_variance_weights",
                     "marker_spread", "mean_axis_uncertainty"), "biomech"),
}


def _submodule(name: str) -> object:
    import importlib

    return importlib.import_module(f".{name}", __name__)


def __getattr__(name: str) -> object:
    if name in _LAZY_MODULES:
        return _submodule(name)
    if name in _LAZY:
        return getattr(_submodule(_LAZY[name]), name)
    if name in _MOVED:
        from ._deprecate import warn_renamed

        where = _MOVED[name]
        warn_renamed(f"dualkin.{name}", f"dualkin.{where}.{name}")
        return getattr(_submodule(where), name)
    raise AttributeError(f"module 'dualkin' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY, *_LAZY_MODULES} - set(_MOVED))


__all__ = [
    "AxesAnalysis",
    "BatchTable",
    "Chain",
    "ChainJacobian",
    "Displacement",
    "DualNumber",
    "DualQuaternion",
    "DualTensor",
    "DualVector",
    "FrameGraph",
    "HandEyeResult",
    "HelicalAxes",
    "IKResult",
    "InstantaneousHelicalAxes",
    "InstantaneousScrew",
    "MarkerData",
    "MeanAxis",
    "MotionJet",
    "PoseFit",
    "RelativePoses",
    "Screw",
    "ScrewInterpolator",
    "Singularity",
    "__version__",
    "analyse_axes",
    "batch_axes",
    "biomech",
    "calibrate_chain",
    "calibrate_hand_eye",
    "derivative_weights",
    "dual",
    "errors",
    "estimate",
    "finite_helical_axes",
    "fit_displacement",
    "get_backend",
    "instantaneous_helical_axes",
    "io",
    "joint_axes_from_motion",
    "kinematics",
    "mean_axis",
    "planar_invariants",
    "read_markers",
    "segment_poses",
    "select_calibration_poses",
    "set_backend",
    "solve_ax_xb",
    "solve_ax_zb",
    "study",
    "twists_from_displacements",
]
