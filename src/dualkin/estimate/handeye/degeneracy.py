"""Degeneracy of the motions: what (X, Z) the stations do not, or only poorly, determine.

From the spread of the robot's orientations (structural: all rotation axes parallel leave the
translation along them free; those directions are fixed to a stated reference) and from the
spectrum of the information matrix in ξ coordinates scaled to be unit-free (precision).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import _kernels as K
from .covariance import _covariance, _translation_cov
from .fit import _Fit, _helmert, _solve
from .model import (
    _GROUPS,
    DEGENERACY_TOL,
    _components,
    _floors,
    _initial_variances,
    _jacobian,
    _loop,
    _Problem,
    _scales,
)

#: Two-sided 95 % quantile of the normal distribution (the half-widths reported).
_Z95 = 1.959963984540054


#: Thresholds of the degeneracy analysis (all unit-free).
#: Structural: the gripper's orientations spread about a direction u by less than
#: √STRUCTURAL_KAPPA times their noise (κ = λ(S)/(2σ²(N − 1)), S the scatter of
#: the rotations' action on u): all rotation axes (nearly) parallel to u.
STRUCTURAL_KAPPA = 4.0
#: Precision: a direction of X is poorly determined when the stations carry, per
#: station, less than this fraction of the information of one loop (in noise units:
#: the motions amplify the noise by more than 1/√(N · WEAK_INFORMATION)) ...
WEAK_INFORMATION = 1e-2
#: ... and its 95 % half-width is above this (deg) for a rotation ...
WEAK_ROTATION_DEG = 1.5
#: ... or above this fraction of the camera–target distance for a translation.
WEAK_TRANSLATION_FRACTION = 0.015


@dataclass
class _Degeneracy:
    reset: np.ndarray              # (k, 3) translation directions of X fixed to the reference
    weak_rot: np.ndarray           # (k, 3) rotation axes of X poorly determined
    weak_rot_bound: np.ndarray     # (k,) 95 % half-widths (rad)
    weak_trans: np.ndarray         # (k, 3) translation directions poorly determined
    weak_trans_bound: np.ndarray   # (k,) 95 % half-widths (length)
    singular: np.ndarray           # (k, 6) other directions with no information at all
    kappa: np.ndarray              # (3,) spread-to-noise of the three principal directions


def _structural(p: _Problem, var_rot_robot: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Principal directions u (X's parent frame) of the orientation scatter and κ_u.

    For stations the orientations are the robot poses Gᵢ; for the motions Aᵢ of the
    AX = XB problem (``p.tied``) they are the identity and the Aᵢ (each motion starts from
    the identity: two motions about different axes determine X, two stations do not).
    The noise is at least the rounding of the scatter (``DEGENERACY_TOL`` times its
    largest eigenvalue): noise-free motions about parallel axes are found parallel too."""
    R = np.concatenate([np.eye(3)[None], p.RG]) if p.tied else p.RG
    Rm = R.mean(axis=0)
    D = R - Rm
    S = np.einsum("nji,njk->ik", D, D)       # Σ (Rᵢ − R̄)ᵀ(Rᵢ − R̄): |(Rᵢ − R̄) u|² summed
    lam, U = np.linalg.eigh(S)
    noise = max(2.0 * max(var_rot_robot, 1e-24) * max(len(R) - 1, 1),
                DEGENERACY_TOL * float(lam[-1]) / STRUCTURAL_KAPPA)
    kappa = np.clip(lam, 0.0, None) / noise
    return U.T, kappa, lam


def _robot_rotation_noise(fit: _Fit, estimate: np.ndarray, weights: np.ndarray | None
                          ) -> float:
    """The robot's rotation noise variance for the structural test: as given, or as
    estimated but at most what the median rotation residual allows (robot and camera
    alike), so that a few bad stations cannot inflate it and make general motions look
    planar."""
    if not estimate[0]:
        return float(fit.var[0])
    inl = np.ones(len(fit.r), dtype=bool) if weights is None else np.asarray(weights) > 0
    rr = np.einsum("ni,ni->n", fit.r[inl, :3], fit.r[inl, :3])
    robust = float(np.median(rr)) / 2.365973884375338 / 2.0   # χ²₃ median; robot = camera
    return min(float(fit.var[0]), max(robust, 1e-24))


def _weak(C6: np.ndarray, tX: np.ndarray, L: float, s_rot: float, s_tr: float, m: int,
          C6_model: np.ndarray | None = None
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Axes of X's rotation and translation that the stations determine poorly.

    Both tests must hold: the information per station along the axis, in units of
    one loop's noise (s_rot per rotation axis, s_tr per translation axis), is below
    WEAK_INFORMATION (the motions, not the noise, are to blame), and the 95 %
    half-width exceeds WEAK_ROTATION_DEG or WEAK_TRANSLATION_FRACTION · L (it matters).
    ``C6_model``: the noise model's covariance for the information test, when ``C6``
    (the bounds) also carries correlated or misfitting errors (those are not the
    motions' fault).
    """
    lr, Ur = np.linalg.eigh(C6[:3, :3])
    Ct = _translation_cov(C6, tX)
    lt, Ut = np.linalg.eigh(Ct)
    lr, lt = np.clip(lr, 1e-300, None), np.clip(lt, 1e-300, None)
    br = _Z95 * np.sqrt(lr)
    bt = _Z95 * np.sqrt(lt)
    if C6_model is None:
        ir, it = lr, lt
    else:
        ir = np.clip(np.einsum("ij,ik,kj->j", Ur, C6_model[:3, :3], Ur), 1e-300, None)
        it = np.clip(np.einsum("ij,ik,kj->j", Ut, _translation_cov(C6_model, tX), Ut),
                     1e-300, None)
    m = max(m, 1)
    kr = (s_rot / (ir * m) < WEAK_INFORMATION) & (br > np.radians(WEAK_ROTATION_DEG))
    kt = (s_tr / (it * m) < WEAK_INFORMATION) & (bt > WEAK_TRANSLATION_FRACTION * L)
    return Ur.T[kr], br[kr], Ut.T[kt], bt[kt]


def _loop_noise(p: _Problem, fit: _Fit, weights: np.ndarray | None) -> tuple[float, float]:
    """Per-axis noise variance of one loop: rotation, and translation (mean over stations)."""
    _, aux = _loop(p, fit.RX, fit.tX, fit.RZ, fit.tZ)
    S = np.einsum("k,knij->nij", fit.var, _components(p, aux))
    inl = np.ones(p.n, dtype=bool) if weights is None else np.asarray(weights) > 0
    s_rot = float(np.mean(np.einsum("nii->n", S[inl, :3, :3]))) / 3.0
    s_tr = float(np.mean(np.einsum("nii->n", S[inl, 3:, 3:]))) / 3.0
    return s_rot, s_tr


def _fmt(v: np.ndarray, prec: int = 3) -> str:
    return "(" + ", ".join(f"{float(x):.{prec}f}" for x in v) + ")"


def _orient(u: np.ndarray) -> np.ndarray:
    """Sign convention for reported directions: the largest-magnitude component positive."""
    k = int(np.argmax(np.abs(u)))
    return u if u[k] >= 0 else -u


def _constraint_rows(dirs: np.ndarray, tX: np.ndarray, L: float, n_par: int) -> np.ndarray:
    """Rows (scaled coordinates) of d(u·t_X)/dξ̃ for each direction u, orthonormalised."""
    rows = np.zeros((len(dirs), n_par))
    for k, u in enumerate(dirs):
        rows[k, :3] = np.cross(tX, u)
        rows[k, 3:6] = L * u
    q, _ = np.linalg.qr(rows.T)
    return np.ascontiguousarray(q.T)


def _reset(p: _Problem, fit: _Fit, dirs: np.ndarray) -> tuple[np.ndarray, ...]:
    """Move X along each u so that u·t_X = 0, and Z with it (the loops are unchanged)."""
    RX, tX, RZ, tZ = fit.RX, fit.tX.copy(), fit.RZ, fit.tZ.copy()
    for u in dirs:
        m = K.matvec(p.RG, u).mean(axis=0)        # the same direction seen in Z's frame
        s = -float(u @ tX)
        tX = tX + s * u
        if not p.tied:
            tZ = tZ + s * m
    if p.tied:
        RZ, tZ = RX, tX
    return RX, tX, RZ, tZ


def _evaluate(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray, tZ: np.ndarray,
              var: np.ndarray, estimate: np.ndarray, weights: np.ndarray) -> _Fit:
    """A closed form as it is: the noise levels estimated there (Helmert), residuals and
    information evaluated there (no iteration)."""
    r, aux = _loop(p, RX, tX, RZ, tZ)
    L, d = _scales(p, RX, tX)
    comps = _components(p, aux)
    if np.any(estimate):
        J = _jacobian(p, aux, tZ) * d
        var, _ = _helmert(J, comps, r, _initial_variances(p, RX, tX, RZ, tZ, var,
                                                          estimate, _GROUPS),
                          estimate, _GROUPS, weights, np.eye(p.n_par), _floors(L), L)
    fit = _solve(p, RX, tX, RZ, tZ, var, np.zeros(len(_GROUPS), dtype=bool), groups=_GROUPS,
                 weights=weights, max_iter=0)
    fit.RX, fit.tX, fit.RZ, fit.tZ = RX, tX, RZ, tZ
    return fit


def _analyse(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray, tZ: np.ndarray,
             var: np.ndarray, estimate: np.ndarray, weights: np.ndarray, *,
             refine: bool = True) -> tuple[_Fit, _Degeneracy, np.ndarray]:
    """The one degeneracy analysis of every solver: fit, find the undetermined directions,
    fix them to the reference, refit.

    ``refine``: maximum likelihood from the start (X, Z); otherwise the start (a closed
    form) is kept as it is, only moved along the structurally undetermined directions to
    the reference, and evaluated there.  Returns the fit, the degeneracy record and the
    covariance (n_par, n_par).
    """
    if refine:
        fit = _solve(p, RX, tX, RZ, tZ, var, estimate, groups=_GROUPS, weights=weights)
    else:
        fit = _evaluate(p, RX, tX, RZ, tZ, var, estimate, weights)
    L, d = _scales(p, fit.RX, fit.tX)
    U, kappa, _ = _structural(p, _robot_rotation_noise(fit, estimate, weights))
    reset = U[kappa < STRUCTURAL_KAPPA]
    null = None
    if len(reset):
        RX, tX, RZ, tZ = _reset(p, fit, reset)
        if refine:
            for _ in range(3):
                null = _constraint_rows(reset, tX, L, p.n_par)
                fit = _solve(p, RX, tX, RZ, tZ, fit.var, estimate, groups=_GROUPS,
                             weights=weights, null=null)
                RX, tX, RZ, tZ = _reset(p, fit, reset)
                if np.max(np.abs([u @ fit.tX for u in reset])) <= 1e-12 * L:
                    break
            fit.RX, fit.tX, fit.RZ, fit.tZ = RX, tX, RZ, tZ
        else:
            fit = _evaluate(p, RX, tX, RZ, tZ, fit.var, np.zeros(len(_GROUPS), dtype=bool),
                            weights)
        null = _constraint_rows(reset, tX, L, p.n_par)
    cov, cov_model, sing = _covariance(p, fit, estimate, weights, null, d,
                                       model_only=not refine)
    singular = np.zeros((0, 6))
    if sing.size:
        xs = (d[:6, None] * sing[:6]).T
        nrm = np.linalg.norm(xs, axis=1)
        singular = xs[nrm > 1e-8] / nrm[nrm > 1e-8, None]
    s_rot, s_tr = _loop_noise(p, fit, weights)
    m = int(np.count_nonzero(weights))
    wr, br, wt, bt = _weak(cov[:6, :6], fit.tX, L, s_rot, s_tr, m,
                           None if fit.serial is None else cov_model[:6, :6])
    if len(reset) and len(wt):
        keep_t = np.abs(wt @ reset.T).max(axis=1) < 0.9
        wt, bt = wt[keep_t], bt[keep_t]
    deg = _Degeneracy(reset, wr, br, wt, bt, singular, kappa)
    return fit, deg, cov


def _messages(deg: _Degeneracy, frame: str, origin: str, L: float,
              tied: bool = False) -> list[str]:
    """The degeneracy in words; ``tied``: for the motions of AX = XB (no robot, no Z)."""
    robot, robots, moves_z = ("the motions A", "the motions A's", "") if tied else \
        ("the robot", "the robot's", " and moves Z with it")
    stations = "motions" if tied else "stations"
    msgs = []
    k = len(deg.reset)
    if k == 1:
        u = _orient(deg.reset[0])
        msgs.append(
            f"all rotations of {robot} are about axes parallel to {_fmt(u)} ({frame}) "
            f"(planar or single-axis motion: orientation spread about it only "
            f"{np.sqrt(max(float(np.min(deg.kappa)), 0.0)):.1f} × the noise): the "
            f"translation of X along {_fmt(u)} is not determined; the estimate sets it to 0 "
            f"relative to the {origin} (X's origin is put in the plane through the {origin} "
            f"normal to that direction){moves_z}; add {stations} that rotate about "
            f"another axis to determine it")
    elif k == 2:
        msgs.append(
            f"{robots} orientation varies beyond the noise about one direction only: the "
            f"translation of X in the plane spanned by {_fmt(_orient(deg.reset[0]))} and "
            f"{_fmt(_orient(deg.reset[1]))} ({frame}) is not determined; the estimate sets it "
            f"to 0 relative to the {origin}{moves_z}")
    elif k == 3:
        msgs.append(
            f"{robot} do{'' if tied else 'es'} not rotate beyond the noise (pure "
            f"translations): the translation of X is not determined in any direction; the "
            f"estimate sets it to 0 (X's origin at the {origin}){moves_z}; the rotation of X "
            f"comes from the directions of the translations")
    for u, b in zip(deg.weak_rot, deg.weak_rot_bound, strict=True):
        msgs.append(
            f"the rotation of X about {_fmt(_orient(u))} ({frame}) is poorly determined: "
            f"± {np.degrees(b):.2f} deg (95 %) — the rotations between {stations} are small for "
            f"the noise; kept at the data's estimate")
    for u, b in zip(deg.weak_trans, deg.weak_trans_bound, strict=True):
        msgs.append(
            f"the translation of X along {_fmt(_orient(u))} ({frame}) is poorly determined: "
            f"± {b:.4g} (95 %, {100 * b / L:.0f} % of the camera–target distance) — "
            f"the rotations between {stations} are small for the noise; kept at the data's "
            f"estimate")
    for row in deg.singular:
        msgs.append(
            f"the {stations} carry no information on the direction ξ = {_fmt(row)} of X; it is "
            f"left at the closed-form value")
    return msgs


def _unobservable_rows(deg: _Degeneracy) -> np.ndarray:
    rows = [np.concatenate([np.zeros(3), _orient(u)]) for u in deg.reset]
    rows += [np.concatenate([_orient(u), np.zeros(3)]) for u in deg.weak_rot]
    rows += [np.concatenate([np.zeros(3), _orient(u)]) for u in deg.weak_trans]
    rows += [_orient(r) for r in deg.singular]
    return np.array(rows).reshape(-1, 6)
