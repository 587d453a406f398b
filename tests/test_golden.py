"""Behaviour kept across refactors: every registered algorithm reproduces the golden file
(routes and objective) recorded by ``tests/golden/record.py`` before the restructuring."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

HERE = Path(__file__).parent / "golden"
_spec = importlib.util.spec_from_file_location("golden_record", HERE / "record.py")
record = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(record)
GOLDEN = json.loads((HERE / "golden.json").read_text())
PROBLEMS = record.problems()


def _algs():
    return sorted({k.split("/")[1] for k in GOLDEN})


@pytest.mark.parametrize("alg", _algs())
def test_golden_shared_depot_seed0(alg):
    """Shared-depot problem, seed 0: routes and objective identical to the golden file."""
    assert record.run(alg, PROBLEMS["shared"], 0) == GOLDEN[f"shared/{alg}/0"]


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(GOLDEN))
def test_golden_all(key):
    """Every problem × algorithm × seed of the golden file."""
    pname, alg, seed = key.split("/")
    assert record.run(alg, PROBLEMS[pname], int(seed)) == GOLDEN[key]
