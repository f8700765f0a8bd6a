"""The fast paths give the same bits as the plain vectorised maths, and the
timing scenes of research.bench.scenes are well formed. No timing is asserted
here (timings are read from ``python -m research.bench``)."""

from dataclasses import replace

import numpy as np
import pytest

from research.bench import scenes as ps
from research.maths import vo_numpy as vo
from research.config import GainsConfig
from research.planners import apf, build_planner
from tests.conftest import compose_run

# --------------------------------------------------------------------------
# fast paths against the plain maths
# --------------------------------------------------------------------------


def gains_variants():
    yield GainsConfig()
    yield GainsConfig(attraction="eq13", d_goal=2.0, eta=2.5, repulsion_length=0.7, velocity_gain=3.0)
    yield GainsConfig(repulsion_cutoff=1.5, velocity_gain=0.3)
    yield GainsConfig(velocity_mode="unit")
    yield GainsConfig(xi=0.7, eta=0.3, d_max=3.0)  # APF's d_max reaches most discs


@pytest.mark.parametrize("forces", [apf.iapf_forces, apf.apf_forces], ids=["iapf", "apf"])
@pytest.mark.parametrize("gains", list(gains_variants()))
def test_field_step_has_the_bits_of_the_vectorised_forces(gains, forces):
    rng = np.random.default_rng(3)
    for trial in range(60):
        n = int(rng.integers(0, 40))
        obs, _ = ps.scene(n, moving=bool(trial % 2), seed=trial)
        groups = np.sort(rng.integers(0, max(n // 3, 1), n)) if trial % 3 == 0 else np.arange(n)
        position = rng.uniform(-3.0, 3.0, 2)
        if trial % 7 == 0 and n:  # on an obstacle centre: the zero-offset fallback
            position = obs.obstacle_centers[0].copy()
        goal = position.copy() if trial % 11 == 0 else obs.goal  # at the goal: zero attraction
        obs = replace(obs, position=position, goal=goal, obstacle_groups=groups)
        if trial % 13 == 5 and n:  # inside a disc: eq. 12's distance clamp
            obs = replace(obs, position=obs.obstacle_centers[0] + 0.5 * obs.obstacle_radii[0])
        att, rep = forces(
            obs.position[None, :], obs.goal, obs.obstacle_centers, obs.obstacle_radii, obs.radius, gains, groups
        )
        command, got = apf.field_step(obs, gains, forces)
        np.testing.assert_array_equal(got.attractive, att[0])
        np.testing.assert_array_equal(got.repulsive, rep[0])
        np.testing.assert_array_equal(command, apf.force_to_velocity(att[0] + rep[0], obs.max_speed, gains))


@pytest.mark.parametrize("horizon", [np.inf, 2.0])
@pytest.mark.parametrize("moving", [False, True])
def test_rav_samples_equal_brute_force_membership(moving, horizon):
    """rav_samples tests only the cones near the samples: the same samples survive."""
    for seed in range(6):
        obs, _ = ps.scene(300, moving=moving, seed=seed)
        cones = vo.velocity_obstacles(
            obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities,
            horizon=horizon, margin=0.02,
        )
        v = np.random.default_rng(seed).uniform(-0.5, 0.5, 2)
        samples = vo.reachable_velocity_samples(v, obs.max_speed, 1.0, 0.05 * (1 + seed))
        hits = vo.in_velocity_obstacles(samples, cones).any(axis=1)
        np.testing.assert_array_equal(vo.rav_samples(samples, cones), samples[~hits])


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


@pytest.mark.parametrize("seed", range(8))
def test_mv_and_tg_choose_the_same_with_and_without_the_uncovered_cell_pair_filter(seed, monkeypatch):
    """The quadtree only skips curve pairs whose vertices are certainly in a
    cone: forcing it on every decision changes no choice."""
    rng = np.random.default_rng(seed)
    obs, _ = ps.scene([60, 150, 300, 600][seed % 4], moving=seed % 3 != 0, seed=seed)
    position = rng.uniform(-0.5, 0.5, 2)
    v = rng.uniform(-0.35, 0.35, 2)
    cones = vo.velocity_obstacles(
        position, obs.radius, obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities,
        horizon=[np.inf, 3.0][seed % 2], margin=0.02,
    )
    args = (position, obs.goal, v, 0.5, 1.0, [0.05, 0.3, 1.0][seed % 3], cones)
    choices = []
    for threshold in (0, 10**12):
        monkeypatch.setattr(vo, "_GRID_MIN_PAIRS", threshold)
        mv = vo.max_velocity(*args, half_angle=1.047, accept_stop=bool(seed % 2))
        tg = vo.to_goal(*args)
        choices.append((mv.velocity, mv.fallback, mv.half_angle_used, tg.velocity, tg.fallback))
    (a, b) = choices
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[3], b[3])
    assert a[1:3] == b[1:3] and a[4] == b[4]
