"""sine_jax — a JAX-vectorised solver for multi-robot path planning (SINE and beyond)."""

from importlib.metadata import PackageNotFoundError, version

from . import _cache, _xla_flags  # noqa: F401 (_xla_flags: XLA_FLAGS, set before JAX's backend starts)
from . import priors as priors
from .algorithms import ALGORITHMS
from .bounds import Bound, lower_bound
from .export import routes_geojson, write_geojson, write_html, write_stops_csv
from .front import Front, FrontPoint, front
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
    read_fleet_csv,
    resolve_instance,
)
from .solution_io import read_json, read_solution_json, write_solution_json, write_tours
from .solver import InfeasibleError, Result, solve, solve_batch
from .terrain import Terrain

CACHE_DIR = _cache.enable()  # JAX's persistent compilation cache (SINE_JAX_NO_CACHE=1 disables)

try:
    __version__ = version("sine_jax")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["Evaluation", "Instance", "Problem", "__version__", "evaluate", "validate"]
__all__ += ["generators", "load_tour", "load_tsplib", "resolve_instance", "write_solution_json"]
__all__ += ["read_csv_coords", "read_csv_latlon", "read_csv_matrix", "read_solution_json", "write_tours"]
__all__ += ["read_fleet_csv"]
__all__ += ["Bound", "lower_bound", "read_json"]
__all__ += ["routes_geojson", "write_geojson", "write_html", "write_stops_csv"]
__all__ += ["ALGORITHMS", "InfeasibleError", "Result", "pareto", "priors", "solve", "solve_batch"]
__all__ += ["Front", "FrontPoint", "Terrain", "front"]
