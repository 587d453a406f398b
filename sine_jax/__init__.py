"""sine_jax — a JAX-vectorised solver for multi-robot path planning (SINE and beyond)."""

from . import plus as plus  # registers "sine+"
from . import priors as priors
from .algorithms import ALGORITHMS
from .bounds import Bound, lower_bound
from .objectives import Evaluation, evaluate, validate
from .pareto import pareto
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
from .solver import Result, solve, solve_batch

__version__ = "0.1.0"

__all__ = ["Instance", "Problem", "Evaluation", "evaluate", "validate", "__version__"]
__all__ += ["generators", "load_tsplib", "load_tour", "resolve_instance", "write_solution_json"]
__all__ += ["write_tours", "read_solution_json", "read_csv_coords", "read_csv_latlon", "read_csv_matrix"]
__all__ += ["Bound", "lower_bound"]
__all__ += ["ALGORITHMS", "Result", "solve", "solve_batch", "pareto", "plus", "priors"]
