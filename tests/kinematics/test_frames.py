"""FrameGraph: poses composed along paths, against pytransform3d's TransformManager."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

import dualkin as dk
from dualkin.kinematics import FrameGraphError, compose_covariance, invert_covariance


def _search(adj: dict, a, b) -> list | None:
    """The path a … b through the adjacency ``adj`` (frame -> neighbours), by a plain
    search, or None: the oracle of FrameGraph's paths (frames compared by identity or ==,
    as dict keys are: a NaN frame is itself)."""
    if a not in adj or b not in adj:
        return None
    prev = {a: a}
    todo = [a]
    while todo:
        u = todo.pop()
        for w in adj[u]:
            if w not in prev:
                prev[w] = u
                todo.append(w)
    if b not in prev:
        return None
    out = [b]
    while not (out[-1] is a or out[-1] == a):
        out.append(prev[out[-1]])
    return out[::-1]


def _tree(rng: np.random.Generator) -> tuple[dk.FrameGraph, dict]:
    """A random tree of 12 frames; returns the graph and the 4×4 of each edge."""
    g = dk.FrameGraph()
    edges = {}
    names = [f"f{i}" for i in range(12)]
    for i in range(1, 12):
        parent = names[int(rng.integers(0, i))]
        T = dk.Displacement.random(rng)
        if rng.random() < 0.5:
            g.add(parent, names[i], T)
            edges[(parent, names[i])] = T.as_matrix()
        else:  # added the other way round
            g.add(names[i], parent, T.inv())
            edges[(parent, names[i])] = T.as_matrix()
    return g, edges


def test_equals_pytransform3d_transform_manager():
    tm_mod = pytest.importorskip("pytransform3d.transform_manager")
    rng = np.random.default_rng(0)
    g, edges = _tree(rng)
    tm = tm_mod.TransformManager(check=False)
    for (a, b), T in edges.items():
        tm.add_transform(b, a, T)  # pytransform3d: "b2a" maps b's coordinates to a's
    for a in g.frames:
        for b in g.frames:
            got = g.get(a, b).as_matrix()
            want = tm.get_transform(b, a)
            np.testing.assert_allclose(got, want, atol=1e-12, rtol=0)
    # cached and uncached lookups agree
    np.testing.assert_array_equal(g.get("f3", "f7").as_matrix(), g.get("f3", "f7").as_matrix())


def test_time_series_edges_are_interpolated_on_the_group():
    xi = dk.DualVector([0.1, -0.4, 1.0], [0.3, 0.2, -0.5])
    t = np.linspace(0.0, 2.0, 9)
    g = dk.FrameGraph()
    mount = dk.Displacement.random(np.random.default_rng(2))
    g.add("world", "base", mount)
    g.add("base", "tool", (t, dk.Displacement.exp(xi * t)))
    q = np.array([0.1, 0.37, 1.111, 1.9])
    got = g.get("world", "tool", times=q)
    assert got.shape == (4,)
    want = mount @ dk.Displacement.exp(xi * q)  # an exact screw motion
    np.testing.assert_allclose(got.as_matrix(), want.as_matrix(), atol=1e-9)
    # backwards, with a 2-D times array
    back = g.get("tool", "world", times=q.reshape(2, 2))
    assert back.shape == (2, 2)
    np.testing.assert_allclose(back.reshape(4).as_matrix(), want.inv().as_matrix(), atol=1e-9)
    with pytest.raises(FrameGraphError, match="time series"):
        g.get("world", "tool")
    with pytest.raises(ValueError):
        g.get("world", "tool", times=5.0)  # outside the samples
    assert g.get("world", "base").allclose(mount)  # static part needs no times


def test_covariance_propagates_like_compose_covariance():
    rng = np.random.default_rng(4)
    A, B = dk.Displacement.random(rng), dk.Displacement.random(rng)
    CA = np.diag([1e-4, 2e-4, 3e-4, 1e-3, 2e-3, 3e-3])
    CB = np.diag([3e-4, 1e-4, 2e-4, 2e-3, 1e-3, 4e-3])
    g = dk.FrameGraph()
    g.add("a", "b", A, covariance=CA)
    # c → b, walked back
    g.add("c", "b", B.inv(), covariance=dk.kinematics.invert_covariance(B, CB)[1])
    T, C = g.get("a", "c", covariance=True)
    want_T, want_C = dk.kinematics.compose_covariance(A, CA, B, CB)
    assert T.allclose(want_T)
    np.testing.assert_allclose(C, want_C, rtol=1e-10, atol=1e-15)
    # an edge without covariance counts as exact
    g.add("c", "d", dk.Displacement.random(rng))
    _T2, C2 = g.get("a", "d", covariance=True)
    assert np.all(np.linalg.eigvalsh(C2) > 0)


def test_monte_carlo_covariance_of_a_path():
    rng = np.random.default_rng(5)
    A, B = dk.Displacement.random(rng), dk.Displacement.random(rng)
    CA = np.eye(6) * 1e-6
    CB = np.eye(6) * 4e-6
    g = dk.FrameGraph()
    g.add("a", "b", A, covariance=CA)
    g.add("b", "c", B, covariance=CB)
    T, C = g.get("a", "c", covariance=True)
    n = 20000
    ea = rng.multivariate_normal(np.zeros(6), CA, n)
    eb = rng.multivariate_normal(np.zeros(6), CB, n)
    samples = (dk.Displacement.exp(dk.DualVector(ea[:, :3], ea[:, 3:])) @ A) @ (
        dk.Displacement.exp(dk.DualVector(eb[:, :3], eb[:, 3:])) @ B)
    err = (samples @ T.inv()).log()
    x = np.concatenate([err.real, err.dual], axis=1)
    emp = np.cov(x.T)
    np.testing.assert_allclose(emp, C, atol=0.06 * np.abs(C).max())


def test_add_chain_with_a_stand_in_robot():
    class Arm:
        link_names = ("l1", "l2", "tool")

        def fk(self, q, links=False):
            q = np.asarray(q, dtype=float)
            out = []
            T = dk.Displacement.identity(q.shape[:-1])
            for i in range(2):
                T = T @ dk.Displacement.exp(dk.DualVector(
                    np.stack([0 * q[..., i], 0 * q[..., i], q[..., i]], -1), np.zeros(3)))
                out.append(T)
                T = T @ dk.Displacement.from_rotation_translation(np.eye(3), [1.0, 0, 0])
            out.append(T)
            return dk.Displacement._new(np.stack([o.rotation for o in out], -3),
                                        np.stack([o.translation for o in out], -2))

    g = dk.FrameGraph()
    g.add_chain("base", Arm(), [np.pi / 2, -np.pi / 2])
    np.testing.assert_allclose(g.get("base", "tool").translation, [1.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(g.get("l1", "tool").translation, [1.0, -1.0, 0.0], atol=1e-12)
    t = np.array([0.0, 1.0])
    g2 = dk.FrameGraph()
    g2.add_chain("base", Arm(), [[0.0, 0.0], [np.pi / 2, 0.0]], times=t)
    mid = g2.get("base", "tool", times=0.5)
    np.testing.assert_allclose(np.linalg.norm(mid.translation), 2.0, atol=1e-12)


def test_add_chain_is_all_or_nothing_and_takes_a_prefix(rng):
    from robots import SKEWED

    arm = dk.Chain.from_urdf(SKEWED, base="base", tip="tool")
    q = rng.uniform(-0.2, 0.2, arm.dof)
    g = dk.FrameGraph()
    g.add_chain("r1", arm, q)
    before = {(a, b): g.get(a, b) for a in g.frames for b in ("r1",)}
    with pytest.raises(FrameGraphError, match="already connected"):
        g.add_chain("r2", arm, q)  # the same link names: refused, and nothing was added
    assert "r2" not in g and sorted(g.frames) == sorted(["r1", *arm.link_names])
    for (a, b), T in before.items():
        assert g.get(a, b).allclose(T)
    with pytest.raises(FrameGraphError, match="unknown frame 'r2'"):
        g.get("r1", "r2")
    g.add_chain("r2", arm, q, prefix="right_")  # two arms of one URDF
    g.add("world", "r1", dk.Displacement.identity())
    g.add("world", "r2", dk.Displacement.from_rotation_translation(np.eye(3), [0, 1.0, 0]))
    d = g.get("tool", "right_tool").translation
    np.testing.assert_allclose(arm.fk(q).rotation @ d, [0, 1.0, 0], atol=1e-12)
    with pytest.raises(FrameGraphError, match="is a link of the chain"):
        g.add_chain("tool", arm, q)  # the base must be the frame the chain hangs from


def test_errors():
    assert dk.errors.FrameGraphError is FrameGraphError  # one class, in dk.errors too
    assert issubclass(FrameGraphError, dk.errors.DualkinError) and issubclass(FrameGraphError,
                                                                              LookupError)
    g = dk.FrameGraph()
    I = dk.Displacement.identity()
    with pytest.raises(FrameGraphError, match="empty"):
        g.get("a", "b")
    g.add("a", "b", I)
    g.add("b", "c", I)
    g.add("x", "y", I)
    with pytest.raises(FrameGraphError, match="not connected"):
        g.get("a", "y")
    with pytest.raises(FrameGraphError, match="unknown frame 'z'"):
        g.get("a", "z")
    with pytest.raises(FrameGraphError, match="already connected"):
        g.add("a", "c", I)
    with pytest.raises(FrameGraphError, match="its own parent"):
        g.add("a", "a", I)
    with pytest.raises(TypeError):
        g.add("a", "q", "not a pose")
    with pytest.raises(ValueError, match="symmetric"):
        g.add("a", "q", I, covariance=np.triu(np.ones((6, 6))))
    # refused when added, naming the edge (compose_covariance refused it at the lookup)
    with pytest.raises(ValueError, match=r"add\('a', 'q'\): covariance is not positive semi"):
        g.add("a", "q", I, covariance=-np.eye(6))
    ts = np.array([0.0, 1.0])
    with pytest.raises(ValueError, match=r"not positive semi-definite at batch index \(1,\)"):
        g.add("a", "q", (ts, dk.Displacement.identity((2,)), np.stack([np.eye(6), -np.eye(6)])))
    with pytest.raises(ValueError, match=r"batch shape \(3,\) does not broadcast to the poses"):
        g.add("a", "q", I, covariance=np.broadcast_to(np.eye(6), (3, 6, 6)))
    assert "q" not in g
    # replacing an edge, also from the other side, is allowed
    T = dk.Displacement.exp(dk.DualVector([0, 0, 1.0], [0, 0, 0]))
    g.add("b", "a", T)
    assert g.get("b", "a").allclose(T)
    assert g.get("a", "a").allclose(I)
    assert isinstance(g.get("a", "c"), dk.Displacement)
    assert len(g) == 5 and "x" in g and repr(g).startswith("FrameGraph(5 frames")


def test_the_guide_runs():
    import doctest
    from pathlib import Path

    guide = Path(__file__).resolve().parents[2] / "docs" / "frames.md"
    res = doctest.testfile(str(guide), module_relative=False,
                           optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert res.attempted >= 4 and res.failed == 0


def test_replacing_an_edge_renews_every_lookup_through_it():
    rng = np.random.default_rng(7)
    A, B, C, D = (dk.Displacement.random(rng) for _ in range(4))
    g = dk.FrameGraph()
    g.add("a", "b", A)
    g.add("b", "c", B)
    assert g.get("a", "c").allclose(A @ B, atol=1e-14)
    assert g.get("c", "a").allclose((A @ B).inv(), atol=1e-14)
    g.add("b", "c", C)  # replaced: the kept path and result must not be reused
    assert g.get("a", "c").allclose(A @ C, atol=1e-14)
    g.add("c", "b", D)  # replaced by the edge the other way round
    assert g.get("a", "c").allclose(A @ D.inv(), atol=1e-14)
    assert g.get("c", "a").allclose(D @ A.inv(), atol=1e-14)
    g.add("c", "b", (np.array([0.0, 1.0]), dk.Displacement.random(rng, (2,))))
    with pytest.raises(FrameGraphError, match="time series"):
        g.get("a", "c")  # a static result must not survive an edge turned time series


def test_kept_lookups_equal_a_graph_built_anew_while_edges_come_and_change(rng):
    """Kept paths and results survive new edges and renew on replaced ones: after every
    change, every lookup equals that of a graph built anew from the same edges (static
    single poses, batches of poses and time series, replaced in either direction)."""
    names = [f"f{i}" for i in range(9)]
    tree = {names[i]: names[int(rng.integers(0, i))] for i in range(1, 9)}
    t = np.array([0.0, 1.0])

    def pose(kind: int):
        if kind == 0:
            return dk.Displacement.random(rng)
        if kind == 1:
            return dk.Displacement.random(rng, (3,))
        return (t, dk.Displacement.random(rng, (2,)))

    g = dk.FrameGraph()
    edges: dict = {}  # (parent, child) as added -> pose

    def compare() -> None:
        fresh = dk.FrameGraph()
        for (u, w), x in edges.items():
            fresh.add(u, w, x)
        for a in list(g):
            for b in list(g):
                if fresh._find(a, b) is None:
                    continue
                try:  # the static lookup first (a lookup at times keeps its result too)
                    want = fresh.get(a, b)
                except FrameGraphError:  # a time series on the path
                    with pytest.raises(FrameGraphError, match="time series"):
                        g.get(a, b)
                else:
                    for _ in range(2):  # composed, then kept
                        assert g.get(a, b).allclose(want, atol=1e-12), (a, b)
                assert g.get(a, b, times=0.3).allclose(fresh.get(a, b, times=0.3),
                                                       atol=1e-12), (a, b)

    order = list(tree)
    rng.shuffle(order)
    for child in order:  # the tree grows in a random order (trees join), with lookups kept
        parent = tree[child]
        x = pose(int(rng.integers(0, 2)))
        if rng.random() < 0.5:
            g.add(parent, child, x)
            edges[(parent, child)] = x
        else:
            g.add(child, parent, x)
            edges[(child, parent)] = x
        compare()
    for _ in range(25):  # edges replaced: another kind, either direction
        child = order[int(rng.integers(0, len(order)))]
        parent = tree[child]
        x = pose(int(rng.choice(3, p=[0.6, 0.2, 0.2])))
        edges.pop((parent, child), None)
        edges.pop((child, parent), None)
        u, w = (parent, child) if rng.random() < 0.5 else (child, parent)
        g.add(u, w, x)
        edges[(u, w)] = x
        compare()


def test_paths_of_a_forest_built_in_any_order_equal_breadth_first_search():
    """Trees joined in every order (each join re-roots a tree) give the one path of each pair,
    compared with a plain search; a refused edge or a bad pose changes nothing."""
    rng = np.random.default_rng(11)
    names = [f"n{i}" for i in range(30)] + [None, 0, ("t", 1)]  # any hashable is a frame
    g = dk.FrameGraph()
    adj: dict = {}
    order = list(rng.permutation(len(names) - 1))
    for k in order:  # join names[k + 1] to a random earlier-joined or new frame
        a, b = names[int(k) + 1], names[int(rng.integers(0, int(k) + 1))]
        if a in adj and b in adj:
            continue  # might close a cycle; the refusal is tested below
        if rng.random() < 0.5:
            a, b = b, a
        g.add(a, b, dk.Displacement.random(rng))
        adj.setdefault(a, set()).add(b)
        adj.setdefault(b, set()).add(a)

    frames = list(adj)
    for a in frames:
        for b in frames:
            want = _search(adj, a, b)
            if want is None:
                with pytest.raises(FrameGraphError, match="not connected"):
                    g.path(a, b)
            else:
                assert g.path(a, b) == want
    a, b = frames[0], frames[-1]
    if _search(adj, a, b) is not None and b not in adj[a]:
        with pytest.raises(FrameGraphError, match="already connected"):
            g.add(a, b, dk.Displacement.identity())
    before = {(u, w): g.path(u, w) for u in frames[:5] for w in frames[:5] if _search(adj, u, w)}
    edge = next((u, w) for u in frames for w in adj[u])
    pose = g.get(*edge)
    with pytest.raises((TypeError, ValueError)):
        g.add(edge[1], edge[0], "not a pose")  # would replace an edge the other way round
    np.testing.assert_array_equal(g.get(*edge).as_matrix(), pose.as_matrix())  # still there
    assert {(u, w): g.path(u, w) for (u, w) in before} == before


@pytest.mark.parametrize("flip", [False, True])
def test_joining_two_trees_at_inner_frames(flip):
    rng = np.random.default_rng(12)
    g = dk.FrameGraph()
    T = {}
    for a, b in [("x0", "x1"), ("x1", "x2"), ("x2", "x3"), ("y0", "y1"), ("y1", "y2")]:
        T[(a, b)] = dk.Displacement.random(rng)
        g.add(a, b, T[(a, b)])
    J = dk.Displacement.random(rng)
    if flip:
        g.add("y1", "x2", J.inv())
    else:
        g.add("x2", "y1", J)
    assert g.path("x0", "y0") == ["x0", "x1", "x2", "y1", "y0"]
    assert g.path("y2", "x3") == ["y2", "y1", "x2", "x3"]
    want = T[("x0", "x1")] @ T[("x1", "x2")] @ J @ T[("y0", "y1")].inv()
    assert g.get("x0", "y0").allclose(want, atol=1e-12)


def test_a_frame_unequal_to_itself_cannot_be_its_own_parent():
    """A frame named by NaN (x != x, yet one dict key) is still one frame: a self-edge is
    refused, as for any name (it would make the forest's parent link a loop)."""
    g = dk.FrameGraph()
    x = float("nan")
    with pytest.raises(FrameGraphError, match="its own parent"):
        g.add(x, x, dk.Displacement.identity())
    g.add("a", x, dk.Displacement.identity())
    assert g.path(x, "a") == [x, "a"]


def test_a_lookup_never_exposes_a_writable_edge():
    g = dk.FrameGraph()
    T = dk.Displacement.random(np.random.default_rng(13))
    g.add("a", "b", T)
    for x, y in (("a", "b"), ("b", "a")):
        R = g.get(x, y)
        for arr in (R.rotation, R.translation):
            base = arr
            while base is not None:
                assert not base.flags.writeable
                base = base.base
    assert g.get("a", "b").allclose(T, atol=0)


def test_float32_edges_compose_in_float64():
    rng = np.random.default_rng(14)
    A, B = (dk.Displacement.random(rng).astype(np.float32) for _ in range(2))
    g = dk.FrameGraph()
    g.add("a", "b", A)
    g.add("b", "c", B)
    for x, y, want in (("a", "c", A @ B), ("c", "a", (A @ B).inv()), ("a", "b", A)):
        got = g.get(x, y)
        assert got.rotation.dtype == np.float64
        np.testing.assert_allclose(got.as_matrix(), want.as_matrix(), atol=1e-6)


def test_what_is_kept_is_bounded(monkeypatch, rng):
    """A graph that keeps growing and is looked up pair after pair keeps at most _KEEP paths,
    and its lookups stay right after everything kept was dropped."""
    from dualkin.kinematics import frames

    monkeypatch.setattr(frames, "_KEEP", 8)
    g = dk.FrameGraph()
    poses = [dk.Displacement.random(rng) for _ in range(30)]
    for i, T in enumerate(poses):
        g.add(i, i + 1, T)
        want = dk.Displacement.identity()
        for j in range(i, -1, -1):
            want = poses[j] @ want
            assert g.get(j, i + 1).allclose(want, atol=1e-12)
        assert len(g._routes) <= 8 and len(g._cache) <= 8
        assert sum(map(len, g._through.values())) <= 8 * (i + 2)


def test_the_arrays_passed_to_add_may_change_after():
    """A time series' times and an edge's covariance are the graph's own: the caller's arrays
    changed after add change no lookup (the covariances were interpolated over the caller's
    times array)."""
    rng = np.random.default_rng(15)
    t = np.array([0.0, 1.0, 2.0])
    P = dk.Displacement.random(rng, (3,))
    C = np.stack([np.eye(6) * 1e-4, np.eye(6) * 4e-4, np.eye(6) * 9e-4])
    S = np.eye(6) * 2e-4
    M = dk.Displacement.random(rng).as_matrix()
    g = dk.FrameGraph()
    g.add("a", "b", (t, P, C))
    g.add("b", "c", M, covariance=S)
    T0, C0 = g.get("a", "c", times=0.5, covariance=True)
    np.testing.assert_allclose(g.get("a", "b", times=0.5, covariance=True)[1],
                               np.eye(6) * 2.5e-4, rtol=1e-12)
    t[:] = [0.0, 10.0, 20.0]
    C[...] = np.eye(6)
    S[...] = np.eye(6)
    M[:3, 3] += 1.0
    T1, C1 = g.get("a", "c", times=0.5, covariance=True)
    assert T1.allclose(T0, atol=0)
    np.testing.assert_array_equal(C1, C0)
    np.testing.assert_allclose(g.get("a", "b", times=0.5, covariance=True)[1],
                               np.eye(6) * 2.5e-4, rtol=1e-12)


@pytest.mark.parametrize("batch", [(), (3,)])
def test_a_lookup_at_times_of_a_static_path_leaves_the_static_lookup_as_it_was(batch):
    """A path without time series looked up with times= is the static lookup: its result,
    kept, was the pose composed in the edges' dtype, which a later static lookup returned
    (float32 for float32 edges, where a static lookup composes single poses in float64)."""
    rng = np.random.default_rng(16)
    A, B = (dk.Displacement.random(rng, batch).astype(np.float32) for _ in range(2))

    def graph():
        g = dk.FrameGraph()
        g.add("a", "b", A)
        g.add("c", "b", B)
        return g

    for x, y in (("a", "c"), ("c", "a"), ("a", "b"), ("b", "a")):
        want = graph().get(x, y)
        g = graph()
        at = g.get(x, y, times=[0.2, 0.4])  # times do not matter on a static path
        for got in (at, g.get(x, y)):
            assert got.rotation.dtype == want.rotation.dtype, (x, y)
            np.testing.assert_array_equal(got.as_matrix(), want.as_matrix())
    assert graph().get("a", "c").rotation.dtype == (np.float64 if batch == () else np.float32)
    with pytest.raises(ValueError):
        graph().get("a", "c", times="soon")  # still read as times


def test_a_nan_frame_survives_pickle():
    """pickle writes a float anew wherever it occurs: a frame named by NaN became several
    unequal frames in the copy (a KeyError at a lookup through it, or at an add).  The copy
    keeps one NaN frame, named by the object in its ``frames``, and drops what was kept."""
    import copy
    import pickle

    rng = np.random.default_rng(17)
    A, B, C = (dk.Displacement.random(rng) for _ in range(3))
    x = float("nan")
    g = dk.FrameGraph()
    g.add("a", x, A)
    g.add(x, ("t", x), B)
    g.add("c", ("t", x), (np.array([0.0, 1.0]), dk.Displacement.random(rng, (2,))),
          covariance=np.stack([np.eye(6), 2 * np.eye(6)]) * 1e-4)
    want = g.get("a", ("t", x))
    want_t, want_c = g.get("c", x, times=0.5, covariance=True)
    for h in [pickle.loads(pickle.dumps(g, protocol=p))
              for p in range(pickle.HIGHEST_PROTOCOL + 1)] + [copy.copy(g), copy.deepcopy(g)]:
        assert len(h) == 4
        y = next(f for f in h.frames if isinstance(f, float))
        ty = next(f for f in h.frames if isinstance(f, tuple))
        assert h.path("a", ty) == ["a", y, ty]
        assert h.get("a", ty).allclose(want, atol=0)
        assert h.get(y, "a").allclose(A.inv(), atol=1e-15)
        T, S = h.get("c", y, times=0.5, covariance=True)
        assert T.allclose(want_t, atol=0)
        np.testing.assert_array_equal(S, want_c)
        with pytest.raises(FrameGraphError, match="already connected"):
            h.add(y, "c", C)
        h.add(ty, y, C)  # the edge replaced the other way round
        assert h.get("a", ty).allclose(A @ C.inv(), atol=1e-14)
        h.add(y, "d", C)
        assert h.path("d", "c") == ["d", y, ty, "c"]
        assert "d" not in g and g.get("a", ("t", x)).allclose(want, atol=0)
        with pytest.raises(ValueError):
            h._step["a"][y][0, 0] = 1.0  # the edge's 4×4 read-only in the copy too


class _FrameGraphMachine(RuleBasedStateMachine):
    """Edges added, replaced (either way round, static single / float32 / 4×4 / batched / time
    series, with or without covariance), refused (cycles, bad poses), chains added or rolled
    back, the graph pickled or copied, and lookups (static, at times, with covariance) between
    frames named by strings, None, NaN, a tuple, 0 and False (the frame 0), with at most 5 paths
    kept: every lookup equals the poses composed along the path of a model, a static one equals
    a graph built anew (value and dtype), and no earlier result ever changes."""

    TS = np.array([0.0, 1.0])

    def __init__(self):
        super().__init__()
        from dualkin.kinematics import frames

        self.frames_mod, self.keep = frames, frames._KEEP
        frames._KEEP = 5  # the bound crossed again and again
        self.pool = ["a", None, float("nan"), ("t", 1), 0, "b", False]
        self.g = dk.FrameGraph()
        self.edges: dict = {}  # (u, w) as added -> (series?, pose, covariance), own copies
        self.rng = np.random.default_rng(18)
        self.seen: list = []  # earlier results and copies of their matrices

    def teardown(self):
        self.frames_mod._KEEP = self.keep

    def _path(self, a, b):
        adj: dict = {}
        for u, w in self.edges:
            adj.setdefault(u, []).append(w)
            adj.setdefault(w, []).append(u)
        return _search(adj, a, b)

    def _linked(self, u, w):
        return (u, w) in self.edges or (w, u) in self.edges

    def _reference(self, p, t, want_cov):
        pose, cov = dk.Displacement.identity(), np.zeros((6, 6))
        for u, w in itertools.pairwise(p):
            back = (u, w) not in self.edges
            series, T, C = self.edges[(w, u) if back else (u, w)]
            if series:
                if t is None:
                    return None
                T = dk.ScrewInterpolator(self.TS, T)(t)
                C = None if C is None else (1 - t) * C[0] + t * C[1]
            T = T.astype(np.float64)
            if back:
                T, C = (T.inv(), None) if C is None else invert_covariance(T, C)
            if want_cov:
                pose, cov = compose_covariance(pose, cov, T,
                                               np.zeros(T.shape + (6, 6)) if C is None else C)
            else:
                pose = pose @ T
        return pose, cov

    @rule(i=st.integers(0, 6), j=st.integers(0, 6),
          kind=st.sampled_from(["single", "single32", "matrix", "batch", "series"]),
          with_cov=st.booleans(), scribble=st.booleans())
    def add(self, i, j, kind, with_cov, scribble):
        u, w = self.pool[i], self.pool[j]
        cov = None
        if kind == "series":
            pose = dk.Displacement.random(self.rng, (2,))
            arg = (self.TS.copy(), pose)
            if with_cov:
                cov = np.stack([np.eye(6) * 1e-4, np.diag(np.arange(1.0, 7.0)) * 1e-4])
        else:
            pose = dk.Displacement.random(self.rng, (3,) if kind == "batch" else ())
            if kind == "single32":
                pose = pose.astype(np.float32)
            arg = pose.as_matrix() if kind == "matrix" else pose
            if with_cov:
                cov = np.diag(np.arange(1.0, 7.0)) * 1e-4
        cov_arg = None if cov is None else cov.copy()
        if u is w or u == w:
            with pytest.raises(FrameGraphError, match="its own parent"):
                self.g.add(u, w, arg, covariance=cov_arg)
            return
        if not self._linked(u, w) and self._path(u, w) is not None:
            with pytest.raises(FrameGraphError, match="already connected"):
                self.g.add(u, w, arg, covariance=cov_arg)
            return
        self.g.add(u, w, arg, covariance=cov_arg)
        self.edges.pop((w, u), None)
        self.edges[(u, w)] = (kind == "series", pose, cov)
        if scribble:  # the caller's arrays may change afterwards
            if cov_arg is not None:
                cov_arg[...] = 7.0
            if kind == "series":
                arg[0][...] = [5.0, 9.0]
            if kind == "matrix":
                arg[...] = 3.0

    @rule(i=st.integers(0, 6), j=st.integers(0, 6))
    def refused_add(self, i, j):
        u, w = self.pool[i], self.pool[j]
        with pytest.raises((TypeError, ValueError, FrameGraphError)):
            self.g.add(u, w, "not a pose")
        with pytest.raises((ValueError, FrameGraphError)):
            self.g.add(u, w, dk.Displacement.identity(), covariance=-np.eye(6))

    @rule(b=st.integers(0, 6),
          links=st.lists(st.integers(0, 6), min_size=1, max_size=3, unique=True))
    def add_chain(self, b, links):
        base, names = self.pool[b], [self.pool[k] for k in links]
        Ts = dk.Displacement.random(self.rng, (len(names),))

        class Robot:
            link_names = names

            def fk(self, q, links=False):
                return Ts

        model = dict(self.edges)
        ok = not any(base is n or base == n for n in names)
        for k, n in enumerate(names if ok else ()):
            if not self._linked(base, n) and self._path(base, n) is not None:
                ok = False
                break
            self.edges.pop((n, base), None)
            self.edges[(base, n)] = (False, Ts[k], None)
        if ok:
            self.g.add_chain(base, Robot(), [0.0])
        else:
            self.edges = model
            with pytest.raises(FrameGraphError):
                self.g.add_chain(base, Robot(), [0.0])

    @rule(how=st.sampled_from(["pickle", "deepcopy", "copy"]))
    def roundtrip(self, how):
        import copy
        import pickle

        if how == "pickle":
            self.g = pickle.loads(pickle.dumps(self.g))
            old = self.pool[2]
            new = next((f for f in self.g.frames if f != f), old)  # the NaN frame's new object
            self.pool[2] = new
            self.edges = {tuple(new if x is old else x for x in k): v
                          for k, v in self.edges.items()}
        else:
            self.g = getattr(copy, how)(self.g)

    @rule(i=st.integers(0, 6), j=st.integers(0, 6),
          mode=st.sampled_from(["static", "static", "times", "cov", "times_cov"]))
    def get(self, i, j, mode):
        a, b = self.pool[i], self.pool[j]
        if a is b or a == b:
            p = [a] if any(a in k for k in self.edges) else None
        else:
            p = self._path(a, b)
        t = 0.25 if mode.startswith("times") else None
        want_cov = mode.endswith("cov")
        if p is None:
            with pytest.raises(FrameGraphError):
                self.g.get(a, b, t, covariance=want_cov)
            return
        assert self.g.path(a, b) == p
        ref = self._reference(p, t, want_cov)
        if ref is None:
            with pytest.raises(FrameGraphError, match="time series"):
                self.g.get(a, b, t, covariance=want_cov)
            return
        got = self.g.get(a, b, t, covariance=want_cov)
        T = got[0] if want_cov else got
        f32 = any((self.edges.get((u, w)) or self.edges[(w, u)])[1].rotation.dtype == np.float32
                  for u, w in itertools.pairwise(p))
        tol = 1e-5 if f32 else 1e-10
        np.testing.assert_allclose(T.as_matrix(), np.broadcast_to(ref[0].as_matrix(),
                                                                  T.shape + (4, 4)), atol=tol)
        if want_cov:
            assert got[1].shape == T.shape + (6, 6)
            np.testing.assert_allclose(got[1], np.broadcast_to(ref[1], got[1].shape), rtol=0,
                                       atol=tol * max(np.abs(ref[1]).max(), 1e-4))
            if got[1].flags.writeable:  # a fresh array: scribbling on it changes nothing
                got[1][...] = np.nan
        elif t is None:  # as a graph built anew: value and dtype
            fresh = dk.FrameGraph()
            for (u, w), (series, pose, cov) in self.edges.items():
                fresh.add(u, w, (self.TS, pose) if series else pose, covariance=cov)
            want = fresh.get(a, b)
            assert T.rotation.dtype == want.rotation.dtype
            np.testing.assert_allclose(T.as_matrix(), want.as_matrix(), atol=1e-13)
        for arr in (T.rotation, T.translation):
            with pytest.raises(ValueError):
                arr[...] = 0.0
        self.seen = [*self.seen[-19:], (T, T.as_matrix().copy())]

    @invariant()
    def nothing_returned_changes_and_what_is_kept_is_bounded(self):
        for T, M in self.seen:
            np.testing.assert_array_equal(T.as_matrix(), M)
        assert len(self.g._routes) <= self.frames_mod._KEEP
        assert all(k in self.g._routes for k in self.g._cache)


TestFrameGraphMachine = _FrameGraphMachine.TestCase
TestFrameGraphMachine.settings = settings(max_examples=100, stateful_step_count=40, deadline=None,
                                          suppress_health_check=[HealthCheck.too_slow])
