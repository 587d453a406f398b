"""Distances computed on device from coordinates, in place of a dense matrix.

A dense ``(…, N, N)`` float32 matrix of slot distances is what the colony (``(m, W, W)``) and
the local search (``(N, N)``) index pointwise. At 100 000 targets neither fits in memory
(``N²`` = 10¹⁰ entries), so for the plain planar metrics the same values are computed where
they are read: :class:`PointDistances` holds the slots' coordinates and answers ``D[a, b]``
(and ``D[k, u, v]`` for blocks) like the matrix would, for any broadcast index arrays.

Semantics match :func:`sine_jax.problem.problem.slot_distances` for what it covers: padding
slots (``valid`` false) are at distance 0 from everything, a slot from itself at 0, and a
depot copy stands for its node (the routes are closed, so arriving at a robot's start slot is
arriving at its end). Values agree with the float32 cast of the host's float64 distances to
float32 rounding (computed in float32; TSPLIB's integer rounding is applied to that value, so
a distance within float32 rounding of a half integer may round the other way).

Which problems use it is the host's choice (:func:`sine_jax.layout.use_points`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

#: The planar metrics computed on device: ``(instance metric, rounding)`` → kind.
KINDS = ("euclidean", "euclidean-nint", "ceil", "manhattan", "manhattan-nint", "max", "max-nint")


def _nint(x):
    return jnp.floor(x + 0.5)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PointDistances:
    """Distances between slots from their coordinates (a drop-in for a dense matrix read
    pointwise). ``xy``: ``(*lead, N, 2)`` float32 coordinates of the slots of each block;
    ``valid``: ``(*lead, N)`` real slots; ``scale``: ``lead``-shaped factor per block (time per
    unit of length, ``1 / speed``). ``kind``: one of :data:`KINDS` (static)."""

    xy: jax.Array
    valid: jax.Array
    scale: jax.Array
    kind: str = dataclasses.field(metadata={"static": True}, default="euclidean")

    @property
    def shape(self) -> tuple[int, ...]:
        return (*self.xy.shape[:-1], self.xy.shape[-2])

    @property
    def dtype(self):
        return jnp.float32

    def _pair(self, pa, pb):
        # x and y apart (a reduction over an axis of 2 vectorises badly on the CPU)
        dx, dy = pa[..., 0] - pb[..., 0], pa[..., 1] - pb[..., 1]
        base = self.kind.split("-")[0]
        if base in ("euclidean", "ceil"):
            v = jnp.sqrt(dx * dx + dy * dy)
            if base == "ceil":
                return jnp.ceil(v)
            return _nint(v) if self.kind.endswith("nint") else v
        dx, dy = jnp.abs(dx), jnp.abs(dy)
        if base == "manhattan":
            v = dx + dy
            return _nint(v) if self.kind.endswith("nint") else v
        if self.kind.endswith("nint"):
            return jnp.maximum(_nint(dx), _nint(dy))
        return jnp.maximum(dx, dy)

    def __getitem__(self, idx):
        """``D[*lead, a, b]``: every index an integer array (broadcast together)."""
        lead = tuple(idx[:-2])
        ia, ib = (*lead, idx[-2]), (*lead, idx[-1])
        ok = self.valid[ia] & self.valid[ib]
        d = self._pair(self.xy[ia], self.xy[ib])
        s = self.scale[lead] if lead else self.scale
        return jnp.where(ok, d * s, 0.0)

    def rows(self, *idx):
        """``D[*lead, a, :]``: the whole rows of slots ``a`` (indices broadcast), shape
        ``(*broadcast, N)``."""
        lead = tuple(idx[:-1])
        ia = (*lead, idx[-1])
        blk = self.xy[lead] if lead else self.xy  # (*b, N, 2)
        vb = self.valid[lead] if lead else self.valid
        pa = self.xy[ia]  # (*b, 2)
        d = self._pair(pa[..., None, :], blk)
        s = self.scale[lead] if lead else self.scale
        ok = self.valid[ia][..., None] & vb
        return jnp.where(ok, d * jnp.asarray(s)[..., None], 0.0)


def rows(dist, *idx) -> jax.Array:
    """Whole distance rows of a dense matrix or a :class:`PointDistances`: ``dist[*idx, :]``."""
    if isinstance(dist, PointDistances):
        return dist.rows(*idx)
    return dist[tuple(idx)]


def pairs(dist, a, b) -> jax.Array:
    """``dist[a, b]`` of a dense ``(N, N)`` matrix or a :class:`PointDistances`, for index
    arrays known to lie in ``0 … N − 1``. On a matrix it reads the flat array with clipped
    indices: on a CPU half the time of ``dist[a, b]``, which normalises negative indices and
    gathers in two dimensions (1 200 × 1 200 float32, 12 000 pairs: 36 against 62 µs)."""
    if isinstance(dist, PointDistances):
        return dist[a, b]
    n = dist.shape[-1]
    return jnp.take(dist.reshape(-1), a * n + b, mode="clip")
