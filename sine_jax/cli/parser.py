"""The ``sine-jax`` argument parser: one sub-parser per command, built from :data:`SUBPARSERS`.

Standard library only (no JAX, no numpy): ``sine-jax --help`` and a mistyped option are
answered from this module alone.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from .. import __version__
from .base import PROG, fail

#: ``front --method`` (the same tuple as :data:`sine_jax.front.METHODS`, written here so that
#: the parser does not import the front's search, and JAX with it; a test checks they agree).
FRONT_METHODS = ("auto", "lambda", "epsilon")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block), so every bad input is one stderr line."""

    def error(self, message: str):  # type: ignore[override,unused-ignore]
        fail(message)


def _add_problem_args(p: argparse.ArgumentParser, robots_required: bool = True) -> None:
    """INSTANCE and the problem's options: the team, the fleet and terrain, how INSTANCE is read."""
    p.add_argument(
        "instance",
        metavar="INSTANCE",
        help="TSPLIB name in $SINE_JAX_DATA (eil51), a .tsp/.csv path, or a generator name "
        "(uniform-200, clustered-200-k5-s1, geographic-50)",
    )
    g = p.add_argument_group("problem")
    _add_team_args(
        g,
        robots="team size m" + (" (required unless --fleet gives it)" if robots_required else ""),
        depot="one shared depot: node I (0-based) or the node labelled LABEL",
        depots="one depot per robot (m node ids or labels; robots may share one)",
        balanced="every robot gets ⌊n/m⌋ or ⌈n/m⌉ targets (the paper's TSPLIB setting)",
        min_targets="per-robot minimum target count (one or m values)",
        max_targets="per-robot maximum target count (one or m values)",
    )
    _add_fleet_args(
        p.add_argument_group("fleet and terrain (--ends needs starts: --depot / --depots or --fleet)")
    )
    _add_reading_args(g)


def _add_team_args(
    g, *, robots: str, depot: str, depots: str, balanced: str, min_targets: str, max_targets: str
) -> None:
    """The team: its size, depots and per-robot target counts (each option's help text given:
    the solving commands' or ``info``'s)."""
    g.add_argument("-m", "--robots", type=int, metavar="M", help=robots)
    dep = g.add_mutually_exclusive_group()
    dep.add_argument("--depot", metavar="I|LABEL", help=depot)
    dep.add_argument("--depots", metavar="I,J,..", help=depots)
    g.add_argument("--balanced", action="store_true", help=balanced)
    g.add_argument("--min-targets", metavar="N[,N..]", help=min_targets)
    g.add_argument("--max-targets", metavar="N[,N..]", help=max_targets)


def _add_fleet_args(f) -> None:
    """Where routes end, the robots' speeds and ranges, the terrain, a fleet table."""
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
        help="one robot per row: start, end, speed, max_length (or max_length_km / _m), capacity, "
        "skills (separated by ';' or spaces) columns; sets --robots, --depots, --ends, --speeds "
        "and --max-length",
    )
    f.add_argument(
        "--targets",
        metavar="FILE.csv",
        help="one row per target it sets: node (0-based id or label; required), service, early, "
        "late, skills (those a robot needs: ';' or space separated), reward, demand, required "
        "(true/false) columns; a column left out sets nothing, a node without a row takes the "
        "defaults; times in the problem's time unit (length / speed)",
    )


def _add_reading_args(g) -> None:
    """How INSTANCE is read: distance rounding, the CSV layout, extra columns."""
    _add_rounding(g, "distances: real-valued (default) or TSPLIB's integer rounding")
    _add_csv_args(
        g,
        "how a .csv INSTANCE is read: x,y / lat,lon points or a distance matrix (default auto: "
        "lat,lon or x,y by the header, a matrix when the table is square)",
        "let a .csv INSTANCE have columns that are not read (demand, tw_start, ...); "
        "by default they are an error",
    )


def _add_rounding(g, help: str) -> None:
    """``--rounding exact|tsplib`` (default exact)."""
    g.add_argument("--rounding", choices=("exact", "tsplib"), default="exact", help=help)


def _add_csv_args(g, format_help: str, ignore_help: str) -> None:
    """``--format`` (how a .csv instance is read) and ``--ignore-columns``."""
    g.add_argument("--format", choices=("auto", "xy", "latlon", "matrix"), default="auto", help=format_help)
    g.add_argument("--ignore-columns", action="store_true", help=ignore_help)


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
    _add_time_limit(g, "wall-clock limit in seconds")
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
    _add_progress(g)


def _add_progress(g) -> None:
    """``--progress`` / ``--no-progress`` (default: a bar when stderr is a terminal)."""
    prog = g.add_mutually_exclusive_group()
    prog.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="show a progress bar (default: when stderr is a terminal)",
    )
    prog.add_argument("--no-progress", dest="progress", action="store_false")


def _add_html(o, help: str) -> None:
    """``--html OUT``: an HTML page (``help`` says which)."""
    o.add_argument("--html", metavar="OUT", help=help)


def _add_route_outputs(o) -> None:
    """The route outputs of ``solve`` and ``plot``."""
    o.add_argument("--plot", metavar="PNG", help="draw the routes to an image file")
    o.add_argument("--backbone", action="store_true", help="overlay the MST backbone on --plot")
    _add_html(
        o,
        "an HTML page of the routes: an interactive map (Leaflet, via folium) for lat/lon problems, "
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
    _add_csv_args(p, "how a .csv instance is read (as for solve)", "as for solve")


def _add_saved_outputs(p, routes: str, json: str) -> None:
    """The outputs of ``evaluate`` and ``replan``: ``--routes``, ``--json OUT``, ``--quiet``
    (``routes`` and ``json`` their help)."""
    p.add_argument("--routes", action="store_true", help=routes)
    p.add_argument("--json", metavar="OUT", help=json)
    _add_quiet(p)


#: Each command's line in ``sine-jax --help`` and the description atop ``sine-jax COMMAND --help``.
ABOUT = {
    "solve": (
        "solve one problem with one algorithm",
        "Solve one multi-robot problem; print the routes' lengths and optionally write JSON, "
        "TSPLIB tours and a plot.",
    ),
    "evaluate": (
        "re-score a saved solution (any JSON of solve / compare / front / pareto --json)",
        "Read a JSON file written by solve, compare, front or pareto, rebuild its problem from "
        "the recorded instance source, team, depots and bounds, check every route set against it and print "
        "the lengths, total, max and J(λ).",
    ),
    "replan": (
        "re-solve a saved solution after targets were visited, robots failed, targets changed",
        "Read a JSON file written by solve and a state (JSON: positions, done, failed, added, "
        "removed), build the problem that is left (each surviving robot from where it is to where it "
        "ends) and solve it warm from the saved routes; print each robot's new route length and change.",
    ),
    "plot": (
        "draw or export a saved solution (PNG, HTML map, GeoJSON, CSV of stops)",
        "Read a JSON file written by solve, compare, front or pareto and write its routes as an "
        "image, an HTML page (an interactive map for lat/lon problems), GeoJSON or a CSV of stops.",
    ),
    "front": (
        "the total-vs-max trade-off front in one time-limited search",
        "Search the trade-off between total travel and the longest route (weighted sums "
        "J(λ) and ε-constraints, batched) within a time limit; print the non-dominated points and write "
        "them as JSON (sine_jax.front/2), an HTML explorer page and a plot.",
    ),
    "pareto": (
        "λ-sweep: the total-vs-max trade-off front",
        "Solve for several λ in one batched run and keep the non-dominated (total, max) points.",
    ),
    "compare": (
        "run several algorithms on one problem",
        "Run several algorithms on one problem (same budget, same seeds) and print total / max / J / time.",
    ),
    "info": (
        "summarise an instance (n, metric, bbox, MST weight, Christofides length)",
        "Print an instance summary; with --robots also the problem's targets, bounds and partition sizes.",
    ),
}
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
    "replan": [
        "sine-jax replan out/eil51.json --state state.json --time-limit 2 --json out/replan.json",
        "sine-jax replan out/eil51.json --state state.json --routes   # state.json: "
        '{"done": [5, 9], "failed": [1], "positions": [9, null, [30.5, 41.0]]}',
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


def _command(sub, name: str) -> argparse.ArgumentParser:
    """A sub-command's parser: its help and description (:data:`ABOUT`), its examples and the
    exit statuses as the epilog."""
    help, description = ABOUT[name]
    return sub.add_parser(
        name,
        help=help,
        description=description,
        epilog=_epilog(name),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def _add_quiet(g, help: str = "print nothing on stdout (files are still written)") -> None:
    """``--quiet`` / ``-q``."""
    g.add_argument("--quiet", "-q", action="store_true", help=help)


def _add_algorithm(p, help: str = "registered algorithm (default sine+)") -> None:
    """``-a`` / ``--algorithm`` (default sine+)."""
    p.add_argument("-a", "--algorithm", default="sine+", help=help)


def _add_seed(p) -> None:
    """``--seed`` (default 0)."""
    p.add_argument("--seed", type=int, default=0, help="run seed (default 0)")


def _add_time_limit(g, help: str, default: float | None = None) -> None:
    """``--time-limit SEC``."""
    g.add_argument("--time-limit", type=float, default=default, metavar="SEC", help=help)


def _add_output(p, what: str, schema: str = "") -> argparse._ArgumentGroup:
    """The "output" group, opening with ``--json OUT`` (``what`` it writes, in format ``schema``)."""
    o = p.add_argument_group("output")
    fmt = f"{schema}; " if schema else ""
    o.add_argument("--json", metavar="OUT", help=f"write {what} as JSON ({fmt}'-': standard output)")
    return o


def _front(p) -> None:
    """``front``: the trade-off front in one time-limited search."""
    _add_problem_args(p)
    _add_algorithm(p)
    g = p.add_argument_group("search")
    _add_time_limit(g, "wall seconds for the whole front, compilation included (default 60)", 60.0)
    g.add_argument(
        "--points", type=int, default=8, metavar="K", help="searches side by side per seed (default 8)"
    )
    g.add_argument(
        "--method",
        choices=FRONT_METHODS,
        default="auto",
        help="lambda: weighted sums J(λ); epsilon: least total with every route at most ε; auto (default)",
    )
    g.add_argument("--seeds", default="0", metavar="S,S,..", help="seeds (default 0); all runs compete")
    _add_progress(g)
    o = _add_output(p, "the front", "sine_jax.front/2")
    _add_html(
        o,
        "an explorer page: the front as clickable points, the chosen point's routes (a Leaflet map "
        "for lat/lon problems, an SVG drawing otherwise) and a table of all points",
    )
    o.add_argument("--plot", metavar="PNG", help="plot the front in the (total, max) plane")
    _add_quiet(o)


def _solve(p) -> None:
    """``solve``: one problem, one algorithm."""
    _add_problem_args(p)
    _add_algorithm(
        p,
        "registered algorithm (default sine+, the strongest; the paper's is 'sine'); "
        "see 'sine-jax info --algorithms'",
    )
    _add_seed(p)
    p.add_argument(
        "--patience", type=int, default=None, metavar="N", help="stop after N iterations without improvement"
    )
    _add_run_args(p)
    o = _add_output(p, "the solution", "sine_jax.solution/1")
    o.add_argument("--tour-dir", metavar="DIR", help="write one TSPLIB .tour file per robot into DIR")
    _add_route_outputs(o)
    _add_quiet(o, "print only the summary line")
    o.add_argument("--routes", action="store_true", help="print every robot's visiting order (node ids)")


def _evaluate(p) -> None:
    """``evaluate``: re-score a saved solution."""
    _add_saved_args(p)
    p.add_argument("--lam", type=float, metavar="λ", help="score with this λ (default: the file's)")
    p.add_argument("--mu", type=float, metavar="μ", help="score with this μ (default: the file's)")
    _add_saved_outputs(
        p, "print every robot's visiting order", "write the scores as JSON ('-': standard output)"
    )


def _replan(p) -> None:
    """``replan``: re-solve a saved solution after robots failed or targets changed."""
    _add_saved_args(p)
    p.add_argument(
        "--state",
        required=True,
        metavar="STATE.json",
        help='the state: {"positions": [...], "done": [...], "failed": [...], "added": [...], '
        '"removed": [...]} (every field optional; node ids 0-based, a point as [x, y])',
    )
    _add_time_limit(
        p, "wall seconds of the search, compilation included (default: sine+'s default ILS rounds)"
    )
    _add_seed(p)
    _add_saved_outputs(
        p,
        "print every robot's new visiting order",
        "write the replanned routes as JSON (sine_jax.replan/1; '-': stdout)",
    )


def _plot(p) -> None:
    """``plot``: draw or export a saved solution."""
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


def _pareto(p) -> None:
    """``pareto``: a λ-sweep."""
    _add_problem_args(p)
    _add_algorithm(p)
    p.add_argument(
        "--lams",
        default="0,0.25,0.5,0.75,1",
        metavar="L,L,..|a:b:n",
        help="λ values (default 0,0.25,0.5,0.75,1)",
    )
    _add_seed(p)
    p.add_argument("--seeds", metavar="S,S,..", help="several seeds; all runs compete for the front")
    p.add_argument("--all", action="store_true", help="list every run, marking the non-dominated ones")
    _add_run_args(p, lam=False)
    o = _add_output(p, "the front")
    o.add_argument("--plot", metavar="PNG", help="plot the front to an image file")
    _add_quiet(o)


def _compare(p) -> None:
    """``compare``: several algorithms on one problem."""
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
    o = _add_output(p, "one record per run")
    _add_quiet(o)
    o.add_argument("--plot", metavar="PNG", help="plot the convergence curves to an image file")
    o.add_argument("--routes-plot", metavar="PNG", help="draw each algorithm's best routes side by side")


def _info(p) -> None:
    """``info``: an instance summary."""
    p.add_argument("instance", metavar="INSTANCE", nargs="?", help="as for solve (omit with --algorithms)")
    _add_team_args(
        p,
        robots="also summarise the m-robot problem",
        depot="shared depot (0-based node id or label)",
        depots="per-robot depots (node ids or labels)",
        balanced="⌊n/m⌋..⌈n/m⌉ bounds",
        min_targets="per-robot minimum target count (--bound needs ≥ 3)",
        max_targets="per-robot maximum target count",
    )
    p.add_argument(
        "--partition",
        choices=("angle", "kmeans", "mst"),
        default="angle",
        help="partition to summarise with --robots",
    )
    _add_rounding(p, "distance rounding")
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


#: Command → the function adding its options to its sub-parser (:func:`_command`), in the
#: order ``--help`` lists them. The command's own module, ``sine_jax.cli.<command>``, runs it
#: (:data:`sine_jax.cli.COMMANDS`).
SUBPARSERS: dict[str, Callable[[argparse.ArgumentParser], None]] = {
    "solve": _solve,
    "evaluate": _evaluate,
    "replan": _replan,
    "plot": _plot,
    "front": _front,
    "pareto": _pareto,
    "compare": _compare,
    "info": _info,
}


def build_parser() -> argparse.ArgumentParser:
    """The ``sine-jax`` argument parser (one sub-parser per command, ``args.command`` its name)."""
    parser = _Parser(
        prog=PROG,
        description="Multi-robot path planning with SINE (structural-prior ant colony) and baselines, "
        "in JAX.",
        epilog="Run 'sine-jax COMMAND --help' for a command's options. Node ids are 0-based.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, add in SUBPARSERS.items():
        add(_command(sub, name))
    return parser
