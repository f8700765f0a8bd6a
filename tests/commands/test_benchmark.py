"""The benchmark pipeline: the physical-limit metrics, the sweep progress
callback, the aggregation into tables and plots. (Its sweep on a local Ray:
tests/hydra_plugins/test_ray_loopback.py.)"""

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from omegaconf import OmegaConf

from research.config import ObstacleConfig
from research.aggregate import aggregate, collect, family_of, table
from research.episode.completeness import fingerprint
from research.log.reader import load_run, metrics_from_log
from research.episode.metrics import METRIC_KEYS, path_bound
from research.sweep.progress import progress_line, read_progress, sweep_size
from research.run import run
from research.world.scenario import build_scenario
from tests.conftest import ROOT, compose_run


def cli(module, *args, env=None, timeout=600):
    return subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=timeout)


# --------------------------------------------------------------------------
# the physical limit in metrics.json and in the log
# --------------------------------------------------------------------------


def _scenario(overrides):
    _, cfg = compose_run(overrides)
    return cfg, build_scenario(cfg.scenario)


def test_bound_of_an_empty_scene_is_the_straight_line_minus_the_tolerance():
    cfg, sc = _scenario(["scenario=two_static", "scenario.obstacles=[]"])
    b = path_bound(sc)
    d = float(np.linalg.norm(sc.goal - sc.start))
    assert b.kind == "shortest_path" and b.length == pytest.approx(d - sc.goal_tolerance, abs=1e-12)


def test_bound_of_a_moving_scene_is_the_straight_line():
    cfg, sc = _scenario(["scenario=static_and_moving"])
    b = path_bound(sc)
    assert b.kind == "straight_line"
    assert b.length == pytest.approx(float(np.linalg.norm(sc.goal - sc.start)) - sc.goal_tolerance)


def test_bound_of_the_paper_layout_goes_around_the_discs():
    """5.1: the two discs sit across the start-goal line, so the bound is
    longer than the straight line, and no planner beats it."""
    cfg, sc = _scenario(["scenario=two_static"])
    b = path_bound(sc)
    straight = float(np.linalg.norm(sc.goal - sc.start)) - sc.goal_tolerance
    assert b.kind == "shortest_path" and b.length > straight + 0.05


def test_bound_is_none_when_the_goal_is_walled_in():
    _, cfg = compose_run(["scenario=two_static", "scenario.robot.start=[0,0]", "scenario.goal.position=[5,5]"])
    cfg.scenario.obstacles = [ObstacleConfig(center=[5 + 1.5 * math.cos(a), 5 + 1.5 * math.sin(a)], radius=0.5)
                              for a in np.linspace(0, 2 * math.pi, 16, endpoint=False)]
    b = path_bound(build_scenario(cfg.scenario))
    assert b.length is None and b.kind == "none"


def test_a_scene_s_bound_is_computed_once_per_process_and_handed_out_as_copies():
    from research.episode import metrics
    from research.world.families import generate
    from research.world.optimal_path import shortest_path

    def traps(seed):
        _, cfg = compose_run(["family=traps"])
        return build_scenario(generate(cfg.family, seed))

    sc = traps(3)
    metrics._shortest_path.cache_clear()
    first = path_bound(sc)
    again = path_bound(sc)
    info = metrics._shortest_path.cache_info()
    assert (info.misses, info.hits) == (1, 1)
    direct = shortest_path(sc.start, sc.goal, sc.obstacle_centers, sc.obstacle_radii + sc.robot_radius)
    assert first.length == again.length == direct.length - sc.goal_tolerance
    assert np.array_equal(first.waypoints, direct.waypoints)
    first.waypoints[:] = 0.0  # a caller's copy: the next caller is unaffected
    assert np.array_equal(path_bound(sc).waypoints, direct.waypoints)
    other = traps(4)  # another scene is computed, not taken
    assert path_bound(other).length != first.length and metrics._shortest_path.cache_info().misses == 2


@pytest.mark.parametrize("scenario,planner", [("two_static", "iapf_mvvo"), ("two_static", "iapf_sa"),
                                              ("u_trap", "iapf_mvvo"), ("narrow_corridor", "iapf")])
def test_ratios_are_never_below_the_physical_limit_and_match_the_log(tmp_path, scenario, planner):
    dcfg, cfg = compose_run([f"scenario={scenario}", f"planner={planner}"])
    m = run(cfg, tmp_path, OmegaConf.to_yaml(dcfg))
    assert set(m) == set(METRIC_KEYS)
    if m["reached"]:
        assert m["path_length_ratio"] >= 1.0 - 1e-9
        assert m["time_ratio"] >= m["path_length_ratio"] * (1 - 1e-9)  # never faster than max_speed
        assert m["path_length_ratio"] == pytest.approx(m["path_length"] / m["optimal_path_length"])
    else:
        assert m["path_length_ratio"] is None and m["time_ratio"] is None
    log = load_run(tmp_path / "episode.rrd")
    from_log = metrics_from_log(log)
    for key in ("optimal_path_length", "optimal_path_kind", "path_length_ratio", "time_ratio"):
        assert from_log[key] == m[key]


# --------------------------------------------------------------------------
# aggregation, on a hand-made sweep directory
# --------------------------------------------------------------------------


def _metrics(planner, scenario, seed, outcome, path_ratio=None, time_ratio=None, clearance=0.5, switches=0, us=10.0):
    m = {k: None for k in METRIC_KEYS}
    m.update(planner=planner, scenario=scenario, seed=seed, outcome=outcome, reached=outcome == "reached",
             min_clearance=clearance, mode_switches=switches, step_compute_us=us,
             path_length_ratio=path_ratio, time_ratio=time_ratio, optimal_path_length=10.0,
             optimal_path_kind="shortest_path", collisions=int(outcome == "collision"))
    return m


@pytest.fixture
def sweep_dir(tmp_path):
    root = tmp_path / "sweep"
    runs = [
        ("a", "crowd_0", 0, "reached", 1.0, 2.0, 0.4, 1, 10.0),
        ("a", "crowd_1", 1, "reached", 1.2, 3.0, 0.2, 3, 20.0),
        ("a", "crowd_2", 2, "reached", 1.4, 4.0, 0.3, 2, 30.0),
        ("a", "crowd_3", 3, "collision", None, None, -0.01, 0, 40.0),
        ("b", "crowd_0", 0, "stuck", None, None, 0.9, 0, 5.0),
        ("b", "traps_0", 0, "timeout", None, None, 0.8, 0, 5.0),
    ]
    for planner, scenario, seed, outcome, pr, tr, c, s, us in runs:
        d = root / family_of(scenario) / planner / f"seed_{seed}"
        d.mkdir(parents=True)
        # a run logged without a log (log.enabled=false): its config and fingerprinted metrics
        m = _metrics(planner, scenario, seed, outcome, pr, tr, c, s, us)
        config = f"planner: {{name: {planner}}}\nseed: {seed}\n"
        (d / "config.yaml").write_text(config)
        (d / "metrics.json").write_text(json.dumps({**m, **fingerprint(None, config, m)}))
    # killed mid-episode: a partial log and the run's job record, no metrics
    d = root / "crowd" / "b" / "seed_1"
    d.mkdir(parents=True)
    (d / "job.json").write_text(json.dumps({"num": None, "planner": "b", "scenario": "crowd_1", "seed": 1}))
    (d / "episode.rrd.partial").write_bytes(b"x")
    # broken metrics
    d = root / "traps" / "a" / "seed_0"
    d.mkdir(parents=True)
    (d / "metrics.json").write_text("{not json")
    (d / "job.json").write_text(json.dumps({"num": None, "planner": "a", "scenario": "traps_0", "seed": 0}))
    # a log with nothing to say whose it is: listed, in no group
    d = root / "stray"
    d.mkdir()
    (d / "episode.rrd").write_bytes(b"x")
    return root


def test_aggregation_computes_the_rates_and_spreads_by_hand(sweep_dir):
    rows = {(r["family"], r["planner"]): r for r in table(collect(sweep_dir))}
    a = rows[("crowd", "a")]
    assert a["runs"] == 4 and a["incomplete"] == 0
    assert a["success_rate"] == 0.75 and a["collision_rate"] == 0.25 and a["stuck_rate"] == 0.0
    assert a["path_length_ratio_median"] == pytest.approx(1.2)
    assert a["path_length_ratio_q25"] == pytest.approx(1.1) and a["path_length_ratio_q75"] == pytest.approx(1.3)
    assert a["time_ratio_median"] == pytest.approx(3.0)
    assert a["min_clearance_min"] == pytest.approx(-0.01) and a["min_clearance_median"] == pytest.approx(0.25)
    assert a["mode_switches_mean"] == pytest.approx(1.5) and a["step_compute_us_median"] == pytest.approx(25.0)
    b = rows[("crowd", "b")]
    assert b["runs"] == 1 and b["incomplete"] == 1 and b["stuck_rate"] == 1.0
    assert math.isnan(b["path_length_ratio_median"])
    assert rows[("traps", "a")]["runs"] == 0 and rows[("traps", "a")]["incomplete"] == 1


def test_aggregation_writes_csv_markdown_and_plots_and_names_incomplete_runs(sweep_dir, tmp_path):
    rows, sweep, out = aggregate(sweep_dir, tmp_path / "agg")
    with open(out / "table.csv") as f:
        parsed = list(csv.DictReader(f))
    assert len(parsed) == len(rows) == 4 + 2  # and a row per planner over both families pooled
    assert float(parsed[0]["success_rate"]) == rows[0]["success_rate"]
    md = (out / "table.md").read_text()
    assert "3 incomplete run(s)" in md
    assert "`stray`: no metrics.json" in md
    assert "`crowd/b/seed_1`: no metrics.json: the episode was interrupted" in md
    assert "`traps/a/seed_0`: unreadable metrics.json" in md
    # Wilson 95 % of 3/4, 1/4 and 0/4 by hand: centre (p + z^2/2n) / (1 + z^2/n), z = 1.96
    assert "| crowd | a | 4 | 75% (30–95) | 25% (5–70) | 0% (0–49) | 0% (0–49) | – | 1.20 [1.10, 1.30] " \
           "| 3.00 [2.50, 3.50] |" in md
    pivot = (out / "pivot.md").read_text().splitlines()
    assert pivot[0] == "| planner | crowd | traps | all |"
    # bold: the best of the family and those not significantly below it (one
    # discordant pair of crowd: McNemar p = 1)
    assert pivot[2] == "| a | **75% (30–95)** · 3.00 (25% coll.) | – | **75% (30–95)** · 3.00 (25% coll.) |"
    assert pivot[3] == "| b | **0% (0–79)** · – | **0% (0–79)** · – | **0% (0–66)** · – |"  # Wilson 0/2
    for name in ("outcomes.png", "ratios.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_aggregation_cli_refuses_a_missing_or_empty_directory(tmp_path):
    r = cli("research.aggregate", str(tmp_path / "nope"))
    assert r.returncode == 2 and "is not a directory" in r.stderr
    r = cli("research.aggregate", str(tmp_path))
    assert r.returncode == 2 and "no runs under" in r.stderr


# --------------------------------------------------------------------------
# a real sweep: progress callback, a failing job, aggregation
# --------------------------------------------------------------------------


def test_sweep_size_counts_the_product_of_the_sweep_parameters():
    cfg = OmegaConf.create({"hydra": {"sweeper": {"params": {"planner": "a,b,c", "seed": "range(0,4)"}},
                                      "overrides": {"task": ["family=x,y", "seed=0,1"]}}})
    assert sweep_size(cfg) == 3 * 2 * 2  # the command line's seed replaces the params' seed
    assert sweep_size(OmegaConf.create({"hydra": {"sweeper": {"n_trials": 7}}})) == 7


def test_progress_line_names_failures():
    markers = {0: {"status": "ok", "overrides": "a"}, 1: {"status": "failed", "overrides": "seed=1"}}
    assert progress_line(5, markers) == "[progress] 2/5 jobs done (1 ok, 1 failed: #1 seed=1)"


def test_benchmark_sweep_reports_progress_and_names_the_failed_job(tmp_path):
    sweep = tmp_path / "bench"
    r = cli("research.run", "-m", "experiment=benchmark", "planner=iapf,iapf_mvvo", "family=crowd",
            "seed=0", "sim.dt=0.05,-1", "log.enabled=false", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}",
            "hydra.sweep.subdir=${hydra.job.num}")
    # the job with dt = -1 fails; Hydra reports it once the sweep has run every job
    assert r.returncode != 0
    total, markers = read_progress(sweep)
    assert total == 4 and len(markers) == 4
    failed = sorted(m["overrides"] for m in markers.values() if m["status"] != "ok")
    assert len(failed) == 2 and all("sim.dt=-1" in f for f in failed)
    assert all("sim.dt must be > 0" in m["error"] for m in markers.values() if m["status"] != "ok")
    out = r.stdout + r.stderr
    assert "[progress] 4/4 jobs done" in out
    rows, swept, out = aggregate(sweep, plots=False)
    assert len(swept.runs) == 2 and sum(row["incomplete"] for row in rows) == 2
    assert all("failed: ConfigError: sim.dt must be > 0" in i.reason for i in swept.incomplete)
    # the tidy table: a row per planned job, the failed ones marked, with their overrides
    import pandas as pd

    episodes = pd.read_parquet(out / "episodes.parquet")
    assert len(episodes) == total == 4
    assert sorted(episodes["status"]) == ["complete", "complete", "failed", "failed"]
    failed = episodes[episodes["status"] == "failed"]
    assert list(failed["sim.dt"]) == [-1, -1] and failed["outcome"].isna().all()
    assert set(episodes["planner"]) == {"iapf", "iapf_mvvo"} and set(episodes["family"]) == {"crowd"}


@pytest.mark.parametrize("family", ["random_clutter", "traps", "corridor"])
def test_every_family_layout_has_a_bound_and_the_grid_check_agrees(family):
    """Generation admits only layouts the grid flood finds connected; the
    exact shortest path must then exist too, and be at least the straight
    line. (Moving discs of corridor are ignored by both.)"""
    from research.config import FamilyConfig
    from research.world.families import free_path_exists, generate
    from research.world.optimal_path import shortest_path

    for seed in range(12):
        sc = build_scenario(generate(FamilyConfig(name=family), seed))
        assert free_path_exists(sc)
        static = ~np.any(sc.obstacle_velocities != 0.0, axis=1)
        sp = shortest_path(sc.start, sc.goal, sc.obstacle_centers[static], sc.obstacle_radii[static] + sc.robot_radius)
        assert sp is not None, f"{family} seed {seed}"
        assert sp.length >= float(np.linalg.norm(sc.goal - sc.start)) - 1e-9
