"""research's process-pool launcher (hydra_plugins/research_launcher): jobs
really run on forked worker processes, which warm up once and are replaced
after jobs_per_worker jobs; results come back in job order; a failing job
fails alone; a dead worker stops the sweep naming the unfinished jobs; no
worker outlives a launching process killed with SIGKILL, nor a Ctrl-C; bad
settings are refused by name. That it gives the same runs as Hydra's basic
launcher is in tests/commands/test_outputs.py and test_sweep_configs.py."""

import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from hydra_plugins.research_launcher import _core
from tests.conftest import ROOT, alive_in_group, interrupt, start_as_in_a_terminal, wait_for

APP = '''
import gc, json, os, sys, time
import hydra

@hydra.main(version_base="1.3", config_path="conf", config_name="app")
def main(cfg):
    with open(os.path.join(cfg.out, f"started_{cfg.x}"), "w"):
        pass
    if cfg.x == cfg.crash_at:
        os._exit(3)  # a worker killed mid-job
    if cfg.x == cfg.raise_at:
        raise ValueError(f"job {cfg.x} failed on purpose")
    if cfg.x >= cfg.sleep_from:
        time.sleep(120)
    with open(os.path.join(cfg.out, f"{cfg.x}.json"), "w") as f:
        json.dump({"x": cfg.x, "pid": os.getpid(), "parent": os.getppid(), "frozen": gc.get_freeze_count()}, f)
    return cfg.x * 10

if __name__ == "__main__":
    main()
'''

WARM = """
import os, time
def mark():
    with open(os.path.join(os.path.dirname(__file__), "out", f"warm_{os.getpid()}"), "w"):
        pass
def fail():
    raise RuntimeError("no luck warming up")
def slow():
    time.sleep(3)
"""


@pytest.fixture
def app(tmp_path):
    (tmp_path / "conf").mkdir()
    (tmp_path / "conf" / "app.yaml").write_text(
        f"x: 0\ncrash_at: -1\nraise_at: -1\nsleep_from: 1000\nout: {tmp_path / 'out'}\n")
    (tmp_path / "out").mkdir()
    (tmp_path / "app.py").write_text(textwrap.dedent(APP))
    (tmp_path / "warm.py").write_text(WARM)

    def command(*overrides):
        return [sys.executable, str(tmp_path / "app.py"), "-m", "hydra/launcher=process_pool",
                f"hydra.sweep.dir={tmp_path / 'sweep'}", *overrides]

    def run(*overrides):
        return subprocess.run(command(*overrides), cwd=tmp_path, capture_output=True, text=True, timeout=300)

    def outputs():
        return {int(p.stem): json.loads(p.read_text()) for p in (tmp_path / "out").glob("*.json")}

    def warmed():
        return sorted(int(p.name.split("_")[1]) for p in (tmp_path / "out").glob("warm_*"))

    class App:
        pass

    a = App()
    a.command, a.run, a.outputs, a.warmed, a.dir = command, run, outputs, warmed, tmp_path
    return a


def test_jobs_run_on_forked_workers_each_warmed_up_once(app):
    r = app.run("hydra.launcher.n_jobs=2", "hydra.launcher.warm_up=warm.mark", "x=range(0,6)")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Launching 6 jobs on 2 worker processes" in r.stdout + r.stderr
    done = app.outputs()
    assert sorted(done) == list(range(6))
    workers = {d["pid"] for d in done.values()}
    assert len(workers) == 2  # two processes shared the six jobs ...
    parents = {d["parent"] for d in done.values()}
    assert len(parents) == 1 and not workers & parents  # ... both forked by the launching process
    assert app.warmed() == sorted(workers)  # ... each warmed up once, before its jobs
    # what a worker starts with is kept out of the collector's scans
    assert all(d["frozen"] > 1000 for d in done.values())


def test_a_failing_warm_up_is_reported_and_the_jobs_still_run(app):
    r = app.run("hydra.launcher.n_jobs=2", "hydra.launcher.warm_up=warm.fail", "x=range(0,4)")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "hydra.launcher.warm_up=warm.fail failed" in r.stdout + r.stderr and "no luck warming up" in r.stdout + r.stderr
    assert sorted(app.outputs()) == [0, 1, 2, 3]


def test_a_worker_is_replaced_after_jobs_per_worker_jobs(app):
    """Memory a process keeps per job (rerun's, in this project) is bounded:
    5 jobs, 2 per worker, on one worker at a time: 3 worker processes in
    turn, each warmed up, none of them the launching process."""
    r = app.run("hydra.launcher.n_jobs=1", "hydra.launcher.jobs_per_worker=2", "hydra.launcher.warm_up=warm.mark",
                "x=range(0,5)")
    assert r.returncode == 0, r.stderr[-3000:]
    done = app.outputs()
    assert sorted(done) == list(range(5))
    by_pid = {}
    for x, d in sorted(done.items()):
        by_pid.setdefault(d["pid"], []).append(x)
    assert sorted(by_pid.values()) == [[0, 1], [2, 3], [4]]
    assert app.warmed() == sorted(by_pid)
    assert all(d["parent"] not in by_pid for d in done.values())


def test_a_failing_job_fails_alone_and_hydra_reports_it(app):
    r = app.run("hydra.launcher.n_jobs=2", "x=range(0,5)", "raise_at=2")
    assert r.returncode != 0
    assert "job 2 failed on purpose" in r.stderr
    assert sorted(app.outputs()) == [0, 1, 3, 4]  # every other job ran


def test_a_dead_worker_stops_the_sweep_naming_the_unfinished_jobs(app):
    r = app.run("hydra.launcher.n_jobs=2", "x=range(0,4)", "crash_at=1")
    assert r.returncode != 0
    assert "a sweep worker process died" in r.stderr
    assert "x=1" in r.stderr.rsplit("a sweep worker process died", 1)[1]


def test_no_worker_outlives_a_launching_process_killed_with_sigkill(app):
    """SIGKILL gives the launching process no chance to stop its workers:
    they end by themselves (PR_SET_PDEATHSIG), also those in a long job."""
    proc = start_as_in_a_terminal(app.command("hydra.launcher.n_jobs=2", "x=range(0,4)", "sleep_from=0"),
                                  cwd=app.dir, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert wait_for(lambda: len(list((app.dir / "out").glob("started_*"))) == 2)
        assert len(alive_in_group(proc.pid)) == 3  # the launching process and its two workers, in their jobs
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        time.sleep(5.0)
        assert alive_in_group(proc.pid) == []
    finally:
        for pid in alive_in_group(proc.pid):
            os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("when", ["warming up", "in jobs"])
def test_ctrl_c_leaves_no_process(app, when):
    """Ctrl-C (SIGINT to the sweep's process group) while the workers warm
    up, or while they run jobs: the launching process exits, no further job
    starts, nothing of the sweep stays alive."""
    overrides = ["hydra.launcher.warm_up=warm.slow"] if when == "warming up" else ["sleep_from=0"]
    proc = start_as_in_a_terminal(app.command("hydra.launcher.n_jobs=2", "x=range(0,4)", *overrides),
                                  cwd=app.dir, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if when == "warming up":  # the sweep's directory appears once the workers have started
        ready = lambda: (app.dir / "sweep" / "multirun.yaml").exists()  # noqa: E731
    else:
        ready = lambda: len(list((app.dir / "out").glob("started_*"))) == 2  # noqa: E731
    interrupt(proc, ready, timeout_s=30)
    assert proc.returncode != 0
    assert wait_for(lambda: not alive_in_group(proc.pid), timeout=10)
    started = {p.name for p in (app.dir / "out").glob("started_*")}
    assert started == (set() if when == "warming up" else {"started_0", "started_2"})  # each worker's first
    assert app.outputs() == {}


def test_results_come_back_in_job_order(tmp_path):
    """The launcher's own return value (Hydra's sweepers pair it with the
    jobs by position), from a pool whose later jobs finish first."""
    probe = tmp_path / "probe.py"
    probe.write_text(textwrap.dedent('''
        import time
        from hydra.core.utils import JobReturn, JobStatus
        from hydra_plugins.research_launcher import _core

        def fake(idx, overrides, *state):
            time.sleep(0.5 if idx == 10 else 0.0)  # the first job finishes last
            return JobReturn(status=JobStatus.COMPLETED, _return_value=idx)

        _core.execute_job = fake  # our own module's job, replaced for the probe
        pool = _core.Pool((None, None, None), 2)
        print([r.return_value for r in pool.run([["a=0"], ["a=1"], ["a=2"], ["a=3"]], 10)])
        pool.stop()
    '''))
    r = subprocess.run([sys.executable, str(probe)], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[10, 11, 12, 13]"


def test_a_sigint_that_lands_before_the_job_starts_is_sent_again(tmp_path):
    """A worker ignores SIGINT until it has started the job it was sent: an
    interrupt that lands in between is lost. The launching process sends it
    again until the worker is gone, so the job is interrupted (its cleanup
    runs) rather than killed, and the cleanup is not interrupted twice."""
    probe = tmp_path / "probe.py"
    probe.write_text(textwrap.dedent(f'''
        import os, signal, threading, time
        from hydra_plugins.research_launcher import _core

        OUT = {str(tmp_path)!r}

        def late(idx, overrides, *state):
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # as if the job had not started yet
            open(os.path.join(OUT, "started"), "w").close()
            time.sleep(1.0)  # the launching process's first SIGINT lands here
            signal.signal(signal.SIGINT, _core._interrupted)
            try:
                while True:
                    time.sleep(0.01)
            finally:
                time.sleep(1.0)  # a cleanup that takes longer than the resend interval
                open(os.path.join(OUT, "cleaned"), "w").close()

        _core.execute_job = late  # our own module's job, replaced for the probe
        pool = _core.Pool((None, None, None), 1)
        def ctrl_c():
            while not os.path.exists(os.path.join(OUT, "started")):
                time.sleep(0.01)
            os.kill(os.getpid(), signal.SIGINT)
        threading.Thread(target=ctrl_c, daemon=True).start()
        worker = pool.workers[0].process
        t0 = time.monotonic()
        try:
            pool.run([["a=0"]], 0)
        except KeyboardInterrupt:
            print(worker.exitcode, round(time.monotonic() - t0))
    '''))
    r = subprocess.run([sys.executable, str(probe)], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    code, seconds = map(int, r.stdout.split())
    assert (tmp_path / "cleaned").exists()  # interrupted, and its cleanup ran to the end
    assert code == 0 and seconds < 8  # it exited by itself, well before the kill


@pytest.mark.parametrize("jobs,workers", [(800, 2), (7, 3), (1, 2), (0, 2), (5, 1), (200, 8)])
def test_lanes_give_each_job_once_in_runs_and_no_worker_idles_while_jobs_wait(jobs, workers):
    rng = random.Random(jobs * 31 + workers)
    lanes = _core.Lanes(jobs, workers)
    running = {w: lanes.next(w) for w in range(workers)}
    if jobs >= workers:  # each worker starts at the front of its own share
        assert [running[w] for w in range(workers)] == [jobs * w // workers for w in range(workers)]
    given, switches = [j for j in running.values() if j is not None], 0
    while any(j is not None for j in running.values()):
        w = rng.choice([w for w, j in running.items() if j is not None])  # some busy worker finishes
        j = lanes.next(w)
        if j is None:
            assert len(given) == jobs  # nothing waits while a worker goes idle
        elif j != running[w] + 1:
            switches += 1
        running[w] = j
        given += [j] if j is not None else []
    assert sorted(given) == list(range(jobs))
    assert switches <= 2 * workers * max(1, jobs).bit_length()  # runs stay long: a steal halves a run


def test_worker_count():
    assert _core.worker_count(2, 10) == 2
    assert _core.worker_count(4, 3) == 3  # never more workers than jobs
    assert _core.worker_count(-1, 1000) == len(os.sched_getaffinity(0))
    assert _core.worker_count(1, 0) == 1
    for bad in (0, -2, 1.5, True):
        with pytest.raises(ValueError, match="hydra.launcher.n_jobs"):
            _core.worker_count(bad, 5)


def test_bad_settings_are_refused_by_name():
    from hydra_plugins.research_launcher.process_pool_launcher import ProcessPoolLauncher

    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="hydra.launcher.jobs_per_worker"):
            ProcessPoolLauncher(n_jobs=2, jobs_per_worker=bad)
    with pytest.raises(ValueError, match="hydra.launcher.n_jobs"):
        ProcessPoolLauncher(n_jobs=0)
    assert ProcessPoolLauncher(n_jobs=2, jobs_per_worker=None).jobs_per_worker is None


def test_an_unpicklable_job_error_comes_back_as_text():
    from hydra.core.utils import JobReturn, JobStatus

    class Unpicklable(Exception):
        def __init__(self):
            super().__init__("held a lambda")
            self.f = lambda: None

    sent = _core.sendable(JobReturn(status=JobStatus.FAILED, _return_value=Unpicklable()))
    with pytest.raises(RuntimeError, match="Unpicklable \\(not picklable\\)") as caught:
        sent.return_value
    assert "held a lambda" in str(caught.value)
    assert _core.sendable(JobReturn(status=JobStatus.COMPLETED, _return_value=5)).return_value == 5


def test_every_planner_has_a_kernel_plan_of_parts_that_exist():
    """research.run.compile_kernels compiles, per planner, parts its maths
    modules' warm_up knows; every registered planner is named (ORCA: none)."""
    import importlib

    import research.run as rr
    from research.planners import REGISTRY

    assert set(rr.KERNELS) | {"orca"} == set(REGISTRY)
    plans = [rr.kernel_plan(name, True) for name in REGISTRY] + [rr.kernel_plan(None)]
    for plan in plans:
        for module, part in (pair for parts in plan for pair in parts):
            assert part in importlib.import_module(f"research.maths.{module}").WARM_UP_PARTS, (module, part)
    everything = {pair for parts in rr.kernel_plan(None) for pair in parts}
    assert all(pair in everything for plan in plans for parts in plan for pair in parts)


def test_the_compile_message_appears_only_when_numba_compiles_for_long(monkeypatch, capsys):
    """One line when numba has been compiling for ANNOUNCE_AFTER (a fresh
    cache), nothing when the kernels load at once or load slowly (no
    "numba:compile" event); the child that shares the work is started only
    with the line."""
    from numba.core import event

    import research.run as rr

    def compiling(seconds: float) -> None:
        event.start_event("numba:compile", data={})  # what numba's dispatcher broadcasts on a cache miss
        time.sleep(seconds)
        event.end_event("numba:compile", data={})

    started = []
    monkeypatch.setattr(rr, "ANNOUNCE_AFTER", 0.05)
    monkeypatch.setattr(rr, "_compile_child", lambda parts: started.append(parts) or subprocess.Popen(["true"]))
    for slow_load in (lambda parts: None, lambda parts: time.sleep(0.3)):
        monkeypatch.setattr(rr, "_COMPILED", {})
        monkeypatch.setattr(rr, "compile_parts", slow_load)
        rr.compile_kernels("iapf_mvvo", True)
        assert capsys.readouterr().err == "" and started == []
    monkeypatch.setattr(rr, "_COMPILED", {})
    monkeypatch.setattr(rr, "compile_parts", lambda parts: compiling(0.3) if parts and parts[0][1] == "mv_geometry" else None)
    rr.compile_kernels("iapf_mvvo", True)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "compiling the numba kernels of iapf_mvvo once" in err
    assert started == [rr.kernel_plan("iapf_mvvo", True)[1]]
