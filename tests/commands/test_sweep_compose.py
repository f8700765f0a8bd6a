"""A sweep's jobs, run by research's launcher and sweeper (each worker
composes its own jobs' configs), get the configs Hydra's own compose API
gives for the same overrides: compared key for key, for group choices,
plain values, added keys and a group that sets other groups; each run
records its job (job.json) and the sweep its plan (plan.json)."""

import json
import subprocess
import sys

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from research.sweep.grid import grid
from tests.conftest import CONF, ROOT

SWEEP = ["planner=iapf,vo_mv", "scenario=two_static,u_trap", "sim.dt=0.05",
         "scenario.max_time=0.3", "log.enabled=false"]


def test_the_jobs_configs_are_hydras(tmp_path):
    sweep = tmp_path / "sweep"
    hydra_overrides = ["hydra/launcher=local", "hydra/sweeper=grid", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}"]
    r = subprocess.run([sys.executable, "-m", "research.run", "-m", *hydra_overrides, *SWEEP],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "on 2 worker processes" in r.stdout + r.stderr
    # each run names its job (job.json) and writes the config it ran (config.yaml)
    jobs = {}
    for job_json in sweep.glob("*/job.json"):
        job = json.loads(job_json.read_text())
        jobs[job["num"]] = (job_json.parent, job)
    expected = grid(SWEEP)
    assert sorted(jobs) == list(range(len(expected)))
    plan = json.loads((sweep / "plan.json").read_text())["jobs"]
    assert [j["overrides"] for j in plan] == expected  # the plan, written before the first job, is the sweep
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        for num, overrides in enumerate(expected):
            job_dir, ran = jobs[num]
            assert ran["overrides"] == overrides  # job i is the sweep's job i
            # the sweep's hydra overrides, as -m leaves them, then the job's
            theirs = compose(config_name="config", overrides=[*hydra_overrides, "hydra.mode=MULTIRUN", *overrides],
                             return_hydra_config=True)
            assert ran["choices"] == {k: v for k, v in theirs.hydra.runtime.choices.items()
                                      if not k.startswith("hydra/")}
            task = OmegaConf.to_container(theirs, resolve=False)
            task.pop("hydra")
            task["output_dir"] = None  # the run logs where it ran as null
            written = OmegaConf.to_container(OmegaConf.load(job_dir / "config.yaml"), resolve=False)
            assert written == OmegaConf.to_container(OmegaConf.create(task), resolve=True)
    # and the comparison can tell jobs apart
    assert jobs[0][1]["choices"]["planner"] != jobs[len(expected) - 1][1]["choices"]["planner"]
