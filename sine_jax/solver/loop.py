"""The one host loop: compiled chunks, stop criteria, Ctrl-C, progress — for every algorithm.

A run is a list of :class:`~sine_jax.algorithms.spec.Phase` s (one for the colonies, GA and
SA; colony + iterated local search for sine+). Each phase calls its compiled chunk until its
budget is spent or the run's stopping criterion holds (:mod:`sine_jax.solver.stop`:
:class:`~.stop.MaxIterations`, :class:`~.stop.MaxRuntime`, :class:`~.stop.NoImprovement` and
their ``|``), asked on the host before every chunk with the run's :class:`~.stop.Progress`:

* a time limit counts from ``t0``, the call's start (host preparation and compilation count);
  an earlier phase with ``time_share < 1`` ends (or is skipped) once that share is spent, a
  chunk that would end more than :data:`~.stop.LATE_SLACK` late is not started, and the last
  phase makes one step (:class:`~.stop.MaxRuntime`);
* no improvement: the first phase ends once every run of the batch went that many iterations
  without improving its best (history column 0);
* Ctrl-C or SIGTERM (:mod:`sine_jax._stop`): every chunk runs through
  :func:`sine_jax._stop.call`, so the first signal lets the chunk in flight finish if it does
  within :data:`sine_jax._stop.GRACE` seconds and stops; a second one stops at once. Either
  way the run keeps the latest answer: the batch's best solutions are copied to the host after
  every chunk (:attr:`Phase.snapshot`), so nothing depends on a donated state still being alive.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _stop
from ..algorithms.spec import UNBOUNDED, Phase
from .stop import Criterion, Progress


@dataclass
class Outcome:
    """What :func:`run` hands back.

    Attributes:
      phases: every phase that started, in order.
      history: per phase, its histories concatenated over chunks: ``(B, T, ...)`` (``None``
        for a phase that ran no chunk).
      stamps: per phase, ``(T,)`` wall seconds since ``t0`` at which each entry's chunk ended
        (the host sees a chunk only as a whole).
      done: iterations run per phase.
      answer: ``(phase, snapshot)`` of the latest chunk (or phase start) that completed: the
        run's answer (``None``: none completed).
      reason: why the last phase reached ended: ``"n_iters"`` (its budget: iterations, or ILS
        rounds) ``| "time_limit" | "patience" | "interrupted"`` (a criterion's
        :meth:`~.stop.Criterion.reason`).
      signal: the signal that interrupted the run (``"SIGINT"`` / ``"SIGTERM"``), or ``None``.
      compile_time: wall seconds of the run's compilation, all phases together (see
        :func:`run`): it includes tracing and compiling, or loading the programs from the
        persistent cache (:mod:`sine_jax._cache`), and for a program compiled on its first
        call, that call's own run.
    """

    phases: list = field(default_factory=list)
    history: list = field(default_factory=list)
    stamps: list = field(default_factory=list)
    done: list = field(default_factory=list)
    answer: tuple[Phase, Any] | None = None
    reason: str = "n_iters"
    signal: str | None = None
    compile_time: float = 0.0

    def record(self, b: int) -> dict[str, np.ndarray]:
        """Batch member ``b``'s best-so-far record over the whole run: ``best`` (each
        phase's best-so-far objective, phase after phase), ``time`` (:attr:`stamps`) and
        ``phase`` (the phase's name), one entry per iteration or round."""
        parts = [
            (h[b, :, 0] if h.ndim == 3 else h[b], t, ph.name)
            for ph, h, t in zip(self.phases, self.history, self.stamps)
            if h is not None
        ]
        return {
            "best": np.concatenate([np.zeros(0)] + [p[0].astype(np.float64) for p in parts]),
            "time": np.concatenate([np.zeros(0)] + [p[1] for p in parts]),
            "phase": np.concatenate([np.zeros(0, dtype=str)] + [np.full(p[0].size, p[2]) for p in parts]),
        }


def _progress(total: int | None, enabled: bool | None, desc: str):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="it", leave=False)


def _chunk(ph: Phase, state):
    """One chunk and the snapshot of its result (in :func:`sine_jax._stop.call`'s worker)."""
    state, h = ph.run(state)
    return state, h, ph.snapshot(state)


def _begin(ph: Phase, state):
    """A later phase's first state and its snapshot."""
    assert ph.start is not None, "a later phase needs a start"
    state = ph.start(state)
    return state, ph.snapshot(state)


def run(
    phases: list[Phase],
    state: Any,
    *,
    t0: float,
    stop: Criterion,
    progress: bool | None = None,
    desc: str = "",
    compile_time: float = 0.0,
) -> Outcome:
    """Run ``phases`` in order from ``state`` (the first phase's initial state) until each
    one's budget is spent or ``stop`` holds (asked before every chunk).

    ``Outcome.compile_time`` is ``compile_time`` (what the caller spent compiling before the
    loop: the first phase's initial state) plus, per phase, ``Phase.compiled`` (compiled
    ahead of time) or the wall time of its first ``start`` and first ``run`` call (compiled
    on first call). Raises :class:`sine_jax._stop.Interrupted` when a signal stopped the run
    before any chunk completed."""
    out = Outcome(compile_time=compile_time + sum(p.compiled or 0.0 for p in phases))
    total = sum(p.budget for p in phases)
    bar = _progress(None if any(p.budget >= UNBOUNDED for p in phases) else total, progress, desc)
    try:
        with _stop.handling():
            for n, ph in enumerate(phases):
                if n > 0:
                    if _stop.requested():
                        break
                    tc = time.perf_counter()
                    state, snap = _stop.call(_begin, ph, state)
                    out.answer = (ph, snap)
                    if ph.compiled is None:
                        out.compile_time += time.perf_counter() - tc
                state = _phase(out, n, ph, state, n == len(phases) - 1, t0, stop, bar)
            if _stop.requested():
                out.reason = "interrupted"
                out.signal = _stop.requested()
    except KeyboardInterrupt as e:  # a chunk abandoned (a second signal, or past the grace time)
        out.reason = "interrupted"
        out.signal = getattr(e, "signal", None) or _stop.requested() or "SIGINT"
        if out.answer is None:
            raise
    finally:
        if bar is not None:
            bar.close()
    out.history = [np.concatenate(h, axis=1) if h else None for h in out.history]
    out.stamps = [np.concatenate(t) if t else np.zeros(0) for t in out.stamps]
    return out


def _phase(out: Outcome, n: int, ph: Phase, state, last: bool, t0: float, stop: Criterion, bar):
    """Phase ``n``'s chunks until its budget, ``stop`` or a stop request; returns its final
    state."""
    out.phases.append(ph)
    out.history.append([])
    out.stamps.append([])
    out.done.append(0)
    out.reason = "n_iters"  # the run's reason is its last phase's
    best_seen = last_improve = None
    took, chunks = 0.0, 0  # wall seconds of this phase's latest chunk; chunks run
    while out.done[n] < ph.budget and not _stop.requested():
        stalled: int | None = None if last_improve is None else int(np.min(out.done[n] - last_improve))
        p = Progress(n, last, out.done[n], time.perf_counter() - t0, ph.time_share, took, chunks, stalled)
        reason = stop.reason(p)
        if reason is not None:
            out.reason = reason
            return state
        tc = time.perf_counter()
        state, h, snap = _stop.call(_chunk, ph, state)
        out.answer = (ph, snap)
        if out.done[n] == 0 and ph.compiled is None:  # the phase's first call
            out.compile_time += time.perf_counter() - tc
        took, chunks = time.perf_counter() - tc, chunks + 1
        step = min(ph.length, ph.budget - out.done[n])
        h = h[:, :step]
        out.history[n].append(h)
        out.stamps[n].append(np.full(step, time.perf_counter() - t0))
        if n == 0 and h.ndim == 3:  # best-so-far per run: no improvement and the bar
            best_seen, last_improve = _improvements(h[..., 0], out.done[n], best_seen, last_improve)
        out.done[n] += step
        if bar is not None:
            bar.update(step)
            if best_seen is not None:
                bar.set_postfix(best=f"{np.min(best_seen):.4g}")
    return state


def _improvements(best: np.ndarray, done: int, best_seen, last_improve):
    """Per run ``(B,)``: the best objective seen and the iteration of its last improvement
    (relative tolerance 1e-9), after a chunk's ``(B, T)`` best-so-far history."""
    B, T = best.shape
    if best_seen is None:
        best_seen = np.full(B, np.inf)
        last_improve = np.zeros(B, dtype=np.int64)
    for i in range(T):
        b = best[:, i]
        with np.errstate(invalid="ignore"):  # inf − inf before the first finite best; ~isfinite decides
            better = ~np.isfinite(best_seen) | (b < best_seen - 1e-9 * np.abs(best_seen))
        best_seen = np.where(better, b, best_seen)
        last_improve = np.where(better, done + i + 1, last_improve)
    return best_seen, last_improve
