"""The launcher's Composer gives every job exactly the config Hydra's
``load_sweep_config`` composes for it, node for node (values, node types,
struct and read-only flags, the resolver cache that holds the sweep's time
stamp), whether it copies an earlier job's config or lets Hydra compose:
checked job by job against Hydra on the benchmark's and the ablation's
grids and on overrides it must not copy for."""

import itertools
import logging

import pytest
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, ListConfig, OmegaConf, open_dict

from hydra_plugins.research_launcher._core import Composer
from tests.conftest import CONF

HYDRA = ["hydra/launcher=local", "hydra/sweeper=grid"]


class Context:
    """What a launcher is handed (only its config loader is used), counting
    the compositions Hydra is asked for."""

    def __init__(self, loader):
        self.config_loader = self
        self.loader, self.compositions = loader, 0

    def load_sweep_config(self, *args):
        self.compositions += 1
        return self.loader.load_sweep_config(*args)

    def list_groups(self, parent):
        return self.loader.list_groups(parent)


@pytest.fixture(scope="module")
def loader():
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        yield GlobalHydra.instance().config_loader()


def master(loader, *overrides):
    """The sweep's config, its sweep dir resolved (time stamp cached) as the launcher does."""
    m = loader.load_configuration(config_name="config", overrides=[*HYDRA, *overrides], run_mode=RunMode.MULTIRUN)
    str(m.hydra.sweep.dir)
    return m


def assert_same(ours, theirs, path="cfg"):
    """Node for node: type, flags, value; containers recursively."""
    assert type(ours) is type(theirs), path
    if isinstance(ours, (DictConfig, ListConfig)):
        assert OmegaConf.get_type(ours) is OmegaConf.get_type(theirs), path
        assert ours._get_flag("struct") == theirs._get_flag("struct"), path
        assert ours._get_flag("readonly") == theirs._get_flag("readonly"), path
        keys = list(ours.keys()) if isinstance(ours, DictConfig) else list(range(len(ours)))
        assert keys == (list(theirs.keys()) if isinstance(theirs, DictConfig) else list(range(len(theirs)))), path
        for k in keys:
            assert_same(ours._get_node(k), theirs._get_node(k), f"{path}.{k}")
    else:
        assert ours._value() == theirs._value() and type(ours._value()) is type(theirs._value()), path


def check_jobs(loader, master_cfg, jobs):
    """Every job's config from one Composer against Hydra's; how many were
    copies (the jobs Hydra was not asked to compose)."""
    context = Context(loader)
    composer = Composer(context, master_cfg)
    for num, overrides in enumerate(jobs):
        ours = composer.compose(overrides)
        theirs = loader.load_sweep_config(master_cfg, list(overrides))
        assert_same(ours, theirs)
        assert ours._metadata.resolver_cache == theirs._metadata.resolver_cache
        for cfg in ours, theirs:  # as the launcher numbers a job
            with open_dict(cfg):
                cfg.hydra.job.num = num
        HydraConfig.instance().set_config(theirs)
        for key in ("hydra.sweep.dir", "hydra.sweep.subdir", "hydra.job.override_dirname"):
            assert OmegaConf.select(ours, key) == OmegaConf.select(theirs, key), key
    assert composer.reuse
    return composer, len(jobs) - context.compositions


def test_the_benchmark_grid_copies_within_a_planner_and_family(loader):
    m = master(loader, "experiment=benchmark")
    jobs = [["experiment=benchmark", f"family={f}", f"planner={p}", f"seed={s}"]
            for f, p, s in itertools.product(["crowd", "traps"], ["iapf", "vo_mv", "dwa"], range(3))]
    composer, copies = check_jobs(loader, m, jobs)
    assert len(composer.templates) == 6  # one composition per family and planner
    assert copies == 18 - 6 - 1  # the first copy is checked against Hydra's composition
    # the copy really has its own seed (the subdir is read from it)
    assert [composer.compose(j).seed for j in jobs[:3]] == [0, 1, 2]


def test_the_ablation_grid(loader):
    m = master(loader, "experiment=ablation")
    jobs = [["experiment=ablation", f"family={f}", f"variant={v}", f"seed={s}"]
            for f, v, s in itertools.product(["crowd"], ["paper", "plus", "no_evade"], [100, 101])]
    composer, copies = check_jobs(loader, m, jobs)
    assert len(composer.templates) == 3 and copies == 2


def test_a_sweep_stamped_with_its_start_time_keeps_that_stamp(loader):
    m = master(loader, "hydra.job.config.override_dirname.exclude_keys=[seed]", "planner=iapf")
    jobs = [["planner=iapf", f"seed={s}"] for s in range(3)]
    composer, copies = check_jobs(loader, m, jobs)
    assert "${now:" in str(OmegaConf.to_container(m.hydra.sweep, resolve=False)["dir"])
    assert copies == 1
    # a seed override_dirname names (Hydra's default) changes the run's name: composed afresh
    composer, copies = check_jobs(loader, master(loader, "planner=iapf"), jobs)
    assert copies == 0 and not composer.templates  # nor kept for copying


@pytest.mark.parametrize("jobs", [
    # a key hydra.job.override_dirname names: the run directory changes with it
    [["planner=iapf", "sim.dt=0.05"], ["planner=iapf", "sim.dt=0.1"]],
    # a config group
    [["scenario=two_static", "seed=1"], ["scenario=u_trap", "seed=1"]],
    # added keys, given twice, a hydra key
    [["+extra=1", "seed=1"], ["+extra=2", "seed=1"]],
    [["seed=1", "seed=2"], ["seed=3", "seed=2"]],
    [["hydra.job.name=a", "seed=1"], ["hydra.job.name=b", "seed=1"]],
])
def test_what_it_must_not_copy_for_is_composed_by_hydra(loader, jobs):
    composer, copies = check_jobs(loader, master(loader), jobs)
    assert copies == 0


def test_a_value_its_schema_refuses_gets_hydras_error(loader):
    m = master(loader, "experiment=benchmark")
    composer = Composer(Context(loader), m)
    composer.compose(["experiment=benchmark", "seed=1"])
    with pytest.raises(Exception) as ours:
        composer.compose(["experiment=benchmark", "seed=abc"])
    with pytest.raises(Exception) as theirs:
        loader.load_sweep_config(m, ["experiment=benchmark", "seed=abc"])
    assert str(ours.value) == str(theirs.value) and "seed" in str(theirs.value)


def test_a_copy_that_differs_from_hydras_turns_copying_off(loader, caplog):
    m = master(loader, "experiment=benchmark")
    composer = Composer(Context(loader), m)
    composer.compose(["experiment=benchmark", "seed=1"])
    (_, template), = composer.templates.values()
    template.metrics.stopped_speed = 0.5  # as if Hydra composed the second job otherwise
    with caplog.at_level(logging.WARNING):
        second = composer.compose(["experiment=benchmark", "seed=2"])
    assert second.metrics.stopped_speed != 0.5 and not composer.reuse and "differs" in caplog.text
    assert composer.compose(["experiment=benchmark", "seed=3"]).metrics.stopped_speed != 0.5
