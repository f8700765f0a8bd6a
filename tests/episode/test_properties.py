"""Property-based tests of every registered planner and of whole episodes.

Random scenes (hypothesis): 0-12 disc obstacles of radius 0.05-1.5 m in a 10 m
box, static or moving at up to 3 x the robot's max_speed; robot radius
0.05-0.5 m, max_speed 0.1-2 m/s, max_accel 0.1-5 m/s^2, dt 0.01-0.2 s.
Obstacles are placed anywhere in the box, around the robot (touching,
overlapping or a little off its surface), across the start-goal line (where
potential fields have their local minima) and on the goal, so the hard cases
come up in every run rather than by luck.

1. Limits: for every planner, on single observations (stateful planners driven
   into their second mode) and along short episodes, the command is finite and
   |command| <= max_speed; VO commands (vo_tg, vo_mv, MVVO steps of
   iapf_mvvo) are also within max_accel * dt of the current velocity. The
   executed velocities respect both limits and no position is NaN.
2. Degenerate geometry gives a finite command and no exception.
3. MV picks a velocity outside every cone whenever a dense sampling of RV
   holds one.
4. In static scenes vo_mv never collides, nor does iapf_mvvo during MVVO.
5. Same scene and seed: identical episodes, for every planner.

The tests of the VO geometry itself (cones, membership, TG/MV against brute
force) are in test_velocity_obstacle.py and are not repeated here. Episodes
call research.episode.simulate.simulate directly, so the CLI's tunnelling check of dt
(run.check_time_step) does not apply: the properties must hold without it.

Every test is derandomized and database-free, so CI sees the same examples on
every run. Velocities are compared with TOL = 1e-9 [m/s].
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from tests import oracles as vo
from research.config import GoalConfig, ObstacleConfig, RobotConfig, ScenarioConfig, SimConfig
from research.planners import REGISTRY, build_planner
from research.planners.base import Observation
from research.world.scenario import ScenarioError, build_scenario
from research.episode.simulate import simulate
from tests.conftest import Frames, compose_run

TOL = 1e-9  # [m/s]
PLANNERS = sorted(REGISTRY)
VO_PLANNERS = ("vo_tg", "vo_mv")
BOX = 10.0  # [m] side of the square that holds robot, goal and obstacle centres
MAX_OBSTACLES = 12

COMMON = dict(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def hsettings(n: int):
    return settings(max_examples=n, **COMMON)


# ---------------------------------------------------------------------------
# Planners from the project's own configs (conf/planner, conf/gains)
# ---------------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def run_config(name: str):
    return compose_run([f"planner={name}"])[1]


def planner_config(
    name: str, *, stuck_window: float | None = None, horizon: float | None = None,
    safety_horizon: float | None = None,
):
    """The planner's composed config, optionally with another stuck window,
    VO horizon or hybrid safety horizon (a copy: the cached config is never
    modified). None keeps the configured value."""
    p = run_config(name).planner
    if stuck_window is not None and hasattr(p, "stuck"):
        p = dataclasses.replace(p, stuck=dataclasses.replace(p.stuck, window=stuck_window))
    if horizon is not None and hasattr(p, "vo"):
        p = dataclasses.replace(p, vo=dataclasses.replace(p.vo, horizon=horizon))
    if safety_horizon is not None and hasattr(p, "hybrid"):
        p = dataclasses.replace(p, hybrid=dataclasses.replace(p.hybrid, safety_horizon=safety_horizon))
    return p


def make_planner(name: str, **kw):
    return build_planner(planner_config(name, **kw), run_config(name).gains)


def is_vo_step(name: str, mode: str) -> bool:
    return name in VO_PLANNERS or (name == "iapf_mvvo" and mode == "mvvo")


def speed(v) -> float:
    v = np.asarray(v, dtype=float)
    return float(np.hypot(v[..., 0], v[..., 1]))


# ---------------------------------------------------------------------------
# Strategies
# ---------------------------------------------------------------------------

coord = st.floats(0.0, BOX, allow_nan=False, allow_infinity=False)
angle = st.floats(0.0, 2.0 * math.pi, allow_nan=False, allow_infinity=False)
fraction = st.one_of(st.just(0.0), st.just(1.0), st.floats(0.0, 1.0))


@st.composite
def limits(draw):
    """(robot_radius, max_speed, max_accel, dt)."""
    return (
        draw(st.floats(0.05, 0.5)),
        draw(st.floats(0.1, 2.0)),
        draw(st.floats(0.1, 5.0)),
        draw(st.floats(0.01, 0.2)),
    )


def polar(magnitude: float, theta: float) -> np.ndarray:
    return magnitude * np.array([math.cos(theta), math.sin(theta)])


@st.composite
def robot_velocity(draw, max_speed: float, at_rest: bool = False) -> np.ndarray:
    """A velocity in the max_speed disc (0 and full speed included)."""
    if at_rest:
        return np.zeros(2)
    v = polar(draw(fraction) * max_speed, draw(angle))
    s = speed(v)
    return v * (max_speed / s) if s > max_speed else v


@st.composite
def obstacle_velocity(draw, max_speed: float, moving: bool) -> np.ndarray:
    """Zero, or up to 3 x max_speed (exactly max_speed is a frequent choice)."""
    if not moving or not draw(st.booleans()):
        return np.zeros(2)
    factor = draw(st.one_of(st.just(1.0), st.floats(0.0, 3.0)))
    return polar(factor * max_speed, draw(angle))


@st.composite
def obstacles(draw, position, goal, robot_radius, max_speed, *, moving=True, max_n=MAX_OBSTACLES):
    """Lists (centres (N, 2), radii (N,), velocities (N, 2)).

    Placement: "box" uniform in the box; "near_robot" at a surface gap of
    -0.05..1.5 m from the robot (overlap and touching included); "on_line"
    across the start-goal segment, up to 1.5 m off it; "near_goal" covering
    or next to the goal."""
    n = draw(st.integers(0, max_n))
    centres, radii, vels = [], [], []
    to_goal = goal - position
    length = speed(to_goal)
    normal = np.array([-to_goal[1], to_goal[0]]) / length if length > 0 else np.array([0.0, 1.0])
    for _ in range(n):
        r = draw(st.floats(0.05, 1.5))
        where = draw(st.sampled_from(["box", "near_robot", "on_line", "near_goal"]))
        if where == "box":
            c = np.array([draw(coord), draw(coord)])
        elif where == "near_robot":
            gap = draw(st.one_of(st.just(0.0), st.floats(-0.05, 1.5)))
            c = position + polar(r + robot_radius + gap, draw(angle))
        elif where == "on_line":
            c = position + draw(st.floats(0.0, 1.0)) * to_goal + draw(st.floats(-1.5, 1.5)) * normal
        else:
            c = goal + polar(draw(st.floats(0.0, r + 0.5)), draw(angle))
        centres.append(c)
        radii.append(r)
        vels.append(draw(obstacle_velocity(max_speed, moving)))
    return (
        np.array(centres, dtype=float).reshape(-1, 2),
        np.array(radii, dtype=float),
        np.array(vels, dtype=float).reshape(-1, 2),
    )


def bounds_of(position, goal, centres, radii) -> np.ndarray:
    """The same box build_scenario computes: everything, grown by 1 m."""
    pts = np.vstack([position, goal, centres - radii[:, None], centres + radii[:, None]])
    return np.concatenate([pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0])


def observation(position, velocity, goal, radius, max_speed, max_accel, dt, centres, radii, vels, tolerance=0.1):
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    vels = np.asarray(vels, dtype=float).reshape(-1, 2)
    return Observation(
        time=0.0,
        dt=float(dt),
        position=np.asarray(position, dtype=float),
        velocity=np.asarray(velocity, dtype=float),
        radius=float(radius),
        max_speed=float(max_speed),
        max_accel=float(max_accel),
        goal=np.asarray(goal, dtype=float),
        goal_tolerance=float(tolerance),
        obstacle_centers=centres,
        obstacle_radii=radii,
        obstacle_velocities=vels,
        obstacle_groups=np.arange(radii.shape[0]),
        bounds=bounds_of(position, goal, centres, radii),
    )


@st.composite
def observations(draw, moving=True, max_n=MAX_OBSTACLES):
    radius, max_speed, max_accel, dt = draw(limits())
    position = np.array([draw(coord), draw(coord)])
    goal = np.array([draw(coord), draw(coord)])
    v = draw(robot_velocity(max_speed))
    c, r, u = draw(obstacles(position, goal, radius, max_speed, moving=moving, max_n=max_n))
    return observation(position, v, goal, radius, max_speed, max_accel, dt, c, r, u)


def _start_clear(c, r, start, robot_radius) -> bool:
    """Both the validator's and the loop's arithmetic see no overlap at the
    start. (They used to round differently: see
    test_validator_and_collision_check_agree_on_a_touching_start.)"""
    build = np.linalg.norm(c[None, :] - start, axis=1) - r - robot_radius
    loop = np.sqrt(np.sum(np.square(start - c[None, :]), axis=-1)) - (r + robot_radius)
    return bool(build[0] >= 0.0 and loop[0] >= 0.0)


def _goal_clear(c, r, goal) -> bool:
    return not bool(np.linalg.norm(c[None, :] - goal, axis=1)[0] < r)


def make_valid(start, goal, robot_radius, centres, radii, vels):
    """Shrink the discs a scenario would reject (start overlap; goal inside a
    static disc) to touch the start (or goal) exactly; a disc that would shrink
    below 0.05 m is dropped. Touching starts and goals on a disc surface, the
    hard cases, are kept."""
    keep_c, keep_r, keep_u = [], [], []
    for c, r, u in zip(centres, radii, vels):
        limit = np.hypot(*(c - start)) - robot_radius
        if not np.any(u):
            limit = min(limit, np.hypot(*(c - goal)))
        r = min(r, limit)
        if r < 0.05:
            continue
        while not (_start_clear(c, r, start, robot_radius) and (np.any(u) or _goal_clear(c, r, goal))):
            r = np.nextafter(r, 0.0)
        keep_c.append(c), keep_r.append(r), keep_u.append(u)
    return (
        np.array(keep_c, dtype=float).reshape(-1, 2),
        np.array(keep_r, dtype=float),
        np.array(keep_u, dtype=float).reshape(-1, 2),
    )


@st.composite
def scenarios(draw, *, moving=True, at_rest=False, steps=40):
    """(Scenario, SimConfig) of a random valid scene lasting `steps` control steps."""
    radius, max_speed, max_accel, dt = draw(limits())
    start = np.array([draw(coord), draw(coord)])
    goal = np.array([draw(coord), draw(coord)])
    v0 = draw(robot_velocity(max_speed, at_rest=at_rest))
    c, r, u = draw(obstacles(start, goal, radius, max_speed, moving=moving))
    c, r, u = make_valid(start, goal, radius, c, r, u)
    cfg = ScenarioConfig(
        name="property",
        robot=RobotConfig(
            start=start.tolist(), radius=radius, max_speed=max_speed, max_accel=max_accel,
            start_velocity=v0.tolist(),
        ),
        goal=GoalConfig(position=goal.tolist(), tolerance=draw(st.floats(0.01, 0.5))),
        obstacles=[
            ObstacleConfig(center=ci.tolist(), radius=float(ri), velocity=ui.tolist()) for ci, ri, ui in zip(c, r, u)
        ],
        max_time=steps * dt,
    )
    return build_scenario(cfg), SimConfig(dt=dt)


# ---------------------------------------------------------------------------
# Driving a planner, checking a command
# ---------------------------------------------------------------------------




def check_command(name, planner, obs, command, diag):
    """The step's command is a finite (2,) velocity within max_speed, equal to
    the one in the diagnostics; a VO step also stays within max_accel * dt of
    the current velocity (RV, eq. 4). A failure means the planner asks for a
    velocity the robot cannot have (or NaN, which the loop refuses)."""
    command = np.asarray(command, dtype=float)
    assert command.shape == (2,)
    assert np.all(np.isfinite(command)), (name, command)
    assert diag.mode in planner.modes, (name, diag.mode)
    np.testing.assert_array_equal(diag.command, command)
    assert speed(command) <= obs.max_speed + TOL, (name, diag.mode, speed(command), obs.max_speed)
    if diag.forces is not None:
        assert np.all(np.isfinite(diag.forces.attractive)) and np.all(np.isfinite(diag.forces.repulsive)), name
    if diag.vo is not None:
        np.testing.assert_array_equal(diag.vo.chosen, command)
    if is_vo_step(name, diag.mode):
        dv = speed(command - obs.velocity)
        assert dv <= obs.max_accel * obs.dt + TOL, (name, diag.mode, dv, obs.max_accel * obs.dt)


def drive(name, planner, obs, seed=0, extra=2):
    """reset, then step on the same observation (time advancing). A planner
    that has more than one mode stands still long enough for its stuck
    detector to fire, so its second mode (SA, MVVO) is stepped too. Every
    command is checked; returns [(command, diagnostics)]."""
    state = planner.reset(obs, np.random.default_rng(seed))
    n = 1 + extra
    if len(planner.modes) > 1:
        n = int(round(planner_config(name).stuck.window / obs.dt)) + 3 + extra
    out, switched = [], None
    for k in range(n):
        o = dataclasses.replace(obs, time=k * obs.dt)
        command, state, diag = planner.step(o, state)
        check_command(name, planner, o, command, diag)
        out.append((command, diag))
        if switched is None and diag.mode != planner.modes[0]:
            switched = k
        if switched is not None and k >= switched + extra:
            break
    if len(planner.modes) > 1:
        # the drive must reach the second mode, or it tested only the first
        assert switched is not None, (name, [d.mode for _, d in out][-3:])
    return out


def check_episode(sc, sim, ep):
    """Executed velocities respect RV (|v| <= max_speed, |dv| <= max_accel dt)
    and no position is NaN. A failure means the loop let a velocity through
    that the robot cannot have."""
    assert np.all(np.isfinite(ep.positions))
    assert np.all(np.isfinite(ep.velocities))
    assert np.all(np.hypot(*ep.velocities.T) <= sc.max_speed + TOL)
    dv = np.hypot(*np.diff(ep.velocities, axis=0).T)
    assert np.all(dv <= sc.max_accel * sim.dt + TOL), float(dv.max(initial=0.0))
    assert ep.positions.shape == ep.velocities.shape == (ep.steps + 1, 2)


# ---------------------------------------------------------------------------
# 1. Limits on single observations and along episodes
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", PLANNERS)
@hsettings(60)
@given(obs=observations())
def test_single_observation_command_is_finite_and_reachable(name, obs):
    # Fails if a planner raises, returns NaN/inf, exceeds max_speed, or (VO
    # steps) asks for more than max_accel * dt of velocity change.
    drive(name, make_planner(name), obs)


@pytest.mark.parametrize("name", PLANNERS)
@hsettings(40)
@given(case=scenarios(steps=40), seed=st.integers(0, 2**32 - 1))
def test_episode_commands_and_executed_velocities_respect_the_limits(name, case, seed):
    # Fails if any step of a 40-step episode raises, any command breaks the
    # limits of check_command (v_current being the velocity at that frame),
    # or any executed velocity / position breaks check_episode.
    sc, sim = case
    planner, sink = make_planner(name), Frames()
    ep = simulate(sc, planner, sim, np.random.default_rng(seed), seed=seed, sink=sink)
    event(f"outcome={ep.outcome}")
    for f in sink.frames:
        if f.diagnostics is None:
            continue
        obs = Observation(
            f.time, sim.dt, f.position, f.velocity, sc.robot_radius, sc.max_speed, sc.max_accel, sc.goal,
            sc.goal_tolerance, f.obstacle_centers, sc.obstacle_radii, sc.obstacle_velocities,
            sc.obstacle_groups, sc.bounds,
        )
        check_command(name, planner, obs, f.diagnostics.command, f.diagnostics)
    check_episode(sc, sim, ep)


# ---------------------------------------------------------------------------
# 2. Degenerate geometry
# ---------------------------------------------------------------------------

DEGENERATE = [
    "at_goal",
    "moving_obstacle_on_goal",
    "coincident_obstacles",
    "zero_relative_velocity",
    "touching",
    "slightly_overlapping",
    "no_obstacles",
    "centred_on_robot",
]

dyadic = st.integers(0, 64 * 10).map(lambda k: k / 64.0)  # exact in binary: sums stay exact


@st.composite
def degenerate_observations(draw, case: str):
    """One degenerate observation of the given case, with 0-3 random other
    obstacles (none for "no_obstacles")."""
    radius, max_speed, max_accel, dt = draw(limits())
    position = np.array([draw(coord), draw(coord)])
    goal = np.array([draw(coord), draw(coord)])
    v = draw(robot_velocity(max_speed))
    c, r, u = [], [], []
    if case == "at_goal":
        goal = position.copy()
    elif case == "moving_obstacle_on_goal":
        c, r = [goal.copy()], [draw(st.floats(0.05, 1.5))]
        u = [polar(draw(st.floats(0.01, 3.0)) * max_speed, draw(angle))]
    elif case == "coincident_obstacles":
        ci = draw(st.sampled_from(["on_line", "box"]))
        ci = position + draw(st.floats(0.0, 1.0)) * (goal - position) if ci == "on_line" else np.array([draw(coord), draw(coord)])
        ri, ui = draw(st.floats(0.05, 1.5)), draw(obstacle_velocity(max_speed, True))
        c, r, u = [ci, ci.copy()], [ri, ri], [ui, ui.copy()]
    elif case == "zero_relative_velocity":
        v = draw(robot_velocity(max_speed))
        ri = draw(st.floats(0.05, 1.5))
        c, r, u = [position + polar(ri + radius + draw(st.floats(0.0, 2.0)), draw(angle))], [ri], [v.copy()]
    elif case in ("touching", "slightly_overlapping"):
        # dyadic rationals: |c - p| == r + R holds exactly in floating point
        position = np.array([draw(dyadic), draw(dyadic)])
        radius = draw(st.integers(4, 32)) / 64.0  # 0.0625..0.5
        ri = draw(st.integers(4, 96)) / 64.0  # 0.0625..1.5
        axis = np.array(draw(st.sampled_from([(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)])))
        d = ri + radius
        if case == "slightly_overlapping":
            d -= draw(st.sampled_from([1e-12, 1e-9, 1e-6, 1e-3, 0.02]))
        c, r, u = [position + d * axis], [ri], [draw(obstacle_velocity(max_speed, True))]
        if case == "touching":
            assert np.hypot(*(c[0] - position)) - ri - radius == 0.0
    elif case == "centred_on_robot":
        c, r, u = [position.copy()], [draw(st.floats(0.05, 1.5))], [draw(obstacle_velocity(max_speed, True))]
    if case != "no_obstacles":
        ec, er, eu = draw(obstacles(position, goal, radius, max_speed, max_n=3))
        c, r, u = list(c) + list(ec), list(r) + list(er), list(u) + list(eu)
    return observation(position, v, goal, radius, max_speed, max_accel, dt, c, r, u)


@pytest.mark.parametrize("case", DEGENERATE)
@pytest.mark.parametrize("name", PLANNERS)
@hsettings(12)
@given(data=st.data())
def test_degenerate_geometry_gives_a_defined_command(name, case, data):
    # Fails if a planner raises or returns NaN/inf (or breaks the limits) on
    # a degenerate configuration: divisions by a zero distance, a zero
    # relative velocity, a zero goal offset, coincident discs.
    obs = data.draw(degenerate_observations(case))
    drive(name, make_planner(name), obs)


# ---------------------------------------------------------------------------
# 3. MV's choice is outside every cone whenever RAV is not empty
# ---------------------------------------------------------------------------


def dense_rv(obs: Observation) -> np.ndarray:
    """About 16 000 velocities covering RV (Eq. 4) from the current velocity."""
    return vo.reachable_velocity_samples(
        obs.velocity, obs.max_speed, obs.max_accel, obs.dt, n_headings=360, n_speeds=45
    )


@pytest.mark.parametrize("name", ["vo_mv", "iapf_mvvo"])
@hsettings(120)
@given(obs=observations(), horizon=st.one_of(st.none(), st.floats(0.2, 10.0)))
def test_mv_choice_is_outside_every_cone_when_a_safe_velocity_exists(name, obs, horizon):
    # Fails if some sampled reachable velocity is outside the VO union (so
    # RAV is not empty) and MV still picks one inside a cone: the planner
    # would steer into a predicted collision it could have avoided.
    # horizon None: the planner's configured (untruncated) cones.
    planner = make_planner(name, horizon=horizon)
    cfg = planner_config(name, horizon=horizon).vo
    steps = drive(name, planner, obs, extra=0)
    command, diag = steps[-1]
    assert diag.mode in ("mv", "mvvo")
    cones = vo.velocity_obstacles(
        obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities,
        horizon=cfg.horizon, margin=cfg.margin,
    )
    samples = dense_rv(obs)
    safe = ~vo.in_union(samples, cones)
    event(f"safe sample exists={bool(safe.any())}, fallback={diag.vo.fallback}")
    if safe.any():
        assert not vo.in_union(np.asarray(command)[None, :], cones)[0], (diag.vo.fallback, command)


# ---------------------------------------------------------------------------
# 4. No collision in static scenes (vo_mv; iapf_mvvo during MVVO)
# ---------------------------------------------------------------------------

# The paper's 5.1-like trap (READING-NOTES): a local minimum of the fields.
TRAP_KW = dict(
    start=[-1.5, -1.5], goal=[1.5, 1.5], obstacles=[([0.5, 0.0], 0.3), ([0.0, 0.5], 0.3)],
    radius=0.2, max_speed=0.5, max_accel=1.0, dt=0.05,
)


def static_scenario(start, goal, obstacles, radius, max_speed, max_accel, dt, steps):
    cfg = ScenarioConfig(
        name="trap",
        robot=RobotConfig(start=start, radius=radius, max_speed=max_speed, max_accel=max_accel),
        goal=GoalConfig(position=goal),
        obstacles=[ObstacleConfig(center=c, radius=r) for c, r in obstacles],
        max_time=steps * dt,
    )
    return build_scenario(cfg), SimConfig(dt=dt)


@hsettings(60)
@given(case=scenarios(moving=False, at_rest=True, steps=80))
def test_vo_mv_never_collides_in_static_scenes(case):
    # Fails if vo_mv, starting at rest outside every disc among static discs,
    # ever touches an obstacle. With untruncated cones the velocity kept from
    # the last step is still outside every static cone one step later, so RAV
    # is never empty and MV must always have a collision-free answer.
    sc, sim = case
    ep = simulate(sc, make_planner("vo_mv"), sim, np.random.default_rng(0))
    event(f"outcome={ep.outcome}")
    assert ep.outcome != "collision"
    assert np.all(ep.clearance >= 0.0), float(ep.clearance.min())


@hsettings(60)
@given(
    case=scenarios(moving=False, at_rest=True, steps=120),
    window=st.sampled_from([None, 0.25, 1.0]),
    safety_horizon=st.sampled_from([None, 0.0]),
)
@example(case=static_scenario(steps=200, **TRAP_KW), window=None, safety_horizon=None)
@example(case=static_scenario(steps=200, **TRAP_KW), window=None, safety_horizon=0.0)
def test_iapf_mvvo_never_collides_during_mvvo_in_static_scenes(case, window, safety_horizon):
    # Fails if a step taken in MVVO mode ends with the robot touching an
    # obstacle (clearance[k + 1] < 0 for mode_index[k] == mvvo). Shorter stuck
    # windows (0.25 s, 1 s; None = the configured 2 s) make MVVO take over
    # from IAPF in mid-motion, the hard hand-over; safety_horizon 0 is the
    # paper's hybrid (MVVO only when stuck), None the configured
    # collision-risk switch. Collisions in IAPF mode are not this property's
    # business (see the report) and are only counted.
    sc, sim = case
    planner = make_planner("iapf_mvvo", stuck_window=window, safety_horizon=safety_horizon)
    ep = simulate(sc, planner, sim, np.random.default_rng(0))
    mvvo = planner.modes.index("mvvo")
    steps = np.flatnonzero(ep.mode_index[:-1] == mvvo)
    event(f"mvvo steps > 0: {steps.size > 0}")
    if ep.outcome == "collision" and ep.mode_index[ep.steps - 1] != mvvo:
        event("collision in IAPF mode")
    assert np.all(ep.clearance[steps + 1] >= 0.0), (steps[ep.clearance[steps + 1] < 0.0], ep.clearance.min())


def test_iapf_mvvo_trap_example_does_engage_mvvo():
    # The explicit example above exercises MVVO: if the trap did not trap,
    # the property would test only IAPF there.
    sc, sim = static_scenario(steps=200, **TRAP_KW)
    ep = simulate(sc, make_planner("iapf_mvvo"), sim, np.random.default_rng(0))
    assert np.any(ep.mode_index == 1)


# ---------------------------------------------------------------------------
# 5. Determinism
# ---------------------------------------------------------------------------

def assert_same_episode(a, b):
    """Every field of the two Episodes is equal, arrays element for element,
    except compute_us: wall-clock time per step, never reproducible."""
    for f in dataclasses.fields(a):
        if f.name == "compute_us":
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name
    assert a.compute_us.shape == b.compute_us.shape


@pytest.mark.parametrize("name", PLANNERS)
@hsettings(20)
@given(
    case=st.one_of(scenarios(steps=80), scenarios(moving=False, steps=80)),
    seed=st.integers(0, 2**32 - 1),
    window=st.sampled_from([None, 0.25]),
)
def test_same_scene_and_seed_give_identical_episodes(name, case, seed, window):
    # Fails on any hidden non-determinism: global RNG use, state shared
    # between runs or kept in the planner object, iteration over unordered
    # containers. window 0.25 s makes the hybrids switch (iapf_sa then draws
    # from the generator) within the 80 steps; static scenes end less often
    # in an early collision, so more of them reach the second mode.
    sc, sim = case
    runs = [
        simulate(sc, make_planner(name, stuck_window=window), sim, np.random.default_rng(seed), seed=seed)
        for _ in range(2)
    ]
    event(f"modes used: {sorted(set(runs[0].mode_index.tolist()))}")
    assert_same_episode(*runs)


def test_iapf_sa_episode_depends_on_the_seed():
    # The determinism property above is only meaningful for iapf_sa if the
    # seeded generator is actually used: two seeds differ in the trap.
    sc, sim = static_scenario(steps=300, **TRAP_KW)
    a, b = (simulate(sc, make_planner("iapf_sa"), sim, np.random.default_rng(s), seed=s) for s in (0, 1))
    assert np.any(a.mode_index == 1)
    assert not np.array_equal(a.positions, b.positions)


# ---------------------------------------------------------------------------
# Found by the properties above (kept out of them, see the report)
# ---------------------------------------------------------------------------


@hsettings(200)
@given(
    x=st.floats(-5, 5), y=st.floats(-5, 5), r=st.floats(0.05, 1.0), robot=st.floats(0.05, 0.5),
    angle=st.floats(0, 2 * np.pi),
)
def test_validator_and_collision_check_agree_on_a_touching_start(x, y, r, robot, angle):
    # Was a bug: build_scenario computed |c - s| - r - R, the loop
    # |s - c| - (r + R); the two round differently, and a start the validator
    # accepted was a "collision" at step 1 although the robot moved away.
    # Now one arithmetic: accepted <=> clearance at t = 0 is >= 0, and a robot
    # moving away from a disc it touches does not collide.
    start = np.array([x, y]) + (r + robot) * np.array([np.cos(angle), np.sin(angle)])
    cfg = ScenarioConfig(
        name="touch", robot=RobotConfig(start=start.tolist(), radius=robot),
        goal=GoalConfig(position=(start + 3.0 * (start - [x, y]) / (r + robot)).tolist()),
        obstacles=[ObstacleConfig(center=[x, y], radius=r)], max_time=1.0,
    )
    try:
        sc = build_scenario(cfg)
    except ScenarioError:
        return  # rejected: rounding put the start inside, and the loop agrees (below)
    ep = simulate(sc, make_planner("iapf"), SimConfig(dt=0.05), np.random.default_rng(0))
    assert ep.clearance[0] >= 0.0
    assert ep.outcome != "collision"
