"""DEVICE layer: partitioned colony construction (pure jnp); the engine that drives it is
:mod:`sine_jax.search`."""

from .construct import construct, logits
from .types import ColonyConfig, Params, ProblemArrays, State

__all__ = ["ColonyConfig", "Params", "ProblemArrays", "State", "construct", "logits"]
