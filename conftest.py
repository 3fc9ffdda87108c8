"""Doctest namespace for the examples in docstrings and the README: ``np`` and ``dk``.

Also: modules of optional extras that are not installed are not collected."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

# The compiled kernels need numba (the optional ``fast`` extra): without it, their module is
# not collected for its doctests (tests/test_backend.py skips instead).
collect_ignore = ([] if importlib.util.find_spec("numba")
                  else ["src/dualkin/_numba.py", "src/dualkin/kinematics/_jet_numba.py"])


@pytest.fixture(autouse=True)
def _doctest_names(doctest_namespace: dict) -> None:
    import dualkin

    doctest_namespace["np"] = np
    doctest_namespace["dk"] = dualkin
