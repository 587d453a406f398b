"""``Result.compile_time``: every compilation second of a run, for every algorithm, through
``solve`` and ``solve_batch``; for sine+ both phases (the colony's first calls and the ILS's
ahead-of-time compile)."""

from __future__ import annotations

import contextlib

import jax
import pytest
from jax import monitoring

import sine_jax as sj
from sine_jax import _exported

#: The event JAX records around every backend compilation (or persistent-cache load).
COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"
#: The solver's compiled programs (jit names as JAX reports them).
PROGRAMS = {"_init", "_chunk", "_init_batch", "_chunk_batch", "_ils_init_b", "_ils_b"}
PROB = sj.Problem(sj.generators.uniform(11, seed=5), 2, depots=0)


def _short(name: str) -> dict:
    """The smallest run of ``name``: 2 iterations (sine+: and 2 ILS rounds)."""
    kw: dict = {"n_ants": 4, "n_iters": 2, "chunk": 2}
    if name == "sine+":
        kw["ils_steps"] = 2
    return kw


@contextlib.contextmanager
def compile_events():
    """Within the block, ``[(program, seconds)]`` of every backend compilation of the solver's
    programs (listeners cannot be removed: this one is switched off on exit)."""
    seen: list[tuple[str, float]] = []
    on = [True]

    def listen(event, duration, **kw):
        name = str(kw.get("fun_name", ""))
        name = name[4:-1] if name.startswith("jit(") else name
        if on[0] and event == COMPILE_EVENT and name in PROGRAMS:
            seen.append((name, duration))

    monitoring.register_event_duration_secs_listener(listen)
    try:
        yield seen
    finally:
        on[0] = False


@pytest.mark.parametrize("name", sorted(sj.ALGORITHMS))
def test_compile_time_positive_and_within_runtime(name):
    """solve: 0 < compile_time ≤ runtime, for every algorithm."""
    r = sj.solve(PROB, name, seed=0, **_short(name))
    assert 0.0 < r.compile_time <= r.runtime, (r.compile_time, r.runtime)


#: solve_batch compiles other programs; two families by default, all with ``-m slow``.
BATCHED = [
    n if n in ("sine", "sine+") else pytest.param(n, marks=pytest.mark.slow) for n in sorted(sj.ALGORITHMS)
]


@pytest.mark.parametrize("name", BATCHED)
def test_batch_compile_time_positive_and_within_runtime(name):
    """solve_batch: 0 < compile_time ≤ runtime for every result of the batch."""
    for b in sj.solve_batch(PROB, name, seeds=[0, 1], **_short(name)):
        assert 0.0 < b.compile_time <= b.runtime, (b.compile_time, b.runtime)


def test_sine_plus_compile_time_covers_both_phases():
    """With cold caches, sine+'s compile_time is at least the backend compilation time of
    all its programs — the colony's (initial state, chunk) and the ILS's (ahead-of-time);
    counting the colony's alone falls short, since the ILS's programs dominate."""
    jax.clear_caches()
    _exported.clear()  # and the ILS programs this process keeps
    before = jax.config.jax_enable_compilation_cache
    jax.config.update("jax_enable_compilation_cache", False)  # compile, do not load
    try:
        with compile_events() as seen:
            r = sj.solve(PROB, "sine+", seed=0, **_short("sine+"))
    finally:
        jax.config.update("jax_enable_compilation_cache", before)
    by = {}
    for n, d in seen:
        by[n] = by.get(n, 0.0) + d
    assert {"_init_batch", "_chunk_batch", "_ils_init_b", "_ils_b"} <= set(by), by
    ils = by["_ils_init_b"] + by["_ils_b"]
    assert ils > 0.0
    assert r.compile_time >= sum(by.values()), (r.compile_time, by)
    assert r.compile_time <= r.runtime
    # A second run of the same shapes compiles nothing: its compile_time is small.
    with compile_events() as again:
        r2 = sj.solve(PROB, "sine+", seed=1, **_short("sine+"))
    assert not again, again
    assert r2.compile_time < r.compile_time
