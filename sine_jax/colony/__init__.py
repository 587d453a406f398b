"""DEVICE layer: partitioned colony construction (pure jnp)."""

from .construct import construct, logits, tour_lengths
from .types import ColonyConfig, Params, ProblemArrays, State

__all__ = ["ColonyConfig", "Params", "ProblemArrays", "State", "construct", "logits", "tour_lengths"]
