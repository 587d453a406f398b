"""Stopping on SIGINT / SIGTERM wherever a run spends its time: preparation, compilation, search.

A run's host preparation (priors, partitions, terrain metrics, bounds), its compilation and
its compiled chunks all spend long stretches in C code (numpy, scipy, XLA), where Python runs
no signal handler. So inside :func:`handling` (entered by ``solve``, ``solve_batch`` and the
command line):

* a signal only records itself (:func:`requested` names the first one; its handler never
  raises, so no bookkeeping is ever cut in half);
* the long steps run through :func:`call`: in a worker thread, while the caller waits in
  slices of :data:`SLICE` seconds and watches the record. After the first signal the step has
  :data:`GRACE` seconds to return (a chunk in flight usually does; host loops stop sooner, at
  their next :func:`check`); then it is abandoned — it runs on in its daemon thread, told to
  stop at its next check, and its result is dropped — and :class:`Interrupted` is raised. A
  second signal abandons it at once;
* host loops call :func:`check`, which raises :class:`Interrupted` once a stop is requested
  (or once the step they run in was abandoned), so that an abandoned step stops using the CPU.

Outside the main thread, or for a signal whose handler is not the default one (a notebook
kernel's, an ignoring parent's), nothing is taken over; a ``KeyboardInterrupt`` that such a
handler raises while :func:`call` waits abandons the step too. Standard library only: every
layer of the package may use it.
"""

from __future__ import annotations

import contextlib
import queue
import signal
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

#: Seconds between two looks at the record while :func:`call` waits.
SLICE = 0.05
#: Seconds a step may still take after the first signal before it is abandoned.
GRACE = 0.5
#: The signals taken over, with the default handler each must still have to be taken over.
SIGNALS = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}

T = TypeVar("T")


class Interrupted(KeyboardInterrupt):
    """A stop was requested and no answer was kept. ``signal``: ``"SIGINT"`` or ``"SIGTERM"``."""

    def __init__(self, signal_name: str = "SIGINT"):
        super().__init__(signal_name)
        self.signal = signal_name


class _Record:
    """The process's stop record (one per process: the handlers are too)."""

    def __init__(self) -> None:
        self.depth = 0  # nesting of handling()
        self.first: str | None = None  # the first signal's name
        self.count = 0  # signals received
        self.at = 0.0  # when the first one came (time.monotonic)
        self.old: dict[int, Any] = {}
        self.worker: _Worker | None = None

    def clear(self) -> None:
        self.first, self.count, self.at = None, 0, 0.0


_REC = _Record()
_LOCAL = threading.local()  # .job: the step the worker thread runs


class _Job:
    def __init__(self, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
        self.fn, self.args, self.kwargs = fn, args, kwargs
        self.done = threading.Event()
        self.cancelled = False
        self.value: Any = None
        self.error: BaseException | None = None

    def run(self) -> None:
        _LOCAL.job = self
        try:
            self.value = self.fn(*self.args, **self.kwargs)
        except BaseException as e:  # handed to the waiting thread (or dropped if abandoned)
            self.error = e
        finally:
            _LOCAL.job = None
            self.fn = self.args = self.kwargs = None  # type: ignore[assignment]
            self.done.set()


class _Worker(threading.Thread):
    """A daemon thread running one step after another (one thread start per run, not per step)."""

    def __init__(self) -> None:
        super().__init__(name="sine_jax-step", daemon=True)
        self.jobs: queue.SimpleQueue[_Job | None] = queue.SimpleQueue()
        self.start()

    def run(self) -> None:
        while (job := self.jobs.get()) is not None:
            job.run()


def _on_signal(signum: int, frame) -> None:
    if _REC.count == 0:
        _REC.first, _REC.at = signal.Signals(signum).name, time.monotonic()
    _REC.count += 1


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def handling() -> Iterator[None]:
    """Take SIGINT and SIGTERM over for the block (see the module docstring). Nested blocks
    share the outermost one's record; leaving the outermost restores the handlers and forgets
    the signals."""
    if not _main_thread():
        yield
        return
    _REC.depth += 1
    if _REC.depth == 1:
        _REC.clear()
        for sig, default in SIGNALS.items():
            if signal.getsignal(sig) is default:
                _REC.old[sig] = signal.signal(sig, _on_signal)
    try:
        yield
    finally:
        _REC.depth -= 1
        if _REC.depth == 0:
            for num, old in _REC.old.items():
                signal.signal(num, old)
            _REC.old = {}
            _REC.clear()


def requested() -> str | None:
    """The first signal received inside :func:`handling` (``"SIGINT"`` / ``"SIGTERM"``), or
    ``None``."""
    return _REC.first


def hurried() -> bool:
    """Whether a second signal came: the user wants out now (what is left to write that can
    be skipped, is)."""
    return _REC.count > 1


def check() -> None:
    """Raise :class:`Interrupted` when a stop was requested, or when the step this thread runs
    was abandoned. Cheap: host loops call it every few milliseconds of work."""
    job = getattr(_LOCAL, "job", None)
    if _REC.first is not None or (job is not None and job.cancelled):
        raise Interrupted(_REC.first or "SIGINT")


def call(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)``, abandoned on a stop request (see the module docstring).

    Inside :func:`handling` on the main thread it runs in the worker thread; elsewhere (another
    thread, the worker itself, outside :func:`handling`) it runs here. Raises
    :class:`Interrupted` when a stop was requested before it started, or when it is abandoned;
    ``fn``'s own exceptions come through as they are."""
    if _REC.depth == 0 or not _main_thread():
        return fn(*args, **kwargs)
    check()
    job = _Job(fn, args, kwargs)
    if _REC.worker is None:
        _REC.worker = _Worker()
    worker = _REC.worker
    worker.jobs.put(job)
    try:
        while not job.done.wait(SLICE):
            if _REC.count > 1 or (_REC.count == 1 and time.monotonic() - _REC.at >= GRACE):
                raise Interrupted(_REC.first or "SIGINT")
    except BaseException:  # abandoned: tell it to stop at its next check, start a new worker later
        job.cancelled = True
        worker.jobs.put(None)
        _REC.worker = None
        raise
    if job.error is not None:
        raise job.error
    return job.value
