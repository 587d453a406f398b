"""Device local search: feasibility, bounds, monotone objective, all three route shapes."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sine_jax as sj
from sine_jax.local_search import build_ls_arrays, from_ls, local_search, route_lengths, to_ls


def _random_solution(prob, rng):
    t = prob.targets.copy()
    rng.shuffle(t)
    _lo, _hi = prob.bounds
    sizes = np.full(prob.n_robots, len(t) // prob.n_robots)
    sizes[: len(t) - sizes.sum()] += 1
    return np.split(t, np.cumsum(sizes)[:-1])


@pytest.mark.parametrize("depots", [None, 0, (0, 1, 2)])
def test_ls_improves_and_stays_feasible(depots):
    """LS from random solutions gives feasible ones with a lower J for λ ∈ {0, 0.5, 1}."""
    rng = np.random.default_rng(0)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (40, 2)), name="u40")
    prob = sj.Problem.balanced(inst, 3, depots=depots)
    A = build_ls_arrays(prob, 8)
    run = jax.jit(lambda R, c, lam: local_search(R, c, A, lam, prob.mode != "free", True, 500))
    for lam in (0.0, 0.5, 1.0):
        routes = _random_solution(prob, rng)
        ev0 = sj.evaluate(prob, routes, lam=lam)
        R, c = to_ls(prob, routes)
        s = run(jnp.asarray(R), jnp.asarray(c), jnp.float32(lam))
        out = from_ls(prob, s.routes, s.cnt)
        ev = sj.evaluate(prob, out, lam=lam)  # validates partition and bounds
        assert ev.objective < 0.7 * ev0.objective
        dl = np.sort(np.asarray(route_lengths(A.D, s.routes, s.cnt)))
        np.testing.assert_allclose(dl, np.sort(ev.lengths), rtol=1e-4)


def test_ls_intra_keeps_allocation():
    """With inter=False every robot keeps exactly its targets."""
    rng = np.random.default_rng(1)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (30, 2)), name="u30")
    prob = sj.Problem(inst, 2, depots=0)
    routes = _random_solution(prob, rng)
    A = build_ls_arrays(prob, 6)
    R, c = to_ls(prob, routes)
    s = local_search(jnp.asarray(R), jnp.asarray(c), A, 1.0, True, inter=False, max_moves=300)
    out = from_ls(prob, s.routes, s.cnt)
    assert [sorted(r.tolist()) for r in out] == [sorted(r.tolist()) for r in routes]
    assert sj.evaluate(prob, out).total < sj.evaluate(prob, routes).total


def test_ls_two_opt_local_optimum_on_square():
    """A crossed tour of a square is uncrossed into the perimeter by 2-opt."""
    xy = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], float)
    prob = sj.Problem(sj.Instance.from_coords(xy, name="sq"), 1)
    A = build_ls_arrays(prob, 3)
    R, c = to_ls(prob, [np.array([0, 1, 2, 3])])  # 0-1-2-3 crosses
    s = local_search(jnp.asarray(R), jnp.asarray(c), A, 1.0, False, inter=True, max_moves=10)
    assert sj.evaluate(prob, from_ls(prob, s.routes, s.cnt)).total == pytest.approx(4.0)


@pytest.mark.parametrize("active", [0, 2])
def test_min_max_ls_also_shortens_a_route_that_is_not_the_longest(active):
    """At λ = 0 the tie-break on the total counts for small gains too: a bow-tie of side 1 on a
    short route (gain 0.83 against a max of about 6 200, far below 1 % of J) is uncrossed, and
    the longest route is left at its optimum."""
    ring = [(1000 * np.cos(t), 1000 * np.sin(t)) for t in np.linspace(0, 2 * np.pi, 13)[:-1]]
    bow = [(5000, 5000), (5001, 5001), (5001, 5000), (5000, 5001)]
    inst = sj.Instance.from_coords(np.array(ring + bow), name="ring-bow")
    prob = sj.Problem(inst, 2, min_targets=4, max_targets=12)
    A = build_ls_arrays(prob, 6)
    R, c = (jnp.asarray(x) for x in to_ls(prob, [np.arange(12), np.arange(12, 16)]))
    before = np.asarray(route_lengths(A.D, R, c))
    out = local_search(R, c, A, 0.0, False, inter=False, max_moves=20, active=active)
    after = np.asarray(route_lengths(A.D, out.routes, out.cnt))
    assert before[1] == pytest.approx(2 + 2 * np.sqrt(2), rel=1e-5)
    assert after[1] == pytest.approx(4.0, rel=1e-5) and after[0] == pytest.approx(before[0], rel=1e-6)


def test_ls_respects_tight_bounds():
    """Per-robot bounds (here [5, 7]) hold after inter-robot moves."""
    rng = np.random.default_rng(2)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (18, 2)), name="u18")
    prob = sj.Problem(inst, 3, min_targets=5, max_targets=7)
    routes = _random_solution(prob, rng)
    A = build_ls_arrays(prob, 8)
    R, c = to_ls(prob, routes)
    s = local_search(jnp.asarray(R), jnp.asarray(c), A, 1.0, False, inter=True, max_moves=300)
    out = from_ls(prob, s.routes, s.cnt)
    sj.evaluate(prob, out)
    assert all(5 <= len(r) <= 7 for r in out)


@pytest.mark.parametrize("depots", [None, 0, (0, 1, 2)])
def test_predicted_gain_equals_actual_change(depots):
    """Every best move's predicted score change equals the change after applying it, for every
    move family (2-opt, relocate, swap, Or-opt, 2-opt*) — checked move by move from random
    solutions."""
    from sine_jax.local_search.core import best_move, score
    from sine_jax.local_search.moves import apply_move as _apply

    rng = np.random.default_rng(5)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (36, 2)), name="u36")
    prob = sj.Problem(inst, 3, depots=depots, min_targets=8, max_targets=14)
    A = build_ls_arrays(prob, 6)
    has_depot = prob.mode != "free"
    bm = jax.jit(lambda R, c, lam: best_move(R, c, A, lam, has_depot, True))
    ap = jax.jit(lambda R, c, mv: _apply(R, c, *mv))
    kinds = set()
    for lam in (0.0, 1.0):
        R, c = (jnp.asarray(x) for x in to_ls(prob, _random_solution(prob, rng)))
        for _ in range(60):
            gain, cur, mv, _, _ = bm(R, c, jnp.float32(lam))
            if float(gain) >= 0:
                break
            R2, c2 = ap(R, c, mv)
            new = float(score(route_lengths(A.D, R2, c2), lam))
            assert new - float(cur) == pytest.approx(float(gain), rel=1e-3, abs=1e-3), [int(x) for x in mv]
            sj.evaluate(prob, from_ls(prob, R2, c2))  # feasible, bounds kept
            kinds.add((int(mv[0]), int(mv[7]), int(mv[8])))
            R, c = R2, c2
    assert any(k[0] == 4 for k in kinds), kinds  # Or-opt was taken
    if depots is not None:
        assert any(k[0] == 5 for k in kinds), kinds  # 2-opt* was taken


@pytest.mark.parametrize("depots", [None, 0])
def test_topology_of_the_two_changed_routes_is_the_whole(depots):
    """After every move of a descent, the topology and lengths recomputed for the move's two
    routes only (what the don't-look search keeps) equal those of all routes."""
    from sine_jax.local_search.core import best_move, topology, topology_rows
    from sine_jax.local_search.moves import apply_move as _apply

    rng = np.random.default_rng(11)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (40, 2)), name="u40")
    prob = sj.Problem(inst, 4, depots=depots, min_targets=5, max_targets=14)
    A = build_ls_arrays(prob, 6)
    N = A.cand.shape[0]
    has_depot = prob.mode != "free"
    bm = jax.jit(lambda R, c: best_move(R, c, A, 1.0, has_depot, True))
    ap = jax.jit(lambda R, c, mv: _apply(R, c, *mv))
    R, c = (jnp.asarray(x) for x in to_ls(prob, _random_solution(prob, rng)))
    topo, lengths = topology(R, c, N), route_lengths(A.D, R, c)
    for _ in range(40):
        gain, _, mv, _, _ = bm(R, c)
        if float(gain) >= 0:
            break
        R, c = ap(R, c, mv)
        two = jnp.stack([mv[1], mv[2]]).astype(jnp.int32)
        topo = topology_rows(topo, R, c, two, N)
        lengths = lengths.at[two].set(route_lengths(A.D, R[two], c[two]))
        for got, want in zip(topo, topology(R, c, N)):
            np.testing.assert_array_equal(np.asarray(got), np.asarray(want))
        np.testing.assert_allclose(np.asarray(lengths), np.asarray(route_lengths(A.D, R, c)), rtol=1e-6)


def test_move_segment_matches_reference():
    """Or-opt's array surgery against a list reference: intra/inter, forward/reversed."""
    from sine_jax.local_search.moves import move_segment as _move_segment

    rng = np.random.default_rng(0)
    L = 12
    for _ in range(200):
        n0, n1 = rng.integers(4, 10), rng.integers(1, 8)
        nodes = rng.permutation(40)
        r0, r1 = list(nodes[:n0]), list(nodes[n0 : n0 + n1])
        seg = int(rng.integers(2, 4))
        i = int(rng.integers(0, n0 - seg + 1))
        inter = bool(rng.integers(2))
        rev = int(rng.integers(2))
        block = r0[i : i + seg]
        rest = r0[:i] + r0[i + seg :]
        if inter:
            if n1 + seg > L:
                continue
            j = int(rng.integers(0, n1))
            anchor = r1[j]
        else:
            if not rest:
                continue
            anchor = rest[int(rng.integers(0, len(rest)))]
            j = r0.index(anchor)
        ins = block[::-1] if rev else block
        ref0, ref1 = list(rest), list(r1)
        tgt = ref1 if inter else ref0
        k = tgt.index(anchor)
        tgt[k + 1 : k + 1] = ins
        routes = np.full((2, L), -1)
        routes[0, :n0], routes[1, :n1] = r0, r1
        cnt = np.array([n0, n1])
        out, oc = _move_segment(jnp.asarray(routes), jnp.asarray(cnt), 0, 1 if inter else 0, i, j, seg, rev)
        out, oc = np.asarray(out), np.asarray(oc)
        assert out[0, : oc[0]].tolist() == ref0 and out[1, : oc[1]].tolist() == ref1
        assert np.all(out[0, oc[0] :] == -1) and np.all(out[1, oc[1] :] == -1)


@pytest.mark.parametrize("depots", [None, 0, (0, 1, 2)])
def test_soft_bounds_predicted_gain_counts_the_penalty(depots):
    """With soft upper bounds every best move's predicted change equals the change of
    score + weight · (targets over the bounds) after applying it; routes may grow past ``hi``
    (at a price) but never past the row's width, and never below ``lo``."""
    from sine_jax.local_search.core import best_move, score, size_excess
    from sine_jax.local_search.moves import apply_move as _apply

    rng = np.random.default_rng(11)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (36, 2)), name="u36")
    prob = sj.Problem(inst, 3, depots=depots, min_targets=8, max_targets=12)
    has_depot = prob.mode != "free"
    width = 14 + int(has_depot)  # room for two targets over the bound
    for w in (1.0, 40.0):
        A = build_ls_arrays(prob, 6)._replace(size_weight=jnp.float32(w))
        bm = jax.jit(lambda R, c, lam, A=A: best_move(R, c, A, lam, has_depot, True))
        ap = jax.jit(lambda R, c, mv: _apply(R, c, *mv))

        def potential(R, c, lam, A=A, w=w):
            return float(score(route_lengths(A.D, R, c), lam)) + w * float(size_excess(c, A, has_depot))

        over = 0
        for lam in (0.0, 1.0):
            R, c = (jnp.asarray(x) for x in to_ls(prob, _random_solution(prob, rng), width=width))
            for _ in range(60):
                gain, _cur, mv, _, _ = bm(R, c, jnp.float32(lam))
                if float(gain) >= 0:
                    break
                before = potential(R, c, lam)
                R, c = ap(R, c, mv)
                assert potential(R, c, lam) - before == pytest.approx(float(gain), rel=1e-3, abs=1e-3)
                n_t = np.asarray(c) - int(has_depot)
                assert n_t.min() >= 8 and n_t.max() <= width - int(has_depot)
                over = max(over, int(n_t.max()) - 12)
        if w == 1.0:
            assert over > 0  # a cheap penalty lets routes overfill


@pytest.mark.parametrize("lam", [0.0, 1.0])
def test_dont_look_bits_with_a_sweep_end_in_a_full_local_optimum(lam):
    """The active-node search (don't-look bits, 8 nodes a trip) with its final sweep ends where
    a scan of every node finds no improving move, and lowers J like the full search."""
    from sine_jax.local_search.core import EPS, best_move

    rng = np.random.default_rng(4)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (60, 2)), name="u60")
    prob = sj.Problem(inst, 3, depots=0, min_targets=10, max_targets=30)
    A = build_ls_arrays(prob, 8)
    R, c = (jnp.asarray(x) for x in to_ls(prob, _random_solution(prob, rng)))
    full = local_search(R, c, A, lam, True, inter=True, max_moves=2000)
    act = local_search(R, c, A, lam, True, inter=True, max_moves=2000, active=8)
    gain, cur, _mv, _, bar = best_move(act.routes, act.cnt, A, jnp.float32(lam), True, True)
    assert float(gain) >= float(bar) and -EPS * abs(float(cur)) <= float(bar) < 0
    j0 = sj.evaluate(prob, from_ls(prob, R, c), lam=lam).objective
    j_full = sj.evaluate(prob, from_ls(prob, full.routes, full.cnt), lam=lam).objective
    j_act = sj.evaluate(prob, from_ls(prob, act.routes, act.cnt), lam=lam).objective
    assert j_act < 0.8 * j0 and j_act < 1.1 * j_full
    # no node marked: nothing changed, nothing to do
    none = local_search(R, c, A, lam, True, max_moves=50, active=8, dirty=jnp.zeros(A.cand.shape[0], bool))
    assert int(none.moves) == 0 and np.array_equal(np.asarray(none.routes), np.asarray(R))


@pytest.mark.parametrize("lam", [0.0, 1.0])
def test_ils_record_to_record_travel(lam):
    """ILS rounds with ``accept`` kick the latest result within that share above the best:
    the current solution wanders (it differs from the best in some rounds) but never leaves
    the band, the best never worsens and is what its routes measure; with ``accept = 0`` the
    current solution is the best in every round."""
    from sine_jax.local_search.core import rank
    from sine_jax.local_search.ils import ILSOptions, ILSState, ils_chunk

    rng = np.random.default_rng(5)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (40, 2)), name="u40")
    prob = sj.Problem(inst, 3, depots=0, min_targets=5, max_targets=20)
    A = build_ls_arrays(prob, 8)
    R, c = (jnp.asarray(x) for x in to_ls(prob, _random_solution(prob, rng)))
    ex, sc = rank(route_lengths(A.D, R, c), A, lam)
    for acc in (0.0, 0.05):
        st = ILSState(R, c, R, c, sc, ex, jnp.int32(0), jax.random.key(0), jnp.float32(1.0), jnp.float32(1.0))
        opt = ILSOptions(moves=200, accept=acc)
        chunk = jax.jit(lambda s, opt=opt: ils_chunk(s, A, lam, jnp.int32(10**6), True, opt, 1)[0])
        best, apart = float(sc), 0
        for _ in range(40):
            st = chunk(st)
            b = float(st.best_score)
            assert b <= best * (1 + 1e-6)
            best = b
            _, cur = rank(route_lengths(A.D, st.routes, st.cnt), A, lam)
            assert float(cur) <= b * (1 + acc) * (1 + 1e-5)
            _, mb = rank(route_lengths(A.D, st.best_routes, st.best_cnt), A, lam)
            assert float(mb) == pytest.approx(b, rel=1e-5)
            apart += int(not np.array_equal(np.asarray(st.routes), np.asarray(st.best_routes)))
        sj.evaluate(prob, from_ls(prob, st.best_routes, st.best_cnt), lam=lam)  # within the bounds
        assert (apart > 0) == (acc > 0)


def test_exchange_segments_by_hand():
    """The four pure 3-opt reconnections of ``A B C D`` with ``B = 1..2``, ``C = 3..5``."""
    from sine_jax.local_search.moves import exchange_segments

    row = jnp.arange(8)
    got = [np.asarray(exchange_segments(row, 0, 2, 5, v)).tolist() for v in range(4)]
    assert got == [
        [0, 3, 4, 5, 1, 2, 6, 7],  # A C B D
        [0, 3, 4, 5, 2, 1, 6, 7],  # A C B' D
        [0, 5, 4, 3, 1, 2, 6, 7],  # A C' B D
        [0, 2, 1, 5, 4, 3, 6, 7],  # A B' C' D
    ]


@pytest.mark.parametrize("depots", [None, 0])
def test_or3_predicted_gain_equals_actual_change(depots):
    """The best 3-opt move's predicted score change equals the change after applying it, for
    all four reconnections (symmetric distances), at λ = 0 and 1; it keeps every route's
    targets and the depot copies at slot 0; and the LS with ``or3`` ends where no such move
    improves and no worse than without it on most starts."""
    from sine_jax.local_search.core import or3_move, score, topology
    from sine_jax.local_search.moves import apply_move as _apply

    rng = np.random.default_rng(7)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (50, 2)), name="u50")
    prob = sj.Problem.balanced(inst, 2, depots=depots)
    A = build_ls_arrays(prob, 8)
    has_depot = prob.mode != "free"
    N = A.cand.shape[0]

    def best(R, c, lam):
        return or3_move(A, lam, topology(R, c, N), route_lengths(A.D, R, c))

    bm = jax.jit(best)
    ap = jax.jit(lambda R, c, mv: _apply(R, c, *mv))
    run = jax.jit(
        lambda R, c, lam, o3: local_search(R, c, A, lam, has_depot, True, 2000, or3=o3), static_argnums=3
    )
    variants, not_worse, trials = set(), 0, 0
    for lam in (0.0, 1.0):
        for _ in range(8):
            R, c = (jnp.asarray(x) for x in to_ls(prob, _random_solution(prob, rng)))
            lam32 = jnp.float32(lam)
            gain, mv, bar = bm(R, c, lam32)
            assert float(gain) < float(bar) < 0  # a random start always has one
            R2, c2 = ap(R, c, mv)
            change = float(score(route_lengths(A.D, R2, c2), lam) - score(route_lengths(A.D, R, c), lam))
            assert change == pytest.approx(float(gain), rel=1e-3, abs=1e-3), [int(x) for x in mv]
            assert [sorted(np.asarray(r).tolist()) for r in R2] == [sorted(np.asarray(r).tolist()) for r in R]
            if has_depot:
                np.testing.assert_array_equal(np.asarray(R2[:, 0]), np.asarray(R[:, 0]))
            variants.add(int(mv[6]))
            plain, vnd = run(R, c, lam32, False), run(R, c, lam32, True)
            g3, _, b3 = bm(vnd.routes, vnd.cnt, lam32)
            assert float(g3) >= float(b3)  # a local optimum of the 3-opt moves too
            ev = sj.evaluate(prob, from_ls(prob, vnd.routes, vnd.cnt), lam=lam)  # feasible
            trials += 1
            not_worse += (
                ev.objective
                <= sj.evaluate(prob, from_ls(prob, plain.routes, plain.cnt), lam=lam).objective + 1e-6
            )
    assert variants == {0, 1, 2, 3}
    assert not_worse >= 0.75 * trials
