"""The up-front check of a sweep on a covering subset of its jobs
(research/sweep/validation.py): which jobs it composes, and that a bad value
anywhere in the sweep still stops it before any job runs."""

import subprocess
import sys

from hydra.plugins.sweeper import Sweeper

from research.sweep import validation as sweep_validation
from research.sweep.validation import covering_jobs
from tests.conftest import ROOT


def grid(**axes):
    jobs = [[]]
    for key, values in axes.items():
        jobs = [job + [f"{key}={v}"] for job in jobs for v in values]
    return jobs


def test_a_grid_is_covered_by_one_job_per_new_value():
    jobs = grid(planner=["iapf", "vo_mv", "dwa"], family=["crowd", "traps"], seed=[0, 1, 2, 3])
    chosen = covering_jobs(jobs)
    # 1 + (3 - 1) + (2 - 1) + (4 - 1) at most; every override of the sweep is in a chosen job
    assert len(chosen) <= 1 + 2 + 1 + 3
    assert {o for job in jobs for o in job} == {o for job in chosen for o in job}
    assert chosen[0] == jobs[0] and all(job in jobs for job in chosen)
    # in the sweep's order
    assert [jobs.index(job) for job in chosen] == sorted(jobs.index(job) for job in chosen)


def test_hand_picked_cover():
    jobs = [["a=1", "b=1"], ["a=1", "b=2"], ["a=2", "b=1"], ["a=2", "b=2"]]
    assert covering_jobs(jobs) == [["a=1", "b=1"], ["a=1", "b=2"], ["a=2", "b=1"]]
    assert covering_jobs([[], []]) == [[]]  # a sweep without overrides: its first job
    assert covering_jobs([]) == []


def test_install_routes_hydras_check_through_the_cover(monkeypatch):
    seen = []
    monkeypatch.setattr(sweep_validation, "_HYDRA_CHECK", lambda self, batch: seen.append(list(batch)))
    sweep_validation.install()
    Sweeper.validate_batch_is_legal(object(), [["x=1"], ["x=1"], ["x=2"]])
    assert seen == [[["x=1"], ["x=2"]]]


def test_a_bad_value_late_in_a_sweep_stops_it_before_any_job(tmp_path):
    sweep = tmp_path / "sweep"
    proc = subprocess.run(
        [sys.executable, "-m", "research.run", "-m", "planner=iapf,no_such_planner", "seed=0,1,2",
         f"hydra.sweep.dir={sweep}", "log.enabled=false"],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode != 0
    assert "no_such_planner" in proc.stderr
    # nothing ran: no job wrote its metrics
    assert not sweep.exists() or not list(sweep.rglob("metrics.json"))


def test_the_environment_can_keep_hydras_check_of_every_job(monkeypatch):
    monkeypatch.setenv("RESEARCH_SWEEP_CHECK", "all")
    sweep_validation.install()
    try:
        assert Sweeper.validate_batch_is_legal is sweep_validation._HYDRA_CHECK
    finally:
        monkeypatch.delenv("RESEARCH_SWEEP_CHECK")
        sweep_validation.install()
    assert Sweeper.validate_batch_is_legal is sweep_validation._validate_covering
