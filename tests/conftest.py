"""Shared fixtures: tiny hand-checkable instances."""

import contextlib
import functools
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import sine_jax as sj

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# What the command line sets up (before the first test starts JAX's backend): the disk caches
# (the suite's second run loads its compiled programs) and XLA's CPU kernels.
sj.configure(cache=True, cpu_kernels=True)

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # the checkout's experiments/ package, for the tests that use it
    sys.path.insert(0, str(ROOT))


@pytest.fixture
def two_squares():
    """Two unit squares 100 apart: with 2 robots the optimum is the two perimeters (8)."""
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    xy = np.concatenate([sq, sq + np.array([100.0, 0.0])])
    return sj.Problem.balanced(sj.Instance.from_coords(xy, name="two-squares"), 2)


@pytest.fixture
def small_problem():
    """A 24-node uniform instance with 3 robots."""
    rng = np.random.default_rng(7)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (24, 2)), name="u24")
    return sj.Problem.balanced(inst, 3)


@contextlib.contextmanager
def max_traces(n: int):
    """Within the block, the solver's compiled chunk may be traced at most ``n`` times
    (``chex.assert_max_traces`` around the function ``solve`` / ``solve_batch`` jit; a retrace
    raises)."""
    import chex
    import jax

    from sine_jax.solver import api as S

    orig = S._chunk_batch
    S._chunk_batch = jax.jit(
        chex.assert_max_traces(orig.__wrapped__, n=n), static_argnames=("cfg", "spec"), donate_argnums=(0,)
    )
    try:
        yield
    finally:
        S._chunk_batch = orig
        chex.clear_trace_counter()


@functools.cache
def unbatched():
    """``(init, chunk)``: one run's initial state and chunk of an engine spec's driver, each
    compiled unbatched (the solver runs batches; these tests look inside one run)."""
    import jax

    from sine_jax.solver.api import driver

    def init(key, arrays, params, cfg, spec):
        return driver(spec).init_state(key, arrays, params, cfg, spec)

    def chunk(state, arrays, params, n_iters, cfg, spec):
        return driver(spec).run_chunk(state, arrays, params, n_iters, cfg, spec)

    return jax.jit(init, static_argnames=("cfg", "spec")), jax.jit(chunk, static_argnames=("cfg", "spec"))
