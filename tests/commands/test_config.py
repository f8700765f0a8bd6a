"""Every config file composes; the schemas reject bad YAML; users' own scenarios work."""

import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf.errors import ConfigKeyError, ValidationError
from hydra.errors import ConfigCompositionException

from research.config import IAPFMVVOPlannerConfig, RunConfig
from research.planners import REGISTRY, build_planner
from research.world.scenario import build_scenario
from tests.conftest import CONF, ROOT, compose_run

SCENARIOS = sorted(p.stem for p in (CONF / "scenario").glob("*.yaml"))
PLANNERS = sorted(p.stem for p in (CONF / "planner").glob("*.yaml"))
EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))


def test_every_registered_planner_has_planner_and_gains_files():
    assert set(PLANNERS) == set(REGISTRY)
    # one gains file per planner, plus named variants (iapf_mvvo_tuned)
    assert set(REGISTRY) <= set(p.stem for p in (CONF / "gains").glob("*.yaml"))


def test_the_tuned_gains_file_overrides_the_iapf_gains():
    _, default = compose_run(["planner=iapf_mvvo"])
    _, tuned = compose_run(["planner=iapf_mvvo", "gains=iapf_mvvo_tuned"])
    assert (default.gains.eta, default.gains.repulsion_length, default.gains.velocity_gain) == (1.0, 1.0, 1.0)
    assert tuned.gains.eta == pytest.approx(0.50009, abs=1e-5)
    assert tuned.gains.repulsion_length == pytest.approx(0.37009, abs=1e-5)
    assert tuned.gains.velocity_gain == pytest.approx(2.9675, abs=1e-4)
    assert tuned.gains.xi == default.gains.xi and tuned.gains.attraction == "eq14"


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("planner", PLANNERS)
def test_every_scenario_and_planner_composes_into_typed_objects(scenario, planner):
    _, cfg = compose_run([f"scenario={scenario}", f"planner={planner}"])
    assert isinstance(cfg, RunConfig)
    assert cfg.planner.name == planner
    build_scenario(cfg.scenario)
    build_planner(cfg.planner, cfg.gains)


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_every_experiment_composes(experiment):
    _, cfg = compose_run([f"experiment={experiment}"])
    build_scenario(cfg.scenario)


def test_default_run_is_the_paper_5_1_case_with_the_hybrid():
    _, cfg = compose_run()
    assert cfg.scenario.name == "two_static"
    assert isinstance(cfg.planner, IAPFMVVOPlannerConfig)


def test_wrong_key_is_rejected():
    with pytest.raises(ConfigCompositionException, match="bogus"):
        compose_run(["scenario.robot.bogus=1"])


def test_wrong_type_is_rejected():
    with pytest.raises(ConfigCompositionException, match="max_speed"):
        compose_run(["scenario.robot.max_speed=fast"])


def test_gains_follow_the_planner_and_can_be_overridden():
    _, apf = compose_run(["planner=apf"])
    _, hybrid = compose_run(["planner=iapf_mvvo", "gains.xi=0.25"])
    assert apf.gains.d_max == 1.0 and apf.gains.xi == 0.1
    assert hybrid.gains.xi == 0.25 and hybrid.gains.attraction == "eq14"


USER_SCENARIO = """\
name: my_room
robot: {start: [0.0, 0.0], radius: 0.2, max_speed: 0.5, max_accel: 1.0}
goal: {position: [2.0, 0.0], tolerance: 0.1}
obstacles:
  - {center: [1.0, 1.5], radius: 0.2}
walls:
  - {start: [0.0, -1.5], end: [2.0, -1.5], radius: 0.05}
max_time: 20.0
"""


def run_cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "research.run", *args], cwd=cwd, capture_output=True, text=True)


@pytest.mark.parametrize("how", ["config-dir", "searchpath"])
def test_user_scenario_from_outside_the_repo(tmp_path, how):
    user = tmp_path / "user_conf"
    (user / "scenario").mkdir(parents=True)
    (user / "scenario" / "my_room.yaml").write_text(USER_SCENARIO)
    out = tmp_path / "out"
    place = ["--config-dir", str(user)] if how == "config-dir" else [f"hydra.searchpath=[file://{user}]"]
    res = run_cli(*place, "scenario=my_room", "planner=iapf", f"output_dir={out}", "log.enabled=false")
    assert res.returncode == 0, res.stderr
    assert "my_room" in res.stdout and "reached" in res.stdout
    assert (out / "metrics.json").exists()


def test_user_scenario_with_a_wrong_key_is_rejected_by_the_schema(tmp_path):
    user = tmp_path / "user_conf"
    (user / "scenario").mkdir(parents=True)
    (user / "scenario" / "bad.yaml").write_text(USER_SCENARIO.replace("max_time", "max_tme"))
    res = run_cli("--config-dir", str(user), "scenario=bad", f"output_dir={tmp_path}", "log.enabled=false")
    assert res.returncode != 0
    assert "max_tme" in res.stderr
    assert not (tmp_path / "metrics.json").exists()


FAMILY_FILES = sorted(p.stem for p in (CONF / "family").glob("*.yaml"))


@pytest.mark.parametrize("family", FAMILY_FILES)
def test_every_family_file_composes_and_generates(family):
    from research.world.families import FAMILIES, generate

    assert family in FAMILIES
    _, cfg = compose_run([f"family={family}", "seed=1"])
    assert cfg.family.name == family
    assert build_scenario(generate(cfg.family, cfg.seed)).name == f"{family}_1"


def test_a_wrong_family_key_is_rejected():
    with pytest.raises(ConfigCompositionException, match="n_obstacle"):
        compose_run(["family=crowd", "family.n_obstacle=3"])


def test_to_yaml_writes_what_omegaconf_writes():
    """research.config.to_yaml (the scenario written into every log) is
    OmegaConf's text, on every scenario of conf/, on every family's draws,
    and on values OmegaConf converts (an int in a float field, None for an
    Optional)."""
    from omegaconf import OmegaConf

    from research.config import FamilyConfig, ObstacleConfig, ScenarioConfig, to_yaml
    from research.world.families import FAMILIES, generate

    scenarios = [compose_run([f"scenario={p.stem}"])[1].scenario for p in sorted((CONF / "scenario").glob("*.yaml"))]
    scenarios += [generate(FamilyConfig(name=f), seed) for f in FAMILIES for seed in range(3)]
    odd = compose_run([])[1].scenario
    odd.max_time = 60
    odd.bounds = None
    odd.obstacles = [ObstacleConfig(center=[1, 2.5], radius=1, velocity=[0, 0])]
    scenarios.append(odd)
    assert len(scenarios) > 20
    for sc in scenarios:
        assert isinstance(sc, ScenarioConfig)
        assert to_yaml(sc) == OmegaConf.to_yaml(OmegaConf.structured(sc))
    assert "max_time: 60.0\n" in to_yaml(odd) and "radius: 1.0\n" in to_yaml(odd)


@pytest.mark.parametrize("overrides, scene", [([], "two_static"), (["family=crowd"], "crowd"),
                                               (["scenario=u_trap", "planner=orca"], "u_trap")])
def test_run_directories_are_named_after_the_scene_that_runs(overrides, scene):
    """A family draws its own scene: its run directories carry the family's
    name, not the default scenario's (which does not run)."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf, open_dict

    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        cfg = compose(config_name="config", overrides=overrides, return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.job.num = 7
    planner = OmegaConf.select(cfg, "planner.name")
    assert OmegaConf.select(cfg, "hydra.run.dir").endswith(f"_{scene}_{planner}_s0")
    assert OmegaConf.select(cfg, "hydra.sweep.subdir") == f"7_{scene}_{planner}_s0"
