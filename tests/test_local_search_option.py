"""``local_search=`` inside any registered algorithm (sine_jax.local_search.hook)."""

import numpy as np
import pytest

import sine_jax as sj
from sine_jax import algorithms as _alg
from sine_jax.layout import ls_options
from sine_jax.local_search.hook import improve_tours
from sine_jax.solver import solve, solve_batch
from sine_jax.solver.api import _prepared_for


@pytest.fixture(scope="module")
def prob():
    inst = sj.Instance.from_coords(np.random.default_rng(3).uniform(0, 100, (30, 2)), name="u30")
    return sj.Problem(inst, 3, depots=0)


def _lengths(prob, res, lam=0.5):
    return sj.evaluate(prob, res.routes, lam=lam)  # exact partition, bounds, valid tours


# one algorithm per search path: plain colony, construction hook (ACS), GA driver, SA driver
# The plain colony in the default suite; ACS (construction hook, same engine iteration), GA and
# SA (their own drivers) compile the LS again each: behind -m slow.
@pytest.mark.parametrize(
    "alg", ["sine"] + [pytest.param(a, marks=pytest.mark.slow) for a in ("acs", "ga", "sa")]
)
def test_every_path_ends_locally_optimal(prob, alg):
    """With local_search on, each algorithm's result is valid and a local optimum of the same
    LS: the best-so-far is searched every iteration, so one more search changes nothing."""
    kw = dict(seed=1, n_ants=6, n_iters=3, chunk=3, lam=0.5)
    res = solve(prob, alg, local_search={"ants": 2, "moves": 200}, **kw)
    ev = _lengths(prob, res)
    spec = _alg.get(alg)
    prep = _prepared_for(spec, None, prob, 6, "angle", "auto", 1, 3, {"ants": 2, "moves": 200})
    local = prep.layout.to_local(res.routes)
    again = np.asarray(improve_tours(local[None], prep.arrays, np.float32(0.5), prep.cfg))[0]
    ev2 = sj.evaluate(prob, prep.layout.to_routes(again), lam=0.5)
    assert ev2.objective == pytest.approx(ev.objective, rel=1e-5)


def test_joint_local_search_moves_between_robots(prob):
    """Joint allocation + LS (moves between robots) in one batch: valid solutions, and λ = 0
    gets a lower max than λ = 1 (the LS moves targets between robots under J(λ))."""
    kw = dict(n_ants=6, n_iters=3, chunk=3, partition="joint", local_search=2)
    batch = solve_batch(prob, "sine", seeds=[0, 1], lams=[0.0, 1.0], **kw)
    for r in batch:
        _lengths(prob, r)
    mx = {lam: np.mean([r.max for r in batch if r.params["lam"] == lam]) for lam in (0.0, 1.0)}
    assert mx[0.0] < mx[1.0]


def test_two_squares_in_two_iterations(two_squares):
    """The hand-made two squares: the LS takes a poor colony (2 ants, 2 iterations, α = β =
    0: a random walk) to both perimeters."""
    res = solve(
        two_squares, "aco", seed=0, n_ants=2, n_iters=2, alpha=0.0, beta=0.0, local_search=True, lam=1.0
    )
    assert res.total == pytest.approx(8.0)


def test_sine_plus_maps_the_option():
    assert ls_options(3) == {"ants": 3, "moves": 100}
    assert ls_options(True) == {"ants": 2, "moves": 100}
    assert ls_options(None) is None and ls_options(False) is None


@pytest.mark.parametrize(
    "bad, field",
    [
        ("yes", "local_search"),
        (0, "local_search"),
        ({"ant": 1}, "local_search"),
        ({"moves": 0}, "local_search.moves"),
        ({"inter": 1}, "local_search.inter"),
    ],
)
def test_bad_options(bad, field):
    with pytest.raises(ValueError, match=field):
        ls_options(bad)


def test_inter_needs_joint(prob):
    with pytest.raises(ValueError, match=r"local_search.inter"):
        solve(prob, "sine", n_iters=1, n_ants=2, local_search={"inter": True})
