"""HOST driver: ``solve`` / ``solve_batch`` over the one loop (:mod:`.loop`), the
:class:`Result` and Ctrl-C handling (sharding over devices: :mod:`sine_jax.sharding`)."""

from ..layout import Prepared, prepare
from .api import DEFAULT_N_ITERS, check_settings, params_for, solve, solve_batch
from .result import InfeasibleError, Result, result_from_routes

__all__ = [
    "DEFAULT_N_ITERS",
    "InfeasibleError",
    "Prepared",
    "Result",
    "check_settings",
    "params_for",
    "prepare",
    "result_from_routes",
    "solve",
    "solve_batch",
]
