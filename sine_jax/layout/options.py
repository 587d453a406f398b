"""Validation of the preparation's options: integers (:func:`check_int`) and the
``local_search=`` switch (:func:`ls_options`)."""

from __future__ import annotations

import numpy as np


def check_int(name: str, v, lo: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
        raise ValueError(f"{name}: must be an integer >= {lo}, got {v!r}")
    return int(v)


#: ``local_search=True``: the iteration's 2 best solutions (and the best-so-far), ≤ 100 moves each.
LS_DEFAULTS = {"ants": 2, "moves": 100}


def ls_options(local_search) -> dict | None:
    """Parse ``local_search=``: ``None`` / ``False`` (off), ``True`` (:data:`LS_DEFAULTS`), an
    int (that many iteration-best solutions), or a dict with ``ants``, ``moves`` and ``inter``
    (moves between robots; default: on with joint allocation, which it needs)."""
    if local_search is None or local_search is False:
        return None
    if local_search is True:
        return dict(LS_DEFAULTS)
    if isinstance(local_search, (int, np.integer)):
        return {**LS_DEFAULTS, "ants": check_int("local_search", local_search)}
    if isinstance(local_search, dict):
        unknown = set(local_search) - {"ants", "moves", "inter"}
        if unknown:
            raise ValueError(f"local_search: unknown key(s) {sorted(unknown)}; known: ants, moves, inter")
        out = dict(LS_DEFAULTS)
        for k in ("ants", "moves"):
            if k in local_search:
                out[k] = check_int(f"local_search.{k}", local_search[k])
        if "inter" in local_search:
            if not isinstance(local_search["inter"], (bool, np.bool_)):
                raise ValueError(f"local_search.inter: must be a bool, got {local_search['inter']!r}")
            out["inter"] = bool(local_search["inter"])
        return out
    raise ValueError(
        f"local_search: expected None, a bool, an int (solutions per iteration) or a dict "
        f"with ants / moves / inter, got {local_search!r}"
    )
