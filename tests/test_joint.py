"""Joint allocation (partition="joint"): exact partitions, bounds, λ changes the allocation."""

import numpy as np
import pytest

import sine_jax as sj
from sine_jax.solver import solve, solve_batch


def _valid(prob, res):
    ev = sj.evaluate(prob, res.routes)  # exact partition, bounds, valid tours
    assert ev.max <= ev.total + 1e-9 <= prob.n_robots * ev.max + 1e-6
    return ev


@pytest.fixture(scope="module")
def inst():
    return sj.Instance.from_coords(np.random.default_rng(0).uniform(0, 100, (45, 2)), name="u45")


@pytest.mark.parametrize("depots", [None, 0, (0, 1, 2)])
@pytest.mark.parametrize("cand", [0, 4])
def test_joint_valid_over_seeds_and_bounds(inst, depots, cand):
    """Over 5 seeds × λ ∈ {0, 1} every joint solution is an exact partition with valid tours,
    also under tight bounds; candidate lists (K = 4: often exhausted) included."""
    for prob in (
        sj.Problem(inst, 3, depots=depots),
        sj.Problem(inst, 3, depots=depots, min_targets=13, max_targets=16),
    ):
        for res in solve_batch(
            prob,
            "sine",
            seeds=range(5),
            lams=[0.0, 1.0],
            n_ants=6,
            n_iters=2,
            chunk=2,
            partition="joint",
            candidates=cand,
        ):
            _valid(prob, res)


def test_joint_lambda_changes_allocation(inst):
    """λ = 1 gives a lower total and λ = 0 a lower max than the other end (mean of 4 seeds)."""
    prob = sj.Problem(inst, 3)
    res = solve_batch(prob, "sine", seeds=range(4), lams=[0.0, 1.0], n_ants=20, n_iters=10, partition="joint")
    by = {lam: [r for r in res if r.params["lam"] == lam] for lam in (0.0, 1.0)}
    tot = {lam: np.mean([r.total for r in v]) for lam, v in by.items()}
    mx = {lam: np.mean([r.max for r in v]) for lam, v in by.items()}
    assert tot[1.0] < tot[0.0] and mx[0.0] < mx[1.0]


def test_joint_two_squares(two_squares):
    """The hand-made two squares with 4 targets per robot: joint allocation finds both
    perimeters (total 8, max 4) without being given the split."""
    prob = sj.Problem(two_squares.instance, 2, min_targets=4, max_targets=4)
    res = solve(prob, "sine", seed=0, n_ants=10, n_iters=20, partition="joint", lam=1.0)
    assert res.total == pytest.approx(8.0) and res.max == pytest.approx(4.0)


def test_joint_batch_equals_single(inst):
    """solve_batch over seeds equals separate solve calls for the joint construction."""
    prob = sj.Problem(inst, 3, depots=0)
    kw = dict(n_ants=6, n_iters=4, chunk=4, partition="joint", candidates=4)
    batch = solve_batch(prob, "sine", seeds=range(3), lams=[0.5], **kw)
    for r in batch:
        one = solve(prob, "sine", seed=r.seed, lam=0.5, **kw)
        assert all(np.array_equal(a, b) for a, b in zip(r.routes, one.routes))


@pytest.mark.parametrize("alg", ["dl-aco", "sine+"])
def test_joint_other_colonies(inst, alg):
    """Colonies that build through the shared construction run joint too (sine+ included)."""
    prob = sj.Problem(inst, 3, depots=0)
    extra = {"ils_steps": 5} if alg == "sine+" else {}
    res = solve(prob, alg, seed=0, n_ants=8, n_iters=3, partition="joint", lam=0.5, **extra)
    _valid(prob, res)


@pytest.mark.parametrize("alg", ["acs", "ga", "sa"])
def test_joint_refused_where_unsupported(inst, alg):
    with pytest.raises(ValueError, match="partition: 'joint' is not supported"):
        solve(sj.Problem(inst, 3), alg, seed=0, n_ants=8, n_iters=2, partition="joint")
