"""HOST → DEVICE bridge: turn a Problem, a partition and the structural priors into the
colony's block layout and device arrays (:func:`prepare`).

Uses numpy for the arrays; the priors themselves are computed in :mod:`sine_jax.priors`.
The modules, lowest first (each imports only those below it; import-linter checks it):

* :mod:`.slots`: shape buckets (:func:`bucket`) and the slot map (:class:`Layout`);
* :mod:`.distances`: host distances, the choice of distances from coordinates
  (:func:`use_points`), nearest slots, the nearest-neighbour reference lengths;
* :mod:`.memory`: the memory model (:func:`memory_estimate`, :func:`check_memory`);
* :mod:`.options`: option checks (:func:`check_int`, :func:`ls_options`);
* :mod:`.arrays`: the colony's device arrays of a layout (:func:`build_arrays`);
* :mod:`.preparation`: :func:`prepare`, :class:`Prepared`, :func:`with_local_search`.
"""

from __future__ import annotations

from .arrays import FALLBACK_CAND, build_arrays
from .distances import (
    POINT_MIN_ENTRIES,
    nearest_neighbour_length,
    nearest_neighbour_points,
    nearest_slots,
    point_distances,
    point_kind,
    use_points,
)
from .memory import (
    DEVICE_BYTES_PER_ANT_SLOT,
    DEVICE_BYTES_PER_ENTRY,
    DEVICE_BYTES_PER_LS_ENTRY,
    HOST_BYTES_PER_ENTRY,
    HOST_BYTES_PER_LS_ENTRY,
    PRIOR_BYTES_PER_PAIR,
    SPARSE_BYTES_PER_CAND,
    SPARSE_CHUNK_BYTES,
    SPARSE_DEVICE_BYTES_PER_ENTRY,
    SPARSE_HOST_BYTES_PER_ENTRY,
    available_memory,
    check_memory,
    memory_estimate,
    peak_bytes,
)
from .options import LS_DEFAULTS, check_int, ls_options
from .preparation import SEED_TOURS, Prepared, prepare, with_local_search
from .slots import (
    AUTO_CAND_WIDTH,
    BUCKET_FINE,
    BUCKET_STEP,
    BUCKETS_PER_DOUBLING,
    DEFAULT_CAND,
    Layout,
    block_order,
    block_width,
    bucket,
    build_joint_layout,
    build_layout,
)

__all__ = [
    "AUTO_CAND_WIDTH",
    "BUCKETS_PER_DOUBLING",
    "BUCKET_FINE",
    "BUCKET_STEP",
    "DEFAULT_CAND",
    "DEVICE_BYTES_PER_ANT_SLOT",
    "DEVICE_BYTES_PER_ENTRY",
    "DEVICE_BYTES_PER_LS_ENTRY",
    "FALLBACK_CAND",
    "HOST_BYTES_PER_ENTRY",
    "HOST_BYTES_PER_LS_ENTRY",
    "LS_DEFAULTS",
    "POINT_MIN_ENTRIES",
    "PRIOR_BYTES_PER_PAIR",
    "SEED_TOURS",
    "SPARSE_BYTES_PER_CAND",
    "SPARSE_CHUNK_BYTES",
    "SPARSE_DEVICE_BYTES_PER_ENTRY",
    "SPARSE_HOST_BYTES_PER_ENTRY",
    "Layout",
    "Prepared",
    "available_memory",
    "block_order",
    "block_width",
    "bucket",
    "build_arrays",
    "build_joint_layout",
    "build_layout",
    "check_int",
    "check_memory",
    "ls_options",
    "memory_estimate",
    "nearest_neighbour_length",
    "nearest_neighbour_points",
    "nearest_slots",
    "peak_bytes",
    "point_distances",
    "point_kind",
    "prepare",
    "use_points",
    "with_local_search",
]
