"""The gallery of section 3.2.3's problems (conf/scenario/<name>.yaml): each
scenario shows its problem with the current planners.

Every episode is deterministic (iapf_sa draws from the seeded generator), so
the tests assert outcomes and measured properties of the trajectories. The
header of each YAML says what each planner does there and why; the tests
below check exactly those statements. Some of them record a limitation of the
current planners (iapf_mvvo rounds the barrier instead of using the corridor):
if such a test fails because a planner got better, update the YAML header with
the test.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from research.config import StuckConfig
from research.planners import build_planner
from research.world.scenario import build_scenario
from research.episode.simulate import simulate
from research.maths.stuck import LOCAL_MINIMUM, OSCILLATION, StuckDetector, count_reversals
from tests.conftest import compose_run

STUCK = StuckConfig()  # the detector's defaults: 2 s window, cos < -0.9, steps > 1e-4 m
UNIT = ("gains.velocity_mode=unit",)
SA_SEEDS = (0, 1, 2)


@lru_cache(maxsize=None)
def run(scenario: str, planner: str, seed: int = 0, overrides: tuple[str, ...] = ()):
    """(Scenario, Episode) of one planner on one gallery scenario."""
    _, cfg = compose_run([f"scenario={scenario}", f"planner={planner}", *overrides])
    sc = build_scenario(cfg.scenario)
    ep = simulate(sc, build_planner(cfg.planner, cfg.gains), cfg.sim, np.random.default_rng(seed), seed=seed)
    return sc, ep


def speed(ep) -> float:
    """Speed on arrival at the last frame [m/s]."""
    return float(np.hypot(*ep.velocities[-1]))


def window(ep) -> np.ndarray:
    """The last stuck-detector window of positions (41, 2)."""
    n = StuckDetector(STUCK, ep.dt).window_steps + 1
    return ep.positions[-n:]


def reversals(positions: np.ndarray) -> int:
    return count_reversals(positions, STUCK.reversal_cos, STUCK.min_step)


def detector_verdict(ep) -> str | None:
    """What the stuck detector says about the last window of the trajectory."""
    det = StuckDetector(STUCK, ep.dt)
    w = window(ep)
    state = det.reset(w[0])
    reason = None
    for p in w[1:]:
        state, reason = det.update(state, p)
    return reason


def first_reason(ep) -> str:
    assert ep.events, f"{ep.planner} never switched mode"
    return ep.events[0][2]


def path_length(positions: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(positions, axis=0).T)))


# --------------------------------------------------------------------------
# the outcome of every planner on every scenario, and no collisions
# --------------------------------------------------------------------------

EXPECTED = {
    #                      apf      iapf     iapf_sa    iapf_mvvo  vo_tg      vo_mv
    "local_minimum":      ("stuck", "stuck", "timeout", "reached", "stuck",   "reached"),
    "oscillation":        ("stuck", "stuck", "timeout", "reached", "stuck",   "reached"),
    "narrow_corridor":    ("stuck", "stuck", "timeout", "reached", "reached", "reached"),
    "goal_near_obstacle": ("stuck", "stuck", None,      "reached", "stuck",   "reached"),
    "u_trap":             ("stuck", "stuck", "timeout", "reached", "stuck",   "reached"),
}
PLANNERS = ("apf", "iapf", "iapf_sa", "iapf_mvvo", "vo_tg", "vo_mv")
CASES = [
    (scenario, planner, seed, outcome)
    for scenario, outcomes in EXPECTED.items()
    for planner, outcome in zip(PLANNERS, outcomes)
    for seed in (SA_SEEDS if planner == "iapf_sa" else (0,))
]


@pytest.mark.parametrize("scenario,planner,seed,outcome", CASES)
def test_outcome_and_no_collision(scenario, planner, seed, outcome):
    sc, ep = run(scenario, planner, seed)
    if outcome is not None:  # None: seed-dependent, tested on its own below
        assert ep.outcome == outcome
    assert ep.clearance.min() >= 0.0  # nobody touches an obstacle in the gallery
    if ep.outcome != "reached":
        assert ep.distance_to_goal.min() > sc.goal_tolerance


# --------------------------------------------------------------------------
# local_minimum (Fig. 6)
# --------------------------------------------------------------------------


@pytest.mark.parametrize("planner", ["apf", "iapf"])
def test_local_minimum_fields_stop_at_rest_in_front_of_the_pair(planner):
    sc, ep = run("local_minimum", planner)
    assert ep.outcome == "stuck"
    x, y = ep.positions[-1]
    assert y == 0.0  # attraction and repulsion are collinear: nothing moves it off the line
    assert x < -1.0  # in front of the pair (disc centres on x = 0, radius 1)
    assert ep.clearance.min() > 0.4  # at a distance, not in contact
    assert speed(ep) < 0.01  # at rest ...
    assert reversals(window(ep)) == 0  # ... not oscillating
    assert detector_verdict(ep) == LOCAL_MINIMUM
    # iapf's eq. 15 is much flatter than eq. 12: it stops farther out
    if planner == "iapf":
        assert ep.clearance[-1] > 1.2


@pytest.mark.parametrize("planner", ["apf", "iapf"])
def test_local_minimum_is_a_minimum_not_a_saddle(planner):
    """Started 0.6 m off the symmetry line, the robot is still trapped, and
    pulled back towards the line: the equilibrium attracts sideways too."""
    y0 = 0.6
    sc, ep = run("local_minimum", planner, 0, (f"scenario.robot.start=[-3.5,{y0}]",))
    assert ep.outcome == "stuck"
    x, y = ep.positions[-1]
    assert x < -1.0
    assert abs(y) < 0.75 * y0
    assert ep.distance_to_goal.min() > 4.0


def test_local_minimum_iapf_mvvo_escapes_through_mvvo_and_reaches():
    sc, ep = run("local_minimum", "iapf_mvvo")
    assert ep.outcome == "reached"
    assert first_reason(ep) == LOCAL_MINIMUM
    assert [e[1] for e in ep.events[:2]] == ["mvvo", "iapf"]  # trapped, then escaped
    assert ep.clearance.min() > 0.0
    # it went round the outside of one disc: where it crosses x = 0 it is
    # beyond the disc's far side (|y| = 2.1 m) plus the robot radius
    P = ep.positions
    crossing = np.flatnonzero((P[:-1, 0] < 0.0) & (P[1:, 0] >= 0.0))
    assert crossing.size == 1
    assert abs(P[crossing[0], 1]) > 2.1 + 0.2


# --------------------------------------------------------------------------
# oscillation (Fig. 7)
# --------------------------------------------------------------------------


def test_oscillation_apf_chatters_in_front_of_the_obstacle():
    sc, ep = run("oscillation", "apf")
    assert ep.outcome == "stuck"
    w = window(ep)
    assert reversals(w) >= 20  # of 39 step pairs: it reverses almost every step
    assert detector_verdict(ep) == OSCILLATION
    amplitude = w[:, 0].max() - w[:, 0].min()
    assert 1e-3 < amplitude < 0.05
    assert np.all(w[:, 1] == 0.0)  # back and forth along the line, Fig. 7
    assert np.all(w[:, 0] < -0.7)  # in front of the disc (surface at -0.5, robot radius 0.2)
    assert ep.clearance.min() > 0.1


def test_oscillation_iapf_settles_with_proportional_velocity():
    """The default velocity mode damps it: iapf comes to rest (a local minimum)."""
    sc, ep = run("oscillation", "iapf")
    assert ep.outcome == "stuck"
    assert speed(ep) < 0.01
    assert reversals(window(ep)) == 0
    assert detector_verdict(ep) == LOCAL_MINIMUM
    for planner in ("iapf_mvvo", "iapf_sa"):
        assert first_reason(run("oscillation", planner)[1]) == LOCAL_MINIMUM


def test_oscillation_iapf_oscillates_with_unit_velocity():
    sc, ep = run("oscillation", "iapf", 0, UNIT)
    assert ep.outcome == "stuck"
    w = window(ep)
    assert reversals(w) >= 4
    assert detector_verdict(ep) == OSCILLATION
    amplitude = w[:, 0].max() - w[:, 0].min()
    assert 0.02 < amplitude < 0.3
    assert np.all(w[:, 1] == 0.0)
    assert ep.clearance.min() > 0.5


def test_oscillation_hybrids_detect_oscillation_with_unit_velocity():
    sc, ep = run("oscillation", "iapf_mvvo", 0, UNIT)
    assert first_reason(ep) == OSCILLATION
    assert ep.events[0][1] == "mvvo"
    assert ep.outcome == "reached"
    assert ep.clearance.min() > 0.0
    for seed in SA_SEEDS:
        sc, ep = run("oscillation", "iapf_sa", seed, UNIT)
        assert first_reason(ep) == OSCILLATION
        assert ep.events[0][1] == "sa"
        assert ep.clearance.min() > 0.0


# --------------------------------------------------------------------------
# narrow_corridor
# --------------------------------------------------------------------------

CORRIDOR_X = (0.0, 2.0)  # [m] the corridor walls run along y = +-0.4 between these
CORRIDOR_Y = 0.4


def in_corridor(positions: np.ndarray) -> np.ndarray:
    x, y = positions[:, 0], positions[:, 1]
    return (x >= CORRIDOR_X[0]) & (x <= CORRIDOR_X[1]) & (np.abs(y) < CORRIDOR_Y)


def test_narrow_corridor_is_passable():
    _, cfg = compose_run(["scenario=narrow_corridor"])
    side = [w for w in cfg.scenario.walls if w.start[1] == w.end[1]]  # the two corridor walls
    assert len(side) == 2
    gap = abs(side[0].start[1] - side[1].start[1]) - side[0].radius - side[1].radius
    assert gap == pytest.approx(0.6)
    assert gap > 2.0 * cfg.scenario.robot.radius


@pytest.mark.parametrize("planner", ["apf", "iapf"])
def test_narrow_corridor_fields_stop_in_front_of_the_mouth(planner):
    sc, ep = run("narrow_corridor", planner)
    assert ep.outcome == "stuck"
    x, y = ep.positions[-1]
    assert x < -0.5 and y == 0.0
    assert speed(ep) < 0.01


@pytest.mark.parametrize("seed", SA_SEEDS)
def test_narrow_corridor_iapf_sa_does_not_get_through(seed):
    sc, ep = run("narrow_corridor", "iapf_sa", seed)
    assert ep.outcome == "timeout"
    assert any(e[1] == "sa" for e in ep.events)  # it did anneal
    assert ep.positions[:, 0].max() < 0.0  # never past the barrier line
    assert not in_corridor(ep.positions).any()


@pytest.mark.parametrize("planner", ["vo_mv", "vo_tg"])
def test_narrow_corridor_vo_goes_down_the_corridor(planner):
    sc, ep = run("narrow_corridor", planner)
    assert ep.outcome == "reached"
    assert ep.clearance.min() > 0.05
    inside = in_corridor(ep.positions)
    assert inside.sum() * ep.dt > 3.0  # 2 m at 0.5 m/s: it used the corridor
    assert path_length(ep.positions) < 7.5  # about the straight 7 m


def test_narrow_corridor_iapf_mvvo_reaches_round_the_barrier_not_through_it():
    sc, ep = run("narrow_corridor", "iapf_mvvo")
    assert ep.outcome == "reached"
    assert ep.clearance.min() > 0.0
    assert not in_corridor(ep.positions).any()
    assert np.abs(ep.positions[:, 1]).max() > 6.0  # round the end of the barrier
    # the first MVVO leg heads for the mouth, but control returns to IAPF
    # well outside it
    (k_trap, m1, r1), (k_back, m2, r2) = ep.events[:2]
    assert (m1, r1, m2, r2) == ("mvvo", LOCAL_MINIMUM, "iapf", "escaped")
    assert ep.positions[k_trap:k_back + 1, 0].max() < -1.0
    assert ep.positions[k_back, 0] > ep.positions[k_trap, 0] + 0.4


def test_narrow_corridor_a_wide_one_lets_iapf_through():
    """The control: the same barrier with a 3 m wide corridor does not trap
    iapf, so it is the narrowness (against eq. 15's 1 m decay) that does."""
    w = 1.6  # corridor walls at y = +-1.6: 3.0 m free
    walls = (
        f"scenario.walls=[{{start:[0.0,{w}],end:[0.0,6.0]}},{{start:[0.0,-{w}],end:[0.0,-6.0]}},"
        f"{{start:[0.0,{w}],end:[2.0,{w}]}},{{start:[0.0,-{w}],end:[2.0,-{w}]}}]"
    )
    sc, ep = run("narrow_corridor", "iapf", 0, (walls,))
    assert ep.outcome == "reached"
    assert ep.clearance.min() > 0.0


# --------------------------------------------------------------------------
# goal_near_obstacle
# --------------------------------------------------------------------------


def goal_clearance(sc) -> float:
    """Clearance of the robot standing on the goal [m]."""
    return float(np.min(np.hypot(*(sc.obstacle_centers - sc.goal).T) - sc.obstacle_radii) - sc.robot_radius)


def test_goal_near_obstacle_goal_is_close_but_reachable():
    sc, ep = run("goal_near_obstacle", "vo_mv")
    assert 0.0 < goal_clearance(sc) <= 0.1 + 1e-9
    assert ep.outcome == "reached"  # and vo_mv does reach it
    assert ep.clearance.min() > 0.05
    straight = np.hypot(*(sc.goal - sc.start)) - sc.goal_tolerance
    assert path_length(ep.positions) < straight + 0.1


@pytest.mark.parametrize("planner", ["apf", "iapf"])
def test_goal_near_obstacle_fields_stop_short_of_the_goal(planner):
    sc, ep = run("goal_near_obstacle", planner)
    assert ep.outcome == "stuck"
    assert ep.distance_to_goal.min() > 0.5  # never near the tolerance circle (0.1 m)
    assert ep.distance_to_goal[-1] > 0.5
    assert speed(ep) < 0.03
    if planner == "iapf":
        # at rest on the disc's radius through the goal, beyond the goal:
        # exp(-d) = xi at d = ln 2 from the surface
        x, y = ep.positions[-1]
        assert speed(ep) < 0.01
        assert abs(y) < 0.05
        assert ep.clearance[-1] == pytest.approx(np.log(2.0), abs=0.02)
        assert x > sc.goal[0] + 0.5


def test_goal_near_obstacle_iapf_mvvo_reaches_after_one_escape():
    """MVVO takes over where IAPF rests short of the goal and hands back only
    once the robot is closer to the goal than where it was trapped (HybridConfig)."""
    sc, ep = run("goal_near_obstacle", "iapf_mvvo")
    assert ep.outcome == "reached"
    assert [(m, r) for _, m, r in ep.events] == [("mvvo", LOCAL_MINIMUM), ("iapf", "escaped")]
    k_trap, k_back = ep.events[0][0], ep.events[1][0]
    assert ep.distance_to_goal[k_back] <= ep.distance_to_goal[k_trap] - 0.5
    assert ep.clearance.min() > 0.0


def test_goal_near_obstacle_iapf_sa_mostly_fails():
    """The paper (3.2.3): with the goal very close to an obstacle, APF with SA
    "may not be able to reach it". Here most seeds time out."""
    outcomes = [run("goal_near_obstacle", "iapf_sa", seed)[1].outcome for seed in SA_SEEDS]
    assert outcomes.count("timeout") >= 2 and "collision" not in outcomes


def test_goal_near_obstacle_vo_tg_never_moves():
    sc, ep = run("goal_near_obstacle", "vo_tg")
    assert ep.outcome == "stuck"
    assert path_length(ep.positions) == 0.0


# --------------------------------------------------------------------------
# u_trap
# --------------------------------------------------------------------------

U_X = (-2.5, 1.0)  # [m] open end, base (wall centre lines)
U_Y = 1.5


def inside_u(positions: np.ndarray) -> np.ndarray:
    x, y = positions[:, 0], positions[:, 1]
    return (x > U_X[0]) & (x < U_X[1]) & (np.abs(y) < U_Y)


@pytest.mark.parametrize("planner", ["apf", "iapf"])
def test_u_trap_fields_stuck_inside(planner):
    sc, ep = run("u_trap", planner)
    assert ep.outcome == "stuck"
    assert inside_u(ep.positions).all()
    x, y = ep.positions[-1]
    assert y == 0.0 and x > sc.start[0] + 1.0  # pulled up to the base wall, on the axis
    assert speed(ep) < 0.01
    assert detector_verdict(ep) == LOCAL_MINIMUM


def test_u_trap_iapf_mvvo_leaves_through_the_opening_and_reaches():
    """MV's +-60 deg wedge holds only velocities into the walls; with
    VOConfig.accept_stop = False (standing still is no way out) it is widened
    until it holds the opening behind the robot."""
    sc, ep = run("u_trap", "iapf_mvvo")
    assert ep.outcome == "reached"
    assert ep.clearance.min() > 0.0
    assert [(m, r) for _, m, r in ep.events] == [("mvvo", LOCAL_MINIMUM), ("iapf", "escaped")]
    k_trap, k_back = ep.events[0][0], ep.events[1][0]
    assert inside_u(ep.positions[: k_trap + 1]).all()  # trapped inside
    # out through the open end (away from the goal), then round the outside
    assert ep.positions[k_trap:k_back, 0].min() < U_X[0]
    assert not inside_u(ep.positions[k_back:]).any()


def test_u_trap_with_accept_stop_mvvo_holds_the_robot_at_rest():
    """The same planner with accept_stop = True: the stop is MV's choice in
    the wedge, the wedge is never widened, and MVVO parks the robot in the U."""
    sc, ep = run("u_trap", "iapf_mvvo", 0, ("planner.vo.accept_stop=true",))
    assert ep.outcome == "timeout"
    assert [(m, r) for _, m, r in ep.events] == [("mvvo", LOCAL_MINIMUM)]
    assert inside_u(ep.positions).all()
    tail = ep.velocities[-int(5.0 / ep.dt):]
    assert np.hypot(*tail.T).max() < 1e-9


def test_u_trap_vo_tg_never_moves_and_vo_mv_gets_out():
    sc, ep = run("u_trap", "vo_tg")
    assert ep.outcome == "stuck"
    assert path_length(ep.positions) == 0.0
    sc, ep = run("u_trap", "vo_mv")
    assert ep.outcome == "reached"
    assert ep.positions[:, 0].min() < U_X[0]  # out through the open end


@pytest.mark.parametrize("seed", SA_SEEDS)
def test_u_trap_iapf_sa_anneals_but_does_not_reach(seed):
    sc, ep = run("u_trap", "iapf_sa", seed)
    assert ep.outcome == "timeout"
    assert ep.events and ep.events[0][1:] == ("sa", LOCAL_MINIMUM)
    assert inside_u(ep.positions[: ep.events[0][0] + 1]).all()  # trapped inside first

