"""HOST layer: instances, readers, generators and the multi-robot problem."""

from . import generators
from .generators import resolve_instance
from .instance import MAX_DENSE_NODES, Instance, pair_distances
from .io import (
    read_csv,
    read_csv_coords,
    read_csv_latlon,
    read_csv_matrix,
    read_solution_json,
    write_solution_json,
    write_tours,
)
from .problem import Problem, as_routes
from .tsplib import TSPLIBError, load_tour, load_tsplib, parse_tsplib, write_tsplib

__all__ = [
    "Instance",
    "Problem",
    "MAX_DENSE_NODES",
    "pair_distances",
    "as_routes",
    "generators",
    "resolve_instance",
    "load_tsplib",
    "load_tour",
    "parse_tsplib",
    "write_tsplib",
    "TSPLIBError",
    "read_csv",
    "read_csv_coords",
    "read_csv_latlon",
    "read_csv_matrix",
    "read_solution_json",
    "write_solution_json",
    "write_tours",
]
