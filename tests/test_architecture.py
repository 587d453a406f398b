"""The package's shape: imports flow one way (import-linter contracts in pyproject.toml) and
no module imports itself back through others — function-local imports included."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pytest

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
