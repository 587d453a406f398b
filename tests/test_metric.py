"""Distances computed on device from coordinates (sine_jax.metric) against the matrix path."""

import jax.numpy as jnp
import numpy as np
import pytest

import sine_jax as sj
import sine_jax.layout as L
from sine_jax.algorithms.sine_plus import prepare_plus
from sine_jax.local_search.form import build_ls_arrays
from sine_jax.metric import PointDistances, pairs, rows
from sine_jax.problem.problem import slot_distances
from sine_jax.solver import solve


def _inst(metric="euclidean", rounding="exact", n=40, seed=0):
    rng = np.random.default_rng(seed)
    xy = np.round(rng.uniform(0, 100, (n, 2)), 1)
    xy[5] = xy[4]  # a duplicate point: distance 0 off the diagonal
    return sj.Instance.from_coords(xy, metric=metric, rounding=rounding, name=f"pts-{metric}-{rounding}")


@pytest.mark.parametrize(
    "metric,rounding",
    [
        ("euclidean", "exact"),
        ("euclidean", "tsplib"),
        ("ceil", "tsplib"),
        ("manhattan", "tsplib"),
        ("max", "exact"),
    ],
)
def test_point_distances_match_the_matrix(metric, rounding):
    inst = _inst(metric, rounding)
    prob = sj.Problem(inst, 3, depots=(0, 1, 2))
    nodes = np.array([3, 4, 5, 9, -1, 0, 17, 5, 1])  # padding, a depot, a repeated node
    end_of = np.array([-1, -1, -1, -1, -1, 0, -1, -1, 1])
    dense = slot_distances(prob, nodes, end_of)
    pd = L.point_distances(prob, nodes, 1.0)
    a, b = np.meshgrid(np.arange(nodes.size), np.arange(nodes.size), indexing="ij")
    got = np.asarray(pd[jnp.asarray(a), jnp.asarray(b)])
    np.testing.assert_allclose(got, dense, rtol=1e-6, atol=1e-4)
    np.testing.assert_allclose(np.asarray(rows(pd, jnp.arange(nodes.size))), dense, rtol=1e-6, atol=1e-4)
    # pairs: the same entries from either form (the matrix's read through its flat array)
    d32 = jnp.asarray(dense, jnp.float32)
    np.testing.assert_array_equal(np.asarray(pairs(d32, jnp.asarray(a), jnp.asarray(b))), np.asarray(d32))
    np.testing.assert_array_equal(np.asarray(pairs(pd, jnp.asarray(a), jnp.asarray(b))), got)


def test_ls_candidate_lengths_are_the_candidate_edges():
    """``LSArrays.cand_len`` tables both directions of every candidate edge, depot copies
    included (the LS reads them instead of the matrix)."""
    prob = sj.Problem(_inst(n=30, seed=3), 3, depots=(0, 1, 2))
    A = build_ls_arrays(prob, 6)
    D, cand = np.asarray(A.D), np.asarray(A.cand)
    v = np.arange(cand.shape[0])[:, None]
    np.testing.assert_array_equal(np.asarray(A.cand_len[0]), D[v, cand])
    np.testing.assert_array_equal(np.asarray(A.cand_len[1]), D[cand, v])


def test_block_distances_carry_the_speeds():
    prob = sj.Problem(_inst(), 2, depots=(0, 1), speeds=(1.0, 2.0))
    members = np.array([[2, 3, 4, -1, 0], [6, 7, 8, 9, 1]])
    pd = L.point_distances(prob, members, 1.0 / prob.speed)
    for k in range(2):
        dense = slot_distances(prob, members[k], np.where(np.arange(5) == 4, k, -1)) / prob.speed[k]
        got = np.asarray(rows(pd, jnp.full(5, k), jnp.arange(5)))
        np.testing.assert_allclose(got, dense, rtol=1e-6, atol=1e-4)


def test_point_kind_covers_only_what_coordinates_can_say():
    assert L.point_kind(sj.Problem(_inst(), 2)) == "euclidean"
    assert L.point_kind(sj.Problem(_inst(rounding="tsplib"), 2)) == "euclidean-nint"
    assert L.point_kind(sj.Problem(_inst(), 2, depots=0, ends="open")) is None  # the end is not the start
    att = sj.Instance.from_coords(np.arange(20.0).reshape(10, 2), metric="att", name="att")
    assert L.point_kind(sj.Problem(att, 2)) is None
    with pytest.raises(ValueError, match="points"):
        L.use_points(sj.Problem(att, 2), 10**12, points=True)
    with pytest.raises(ValueError, match="points: must be"):
        L.use_points(sj.Problem(att, 2), 1, points="yes")
    assert not L.use_points(sj.Problem(_inst(), 2), L.POINT_MIN_ENTRIES)  # auto: only above the bound
    assert L.use_points(sj.Problem(_inst(), 2), L.POINT_MIN_ENTRIES + 1)


@pytest.mark.parametrize("depots", [None, 0])
def test_colony_on_points_is_the_matrix_colony(depots):
    """Same candidate lists, log η, backbone, seed and τ0 scale, and the same tours."""
    inst = _inst(n=160, rounding="tsplib", seed=3)
    prob = sj.Problem(inst, 2, depots=depots)
    a = L.prepare(prob, 8, candidates=10, sparse=True, points=False)
    b = L.prepare(prob, 8, candidates=10, sparse=True, points=True)
    assert isinstance(b.arrays.dist, PointDistances) and not isinstance(a.arrays.dist, PointDistances)
    for f in ("cand", "log_eta", "backbone", "seed_tours", "valid"):
        np.testing.assert_array_equal(
            np.asarray(getattr(a.arrays, f)), np.asarray(getattr(b.arrays, f)), err_msg=f
        )
    np.testing.assert_allclose(
        np.asarray(a.arrays.seed_lengths), np.asarray(b.arrays.seed_lengths), rtol=1e-6
    )
    np.testing.assert_allclose(np.asarray(a.arrays.nn_lengths), np.asarray(b.arrays.nn_lengths), rtol=1e-6)
    ra = solve(prob, "sine", n_ants=8, n_iters=6, prepared=a, seed=1)
    rb = solve(prob, "sine", n_ants=8, n_iters=6, prepared=b, seed=1)
    assert [r.tolist() for r in ra.routes] == [r.tolist() for r in rb.routes]
    assert ra.history["best"].tolist() == pytest.approx(rb.history["best"].tolist(), rel=1e-6)


def test_sine_plus_on_points(monkeypatch):
    """The ILS over distances from coordinates: a valid answer, as good as the matrix's."""
    prob = sj.Problem(_inst(n=420, seed=5), 3, depots=0, max_targets=150)
    dense = sj.solve(prob, "sine+", n_ants=8, n_iters=4, ils_steps=10, seed=2)
    monkeypatch.setattr(L.distances, "POINT_MIN_ENTRIES", 0)  # read where use_points is
    prep = prepare_plus(prob, 8, "kmeans")
    assert isinstance(prep.arrays.ls.D, PointDistances) and isinstance(prep.arrays.dist, PointDistances)
    pts = sj.solve(prob, "sine+", n_ants=8, n_iters=4, ils_steps=10, seed=2)
    sj.evaluate(prob, pts.routes)  # valid (raises otherwise)
    assert pts.objective == pytest.approx(dense.objective, rel=1e-4)


def test_memory_estimate_without_matrices():
    dense = L.memory_estimate(8, 12_500, 50, ls_nodes=100_000, n_cand=20)
    pts = L.memory_estimate(8, 12_500, 50, ls_nodes=100_000, n_cand=20, points=True, ls_points=True)
    assert dense["host"] > 50 * 2**30  # the local search's 10¹⁰ entries
    assert pts["host"] + pts["device"] < 2 * 2**30


def test_default_chunk_follows_the_iteration_size():
    from sine_jax.algorithms import get
    from sine_jax.solver.api import CHUNK_ANT_STEPS, default_chunk

    spec = get("sine+")
    small = sj.Problem(_inst(), 2)
    assert default_chunk(spec, small, 50) == spec.chunk
    big = sj.Problem(sj.resolve_instance("uniform-100000"), 8)
    assert default_chunk(spec, big, 50) == max(1, CHUNK_ANT_STEPS // (50 * big.n_targets)) == 1


def test_loop_does_not_start_a_chunk_that_would_end_late(monkeypatch):
    """A chunk as long as the latest one is not started when it would end past the limit by
    more than LATE_SLACK (large problems: chunks of seconds)."""
    import time

    import numpy as np

    from sine_jax.algorithms.spec import Phase
    from sine_jax.solver import loop
    from sine_jax.solver import stop as stops

    def run(state):
        time.sleep(0.3)
        return state + 1, np.zeros((1, 1, 3))

    phase = Phase(run=run, budget=100, length=1, snapshot=lambda s: s, routes=lambda s, b: [], name="test")
    monkeypatch.setattr(stops, "LATE_SLACK", 0.05)
    t0 = time.perf_counter()
    out = loop.run([phase], 0, t0=t0, stop=stops.MaxRuntime(1.0))
    took = time.perf_counter() - t0
    assert out.reason == "time_limit"
    assert took <= 1.0 + 0.05 + 0.1  # never a chunk that ends well past the limit
    assert out.done[0] == 3  # 0.9 s: a fourth (to 1.2 s) would end 0.2 s late
    monkeypatch.setattr(stops, "LATE_SLACK", 10.0)
    out = loop.run([phase], 0, t0=time.perf_counter(), stop=stops.MaxRuntime(1.0))
    assert out.done[0] == 4  # with room: chunks until the limit is spent
