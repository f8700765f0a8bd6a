"""``hydra/sweeper=grid`` (hydra_plugins/research_sweeper): the jobs of Hydra's
basic sweeper, in its order; the up-front check on a covering subset of
them (research.sweep.grid.covering_jobs), which still stops a sweep with a
bad value anywhere before any job runs."""

import subprocess
import sys
import textwrap

import pytest
from omegaconf import OmegaConf

from research.sweep.grid import covering_jobs, grid
from tests.conftest import ROOT


def product(**axes):
    jobs = [[]]
    for key, values in axes.items():
        jobs = [job + [f"{key}={v}"] for job in jobs for v in values]
    return jobs


def test_the_grid_is_the_cartesian_product_the_last_key_fastest():
    assert grid(["a=1,2", "b=x,y,z"]) == product(a=[1, 2], b=["x", "y", "z"])
    assert grid(["a=range(0,3)", "c=5"]) == [["a=0", "c=5"], ["a=1", "c=5"], ["a=2", "c=5"]]
    # a key given twice keeps its place and its last value (the command line's over the params)
    assert grid(["a=1,2", "b=x", "a=3"]) == [["a=3", "b=x"]]
    assert grid([]) == [[]]


def test_a_search_space_is_refused_with_a_hint():
    with pytest.raises(Exception, match="hydra/sweeper=grid sweeps lists, ranges and choices only"):
        grid(["x=interval(0,1)"])


def test_a_grid_is_covered_by_as_many_jobs_as_its_longest_axis():
    jobs = product(planner=["iapf", "vo_mv", "dwa"], family=["crowd", "traps"], seed=[0, 1, 2, 3])
    chosen = covering_jobs(jobs)
    assert len(chosen) == 4
    assert {o for job in jobs for o in job} == {o for job in chosen for o in job}  # every value composed once
    assert chosen[0] == jobs[0] and all(job in jobs for job in chosen)
    assert [jobs.index(job) for job in chosen] == sorted(jobs.index(job) for job in chosen)  # in the sweep's order
    benchmark = product(family=range(5), planner=range(8), seed=range(20))
    assert len(covering_jobs(benchmark)) == 20  # not 1 + 4 + 7 + 19


def test_hand_picked_covers():
    jobs = [["a=1", "b=1"], ["a=1", "b=2"], ["a=2", "b=1"], ["a=2", "b=2"]]
    assert covering_jobs(jobs) == [["a=1", "b=1"], ["a=2", "b=2"]]
    assert covering_jobs([["a=1"], ["a=1", "b=1"], ["a=2"]]) == [["a=1"], ["a=1", "b=1"], ["a=2"]]
    assert covering_jobs([[], []]) == [[]]  # a sweep without overrides: its first job
    assert covering_jobs([]) == []


APP = '''
import os
import hydra

@hydra.main(version_base="1.3", config_path="conf", config_name="app")
def main(cfg):
    pass

if __name__ == "__main__":
    main()
'''


@pytest.fixture
def app(tmp_path):
    (tmp_path / "conf" / "shape").mkdir(parents=True)
    (tmp_path / "conf" / "app.yaml").write_text("defaults:\n  - shape: circle\n  - _self_\nx: 0\ny: a\n")
    (tmp_path / "conf" / "shape" / "circle.yaml").write_text("radius: 1.0\n")
    (tmp_path / "conf" / "shape" / "square.yaml").write_text("side: 1.0\n")
    (tmp_path / "app.py").write_text(textwrap.dedent(APP))

    def run(sweep, *overrides):
        r = subprocess.run([sys.executable, str(tmp_path / "app.py"), "-m", f"hydra.sweep.dir={tmp_path / sweep}",
                            *overrides], cwd=tmp_path, capture_output=True, text=True, timeout=120)
        jobs = {}
        for path in (tmp_path / sweep).glob("*/.hydra/hydra.yaml"):
            hydra = OmegaConf.load(path).hydra
            jobs[hydra.job.num] = list(hydra.overrides.task)
        return r, [jobs[n] for n in sorted(jobs)]

    return run


def test_the_jobs_and_their_order_are_the_basic_sweepers(app):
    sweep = ["shape=circle,square", "x=range(0,3)"]
    basic, basic_jobs = app("basic", *sweep)
    # in batches of 4 (then 2), each composed whole up front as the basic sweeper does
    ours, our_jobs = app("grid", "hydra/sweeper=grid", "hydra.sweeper.check=all", "hydra.sweeper.max_batch_size=4",
                         *sweep)
    assert basic.returncode == 0 and ours.returncode == 0, basic.stderr + ours.stderr
    assert len(our_jobs) == 2 * 3
    assert our_jobs == basic_jobs
    log = ours.stderr + ours.stdout
    assert "Launching 4 jobs" in log and "Launching 2 jobs" in log
    assert "Composed the configs of 4 of the 4 jobs up front" in log and "2 of the 2 jobs" in log


def test_the_sweepers_params_come_first_and_a_cover_is_composed_up_front(app):
    r, jobs = app("params", "hydra/sweeper=grid", "+hydra.sweeper.params.x='1,2'", "y=a,b")
    assert r.returncode == 0, r.stderr
    assert jobs == [["x=1", "y=a"], ["x=1", "y=b"], ["x=2", "y=a"], ["x=2", "y=b"]]
    assert "Composed the configs of 2 of the 4 jobs up front (hydra.sweeper.check=cover)" in r.stderr + r.stdout


def test_a_bad_value_late_in_a_sweep_stops_it_before_any_job(tmp_path):
    sweep = tmp_path / "sweep"
    proc = subprocess.run(
        [sys.executable, "-m", "research.run", "-m", "hydra/sweeper=grid", "planner=iapf,no_such_planner",
         "seed=0,1,2", f"hydra.sweep.dir={sweep}", "log.enabled=false"],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode != 0
    assert "no_such_planner" in proc.stderr
    assert not sweep.exists() or not list(sweep.rglob("metrics.json"))  # nothing ran
