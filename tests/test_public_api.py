"""The public surface: a short top level, one namespace per layer, and every name of the last
release still working for one release with a deprecation warning that names its new place."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

import dualkin as dk
from dualkin.errors import DualkinDeprecationWarning

NAMESPACES = ("dual", "errors", "kinematics", "estimate", "biomech", "io", "study")

#: The top level of release 0.1.0 (``dk.__all__`` then), each to be reachable still.
OLD_TOP_LEVEL = [
    "COLLINEAR_TOL", "DEFAULT_TOL", "AlignedStreams", "AxesAnalysis", "AxisUncertainty",
    "BatchTable", "DataFileError", "DataWarning", "DegenerateBasisError",
    "DegenerateFramesWarning", "DegenerateMarkersError", "DegenerateMotionError",
    "DegenerateMotionWarning", "Displacement", "DualNumber", "DualQuaternion", "DualTensor",
    "DualVector", "DualkinError", "HandEyeResult", "HelicalAxes", "InstantaneousHelicalAxes",
    "InstantaneousScrew", "LabelNotFoundError", "LoopClosureWarning", "MeanAxis",
    "NotConvergedError", "NotOrthogonalError", "PoseFit", "PoseStatus", "RelativePoses",
    "Screw", "ScrewInterpolator", "ZeroDivisorError", "__version__",
    "acceleration_tensor", "acceleration_tensor_from_velocity", "align_streams", "analyse_axes",
    "arccos", "arcsin", "arctan", "arctan2", "as_dual_number", "batch_axes", "body_to_spatial",
    "body_twist", "calibrate_hand_eye", "compose_covariance", "cos", "derivative_weights",
    "displacement_acceleration", "displacement_from_lines", "displacement_from_points",
    "displacement_rate", "dual", "dyad", "exp", "fha_error", "finite_helical_axes",
    "fit_displacement", "get_backend", "instantaneous_helical_axes", "instantaneous_screw",
    "inverse_variance_weights", "invert_covariance", "io", "left_jacobian", "left_jacobian_inv",
    "line_dual_angle", "log", "marker_spread", "mean_axis", "mean_axis_uncertainty",
    "point_acceleration", "point_velocity", "reciprocal_basis", "right_jacobian",
    "right_jacobian_inv", "sclerp", "segment_poses", "set_backend", "sin", "solve_ax_xb",
    "solve_ax_zb", "spatial_to_body", "spatial_twist", "spin", "sqrt", "tan", "triple",
    "twists_from_displacements", "velocity_tensor",
]


def test_the_top_level_is_short_and_resolves_without_warnings() -> None:
    names = [n for n in dk.__all__ if n not in NAMESPACES]
    assert 30 <= len(names) <= 45, len(names)  # about 40 besides the namespaces
    assert len(set(dk.__all__)) == len(dk.__all__)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in dk.__all__:
            getattr(dk, name)
    for ns in NAMESPACES:
        assert ns in dk.__all__


@pytest.mark.parametrize("ns", NAMESPACES)
def test_each_namespace_lists_names_it_holds(ns: str) -> None:
    mod = getattr(dk, ns)
    assert mod.__all__ and len(set(mod.__all__)) == len(mod.__all__)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in mod.__all__:
            assert getattr(mod, name) is not None, name
    # a top-level object that also lives in a namespace is the same object there
    for name in mod.__all__:
        if name in dk.__all__:
            assert getattr(dk, name) is getattr(mod, name), (ns, name)


def test_every_name_of_the_last_release_still_works() -> None:
    for name in OLD_TOP_LEVEL:
        if name in dk.__all__:
            continue
        assert name in dk._MOVED, f"dk.{name} is neither at the top level nor moved"
    assert set(dk._MOVED) <= set(OLD_TOP_LEVEL)  # nothing new is born deprecated


@pytest.mark.parametrize("name", sorted(dk._MOVED))
def test_a_moved_name_warns_and_names_its_new_place(name: str) -> None:
    ns = dk._MOVED[name]
    with pytest.warns(DualkinDeprecationWarning,
                      match=rf"^dualkin\.{name} is deprecated .*; use dualkin\.{ns}\.{name}$"):
        old = getattr(dk, name)
    new = getattr(getattr(dk, ns), name)
    assert old is new
    assert name not in dir(dk)


def test_from_import_of_a_moved_name_warns_at_the_caller() -> None:
    with pytest.warns(DualkinDeprecationWarning, match=r"use dualkin\.dual\.exp") as rec:
        from dualkin import exp
    assert exp is dk.dual.exp
    assert all(w.filename == __file__ for w in rec)  # points at the user's line


def test_the_deprecation_is_a_deprecation_warning() -> None:
    assert issubclass(DualkinDeprecationWarning, DeprecationWarning)
    with pytest.warns(DeprecationWarning, match="dualkin.dual.log"):
        assert dk.log(dk.DualNumber(1.0, 2.0)).dual == 2.0


def test_unknown_names_are_attribute_errors() -> None:
    with pytest.raises(AttributeError, match="no attribute 'nonesuch'"):
        dk.nonesuch  # noqa: B018


def test_exp_and_log_are_not_at_the_top_level() -> None:
    assert "exp" not in dk.__all__ and "log" not in dk.__all__
    assert "exp" in dk.dual.__all__ and "log" in dk.dual.__all__


def test_import_dualkin_leaves_io_and_study_for_later() -> None:
    code = ("import sys, dualkin\n"
            "assert 'dualkin.io' not in sys.modules, 'io'\n"
            "assert not any(m.startswith(('dualkin.study', 'dualkin.batch')) "
            "for m in sys.modules), 'study'\n"
            "dualkin.study\nassert any(m.startswith(('dualkin.study', 'dualkin.batch')) "
            "for m in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


# ------------------------------------------------------------------ slide (was translation)
def test_screw_slide_and_its_old_name() -> None:
    s = dk.Screw.from_point_direction([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2, 0.3)
    assert float(s.slide) == 0.3
    with pytest.warns(DualkinDeprecationWarning, match=r"Screw\.translation .*Screw\.slide"):
        assert float(s.translation) == 0.3
    with pytest.warns(DualkinDeprecationWarning, match="slide="):
        t = dk.Screw.from_point_direction([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2,
                                          translation=0.3)
    assert float(t.slide) == 0.3
    with pytest.raises(TypeError, match="not also"), pytest.warns(DualkinDeprecationWarning):
        dk.Screw.from_point_direction([0.0, 0, 0], [0, 0, 1.0], 1.0, 0.3, translation=0.3)
    with pytest.raises(TypeError, match="missing"):
        dk.Screw.from_point_direction([0.0, 0, 0], [0, 0, 1.0], 1.0)
    assert "slide=" in repr(s) and "translation" not in repr(s)
    # the vector ρ of a displacement keeps its name
    D = dk.Displacement.from_screw(s)
    assert np.asarray(D.translation).shape == (3,)


def test_helical_axes_slide_and_its_old_name() -> None:
    tpl = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    xi = dk.DualVector(np.radians([0.0, 30, 60])[:, None] * [0.0, 0.0, 1.0],
                       np.array([0.0, 0.1, 0.2])[:, None] * [0.0, 0.0, 1.0])
    fha = dk.finite_helical_axes(dk.Displacement.exp(xi)[:, None].apply(tpl))
    np.testing.assert_allclose(fha.slide[fha.valid], [0.1, 0.2], atol=1e-12)
    with pytest.warns(DualkinDeprecationWarning, match=r"HelicalAxes\.slide"):
        np.testing.assert_array_equal(fha.translation, fha.slide)
