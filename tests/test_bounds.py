"""Lower bounds and exact optima of free-cycle, size-bounded problems (sine_jax.bounds)."""

import itertools

import numpy as np
import pytest

import sine_jax as sj
from sine_jax.bounds import lower_bound, union_sizes


def _cycle_len(d, nodes) -> float:
    """Shortest closed tour through ``nodes`` by enumeration (small sets only)."""
    first, rest = nodes[0], nodes[1:]
    best = np.inf
    for perm in itertools.permutations(rest):
        tour = (first, *perm)
        best = min(best, sum(d[tour[i], tour[(i + 1) % len(tour)]] for i in range(len(tour))))
    return best


def _brute(problem) -> float:
    """Optimal total over every split into robots of the allowed sizes (m = 2 or 3)."""
    d = problem.instance.distance_matrix()
    n, m = problem.n_targets, problem.n_robots
    lo, hi = problem.bounds
    nodes = list(range(n))
    best = np.inf

    def rec(left, k):
        if k == 1:
            return _cycle_len(d, left) if lo[0] <= len(left) <= hi[0] else np.inf
        out = np.inf
        for size in range(int(lo[0]), int(hi[0]) + 1):
            for part in itertools.combinations(left[1:], size - 1):
                part = (left[0], *part)
                rest = [v for v in left if v not in part]
                out = min(out, _cycle_len(d, list(part)) + rec(rest, k - 1))
        return out

    best = rec(nodes, m)
    return best


def test_two_far_triangles_hand_checked():
    # two unit right triangles 100 apart: the optimum is their two perimeters, 2 · (2 + √2)
    xy = [[0, 0], [1, 0], [0, 1], [100, 0], [101, 0], [100, 1]]
    p = sj.Problem(sj.Instance.from_coords(xy), 2, min_targets=3, max_targets=3)
    b = lower_bound(p, exact=True)
    assert b.optimal
    assert b.value == pytest.approx(2 * (2 + np.sqrt(2)))
    assert sorted(sorted(r.tolist()) for r in b.routes) == [[0, 1, 2], [3, 4, 5]]
    assert lower_bound(p).value <= b.value + 1e-9


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("n,m,lo,hi", [(9, 2, 4, 5), (9, 3, 3, 3), (8, 2, 3, 5)])
def test_exact_matches_enumeration_and_lp_is_below(seed, n, m, lo, hi):
    xy = np.random.default_rng(seed).uniform(0, 100, (n, 2))
    p = sj.Problem(sj.Instance.from_coords(xy), m, min_targets=lo, max_targets=hi)
    opt = _brute(p)
    b = lower_bound(p, exact=True)
    assert b.optimal
    assert b.value == pytest.approx(opt, rel=1e-7)
    ev = sj.evaluate(p, b.routes)  # the routes are feasible and attain the value
    sj.validate(p, b.routes)
    assert ev.total == pytest.approx(b.value, rel=1e-7)
    assert lower_bound(p).value <= opt * (1 + 1e-9)


def test_union_sizes():
    ok = union_sizes(70, np.array([35, 35]), np.array([35, 35]))
    assert np.flatnonzero(ok).tolist() == [35]
    ok = union_sizes(10, np.array([3, 3, 3]), np.array([4, 4, 4]))
    assert np.flatnonzero(ok).tolist() == [3, 4, 6, 7]


def test_bad_input_names_the_field():
    xy = np.random.default_rng(0).uniform(0, 1, (8, 2))
    inst = sj.Instance.from_coords(xy)
    with pytest.raises(ValueError, match="min_targets"):
        lower_bound(sj.Problem(inst, 2))
    with pytest.raises(ValueError, match="depots"):
        lower_bound(sj.Problem(inst, 2, depots=0, min_targets=3))


@pytest.mark.parametrize("seed", range(3))
def test_sparse_pricing_reaches_the_dense_lp(seed):
    # the nearest-neighbour LP with priced-in columns ends at the all-pairs LP optimum
    xy = np.random.default_rng(seed).uniform(0, 100, (40, 2))
    for m in (2, 4):
        p = sj.Problem.balanced(sj.Instance.from_coords(xy), m)
        dense, sparse = lower_bound(p, sparse=False), lower_bound(p, sparse=True)
        assert sparse.value == pytest.approx(dense.value, rel=1e-7)
