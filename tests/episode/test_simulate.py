"""The loop: termination, the RV limits over whole episodes, the paper's APF problems."""

import math

import numpy as np
import pytest

from research.config import GainsConfig, GoalConfig, ObstacleConfig, RobotConfig, ScenarioConfig, SimConfig
from research.episode.metrics import METRIC_KEYS, episode_metrics
from research.planners.apf import APF, IAPF
from research.planners.base import Diagnostics
from research.world.scenario import build_scenario
from research.episode.simulate import simulate
from tests.conftest import compose_run


def scenario(obstacles=(), start=(0.0, 0.0), goal=(5.0, 0.0), **robot):
    return build_scenario(
        ScenarioConfig(
            name="t",
            robot=RobotConfig(start=list(start), **robot),
            goal=GoalConfig(position=list(goal), tolerance=0.1),
            obstacles=[ObstacleConfig(center=list(c), radius=r, velocity=list(v)) for c, r, v in obstacles],
            max_time=60.0,
        )
    )


class Constant:
    """A planner that always asks for the same velocity."""

    name, modes, can_escape = "constant", ("go",), False

    def __init__(self, v):
        self.v = np.asarray(v, float)

    def reset(self, obs, rng):
        return None

    def step(self, obs, state):
        return self.v, None, Diagnostics("go", self.v)


def test_straight_run_without_obstacles_has_path_length_equal_to_distance():
    ep = simulate(scenario(), IAPF(GainsConfig()), SimConfig(dt=0.05), np.random.default_rng(0))
    m = episode_metrics(ep)
    assert tuple(m) == METRIC_KEYS  # the documented metrics.json keys, in order
    assert m["outcome"] == "reached"
    # it stops within the goal tolerance, on the straight line
    assert m["path_length"] == pytest.approx(5.0 - np.hypot(*(ep.positions[-1] - [5.0, 0.0])), abs=1e-9)
    assert np.all(np.abs(ep.positions[:, 1]) < 1e-12)
    assert m["path_length"] >= 4.9 - 1e-9


def test_episode_never_exceeds_max_speed_or_max_accel():
    sc = scenario([((2.5, 0.05), 0.5, (0.0, 0.0)), ((4.0, 1.5), 0.4, (-0.2, -0.1))], max_speed=0.8, max_accel=0.5)
    dt = 0.05
    ep = simulate(sc, IAPF(GainsConfig(velocity_gain=5.0)), SimConfig(dt=dt), np.random.default_rng(0))
    speeds = np.hypot(*ep.velocities.T)
    assert speeds.max() <= 0.8 + 1e-12
    dv = np.hypot(*np.diff(ep.velocities, axis=0).T)
    assert dv.max() <= 0.5 * dt + 1e-12
    assert dv.max() > 0.5 * dt * 0.99  # the limit was active, so the check could fail


def test_swept_collision_catches_a_thin_obstacle_crossed_within_one_step():
    # 0.02 m obstacle, robot radius 0.01, 1 m/s with dt = 0.5: a 0.5 m jump
    # straddles the obstacle at x = 1.25; no end point touches it.
    sc = scenario([((1.25, 0.0), 0.02, (0.0, 0.0))], radius=0.01, max_speed=1.0, max_accel=100.0)
    ep = simulate(sc, Constant([1.0, 0.0]), SimConfig(dt=0.5), np.random.default_rng(0))
    assert ep.outcome == "collision"
    ends = np.hypot(*(ep.positions - [1.25, 0.0]).T) - 0.03
    assert np.all(ends > 0)  # the end points alone would have missed it
    assert ep.clearance[-1] < 0


def test_moving_obstacle_collision_is_caught_on_relative_motion():
    # The robot stands still; a disc sweeps across it.
    sc = scenario([((-2.0, 0.0), 0.1, (1.0, 0.0))], goal=(0.0, 5.0))
    ep = simulate(sc, Constant([0.0, 0.0]), SimConfig(dt=0.1), np.random.default_rng(0))
    assert ep.outcome == "collision"
    assert ep.times[-1] == pytest.approx(1.8, abs=0.11)  # contact at 2 - 0.3 = 1.7 m travelled


def test_timeout_and_stuck():
    sc = scenario(goal=(100.0, 0.0))
    ep = simulate(sc, Constant([0.0, 0.0]), SimConfig(dt=0.1, stuck_window=3.0), np.random.default_rng(0))
    assert ep.outcome == "stuck" and ep.times[-1] == pytest.approx(3.0)
    moving = simulate(sc, Constant([0.5, 0.0]), SimConfig(dt=0.1), np.random.default_rng(0))
    assert moving.outcome == "timeout" and moving.times[-1] == pytest.approx(60.0)


def test_gravity_imbalance_apf_collides_where_iapf_does_not():
    """Section 3.2.3, Fig. 5: eq. 10's pull far from the goal drives the robot
    into the obstacle; the bounded pull of eq. 14 does not."""
    _, apf = compose_run(["scenario=gravity_imbalance", "planner=apf"])
    _, iapf = compose_run(["scenario=gravity_imbalance", "planner=iapf"])
    sc = build_scenario(apf.scenario)
    m_apf = episode_metrics(simulate(sc, APF(apf.gains), apf.sim, np.random.default_rng(0)))
    m_iapf = episode_metrics(simulate(sc, IAPF(iapf.gains), iapf.sim, np.random.default_rng(0)))
    assert m_apf["outcome"] == "collision" and m_apf["min_clearance"] < 0
    assert m_iapf["outcome"] == "reached" and m_iapf["min_clearance"] > 0.3


def test_iapf_is_trapped_in_the_two_static_local_minimum():
    _, cfg = compose_run(["scenario=two_static", "planner=iapf"])
    sc = build_scenario(cfg.scenario)
    ep = simulate(sc, IAPF(cfg.gains), cfg.sim, np.random.default_rng(0))
    assert ep.outcome == "stuck"
    # it stopped on the symmetry line, in front of the pair, not in contact
    x, y = ep.positions[-1]
    assert x == pytest.approx(y, abs=1e-9) and x < 0
    assert ep.clearance.min() > 0.5
