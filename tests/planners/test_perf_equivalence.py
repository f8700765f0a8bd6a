"""The timing scenes of research.bench.scenes are well formed, and a planner
can be stepped in the mode asked for. No timing is asserted here (timings
are read from ``python -m research.bench``)."""


import numpy as np
import pytest

from research.bench import scenes as ps
from research.planners import build_planner
from tests.conftest import compose_run

# --------------------------------------------------------------------------
# perf_scenes
# --------------------------------------------------------------------------


@pytest.mark.parametrize("n", [0, 2, 10, 100, 1000])
@pytest.mark.parametrize("moving", [False, True])
def test_scene_is_seeded_non_overlapping_and_clear_of_robot_and_goal(n, moving):
    obs, rng = ps.scene(n, moving, seed=4)
    again, _ = ps.scene(n, moving, seed=4)
    np.testing.assert_array_equal(obs.obstacle_centers, again.obstacle_centers)
    assert isinstance(rng, np.random.Generator)
    c, r = obs.obstacle_centers, obs.obstacle_radii
    assert c.shape == (n, 2) and r.shape == (n,) and obs.obstacle_velocities.shape == (n, 2)
    assert np.all((r >= 0.1) & (r <= 0.3))
    speeds = np.hypot(*obs.obstacle_velocities.T)
    assert np.all(speeds <= 0.4) and (np.any(speeds > 0.0) == (moving and n > 0))
    if n >= 2:
        gap = np.hypot(*(c[:, None] - c[None]).transpose(2, 0, 1)) - r[:, None] - r[None]
        assert gap[~np.eye(n, dtype=bool)].min() > 0.0
    if n:
        assert (np.hypot(*c.T) - r - obs.radius).min() >= ps.CLEAR
        assert (np.hypot(*(c - obs.goal).T) - r).min() >= ps.CLEAR
        lo, hi = obs.bounds[:2], obs.bounds[2:]
        assert np.all(c - r[:, None] >= lo) and np.all(c + r[:, None] <= hi)
    assert np.hypot(*obs.velocity) < obs.max_speed and np.hypot(*obs.goal) > 1.0


def test_density_stays_moderate_as_n_grows():
    covered = []
    for n in (100, 1000, 10000):
        obs, _ = ps.scene(n, False, 0)
        area = np.prod(obs.bounds[2:] - obs.bounds[:2])
        covered.append(np.sum(np.pi * obs.obstacle_radii**2) / area)
    assert all(0.05 < f < 0.15 for f in covered), covered


@pytest.mark.parametrize("name,mode", [("iapf", None), ("vo_mv", None), ("iapf_sa", None), ("iapf_mvvo", "mvvo")])
def test_planner_state_steps_in_the_asked_mode_and_time_step_returns_one_time_per_call(name, mode):
    _, cfg = compose_run([f"planner={name}"])
    planner = build_planner(cfg.planner, cfg.gains)
    obs, rng = ps.scene(50, True, 0)
    state = ps.planner_state(planner, obs, rng, mode)
    _, _, diag = planner.step(obs, state)
    assert diag.mode == (mode or planner.modes[0])
    us = ps.time_step(planner, obs, state, repeats=3, warmup=1)
    assert us.shape == (3,) and np.all(us > 0.0)


def test_planner_state_refuses_a_mode_the_planner_lacks():
    _, cfg = compose_run(["planner=iapf"])
    planner = build_planner(cfg.planner, cfg.gains)
    obs, rng = ps.scene(5, False, 0)
    with pytest.raises(ValueError, match="mode"):
        ps.planner_state(planner, obs, rng, "mvvo")
