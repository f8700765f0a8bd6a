"""A sweep's jobs, run by research's launcher and sweeper (each worker
composes its own jobs' configs), get the configs Hydra's own compose API
gives for the same overrides: compared key for key, for group choices,
plain values, added keys and a group that sets other groups."""

import subprocess
import sys

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from research.sweep.grid import grid
from tests.conftest import CONF, ROOT

SWEEP = ["planner=iapf,vo_mv", "scenario=two_static,u_trap", "sim.dt=0.05",
         "scenario.max_time=0.3", "log.enabled=false"]


def plain(value):
    return OmegaConf.to_container(value, resolve=False) if OmegaConf.is_config(value) else value


def test_the_jobs_configs_are_hydras(tmp_path):
    sweep = tmp_path / "sweep"
    hydra_overrides = ["hydra/launcher=local", "hydra/sweeper=grid", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}"]
    r = subprocess.run([sys.executable, "-m", "research.run", "-m", *hydra_overrides, *SWEEP],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "on 2 worker processes" in r.stdout + r.stderr
    jobs = {}
    for hydra_yaml in sweep.glob("*/.hydra/hydra.yaml"):
        ran = OmegaConf.load(hydra_yaml).hydra
        jobs[ran.job.num] = (hydra_yaml.parent.parent, ran)
    expected = grid(SWEEP)
    assert sorted(jobs) == list(range(len(expected)))
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        for num, overrides in enumerate(expected):
            job_dir, ran = jobs[num]
            assert list(ran.overrides.task) == overrides  # job i is the sweep's job i
            # the sweep's hydra overrides, as -m leaves them, then the job's
            theirs = compose(config_name="config", overrides=[*hydra_overrides, "hydra.mode=MULTIRUN", *overrides],
                             return_hydra_config=True)
            task = OmegaConf.to_container(theirs, resolve=False)
            task.pop("hydra")
            assert OmegaConf.to_container(OmegaConf.load(job_dir / ".hydra" / "config.yaml"), resolve=False) == task
            for key in ("runtime.choices", "overrides", "job.override_dirname", "sweep", "launcher",
                        "sweeper", "job_logging", "callbacks"):
                assert plain(OmegaConf.select(ran, key)) == plain(OmegaConf.select(theirs.hydra, key)), key
    # and the comparison can tell jobs apart
    assert jobs[0][1].runtime.choices.planner != jobs[len(expected) - 1][1].runtime.choices.planner
