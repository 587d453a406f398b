"""The run settings of ``solve``, ``pareto`` and ``compare`` (``--ants``, ``--iters``,
``--param``, …) as the keywords of :func:`sine_jax.solve`, checked before any work."""

from __future__ import annotations

import sys
from typing import Any

from ..algorithms import ALGORITHMS, get
from ..objectives import check_lam_mu
from ..solver import DEFAULT_N_ITERS, check_settings
from .base import UsageError, param_pairs

#: The keywords of :func:`run_kwargs` that are run settings, not Params or algorithm options.
RUN_KEYS = frozenset(
    {"n_ants", "n_iters", "time_limit", "partition", "candidates", "chunk", "progress", "local_search"}
)


def run_kwargs(args) -> dict[str, Any]:
    """The keywords of :func:`sine_jax.solve` from the run arguments: the run settings and
    every ``--param`` (known to some registered algorithm), ``--lam`` and ``--mu``."""
    params = param_pairs(args.param)
    known = sorted({f for spec in ALGORITHMS.values() for f in spec.config._fields})
    unknown = sorted(set(params) - set(known))
    if unknown:
        raise UsageError(f"param: unknown parameter {unknown[0]!r}; known: {', '.join(known)}")
    lam = getattr(args, "lam", None)
    if lam is not None:
        params["lam"] = lam
    if args.mu is not None:
        params["mu"] = args.mu
    check_lam_mu(params.get("lam", 0.5), params.get("mu", 0.0))
    cand: int | str = args.candidates
    if cand != "auto":
        try:
            cand = int(cand)
        except ValueError:
            raise UsageError(f"candidates: expected an integer or 'auto', got {cand!r}") from None
    if args.time_limit is not None and not args.time_limit > 0:
        raise UsageError(f"time-limit: must be > 0 seconds, got {args.time_limit}")
    progress = args.progress if args.progress is not None else sys.stderr.isatty()
    if args.local_search < 0:
        raise UsageError(f"local-search: must be >= 0 solutions per iteration, got {args.local_search}")
    if args.local_search:
        params["local_search"] = args.local_search
    return dict(
        n_ants=args.ants,
        n_iters=DEFAULT_N_ITERS if args.iters is None else args.iters,  # the API's default
        time_limit=args.time_limit,
        partition=args.partition,
        candidates=cand,
        chunk=args.chunk,
        progress=progress,
        **params,
    )


def for_algorithm(name: str, kw: dict) -> dict:
    """``kw`` with only the config fields of ``name`` (``--param`` values given to a
    ``compare`` apply to the algorithms that read them)."""
    fields = set(ALGORITHMS[name].config._fields) | {"lam", "mu"}
    opts = ALGORITHMS[name].options
    keep = fields | RUN_KEYS | (set(opts._fields) if opts is not None else set())
    return {k: v for k, v in kw.items() if k in keep}


def check_algorithm_settings(algorithm: str, kw: dict) -> None:
    """Every setting of a run of ``algorithm`` with the run keywords ``kw``, before any work
    (:func:`sine_jax.solver.check_settings`)."""
    get(algorithm)  # an unknown name: its own message
    kwa = for_algorithm(algorithm, kw)
    params = {k: v for k, v in kwa.items() if k not in RUN_KEYS}  # the Params / option keywords
    check_settings(algorithm, kwa.get("n_ants", 50), kwa.get("partition"), kwa.get("local_search"), **params)
