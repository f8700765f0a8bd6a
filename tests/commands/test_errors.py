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
    (["planner=iapf_mvvo_plus", "planner.plus.speed_rule=fast"], "planner.plus.speed_rule"),
    (["planner=iapf_mvvo_plus", "planner.plus.escalation=[widen,jump]"], "planner.plus.escalation"),
    (["planner=iapf_mvvo_plus", "planner.plus.progress_window=0"], "planner.plus.progress_window"),
    (["planner=vo_mv", "planner.vo.moving_horizon=-1"], "planner.vo.moving_horizon"),
    (["planner=iapf_mvvo_plus", "planner.vo.moving_margin=-0.1"], "planner.vo.moving_margin"),
    (["planner=vo_mv", "planner.vo.moving_margin=inf"], "planner.vo.moving_margin"),
    (["scenario.robot.start=[1.0,0.0]"], "overlaps obstacle"),
    (["scenario.goal.position=[1.0,0.0]"], "inside static obstacle"),
    (["+scenario.walls=[{start:[0,0],end:[0,0],radius:0.1}]"], "zero length"),
    (["sim.dt=0.0001", "sim.max_steps=1000"], "sim.max_steps"),
    (["gains.attraction=eq99"], "gains.attraction"),
    (["scenario.obstacles=[{center:[0.0,2.0],radius:0.3,behaviour:walk}]"], "scenario.obstacles[0].behaviour"),
    (["scenario.obstacles=[{center:[0.0,2.0],radius:0.3,goal:[1.0,1.0]}]"], "scenario.obstacles[0].goal"),
    (["scenario.obstacles=[{center:[0.0,2.0],radius:0.3,behaviour:orca,max_speed:0}]"],
     "scenario.obstacles[0].max_speed"),
    (["scenario.robots=[{start:[3.0,-3.0],goal:{position:[-3.0,3.0]},planner:nope}]"], "scenario.robots[0].planner"),
    (["scenario.robots=[{start:[-3.1,-3.0],goal:{position:[-3.0,3.0]}}]"], "overlaps scenario.robot.start"),
    (["family=antipodal", "family.n_robots=1"], "family.n_robots"),
    (["family=circle_crossing", "family.agent_behaviour=dance"], "family.agent_behaviour"),
    (["agents.social_force.tau=0", "scenario.obstacles=[{center:[0.0,2.0],radius:0.3,behaviour:social_force}]"],
     "agents.social_force.tau"),
    (["sim.dt=3.0"], "tunnelling"),  # 0.5 m/s * 3 s = 1.5 m > the 1.2 m discs of two_static
    (["scenario.obstacles=[{center:[nan,0.0],radius:0.3}]"], "scenario.obstacles[0].center"),
    (["scenario.obstacles=[{center:[0.0,2.0],radius:-0.3}]"], "scenario.obstacles[0].radius"),
    (["scenario.bounds=[1.0,1.0,0.0,0.0]"], "scenario.bounds"),
    (["scenario.robot.start_velocity=[3.0,0.0]"], "start_velocity"),
]


def run_cli(monkeypatch, capsys, args: list[str]) -> tuple[int, str]:
    """``python -m research.run ARGS`` in this process: (exit code, stderr)."""
    import research.run as rr

    from research.config import USER_FULL_ERROR

    # set, so that the test undoes what cli sets in os.environ
    monkeypatch.setenv("HYDRA_FULL_ERROR", "0")
    monkeypatch.setenv(USER_FULL_ERROR, "0")
    monkeypatch.setattr(rr, "_STARTED", [])
    # --config-path: imported, not run as __main__, main finds conf/ as a module otherwise
    monkeypatch.setattr(sys, "argv", ["research/run.py", "--config-path", str(ROOT / "conf"), *args])
    with pytest.raises(SystemExit) as exit_:
        rr.cli()
    return exit_.value.code, capsys.readouterr().err


def assert_one_line(code: int, err: str, needles: list[str]) -> None:
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert all(n in lines[0] for n in needles), err


@pytest.mark.parametrize("overrides,needle", CASES)
def test_bad_input_gives_one_clear_line_and_no_result(tmp_path, monkeypatch, capsys, overrides, needle):
    out = tmp_path / "out"
    code, err = run_cli(monkeypatch, capsys, [*overrides, f"output_dir={out}", f"hydra.run.dir={tmp_path / 'job'}"])
    assert_one_line(code, err, [needle])
    assert "Traceback" not in err
    # neither the run's results nor Hydra's job directory are left
    assert not (out / "metrics.json").exists() and not (out / "episode.rrd").exists()
    assert not (tmp_path / "job").exists()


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


# --------------------------------------------------------------------------
# What Hydra refuses before the run (research.run.cli): one line, exit 2
# --------------------------------------------------------------------------

# scenario files a user may give with --config-dir, and what the line names
BAD_FILES = {
    "syntax": ("name: x\nobstacles: [\n", ["syntax.yaml", "line 3", "not valid YAML"]),
    "duplicate": ("name: a\nname: b\n", ["duplicate.yaml", "line 2", "duplicate key name"]),
    "binary": (b"\x7fELF\x02\x01\x01\x00\xd0\xcf\x11\xe0", ["binary.yaml", "is not text"]),
    "empty": ("", ["scenario.name has no value"]),
    "norobot": ("name: norobot\nobstacles: []\ngoal: {position: [1.0, 1.0]}\n", ["scenario.robot.start has no value"]),
}

HYDRA_CASES = [
    (["sim.dtt=0.01"], ["unknown config key sim.dtt"]),
    (["+planner.vo.horizn=2"], ["unknown config key planner.vo.horizn"]),
    (["seed=abc"], ["seed=abc", "could not be converted to Integer"]),
    (["seed=99999999999999999999"], ["seed must be an integer from 0 to 2**63 - 1", "99999999999999999999"]),
    (["gains.xi=[1,2"], ["gains.xi=[1,2", "no viable alternative"]),
    (["scenario=nope"], ["Could not find 'scenario/nope'", "two_static"]),
    (["-m", "hydra/launcher=local", "hydra.launcher.n_jobs=0", "planner=apf,iapf"], ["hydra.launcher.n_jobs", "got 0"]),
    (["-m", "hydra/launcher=local", "hydra.launcher.jobs_per_worker=-3", "planner=apf,iapf"],
     ["hydra.launcher.jobs_per_worker", "-3"]),
]


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_a_bad_scenario_file_is_one_line_naming_it(tmp_path, monkeypatch, capsys, name):
    text, needles = BAD_FILES[name]
    (tmp_path / "conf" / "scenario").mkdir(parents=True)
    path = tmp_path / "conf" / "scenario" / f"{name}.yaml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    run_dir = tmp_path / "run"
    code, err = run_cli(monkeypatch, capsys, ["--config-dir", str(tmp_path / "conf"), f"scenario={name}",
                                              f"hydra.run.dir={run_dir}"])
    assert_one_line(code, err, needles)
    assert not run_dir.exists()


@pytest.mark.parametrize("overrides,needles", HYDRA_CASES, ids=lambda v: " ".join(v) if isinstance(v, list) else "")
def test_an_override_hydra_refuses_is_one_line(tmp_path, monkeypatch, capsys, overrides, needles):
    code, err = run_cli(monkeypatch, capsys, [*overrides, f"hydra.run.dir={tmp_path / 'run'}",
                                              f"hydra.sweep.dir={tmp_path / 'sweep'}"])
    assert_one_line(code, err, needles)
    assert not any(tmp_path.iterdir()), list(tmp_path.iterdir())


def test_a_run_directory_that_cannot_be_made_is_one_line(tmp_path, monkeypatch, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the run directory's parent should be")
    code, err = run_cli(monkeypatch, capsys, [f"hydra.run.dir={blocker}/run"])
    assert_one_line(code, err, ["cannot make the run directory", str(blocker), "hydra.run.dir"])
    long_dir = tmp_path / ("x" * 300)
    code, err = run_cli(monkeypatch, capsys, [f"hydra.run.dir={long_dir}"])
    assert_one_line(code, err, ["cannot make the run directory", "File name too long"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_one_line_joins_a_library_message_and_leaves_other_errors_alone():
    from hydra.errors import MissingConfigException

    from research.config import ConfigError, one_line

    err = MissingConfigException("In 'config': Could not find 'planner/x'\n\nAvailable options in 'planner':\n"
                                 "\tapf\n\tiapf\nConfig search path:\n\tprovider=hydra, path=pkg://hydra.conf")
    assert one_line(err) == "In 'config': Could not find 'planner/x'; Available options in 'planner': apf, iapf"
    assert one_line(ConfigError("sim.dt must be > 0, got 0")) == "sim.dt must be > 0, got 0"
    assert one_line(ZeroDivisionError("a bug")) is None and one_line(KeyError("x")) is None


def test_a_full_disk_mid_run_is_one_line_and_exit_1(tmp_path, monkeypatch, capsys):
    """The input was fine, the disk was not: exit 1 (2 is bad input), one
    line naming the file and the error, and the run is left incomplete."""
    import errno

    real = os.replace

    def full(src, dst, *args, **kwargs):
        if os.path.basename(dst) == "metrics.json":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(src))
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", full)
    out = tmp_path / "out"
    code, err = run_cli(monkeypatch, capsys, ["planner=iapf", f"output_dir={out}", f"hydra.run.dir={tmp_path / 'job'}"])
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and lines[0].startswith("error: cannot write "), err
    assert "No space left on device" in lines[0] and "incomplete" in lines[0]
    assert not (out / "metrics.json").exists()
