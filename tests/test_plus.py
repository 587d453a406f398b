"""sine+: feasibility on every route shape, determinism, λ moves the allocation."""

import numpy as np
import pytest

import sine_jax as sj


@pytest.fixture(scope="module")
def u30():
    rng = np.random.default_rng(11)
    return sj.Instance.from_coords(rng.uniform(0, 100, (30, 2)), name="u30")


@pytest.mark.parametrize("depots", [None, 0, (0, 1, 2)])
def test_plus_feasible_and_better_than_seed(u30, depots):
    """Every sine+ result is feasible within the bounds and no worse than the colony phase."""
    prob = sj.Problem.balanced(u30, 3, depots=depots)
    res = sj.solve_batch(prob, "sine+", seeds=[0, 1], lams=[0.0, 1.0], n_ants=8, n_iters=5, ils_steps=10)
    assert len(res) == 4
    for r in res:
        ev = sj.evaluate(prob, r.routes, lam=r.params["lam"])  # raises when infeasible
        assert ev.objective == pytest.approx(r.objective)
        assert r.objective <= r.history["best"][-1] * (1 + 1e-4)
        assert np.all(np.diff(r.history["ils_best"]) <= 1e-4)


def test_plus_deterministic_and_lambda_matters(u30):
    """Same seed ⇒ same routes; λ = 0 gives a max no larger than λ = 1, and vice versa for the total."""
    prob = sj.Problem.balanced(u30, 3, depots=0)  # same shapes as above: no new compile
    kw = dict(seeds=[3], lams=[0.0, 1.0], n_ants=8, n_iters=5, ils_steps=10)
    a = sj.solve_batch(prob, "sine+", **kw)
    b = sj.solve_batch(prob, "sine+", **kw)
    for x, y in zip(a, b):
        assert all(np.array_equal(p, q) for p, q in zip(x.routes, y.routes))
    lam0, lam1 = a
    assert lam0.max <= lam1.max + 1e-9
    assert lam1.total <= lam0.total + 1e-9


def test_plus_bad_option(u30):
    """Unknown or invalid sine+ options raise a ValueError naming them."""
    prob = sj.Problem.balanced(u30, 2)
    with pytest.raises(ValueError, match="ils_steps"):
        sj.solve(prob, "sine+", n_iters=2, ils_steps=0)


def test_cross_kick_keeps_sizes_and_targets():
    """The cross-exchange kick permutes targets between robots without changing any robot's
    size (so it works under lo = hi), keeps depot slots, and is a no-op for one robot."""
    import jax
    import jax.numpy as jnp

    from sine_jax.local_search import build_ls_arrays, to_ls
    from sine_jax.local_search.perturb import cross_kick as _cross_kick

    rng = np.random.default_rng(4)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (41, 2)), name="u41")
    moved = 0
    for depots, m in ((None, 3), (0, 4), (None, 1)):
        prob = sj.Problem.balanced(inst, m, depots=depots)
        A = build_ls_arrays(prob, 6)
        t = prob.targets.copy()
        rng.shuffle(t)
        R, c = (jnp.asarray(x) for x in to_ls(prob, np.array_split(t, m)))
        kick = jax.jit(lambda k, R, c, A=A: _cross_kick(k, R, c, A, 8))
        for s in range(20):
            R2 = np.asarray(kick(jax.random.key(s), R, c))
            R0 = np.asarray(R)
            assert np.array_equal((R2 >= 0).sum(1), np.asarray(c))  # sizes kept
            assert sorted(R2[R2 >= 0].tolist()) == sorted(R0[R0 >= 0].tolist())
            if depots is not None:
                assert np.array_equal(R2[:, 0], R0[:, 0])
            changed = [set(a[a >= 0]) != set(b[b >= 0]) for a, b in zip(R2, R0)]
            moved += sum(changed)
            if m == 1:
                assert np.array_equal(R2, R0)
    assert moved > 0


def test_plus_same_result_alone_and_in_any_batch():
    """sine+ gives a seed the same routes alone and at any position of a batch (the k-means
    partition uses partition_seed, not the batch's first seed)."""
    prob = sj.Problem(sj.generators.uniform(30, seed=4), 3, depots=0)
    kw = dict(n_ants=6, n_iters=6, ils_steps=4, lam=0.3)
    alone = sj.solve(prob, "sine+", seed=3, **kw)
    batch = sj.solve_batch(prob, "sine+", seeds=[5, 3], **kw)
    assert batch[1].seed == 3
    assert [r.tolist() for r in batch[1].routes] == [r.tolist() for r in alone.routes]
    assert batch[1].objective == alone.objective


def test_large_seeds_do_not_alias():
    """Seeds up to 2**63 - 1 are accepted and 2**32 is not seed 0; 2**63 is refused."""
    prob = sj.Problem(sj.generators.uniform(12, seed=1), 2)
    kw = dict(n_ants=4, n_iters=3)
    h0 = sj.solve(prob, "sine", seed=0, **kw).history["mean"]
    h32 = sj.solve(prob, "sine", seed=2**32, **kw).history["mean"]
    assert not np.array_equal(h0, h32)
    batch = sj.solve_batch(prob, "sine", seeds=[2**32, 2**63 - 1], **kw)
    np.testing.assert_array_equal(batch[0].history["mean"], h32)
    assert batch[1].seed == 2**63 - 1
    with pytest.raises(ValueError, match=r"seed: must be an integer in \[0, 2\*\*63\)"):
        sj.solve(prob, "sine", seed=2**63, **kw)


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"Q": 0.0}, "Q: must be finite"),
        ({"tau0": 1e-40}, "tau0: must be finite"),
        ({"kappa": float("nan")}, "kappa: must be finite"),
        ({"seed_weight": -1.0}, "seed_weight: must be finite"),
        ({"patience": 0}, "patience: must be an integer >= 1"),
        ({"alpha": "x"}, "alpha: must be a number"),
    ],
)
def test_parameters_that_would_kill_the_search_are_refused(kw, msg):
    """Q = 0, an underflowing τ0, NaN κ, a negative seed weight, patience 0: a ValueError
    naming the field, before any work."""
    prob = sj.Problem(sj.generators.uniform(12, seed=1), 2)
    with pytest.raises(ValueError, match=msg):
        sj.solve(prob, "sine", n_ants=2, n_iters=2, **kw)


def test_empty_grids_are_refused():
    """solve_batch with lams=[] or a list-valued parameter that is empty: a ValueError."""
    prob = sj.Problem(sj.generators.uniform(12, seed=1), 2)
    for kw, name in (({"lams": []}, "lam"), ({"kappa": []}, "kappa")):
        with pytest.raises(ValueError, match=f"{name}: need at least one value"):
            sj.solve_batch(prob, "sine", n_ants=2, n_iters=2, **kw)


def test_plus_routes_grow_past_the_block_width():
    """Min-max with a shared depot: 8 targets in a tight cluster beside the depot and two far
    targets left and right (100 away). The optimum sends one robot to each far target and
    the third round the cluster: sizes 1, 1, 8, max exactly 200. The colony's blocks hold
    ⌈10/3⌉ = 4 targets; the ILS must not be capped there (no bounds were given)."""
    angles = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    cl = np.array([[0.5 * np.cos(a), 1 + 0.5 * np.sin(a)] for a in angles])
    xy = np.vstack([[0, 0], cl, [100, 0], [-100, 0]])
    prob = sj.Problem(sj.Instance.from_coords(xy, name="cluster-far"), 3, depots=0)
    res = sj.solve(prob, "sine+", lam=0.0, n_ants=10, n_iters=30, ils_steps=50)
    assert sorted(len(r) for r in res.routes) == [1, 1, 8]
    assert res.max == pytest.approx(200.0, abs=1e-9)


def test_default_partition_follows_the_problem():
    """sine+ picks its partition from the problem: split for min-sum where sizes may differ and
    there is at most one depot (λ ≥ 1/(m+1)); k-means for min-max, per-robot depots, balanced
    sizes and a λ sweep across the threshold."""
    from sine_jax.algorithms.sine_plus import choose_partition

    inst = sj.resolve_instance("uniform-13")
    shared, free = sj.Problem(inst, 3, depots=0), sj.Problem(inst, 3)
    assert choose_partition(shared, [1.0]) == "split" == choose_partition(free, [0.25, 0.5])
    assert choose_partition(shared, [0.0]) == "kmeans" == choose_partition(free, [0.2])
    assert choose_partition(shared, [0.0, 1.0]) == "kmeans"
    assert choose_partition(sj.Problem.balanced(inst, 3, depots=0), [1.0]) == "kmeans"
    assert choose_partition(sj.Problem(inst, 3, depots=(0, 1, 2)), [1.0]) == "kmeans"
    # solve and solve_batch use it: partition=None gives the run of the chosen method
    kw = {"n_ants": 4, "n_iters": 2, "ils_steps": 2}
    a = sj.solve(shared, "sine+", lam=1.0, **kw)
    b = sj.solve(shared, "sine+", lam=1.0, partition="split", **kw)
    assert [r.tolist() for r in a.routes] == [r.tolist() for r in b.routes]
    (d,) = sj.solve_batch(shared, "sine+", lams=[1.0], **kw)
    (e,) = sj.solve_batch(shared, "sine+", lams=[1.0], partition="split", **kw)
    assert [r.tolist() for r in d.routes] == [r.tolist() for r in e.routes]


def test_soft_bounds_on_tight_capacities_stay_within_the_bounds():
    """Where an upper bound binds (here 3 robots at a shared depot, ≤ 10 targets each for 29),
    sine+'s ILS overfills routes at a price and repairs them: every seed's answer is within the
    bounds, and the automatic options are chosen from the problem."""
    from sine_jax.algorithms import sine_plus as P

    inst = sj.generators.uniform(30, seed=3)
    prob = sj.Problem(inst, 3, depots=0, min_targets=1, max_targets=10)
    iopt = P.ils_options(prob, P.PlusOptions())
    assert iopt.soft and iopt.active == P.ACTIVE and not iopt.sweep
    assert iopt.accept == P.RECORD_DEVIATION  # record-to-record travel with soft bounds
    assert P.ils_options(prob, P.PlusOptions(), n_nodes=4 * P.ACTIVE).active == 0  # small: full scans
    free = P.ils_options(sj.Problem(inst, 3, depots=0), P.PlusOptions())
    assert not free.soft and free.active == 0 and free.accept == 0  # no bound binds: as before
    paper = P.ils_options(sj.Problem.balanced(inst, 4, depots=0), P.PlusOptions())
    assert not paper.soft and paper.accept == 0  # ⌊n/m⌋..⌈n/m⌉ leaves nothing to overfill into
    # the colony's share of a time limit: a tenth with soft bounds, half elsewhere, or as given
    assert P.colony_share(prob, P.PlusOptions()) == P.SOFT_COLONY_SHARE
    assert P.colony_share(sj.Problem(inst, 3, depots=0), None) == P.COLONY_SHARE
    assert P.colony_share(prob, P.parse_options({"colony_share": 1})) == 1.0
    for seed in range(4):
        r = sj.solve(prob, "sine+", lam=1.0, seed=seed, n_iters=4, ils_steps=40)
        ev = sj.evaluate(prob, r.routes, lam=1.0)  # validates the bounds
        assert max(len(x) for x in r.routes) <= 10
        assert ev.total == pytest.approx(r.total)
    hard = sj.solve(prob, "sine+", lam=1.0, seed=0, n_iters=4, ils_steps=40, soft=False)
    sj.evaluate(prob, hard.routes, lam=1.0)
    with pytest.raises(ValueError, match="soft"):
        sj.solve(prob, "sine+", lam=1.0, n_iters=2, soft="yes")
    with pytest.raises(ValueError, match="accept"):
        sj.solve(prob, "sine+", lam=1.0, n_iters=2, accept=1.5)
    for bad in (0, 1.5, True, "half"):
        with pytest.raises(ValueError, match="colony_share"):
            sj.solve(prob, "sine+", lam=1.0, n_iters=2, colony_share=bad)


def test_colony_share_splits_the_time_limit():
    """``colony_share`` is the colony's part of ``time_limit``: a vanishing share leaves the
    whole budget to the ILS (no colony iteration), the whole of it lets the colony run its
    budget. (A generous limit with bounded phases, so the test does not depend on the
    machine's speed.)"""
    inst = sj.generators.uniform(30, seed=3)
    prob = sj.Problem(inst, 3, depots=0, min_targets=1, max_targets=10)
    kw = dict(lam=1.0, time_limit=120, n_ants=4, n_iters=3, ils_steps=2)
    none = sj.solve(prob, "sine+", colony_share=1e-6, **kw)
    assert none.n_iters == 0 and none.history["phase"].tolist() == ["ils"] * 2
    sj.evaluate(prob, none.routes, lam=1.0)
    whole = sj.solve(prob, "sine+", colony_share=1.0, **kw)
    assert whole.history["phase"].tolist() == ["colony"] * 3 + ["ils"] * 2
    sj.evaluate(prob, whole.routes, lam=1.0)


def test_history_is_one_record_of_the_whole_run(u30):
    """``history["best"]`` runs over the colony's iterations and then the ILS's rounds, with a
    phase name and a wall-clock stamp per entry: it never rises, its stamps never go back,
    and it ends at the result (the ILS's own column and the colony's stay beside it)."""
    prob = sj.Problem.balanced(u30, 3, depots=0)
    r = sj.solve(prob, "sine+", n_ants=8, n_iters=5, ils_steps=10, lam=0.5)
    h = r.history
    assert h["phase"].tolist() == ["colony"] * 5 + ["ils"] * 10
    assert len(h["best"]) == len(h["time"]) == 15 and len(h["mean"]) == 5
    np.testing.assert_array_equal(h["best"][5:], h["ils_best"])
    assert np.all(np.diff(h["best"]) <= 1e-4 * h["best"][0])
    assert np.all(np.diff(h["time"]) >= 0) and h["time"][0] > 0 and h["time"][-1] <= r.runtime
    assert h["best"][-1] == pytest.approx(r.objective, rel=1e-5)


def test_soft_range_keeps_each_run_within_its_eps_and_is_deterministic():
    """``soft_range=True``: the ILS's LS may run past ε inside a round (at an adaptive price,
    then a lexicographic repair), but only solutions within ε are kept, and a seed gives the
    same routes again."""
    prob = sj.Problem(sj.generators.uniform(30, seed=3), 3, depots=0)
    least_max = sj.solve(prob, "sine+", lam=0.0, n_ants=8, n_iters=3, ils_steps=20).max
    eps = 1.05 * least_max
    kw = dict(lam=1.0, eps=eps, n_ants=8, n_iters=3, ils_steps=20, soft_range=True)
    runs = sj.solve_batch(prob, "sine+", seeds=[0, 1], **kw)
    again = sj.solve_batch(prob, "sine+", seeds=[0, 1], **kw)
    for r, s in zip(runs, again):
        assert r.max <= eps * (1 + 1e-6)
        assert all(np.array_equal(a, b) for a, b in zip(r.routes, s.routes))
    with pytest.raises(ValueError, match="soft_range"):
        sj.solve(prob, "sine+", soft_range=1)
