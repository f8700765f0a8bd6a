"""The paper's qualitative results for the hybrids and the VO planners, on its
5.1 and 5.2 layouts, and the VO safety invariant along whole episodes."""

import numpy as np
import pytest

from tests import oracles as vo
from research.episode.metrics import episode_metrics
from research.planners import build_planner
from research.world.scenario import build_scenario
from research.episode.simulate import simulate
from tests.conftest import Frames, compose_run




def episode(scenario, planner, seed=0, sink=None, overrides=()):
    _, cfg = compose_run([f"scenario={scenario}", f"planner={planner}", f"seed={seed}", *overrides])
    sc = build_scenario(cfg.scenario)
    ep = simulate(sc, build_planner(cfg.planner, cfg.gains), cfg.sim, np.random.default_rng(seed), seed=seed, sink=sink)
    return sc, cfg, ep


def test_5_1_iapf_stuck_while_both_hybrids_reach_without_collision():
    assert episode("two_static", "iapf")[2].outcome == "stuck"
    _, _, mvvo = episode("two_static", "iapf_mvvo")
    m = episode_metrics(mvvo)
    assert m["outcome"] == "reached" and m["collisions"] == 0 and m["min_clearance"] > 0
    sa = []
    for seed in range(3):
        ms = episode_metrics(episode("two_static", "iapf_sa", seed)[2])
        assert ms["outcome"] == "reached" and ms["collisions"] == 0, seed
        assert ms["time_in_mode"]["sa"] > 0  # it did anneal
        sa.append(ms)
    m_iapf = episode_metrics(episode("two_static", "iapf")[2])
    # the paper: IAPF-MVVO in about a third of IAPF-SA's time, on a much
    # shorter path, passing closest to an obstacle
    assert m["time_to_goal"] < 0.6 * np.median([x["time_to_goal"] for x in sa])
    assert m["path_length"] < 0.6 * np.median([x["path_length"] for x in sa])
    assert m["min_clearance"] < min(x["min_clearance"] for x in sa) and m["min_clearance"] < m_iapf["min_clearance"]


def test_5_1_mvvo_engages_on_a_local_minimum_and_returns_to_iapf_once():
    _, _, ep = episode("two_static", "iapf_mvvo")
    reasons = [(mode, reason) for _, mode, reason in ep.events]
    assert reasons[0] == ("mvvo", "local_minimum")
    assert ("iapf", "escaped") in reasons
    assert len(reasons) <= 4  # hysteresis: no chattering between the modes


@pytest.mark.parametrize("planner", ["iapf_sa", "iapf_mvvo"])
def test_5_2_stuck_detector_fires_where_iapf_only_slows_down(planner):
    _, _, iapf = episode("static_and_moving", "iapf")
    assert iapf.outcome == "reached"  # not trapped: it only crawls
    _, _, ep = episode("static_and_moving", planner)
    assert ep.outcome == "reached"
    assert any(reason == "local_minimum" for _, _, reason in ep.events)
    assert episode_metrics(ep)["collisions"] == 0


def test_5_2_ordering_sa_longest_and_slowest_iapf_and_mvvo_similar():
    m = {p: episode_metrics(episode("static_and_moving", p)[2]) for p in ("iapf", "iapf_mvvo")}
    sa = [episode_metrics(episode("static_and_moving", "iapf_sa", s)[2]) for s in range(3)]
    sa_path = np.median([x["path_length"] for x in sa])
    sa_time = np.median([x["time_to_goal"] for x in sa])
    assert sa_path > max(m["iapf"]["path_length"], m["iapf_mvvo"]["path_length"])
    assert sa_time > max(m["iapf"]["time_to_goal"], m["iapf_mvvo"]["time_to_goal"])
    assert m["iapf_mvvo"]["path_length"] == pytest.approx(m["iapf"]["path_length"], rel=0.15)


def test_vo_tg_blocked_by_a_static_obstacle_on_the_goal_line_while_mv_goes_around():
    """2.3.1: TG "will never reach its goal" when a static obstacle is on the line."""
    assert episode("two_static", "vo_tg")[2].outcome == "stuck"
    _, _, mv = episode("two_static", "vo_mv")
    assert mv.outcome == "reached" and episode_metrics(mv)["collisions"] == 0


@pytest.mark.parametrize("scenario,planner", [("two_static", "iapf_mvvo"), ("static_and_moving", "vo_mv"),
                                              ("static_and_moving", "iapf_mvvo")])
def test_chosen_velocity_is_outside_every_cone_whenever_rav_is_not_empty(scenario, planner):
    sink = Frames()
    sc, cfg, _ = episode(scenario, planner, sink=sink)
    vo_cfg = cfg.planner.vo
    checked = 0
    for f in sink.frames:
        if f.diagnostics is None or f.diagnostics.vo is None:
            continue
        d = f.diagnostics.vo
        cones = vo.velocity_obstacles(
            f.position, sc.robot_radius, f.obstacle_centers, sc.obstacle_radii, sc.obstacle_velocities,
            horizon=vo_cfg.horizon, margin=vo_cfg.margin,
        )
        if d.fallback in ("none", "widened"):
            assert not vo.in_union(d.chosen[None, :], cones)[0], f.step
            checked += 1
        else:  # the fallback is only taken when the sampled RAV is empty
            assert d.rav.shape[0] == 0, f.step
        assert np.hypot(*d.chosen) <= sc.max_speed + 1e-9
        assert np.hypot(*(d.chosen - f.velocity)) <= sc.max_accel * cfg.sim.dt + 1e-9
    assert checked > 20


def test_mv_at_rest_behind_a_wide_wall_turns_away_instead_of_standing_still():
    """Zero velocity is safe but is not a way out: the wedge is widened (VOConfig.accept_stop)."""
    from research.config import GoalConfig, RobotConfig, ScenarioConfig, SimConfig, VOConfig, WallConfig
    from research.planners.vo import VOPlanner

    sc = build_scenario(ScenarioConfig(
        name="wall", robot=RobotConfig(start=[0.0, 0.0]), goal=GoalConfig(position=[3.0, 0.0]),
        walls=[WallConfig(start=[0.8, -2.0], end=[0.8, 2.0], radius=0.1)], max_time=30.0,
    ))
    stand = simulate(sc, VOPlanner(VOConfig(accept_stop=True), "mv"), SimConfig(), np.random.default_rng(0))
    turn = simulate(sc, VOPlanner(VOConfig(accept_stop=False), "mv"), SimConfig(), np.random.default_rng(0))
    assert stand.outcome == "stuck" and np.allclose(stand.positions, sc.start)
    assert turn.outcome == "reached" and turn.clearance.min() > 0
