"""The VO planners' glue (research.planners.vo): the velocity-space picture
is drawn only when read, from the one VO module; a strategy or config key
that does not exist is refused; the sweep warm-up leaves nothing to compile.
(tests/maths/test_velocity_obstacles.py checks the VO maths against its
oracles.)"""

import subprocess
import sys

import numpy as np
import pytest

from research.bench import scenes as ps
from research.config import VOConfig
from research.maths import velocity_obstacles as vo
from research.planners import vo as vop
from research.planners.base import VODiagnostics
from research.planners.vo import VOPlanner, choose_velocity
from tests.conftest import ROOT, compose_run


@pytest.mark.parametrize("strategy", ["tg", "mv"])
def test_picture_is_drawn_once_when_read_from_the_cones_and_rav(monkeypatch, strategy):
    calls = []
    draw = vop.velocity_picture

    def counted(*args):
        calls.append(args)
        return draw(*args)

    monkeypatch.setattr(vop, "velocity_picture", counted)
    cfg = VOConfig(horizon=3.0)
    obs, _ = ps.scene(40, moving=True, seed=5)
    velocity, diag = choose_velocity(obs, cfg, strategy)
    assert calls == []  # deciding draws nothing
    apex, left, right = vo.cone_edges(obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                                      obs.obstacle_velocities, cfg.margin)
    samples = vo.reachable_velocity_samples(obs.velocity, obs.max_speed, obs.max_accel, obs.dt,
                                            n_headings=cfg.n_headings, n_speeds=cfg.n_speeds)
    free = [not vo.in_union(v, obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                            obs.obstacle_velocities, cfg.margin, cfg.horizon) for v in samples]
    for got, want in ((diag.apex, apex), (diag.left, left), (diag.right, right), (diag.rav, samples[free])):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(diag.chosen, velocity)
    assert len(calls) == 1 and len(diag.rav) > 0 and len(diag.apex) == 40


def test_an_unknown_vo_strategy_is_refused():
    with pytest.raises(ValueError, match="'xx'"):
        VOPlanner(VOConfig(), "xx")
    obs, _ = ps.scene(3, moving=False, seed=0)
    with pytest.raises(ValueError, match="'xx'"):
        choose_velocity(obs, VOConfig(), "xx")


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
def test_the_vo_group_has_no_backend_key(planner):
    with pytest.raises(Exception, match="backend"):
        compose_run([f"planner={planner}", "planner.vo.backend=numpy"])


def test_the_sweep_warm_up_loads_everything_a_logged_mvvo_or_iapf_run_calls():
    """research.run.compile_kernels("iapf_mvvo") (the main command's) leaves
    nothing for its logged run to compile, and research.run.warm_up (each
    sweep worker runs it as it starts) nothing for iapf, TG or DWA runs: no
    compiled function gets a new signature in the runs, and rerun is
    imported."""
    pytest.importorskip("numba")
    script = """
import sys, tempfile
from pathlib import Path
from numba.core.registry import CPUDispatcher
from research import run as r
from research.maths import potential_fields, velocity_obstacles
dispatchers = {f"{m.__name__}.{k}": d for m in (potential_fields, velocity_obstacles) for k, d in vars(m).items()
               if isinstance(d, CPUDispatcher)}
# the main command's plan alone covers its logged run
r.compile_kernels("iapf_mvvo", True)
before = {k: len(d.signatures) for k, d in dispatchers.items()}
from tests.conftest import compose_run
_, cfg = compose_run(["scenario=two_static", "planner=iapf_mvvo"])
m = r.run(cfg, Path(tempfile.mkdtemp()), "warm-up test")
assert m["mode_switches"] >= 1, m  # the run reached MVVO mode
after = {k: len(d.signatures) for k, d in dispatchers.items()}
assert after == before, {k: (before[k], after[k]) for k in before if after[k] != before[k]}
r.warm_up()
assert "rerun" in sys.modules
before = {k: len(d.signatures) for k, d in dispatchers.items()}
for planner in ("iapf", "vo_tg", "dwa"):
    _, cfg = compose_run(["scenario=two_static", f"planner={planner}"])
    r.run(cfg, Path(tempfile.mkdtemp()), "warm-up test")
after = {k: len(d.signatures) for k, d in dispatchers.items()}
new = {k: (before[k], after[k]) for k in before if after[k] != before[k]}
assert not new, new
print("entry points warmed:", sum(1 for v in before.values() if v))
"""
    proc = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert int(proc.stdout.split("entry points warmed:")[1]) >= 4
