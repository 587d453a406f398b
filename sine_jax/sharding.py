"""Spread a batch of runs over ``jax.devices()`` (data parallel over the batch axis).

``solve_batch`` stacks seeds × parameter values on a leading axis; here that axis is padded to
a multiple of the device count and placed with a ``NamedSharding`` over a 1-D mesh, while the
problem arrays are replicated. The jit-compiled, ``vmap``-ed iteration is then partitioned by
XLA's SPMD partitioner: each device runs its slice, with results identical to one device.

Multi-host: call ``jax.distributed.initialize()`` in every process before the first solve; the
mesh then spans ``jax.devices()`` of all hosts (see README "Many devices").
"""

from __future__ import annotations

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec


def n_devices() -> int:
    return len(jax.devices())


def padded_size(n: int, n_dev: int | None = None) -> int:
    """``n`` rounded up to a multiple of the device count."""
    d = n_dev or n_devices()
    return -(-n // d) * d


def mesh() -> Mesh:
    return Mesh(np.asarray(jax.devices()), ("batch",))


def put_batched(tree, enabled: bool = True):
    """Place a pytree whose leaves have a leading batch axis (a multiple of the device count)
    sharded over that axis; unchanged on one device or when ``enabled`` is false."""
    if not enabled or n_devices() == 1:
        return tree
    s = NamedSharding(mesh(), PartitionSpec("batch"))
    return jax.device_put(tree, s)


def put_replicated(tree, enabled: bool = True):
    """Replicate a pytree on every device (no-op on one device)."""
    if not enabled or n_devices() == 1:
        return tree
    return jax.device_put(tree, NamedSharding(mesh(), PartitionSpec()))
