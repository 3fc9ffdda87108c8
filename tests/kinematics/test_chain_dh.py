"""Chain.from_dh against every DH model of the Robotics Toolbox (with their flipped joints,
base and tool composed as docs/robots.md says), manipulability at singularities, and the
checks of the table, kinds, limits and names."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import dualkin as dk

#: rtb.models.DH of roboticstoolbox 1.5 (a model missing from another version is skipped).
RTB_DH_MODELS = ("AL5D", "Ball", "Baxter", "Cobra600", "Coil", "Hyper", "Hyper3d", "IRB140",
                 "Jaco", "KR5", "LWR4", "Mico", "Orion5", "P8", "Panda", "Planar2", "Planar3",
                 "Puma560", "Sawyer", "Stanford", "TwoLink", "UR10", "UR3", "UR5")
PERM = [3, 4, 5, 0, 1, 2]  # (ω, v) rows <-> rtb's (v, ω)

PUMA = [[0, 0, 0, np.pi / 2], [0, 0, 0.4318, 0], [0, 0.15005, 0.0203, -np.pi / 2],
        [0, 0.4318, 0, np.pi / 2], [0, 0, 0, -np.pi / 2], [0, 0, 0, 0]]
PANDA = [[0, 0.333, 0, 0], [0, 0, 0, -np.pi / 2], [0, 0.316, 0, np.pi / 2],
         [0, 0, 0.0825, np.pi / 2], [0, 0.384, -0.0825, -np.pi / 2], [0, 0, 0, np.pi / 2],
         [0, 0, 0.088, np.pi / 2]]


def _rtb_model(name):
    rtb = pytest.importorskip("roboticstoolbox", reason="the Robotics Toolbox is the DH oracle")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        make = getattr(rtb.models.DH, name, None)
        if make is None:
            pytest.skip(f"rtb.models.DH has no {name}")
        return make()


def _as_user_would(robot):
    """The from_dh arguments of an rtb DHRobot, and the sign of each joint (flip: -q)."""
    rows, kinds = [], ""
    for link in robot.links:
        if link.isprismatic:  # rtb ignores a prismatic link's d: its offset is added to q
            rows.append([link.theta, link.offset, link.a, link.alpha])
            kinds += "P"
        else:
            rows.append([link.offset, link.d, link.a, link.alpha])
            kinds += "R"
    sign = np.array([-1.0 if link.isflip else 1.0 for link in robot.links])
    qlim = robot.qlim.T
    limits = np.where(sign[:, None] < 0, -qlim[:, ::-1], qlim)
    return np.array(rows), kinds, limits, sign


@pytest.mark.parametrize("name", RTB_DH_MODELS)
def test_every_rtb_dh_model(name):
    robot = _rtb_model(name)
    table, kinds, limits, sign = _as_user_would(robot)
    chain = dk.Chain.from_dh(table, convention="modified" if robot.mdh else "standard",
                             kinds=kinds, limits=limits)
    B, E = robot.base.A, robot.tool.A
    q = np.random.default_rng(len(name)).uniform(robot.qlim[0], robot.qlim[1],
                                                  (6, robot.n))
    T = chain.fk(q * sign).as_matrix()
    Jb = chain.jacobian(q * sign, "body").as_array() * sign
    Jh = chain.jacobian(q * sign, "hybrid").as_array() * sign
    links = chain.fk(q * sign, links=True).as_matrix()
    man = {axes: chain.manipulability(q * sign, axes=axes) for axes in ("all", "trans", "rot")}
    R, p = E[:3, :3], E[:3, 3]
    for i in range(len(q)):
        np.testing.assert_allclose(B @ T[i] @ E, robot.fkine(q[i]).A, rtol=0, atol=1e-12)
        # the tool frame's body Jacobian: Ad(E⁻¹) of the tip's; rtb's jacob0 rotates it
        w, v = Jb[i][:3], Jb[i][3:]
        Je = np.vstack([R.T @ w, R.T @ (v + np.cross(w.T, p).T)])
        np.testing.assert_allclose(Je[PERM], robot.jacobe(q[i]), rtol=0, atol=1e-12)
        Rw = (B @ T[i] @ E)[:3, :3]
        J0 = np.vstack([Rw @ Je[:3], Rw @ Je[3:]])
        np.testing.assert_allclose(J0[PERM], robot.jacob0(q[i]), rtol=0, atol=1e-12)
        # without a tool the hybrid Jacobian is rtb's, rotated by the base
        if np.array_equal(E, np.eye(4)):
            Jw = np.vstack([B[:3, :3] @ Jh[i][:3], B[:3, :3] @ Jh[i][3:]])
            np.testing.assert_allclose(Jw[PERM], robot.jacob0(q[i]), rtol=0, atol=1e-12)
            for axes, m in man.items():  # rtb's is √|det(J Jᵀ)|: ~1e-8 noise where it is 0
                np.testing.assert_allclose(m[i], robot.manipulability(q[i], axes=axes),
                                           rtol=1e-9, atol=1e-7, err_msg=axes)
        A = robot.fkine_all(q[i])  # base, then frames 1 … n (the tool not applied)
        for j in range(robot.n):
            np.testing.assert_allclose(B @ links[i, j], A[j + 1].A, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(links[i, -1], T[i])


@pytest.mark.parametrize("name", RTB_DH_MODELS)
def test_with_base_and_tool_equal_rtbs_base_and_tool(name):
    """with_base(robot.base).with_tool(robot.tool): fkine, jacob0 (hybrid: the tool point in
    world axes) and jacobe (body: the tool frame) of the toolbox, with nothing composed by
    hand; manipulability too."""
    robot = _rtb_model(name)
    table, kinds, limits, sign = _as_user_would(robot)
    chain = dk.Chain.from_dh(table, convention="modified" if robot.mdh else "standard",
                             kinds=kinds, limits=limits)
    mounted = chain.with_base(robot.base.A, name="world").with_tool(robot.tool.A, name="tcp")
    assert (mounted.base, mounted.tip, mounted.link_names[-1]) == ("world", "tcp", "tcp")
    q = np.random.default_rng(len(name) + 1).uniform(robot.qlim[0], robot.qlim[1],
                                                      (5, robot.n))
    T = mounted.fk(q * sign).as_matrix()
    Jh = mounted.jacobian(q * sign, "hybrid").as_array(linear_first=True) * sign
    Jb = mounted.jacobian(q * sign, "body").as_array(linear_first=True) * sign
    man = mounted.manipulability(q * sign)
    for i in range(len(q)):
        np.testing.assert_allclose(T[i], robot.fkine(q[i]).A, rtol=0, atol=1e-12)
        np.testing.assert_allclose(Jh[i], robot.jacob0(q[i]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(Jb[i], robot.jacobe(q[i]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(man[i], robot.manipulability(q[i]), rtol=1e-9, atol=1e-7)


def test_with_base_and_tool_identities(rng):
    """fk, links, the Jacobians of each frame (spatial: Ad B; body: Ad E⁻¹), both
    backends, IK, to_urdf and pickle of a mounted chain; bad poses are errors."""
    import pickle

    arm = dk.Chain.from_dh([[0.1, 0.3, 0.0, np.pi / 2], [0, 0, 0.4, 0], [0.2, 0.05, 0.3, 0]],
                           kinds="RPR", limits=[[-3, 3], [0, 0.5], [-3, 3]])
    B, E = dk.Displacement.random(rng), dk.Displacement.random(rng)
    m = arm.with_base(B).with_tool(E)
    q = rng.uniform(arm.limits[:, 0], arm.limits[:, 1], (4, 3))
    assert m.fk(q).allclose(B @ arm.fk(q) @ E, atol=1e-14)
    L, L0 = m.fk(q, links=True), arm.fk(q, links=True)
    assert L[..., :-1].allclose(B @ L0[..., :-1], atol=1e-14)
    assert L[..., -1].allclose(B @ L0[..., -1] @ E, atol=1e-14)

    def ad(X, J):  # the twists J (as_array, (..., 6, n)) in a frame moved by X
        Q, p = X.rotation, X.translation
        S = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
        w = Q @ J[..., :3, :]
        v = Q @ J[..., 3:, :] + S @ w
        return np.concatenate([w, v], axis=-2)

    np.testing.assert_allclose(m.jacobian(q).as_array(), ad(B, arm.jacobian(q).as_array()),
                               atol=1e-13)
    np.testing.assert_allclose(m.jacobian(q, "body").as_array(),
                               ad(E.inv(), arm.jacobian(q, "body").as_array()), atol=1e-13)
    T = m.fk(q)
    for f in ("spatial", "body", "hybrid"):  # the twist of the tool frame, checked by FD
        dq = np.array([0.3, -0.2, 0.5])
        h = 1e-6
        V = (m.fk(q + h * dq) @ m.fk(q - h * dq).inv()).log() if f != "body" else \
            (m.fk(q - h * dq).inv() @ m.fk(q + h * dq)).log()
        tw = np.concatenate([V.real, V.dual], axis=-1) / (2 * h)
        if f == "hybrid":  # the tool point's velocity in base axes
            tw[..., 3:] += np.cross(tw[..., :3], T.translation)
        np.testing.assert_allclose(m.jacobian(q, f).as_array() @ dq, tw, atol=1e-7, err_msg=f)
    before = dk.get_backend()
    try:
        pytest.importorskip("numba", reason="the numba backend needs numba")
        dk.set_backend("numba")
        assert m.fk(q).allclose(B @ arm.fk(q) @ E, atol=1e-14)
    finally:
        dk.set_backend(before)
    sol = m.ik(m.fk(q), seed=0)
    assert sol.success.all()
    again = dk.Chain.from_urdf(m.to_urdf(), base=m.base, tip=m.tip)
    assert again.fk(q).allclose(m.fk(q), atol=1e-13)
    assert pickle.loads(pickle.dumps(m)).fk(q).allclose(m.fk(q))
    with pytest.raises(TypeError, match="one Displacement or a 4x4"):
        arm.with_tool("tcp")
    with pytest.raises(dk.errors.ChainError, match="one pose, not a batch"):
        arm.with_base(dk.Displacement.random(rng, (2,)))
    with pytest.raises(dk.errors.ChainError, match="not finite"):
        arm.with_tool(np.full((4, 4), np.nan))


def test_with_base_and_tool_refuse_a_frame_name_of_the_chain():
    """A new base or tool named like another frame of the chain is refused: such a chain wrote a
    URDF that did not read back ('duplicate link names: base') and could not join a FrameGraph
    (its base one of its links)."""
    arm = dk.Chain.from_dh([[0.1, 0.2, 0.3, 0.4], [0.5, -0.3, 0.2, 0.1]])
    E = dk.Displacement.from_rotation_translation(np.eye(3), [0, 0, 0.2])
    for name in (arm.base, *arm.link_names[:-1]):
        with pytest.raises(dk.errors.ChainError, match=f"with_tool: name '{name}' is already"):
            arm.with_tool(E, name=name)
    for name in arm.link_names:
        with pytest.raises(dk.errors.ChainError, match=f"with_base: name '{name}' is already"):
            arm.with_base(E, name=name)
    with pytest.raises(dk.errors.ChainError, match="non-empty"):
        arm.with_tool(E, name="")
    # the frame's own name again, or none, is a rename to itself
    m = arm.with_base(E, name=arm.base).with_tool(E, name=arm.tip).with_tool(E)
    assert (m.base, m.tip) == (arm.base, arm.tip)
    m = arm.with_base(E, name="world").with_tool(E, name="tcp")
    again = dk.Chain.from_urdf(m.to_urdf(), base="world", tip="tcp")
    assert again.fk([0.3, -0.2]).allclose(m.fk([0.3, -0.2]), atol=1e-13)
    g = dk.FrameGraph()
    g.add_chain("world", m, [0.3, -0.2])
    assert g.get("world", "tcp").allclose(m.fk([0.3, -0.2]), atol=1e-14)


def test_rtb_qlim_is_refused_untransposed():
    robot = _rtb_model("Puma560")
    with pytest.raises(dk.errors.ChainError, match=r"shape \(6, 2\).*got \(2, 6\).*transpose"):
        dk.Chain.from_dh(PUMA, limits=robot.qlim)
    assert dk.Chain.from_dh(PUMA, limits=robot.qlim.T).limits.shape == (6, 2)


# -------------------------------------------------------------- manipulability
def _exact(chain, q, rows):
    """The product of the singular values of the Jacobian's rows: √det(J Jᵀ) computed stably."""
    A = chain.jacobian(q, "hybrid").as_array()[..., rows, :]
    return np.prod(np.linalg.svd(A, compute_uv=False), axis=-1)


@pytest.mark.parametrize("batch", [1, 5, 40])  # the small-batch and the large-batch paths
def test_manipulability_is_zero_to_rounding_at_singularities(batch):
    """√ of the rounded det(J Jᵀ) was up to 3e-9 at a singularity (half the digits lost):
    Puma560's wrist (q5 = 0; square J), the same with a 7th joint coaxial with the 6th (7
    columns of rank 5), a 4-joint arm whose rotations span only a plane (axes="rot")."""
    rng = np.random.default_rng(5)

    def each(chain, q, axes="all"):  # 40 configurations, ``batch`` at a time
        return np.concatenate([chain.manipulability(q[i:i + batch], axes=axes)
                               for i in range(0, len(q), batch)])

    puma, puma7 = dk.Chain.from_dh(PUMA), dk.Chain.from_dh(PUMA + [[0, 0.1, 0, 0]])
    q = rng.uniform(-2, 2, (40, 7))
    q[:, 4] = 0.0
    arm4 = dk.Chain.from_dh([[0, 0.1, 0, 0], [0, 0, 0, np.pi / 2], [0, 0, 0.3, 0],
                             [0, 0, 0.3, 0]], "modified")
    q4 = rng.uniform(-2, 2, (40, 4))
    assert np.all(each(puma, q[:, :6]) < 1e-15)
    assert np.all(each(puma7, q) < 1e-15)
    assert np.all(each(arm4, q4, "rot") < 1e-15)
    # and off the singularities the values are the singular values' product
    panda = dk.Chain.from_dh(PANDA, "modified")
    for chain, n in ((puma, 6), (panda, 7), (arm4, 4)):
        qr = rng.uniform(-2, 2, (40, n))
        for axes, rows in (("all", slice(0, 6)), ("trans", slice(3, 6)), ("rot", slice(0, 3))):
            if n < 6 and axes == "all":
                continue
            np.testing.assert_allclose(each(chain, qr, axes), _exact(chain, qr, rows),
                                       rtol=1e-11, atol=1e-15, err_msg=axes)


@pytest.mark.parametrize("batch", [3, 40])
def test_manipulability_of_a_nan_configuration_is_nan_without_warnings(batch):
    for chain, n in ((dk.Chain.from_dh(PUMA), 6), (dk.Chain.from_dh(PANDA, "modified"), 7)):
        q = np.full((batch, n), 0.3)
        q[1, 2] = np.nan
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            for axes in ("all", "trans", "rot"):
                m = chain.manipulability(q, axes=axes)
                assert np.isnan(m[1]) and np.all(np.isfinite(np.delete(m, 1))), axes
                assert m[0] == pytest.approx(chain.manipulability(q[0], axes=axes), rel=1e-12)


# -------------------------------------------------------------- table checks
def test_a_mapping_table_and_a_single_row():
    t = np.array(PUMA)
    by_keys = dk.Chain.from_dh({"alpha": t[:, 3], "a": list(t[:, 2]), "d": t[:, 1],
                                "theta": t[:, 0]})
    q = np.linspace(-1, 1, 6)
    np.testing.assert_array_equal(by_keys.fk(q).as_matrix(),
                                  dk.Chain.from_dh(PUMA).fk(q).as_matrix())
    one = dk.Chain.from_dh({"theta": 0.0, "d": 0.2, "a": 1.0, "alpha": 0.0}, kinds="R")
    np.testing.assert_allclose(one.fk([np.pi / 2]).translation, [0, 1, 0.2], atol=1e-15)
    slide = dk.Chain.from_dh([[0.5, 0.1, 1.0, 0.0]], kinds="p", limits=[0, 1])
    assert slide.kinds == ("prismatic",) and slide.limits.tolist() == [[0.0, 1.0]]
    np.testing.assert_allclose(slide.fk([0.2]).translation, [np.cos(0.5), np.sin(0.5), 0.3])


@pytest.mark.parametrize(("table", "match"), [
    ([[0, 0, 1, 0], [0, 0, 1]], "ragged"),
    ([["0", "0", "1", "0"]], "real numbers, got dtype <U1"),
    (np.array([[0, 0, 1, 0]], dtype=complex), "complex input is refused"),
    (np.array([[0, 0, {}, 0]], dtype=object), "real numbers, got dtype object"),
    (None, "real numbers"),
    ([0, 0, 1, 0], r"shape \(n, 4\).*got \(4,\)"),
    (np.zeros((0, 4)), r"got \(0, 4\)"),
    (np.zeros((2, 3, 4)), r"got \(2, 3, 4\)"),
    ([[0, 0, 1, 0], [0, np.nan, 1, 0]], "row 1, d = nan"),
    ([[0, 0, np.inf, 0]], "row 0, a = inf"),
    ({"theta": [0], "d": [0], "a": [1]}, "missing alpha"),
    ({"theta": [0], "d": [0], "a": [1], "alpha": [0], "offset": [0.1]}, "unknown offset"),
    ({"theta": [0, 0], "d": [0], "a": [1, 1], "alpha": [0, 0]}, "d: 1"),
    ({"theta": ["x"], "d": [0], "a": [1], "alpha": [0]}, "column 'theta' must be real"),
])
def test_bad_tables_are_chain_errors(table, match):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # (complex input gave a ComplexWarning and was cast)
        with pytest.raises(dk.errors.ChainError, match=match):
            dk.Chain.from_dh(table)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"convention": "craig"}, "convention must be 'standard' or 'modified'"),
    ({"kinds": "RP"}, "expected 3 letters"),
    ({"kinds": 3}, "kinds must be 3 of"),
    ({"kinds": ["revolute", "fixed", "revolute"]}, "kinds must be 3 of"),
    ({"limits": [[-1, 1], [2, 1], [-1, 1]]}, r"joint 1 \('q2'\): lower 2, upper 1"),
    ({"limits": [[-1, 1], [-1, 1], [np.nan, 1]]}, "joint 2"),
    ({"limits": [[np.inf, np.inf]] * 3}, r"joint 0 \('q1'\): lower inf"),
    ({"limits": [[-1, -1, -1], [1, 1, 1]]}, r"got \(2, 3\).*transpose"),
    ({"limits": [-1, 1, -2, 2, -3, 3]}, r"shape \(3, 2\)"),
    ({"limits": [[-1, 1], [-1, 1]]}, r"shape \(3, 2\)"),
    ({"limits": [["a", "b"]] * 3}, "pairs of numbers"),
    ({"names": ["a", "b"]}, "3 joints need 3 names, got 2"),
    ({"names": []}, "got 0"),
    ({"names": "abc"}, "got the string 'abc'"),
    ({"names": ["a", "a", "b"]}, "distinct, repeated: a"),
    ({"names": 3}, "sequence of 3 strings"),
])
def test_bad_arguments_are_chain_errors(kwargs, match):
    with pytest.raises(dk.errors.ChainError, match=match):
        dk.Chain.from_dh([[0, 0.3, 0.1, 1.0], [0.2, 0, 0.5, -0.4], [0, 0.1, 0, 0.3]], **kwargs)


def test_names_and_limits_of_from_screws_are_checked_too():
    S = dk.DualVector([[0, 0, 1], [0, 0, 1]], [[0, 0, 0], [0, -1, 0]])
    M = dk.Displacement.identity()
    with pytest.raises(dk.errors.ChainError, match="from_screws: 2 joints need 2 names"):
        dk.Chain.from_screws(S, M, names=["a"])
    with pytest.raises(dk.errors.ChainError, match=r"got \(2, 1\)"):
        dk.Chain.from_screws(S, M, limits=[[0], [1]])
    arm = dk.Chain.from_screws(S, M, names=("s", "e"), limits=[[-1, 1], [-np.inf, 0]])
    assert arm.joint_names == ("s", "e") and arm.limits[1].tolist() == [-np.inf, 0.0]
