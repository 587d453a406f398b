"""sine_jax — a JAX-vectorised solver for multi-robot path planning (SINE and beyond).

The names below are imported when first used (PEP 562), so ``import sine_jax`` costs a few
milliseconds and changes nothing outside the package; a program that solves calls
:func:`configure` first (disk caches, XLA's CPU kernels).
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import sys
import types
from pathlib import Path
from typing import TYPE_CHECKING, Any

#: Public functions named like the modules that define them (``sj.front`` in
#: ``sine_jax.front``, ``sj.pareto`` in ``sine_jax.pareto``).
_FUNCTIONS = frozenset({"front", "pareto"})


class _Package(types.ModuleType):
    """This package's module type: importing ``sine_jax.front`` or ``sine_jax.pareto`` (which
    binds a submodule to its parent's attribute) leaves ``sj.front`` / ``sj.pareto`` the
    functions; the modules stay importable by name."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _FUNCTIONS and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


def _public_names() -> dict[str, str]:
    """Public name → the module that defines it, read from the ``if TYPE_CHECKING:`` imports
    at the end of this file: the one list of the public API, which type checkers and editors
    read as it stands and which this reads with :mod:`ast` (about a millisecond), the way
    ``lazy_loader.attach_stub`` reads a stub. ``from . import priors`` is the subpackage."""
    tree = ast.parse(Path(__file__).read_text(encoding="utf-8"))
    block = next(n for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING")
    out = {}
    for node in block.body:
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                out[alias.asname or alias.name] = f".{node.module or alias.name}"
    return out


_EXPORTS = _public_names()
__all__ = sorted([*_EXPORTS, "__version__"])


def __getattr__(name: str) -> Any:
    """A public name, or a submodule (``sine_jax.layout``), imported on first use."""
    value: Any
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value = version("sine_jax")
        except PackageNotFoundError:  # a source tree that was never installed
            value = "0+unknown"
    elif name in _EXPORTS:
        module = importlib.import_module(_EXPORTS[name], __name__)
        own = module.__name__ == f"{__name__}.{name}" and name not in _FUNCTIONS
        value = module if own else getattr(module, name)
    elif not name.startswith("__") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


if TYPE_CHECKING:  # the public API: what the names are for type checkers and editors, and where
    # __getattr__ imports them from (_public_names reads these lines)
    from . import priors as priors
    from ._configure import Configuration, configure
    from .algorithms import ALGORITHMS
    from .bounds import Bound, lower_bound
    from .export import routes_geojson, write_geojson, write_html, write_stops_csv
    from .front import Front, FrontPoint, front, read_front_json, write_front_html
    from .objectives import Evaluation, evaluate, validate
    from .pareto import pareto
    from .problem import (
        Instance,
        Problem,
        generators,
        load_tour,
        load_tsplib,
        load_vrptw,
        read_csv_coords,
        read_csv_latlon,
        read_csv_matrix,
        read_fleet_csv,
        read_targets_csv,
        resolve_instance,
    )
    from .solution_io import read_json, read_solution_json, write_solution_json, write_tours
    from .solver import InfeasibleError, Result, solve, solve_batch
    from .solver.replan import ReplanBatch, ReplanResult, replan, replan_batch
    from .solver.stop import MaxIterations, MaxRuntime, NoImprovement
    from .terrain import Terrain

    __version__: str
