"""Plain-text tables for the command line (standard library only: the CLI's start-up imports it,
and :mod:`sine_jax.stats`, with scipy, re-exports it)."""

from __future__ import annotations

__all__ = ["text_table"]


def text_table(rows: list[list[str]], header: list[str], left: tuple[int, ...] = (0,)) -> str:
    """A plain-text table; columns in ``left`` are left-aligned, the others right-aligned."""
    w = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)]

    def fmt(cells):
        return "  ".join(c.ljust(w[i]) if i in left else c.rjust(w[i]) for i, c in enumerate(cells)).rstrip()

    return "\n".join([fmt(header), "  ".join("-" * x for x in w)] + [fmt(r) for r in rows])
