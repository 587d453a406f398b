"""sine_jax — a JAX-vectorised solver for multi-robot path planning (SINE and beyond)."""

from . import priors as priors
from .objectives import Evaluation, evaluate, validate
from .problem import (
    Instance,
    Problem,
    generators,
    load_tour,
    load_tsplib,
    read_csv_coords,
    read_csv_latlon,
    read_csv_matrix,
    read_solution_json,
    resolve_instance,
    write_solution_json,
    write_tours,
)

__version__ = "0.1.0"

__all__ = ["Instance", "Problem", "Evaluation", "evaluate", "validate", "__version__"]
__all__ += ["generators", "load_tsplib", "load_tour", "resolve_instance", "write_solution_json"]
__all__ += ["write_tours", "read_solution_json", "read_csv_coords", "read_csv_latlon", "read_csv_matrix"]
