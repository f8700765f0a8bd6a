"""One run per directory: the lock, refusing old results, unique sweep
directories, and bad input that leaves nothing behind."""

import json
import os
import subprocess
import sys

import pytest

from research.config import ConfigError, run_tag
from research.episode.rundir import LOCK, RunDirInUse, claim, results_in
from tests.conftest import ROOT


def cli(*args, cwd):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run([sys.executable, "-m", "research.run", *args], cwd=cwd, capture_output=True, text=True,
                          env=env, timeout=300)


QUICK = ("planner=iapf", "log.enabled=false")


def test_a_claimed_directory_is_refused_with_its_holder_named(tmp_path):
    run_dir = tmp_path / "run"
    with claim(run_dir):
        with pytest.raises(RunDirInUse, match=f"in use by pid {os.getpid()}"):
            with claim(run_dir):
                pass
        res = cli(*QUICK, f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and f"in use by pid {os.getpid()}" in lines[0]
    assert results_in(run_dir) == []
    with claim(run_dir):  # released: free again
        pass


def test_old_results_are_refused_unless_overwritten_and_then_removed_first(tmp_path):
    run_dir = tmp_path / "run"
    first = cli(*QUICK, f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    (run_dir / "episode.rrd.partial").write_text("left by a killed run")
    again = cli(*QUICK, f"hydra.run.dir={run_dir}", "gains.xi=0.7", cwd=tmp_path)
    assert again.returncode == 2 and "already holds a run's results" in again.stderr
    assert json.loads((run_dir / "metrics.json").read_text())["planner"] == "iapf"
    over = cli(*QUICK, f"hydra.run.dir={run_dir}", "gains.xi=0.7", "overwrite=true", cwd=tmp_path)
    assert over.returncode == 0, over.stderr
    assert not (run_dir / "episode.rrd.partial").exists()
    assert "xi: 0.7" in (run_dir / "config.yaml").read_text()


def test_an_experiment_swept_over_a_key_its_path_leaves_out_gets_one_directory_per_job(tmp_path):
    res = cli("-m", "experiment=paper_5_1", "planner=iapf", "seed=0", "gains.xi=0.5,2.0", "log.enabled=false",
              f"hydra.sweep.dir={tmp_path / 'sweep'}", "hydra/launcher=basic", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    dirs = sorted(p.parent.relative_to(tmp_path / "sweep") for p in (tmp_path / "sweep").rglob("metrics.json"))
    assert [str(d) for d in dirs] == ["iapf/seed_0/gains.xi=0.5,log.enabled=False", "iapf/seed_0/gains.xi=2.0,log.enabled=False"]
    for d in dirs:
        xi = str(d).split("=")[1].split(",")[0]
        assert f"xi: {xi}" in (tmp_path / "sweep" / d / "config.yaml").read_text()


def test_the_run_tag_is_a_safe_path_part():
    assert run_tag("") == ""
    assert run_tag("gains.xi=0.5,sim.dt=0.02") == "/gains.xi=0.5,sim.dt=0.02"
    for unsafe in ("output_dir=/tmp/x", "scenario.name=../up", "x" * 200, "a=b c"):
        tag = run_tag(unsafe)
        assert tag.startswith("/overrides_") and "/" not in tag[1:] and ".." not in tag
    assert run_tag("output_dir=/a") != run_tag("output_dir=/b")


@pytest.mark.parametrize("override,needle", [
    ("+sim.dtt=0.01", "unknown config key sim.dtt"),
    ("+planner.vo.horizn=2", "unknown config key planner.vo"),  # iapf has no vo node
    ("+gains.xii=1", "unknown config key gains.xii"),
    ("+foo=1", "unknown config key foo"),
    ("log.filename=../escape.rrd", "log.filename must be a file name"),
    ("log.filename=sub/episode.rrd", "log.filename must be a file name"),
    ("scenario.name=../../evil", "scenario.name must be a file name"),
    ("seed=-1", "seed must be an integer from 0 to 2**63 - 1"),
    ("scenario.robot=???", "scenario.robot has no value"),
    ("family.n_agents=8", "override family.n_agents=8: family is null, so it has no key n_agents; select one"),
])
def test_bad_input_gets_one_line_exit_2_and_leaves_no_run_directory(tmp_path, override, needle):
    res = cli(*QUICK, override, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.stderr
    left = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert left == [], left


def test_an_unwritable_run_directory_is_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(ConfigError, match="cannot be written"):
        with claim(blocker / "run"):
            pass
    assert not (blocker.parent / LOCK).exists()
