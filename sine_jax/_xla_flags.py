"""XLA's CPU compiler, set once before JAX starts its backend: small loops as one kernel.

XLA's CPU runtime executes a program as a sequence of thunks, one per fused operation, and a
``while`` loop pays that dispatch for every operation of every trip. The construction loop
makes one trip per step (pr1002: 1 001 trips of ~20 small operations), so on a CPU most of its
time went to dispatch (RESULTS.md "Speed and scale"). XLA compiles a loop whose body reads and
writes fewer than ``xla_cpu_small_while_loop_byte_threshold`` bytes (default 1 024) into a
single kernel instead, where an operation on 50 × 20 entries costs what its arithmetic costs.
The option is read from ``XLA_FLAGS`` when JAX starts its CPU backend and from nowhere else
(``jax.jit``'s ``compiler_options`` cannot set it: it is an entry of a map, not a field), so
:func:`configure` (``sine_jax.configure(cpu_kernels=True)``, which the command line calls)
adds it to ``XLA_FLAGS`` while the backend has not started yet. Importing ``sine_jax`` changes
nothing.

What it changes: loops with no scatter, sort or custom call become kernels, in this process,
for every program (a kernel runs on one core). The construction has a form written for it
(:mod:`sine_jax.colony.construct`, "kernel" steps) that it uses only where the option is in
effect, with the same tours either way. Where it is not — no :func:`configure`, JAX's backend
started before it, ``SINE_JAX_XLA_FLAGS=0``, or a smaller threshold the user set in
``XLA_FLAGS`` — the construction keeps its vector form and nothing else differs.
"""

from __future__ import annotations

import os
import re

#: The threshold set (bytes a loop body may access and still become one kernel): no limit in
#: practice, so the construction loop qualifies at every width that takes the kernel form (its
#: body reads whole distance rows in the dense fallback: about 10 kB per 1 000 slots).
THRESHOLD = 1 << 50
KEY = "xla_cpu_small_while_loop_byte_threshold"
_OPTION = "--xla_backend_extra_options"


def _initialized() -> bool:
    """Whether JAX's backends have started (``XLA_FLAGS`` is read then, and only then)."""
    try:  # deferred: jax (0.35 s), off sine_jax.configure's import; private (absent: another JAX)
        from jax._src import xla_bridge

        return bool(xla_bridge.backends_are_initialized())
    except (ImportError, AttributeError):  # another JAX: assume started, change nothing
        return True


def threshold(flags: str) -> int | None:
    """The small-loop threshold an ``XLA_FLAGS`` string sets, ``None`` where it sets none."""
    m = re.search(rf"{KEY}=(\d+)", flags)
    return int(m.group(1)) if m else None


def with_option(flags: str) -> str:
    """``flags`` with the threshold added to its backend extra options (appended to an
    existing ``--xla_backend_extra_options``, which XLA reads as one comma-separated list)."""
    entry = f"{KEY}={THRESHOLD}"
    if re.search(rf"{_OPTION}=", flags):
        return re.sub(
            rf"{_OPTION}=(\S*)",
            lambda m: f"{_OPTION}={','.join(filter(None, (m.group(1), entry)))}",
            flags,
            count=1,
        )
    return f"{flags} {_OPTION}={entry}".strip()


def _opted_out() -> bool:
    return os.environ.get("SINE_JAX_XLA_FLAGS", "").strip().lower() in ("0", "false", "no", "off")


_before: list[str | None] = []  # XLA_FLAGS (None: unset) before configure() added the option


def configure(on: bool = True) -> bool:
    """Add the option to ``XLA_FLAGS`` (``on``), or take back what an earlier call added,
    while JAX's backend has not started; returns :func:`in_effect`. The user's own threshold
    and ``SINE_JAX_XLA_FLAGS=0`` stand."""
    if _initialized():
        return in_effect()
    flags = os.environ.get("XLA_FLAGS", "")
    if on and threshold(flags) is None and not _opted_out():
        _before.append(os.environ.get("XLA_FLAGS"))
        os.environ["XLA_FLAGS"] = with_option(flags)
    elif not on and _before:
        old = _before.pop()
        if old is None:
            del os.environ["XLA_FLAGS"]
        else:
            os.environ["XLA_FLAGS"] = old
    return in_effect()


def in_effect() -> bool:
    """Whether loops compile to one kernel in this process: the option at :data:`THRESHOLD` or
    more in ``XLA_FLAGS`` (read by the construction at trace time, once the backend started)."""
    t = threshold(os.environ.get("XLA_FLAGS", ""))
    return t is not None and t >= THRESHOLD
