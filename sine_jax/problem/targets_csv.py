"""A targets table (``--targets``): per-target dwell times, windows, required skills, rewards,
demands and optional flags, one row per node, read into :class:`~sine_jax.Problem` keywords.

The file is read as every CSV here (:mod:`.csv`: UTF-8, ``#`` comments, commas, semicolons, tabs
or whitespace between fields) under a header naming its columns; bad input is a ``ValueError``
naming the file, the line, the column and the value.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .csv import _check_width, _load, _Table
from .instance import Instance

#: Columns of a targets table (:func:`read_targets_csv`), ``node`` required.
TARGET_COLUMNS = ("node", "service", "early", "late", "skills", "reward", "demand", "required")
#: ``required`` cells read as true / false (case-insensitive; empty: true).
TRUE, FALSE = ("true", "yes", "1", "y", "t"), ("false", "no", "0", "n", "f")
#: The :class:`~sine_jax.Problem` keyword of each number column.
_NUMBERS = {"service": "service", "reward": "prizes", "demand": "demands"}


def read_targets_csv(
    path: str | os.PathLike, instance: Instance, fixed: Sequence[int] = ()
) -> dict[str, Any]:
    """A targets table: one row per node it sets, under a header naming its columns.

    Columns: ``node`` (required: a 0-based node id or a node label, as the fleet table's
    ``start``), ``service`` (dwell time), ``early`` / ``late`` (the window: empty ``early`` is 0,
    empty or ``inf`` ``late`` never closes; on a depot its robots' horizon), ``skills`` (the
    skills a robot needs to visit it, separated by ``;`` or spaces), ``reward``, ``demand``
    (numbers ``>= 0``) and ``required`` (``true`` / ``false``, also ``yes`` / ``no`` / ``1`` /
    ``0``; empty: true). Times are in the problem's time unit (lengths over speed). A node
    without a row, or an empty cell, takes the default (0, no window, no skill, required). A
    column left out sets nothing: the keyword is absent. ``fixed``: the depots and end nodes,
    where only ``early`` / ``late`` may be given.

    Returns:
      the :class:`~sine_jax.Problem` keywords of the columns present: ``service``,
      ``windows``, ``requires``, ``prizes``, ``demands``, ``required`` (one entry per node).
    Raises:
      ValueError: naming the file, the line, the column and the value at fault.
    """
    t = _header(Path(path))
    n, col = instance.n, {c: j for j, c in enumerate(t.header or [])}
    labels = instance.meta.get("labels")
    nums = {name: np.zeros(n) for name in _NUMBERS if name in col}
    win = np.tile([0.0, np.inf], (n, 1))
    needs: dict[int, frozenset] = {}
    flags = np.ones(n, dtype=bool)
    seen: dict[int, int] = {}
    for row, line in zip(t.rows, t.lines):
        cells = {c: row[j].strip() for c, j in col.items()}
        i = _node(t, line, cells["node"], n, labels)
        if i in seen:
            raise t.fail(f"line {line}", f"node: {cells['node']!r} is node {i}, already on line {seen[i]}")
        seen[i] = line
        for name, vals in nums.items():
            vals[i] = _number(t, line, name, cells[name], 0.0)
        win[i] = [_number(t, line, "early", cells.get("early", ""), 0.0, True),
                  _number(t, line, "late", cells.get("late", ""), np.inf, True)]  # fmt: skip
        if not np.isfinite(win[i, 0]):
            raise t.fail(f"line {line}", f"early: {cells['early'][:40]!r}; expected a finite number")
        if win[i, 0] > win[i, 1]:
            raise t.fail(
                f"line {line}", f"early: {cells['early'][:40]!r} is after late {cells['late'][:40]!r}"
            )
        if cells.get("skills"):
            needs[i] = frozenset(s for s in re.split(r"[;\s]+", cells["skills"]) if s)
        flags[i] = _flag(t, line, cells.get("required", ""))
        if i in fixed:
            _check_fixed(t, line, i, cells)
    out: dict[str, Any] = {_NUMBERS[name]: tuple(v.tolist()) for name, v in nums.items()}
    if "early" in col or "late" in col:
        out["windows"] = tuple((float(a), float(b)) for a, b in win)
    if "skills" in col:
        out["requires"] = needs or None
    if "required" in col:
        out["required"] = tuple(bool(f) for f in flags)
    return out


def _header(p: Path) -> _Table:
    """The table of ``p``, its header checked (known columns, ``node`` among them, each once)."""
    rows, lines = _load(p)
    header = [c.strip().lower() for c in rows[0]]
    t = _Table(p, header, rows[0], lines[0], rows[1:], lines[1:])
    unknown = [c for c in header if c not in TARGET_COLUMNS]
    if unknown:
        raise t.fail(f"line {t.header_line}", f"column {unknown[0]!r}: expected {', '.join(TARGET_COLUMNS)}")
    if "node" not in header:
        raise t.fail(f"line {t.header_line}", "column 'node': every row names its node (an id or a label)")
    twice = [c for c in header if header.count(c) > 1]
    if twice:
        raise t.fail(f"line {t.header_line}", f"column {twice[0]!r}: given twice")
    if not t.rows:
        raise ValueError(f"{p}: file: a header but no targets")
    _check_width(t)
    return t


def _node(t: _Table, line: int, v: str, n: int, labels) -> int:
    """The node of a ``node`` cell: a 0-based id in ``[0, n)`` or a label of the instance."""
    if not v:
        raise t.fail(f"line {line}", "node: empty; every row names its node (an id or a label)")
    try:
        i = int(v)
    except ValueError:
        hits = [j for j, lab in enumerate(labels or []) if str(lab) == v]
        if len(hits) != 1:
            why = "no node has the label" if not hits else f"{len(hits)} nodes have the label"
            raise t.fail(f"line {line}", f"node: {why} {v[:40]!r}") from None
        return hits[0]
    if not 0 <= i < n:
        raise t.fail(f"line {line}", f"node: {v!r} is out of range [0, {n}) (node ids are 0-based)")
    return i


def _number(t: _Table, line: int, name: str, v: str, default: float, window: bool = False) -> float:
    """A number cell (empty: ``default``): finite and ``>= 0``, or (``window``) any but NaN."""
    if v == "":
        return default
    try:
        x = float(v)
    except ValueError:
        raise t.fail(f"line {line}", f"{name}: non-numeric value {v[:40]!r}") from None
    if np.isnan(x) or (not window and (not np.isfinite(x) or x < 0)):
        raise t.fail(f"line {line}", f"{name}: {v[:40]!r}; expected a finite number >= 0")
    return x


def _flag(t: _Table, line: int, v: str) -> bool:
    low = v.lower()
    if low in ("", *TRUE):
        return True
    if low in FALSE:
        return False
    raise t.fail(f"line {line}", f"required: {v[:40]!r}; expected true or false (yes / no, 1 / 0)")


def _check_fixed(t: _Table, line: int, i: int, cells: dict[str, str]) -> None:
    """A depot's or an end's row sets its window only."""
    for name in ("service", "reward", "demand", "skills", "required"):
        v = cells.get(name, "")
        if v and not (name in _NUMBERS and _is_zero(v)) and not (name == "required" and v.lower() in TRUE):
            raise t.fail(
                f"line {line}",
                f"{name}: node {i} is a depot or an end, which takes early / late only, got {v[:40]!r}",
            )


def _is_zero(v: str) -> bool:
    try:
        return float(v) == 0.0
    except ValueError:
        return False
