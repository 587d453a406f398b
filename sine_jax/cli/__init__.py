"""The ``sine-jax`` command line: solve, front, pareto, compare, evaluate, plot, info.

Run ``sine-jax --help`` or ``sine-jax COMMAND --help``. Every command takes an INSTANCE: a
TSPLIB name found in ``$SINE_JAX_DATA`` (``eil51``), a path (``.tsp``, ``.tsp.gz``, ``.csv``)
or a generator name (``uniform-200``, ``clustered-200-k5-s1``, ``geographic-50``). Node ids on
the command line (``--depot``) are 0-based, as everywhere in the package.

Bad input prints one line ``sine-jax: error: …`` on stderr and exits with status 2. Ctrl-C
stops a run between iteration chunks; what is done so far is printed and written (status 130
when nothing could be kept).

The package: :mod:`.parser` (the argument parser, standard library only), :mod:`.base` (exit
statuses, the usage error, value readers), :mod:`.problems` (the instance and problem from the
arguments, the checks of outputs and optional dependencies), :mod:`.options` (the run
settings), :mod:`.outputs` / :mod:`.figures` (tables, JSON, route files, figures),
:mod:`.saved` (a saved file's problem and route sets), and one module per command, each with
``run(args) -> int``.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import sys
from collections.abc import Sequence

from .. import _stop
from .base import EXIT_FOR, EXIT_INTERRUPTED, EXIT_TERMINATED, EXIT_USAGE, PROG, UsageError, fail
from .parser import SUBPARSERS, build_parser

__all__ = [
    "COMMANDS",
    "EXIT_INTERRUPTED",
    "EXIT_TERMINATED",
    "EXIT_USAGE",
    "UsageError",
    "build_parser",
    "main",
]

#: Command → the module that runs it (its ``run(args)``): ``sine_jax.cli.<command>``, one per
#: sub-parser. :func:`main` imports the chosen one after the arguments are parsed, by this
#: table (``importlib.import_module``, on purpose: not a function-local import in spirit), so
#: that ``sine-jax --help`` and a mistyped option answer without importing JAX.
COMMANDS = {name: f"{__name__}.{name}" for name in SUBPARSERS}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``sine-jax`` command line.

    Args:
      argv: arguments without the program name (default ``sys.argv[1:]``).
    Returns:
      the exit status: 0 on success, 130 after Ctrl-C (SIGINT) and 143 after SIGTERM (what was
      done is printed and written, atomically); bad input raises ``SystemExit(2)`` after one
      ``sine-jax: error: …`` line on stderr.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        with _stop.handling():  # signals are recorded, and acted on where the work waits
            try:
                # the command's modules (JAX, matplotlib: 1-2 s cold) load under the handling
                # too: a signal meanwhile is acted on once they are in (one line, exit 130), not
                # raised inside an import (a traceback, or an abort in a C extension's init)
                command = importlib.import_module(COMMANDS[args.command]).run
                _stop.check()
                rc = _run(command, args)
            except KeyboardInterrupt as e:  # stopped before there was anything to keep
                sig = getattr(e, "signal", None) or _stop.requested() or "SIGINT"
                print(
                    f"{PROG}: interrupted ({sig}) before a solution was found; nothing written",
                    file=sys.stderr,
                )
                rc = EXIT_FOR[sig]
            sig = _stop.requested()
    except BrokenPipeError:  # output piped into e.g. head
        return 0
    except (ValueError, OSError) as e:
        fail(str(e) or type(e).__name__)
    except RuntimeError as e:  # XLA's runtime errors (e.g. RESOURCE_EXHAUSTED: out of memory)
        if type(e).__name__ not in ("JaxRuntimeError", "XlaRuntimeError"):
            raise
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        fail(f"device: {first}; try fewer ants or more robots")
    if sig:
        rc = EXIT_FOR[sig]
        if argv is None:
            # A step abandoned on the signal (an XLA compilation, a chunk) may still run in its
            # thread, and interpreter teardown would wait for it or crash. Everything is written
            # and flushed: leave now.
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(rc)
    return rc


def _run(command, args) -> int:
    """``command(args)``, with stdout sent where ``--json -`` / ``--quiet`` want it."""
    if getattr(args, "json", None) == "-":  # JSON on stdout: everything else on stderr (or nowhere)
        quiet = getattr(args, "quiet", False) and args.command != "solve"
        with open(os.devnull, "w") as null, contextlib.redirect_stdout(null if quiet else sys.stderr):
            return int(command(args) or 0)
    if getattr(args, "quiet", False) and args.command != "solve":  # solve -q: the summary line
        with open(os.devnull, "w") as null, contextlib.redirect_stdout(null):
            return int(command(args) or 0)
    return int(command(args) or 0)
