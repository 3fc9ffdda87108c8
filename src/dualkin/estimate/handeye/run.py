"""The common driver of the solvers: closed form, robust start, fit, degeneracy, what to say."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import DataWarning, DegenerateMotionWarning, NotConvergedError
from .closed_form import _closed_form, _closed_form_tied
from .degeneracy import _analyse, _assess_closed_form, _Degeneracy, _messages
from .diagnosis import _given_noise_note
from .fit import _Fit
from .model import _component_mask, _Problem, _scales
from .robust import _robust_fit


@dataclass
class _Solution:
    """What a solver hands back to the public function that called it."""

    fit: _Fit                    # the estimate, its noise levels and information
    deg: _Degeneracy             # what the motions do not (or only poorly) determine
    cov: np.ndarray              # (n_par, n_par) covariance of (ξ_X, ξ_Z)
    inliers: np.ndarray          # (N,) bool
    messages: list[str]          # the degeneracy in words
    closed_form: str             # the branch of the closed form ("dual-tensor", "planar", ...)
    said: list[tuple[type[Warning], str]]   # (category, text) for the caller to warn


def _run(p: _Problem, *, method: str, robust: bool, var: np.ndarray, estimate: np.ndarray,
         frame: str, origin: str, where: str) -> _Solution:
    try:
        return _run_checked(p, method=method, robust=robust, var=var, estimate=estimate,
                            frame=frame, origin=origin, where=where)
    except np.linalg.LinAlgError as e:
        raise NotConvergedError(
            f"{where}: the least-squares problem is numerically singular ({e}); check the "
            "poses (units, conventions, outliers: robust=True)") from e


def _run_checked(p: _Problem, *, method: str, robust: bool, var: np.ndarray,
                 estimate: np.ndarray, frame: str, origin: str, where: str) -> _Solution:
    if method not in ("ml", "dual-tensor"):
        raise ValueError(f"{where}: method must be 'ml' or 'dual-tensor', got {method!r}")
    if p.tied:
        RX, tX, how = _closed_form_tied(p)
        RZ, tZ = RX, tX
    else:
        RX, tX, RZ, tZ, how = _closed_form(p.RG, p.tG, p.RC, p.tC)
    inl = np.ones(p.n, dtype=bool)
    if robust:
        (RX, tX, RZ, tZ), inl, var_r = _robust_fit(p, var, estimate)
        var = np.where(_component_mask(estimate), var_r, var)
    weights = inl.astype(float)
    if method == "dual-tensor":
        fit, deg, cov = _assess_closed_form(p, RX, tX, RZ, tZ, var, estimate, weights)
    else:
        fit, deg, cov = _analyse(p, RX, tX, RZ, tZ, var, estimate, weights)
    L, _ = _scales(p, fit.RX, fit.tX)
    # what is to be said, as (category, text): the caller warns (from its own frame, and
    # after adding what it knows, e.g. that the loops do not close)
    said: list[tuple[type[Warning], str]] = []
    if not np.all(estimate):
        note = _given_noise_note(p, fit, weights, rotation=not estimate[0],
                                 translation=not estimate[-1])
        if note:
            said.append((DataWarning, f"{where}: {note}"))
    msgs = _messages(deg, frame, origin, L, tied=p.tied)
    if msgs:
        said.append((DegenerateMotionWarning, f"{where}: " + "; ".join(msgs)))
    return _Solution(fit, deg, cov, inl, msgs, how, said)
