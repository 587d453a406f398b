"""HOST layer: instances, readers, generators and the multi-robot problem."""

from .instance import MAX_DENSE_NODES, Instance, pair_distances
from .problem import Problem, as_routes

__all__ = ["Instance", "Problem", "MAX_DENSE_NODES", "pair_distances", "as_routes"]
