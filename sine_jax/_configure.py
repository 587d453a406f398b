"""``sine_jax.configure``: what a process using the package turns on, explicitly.

``import sine_jax`` changes nothing outside the package (no environment variable, no file).
A program that solves — the command line, ``sine_jax.demo``, the benchmarks — calls
:func:`configure` first.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from . import _cache, _xla_flags


@dataclass(frozen=True)
class Configuration:
    """What :func:`configure` set up.

    Attributes:
      cache: the cache folder in use (``None``: nothing is cached on disk).
      cpu_kernels: whether XLA's CPU compiler turns small loops into one kernel in this process.
    """

    cache: Path | None
    cpu_kernels: bool


def configure(
    cache: bool | str | os.PathLike = True,
    cpu_kernels: bool = True,
    cache_max: int | str | None = None,
) -> Configuration:
    """Set up the process for solving; call it before the first solve.

    Args:
      cache: keep compiled programs, traced programs and host priors on disk, so that a later
        process solving problems of the same shapes starts in about a tenth of the time
        (:mod:`sine_jax._cache`): ``True`` in ``$SINE_JAX_CACHE`` or ``~/.cache/sine_jax``
        (``SINE_JAX_NO_CACHE=1`` keeps it off), a folder, or ``False``.
      cpu_kernels: compile small loops into one kernel on a CPU (:mod:`sine_jax._xla_flags`:
        the construction loop runs about 1.8× faster at pr1002); only possible before JAX's
        backend starts, so call ``configure`` before any JAX computation. It sets ``XLA_FLAGS``
        for this process (and the processes it starts); ``False`` takes back what an earlier
        call added. ``SINE_JAX_XLA_FLAGS=0`` keeps it off.
      cache_max: the caches' size cap (bytes, or ``"2G"``, ``"500M"``; default
        ``$SINE_JAX_CACHE_MAX`` or 2 GiB): the least recently used entries go first.
    Returns:
      the :class:`Configuration` in effect.
    Raises:
      ValueError: ``cache`` or ``cache_max`` malformed.
    """
    kernels = _xla_flags.configure(bool(cpu_kernels))  # before anything below can start JAX
    return Configuration(_cache.configure(cache, cache_max), kernels)
