"""Spread a batch of runs over ``jax.devices()`` (data parallel over the batch axis).

``solve_batch`` stacks seeds × parameter values on a leading axis; here that axis is padded to
a multiple of the device count and placed with a ``NamedSharding`` over a 1-D mesh, while the
problem arrays are replicated. The jit-compiled, ``vmap``-ed iteration is then partitioned by
XLA's SPMD partitioner: each device runs its slice, with results identical to one device.

Multi-host: call ``jax.distributed.initialize()`` in every process before the first solve; the
mesh then spans ``jax.devices()`` of all hosts (see README "Many devices"). Every process
passes the same host values (the same call), each places the slices of its own devices
(:func:`jax.make_array_from_callback`), and results come back to every process whole
(:func:`to_host`: ``process_allgather``).
"""

from __future__ import annotations

import jax
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding, PartitionSpec


def n_devices() -> int:
    return len(jax.devices())


def padded_size(n: int, n_dev: int | None = None) -> int:
    """``n`` rounded up to a multiple of the device count."""
    d = n_dev or n_devices()
    return -(-n // d) * d


def mesh() -> Mesh:
    return Mesh(np.asarray(jax.devices()), ("batch",))


def _place(x, s: NamedSharding):
    """One leaf on sharding ``s``: ``device_put`` in one process; across processes each builds
    its own devices' slices from the (identical) host value — PRNG keys through their data."""
    if jax.process_count() == 1:
        return jax.device_put(x, s)
    if isinstance(x, jax.Array) and jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key):
        data = _place(jax.random.key_data(x), s)
        return jax.jit(lambda d: jax.random.wrap_key_data(d, impl=jax.random.key_impl(x)), out_shardings=s)(
            data
        )
    h = np.asarray(x)
    return jax.make_array_from_callback(h.shape, s, lambda idx: h[idx])


def put_batched(tree, enabled: bool = True):
    """Place a pytree whose leaves have a leading batch axis (a multiple of the device count)
    sharded over that axis; unchanged on one device or when ``enabled`` is false."""
    if not enabled or n_devices() == 1:
        return tree
    s = NamedSharding(mesh(), PartitionSpec("batch"))
    return jax.tree.map(lambda x: _place(x, s), tree)


def put_replicated(tree, enabled: bool = True):
    """Replicate a pytree on every device (no-op on one device)."""
    if not enabled or n_devices() == 1:
        return tree
    s = NamedSharding(mesh(), PartitionSpec())
    return jax.tree.map(lambda x: _place(x, s), tree)


def to_host(x) -> np.ndarray:
    """A device array as numpy, whole: gathered from every process when it spans several."""
    if isinstance(x, jax.Array) and not x.is_fully_addressable:
        return np.asarray(multihost_utils.process_allgather(x, tiled=True))
    return np.asarray(x)
