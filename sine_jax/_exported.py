"""Traced programs kept on disk (:mod:`jax.export`), so that a later process skips tracing.

JAX's persistent compilation cache (:mod:`sine_jax._cache`) stores compiled executables, but
every process still traces and lowers each program before it can look one up; for sine+'s
iterated local search that is about 0.8 s of a 2-second warm start at 50 targets. Here the
lowered program (StableHLO) of such a function is serialized once per shape and settings, under
the same cache folder (``…/exported``), and a later process deserializes it instead of tracing;
its compilation then hits the persistent cache as before.

The key holds everything the program depends on: the function's name, its static arguments,
the shapes, dtypes and tree structure of its arguments, the JAX version, the platform and a hash
of this package's source files (any edit of the code invalidates every entry). Off when the
compilation cache is off (``SINE_JAX_NO_CACHE=1``, or ``jax_enable_compilation_cache``
false) or for more than one device (sharded
programs are traced as usual). A file that cannot be read or written is ignored: the program is
traced instead.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
from pathlib import Path
from typing import Any

import jax
from jax import export

from . import _cache
from ._files import atomic_write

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


def _signature(args: tuple) -> str:
    leaves, tree = jax.tree.flatten(args)
    avals = ",".join(f"{tuple(x.shape)}:{x.dtype}" for x in leaves)
    return f"{tree}|{avals}"


def compiled(fun, name: str, args: tuple, static: dict[str, Any]):
    """``fun`` (a ``jax.jit`` function) lowered and compiled for ``args`` with keywords
    ``static``, from a stored export when there is one (no tracing), else traced, stored and
    compiled. Returns the compiled callable, called with the positional arguments only.
    The NamedTuples of ``args`` are registered for serialization here; results may use those
    classes too (a state in, the same state out)."""
    root = _cache.cache_dir()
    folder = root.parent / "exported" if root is not None else None
    enabled = bool(getattr(jax.config, "jax_enable_compilation_cache", True))
    if folder is None or not enabled or len(jax.devices()) > 1:
        return fun.lower(*args, **static).compile()
    key = hashlib.sha256(
        "|".join(
            [name, repr(sorted(static.items())), _signature(args), jax.__version__,
             jax.default_backend(), _source_hash()]
        ).encode()
    ).hexdigest()[:32]  # fmt: skip
    path = folder / f"{name}-{key}.bin"
    _register(args)
    try:
        exp = export.deserialize(bytearray(path.read_bytes()))
    except (OSError, ValueError, RuntimeError, TypeError, ImportError):  # none yet, or unreadable
        exp = export.export(fun)(*args, **static)
        with contextlib.suppress(OSError, ImportError):
            data = exp.serialize()
            atomic_write(path, lambda f: f.write(data), binary=True)
    return jax.jit(exp.call).lower(*args).compile()
