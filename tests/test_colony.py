"""Device colony engine and the faithful SINE: correctness, invariants, determinism."""

import dataclasses
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import max_traces
from scipy import stats

import sine_jax as sj
from sine_jax import algorithms
from sine_jax.colony.construct import construct as _construct
from sine_jax.colony.construct import logits as _logits
from sine_jax.colony.types import ColonyConfig, Params, as_params
from sine_jax.layout import prepare
from sine_jax.search import colony as engine
from sine_jax.solver import solve, solve_batch


def _check_solution(problem, res):
    ev = sj.evaluate(problem, res.routes, lam=res.params["lam"])  # validates
    m = problem.n_robots
    assert ev.max <= ev.total + 1e-9 <= m * ev.max + 1e-6
    assert np.isclose(ev.total, res.total)


def test_two_squares_optimum(two_squares):
    """SINE finds the two squares' perimeters (total 8) on the hand-made instance."""
    res = solve(two_squares, "sine", seed=0, n_ants=10, n_iters=20, partition="kmeans")
    assert res.total == pytest.approx(8.0)
    assert res.max == pytest.approx(4.0)
    assert sorted(sorted(r.tolist()) for r in res.routes) == [[0, 1, 2, 3], [4, 5, 6, 7]]


@pytest.mark.parametrize("depots", [None, 0, (0, 5, 11)])
def test_fifty_seeds_valid(small_problem, depots):
    """Over 50 seeds every solution is an exact partition of valid tours, max ≤ total ≤ m·max."""
    prob = sj.Problem(small_problem.instance, 3, depots=depots)
    for res in solve_batch(prob, "sine", seeds=range(50), n_ants=8, n_iters=5, chunk=5):
        _check_solution(prob, res)
        assert np.all(np.isfinite(res.history["best"]))


def test_same_seed_same_result(small_problem):
    """The same seed gives identical routes and history; another seed gives another history."""
    a = solve(small_problem, "sine", seed=3, n_ants=10, n_iters=30, chunk=10)
    b = solve(small_problem, "sine", seed=3, n_ants=10, n_iters=30, chunk=10)
    c = solve(small_problem, "sine", seed=4, n_ants=10, n_iters=30, chunk=10)
    assert all(np.array_equal(x, y) for x, y in zip(a.routes, b.routes))
    for k in a.history.keys() - {"time"}:  # wall-clock stamps differ from run to run
        np.testing.assert_array_equal(a.history[k], b.history[k])
    assert not np.array_equal(a.history["mean"], c.history["mean"])


def test_history_monotone_and_budget(small_problem):
    """History has one entry per iteration, and the best-so-far never increases."""
    res = solve(small_problem, "sine", seed=0, n_ants=10, n_iters=23, chunk=10)
    assert res.n_iters == 23 and res.history["best"].shape == (23,)
    assert np.all(np.diff(res.history["best"]) <= 1e-6)
    assert res.objective <= res.history["best"][-1] * (1 + 1e-5)


def test_compile_once(small_problem):
    """Changing Params values (λ, κ, ρ) and the seed reuses the compiled chunk."""
    prep = prepare(small_problem, n_ants=6, chunk=7)
    with max_traces(1):
        solve(small_problem, "sine", seed=0, n_iters=7, prepared=prep)
        solve(small_problem, "sine", seed=1, n_iters=14, prepared=prep, lam=0.2, kappa=3.0, rho=0.3)
        solve(small_problem, "sine", seed=2, n_iters=7, prepared=prep, alpha=2.0, omega=5.0)


def test_max_traces_catches_a_retrace(small_problem):
    """The compile-once check fails when a call does recompile (another chunk length)."""
    with pytest.raises(AssertionError), max_traces(1):
        solve(small_problem, "sine", seed=0, n_iters=7, n_ants=6, chunk=7)
        solve(small_problem, "sine", seed=0, n_iters=7, n_ants=6, chunk=5)


def test_scan_equals_python_loop(small_problem):
    """A chunked lax.scan and a Python loop of single iterations give the same run."""
    prep = prepare(small_problem, n_ants=6, chunk=12)
    spec = algorithms.get("sine").engine
    p = as_params(Params(lam=0.3))
    key = jax.random.key(5)
    s0 = engine.init_state(key, prep.arrays, p, prep.cfg, spec)
    s_scan, h_scan = jax.jit(lambda s: engine.run_chunk(s, prep.arrays, p, jnp.int32(12), prep.cfg, spec))(s0)
    step = jax.jit(lambda s: engine.iteration(s, prep.arrays, p, jnp.int32(12), prep.cfg, spec))
    s = engine.init_state(key, prep.arrays, p, prep.cfg, spec)
    hist = []
    for _ in range(12):
        s, h = step(s)
        hist.append(h)
    np.testing.assert_array_equal(np.asarray(s.best_tours), np.asarray(s_scan.best_tours))
    np.testing.assert_allclose(np.asarray([h[0] for h in hist]), np.asarray(h_scan[0]), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(s.tau), np.asarray(s_scan.tau), rtol=1e-5)


def test_batch_equals_separate_solves(small_problem):
    """solve_batch over 8 seeds equals 8 separate solve calls."""
    kw = dict(n_ants=8, n_iters=20, chunk=10, lam=0.7)
    batch = solve_batch(small_problem, "sine", seeds=range(8), **kw)
    for s, rb in zip(range(8), batch):
        rs = solve(small_problem, "sine", seed=s, **kw)
        assert rb.seed == s
        assert all(np.array_equal(x, y) for x, y in zip(rb.routes, rs.routes))
        np.testing.assert_allclose(rb.history["best"], rs.history["best"], rtol=1e-6)


def test_solve_takes_one_value_per_parameter(small_problem):
    """solve is a batch of one: a list of values is solve_batch's (ValueError naming it)."""
    with pytest.raises(ValueError, match=r"lam: solve takes one value, got \[0.1, 0.2\]"):
        solve(small_problem, "sine", n_ants=4, n_iters=2, lam=[0.1, 0.2])


def test_batch_grid_over_params(small_problem):
    """solve_batch grids seeds × lams × list-valued Params, seeds varying slowest."""
    res = solve_batch(
        small_problem, "sine", seeds=[0, 1], lams=[0.0, 1.0], kappa=[0.0, 2.0], n_ants=4, n_iters=3
    )
    assert len(res) == 8
    assert [(r.seed, r.params["lam"], r.params["kappa"]) for r in res[:4]] == [
        (0, 0.0, 0.0),
        (0, 0.0, 2.0),
        (0, 1.0, 0.0),
        (0, 1.0, 2.0),
    ]


def _sampler_setup(n_cand, sparse=False):
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 10, (7, 2))
    prob = sj.Problem(sj.Instance.from_coords(xy, name="u7"), 1, depots=0)
    prep = prepare(prob, n_ants=1, candidates=n_cand, sparse=sparse)
    W = prep.cfg.width
    tau = jnp.asarray(rng.uniform(0.2, 3.0, (1, W, W)), jnp.float32)
    tau = (tau + jnp.swapaxes(tau, 1, 2)) / 2
    if sparse:  # the same pheromone on the candidate entries
        tau = jnp.take_along_axis(tau, prep.arrays.cand[..., : prep.cfg.n_cand], axis=2)
    p = as_params(Params(alpha=1.3, beta=2.0, gamma=1.0, omega=4.0))
    return prep, tau, p


@pytest.mark.parametrize("n_cand,sparse", [(0, False), (3, False), (3, True)])
def test_sampler_matches_distribution(n_cand, sparse):
    """Empirical first-step frequencies match normalised τ^α η^β ψ^γ (χ² test), in the dense
    layout, with candidate lists, and in the sparse layout (logits on the candidate entries)."""
    prep, tau, p = _sampler_setup(n_cand, sparse)
    assert prep.cfg.sparse == sparse
    W = prep.cfg.width
    logit = _logits(tau, prep.arrays, p)
    A = 20000
    cfg = ColonyConfig(n_ants=A, n_robots=1, width=W, has_depot=True, n_cand=prep.cfg.n_cand, sparse=sparse)
    tours = jax.jit(lambda k: _construct(k, logit, cfg, prep.arrays))(jax.random.key(1))
    first = np.asarray(tours[:, 0, 1])
    allowed = np.arange(int(prep.arrays.size[0]))  # the real targets (the rest: bucket padding)
    if n_cand:
        allowed = np.asarray(prep.arrays.cand[0, W - 1, : prep.cfg.n_cand])
    if sparse:
        row = np.zeros(W - 1)
        row[allowed] = np.asarray(logit[0, W - 1], np.float64)  # entry j is candidate j
    else:
        row = np.asarray(logit[0, W - 1, : W - 1], np.float64)  # from the depot slot
    prob = np.zeros(W - 1)
    prob[allowed] = np.exp(row[allowed] - row[allowed].max())
    prob /= prob.sum()
    counts = np.bincount(first, minlength=W - 1)
    assert counts[prob == 0].sum() == 0
    keep = prob > 0
    chi = stats.chisquare(counts[keep], A * prob[keep])
    assert chi.pvalue > 1e-3


def test_candidate_lists_always_valid():
    """Candidate construction with K=2 (every candidate often visited) still yields valid tours."""
    rng = np.random.default_rng(1)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (40, 2)), name="u40")
    for prob in (sj.Problem.balanced(inst, 2), sj.Problem(inst, 3, depots=(0, 1, 2))):
        for res in solve_batch(prob, "sine", seeds=range(10), n_ants=10, n_iters=3, candidates=2, chunk=3):
            _check_solution(prob, res)


@pytest.mark.parametrize("fallback_len", [1, 3, 64])
def test_one_candidate_is_nearest_neighbour(monkeypatch, fallback_len):
    """With one candidate the construction is deterministic: the nearest-neighbour tour.

    A step takes its single candidate (the nearest slot) when unvisited, else the nearest
    unvisited slot — through the longer sorted list or, when that is exhausted too (short
    ``FALLBACK_CAND``), the dense pass. Either way the tour is the greedy NN tour from the start.
    """
    from sine_jax.layout import arrays as prep_mod

    monkeypatch.setattr(prep_mod, "FALLBACK_CAND", fallback_len)
    rng = np.random.default_rng(7)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (60, 2)), name="u60")
    prob = sj.Problem(inst, 1, depots=0)
    for sparse in (False, True):  # the sparse layout's dense pass reads the distances
        prep = prepare(prob, n_ants=12, candidates=1, sparse=sparse)
        tau = jnp.ones((1, prep.cfg.width, 1 if sparse else prep.cfg.width), jnp.float32)
        logit = _logits(tau, prep.arrays, as_params(Params()))
        tours = jax.jit(_construct, static_argnums=2)(jax.random.key(0), logit, prep.cfg, prep.arrays)
        _check_nn(prep, np.asarray(tours))


def _check_nn(prep, tours):
    d = np.asarray(prep.arrays.dist[0])
    W, S = prep.cfg.width, int(prep.arrays.size[0])
    assert S < W - 1  # the bucketed width has padding slots, which the tour never enters
    cur, seen, nn = W - 1, {W - 1, *range(S, W - 1)}, [W - 1]
    for _ in range(S):
        row = np.where([s in seen for s in range(W)], np.inf, d[cur])
        cur = int(np.argmin(row))
        seen.add(cur)
        nn.append(cur)
    nn += [-1] * (W - 1 - S)
    for a in range(12):
        assert tours[a, 0].tolist() == nn


def test_vmapped_construction_folds_and_matches():
    """``vmap`` (and nested ``vmap``) of construction — folded into one batch of rows by its
    custom_vmap rule — gives exactly the tours of separate calls, with candidate lists on (the
    sparse layout: τ on the candidate entries)."""
    rng = np.random.default_rng(3)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (50, 2)), name="u50")
    prep = prepare(sj.Problem.balanced(inst, 2), n_ants=5, candidates=3)
    assert prep.cfg.sparse
    W = prep.cfg.width
    tau = jax.random.uniform(jax.random.key(9), (2, 3, 2, W, 3)) + 0.5
    p = as_params(Params())
    keys = jax.random.split(jax.random.key(4), 6).reshape(2, 3)

    def one(k, t):
        return _construct(k, _logits(t, prep.arrays, p), prep.cfg, prep.arrays)

    out = jax.jit(jax.vmap(jax.vmap(one)))(keys, tau)
    for i in range(2):
        for j in range(3):
            np.testing.assert_array_equal(out[i, j], jax.jit(one)(keys[i, j], tau[i, j]))


def test_construction_stream():
    """The construction's counter-based uniforms: in (0, 1), uniform, distinct per step and seed."""
    from sine_jax.colony import sampling as crng

    seed = crng.seed_words(jax.random.key(0))
    u = np.asarray(crng.uniform(seed, 0, (200_000,)), np.float64)
    assert u.min() > 0 and u.max() < 1
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    v = np.asarray(crng.uniform(seed, 1, (200_000,)), np.float64)
    w = np.asarray(crng.uniform(crng.seed_words(jax.random.key(1)), 0, (200_000,)), np.float64)
    assert abs(np.corrcoef(u, v)[0, 1]) < 0.01 and abs(np.corrcoef(u, w)[0, 1]) < 0.01
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 0.01  # neighbouring positions
    ext = np.asarray(crng.to_unit(jnp.asarray([0, 0xFFFFFFFF], jnp.uint32)), np.float64)
    assert ext[0] > 0 and ext[1] < 1  # the extreme words stay inside (0, 1) in float32
    assert np.all(np.isfinite(-np.log(-np.log(ext))))
    g = np.asarray(crng.gumbel(seed, 5, (200_000,)), np.float64)
    assert np.all(np.isfinite(g))
    assert stats.kstest(g, "gumbel_r").pvalue > 1e-3


def test_tau_stays_finite(small_problem):
    """Pheromone stays finite and positive after many iterations with a strong boost."""
    prep = prepare(small_problem, n_ants=6, chunk=50)
    spec = algorithms.get("sine").engine
    p = as_params(Params(kappa=10.0, rho=0.9))
    s = engine.init_state(jax.random.key(0), prep.arrays, p, prep.cfg, spec)
    s, _ = jax.jit(lambda s: engine.run_chunk(s, prep.arrays, p, jnp.int32(50), prep.cfg, spec))(s)
    tau = np.asarray(s.tau)
    assert np.all(np.isfinite(tau)) and np.all(tau > 0)


def test_bad_params(small_problem):
    """Bad parameters raise a ValueError naming the field."""
    with pytest.raises(ValueError, match="lam"):
        solve(small_problem, "sine", lam=1.5, n_iters=1)
    with pytest.raises(ValueError, match="rho"):
        solve(small_problem, "sine", rho=0.0, n_iters=1)
    with pytest.raises(ValueError, match="unknown parameter 'foo'"):
        solve(small_problem, "sine", foo=1, n_iters=1)
    with pytest.raises(ValueError, match="unknown algorithm"):
        solve(small_problem, "nope", n_iters=1)
    with pytest.raises(ValueError, match="n_iters"):
        solve(small_problem, "sine", n_iters=0)


def test_patience_counts_from_the_last_improvement():
    """``patience=P`` stops P (up to one chunk more) iterations after the last improvement of
    the best-so-far, not P iterations after the start."""
    rng = np.random.default_rng(3)
    prob = sj.Problem(sj.Instance.from_coords(rng.uniform(0, 100, (14, 2)), name="u14"), 2)
    r = sj.solve(prob, "aco", seed=1, n_ants=4, n_iters=10_000, chunk=5, patience=30)
    assert r.stop_reason == "patience"
    best = np.asarray(r.history["best"])
    assert len(best) == r.n_iters
    last = int(np.flatnonzero(np.diff(np.concatenate([[np.inf], best])) < 0)[-1]) + 1
    assert 30 <= r.n_iters - last < 35


def test_ctrl_c_stops_at_a_chunk_and_keeps_the_best():
    """SIGINT during solve stops the run after the current chunk (the donated device state is
    never lost) with a feasible best-so-far and stop_reason "interrupted"."""
    import os
    import signal
    import threading

    rng = np.random.default_rng(4)
    prob = sj.Problem(sj.Instance.from_coords(rng.uniform(0, 100, (12, 2)), name="u12"), 2)
    # the same programs compiled first: a cold compile (a new cache key, a loaded machine) can
    # outlast the signal's delay and grace, and a run stopped before its first chunk has no answer
    sj.solve(prob, "sine", n_ants=4, n_iters=4, chunk=2)
    stop = threading.Event()

    def interrupt_once_the_loop_runs():
        # the run loop installs its own SIGINT handler; a fixed delay raced slow compiles under load
        while not stop.is_set() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            stop.wait(0.05)
        if not stop.wait(1.0):
            os.kill(os.getpid(), signal.SIGINT)

    # a shell that starts the suite in the background hands it SIGINT ignored: set Python's default
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    thread = threading.Thread(target=interrupt_once_the_loop_runs, daemon=True)
    thread.start()
    try:
        r = sj.solve(prob, "sine", n_ants=4, n_iters=10**7, chunk=2, time_limit=300)
    except KeyboardInterrupt:  # pragma: no cover - the signal came before the run loop
        pytest.fail("SIGINT escaped the run loop")
    finally:
        stop.set()
        thread.join()
        restored = signal.getsignal(signal.SIGINT)
        signal.signal(signal.SIGINT, inherited)
    assert r.stop_reason == "interrupted" and r.n_iters > 0
    sj.evaluate(prob, r.routes)
    assert restored is signal.default_int_handler  # the run loop put the handler back


def test_memory_refused_up_front(monkeypatch, small_problem):
    """A layout that does not fit the memory available is refused before any prior is
    computed, with the size, the estimate and the way out in the message."""
    from sine_jax import layout as L
    from sine_jax import priors
    from sine_jax.layout import memory

    monkeypatch.setattr(memory, "available_memory", lambda: {"host": 10_000, "device": None})
    monkeypatch.setattr(priors, "mst", lambda *a, **k: pytest.fail("priors computed first"))
    with pytest.raises(
        ValueError,
        match=r"problem: u24 with 3 robot\(s\) and 4 ants needs 3 dense block\(s\) of 8 × 8"
        r".*GiB.*more robots",
    ):
        prepare(small_problem, n_ants=4)
    est = L.memory_estimate(1, 5915)
    assert (
        est["host"] == 5915**2 * L.HOST_BYTES_PER_ENTRY
        and est["device"] == 5915**2 * L.DEVICE_BYTES_PER_ENTRY
    )
    monkeypatch.undo()
    with pytest.raises(ValueError, match="fewer ants"):  # 10^9 ants cannot fit, whatever the machine
        prepare(small_problem, n_ants=10**9)


def test_preparation_counts_toward_the_time_limit(small_problem):
    """A budget spent before the first chunk (host preparation counts) still makes one chunk
    of progress, then stops on the time limit with a valid, scored solution."""
    res = solve(small_problem, "sine", n_ants=4, n_iters=50, chunk=5, time_limit=1e-9)
    assert res.n_iters == 5 and res.stop_reason == "time_limit" and res.history["best"].shape == (5,)
    ev = sj.evaluate(small_problem, res.routes, lam=res.params["lam"])
    assert np.isclose(ev.objective, res.objective)


@pytest.mark.parametrize("depots", [None, 0])
def test_sparse_layout_gives_the_dense_runs(depots):
    """The sparse layout (τ, log η and the backbone on the candidate entries only) builds
    exactly the tours of the dense layout with the same candidate lists, for SINE, the Ant
    System and sine+ (whose ILS follows), with free cycles and a shared depot; both layouts'
    stuck fallbacks (5 candidates of 20 targets per robot: often all visited) pick the same
    slot. Algorithms whose rules need the dense τ get it, and refuse a sparse preparation."""
    from sine_jax.algorithms.sine_plus import prepare_plus

    inst = sj.generators.uniform(60, seed=1)
    prob = sj.Problem(inst, 3, depots=depots)
    for alg in ("sine", "aco", "sine+"):
        runs = []
        for sparse in (False, True):
            if alg == "sine+":
                prep = prepare_plus(prob, 8, "kmeans", candidates=5)
                if not sparse:
                    dense = prepare(prob, 8, "kmeans", candidates=5, sparse=False, seed_tours="auto")
                    prep = dataclasses.replace(dense, arrays=dense.arrays._replace(ls=prep.arrays.ls))
            else:
                prep = prepare(prob, 8, "kmeans", candidates=5, sparse=sparse)
            assert prep.cfg.sparse == sparse and prep.cfg.n_cand == 5
            assert prep.arrays.log_eta.shape[-1] == (5 if sparse else prep.cfg.width)
            extra = {"ils_steps": 5} if alg == "sine+" else {}
            r = sj.solve(prob, alg, prepared=prep, n_ants=8, n_iters=30, seed=3, **extra)
            runs.append((r.objective, [x.tolist() for x in r.routes], r.history["best"].tolist()))
        assert runs[0] == runs[1], alg
    r = sj.solve(prob, "mmas", n_ants=4, n_iters=2, candidates=5)  # prepared dense by the solver
    sj.evaluate(prob, r.routes)
    with pytest.raises(ValueError, match="sparse"):
        sj.solve(prob, "mmas", prepared=prepare(prob, 4, candidates=5), n_ants=4, n_iters=2)
    with pytest.raises(ValueError, match="sparse"):
        prepare(prob, 4, candidates=0, sparse=True)
    with pytest.raises(ValueError, match="sparse"):
        prepare(prob, 4, candidates=5, sparse="yes")


def _both_forms(fn, cfg, *args):
    """``fn(cfg, *args)`` traced and run with the construction's vector form and its kernel form
    (``ColonyConfig.kernel`` off and on), as numpy arrays."""
    forms = [dataclasses.replace(cfg, kernel=k) for k in (False, True)]
    return [np.asarray(jax.jit(lambda *a, c=c: fn(c, *a))(*args)) for c in forms]


@pytest.mark.parametrize(
    "robots,depots,sparse,greedy,fallback_len",
    [
        (3, None, True, False, 64),
        (2, 0, False, True, 64),
        (1, 0, True, False, 2),
        (4, (0, 1, 2, 3), True, True, 3),
    ],
)
def test_kernel_form_gives_the_vector_tours(monkeypatch, robots, depots, sparse, greedy, fallback_len):
    """The construction's kernel form (rows settled one at a time, no scatter: the form for
    XLA's one-kernel CPU loops) builds exactly the tours of its vector form, with free cycles
    and depots, both layouts, the greedy rule, and stuck rows served by the sorted list and by
    the dense pass (a short ``FALLBACK_CAND`` exhausts it); under ``vmap`` too."""
    from sine_jax.layout import arrays as prep_mod

    monkeypatch.setattr(prep_mod, "FALLBACK_CAND", fallback_len)
    inst = sj.generators.uniform(70, seed=robots)
    prob = (
        sj.Problem(inst, robots, depots=depots) if depots is not None else sj.Problem.balanced(inst, robots)
    )
    prep = prepare(prob, n_ants=6, candidates=2, sparse=sparse)
    cfg = dataclasses.replace(prep.cfg, greedy=greedy)
    W = cfg.width
    tau = jax.random.uniform(jax.random.key(2), (3, robots, W, 2 if sparse else W)) + 0.5
    p = as_params(Params())

    def one(c, k, t):
        return _construct(k, _logits(t, prep.arrays, p), c, prep.arrays, greedy_q0=0.3)

    keys = jax.random.split(jax.random.key(5), 3)
    vec, ker = _both_forms(lambda c, *a: jax.vmap(lambda k, t: one(c, k, t))(*a), cfg, keys, tau)
    np.testing.assert_array_equal(vec, ker)
    solo = _both_forms(one, cfg, keys[1], tau[1])
    np.testing.assert_array_equal(solo[0], vec[1])
    np.testing.assert_array_equal(solo[1], vec[1])
    for tours in ker.reshape(-1, robots, W):  # every robot visits each of its targets once
        for k in range(robots):
            s = int(prep.arrays.size[k])
            row = tours[k][tours[k] >= 0]
            assert sorted(row.tolist()) == sorted(set(row.tolist())) and len(row) == s + cfg.has_depot


def test_construction_loop_is_one_kernel():
    """Where ``sine_jax.configure`` set the small-loop option (conftest calls it before JAX's
    backend starts), the construction's step loop compiles to one kernel: a call marked
    ``xla_cpu_small_call`` around the loop."""
    from sine_jax import _xla_flags

    if os.environ.get("SINE_JAX_XLA_FLAGS", "").strip().lower() in ("0", "false", "no", "off"):
        pytest.skip("the small-loop option is turned off (SINE_JAX_XLA_FLAGS)")
    assert _xla_flags.in_effect()
    prep = prepare(sj.Problem.balanced(sj.generators.uniform(300, seed=0), 1), n_ants=4, candidates=8)
    tau = jnp.ones(prep.arrays.log_eta.shape, jnp.float32)
    lg = _logits(tau, prep.arrays, as_params(Params()))
    text = (
        jax.jit(lambda k: _construct(k, lg, prep.cfg, prep.arrays))
        .lower(jax.random.key(0))
        .compile()
        .as_text()
    )
    loops = [ln for ln in text.splitlines() if " call(" in ln and 'xla_cpu_small_call="true"' in ln]
    words = -(-prep.cfg.width // 32)
    assert any(f"u32[4,{words}]" in ln for ln in loops)  # the one carrying the visited bits


@pytest.mark.parametrize("W", [1, 31, 32, 33, 200])
def test_visited_bits_round_trip(W):
    """The kernel form's visited bits: packing, reading columns and unpacking a row give the
    flags back; the columns past W read as visited."""
    from sine_jax.colony.construct import _bits_at, _pack_bits, _unpack_row

    v = np.random.default_rng(W).random((5, W)) < 0.5
    words = _pack_bits(jnp.asarray(v))
    assert words.shape == (5, -(-W // 32)) and words.dtype == jnp.uint32
    c = np.random.default_rng(0).integers(0, W, (5, 7))
    np.testing.assert_array_equal(_bits_at(words, jnp.asarray(c)), np.take_along_axis(v, c, 1))
    for r in range(5):
        np.testing.assert_array_equal(_unpack_row(words[r], W), v[r])
    pad = jnp.arange(W, 32 * words.shape[1])
    assert bool(jnp.all(_bits_at(words[0], pad)))
