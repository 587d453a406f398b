"""Shared fixtures: tiny hand-checkable instances."""

import contextlib
import functools
import os
import subprocess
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


# ------------------------------------------------------------------ a worker's native crash
# Four times in about ten clean-clone suite runs (2026-12-25) a pytest-xdist worker died of a
# segfault inside XLA's executable deserialization (jax._src.compilation_cache
# .get_executable_and_time, jax/jaxlib 0.10.2 on a CPU) while loading a program from the disk
# cache (sine+'s ILS program twice, a colony chunk twice), in three different tests; ~4 000
# loads of the same entries outside pytest (fresh processes, one long-lived process, a second
# thread executing) never crashed.
# xdist's --dist loadfile cannot reschedule a crashed test, so the controller reruns each one
# at the end, alone in a fresh process: a test that crashes or fails there fails the suite; one
# that passes is reported as a worker crash on a line of its own, and is not a failure.
_CRASHED: list[str] = []


def pytest_handlecrashitem(crashitem, report, sched):
    _CRASHED.append(crashitem)


@pytest.hookimpl(tryfirst=True)
def pytest_sessionfinish(session, exitstatus):
    if not _CRASHED or hasattr(session.config, "workerinput"):
        return
    crashed = list(dict.fromkeys(_CRASHED))
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "0", *crashed]
    again = subprocess.run(cmd, cwd=session.config.rootpath, capture_output=True, text=True)
    tail = (again.stdout.strip().splitlines() or ["(no output)"])[-1]
    verdict = "passed" if again.returncode == 0 else f"failed (exit {again.returncode})"
    tr = session.config.pluginmanager.get_plugin("terminalreporter")
    tr.write("\n")
    tr.write_line(f"worker crash: {len(crashed)} test(s) rerun alone, {verdict}: {' '.join(crashed)}")
    tr.write_line(f"  the rerun: {tail}")
    failures = session.testsfailed - len(_CRASHED)
    if again.returncode == 0 and failures == 0 and exitstatus == pytest.ExitCode.TESTS_FAILED:
        session.exitstatus = pytest.ExitCode.OK
