"""Gain tuning (research/tune.py): a tiny real Optuna sweep through the CLI and
its report; the objective against costs computed by hand; bad input."""

import json
import math
import os
import re
import statistics
import subprocess
import sys

import pytest
from omegaconf import OmegaConf

from research.config import ConfigError
from research.world.families import generate
from research.tune import (
    REPORT_JSON, REPORT_MD, RESULTS_FILE, TRIAL_FILE, TuneConfig, compose_tune_config, run_trial, validate_tune,
    with_params,
)
from tests.conftest import CONF, ROOT

EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("tune_*.yaml"))
TRAIN, TEST = [0, 1], [100, 101]
TINY = ["experiment=tune_iapf", "hydra.sweeper.n_trials=3", f"tune.train_seeds={TRAIN}".replace(" ", ""),
        f"tune.test_seeds={TEST}".replace(" ", "")]
# [lo, hi] of "interval(lo, hi)", with or without tag(log, ...)
INTERVAL = re.compile(r"interval\(\s*([^,\s]+)\s*,\s*([^)\s]+)\s*\)")


def tune_cli(*args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    return subprocess.run(
        [sys.executable, "-m", "research.tune", *args], cwd=ROOT, capture_output=True, text=True, env=env,
    )


def declared_ranges(experiment: str) -> dict[str, tuple[float, float]]:
    params = OmegaConf.load(CONF / "experiment" / f"{experiment}.yaml").hydra.sweeper.params
    return {k: tuple(float(x) for x in INTERVAL.search(v).groups()) for k, v in params.items()}


def time_ratio_by_hand(metrics: dict, family, seed: int) -> float:
    scene = generate(family, seed)
    return metrics["time_to_goal"] / (math.dist(scene.robot.start, scene.goal.position) / scene.robot.max_speed)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    res = tune_cli("-m", *TINY, f"hydra.sweep.dir={out}")
    assert res.returncode == 0, res.stderr
    return out, res


def test_the_sweep_searches_inside_the_declared_ranges(sweep):
    out, _ = sweep
    results = OmegaConf.to_container(OmegaConf.load(out / RESULTS_FILE))
    ranges = declared_ranges("tune_iapf")
    assert set(results["best_params"]) == set(ranges)
    for key, value in results["best_params"].items():
        assert ranges[key][0] <= value <= ranges[key][1], key
    trials = [json.loads((out / str(n) / TRIAL_FILE).read_text()) for n in range(3)]
    for trial in trials:
        for key, (lo, hi) in ranges.items():
            assert lo <= trial["gains"][key.removeprefix("gains.")] <= hi
    assert results["best_value"] == min(t["objective"] for t in trials)


def test_every_trial_returns_its_mean_cost_computed_from_its_episodes(sweep):
    out, _ = sweep
    family = compose_tune_config(TINY[:1]).family
    for n in range(3):
        trial = json.loads((out / str(n) / TRIAL_FILE).read_text())
        assert sorted(p.name for p in (out / str(n)).glob("seed_*")) == [f"seed_{s}" for s in TRAIN]
        costs = []
        for s in TRAIN:
            m = json.loads((out / str(n) / f"seed_{s}" / "metrics.json").read_text())
            costs.append(time_ratio_by_hand(m, family, s) if m["reached"] else 10.0)
        assert trial["objective"] == pytest.approx(statistics.fmean(costs), rel=1e-12)
    # the trials' random gains may all fail; the default gains reach on both
    # train seeds, and the report scores them the same way
    rep = json.loads((out / REPORT_JSON).read_text())
    for episode in rep["train"]["default"]["episodes_detail"]:
        m = json.loads((out / "report" / "train" / "default" / f"seed_{episode['seed']}" / "metrics.json").read_text())
        assert m["reached"] and episode["cost"] == pytest.approx(time_ratio_by_hand(m, family, episode["seed"]))


def test_the_report_holds_the_best_gains_and_only_the_held_out_seeds(sweep):
    out, res = sweep
    results = OmegaConf.to_container(OmegaConf.load(out / RESULTS_FILE))
    rep = json.loads((out / REPORT_JSON).read_text())
    assert rep["best_params"] == results["best_params"]
    for key, value in results["best_params"].items():
        assert rep["gains"]["tuned"][key.removeprefix("gains.")] == value
        assert rep["gains"]["default"][key.removeprefix("gains.")] == 1.0  # conf/gains/iapf.yaml
    assert rep["heldout"]["default"]["seeds"] == rep["heldout"]["tuned"]["seeds"] == TEST
    assert rep["train"]["default"]["seeds"] == rep["train"]["tuned"]["seeds"] == TRAIN
    assert not set(rep["heldout"]["tuned"]["seeds"]) & set(rep["train_seeds"])
    # the best gains, run again on the train seeds, give the sweep's best value
    assert rep["best_value_reproduced"] and rep["train"]["tuned"]["mean_cost"] == results["best_value"]
    assert sorted(p.name for p in (out / "report" / "heldout" / "tuned").iterdir()) == [f"seed_{s}" for s in TEST]
    md = (out / REPORT_MD).read_text()
    assert md in res.stdout and "| success rate |" in md and "`gains.eta`" in md


def test_the_report_reruns_on_the_sweep_dir_and_gives_the_same_numbers(sweep):
    out, _ = sweep
    before = json.loads((out / REPORT_JSON).read_text())
    res = tune_cli("--report", str(out))
    assert res.returncode == 0, res.stderr
    after = json.loads((out / REPORT_JSON).read_text())
    for rep in (before, after):
        del rep["report_seconds"]
        for split in ("train", "heldout"):
            for setting in rep[split].values():
                for episode in setting["episodes_detail"]:
                    episode.pop("step_compute_us", None)
    assert after == before
    assert "# Gain tuning: iapf on random_clutter" in res.stdout


def test_the_same_command_gives_the_same_trials(sweep, tmp_path):
    out, _ = sweep
    res = tune_cli("-m", *TINY, f"hydra.sweep.dir={tmp_path}")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / RESULTS_FILE).read_text() == (out / RESULTS_FILE).read_text()


def test_cost_of_a_direct_run_is_its_time_ratio(tmp_path):
    # An empty box: IAPF heads straight for the goal at 0.5 m/s (xi = 0.5,
    # velocity_gain = 1), ramping up by max_accel * dt = 0.05 m/s per step.
    cfg = compose_tune_config(["planner=iapf", "family.n_obstacles=0", "tune.train_seeds=[3,4]"])
    trial = run_trial(cfg, tmp_path)
    costs = []
    for seed in (3, 4):
        scene = generate(cfg.family, seed)
        d = math.dist(scene.robot.start, scene.goal.position)
        p = v = 0.0
        steps = 0
        while d - p > scene.goal.tolerance:
            v = min(v + 1.0 * 0.05, 0.5)
            p += v * 0.05
            steps += 1
        m = json.loads((tmp_path / f"seed_{seed}" / "metrics.json").read_text())
        assert m["reached"] and m["steps"] == steps
        costs.append(steps * 0.05 / (d / 0.5))
    assert [e["cost"] for e in trial["episodes"]] == pytest.approx(costs, rel=1e-12)
    assert trial["objective"] == pytest.approx(statistics.fmean(costs), rel=1e-12)
    assert 1.0 < trial["objective"] < 1.02  # a direct run, slowed only by the start from rest


def test_a_failed_episode_costs_the_failure_cost(tmp_path):
    # random_clutter with the default IAPF gains: seed 0 reaches the goal,
    # seed 2 is stuck; the asserts below check both before using them
    cfg = compose_tune_config(["planner=iapf", "tune.train_seeds=[0,2]", "tune.failure_cost=7.5"])
    trial = run_trial(cfg, tmp_path)
    m0, m2 = (json.loads((tmp_path / f"seed_{s}" / "metrics.json").read_text()) for s in (0, 2))
    assert m0["reached"] and not m2["reached"]
    ratio = time_ratio_by_hand(m0, cfg.family, 0)
    assert [e["cost"] for e in trial["episodes"]] == [pytest.approx(ratio, rel=1e-12), 7.5]
    assert trial["objective"] == pytest.approx((ratio + 7.5) / 2, rel=1e-12)


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_every_tune_experiment_composes_and_its_search_space_is_a_set_of_config_keys(experiment):
    cfg = compose_tune_config([f"experiment={experiment}"])
    assert cfg.planner.name == experiment.removeprefix("tune_") and cfg.family.name == "random_clutter"
    assert not cfg.log.enabled
    ranges = declared_ranges(experiment)
    tuned = with_params(cfg, {k: (lo + hi) / 2 for k, (lo, hi) in ranges.items()})
    for key, (lo, hi) in ranges.items():
        assert getattr(tuned.gains, key.removeprefix("gains.")) == (lo + hi) / 2
        assert lo <= getattr(cfg.gains, key.removeprefix("gains.")) <= hi  # the defaults are inside


@pytest.mark.parametrize("tune,needle", [
    (TuneConfig(train_seeds=[]), "tune.train_seeds must not be empty"),
    (TuneConfig(test_seeds=[]), "tune.test_seeds must not be empty"),
    (TuneConfig(train_seeds=[0, 1, 2], test_seeds=[2, 3]), "share seeds [2]"),
    (TuneConfig(train_seeds=[0, 0]), "repeats seeds [0]"),
    (TuneConfig(test_seeds=[-1]), "seeds >= 0"),
    (TuneConfig(failure_cost=float("nan")), "tune.failure_cost"),
])
def test_bad_tune_config_is_refused(tune, needle):
    with pytest.raises(ConfigError, match=re.escape(needle)):
        validate_tune(tune)
    validate_tune(TuneConfig())


@pytest.mark.parametrize("mode", [[], ["-m", "experiment=tune_iapf"]])
def test_overlapping_seeds_give_one_line_and_exit_2_before_any_trial(tmp_path, mode):
    res = tune_cli(*mode, "tune.train_seeds=[0,1]", "tune.test_seeds=[1,2]",
                   f"hydra.sweep.dir={tmp_path}/sweep", f"hydra.run.dir={tmp_path}/run")
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: tune.train_seeds and tune.test_seeds share seeds [1]")
    assert not (tmp_path / "sweep").exists() and not list(tmp_path.rglob(TRIAL_FILE))


def test_a_tune_experiment_under_research_run_is_refused(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    res = subprocess.run(
        [sys.executable, "-m", "research.run", "-m", "experiment=tune_iapf", f"hydra.sweep.dir={tmp_path}/s"],
        cwd=ROOT, capture_output=True, text=True, env=env,
    )
    assert res.returncode == 2 and "python -m research.tune" in res.stderr
    assert not (tmp_path / "s").exists()


def test_report_of_a_dir_that_is_not_a_sweep_is_refused(tmp_path):
    res = tune_cli("--report", str(tmp_path))
    assert res.returncode == 2 and res.stderr.startswith("error: ") and "tune_sweep.yaml" in res.stderr
