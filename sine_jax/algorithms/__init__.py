"""The registry of named algorithms: each one a configuration of shared pieces.

:data:`ALGORITHMS` is built here from the spec values of :mod:`.colonies` (SINE, the paper's
baselines, GA, SA) and :mod:`.sine_plus`; nothing registers itself on import. Tests, the CLI
and the experiments loop over it. Each value is one algorithm object
(:class:`~.spec.AlgorithmSpec`) with its own config type (:mod:`.config`).
"""

from __future__ import annotations

from types import MappingProxyType

from . import colonies, sine_plus
from .config import AlgorithmConfig
from .spec import AlgorithmSpec, Phase


def _registry(*specs: AlgorithmSpec):
    out: dict[str, AlgorithmSpec] = {}
    for s in specs:
        if s.name in out:
            raise ValueError(f"algorithm: {s.name!r} is registered twice")
        out[s.name] = s
    return MappingProxyType(out)


#: name -> :class:`AlgorithmSpec`, read-only.
ALGORITHMS = _registry(*colonies.SPECS, sine_plus.SPEC)


def get(name: str) -> AlgorithmSpec:
    """Look up an algorithm by name (``ValueError`` naming the known ones otherwise)."""
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise ValueError(f"algorithm: unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}") from None


__all__ = ["ALGORITHMS", "AlgorithmConfig", "AlgorithmSpec", "Phase", "get"]
