"""Traced programs kept on disk (:mod:`jax.export`), so that a later process skips tracing.

JAX's persistent compilation cache (:mod:`sine_jax._cache`) stores compiled executables, but
every process still traces and lowers each program before it can look one up; for sine+'s
iterated local search that is about 0.8 s of a 2-second warm start at 50 targets. Here the
lowered program (StableHLO) of such a function is serialized once per shape and settings, under
the same cache folder (``…/exported``), and a later process deserializes it instead of tracing;
its compilation then hits the persistent cache as before.

The key holds everything the program depends on: the function's name, its static arguments,
the shapes, dtypes and tree structure of its arguments, the JAX version, the platform and a hash
of this package's source files (any edit of the code invalidates every entry; the entries of
other sources are removed the first time a process uses the folder). Entries are stored by
:mod:`sine_jax._cache` (atomic, checksummed, size-capped). Off when the caches are off (no
:func:`sine_jax.configure`, ``SINE_JAX_NO_CACHE=1``, or ``jax_enable_compilation_cache``
false) or for more than one device (sharded programs are traced as usual). An entry that does
not deserialize is removed with a warning and the program traced again.

Within a process the compiled programs are kept as well (:data:`MEMORY_MAX` of them, the least
recently used dropped first, under the same key; one device only), so a second solve of the
same shapes neither deserializes nor compiles again: about 0.5 s of a warm replan at 50
targets on 2 CPU cores. :func:`clear` empties it (the results never depend on it).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any

import jax
from jax import export

from . import _cache

_ROOT = Path(__file__).resolve().parent


@functools.lru_cache(maxsize=1)
def _source_hash() -> str:
    h = hashlib.sha256()
    for p in sorted(_ROOT.rglob("*.py")):
        h.update(p.relative_to(_ROOT).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


_REGISTERED: set[type] = set()


def _register(x: Any) -> None:
    """Let every NamedTuple class and registered dataclass (its static fields JSON-encoded) in
    ``x`` (a pytree of arguments) appear in an exported program's arguments and results
    (registered once per class)."""
    if isinstance(x, tuple) and hasattr(x, "_fields"):
        cls = type(x)
        if cls not in _REGISTERED:
            export.register_namedtuple_serialization(
                cls, serialized_name=f"{cls.__module__}.{cls.__qualname__}"
            )
            _REGISTERED.add(cls)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):  # a registered dataclass pytree
        dcls = type(x)
        if dcls not in _REGISTERED:
            export.register_pytree_node_serialization(
                dcls,
                serialized_name=f"{dcls.__module__}.{dcls.__qualname__}",
                serialize_auxdata=lambda aux: json.dumps(list(aux)).encode(),
                deserialize_auxdata=lambda b: tuple(json.loads(b.decode())),
            )
            _REGISTERED.add(dcls)
    if isinstance(x, (tuple, list)):
        for v in x:
            _register(v)
    elif isinstance(x, dict):
        for v in x.values():
            _register(v)


#: The most compiled programs one process keeps (:func:`compiled`; each is a few MB of code).
MEMORY_MAX = 16
_MEMORY: OrderedDict[str, Any] = OrderedDict()
_LOCK = threading.Lock()


def clear() -> None:
    """Forget the compiled programs this process keeps (the disk entries stay)."""
    with _LOCK:
        _MEMORY.clear()


def _signature(args: tuple) -> str:
    leaves, tree = jax.tree.flatten(args)
    avals = ",".join(f"{tuple(x.shape)}:{x.dtype}" for x in leaves)
    return f"{tree}|{avals}"


@functools.lru_cache(maxsize=1)
def _swept(folder) -> int:
    """Remove the entries of other package sources from ``folder`` (once per process and folder)."""
    return _cache.EXPORTED.sweep(lambda key: f"-{_source_hash()}-" in key)


def _key(name: str, args: tuple, static: dict[str, Any]) -> str:
    """The entry of ``name`` at ``args`` (shapes, dtypes, tree) and ``static``: on disk and in memory."""
    digest = hashlib.sha256(
        "|".join(
            [name, repr(sorted(static.items())), _signature(args), jax.__version__, jax.default_backend()]
        ).encode()
    ).hexdigest()[:32]
    return f"{name}-{_source_hash()}-{digest}"


def compiled(fun, name: str, args: tuple, static: dict[str, Any]):
    """``fun`` (a ``jax.jit`` function) lowered and compiled for ``args`` with keywords
    ``static``: the program this process compiled for the same key (one device), else from a
    stored export when there is one (no tracing), else traced, stored and compiled. Returns
    the compiled callable, called with the positional arguments only. The NamedTuples of
    ``args`` are registered for serialization here; results may use those classes too (a
    state in, the same state out)."""
    if len(jax.devices()) > 1:  # sharded programs: traced as usual, not kept
        return fun.lower(*args, **static).compile()
    key = _key(name, args, static)
    with _LOCK:
        if key in _MEMORY:
            _MEMORY.move_to_end(key)
            return _MEMORY[key]
    prog = _load_or_compile(fun, key, args, static)
    with _LOCK:
        _MEMORY[key] = prog
        while len(_MEMORY) > MEMORY_MAX:
            _MEMORY.popitem(last=False)
    return prog


def _load_or_compile(fun, key: str, args: tuple, static: dict[str, Any]):
    """The program of ``key`` deserialized from the disk store (else traced and stored there),
    compiled; traced and compiled without the store when the caches are off."""
    store = _cache.EXPORTED
    enabled = bool(getattr(jax.config, "jax_enable_compilation_cache", True))
    if store.folder is None or not enabled:
        return fun.lower(*args, **static).compile()
    _swept(store.folder)
    _register(args)
    data = store.get(key)
    exp = None
    if data is not None:
        try:
            exp = export.deserialize(bytearray(data))
        except (ValueError, RuntimeError, TypeError, ImportError):
            store.discard(key, "not a serialized program")
    if exp is None:
        exp = export.export(fun)(*args, **static)
        with contextlib.suppress(ImportError):  # flatbuffers missing: nothing to store
            store.put(key, exp.serialize())
    return jax.jit(exp.call).lower(*args).compile()
