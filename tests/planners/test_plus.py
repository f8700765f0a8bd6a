"""IAPF-MVVO+ (research/planners/iapf_mvvo_plus.py): each rule against a hand
computation or an invariant, the rules switched off give back the paper's
hybrid step for step, and the rules' inputs reach the log."""

import functools
import math
from dataclasses import replace

import numpy as np
import pytest

from research.config import (
    GainsConfig, GoalConfig, HybridConfig, ObstacleConfig, PlusConfig, RobotConfig, ScenarioConfig, SimConfig,
    StuckConfig, VOConfig,
)
from research.episode.simulate import simulate
from research.planners import build_planner
from research.planners.base import Observation
from research.planners.iapf_mvvo import IAPFMVVO
from research.planners.iapf_mvvo_plus import NO_PROGRESS, IAPFMVVOPlus, PlusState, ramp_contact, speed_by_ttc
from research.planners.vo import VOPlanner, choose_velocity, collides_before_goal, goal_entry_time, for_decision
from research.run import run
from research.world.scenario import build_scenario
from tests import oracles
from tests.conftest import Frames, compose_run

RADIUS, MARGIN = 0.2, 0.02


def observation(position=(0.0, 0.0), velocity=(0.0, 0.0), goal=(10.0, 0.0), centers=(), radii=(), velocities=(),
                time=0.0, max_accel=1.0):
    n = len(radii)
    return Observation(
        time=time, dt=0.05, position=np.array(position, float), velocity=np.array(velocity, float), radius=RADIUS,
        max_speed=0.5, max_accel=max_accel, goal=np.array(goal, float), goal_tolerance=0.1,
        obstacle_centers=np.array(centers, float).reshape(n, 2), obstacle_radii=np.array(radii, float),
        obstacle_velocities=np.array(velocities, float).reshape(n, 2) if len(velocities) else np.zeros((n, 2)),
        obstacle_groups=np.arange(n), bounds=np.array([-20.0, -20.0, 20.0, 20.0]),
    )


@functools.cache
def shipped():
    """The planner config conf/planner/iapf_mvvo_plus.yaml gives IAPF-MVVO+."""
    return compose_run(["planner=iapf_mvvo_plus"])[1].planner


def plus(vo=None, **rules) -> IAPFMVVOPlus:
    vo = shipped().vo if vo is None else vo
    return IAPFMVVOPlus(GainsConfig(), StuckConfig(), vo, shipped().hybrid, PlusConfig(**rules))


# -- rule 3: the speed rule ------------------------------------------------


def test_speed_rule_keeps_full_speed_while_the_way_is_clear_and_the_time_to_collision_once_it_is_not():
    cfg = VOConfig()
    # a disc of radius 0.5 (inflated 0.72) centred 3 m ahead: 2.28 m at 0.5 m/s is 4.56 s > 2 s
    far = observation(centers=[(3.0, 0.0)], radii=[0.5])
    command, ttc = speed_by_ttc(far, np.array([1.0, 0.0]), cfg, 2.0)
    assert ttc == pytest.approx(4.56) and command == pytest.approx([0.5, 0.0])
    # centred 1.5 m ahead: 0.78 m, 1.56 s at full speed -> 0.5 * 1.56 / 2 = 0.39 m/s, whose own ttc is 2 s
    near = observation(centers=[(1.5, 0.0)], radii=[0.5])
    command, ttc = speed_by_ttc(near, np.array([2.0, 0.0]), cfg, 2.0)
    assert ttc == pytest.approx(1.56) and command == pytest.approx([0.39, 0.0])
    assert oracles.entry_time(command, oracles.velocity_obstacles(
        near.position, RADIUS, near.obstacle_centers, near.obstacle_radii, near.obstacle_velocities,
        margin=MARGIN)) == pytest.approx(2.0)


def test_speed_rule_ignores_an_obstacle_beyond_the_goal_with_goal_aware_truncation():
    obs = observation(goal=(0.5, 0.0), centers=[(1.3, 0.0)], radii=[0.5])  # arrival after 0.4 m, contact after 0.58 m
    full = speed_by_ttc(obs, np.array([1.0, 0.0]), VOConfig(goal_truncation=True), 2.0)[0]
    slowed = speed_by_ttc(obs, np.array([1.0, 0.0]), VOConfig(), 2.0)[0]
    assert full == pytest.approx([0.5, 0.0]) and slowed[0] == pytest.approx(0.5 * 1.16 / 2.0)


def test_a_force_pointing_away_from_the_goal_keeps_the_proportional_map():
    # a disc right in front, close: the field pushes the robot back; at full
    # speed backwards it would flee the trap's mouth
    obs = observation(goal=(3.0, 0.0), centers=[(0.9, 0.0)], radii=[0.3])
    planner = plus()
    command, forces, rules = planner._iapf(obs)
    assert float(np.dot(forces.total, obs.goal - obs.position)) < 0
    assert rules == {}  # the speed rule did not run
    assert math.hypot(*command) < 0.5


# -- rule 1 and 2 in research.planners.vo -----------------------------------


def test_goal_entry_time_by_hand():
    obs = observation(goal=(2.0, 0.0))
    assert goal_entry_time(np.array([0.5, 0.0]), obs) == pytest.approx(1.9 / 0.5)
    assert goal_entry_time(np.array([0.0, 0.5]), obs) == math.inf
    assert goal_entry_time(np.array([-0.5, 0.0]), obs) == math.inf
    # within the tolerance (0.1 m) already: 0, whichever way it moves
    assert goal_entry_time(np.array([-0.5, 0.0]), observation(goal=(0.05, 0.0))) == 0.0


def test_vo_mv_drives_straight_at_a_goal_in_front_of_an_obstacle_only_with_goal_aware_truncation():
    sc = build_scenario(ScenarioConfig(
        name="goal_before_disc", robot=RobotConfig(start=[0.0, 0.0]), goal=GoalConfig(position=[3.0, 0.0]),
        obstacles=[ObstacleConfig(center=[3.9, 0.0], radius=0.6)], max_time=40.0,
    ))
    plain = simulate(sc, VOPlanner(VOConfig(), "mv"), SimConfig(), np.random.default_rng(0))
    cut = simulate(sc, VOPlanner(VOConfig(goal_truncation=True), "mv"), SimConfig(), np.random.default_rng(0))
    assert cut.outcome == "reached"
    assert np.abs(cut.positions[:, 1]).max() < 1e-9  # straight down the axis
    assert plain.outcome != "reached" or plain.times[-1] > cut.times[-1] + 2.0
    assert cut.clearance.min() > 0


def test_the_moving_horizon_leaves_out_exactly_the_discs_out_of_reach():
    # moving away at 0.25 m/s from 2 m of gap: 8 s to reach; coming at 0.25: 2/0.75 = 2.67 s; static: kept
    obs = observation(centers=[(3.0, 0.0), (3.0, 0.0), (0.0, 3.0)], radii=[0.78] * 3,
                      velocities=[(0.25, 0.0), (-0.25, 0.0), (0.0, 0.0)])
    kept, left_out = for_decision(obs, VOConfig(moving_horizon=3.0))
    assert left_out == 1 and kept.obstacle_velocities.tolist() == [[-0.25, 0.0], [0.0, 0.0]]
    kept, left_out = for_decision(obs, VOConfig(moving_horizon=2.5))
    assert left_out == 2 and kept.obstacle_velocities.tolist() == [[0.0, 0.0]]
    assert for_decision(obs, VOConfig()) == (obs, 0)


def test_the_moving_margin_inflates_the_moving_discs_kept_and_counts_for_their_reach():
    # the same three discs: moving away, 2 m of gap, 8 s to reach; with 0.5 m more radius 1.5 m, 6 s
    obs = observation(centers=[(3.0, 0.0), (3.0, 0.0), (0.0, 3.0)], radii=[0.78] * 3,
                      velocities=[(0.25, 0.0), (-0.25, 0.0), (0.0, 0.0)])
    assert for_decision(obs, VOConfig(moving_horizon=7.0))[1] == 1
    kept, left_out = for_decision(obs, VOConfig(moving_horizon=7.0, moving_margin=0.5))
    assert left_out == 0 and kept.obstacle_radii.tolist() == [1.28, 1.28, 0.78]
    kept, left_out = for_decision(obs, VOConfig(moving_margin=0.5))  # no moving horizon: only the margin
    assert left_out == 0 and kept.obstacle_radii.tolist() == [1.28, 1.28, 0.78]
    static = replace(obs, obstacle_velocities=np.zeros((3, 2)))
    assert for_decision(static, VOConfig(moving_margin=0.5)) == (static, 0)


def test_with_a_moving_margin_mv_keeps_it_from_every_moving_disc():
    # discs ahead of a robot at speed: MV's safe answer, held, passes every moving disc at least margin +
    # moving_margin from its surface (the oracle's entry time with each moving disc grown by the moving
    # margin); without the margin, MV's answer grazes the discs it turns past, inside that distance
    rng = np.random.default_rng(0)
    extra, grazed, checked = 0.1, 0, 0
    for _ in range(30):
        n = 3
        obs = observation(velocity=(0.45, 0.0), goal=(5.0, 0.0), centers=rng.uniform((1.5, -0.8), (3.0, 0.8), (n, 2)),
                          radii=rng.uniform(0.1, 0.4, n), velocities=rng.normal(0.0, 0.15, (n, 2)))
        discs = oracles.velocity_obstacles(obs.position, RADIUS, obs.obstacle_centers, obs.obstacle_radii + extra,
                                           obs.obstacle_velocities, margin=MARGIN)
        velocity, diag = choose_velocity(obs, VOConfig(moving_margin=extra), "mv")
        plain, plain_diag = choose_velocity(obs, VOConfig(), "mv")
        if diag.fallback == "none":
            checked += 1
            assert math.isinf(oracles.entry_time(velocity, discs))
        if plain_diag.fallback == "none":
            grazed += not math.isinf(oracles.entry_time(plain, discs))
    assert checked >= 10 and grazed >= 5


@pytest.mark.parametrize("seed", range(8))
def test_a_goal_ray_answer_is_safe_until_the_robot_reaches_the_goal(seed):
    rng = np.random.default_rng(seed)
    n = 6
    obs = observation(velocity=rng.uniform(-0.3, 0.3, 2), goal=rng.uniform(1.0, 3.0, 2),
                      centers=rng.uniform(-1.0, 5.0, (n, 2)), radii=rng.uniform(0.1, 0.4, n),
                      velocities=rng.normal(0.0, 0.2, (n, 2)))
    far = np.hypot(*obs.obstacle_centers.T) > obs.obstacle_radii + RADIUS + MARGIN
    obs = replace(obs, obstacle_centers=obs.obstacle_centers[far], obstacle_radii=obs.obstacle_radii[far],
                  obstacle_velocities=obs.obstacle_velocities[far], obstacle_groups=np.arange(int(far.sum())))
    for strategy in ("tg", "mv"):
        velocity, diag = choose_velocity(obs, VOConfig(goal_truncation=True), strategy)
        if diag.fallback == "goal_ray":
            assert not collides_before_goal(velocity, obs, VOConfig(goal_truncation=True))
            discs = oracles.velocity_obstacles(obs.position, RADIUS, obs.obstacle_centers, obs.obstacle_radii,
                                               obs.obstacle_velocities, margin=MARGIN)
            assert oracles.entry_time(velocity, discs) >= goal_entry_time(velocity, obs) - 1e-9


# -- rules 4 and 5: the MVVO-mode detector and the back-off ------------------


def test_no_progress_in_mvvo_widens_the_wedge_then_hands_the_robot_back_to_iapf():
    planner = plus(VOConfig(), progress_window=1.0, progress_distance=0.25)
    obs = observation(goal=(5.0, 0.0))
    state = PlusState("mvvo", planner.reset(obs, None).stuck, obs.position, 5.0, 0.0, 1.0, -math.inf,
                      ((0.0, 5.0),), 0)
    events, halves, modes = [], [], []
    for k in range(1, 50):  # the robot held in place: no progress at all
        _, state, diag = planner.step(replace(obs, time=k * obs.dt), state)
        events.append(diag.event)
        modes.append(diag.mode)
        if diag.vo is not None:
            halves.append(diag.vo.half_angle)
    fired = [e for e in events if e]
    assert fired[:2] == [f"{NO_PROGRESS}, widen", f"{NO_PROGRESS}, iapf"]
    assert events.index(fired[0]) == 19  # after one full window of 1 s (20 steps of 0.05 s)
    assert halves[0] == pytest.approx(math.pi / 3) and halves[19] == pytest.approx(2 * math.pi / 3)
    assert modes[39] == "iapf"


def test_an_escape_undone_soon_doubles_the_next_dwell_and_a_long_stay_in_iapf_resets_it():
    planner = plus(chatter_window=3.0, max_dwell=8.0)
    obs = observation(goal=(5.0, 0.0))
    base = planner.reset(obs, None)
    soon = replace(base, escaped_at=9.0, dwell=2.0)
    _, state, _ = planner._enter_mvvo(replace(obs, time=10.0), soon, base.stuck, True, "local_minimum")
    assert state.dwell == 4.0
    capped = replace(base, escaped_at=9.0, dwell=6.0)
    assert planner._enter_mvvo(replace(obs, time=10.0), capped, base.stuck, True, "x")[1].dwell == 8.0
    late = replace(base, escaped_at=5.0, dwell=4.0)
    assert planner._enter_mvvo(replace(obs, time=10.0), late, base.stuck, True, "x")[1].dwell == 1.0
    off = IAPFMVVOPlus(GainsConfig(), StuckConfig(), VOConfig(), HybridConfig(), PlusConfig(backoff=False))
    assert off._enter_mvvo(replace(obs, time=10.0), soon, base.stuck, True, "x")[1].dwell == 1.0


# -- rule 6: evasion -------------------------------------------------------


def test_the_ramp_contact_of_a_reversal_towards_a_disc_ahead_by_hand():
    # at 0.5 m/s towards a disc whose inflated surface is 0.1 m ahead, commanded
    # backwards: 0.05 m/s less a step (dt 0.05), so the robot covers
    # 0.0225, 0.0425, 0.06, 0.075, 0.0875, 0.0975 m by t = 0.3 s, then at
    # 0.15 m/s the last 0.0025 m in 1/60 s; it stops after 0.1125 m at most
    back = np.array([[-0.5, 0.0]])
    near = observation(velocity=(0.5, 0.0), centers=[(0.82, 0.0)], radii=[0.5])
    assert ramp_contact(near, back, 3.0, MARGIN)[0] == pytest.approx(0.3 + 1.0 / 60.0, abs=1e-12)
    far = observation(velocity=(0.5, 0.0), centers=[(0.84, 0.0)], radii=[0.5])
    assert ramp_contact(far, back, 3.0, MARGIN)[0] == math.inf
    # holding the velocity instead: the disc's surface at 0.1 m / 0.5 m/s, within the horizon only
    hold = np.array([[0.5, 0.0]])
    assert ramp_contact(near, hold, 3.0, MARGIN)[0] == pytest.approx(0.2, abs=1e-12)
    assert ramp_contact(near, hold, 0.19, MARGIN)[0] == math.inf


@pytest.mark.parametrize("seed", range(6))
def test_the_ramp_contact_is_the_first_contact_of_the_loops_path_sampled_finely(seed):
    rng = np.random.default_rng(seed)
    n = 10
    centers = rng.uniform(-2.0, 2.0, (n, 2))
    radii = rng.uniform(0.1, 0.5, n)
    clear = np.hypot(*centers.T) > radii + RADIUS + MARGIN + 0.05  # the robot starts clear of every disc
    centers, radii = centers[clear], radii[clear]
    obs = observation(velocity=tuple(rng.uniform(-0.3, 0.3, 2)), centers=centers, radii=radii,
                      velocities=rng.uniform(-0.4, 0.4, (len(radii), 2)))
    targets = rng.uniform(-0.5, 0.5, (40, 2))
    got = ramp_contact(obs, targets, 3.0, MARGIN)
    discs = oracles.velocity_obstacles(obs.position, RADIUS, obs.obstacle_centers, obs.obstacle_radii,
                                       obs.obstacle_velocities, margin=MARGIN)
    want = np.array([oracles.ramp_contact(obs.velocity, t, 0.5, obs.max_accel, obs.dt, discs, 3.0) for t in targets])
    assert np.isfinite(want).any() and np.isinf(want).any()  # both kinds of path are checked
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
    finite = np.isfinite(want)
    assert np.all(got[finite] <= want[finite] + 1e-12) and np.all(want[finite] - got[finite] <= obs.dt / 200 + 1e-12)


def test_evasion_heads_for_a_velocity_whose_path_to_it_stays_clear_when_nothing_reachable_is_safe():
    # at full speed 0.3 m from a disc's surface (ttc 0.6 s): every velocity
    # within one step (0.05 m/s) of the current one still hits it
    obs = observation(velocity=(0.5, 0.0), goal=(5.0, 0.0), centers=[(1.02, 0.0)], radii=[0.5])
    state = PlusState("mvvo", plus().reset(obs, None).stuck, None, math.inf, 0.0, 1.0, -math.inf, ((0.0, 5.0),))
    _, _, plain = plus(evade=False).step(obs, state)
    command, _, evaded = plus().step(obs, state)
    assert plain.vo.fallback == "max_ttc" and "evade" not in plain.rules
    assert evaded.rules["evade"] == 1.0 and evaded.rules["fallback_ttc"] < 3.0
    assert math.hypot(*command) <= 0.5 + 1e-12 and np.array_equal(evaded.vo.chosen, command)
    # the path the loop drives towards the command makes no contact within
    # the evasion horizon, by the fine-sampled oracle; holding on does
    discs = oracles.velocity_obstacles(obs.position, RADIUS, obs.obstacle_centers, obs.obstacle_radii,
                                       obs.obstacle_velocities, margin=MARGIN)
    assert evaded.rules["evade_contact"] == math.inf
    assert oracles.ramp_contact(obs.velocity, command, 0.5, obs.max_accel, obs.dt, discs, 3.0) == math.inf
    assert oracles.ramp_contact(obs.velocity, obs.velocity, 0.5, obs.max_accel, obs.dt, discs, 3.0) < 1.0
    # and of the clear paths it makes the most progress: no target of a
    # dense grid of the speed disc with a clear path heads faster at the goal
    grid = oracles.reachable_velocity_samples(np.zeros(2), 0.5, 10.0, 0.05, n_headings=90, n_speeds=12)
    clear = [t for t in grid if oracles.ramp_contact(obs.velocity, t, 0.5, obs.max_accel, obs.dt, discs, 3.0,
                                                     substeps=20) == math.inf]
    assert clear and command[0] >= max(t[0] for t in clear) - 0.05


def test_evasion_keeps_its_target_while_the_path_is_clear_and_lets_mv_decide_once_mv_has_a_clear_path():
    obs = observation(velocity=(0.5, 0.0), goal=(5.0, 0.0), centers=[(1.02, 0.0)], radii=[0.5])
    state = PlusState("mvvo", plus().reset(obs, None).stuck, None, math.inf, 0.0, 1.0, -math.inf, ((0.0, 5.0),))
    target, state, _ = plus().step(obs, state)
    assert np.array_equal(state.evading, target)
    # one step on, the loop has moved the robot towards the target: it keeps
    # heading there, though MV may now find something within reach
    v = obs.velocity + (target - obs.velocity) * min(1.0, 0.05 / math.hypot(*(target - obs.velocity)))
    moved = replace(obs, time=0.05, position=obs.position + v * obs.dt, velocity=v)
    command, kept, diag = plus().step(moved, state)
    assert np.array_equal(command, target) and np.array_equal(kept.evading, target) and diag.rules["evade"] == 1.0
    # the disc gone, MV's answer (straight at the goal) has a clear path: MV decides
    clear = replace(moved, obstacle_centers=np.zeros((0, 2)), obstacle_radii=np.zeros(0),
                    obstacle_velocities=np.zeros((0, 2)), obstacle_groups=np.zeros(0, dtype=int))
    command, released, diag = plus().step(clear, state)
    assert released.evading is None and "evade" not in diag.rules and command[0] > 0.0


# -- all rules off: the paper's hybrid --------------------------------------


@pytest.mark.parametrize("scenario", ["two_static", "static_and_moving", "u_trap"])
def test_with_every_rule_off_it_is_the_papers_hybrid_step_for_step(scenario):
    _, cfg = compose_run([f"scenario={scenario}", "planner=iapf_mvvo"])
    sc = build_scenario(cfg.scenario)
    p = cfg.planner
    paper = IAPFMVVO(cfg.gains, p.stuck, p.vo, p.hybrid)
    off = PlusConfig(speed_rule="force", mvvo_stuck=False, backoff=False, evade=False)
    rules_off = IAPFMVVOPlus(cfg.gains, p.stuck, p.vo, p.hybrid, off)
    a = simulate(sc, paper, cfg.sim, np.random.default_rng(0))
    b = simulate(sc, rules_off, cfg.sim, np.random.default_rng(0))
    assert a.outcome == b.outcome
    assert np.array_equal(a.positions, b.positions)
    assert [e[1:] for e in a.events] == [e[1:] for e in b.events]


def test_on_the_papers_scenarios_the_new_planner_is_faster_than_the_papers_hybrid():
    """docs/ablation.md's scenario table in small: IAPF-MVVO+ reaches each
    of these, without contact, sooner than the paper's hybrid."""
    for scenario in ("two_static", "u_trap", "goal_near_obstacle", "narrow_corridor"):
        times = {}
        for planner in ("iapf_mvvo", "iapf_mvvo_plus"):
            _, cfg = compose_run([f"scenario={scenario}", f"planner={planner}"])
            sc = build_scenario(cfg.scenario)
            ep = simulate(sc, build_planner(cfg.planner, cfg.gains), cfg.sim, np.random.default_rng(0))
            assert ep.outcome == "reached" and ep.clearance.min() > 0, (scenario, planner)
            times[planner] = ep.times[-1]
        assert times["iapf_mvvo_plus"] < times["iapf_mvvo"], scenario


def test_every_rule_has_its_inputs_in_the_diagnostics():
    _, cfg = compose_run(["scenario=static_and_moving", "planner=iapf_mvvo_plus"])
    sc = build_scenario(cfg.scenario)
    sink = Frames()
    simulate(sc, build_planner(cfg.planner, cfg.gains), cfg.sim, np.random.default_rng(0), sink=sink)
    names = set()
    for f in sink.frames:
        d = getattr(f, "diagnostics", None)
        if d is not None:
            names |= set(d.rules) | (set(d.vo.rules) if d.vo is not None else set())
    assert {"speed", "speed_ttc", "escalation", "dwell", "goal_travel", "cones_left_out"} <= names


# the design seeds of circle_crossing with 8 blind agents on which the
# shorter risk and evasion horizons (4 s and 3 s) collide (docs/ablation.md,
# "How it was designed")
CORNERED_WITH_SHORT_HORIZONS = (21, 34, 46, 77, 99)
# the design seeds with 10 blind agents on which a 2 s moving horizon collides
CLOSED_IN_WITH_A_SHORT_MOVING_HORIZON = (9, 16, 32, 35, 51)


def outcomes(scene, tmp_path, **variants):
    """Each variant's outcome (its overrides on top of plus) on ``scene``
    (overrides naming a family and a seed)."""
    outcome = {}
    for name, extra in variants.items():
        _, typed = compose_run(["variant=plus", "log.enabled=false", *scene, *extra])
        outcome[name] = run(typed, tmp_path / name, "")["outcome"]
    return outcome


def blind_crowd(seed, n_agents):
    """circle_crossing with n_agents blind agents."""
    return ["family=circle_crossing", f"family.n_agents={n_agents}", f"seed={seed}"]


@pytest.mark.parametrize("seed", CORNERED_WITH_SHORT_HORIZONS)
def test_the_long_horizons_keep_a_blind_crowd_from_cornering_the_robot(seed, tmp_path):
    """What HybridConfig.safety_horizon = 8 s and PlusConfig.evade_horizon =
    4 s are for: with 4 s and 3 s the robot hands back to the field, or
    evades too late, among 8 agents converging on the circle's centre."""
    outcome = outcomes(blind_crowd(seed, 8), tmp_path, plus=[],
                       short=["planner.hybrid.safety_horizon=4", "planner.plus.evade_horizon=3"])
    assert outcome == {"plus": "reached", "short": "collision"}


@pytest.mark.parametrize("seed", CLOSED_IN_WITH_A_SHORT_MOVING_HORIZON)
def test_the_moving_horizon_sees_a_converging_crowd_in_time(seed, tmp_path):
    """What VOConfig.moving_horizon = 3.5 s is for: with 2 s, MV leaves out
    the agents converging on the centre until the robot is closed in there."""
    outcome = outcomes(blind_crowd(seed, 10), tmp_path, plus=[], short=["planner.vo.moving_horizon=2"])
    assert outcome == {"plus": "reached", "short": "collision"}


# the robustness sweep's seeds (docs/robustness.md) on which the planner
# without its moving-disc margin collides on a Kalman tracker's estimates
# of centres measured with 1 cm of noise
TRACKED_INTO_A_DISC_WITHOUT_THE_MARGIN = (("crossing", 5), ("crossing", 19), ("random_clutter", 2),
                                          ("random_clutter", 8))


@pytest.mark.parametrize("family,seed", TRACKED_INTO_A_DISC_WITHOUT_THE_MARGIN)
def test_the_moving_margin_covers_the_error_of_tracked_obstacles(family, seed, tmp_path):
    """A tracker's velocity of a static disc is never exactly zero, so every
    disc counts as moving and VOConfig.moving_margin grows it: what keeps
    the decisions clear of the noisy centres the planner is given."""
    tracked = [f"family={family}", f"seed={seed}", "sensing.velocity=kalman", "sensing.position_std=0.01"]
    outcome = outcomes(tracked, tmp_path, plus=[], no_margin=["planner.vo.moving_margin=0"])
    assert outcome == {"plus": "reached", "no_margin": "collision"}
