"""The singular factors of ``dualkin._kernels`` (sin x/x, (1 - cos x)/x², ...)."""

from __future__ import annotations

import numpy as np


def test_float32_singular_factors_are_accurate_to_float32():
    """The cancelling closed forms switch to their series over a wider range in float32."""
    from dualkin import _kernels as K

    x = np.linspace(1e-3, 1.5, 400)
    for f in (K.sinc3, K.log_coeff, K.cosc):
        r64 = f(x)
        r32 = f(x.astype(np.float32))
        assert r32.dtype == np.float32
        assert np.max(np.abs(r32 - r64) / np.abs(r64)) < 2e-6, f.__name__
