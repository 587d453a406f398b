"""Helpers shared by the benchmark scripts: the paper's numbers and machine facts."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root: experiments

import sine_jax

#: Every benchmark runs as the command line does: disk caches and XLA's CPU kernels, set up when
#: the script imports this module (before it starts JAX).
CONFIG = sine_jax.configure()


def paper_table(scenario: str = "tsplib") -> dict:
    """``{(instance, robots, metric, algorithm): (mean, std)}`` of the paper's tables (read by
    :mod:`experiments.paper`, the one reader of ``paper_results.csv``)."""
    from experiments.paper import load_results

    return {k[1:]: v for k, v in load_results().items() if k[0] == scenario}


def paper_instances(scenario: str = "tsplib") -> list[str]:
    """Instances of the paper's tables that map to a TSPLIB file, in size order."""
    names = {k[0] for k in paper_table(scenario)}
    names.discard("unknown500")
    import sine_jax as sj

    return sorted(names, key=lambda n: sj.load_tsplib(n).n)


def machine() -> str:
    import jax

    return (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"JAX {jax.__version__} on {jax.devices()[0].platform}"
    )


def commit() -> str:
    """The checkout's short commit, ``+dirty`` when tracked files differ from it."""
    root = Path(__file__).resolve().parents[1]
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "-uno"], cwd=root, capture_output=True, text=True
        )
        return out.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except OSError:
        return "unknown"
