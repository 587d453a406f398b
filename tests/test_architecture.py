"""The package's shape: imports flow one way (import-linter contracts in pyproject.toml), no
module imports itself back through others — function-local imports included — and the house
rules: imports at the top of each module, no module over 600 lines, no function over 80."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pytest

from sine_jax import _deps

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")


def import_graph(pkg_dir: Path, name: str = "sine_jax") -> nx.DiGraph:
    """Module → module edges of every ``import`` / ``from … import`` in ``pkg_dir``, wherever it
    stands (module level or inside a function), restricted to the package's own modules."""
    mods = {}
    for p in pkg_dir.rglob("*.py"):
        rel = p.relative_to(pkg_dir.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = p
    g = nx.DiGraph()
    g.add_nodes_from(mods)
    for mod, p in mods.items():
        is_pkg = p.name == "__init__.py"
        base = mod.split(".") if is_pkg else mod.split(".")[:-1]
        for node in ast.walk(ast.parse(p.read_text(), str(p))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    head = base[: len(base) - node.level + 1]
                    src = ".".join(head + ([node.module] if node.module else []))
                else:
                    src = node.module or ""
                targets = [f"{src}.{a.name}" if f"{src}.{a.name}" in mods else src for a in node.names]
            for t in targets:
                while t and t not in mods:  # a name inside a module → that module
                    t = t.rpartition(".")[0]
                if t and t != mod and t.split(".")[0] == name:
                    g.add_edge(mod, t)
    return g


def _cycles(g: nx.DiGraph) -> list:
    # A module importing its own ancestor package (whose __init__ re-exports it) is not a
    # cycle of logic; the package's edges to its submodules stay, so a cycle through a
    # re-exporting package (solver → layout → layout.preparation → … → solver) is one.
    h = g.copy()
    h.remove_edges_from([(a, b) for a, b in g.edges if a.startswith(b + ".")])
    return [c for c in nx.simple_cycles(h)]


def test_no_import_cycles():
    """No import cycle among sine_jax's modules, function-local imports included."""
    assert _cycles(import_graph(ROOT / "sine_jax")) == []


def test_package_never_imports_experiments_or_benchmarks():
    """Nothing in sine_jax imports the sibling experiments/ or benchmarks/ folders."""
    for p in (ROOT / "sine_jax").rglob("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            assert not any(n.split(".")[0] in ("experiments", "benchmarks") for n in names), p


def _lint(cwd: Path, pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    return subprocess.run([str(LINT), "--no-cache"], cwd=cwd, env=env, capture_output=True, text=True)


@pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed (pip install -e '.[dev]')")
def test_import_contracts_kept():
    """The layer contracts of pyproject.toml hold (lint-imports exits 0)."""
    p = _lint(ROOT)
    assert p.returncode == 0, p.stdout + p.stderr


@pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed (pip install -e '.[dev]')")
def test_checkers_catch_a_planted_violation(tmp_path):
    """A copy of the package with one function-local upward import (problem → solver) breaks
    the layer contract and makes an import cycle: both checkers say so."""
    shutil.copytree(ROOT / "sine_jax", tmp_path / "sine_jax", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    inst = tmp_path / "sine_jax" / "problem" / "instance.py"
    inst.write_text(
        inst.read_text() + "\n\ndef _planted():\n    from ..solver import solve\n\n    return solve\n"
    )
    p = _lint(tmp_path, pythonpath=tmp_path)
    assert p.returncode != 0
    assert "sine_jax.problem is not allowed to import sine_jax.solver" in p.stdout
    cycles = _cycles(import_graph(tmp_path / "sine_jax"))
    assert any("sine_jax.problem.instance" in c for c in cycles)


# ------------------------------------------------------------------------------ house rules
PKG = ROOT / "sine_jax"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80

#: Optional packages (``[project.optional-dependencies]`` only; sine_jax._deps.OPTIONAL names
#: each one's extra): imported where used, anywhere in the package.
OPTIONAL_DEPENDENCIES = frozenset({"folium", "global_land_mask", "rasterio"})

#: The lazy loader of ``sine_jax/__init__.py`` (PEP 562): its imports are what it is for.
LAZY_LOADER = ("__init__.py", "__getattr__")

#: Required but heavy dependencies imported where used, to keep them off an import path that
#: would otherwise pay for them: ``(module file, function, imported module)``, each with its
#: reason in a comment at the import. Measured on this VM: matplotlib 0.15 s (pyplot 0.6 s),
#: scipy.spatial 0.08 s, scipy.optimize 0.2 s, networkx 0.15 s, jax 0.35 s.
DEFERRED = frozenset(
    {
        # matplotlib: off `import sine_jax.front` / `sine_jax.export` (the CLI's parser imports
        # sine_jax.front); sine_jax.plotting, which only draws, imports it at the top.
        ("display.py", "route_colors", "matplotlib"),
        ("export.py", "_colours", "matplotlib.colors"),
        ("front/html.py", "_scatter", "matplotlib.ticker"),
        ("front/model.py", "plot", "sine_jax.plotting.pareto"),
        # matplotlib: a command draws only when asked (--plot); the CLI's start-up stays without it.
        ("cli/figures.py", "routes_ax", "matplotlib.pyplot"),
        ("cli/figures.py", "save_routes_row", "matplotlib.pyplot"),
        ("cli/figures.py", "use_agg", "matplotlib"),
        # scipy.spatial: the nearest-neighbour lengths of point distances only (0.2 s a plain
        # solve never pays); tqdm: the progress bar only where progress=True.
        ("layout/distances.py", "nearest_neighbour_points", "scipy.spatial"),
        ("solver/loop.py", "_progress", "tqdm.auto"),
        # scipy.spatial, scipy.optimize, networkx: off the import path of a solve (sine_jax.priors)
        # that does not need them (large instances, per-robot depots, small odd sets).
        ("priors/_geometry.py", "knn", "scipy.spatial"),
        ("priors/backbone.py", "_candidate_graph", "scipy.spatial"),
        ("priors/backbone.py", "_planar_graph", "scipy.spatial"),
        ("priors/backbone.py", "_knn_edges", "scipy.spatial"),
        ("priors/backbone.py", "to_networkx", "networkx"),
        ("priors/initial_tour.py", "_exact_matching", "networkx"),
        ("priors/partitions.py", "_nearest_distance", "scipy.spatial"),
        ("priors/partitions.py", "_match_depots", "scipy.optimize"),
        # scipy.optimize: the integer program of the sizes skills allow (requires only).
        ("priors/skills.py", "skill_sizes", "scipy.optimize"),
        # jax: sine_jax.configure and the host modules' disk caches run without importing JAX.
        ("_cache.py", "_configure_jax", "jax"),
        ("_cache.py", "_install_jax_store", "jax._src"),
        ("_cache.py", "_install_jax_store", "jax._src.compilation_cache_interface"),
        ("_xla_flags.py", "_initialized", "jax._src"),
    }
)

# Split by the cli/layout/search work of #37; the coordinator empties these lists at merge.
PENDING_LOCAL_IMPORTS: frozenset[str] = frozenset()
PENDING_MODULES: frozenset[str] = frozenset()
PENDING_FUNCTIONS: frozenset[tuple[str, str]] = frozenset()


def _modules(pkg: Path = PKG) -> list[tuple[str, ast.Module, str]]:
    """``(path inside the package, syntax tree, text)`` of every module of ``pkg``."""
    return [
        (p.relative_to(pkg).as_posix(), ast.parse(p.read_text(), str(p)), p.read_text())
        for p in sorted(pkg.rglob("*.py"))
    ]


def _functions(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node


def _imported(node: ast.Import | ast.ImportFrom, rel: str) -> list[str]:
    """The absolute names of the modules an import statement in ``rel`` imports from."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if not node.level:
        return [node.module or ""]
    base = ["sine_jax", *rel.split("/")[:-1]]  # the package holding ``rel`` (an __init__ too)
    head = base[: len(base) - node.level + 1]
    return [".".join(head + ([node.module] if node.module else []))]


def _local_imports(pkg: Path = PKG) -> set[tuple[str, str, str]]:
    """``(module file, innermost function, imported module)`` of every import inside a function."""
    found = set()
    for rel, tree, _ in _modules(pkg):
        for fn in _functions(tree):
            inner = {id(n) for f in _functions(fn) if f is not fn for n in ast.walk(f)}
            for node in ast.walk(fn):
                if isinstance(node, (ast.Import, ast.ImportFrom)) and id(node) not in inner:
                    found.update((rel, fn.name, m) for m in _imported(node, rel))
    return found


def _import_offenders(pkg: Path = PKG) -> list[tuple[str, str, str]]:
    return sorted(
        (rel, fn, mod)
        for rel, fn, mod in _local_imports(pkg)
        if mod.split(".")[0] not in OPTIONAL_DEPENDENCIES
        and (rel, fn) != LAZY_LOADER
        and (rel, fn, mod) not in DEFERRED
        and rel not in PENDING_LOCAL_IMPORTS
    )


def _long_functions(pkg: Path = PKG) -> dict[tuple[str, str], int]:
    """``(module file, function) → lines`` (decorators and docstring included) over the limit."""
    over = {}
    for rel, tree, _ in _modules(pkg):
        for fn in _functions(tree):
            n = fn.end_lineno - min([fn.lineno, *(d.lineno for d in fn.decorator_list)]) + 1
            if n > MAX_FUNCTION_LINES:
                over[(rel, fn.name)] = n
    return over


def test_imports_at_module_top():
    """No function-local import inside the package but the optional dependencies, the lazy
    loader of ``__init__``, the listed deferred heavy dependencies, and the files still pending."""
    assert _import_offenders() == []


def test_deferred_and_pending_lists_are_exact():
    """Every listed deferred import and pending file still has a function-local import (a stale
    entry is taken out of the list)."""
    found = _local_imports()
    assert found >= DEFERRED, sorted(DEFERRED - found)
    files = {rel for rel, _, _ in found}
    assert files >= PENDING_LOCAL_IMPORTS, sorted(PENDING_LOCAL_IMPORTS - files)


def test_optional_dependencies_match_pyproject():
    """The optional dependencies are exactly sine_jax._deps.OPTIONAL's, none of them required."""
    assert set(_deps.OPTIONAL) == OPTIONAL_DEPENDENCIES
    text = (ROOT / "pyproject.toml").read_text()
    required = text.split("dependencies = [", 1)[1].split("]", 1)[0]
    for name in OPTIONAL_DEPENDENCIES:
        assert name.replace("_", "-") not in required and name not in required, name


def test_no_module_over_600_lines():
    """No module of the package over 600 lines (but those still pending)."""
    sizes = {rel: len(text.splitlines()) for rel, _, text in _modules()}
    over = {rel for rel, n in sizes.items() if n > MAX_MODULE_LINES}
    allowed = PENDING_MODULES
    assert over - allowed == set(), {rel: sizes[rel] for rel in over - allowed}
    assert allowed <= over, sorted(allowed - over)  # a stale entry is taken out of the list


def test_no_function_over_80_lines():
    """No function of the package over 80 lines, decorators and docstring included (but those
    still pending)."""
    over = _long_functions()
    assert set(over) - PENDING_FUNCTIONS == set(), {k: over[k] for k in set(over) - PENDING_FUNCTIONS}
    assert set(over) >= PENDING_FUNCTIONS, sorted(PENDING_FUNCTIONS - set(over))


def test_structure_checks_catch_planted_offenders(tmp_path):
    """A copy of the package with a function-local import of a required package (numpy) and a
    function of 81 lines: both checks name them; an optional package's local import passes."""
    shutil.copytree(PKG, tmp_path / "sine_jax", ignore=shutil.ignore_patterns("__pycache__"))
    inst = tmp_path / "sine_jax" / "problem" / "instance.py"
    body = "".join(f"    x{i} = {i}\n" for i in range(79))
    inst.write_text(
        inst.read_text()
        + "\n\ndef _planted():\n    import numpy\n\n    return numpy\n"
        + "\n\ndef _optional():\n    import folium\n\n    return folium\n"
        + f"\n\ndef _long():\n{body}    return 0\n"
    )
    assert _import_offenders(tmp_path / "sine_jax") == [("problem/instance.py", "_planted", "numpy")]
    assert set(_long_functions(tmp_path / "sine_jax")) - PENDING_FUNCTIONS == {
        ("problem/instance.py", "_long")
    }
