"""The common driver of the solvers: closed form, robust start, fit, degeneracy, what to say."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..._hints import Hinted
from ...errors import DataWarning, DegenerateMotionWarning, NotConvergedError
from .closed_form import _closed_form
from .degeneracy import _analyse, _Degeneracy, _messages
from .diagnosis import _ROBUST, _given_noise_note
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


#: (R_X, t_X, R_Z, t_Z, branch) of a closed form.
_Start = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str]

#: Said when ``method="lines"`` cannot be used.
_LINES_NOTE = ("method='lines' needs motions that rotate about at least two non-parallel axes: "
               "X is the dual-tensor closed form's")


def _run(p: _Problem, *, method: str, robust: bool, var: np.ndarray, estimate: np.ndarray,
         frame: str, origin: str, where: str,
         start: _Start | None = None, closed_form: Callable[[bool], _Start] | None = None,
         notes: tuple[str, ...] = ()) -> _Solution:
    """Solve ``p`` by ``method`` and analyse what the motions determine.

    ``method``: ``"ml"`` (the closed form refined by maximum likelihood) or a closed form
    kept as it is (``"dual-tensor"``, or ``"lines"`` with its ``start``); every method goes
    through the same degeneracy analysis (:func:`~.degeneracy._analyse`).  ``start``:
    (R_X, t_X, R_Z, t_Z, branch) to start from, default the dual-tensor closed form of
    the stations; ``closed_form(planar)``: that closed form (for the tied problem AX = XB,
    computed by the caller from the motions as given), called again with ``planar=True``
    when the analysis finds all rotation axes parallel within the noise and a closed form
    is to be kept.  ``notes``: said with the degeneracy (e.g. that the lines could not be
    used).
    """
    try:
        return _run_checked(p, method=method, robust=robust, var=var, estimate=estimate,
                            frame=frame, origin=origin, where=where, start=start,
                            closed_form=closed_form, notes=notes)
    except np.linalg.LinAlgError as e:
        raise NotConvergedError(Hinted(
            f"{where}: the least-squares problem is numerically singular ({e}); check the "
            "poses (units, conventions, outliers: ", _ROBUST, ")")) from e


def _run_checked(p: _Problem, *, method: str, robust: bool, var: np.ndarray,
                 estimate: np.ndarray, frame: str, origin: str, where: str,
                 start: _Start | None, closed_form: Callable[[bool], _Start] | None,
                 notes: tuple[str, ...]) -> _Solution:
    if method not in ("ml", "dual-tensor") and not (method == "lines" and start is not None):
        raise ValueError(f"{where}: method must be 'ml' or 'dual-tensor', got {method!r}")
    if closed_form is None:
        def closed_form(planar: bool) -> _Start:
            return _closed_form(p.RG, p.tG, p.RC, p.tC, planar=planar)
    RX, tX, RZ, tZ, how = closed_form(False) if start is None else start
    inl = np.ones(p.n, dtype=bool)
    if robust:
        (RX, tX, RZ, tZ), inl, var_r = _robust_fit(p, var, estimate)
        var = np.where(_component_mask(estimate), var_r, var)
    weights = inl.astype(float)
    fit, deg, cov = _analyse(p, RX, tX, RZ, tZ, var, estimate, weights,
                             refine=method == "ml")
    if method != "ml" and not robust and len(deg.reset) == 1 and how not in ("planar",
                                                                             "translations"):
        # all rotation axes parallel within the noise: the closed form's rotation about them
        # comes from the translations (its planar branch), not from the noise of the axes
        RX, tX, RZ, tZ, how = closed_form(True)
        fit, deg, cov = _analyse(p, RX, tX, RZ, tZ, var, estimate, weights, refine=False)
        if method == "lines" and _LINES_NOTE not in notes:
            notes = (_LINES_NOTE, *notes)
    L, _ = _scales(p, fit.RX, fit.tX)
    # what is to be said, as (category, text): the caller warns (from its own frame, and
    # after adding what it knows, e.g. that the loops do not close)
    said: list[tuple[type[Warning], str]] = []
    if not np.all(estimate):
        note = _given_noise_note(p, fit, weights, rotation=not estimate[0],
                                 translation=not estimate[-1])
        if note:
            said.append((DataWarning, Hinted(f"{where}: ", note)))
    msgs = [*notes, *_messages(deg, frame, origin, L, tied=p.tied)]
    if msgs:
        said.append((DegenerateMotionWarning, f"{where}: " + "; ".join(msgs)))
    return _Solution(fit, deg, cov, inl, msgs, how, said)
