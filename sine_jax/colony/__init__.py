"""DEVICE layer: partitioned colony construction and the colony engine (pure jnp)."""

from .construct import construct, logits
from .types import ColonyConfig, Params, ProblemArrays, State

__all__ = ["ColonyConfig", "Params", "ProblemArrays", "State", "construct", "logits"]
