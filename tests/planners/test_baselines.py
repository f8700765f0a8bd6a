"""The two baselines, DWA and ORCA: hand-computed kernels, episodes on open
and two_static-like layouts, the limits, the optional extra and the CLI."""

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from tests import oracles as vo
from research.config import ConfigError, DWAConfig, ORCAConfig
from research.episode.metrics import episode_metrics
from research.planners import build_planner
from research.planners.base import Observation
from research.planners.baselines.dwa import DWA, braking_velocity, contact_times, dwa_choice, required_time, rollouts
from research.bench.scenes import scene
from research.planners.baselines.orca import (EXTRA_CANDIDATES, INSTALL_HINT, build_orca, convex_hull,
                                     preferred_velocity, static_polygons)
from research.world.scenario import build_scenario
from research.episode.simulate import simulate
from tests.conftest import ROOT, Frames, compose_run

BASELINES = ("dwa", "orca")


def episode(planner, overrides=(), sink=None):
    _, cfg = compose_run([f"planner={planner}", *overrides])
    sc = build_scenario(cfg.scenario)
    ep = simulate(sc, build_planner(cfg.planner, cfg.gains), cfg.sim, np.random.default_rng(0), sink=sink)
    return sc, cfg, ep


def obs_at(position, velocity, goal, centers=(), radii=(), velocities=(), *, radius=0.2, max_speed=0.5,
           max_accel=1.0, dt=0.05, tolerance=0.1) -> Observation:
    centers = np.asarray(centers, float).reshape(-1, 2)
    return Observation(
        time=0.0, dt=dt, position=np.asarray(position, float), velocity=np.asarray(velocity, float), radius=radius,
        max_speed=max_speed, max_accel=max_accel, goal=np.asarray(goal, float), goal_tolerance=tolerance,
        obstacle_centers=centers, obstacle_radii=np.asarray(radii, float).reshape(-1),
        obstacle_velocities=np.asarray(velocities, float).reshape(-1, 2),
        obstacle_groups=np.arange(centers.shape[0]), bounds=np.array([-10.0, -10.0, 10.0, 10.0]),
    )


# ---------------------------------------------------------------------------
# DWA kernels: hand-computed values, and agreement with the VO module
# ---------------------------------------------------------------------------


def test_contact_times_hand_computed():
    # robot at 0 relative to discs of combined radius 1: x0 = p - c
    rel = np.array([[-3.0, 0.0], [-3.0, 0.0], [-3.0, 2.0], [-0.5, 0.0], [-0.5, 0.0]])
    u = np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [2.0, 0.0]])
    t = contact_times(np.array([[1.0, 0.0]]), rel, u, np.ones(5))[0]
    # static disc 3 m ahead: surface at 2 m; coming at 1 m/s: closing at 2 m/s;
    # 2 m off the line: a miss; inside and moving deeper: 0; inside, disc leaving faster: never
    np.testing.assert_allclose(t, [2.0, 1.0, np.inf, 0.0, np.inf])


def test_rollout_clearance_hand_computed():
    rel = np.array([[-2.0, -1.5]])  # disc at (2, 1.5) seen from 0, combined radius 0.5
    _, clear = rollouts(np.array([[1.0, 0.0], [1.0, 0.0]]), rel, np.zeros((1, 2)), np.array([0.5]), np.array([5.0, 1.0]))
    # closest approach at t = 2 (1.5 - 0.5); cut at t = 1: |(1, -1.5)| - 0.5
    np.testing.assert_allclose(clear, [1.0, math.sqrt(1.0 + 2.25) - 0.5])


def test_required_time_is_the_braking_time_for_static_discs_and_the_rollout_for_moving_ones():
    # dt + |v| / (2a) = 0.05 + 0.5 / 2 = 0.3 s; moving: the rollout's 2 s; both cut at the goal (0.1 s)
    need = required_time(np.array([0.5, 0.5]), np.array([False, True]), np.array([2.0, 0.1]), 1.0, 0.05)
    np.testing.assert_allclose(need, [[0.3, 2.0], [0.1, 0.1]])
    np.testing.assert_allclose(braking_velocity(np.array([0.3, 0.4]), 1.0, 0.05), [0.27, 0.36])
    assert np.array_equal(braking_velocity(np.array([0.03, 0.0]), 1.0, 0.05), np.zeros(2))


def test_contact_times_agree_with_the_vo_module():
    rng = np.random.default_rng(1)
    samples = rng.uniform(-1.0, 1.0, (300, 2))
    centers, radii, vels = rng.uniform(-3, 3, (7, 2)), rng.uniform(0.1, 0.8, 7), rng.uniform(-0.5, 0.5, (7, 2))
    p = np.array([0.3, -0.2])
    cones = vo.velocity_obstacles(p, 0.2, centers, radii, vels)
    ours = np.min(contact_times(samples, p - centers, vels, radii + 0.2), axis=1)
    np.testing.assert_allclose(ours, vo.time_to_collision(samples, cones), rtol=1e-12)


def test_dwa_obstacle_straight_ahead_picks_a_velocity_outside_its_collision_set():
    # At 0.5 m/s towards a disc 2 m ahead coming at 0.45 m/s (combined radius
    # 0.2 + 0.3 + 0.02 = 0.52 m), the goal behind it. A large max_accel makes
    # the window the whole v_max disc. The collision set of a moving disc is
    # its VO truncated at the 2 s horizon: relative velocities w = v - u whose
    # ray leaves the axis by less than asin(0.52 / 2) = 15.1 deg and covers
    # the entry distance 2 cos(theta) - sqrt(0.52^2 - (2 sin(theta))^2)
    # within 2 s.
    obs = obs_at([0.0, 0.0], [0.5, 0.0], [5.0, 0.0], [[2.0, 0.0]], [0.3], [[-0.45, 0.0]], max_accel=20.0)
    choice = dwa_choice(obs, DWAConfig())
    v = choice.velocity
    assert choice.fallback == "none"

    def hits(v):
        w = v - np.array([-0.45, 0.0])
        theta, speed = math.atan2(w[1], w[0]), math.hypot(*w)
        if abs(theta) >= math.asin(0.52 / 2.0):
            return False
        return speed * 2.0 >= 2.0 * math.cos(theta) - math.sqrt(0.52**2 - (2.0 * math.sin(theta)) ** 2)

    # straight ahead at full speed closes at 0.95 m/s: 1.9 m in 2 s > the 1.48 m gap
    assert hits(np.array([0.5, 0.0]))
    straight = np.all(np.isclose(choice.samples, [0.5, 0.0]), axis=1)
    assert straight.any() and not choice.admissible[straight].any()
    # the choice is outside the set, by the closed form and by brute force
    assert not hits(v)
    t = np.linspace(0.0, 2.0, 20001)[:, None]
    assert np.min(np.hypot(*(t * (v - [-0.45, 0.0]) - [2.0, 0.0]).T)) > 0.52
    # and it still makes progress, fast
    assert v[0] > 0.0 and np.hypot(*v) > 0.4
    # every sample the closed form calls a hit is inadmissible, and conversely
    np.testing.assert_array_equal(~choice.admissible, [hits(s) for s in choice.samples])


def test_dwa_command_is_in_the_dynamic_window():
    obs = obs_at([0.0, 0.0], [0.3, 0.2], [4.0, 3.0], [[1.0, 0.5], [2.0, -0.5]], [0.4, 0.3], [[0.0, 0.0], [-0.2, 0.1]])
    v, _, diag = DWA(DWAConfig()).step(obs, None)
    assert np.hypot(*v) <= obs.max_speed + 1e-12
    assert np.hypot(*(v - obs.velocity)) <= obs.max_accel * obs.dt + 1e-9
    assert diag.mode == "dwa" and np.array_equal(diag.vo.chosen, v) and len(diag.vo.rav) > 0


@pytest.mark.parametrize("field,value", [("horizon", 0.0), ("n_headings", 0), ("fallback", "pray"), ("w_speed", -1.0)])
def test_dwa_rejects_values_it_cannot_run_with(field, value):
    with pytest.raises(ConfigError, match=f"planner.dwa.{field}"):
        DWA(DWAConfig(**{field: value}))


# ---------------------------------------------------------------------------
# Episodes
# ---------------------------------------------------------------------------

OPEN = "[]"
# Two static discs like two_static's but leaving the straight line passable:
# a 0.78 m gap across it; 5.2's static pair; two_static's pair moved off the line.
LAYOUTS = {
    "gap": "[{center:[1.2,-0.2],radius:0.6},{center:[-0.2,1.2],radius:0.6}]",
    "statics_5_2": "[{center:[-2.0,1.8],radius:0.6},{center:[-0.5,-1.8],radius:0.6}]",
    "pair_off_line": "[{center:[1.8,-0.8],radius:0.6},{center:[0.8,0.2],radius:0.6}]",
}


@pytest.mark.parametrize("planner", BASELINES)
def test_open_scene_straight_to_the_goal(planner):
    sc, _, ep = episode(planner, ["scenario=two_static", f"scenario.obstacles={OPEN}"])
    m = episode_metrics(ep)
    straight = np.hypot(*(sc.goal - sc.start)) - sc.goal_tolerance
    assert m["outcome"] == "reached"
    assert straight <= m["path_length"] <= 1.01 * straight
    # at max_speed but for the 0.5 s spent accelerating (0.25 s lost) and the braking near the goal
    assert m["time_to_goal"] <= straight / sc.max_speed + 0.5


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
@pytest.mark.parametrize("planner", BASELINES)
def test_two_static_like_layouts_reached_without_collision(planner, layout):
    _, _, ep = episode(planner, ["scenario=two_static", f"scenario.obstacles={LAYOUTS[layout]}"])
    m = episode_metrics(ep)
    assert m["outcome"] == "reached" and m["collisions"] == 0 and m["min_clearance"] > 0.0


@pytest.mark.parametrize("planner", BASELINES)
def test_two_static_traps_both_local_baselines_without_collision(planner):
    """5.1's blocked concave pair traps any planner with no escape (IAPF, vo_tg):
    DWA and ORCA creep into the pocket and stop there."""
    _, _, ep = episode(planner, ["scenario=two_static"])
    m = episode_metrics(ep)
    assert m["outcome"] == "stuck" and m["collisions"] == 0 and m["min_clearance"] > 0.0
    assert np.hypot(*ep.velocities[-1]) < 0.01  # at rest in the pocket


HEAD_ON = [
    "scenario=two_static", "scenario.robot.start=[0.0,0.0]", "scenario.goal.position=[6.0,0.0]", "scenario.bounds=null",
]


@pytest.mark.parametrize("planner", BASELINES)
def test_disc_moving_head_on_is_avoided(planner):
    # 0.4 m/s straight at the robot, 5 cm off the line so that the choice of side is defined
    disc = "[{center:[4.0,0.05],radius:0.4,velocity:[-0.4,0.0]}]"
    _, _, ep = episode(planner, [*HEAD_ON, f"scenario.obstacles={disc}"])
    m = episode_metrics(ep)
    assert m["outcome"] == "reached" and m["collisions"] == 0 and m["min_clearance"] > 0.015


def test_orca_exactly_head_on_backs_away_without_collision():
    """ORCA's symmetric deadlock: on the line, the truncated VO's nearest
    boundary is its cut-off circle, so ORCA only slows (then backs away) and
    never picks a side. It never touches the disc."""
    disc = "[{center:[4.0,0.0],radius:0.4,velocity:[-0.4,0.0]}]"
    _, _, ep = episode("orca", [*HEAD_ON, f"scenario.obstacles={disc}"])
    assert ep.outcome == "stuck" and ep.clearance.min() > 0.1
    assert np.all(np.abs(ep.positions[:, 1]) < 1e-6)


# ---------------------------------------------------------------------------
# ORCA
# ---------------------------------------------------------------------------


def test_orca_velocity_never_exceeds_max_speed():
    rng = np.random.default_rng(3)
    cfg = compose_run(["planner=orca"])[1]
    planner = build_planner(cfg.planner, cfg.gains)
    checked = 0
    for _ in range(200):
        n = int(rng.integers(0, 6))
        obs = obs_at(
            rng.uniform(-2, 2, 2), rng.uniform(-0.35, 0.35, 2), rng.uniform(-4, 4, 2), rng.uniform(-3, 3, (n, 2)),
            rng.uniform(0.1, 0.8, n), rng.uniform(-0.6, 0.6, (n, 2)) * rng.integers(0, 2, (n, 1)),
            max_speed=float(rng.uniform(0.2, 2.0)),
        )
        command, _, diag = planner.step(obs, planner.reset(obs, None))
        assert np.all(np.isfinite(command)) and np.array_equal(diag.command, command)
        assert np.hypot(*command) <= obs.max_speed * (1.0 + 1e-12)
        checked += 1
    sink = Frames()
    sc, _, _ = episode("orca", ["scenario=static_and_moving"], sink=sink)
    speeds = [np.hypot(*f.diagnostics.command) for f in sink.frames if f.diagnostics is not None]
    assert max(speeds) <= sc.max_speed * (1.0 + 1e-12) and max(speeds) > 0.99 * sc.max_speed


def test_orca_one_sided_constraint_moves_the_robot_twice_as_far_as_reciprocal_orca():
    """The mirror of the module docstring. With one disc and the preferred
    velocity equal to the current one v (in the disc's VO), RVO2's answer is
    v moved onto the half-plane's line, along the line's normal: by u_j / 2
    for reciprocal ORCA, by u_j for a disc that does not react."""
    obs = obs_at([0.0, 0.0], [0.5, 0.0], [10.0, 0.0], [[2.0, 0.3]], [0.3], [[-0.4, 0.0]])
    assert vo.in_union(obs.velocity[None, :], vo.velocity_obstacles(
        obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities, horizon=5.0))[0]
    moved = {}
    for reciprocal in (True, False):
        planner = build_orca(ORCAConfig(reciprocal=reciprocal))
        command, _, _ = planner.step(obs, planner.reset(obs, None))
        moved[reciprocal] = command - obs.velocity
    assert np.hypot(*moved[True]) > 0.01
    np.testing.assert_allclose(moved[False], 2.0 * moved[True], rtol=1e-5)


def test_orca_preferred_velocity_brakes_into_the_goal():
    np.testing.assert_allclose(preferred_velocity(np.zeros(2), np.array([3.0, 4.0]), 0.5, 1.0, 0.05), [0.3, 0.4])
    near = preferred_velocity(np.zeros(2), np.array([0.02, 0.0]), 0.5, 1.0, 0.05)
    np.testing.assert_allclose(near, [math.sqrt(2 * 1.0 * 0.02), 0.0])  # sqrt(2 a d) = 0.2 m/s
    assert np.array_equal(preferred_velocity(np.ones(2), np.ones(2), 0.5, 1.0, 0.05), np.zeros(2))


def test_convex_hull_of_a_wall_is_its_capsule_outline():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [0.5, 0.0]])
    hull = convex_hull(pts)
    np.testing.assert_array_equal(hull, [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # CCW, no collinear
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area > 0.0


def every_obstacle_command(cfg: ORCAConfig, obs: Observation, origin: np.ndarray) -> np.ndarray:
    """The brute force the planner must agree with: one RVO2 simulator given
    every obstacle (each moving disc an agent, each static obstacle its
    polygon), in coordinates relative to ``origin`` as the planner's, stepped
    once; with the planner's mirrored velocities and max_speed clip."""
    import pyrvo

    tau, step = build_orca(cfg)._horizon_and_step(obs.dt)
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(step)
    sim.add_agent(tuple((obs.position - origin).tolist()), cfg.neighbor_dist, cfg.max_neighbors, tau,
                  cfg.time_horizon_obst, obs.radius + cfg.margin, obs.max_speed, (0.0, 0.0))
    sim.set_agent_velocity(0, tuple(obs.velocity.tolist()))
    pref = preferred_velocity(obs.position, obs.goal, obs.max_speed, obs.max_accel, obs.dt)
    sim.set_agent_pref_velocity(0, tuple(pref.tolist()))
    static = ~np.any(obs.obstacle_velocities != 0.0, axis=1)
    agents = np.flatnonzero(~static) if cfg.static_obstacles == "polygons" else np.arange(len(static))
    for i in agents:
        u = obs.obstacle_velocities[i] if cfg.reciprocal else 2.0 * obs.obstacle_velocities[i] - obs.velocity
        sim.add_agent(tuple((obs.obstacle_centers[i] - origin).tolist()), cfg.neighbor_dist, 0, tau,
                      cfg.time_horizon_obst, float(obs.obstacle_radii[i]), 0.0, tuple(u.tolist()))
    if cfg.static_obstacles == "polygons" and static.any():
        for poly in static_polygons(obs.obstacle_centers[static] - origin, obs.obstacle_radii[static],
                                    obs.obstacle_groups[static], cfg.polygon_sides):
            sim.add_obstacle([tuple(v) for v in poly.tolist()])
        sim.process_obstacles()
    sim.do_step()
    command = np.array(sim.get_agent_velocity(0).to_tuple())
    speed = np.hypot(*command)
    return command * (obs.max_speed / speed) if speed > obs.max_speed else command


@pytest.mark.parametrize("kw", [{}, {"reciprocal": True}, {"static_obstacles": "agents"}])
def test_orca_candidate_agents_give_the_command_of_every_agent(kw):
    """Handing RVO2 only the nearest discs within neighbor_dist changes no
    command, bit for bit: 300 moving discs (about 40 within reach), the robot
    and the discs moved at every step so the candidates change."""
    cfg = ORCAConfig(**kw)
    planner = build_orca(cfg)
    obs, _ = scene(300, moving=True, seed=4)
    state = planner.reset(obs, None)
    rng = np.random.default_rng(5)
    for _ in range(30):
        moved = replace(obs, position=obs.position + rng.uniform(-3, 3, 2), velocity=rng.uniform(-0.35, 0.35, 2),
                        obstacle_centers=obs.obstacle_centers + rng.uniform(-0.1, 0.1, obs.obstacle_centers.shape))
        command, state, _ = planner.step(moved, state)
        near = planner.candidates(moved, state)
        assert 0 < near.size <= cfg.max_neighbors + EXTRA_CANDIDATES
        d = np.hypot(*(moved.obstacle_centers[near] - moved.position).T)
        assert np.all(d < cfg.neighbor_dist + 1e-3)
        everyone = np.hypot(*(moved.obstacle_centers - moved.position).T)
        assert np.sum(everyone <= d.max()) == near.size  # the nearest, none skipped
        np.testing.assert_array_equal(command, every_obstacle_command(cfg, moved, state.origin))


def test_orca_polygons_near_the_robot_give_the_command_of_every_polygon():
    """The simulator holds the polygons within reach of the robot and is
    rebuilt as the robot moves: a walk through 60 static discs (960 polygon
    edges, more than a simulator holds whole) gives the commands of a
    simulator holding all 60, up to RVO2's rounding."""
    cfg = ORCAConfig()
    planner = build_orca(cfg)
    obs, _ = scene(60, moving=False, seed=2)
    state = planner.reset(obs, None)
    heading = np.array([np.cos(0.4), np.sin(0.4)])
    rebuilt, gap = 0, 0.0
    for k in range(0, 200, 4):
        moved = replace(obs, position=obs.position + 0.05 * k * heading, velocity=0.3 * heading)
        before = state
        command, state, _ = planner.step(moved, state)
        rebuilt += state is not before
        gap = max(gap, float(np.max(np.abs(command - every_obstacle_command(cfg, moved, state.origin)))))
    assert rebuilt >= 10  # 10 m walked, a rebuild every polygon_slack = 0.5 m
    assert gap < 1e-6


def test_orca_rebuilds_only_when_the_robot_leaves_its_polygons_region(monkeypatch):
    from research.planners.baselines import orca

    obs = obs_at([0.0, 0.0], [0.3, 0.0], [10.0, 0.0], [[2.0, 0.0], [8.0, 0.0]], [0.3, 0.3], np.zeros((2, 2)))
    planner = build_orca(ORCAConfig(polygon_slack=0.5))
    # a small scene (32 edges) is held whole, and never rebuilt
    state = planner.reset(obs, None)
    assert state.sim.get_num_obstacle_vertices() == 32
    assert planner.step(replace(obs, position=np.array([5.0, 0.0])), state)[1] is state

    monkeypatch.setattr(orca, "ALL_POLYGON_EDGES", 0)
    state = planner.reset(obs, None)
    # reach 1 s * 0.5 m/s + 0.2 + 0.02 = 0.72 m, plus 0.5 m: the disc at 2 m
    # (its 16-gon out to 0.3 / cos(pi / 16) = 0.306 m) is out, from 0.51 m on it is in
    assert planner.obstacle_range(obs) == pytest.approx(0.72)
    assert state.sim.get_num_obstacle_vertices() == 0
    _, same, _ = planner.step(replace(obs, position=np.array([0.49, 0.0])), state)
    assert same is state
    _, moved, _ = planner.step(replace(obs, position=np.array([0.51, 0.0])), state)
    assert moved is not state and np.array_equal(moved.built_at, [0.51, 0.0])
    assert moved.sim.get_num_obstacle_vertices() == 16
    assert moved.hulls is state.hulls  # the hulls are computed once


def test_orca_without_pyrvo_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrvo", None)
    cfg = compose_run(["planner=orca"])[1]
    with pytest.raises(ConfigError) as err:
        build_planner(cfg.planner, cfg.gains)
    assert str(err.value) == 'planner=orca needs the optional extra: pip install -e ".[orca]"' == INSTALL_HINT


def test_orca_rejects_values_it_cannot_run_with():
    with pytest.raises(ConfigError, match="planner.orca.static_obstacles"):
        build_orca(ORCAConfig(static_obstacles="bricks"))
    for slack in (0.0, -1.0, math.inf):
        with pytest.raises(ConfigError, match="planner.orca.polygon_slack"):
            build_orca(ORCAConfig(polygon_slack=slack))


# ---------------------------------------------------------------------------
# The CLI
# ---------------------------------------------------------------------------


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "research.run", *args], cwd=ROOT, capture_output=True, text=True)


@pytest.mark.parametrize("planner", BASELINES)
def test_cli_run_writes_metrics_and_log(planner, tmp_path):
    res = run_cli(f"planner={planner}", "scenario=static_and_moving", f"output_dir={tmp_path}")
    assert res.returncode == 0, res.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["planner"] == planner and m["outcome"] == "reached" and m["collisions"] == 0
    assert (tmp_path / "episode.rrd").stat().st_size > 0
    from research.log.reader import load_run

    run = load_run(tmp_path / "episode.rrd")
    assert run.positions.shape == (m["steps"] + 1, 2)


def test_cli_without_pyrvo_prints_one_line_and_exits_2(tmp_path):
    code = (
        "import runpy, sys; sys.modules['pyrvo'] = None; "
        f"sys.argv = ['research.run', 'planner=orca', 'output_dir={tmp_path}']; "
        "runpy.run_module('research.run', run_name='__main__')"
    )
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [f"error: {INSTALL_HINT}"]
    assert not (tmp_path / "metrics.json").exists()
