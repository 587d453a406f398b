"""sj.front's search: ε placement, the λ grid, the ε-constraint on device, the batched front."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import sine_jax as sj
from sine_jax.front import FrontPoint
from sine_jax.front.search import chain, eps_split, eps_splits_apply, lambda_grid, place_eps
from sine_jax.priors.split import cut_order


def _pts(pairs):
    return [FrontPoint(total=t, max=m, routes=()) for t, m in pairs]


def test_place_eps_splits_the_largest_gap():
    # gaps in the normalised plane: (0,1)->(0.1,0.9) short, (0.1,0.9)->(1,0) long
    pts = _pts([(10.0, 20.0), (11.0, 19.0), (20.0, 10.0)])
    assert place_eps(pts, 1) == [14.5]
    eps = place_eps(pts, 3)
    assert len(eps) == 3 and all(10.0 < e < 19.0 for e in eps)
    assert eps == sorted(eps)


def test_place_eps_ignores_dominated_points_and_needs_two():
    assert place_eps(_pts([(10.0, 20.0)]), 3) == []
    assert place_eps(_pts([(10.0, 20.0), (12.0, 21.0), (20.0, 10.0)]), 1) == [15.0]


def test_lambda_grid_has_both_ends_and_is_increasing():
    p = sj.Problem(sj.resolve_instance("uniform-20"), n_robots=4, depots=0)
    for k in (2, 3, 8):
        g = lambda_grid(p, k)
        assert len(g) == k and g[0] == 0.0 and g[-1] == 1.0
        assert all(a < b for a, b in itertools.pairwise(g))


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"time_limit": 0}, "time_limit"),
        ({"time_limit": float("inf")}, "time_limit"),
        ({"points": 1}, "points"),
        ({"method": "grid"}, "method"),
        ({"seeds": []}, "seeds"),
        ({"seeds": 3}, "seeds"),
        ({"algorithm": "sine", "method": "epsilon"}, "method"),
        ({"algorithm": "nope"}, "algorithm"),
    ],
)
def test_front_refuses_bad_settings(kw, field):
    p = sj.Problem(sj.resolve_instance("uniform-12"), n_robots=2, depots=0)
    with pytest.raises(ValueError, match=field):
        sj.front(p, **kw)


def test_eps_param_range():
    p = sj.Problem(sj.resolve_instance("uniform-12"), n_robots=2, depots=0)
    with pytest.raises(ValueError, match="eps"):
        sj.solve(p, "sine", n_iters=1, eps=-1.0)
    with pytest.raises(ValueError, match="eps"):
        sj.solve(p, "sine", n_iters=1, eps=float("nan"))


def test_ils_keeps_each_run_within_its_eps():
    """An ε batch: every run ends with each route within its own ε when it starts within it."""
    p = sj.Problem(sj.resolve_instance("uniform-40"), n_robots=3, depots=0)
    free = sj.solve(p, "sine+", n_iters=3, ils_steps=20, lam=0.0)
    eps = [free.max * 1.02, free.max * 1.3, np.inf]
    runs = sj.solve_batch(p, "sine+", seeds=[0, 1], n_iters=3, ils_steps=20, lam=1.0, eps=eps)
    for r in runs:
        e = r.params["eps"]
        if np.isfinite(e):
            assert r.max <= e * (1 + 1e-6)
    # the bound is what changes the answer: without it the total is at most as large
    by_eps = {float(r.params["eps"]): r for r in runs if r.seed == 0}
    assert by_eps[np.inf].total <= by_eps[min(by_eps)].total + 1e-6


def _brute_cut(d, order, dep, lo, hi, eps):
    """Every cut of ``order`` into len(lo) stretches: the least total within ``eps``."""
    n, m, best = order.size, len(lo), None
    for cuts in itertools.combinations(range(1, n), m - 1):
        parts = np.split(order, cuts)
        if any(not lo[k] <= len(q) <= hi[k] for k, q in enumerate(parts)):
            continue
        lens = [d[dep, q[0]] + d[q[:-1], q[1:]].sum() + d[q[-1], dep] for q in parts]
        if max(lens) <= eps and (best is None or sum(lens) < best[0] - 1e-9):
            best = (sum(lens), parts)
    return best


@pytest.mark.parametrize("seed", range(12))
def test_cut_order_is_the_least_total_cut_within_eps(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(4, 10)), int(rng.integers(2, 4))
    xy = rng.random((n + 1, 2))
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    order = rng.permutation(np.arange(1, n + 1))
    lo = np.ones(m, dtype=np.int64)
    hi = np.full(m, int(rng.integers(max(1, -(-n // m)), n)), dtype=np.int64)
    free = _brute_cut(d, order, 0, lo, hi, np.inf)
    if free is None:
        assert cut_order(d, order, 0, lo, hi) is None
        return
    lens = [d[0, q[0]] + d[q[:-1], q[1:]].sum() + d[q[-1], 0] for q in free[1]]
    for eps in (np.inf, 1.001 * max(lens), 0.9 * max(lens), 0.6 * max(lens)):  # off the ties
        want, got = _brute_cut(d, order, 0, lo, hi, eps), cut_order(d, order, 0, lo, hi, eps=eps)
        assert (want is None) == (got is None)
        if want is not None:
            assert got[0] == pytest.approx(want[0])
            assert np.array_equal(np.concatenate(got[1]), order)  # consecutive stretches, in order
            assert all(lo[k] <= len(q) <= hi[k] for k, q in enumerate(got[1]))


def test_eps_split_routes_are_within_eps_and_chain_visits_every_target():
    p = sj.Problem(sj.resolve_instance("uniform-40"), n_robots=3, depots=0, min_targets=1, max_targets=20)
    assert eps_splits_apply(p)
    d = p.instance.distance_matrix()
    routes = np.array_split(p.targets, 3)
    order = chain(p, d, routes)
    assert sorted(order.tolist()) == sorted(p.targets.tolist())
    free = eps_split(p, d, order, np.inf, 0)
    assert free is not None and free.source == "split"
    for eps in (free.max, 0.9 * free.max):
        q = eps_split(p, d, order, eps, 0)
        if q is not None:
            ev = sj.evaluate(p, list(q.routes))
            assert ev.max <= eps * (1 + 1e-9) and ev.total >= free.total - 1e-6
    assert eps_split(p, d, order, 1e-3, 0) is None  # no route is that short
    assert not eps_splits_apply(sj.Problem(sj.resolve_instance("uniform-40"), n_robots=3, depots=[0, 1, 2]))


@pytest.fixture(scope="module")
def small_front():
    p = sj.Problem(sj.resolve_instance("uniform-40"), n_robots=3, depots=0)
    kw = {"time_limit": 1e4, "points": 4, "seeds": (0, 1), "n_iters": 3, "ils_steps": 6}
    return p, kw, sj.front(p, **kw)


def test_front_points_are_valid_and_non_dominated(small_front):
    p, _kw, f = small_front
    assert len(f) >= 2 and f.meta["rounds"] == 3
    for q in f:
        ev = sj.evaluate(p, list(q.routes))
        assert ev.total == pytest.approx(q.total) and ev.max == pytest.approx(q.max)
        if q.eps is not None:  # a probe that did not hold is kept without its ε
            assert q.max <= q.eps * (1 + 1e-6)
        assert q.source in ("lambda", "epsilon", "probe", "split", "split-max")
    t, m = f.totals, f.maxes
    assert np.all(np.diff(t) > 0) and np.all(np.diff(m) < 0)


def test_front_is_deterministic_with_fixed_budgets(small_front):
    p, kw, f = small_front
    g = sj.front(p, **kw)
    assert [(q.total, q.max) for q in f] == [(q.total, q.max) for q in g]


def test_front_and_pareto_stay_functions_after_their_modules_are_imported():
    import subprocess
    import sys

    code = (
        "import sine_jax.front.search, sine_jax.pareto\n"
        "from sine_jax.front import hypervolume\n"
        "import sine_jax as sj\n"
        "assert callable(sj.front) and sj.front.__module__ == 'sine_jax.front.search'\n"
        "assert callable(sj.pareto) and sj.pareto.__module__ == 'sine_jax.pareto'\n"
        "from sine_jax import front, pareto\n"
        "assert front is sj.front and pareto is sj.pareto\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
