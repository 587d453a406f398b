"""Every registered algorithm (SINE and the baselines) through the same solve / solve_batch API.

Parametrised over the whole registry. To keep the file fast on a 2-core CPU every test of one
algorithm reuses the same few compiled shapes (the jit caches persist across tests).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import max_traces, unbatched

import sine_jax as sj
from sine_jax import algorithms
from sine_jax.algorithms import ALGORITHMS, AlgorithmSpec
from sine_jax.colony.types import as_params
from sine_jax.layout import prepare
from sine_jax.solver import solve, solve_batch
from sine_jax.solver.api import driver

_init, _chunk = unbatched()

NAMES = list(ALGORITHMS)
KW = dict(n_ants=20, chunk=10)  # one compiled chunk shape shared by the tests below


def _two_circles():
    """24 targets on two far-apart circles (12 each, random angles) and their optimum: with 2
    robots the optimum is the sum of the two convex polygons' perimeters."""
    rng = np.random.default_rng(3)
    pts = []
    for cx in (0.0, 100.0):
        a = np.sort(rng.uniform(0, 2 * np.pi, 12))
        pts.append(np.c_[cx + 10 * np.cos(a), 10 * np.sin(a)])
    opt = sum(np.hypot(*np.diff(np.r_[p, p[:1]], axis=0).T).sum() for p in pts)
    return sj.Problem.balanced(sj.Instance.from_coords(np.concatenate(pts), name="two-circles"), 2), opt


CIRCLES, CIRCLES_OPT = _two_circles()
# Both depot shapes have 3 blocks of 5 targets + a depot slot (W = 6), so they share one
# compiled program per algorithm.
_XY = np.random.default_rng(7).uniform(0, 100, (18, 2))
SHARED = sj.Problem(sj.Instance.from_coords(_XY[:16], name="u16"), 3, depots=0)
PER_ROBOT = sj.Problem(sj.Instance.from_coords(_XY, name="u18"), 3, depots=(0, 5, 11))


def _compiled_loop(name):
    """Skip entries that run several phases (``sine+``: tested in test_plus.py) in the tests
    that look inside the single-run compiled chunk."""
    if type(ALGORITHMS[name]).phases is not AlgorithmSpec.phases:  # phases after the colony
        pytest.skip(f"{name} runs several phases as a batch, not one compiled loop")


def _check(problem, res):
    ev = sj.evaluate(problem, res.routes, lam=res.params["lam"])  # raises unless an exact partition
    assert ev.max <= ev.total + 1e-9 <= problem.n_robots * ev.max + 1e-6
    assert np.isclose(ev.total, res.total) and np.isclose(ev.objective, res.objective)
    h = res.history  # the whole run's record: the first phase's iterations, then any later phase's
    assert h["best"].shape == h["time"].shape == h["phase"].shape
    assert np.sum(h["phase"] == ALGORITHMS[res.algorithm].kind) == res.n_iters
    assert np.all(np.isfinite(h["best"])) and np.all(np.diff(h["best"]) <= 1e-6 * np.abs(h["best"][:-1]))
    assert res.objective <= h["best"][-1] * (1 + 1e-5)


def test_registry_lists_every_baseline():
    """The registry holds SINE, AS and all the paper's baselines, each documented and labelled."""
    for name in ("sine", "aco", "ar-aco", "dl-aco", "ie-aco", "smooth-aco", "mmas", "acs", "ga", "sa"):
        spec = algorithms.get(name)
        assert spec.doc and spec.faithful in ("paper", "source", "substitute")
        assert spec.kind in ("colony", "ga", "sa")
    for spec in ALGORITHMS.values():
        assert spec.doc and spec.faithful in ("paper", "source", "substitute", "ours")
    assert algorithms.get("sine").faithful == "paper"
    for name in ("ar-aco", "dl-aco", "ie-aco", "smooth-aco"):
        assert algorithms.get(name).faithful == "substitute"


@pytest.mark.parametrize("name", NAMES)
def test_free_cycles_valid_and_near_optimal(name):
    """On two circles (24 targets, free cycles, 2 robots) every seed gives a valid partition
    within 3 % of the optimum, and the best of 6 seeds hits it."""
    totals = []
    for seed in range(6):
        res = solve(CIRCLES, name, seed=seed, n_iters=100, **KW)
        _check(CIRCLES, res)
        assert res.total <= CIRCLES_OPT * 1.03, (seed, res.total, CIRCLES_OPT)
        totals.append(res.total)
    assert min(totals) == pytest.approx(CIRCLES_OPT, rel=1e-5)


@pytest.mark.parametrize("problem", [SHARED, PER_ROBOT], ids=["shared-depot", "per-robot-depots"])
@pytest.mark.parametrize("name", NAMES)
def test_depot_shapes_valid_over_seeds(name, problem):
    """With a shared depot or per-robot depots, solve_batch over 12 seeds and 2 λ gives valid
    exact partitions with max ≤ total ≤ m·max."""
    _compiled_loop(name)  # host pipelines (sine+) batch their own way: tests/test_plus.py
    res = solve_batch(problem, name, seeds=range(12), lams=[0.0, 1.0], n_iters=6, **KW)
    assert len(res) == 24
    for r in res:
        _check(problem, r)


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_result(name):
    """The same seed gives identical routes and history; another seed another history."""
    a = solve(CIRCLES, name, seed=3, n_iters=20, **KW)
    b = solve(CIRCLES, name, seed=3, n_iters=20, **KW)
    c = solve(CIRCLES, name, seed=4, n_iters=20, **KW)
    assert all(np.array_equal(x, y) for x, y in zip(a.routes, b.routes))
    for k in a.history.keys() - {"time"}:  # wall-clock stamps differ from run to run
        np.testing.assert_array_equal(a.history[k], b.history[k])
    assert not np.array_equal(a.history["mean"], c.history["mean"])


@pytest.mark.parametrize("name", NAMES)
def test_compile_once(name):
    """Other Params values, λ and seeds reuse the compiled chunk (no retrace)."""
    _compiled_loop(name)
    prep = prepare(CIRCLES, greedy=ALGORITHMS[name].greedy, **KW)
    fields = set(ALGORITHMS[name].config._fields)

    def only(**kw):  # the knobs this algorithm reads
        return {k: v for k, v in kw.items() if k in fields}

    with max_traces(1):
        solve(CIRCLES, name, seed=0, n_iters=10, prepared=prep)
        solve(
            CIRCLES,
            name,
            seed=1,
            n_iters=20,
            prepared=prep,
            **only(lam=0.2, rho=0.3, alpha=2.0, q0=0.5, p_cross=0.5),
        )
        solve(
            CIRCLES,
            name,
            seed=2,
            n_iters=10,
            prepared=prep,
            **only(beta=3.0, stall=5.0, temp_end=0.1, elite=3.0),
        )


@pytest.mark.parametrize("name", NAMES)
def test_scan_equals_python_loop(name):
    """A compiled chunk (lax.scan) equals a Python loop of single jitted iterations."""
    _compiled_loop(name)
    prep = prepare(CIRCLES, greedy=ALGORITHMS[name].greedy, **KW)
    spec = ALGORITHMS[name].engine
    drv = driver(spec)
    p = as_params(ALGORITHMS[name].params(**{**ALGORITHMS[name].defaults, "lam": 0.3}))
    n = jnp.int32(prep.cfg.chunk)
    key = jax.random.key(5)
    s0 = _init(key, prep.arrays, p, prep.cfg, spec)
    s_scan, h_scan = _chunk(s0, prep.arrays, p, n, prep.cfg, spec)
    step = jax.jit(lambda s: drv.iteration(s, prep.arrays, p, n, prep.cfg, spec))
    s = _init(key, prep.arrays, p, prep.cfg, spec)
    hist = []
    for _ in range(prep.cfg.chunk):
        s, h = step(s)
        hist.append(h)
    np.testing.assert_array_equal(np.asarray(s.best_tours), np.asarray(s_scan.best_tours))
    for i in range(3):
        np.testing.assert_allclose(np.asarray([h[i] for h in hist]), np.asarray(h_scan[i]), rtol=1e-5)
    if hasattr(s, "tau"):
        np.testing.assert_allclose(np.asarray(s.tau), np.asarray(s_scan.tau), rtol=1e-4)
        assert np.all(np.isfinite(np.asarray(s.tau))) and np.all(np.asarray(s.tau) > 0)
