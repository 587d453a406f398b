"""JAX's persistent compilation cache, on by default: a second process that solves a problem
of the same shapes loads the compiled programs instead of compiling them again (sine+ on 50
targets, 3 robots: ``compile_time`` ~7 s on a 2-core CPU, then ~1.1 s: the colony's tracing —
the cache does not keep it; sine+'s ILS program is kept traced by :mod:`sine_jax._exported` —
and the loads; ``benchmarks/startup.py``). Shapes are bucketed
(:func:`sine_jax.layout.bucket`), so nearby problem sizes hit the same entries.

Where: ``$SINE_JAX_CACHE/jax`` (the package's cache root, as for the priors), else
``~/.cache/sine_jax/jax``; ``SINE_JAX_NO_CACHE=1`` disables it (and the priors' cache). A cache
directory configured for JAX already (``jax_compilation_cache_dir`` /
``JAX_COMPILATION_CACHE_DIR``) is left as is.
"""

from __future__ import annotations

import os
from pathlib import Path

import jax

#: Programs whose compilation took less than this are not written (seconds). Low enough that
#: the solver's small programs (a run's initial state, sine+'s ILS start: ~0.1 s each on a
#: CPU) are loaded too, high enough that eager one-op programs (~0.01 s) are not written.
MIN_COMPILE_SECONDS = 0.05


def cache_dir() -> Path | None:
    """The folder the cache uses (``None``: disabled)."""
    if os.environ.get("SINE_JAX_NO_CACHE", "").strip().lower() not in ("", "0", "false", "no", "off"):
        return None
    root = os.environ.get("SINE_JAX_CACHE") or Path.home() / ".cache" / "sine_jax"
    return Path(root).expanduser() / "jax"


def enable() -> Path | None:
    """Point JAX's persistent compilation cache at :func:`cache_dir` unless JAX has one or
    the user disabled it; returns the folder in use (``None``: none)."""
    configured = getattr(jax.config, "jax_compilation_cache_dir", None) or os.environ.get(
        "JAX_COMPILATION_CACHE_DIR"
    )
    if configured:
        return Path(configured)
    d = cache_dir()
    if d is None:
        return None
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:  # a read-only home: run without the cache
        return None
    jax.config.update("jax_compilation_cache_dir", str(d))
    if "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS" not in os.environ:  # the user's choice stands
        jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_SECONDS)
    return d
