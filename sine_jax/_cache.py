"""The package's on-disk caches, all three: JAX's compiled programs, the host priors, the traced
programs — one folder, one entry format, one size cap.

Nothing is cached on disk until :func:`sine_jax.configure` turns it on (``import sine_jax``
touches no file). Then, under the cache folder ``ROOT`` (``configure(cache=path)``, or
``$SINE_JAX_CACHE``, or ``~/.cache/sine_jax``; ``SINE_JAX_NO_CACHE=1`` keeps it off):

* ``ROOT/jax``: JAX's persistent compilation cache, through :class:`_JaxStore` (a second
  process solving problems of the same shapes loads the compiled programs instead of
  compiling them: sine+ on 50 targets, 3 robots, ~7 s cold, ~0.6 s warm on a 2-core CPU);
* ``ROOT/priors``: MSTs, Christofides tours, terrain metrics (``.npz`` archives, :func:`arrays`);
* ``ROOT/exported``: sine+'s traced ILS program (:mod:`sine_jax._exported`), keyed by the
  package's source: entries of other sources are removed on first use (:meth:`Store.sweep`).

Every entry is a file ``MAGIC + sha256(payload) + payload`` written atomically (a temporary
file renamed over it: a reader, or a crash, sees no entry or a whole one; processes that write
the same key at once all succeed). A read checks the digest: a truncated or corrupt entry is
removed with one :class:`CacheWarning` and counts as a miss, so the caller recomputes and
rewrites it. A hit refreshes the entry's modification time, and after each write the least
recently used entries of the three folders are removed until they hold at most
``SINE_JAX_CACHE_MAX`` bytes (``2G``, ``500M`` …; default :data:`DEFAULT_MAX_BYTES`). A disk
that is full or read-only costs one warning per folder and nothing else: the caches just miss.

A compilation cache JAX was given already (``jax_compilation_cache_dir`` /
``JAX_COMPILATION_CACHE_DIR``) is left to JAX. :class:`_JaxStore` takes the place of JAX's own
file cache (whose writes are not atomic and whose corrupt entries stay) through
``jax._src.compilation_cache``; where that interface is missing (another JAX), JAX's own file
cache is used in ``ROOT/jax``.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import re
import time
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ._files import atomic_write

ENV_DIR = "SINE_JAX_CACHE"
ENV_DISABLE = "SINE_JAX_NO_CACHE"
ENV_MAX = "SINE_JAX_CACHE_MAX"
#: The size cap when ``SINE_JAX_CACHE_MAX`` is not set (bytes, the three folders together).
DEFAULT_MAX_BYTES = 2 * 2**30
#: Pruning goes down to this share of the cap, so that it does not run again at the next write.
PRUNE_TO = 0.9
#: Temporary files older than this (seconds) are a crashed writer's and are removed by pruning.
STALE_TMP_SECONDS = 3600
#: Programs whose compilation took less than this are not written (seconds). Low enough that
#: the solver's small programs (a run's initial state, sine+'s ILS start: ~0.1 s each on a
#: CPU) are loaded too, high enough that eager one-op programs (~0.01 s) are not written.
MIN_COMPILE_SECONDS = 0.05
#: Bumped when the content of cached priors changes.
PRIORS_VERSION = 1
MAGIC = b"SJC1"
_DIGEST = 32
_SUFFIX = ".bin"
_UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


class CacheWarning(UserWarning):
    """A cache entry was corrupt (removed, recomputed) or the cache folder could not be written."""


class _State:
    root: Path | None = None  # None: no disk cache
    max_bytes: int = DEFAULT_MAX_BYTES
    jax_installed = False


_STATE = _State()


def parse_size(text: str | int, name: str = ENV_MAX) -> int:
    """Bytes from ``"2G"``, ``"500M"``, ``"1.5GiB"``, ``"64k"`` or a plain number."""
    if isinstance(text, int) and not isinstance(text, bool):
        value: float = text
    else:
        m = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*([kKmMgGtT]?)(?:i?[bB])?\s*", str(text))
        if m is None:
            raise ValueError(f"{name}: expected a size such as 2G, 500M or a number of bytes, got {text!r}")
        value = float(m.group(1)) * _UNITS[m.group(2).upper()]
    if value < 0:
        raise ValueError(f"{name}: must be >= 0 bytes, got {text!r}")
    return int(value)


def _default_root() -> Path | None:
    if os.environ.get(ENV_DISABLE, "").strip().lower() not in ("", "0", "false", "no", "off"):
        return None
    return Path(os.environ.get(ENV_DIR) or Path.home() / ".cache" / "sine_jax").expanduser()


def configure(cache: bool | str | os.PathLike = True, max_bytes: int | str | None = None) -> Path | None:
    """Turn the disk caches on in ``cache`` (a folder; ``True``: ``$SINE_JAX_CACHE`` or
    ``~/.cache/sine_jax``, unless ``SINE_JAX_NO_CACHE=1``) or off (``False``), capped at
    ``max_bytes`` (default ``$SINE_JAX_CACHE_MAX`` or :data:`DEFAULT_MAX_BYTES`). Returns the
    folder in use (``None``: off; also when it cannot be created, with a warning)."""
    if max_bytes is not None:
        cap = parse_size(max_bytes, "cache_max")
    else:
        cap = parse_size(os.environ[ENV_MAX], ENV_MAX) if os.environ.get(ENV_MAX) else DEFAULT_MAX_BYTES
    if isinstance(cache, bool):
        root = _default_root() if cache else None
    elif isinstance(cache, (str, os.PathLike)):
        root = Path(cache).expanduser()
    else:
        raise ValueError(f"cache: expected True, False or a folder, got {cache!r}")
    if root is not None:
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            warnings.warn(f"sine_jax cache: cannot create {root} ({e}); running without it", CacheWarning, 2)
            root = None
    _STATE.root, _STATE.max_bytes = root, cap
    if root is not None:
        _configure_jax(root / "jax")
        prune()
    return root


def root() -> Path | None:
    """The cache folder in use (``None``: no disk cache)."""
    return _STATE.root


class Store:
    """One cache folder (``ROOT/name``) of checksummed entries, one file per key."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._warned: set[str] = set()

    @property
    def folder(self) -> Path | None:
        """``ROOT/name``, or ``None`` when the cache is off."""
        return None if _STATE.root is None else _STATE.root / self.name

    def path(self, key: str) -> Path:
        """The file of ``key`` (the cache must be on)."""
        folder = self.folder
        assert folder is not None, "the cache is off"
        return folder / f"{key}{_SUFFIX}"

    def get(self, key: str) -> bytes | None:
        """The payload stored under ``key``, or ``None`` (absent, corrupt: removed with a
        warning, or the cache off). A hit marks the entry as just used."""
        if self.folder is None:
            return None
        path = self.path(key)
        try:
            data = path.read_bytes()
        except OSError:
            return None
        start = len(MAGIC) + _DIGEST
        digest, payload = data[len(MAGIC) : start], data[start:]
        if not data.startswith(MAGIC) or hashlib.sha256(payload).digest() != digest:
            self.discard(key, "truncated or corrupt (checksum mismatch)")
            return None
        with contextlib.suppress(OSError):
            os.utime(path)  # least recently used pruning goes by this
        return payload

    def put(self, key: str, payload: bytes | bytearray) -> None:
        """Store ``payload`` under ``key`` atomically, then prune the caches to their cap; a
        write that fails (a full or read-only disk) is skipped with one warning per folder."""
        if self.folder is None:
            return
        data = MAGIC + hashlib.sha256(payload).digest() + payload
        try:
            atomic_write(self.path(key), lambda f: f.write(data), binary=True)
        except OSError as e:
            self._warn_once(
                "write", f"sine_jax cache: cannot write to {self.folder} ({e}); continuing without it"
            )
            return
        prune()

    def discard(self, key: str, why: str) -> None:
        """Remove ``key``'s entry, with a warning saying ``why`` (the caller recomputes it)."""
        path = self.path(key)
        warnings.warn(f"sine_jax cache: {path} is {why}; removed, recomputing", CacheWarning, 3)
        with contextlib.suppress(OSError):
            path.unlink()

    def sweep(self, keep: Callable[[str], bool]) -> int:
        """Remove the entries whose key ``keep`` rejects; returns how many."""
        removed = 0
        for p in _entries(self.folder):
            if not keep(p.name[: -len(_SUFFIX)]):
                with contextlib.suppress(OSError):
                    p.unlink()
                    removed += 1
        return removed

    def clear(self) -> int:
        """Remove every entry; returns how many."""
        return self.sweep(lambda key: False)

    def _warn_once(self, kind: str, message: str) -> None:
        if kind not in self._warned:
            self._warned.add(kind)
            warnings.warn(message, CacheWarning, 3)


JAX = Store("jax")
PRIORS = Store("priors")
EXPORTED = Store("exported")
STORES = (JAX, PRIORS, EXPORTED)


def _entries(folder: Path | None) -> list[Path]:
    """The entry files of ``folder`` (not the temporary files of writes in progress)."""
    if folder is None:
        return []
    try:
        return [p for p in folder.iterdir() if p.name.endswith(_SUFFIX) and not p.name.startswith(".")]
    except OSError:
        return []


def prune() -> int:
    """Remove the least recently used entries of every store until they hold at most
    :data:`PRUNE_TO` of the cap, once they hold more than the cap (and temporary files of
    writers that died); returns the bytes removed."""
    files = []
    now = time.time()
    for store in STORES:
        folder = store.folder
        for p in _entries(folder):
            with contextlib.suppress(OSError):
                st = p.stat()
                files.append((st.st_mtime, st.st_size, p))
        for p in folder.glob(".*.tmp") if folder is not None and folder.is_dir() else ():
            with contextlib.suppress(OSError):
                if now - p.stat().st_mtime > STALE_TMP_SECONDS:
                    p.unlink()
    total = sum(size for _, size, _ in files)
    if total <= _STATE.max_bytes:
        return 0
    removed = 0
    for _, size, p in sorted(files):
        if total - removed <= PRUNE_TO * _STATE.max_bytes:
            break
        with contextlib.suppress(OSError):
            p.unlink()
            removed += size
    return removed


# ------------------------------------------------------------------------------ the priors
def make_key(name: str, content_hash: str, **params: Any) -> str:
    """A file-name-safe key for prior ``name`` of an instance with ``content_hash`` and
    ``params`` (JSON-serialisable values that change the result):
    ``"{name}-{content_hash}-{params digest}"``."""
    blob = json.dumps({"v": PRIORS_VERSION, **params}, sort_keys=True, default=str)
    digest = hashlib.sha256(blob.encode()).hexdigest()[:16]
    return f"{name}-{content_hash}-{digest}"


def arrays(key: str, compute: Callable[[], dict[str, Any]], use: bool = True) -> dict[str, np.ndarray]:
    """The arrays stored under ``key`` in the priors' cache, or ``compute()`` (stored when
    ``use`` and the cache is on)."""
    use = use and PRIORS.folder is not None
    payload = PRIORS.get(key) if use else None
    if payload is not None:
        try:
            with np.load(io.BytesIO(payload), allow_pickle=False) as z:
                return {k: np.array(z[k]) for k in z.files}
        except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile):  # whole, but no archive
            PRIORS.discard(key, "not a numpy archive")
    out = {k: np.asarray(v) for k, v in compute().items()}
    if use:
        buf = io.BytesIO()
        np.savez(buf, allow_pickle=False, **out)
        PRIORS.put(key, buf.getvalue())
    return out


# ------------------------------------------------------------------------------ JAX's cache
def _configure_jax(folder: Path) -> None:
    """Point JAX's persistent compilation cache at ``folder`` (through :class:`_JaxStore`),
    unless JAX was given a cache folder of its own."""
    import jax  # deferred: jax (0.35 s); the host modules (priors, terrain) cache without it

    own = getattr(jax.config, "jax_compilation_cache_dir", None) or os.environ.get(
        "JAX_COMPILATION_CACHE_DIR"
    )
    if own and not _STATE.jax_installed:
        return
    jax.config.update("jax_compilation_cache_dir", str(folder))
    if "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS" not in os.environ:  # the user's choice stands
        jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_SECONDS)
    if not _STATE.jax_installed:
        _STATE.jax_installed = _install_jax_store()


def _install_jax_store() -> bool:
    """Make :class:`_JaxStore` JAX's cache (before its first compilation, which would set up
    JAX's own); ``False`` where JAX's interface differs or its cache was set up already."""
    try:  # deferred, like jax above; JAX's private cache interface (absent: another JAX)
        from jax._src import compilation_cache as cc
        from jax._src.compilation_cache_interface import CacheInterface
    except ImportError:
        return False
    if not all(hasattr(cc, a) for a in ("_cache", "_cache_initialized", "_cache_initialized_mutex")):
        return False

    class _JaxStore(CacheInterface):
        """JAX's ``CacheInterface`` over :data:`JAX`."""

        @property
        def _path(self):  # JAX logs it
            return JAX.folder

        def get(self, key: str) -> bytes | None:
            return JAX.get(key)

        def put(self, key: str, value: bytes) -> None:
            if JAX.folder is not None and not JAX.path(key).exists():
                JAX.put(key, value)

    with cc._cache_initialized_mutex:
        if cc._cache_initialized:
            return False
        cc._cache = _JaxStore()
        cc._cache_initialized = True
    return True
