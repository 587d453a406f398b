"""sine_jax — a JAX-vectorised solver for multi-robot path planning (SINE and beyond)."""

from .objectives import Evaluation, evaluate, validate
from .problem import Instance, Problem

__version__ = "0.1.0"

__all__ = ["Instance", "Problem", "Evaluation", "evaluate", "validate", "__version__"]
