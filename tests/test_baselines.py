"""Pieces of the baselines: update rules, ACS local update, schedules, GA / SA operators."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import unbatched

import sine_jax as sj
from sine_jax.colony.construct_acs import _local_update
from sine_jax.colony.types import Params, as_params
from sine_jax.layout import prepare
from sine_jax.local_search import moves as TM
from sine_jax.pheromone import baselines as B
from sine_jax.pheromone.base import Batch
from sine_jax.popsearch import moves as M


@pytest.fixture(scope="module")
def prep():
    """A prepared 12-target, 2-robot free-cycle problem (two blocks of 6)."""
    xy = np.random.default_rng(2).uniform(0, 10, (12, 2))
    return prepare(sj.Problem.balanced(sj.Instance.from_coords(xy, name="u12"), 2), n_ants=4)


def _batch(tours, lengths, it=0, n=10):
    _A, _m, _W = tours.shape
    obj = lengths.sum(-1)
    i = int(np.argmin(obj))
    return Batch(
        tours, lengths, obj, tours[i], lengths[i], obj[i], jnp.bool_(True), jnp.int32(it), jnp.int32(n)
    )


def _tours(prep, key, A=4):
    W = prep.cfg.width
    g = M.random_genomes(jax.random.key(key), prep.arrays.size, A, W)
    t = M.genomes_to_tours(g, prep.arrays.size, False)
    from sine_jax.objectives import tour_lengths

    return t, tour_lengths(t, prep.arrays)


def test_sparse_deposit_equals_dense(prep):
    """``add_edges`` (scatter into τ) and ``edge_deposit`` (the Δ alone) equal a per-edge numpy
    loop over the closed tours, with a per-edge factor, on constructed tours with padding; a
    2-target tour deposits twice."""
    from sine_jax.pheromone.base import add_edges, edge_deposit

    t, L = _tours(prep, 3)
    m, W = prep.cfg.n_robots, prep.cfg.width
    tau = jax.random.uniform(jax.random.key(0), (m, W, W)) + 1.0
    w = 1.0 / L
    f = 1.0 + 2.5 * prep.arrays.backbone
    ref = np.zeros((m, W, W))
    tn, wn = np.asarray(t), np.asarray(w, np.float64)
    for a in range(tn.shape[0]):
        for k in range(m):
            seq = tn[a, k][tn[a, k] >= 0]
            for u, v in zip(seq, np.roll(seq, -1)):
                if u != v:
                    ref[k, u, v] += wn[a, k]
                    ref[k, v, u] += wn[a, k]
    np.testing.assert_allclose(edge_deposit(t, w, W), ref, rtol=1e-6)
    np.testing.assert_allclose(add_edges(tau, t, w, f), np.asarray(tau) + ref * np.asarray(f), rtol=1e-6)
    np.testing.assert_allclose(add_edges(tau, t, w), np.asarray(tau) + ref, rtol=1e-6)
    two = jnp.array([[[0, 1] + [-1] * (W - 2)]], jnp.int32)
    d = add_edges(jnp.zeros((1, W, W)), two, jnp.ones((1, 1)))
    assert float(d[0, 0, 1]) == 2.0 and float(d[0, 1, 0]) == 2.0 and float(d.sum()) == 4.0


def test_acs_local_update_closed_form():
    """c ants on one edge in a step equal c sequential applications of τ ← (1−ξ)τ + ξτ0."""
    tau = jnp.full((1, 4, 4), 2.0)
    tau0, xi = jnp.array([0.5]), 0.3
    robot = jnp.zeros(3, jnp.int32)
    u, v = jnp.array([0, 1, 2]), jnp.array([1, 0, 3])  # two ants on edge {0,1}, one on {2,3}
    out = _local_update(tau, robot, u, v, jnp.ones(3, bool), tau0, xi)
    seq = 2.0
    for _ in range(2):
        seq = (1 - xi) * seq + xi * 0.5
    assert float(out[0, 0, 1]) == pytest.approx(seq) and float(out[0, 1, 0]) == pytest.approx(seq)
    assert float(out[0, 2, 3]) == pytest.approx((1 - xi) * 2.0 + xi * 0.5)
    assert float(out[0, 0, 2]) == 2.0


def test_rank_deposit_weights(prep):
    """AS_rank deposits (w−r)/L on the r-th best tour per robot and w/L_bs on the best-so-far."""
    tours, lengths = _tours(prep, 0)
    p = as_params(Params(n_rank=3.0, Q=1.0))
    rule = B.rank_deposit()
    tau = jnp.zeros((2, prep.cfg.width, prep.cfg.width))
    out, _bs = rule.update(tau, rule.init(tau, prep.arrays, p), _batch(tours, lengths), prep.arrays, p)
    want = np.zeros_like(np.asarray(out))
    for k in range(2):
        order = np.argsort(np.asarray(lengths[:, k]), kind="stable")
        for r, a in enumerate(order[:2]):
            want[k] += np.asarray(
                B.deposit(tours[a], jnp.where(jnp.arange(2) == k, (2 - r) / lengths[a], 0.0), prep.cfg.width)
            )[k]
        best = order[0]
        want[k] += np.asarray(
            B.deposit(tours[best], jnp.where(jnp.arange(2) == k, 3.0 / lengths[best], 0.0), prep.cfg.width)
        )[k]
    np.testing.assert_allclose(np.asarray(out), want, rtol=1e-5)


def test_mmas_bounds_formula(prep):
    """τ_max = Q/(ρ L_bs) and τ_min = τ_max (1 − p^(1/n)) / ((n/2 − 1) p^(1/n))."""
    p = as_params(Params(rho=0.1, p_best=0.05))
    tmax, tmin = B.mmas_bounds(jnp.array([10.0, 20.0]), prep.arrays, p)
    n = 6
    pd = 0.05 ** (1 / n)
    np.testing.assert_allclose(np.asarray(tmax), [1.0, 0.5], rtol=1e-6)
    np.testing.assert_allclose(
        np.asarray(tmin), np.array([1.0, 0.5]) * (1 - pd) / ((n / 2 - 1) * pd), rtol=1e-5
    )


def test_mmas_keeps_trails_in_bounds():
    """After MMAS iterations every real trail lies in [τ_min, τ_max] of its robot's best-so-far."""
    xy = np.random.default_rng(4).uniform(0, 100, (20, 2))
    prob = sj.Problem.balanced(sj.Instance.from_coords(xy, name="u20"), 2)
    _init, _chunk = unbatched()
    pr = prepare(prob, n_ants=6, chunk=15)
    spec = sj.ALGORITHMS["mmas"].engine
    p = as_params(Params(**sj.ALGORITHMS["mmas"].defaults))
    s, _ = _chunk(
        _init(jax.random.key(0), pr.arrays, p, pr.cfg, spec), pr.arrays, p, jnp.int32(15), pr.cfg, spec
    )
    st = s.rule_state[-1]
    tmax, tmin = B.mmas_bounds(st.best.lengths, pr.arrays, p)
    real = np.asarray(B.real_edges(pr.arrays))
    tau = np.asarray(s.tau)
    lo, hi = np.asarray(tmin)[:, None, None], np.asarray(tmax)[:, None, None]
    assert np.all((tau >= lo * (1 - 1e-5)) | ~real) and np.all((tau <= hi * (1 + 1e-5)) | ~real)


def test_entropy_and_schedule(prep):
    """A flat τ has entropy 1; IE-ACO's schedule runs ε 0.9→0.1, α 1→2, β 3→1 and ρ from H̄."""
    tau = jnp.ones((2, prep.cfg.width, prep.cfg.width))
    assert float(B.row_entropy(tau, prep.arrays)) == pytest.approx(1.0, abs=1e-5)
    p = as_params(Params(**sj.ALGORITHMS["ie-aco"].defaults))

    class S:
        pass

    st = S()
    st.tau = tau
    for it, (q0, a, b) in [(0, (0.1, 1.0, 3.0)), (9, (0.9, 2.0, 1.0))]:
        st.iteration = jnp.int32(it)
        q = B.schedule_ieaco(p, st, prep.arrays, jnp.int32(10))
        assert (float(q.q0), float(q.alpha), float(q.beta)) == pytest.approx((q0, a, b))
        assert float(q.rho) == pytest.approx(0.2)


def test_dl_aco_colonies_merge_in_layer_two():
    """DL-ACO keeps one τ per colony in layer 1; from T/2 on the colonies share one τ."""
    xy = np.random.default_rng(5).uniform(0, 100, (16, 2))
    prob = sj.Problem.balanced(sj.Instance.from_coords(xy, name="u16"), 2)
    _init, _chunk = unbatched()
    pr = prepare(prob, n_ants=6, chunk=4)
    spec = sj.ALGORITHMS["dl-aco"].engine
    p = as_params(Params(**sj.ALGORITHMS["dl-aco"].defaults))
    s = _init(jax.random.key(0), pr.arrays, p, pr.cfg, spec)
    assert s.tau.shape == (2, 2, pr.cfg.width, pr.cfg.width)
    s, _ = _chunk(s, pr.arrays, p, jnp.int32(10), pr.cfg, spec)  # t = 0..3: layer 1 (T/2 = 5)
    assert not np.allclose(np.asarray(s.tau[0]), np.asarray(s.tau[1]))
    s, _ = _chunk(s, pr.arrays, p, jnp.int32(10), pr.cfg, spec)  # t = 4 merges, 5..7: layer 2
    np.testing.assert_array_equal(np.asarray(s.tau[0]), np.asarray(s.tau[1]))


def test_ox1_textbook_example():
    """OX1 of 123|4567|89 and 452|1876|93 gives 218|4567|93 (Davis 1985, 1-based)."""
    p1 = jnp.arange(9)
    p2 = jnp.array([4, 5, 2, 1, 8, 7, 6, 9, 3]) - 1
    np.testing.assert_array_equal(np.asarray(M.ox1_segment(p1, p2, 9, 3, 7)) + 1, [2, 1, 8, 4, 5, 6, 7, 9, 3])


def test_genetic_operators_keep_permutations():
    """OX1 and inversion on padded genomes give permutations of 0..s−1 with padding untouched."""
    S = 9
    for t in range(50):
        s = 1 + t % S
        g = M.random_genomes(jax.random.key(t), jnp.array([s]), 2, S)
        for child in (
            M.ox1(jax.random.key(100 + t), g[0, 0], g[1, 0], s),
            M.inversion(jax.random.key(t), g[0, 0], s),
        ):
            c = np.asarray(child)
            assert sorted(c[:s].tolist()) == list(range(s)) and c[s:].tolist() == list(range(s, S))


def _len(d, t):
    t = [x for x in t if x >= 0]
    return sum(d[t[i], t[(i + 1) % len(t)]] for i in range(len(t)))


def test_move_deltas_match_lengths():
    """2-opt and relocate Δ equal the recomputed length change; position 0 never moves."""
    rng = np.random.default_rng(0)
    W = 10
    xy = rng.uniform(0, 10, (W, 2))
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1)).astype(np.float32)
    dj = jnp.asarray(d)

    def dist(a, b):
        return dj[a, b]

    for _ in range(100):
        L = int(rng.integers(3, W + 1))
        t = np.full(W, -1)
        t[:L] = rng.permutation(W)[:L]
        tj = jnp.asarray(t, jnp.int32)
        i, j = sorted(rng.choice(np.arange(1, L), 2, replace=False))
        nt = np.asarray(TM.two_opt_apply(tj, i, j))
        assert _len(d, nt) - _len(d, t) == pytest.approx(float(TM.two_opt_delta(tj, dist, i, j, L)), abs=1e-3)
        i = int(rng.integers(1, L))
        j = int(rng.choice([x for x in range(L) if x not in (i - 1, i)]))
        nt = np.asarray(TM.relocate_apply(tj, i, j))
        assert nt[0] == t[0] and sorted(nt[:L].tolist()) == sorted(t[:L].tolist())
        assert _len(d, nt) - _len(d, t) == pytest.approx(
            float(TM.relocate_delta(tj, dist, i, j, L)), abs=1e-3
        )


def test_two_opt_descent_reaches_local_optimum():
    """Best-improvement 2-opt never lengthens a tour and leaves no improving 2-opt move."""
    rng = np.random.default_rng(1)
    W = 12
    xy = rng.uniform(0, 10, (W, 2))
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1)).astype(np.float32)
    t = jnp.asarray(rng.permutation(W), jnp.int32)
    o = np.asarray(TM.two_opt_descent(t, jnp.asarray(d), 200))
    assert o[0] == int(t[0]) and sorted(o.tolist()) == list(range(W))
    assert _len(d, o) <= _len(d, np.asarray(t)) + 1e-4
    for i in range(1, W - 1):
        for j in range(i + 1, W):
            assert float(TM.two_opt_delta(jnp.asarray(o), lambda a, b: jnp.asarray(d)[a, b], i, j, W)) > -1e-3
