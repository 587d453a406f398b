"""A small on-disk cache for host-side priors (``.npz`` files, safe under concurrent writers).

A key is ``name + instance content hash + parameters``. Files live in ``$SINE_JAX_CACHE``
(default ``~/.cache/sine_jax``) under ``priors/``. A write goes to a temporary file in the same
directory and is moved into place with :func:`os.replace`, which is atomic on POSIX and Windows:
a reader sees either no file or a complete one, and two processes writing the same key both
succeed (the last one wins; both wrote the same content). Unreadable files count as misses.

Set ``SINE_JAX_NO_CACHE=1`` (or pass ``cache=False`` to the priors) to disable it.

This module depends only on the standard library and numpy, on purpose: it can be loaded alone.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .._files import atomic_write

ENV_DIR = "SINE_JAX_CACHE"
ENV_DISABLE = "SINE_JAX_NO_CACHE"
#: Bumped when the layout or the content of cached priors changes.
VERSION = 1


def enabled(flag: bool = True) -> bool:
    """Whether caching is on: ``flag`` and ``$SINE_JAX_NO_CACHE`` unset (or ``0``/``false``)."""
    off = os.environ.get(ENV_DISABLE, "").strip().lower()
    return bool(flag) and off in ("", "0", "false", "no", "off")


def cache_dir() -> Path:
    """The directory holding cached priors: ``$SINE_JAX_CACHE/priors`` or ``~/.cache/sine_jax/priors``."""
    root = os.environ.get(ENV_DIR) or os.path.join(os.path.expanduser("~"), ".cache", "sine_jax")
    return Path(root) / "priors"


def make_key(name: str, content_hash: str, **params: Any) -> str:
    """A file-name-safe key for prior ``name`` of an instance with ``content_hash`` and ``params``.

    Args:
      name: the prior (``"mst"``, ``"christofides"``, ...), letters, digits, ``-`` and ``_``.
      content_hash: :meth:`sine_jax.Instance.content_hash` of the instance.
      params: JSON-serialisable parameters that change the result.
    Returns:
      ``"{name}-{content_hash}-{params digest}"``.
    """
    blob = json.dumps({"v": VERSION, **params}, sort_keys=True, default=str)
    digest = hashlib.sha256(blob.encode()).hexdigest()[:16]
    return f"{name}-{content_hash}-{digest}"


def path_for(key: str) -> Path:
    """The ``.npz`` path of ``key``."""
    return cache_dir() / f"{key}.npz"


def load(key: str) -> dict[str, np.ndarray] | None:
    """The arrays stored under ``key``, or ``None`` when absent or unreadable."""
    path = path_for(key)
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: np.array(z[k]) for k in z.files}
    except (OSError, ValueError, EOFError, KeyError):
        # Absent, truncated by a crash or foreign: a miss, recomputed and overwritten.
        return None
    except Exception:  # zipfile.BadZipFile and friends
        return None


def save(key: str, arrays: dict[str, Any]) -> Path:
    """Store ``arrays`` (name -> array-like) under ``key`` atomically; returns the final path."""
    path = path_for(key)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda f: np.savez(f, **{k: np.asarray(v) for k, v in arrays.items()}), binary=True)
    return path


def cached(key: str, compute: Callable[[], dict[str, Any]], use_cache: bool = True) -> dict[str, np.ndarray]:
    """``load(key)`` if present, else ``compute()`` then :func:`save` (when caching is enabled)."""
    if not enabled(use_cache):
        return {k: np.asarray(v) for k, v in compute().items()}
    hit = load(key)
    if hit is not None:
        return hit
    out = {k: np.asarray(v) for k, v in compute().items()}
    with contextlib.suppress(OSError):  # a read-only or full disk must not break the solver
        save(key, out)
    return out


def clear() -> int:
    """Delete every cached prior; returns the number of files removed."""
    d = cache_dir()
    count = 0
    if d.is_dir():
        for p in d.glob("*.npz"):
            try:
                p.unlink()
                count += 1
            except OSError:
                pass
    return count
