"""The line a run prints (research.run.summary_line): each outcome says what
matters for it, and a path ratio names the bound it divides by."""

import numpy as np
import pytest

from research.run import run_episode, summary_line
from tests.conftest import compose_run


def metrics(**changes) -> dict:
    """A reached IAPF-MVVO run on two_static, the values of its metrics.json."""
    m = {"planner": "iapf_mvvo", "scenario": "two_static", "seed": 0, "outcome": "reached", "reached": True,
         "time_to_goal": 24.4, "sim_time": 24.4, "path_length": 9.8854, "min_clearance": 0.02, "collisions": 0,
         "collision_step": None, "mode_switches": 2, "optimal_path_length": 8.93,
         "optimal_path_kind": "shortest_path", "path_length_ratio": 1.1069}
    return {**m, **changes}


def not_reached(outcome: str, **changes) -> dict:
    return metrics(outcome=outcome, reached=False, time_to_goal=None, path_length_ratio=None, **changes)


@pytest.mark.parametrize("kind,ratio,shown", [
    ("shortest_path", 1.1069, "path 9.89 m (1.11 x the shortest path), "),
    ("straight_line", 1.0549, "path 9.89 m (1.05 x the straight line), "),
    ("none", None, "path 9.89 m, "),
])
def test_a_reached_run_names_the_bound_its_ratio_divides_by(kind, ratio, shown):
    line = summary_line(metrics(optimal_path_kind=kind, path_length_ratio=ratio,
                                optimal_path_length=None if ratio is None else 9.37))
    assert line == ("iapf_mvvo on two_static (seed 0): reached, time 24.40 s, " + shown
                    + "min clearance 0.020 m, mode switches 2")


def test_a_collision_says_when_with_which_obstacle_and_the_overlap():
    text = ("collision with obstacle 1 (radius 0.600 m) during step 40 -> 41 (t = 2.00 .. 2.05 s): "
            "overlap 0.0123 m, robot speed 0.500 m/s")
    m = not_reached("collision", sim_time=2.05, min_clearance=-0.0123, collisions=1, collision_step=41)
    line = summary_line(m, collision=(41, 1, text), distance_left=3.0)
    assert line == f"iapf_mvvo on two_static (seed 0): {text}; path 9.89 m, mode switches 2"
    # without the episode, what the metrics say: the time, the frame and the overlap
    assert summary_line(m) == ("iapf_mvvo on two_static (seed 0): collision at 2.05 s (frame 41), "
                               "overlap 0.0123 m; path 9.89 m, mode switches 2")


@pytest.mark.parametrize("outcome", ["stuck", "timeout"])
def test_a_run_that_did_not_arrive_says_how_long_it_ran_and_how_far_it_is(outcome):
    m = not_reached(outcome, sim_time=68.55, min_clearance=1.326, mode_switches=0)
    assert summary_line(m, distance_left=18.804) == (
        f"iapf_mvvo on two_static (seed 0): {outcome} after 68.55 s, 18.80 m from the goal, path 9.89 m, "
        "min clearance 1.326 m, mode switches 0")
    assert "from the goal" not in summary_line(m)  # only the episode knows the last distance


def test_the_line_of_real_runs_carries_the_collision_and_the_distance_left(tmp_path):
    # APF drives into obstacle 0 of gravity_imbalance (tests/episode/test_safety.py);
    # IAPF cut off after 3 s is still on its way
    _, apf = compose_run(["planner=apf", "scenario=gravity_imbalance", "log.enabled=false"])
    m, episode = run_episode(apf, tmp_path / "apf", "apf\n")
    line = summary_line(m, collision=episode.collision, distance_left=float(episode.distance_to_goal[-1]))
    assert m["outcome"] == "collision"
    assert line.startswith("apf on gravity_imbalance (seed 0): collision with obstacle 0 ") and "overlap" in line
    _, iapf = compose_run(["planner=iapf", "scenario=gravity_imbalance", "scenario.max_time=3",
                           "log.enabled=false"])
    m, episode = run_episode(iapf, tmp_path / "iapf", "iapf\n")
    left = float(np.hypot(*(episode.positions[-1] - np.array(iapf.scenario.goal.position))))
    line = summary_line(m, distance_left=float(episode.distance_to_goal[-1]))
    assert m["outcome"] == "timeout" and left > 0.5
    assert f"timeout after {m['sim_time']:.2f} s, {left:.2f} m from the goal" in line
