"""DEVICE layer: pheromone update rules (init/update pairs composed with chain())."""

from .base import Batch, Rule, add_edges, chain, edge_deposit, stateless

__all__ = ["Batch", "Rule", "add_edges", "chain", "edge_deposit", "stateless"]
