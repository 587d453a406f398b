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
