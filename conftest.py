"""Doctest namespace for the examples in docstrings and the README: ``np`` and ``dk``."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(autouse=True)
def _doctest_names(doctest_namespace: dict) -> None:
    import dualkin

    doctest_namespace["np"] = np
    doctest_namespace["dk"] = dualkin
