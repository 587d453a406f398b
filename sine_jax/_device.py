"""Host arrays onto the default device without compiling anything.

``jnp.asarray`` of a numpy array compiles (and runs) a copy program per shape and dtype in JAX
≥ 0.10, so building a run's ~30 device arrays with it cost a warm 50-target solve about 0.3 s
of compilation or cache loads; :func:`put` is a plain transfer.
"""

from __future__ import annotations

import jax
import numpy as np


def put(x, dtype=None) -> jax.Array:
    """``x`` (array-like) as a device array of ``dtype`` (default: its own, canonicalised as
    JAX does: int64 → int32, float64 → float32 unless x64 is on), cast on the host."""
    return jax.device_put(np.asarray(x, dtype=dtype))
