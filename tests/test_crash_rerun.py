"""The suite's answer to a worker's native crash (tests/conftest.py): a test that kills its
pytest-xdist worker is rerun alone at the end; it passes the suite only if that rerun passes and
nothing else failed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent

CRASH = """
import ctypes, os
from pathlib import Path

def test_crash():
    flag = Path(os.environ["CRASH_FLAG"])
    if os.environ["CRASH_MODE"] == "always" or not flag.exists():
        flag.write_text("crashed")
        ctypes.string_at(0)  # a segfault: the worker dies

def test_plain():
    assert os.environ["CRASH_MODE"] != "once+fail"
"""


@pytest.mark.parametrize(
    ("mode", "rc", "verdict"), [("once", 0, "passed"), ("always", 1, "failed"), ("once+fail", 1, "passed")]
)
def test_a_crashed_test_is_rerun_alone_and_decides(tmp_path, mode, rc, verdict):
    (tmp_path / "test_crash.py").write_text(CRASH)
    env = dict(os.environ, CRASH_MODE=mode, CRASH_FLAG=str(tmp_path / "flag"), PYTHONPATH=str(TESTS))
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "conftest", "-p", "no:cacheprovider", "-n", "2"]
    p = subprocess.run(
        [*cmd, "--dist", "loadfile", str(tmp_path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == rc, p.stdout[-2000:]
    assert f"worker crash: 1 test(s) rerun alone, {verdict}" in p.stdout
