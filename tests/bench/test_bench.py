"""The benchmark command runs end to end and writes a complete report.

Timing values are read by people, never asserted here: the test checks that
every section is there with its documented keys, that every registered
planner has its rows, and that the numbers are finite and positive. The
minutes-long parts (the fresh clone's first run, which compiles, and the
800-job benchmark, which a quick run skips) are tested through their pure
parts: the fresh copy and its command, the time to the first job from a
sweep dir made here, the targets' limits and comparisons.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from research.bench import benchmark
from research.bench.benchmark import (BLOCKS, GROWTH_MIN_CALLS, GROWTH_ROUNDS, QUICK_SIZES, Cell, benchmark_targets,
                                      first_job_s, first_run_call, first_run_targets, fresh_copy, growth_ratios,
                                      job_times, main, render, target, time_cells, timed_run)
from research.planners import REGISTRY

STEP_KEYS = {"planner", "mode", "n", "moving", "median_us", "q10_us", "q90_us", "repeats", "reset_s", "block_medians_us"}
ORCA_KEYS = {"n", "moving", "agents", "median_us", "q10_us", "q90_us", "repeats", "block_medians_us"}
TARGET_KEYS = {"name", "kind", "value", "limit", "comparison", "met"}
LOG_KEYS = {"planner", "steps", "unlogged_ms", "logged_ms", "ratio", "log_us_per_step"}
LONG_KEYS = {"steps", "requested_steps", "obstacles", "planner", "outcome", "seconds", "peak_rss_kib",
             "peak_rss_children_kib", "rrd_bytes"}
# what the fixture's report gets in place of the fresh clone's first run (tens of seconds of compiling)
FIRST_RUN = {"command": "python -m research.run", "python": benchmark.THIS_ONE, "copy": "git worktree of HEAD",
             "commit": "0" * 40, "cold_s": 24.0, "warm_s": 2.5, "says_compiling": True, "says_compiling_at_s": 1.5, "compiled_the_copy": True,
             "warm_says_compiling": False, "cache_bytes": 2**20}


def positive(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    args = ["--quick", "--repeats", "3", "--budget", "0", "--long-steps", "50", "--profile", "--out", str(out)]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(benchmark, "first_run", lambda tmp, log, python: dict(FIRST_RUN))
        assert main(args) == 0
    assert not out.with_name(out.name + ".partial").exists()
    return json.loads(out.read_text())


def test_every_section_is_there(report):
    assert {"machine", "options", "step_cost", "skipped", "skipped_cells", "orca_reference", "targets", "logging", "sweep",
            "benchmark", "first_run", "long_episode", "growth"} <= set(report)
    assert report["benchmark"] is None  # quick: no 800-job benchmark
    m = report["machine"]
    assert {"cpu", "cores", "ram_bytes", "python", "numpy", "rerun", "git_commit"} <= set(m)
    assert positive(m["cores"]) and positive(m["ram_bytes"]) and m["python"] and m["numpy"] and m["rerun"]


def test_every_planner_has_a_row_per_size_and_kind(report):
    skipped = {s["planner"] for s in report["skipped"]}
    assert all(s["reason"] for s in report["skipped"])
    rows = report["step_cost"]
    assert all(set(r) == STEP_KEYS for r in rows)
    cells = {(r["planner"], r["mode"], r["n"], r["moving"]) for r in rows}
    assert len(cells) == len(rows)
    # a size whose reset would be too slow is listed with its reason instead
    for c in report["skipped_cells"]:
        assert c["reason"] and (c["planner"], c["mode"], c["n"], c["moving"]) not in cells
        cells.add((c["planner"], c["mode"], c["n"], c["moving"]))
    for name in REGISTRY:
        if name in skipped:
            continue
        mine = {(m, n, moving) for p, m, n, moving in cells if p == name}
        modes = {m for m, _, _ in mine}
        assert mine == {(m, n, moving) for m in modes for n in QUICK_SIZES for moving in (False, True)}, name
    assert {m for p, m, _, _ in cells if p == "iapf_mvvo"} == {"iapf", "mvvo"}
    for r in rows:
        assert all(positive(r[k]) for k in ("median_us", "q10_us", "q90_us", "repeats"))
        assert r["q10_us"] <= r["q90_us"]
        # the median is the lowest block's: one block of every cell per pass
        assert len(r["block_medians_us"]) == BLOCKS and r["median_us"] == min(r["block_medians_us"])
        assert r["repeats"] >= BLOCKS
        assert math.isfinite(r["reset_s"]) and r["reset_s"] >= 0


def test_orca_reference_and_targets(report):
    orca = report["orca_reference"]
    if orca:  # pyrvo installed
        assert all(set(r) == ORCA_KEYS and positive(r["median_us"]) and r["agents"] == r["n"] + 1 for r in orca)
        assert {(r["n"], r["moving"]) for r in orca} == {(n, m) for n in QUICK_SIZES for m in (False, True)}
        assert "N+1 agents" in render(report)  # the table says what do_step covers
    targets = report["targets"]
    assert all(set(t) == TARGET_KEYS and isinstance(t["met"], bool) for t in targets)
    assert all(positive(t["value"]) or isinstance(t["value"], bool) for t in targets)
    names = {t["name"] for t in targets}
    assert {"logged / unlogged episode", "sweep speed-up, 2 vs 1 workers", "first run of a fresh clone [s]",
            "second run [s]", "first run says it compiles", "peak RSS of the long episode [MiB]"} <= names
    assert not names & {"benchmark: time to the first job [s]", "benchmark: wall time [s]"}  # quick
    text = render(report)
    assert "| first run says it compiles | " in text and "| yes | == yes | met |" in text
    assert "Not measured in a quick run: the 800-job benchmark" in text
    if orca:
        assert {"iapf / ORCA", "MVVO / ORCA"} <= names
    assert report["growth"] == [] and "cost(10000) / cost(1000)" not in names  # quick: N <= 1000


def test_the_slowest_step_is_profiled(report):
    p = report["profile"]
    slowest = max(report["step_cost"], key=lambda r: r["median_us"])
    assert (p["planner"], p["mode"], p["n"], p["moving"]) == (slowest["planner"], slowest["mode"], slowest["n"],
                                                             slowest["moving"])
    assert p["top"] and all(t["function"] and t["calls"] >= 1 and t["tottime_s"] >= 0 for t in p["top"])
    assert positive(p["total_s"]) and positive(p["function_calls_per_step"])


def test_logging_sweep_and_long_episode(report):
    assert [r["planner"] for r in report["logging"]] == ["iapf", "iapf_sa", "iapf_mvvo"]
    for r in report["logging"]:
        assert set(r) == LOG_KEYS and all(positive(r[k]) for k in ("steps", "unlogged_ms", "logged_ms", "ratio"))
        assert math.isfinite(r["log_us_per_step"])  # a difference of two timings: may be negative
    sweep = report["sweep"]
    assert [(r["workers"], r["repeat"]) for r in sweep["runs"]] == [(1, 0), (2, 0)]  # quick: one run each
    assert sweep["jobs"] == 10 and all(r["jobs"] == 10 and r["jobs_failed"] == 0 for r in sweep["runs"])
    assert sweep["command"].startswith("python -m research.run -m experiment=benchmark 'seed=range(0,1)' "
                                       "family=random_clutter,crossing,crowd,traps,corridor planner=iapf,iapf_mvvo")
    assert sweep["joblib"] is None and positive(sweep["speedup_median"])
    assert sweep["best_s"] == {"1": sweep["runs"][0]["seconds"], "2": sweep["runs"][1]["seconds"]}
    assert positive(sweep["jobs"]) and positive(sweep["speedup"])
    for r in sweep["runs"]:
        assert all(positive(r[k]) for k in ("seconds", "episodes_per_s", "cpu_s", "cores_used", "mean_job_s",
                                            "jobs_in_flight", "span_s", "first_job_s"))
        # the jobs lie within the sweep: on the wall clock, which their files' mtimes use
        assert r["first_job_s"] + r["span_s"] < r["wall_clock_s"]
    assert sweep["speedup_of_the_jobs"] == pytest.approx(sweep["runs"][0]["span_s"] / sweep["runs"][1]["span_s"])
    long = report["long_episode"]
    assert set(long) == LONG_KEYS
    assert long["steps"] == long["requested_steps"] == 50 and long["outcome"] == "timeout"
    assert all(positive(long[k]) for k in ("seconds", "peak_rss_kib", "rrd_bytes"))


def test_the_sweep_diagnosis_renders(report):
    # the full run measures it only when the speed-up is missed; its keys, rendered
    both = {"1": 1.0, "2": 1.5}
    in_process = {f"{what}_{log}{cpu}_s": 0.5 for what in ("compose", "run") for log in ("logged", "unlogged")
                  for cpu in ("", "_cpu")}
    overhead = {"python_start_s": 0.05, "import_research_run_s": 0.4, "import_rerun_s": 0.5,
                "sweep_of_one_job_s": both, "sweep_of_one_job_cpu_s": both, "per_job_s": both,
                "per_job_cpu_s": both, "in_process": in_process, "per_job_overhead_cpu_s": 0.1, "ideal_speedup": 1.8}
    joblib = {"command": "-m research.run -m hydra/launcher=joblib", "runs": report["sweep"]["runs"], "speedup": 1.23}
    text = render({**report, "sweep": {**report["sweep"], "overhead": overhead, "joblib": joblib}})
    assert "Where the time goes" in text and "1.80" in text
    assert "speed-up 2 vs 1 workers through joblib: 1.23" in text


def test_cells_are_timed_in_interleaved_blocks_and_keep_the_lowest_block_median():
    """Hand-made cells: every pass times one block of each cell in turn, a
    cell's 10 calls are split into blocks of ceil(10 / 3) = 4, and its
    median is the lowest block median (a slow block, as under a burst of
    other work, does not raise it); q10 and q90 are over every call."""
    order = []

    def timer(name, per_block):
        blocks = iter(per_block)

        def time_block(k):
            order.append(name)
            return np.full(k, next(blocks), dtype=float)
        return time_block

    a = Cell({"n": 1}, timer("a", [5.0, 9.0, 4.0]), repeats=10)
    b = Cell({"n": 2}, timer("b", [2.0, 2.0, 30.0]), repeats=10)
    time_cells([a, b], blocks=3, log=lambda *_: None)
    assert order == ["a", "b", "a", "b", "a", "b"]
    ra, rb = a.timed_row(), b.timed_row()
    assert ra["median_us"] == 4.0 and ra["block_medians_us"] == [5.0, 9.0, 4.0] and ra["repeats"] == 12
    assert rb["median_us"] == 2.0 and rb["q90_us"] == 30.0 and rb["q10_us"] == 2.0 and rb["n"] == 2


class _PhasedMachine:
    """A simulated clock whose speed moves in phases, as the VM's does: a
    call costing ``us`` takes us at full speed (phases of ``fast_s``) and
    2.5 us in between (phases of ``slow_s``)."""

    def __init__(self, fast_s: float, slow_s: float):
        self.now_s, self.fast_s, self.slow_s = 0.0, fast_s, slow_s

    def cell(self, planner: str, n: int, us: float):
        def time_block(k: int) -> np.ndarray:
            out = np.empty(k)
            for i in range(k):
                factor = 1.0 if self.now_s % (self.fast_s + self.slow_s) < self.fast_s else 2.5
                out[i] = us * factor
                self.now_s += out[i] * 1e-6
            return out

        return Cell({"planner": planner, "mode": planner, "n": n, "moving": False, "reset_s": 0.0}, time_block, 300)


def test_growth_is_timed_in_pairs_that_see_the_same_machine_phase(report):
    machine = _PhasedMachine(fast_s=0.005, slow_s=0.05)  # a block at N = 10000 never fits a fast phase
    # a true ratio of 8 for "lin", 3 for "flat"; "alone" has no N = 10000 cell, so no pair
    cells = [machine.cell("lin", 1000, 30.0), machine.cell("lin", 10000, 240.0),
             machine.cell("flat", 1000, 100.0), machine.cell("flat", 10000, 300.0), machine.cell("alone", 1000, 5.0)]
    time_cells(cells, BLOCKS, log=lambda _: None)
    growth = growth_ratios(cells, log=lambda _: None)
    assert [g["planner"] for g in growth] == ["lin", "flat"]
    for g, (small, large), true in zip(growth, [(cells[0], cells[1]), (cells[2], cells[3])], (8.0, 3.0)):
        # the few rounds across a change of phase are off, the median over rounds is not
        assert g["ratio"] == pytest.approx(true, rel=1e-12) and g["q10"] <= true <= g["q90"]
        assert GROWTH_ROUNDS[0] <= g["rounds"] <= GROWTH_ROUNDS[1]
        assert min(g["calls_small"], g["calls_large"]) >= GROWTH_MIN_CALLS
        # the step tables' ratio: the blocks at the two sizes ran in different phases
        assert g["table_ratio"] == pytest.approx(min(large.block_medians) / min(small.block_medians))
    assert growth[0]["table_ratio"] == pytest.approx(8.0 * 2.5)
    text = render({**report, "growth": growth})
    assert "timed in pairs" in text and "| static, lin | 8.00 (" in text


def _touch(path, mtime: float) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("x")
    os.utime(path, (mtime, mtime))


def test_time_to_the_first_job_is_the_earliest_job_record_of_a_job(tmp_path):
    """experiment=benchmark nests job dirs as family/planner/seed_N; a run
    writes job.json as it claims its directory, its config.yaml and
    metrics.json as it ends: only the first counts as a start."""
    started = 1_000_000.0
    _touch(tmp_path / "multirun.yaml", started + 0.5)
    _touch(tmp_path / "crowd" / "iapf" / "seed_0" / "job.json", started + 4.5)
    _touch(tmp_path / "crowd" / "iapf" / "seed_0" / "metrics.json", started + 5.0)
    _touch(tmp_path / "traps" / "dwa" / "seed_1" / "job.json", started + 2.25)
    _touch(tmp_path / "traps" / "dwa" / "seed_1" / "metrics.json", started + 3.25)
    _touch(tmp_path / "traps" / "dwa" / "seed_1" / "config.yaml", started + 1.0)  # not a start
    assert first_job_s(tmp_path, started) == pytest.approx(2.25)
    # two jobs of 0.5 s and 1 s over the 2.75 s from the first start to the last end
    times = job_times(tmp_path)
    assert times["mean_job_s"] == pytest.approx(0.75) and times["span_s"] == pytest.approx(2.75)
    assert times["jobs_in_flight"] == pytest.approx(1.5 / 2.75)
    assert math.isnan(first_job_s(tmp_path / "crowd" / "iapf" / "seed_0" / "sub", started))  # no job below


def test_the_targets_limits_and_comparisons():
    # the redesign issue's limits, each with its comparison
    assert {name: benchmark.TARGETS[name] for name in (
        "iapf / ORCA", "MVVO / ORCA", "cost(10000) / cost(1000)", "sweep speed-up, 2 vs 1 workers",
        "benchmark: time to the first job [s]", "benchmark: wall time [s]", "first run of a fresh clone [s]",
        "second run [s]", "first run says it compiles")} == {
        "iapf / ORCA": (1.0, "<="), "MVVO / ORCA": (2.0, "<="), "cost(10000) / cost(1000)": (10.0, "<"),
        "sweep speed-up, 2 vs 1 workers": (1.6, ">="), "benchmark: time to the first job [s]": (10.0, "<="),
        "benchmark: wall time [s]": (180.0, "<="), "first run of a fresh clone [s]": (30.0, "<="),
        "second run [s]": (3.0, "<="), "first run says it compiles": (True, "==")}
    # at the limit: met for <= and >=, missed for <; NaN (not measured) misses
    assert target("iapf / ORCA", "", 1.0)["met"] and not target("iapf / ORCA", "", 1.01)["met"]
    assert not target("cost(10000) / cost(1000)", "", 10.0)["met"] and target("cost(10000) / cost(1000)", "", 9.9)["met"]
    assert target("sweep speed-up, 2 vs 1 workers", "", 1.6)["met"]
    assert not target("sweep speed-up, 2 vs 1 workers", "", 1.59)["met"]
    assert not target("benchmark: wall time [s]", "", math.nan)["met"]
    said, silent = target("first run says it compiles", "", True), target("first run says it compiles", "", False)
    assert said["met"] and said["value"] is True and not silent["met"] and silent["value"] is False

    b = {"jobs": 800, "first_job_s": 9.9, "seconds": 181.0}
    assert [(t["name"], t["kind"], t["met"]) for t in benchmark_targets(b)] == [
        ("benchmark: time to the first job [s]", "800 jobs, every core", True),
        ("benchmark: wall time [s]", "800 jobs, every core", False)]
    f = {**FIRST_RUN, "cold_s": 31.0, "warm_s": 3.0, "says_compiling": False, "warm_says_compiling": True}
    assert [(t["name"], t["value"], t["met"]) for t in first_run_targets(f)] == [
        ("first run of a fresh clone [s]", 31.0, False), ("second run [s]", 3.0, True),
        ("first run says it compiles", False, False), ("second run says it compiles", True, False)]


def test_the_first_run_command_runs_the_copys_package_with_its_own_numba_cache(tmp_path):
    call = first_run_call(tmp_path / "copy", tmp_path / "cache")
    assert call["args"] == [sys.executable, "-m", "research.run"] and call["cwd"] == tmp_path / "copy"
    assert call["env"]["NUMBA_CACHE_DIR"] == str(tmp_path / "cache")
    assert first_run_call(tmp_path / "copy", tmp_path / "cache", "python3.11")["args"][0] == "python3.11"
    # from the copy, python -m finds the copy's research.run before the installed package
    _touch(tmp_path / "copy" / "research" / "__init__.py", 0.0)
    (tmp_path / "copy" / "research" / "__init__.py").write_text("")
    (tmp_path / "copy" / "research" / "run.py").write_text(
        "import os, sys\nprint(__file__, os.environ['NUMBA_CACHE_DIR'])\n"
        "print('compiling 3 kernels', file=sys.stderr, flush=True)\n")
    out = subprocess.run(call["args"], cwd=call["cwd"], env=call["env"], capture_output=True, text=True, check=True)
    assert out.stdout.split() == [str((tmp_path / "copy" / "research" / "run.py").resolve()), str(tmp_path / "cache")]
    timed = timed_run(call)
    assert 0 < timed["says_compiling_at_s"] <= timed["seconds"]
    (tmp_path / "copy" / "research" / "run.py").write_text("raise SystemExit(3)\n")
    with pytest.raises(RuntimeError, match="failed"):
        timed_run(call)


def test_a_fresh_copy_outside_git_has_the_tree_without_caches(tmp_path):
    root = tmp_path / "tree"
    for name in ("research/__init__.py", "research/maths/__pycache__/kernel.nbi", "conf/config.yaml",
                 "hydra_plugins/p/__init__.py", "paper_figures/f.py", "pyproject.toml", "runs/old/metrics.json"):
        _touch(root / name, 0.0)
    with fresh_copy(root, tmp_path / "copy") as copy:
        files = {p.relative_to(copy).as_posix() for p in copy.rglob("*") if p.is_file()}
    assert files == {"research/__init__.py", "conf/config.yaml", "hydra_plugins/p/__init__.py", "paper_figures/f.py",
                     "pyproject.toml"}


def test_a_fresh_copy_of_a_git_checkout_is_a_worktree_of_head_removed_after(tmp_path):
    root = tmp_path / "repo"
    git = ["git", "-C", str(root), "-c", "user.name=bench", "-c", "user.email=bench@example.org"]
    subprocess.run(["git", "init", "-q", str(root)], check=True)
    _touch(root / "research" / "__init__.py", 0.0)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "tree"], check=True)
    (root / "research" / "__init__.py").write_text("uncommitted")
    _touch(root / "research" / "__pycache__" / "kernel.nbi", 0.0)
    with fresh_copy(root, tmp_path / "copy") as copy:
        assert (copy / "research" / "__init__.py").read_text() == "x"  # HEAD's, not the edit
        assert not (copy / "research" / "__pycache__").exists()
        listed = subprocess.run([*git, "worktree", "list"], capture_output=True, text=True, check=True).stdout
        assert len(listed.splitlines()) == 2
    assert not copy.exists()
    listed = subprocess.run([*git, "worktree", "list"], capture_output=True, text=True, check=True).stdout
    assert len(listed.splitlines()) == 1
