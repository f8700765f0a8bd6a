"""A sweep job's config composed once per set of group choices
(research/sweep/compose.py) is the config Hydra composes: compared key for
key, with the struct and read-only flags, on every kind of override; bad
overrides fail as Hydra fails; an edited config file is read again."""

import os
import shutil
import time

import pytest
from hydra import initialize_config_dir
from hydra._internal.config_loader_impl import ConfigLoaderImpl
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import ConfigCompositionException, MissingConfigException
from hydra.types import RunMode
from omegaconf import OmegaConf

import research.run  # noqa: F401  registers the schemas, installs the sweep helpers
from research.sweep import compose as sweep_compose
from tests.conftest import ROOT

HYDRA = sweep_compose._HYDRA_LOAD_SWEEP_CONFIG
MASTER_OVERRIDES = ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "hydra.sweep.dir=sweep_dir"]

JOBS = [
    ["planner=iapf", "seed=3", "family=random_clutter"],
    ["planner=iapf", "seed=4", "family=random_clutter"],  # the same groups: the merge is reused
    ["planner=iapf_mvvo", "seed=4", "family=random_clutter", "log.enabled=false"],
    ["experiment=benchmark", "planner=orca", "seed=1", "family=crowd"],  # a group that sets other groups
    ["scenario=u_trap", "gains.xi=2.0", "+extra_key=1", "sim.dt=0.05"],  # + adds a key
    ["planner=iapf_mvvo", "gains=iapf_mvvo_tuned", "planner.vo.backend=numpy"],
    ["scenario=two_static", "scenario.obstacles=[{center:[1,2],radius:0.5}]"],  # a list value
    ["planner=vo_mv", "planner.vo={horizon:3.0}"],  # a dict value is a plain override
    ["~family", "scenario=oscillation"],  # deleting a group choice
    [],
]


def plain(cfg):
    return OmegaConf.to_container(cfg, resolve=False)


def flags(cfg):
    return OmegaConf.is_struct(cfg), OmegaConf.is_readonly(cfg), OmegaConf.is_readonly(cfg.hydra)


@pytest.fixture
def loader(tmp_path):
    conf = tmp_path / "conf"
    shutil.copytree(ROOT / "conf", conf)
    GlobalHydra.instance().clear()
    with initialize_config_dir(version_base="1.3", config_dir=str(conf)):
        loader = GlobalHydra.instance().config_loader()
        master = loader.load_configuration("config", MASTER_OVERRIDES, RunMode.MULTIRUN)
        yield loader, master, conf


@pytest.mark.parametrize("job", JOBS, ids=[" ".join(j) or "no overrides" for j in JOBS])
def test_a_job_config_is_hydras(loader, job):
    loader, master, _ = loader
    for _ in range(2):  # composed, then taken from the merge kept
        ours = sweep_compose.load_sweep_config(loader, master, job)
        theirs = HYDRA(loader, master, job)
        assert plain(ours) == plain(theirs)
        assert flags(ours) == flags(theirs)
        assert ours.hydra.overrides.task == job
        assert ours.hydra.job.override_dirname == theirs.hydra.job.override_dirname


def test_jobs_do_not_share_state(loader):
    loader, master, _ = loader
    a = sweep_compose.load_sweep_config(loader, master, ["planner=iapf", "seed=1"])
    a.seed = 99
    a.gains.xi = 7.0
    b = sweep_compose.load_sweep_config(loader, master, ["planner=iapf", "seed=2"])
    assert b.seed == 2 and b.gains.xi == HYDRA(loader, master, ["planner=iapf"]).gains.xi


def test_the_merge_is_reused_for_jobs_that_differ_only_in_plain_values(loader, monkeypatch):
    loader, master, _ = loader
    merges = []
    real = sweep_compose._merge
    monkeypatch.setattr(sweep_compose, "_merge", lambda *a: merges.append(a[2]) or real(*a))
    sweep_compose._MERGED.clear()
    for seed in range(5):
        for planner in ("iapf", "vo_mv"):
            sweep_compose.load_sweep_config(loader, master, [f"planner={planner}", f"seed={seed}"])
    assert merges == [["hydra/launcher=joblib", "planner=iapf"], ["hydra/launcher=joblib", "planner=vo_mv"]]


def test_a_merge_made_in_one_process_serves_another(loader, monkeypatch):
    """What the launcher sends a worker: the merge of a job's groups, made by
    the sweeper's check in the launching process, taken by a worker that has
    not merged them (here: the kept merges cleared, and merging forbidden)."""
    loader, master, _ = loader
    sweep_compose._MERGED.clear()
    job = ["planner=iapf_mvvo", "seed=4", "family=random_clutter"]
    assert sweep_compose.shareable(loader, master, job) is None  # nothing merged yet
    expected = sweep_compose.load_sweep_config(loader, master, job)
    shared = sweep_compose.shareable(loader, master, ["planner=iapf_mvvo", "seed=7", "family=random_clutter"])
    assert shared is not None and isinstance(shared[2], bytes)
    assert sweep_compose.shareable(loader, master, ["planner=iapf", "seed=7"]) is None  # other groups
    assert sweep_compose.shareable(loader, master, ["seed=1,2"]) is None  # sweep syntax: Hydra's

    sweep_compose._MERGED.clear()  # a worker that has merged nothing
    monkeypatch.setattr(sweep_compose, "_merge", lambda *a: pytest.fail("merged again"))
    sweep_compose.adopt(shared)
    ours = sweep_compose.load_sweep_config(loader, master, job)
    assert plain(ours) == plain(expected) == plain(HYDRA(loader, master, job))
    assert flags(ours) == flags(expected)
    kept = sweep_compose._MERGED[shared[0]]
    sweep_compose.adopt(shared)  # a second copy does not replace the kept merge
    assert sweep_compose._MERGED[shared[0]] is kept


def test_a_shared_merge_of_other_files_is_not_used(loader):
    """A merge made before a config file changed (its stamp differs from
    the files' now) is merged again where the job runs."""
    loader, master, conf = loader
    job = ["planner=iapf", "seed=0"]
    sweep_compose._MERGED.clear()
    sweep_compose.load_sweep_config(loader, master, job)
    shared = sweep_compose.shareable(loader, master, job)
    path = conf / "gains" / "iapf.yaml"
    path.write_text("".join("xi: 0.321\n" if line.startswith("xi:") else line for line in path.read_text().splitlines(True)))
    stamp = time.time_ns() + 10**9
    os.utime(path, ns=(stamp, stamp))
    sweep_compose._MERGED.clear()
    sweep_compose.adopt(shared)
    assert sweep_compose.load_sweep_config(loader, master, job).gains.xi == 0.321


def test_an_edited_config_file_is_read_again(loader):
    loader, master, conf = loader
    job = ["planner=iapf", "seed=0"]
    before = sweep_compose.load_sweep_config(loader, master, job).gains.xi
    path = conf / "gains" / "iapf.yaml"
    text = path.read_text()
    assert "\nxi:" in text
    path.write_text("".join("xi: 0.123\n" if line.startswith("xi:") else line for line in text.splitlines(True)))
    stamp = time.time_ns() + 10**9  # a newer modification time, whatever the file system's resolution
    os.utime(path, ns=(stamp, stamp))
    after = sweep_compose.load_sweep_config(loader, master, job)
    assert before != 0.123 and after.gains.xi == 0.123 == HYDRA(loader, master, job).gains.xi


@pytest.mark.parametrize("job, error, words", [
    (["planner=no_such_planner"], MissingConfigException, "no_such_planner"),
    (["no_such_key=1"], ConfigCompositionException, "no_such_key"),
    (["planner.vo.no_such_field=1"], ConfigCompositionException, "no_such_field"),
    (["+planner.vo.horizon=1.0"], ConfigCompositionException, "already"),
])
def test_bad_overrides_fail_as_in_hydra(loader, job, error, words):
    loader, master, _ = loader
    with pytest.raises(error) as theirs:
        HYDRA(loader, master, job)
    with pytest.raises(error) as ours:
        sweep_compose.load_sweep_config(loader, master, job)
    assert words in str(ours.value) or words in str(ours.value.__cause__)
    assert str(ours.value) == str(theirs.value)


def test_sweep_syntax_is_left_to_hydra(loader):
    loader, master, _ = loader
    with pytest.raises(ConfigCompositionException) as ours:
        sweep_compose.load_sweep_config(loader, master, ["seed=1,2"])
    with pytest.raises(ConfigCompositionException) as theirs:
        HYDRA(loader, master, ["seed=1,2"])
    assert str(ours.value) == str(theirs.value)


def test_install_and_the_switch_back(monkeypatch):
    sweep_compose.install()
    assert ConfigLoaderImpl.load_sweep_config is sweep_compose.load_sweep_config
    monkeypatch.setenv("RESEARCH_SWEEP_COMPOSE", "hydra")
    sweep_compose.install()
    assert ConfigLoaderImpl.load_sweep_config is HYDRA
    monkeypatch.delenv("RESEARCH_SWEEP_COMPOSE")
    sweep_compose.install()
    assert ConfigLoaderImpl.load_sweep_config is sweep_compose.load_sweep_config


def test_a_users_config_directory_on_the_search_path(loader, tmp_path):
    loader, master, _ = loader
    own = tmp_path / "own"
    (own / "scenario").mkdir(parents=True)
    text = (ROOT / "conf" / "scenario" / "two_static.yaml").read_text()
    (own / "scenario" / "my_scene.yaml").write_text(text)
    job = [f"hydra.searchpath=[file://{own}]", "scenario=my_scene", "seed=2"]
    for _ in range(2):
        ours = sweep_compose.load_sweep_config(loader, master, job)
        assert plain(ours) == plain(HYDRA(loader, master, job))
    assert ours.hydra.runtime.choices.scenario == "my_scene"
