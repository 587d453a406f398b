"""Helpers shared by the benchmark scripts: the paper's numbers and machine facts."""

from __future__ import annotations

import csv
import os
import platform
from pathlib import Path

PAPER_CSV = Path(__file__).resolve().parents[1].parent / "shared" / "paper" / "paper_results.csv"


def paper_csv_path() -> Path:
    env = os.environ.get("SINE_JAX_PAPER")
    return Path(env) if env else PAPER_CSV


def paper_table(scenario: str = "tsplib") -> dict:
    """``{(instance, robots, metric, algorithm): (mean, std)}`` from paper_results.csv."""
    out = {}
    with open(paper_csv_path()) as f:
        for row in csv.DictReader(f):
            if row["scenario"] != scenario:
                continue
            out[(row["instance"], int(row["robots"]), row["metric"], row["algorithm"])] = (
                float(row["mean"]),
                float(row["std"]),
            )
    return out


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
