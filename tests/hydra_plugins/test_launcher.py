"""research's process-pool launcher (hydra_plugins/research_launcher): jobs
really run on separate worker processes, in every start method; results come
back in job order; a failing job fails alone; a dead worker stops the sweep
naming the unfinished jobs; bad settings are refused by name. That it gives
the same runs as Hydra's basic launcher is in tests/test_outputs.py."""

import json
import os
import subprocess
import sys
import textwrap

import pytest

from hydra_plugins.research_launcher import _core as ppl
from hydra.core.utils import JobReturn, JobStatus
from tests.conftest import alive_in_group, interrupt, start_as_in_a_terminal, wait_for

APP = '''
import gc, json, os, sys
import hydra

@hydra.main(version_base="1.3", config_path="conf", config_name="app")
def main(cfg):
    if cfg.x == cfg.crash_at:
        os._exit(3)  # a worker killed mid-job
    if cfg.x == cfg.raise_at:
        raise ValueError(f"job {cfg.x} failed on purpose")
    with open(os.path.join(cfg.out, f"{cfg.x}.json"), "w") as f:
        json.dump({"x": cfg.x, "pid": os.getpid(), "parent": os.getppid(), "frozen": gc.get_freeze_count()}, f)
    return cfg.x * 10

if __name__ == "__main__":
    main()
'''


@pytest.fixture
def app(tmp_path):
    (tmp_path / "conf").mkdir()
    (tmp_path / "conf" / "app.yaml").write_text(f"x: 0\ncrash_at: -1\nraise_at: -1\nout: {tmp_path / 'out'}\n")
    (tmp_path / "out").mkdir()
    (tmp_path / "app.py").write_text(textwrap.dedent(APP))

    def run(*overrides):
        return subprocess.run([sys.executable, str(tmp_path / "app.py"), "-m", "hydra/launcher=process_pool",
                               f"hydra.sweep.dir={tmp_path / 'sweep'}", *overrides],
                              cwd=tmp_path, capture_output=True, text=True, timeout=300)

    def outputs():
        return {int(p.stem): json.loads(p.read_text()) for p in (tmp_path / "out").glob("*.json")}

    return run, outputs, tmp_path


@pytest.mark.parametrize("method", ["fork", "forkserver", "spawn"])
def test_jobs_run_on_separate_workers_in_every_start_method(app, method):
    run, outputs, _ = app
    r = run("hydra.launcher.n_jobs=2", f"hydra.launcher.start_method={method}", "x=range(0,6)")
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"on 2 worker processes ({method})" in r.stdout + r.stderr
    done = outputs()
    assert sorted(done) == list(range(6))
    workers = {d["pid"] for d in done.values()}
    assert len(workers) == 2  # two processes shared the six jobs ...
    assert len({d["parent"] for d in done.values()}) == 1  # ... both children of the launching process
    assert all(d["parent"] not in workers for d in done.values())
    # what a worker starts with is kept out of the collector's scans
    assert all(d["frozen"] > 1000 for d in done.values())


WARM = """
import os, sys
def mark():
    with open(os.path.join(os.path.dirname(__file__), "out", f"warm_{os.getpid()}"), "w"):
        pass
def fail():
    raise RuntimeError("no luck warming up")
def slow():
    import time
    time.sleep(3)
"""


def warmed_pids(tmp):
    return [int(p.name.split("_")[1]) for p in (tmp / "out").glob("warm_*")]


def test_fork_workers_are_forked_warm_from_one_server_that_warmed_up_once(app):
    """start_method fork: one copy of the launching process warms up (while
    the sweeper checks the configs) and every worker is forked from it, so
    the warm-up runs once whatever the number of workers; the server is gone
    when the sweep ends."""
    run, outputs, tmp = app
    (tmp / "warm.py").write_text(WARM)
    r = run("hydra.launcher.n_jobs=2", "hydra.launcher.start_method=fork", "hydra.launcher.warm_up=warm.mark",
            "x=range(0,6)")
    assert r.returncode == 0, r.stderr[-3000:]
    [server] = warmed_pids(tmp)
    done = outputs()
    workers = {d["pid"] for d in done.values()}
    assert len(workers) == 2 and server not in workers
    assert {d["parent"] for d in done.values()} == {server}  # forked by the server, which warmed up
    assert all(d["frozen"] > 1000 for d in done.values())  # the server's imports, frozen before the fork
    with pytest.raises(ProcessLookupError):
        os.kill(server, 0)


def test_spawn_workers_each_warm_up_once_before_their_jobs(app):
    run, outputs, tmp = app
    (tmp / "warm.py").write_text(WARM)
    r = run("hydra.launcher.n_jobs=2", "hydra.launcher.start_method=spawn", "hydra.launcher.warm_up=warm.mark",
            "x=range(0,6)")
    assert r.returncode == 0, r.stderr[-3000:]
    assert len(warmed_pids(tmp)) == 2
    assert set(warmed_pids(tmp)) == {d["pid"] for d in outputs().values()}  # the very workers that ran the jobs


def test_a_failing_warm_up_is_reported_and_the_jobs_still_run(app):
    run, outputs, tmp = app
    (tmp / "warm.py").write_text(WARM)
    r = run("hydra.launcher.n_jobs=2", "hydra.launcher.warm_up=warm.fail", "x=range(0,4)")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "hydra.launcher.warm_up=warm.fail failed" in r.stdout + r.stderr and "no luck warming up" in r.stdout + r.stderr
    assert sorted(outputs()) == [0, 1, 2, 3]


def test_one_worker_runs_the_jobs_in_the_launching_process_warmed_up_once(app):
    run, outputs, tmp = app
    (tmp / "warm.py").write_text(WARM)
    r = run("hydra.launcher.n_jobs=1", "hydra.launcher.warm_up=warm.mark", "x=range(0,3)")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Launching 3 jobs in this process" in r.stdout + r.stderr
    pids = {d["pid"] for d in outputs().values()}
    assert len(pids) == 1
    # warmed up as a worker is, before the first job, and frozen out of the collector's scans
    assert [int(p.name.split("_")[1]) for p in (tmp / "out").glob("warm_*")] == list(pids)
    assert all(d["frozen"] > 1000 for d in outputs().values())


def test_one_worker_runs_a_sweep_longer_than_jobs_per_worker_on_replaced_worker_processes(app):
    """Memory a process keeps per job (rerun's, in this project) is bounded
    with one worker too: 5 jobs, 2 per worker, run on 3 worker processes in
    turn, none of them the launching process."""
    run, outputs, _ = app
    r = run("hydra.launcher.n_jobs=1", "hydra.launcher.jobs_per_worker=2", "x=range(0,5)")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Launching 5 jobs on 1 worker processes" in r.stdout + r.stderr
    done = outputs()
    assert sorted(done) == list(range(5))
    by_pid = {}
    for x, d in sorted(done.items()):
        by_pid.setdefault(d["pid"], []).append(x)
    assert sorted(by_pid.values()) == [[0, 1], [2, 3], [4]]
    assert all(d["parent"] not in by_pid for d in done.values())


def test_a_failing_job_fails_alone_and_hydra_reports_it(app):
    run, outputs, _ = app
    r = run("hydra.launcher.n_jobs=2", "x=range(0,5)", "raise_at=2")
    assert r.returncode != 0
    assert "job 2 failed on purpose" in r.stderr
    assert sorted(outputs()) == [0, 1, 3, 4]  # every other job ran


def test_a_dead_worker_stops_the_sweep_naming_the_unfinished_jobs(app):
    run, _, _ = app
    r = run("hydra.launcher.n_jobs=2", "x=range(0,4)", "crash_at=1")
    assert r.returncode != 0
    assert "a sweep worker process died" in r.stderr
    # the message itself, the last occurrence (Python 3.13 also prints the source line that raises it)
    assert "x=1" in r.stderr.rsplit("a sweep worker process died", 1)[1]


def test_results_come_back_in_job_order(app, monkeypatch):
    """The launcher's own return value (Hydra's sweepers pair it with the
    jobs by position), from a pool whose later jobs finish first."""
    run, _, tmp = app
    probe = tmp / "probe.py"
    probe.write_text(textwrap.dedent(f'''
        import sys, time
        sys.path.insert(0, {str(tmp)!r})
        from hydra_plugins.research_launcher import _core as ppl

        def fake(idx, overrides, shared=None):
            time.sleep(0.3 if idx == 0 else 0.0)  # the first job finishes last
            return idx

        ppl.run_jobs.__globals__["execute_job"] = fake
        pool = ppl.start_pool((None, None, None), "fork", 2)
        print(ppl.run_jobs(pool, [["a=0"], ["a=1"], ["a=2"], ["a=3"]], 10))
        pool.shutdown()
    '''))
    r = subprocess.run([sys.executable, str(probe)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[10, 11, 12, 13]"


def test_worker_count():
    assert ppl.worker_count(2, 10) == 2
    assert ppl.worker_count(4, 3) == 3  # never more workers than jobs
    assert ppl.worker_count(-1, 1000) == len(os.sched_getaffinity(0))
    assert ppl.worker_count(1, 0) == 1
    for bad in (0, -2, 1.5, True):
        with pytest.raises(ValueError, match="hydra.launcher.n_jobs"):
            ppl.worker_count(bad, 5)


def test_start_method():
    assert ppl.start_method(None) == "fork"  # on Linux
    assert ppl.start_method("spawn") == "spawn"
    with pytest.raises(ValueError, match="hydra.launcher.start_method must be one of"):
        ppl.start_method("thread")


def test_an_unpicklable_job_error_comes_back_as_text():
    class Unpicklable(Exception):
        def __init__(self):
            super().__init__("held a lambda")
            self.f = lambda: None

    ret = JobReturn(status=JobStatus.FAILED, _return_value=Unpicklable())
    sent = ppl._sendable(ret)
    assert isinstance(sent._return_value, RuntimeError)
    assert "Unpicklable (not picklable)" in str(sent._return_value) and "held a lambda" in str(sent._return_value)
    ok = JobReturn(status=JobStatus.COMPLETED, _return_value=5)
    assert ppl._sendable(ok)._return_value == 5


def test_a_sweep_smaller_than_n_jobs_starts_one_worker_per_job(app):
    run, outputs, tmp = app
    (tmp / "warm.py").write_text(WARM)
    # spawn: every worker warms up itself, so the warm-ups count the workers
    r = run("hydra.launcher.n_jobs=4", "hydra.launcher.start_method=spawn", "hydra.launcher.warm_up=warm.mark",
            "x=range(0,3)")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Launching 3 jobs on 3 worker processes" in r.stdout + r.stderr
    assert len(list((tmp / "out").glob("warm_*"))) == 3  # no idle fourth worker started
    r = run("hydra.launcher.n_jobs=4", "hydra.launcher.warm_up=warm.mark", "x=7")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Launching 1 jobs in this process" in r.stdout + r.stderr
    assert outputs()[7]["pid"] not in {d["pid"] for x, d in outputs().items() if x != 7}


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_workers_are_replaced_after_jobs_per_worker_jobs(app, method):
    run, outputs, tmp = app
    (tmp / "warm.py").write_text(WARM)
    r = run("hydra.launcher.n_jobs=2", f"hydra.launcher.start_method={method}", "hydra.launcher.warm_up=warm.mark",
            "hydra.launcher.jobs_per_worker=2", "x=range(0,9)")
    assert r.returncode == 0, r.stderr[-3000:]
    done = outputs()
    assert sorted(done) == list(range(9))  # every job ran, once
    # 9 jobs, 4 per pool of two workers: three pools, none sharing a worker
    pools = [{done[x]["pid"] for x in xs} for xs in (range(0, 4), range(4, 8), range(8, 9))]
    assert all(a.isdisjoint(b) for i, a in enumerate(pools) for b in pools[i + 1:])
    if method == "fork":  # the new workers are forked warm from the same server: one warm-up in all
        assert len(warmed_pids(tmp)) == 1 and {d["parent"] for d in done.values()} == set(warmed_pids(tmp))
    else:  # each pool's two workers warm up
        assert len(warmed_pids(tmp)) == 6 and set().union(*pools) <= set(warmed_pids(tmp))


def test_jobs_per_worker_must_be_positive():
    from hydra_plugins.research_launcher.process_pool_launcher import ProcessPoolLauncher

    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="hydra.launcher.jobs_per_worker"):
            ProcessPoolLauncher(n_jobs=2, jobs_per_worker=bad)
    assert ProcessPoolLauncher(n_jobs=2, jobs_per_worker=None).jobs_per_worker is None


def test_a_killed_fork_server_is_replaced_and_the_last_one_stopped(tmp_path):
    """A pool started after the fork server died (killed) gets a fresh
    server, forked from the launching process; its stop() reaps it."""
    probe = tmp_path / "probe.py"
    probe.write_text(textwrap.dedent('''
        import os, signal, time
        from hydra_plugins.research_launcher import _core as ppl, _warm_fork

        def fake(idx, overrides, shared=None):
            return os.getppid()  # the server that forked this worker

        ppl.run_jobs.__globals__["execute_job"] = fake
        server = ppl.start_server((None, None, None))
        parents = []
        for round in range(2):
            pool = ppl.start_pool((None, None, None), "fork", 2, server=server)
            parents.append((ppl.run_jobs(pool, [["a=0"], ["a=1"]], 0), server.pid))
            pool.shutdown()
            if round == 0:
                os.kill(server.pid, signal.SIGKILL)
                time.sleep(0.2)
        (first, server1), (second, server2) = parents
        print(first == [server1, server1], second == [server2, server2], server1 != server2)
        server.stop()
        print(server.pid is None and not _warm_fork._SERVERS)
        try:
            os.kill(server2, 0)
            print("alive")
        except ProcessLookupError:
            print("reaped")
    '''))
    r = subprocess.run([sys.executable, str(probe)], capture_output=True, text=True, timeout=120,
                       cwd=os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["True", "True", "True", "True", "reaped"]


def test_a_fork_server_that_dies_preparing_stops_the_sweep_with_a_clear_error(tmp_path):
    """A server whose preparation fails (not the warm-up: that one is only
    logged) cannot fork workers: starting the pool raises an error naming
    the fork server, instead of hanging or a bare EOFError."""
    probe = tmp_path / "probe.py"
    probe.write_text(textwrap.dedent('''
        from hydra_plugins.research_launcher import _core as ppl, _warm_fork

        def broken():
            raise RuntimeError("cannot prepare")

        server = _warm_fork.start(broken)
        try:
            ppl.start_pool(None, "fork", 2, server=server)
        except RuntimeError as err:
            print("raised:", err)
        server.stop()
    '''))
    r = subprocess.run([sys.executable, str(probe)], capture_output=True, text=True, timeout=120,
                       cwd=os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    assert r.returncode == 0, r.stderr
    assert "raised: the sweep's fork server" in r.stdout and "exited before it forked a worker" in r.stdout
    assert "cannot prepare" in r.stderr  # the server's own traceback


def test_ctrl_c_while_the_fork_server_warms_up_leaves_no_process(app):
    """Ctrl-C (SIGINT to the sweep's process group) while the launching
    process waits for the server's warm-up: it exits, no job ran and nothing
    of the sweep stays alive (the server, which ignores SIGINT, exits once
    its warm-up is done and the launching process has gone). Found by hand
    before the launching process waited for the server's readiness first
    (``WarmForkServer.wait_ready``): a Ctrl-C just as a worker was being
    forked left that worker running without a pool, 1 time in 8; that window
    is now milliseconds wide and is not reproduced here."""
    _, outputs, tmp = app
    (tmp / "warm.py").write_text(WARM)
    proc = start_as_in_a_terminal([sys.executable, str(tmp / "app.py"), "-m", "hydra/launcher=process_pool",
                                   f"hydra.sweep.dir={tmp / 'sweep'}", "hydra.launcher.n_jobs=2",
                                   "hydra.launcher.warm_up=warm.slow", "x=range(0,4)"],
                                  cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # the sweep's directory appears after the setup (the server sleeps 3 s in its warm-up)
    interrupt(proc, lambda: (tmp / "sweep" / "multirun.yaml").exists(), timeout_s=30)
    assert proc.returncode != 0
    assert wait_for(lambda: not alive_in_group(proc.pid), timeout=10)
    assert outputs() == {}  # interrupted before any job
