"""experiment=ablation and python -m research.ablation: the grid holds every
family and variant on the held-out seeds only; a real small sweep's tables
equal the quartiles of its metrics.json files by hand."""

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from research.ablation import main, summarise
from research.aggregate import collect
from tests.conftest import ROOT

CONF = ROOT / "conf"


def test_the_ablation_grid_is_every_family_and_variant_on_the_held_out_seeds():
    params = yaml.safe_load((CONF / "experiment" / "ablation.yaml").read_text())["hydra"]["sweeper"]["params"]
    families = set(params["family"].split(","))
    assert families == {p.stem for p in (CONF / "family").glob("*.yaml")}
    variants = params["variant"].split(",")
    assert set(variants) == {p.stem for p in (CONF / "variant").glob("*.yaml")}
    assert {"paper", "plus", "vo_mv", "orca", "dwa"} <= set(variants)
    assert params["seed"] == "range(100,200)"  # never a design seed (0-99)
    scenes = yaml.safe_load((CONF / "experiment" / "ablation_scenarios.yaml").read_text())["hydra"]["sweeper"]
    assert set(scenes["params"]["scenario"].split(",")) == {p.stem for p in (CONF / "scenario").glob("*.yaml")}


def test_each_no_variant_switches_off_one_rule_of_the_new_planner_alone():
    plus = yaml.safe_load((CONF / "planner" / "iapf_mvvo_plus.yaml").read_text())
    for path in (CONF / "variant").glob("no_*.yaml"):
        v = yaml.safe_load(path.read_text())
        assert v["defaults"] == [{"override /planner": "iapf_mvvo_plus"}], path.name
        (group, settings), = v["planner"].items()
        (key, value), = settings.items()
        assert value != plus.get(group, {}).get(key, "default"), path.name


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("ablation") / "sweep"
    r = subprocess.run([sys.executable, "-m", "research.run", "-m", "experiment=ablation", "variant=paper,plus",
                        "family=crossing", "seed=100,101,102", f"hydra.sweep.dir={root}"],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return root


@pytest.mark.parametrize("experiment", ["ablation", "benchmark", "paper_claims", "robustness", "safety"])
def test_a_family_override_reaches_every_family_an_experiment_sweeps(experiment):
    """An experiment composes with one of its families, so family.KEY=VALUE
    is a key to set (not one under a null family) and each job applies it to
    its own family. --cfg job composes the sweep without running it."""
    r = subprocess.run([sys.executable, "-m", "research.run", f"experiment={experiment}", "family.speed_max=0.3",
                        "--cfg", "job"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    family = yaml.safe_load(r.stdout)["family"]
    swept = yaml.safe_load((CONF / "experiment" / f"{experiment}.yaml").read_text())["hydra"]["sweeper"]["params"]
    assert family["name"] == swept["family"].split(",")[0] and family["speed_max"] == 0.3


def test_a_family_override_in_a_family_sweep_reaches_each_job(tmp_path):
    root = tmp_path / "sweep"
    r = subprocess.run([sys.executable, "-m", "research.run", "-m", "experiment=ablation", "variant=vo_mv",
                        "family=circle_crossing,antipodal", "family.n_agents=3", "seed=100", "log.enabled=false",
                        "family.max_time=1.0", f"hydra.sweep.dir={root}"], cwd=ROOT, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    configs = sorted(root.rglob("config.yaml"))
    assert [c.relative_to(root).parts[0] for c in configs] == ["antipodal", "circle_crossing"]
    for c in configs:
        assert yaml.safe_load(c.read_text())["family"]["n_agents"] == 3


def test_the_tables_are_the_metrics_by_hand(small_sweep, tmp_path):
    out = tmp_path / "ablation.md"
    assert main([str(small_sweep), "--out", str(out)]) == 0
    text = out.read_text()
    for variant, planner in (("paper", "iapf_mvvo"), ("plus", "iapf_mvvo_plus")):
        runs = [json.loads(p.read_text()) for p in sorted((small_sweep / "crossing" / variant).glob("seed_*/metrics.json"))]
        assert len(runs) == 3 and {m["planner"] for m in runs} == {planner}
        reached = [m for m in runs if m["reached"]]
        t = np.percentile([m["time_ratio"] for m in reached], [25, 50, 75]) if reached else None
        rate = f"{100 * len(reached) / 3:.0f}%"
        row = next(line for line in text.splitlines() if line.startswith(f"| {variant} | {rate} ("))
        if t is not None:
            assert f"{t[1]:.2f} ({t[0]:.2f}–{t[2]:.2f})" in row
        assert row.endswith("| 3 |")
    assert "### every family" in text


def test_a_variant_two_directories_hold_is_read_from_the_first_only(small_sweep, tmp_path, capsys):
    again = tmp_path / "again"
    shutil.copytree(small_sweep, again)
    one, both = tmp_path / "one.md", tmp_path / "both.md"
    assert main([str(small_sweep), "--out", str(one)]) == 0
    capsys.readouterr()
    assert main([str(small_sweep), str(again), "--out", str(both)]) == 0
    assert "again: paper, plus read from an earlier directory only" in capsys.readouterr().err
    assert both.read_text() == one.read_text()  # 3 episodes a row, not 6


def test_a_team_scene_counts_the_share_of_robots_that_reached(small_sweep):
    table = collect(small_sweep).episodes()
    team = table.copy()
    team["team.success_rate"] = [0.75, 0.5, 1.0] * 2
    team["team.robot_collisions"] = [0, 1, 0] * 2
    summary = summarise(team)
    row = summary[summary["variant"] == "plus"].iloc[0]
    assert row["success"] == pytest.approx(0.75)
    assert row["collisions"] >= 1  # the episode with a robot-robot contact


def test_the_command_refuses_a_missing_directory(tmp_path):
    r = subprocess.run([sys.executable, "-m", "research.ablation", str(tmp_path / "nope")], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "is not a directory" in r.stderr


def test_scenes_of_one_run_each_read_as_one_pivot():
    import pandas as pd

    from research.ablation import to_markdown

    rows = [{"family": "u_trap", "variant": "plus", "n": 1, "outcome": "reached", "time_median": 1.111,
             "path_median": 1.07}, {"family": "u_trap", "variant": "orca", "n": 1, "outcome": "stuck",
                                    "time_median": float("nan"), "path_median": float("nan")}]
    text = to_markdown(pd.DataFrame(rows), ["plus", "orca"])
    assert "| plus | 1.11 (1.07) |" in text and "| orca | stuck |" in text
