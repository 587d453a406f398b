"""Ranges of tunable numbers, checked on the host: each Params family holds its own
(:data:`sine_jax.colony.types.PARAM_RANGES`, the GA's and SA's beside their classes)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

#: ``(low, high, low open, high open)``: every value must be finite, but where the upper bound
#: is a closed inf.
Range = tuple[float, float, bool, bool]
#: Any finite number.
ANY: Range = (-np.inf, np.inf, True, True)


def check_value(name: str, value, rng: Range = ANY) -> None:
    """``ValueError`` naming ``name`` and ``value`` unless every element of ``value`` is a
    number in ``rng``."""
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, got {value!r}") from None
    lo, hi, lo_open, hi_open = rng
    inf_ok = hi == np.inf and not hi_open
    bad = np.isnan(v) | (np.isinf(v) & ~(inf_ok & (v > 0)))
    bad |= ((v <= lo) if lo_open else (v < lo)) | ((v >= hi) if hi_open else (v > hi))
    if np.any(bad):
        lb, rb = "(" if lo_open else "[", ")" if hi_open else "]"
        what = "lie" if inf_ok else "be finite and lie"
        raise ValueError(f"{name}: must {what} in {lb}{lo:g}, {hi:g}{rb}, got {value!r}")


def check_fields(params, ranges: Mapping[str, Range], skip: tuple[str, ...] = ("lam", "mu")) -> None:
    """Every field of the NamedTuple ``params`` but ``skip`` against its range in ``ranges``
    (:data:`ANY` where it has none)."""
    for name in params._fields:
        if name not in skip:
            check_value(name, getattr(params, name), ranges.get(name, ANY))
