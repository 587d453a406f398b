"""experiments: config expansion, the crash-safe JSONL store, a smoke study end to end, its
report, resuming after a truncated line or a SIGKILL with exactly one record per run, and the
reliability contract: exit codes (0 complete, 1 incomplete, 2 config error, 3 write error), bad
JSONL lines skipped with a warning, a full disk leaving every earlier record intact. The
kill -9 fault-injection loop is in test_runner_faults.py."""

import csv
import io
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experiments import config as C
from experiments import paper, runner, store
from experiments.report import report

ROOT = Path(__file__).resolve().parent.parent


SMOKE = """
study = "smoke"
kind = "tables"
title = "smoke test"
instances = ["uniform-12"]
robots = {robots}
algorithms = ["sine", "aco", "not-registered-yet"]
lams = [0.5]

[problem]
mode = "free"
bounds = "balanced"

[budget.smoke]
n_ants = 3
n_iters = 4
seeds = 2

[report]
layout = "by_instance"
paper_scenario = "tsplib"
"""


def _config(tmp: Path, robots="[2]", name="smoke.toml") -> Path:
    p = tmp / name
    p.write_text(SMOKE.format(robots=robots))
    return p


def _lines(path: Path) -> list:
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()]


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """One smoke study (uniform-12, m = 2, SINE and ACO, 2 seeds, 4 iterations)."""
    tmp = tmp_path_factory.mktemp("smoke")
    cfg = _config(tmp)
    out = tmp / "out"
    rc = runner.main(["run", str(cfg), "--budget", "smoke", "--out", str(out), "--no-progress"])
    return cfg, out, rc


def test_expand_keys_grid_and_skips(tmp_path):
    """Runs = seeds × λ × gridded params in solve_batch order, unique keys, unregistered
    algorithms skipped; budget overrides apply."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        'study = "x"\nkind = "ablation"\ninstances = ["eil51"]\nrobots = [2, 4]\n'
        'algorithms = ["sine", "nope"]\n'
        "lams = [0.0, 1.0]\n[params.sine]\nkappa = [0.0, 5.0]\nalpha = 1.0\n[budget.quick]\nseeds = [3, 7]\n"
    )
    st = C.load(cfg, "quick")
    assert st.seeds == [3, 7] and st.n_ants == C.BUDGETS["quick"]["n_ants"]
    batches, skipped = C.expand(st, {"sine": None, "aco": None})
    assert skipped == ["nope"] and len(batches) == 2
    b = batches[0]
    assert b.scalars == {"alpha": 1.0} and b.grid == {"kappa": [0.0, 5.0]}
    assert [(s, lam, g["kappa"]) for _, s, lam, g in b.runs] == [
        (s, lam, k) for s in (3, 7) for lam in (0.0, 1.0) for k in (0.0, 5.0)
    ]
    keys = [r[0] for bb in batches for r in bb.runs]
    assert len(keys) == len(set(keys)) == 16
    assert "kappa=5" in keys[1] and "lam=0" in keys[0] and "seed=3" in keys[0]
    with pytest.raises(ValueError, match="budget"):
        C.load(cfg, "huge")


def test_store_repairs_truncated_tail(tmp_path):
    """A partial last line (a write cut by kill -9) is ignored by readers and cut off before
    the next append; duplicated keys are read once."""
    p = tmp_path / store.RESULTS
    p.write_text('{"key": "a", "v": 1}\n{"key": "b", "v": 2}\n{"key": "c", "v"')
    with pytest.warns(store.BadRecordWarning, match="line 3: truncated last line"):
        assert [r["key"] for r in store.read_records(p)] == ["a", "b"]
    with pytest.warns(store.BadRecordWarning, match="line 3: truncated"), store.Store(tmp_path) as s:
        assert s.repaired == len('{"key": "c", "v"') and s.done == {"a", "b"}
        s.append([{"key": "c", "v": 3}, {"key": "a", "v": 9}])
    assert [r["key"] for r in _lines(p)] == ["a", "b", "c"]
    with open(p, "a") as f:
        f.write('{"key": "a", "v": 10}\n')
    assert [r["v"] for r in store.read_records(p)] == [1, 2, 3]
    assert store.repair(p) == 0


@pytest.mark.parametrize("fault", ["enospc", "interrupt"])
def test_store_append_is_all_or_nothing(tmp_path, monkeypatch, fault):
    """A batch write cut short (the disk fills after part of it is written, or Ctrl-C between
    two write calls) is rolled back: the file is byte for byte what it was, no key is marked
    done, the error names the file; the next append works."""
    import errno

    with store.Store(tmp_path) as s:
        s.append([{"key": "a", "v": 1}])
        before = s.path.read_bytes()
        real, calls = os.write, []

        def flaky(fd, data):
            calls.append(len(data))
            if len(calls) == 1:
                return real(fd, bytes(data[: len(data) // 2]))  # a short write
            if fault == "interrupt":
                raise KeyboardInterrupt
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        monkeypatch.setattr(store.os, "write", flaky)
        big = [{"key": k, "pad": "x" * 5000} for k in "bc"]
        with pytest.raises(KeyboardInterrupt if fault == "interrupt" else OSError) as e:
            s.append(big)
        assert len(calls) == 2 and s.path.read_bytes() == before and s.done == {"a"}
        if fault == "enospc":
            assert e.value.errno == errno.ENOSPC and e.value.filename == str(s.path)
        monkeypatch.setattr(store.os, "write", real)
        s.append(big)
    assert [r["key"] for r in store.read_records(tmp_path)] == ["a", "b", "c"]


def test_store_lock(tmp_path):
    """Two runners on one folder: the second is refused."""
    with store.Store(tmp_path), pytest.raises(RuntimeError, match="another runner"), store.Store(tmp_path):
        pass


def test_smoke_run_end_to_end(smoke_run):
    """Every run is one complete JSON line with routes that partition the targets, scores
    consistent with the routes, versions and machine; a re-run writes nothing."""
    cfg, out, rc = smoke_run
    assert rc == 0
    recs = _lines(out / "results.jsonl")
    assert len(recs) == 4
    assert {r["algorithm"] for r in recs} == {"sine", "aco"} and {r["seed"] for r in recs} == {0, 1}
    for r in recs:
        for k in (
            "key",
            "instance",
            "robots",
            "algorithm",
            "parameters",
            "seed",
            "routes",
            "lengths",
            "total",
            "max",
            "objective",
            "runtime",
            "versions",
        ):
            assert k in r
        assert set(r["versions"]) >= {"sine_jax", "jax", "numpy"}
        assert sorted(x for rt in r["routes"] for x in rt) == list(range(12))
        assert [len(rt) for rt in r["routes"]] == [6, 6]
        assert r["total"] == pytest.approx(sum(r["lengths"])) and r["max"] == pytest.approx(max(r["lengths"]))
        assert r["objective"] == pytest.approx(0.5 * r["total"] + 0.5 * r["max"], rel=1e-6)
    man = json.loads((out / "manifest.json").read_text())
    assert man["skipped_algorithms"] == ["not-registered-yet"] and man["done_runs"] == 4
    s = runner.run(cfg, "smoke", out, progress=False)
    assert s["written"] == 0 and s["done"] == 4
    assert len(_lines(out / "results.jsonl")) == 4


def test_smoke_report(smoke_run):
    """The report: Markdown and LaTeX tables with the budget/machine header, the paper's
    consistency section, CSVs that parse."""
    _, out, _ = smoke_run
    files = report(out, figures=False)
    names = {Path(f).name for f in files}
    assert {"report.md", "report.tex", "cells.csv", "friedman.csv"} <= names
    md = (out / "report.md").read_text()
    assert "Total path length" in md and "Maximum single-robot path length" in md and "Friedman" in md
    assert "> Budget smoke: 3 ants × 4 iterations, 2 seeds per cell" in md and "no GPU" in md
    assert "not-registered-yet" in md
    tex = (out / "report.tex").read_text()
    assert r"\begin{tabular}" in tex and r"\textbf{" in tex
    text = (out / "cells.csv").read_text()
    assert text.startswith("table,row,column,mean,std")
    cells = list(csv.DictReader(io.StringIO(text)))
    sine = [c for c in cells if c["column"] == "SINE" and c["row"] == "uniform-12"]
    assert len(sine) == 2 and all(float(c["mean"]) > 0 and c["marker"] for c in sine)  # total, max
    from experiments.report import rank_figure

    png = rank_figure((out / "friedman.csv").read_text(), out / "friedman.png", "smoke")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000


def test_resume_after_truncated_line(smoke_run, tmp_path):
    """Cut the results after 1.5 records (as a kill mid-write would), re-run: exactly one
    record per run, the surviving record untouched."""
    cfg, out, _ = smoke_run
    lines = (out / "results.jsonl").read_text().splitlines(keepends=True)
    d = tmp_path / "cut"
    d.mkdir()
    (d / "results.jsonl").write_text(lines[0] + lines[1][: len(lines[1]) // 2])
    with pytest.warns(store.BadRecordWarning, match="line 2: truncated last line"):
        s = runner.run(cfg, "smoke", d, progress=False)
    assert s["done"] == 4
    recs = _lines(d / "results.jsonl")
    keys = [r["key"] for r in recs]
    assert len(keys) == len(set(keys)) == 4
    assert recs[0] == json.loads(lines[0])


def test_resume_after_sigkill(smoke_run, tmp_path):
    """A runner subprocess is SIGKILLed as soon as its first records are on disk; running the
    same command again finishes with exactly one record per run."""
    cfg = _config(tmp_path, robots="[2, 3]", name="kill.toml")
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "experiments",
            "run",
            str(cfg),
            "--budget",
            "smoke",
            "--out",
            str(out),
            "--no-progress",
        ],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    res = out / "results.jsonl"
    t0 = time.time()
    try:
        while time.time() - t0 < 240:
            if res.is_file() and res.stat().st_size > 0:
                break
            if proc.poll() is not None:
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    before = store.read_records(res)
    assert 1 <= len(before) < 8, "the kill should land after the first batch and before the last"
    s = runner.run(cfg, "smoke", out, progress=False)
    recs = _lines(res)
    keys = [r["key"] for r in recs]
    assert len(keys) == len(set(keys)) == s["planned"] == 8
    assert {r["robots"] for r in recs} == {2, 3}
    assert all(np.isfinite(r["total"]) for r in recs)


def _main(*args) -> int:
    return runner.main(["run", *map(str, args), "--budget", "smoke", "--no-progress"])


def _no_solving(monkeypatch):
    """Make any solve_batch call fail the test (``Failed`` is a BaseException: the runner's
    per-batch ``except Exception`` does not swallow it)."""
    import sine_jax.solver as SV

    monkeypatch.setattr(SV, "solve_batch", lambda *a, **k: pytest.fail("solve_batch called"))


@pytest.mark.parametrize(
    "case", ["unknown-algorithms", "max-minutes-0", "max-minutes-negative", "max-minutes-nan", "bad-instance"]
)
def test_config_error_exit_2(tmp_path, capsys, monkeypatch, case):
    """A config that cannot run (every algorithm unknown, an unknown instance) or a
    --max-minutes that is not > 0: one line on stderr, exit 2, validated before any solving."""
    _no_solving(monkeypatch)
    text = SMOKE.format(robots="[2]")
    extra = []
    if case == "unknown-algorithms":
        text = text.replace('["sine", "aco", "not-registered-yet"]', '["nope", "not-registered-yet"]')
    elif case == "bad-instance":
        text = text.replace('["uniform-12"]', '["uniform-12", "no-such-instance-xyz"]')
    else:
        extra = ["--max-minutes", {"max-minutes-0": "0", "max-minutes-negative": "-5"}.get(case, "nan")]
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    out = tmp_path / "out"
    rc = _main(cfg, "--out", out, *extra)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert not (out / "results.jsonl").is_file() or not (out / "results.jsonl").read_bytes()
    if case != "bad-instance":
        assert not out.exists()
    else:
        assert "no-such-instance-xyz" in err[0]


def test_time_budget_exit_1_names_missing(smoke_run, tmp_path, capsys, monkeypatch):
    """Stopped by --max-minutes before the study is complete: exit 1, never '(complete)', and
    stderr + manifest say how many runs of how many are missing and in which cells."""
    cfg, out, _ = smoke_run
    lines = (out / "results.jsonl").read_text().splitlines(keepends=True)
    d = tmp_path / "part"
    d.mkdir()
    (d / "results.jsonl").write_text(lines[0] + lines[1])  # the SINE batch, not the ACO one
    _no_solving(monkeypatch)
    rc = _main(cfg, "--out", d, "--max-minutes", "1e-9")
    err = capsys.readouterr().err
    assert rc == 1
    assert "(complete)" not in err
    assert "2 of 4 runs missing" in err and "uniform-12 m=2 aco (2 of 2 runs)" in err
    man = json.loads((d / "manifest.json").read_text())
    assert man["done_runs"] == 2 and man["planned_runs"] == 4
    assert man["invocations"][-1]["stop"].startswith("max_minutes")
    assert man["missing"] == [
        {"instance": "uniform-12", "robots": 2, "algorithm": "aco", "missing": 2, "runs": 2}
    ]


def test_failed_batches_exit_1_not_complete(smoke_run, tmp_path, capsys, monkeypatch):
    """Every batch fails: exit 1, the summary says the batches failed and what is missing,
    not '(complete)'."""
    cfg, _, _ = smoke_run
    import sine_jax.solver as SV

    def boom(*a, **k):
        raise RuntimeError("injected failure")

    monkeypatch.setattr(SV, "solve_batch", boom)
    out = tmp_path / "fail"
    rc = _main(cfg, "--out", out)
    err = capsys.readouterr().err
    assert rc == 1
    assert "(complete)" not in err and "2 batches failed" in err
    assert "4 of 4 runs missing" in err
    assert "uniform-12 m=2 sine (2 of 2 runs)" in err and "uniform-12 m=2 aco (2 of 2 runs)" in err
    assert "injected failure" in (out / "errors.log").read_text()
    man = json.loads((out / "manifest.json").read_text())
    assert man["done_runs"] == 0 and "failed" in man["invocations"][-1]["stop"]


BAD_LINES = [
    b"[1,2]",
    b'"x"',
    b"3",
    b"null",
    b'{"key": "cut',
    b"not json",
    b'{"v": 1}',
    b'{"key": 5}',
    b"\xff\xfe",
]


def test_bad_lines_skipped_with_warning(tmp_path):
    """Non-object, non-JSON, key-less, non-UTF-8 and truncated lines are skipped, each with a
    warning naming the file and the line number, by the reader and by the Store's resume."""
    p = tmp_path / store.RESULTS
    good = [json.dumps({"key": k, "v": i}).encode() for i, k in enumerate("abc")]
    body = [good[0], *BAD_LINES[:4], good[1], *BAD_LINES[4:], good[2]]
    p.write_bytes(b"\n".join(body) + b'\n{"key": "d", "v"')  # + a truncated last line
    with pytest.warns(UserWarning) as rec:
        recs = store.read_records(p)
    assert [r["key"] for r in recs] == ["a", "b", "c"]
    msgs = [str(w.message) for w in rec]
    for n in [2, 3, 4, 5, 7, 8, 9, 10, 11, 13]:
        assert any(str(p) in m and f"line {n}:" in m for m in msgs), (n, msgs)
    with pytest.warns(UserWarning) as rec, store.Store(tmp_path) as s:
        assert s.done == {"a", "b", "c"} and s.repaired == len(b'{"key": "d", "v"')
    msgs = [str(w.message) for w in rec]
    assert any(f"line {n}:" in m for m in msgs for n in [2, 13])
    assert p.read_bytes() == b"\n".join(body) + b"\n"  # bad lines are kept, only the torn tail is cut


def test_resume_and_report_skip_bad_lines(smoke_run, tmp_path, capsys):
    """A results file with non-object / non-JSON lines: the runner resumes (re-running only the
    missing run) and the report is written; both print a warning per bad line (file, line)."""
    cfg, out, _ = smoke_run
    lines = (out / "results.jsonl").read_bytes().splitlines(keepends=True)
    d = tmp_path / "bad"
    d.mkdir()
    res = d / "results.jsonl"
    res.write_bytes(lines[0] + b"[1,2]\n" + b'"x"\n' + b"3\n" + lines[1] + b"{not json\n" + lines[2])
    rc = _main(cfg, "--out", d)
    err = capsys.readouterr().err
    assert rc == 0 and "(complete)" in err
    for n in (2, 3, 4, 6):
        assert f"warning: {res}: line {n}:" in err, err
    with pytest.warns(UserWarning):
        recs = store.read_records(res)
    assert sorted(r["key"] for r in recs) == sorted(json.loads(x)["key"] for x in lines)
    rc = runner.main(["report", str(d), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 0 and (d / "report.md").is_file()
    for n in (2, 3, 4, 6):
        assert f"warning: {res}: line {n}:" in err, err
    with pytest.warns(store.BadRecordWarning) as rec:
        report(d, figures=False)
    assert sorted(int(str(w.message).split("line ")[1].split(":")[0]) for w in rec) == [2, 3, 4, 6]


def test_corrupt_manifest_is_replaced(smoke_run, tmp_path, capsys):
    """A manifest.json that is not JSON (a crash on a file system without ordered writes) does
    not stop a resume or a report: a warning, the old bytes kept beside it, a fresh manifest."""
    cfg, out, _ = smoke_run
    d = tmp_path / "man"
    d.mkdir()
    (d / "results.jsonl").write_bytes((out / "results.jsonl").read_bytes())
    (d / "manifest.json").write_text('{"study": "smo')
    assert _main(cfg, "--out", d) == 0
    err = capsys.readouterr().err
    assert "manifest.json" in err and "warning:" in err
    assert (d / "manifest.json.corrupt").read_text() == '{"study": "smo'
    assert json.loads((d / "manifest.json").read_text())["done_runs"] == 4


def test_full_disk_dev_full(smoke_run, tmp_path, capsys):
    """results.jsonl on a full device (/dev/full: every write fails with ENOSPC): one clear
    error line, no traceback, exit 3."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    cfg, _, _ = smoke_run
    d = tmp_path / "full"
    d.mkdir()
    (d / "results.jsonl").symlink_to("/dev/full")
    rc = _main(cfg, "--out", d)
    err = capsys.readouterr().err
    assert rc == 3
    errors = [x for x in err.splitlines() if x.startswith("error:")]
    assert len(errors) == 1 and "No space left on device" in errors[0], err
    assert "Traceback" not in err and "(complete)" not in err


_LIMITED = (
    "import resource, runpy, sys; lim = int(sys.argv.pop(1)); "
    "resource.setrlimit(resource.RLIMIT_FSIZE, (lim, lim)); sys.argv[0] = 'experiments'; "
    "runpy.run_module('experiments', run_name='__main__', alter_sys=True)"
)


def test_full_disk_keeps_earlier_records(smoke_run, tmp_path):
    """A runner subprocess whose writes fail part-way through a batch (RLIMIT_FSIZE: the kernel
    writes up to the limit, then EFBIG, as on a full disk): exit 3, one error line, and the
    results file is byte for byte what it was (earlier records intact, no torn tail)."""
    cfg, out, _ = smoke_run
    lines = (out / "results.jsonl").read_bytes().splitlines(keepends=True)
    d = tmp_path / "fsize"
    d.mkdir()
    before = lines[0] + lines[1]
    (d / "results.jsonl").write_bytes(before)
    limit = len(before) + len(lines[2]) // 2
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    args = ["run", str(cfg), "--budget", "smoke", "--out", str(d), "--no-progress"]
    proc = subprocess.run(
        [sys.executable, "-c", _LIMITED, str(limit), *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 3, proc.stderr
    errors = [x for x in proc.stderr.splitlines() if x.startswith("error:")]
    assert len(errors) == 1 and "File too large" in errors[0] and "results.jsonl" in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert (d / "results.jsonl").read_bytes() == before
    assert resource.getrlimit(resource.RLIMIT_FSIZE)[0] != limit  # the limit stayed in the child


def test_paper_reference_values():
    """49 paper cells are inconsistent; the ablation table has 3 sizes × 2 metrics × 7 κ × 3 m."""
    if paper.results_csv() is None:
        pytest.skip("paper_results.csv not found")
    cells = paper.inconsistent_cells()
    assert len(cells) == 49
    assert paper.is_inconsistent("tsplib", "pr76", 2, "sine")
    assert not paper.is_inconsistent("tsplib", "eil51", 2, "sine")
    assert paper.value("tsplib", "eil51", 2, "total", "sine") == (432.0, 6.96)
    assert paper.paper_id("eil51") == "C51"
    ab = paper.ablation()
    assert len(ab) == 126 and ab[(50, 2, "total", 0.0)] == (576.0, 21.0)


def test_antarctica_points_on_land():
    """Targets lie on land inside the box; the coastal starts are fixed across team sizes."""
    globe = pytest.importorskip("global_land_mask").globe
    from experiments import antarctica as A

    ll = A.sample_land(40, seed=3)
    la0, la1, lo0, lo1 = A.box()
    assert ll.shape == (40, 2) and np.all(globe.is_land(ll[:, 0], ll[:, 1]))
    assert np.all((ll[:, 0] >= la0) & (ll[:, 0] <= la1) & (ll[:, 1] >= lo0) & (ll[:, 1] <= lo1))
    np.testing.assert_array_equal(ll, A.sample_land(40, seed=3))
    i2, d2 = A.instance(20, 2)
    i8, d8 = A.instance(20, 8)
    assert d2 == [20, 21] and d8 == list(range(20, 28))
    np.testing.assert_array_equal(i2.coords[20:22], i8.coords[20:22])
    assert i8.metric == "haversine" and 1e3 < i8.dist[d8[0], d8[1]] < 2e5
    cp = A.coast_points()
    assert cp.shape == (8, 2) and np.all(globe.is_land(cp[:, 0], cp[:, 1]))


def test_ocean_ignores_lakes():
    """Only the largest water body is sea: a one-cell lake inside land is not coast."""
    from experiments.antarctica import ocean

    land = np.ones((6, 6), dtype=bool)
    land[:, :2] = False  # the sea on the left
    land[3, 4] = False  # a lake
    sea = ocean(land)
    assert sea[:, :2].all() and not sea[3, 4] and sea.sum() == 12
