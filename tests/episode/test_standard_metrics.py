"""The field's standard per-episode metrics (docs/metrics.md): SPL, SCT, the
BARN score, smoothness, time stopped, minimum time to collision and
discomfort time, on hand-computed cases, against a brute-force oracle, and
recomputed from a run's log."""

from __future__ import annotations

import math

import numpy as np
import pytest
from omegaconf import OmegaConf

from research.config import ConfigError
from research.episode import metrics as M
from research.episode.metrics import (
    METRIC_KEYS, ObstacleDiscs, discomfort_time, episode_metrics, min_time_to_collision, obstacle_frames, smoothness,
    success_weighted,
)
from research.episode.simulate import simulate
from research.log.reader import load_run, metrics_from_log
from research.planners import build_planner
from research.world.scenario import build_scenario
from tests import oracles
from tests.conftest import Frames, compose_run
from tests.log.test_recording import make_scenario, run as recorded_run

NEW_KEYS = ("spl", "sct", "barn_score", "jerk_rms", "curvature_mean", "heading_change", "time_stopped", "min_ttc",
            "discomfort_time")


def discs(centers, velocities, radii, robot_radius=0.2) -> ObstacleDiscs:
    return ObstacleDiscs(np.asarray(centers, float).reshape(-1, 2), np.asarray(velocities, float).reshape(-1, 2),
                         np.asarray(radii, float).reshape(-1), robot_radius)


# --------------------------------------------------------------------------
# success weighted by path length, completion time; the BARN score
# --------------------------------------------------------------------------


def test_spl_of_a_hand_built_set_of_episodes():
    l = 4.0
    episodes = [(True, 2 * l), (False, 1.0), (True, l), (True, 0.5 * l)]  # the last is impossible: clipped
    spl = [success_weighted(reached, p, 10.0, l, 0.5)["spl"] for reached, p in episodes]
    assert spl == [0.5, 0.0, 1.0, 1.0]
    assert np.mean(spl) == 0.625  # the set's SPL: the mean over its episodes


def test_sct_weighs_the_time_against_the_bound_at_max_speed():
    l, v = 3.0, 0.5  # t_opt = 6 s
    assert success_weighted(True, 5.0, 12.0, l, v)["sct"] == 0.5
    assert success_weighted(True, 5.0, 5.0, l, v)["sct"] == 1.0  # faster than the bound: clipped
    assert success_weighted(False, 5.0, 12.0, l, v)["sct"] == 0.0


@pytest.mark.parametrize("time,score", [(10.0, 0.25), (24.0, 0.25), (30.0, 0.2), (48.0, 0.125), (100.0, 0.125)])
def test_barn_score_clips_the_traversal_time_to_4_and_8_optimal_times(time, score):
    # l = 3 m at 0.5 m/s: OT = 6 s; AT below 4 OT = 24 s scores 0.25, above 8 OT = 48 s 0.125
    assert success_weighted(True, 5.0, time, 3.0, 0.5)["barn_score"] == pytest.approx(score, rel=1e-15)
    assert success_weighted(False, 5.0, time, 3.0, 0.5)["barn_score"] == 0.0


@pytest.mark.parametrize("bound", [None, 0.0])
def test_no_bound_no_success_weighted_score(bound):
    assert success_weighted(True, 5.0, 10.0, bound, 0.5) == {"spl": None, "sct": None, "barn_score": None}


# --------------------------------------------------------------------------
# smoothness, time stopped
# --------------------------------------------------------------------------


def test_jerk_of_a_cubic_is_6a():
    dt, a = 0.5, 2.0  # powers of two: every difference is exact
    t = dt * np.arange(20)
    p = np.column_stack([a * t**3, np.zeros_like(t)])
    assert smoothness(p, dt, 0.02)["jerk_rms"] == 6 * a
    t = 0.05 * np.arange(200)
    p = np.column_stack([0.3 * t**3, -0.1 * t**3 + t])
    assert smoothness(p, 0.05, 0.02)["jerk_rms"] == pytest.approx(6 * math.hypot(0.3, 0.1), rel=1e-6)


def test_jerk_needs_four_frames_and_a_straight_line_has_none():
    assert smoothness(np.zeros((3, 2)), 0.1, 0.02)["jerk_rms"] is None
    line = np.column_stack([0.05 * np.arange(10), np.zeros(10)])
    m = smoothness(line, 0.1, 0.02)
    assert m["jerk_rms"] == pytest.approx(0.0, abs=1e-9) and m["curvature_mean"] == pytest.approx(0.0, abs=1e-9)
    assert m["heading_change"] == pytest.approx(0.0, abs=1e-12) and m["time_stopped"] == 0.0


def test_curvature_of_a_finely_sampled_circle_is_one_over_its_radius():
    radius, n = 2.0, 2000
    a = np.linspace(0.0, 2 * math.pi, n + 1)
    p = radius * np.column_stack([np.cos(a), np.sin(a)])
    m = smoothness(p, 0.05, 0.02)
    # central differences give 1 / (R cos^2(da / 2)): 2.5e-6 above 1/R here
    assert m["curvature_mean"] == pytest.approx(1.0 / radius, rel=1e-5)
    assert m["heading_change"] == pytest.approx(2 * math.pi * (n - 1) / n, rel=1e-9)  # n steps, n - 1 turns


def square(turns: int, side_steps: int = 20, step: float = 0.05) -> np.ndarray:
    """A walk along the sides of a square, ``turns`` left turns of pi/2."""
    points = [np.zeros(2)]
    for side in range(turns + 1):
        d = np.array([math.cos(side * math.pi / 2), math.sin(side * math.pi / 2)])
        for _ in range(side_steps):
            points.append(points[-1] + step * d)
    return np.array(points)


def test_heading_change_of_a_square_path():
    assert smoothness(square(3), 0.1, 0.02)["heading_change"] == pytest.approx(3 * math.pi / 2, rel=1e-12)
    assert smoothness(square(4), 0.1, 0.02)["heading_change"] == pytest.approx(2 * math.pi, rel=1e-12)
    # a reversal turns by pi (wrapped to (-pi, pi], never 3 pi)
    back = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.0]])
    assert smoothness(back, 0.1, 0.02)["heading_change"] == pytest.approx(math.pi)


def test_a_stop_at_a_corner_keeps_its_turn_and_counts_as_time_stopped():
    p = square(3)
    corner = 20  # the first corner: three steps standing there
    stopped = np.vstack([p[:corner + 1], np.repeat(p[corner:corner + 1], 3, axis=0), p[corner + 1:]])
    m = smoothness(stopped, 0.1, 0.02)
    assert m["heading_change"] == pytest.approx(3 * math.pi / 2, rel=1e-12)
    assert m["time_stopped"] == pytest.approx(3 * 0.1)
    assert smoothness(p, 0.1, 0.02)["time_stopped"] == 0.0
    # slower than stopped_speed is stopped: 0.05 m per 0.1 s is 0.5 m/s
    assert smoothness(p, 0.1, 0.6)["time_stopped"] == pytest.approx(0.1 * (len(p) - 1))
    assert smoothness(p, 0.1, 0.6)["curvature_mean"] is None


def test_wrap_angle_maps_to_minus_pi_exclusive_pi_inclusive():
    got = M.wrap_angle(np.array([math.pi, -math.pi, 3 * math.pi, 0.5, -0.5 - 2 * math.pi]))
    np.testing.assert_allclose(got, [math.pi, math.pi, math.pi, 0.5, -0.5], atol=1e-12)


# --------------------------------------------------------------------------
# minimum time to collision
# --------------------------------------------------------------------------


def at_frame_1(velocity, position=(0.0, 0.0)):
    """Two frames, the robot at rest at frame 0 (left out of min_ttc: the
    scenario's velocity, not a planner's) and at ``position`` moving at
    ``velocity`` at frame 1: (positions, velocities)."""
    return np.array([position, position], float), np.array([[0.0, 0.0], velocity], float)


def test_min_ttc_of_a_head_on_approach_is_gap_over_closing_speed():
    d, r_robot, r_obstacle, dt = 3.0, 0.2, 0.3, 0.1
    obstacle = discs([[d, 0.0]], [[-0.3, 0.0]], [r_obstacle], r_robot)
    got = min_time_to_collision(*at_frame_1([0.5, 0.0]), obstacle, dt)
    assert got == pytest.approx((d - 0.3 * dt - r_robot - r_obstacle) / 0.8, rel=1e-14)  # the disc moved dt
    # a static obstacle, the robot brakes after frame 1: the least is frame 1's
    wall = discs([[d, 0.0]], [[0.0, 0.0]], [r_obstacle], r_robot)
    positions = np.array([[0.0, 0.0], [0.05, 0.0], [0.05, 0.0]])
    velocities = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.0]])
    assert min_time_to_collision(positions, velocities, wall, dt) == pytest.approx((d - 0.05 - 0.5) / 0.5, rel=1e-14)
    # frame 0 alone is not counted: a disc heading for a robot at rest at the start
    assert min_time_to_collision(np.zeros((1, 2)), np.zeros((1, 2)), obstacle, dt) is None


def test_min_ttc_of_a_miss_is_none_and_of_a_contact_zero():
    beside = discs([[3.0, 0.6]], [[0.0, 0.0]], [0.3], 0.2)  # 0.6 m off the line, 0.5 m reach
    assert min_time_to_collision(*at_frame_1([0.5, 0.0]), beside, 0.1) is None
    behind = discs([[-3.0, 0.0]], [[0.0, 0.0]], [0.3], 0.2)  # moving away
    assert min_time_to_collision(*at_frame_1([0.5, 0.0]), behind, 0.1) is None
    touching = discs([[0.4, 0.0]], [[0.0, 0.0]], [0.3], 0.2)  # moving away from a disc it touches
    assert min_time_to_collision(*at_frame_1([-0.5, 0.0]), touching, 0.1) == 0.0
    assert min_time_to_collision(*at_frame_1([0.5, 0.0]), discs([], [], []), 0.1) is None


def test_obstacle_positions_are_the_ones_the_loop_moved_to_the_bit():
    sc = make_scenario()
    sink = Frames()
    _, cfg = compose_run(["planner=iapf"])
    ep = simulate(sc, build_planner(cfg.planner, cfg.gains), cfg.sim, np.random.default_rng(0), sink=sink)
    seen = np.stack([f.obstacle_centers for f in sink.frames])
    for chunk in (1, 7, 10_000):
        got = np.concatenate([c for _, c in obstacle_frames(ObstacleDiscs.of(sc), ep.dt, ep.steps + 1, chunk)])
        assert np.array_equal(got, seen)


@pytest.fixture(scope="module")
def moving_episode():
    """IAPF-MVVO among static and moving discs: on a collision course at some
    frames, and within 0.2 m of a moving disc for a while."""
    _, cfg = compose_run(["scenario=static_and_moving", "planner=iapf_mvvo"])
    sc = build_scenario(cfg.scenario)
    sink = Frames()
    ep = simulate(sc, build_planner(cfg.planner, cfg.gains), cfg.sim, np.random.default_rng(0), sink=sink)
    return sc, ep, sink.frames


def test_min_ttc_agrees_with_the_oracle_frame_by_frame(moving_episode, monkeypatch):
    sc, ep, frames = moving_episode
    expected = min(
        oracles.entry_time(ep.velocities[f.step], oracles.velocity_obstacles(
            ep.positions[f.step], sc.robot_radius, f.obstacle_centers, sc.obstacle_radii, sc.obstacle_velocities))
        for f in frames if f.step >= 1)
    got = min_time_to_collision(ep.positions, ep.velocities, ObstacleDiscs.of(sc), ep.dt)
    assert math.isfinite(expected) and got == pytest.approx(expected, rel=1e-9)
    monkeypatch.setattr(M, "PAIRS_PER_CHUNK", 5)  # frames in many small chunks: the same minimum
    assert min_time_to_collision(ep.positions, ep.velocities, ObstacleDiscs.of(sc), ep.dt) == got


# --------------------------------------------------------------------------
# discomfort time
# --------------------------------------------------------------------------


def test_discomfort_time_of_a_hand_made_pass():
    """A disc of 0.3 m passes at 1 m/s along y = 0.6 a robot (0.2 m) at rest
    at the origin: closer than 0.2 m surface to surface while
    sqrt(x^2 + 0.36) < 0.7, |x| < sqrt(0.13) = 0.3606 m: the frames at
    x = -0.36 .. 0.36, 73 of them at dt = 0.01 s."""
    dt, n = 0.01, 1001
    positions = np.zeros((n, 2))
    passing = discs([[-5.0, 0.6]], [[1.0, 0.0]], [0.3], 0.2)
    assert discomfort_time(positions, passing, dt, 0.2) == pytest.approx(73 * dt)
    assert discomfort_time(positions, passing, dt, 0.05) == 0.0  # sqrt(x^2 + 0.36) < 0.55 never holds
    # a static disc as close counts nothing: that is min_clearance's
    static = discs([[0.0, 0.6]], [[0.0, 0.0]], [0.3], 0.2)
    assert discomfort_time(positions, static, dt, 0.2) == 0.0


def test_discomfort_time_starts_after_the_first_frame():
    near = discs([[0.0, 0.6]], [[0.0, 1e-9]], [0.3], 0.2)  # moving, and close at every frame
    assert discomfort_time(np.zeros((11, 2)), near, 0.1, 0.2) == pytest.approx(10 * 0.1)


def test_discomfort_time_of_an_episode_matches_a_frame_loop(moving_episode, monkeypatch):
    sc, ep, frames = moving_episode
    moving = np.any(sc.obstacle_velocities != 0.0, axis=1)
    near = [np.min(np.hypot(*(ep.positions[f.step] - f.obstacle_centers[moving]).T) - sc.obstacle_radii[moving]
                   - sc.robot_radius) < 0.2 for f in frames[1:]]
    expected = sum(near) * ep.dt
    got = discomfort_time(ep.positions, ObstacleDiscs.of(sc), ep.dt, 0.2)
    assert expected > 0.0 and got == pytest.approx(expected, rel=1e-12)
    monkeypatch.setattr(M, "PAIRS_PER_CHUNK", 3)
    assert discomfort_time(ep.positions, ObstacleDiscs.of(sc), ep.dt, 0.2) == got


# --------------------------------------------------------------------------
# one computation for the live episode and its log
# --------------------------------------------------------------------------


def test_every_new_key_is_a_metric_key():
    assert set(NEW_KEYS) <= set(METRIC_KEYS)


def test_a_runs_log_gives_the_new_keys_of_its_metrics_json(tmp_path):
    """research.run with metric parameters other than the defaults: the log
    records them, and the metrics recomputed from it equal metrics.json."""
    import json

    from research.run import run

    params = ["metrics.stopped_speed=0.03", "metrics.discomfort_distance=0.3"]
    dcfg, cfg = compose_run(["scenario=static_and_moving", "planner=iapf_mvvo", *params])
    live = run(cfg, tmp_path, OmegaConf.to_yaml(dcfg))
    log = load_run(tmp_path / "episode.rrd")
    assert (log.properties["stopped_speed"], log.properties["discomfort_distance"]) == (0.03, 0.3)
    from_log = metrics_from_log(log)
    written = json.loads((tmp_path / "metrics.json").read_text())
    for key in NEW_KEYS:
        assert from_log[key] == live[key] == written[key], key
    assert all(live[k] is not None for k in NEW_KEYS) and live["discomfort_time"] > 0.0
    # the parameters are the log's own: the defaults give another discomfort time
    sc = build_scenario(cfg.scenario)
    assert from_log["discomfort_time"] > M.discomfort_time(log.positions, ObstacleDiscs.of(sc), log.dt, 0.2)


def test_a_recorder_logs_what_the_obstacle_metrics_need(tmp_path):
    ep, _, path = recorded_run(tmp_path)
    log = load_run(path)
    sc = make_scenario()
    np.testing.assert_array_equal(log.obstacle_initial_positions, sc.obstacle_centers)
    np.testing.assert_array_equal(log.obstacle_velocities, sc.obstacle_velocities)
    live = episode_metrics(ep, scenario=sc)
    assert {k: metrics_from_log(log)[k] for k in NEW_KEYS} == {k: live[k] for k in NEW_KEYS}
    assert live["discomfort_time"] is not None and episode_metrics(ep)["discomfort_time"] is None  # no scenario


# --------------------------------------------------------------------------
# the parameters' config
# --------------------------------------------------------------------------


@pytest.mark.parametrize("override,message", [
    ("metrics.stopped_speed=0", "metrics.stopped_speed must be > 0, got 0.0"),
    ("metrics.discomfort_distance=-0.1", "metrics.discomfort_distance must be >= 0, got -0.1"),
    ("metrics.stopped_speed=inf", "metrics.stopped_speed must be a finite number, got inf"),
])
def test_a_bad_metric_parameter_is_refused_in_one_line(override, message):
    with pytest.raises(ConfigError, match="^" + message.replace(".", r"\.") + "$"):
        compose_run([override])


def test_the_defaults_are_the_schemas():
    _, cfg = compose_run()
    assert (cfg.metrics.stopped_speed, cfg.metrics.discomfort_distance) == (0.02, 0.2)
