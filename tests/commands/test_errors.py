"""Bad input: one clear line naming the field, exit code 2, no traceback, no result files."""

import os
import subprocess
import sys

import pytest

from tests.conftest import ROOT

CASES = [
    (["scenario.robot.radius=0"], "scenario.robot.radius"),
    (["scenario.robot.max_speed=-1"], "scenario.robot.max_speed"),
    (["scenario.robot.max_accel=0"], "scenario.robot.max_accel"),
    (["scenario.goal.tolerance=0"], "scenario.goal.tolerance"),
    (["scenario.max_time=-5"], "scenario.max_time"),
    (["sim.dt=0"], "sim.dt"),
    (["sim.dt=nan"], "sim.dt"),
    (["gains.xi=inf"], "gains.xi"),
    (["scenario.robot.start=[1.0,0.0]"], "overlaps obstacle"),
    (["scenario.goal.position=[1.0,0.0]"], "inside static obstacle"),
    (["+scenario.walls=[{start:[0,0],end:[0,0],radius:0.1}]"], "zero length"),
    (["sim.dt=0.0001", "sim.max_steps=1000"], "sim.max_steps"),
    (["gains.attraction=eq99"], "gains.attraction"),
    (["sim.dt=3.0"], "tunnelling"),  # 0.5 m/s * 3 s = 1.5 m > the 1.2 m discs of two_static
    (["scenario.obstacles=[{center:[nan,0.0],radius:0.3}]"], "scenario.obstacles[0].center"),
    (["scenario.obstacles=[{center:[0.0,2.0],radius:-0.3}]"], "scenario.obstacles[0].radius"),
    (["scenario.bounds=[1.0,1.0,0.0,0.0]"], "scenario.bounds"),
    (["scenario.robot.start_velocity=[3.0,0.0]"], "start_velocity"),
]


@pytest.mark.parametrize("overrides,needle", CASES)
def test_bad_input_gives_one_clear_line_and_no_result(tmp_path, overrides, needle):
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    res = subprocess.run(
        [sys.executable, "-m", "research.run", *overrides, f"output_dir={tmp_path}"],
        cwd=ROOT, capture_output=True, text=True, env=env,
    )
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "metrics.json").exists() and not (tmp_path / "episode.rrd").exists()


def test_full_error_env_shows_the_traceback(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "research.run", "sim.dt=0", f"output_dir={tmp_path}"],
        cwd=ROOT, capture_output=True, text=True, env={**os.environ, "HYDRA_FULL_ERROR": "1"},
    )
    assert res.returncode != 0 and "Traceback" in res.stderr and "sim.dt" in res.stderr


def test_unknown_planner_lists_the_options():
    res = subprocess.run([sys.executable, "-m", "research.run", "planner=nope"], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode != 0
    assert "iapf_mvvo" in res.stderr and "nope" in res.stderr


def test_unknown_scenario_and_gains_list_the_options():
    for override, option in (("scenario=nope", "two_static"), ("gains=nope", "iapf_mvvo")):
        res = subprocess.run([sys.executable, "-m", "research.run", override], cwd=ROOT, capture_output=True, text=True)
        assert res.returncode != 0 and "nope" in res.stderr and option in res.stderr


def test_obstacles_faster_than_the_robot_are_allowed_with_a_warning(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "research.run", "planner=iapf", "log.enabled=false", f"output_dir={tmp_path}",
         "scenario.obstacles=[{center:[0.0,3.0],radius:0.3,velocity:[0.9,0.0]}]"],
        cwd=ROOT, capture_output=True, text=True,
    )
    assert res.returncode == 0, res.stderr
    out = res.stdout + res.stderr
    assert "faster than the robot" in out and "VO safety is not guaranteed" in out
    assert (tmp_path / "metrics.json").exists()
