"""The HGS-style population search: Split against brute force, OX, diversity, survivors, solve."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sine_jax as sj
from sine_jax.local_search import population as P
from sine_jax.local_search.core import route_lengths
from sine_jax.local_search.form import build_ls_arrays, from_ls, to_ls


@pytest.fixture(scope="module")
def u14():
    rng = np.random.default_rng(5)
    return sj.Instance.from_coords(rng.uniform(0, 100, (14, 2)), name="u14")


def _problem(inst, kind):
    if kind == "free":
        return sj.Problem(inst, 3)
    if kind == "depot":
        return sj.Problem(inst, 3, depots=0)
    return sj.Problem(inst, 3, depots=(0, 1, 2), max_targets=6)


def _brute(prob, ls, g, heads, has_depot):
    """Every cut of ``g`` into 3 routes within the bounds: (least total, (least max, its total))."""
    D = np.asarray(ls.D, np.float64)
    lo, hi = np.asarray(ls.lo), np.asarray(ls.hi)
    T = len(g)

    def length(k, seg):
        s = ([int(heads[k])] if has_depot else []) + list(seg)
        return sum(D[s[t], s[(t + 1) % len(s)]] for t in range(len(s))) if len(s) > 1 else 0.0

    best_sum, best_max = np.inf, (np.inf, np.inf)
    for a, b in itertools.combinations(range(1, T), 2):
        sizes = (a, b - a, T - b)
        if any(not lo[k] <= s <= hi[k] for k, s in enumerate(sizes)):
            continue
        lens = [length(k, seg) for k, seg in enumerate((g[:a], g[a:b], g[b:]))]
        best_sum = min(best_sum, sum(lens))
        best_max = min(best_max, (max(lens), sum(lens)))
    return best_sum, best_max


@pytest.mark.parametrize("kind", ["free", "depot", "per_robot"])
def test_split_is_exact_at_both_ends_of_lambda(u14, kind):
    """At λ = 1 Split finds the cut of least total, at λ = 0 the least max (and the least total
    among those), as a brute force over every cut of the giant tour."""
    prob = _problem(u14, kind)
    ls = build_ls_arrays(prob)
    has_depot = kind != "free"
    L = int(np.asarray(ls.hi).max()) + int(has_depot)
    heads = np.arange(prob.n, prob.n + 3) if has_depot else np.zeros(3, int)
    rng = np.random.default_rng(0)
    for _ in range(3):
        g = rng.permutation(np.asarray(prob.targets)).astype(np.int32)
        best_sum, (best_max, its_total) = _brute(prob, ls, g, heads, has_depot)
        for lam, want in ((1.0, best_sum), (0.0, best_max)):
            r, c = P.split(jnp.asarray(g), ls, jnp.asarray(heads, jnp.int32), lam, has_depot, L)
            got = np.asarray(route_lengths(ls.D, r, c), np.float64)
            assert (got.sum() if lam == 1.0 else got.max()) == pytest.approx(want, rel=1e-5)
            if lam == 0.0:
                assert got.sum() == pytest.approx(its_total, rel=1e-5)
            routes = from_ls(prob, r, c)
            assert sorted(np.concatenate(routes).tolist()) == sorted(g.tolist())
            n_t = np.array([len(x) for x in routes])
            assert np.all(n_t >= np.asarray(ls.lo)) and np.all(n_t <= np.asarray(ls.hi))
            assert np.array_equal(np.concatenate(routes), g)  # the giant tour's order, cut


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), T=st.integers(2, 24), data=st.data())
def test_order_crossover_keeps_a_segment_and_the_other_parents_order(seed, T, data):
    """OX: positions a..b-1 of the first parent stay; the rest, from b on (wrapping), are the
    second parent's other targets in its order read from b; every target once."""
    rng = np.random.default_rng(seed)
    ga, gb = rng.permutation(T).astype(np.int32), rng.permutation(T).astype(np.int32)
    a = data.draw(st.integers(0, T - 1))
    b = data.draw(st.integers(a + 1, T))
    child = np.asarray(P.ox_at(jnp.asarray(ga), jnp.asarray(gb), a, b, T))
    assert sorted(child.tolist()) == list(range(T))
    assert np.array_equal(child[a:b], ga[a:b])
    kept = set(ga[a:b].tolist())
    want = [v for v in np.roll(gb, -b).tolist() if v not in kept]
    assert np.concatenate([child[b:], child[:a]]).tolist() == want
    drawn = np.asarray(P.order_crossover(jax.random.key(seed), jnp.asarray(ga), jnp.asarray(gb), T))
    assert sorted(drawn.tolist()) == list(range(T))


def test_broken_pairs_distance_by_hand(u14):
    """0 for the same routes (either direction of travel), the share of changed edges otherwise."""
    prob = sj.Problem(u14, 2, depots=0)
    ls = build_ls_arrays(prob)
    N = ls.cand.shape[0]
    a = [np.arange(1, 8), np.arange(8, 14)]
    b = [a[0][::-1], a[1]]  # route 0 driven the other way: the same edges
    c = [np.array([1, 2, 3, 5, 4, 6, 7]), a[1]]  # 3-4 and 5-6 replaced by 3-5 and 4-6
    E = [P.edges(*map(jnp.asarray, to_ls(prob, x)), ls.is_target, N) for x in (a, b, c)]
    d = lambda x, y: float(P.broken_pairs(E[x], E[y], ls.is_target))  # noqa: E731
    assert d(0, 0) == 0.0 and d(0, 1) == 0.0
    # targets whose successor in c is not a neighbour in a: 3 (→ 5) and 4 (→ 6); 5 → 4 is an
    # edge of a driven the other way
    assert d(2, 0) == pytest.approx(2 / 13)


def test_survivors_drop_clones_first_then_the_worst():
    """Of five members where 1 and 3 are clones, removing two drops the worse clone (3), then the
    worst biased fitness."""
    dist = np.array(
        [
            [0.0, 0.5, 0.6, 0.5, 0.7],
            [0.5, 0.0, 0.4, 0.0, 0.6],
            [0.6, 0.4, 0.0, 0.4, 0.5],
            [0.5, 0.0, 0.4, 0.0, 0.6],
            [0.7, 0.6, 0.5, 0.6, 0.0],
        ],
        np.float32,
    )
    cost_rank = jnp.asarray([0.0, 1.0, 2.0, 3.0, 4.0])
    alive = np.asarray(P.survivors(jnp.asarray(dist), cost_rank, 1, 2, 1))
    assert alive.tolist() == [True, True, True, False, True]
    alive = np.asarray(P.survivors(jnp.asarray(dist), cost_rank, 2, 2, 1))
    assert not alive[3] and alive.sum() == 3 and alive[0]  # the best stays


def test_hgs_solve_feasible_deterministic_and_improving(u14):
    """search="hgs": a valid solution within the bounds, the same for the same seed, its history
    never rising and its answer no worse than the colony's (one run at λ = 0, shared depot; a
    batch of one runs unbatched, which keeps the compilation short)."""
    prob = sj.Problem.balanced(u14, 3, depots=0)
    kw = dict(lam=0.0, seed=1, n_ants=4, n_iters=2, ils_steps=4, search="hgs", pop_size=4, children=2)
    a = sj.solve(prob, "sine+", **kw)
    b = sj.solve(prob, "sine+", **kw)
    sj.evaluate(prob, a.routes, lam=0.0)  # raises when infeasible
    assert all(np.array_equal(p, q) for p, q in zip(a.routes, b.routes))
    h = a.history["pop_best"]
    assert len(h) == 4 and np.all(np.diff(h) <= 1e-4)
    assert a.objective <= a.history["best"][-1] * (1 + 1e-4)


def test_search_option_is_checked(u14):
    prob = sj.Problem(u14, 2)
    with pytest.raises(ValueError, match="search"):
        sj.solve(prob, "sine+", n_iters=1, search="lkh")


def test_split_tables_past_the_memory_limit_are_refused(u14, monkeypatch):
    """A population whose Split tables would pass SPLIT_BYTES_MAX is refused up front with a
    ValueError naming the option (here the limit is lowered to a few bytes)."""
    from sine_jax.algorithms import plus_phases

    monkeypatch.setattr(plus_phases, "SPLIT_BYTES_MAX", 64)
    prob = sj.Problem(u14, 2)
    with pytest.raises(ValueError, match="search: 'hgs' needs about"):
        sj.solve(prob, "sine+", n_iters=1, search="hgs")


@pytest.mark.slow
def test_hgs_same_result_alone_and_in_a_batch_over_seeds_and_lambda(u14):
    """The population search gives a (seed, λ) the same routes alone and inside a batch over
    seeds × λ (the batch is a vmap of the same program)."""
    prob = sj.Problem.balanced(u14, 3, depots=0)
    kw = dict(n_ants=4, n_iters=2, ils_steps=3, search="hgs", pop_size=4, children=2)
    alone = sj.solve(prob, "sine+", seed=3, lam=1.0, **kw)
    batch = sj.solve_batch(prob, "sine+", seeds=[5, 3], lams=[0.0, 1.0], **kw)
    mine = [r for r in batch if r.seed == 3 and r.params["lam"] == 1.0]
    assert len(batch) == 4 and len(mine) == 1
    assert [r.tolist() for r in mine[0].routes] == [r.tolist() for r in alone.routes]
    assert mine[0].objective == pytest.approx(alone.objective, rel=1e-12)
