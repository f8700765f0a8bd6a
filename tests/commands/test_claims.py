"""The paper's claims as predicates (research.analysis.paper_claims) on hand-built
metrics, their rates and intervals by hand, and the command
(research.claims) on a small sweep of experiment=paper_claims."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from research.analysis import paper_claims as cl
from research.analysis.paper_claims import CLAIMS, claim_rates, hand_made_rates, layouts
from research.analysis.stats import wilson
from tests.conftest import ROOT

BY_KEY = {c.key: c for c in CLAIMS}


def m(planner, outcome="reached", time=20.0, path=10.0, clearance=0.5, escape=0.0, scenario="symmetric_trap_0",
      seed=0):
    """A metrics.json dict with the keys the claims read."""
    reached = outcome == "reached"
    modes = {"iapf": time - escape}
    if planner in cl.ESCAPE_MODE:
        modes[cl.ESCAPE_MODE[planner]] = escape
    return {"planner": planner, "scenario": scenario, "seed": seed, "outcome": outcome, "reached": reached,
            "time_to_goal": time if reached else None, "path_length": path, "min_clearance": clearance,
            "collisions": 0, "mode_switches": 2 if escape else 0, "time_in_mode": modes}


def paper_5_1(**changes):
    """A layout where every 5.1 claim holds (the paper's Fig. 9-10), with changes
    per planner: changes = {planner: {field: value}}."""
    base = {"iapf": dict(outcome="stuck", path=3.0, clearance=1.3),
            "iapf_sa": dict(time=72.0, path=27.0, clearance=0.56, escape=40.0),
            "iapf_mvvo": dict(time=24.0, path=9.9, clearance=0.02, escape=7.0)}
    return {p: m(p, **(base[p] | changes.get(p, {}))) for p in base}


def paper_5_2(**changes):
    base = {"iapf": dict(time=28.0, path=8.5, clearance=1.06),
            "iapf_sa": dict(time=53.0, path=20.0, clearance=0.5, escape=20.0),
            "iapf_mvvo": dict(time=27.0, path=8.6, clearance=0.02, escape=5.0)}
    return {p: m(p, scenario="passing_disc_0", **(base[p] | changes.get(p, {}))) for p in base}


# --------------------------------------------------------------------------
# the predicates, one by one
# --------------------------------------------------------------------------


@pytest.mark.parametrize("key", [c.key for c in CLAIMS if c.section == "5.1"])
def test_every_5_1_claim_holds_on_the_paper_s_layout(key):
    assert BY_KEY[key].holds(paper_5_1())


@pytest.mark.parametrize("key", [c.key for c in CLAIMS if c.section == "5.2"])
def test_every_5_2_claim_holds_on_the_paper_s_layout(key):
    assert BY_KEY[key].holds(paper_5_2())


FAILS_51 = [
    ("iapf_stuck", {"iapf": dict(outcome="reached", time=20.0)}),
    ("iapf_stuck", {"iapf": dict(outcome="timeout")}),
    ("sa_reaches", {"iapf_sa": dict(outcome="timeout")}),
    ("mvvo_reaches", {"iapf_mvvo": dict(outcome="collision")}),
    # 36.1 / 72 = 0.501: just above THIRD_OF_THE_TIME
    ("mvvo_third_of_sa_time", {"iapf_mvvo": dict(time=36.1)}),
    ("mvvo_third_of_sa_time", {"iapf_sa": dict(outcome="timeout")}),  # nothing to compare
    ("mvvo_much_shorter_path", {"iapf_mvvo": dict(path=13.6)}),  # 13.6 / 27 = 0.504
    ("mvvo_much_shorter_path", {"iapf_mvvo": dict(outcome="timeout")}),
    ("mvvo_closest", {"iapf_sa": dict(clearance=0.01)}),
    ("mvvo_closest", {"iapf": dict(clearance=0.02)}),  # a tie is not "the closest"
]
FAILS_52 = [
    ("iapf_reaches", {"iapf": dict(outcome="stuck")}),
    ("hybrids_switch", {"iapf_sa": dict(escape=0.0)}),
    ("hybrids_switch", {"iapf_mvvo": dict(escape=0.0)}),
    ("hybrids_switch", {"iapf": dict(outcome="stuck")}),  # trapped, not crawling: 5.1's case
    ("sa_longest_path", {"iapf_mvvo": dict(path=20.5)}),
    ("sa_longest_path", {"iapf": dict(outcome="stuck")}),
    ("sa_slowest", {"iapf": dict(time=60.0)}),
    ("sa_slowest", {"iapf_sa": dict(outcome="timeout")}),
    ("similar_path", {"iapf_mvvo": dict(path=9.4)}),  # 9.4 / 8.5 = 1.106
    ("similar_path", {"iapf_mvvo": dict(path=7.6)}),  # 0.894
    ("similar_time", {"iapf_mvvo": dict(time=22.2)}),  # 0.79, the hand-made layout's
    ("similar_time", {"iapf_mvvo": dict(outcome="timeout")}),
]


@pytest.mark.parametrize("key, changes", FAILS_51 + FAILS_52)
def test_each_claim_fails_where_the_paper_s_result_does_not_hold(key, changes):
    make = paper_5_1 if BY_KEY[key].section == "5.1" else paper_5_2
    assert not BY_KEY[key].holds(make(**changes))


def test_thresholds_are_inclusive_at_their_bounds():
    assert BY_KEY["mvvo_third_of_sa_time"].holds(paper_5_1(iapf_mvvo=dict(time=36.0)))  # 36 / 72 = 0.5
    assert BY_KEY["mvvo_much_shorter_path"].holds(paper_5_1(iapf_mvvo=dict(path=13.5)))  # 0.5
    assert BY_KEY["similar_time"].holds(paper_5_2(iapf_mvvo=dict(time=25.25)))  # 25.25 / 28 = 0.902


# --------------------------------------------------------------------------
# rates over layouts: counts, missing runs, Wilson and bootstrap intervals
# --------------------------------------------------------------------------


def runs_of(layouts_by_seed, family="symmetric_trap"):
    out = []
    for seed, layout in layouts_by_seed.items():
        for planner, metrics in layout.items():
            out.append(metrics | {"scenario": f"{family}_{seed}", "seed": seed})
    return out


def test_rates_count_holding_layouts_and_wilson_interval_by_hand():
    # time ratios 0.33, 0.40, 0.45, 0.60: 3 of 4 at most a half
    times = {0: 24.0, 1: 28.8, 2: 32.4, 3: 43.2}
    runs = runs_of({s: paper_5_1(iapf_mvvo=dict(time=t)) for s, t in times.items()})
    rates = {r.claim.key: r for r in claim_rates(runs)}
    assert {r.family for r in rates.values()} == {"symmetric_trap"} and len(rates) == 6
    third = rates["mvvo_third_of_sa_time"]
    assert (third.holds, third.evaluated, third.missing) == (3, 4, 0)
    assert third.fraction == 0.75
    # Wilson 1927 by hand: p = 3/4, n = 4, z = 1.96
    z, n, p = 1.959963984540054, 4, 0.75
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert (third.low, third.high) == pytest.approx((centre - half, centre + half), abs=1e-12)
    assert (third.low, third.high) == pytest.approx((0.3006, 0.9544), abs=1e-4)
    # the median ratio and its bootstrap interval
    ratios = [t / 72.0 for t in times.values()]
    assert third.ratio_n == 4 and third.ratio_median == pytest.approx(np.median(ratios))
    assert min(ratios) <= third.ratio_low <= third.ratio_median <= third.ratio_high <= max(ratios)
    assert claim_rates(runs)[3].ratio_low == third.ratio_low  # seeded: the same interval every time
    # every other claim held on all four
    assert all((r.holds, r.evaluated) == (4, 4) for k, r in rates.items() if k != "mvvo_third_of_sa_time")
    assert rates["mvvo_closest"].low == pytest.approx(wilson(4, 4)[0])


def test_a_layout_missing_a_planner_is_counted_not_evaluated_where_the_claim_needs_it():
    complete = {s: paper_5_1() for s in range(3)}
    complete[1] = {p: r for p, r in complete[1].items() if p != "iapf_sa"}  # seed 1: no IAPF-SA run
    rates = {r.claim.key: r for r in claim_rates(runs_of(complete))}
    for key in ("sa_reaches", "mvvo_third_of_sa_time", "mvvo_much_shorter_path", "mvvo_closest"):
        assert (rates[key].evaluated, rates[key].missing, rates[key].missing_seeds) == (2, 1, (1,)), key
    for key in ("iapf_stuck", "mvvo_reaches"):
        assert (rates[key].evaluated, rates[key].missing) == (3, 0), key
    # a planned run that never completed: its layout is counted as missing although no run of it exists
    rates = {r.claim.key: r for r in claim_rates(runs_of({0: paper_5_1()}), absent=[("symmetric_trap", 7, "iapf")])}
    assert rates["iapf_stuck"].missing_seeds == (7,) and rates["iapf_stuck"].evaluated == 1
    assert rates["sa_reaches"].missing_seeds == (7,)


def test_nothing_evaluated_gives_no_fraction():
    rates = claim_rates([], families=["passing_disc"])
    assert all(r.evaluated == 0 and math.isnan(r.fraction) and math.isnan(r.low) for r in rates)
    assert [r.claim.section for r in rates] == ["5.2"] * 6


def test_two_runs_of_one_planner_on_one_layout_are_refused():
    runs = runs_of({0: paper_5_1()})
    with pytest.raises(ValueError, match="two runs of iapf on symmetric_trap seed 0"):
        layouts(runs + [runs[0]])


def test_hand_made_layouts_are_evaluated_per_seed():
    # seeds vary only SA: it is slow on seeds 0-2 and fast on seed 3
    by_seed = {s: paper_5_2(iapf_sa=dict(time=t)) for s, t in enumerate((53.0, 60.0, 80.0, 26.0))}
    runs = [r | {"scenario": "static_and_moving"} for r in runs_of(by_seed)]
    rates = {r.claim.key: r for r in hand_made_rates(runs + runs_of({0: paper_5_1()}))}
    assert {r.family for r in rates.values()} == {"static_and_moving"}  # the drawn family's run is not hand-made
    assert (rates["sa_slowest"].holds, rates["sa_slowest"].evaluated) == (3, 4)
    assert (rates["iapf_reaches"].holds, rates["iapf_reaches"].evaluated) == (4, 4)


# --------------------------------------------------------------------------
# the command, end to end
# --------------------------------------------------------------------------


def cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    sweep = tmp_path_factory.mktemp("claims") / "paper_claims"
    r = cli("research.run", "-m", "experiment=paper_claims", "seed=range(0,2)", "hydra.launcher.n_jobs=2",
            f"hydra.sweep.dir={sweep}")
    assert r.returncode == 0, r.stderr[-2000:]
    return sweep


def test_the_command_on_a_two_seed_sweep(small_sweep, tmp_path):
    out = tmp_path / "out"
    r = cli("research.claims", str(small_sweep), "--out", str(out))
    assert r.returncode == 0, r.stderr
    with open(out / "claims.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(CLAIMS) and sorted(row["claim"] for row in rows) == sorted(BY_KEY)
    assert all(row["evaluated"] == "2" and row["missing"] == "0" for row in rows)
    assert {row["family"] for row in rows} == {"symmetric_trap", "passing_disc"}
    for row in rows:
        k, n = int(row["holds"]), int(row["evaluated"])
        assert float(row["fraction"]) == k / n
        assert (float(row["wilson_low"]), float(row["wilson_high"])) == pytest.approx(wilson(k, n))
    md = (out / "claims.md").read_text()
    assert md in r.stdout and "| symmetric_trap | 5.1: with the simple IAPF, the robot gets stuck |" in md
    assert not list(out.glob("*.partial"))


def test_the_command_says_when_the_sweep_is_incomplete(small_sweep, tmp_path):
    import shutil

    sweep = tmp_path / "copy"
    shutil.copytree(small_sweep, sweep, ignore=shutil.ignore_patterns("claims"))
    (sweep / "symmetric_trap" / "iapf_sa" / "seed_1" / "metrics.json").unlink()
    r = cli("research.claims", str(sweep))
    assert r.returncode == 1
    assert "not complete" in r.stderr and "1 incomplete" in r.stdout
    with open(sweep / "claims" / "claims.csv") as f:
        rows = {row["claim"]: row for row in csv.DictReader(f)}
    assert rows["sa_reaches"]["evaluated"] == "1" and rows["sa_reaches"]["missing_seeds"] == "1"
    assert rows["iapf_stuck"]["evaluated"] == "2"
    assert "seed(s) 1" in r.stdout


def test_the_command_refuses_bad_input_with_one_line(tmp_path):
    r = cli("research.claims", str(tmp_path / "nope"))
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "is not a directory" in r.stderr
    r = cli("research.claims", str(tmp_path))
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "no runs of the claim families" in r.stderr
    assert not (tmp_path / "claims").exists()


def test_a_sweep_of_other_families_has_no_claims(tmp_path):
    # a complete run of another family: not a layout of the claims
    from research.run import run
    from tests.conftest import compose_run

    _, cfg = compose_run(["planner=iapf", "family=crowd", "seed=0", "log.enabled=false"])
    run(cfg, tmp_path / "crowd", "family: crowd\n")
    assert json.loads((tmp_path / "crowd" / "metrics.json").read_text())["scenario"] == "crowd_0"
    r = cli("research.claims", str(tmp_path))
    assert r.returncode == 2 and "no runs of the claim families" in r.stderr
