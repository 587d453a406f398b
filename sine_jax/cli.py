"""The ``sine-jax`` command line: solve, front, pareto, compare, evaluate, plot, info.

Run ``sine-jax --help`` or ``sine-jax COMMAND --help``. Every command takes an INSTANCE: a
TSPLIB name found in ``$SINE_JAX_DATA`` (``eil51``), a path (``.tsp``, ``.tsp.gz``, ``.csv``)
or a generator name (``uniform-200``, ``clustered-200-k5-s1``, ``geographic-50``). Node ids on
the command line (``--depot``) are 0-based, as everywhere in the package.

Bad input prints one line ``sine-jax: error: …`` on stderr and exits with status 2. Ctrl-C
stops a run between iteration chunks; what is done so far is printed and written (status 130
when nothing could be kept).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import _stop
from ._text import text_table

PROG = "sine-jax"
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # SIGINT (Ctrl-C): 128 + 2
EXIT_TERMINATED = 143  # SIGTERM (schedulers, timeout): 128 + 15
EXIT_FOR = {"SIGINT": EXIT_INTERRUPTED, "SIGTERM": EXIT_TERMINATED}


class UsageError(ValueError):
    """Bad command-line input (reported as one line, exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block), so every bad input is one stderr line."""

    def error(self, message: str):  # type: ignore[override,unused-ignore]
        _fail(message)


def _fail(message: str, code: int = EXIT_USAGE):
    msg = " ".join(str(message).split())  # one line, whatever the exception text looked like
    print(f"{PROG}: error: {msg}", file=sys.stderr)
    raise SystemExit(code)


# ------------------------------------------------------------------------------ arguments
def _int_list(text: str, what: str) -> list[int]:
    try:
        vals = [int(v) for v in text.split(",") if v.strip() != ""]
    except ValueError:
        raise UsageError(f"{what}: expected comma-separated integers, got {text!r}") from None
    if not vals:
        raise UsageError(f"{what}: expected at least one integer, got {text!r}")
    return vals


def _node(text: str, what: str) -> int | str:
    """A node on the command line: an integer is a 0-based node id, anything else a label
    (looked up in the instance's labels by :class:`~sine_jax.Problem`)."""
    t = text.strip()
    if not t:
        raise UsageError(f"{what}: expected a node id or label, got {text!r}")
    try:
        return int(t)
    except ValueError:
        return t


def parse_lams(text: str) -> list[float]:
    """``"0,0.5,1"`` or ``"0:1:5"`` (start:stop:count, inclusive) → λ values in ``[0, 1]``."""
    import numpy as np

    try:
        if ":" in text:
            a, b, c = text.split(":")
            count = int(c)
            if count < 1:
                raise ValueError
            vals = [float(v) for v in np.linspace(float(a), float(b), count)]
        else:
            vals = [float(v) for v in text.split(",") if v.strip() != ""]
    except ValueError:
        raise UsageError(
            f"lams: expected comma-separated numbers or start:stop:count, got {text!r}"
        ) from None
    if not vals:
        raise UsageError(f"lams: expected at least one value, got {text!r}")
    for v in vals:
        if not 0.0 <= v <= 1.0:
            raise UsageError(f"lams: every λ must lie in [0, 1], got {v!r}")
    return vals


def _params(pairs: Sequence[str]) -> dict[str, float]:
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


def _add_problem_args(p: argparse.ArgumentParser, robots_required: bool = True) -> None:
    p.add_argument(
        "instance",
        metavar="INSTANCE",
        help="TSPLIB name in $SINE_JAX_DATA (eil51), a .tsp/.csv path, or a generator name "
        "(uniform-200, clustered-200-k5-s1, geographic-50)",
    )
    g = p.add_argument_group("problem")
    g.add_argument(
        "-m",
        "--robots",
        type=int,
        metavar="M",
        help="team size m" + (" (required unless --fleet gives it)" if robots_required else ""),
    )
    dep = g.add_mutually_exclusive_group()
    dep.add_argument(
        "--depot", metavar="I|LABEL", help="one shared depot: node I (0-based) or the node labelled LABEL"
    )
    dep.add_argument(
        "--depots",
        metavar="I,J,..",
        help="one depot per robot (m node ids or labels; robots may share one)",
    )
    g.add_argument(
        "--balanced",
        action="store_true",
        help="every robot gets ⌊n/m⌋ or ⌈n/m⌉ targets (the paper's TSPLIB setting)",
    )
    g.add_argument(
        "--min-targets", metavar="N[,N..]", help="per-robot minimum target count (one or m values)"
    )
    g.add_argument(
        "--max-targets", metavar="N[,N..]", help="per-robot maximum target count (one or m values)"
    )
    f = p.add_argument_group("fleet and terrain (--ends needs starts: --depot / --depots or --fleet)")
    f.add_argument(
        "--ends",
        metavar="start|open|I,J,..",
        help="where routes end: back at the start (default), open (at the last target), or per "
        "robot (m entries: start, open or a node id / label; an end node is not a target)",
    )
    f.add_argument("--speeds", metavar="V[,V..]", help="robot speeds (one or m values; J is then in time)")
    f.add_argument(
        "--max-length",
        metavar="X[,X..]",
        help="most length per route (one or m values, in the unit lengths are shown in: km for "
        "lat/lon; 'inf' = none); a hard limit",
    )
    f.add_argument(
        "--terrain",
        metavar="land|sea|FILE.tif",
        help="distances along shortest paths: over land or sea (lat/lon points; global-land-mask) "
        "or through a GeoTIFF's cells (the points in its coordinates)",
    )
    f.add_argument(
        "--terrain-km",
        type=float,
        default=1.0,
        metavar="KM",
        help="cell size of --terrain land|sea (default 1 km)",
    )
    f.add_argument(
        "--terrain-snap",
        type=int,
        default=None,
        metavar="CELLS",
        help="a point in an impassable cell joins the nearest open cell within CELLS cells "
        "(default sine_jax.terrain.SNAP_CELLS = 2; 0: an error)",
    )
    f.add_argument(
        "--fleet",
        metavar="FILE.csv",
        help="one robot per row: start, end, speed, max_length (or max_length_km / _m) columns; "
        "sets --robots, --depots, --ends, --speeds and --max-length",
    )
    g.add_argument(
        "--rounding",
        choices=("exact", "tsplib"),
        default="exact",
        help="distances: real-valued (default) or TSPLIB's integer rounding",
    )
    g.add_argument(
        "--format",
        choices=("auto", "xy", "latlon", "matrix"),
        default="auto",
        help="how a .csv INSTANCE is read: x,y / lat,lon points or a distance matrix (default auto: "
        "lat,lon or x,y by the header, a matrix when the table is square)",
    )
    g.add_argument(
        "--ignore-columns",
        action="store_true",
        help="let a .csv INSTANCE have columns that are not read (demand, tw_start, ...); "
        "by default they are an error",
    )


def _add_run_args(p: argparse.ArgumentParser, lam: bool = True) -> None:
    g = p.add_argument_group("run")
    if lam:
        g.add_argument(
            "--lam",
            type=float,
            default=None,
            metavar="λ",
            help="J = λ·total + (1−λ)·max, λ in [0,1] (default 0.5)",
        )
    g.add_argument("--mu", type=float, default=None, metavar="μ", help="overlap penalty μ >= 0 (default 0)")
    g.add_argument(
        "--iters",
        type=int,
        default=None,
        metavar="N",
        help="iteration budget (default: the Python API's, sine_jax.solver.DEFAULT_N_ITERS)",
    )
    g.add_argument("--ants", type=int, default=50, metavar="K", help="ants per iteration (default 50)")
    g.add_argument(
        "--time-limit", type=float, default=None, metavar="SEC", help="wall-clock limit in seconds"
    )
    g.add_argument(
        "--partition",
        choices=("angle", "kmeans", "mst", "split", "split-max", "joint"),
        default=None,
        help="how targets are split among robots (default: the algorithm's, angle for the paper's "
        "methods; sine+ picks split for min-sum (λ ≥ 1/(m+1)) where sizes may differ and there is at "
        "most one depot, kmeans otherwise; kmeans where there are no coordinates); split / split-max: "
        "min-sum / min-max cut of the Christofides tour; joint: the ants allocate them",
    )
    g.add_argument(
        "--candidates",
        default="auto",
        metavar="K|auto",
        help="candidate-list length (0 = dense; default auto)",
    )
    g.add_argument(
        "--chunk", type=int, default=50, metavar="N", help="iterations per compiled chunk (default 50)"
    )
    g.add_argument(
        "--local-search",
        type=int,
        default=0,
        metavar="N",
        help="improve the N best solutions of every iteration and the best-so-far by local search "
        "(0 = off, the default; moves between robots with --partition joint)",
    )
    g.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="any Params field, e.g. --param alpha=1.5 (repeatable)",
    )
    prog = g.add_mutually_exclusive_group()
    prog.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="show a progress bar (default: when stderr is a terminal)",
    )
    prog.add_argument("--no-progress", dest="progress", action="store_false")


def _add_route_outputs(o) -> None:
    """The route outputs of ``solve`` and ``plot``."""
    o.add_argument("--plot", metavar="PNG", help="draw the routes to an image file")
    o.add_argument("--backbone", action="store_true", help="overlay the MST backbone on --plot")
    o.add_argument(
        "--html",
        metavar="OUT",
        help="an HTML page of the routes: an interactive map (Leaflet, via folium) for lat/lon problems, "
        "an SVG plot otherwise",
    )
    o.add_argument(
        "--geojson", metavar="OUT", help="the routes as GeoJSON (a LineString per robot, a Point per stop)"
    )
    o.add_argument(
        "--csv", metavar="OUT", help="one row per stop: robot, order, label, node, coordinates, leg length"
    )


def _add_saved_args(p) -> None:
    """The arguments of commands that read a saved solution."""
    p.add_argument("solution", metavar="FILE", help="a JSON file of solve / compare / front / pareto --json")
    p.add_argument(
        "--instance",
        metavar="INSTANCE",
        help="the instance, when the file's recorded source cannot be found (moved, renamed)",
    )
    p.add_argument(
        "--format",
        choices=("auto", "xy", "latlon", "matrix"),
        default="auto",
        help="how a .csv instance is read (as for solve)",
    )
    p.add_argument("--ignore-columns", action="store_true", help="as for solve")


EXIT_HELP = (
    "exit status: 0 done; 2 bad input or an output that cannot be written (one line on stderr); "
    "130 after Ctrl-C, 143 after SIGTERM (the best solution so far is printed and written)"
)
EXAMPLES = {
    "solve": [
        "sine-jax solve eil51 --robots 3 --depot 0 --lam 0 --time-limit 30 --json out/eil51.json",
        "sine-jax solve points.csv --robots 3 --depots 0,1,2 --routes --plot out/routes.png",
        "sine-jax solve eil51 --robots 4 --balanced -a sine --iters 200   # the paper's method",
    ],
    "front": [
        "sine-jax front berlin52 --robots 4 --depot 0 --time-limit 60 --points 8 --json out/front.json "
        "--html out/front.html --plot out/front.png",
        "sine-jax front geographic-50 --robots 3 --depot 0 --method epsilon --seeds 0,1 --html out/map.html",
    ],
    "pareto": ["sine-jax pareto berlin52 --robots 4 --lams 0:1:5 --time-limit 60 --json out/front.json"],
    "compare": ["sine-jax compare eil51 --robots 4 --balanced -a sine,aco,mmas --seeds 0,1,2 --iters 200"],
    "evaluate": [
        "sine-jax evaluate out/eil51.json",
        "sine-jax evaluate out/eil51.json --lam 1 --routes",
        "sine-jax evaluate out/compare.json --json -",
        "sine-jax evaluate out/front.json",
    ],
    "plot": [
        "sine-jax plot out/eil51.json --plot out/eil51.png",
        "sine-jax plot out/field.json --html out/field.html --geojson out/field.geojson --csv out/stops.csv",
        "sine-jax plot out/front.json --run 2 --plot out/lam.png",
    ],
    "info": [
        "sine-jax info eil51",
        "sine-jax info st70 --robots 2 --balanced --bound lp",
        "sine-jax info --algorithms",
    ],
}


def _epilog(command: str) -> str:
    lines = ["examples:", *(f"  {e}" for e in EXAMPLES[command]), "", EXIT_HELP]
    return "\n".join(lines)


def _command(sub, name: str, **kw) -> argparse.ArgumentParser:
    """A sub-command's parser, with its examples and the exit statuses as the epilog."""
    return sub.add_parser(
        name, epilog=_epilog(name), formatter_class=argparse.RawDescriptionHelpFormatter, **kw
    )


def _add_quiet(g) -> None:
    g.add_argument(
        "--quiet", "-q", action="store_true", help="print nothing on stdout (files are still written)"
    )


def _add_front_parser(sub) -> None:
    """The ``front`` command's parser."""
    from .front import METHODS

    p = _command(
        sub,
        "front",
        help="the total-vs-max trade-off front in one time-limited search",
        description="Search the trade-off between total travel and the longest route (weighted sums "
        "J(λ) and ε-constraints, batched) within a time limit; print the non-dominated points and write "
        "them as JSON (sine_jax.front/2), an HTML explorer page and a plot.",
    )
    _add_problem_args(p)
    p.add_argument("-a", "--algorithm", default="sine+", help="registered algorithm (default sine+)")
    g = p.add_argument_group("search")
    g.add_argument(
        "--time-limit",
        type=float,
        default=60.0,
        metavar="SEC",
        help="wall seconds for the whole front, compilation included (default 60)",
    )
    g.add_argument(
        "--points", type=int, default=8, metavar="K", help="searches side by side per seed (default 8)"
    )
    g.add_argument(
        "--method",
        choices=METHODS,
        default="auto",
        help="lambda: weighted sums J(λ); epsilon: least total with every route at most ε; auto (default)",
    )
    g.add_argument("--seeds", default="0", metavar="S,S,..", help="seeds (default 0); all runs compete")
    prog = g.add_mutually_exclusive_group()
    prog.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="show a progress bar (default: when stderr is a terminal)",
    )
    prog.add_argument("--no-progress", dest="progress", action="store_false")
    o = p.add_argument_group("output")
    o.add_argument(
        "--json", metavar="OUT", help="write the front as JSON (sine_jax.front/2; '-': standard output)"
    )
    o.add_argument(
        "--html",
        metavar="OUT",
        help="an explorer page: the front as clickable points, the chosen point's routes (a Leaflet map "
        "for lat/lon problems, an SVG drawing otherwise) and a table of all points",
    )
    o.add_argument("--plot", metavar="PNG", help="plot the front in the (total, max) plane")
    _add_quiet(o)
    p.set_defaults(func=cmd_front)


def build_parser() -> argparse.ArgumentParser:
    """The ``sine-jax`` argument parser (one sub-parser per command)."""
    from . import __version__

    parser = _Parser(
        prog=PROG,
        description="Multi-robot path planning with SINE (structural-prior ant colony) and baselines, "
        "in JAX.",
        epilog="Run 'sine-jax COMMAND --help' for a command's options. Node ids are 0-based.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = _command(
        sub,
        "solve",
        help="solve one problem with one algorithm",
        description="Solve one multi-robot problem; print the routes' lengths and optionally write JSON, "
        "TSPLIB tours and a plot.",
    )
    _add_problem_args(p)
    p.add_argument(
        "-a",
        "--algorithm",
        default="sine+",
        help="registered algorithm (default sine+, the strongest; the paper's is 'sine'); "
        "see 'sine-jax info --algorithms'",
    )
    p.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    p.add_argument(
        "--patience", type=int, default=None, metavar="N", help="stop after N iterations without improvement"
    )
    _add_run_args(p)
    o = p.add_argument_group("output")
    o.add_argument(
        "--json", metavar="OUT", help="write the solution as JSON (sine_jax.solution/1; '-': standard output)"
    )
    o.add_argument("--tour-dir", metavar="DIR", help="write one TSPLIB .tour file per robot into DIR")
    _add_route_outputs(o)
    o.add_argument("--quiet", "-q", action="store_true", help="print only the summary line")
    o.add_argument("--routes", action="store_true", help="print every robot's visiting order (node ids)")
    p.set_defaults(func=cmd_solve)

    p = _command(
        sub,
        "evaluate",
        help="re-score a saved solution (any JSON of solve / compare / front / pareto --json)",
        description="Read a JSON file written by solve, compare, front or pareto, rebuild its problem from "
        "the recorded instance source, team, depots and bounds, check every route set against it and print "
        "the lengths, total, max and J(λ).",
    )
    _add_saved_args(p)
    p.add_argument(
        "--lam", type=float, default=None, metavar="λ", help="score with this λ (default: the file's)"
    )
    p.add_argument(
        "--mu", type=float, default=None, metavar="μ", help="score with this μ (default: the file's)"
    )
    p.add_argument("--routes", action="store_true", help="print every robot's visiting order")
    p.add_argument("--json", metavar="OUT", help="write the scores as JSON ('-': standard output)")
    _add_quiet(p)
    p.set_defaults(func=cmd_evaluate)

    p = _command(
        sub,
        "plot",
        help="draw or export a saved solution (PNG, HTML map, GeoJSON, CSV of stops)",
        description="Read a JSON file written by solve, compare, front or pareto and write its routes as an "
        "image, an HTML page (an interactive map for lat/lon problems), GeoJSON or a CSV of stops.",
    )
    _add_saved_args(p)
    p.add_argument(
        "--run",
        type=int,
        default=None,
        metavar="K",
        help="which run of a compare file or point of a front / pareto file (default: the lowest J of a "
        "compare file, the first front point (least total) of a front / pareto file)",
    )
    o = p.add_argument_group("output")
    _add_route_outputs(o)
    _add_quiet(o)
    p.set_defaults(func=cmd_plot)

    _add_front_parser(sub)

    p = _command(
        sub,
        "pareto",
        help="λ-sweep: the total-vs-max trade-off front",
        description="Solve for several λ in one batched run and keep the non-dominated (total, max) points.",
    )
    _add_problem_args(p)
    p.add_argument("-a", "--algorithm", default="sine+", help="registered algorithm (default sine+)")
    p.add_argument(
        "--lams",
        default="0,0.25,0.5,0.75,1",
        metavar="L,L,..|a:b:n",
        help="λ values (default 0,0.25,0.5,0.75,1)",
    )
    p.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    p.add_argument("--seeds", metavar="S,S,..", help="several seeds; all runs compete for the front")
    p.add_argument("--all", action="store_true", help="list every run, marking the non-dominated ones")
    _add_run_args(p, lam=False)
    o = p.add_argument_group("output")
    o.add_argument("--json", metavar="OUT", help="write the front as JSON ('-': standard output)")
    o.add_argument("--plot", metavar="PNG", help="plot the front to an image file")
    _add_quiet(o)
    p.set_defaults(func=cmd_pareto)

    p = _command(
        sub,
        "compare",
        help="run several algorithms on one problem",
        description="Run several algorithms on one problem (same budget, same seeds) and print "
        "total / max / J / time.",
    )
    _add_problem_args(p)
    p.add_argument(
        "-a",
        "--algorithms",
        default=None,
        metavar="A,B,..",
        help="algorithms to run (default: every registered one)",
    )
    p.add_argument(
        "--seeds", default="0", metavar="S,S,..", help="seeds (default 0); several give mean ± std"
    )
    _add_run_args(p)
    o = p.add_argument_group("output")
    o.add_argument("--json", metavar="OUT", help="write one record per run as JSON ('-': standard output)")
    _add_quiet(o)
    o.add_argument("--plot", metavar="PNG", help="plot the convergence curves to an image file")
    o.add_argument("--routes-plot", metavar="PNG", help="draw each algorithm's best routes side by side")
    p.set_defaults(func=cmd_compare)

    p = _command(
        sub,
        "info",
        help="summarise an instance (n, metric, bbox, MST weight, Christofides length)",
        description="Print an instance summary; with --robots also the problem's targets, bounds and "
        "partition sizes.",
    )
    p.add_argument("instance", metavar="INSTANCE", nargs="?", help="as for solve (omit with --algorithms)")
    p.add_argument(
        "-m", "--robots", type=int, default=None, metavar="M", help="also summarise the m-robot problem"
    )
    dep = p.add_mutually_exclusive_group()
    dep.add_argument("--depot", metavar="I|LABEL", help="shared depot (0-based node id or label)")
    dep.add_argument("--depots", metavar="I,J,..", help="per-robot depots (node ids or labels)")
    p.add_argument("--balanced", action="store_true", help="⌊n/m⌋..⌈n/m⌉ bounds")
    p.add_argument(
        "--min-targets", metavar="N[,N..]", help="per-robot minimum target count (--bound needs ≥ 3)"
    )
    p.add_argument("--max-targets", metavar="N[,N..]", help="per-robot maximum target count")
    p.add_argument(
        "--partition",
        choices=("angle", "kmeans", "mst"),
        default="angle",
        help="partition to summarise with --robots",
    )
    p.add_argument("--rounding", choices=("exact", "tsplib"), default="exact", help="distance rounding")
    p.add_argument("--no-christofides", action="store_true", help="skip the Christofides tour")
    p.add_argument(
        "--bound",
        choices=("lp", "exact"),
        default=None,
        help="with --robots (free cycles, ≥ 3 targets each): a proven lower bound on the total "
        "(lp), or the optimum and its routes (exact; small instances)",
    )
    p.add_argument("--algorithms", action="store_true", help="list the registered algorithms and exit")
    p.add_argument("--json", metavar="OUT", help="also write the summary as JSON ('-': standard output)")
    _add_quiet(p)
    p.set_defaults(func=cmd_info)
    return parser


# ------------------------------------------------------------------------------ helpers
def _bounds(text: str | None, what: str):
    if text is None:
        return None
    vals = _int_list(text, what)
    return vals[0] if len(vals) == 1 else vals


def read_instance(args) -> Any:
    """The instance INSTANCE names, as read (before any ``--terrain``)."""
    from .problem import resolve_instance

    return resolve_instance(
        args.instance,
        rounding=getattr(args, "rounding", "exact"),
        format=getattr(args, "format", "auto"),
        ignore_columns=getattr(args, "ignore_columns", False),
    )


def make_problem(args, inst=None) -> Any:
    """The :class:`~sine_jax.Problem` described by the problem arguments, on ``inst`` (default:
    :func:`read_instance`). Team, depots, bounds and fleet are checked on the instance as read,
    then a ``--terrain`` replaces its distances: the long step, run through
    :func:`sine_jax._stop.call` (a signal abandons it)."""
    inst = read_instance(args) if inst is None else inst
    problem = _problem(args, inst)
    if not getattr(args, "terrain", None):
        return problem
    from .problem.instance import length_unit

    spec = {"kind": args.terrain, "resolution_km": args.terrain_km, "snap": args.terrain_snap}
    inst = _stop.call(terrain_instance, inst, spec)
    unit, scale = length_unit(inst)
    for s in inst.meta.get("snapped", []) if not getattr(args, "quiet", False) else []:
        who = f"{s['point']}" + (f" ({s['label']})" if s.get("label") else "")
        print(
            f"terrain: point {who} lies in an impassable cell; joined to the nearest open cell, "
            f"{s['offset'] / scale:.3g} {unit} away".rstrip(),
            file=sys.stderr,
        )
    return _problem(args, inst)


def _problem(args, inst) -> Any:
    """The problem arguments' team, depots, bounds and fleet on ``inst``."""
    from .problem import Problem

    depots = (
        _node(args.depot, "depot")
        if args.depot is not None
        else ([_node(v, "depots") for v in args.depots.split(",")] if args.depots else None)
    )
    lo, hi = _bounds(args.min_targets, "min-targets"), _bounds(args.max_targets, "max-targets")
    fleet = _fleet(args, inst)
    robots = fleet.pop("n_robots", args.robots)
    if "depots" in fleet:
        if args.robots is not None and args.robots != robots:
            raise UsageError(f"robots: --robots {args.robots} but --fleet lists {robots} robots")
        if depots is not None:
            raise UsageError("depots: --fleet gives every robot's start; drop --depot / --depots")
        depots = fleet.pop("depots")
    if robots is None:
        raise UsageError("robots: --robots M is required")
    if args.balanced:
        if lo is not None or hi is not None:
            raise UsageError("balanced: --balanced sets the bounds; drop --min-targets/--max-targets")
        base = Problem.balanced(inst, robots, depots)
        lo, hi = base.min_targets, base.max_targets
    return Problem(inst, robots, depots, min_targets=lo, max_targets=hi, **fleet)


def terrain_instance(inst, spec: dict) -> Any:
    """``inst``'s points with shortest-path distances through a terrain (:class:`sine_jax.Terrain`):
    ``spec = {"kind": "land" | "sea" | a GeoTIFF path, "resolution_km": r, "box": …}`` — the
    land mask's cells of about ``r`` km over ``box`` (default: the points' bounding box, 10 %
    wider) or the GeoTIFF's raster. The spec (box filled in) is kept in
    ``meta["terrain_spec"]``, so a saved solution rebuilds the same instance."""
    from .display import latlon_bbox
    from .problem import Problem
    from .problem.instance import is_latlon
    from .terrain import SNAP_CELLS, Terrain

    kind = str(spec["kind"])
    spec = dict(spec)
    if kind in ("land", "sea"):
        if not is_latlon(inst) or inst.coords is None:
            raise UsageError(f"terrain: --terrain {kind} needs lat/lon points; {inst.name} is planar")
        box = tuple(spec.get("box") or latlon_bbox(Problem(inst, 1)))
        spec["box"] = list(box)
        km = float(spec.get("resolution_km") or 1.0)
        terrain = (Terrain.land if kind == "land" else Terrain.sea)(box, resolution_km=km)
    else:
        terrain = Terrain.from_geotiff(kind)
        spec["kind"] = os.path.abspath(kind)
    meta = inst.meta
    snap = spec.get("snap")
    snap = SNAP_CELLS if snap is None else int(snap)
    out = terrain.instance(inst.coords, labels=meta.get("labels"), name=inst.name, snap=snap)
    extra = {k: meta[k] for k in ("source",) if k in meta}
    return out.replace(meta={**out.meta, **extra, "terrain_spec": spec})


def _float_list(text: str, what: str) -> float | list[float]:
    try:
        vals = [float(v) for v in text.split(",") if v.strip() != ""]
    except ValueError:
        raise UsageError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if not vals:
        raise UsageError(f"{what}: expected at least one number, got {text!r}")
    return vals[0] if len(vals) == 1 else vals


def _fleet(args, inst) -> dict[str, Any]:
    """The fleet keywords of :class:`~sine_jax.Problem` from ``--fleet`` (a table) or
    ``--ends`` / ``--speeds`` / ``--max-length`` (lengths in the unit they are shown in)."""
    from .problem import read_fleet_csv
    from .problem.instance import length_unit

    flags = {k: getattr(args, k, None) for k in ("ends", "speeds", "max_length")}
    if getattr(args, "fleet", None):
        given = [f"--{k.replace('_', '-')}" for k, v in flags.items() if v is not None]
        if given:
            raise UsageError(f"fleet: --fleet gives every robot's {given[0][2:]}; drop {given[0]}")
        return read_fleet_csv(args.fleet, inst)
    out: dict[str, Any] = {}
    if flags["ends"] is not None:
        vals = [v.strip() for v in flags["ends"].split(",")]
        out["ends"] = vals[0] if vals in (["start"], ["open"]) else [_node(v, "ends") for v in vals]
    if flags["speeds"] is not None:
        out["speeds"] = _float_list(flags["speeds"], "speeds")
    if flags["max_length"] is not None:
        scale = length_unit(inst)[1]
        lim = _float_list(flags["max_length"], "max-length")
        out["max_length"] = [v * scale for v in lim] if isinstance(lim, list) else lim * scale
    return out


def _run_kwargs(args) -> dict[str, Any]:
    from .algorithms import ALGORITHMS
    from .objectives import check_lam_mu

    params = _params(args.param)
    known = sorted({f for spec in ALGORITHMS.values() for f in spec.params._fields})
    unknown = sorted(set(params) - set(known))
    if unknown:
        raise UsageError(f"param: unknown parameter {unknown[0]!r}; known: {', '.join(known)}")
    lam = getattr(args, "lam", None)
    if lam is not None:
        params["lam"] = lam
    if args.mu is not None:
        params["mu"] = args.mu
    check_lam_mu(params.get("lam", 0.5), params.get("mu", 0.0))
    cand: int | str = args.candidates
    if cand != "auto":
        try:
            cand = int(cand)
        except ValueError:
            raise UsageError(f"candidates: expected an integer or 'auto', got {cand!r}") from None
    if args.time_limit is not None and not args.time_limit > 0:
        raise UsageError(f"time-limit: must be > 0 seconds, got {args.time_limit}")
    progress = args.progress if args.progress is not None else sys.stderr.isatty()
    if args.local_search < 0:
        raise UsageError(f"local-search: must be >= 0 solutions per iteration, got {args.local_search}")
    if args.local_search:
        params["local_search"] = args.local_search
    from .solver import DEFAULT_N_ITERS  # one default for the API and the command line

    return dict(
        n_ants=args.ants,
        n_iters=DEFAULT_N_ITERS if args.iters is None else args.iters,
        time_limit=args.time_limit,
        partition=args.partition,
        candidates=cand,
        chunk=args.chunk,
        progress=progress,
        **params,
    )


def _check_outputs(*paths: str | None, dirs: tuple[str | None, ...] = ()) -> None:
    """Fail before a long run when an output file's folder, or an output folder, cannot be
    created or written (or names a folder where a file is expected, or a file where a folder is)."""
    for p in paths:
        if p is None or p == "-":
            continue
        if Path(p).is_dir():
            raise UsageError(f"output: {p} is a folder, expected a file name")
        _writable_folder(Path(p).expanduser().resolve().parent, f" for {p}")
    for d in dirs:
        if d is not None:
            _writable_folder(Path(d).expanduser(), "")


def _writable_folder(folder: Path, what: str) -> None:
    """Create ``folder`` (and its parents) and write and remove a file in it."""
    import tempfile

    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as e:
        raise UsageError(f"output: cannot write to folder {folder}{what} ({e.strerror or e})") from None


def _check_needs(inst, args, plots: Sequence[str | None] = (), terrain: str | None = None) -> None:
    """Before any work, what the requested outputs and terrain need: coordinates to draw
    ``plots``, folium for a lat/lon ``--html`` map, global-land-mask or rasterio for the
    terrain (``terrain``, default ``--terrain``)."""
    from . import _deps
    from .problem.instance import is_latlon

    if any(plots) and inst.coords is None:
        raise UsageError(
            f"plot: {inst.name} has explicit weights and no coordinates to draw; drop the plot option"
        )
    terrain = terrain or getattr(args, "terrain", None)
    needs = ["folium"] if getattr(args, "html", None) and is_latlon(inst) else []
    if terrain:
        needs.append("global_land_mask" if terrain in ("land", "sea") else "rasterio")
    for module in needs:
        try:
            _deps.require(module)
        except ImportError as e:
            raise UsageError(str(e)) from None


def _setup() -> None:
    """The disk caches and XLA's CPU kernels (:func:`sine_jax.configure`), for a command about
    to compute: after its checks (they need no JAX), before anything starts JAX's backend."""
    from ._configure import configure

    configure()


def _agg():
    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")


def _fmt(x: float) -> str:
    return f"{x:.6g}" if abs(x) < 1e6 else f"{x:.4e}"


#: The keywords of :func:`_run_kwargs` that are run settings, not Params or algorithm options.
RUN_KEYS = frozenset(
    {"n_ants", "n_iters", "time_limit", "partition", "candidates", "chunk", "progress", "local_search"}
)


def _for_algorithm(name: str, kw: dict) -> dict:
    """``kw`` with only the Params fields that ``name``'s family has (``--param`` values given
    to a ``compare`` apply to the algorithms that know them)."""
    from .algorithms import ALGORITHMS

    fields = set(ALGORITHMS[name].params._fields) | {"lam", "mu"}
    opts = ALGORITHMS[name].options
    keep = fields | RUN_KEYS | (set(opts._fields) if opts is not None else set())
    return {k: v for k, v in kw.items() if k in keep}


def _unit(problem) -> tuple[str, float]:
    """The unit lengths are printed in and the divisor from the instance's own
    (:func:`sine_jax.problem.instance.length_unit`)."""
    from .problem.instance import length_unit

    return length_unit(problem.instance)


def _check_settings(algorithm: str, kw: dict) -> None:
    """Every setting of a run of ``algorithm`` with the run keywords ``kw``, before any work
    (:func:`sine_jax.solver.check_settings`)."""
    from .algorithms import get
    from .solver import check_settings

    get(algorithm)  # an unknown name: its own message
    kwa = _for_algorithm(algorithm, kw)
    check_settings(
        algorithm, kwa.get("n_ants", 50), kwa.get("partition"), kwa.get("local_search"), **_params_of(kwa)
    )


def _params_of(kw: dict) -> dict:
    """The Params / option keywords of a run's keywords (what :func:`check_settings` checks)."""
    return {k: v for k, v in kw.items() if k not in RUN_KEYS}


def _short(doc: str, width: int = 72) -> str:
    first = " ".join(doc.split())
    return first if len(first) <= width else first[: width - 1] + "…"


def _result_record(problem, res) -> dict:
    """A JSON-able record of a Result (solution format fields plus run information)."""
    from .solution_io import result_fields, solution_dict

    kw = result_fields(res)
    return solution_dict(problem, kw.pop("routes"), **kw)


def _write_json(path: str, data) -> None:
    """Write ``data`` as JSON to ``path`` atomically, or to the real standard output for ``-``
    (the command's other output then goes to stderr: see :func:`main`)."""
    from .solution_io import atomic_write_text

    text = json.dumps(data, indent=1, allow_nan=False) + "\n"
    if path == "-":
        sys.__stdout__.write(text)
        sys.__stdout__.flush()
        return
    atomic_write_text(path, text)


# ------------------------------------------------------------------------------ commands
def cmd_solve(args) -> int:
    """``sine-jax solve``: one run; summary, per-robot lengths, optional JSON / tours / plot."""
    _check_outputs(args.json, *_route_outputs(args), dirs=(args.tour_dir,))
    inst = read_instance(args)
    _check_needs(inst, args, _route_outputs(args))
    _setup()
    from .solver import solve

    kw = _run_kwargs(args)
    _check_settings(args.algorithm, kw)
    problem = make_problem(args, inst)
    if not args.quiet:
        print(
            f"{problem!r}  algorithm={args.algorithm} seed={args.seed} ants={args.ants} "
            f"iters={kw['n_iters']}",
            flush=True,
        )
    res = solve(problem, args.algorithm, seed=args.seed, patience=args.patience, **kw)
    unit, scale = _unit(problem)
    if not args.quiet:
        rows = [[str(k), str(len(r)), _fmt(float(res.lengths[k]) / scale)] for k, r in enumerate(res.routes)]
        print(text_table(rows, ["robot", "targets", f"length ({unit})" if unit else "length"]))
    if args.routes:
        for k, r in enumerate(res.routes):
            print(f"robot {k}: {_route_text(problem, k, r)}")
    print(res.summary(unit, scale))
    if res.stop_reason == "interrupted":
        print("interrupted: keeping the best solution found so far", file=sys.stderr)
    if args.json:
        rec = _result_record(problem, res)
        _write_json(args.json, rec)
        print(f"wrote {args.json}")
    if args.tour_dir and not _stop.hurried():
        from .solution_io import write_tours

        paths = write_tours(args.tour_dir, problem, res.routes)
        print(f"wrote {len(paths)} tour files to {args.tour_dir}")
    _write_route_outputs(problem, res, args)
    return 0


def _route_text(problem, k: int, route) -> str:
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


def _route_outputs(args) -> tuple[str | None, ...]:
    return (args.plot, args.html, args.geojson, args.csv)


def _write_route_outputs(problem, solution, args) -> None:
    """``--html`` / ``--geojson`` / ``--csv`` / ``--plot`` of a Result or a route list, the
    slowest (the plot) last; after a second signal the ones not started are skipped (each file
    is written whole or not at all)."""
    from . import export

    routes = getattr(solution, "routes", solution)

    def plot(path, problem, solution):
        _agg()
        from . import plotting

        ax = _routes_ax(problem, routes, backbone=True if args.backbone else None, title=None)
        plotting.savefig(ax, path)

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


def _routes_ax(problem, routes, ax=None, backbone=None, title=None):
    """plot_routes, with the land/sea background for lat/lon instances when available."""
    from . import plotting
    from .problem.instance import is_latlon

    if is_latlon(problem.instance):
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 6))
        plotting.plot_map_background(ax, plotting.latlon_bbox(problem))
    return plotting.plot_routes(problem, routes, ax=ax, backbone=backbone, title=title)


def _front_settings(args) -> list[int]:
    """Check ``front``'s search settings before any work; the seeds."""
    from .algorithms import get

    get(args.algorithm)  # unknown names fail here
    if not (math.isfinite(args.time_limit) and args.time_limit > 0):
        raise UsageError(f"time-limit: must be a finite number of seconds > 0, got {args.time_limit}")
    if args.points < 2:
        raise UsageError(f"points: must be at least 2, got {args.points}")
    return _int_list(args.seeds, "seeds")


def _front_rows(front, scale: float) -> list[list[str]]:
    def opt(x, div: float = 1.0) -> str:
        return "-" if x is None else _fmt(float(x) / div)

    return [
        [
            str(i),
            _fmt(p.total / scale),
            _fmt(p.max / scale),
            opt(getattr(p, "lam", None)),
            opt(getattr(p, "eps", None), scale),
            str(getattr(p, "seed", "-")),
            str(getattr(p, "source", "") or "-"),
        ]
        for i, p in enumerate(front)
    ]


def cmd_front(args) -> int:
    """``sine-jax front``: the trade-off front in one time-limited search; a table, JSON, HTML, plot."""
    _check_outputs(args.json, args.html, args.plot)
    inst = read_instance(args)
    _check_needs(inst, args, (args.html, args.plot))
    seeds = _front_settings(args)
    _setup()
    from .front import front

    problem = make_problem(args, inst)
    progress = args.progress if args.progress is not None else sys.stderr.isatty()
    print(
        f"{problem!r}  algorithm={args.algorithm} method={args.method} points={args.points} "
        f"seeds={seeds} time-limit={args.time_limit:g} s",
        flush=True,
    )
    f = front(
        problem,
        time_limit=args.time_limit,
        points=args.points,
        method=args.method,
        seeds=seeds,
        algorithm=args.algorithm,
        progress=progress,
    )
    unit, scale = _unit(problem)
    u = f" ({unit})" if unit else ""
    print(
        text_table(
            _front_rows(f, scale), ["point", f"total{u}", f"max{u}", "lam", f"eps{u}", "seed", "source"]
        )
    )
    runs, runtime = f.meta.get("runs"), f.meta.get("runtime")
    done = f"{len(f)} non-dominated" + (f" of {runs} runs" if runs is not None else "")
    print(done + (f" in {runtime:.1f} s" if isinstance(runtime, (int, float)) else ""))
    if f.meta.get("stop_reason") == "interrupted":
        print("interrupted: the front holds the best solutions found so far", file=sys.stderr)
    if args.json:  # the JSON first: the file every other output can be made from again
        _write_json(args.json, f.to_dict())
        print(f"wrote {args.json}")
    if args.html and not _stop.hurried():
        f.write_html(args.html)
        print(f"wrote {args.html}")
    if args.plot and not _stop.hurried():
        _agg()
        from . import plotting

        ax = f.plot(
            label=f"{args.algorithm} front", title=f"{problem.instance.name}, {problem.n_robots} robots"
        )
        plotting.savefig(ax, args.plot)
        print(f"wrote {args.plot}")
    return 0


def cmd_pareto(args) -> int:
    """``sine-jax pareto``: a batched λ-sweep, its non-dominated points as a table / JSON / plot."""
    _check_outputs(args.json, args.plot)
    inst = read_instance(args)
    _check_needs(inst, args)
    _setup()
    from .pareto import non_dominated, pareto

    lams = parse_lams(args.lams)
    seeds = _int_list(args.seeds, "seeds") if args.seeds else None
    kw = _run_kwargs(args)
    _check_settings(args.algorithm, {**kw, "lam": lams})
    problem = make_problem(args, inst)
    pts = pareto(problem, args.algorithm, lams=lams, seed=args.seed, seeds=seeds, all_points=True, **kw)
    front = non_dominated(pts)
    on = {id(p) for p in front}
    shown = sorted(pts, key=lambda p: (p.lam, p.seed)) if args.all else front
    rows = [
        [_fmt(p.lam), str(p.seed), _fmt(p.total), _fmt(p.max), _fmt(p.objective)]
        + (["*" if id(p) in on else ""] if args.all else [])
        for p in shown
    ]
    print(f"{problem!r}  algorithm={args.algorithm}  {len(pts)} runs, {len(front)} non-dominated")
    print(text_table(rows, ["lam", "seed", "total", "max", "J(lam)"] + (["front"] if args.all else [])))
    stop = {p.result.stop_reason for p in pts if p.result is not None}
    if "interrupted" in stop:
        print("interrupted: the front holds the best solutions found so far", file=sys.stderr)
    if args.json:
        from .solution_io import front_dict

        _write_json(args.json, front_dict(problem, args.algorithm, front, pts))
        print(f"wrote {args.json}")
    if args.plot:
        _agg()
        from . import plotting

        ax = plotting.plot_pareto(
            front,
            label=f"{args.algorithm} front",
            title=f"{problem.instance.name}, {problem.n_robots} robots",
            dominated=[p for p in pts if id(p) not in on] if args.all else None,
        )
        plotting.savefig(ax, args.plot)
        print(f"wrote {args.plot}")
    return 0


def cmd_compare(args) -> int:
    """``sine-jax compare``: several algorithms, same problem, budget and seeds; one table."""
    _check_outputs(args.json, args.plot, args.routes_plot)
    inst = read_instance(args)
    _check_needs(inst, args, (args.routes_plot,))
    _setup()
    import numpy as np

    from .algorithms import ALGORITHMS
    from .solver import solve, solve_batch

    algs = [a.strip() for a in args.algorithms.split(",") if a.strip()] if args.algorithms else None
    if algs is None:
        algs = list(ALGORITHMS)
    if not algs:
        raise UsageError("algorithms: expected at least one name")
    seeds = _int_list(args.seeds, "seeds")
    kw = _run_kwargs(args)
    for a in algs:  # every algorithm's settings, before the first solve
        _check_settings(a, kw)
    problem = make_problem(args, inst)
    print(f"{problem!r}  seeds={seeds} ants={args.ants} iters={kw['n_iters']}", flush=True)
    done: dict[str, list] = {}
    interrupted = False
    failed: str | None = None
    for a in algs:
        try:
            kwa = _for_algorithm(a, kw)
            if len(seeds) == 1:
                runs = [solve(problem, a, seed=seeds[0], **kwa)]
            else:
                runs = solve_batch(problem, a, seeds=seeds, **kwa)
        except KeyboardInterrupt:  # stopped before this algorithm had a solution
            interrupted = True
            break
        except ValueError as e:  # keep what finished; report the failure after the outputs
            failed = f"{a}: {e}"
            break
        done[a] = runs
        if any(r.stop_reason == "interrupted" for r in runs):
            interrupted = True
            break
    rows = []
    for a, runs in done.items():
        tot = np.array([r.total for r in runs])
        mx = np.array([r.max for r in runs])
        J = np.array([r.objective for r in runs])
        t = runs[0].runtime if len(seeds) > 1 else float(np.mean([r.runtime for r in runs]))

        def ms(x):
            return _fmt(float(x.mean())) if x.size == 1 else f"{x.mean():.6g} ± {x.std(ddof=1):.3g}"

        rows.append([a, ms(tot), ms(mx), ms(J), f"{t:.1f}", str(runs[0].n_iters), runs[0].stop_reason])
    print(text_table(rows, ["algorithm", "total", "max", "J", "time(s)", "iters", "stop"]))
    if interrupted:
        print(f"interrupted: {len(done)} of {len(algs)} algorithms finished or partly run", file=sys.stderr)
    if not done:
        if failed:
            raise UsageError(failed)
        return EXIT_INTERRUPTED
    if args.json:
        from .solution_io import COMPARE_FORMAT, problem_fields

        records = [_result_record(problem, r) for rs in done.values() for r in rs]
        _write_json(args.json, {"format": COMPARE_FORMAT, **problem_fields(problem), "runs": records})
        print(f"wrote {args.json}")
    if args.plot:
        _agg()
        from . import plotting

        ax = plotting.plot_convergence(
            {a: runs for a, runs in done.items()},
            title=f"{problem.instance.name}, {problem.n_robots} robots",
        )
        plotting.savefig(ax, args.plot)
        print(f"wrote {args.plot}")
    if args.routes_plot:
        _agg()
        import matplotlib.pyplot as plt

        from . import plotting

        _fig, axes = plt.subplots(1, len(done), figsize=(5 * len(done), 5), squeeze=False)
        for ax, (a, runs) in zip(axes[0], done.items()):
            best = min(runs, key=lambda r: r.objective)
            _routes_ax(problem, best.routes, ax=ax, title=f"{a}: total {best.total:.5g}, max {best.max:.5g}")
        plotting.savefig(axes[0, 0], args.routes_plot)
        print(f"wrote {args.routes_plot}")
    if failed:
        raise UsageError(f"{failed} (the table and outputs hold the {len(done)} algorithm(s) that finished)")
    return 0


def _saved(args, plots: Sequence[str | None] = ()) -> tuple[Any, dict]:
    """The problem a saved JSON file was solved on (rebuilt from its recorded instance source,
    or ``--instance``; the geometry hash must match) and the file's record, checked against it;
    what ``plots`` need is checked (:func:`_check_needs`) before a recorded terrain is rebuilt."""
    from .problem import Problem, resolve_instance
    from .solution_io import INFO_FORMAT, _load, read_json

    path, raw = _load(args.solution)
    if not isinstance(raw, dict) or not isinstance(raw.get("instance"), dict):
        raise UsageError(f"{path}: instance: not a solution, compare, front or pareto file of sine-jax")
    if raw.get("format") == INFO_FORMAT:
        raise UsageError(f"{path}: format: an info summary holds no routes")
    inst_rec = raw["instance"]
    source = args.instance or inst_rec.get("source") or inst_rec.get("name")
    try:
        inst = resolve_instance(
            source,
            rounding=inst_rec.get("rounding", "exact"),
            format=args.format,
            ignore_columns=args.ignore_columns,
        )
    except (ValueError, OSError) as e:
        raise UsageError(f"instance: cannot read {source!r} ({e}); give it with --instance") from None
    recorded = inst_rec.get("terrain")
    _check_needs(inst, args, plots, str(recorded.get("kind")) if isinstance(recorded, dict) else None)
    if isinstance(recorded, dict):
        _setup()
        inst = _stop.call(terrain_instance, inst, recorded)
    dep = raw.get("depots")
    ends, limit = raw.get("ends", "start"), raw.get("max_length")
    problem = Problem(
        inst,
        raw.get("n_robots", 1),
        tuple(dep) if isinstance(dep, list) else dep,
        min_targets=raw.get("min_targets"),
        max_targets=raw.get("max_targets"),
        ends=tuple(ends) if isinstance(ends, list) else ends,
        speeds=raw.get("speeds"),
        max_length=None if limit is None else [math.inf if v is None else v for v in limit],
    )
    return problem, read_json(path, problem)


def _solutions(rec: dict) -> list[dict]:
    """The route sets of a read file: one for a solution, every run of a compare / pareto file,
    every point of a front file (``sine_jax.front/2``)."""
    from .solution_io import FRONT2_FORMAT

    if rec.get("format") == FRONT2_FORMAT:
        return list(rec["points"])
    return [rec] if "routes" in rec else list(rec["runs"])


def _recorded(sol: dict, rec: dict, key: str, default: Any = None) -> Any:
    """A route set's ``key``, else the file's (or its ``meta``'s), else ``default``; ``None``
    counts as absent (a front point's ``lam`` is ``null`` when an ε-bound found it)."""
    meta = rec.get("meta") if isinstance(rec.get("meta"), dict) else {}
    for v in (sol.get(key), rec.get(key), meta.get(key)):
        if v is not None:
            return v
    return default


def cmd_evaluate(args) -> int:
    """``sine-jax evaluate``: re-score every route set of a saved file on its problem."""
    from .objectives import check_lam_mu, evaluate

    _check_outputs(args.json)
    problem, rec = _saved(args)
    unit, scale = _unit(problem)
    out = []
    for i, sol in enumerate(_solutions(rec)):
        lam = args.lam if args.lam is not None else _recorded(sol, rec, "lam", 1.0)
        mu = args.mu if args.mu is not None else _recorded(sol, rec, "mu", 0.0)
        check_lam_mu(lam, mu)
        ev = evaluate(problem, sol["routes"], lam=lam, mu=mu)
        out.append(
            {
                "run": i,
                "algorithm": _recorded(sol, rec, "algorithm"),
                "seed": sol.get("seed"),
                "lam": ev.lam,
                "mu": ev.mu,
                "lengths": ev.lengths.tolist(),
                "total": ev.total,
                "max": ev.max,
                "objective": ev.objective,
                "routes": [r.tolist() for r in sol["routes"]],
            }
        )
    u = f" ({unit})" if unit else ""
    print(f"{problem!r}  {rec['format']}  {len(out)} route set(s)")
    if len(out) == 1:
        rows = [
            [str(k), str(len(r)), _fmt(x / scale)]
            for k, (r, x) in enumerate(zip(out[0]["routes"], out[0]["lengths"]))
        ]
        print(text_table(rows, ["robot", "targets", f"length{u}"]))
    rows = [
        [
            str(o["run"]),
            str(o["algorithm"]),
            str(o["seed"]),
            _fmt(o["lam"]),
            _fmt(o["total"] / scale),
            _fmt(o["max"] / scale),
            _fmt(o["objective"] / scale),
        ]
        for o in out
    ]
    print(text_table(rows, ["run", "algorithm", "seed", "lam", f"total{u}", f"max{u}", f"J{u}"]))
    if args.routes:
        for o in out:
            for k, r in enumerate(o["routes"]):
                where = f"run {o['run']} robot {k}" if len(out) > 1 else f"robot {k}"
                print(f"{where}: {_route_text(problem, k, r)}")
    if args.json:
        from .solution_io import EVALUATION_FORMAT, _jsonable, problem_fields

        _write_json(
            args.json, _jsonable({"format": EVALUATION_FORMAT, **problem_fields(problem), "runs": out})
        )
        print(f"wrote {args.json}")
    return 0


def cmd_plot(args) -> int:
    """``sine-jax plot``: a saved solution as PNG / HTML / GeoJSON / CSV."""
    outs = _route_outputs(args)
    if not any(outs):
        raise UsageError("output: give at least one of --plot, --html, --geojson, --csv")
    _check_outputs(*outs)
    problem, rec = _saved(args, outs)
    sols = _solutions(rec)
    if args.run is not None:
        if not 0 <= args.run < len(sols):
            raise UsageError(f"run: {args.run} out of range [0, {len(sols)}) for {args.solution}")
        sol = sols[args.run]
    elif rec.get("front"):
        sol = rec["front"][0]
    elif "points" in rec:  # a front file: its first point (least total)
        sol = sols[0]
    else:
        sol = min(sols, key=lambda r: r.get("objective", 0.0))
    _write_route_outputs(problem, sol["routes"], args)
    return 0


#: ``info`` computes the Christofides tour only up to this many nodes (the matching is the cost).
INFO_CHRISTOFIDES_MAX = 5000


def cmd_info(args) -> int:
    """``sine-jax info``: instance summary (and the m-robot problem with ``--robots``)."""
    import numpy as np

    from .problem.instance import is_latlon

    if args.algorithms:
        from .algorithms import ALGORITHMS

        rows = [[name, spec.faithful, _short(spec.doc)] for name, spec in ALGORITHMS.items()]
        print(text_table(rows, ["algorithm", "faithful", "description"], left=(0, 1, 2)))
        return 0
    if args.instance is None:
        raise UsageError("instance: INSTANCE is required (or use --algorithms)")
    if args.bound is not None and args.robots is None:  # before any work
        raise UsageError("bound: --bound needs --robots")
    _check_outputs(args.json)
    from .problem import Problem, resolve_instance

    inst = resolve_instance(args.instance, rounding=args.rounding)
    _setup()
    from . import priors
    from .bounds import lower_bound

    info: dict[str, Any] = {"name": inst.name, "n": inst.n, "metric": inst.metric, "rounding": inst.rounding}
    if inst.meta.get("comment") or inst.meta.get("COMMENT"):
        info["comment"] = inst.meta.get("comment") or inst.meta.get("COMMENT")
    if inst.coords is not None:
        lo, hi = inst.coords.min(0), inst.coords.max(0)
        ax_names = ("lat", "lon") if is_latlon(inst) else ("x", "y")
        info["bbox"] = {a: [float(lo[i]), float(hi[i])] for i, a in enumerate(ax_names)}
    problem = make_problem(args, inst) if args.robots is not None else Problem(inst, 1)
    t = time.perf_counter()
    tree = _stop.call(priors.mst, problem)
    info["mst_weight"] = float(tree.weight)
    info["mst_seconds"] = round(time.perf_counter() - t, 3)
    if not args.no_christofides and problem.n <= INFO_CHRISTOFIDES_MAX:
        t = time.perf_counter()
        ch = _stop.call(priors.christofides, problem)
        info["christofides_length"] = float(ch.length)
        info["christofides_seconds"] = round(time.perf_counter() - t, 3)
    if args.robots is not None:
        info["robots"] = problem.n_robots
        info["mode"] = problem.mode
        info["depots"] = problem.depots
        info["targets"] = problem.n_targets
        lo_b, hi_b = problem.bounds
        info["targets_per_robot"] = [int(lo_b.min()), int(hi_b.max())]
        labels = _stop.call(priors.partition, problem, method=args.partition)
        info[f"partition_{args.partition}_sizes"] = np.bincount(
            labels[labels >= 0], minlength=problem.n_robots
        ).tolist()
    if args.bound is not None:
        b = _stop.call(lower_bound, problem, exact=args.bound == "exact")
        info["total_lower_bound" if not b.optimal else "total_optimum"] = float(b.value)
        info["max_lower_bound"] = float(b.max_bound(problem.n_robots))
        info["bound_seconds"] = round(b.seconds, 3)
        if b.routes is not None:
            info["optimal_routes"] = [r.tolist() for r in b.routes]
    width = max(len(k) for k in info)
    for k, v in info.items():
        if isinstance(v, float):
            v = _fmt(v)
        elif k == "bbox":
            v = ", ".join(f"{a} [{_fmt(b[0])}, {_fmt(b[1])}]" for a, b in v.items())
        print(f"{k.ljust(width)}  {v}")
    if args.json:
        from .solution_io import INFO_FORMAT, _jsonable

        _write_json(args.json, _jsonable({"format": INFO_FORMAT, **info}))
    return 0


# ------------------------------------------------------------------------------ entry point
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
                rc = _run(args)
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
        _fail(str(e) or type(e).__name__)
    except RuntimeError as e:  # XLA's runtime errors (e.g. RESOURCE_EXHAUSTED: out of memory)
        if type(e).__name__ not in ("JaxRuntimeError", "XlaRuntimeError"):
            raise
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        _fail(f"device: {first}; try fewer ants or more robots")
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


def _run(args) -> int:
    """The command, with stdout sent where ``--json -`` / ``--quiet`` want it."""
    if getattr(args, "json", None) == "-":  # JSON on stdout: everything else on stderr (or nowhere)
        quiet = getattr(args, "quiet", False) and args.command != "solve"
        with open(os.devnull, "w") as null, contextlib.redirect_stdout(null if quiet else sys.stderr):
            return int(args.func(args) or 0)
    if getattr(args, "quiet", False) and args.command != "solve":  # solve -q: the summary line
        with open(os.devnull, "w") as null, contextlib.redirect_stdout(null):
            return int(args.func(args) or 0)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
