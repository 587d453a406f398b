"""What the commands print and write: numbers, routes as text, JSON (atomically, or on
standard output), the route files (``--html``, ``--geojson``, ``--csv``, ``--plot``)."""

from __future__ import annotations

import json
import sys

from .. import _stop, export
from ..solution_io import atomic_write_text, result_fields, solution_dict
from .figures import save_routes


def fmt(x: float) -> str:
    """A number as the tables print it (six significant digits)."""
    return f"{x:.6g}" if abs(x) < 1e6 else f"{x:.4e}"


def short(doc: str, width: int = 72) -> str:
    """``doc`` on one line, cut to ``width`` characters."""
    first = " ".join(doc.split())
    return first if len(first) <= width else first[: width - 1] + "…"


def result_record(problem, res) -> dict:
    """A JSON-able record of a Result (solution format fields plus run information)."""
    kw = result_fields(res)
    return solution_dict(problem, kw.pop("routes"), **kw)


def write_json(path: str, data) -> None:
    """Write ``data`` as JSON to ``path`` atomically, or to the real standard output for ``-``
    (the command's other output then goes to stderr: see :func:`sine_jax.cli.main`)."""
    text = json.dumps(data, indent=1, allow_nan=False) + "\n"
    if path == "-":
        stream = sys.__stdout__ or sys.stdout  # None only in a process started without one
        stream.write(text)
        stream.flush()
        return
    atomic_write_text(path, text)


def route_text(problem, k: int, route) -> str:
    """Robot ``k``'s visiting order: node ids (with their labels when the instance has them),
    from its start to its end."""
    labels = problem.instance.meta.get("labels")

    def name(v) -> str:
        return f"{int(v)} ({labels[int(v)]})" if labels is not None else str(int(v))

    nodes = " ".join(name(v) for v in route)
    if problem.robot_depots is None:
        return nodes
    end = int(problem.robot_ends[k])
    start = name(problem.robot_depots[k])
    return f"{start} → {nodes} → " + ("(open: ends here)" if end < 0 else name(end))


def route_outputs(args) -> tuple[str | None, ...]:
    """The route files asked for: ``--plot``, ``--html``, ``--geojson``, ``--csv``."""
    return (args.plot, args.html, args.geojson, args.csv)


def write_route_outputs(problem, solution, args) -> None:
    """``--html`` / ``--geojson`` / ``--csv`` / ``--plot`` of a Result or a route list, the
    slowest (the plot) last; after a second signal the ones not started are skipped (each file
    is written whole or not at all)."""
    routes = getattr(solution, "routes", solution)

    def plot(path, problem, solution):
        save_routes(path, problem, routes, backbone=args.backbone)

    writers = (
        (args.html, export.write_html),
        (args.geojson, export.write_geojson),
        (args.csv, export.write_stops_csv),
        (args.plot, plot),
    )
    for path, write in writers:
        if not path:
            continue
        if _stop.hurried():
            print(f"interrupted: {path} not written", file=sys.stderr)
            continue
        write(path, problem, solution)
        print(f"wrote {path}")
