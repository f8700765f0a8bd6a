"""Outputs are complete or clearly absent; the same config and seed give the
same metrics and the same log, across processes and across the joblib launcher."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from research.episode.completeness import FINGERPRINT_KEYS
from research.log.reader import LogError, find_runs, load_run, metrics_from_log
from research.run import INTERRUPTED
from tests.conftest import ROOT, alive_in_group, interrupt, start_as_in_a_terminal, wait_for

RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "research.run", *args], cwd=ROOT, capture_output=True, text=True, **kw)


def rrd(*args):
    return subprocess.run([RERUN, "rrd", *args], capture_output=True, text=True)


def metrics_without_wall_clock(path: Path) -> dict:
    m = json.loads(path.read_text())
    m.pop("step_compute_us")
    # the fingerprint of the log's bytes (rerun's chunk ids differ between
    # processes) and of the metrics (with step_compute_us)
    for key in ("log_bytes", "log_sha256", "metrics_sha256"):
        m.pop(key)
    return m


# An episode that never ends by itself: IAPF parked in the 5.1 local minimum
# with the stuck rule switched off and a huge max_time.
ENDLESS = ["planner=iapf", "sim.stuck_window=1e9", "scenario.max_time=1e5", "sim.max_steps=10000000",
           "log.chunk_steps=500"]


def test_sigkill_mid_episode_leaves_nothing_that_looks_complete(tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "research.run", *ENDLESS, f"output_dir={out}"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial = out / "episode.rrd.partial"
    try:
        # mid-episode: chunks have been written to the partial log
        assert wait_for(lambda: partial.exists() and partial.stat().st_size > 50_000)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert not (out / "episode.rrd").exists()
    assert not (out / "metrics.json").exists() and not (out / "config.yaml").exists()
    assert find_runs(tmp_path) == []  # the reader's listing skips it
    with pytest.raises(LogError):
        load_run(partial)


def assert_said_interrupted(proc: subprocess.Popen, stderr: Path) -> None:
    """Exit code 130 and one line that says what is left, not the traceback
    of wherever the signal landed."""
    said = stderr.read_text()
    assert proc.returncode == 130
    assert said.strip().splitlines()[-1] == f"interrupted: {INTERRUPTED}" and "Traceback" not in said


def test_ctrl_c_mid_episode_says_so_in_one_line_and_leaves_nothing_that_looks_complete(tmp_path):
    out = tmp_path / "interrupted"
    partial = out / "episode.rrd.partial"
    with open(tmp_path / "stderr", "w") as err:
        proc = start_as_in_a_terminal([sys.executable, "-m", "research.run", *ENDLESS, f"output_dir={out}"],
                                      cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err)
        interrupt(proc, lambda: partial.exists() and partial.stat().st_size > 50_000)
    assert_said_interrupted(proc, tmp_path / "stderr")
    # the run's lock and job only: no log, partial or whole, no metrics
    assert sorted(p.name for p in out.iterdir()) == [".run.lock", "job.json"]


def test_a_killed_job_leaves_the_other_runs_of_its_sweep_intact(tmp_path):
    sweep = tmp_path / "sweep"
    # job 0 (apf on gravity_imbalance) ends in seconds; job 1 never does
    proc = subprocess.Popen(
        [sys.executable, "-m", "research.run", "-m", "scenario=gravity_imbalance", "planner=apf,iapf",
         "sim.stuck_window=1e9", "scenario.max_time=1e5", "sim.max_steps=10000000", "log.chunk_steps=500",
         "scenario.goal.position=[1e4,0.0]", f"hydra.sweep.dir={sweep}", "hydra.sweep.subdir=${planner.name}"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        assert wait_for(lambda: (sweep / "iapf" / "episode.rrd.partial").exists())
        time.sleep(1.0)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    done = sweep / "apf" / "episode.rrd"
    assert done.exists() and (sweep / "apf" / "metrics.json").exists()
    assert rrd("verify", str(done)).returncode == 0
    run = load_run(done)
    assert run.outcome == "collision"
    written = json.loads((sweep / "apf" / "metrics.json").read_text())
    for key in FINGERPRINT_KEYS:  # metrics.json's fingerprint of the run's files, not a metric
        written.pop(key)
    assert metrics_from_log(run) | {"step_compute_us": None} == written | {"step_compute_us": None}
    assert not (sweep / "iapf" / "episode.rrd").exists() and not (sweep / "iapf" / "metrics.json").exists()
    assert find_runs(sweep) == [done]


@pytest.mark.parametrize("to", ["group", "parent"])
def test_ctrl_c_stops_a_parallel_sweep_and_its_workers_keeping_finished_runs(tmp_path, to):
    """SIGINT to the sweep's process group (what Ctrl-C sends), or to the
    launching process alone (which then interrupts its workers): the
    launching process and research's process-pool workers stop within
    seconds, nothing of the interrupted episode looks complete, the finished
    run stays."""
    sweep = tmp_path / "sweep"
    with open(tmp_path / "stderr", "w") as err:  # a file, not a pipe nobody reads while it runs
        proc = start_as_in_a_terminal(
            [sys.executable, "-m", "research.run", "-m", "hydra/launcher=local", "hydra.launcher.n_jobs=2",
             "scenario=gravity_imbalance", "planner=apf,iapf", "sim.stuck_window=1e9", "scenario.max_time=1e5",
             "sim.max_steps=10000000", "log.chunk_steps=500", "scenario.goal.position=[1e4,0.0]",
             f"hydra.sweep.dir={sweep}", "hydra.sweep.subdir=${planner.name}"],
            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err,
        )
        interrupt(proc, lambda: (sweep / "iapf" / "episode.rrd.partial").exists()
                  and (sweep / "apf" / "metrics.json").exists(), group=to == "group")
    assert_said_interrupted(proc, tmp_path / "stderr")
    # no process of the sweep is left (its workers were in its process group)
    assert wait_for(lambda: not alive_in_group(proc.pid), timeout=10)
    # nothing of the interrupted episode is left but its lock, its job and
    # Hydra's job log: its cleanup removes the partial log (also when the
    # signal lands as the file appears: tests/test_recording.py)
    assert sorted(p.name for p in (sweep / "iapf").iterdir()) == [".run.lock", "job.json", "run.log"]
    assert find_runs(sweep) == [sweep / "apf" / "episode.rrd"]
    assert rrd("verify", str(sweep / "apf" / "episode.rrd")).returncode == 0


SAME = ["scenario=two_static", "planner=iapf_sa", "seed=3", "scenario.max_time=40"]


def test_same_config_and_seed_give_the_same_metrics_and_log_across_processes(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        res = cli(*SAME, f"output_dir={out}")
        assert res.returncode == 0, res.stderr
    assert metrics_without_wall_clock(a / "metrics.json") == metrics_without_wall_clock(b / "metrics.json")
    assert rrd("compare", str(a / "episode.rrd"), str(b / "episode.rrd")).returncode == 0
    # and a different seed is told apart, so the comparison can fail
    c = tmp_path / "c"
    assert cli(*SAME[:-2], "seed=4", "scenario.max_time=40", f"output_dir={c}").returncode == 0
    assert rrd("compare", str(a / "episode.rrd"), str(c / "episode.rrd")).returncode != 0


PARALLEL = ["-m", "scenario=two_static", "planner=iapf_sa", "seed=3,4", "scenario.max_time=40",
            "hydra.sweep.subdir=s${seed}"]


@pytest.fixture(scope="module")
def basic_sweep(tmp_path_factory) -> Path:
    """The sweep of PARALLEL through Hydra's basic launcher, once for every launcher compared with it."""
    out = tmp_path_factory.mktemp("basic")
    done = cli(*PARALLEL, f"hydra.sweep.dir={out}")
    assert done.returncode == 0, done.stderr
    return out


@pytest.mark.parametrize("launcher", [
    ["hydra/launcher=joblib"],
    ["hydra/launcher=local"],  # research's process pool, forked workers
    ["hydra/launcher=local", "hydra/sweeper=grid"],  # and research's sweeper
], ids=["joblib", "process_pool", "process_pool-grid"])
def test_parallel_launchers_give_the_same_runs_as_the_basic_launcher(tmp_path, launcher, basic_sweep):
    para = cli(*PARALLEL, *launcher, "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={tmp_path / 'parallel'}")
    assert para.returncode == 0, para.stderr
    for seed in (3, 4):
        x, y = basic_sweep / f"s{seed}", tmp_path / "parallel" / f"s{seed}"
        assert metrics_without_wall_clock(x / "metrics.json") == metrics_without_wall_clock(y / "metrics.json")
        assert rrd("compare", str(x / "episode.rrd"), str(y / "episode.rrd")).returncode == 0
        # the job's record of its config and overrides is the same, whichever launcher ran it
        assert (x / "config.yaml").read_text() == (y / "config.yaml").read_text()
        jx, jy = (json.loads((d / "job.json").read_text()) for d in (x, y))
        assert (jx["num"], jx["overrides"], jx["config_sha256"]) == (jy["num"], jy["overrides"], jy["config_sha256"])
    # two seeds, two different recordings (unique recording ids)
    ids = {load_run(p).recording_id for p in find_runs(tmp_path / "parallel")}
    assert len(ids) == 2


def test_load_runs_skips_broken_and_unfinished_runs_with_a_warning_naming_them(tmp_path):
    good = tmp_path / "good"
    assert cli("planner=iapf", "scenario=gravity_imbalance", f"output_dir={good}").returncode == 0
    broken = tmp_path / "broken" / "episode.rrd"
    broken.parent.mkdir()
    broken.write_bytes((good / "episode.rrd").read_bytes()[:5000])  # cut short
    unfinished = tmp_path / "unfinished" / "episode.rrd.partial"
    unfinished.parent.mkdir()
    unfinished.write_bytes(b"")
    from research.log.reader import load_runs

    with pytest.warns(UserWarning) as caught:
        runs = load_runs(tmp_path)
    assert [r.path for r in runs] == [good / "episode.rrd"]
    text = " ".join(str(w.message) for w in caught)
    assert str(broken) in text and str(unfinished.parent) in text


def test_no_module_starts_a_server_bound_beyond_loopback():
    """Any server the project starts (a viewer, a catalog server) binds to
    127.0.0.1: a call that starts one must say host="127.0.0.1"."""
    import ast

    starters = {"serve_grpc", "serve_web", "serve_web_viewer", "spawn", "Server", "connect_grpc"}
    offenders = []
    for path in [*(ROOT / "research").rglob("*.py"), *(ROOT / "paper_figures").rglob("*.py")]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call):
                name = getattr(node.func, "attr", getattr(node.func, "id", None))
                if name in starters:
                    hosts = [k.value for k in node.keywords if k.arg in ("host", "bind")]
                    if not (hosts and isinstance(hosts[0], ast.Constant) and hosts[0].value == "127.0.0.1"):
                        offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} {name}")
    assert offenders == []
