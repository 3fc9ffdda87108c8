"""Diagnosis: given noise levels that do not fit, loops that do not close (conventions)."""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from ..._hints import Hint, Hinted
from ...kinematics.displacement import Displacement
from .fit import _Fit
from .model import _components, _identity_maps, _loop, _Problem

#: Given noise levels more than this factor away from what the loops show are said.
GIVEN_NOISE_FACTOR = 5.0

#: "robust=True", as a hint.
_ROBUST = Hint("robust", "robust=True", value=True)


#: "rotation_sigma is in radians", as a hint (the command line takes degrees).
_RADIANS = Hint("rotation_sigma", "rotation_sigma is in radians", unit="rad", form="unit")


def _given_noise_note(p: _Problem, fit: _Fit, weights: np.ndarray, rotation: bool = True,
                      translation: bool = True) -> str:
    """A note when given noise levels disagree grossly with the loop residuals: the
    rotation and the translation parts of the loops, each in units of its own marginal
    covariance, against their degrees of freedom."""
    used = np.asarray(weights) > 0
    n = int(np.count_nonzero(used))
    if n * 3 <= fit.H.shape[0] // 2:
        return ""
    r, aux = _loop(p, fit.RX, fit.tX, fit.RZ, fit.tZ)
    S = np.einsum("k,knij->nij", fit.var, _components(p, aux))[used]
    r = r[used]
    dof = 3 * n - fit.H.shape[0] // 2
    parts = []
    for name, sl, given in (("rotation", slice(0, 3), rotation),
                            ("translation", slice(3, 6), translation)):
        if not given:
            continue
        chi = float(np.einsum("ni,nij,nj->", r[:, sl], np.linalg.inv(S[:, sl, sl]), r[:, sl]))
        ratio = float(np.sqrt(chi / dof))
        if np.isfinite(ratio) and not 1 / GIVEN_NOISE_FACTOR <= ratio <= GIVEN_NOISE_FACTOR:
            parts.append(f"the {name}s {ratio:.3g} ×")
    if not parts:
        return ""
    sr = np.degrees(np.sqrt(fit.var[[0, 2]]))
    st = np.sqrt(fit.var[[1, 3]])
    return Hinted(f"the loops scatter unlike the given noise levels ({' and '.join(parts)} what "
                  f"they predict; given: rotation {sr[0]:.3g} / {sr[1]:.3g} deg, translation "
                  f"{st[0]:.3g} / {st[1]:.3g} per axis for robot / camera — ", _RADIANS,
                  "); the weights and the degeneracy tests rely on them: give levels that "
                  "fit, or leave them out to have them estimated")


#: Loop residuals beyond which the stations are said not to close (pose noise of real set-ups
#: gives well under 1°; a wrong convention or gross outliers give tens of degrees).
LOOP_ROTATION_LIMIT = float(np.radians(5.0))
#: … or translation residuals (RMS) beyond this fraction of the median camera–target distance.
LOOP_TRANSLATION_FRACTION = 0.1


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


#: An other pose convention whose loops close this much better than the given one's (in
#: RMS rotation, rad, plus RMS translation over the camera–target distance) is said even
#: when the given loops are not grossly open.  Correct conventions on simulated stations
#: (4–30 stations, general, planar, small and translation motions, both set-ups, noise up
#: to 2° / 5 mm) leave every other convention above 0.75 of their score.
CLOSES_BETTER = 1 / 3


def _score(rot: float, tr: float, scale: float) -> float:
    """RMS rotation (rad) plus RMS translation relative to the camera–target distance."""
    return rot + (tr / scale if scale > 0 else 0.0)


def _closed_form_score(RG: np.ndarray, tG: np.ndarray, RC: np.ndarray, tC: np.ndarray,
                       scale: float) -> float:
    """The score of the dual-tensor closed form's loops for Z = G X C (NaN if it fails)."""
    from .closed_form import _closed_form

    try:  # the closed form does not warn: no catch_warnings here, which would reset the
        # callers' once-per-line registry of warnings on every calibration
        with np.errstate(all="ignore"):
            RX, tX, RZ, tZ, _ = _closed_form(RG, tG, RC, tC)
            maps = _identity_maps(len(RG))
            r, _ = _loop(_Problem(RG, tG, RC, tC, maps, maps), RX, tX, RZ, tZ)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        return float("nan")
    return _score(_rms(np.linalg.norm(r[:, :3], axis=1)), _rms(np.linalg.norm(r[:, 3:], axis=1)),
                  scale)


def _closes(rot: float, tr: float, scale: float) -> bool:
    """Loops within the limits of closing: rotation under LOOP_ROTATION_LIMIT, translation
    under LOOP_TRANSLATION_FRACTION of the camera–target distance."""
    return rot < LOOP_ROTATION_LIMIT and not (scale > 0 and tr > LOOP_TRANSLATION_FRACTION * scale)


def _other_conventions(R: Displacement, C: Displacement, setup: str
                       ) -> list[tuple[Any, Displacement, Displacement, str]]:
    """(label, robot, camera, setup) of the other pose conventions: the camera, the robot or
    both inverted, and the other set-up."""
    other = "eye-to-hand" if setup == "eye-in-hand" else "eye-in-hand"
    return [(Hinted(Hint("camera", "the camera poses inverted (cam2target instead of "
                         "target2cam)", form="inverted")), R, C.inv(), setup),
            (Hinted(Hint("robot", "the robot poses inverted (base2gripper instead of "
                         "gripper2base)", form="inverted")), R.inv(), C, setup),
            (Hinted(Hint("poses", "both inverted", form="inverted")), R.inv(), C.inv(), setup),
            (Hinted(Hint("setup", f"setup={other!r}", value=other)), R, C, other)]


def _refit_loops(refit: Callable[..., Any], R: Displacement, C: Displacement, setup: str,
                 robust: bool) -> tuple[float, float] | None:
    """RMS rotation and translation loop residuals of a quiet refit (warnings kept back, no
    loop check of its own), or None if it fails."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            alt = refit(R, C, setup=setup, robust=robust, _check_loops=False)
    except (ValueError, ArithmeticError):
        return None
    return _rms(alt.rotation_residuals), _rms(alt.translation_residuals)


def _closes_better(refit: Callable[..., Any], R: Displacement, C: Displacement, setup: str,
                   robust: bool, r_rot: float, r_tr: float, scale: float) -> str | None:
    """A note when loops that are not grossly open close far better under another pose
    convention.

    Motions that turn the camera about the target (it keeps the target in view), mostly
    about one or two axes, let a wrong convention close the loops to a few centimetres and
    tenths of a degree: under the > 5° / 10 % test, but many times worse than the right
    convention, and with X metres off.  A cheap screen first (the closed forms of the
    three other combinations of inverted robot and camera poses; eye-to-hand is the
    robot-inverted loop), then the maximum-likelihood fits of the conventions that pass it.
    """
    s0 = _score(r_rot, r_tr, scale)
    if not s0 > 0:
        return None
    inv_robot = setup == "eye-to-hand"  # the loop of eye-to-hand is Z = G⁻¹ X C
    RG, tG, RGi, tGi = R.rotation, R.translation, R.inv().rotation, R.inv().translation
    RC, tCm, RCi, tCi = C.rotation, C.translation, C.inv().rotation, C.inv().translation
    forms = [(a, b) for a in (False, True) for b in (False, True) if (a, b) != (inv_robot, False)]
    screen = [_closed_form_score(*((RGi, tGi) if a else (RG, tG)),
                                 *((RCi, tCi) if b else (RC, tCm)), scale) for a, b in forms]
    if not any(x < CLOSES_BETTER * s0 for x in screen):
        return None
    better = []
    for label, Ri, Ci, su in _other_conventions(R, C, setup):
        loops = _refit_loops(refit, Ri, Ci, su, robust)
        if loops is None:
            continue
        a_rot, a_tr = loops
        score = _score(a_rot, a_tr, scale)
        if score < CLOSES_BETTER * s0:
            better.append((score, label, a_rot, a_tr))
    if not better:
        return None
    better.sort(key=lambda c: c[0])
    _, label, a_rot, a_tr = better[0]
    out = Hinted("the station loops close far better with another pose convention: with ",
                 label, f" RMS residuals {np.degrees(a_rot):.3g} deg and {a_tr:.3g} (length "
                 f"unit), against {np.degrees(r_rot):.3g} deg and {r_tr:.3g} as given")
    if len(better) > 1:
        out = Hinted(out, "; also with ", Hinted.join_all(", ", (
            Hinted(lab, f" ({np.degrees(ar):.3g} deg, {at:.3g})") for _, lab, ar, at in
            better[1:])))
    return Hinted(out, ": check the pose conventions (a wrong one gives an X that can be "
                  "metres off while its loops look only noisy)")


def _loop_closure(refit: Callable[..., Any], robot: Any, camera: Any, setup: str, robust: bool,
                  method: str, rot: np.ndarray, tr: np.ndarray, tC: np.ndarray,
                  inliers: np.ndarray, noise_given: bool = False) -> str | None:
    """A plain-words note when the loops do not close, naming a convention that closes them
    (or, with noise levels given, saying that the given levels are what breaks the fit).

    ``refit``: :func:`~.api.calibrate_hand_eye`, called on the alternatives (by maximum
    likelihood, noise levels estimated, without this check)."""
    use = inliers if np.any(inliers) else np.ones_like(inliers)
    scale = float(np.median(np.linalg.norm(tC, axis=-1)))
    r_rot, r_tr = _rms(rot[use]), _rms(tr[use])
    bad_tr = scale > 0 and r_tr > LOOP_TRANSLATION_FRACTION * scale
    R = robot if isinstance(robot, Displacement) else Displacement.from_matrix(robot)
    C = camera if isinstance(camera, Displacement) else Displacement.from_matrix(camera)
    if not (r_rot > LOOP_ROTATION_LIMIT or bad_tr):
        return _closes_better(refit, R, C, setup, robust, r_rot, r_tr, scale)
    tries: list[tuple[Any, Displacement, Displacement, str]] = (
        [("the noise levels estimated instead of given", R, C, setup)] if noise_given else [])
    if method == "dual-tensor":
        tries.insert(0, ("the maximum-likelihood refinement", R, C, setup))
    tries += _other_conventions(R, C, setup)
    closing = []
    for label, Ri, Ci, su in tries:
        loops = _refit_loops(refit, Ri, Ci, su, robust)
        if loops is None:
            continue
        a_rot, a_tr = loops
        if _closes(a_rot, a_tr, scale):
            # rotation residuals alone often cannot tell an inverted robot from an inverted
            # camera: rank by rotation plus translation relative to the camera distance
            closing.append((_score(a_rot, a_tr, scale), label, a_rot, a_tr))
    closing.sort(key=lambda c: c[0])
    text = (f"the station loops do not close: RMS residuals {np.degrees(r_rot):.3g} deg and "
            f"{r_tr:.3g} (length unit), far above what pose noise gives")
    ml = [c for c in closing if c[1] == "the maximum-likelihood refinement"]
    if ml:
        _, _, a_rot, a_tr = ml[0]
        return Hinted(text, "; with the maximum-likelihood refinement (",
                      Hint("method", "method='ml'", value="ml"),
                      f") they close ({np.degrees(a_rot):.3g} deg, {a_tr:.3g}): the closed form "
                      "alone does not fit these motions")
    same = [c for c in closing if c[1].startswith("the noise levels estimated")]
    if same:
        _, _, a_rot, a_tr = same[0]
        return Hinted(text, f"; with the noise levels estimated instead of given they close "
                      f"({np.degrees(a_rot):.3g} deg, {a_tr:.3g}): the given noise levels "
                      "do not fit the poses (", _RADIANS, ")")
    if closing:
        _, label, a_rot, a_tr = closing[0]
        out = Hinted(text, "; with ", label,
                     f" they close best ({np.degrees(a_rot):.3g} deg, {a_tr:.3g})")
        if len(closing) > 1:
            out = Hinted(out, "; also, less well, with ", Hinted.join_all(", ", (
                Hinted(lab, f" ({np.degrees(ar):.3g} deg, {at:.3g})")
                for _, lab, ar, at in closing[1:])))
        return Hinted(out, ": check the pose conventions")
    reordered = _quaternion_order(refit, R, C, setup, robust, scale)
    if reordered:
        _, label, a_rot, a_tr = reordered
        return Hinted(text, f"; with {label} they close ({np.degrees(a_rot):.3g} deg, "
                      f"{a_tr:.3g}): a quaternion read in the wrong order (x y z w is "
                      "scalar last, w x y z scalar first: scalar_first= of "
                      "Displacement.from_quaternion_translation)")
    return Hinted(text, "; check the pose conventions ",
                  Hint("conventions", "(robot: gripper2base, camera: target2cam, the setup)",
                       form="conventions"),
                  ", the order of the quaternions (scalar first or last) and look for "
                  "outliers (", _ROBUST, ")")


def _reorder(D: Displacement, shift: int) -> Displacement:
    """The poses with their (w, x, y, z) quaternions rolled by ``shift``: 1 undoes a file of
    x y z w read as w x y z, -1 the opposite mistake."""
    q, t = D.as_quaternion_translation()
    return Displacement.from_quaternion_translation(np.roll(q, shift, axis=-1), t)


def _quaternion_order(refit: Callable[..., Any], R: Displacement, C: Displacement, setup: str,
                      robust: bool, scale: float) -> tuple[float, str, float, float] | None:
    """The quaternion re-reading (robot, camera or both; either order) that closes the
    loops best, or None: screened by the closed form, the ones that pass refitted.

    Each side is taken as given, re-read (its quaternions rolled), or re-read before the
    inversion that followed the reading (a camera trajectory read, then inverted to
    target2cam): re-reading does not commute with inverting."""
    inv_robot = setup == "eye-to-hand"
    found = []
    hows = {1: "read scalar-first where the file holds x y z w",
            -1: "read scalar-last where the file holds w x y z"}
    whose = {"robot": "the robot's", "camera": "the camera's",
             "both": "the robot's and the camera's"}

    def fix(D: Displacement, way: int, shift: int) -> Displacement:
        return D if way == 0 else _reorder(D, shift) if way == 1 else \
            _reorder(D.inv(), shift).inv()

    for shift, wr, wc in itertools.product((1, -1), (0, 1, 2), (0, 1, 2)):
        if not (wr or wc):
            continue
        Ri, Ci = fix(R, wr, shift), fix(C, wc, shift)
        G = Ri.inv() if inv_robot else Ri
        if not _closed_form_score(G.rotation, G.translation, Ci.rotation, Ci.translation,
                                  scale) < LOOP_ROTATION_LIMIT + LOOP_TRANSLATION_FRACTION:
            continue
        loops = _refit_loops(refit, Ri, Ci, setup, robust)
        if loops is None:
            continue
        a_rot, a_tr = loops
        if _closes(a_rot, a_tr, scale):
            who = "both" if wr and wc else "robot" if wr else "camera"
            found.append((_score(a_rot, a_tr, scale),
                          f"{whose[who]} quaternions in the other order ({hows[shift]})",
                          a_rot, a_tr))
    return min(found, key=lambda c: c[0]) if found else None
