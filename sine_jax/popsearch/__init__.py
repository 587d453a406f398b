"""DEVICE layer: population searches that are not colonies (GA, SA), run batched on device.

Each driver (:class:`~sine_jax.popsearch.ga.GADriver`, :class:`~sine_jax.popsearch.sa.SADriver`)
exposes ``init_state``, ``iteration`` and ``run_chunk`` with the colony driver's signatures
(:mod:`sine_jax.search.colony`), so :func:`sine_jax.solve` / :func:`sine_jax.solve_batch` run
them unchanged (same chunked scan, stopping, history and :class:`~sine_jax.solver.Result`).
They work on the same fixed partition and local-block arrays as the colonies.
"""

from .ga import GADriver, GAParams
from .sa import SADriver, SAParams

__all__ = ["GADriver", "GAParams", "SADriver", "SAParams"]
