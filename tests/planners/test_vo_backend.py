"""planner.vo.backend and planner.backend: the compiled MV decision and the
compiled IAPF field drive the same episodes as the numpy reference, the
velocity-space picture is drawn only when read, and the backend is chosen,
checked and resolved as the configs say. (tests/test_vo_compiled.py checks
the compiled decisions and forces one by one.)"""

import subprocess
import sys

import numpy as np
import pytest

from research.bench import scenes as ps
from research.maths import vo_numpy as vo
from research.config import ConfigError, GainsConfig, VOConfig
from research.planners import build_planner
from research.planners import backend as backends
from research.planners import velocity_obstacle as vop
from research.planners.apf import IAPF
from research.planners.base import VODiagnostics
from research.planners.iapf_mvvo import IAPFMVVO
from research.planners.vo import VOPlanner, choose_velocity, compiled_backend
from research.world.scenario import build_scenario
from research.episode.simulate import simulate
from tests.conftest import ROOT, Frames, compose_run


def episode(scenario, planner, backend):
    key = "planner.backend" if planner == "iapf" else "planner.vo.backend"
    _, cfg = compose_run([f"scenario={scenario}", f"planner={planner}", f"{key}={backend}"])
    sink = Frames()
    ep = simulate(build_scenario(cfg.scenario), build_planner(cfg.planner, cfg.gains), cfg.sim,
                  np.random.default_rng(0), sink=sink)
    decisions = [(f.step, f.diagnostics.vo.fallback, f.diagnostics.vo.half_angle, f.diagnostics.vo.chosen)
                 for f in sink.frames if f.diagnostics is not None and f.diagnostics.vo is not None]
    return ep, decisions


@pytest.mark.parametrize("planner", ["vo_mv", "vo_tg", "iapf_mvvo"])
@pytest.mark.parametrize("scenario", ["two_static", "static_and_moving"])
def test_numba_backend_drives_the_episode_of_the_numpy_reference(scenario, planner):
    pytest.importorskip("numba")
    ref, ref_decisions = episode(scenario, planner, "numpy")
    fast, fast_decisions = episode(scenario, planner, "numba")
    assert fast.outcome == ref.outcome and fast.steps == ref.steps
    np.testing.assert_allclose(fast.positions, ref.positions, rtol=0.0, atol=1e-9)
    np.testing.assert_array_equal(fast.mode_index, ref.mode_index)
    assert fast.events == ref.events  # the same mode switches, at the same steps, for the same reasons
    assert [d[:3] for d in fast_decisions] == [d[:3] for d in ref_decisions]  # fallbacks and wedges
    assert len(ref_decisions) > 20
    for (*_, a), (*_, b) in zip(fast_decisions, ref_decisions):
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("scenario", ["two_static", "static_and_moving", "local_minimum"])
def test_numba_backend_drives_the_iapf_episode_of_the_numpy_reference(scenario):
    pytest.importorskip("numba")
    ref, _ = episode(scenario, "iapf", "numpy")
    fast, _ = episode(scenario, "iapf", "numba")
    assert fast.outcome == ref.outcome and fast.steps == ref.steps > 100
    np.testing.assert_allclose(fast.positions, ref.positions, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(fast.velocities, ref.velocities, rtol=0.0, atol=1e-9)


def eager_picture(obs, cfg):
    """The picture as choose_velocity drew it on every step before it was lazy."""
    cones = vop.observation_cones(obs, cfg)
    samples = vo.reachable_velocity_samples(
        obs.velocity, obs.max_speed, obs.max_accel, obs.dt, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds
    )
    edges = cones.edge_directions()
    return cones.apex, edges[:, 0], edges[:, 1], vo.rav_samples(samples, cones)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("strategy", ["tg", "mv"])
def test_picture_is_drawn_once_when_read_and_equals_the_eager_one(monkeypatch, strategy, backend):
    if backend == "numba":
        pytest.importorskip("numba")
    calls = []
    draw = vop.velocity_picture

    def counted(*args):
        calls.append(args)
        return draw(*args)

    monkeypatch.setattr(vop, "velocity_picture", counted)
    cfg = VOConfig(backend=backend, horizon=3.0)
    obs, _ = ps.scene(40, moving=True, seed=5)
    _, diag = choose_velocity(obs, cfg, strategy)
    assert calls == []  # deciding draws nothing
    apex, left, right, rav = eager_picture(obs, cfg)
    # the numpy backend draws it exactly as before; the compiled one
    # (research.maths.velocity_obstacles.picture, another libm's cos/sin) to rounding
    atol = 0.0 if backend == "numpy" else 1e-12
    for got, want in ((diag.rav, rav), (diag.apex, apex), (diag.left, left), (diag.right, right)):
        assert got.shape == want.shape
        np.testing.assert_allclose(got, want, rtol=0.0, atol=atol)
    assert len(calls) == 1 and len(rav) > 0 and len(apex) == 40


def test_picture_callable_runs_only_on_first_read():
    calls = []
    arrays = (np.zeros((1, 2)), np.ones((1, 2)), -np.ones((1, 2)), np.full((3, 2), 0.1))

    def picture():
        calls.append(1)
        return arrays

    diag = VODiagnostics(picture, goal_angle=0.5, half_angle=1.0, chosen=np.array([0.1, 0.0]), fallback="none")
    assert diag.fallback == "none" and diag.goal_angle == 0.5 and calls == []
    assert diag.rav is arrays[3] and diag.apex is arrays[0] and diag.left is arrays[1] and diag.right is arrays[2]
    assert len(calls) == 1
    eager = VODiagnostics.of(*arrays, goal_angle=0.5, half_angle=1.0, chosen=np.array([0.1, 0.0]), fallback="none")
    assert all(x is y for x, y in zip((eager.apex, eager.left, eager.right, eager.rav), arrays))


@pytest.mark.parametrize("planner", ["vo_mv", "vo_tg", "iapf_mvvo"])
def test_an_unknown_backend_is_a_config_error_naming_the_field(planner):
    with pytest.raises(ConfigError, match=r"planner\.vo\.backend.*auto, numba, numpy.*'bogus'"):
        compose_run([f"planner={planner}", "planner.vo.backend=bogus"])


def test_an_unknown_iapf_backend_is_a_config_error_naming_the_field():
    with pytest.raises(ConfigError, match=r"planner\.backend.*auto, numba, numpy.*'bogus'"):
        compose_run(["planner=iapf", "planner.backend=bogus"])
    with pytest.raises(ConfigError, match=r"planner\.backend.*'bogus'"):
        IAPF(GainsConfig(), "bogus")


def test_planners_built_by_hand_check_the_backend_too():
    with pytest.raises(ConfigError, match=r"planner\.vo\.backend"):
        VOPlanner(VOConfig(backend="bogus"), "mv")
    _, cfg = compose_run(["planner=iapf_mvvo"])
    with pytest.raises(ConfigError, match=r"planner\.vo\.backend"):
        IAPFMVVO(cfg.gains, cfg.planner.stuck, VOConfig(backend="bogus"), cfg.planner.hybrid)


def test_auto_is_the_compiled_module_when_numba_imports():
    pytest.importorskip("numba")
    from research.maths import velocity_obstacles as vo_compiled

    assert compiled_backend(VOConfig(backend="auto")) is vo_compiled
    assert compiled_backend(VOConfig(backend="numba")) is vo_compiled
    assert compiled_backend(VOConfig(backend="numpy")) is None
    for backend, module in (("auto", "research.maths.fields_kernel"), ("numba", "research.maths.fields_kernel"),
                            ("numpy", "research.maths.potential_fields")):
        assert IAPF(GainsConfig(), backend)._field_step.__module__ == module


def test_without_numba_auto_falls_back_to_numpy_and_numba_says_how_to_install_it(monkeypatch):
    monkeypatch.setattr(backends, "numba_installed", lambda: False)
    assert compiled_backend(VOConfig(backend="auto")) is None
    assert IAPF(GainsConfig(), "auto")._field_step.__module__ == "research.maths.potential_fields"
    with pytest.raises(ConfigError, match=r"planner\.backend 'numba'.*pip install numba.*planner\.backend=numpy"):
        IAPF(GainsConfig(), "numba")
    with pytest.raises(ConfigError, match="pip install numba"):
        compiled_backend(VOConfig(backend="numba"))
    with pytest.raises(ConfigError, match="pip install numba"):
        VOPlanner(VOConfig(backend="numba"), "mv")
    obs, _ = ps.scene(10, moving=True, seed=1)
    v, diag = choose_velocity(obs, VOConfig(backend="auto"), "mv")  # runs on the reference
    ref = vo.max_velocity(
        obs.position, obs.goal, obs.velocity, obs.max_speed, obs.max_accel, obs.dt, vop.observation_cones(obs, VOConfig()),
        half_angle=VOConfig.half_angle, widen_step=VOConfig.widen_step, accept_stop=VOConfig.accept_stop,
        n_headings=VOConfig.n_headings, n_speeds=VOConfig.n_speeds,
    )
    np.testing.assert_array_equal(v, ref.velocity)
    assert diag.fallback == ref.fallback


def test_planners_without_compiled_code_never_import_numba():
    """apf runs, and iapf and vo_tg runs on the numpy backend, leave numba
    unimported."""
    script = """
import sys
import numpy as np
from research.planners import build_planner
from research.world.scenario import build_scenario
from research.episode.simulate import simulate
from tests.conftest import compose_run
for planner in ("apf", "iapf", "vo_tg"):
    extra = {"iapf": ["planner.backend=numpy"], "vo_tg": ["planner.vo.backend=numpy"]}.get(planner, [])
    _, cfg = compose_run(["scenario=two_static", f"planner={planner}", "scenario.max_time=2.0", *extra])
    simulate(build_scenario(cfg.scenario), build_planner(cfg.planner, cfg.gains), cfg.sim, np.random.default_rng(0))
assert "numba" not in sys.modules and "research.maths.velocity_obstacles" not in sys.modules, "numba was imported"
"""
    proc = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_the_sweep_warm_up_loads_everything_a_logged_mvvo_or_iapf_run_calls():
    """research.run.warm_up (each sweep worker runs it as it starts) leaves
    nothing for a logged IAPF-MVVO or iapf run to load or compile: no
    compiled function gets a new signature in the runs, and rerun is
    imported."""
    pytest.importorskip("numba")
    script = """
import sys, tempfile
from pathlib import Path
from numba.core.registry import CPUDispatcher
from research import run as r
r.warm_up()
assert "rerun" in sys.modules
from research.maths import fields_kernel as apf_compiled
from research.maths import velocity_obstacles as vo_compiled
dispatchers = {f"{m.__name__}.{k}": d for m in (apf_compiled, vo_compiled) for k, d in vars(m).items()
               if isinstance(d, CPUDispatcher)}
before = {k: len(d.signatures) for k, d in dispatchers.items()}
from tests.conftest import compose_run
_, cfg = compose_run(["scenario=two_static", "planner=iapf_mvvo"])
m = r.run(cfg, Path(tempfile.mkdtemp()), "warm-up test")
assert m["mode_switches"] >= 1, m  # the run reached MVVO mode
_, cfg = compose_run(["scenario=two_static", "planner=iapf"])  # the iapf planner's compiled field
r.run(cfg, Path(tempfile.mkdtemp()), "warm-up test")
after = {k: len(d.signatures) for k, d in dispatchers.items()}
new = {k: (before[k], after[k]) for k in before if after[k] != before[k]}
assert not new, new
print("entry points warmed:", sum(1 for v in before.values() if v))
"""
    proc = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert int(proc.stdout.split("entry points warmed:")[1]) >= 4
