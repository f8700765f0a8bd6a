"""The benchmark command runs end to end and writes a complete report.

Timing values are read by people, never asserted here: the test checks that
every section is there with its documented keys, that every registered
planner has its rows, and that the numbers are finite and positive.
"""

import json
import math

import numpy as np
import pytest

from research.bench.benchmark import (BLOCKS, GROWTH_MIN_CALLS, GROWTH_ROUNDS, QUICK_SIZES, Cell, growth_ratios, main, render,
                            time_cells)
from research.planners import REGISTRY

STEP_KEYS = {"planner", "mode", "n", "moving", "median_us", "q10_us", "q90_us", "repeats", "reset_s", "block_medians_us"}
ORCA_KEYS = {"n", "moving", "agents", "median_us", "q10_us", "q90_us", "repeats", "block_medians_us"}
TARGET_KEYS = {"name", "kind", "value", "limit", "comparison", "met"}
LOG_KEYS = {"planner", "steps", "unlogged_ms", "logged_ms", "ratio", "log_us_per_step"}
LONG_KEYS = {"steps", "requested_steps", "obstacles", "planner", "outcome", "seconds", "peak_rss_kib",
             "peak_rss_children_kib", "rrd_bytes"}


def positive(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    args = ["--quick", "--repeats", "3", "--budget", "0", "--long-steps", "50", "--profile", "--out", str(out)]
    assert main(args) == 0
    assert not out.with_name(out.name + ".partial").exists()
    return json.loads(out.read_text())


def test_every_section_is_there(report):
    assert {"machine", "options", "step_cost", "skipped", "skipped_cells", "orca_reference", "targets", "logging", "sweep",
            "long_episode", "compile", "growth"} <= set(report)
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
    assert all(set(t) == TARGET_KEYS and positive(t["value"]) and isinstance(t["met"], bool) for t in targets)
    names = {t["name"] for t in targets}
    assert {"logged / unlogged episode", "sweep speed-up, 2 vs 1 workers",
            "peak RSS of the long episode [MiB]"} <= names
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
    assert sweep["joblib"] is None and positive(sweep["speedup_median"])
    assert sweep["best_s"] == {"1": sweep["runs"][0]["seconds"], "2": sweep["runs"][1]["seconds"]}
    assert positive(sweep["jobs"]) and positive(sweep["speedup"])
    for r in sweep["runs"]:
        assert all(positive(r[k]) for k in ("seconds", "episodes_per_s", "cpu_s", "cores_used", "mean_job_s",
                                            "jobs_in_flight", "span_s"))
        assert r["span_s"] < r["seconds"]  # the jobs' span lies within the sweep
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


def test_compile_cost_is_measured_apart_from_the_steps(report):
    c = report["compile"]
    if report["machine"].get("numba") is None:
        assert c is None
        return
    # a cold compile writes the cache a warm start then only loads
    assert positive(c["cold_s"]) and positive(c["warm_s"]) and c["cache_bytes"] > 0
    assert c["warm_s"] < c["cold_s"]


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
