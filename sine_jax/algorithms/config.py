"""Each algorithm's configuration: a frozen, validated dataclass of the numbers it reads.

:func:`config_type` makes one per registered algorithm (``sj.ALGORITHMS["acs"].config``):
its fields are only those the algorithm's programs read (and λ, μ, which score its answer),
each with the algorithm's default, and its values are validated once, when it is built,
against the ranges of the Params family behind it (``Params.checked()``: a ``ValueError``
naming the field and the value). It is frozen and hashable (every field a Python float).

The compiled programs of a family take one pytree shape — the flat
:class:`~sine_jax.colony.types.Params` NamedTuple for the colonies, ``GAParams`` and
``SAParams`` for the population searches — so that a batch ``vmap``-s over any field without
recompiling: :meth:`AlgorithmConfig.params` builds it, the fields an algorithm does not read
at the values it fixes (:attr:`AlgorithmConfig.fixed`). For example::

    cfg = sj.ALGORITHMS["acs"].config(rho=0.3)  # ValueError for rho=0, or for kappa=1 (not ACS's)
    sj.solve(prob, "acs", config=cfg)           # the run of sj.solve(prob, "acs", rho=0.3)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np


@dataclasses.dataclass(frozen=True)
class AlgorithmConfig:
    """The base of every algorithm's config type (made by :func:`config_type`).

    Class attributes:
      algorithm: the registered algorithm's name.
      family: the Params NamedTuple class its programs take (the device pytree).
      fixed: values of the family's fields the config does not hold (the algorithm's
        defaults for them; the others keep the family's defaults).
      _fields: the config's field names (as a NamedTuple's ``_fields``).
    """

    algorithm: ClassVar[str] = ""
    family: ClassVar[Any] = None
    fixed: ClassVar[Mapping[str, float]] = MappingProxyType({})
    _fields: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        for name in self._fields:
            v = getattr(self, name)
            if not isinstance(v, (str, bytes)) and np.ndim(v) != 0:  # a string: not a number
                raise ValueError(f"{name}: must be one number, got {v!r}")
        self.params().checked()  # the family's own ranges (ValueError naming field and value)
        for name in self._fields:
            object.__setattr__(self, name, float(getattr(self, name)))

    @classmethod
    def check_names(cls, kw: Mapping[str, Any]) -> None:
        """``ValueError`` naming the first keyword of ``kw`` that is no field of the config
        (a number the algorithm does not read) and the algorithm."""
        for k in kw:
            if k not in cls._fields:
                raise ValueError(
                    f"params: unknown parameter {k!r} for {cls.algorithm!r}; known: {', '.join(cls._fields)}"
                )

    @classmethod
    def from_kwargs(cls, kw: Mapping[str, Any]) -> AlgorithmConfig:
        """The config from keywords (:meth:`check_names`, then validated as it is built)."""
        cls.check_names(kw)
        return cls(**kw)

    def params(self) -> Any:
        """The device pytree (the family's NamedTuple) of this config: its fields, the
        algorithm's :attr:`fixed` values and the family's defaults for the rest (validated
        when the config was built, not again here)."""
        values = {name: getattr(self, name) for name in self._fields}
        return self.family(**{**self.fixed, **values})

    def replace(self, **changes: Any) -> AlgorithmConfig:
        """A copy with ``changes`` (validated as at construction)."""
        return dataclasses.replace(self, **changes)


def _class_name(algorithm: str) -> str:
    """``"sine+"`` → ``"SinePlusConfig"``, ``"ar-aco"`` → ``"ArAcoConfig"``."""
    words = algorithm.replace("+", "-plus").split("-")
    return "".join(w.capitalize() for w in words) + "Config"


def config_type(algorithm: str, family, uses: tuple[str, ...], defaults: Mapping[str, float]) -> type:
    """The frozen config dataclass of ``algorithm``: the fields ``uses`` of the Params class
    ``family`` (``float``, defaulting to ``defaults`` or the family's own), the rest of
    ``defaults`` held fixed (``ValueError`` naming a name that is no field of ``family``)."""
    unknown = sorted((set(uses) | set(defaults)) - set(family._fields))
    if unknown:
        raise ValueError(f"params: {unknown} are not fields of {family.__name__} ({algorithm!r})")
    base = family(**defaults)
    order = tuple(f for f in family._fields if f in uses)
    fields = [(f, float, dataclasses.field(default=float(getattr(base, f)))) for f in order]
    namespace = {
        "algorithm": algorithm,
        "family": family,
        "fixed": MappingProxyType({k: v for k, v in defaults.items() if k not in uses}),
        "_fields": order,
        "__doc__": f"The configuration of {algorithm!r}: {', '.join(order)} (see :class:`AlgorithmConfig`).",
    }
    cls = dataclasses.make_dataclass(
        _class_name(algorithm), fields, bases=(AlgorithmConfig,), namespace=namespace, frozen=True
    )
    cls.__module__ = __name__
    return cls
