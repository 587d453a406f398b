"""HOST layer: instances, readers, generators and the multi-robot problem."""

from . import generators
from .csv import read_csv, read_csv_coords, read_csv_latlon, read_csv_matrix, read_fleet_csv
from .generators import resolve_instance
from .instance import MAX_DENSE_NODES, Instance, pair_distances
from .problem import Problem, as_routes
from .targets_csv import read_targets_csv
from .tsplib import TSPLIBError, load_tour, load_tsplib, parse_tsplib, write_tsplib
from .vrptw import load_vrptw, parse_vrptw

__all__ = [
    "MAX_DENSE_NODES",
    "Instance",
    "Problem",
    "TSPLIBError",
    "as_routes",
    "generators",
    "load_tour",
    "load_tsplib",
    "load_vrptw",
    "pair_distances",
    "parse_tsplib",
    "parse_vrptw",
    "read_csv",
    "read_csv_coords",
    "read_csv_latlon",
    "read_csv_matrix",
    "read_fleet_csv",
    "read_targets_csv",
    "resolve_instance",
    "write_tsplib",
]
