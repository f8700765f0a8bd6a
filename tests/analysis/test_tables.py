"""The tidy table, the group table and the paired comparisons on hand-built
sweep directories whose every number is known."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from research.aggregate import aggregate, collect
from research.analysis.groups import group_table
from research.analysis.paired import comparisons, tied_with_best
from research.episode.completeness import fingerprint
from research.episode.metrics import METRIC_KEYS


def write_run(root, planner, family, seed, outcome, *, time=None, spl=None, num=None, overrides=None, **extra):
    """A complete run without a log (log.enabled=false): config, job and
    fingerprinted metrics, as research.run writes them."""
    d = root / family / planner / f"seed_{seed}"
    d.mkdir(parents=True)
    m = {k: None for k in METRIC_KEYS}
    m.update(planner=planner, scenario=f"{family}_{seed}", seed=seed, outcome=outcome,
             reached=outcome == "reached", time_to_goal=time, spl=spl, min_clearance=0.3, mode_switches=0,
             collisions=int(outcome == "collision"), time_in_mode={"iapf": 1.0}, **extra)
    config = f"planner: {{name: {planner}}}\nseed: {seed}\n"
    (d / "config.yaml").write_text(config)
    (d / "metrics.json").write_text(json.dumps({**m, **fingerprint(None, config, m)}))
    if num is not None:
        (d / "job.json").write_text(json.dumps({"num": num, "overrides": overrides or [], "planner": planner,
                                                "scenario": f"{family}_{seed}", "seed": seed}))
    return d


def write_plan(root, jobs):
    root.mkdir(parents=True, exist_ok=True)
    (root / "plan.json").write_text(json.dumps(
        {"total": len(jobs), "jobs": [{"num": i, "overrides": o} for i, o in enumerate(jobs)]}))


def a_spl(seed: int) -> float:
    return 0.5 + 0.04 * seed + 0.0013 * seed**2  # no two resample means alike


@pytest.fixture
def paired_sweep(tmp_path):
    """Planners a and b on the same 10 crowd seeds: a reaches all 10 (in 10 s,
    SPL a_spl(seed)), b only seeds 0-1 (in 12 s, 2 s slower); a job of b
    on an eleventh seed never started."""
    root = tmp_path / "sweep"
    jobs = [[f"planner={p}", "family=crowd", f"seed={s}", "gains.k=0.5"] for p in ("a", "b") for s in range(10)]
    jobs.append(["planner=b", "family=crowd", "seed=10", "gains.k=0.5"])
    write_plan(root, jobs)
    for i, ov in enumerate(jobs):
        p, s = ov[0].split("=")[1], int(ov[2].split("=")[1])
        if s == 10:
            continue  # never started
        if p == "a":
            write_run(root, p, "crowd", s, "reached", time=10.0, spl=a_spl(s), num=i, overrides=ov)
        else:
            reached = s < 2
            write_run(root, p, "crowd", s, "reached" if reached else "stuck", time=12.0 if reached else None,
                      spl=0.8 if reached else 0.0, num=i, overrides=ov)
    return root


def test_the_tidy_table_has_one_row_per_planned_job_the_missing_one_marked(paired_sweep):
    sweep = collect(paired_sweep)
    episodes = sweep.episodes()
    assert len(episodes) == 21  # the plan's jobs, the one never started included
    assert list(episodes["job"]) == list(range(21))
    missing = episodes[episodes["status"] != "complete"]
    assert len(missing) == 1 and missing.iloc[0]["status"] == "never started"
    assert missing.iloc[0]["planner"] == "b" and missing.iloc[0]["seed"] == 10  # from its overrides
    assert missing.iloc[0]["family"] == "crowd" and pd.isna(missing.iloc[0]["outcome"])
    row = episodes.iloc[0]
    assert row["gains.k"] == 0.5 and row["time_in_mode.iapf"] == 1.0 and row["scenario"] == "crowd_0"
    assert "metrics_sha256" not in episodes.columns  # the fingerprint is not a result


def test_the_tidy_table_files_read_back_the_same(paired_sweep, tmp_path):
    _, sweep, out = aggregate(paired_sweep, tmp_path / "agg", plots=False)
    parquet = pd.read_parquet(out / "episodes.parquet")
    csv = pd.read_csv(out / "episodes.csv")
    assert len(parquet) == len(csv) == 21
    assert list(parquet.columns) == list(csv.columns)
    assert parquet["time_to_goal"].sum() == pytest.approx(10 * 10 + 2 * 12)
    assert not list(out.glob("*.partial"))


def test_group_rates_intervals_and_spl_by_hand(paired_sweep):
    groups = group_table(collect(paired_sweep).episodes()).set_index("planner")
    a, b = groups.loc["a"], groups.loc["b"]
    assert a["runs"] == 10 and a["incomplete"] == 0 and b["runs"] == 10 and b["incomplete"] == 1
    assert a["success_rate"] == 1.0 and b["success_rate"] == 0.2 and b["stuck_rate"] == 0.8
    assert (b["success_rate_lo"], b["success_rate_hi"]) == pytest.approx((0.0567, 0.5098), abs=5e-5)  # Wilson 2/10
    assert a["spl"] == pytest.approx(sum(a_spl(s) for s in range(10)) / 10)
    assert b["spl"] == pytest.approx((0.8 + 0.8) / 10)  # a failure counts 0
    assert a["nav_time"] == 10.0 and b["nav_time"] == 12.0 and b["nav_time_median_n"] == 2
    assert a["spl_lo"] <= a["spl"] <= a["spl_hi"]


def test_group_table_intervals_reproduce_from_the_seed(paired_sweep):
    episodes = collect(paired_sweep).episodes()
    one, two = group_table(episodes, seed=3), group_table(episodes, seed=3)
    pd.testing.assert_frame_equal(one, two)
    assert not group_table(episodes, seed=4)["spl_lo"].equals(one["spl_lo"])


def test_paired_comparison_by_hand(paired_sweep):
    episodes = collect(paired_sweep).episodes()
    table = comparisons(episodes)
    success = table[table["metric"] == "success"].iloc[0]
    assert (success["a"], success["b"], success["pairs"]) == ("a", "b", 10)
    assert (success["a_better"], success["b_better"]) == (8, 0)
    assert success["p"] == pytest.approx(2 / 2**8) and success["p_holm"] == success["p"]  # one test in its family
    assert success["significant"] and success["effect"] == pytest.approx(0.8)
    time = table[table["metric"] == "time"].iloc[0]
    assert time["pairs"] == 2 and time["a_better"] == 2 and time["p"] == 0.5  # 2 of 2 pairs: 2 * (1/2)^2
    assert time["effect"] == -2.0 and not time["significant"]
    groups = group_table(episodes)
    assert tied_with_best(groups, table) == {("crowd", "a")}


def test_holm_counts_every_pair_of_a_family(tmp_path):
    """Three planners on 8 seeds: a reaches all, b and c none. Alone each of
    a-b and a-c has p = 2/2^8; Holm over the three pairs multiplies the
    smallest by 3 and the next by 2; b-c (no discordant pair) stays 1."""
    root = tmp_path / "s"
    for p in ("a", "b", "c"):
        for s in range(8):
            write_run(root, p, "traps", s, "reached" if p == "a" else "stuck", time=5.0 if p == "a" else None)
    table = comparisons(collect(root).episodes())
    success = table[table["metric"] == "success"].set_index(["a", "b"])
    p = 2 / 2**8
    assert success.loc[("a", "b"), "p_holm"] == pytest.approx(3 * p)
    assert success.loc[("a", "c"), "p_holm"] == pytest.approx(3 * p)  # step-down: max(3p, 2p)
    assert success.loc[("b", "c"), "p_holm"] == 1.0
    assert list(success["significant"]) == [True, True, False]


def test_an_unpaired_sweep_is_not_compared(tmp_path):
    """Two runs of one planner on the same scene (a gains sweep): no pairing."""
    root = tmp_path / "s"
    write_run(root, "a", "crowd", 0, "reached", time=3.0)
    write_run(root / "other", "a", "crowd", 0, "reached", time=4.0)
    write_run(root, "b", "crowd", 0, "stuck")
    table = comparisons(collect(root).episodes())
    assert table.empty


def test_an_old_sweep_without_the_new_metrics_gives_nan_not_an_error():
    episodes = pd.DataFrame({"status": ["complete"] * 2, "family": ["f"] * 2, "planner": ["p"] * 2,
                             "outcome": ["reached", "stuck"], "time_to_goal": [3.0, None]})
    row = group_table(episodes).iloc[0]
    assert row["success_rate"] == 0.5 and math.isnan(row["spl"]) and row["spl_n"] == 0
