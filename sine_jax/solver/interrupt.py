"""Ctrl-C and SIGTERM between device chunks.

Long runs call their jitted chunk in a loop, and the chunk donates its state (``donate_argnums``).
A ``KeyboardInterrupt`` raised while a chunk is being dispatched or waited for can leave the
old state deleted and the new one never assigned, so the best-so-far would be lost. Inside
:class:`deferred_interrupt` the first SIGINT (Ctrl-C) or SIGTERM (what schedulers and
``timeout`` send) only sets ``hit`` and records the signal; the loop checks it after each chunk
and stops with everything it has. A second one raises ``KeyboardInterrupt`` at once (the
caller then keeps what is still alive). Outside the main thread, or when a signal already has
a non-default handler (a notebook kernel's, an ignoring parent's), that signal is left alone.
"""

from __future__ import annotations

import signal
import threading
from typing import Any, Literal

#: The signals a run stops on, with the default handler each must still have to be taken over.
SIGNALS = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}


class deferred_interrupt:
    """Context manager: ``with deferred_interrupt() as stop: ... if stop.hit: break``.

    Attributes:
      hit: a signal arrived. signum: the first one (``signal.SIGINT`` / ``signal.SIGTERM``).
    """

    def __init__(self) -> None:
        self.hit = False
        self.signum: int | None = None
        self._old: dict[int, Any] = {}

    def _handler(self, signum, frame):
        if self.hit:  # a second signal: give up waiting for the chunk
            self._restore()
            raise KeyboardInterrupt
        self.hit = True
        self.signum = signum

    def _restore(self) -> None:
        for s, old in self._old.items():
            signal.signal(s, old)
        self._old = {}

    def __enter__(self) -> deferred_interrupt:
        if threading.current_thread() is threading.main_thread():
            for s, default in SIGNALS.items():
                old = signal.getsignal(s)
                if old is default:
                    self._old[s] = old
                    signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc) -> Literal[False]:
        self._restore()
        return False


def alive(*arrays) -> bool:
    """Whether every JAX array given still has its buffer (a donated one does not)."""
    return not any(getattr(a, "is_deleted", lambda: False)() for a in arrays)
