"""HOST driver: ``solve`` / ``solve_batch`` over the one loop (:mod:`.loop`), the
:class:`Result` and Ctrl-C handling (sharding over devices: :mod:`sine_jax.sharding`)."""

from ..layout import Prepared, prepare
from . import stop
from .api import DEFAULT_N_ITERS, check_settings, params_for, solve, solve_batch
from .result import InfeasibleError, Result, result_from_routes
from .stop import AnyOf, MaxIterations, MaxRuntime, NoImprovement

__all__ = [
    "DEFAULT_N_ITERS",
    "AnyOf",
    "InfeasibleError",
    "MaxIterations",
    "MaxRuntime",
    "NoImprovement",
    "Prepared",
    "Result",
    "check_settings",
    "params_for",
    "prepare",
    "result_from_routes",
    "solve",
    "solve_batch",
    "stop",
]
