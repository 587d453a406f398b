"""What every module of the command line shares: its name, its exit statuses, the usage error
and its one-line report, and the readers of comma-separated values.

Standard library only: the parser and :func:`sine_jax.cli.main` use it before a command's
module (and JAX with it) is imported.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import NoReturn

PROG = "sine-jax"
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # SIGINT (Ctrl-C): 128 + 2
EXIT_TERMINATED = 143  # SIGTERM (schedulers, timeout): 128 + 15
EXIT_FOR = {"SIGINT": EXIT_INTERRUPTED, "SIGTERM": EXIT_TERMINATED}


class UsageError(ValueError):
    """Bad command-line input (reported as one line, exit status 2)."""


def fail(message: str, code: int = EXIT_USAGE) -> NoReturn:
    """Print ``sine-jax: error: MESSAGE`` as one line on stderr and exit with ``code``."""
    msg = " ".join(str(message).split())  # one line, whatever the exception text looked like
    print(f"{PROG}: error: {msg}", file=sys.stderr)
    raise SystemExit(code)


def _values(text: str, what: str, kind: type, plural: str, one: str) -> list:
    """``text``'s comma-separated values read by ``kind`` (``int`` or ``float``), at least one;
    ``what`` names the option in the error, ``plural`` / ``one`` the values."""
    try:
        vals = [kind(v) for v in text.split(",") if v.strip() != ""]
    except ValueError:
        raise UsageError(f"{what}: expected comma-separated {plural}, got {text!r}") from None
    if not vals:
        raise UsageError(f"{what}: expected at least one {one}, got {text!r}")
    return vals


def int_list(text: str, what: str) -> list[int]:
    """``"1,2,3"`` → ``[1, 2, 3]``; ``what`` names the option in the error."""
    return _values(text, what, int, "integers", "integer")


def ints_per_robot(text: str | None, what: str) -> int | list[int] | None:
    """One integer for every robot or one per robot (``"3"`` → 3, ``"2,4"`` → [2, 4])."""
    if text is None:
        return None
    vals = int_list(text, what)
    return vals[0] if len(vals) == 1 else vals


def floats_per_robot(text: str, what: str) -> float | list[float]:
    """One number for every robot or one per robot (``"1.5"`` → 1.5, ``"1,2"`` → [1.0, 2.0])."""
    vals = _values(text, what, float, "numbers", "number")
    return vals[0] if len(vals) == 1 else vals


def node(text: str, what: str) -> int | str:
    """A node on the command line: an integer is a 0-based node id, anything else a label
    (looked up in the instance's labels by :class:`~sine_jax.Problem`)."""
    t = text.strip()
    if not t:
        raise UsageError(f"{what}: expected a node id or label, got {text!r}")
    try:
        return int(t)
    except ValueError:
        return t


def param_pairs(pairs: Sequence[str]) -> dict[str, float]:
    """``--param NAME=VALUE`` pairs → ``{NAME: VALUE}`` (values are numbers)."""
    out: dict[str, float] = {}
    for p in pairs or ():
        key, sep, val = p.partition("=")
        if not sep or not key:
            raise UsageError(f"param: expected NAME=VALUE, got {p!r}")
        try:
            out[key.strip()] = float(val)
        except ValueError:
            raise UsageError(f"param: {key}: expected a number, got {val!r}") from None
    return out
