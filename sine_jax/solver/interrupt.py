"""Ctrl-C between device chunks.

Long runs call their jitted chunk in a loop, and the chunk donates its state (``donate_argnums``).
A ``KeyboardInterrupt`` raised while a chunk is being dispatched or waited for can leave the
old state deleted and the new one never assigned, so the best-so-far would be lost. Inside
:class:`deferred_interrupt` the first Ctrl-C only sets ``hit``; the loop checks it after each
chunk and stops with everything it has. A second Ctrl-C raises ``KeyboardInterrupt`` at once
(the caller then keeps what is still alive). Outside the main thread, or when SIGINT already
has a non-default handler (a notebook kernel's, an ignoring parent's), nothing is changed.
"""

from __future__ import annotations

import signal
import threading
from typing import Any, Literal


class deferred_interrupt:
    """Context manager: ``with deferred_interrupt() as stop: ... if stop.hit: break``."""

    def __init__(self) -> None:
        self.hit = False
        self._old: Any = None
        self._installed = False

    def _handler(self, signum, frame):
        if self.hit:  # second Ctrl-C: give up waiting for the chunk
            signal.signal(signal.SIGINT, self._old)
            raise KeyboardInterrupt
        self.hit = True

    def __enter__(self) -> deferred_interrupt:
        if threading.current_thread() is threading.main_thread():
            old = signal.getsignal(signal.SIGINT)
            if old is signal.default_int_handler:
                self._old = old
                signal.signal(signal.SIGINT, self._handler)
                self._installed = True
        return self

    def __exit__(self, *exc) -> Literal[False]:
        if self._installed:
            signal.signal(signal.SIGINT, self._old)
        return False


def alive(*arrays) -> bool:
    """Whether every JAX array given still has its buffer (a donated one does not)."""
    return not any(getattr(a, "is_deleted", lambda: False)() for a in arrays)
