"""A 50-digit mpmath reference for rigid displacements and their logarithm.

Nothing here uses dualkin.  A case is built from its screw parameters
(axis direction u, a point p of the axis, angle α, slide d):

    Q = I + sin α ũ + (1 − cos α) ũ²      (Rodrigues, in mpmath)
    ρ = (I − Q) p + d u

and rounded to float64; that float pose is what dualkin is given.  The
reference logarithm is then computed, again in mpmath, *from the rounded
float64 pose* (so it answers the question dualkin was asked, not the one
before rounding):

1. the rounded Q is projected onto SO(3) (its polar factor, by Newton's
   iteration X ← ½(X + X⁻ᵀ); the rounded matrix is off by ~1e-16, so this
   changes nothing at float64 resolution but makes the log well defined);
2. α = atan2(‖vect Q‖, ½(trace Q − 1)); u = vect Q/‖vect Q‖ when α < π/2,
   otherwise from the symmetric part ½(Q + Qᵀ) − cos α I = (1 − cos α) u uᵀ
   (largest diagonal pivot) with the sign of vect Q;
3. d = ρ·u, u0 = ½ ρ×u + ½ cot(α/2) u×(ρ×u) (Theorem 5), and
   ψ = α u + ε(d u + α u0);  α = 0 gives ψ = 0 + ε ρ.

:func:`psi_via_v_inverse` computes the same ψ through V⁻¹ρ, a second
formula used to check this module itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mpmath
import numpy as np
from mpmath import mp, mpf

DPS = 50
mp.dps = DPS

#: A marker for "exactly π": sin α = 0 and cos α = −1 exactly.
PI = "pi"

MpVec = list  # list of three mpf
MpMat = list  # list of three rows of three mpf


# ------------------------------------------------------------------ helpers
def vec(x: Any) -> MpVec:
    return [mpf(float(v)) if isinstance(v, (float, np.floating)) else mpf(v) for v in x]


def mat(a: Any) -> MpMat:
    return [[mpf(float(a[i][j])) for j in range(3)] for i in range(3)]


def dot(a: MpVec, b: MpVec) -> Any:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: MpVec, b: MpVec) -> MpVec:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def norm(a: MpVec) -> Any:
    return mpmath.sqrt(dot(a, a))


def scale(s: Any, a: MpVec) -> MpVec:
    return [s * x for x in a]


def add(*vs: MpVec) -> MpVec:
    return [sum((v[i] for v in vs), mpf(0)) for i in range(3)]


def skew(a: MpVec) -> MpMat:
    z = mpf(0)
    return [[z, -a[2], a[1]], [a[2], z, -a[0]], [-a[1], a[0], z]]


def matmul(a: MpMat, b: MpMat) -> MpMat:
    return [[sum((a[i][k] * b[k][j] for k in range(3)), mpf(0)) for j in range(3)]
            for i in range(3)]


def matvec(a: MpMat, v: MpVec) -> MpVec:
    return [sum((a[i][k] * v[k] for k in range(3)), mpf(0)) for i in range(3)]


def transpose(a: MpMat) -> MpMat:
    return [[a[j][i] for j in range(3)] for i in range(3)]


def eye() -> MpMat:
    return [[mpf(1) if i == j else mpf(0) for j in range(3)] for i in range(3)]


def inv3(a: MpMat) -> MpMat:
    m = mpmath.matrix(a)
    mi = m**-1
    return [[mi[i, j] for j in range(3)] for i in range(3)]


def to_float(x: Any) -> np.ndarray:
    """Round an mpf, a vector or a matrix to a float64 array."""
    if isinstance(x, list):
        return np.array([to_float(v) for v in x], dtype=np.float64)
    return np.float64(float(x))


# -------------------------------------------------------------- the forward map
def rodrigues(u: MpVec, alpha: Any) -> MpMat:
    """Q = I + sin α ũ + (1 − cos α) ũ² for a unit u (alpha may be ``PI``)."""
    if alpha == PI:
        s, c = mpf(0), mpf(-1)
    else:
        s, c = mpmath.sin(alpha), mpmath.cos(alpha)
    U = skew(u)
    U2 = matmul(U, U)
    eye3 = eye()
    return [[eye3[i][j] + s * U[i][j] + (1 - c) * U2[i][j] for j in range(3)] for i in range(3)]


@dataclass
class Case:
    """One pose of the bank: its screw parameters, the mp pose and the float64 pose."""

    name: str
    axis: np.ndarray  # unit direction u, float64 (rounded)
    point: np.ndarray
    alpha: Any  # float or PI
    d: float
    Q_mp: MpMat = field(repr=False)
    rho_mp: MpVec = field(repr=False)
    Q: np.ndarray = field(repr=False)  # rounded float64
    rho: np.ndarray = field(repr=False)

    @property
    def is_pi(self) -> bool:
        return self.alpha == PI

    @property
    def alpha_mp(self) -> Any:
        return mp.pi if self.alpha == PI else mpf(self.alpha)

    @property
    def matrix(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.Q
        T[:3, 3] = self.rho
        return T

    @property
    def scale(self) -> float:
        """1 + ‖ρ‖, the scale of the error bounds."""
        return 1.0 + float(np.linalg.norm(self.rho))


def make_case(name: str, axis: Any, point: Any, alpha: Any, d: float) -> Case:
    """The pose of the screw (axis through ``point``, angle ``alpha``, slide ``d``).

    ``axis`` is normalised in mpmath; ``alpha`` is a float (taken exactly) or
    an mpf (e.g. ``mp.pi - mpf('1e-8')``) or :data:`PI`.
    """
    a = vec(axis)
    u = scale(1 / norm(a), a)
    p = vec(point)
    Q = rodrigues(u, alpha)
    IQ = [[(mpf(1) if i == j else mpf(0)) - Q[i][j] for j in range(3)] for i in range(3)]
    rho = add(matvec(IQ, p), scale(mpf(d), u))
    return Case(name, to_float(u), np.asarray(point, dtype=float), alpha, float(d), Q, rho,
                to_float(Q), to_float(rho))


# ------------------------------------------------------------ the reference log
def nearest_rotation(Qf: np.ndarray, iterations: int = 8) -> MpMat:
    """The polar factor of the float matrix, in mpmath (Newton: X ← ½(X + X⁻ᵀ))."""
    X = mat(Qf)
    for _ in range(iterations):
        Xit = transpose(inv3(X))
        X = [[(X[i][j] + Xit[i][j]) / 2 for j in range(3)] for i in range(3)]
    return X


def log_rotation_mp(Q: MpMat) -> tuple[MpVec, Any, Any]:
    """(u, α, sin-is-zero) for Q ∈ SO(3) in mpmath; u is None when α = 0.

    The third value is True when vect Q is zero at working precision (α = π
    to 50 digits): then the sign of u is free and :func:`reference_log`
    returns one of the two.
    """
    x = [(Q[2][1] - Q[1][2]) / 2, (Q[0][2] - Q[2][0]) / 2, (Q[1][0] - Q[0][1]) / 2]
    s = norm(x)
    c = (Q[0][0] + Q[1][1] + Q[2][2] - 1) / 2
    alpha = mpmath.atan2(s, c)
    if alpha == 0:
        return [mpf(0)] * 3, mpf(0), False
    if c > 0:
        return scale(1 / s, x), alpha, False
    S = [[(Q[i][j] + Q[j][i]) / 2 - (c if i == j else 0) for j in range(3)] for i in range(3)]
    k = max(range(3), key=lambda i: S[i][i])
    col = [S[i][k] for i in range(3)]
    u = scale(1 / norm(col), col)
    tiny = s < mpf(10) ** (-(DPS - 5))
    if not tiny and dot(u, x) < 0:
        u = scale(-1, u)
    return u, alpha, tiny


@dataclass
class RefLog:
    """The reference ψ = ω + ε v (mp and float64) of a float pose."""

    omega_mp: MpVec
    v_mp: MpVec
    alpha_mp: Any
    u_mp: MpVec
    d_mp: Any
    sign_free: bool  # α = π to working precision: −ψ is equally correct

    @property
    def psi(self) -> np.ndarray:
        """(ω, v) rounded to float64, shape (6,)."""
        return np.concatenate([to_float(self.omega_mp), to_float(self.v_mp)])

    @property
    def alpha(self) -> float:
        return float(self.alpha_mp)

    @property
    def u(self) -> np.ndarray:
        return to_float(self.u_mp)

    @property
    def d(self) -> float:
        return float(self.d_mp)


def reference_logs(Qf: np.ndarray, rhof: np.ndarray) -> list[RefLog]:
    """Every correct logarithm of the pose: one, or two where α = π."""
    ref = reference_log(Qf, rhof)
    return [ref, reference_log(Qf, rhof, flip=True)] if ref.sign_free else [ref]


def reference_log(Qf: np.ndarray, rhof: np.ndarray, *, flip: bool = False) -> RefLog:
    """ψ = α u + ε(d u + α u0) of the float64 pose (Qf, rhof), at 50 digits.

    ``flip=True`` returns the other logarithm where α = π (u → −u, hence
    d → −d and u0 → −u0: ψ' = −αu + ε(d u − α u0), which is *not* −ψ: the
    slide term d u keeps its sign).  It is an error elsewhere.
    """
    Q = nearest_rotation(Qf)
    rho = vec(rhof)
    u, alpha, free = log_rotation_mp(Q)
    if flip:
        if not free:
            raise ValueError("only a rotation by π has two logarithms")
        u = scale(-1, u)
    if alpha == 0:
        return RefLog([mpf(0)] * 3, rho, alpha, u, norm(rho), False)
    d = dot(rho, u)
    rxu = cross(rho, u)
    cot_half = mpmath.cot(alpha / 2)
    u0 = add(scale(mpf(1) / 2, rxu), scale(cot_half / 2, cross(u, rxu)))
    omega = scale(alpha, u)
    v = add(scale(d, u), scale(alpha, u0))
    return RefLog(omega, v, alpha, u, d, free)


def psi_via_v_inverse(Qf: np.ndarray, rhof: np.ndarray) -> np.ndarray:
    """The same ψ through ω + ε V⁻¹ρ (docs/theory.md), a cross-check of :func:`reference_log`."""
    Q = nearest_rotation(Qf)
    u, alpha, _ = log_rotation_mp(Q)
    rho = vec(rhof)
    omega = scale(alpha, u)
    if alpha == 0:
        return np.concatenate([to_float(omega), to_float(rho)])
    with mp.workdps(2 * DPS):  # 1 − (α/2)cot(α/2) cancels for tiny α
        k = (1 - (alpha / 2) * mpmath.cot(alpha / 2)) / alpha**2
        W = skew(omega)
        W2 = matmul(W, W)
        Vinv = [[(mpf(1) if i == j else mpf(0)) - W[i][j] / 2 + k * W2[i][j] for j in range(3)]
                for i in range(3)]
        v = matvec(Vinv, rho)
    return np.concatenate([to_float(omega), to_float(v)])


def reference_exp(psi: np.ndarray) -> np.ndarray:
    """The 4×4 matrix exp(ω + ε v) of a float64 ψ = (ω, v), computed at 50 digits."""
    w, v = vec(psi[:3]), vec(psi[3:])
    alpha = norm(w)
    if alpha == 0:
        Q, rho = eye(), v
    else:
        u = scale(1 / alpha, w)
        Q = rodrigues(u, alpha)
        with mp.workdps(2 * DPS):
            b = (1 - mpmath.cos(alpha)) / alpha**2
            c = (alpha - mpmath.sin(alpha)) / alpha**3
            W = skew(w)
            W2 = matmul(W, W)
            V = [[(mpf(1) if i == j else mpf(0)) + b * W[i][j] + c * W2[i][j] for j in range(3)]
                 for i in range(3)]
            rho = matvec(V, v)
    T = np.eye(4)
    T[:3, :3] = to_float(Q)
    T[:3, 3] = to_float(rho)
    return T


# ------------------------------------------------------------------ the bank
AXES: dict[str, list[float]] = {
    "x": [1.0, 0.0, 0.0],
    "y": [0.0, 1.0, 0.0],
    "z": [0.0, 0.0, 1.0],
    "-z": [0.0, 0.0, -1.0],
    "diag": [1.0, 1.0, 1.0],
    "rand1": [0.3, -0.8, 0.52],  # largest component negative: exercises the π sign rule
    "rand2": [-0.61, 0.2, 0.77],
}

ANGLES: dict[str, Any] = {
    "0": 0.0,
    "1e-12": 1e-12,
    "1e-8": 1e-8,
    "1e-4": 1e-4,
    "pi/2": mp.pi / 2,
    "pi-1e-8": mp.pi - mpf("1e-8"),
    "pi": PI,
}

#: (point, slide) pairs: the axis through the origin without slide, and a
#: general axis with a slide.
OFFSETS: dict[str, tuple[list[float], float]] = {
    "origin": ([0.0, 0.0, 0.0], 0.0),
    "offset": ([0.7, -1.3, 0.4], 0.45),
}


def edge_bank() -> list[Case]:
    """Every angle × axis × offset, plus the special poses of the issue."""
    cases = []
    for an, alpha in ANGLES.items():
        for xn, axis in AXES.items():
            for on, (point, d) in OFFSETS.items():
                if an == "0" and on == "origin" and xn != "x":
                    continue  # identity: one is enough
                cases.append(make_case(f"alpha={an}/axis={xn}/{on}", axis, point, alpha, d))
    # pure translations (α = 0, d ≠ 0) of several sizes
    for t in (1e-12, 1.0, 1e3):
        cases.append(make_case(f"translation/{t:g}", [0.36, -0.48, 0.8], [0.0, 0.0, 0.0],
                               0.0, t))
    cases.append(make_case("identity", [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.0, 0.0))
    # big translations with tiny rotations (scipy's stress case)
    for xn, axis in (("z", AXES["z"]), ("rand1", AXES["rand1"])):
        cases.append(make_case(f"rot1e-10+slide1e3/{xn}", axis, [0.5, 0.2, -0.1], 1e-10, 1e3))
        cases.append(make_case(f"rot1e-10+far-axis1e13/{xn}", axis,
                               [1e13, -2e12, 3e12], 1e-10, 0.0))
        cases.append(make_case(f"rot1e-10+axis1e3+slide1e3/{xn}", axis,
                               [1e3, -7e2, 2e2], 1e-10, -1e3))
    return cases


def random_cases(n: int = 30, seed: int = 12345) -> list[Case]:
    """Random screws: uniform axis, point and slide of random scale, α ∈ (0, π)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        axis = rng.standard_normal(3)
        sc = 10.0 ** rng.uniform(-2, 3)
        point = sc * rng.standard_normal(3)
        d = sc * rng.standard_normal()
        alpha = float(rng.uniform(0.0, np.pi))
        out.append(make_case(f"random/{i}", axis, point, alpha, d))
    return out
