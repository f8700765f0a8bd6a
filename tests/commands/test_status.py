"""Every planned job is complete, incomplete, failed or never started, and
research.aggregate and research.summary say the same of each: a directory
with one run of each kind, a disk that fills at each write of a run, and a
sweep whose launching process is killed."""

import errno
import json
import os
import shutil
import signal
import subprocess
import sys

import pytest

from research.aggregate import collect
from research.episode.completeness import COMPLETE, FAILED, FINGERPRINT_KEYS, INCOMPLETE, NEVER_STARTED
from research.run import run
from research.summary import summarise
from tests.conftest import ROOT, alive_in_group, compose_run, wait_for

QUICK = ["scenario=two_static", "planner=iapf", "scenario.max_time=3"]


def cli(module, *args, timeout=120):
    return subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


def one_run(out, seed=0):
    dcfg, cfg = compose_run([*QUICK, f"seed={seed}"])
    from omegaconf import OmegaConf

    return run(cfg, out, OmegaConf.to_yaml(dcfg, resolve=True))


def set_job(d, num, overrides):
    job = json.loads((d / "job.json").read_text())
    job.update(num=num, overrides=overrides)
    (d / "job.json").write_text(json.dumps(job))


def statuses(sweep):
    """num (or path) -> (status, reason) of collect's view."""
    out = {i.num if i.num is not None else i.path.name: (i.status, i.reason) for i in sweep.incomplete}
    out.update({json.loads((m["_dir"] / "job.json").read_text())["num"]: (COMPLETE, "") for m in sweep.runs})
    return out


def status_block(text):
    """The lines from the count line on that name statuses, as both commands print them."""
    lines = text.splitlines()
    return sorted({ln for ln in lines if ln.startswith("- ")}
                  | {ln[ln.index("of "):] for ln in lines if "planned job(s):" in ln})


@pytest.fixture(scope="module")
def one_of_each(tmp_path_factory):
    """A planned sweep of 11 jobs, one of each kind of (in)complete run."""
    root = tmp_path_factory.mktemp("status")
    a, b = root / "_a", root / "_b"
    one_run(a, 0)
    one_run(b, 1)
    plan = []

    def job(num, source=a, overrides=("seed=0",)):
        d = root / f"job_{num}"
        shutil.copytree(source, d)
        set_job(d, num, list(overrides))
        plan.append({"num": num, "overrides": list(overrides)})
        return d

    job(0)                                          # complete
    d = job(1)                                      # truncated log
    log = (d / "episode.rrd").read_bytes()
    (d / "episode.rrd").write_bytes(log[: len(log) // 2])
    d = job(2)                                      # one flipped bit, as two writers or a bad disk leave it
    flipped = bytearray(log)
    flipped[len(log) // 2] ^= 0x04
    (d / "episode.rrd").write_bytes(bytes(flipped))
    d = job(3)                                      # the disk filled after the log: no config.yaml, no metrics.json
    (d / "metrics.json").unlink()
    (d / "config.yaml").unlink()
    d = job(4)                                      # metrics.json's steps are not the log's
    m = json.loads((d / "metrics.json").read_text())
    m["steps"] += 1
    (d / "metrics.json").write_text(json.dumps(m))
    job(5, b, ("seed=0",))                          # seed 1's run in the directory of a seed-0 job
    plan.append({"num": 6, "overrides": ["seed=6"]})  # never started
    d = job(7)                                      # written before the fingerprint, steps off: the log is decoded
    m = json.loads((d / "metrics.json").read_text())
    for k in FINGERPRINT_KEYS:
        m.pop(k)
    m["steps"] += 1
    (d / "metrics.json").write_text(json.dumps(m))
    d = job(8)                                      # written before the fingerprint, and right
    m = json.loads((d / "metrics.json").read_text())
    for k in FINGERPRINT_KEYS:
        m.pop(k)
    (d / "metrics.json").write_text(json.dumps(m))
    d = job(9)                                      # failed: the progress callback recorded its error
    for name in ("metrics.json", "config.yaml", "episode.rrd"):
        (d / name).unlink()
    progress = root / ".progress"
    progress.mkdir()
    marker = {"num": 9, "status": "failed", "overrides": "seed=0", "output_dir": "job_9", "error": "OSError: boom"}
    (progress / "job_9.json").write_text(json.dumps(marker))
    d = job(10)                                     # killed mid-episode: its job record and a partial log
    for name in ("metrics.json", "config.yaml"):
        (d / name).unlink()
    (d / "episode.rrd").rename(d / "episode.rrd.partial")
    shutil.rmtree(a)
    shutil.rmtree(b)
    (root / "plan.json").write_text(json.dumps({"total": len(plan), "jobs": sorted(plan, key=lambda j: j["num"])}))
    return root


def test_each_kind_of_run_gets_its_status_and_reason(one_of_each):
    got = statuses(collect(one_of_each))
    expected = {0: COMPLETE, 1: INCOMPLETE, 2: INCOMPLETE, 3: INCOMPLETE, 4: INCOMPLETE, 5: INCOMPLETE,
                6: NEVER_STARTED, 7: INCOMPLETE, 8: COMPLETE, 9: FAILED, 10: INCOMPLETE}
    assert {n: s for n, (s, _) in got.items()} == expected
    assert "has" in got[1][1] and "bytes" in got[1][1]                      # truncated: its size
    assert "SHA-256" in got[2][1]                                           # flipped: its hash
    assert "no metrics.json beside a finished episode.rrd" in got[3][1]
    assert "changed after the run wrote it" in got[4][1]
    assert "seed=0 (config.yaml has 1)" in got[5][1]
    assert "steps: log" in got[7][1]
    assert "OSError: boom" in got[9][1]
    assert "interrupted" in got[10][1]


def test_aggregate_and_summary_say_the_same_of_every_job(one_of_each):
    agg = cli("research.aggregate", str(one_of_each), "--no-plots")
    summ = cli("research.summary", str(one_of_each))
    # jobs incomplete or never started: both exit 1, and say so
    assert agg.returncode == summ.returncode == 1, agg.stderr + summ.stderr
    assert "is not complete" in agg.stderr and "is not complete" in summ.stderr
    head = "of 11 planned job(s): 2 complete, 7 incomplete, 1 failed, 1 never started"
    assert head in agg.stdout and head in summ.stdout
    assert status_block(agg.stdout) == status_block(summ.stdout)
    assert "- job #6: job #6 never started (seed=6)" in agg.stdout
    # summary's table: the logs of the two complete runs only
    table, _, n = summarise(one_of_each)
    assert n == 2 and "| two_static | iapf | 2 |" in table


# --------------------------------------------------------------------------
# a full disk
# --------------------------------------------------------------------------

WRITES = ["job.json", "episode.rrd", "config.yaml", "metrics.json"]


@pytest.mark.parametrize("name", WRITES)
def test_a_disk_that_fills_at_any_write_leaves_no_complete_run(tmp_path, monkeypatch, name):
    """OSError(ENOSPC) injected where each file of the run is moved into
    place (every write ends there: write_text_atomic, the log's Recorder)."""
    real = os.replace

    def full(src, dst, *args, **kwargs):
        if os.path.basename(dst) == name:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(src))
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(OSError) as err:
        one_run(tmp_path / "run")
    assert err.value.errno == errno.ENOSPC
    monkeypatch.setattr(os, "replace", real)
    sweep = collect(tmp_path)
    assert sweep.runs == [] and [i.status for i in sweep.incomplete] == [INCOMPLETE]
    _, lines, n = summarise(tmp_path)
    assert n == 0 and any(sweep.incomplete[0].reason in ln for ln in lines)
    assert not list((tmp_path / "run").glob("*.partial"))


def test_a_real_full_disk_leaves_no_complete_run(tmp_path):
    """A 300 kB tmpfs, mounted where the test may (root in a container
    allowing it), else skipped: the log of a long episode does not fit, and
    rerun's file sink does not say so to Python; the run's read-back does."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        dcfg, cfg = compose_run(["scenario=two_static", "planner=iapf_mvvo", "scenario.max_time=60"])
        from omegaconf import OmegaConf

        with pytest.raises(Exception):
            run(cfg, mnt / "run", OmegaConf.to_yaml(dcfg, resolve=True))
        sweep = collect(mnt)
        assert sweep.runs == [] and len(sweep.incomplete) == 1
        _, _, n = summarise(mnt)
        assert n == 0
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


# --------------------------------------------------------------------------
# the launching process killed
# --------------------------------------------------------------------------


def test_a_killed_sweep_names_its_jobs_that_never_started_and_those_cut_short(tmp_path):
    sweep = tmp_path / "sweep"
    proc = subprocess.Popen(
        [sys.executable, "-m", "research.run", "-m", "experiment=benchmark", "family=crowd", "planner=iapf,apf",
         "seed=range(0,20)", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        assert wait_for(lambda: len(list((sweep / ".progress").glob("job_*.json"))) >= 3, timeout=120)
        assert (sweep / "plan.json").is_file()
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert wait_for(lambda: not alive_in_group(proc.pid), timeout=20)  # the workers die with it
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    got = collect(sweep)
    counts = got.counts()
    assert sum(counts.values()) == 40 and counts[COMPLETE] >= 3 and counts[NEVER_STARTED] > 0
    agg = cli("research.aggregate", str(sweep), "--no-plots")
    summ = cli("research.summary", str(sweep))
    assert agg.returncode == summ.returncode == 1
    head = (f"of 40 planned job(s): {counts[COMPLETE]} complete, {counts[INCOMPLETE]} incomplete, "
            f"{counts[FAILED]} failed, {counts[NEVER_STARTED]} never started")
    assert head in agg.stdout and head in summ.stdout
    never = [i for i in got.incomplete if i.status == NEVER_STARTED]
    assert f"- job #{never[-1].num}: job #{never[-1].num} never started ({' '.join(never[-1].overrides)})" in agg.stdout
    assert status_block(agg.stdout) == status_block(summ.stdout)


def test_a_plain_sweep_writes_its_plan_and_a_single_run_no_marker(tmp_path):
    """Hydra's basic sweeper (a plain -m, no experiment) gets its plan from
    the progress callback, in the order the sweeper launches its jobs; the
    jobs' job.json agree with it, and aggregate counts every planned job
    complete. A single run leaves no progress marker anywhere."""
    from research.sweep.progress import read_plan

    sweep = tmp_path / "sweep"
    r = cli("research.run", "-m", *QUICK, "planner=apf,iapf", "seed=0,1", "log.enabled=false",
            f"hydra.sweep.dir={sweep}")
    assert r.returncode == 0, r.stderr[-2000:]
    def swept(overrides):
        return [o for o in overrides if o.split("=")[0] in ("planner", "seed")]

    plan = read_plan(sweep)
    assert [p["num"] for p in plan] == [0, 1, 2, 3]
    assert [swept(p["overrides"]) for p in plan] == [
        [f"planner={p}", f"seed={s}"] for p in ("apf", "iapf") for s in (0, 1)]
    # each job ran with its planned overrides, as Hydra typed them
    jobs = {json.loads(p.read_text())["num"]: json.loads(p.read_text())["overrides"] for p in sweep.rglob("job.json")}
    assert jobs == {p["num"]: p["overrides"] for p in plan}
    swept = collect(sweep)
    assert len(swept.runs) == 4 and not swept.incomplete
    single = tmp_path / "single"
    r = cli("research.run", *QUICK, "log.enabled=false", f"hydra.run.dir={single}",
            f"hydra.sweep.dir={tmp_path / 'no_sweep'}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert not (tmp_path / "no_sweep").exists() and not list(single.rglob(".progress"))
