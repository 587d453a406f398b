"""The ``sine-jax`` command line, run as ``python -m sine_jax.cli`` in a subprocess."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import sine_jax as sj
from sine_jax.cli import main

ROOT = Path(__file__).resolve().parent.parent
TINY = ["uniform-12", "--robots", "2"]
BUDGET = ["--iters", "4", "--ants", "4", "--chunk", "2"]


def _env():
    env = dict(os.environ, MPLBACKEND="Agg", JAX_PLATFORMS="cpu")
    env.pop("PYTHONPATH", None)
    return env


def cli(*args, cwd=None, timeout=180):
    """Run the CLI; return the CompletedProcess (text mode)."""
    return subprocess.run(
        [sys.executable, "-m", "sine_jax.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd or ROOT,
        env=_env(),
        timeout=timeout,
    )


def _ok(p):
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    return p


def test_help_lists_commands(capsys):
    """--help exits 0 and names every command; solve --help lists the documented options."""
    p = _ok(cli("--help"))
    for c in ("solve", "pareto", "compare", "evaluate", "plot", "info"):
        assert c in p.stdout
    for c in ("solve", "pareto", "compare", "evaluate", "plot", "info"):
        with pytest.raises(SystemExit) as e:
            main([c, "--help"])
        assert e.value.code == 0
        text = capsys.readouterr().out
        assert text.startswith("usage: sine-jax " + c)
        if c == "solve":
            for opt in (
                "--robots",
                "--depot",
                "--depots",
                "--balanced",
                "--lam",
                "--json",
                "--tour-dir",
                "--plot",
            ):
                assert opt in text


def test_solve_json_tours_plot(tmp_path):
    """solve writes JSON that evaluate() confirms, one TSPLIB tour per robot and a PNG."""
    out, tours, png = tmp_path / "s.json", tmp_path / "tours", tmp_path / "r.png"
    p = _ok(
        cli(
            "solve",
            *TINY,
            "-a",
            "sine",
            "--depot",
            "0",
            "--balanced",
            "--lam",
            "0.3",
            *BUDGET,
            "--json",
            str(out),
            "--tour-dir",
            str(tours),
            "--plot",
            str(png),
            "--backbone",
            "--seed",
            "1",
        )
    )
    assert "total=" in p.stdout
    rec = json.loads(out.read_text())
    prob = sj.Problem.balanced(sj.resolve_instance("uniform-12"), 2, depots=0)
    ev = sj.evaluate(prob, rec["routes"], lam=0.3)
    assert np.isclose(ev.total, rec["total"]) and np.isclose(ev.max, rec["max"])
    assert np.isclose(ev.objective, rec["objective"]) and rec["lam"] == pytest.approx(0.3)
    assert rec["algorithm"] == "sine" and rec["seed"] == 1 and rec["n_iters"] == 4
    assert rec["stop_reason"] == "n_iters" and len(rec["history"]["best"]) == 4
    files = sorted(tours.glob("*.tour"))
    assert len(files) == 2
    for k, f in enumerate(files):
        t = sj.load_tour(f)
        assert t[0] == 0 and sorted(t[1:].tolist()) == sorted(rec["routes"][k])
    assert png.stat().st_size > 5000


def test_solve_per_robot_depots_and_params(tmp_path):
    """--depots gives per-robot depots; --param and --mu reach the run's parameters."""
    out = tmp_path / "s.json"
    _ok(
        cli(
            "solve",
            *TINY,
            "--depots",
            "3,7",
            "-a",
            "aco",
            "--mu",
            "0.5",
            "--param",
            "alpha=1.5",
            *BUDGET,
            "--json",
            str(out),
            "-q",
        )
    )
    rec = json.loads(out.read_text())
    assert rec["depots"] == [3, 7] and rec["mode"] == "per_robot"
    assert rec["parameters"]["alpha"] == 1.5 and rec["mu"] == 0.5
    prob = sj.Problem(sj.resolve_instance("uniform-12"), 2, depots=[3, 7])
    assert np.isclose(sj.evaluate(prob, rec["routes"], lam=rec["lam"], mu=0.5).objective, rec["objective"])


def test_pareto_front(tmp_path):
    """pareto prints a table and writes a non-dominated front (JSON) and a plot."""
    out, png = tmp_path / "f.json", tmp_path / "f.png"
    p = _ok(
        cli(
            "pareto",
            *TINY,
            "-a",
            "sine",
            "--balanced",
            "--lams",
            "0:1:3",
            *BUDGET,
            "--all",
            "--json",
            str(out),
            "--plot",
            str(png),
        )
    )
    assert "non-dominated" in p.stdout
    rec = json.loads(out.read_text())
    assert len(rec["runs"]) == 3 and 1 <= len(rec["front"]) <= 3
    assert sorted(r["lam"] for r in rec["runs"]) == [0.0, 0.5, 1.0]
    f = rec["front"]
    for a in f:
        assert not any(
            b["total"] <= a["total"]
            and b["max"] <= a["max"]
            and (b["total"], b["max"]) != (a["total"], a["max"])
            for b in rec["runs"]
        )
    assert all(f[i]["total"] <= f[i + 1]["total"] for i in range(len(f) - 1))
    assert png.stat().st_size > 5000


def test_compare_table(tmp_path):
    """compare runs each algorithm and prints total / max / J / time; JSON holds every run."""
    out = tmp_path / "c.json"
    p = _ok(cli("compare", *TINY, "-a", "sine,aco", *BUDGET, "--json", str(out)))
    head = p.stdout.splitlines()[1]
    for col in ("algorithm", "total", "max", "J", "time"):
        assert col in head
    assert any(l.startswith("sine ") for l in p.stdout.splitlines())
    assert any(l.startswith("aco ") for l in p.stdout.splitlines())
    runs = json.loads(out.read_text())["runs"]
    assert [r["algorithm"] for r in runs] == ["sine", "aco"]


def test_info(capsys):
    """info prints n, metric, bbox, MST weight and Christofides length; --algorithms lists sine."""
    p = _ok(cli("info", "clustered-30", "--robots", "3", "--depot", "0"))
    for key in ("n ", "metric", "bbox", "mst_weight", "christofides_length", "partition_angle_sizes"):
        assert key in p.stdout
    inst = sj.resolve_instance("clustered-30")
    w = float(next(l for l in p.stdout.splitlines() if l.startswith("mst_weight")).split()[1])
    assert w == pytest.approx(sj.priors.mst(sj.Problem(inst, 3, depots=0)).weight, rel=1e-5)
    assert main(["info", "--algorithms"]) == 0
    out = capsys.readouterr().out
    assert "sine" in out and "aco" in out


def test_info_bound(capsys):
    """info --bound lp prints sj.lower_bound's value; bad combinations are one-line errors (exit 2)."""
    assert (
        main(["info", "clustered-30", "--robots", "3", "--balanced", "--bound", "lp", "--no-christofides"])
        == 0
    )
    out = capsys.readouterr().out
    got = float(next(l for l in out.splitlines() if l.startswith("total_lower_bound")).split()[1])
    prob = sj.Problem.balanced(sj.resolve_instance("clustered-30"), 3)
    assert got == pytest.approx(sj.lower_bound(prob).value, rel=1e-4)
    for argv in (
        ["info", "clustered-30", "--bound", "lp"],
        ["info", "clustered-30", "--robots", "2", "--depot", "0", "--bound", "lp"],
    ):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "error" in err[0]


def test_experiments_run_as_a_module():
    """The experiments package runs as ``python -m experiments`` (the CLI does not import it:
    nothing in sine_jax imports experiments); ``plan`` needs no solving."""
    cfgs = sorted((ROOT / "experiments" / "configs").glob("*.toml"))
    if not cfgs:
        pytest.skip("no experiment configs")
    p = subprocess.run(
        [sys.executable, "-m", "experiments", "plan", str(cfgs[0])], cwd=ROOT, capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr
    assert cli("experiment", "plan", str(cfgs[0])).returncode == 2  # no such subcommand


BAD = {
    "unknown instance": ["solve", "no-such-instance", "--robots", "2"],
    "bad generator option": ["solve", "uniform-10-z3", "--robots", "2"],
    "robots > targets": ["solve", "uniform-5", "--robots", "9"],
    "lam out of range": ["solve", *TINY, "--lam", "1.5"],
    "lam not a number": ["solve", *TINY, "--lam", "abc"],
    "depot out of range": ["solve", *TINY, "--depot", "99"],
    "wrong depot count": ["solve", *TINY, "--depots", "1,2,3"],
    "depot not an int": ["solve", *TINY, "--depots", "1,x"],
    "unknown algorithm": ["solve", *TINY, "-a", "nope"],
    "unknown param": ["solve", *TINY, "--param", "zeta=1"],
    "bounds infeasible": ["solve", *TINY, "--max-targets", "3"],
    "missing robots": ["solve", "uniform-12"],
    "bad lams": ["pareto", *TINY, "--lams", "0,2"],
    "unknown command": ["frobnicate"],
    "unwritable output": ["solve", *TINY, "--json", "/proc/no/such/x.json"],
    "bad time limit": ["compare", *TINY, "--time-limit", "-1"],
}


@pytest.mark.parametrize("args", list(BAD.values()), ids=list(BAD))
def test_bad_input_one_line_exit_2(args, capsys):
    """Bad input (in-process main): SystemExit(2), exactly one 'sine-jax: error:' stderr line."""
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sine-jax: error: "), lines


@pytest.mark.parametrize("name", ["unknown instance", "lam out of range"])
def test_bad_input_subprocess(name):
    """The same through a real process: exit status 2, one stderr line, no traceback."""
    p = cli(*BAD[name])
    assert p.returncode == 2, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sine-jax: error: "), p.stderr
    assert "Traceback" not in p.stderr + p.stdout


@pytest.mark.parametrize(
    ("sig", "times", "code"),
    [("SIGINT", 1, 130), ("SIGTERM", 1, 143), ("SIGINT", 2, 130), ("SIGTERM", 2, 143)],
    ids=["ctrl-c", "sigterm", "ctrl-c-twice", "sigterm-twice"],
)
def test_ctrl_c_keeps_best_so_far(tmp_path, sig, times, code):
    """SIGINT or SIGTERM (once, or twice in a row) during a long run stops it, prints the
    best-so-far, writes its JSON whole (atomically), records the stop and exits 130 / 143."""
    out = tmp_path / "int.json"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sine_jax.cli",
            "solve",
            *TINY,
            "-a",
            "sine",
            "--iters",
            "10000000",
            "--ants",
            "4",
            "--chunk",
            "2",
            "--progress",
            "--json",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env=_env(),
        # A shell's background job ignores SIGINT; the child must not inherit that.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    err: list[str] = []
    reader = threading.Thread(target=lambda: err.extend(iter(lambda: proc.stderr.read(1), "")), daemon=True)
    reader.start()
    deadline = time.time() + 120
    started = re.compile(r"\b[1-9][0-9]*/10000000\b")  # the progress bar past 0: a chunk has run
    while not started.search("".join(err)) and time.time() < deadline:
        time.sleep(0.2)
    assert time.time() < deadline, "the run never started iterating"
    time.sleep(0.5)
    for _ in range(times):
        proc.send_signal(getattr(signal, sig))
        time.sleep(0.05)
    stdout, _ = proc.communicate(timeout=60)
    reader.join(timeout=5)
    assert proc.returncode == code, "".join(err)
    assert "Traceback" not in "".join(err)
    assert "interrupted" in stdout
    rec = json.loads(out.read_text())
    assert rec["stop_reason"] == "interrupted" and 0 < rec["n_iters"] < 10000000
    prob = sj.Problem(sj.resolve_instance("uniform-12"), 2)
    assert np.isclose(sj.evaluate(prob, rec["routes"], lam=rec["lam"]).total, rec["total"])


def test_compare_checks_every_algorithm_before_solving(tmp_path):
    """compare refuses settings a later algorithm cannot take (GA with 2 ants; joint with
    ACS) before the first solve: one line, exit 2, nothing written."""
    for extra, msg in (
        (["--ants", "2"], "n_ants: 'ga' needs at least 3 ants"),
        (["--partition", "joint"], "by 'ga'"),
    ):
        out = tmp_path / "c.json"
        p = cli("compare", *TINY, "-a", "sine,ga,acs", "--iters", "2", *extra, "--json", str(out))
        assert p.returncode == 2 and msg in p.stderr and len(p.stderr.strip().splitlines()) == 1
        assert not out.exists() and "sine " not in p.stdout


def test_compare_keeps_finished_work_when_a_later_run_fails(tmp_path, monkeypatch, capsys):
    """A failure in a later algorithm's run still prints the table and writes the JSON of the
    algorithms that finished, then exits 2 naming the failure."""
    from sine_jax.solver import api

    real = api.solve

    def flaky(problem, algorithm, **kw):
        if algorithm == "aco":
            raise ValueError("simulated failure")
        return real(problem, algorithm, **kw)

    monkeypatch.setattr(api, "solve", flaky)
    monkeypatch.setattr("sine_jax.cli.compare.solve", flaky)  # the function the command calls
    out = tmp_path / "c.json"
    with pytest.raises(SystemExit) as e:
        main(["compare", *TINY, "-a", "sine,aco", "--iters", "2", "--ants", "4", "--json", str(out)])
    assert e.value.code == 2
    cap = capsys.readouterr()
    assert "aco: simulated failure" in cap.err and "sine" in cap.out
    rec = json.loads(out.read_text())
    assert [r["algorithm"] for r in rec["runs"]] == ["sine"]


def test_outputs_checked_before_the_run(tmp_path):
    """--tour-dir under a file, --plot for an explicit-weight instance and info --json DIR
    fail at once (one line, exit 2), before any solving."""
    f = tmp_path / "file"
    f.write_text("x")
    gr = tmp_path / "w.tsp"
    gr.write_text(
        "NAME : w\nTYPE : TSP\nDIMENSION : 4\nEDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : FULL_MATRIX\n"
        "EDGE_WEIGHT_SECTION\n0 1 2 3\n1 0 4 5\n2 4 0 6\n3 5 6 0\nEOF\n"
    )
    for args, msg in (
        (["solve", *TINY, "-a", "sine", "--iters", "2", "--tour-dir", str(f / "sub")], "output: cannot"),
        (
            [
                "solve",
                str(gr),
                "--robots",
                "2",
                "--iters",
                "2",
                "--partition",
                "kmeans",
                "--plot",
                str(tmp_path / "p.png"),
            ],
            "plot:",
        ),
        (["info", "uniform-12", "--json", str(tmp_path)], "is a folder"),
    ):
        p = cli(*args)
        assert p.returncode == 2 and msg in p.stderr, p.stderr
        assert len(p.stderr.strip().splitlines()) == 1


def test_json_to_a_full_device_is_one_line(tmp_path):
    """--json /dev/full (the disk fills while writing): one line on stderr, exit 2."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    p = cli("solve", *TINY, "-a", "sine", "--iters", "2", "--ants", "4", "--json", "/dev/full")
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "No space" in p.stderr


def test_defaults_are_the_strongest_and_work_without_coordinates(tmp_path, capfd):
    """solve defaults to sine+; an explicit-weight instance (gr24-like: no coordinates) gets a
    partition that works (k-means) instead of 'angle needs coordinates'."""
    import inspect

    assert inspect.signature(sj.solve).parameters["algorithm"].default == "sine+"
    gr = tmp_path / "w.tsp"
    gr.write_text(
        "NAME : w\nTYPE : TSP\nDIMENSION : 5\nEDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : FULL_MATRIX\n"
        "EDGE_WEIGHT_SECTION\n0 1 2 3 4\n1 0 4 5 6\n2 4 0 6 7\n3 5 6 0 8\n4 6 7 8 0\nEOF\n"
    )
    assert main(["solve", str(gr), "--robots", "2", "-a", "sine", "--iters", "2", "--ants", "4"]) == 0
    capfd.readouterr()
    assert main(["solve", *TINY, "--iters", "2", "--ants", "4", "--time-limit", "3"]) == 0
    assert "algorithm=sine+" in capfd.readouterr().out


def test_help_and_bad_options_import_no_jax():
    """``--help``, ``python -m sine_jax`` and an option the parser refuses answer from the parser
    alone: neither JAX nor numpy nor a command's module is imported."""
    code = (
        "import sys, runpy; sys.argv = ['sine_jax'] + sys.argv[1:]\n"
        "try:\n    runpy.run_module('sine_jax', run_name='__main__')\n"
        "except SystemExit as e:\n    rc = e.code\n"
        "heavy = ('jax', 'numpy')\n"
        "mods = sorted(m for m in sys.modules if m.split('.')[0] in heavy or m.startswith('sine_jax.cli.'))\n"
        "print(rc, mods, file=sys.stderr)"
    )
    for args in (["--help"], ["solve", "--help"], ["solve", "uniform-12", "--robots", "x"], ["nope"]):
        p = subprocess.run(
            [sys.executable, "-c", code, *args],
            capture_output=True,
            text=True,
            cwd=ROOT,
            env=_env(),
            timeout=60,
        )
        last = p.stderr.strip().splitlines()[-1]
        want = "0" if "--help" in args else "2"
        assert last == f"{want} ['sine_jax.cli.base', 'sine_jax.cli.parser']", (args, p.stderr)


def test_every_command_has_its_module():
    """One table: every sub-parser's command is run by ``sine_jax.cli.<command>.run``; the
    parser's ``front --method`` choices are the front's methods."""
    import importlib

    from sine_jax.cli import COMMANDS
    from sine_jax.cli.parser import FRONT_METHODS, build_parser
    from sine_jax.front import METHODS

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert (
        list(COMMANDS)
        == list(sub.choices)
        == ["solve", "evaluate", "replan", "plot", "front", "pareto", "compare", "info"]
    )
    for name, module in COMMANDS.items():
        assert callable(importlib.import_module(module).run), name
    assert FRONT_METHODS == METHODS


def test_help_has_examples_and_exit_codes():
    """Every subcommand's --help ends with examples and the exit statuses."""
    for c in ("solve", "pareto", "compare", "evaluate", "plot", "info"):
        p = cli(c, "--help")
        assert p.returncode == 0 and "examples:" in p.stdout and "143 after SIGTERM" in p.stdout
        if c == "info":  # every flag that --bound needs is shown
            assert all(f in p.stdout for f in ("--robots", "--balanced", "--min-targets", "--max-targets"))


def test_routes_and_units(tmp_path):
    """--routes prints each robot's visiting order (depot first and last); a lat/lon instance's
    lengths are printed in km with the unit in the header and the summary."""
    p = _ok(cli("solve", *TINY, "-a", "sine", "--depot", "0", "--iters", "2", "--ants", "4", "--routes"))
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("robot ") and "→" in ln]
    assert len(lines) == 2
    assert all(ln.split(": ")[1].startswith("0 → ") and ln.endswith("→ 0") for ln in lines)
    csv = tmp_path / "ll.csv"
    rows = (f"p{i},{-74.6 + 0.01 * i},{164.2 + 0.02 * (i % 3)}" for i in range(8))
    csv.write_text("label,lat,lon\n" + "\n".join(rows))
    p = _ok(cli("solve", str(csv), "--robots", "2", "-a", "sine", "--iters", "2", "--ants", "4"))
    assert "length (km)" in p.stdout and " km max=" in p.stdout


def test_json_to_stdout_and_quiet_everywhere(capfd):
    """--json - puts the JSON alone on stdout (the table goes to stderr) and parses; -q exists
    on every subcommand and prints nothing on stdout for pareto / compare / info (in this
    process: what reaches file descriptors 1 and 2)."""
    assert main(["solve", *TINY, "-a", "sine", "--iters", "2", "--ants", "4", "--json", "-"]) == 0
    out, err = capfd.readouterr()
    rec = json.loads(out)
    assert rec["format"] == "sine_jax.solution/1" and "robot" in err
    assert main(["info", "uniform-12", "--json", "-"]) == 0
    assert json.loads(capfd.readouterr().out)["n"] == 12
    for args in (
        ["pareto", *TINY, "-a", "sine", "--iters", "2", "--ants", "4", "--lams", "0,1"],
        ["compare", *TINY, "-a", "sine", "--iters", "2", "--ants", "4"],
        ["info", "uniform-12"],
    ):
        assert main([*args, "-q"]) == 0, args
        assert capfd.readouterr().out == "", args
