"""Typed configuration: one dataclass schema per Hydra config group.

The YAML files in ``conf/`` hold only values; these dataclasses hold the
types, the defaults and the reason for each default. They are registered in
Hydra's ConfigStore (``register_configs``) so that a wrong key or a wrong type
in any YAML, the user's own included, is rejected by Hydra with its usual
message. The composed ``DictConfig`` is turned into these objects once, at the
entry point (``to_run_config``); nothing below it sees a ``DictConfig``.

Units: metres [m], seconds [s], metres per second [m/s], radians [rad].
Forces are dimensionless "field units" (the paper gives none); the gain
``velocity_gain`` turns them into a velocity.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

class ConfigError(ValueError):
    """A config value that cannot be run; the message names the field, the
    value and what is allowed. The CLI prints it as one line and exits 2."""


# --------------------------------------------------------------------------
# scenario group
# --------------------------------------------------------------------------


@dataclass
class RobotConfig:
    start: list[float] = MISSING  # [m] (x, y)
    radius: float = 0.2  # [m] a small indoor robot; the paper gives no number
    max_speed: float = 0.5  # [m/s] v_max, the outer circle of RV
    max_accel: float = 1.0  # [m/s^2] RV: |v_new - v| <= max_accel * dt; stops from 0.5 m/s in 0.125 m
    start_velocity: list[float] = field(default_factory=lambda: [0.0, 0.0])  # [m/s]
    # [rad] the heading at t = 0 (REP-103: counter-clockwise from +x). None:
    # along start_velocity when it is non-zero, else towards the goal. It
    # steers a unicycle or differential drive (robot.kinematics) and points
    # the field of view (sensing.fov); a holonomic robot moves the same
    # whatever it is.
    start_heading: Optional[float] = None


@dataclass
class GoalConfig:
    position: list[float] = MISSING  # [m] (x, y)
    tolerance: float = 0.1  # [m] reached when |p_R - p_G| <= tolerance


BEHAVIOURS = ("constant_velocity", "orca", "social_force")


@dataclass
class ObstacleConfig:
    center: list[float] = MISSING  # [m] position at t = 0
    radius: float = MISSING  # [m]
    # [m/s] constant_velocity: the velocity it keeps; orca and social_force:
    # the velocity at t = 0
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0])
    # how it moves (research/world/agents.py): constant_velocity (the paper's
    # obstacles), orca (RVO2's ORCA through pyrvo) or social_force
    # (Helbing-Molnar); the last two walk to `goal` among every disc
    behaviour: str = "constant_velocity"
    goal: Optional[list[float]] = None  # [m] where an orca or social_force agent walks; None: it stays put
    # [m/s] an orca or social_force agent's speed limit and preferred speed;
    # None: the speed of `velocity`, or 1.0 m/s from rest (CrowdNav's human v_pref)
    max_speed: Optional[float] = None
    # whether an orca or social_force agent sees the robots; false: CrowdNav's
    # invisible-robot setting, the agent ignores every robot
    sees_robot: bool = True
    # false: an agent at its goal stops there; true: it turns back towards its
    # start, and back again, until the episode ends
    loop: bool = False


@dataclass
class RobotEntryConfig:
    """One more robot of a scene (``scenario.robots``): shaped like
    ``scenario.robot``, with its own goal and optionally its own planner."""

    start: list[float] = MISSING  # [m] (x, y)
    goal: GoalConfig = field(default_factory=GoalConfig)
    radius: float = 0.2  # [m] RobotConfig's default
    max_speed: float = 0.5  # [m/s] RobotConfig's default
    max_accel: float = 1.0  # [m/s^2] RobotConfig's default
    start_velocity: list[float] = field(default_factory=lambda: [0.0, 0.0])  # [m/s]
    start_heading: Optional[float] = None  # [rad] as scenario.robot.start_heading
    # a planner's name (conf/planner/NAME.yaml): this robot runs that planner
    # with its default config and its gains file; None: the run's planner=
    planner: Optional[str] = None


@dataclass
class WallConfig:
    """A straight wall, expanded into a chain of overlapping discs (section 2:
    any shape is a union of discs)."""

    start: list[float] = MISSING  # [m]
    end: list[float] = MISSING  # [m]
    radius: float = 0.1  # [m] half the wall's thickness


@dataclass
class ScenarioConfig:
    name: str = MISSING
    robot: RobotConfig = field(default_factory=RobotConfig)
    goal: GoalConfig = field(default_factory=GoalConfig)
    obstacles: list[ObstacleConfig] = field(default_factory=list)
    walls: list[WallConfig] = field(default_factory=list)
    # more robots beside `robot` (robot 0, whose goal is `goal`): robot i + 1
    # is robots[i]; each sees every other robot as a moving disc
    robots: list[RobotEntryConfig] = field(default_factory=list)
    max_time: float = 60.0  # [s] the episode ends as "timeout" after this
    # [m] (xmin, ymin, xmax, ymax). The workspace: SA's |F_avg| grid and the
    # figures' extent. None: the box around start, goal and obstacles grown by
    # `bounds_margin`.
    bounds: Optional[list[float]] = None
    bounds_margin: float = 1.0  # [m]
    # Distance between the centres of a wall's discs, as a fraction of the
    # wall radius. 0.5 keeps the chain's narrowest waist at
    # sqrt(1 - 0.25^2) = 97% of the radius, so the robot cannot slip between
    # two discs of a wall.
    wall_disc_spacing: float = 0.5
    # [discs] the most discs a scene may hold, obstacles and wall discs
    # together; a scene with more is refused before anything is expanded or
    # run. 10000: what the exact optimal-path bound is measured to handle
    # within 2 GB and a few minutes (docs/reference.md, "Limits"); its time
    # grows about as N^2, so raise this knowing that.
    max_discs: int = 10000
    description: str = ""


# --------------------------------------------------------------------------
# family group: procedural scenarios (research/world/families.py)
# --------------------------------------------------------------------------


@dataclass
class FamilyConfig:
    """A procedural scenario family, drawn from the run's seed by
    research.world.families.generate. One schema for all families; each family
    reads the fields it needs."""

    name: str = "random_clutter"  # one of FAMILIES
    size: float = 10.0  # [m] side of the square workspace, the scale of the hand-made scenarios
    n_obstacles: int = 12  # discs of random_clutter, crossing and crowd
    # random_clutter only: the fraction of the box covered by the discs
    # (which never overlap, so it is sum(pi r^2) / size^2). Overrides
    # n_obstacles. Random sequential packing jams near 0.5.
    density: Optional[float] = None
    radius_min: float = 0.2  # [m] as large as the robot
    radius_max: float = 0.6  # [m] the paper-like layouts' discs
    speed_min: float = 0.1  # [m/s] moving obstacles
    speed_max: float = 0.4  # [m/s] below the robot's max_speed, so it can get away
    robot_radius: float = 0.2  # [m] RobotConfig's default
    max_speed: float = 0.5  # [m/s]
    max_accel: float = 1.0  # [m/s^2]
    goal_tolerance: float = 0.1  # [m]
    clearance: float = 0.3  # [m] min free space kept around start and goal
    corridor_width: float = 1.0  # [m] corridor: free width between the wall surfaces
    # [s] None: 3 * |goal - start| / max_speed + 20 s (research.world.families.default_max_time).
    max_time: Optional[float] = None
    max_attempts: int = 200  # layouts drawn before InfeasibleFamily
    # circle_crossing and antipodal: agents or robots start on a circle of
    # this radius around the box's centre and walk to the antipodal point
    # [m]: CrowdNav's circle_radius (4 m)
    circle_radius: float = 4.0
    # [m] each start is moved by up to this much (uniform per axis), its goal
    # with it: CrowdNav's noise of +-0.5 v_pref m about each human's start
    circle_jitter: float = 0.5
    n_agents: int = 5  # circle_crossing: agents on the circle, CrowdNav's human_num
    agent_behaviour: str = "orca"  # circle_crossing: orca (CrowdNav's default humans) or social_force
    # [m/s] circle_crossing: the agents' preferred speed; below the robot's
    # max_speed as CrowdNav's v_pref equals its robot's, scaled to our slower robot
    agent_speed: float = 0.4
    agent_radius: float = 0.3  # [m] circle_crossing: CrowdNav's human radius
    # circle_crossing: whether the agents see the robot; false is CrowdNav's
    # default setting (robot.visible: false), where the robot must do all the avoiding
    agents_see_robot: bool = False
    n_robots: int = 4  # antipodal: robots on the circle, each to the opposite point



# --------------------------------------------------------------------------
# gains group: the potential-field constants
# --------------------------------------------------------------------------


@dataclass
class GainsConfig:
    """Constants of the potential fields (section 3). Which fields a planner
    reads is said next to each; planners without a potential field ignore
    them all."""

    # xi: attraction gain. Eq. 10 and 13: [field units per m]; eq. 14: the
    # constant magnitude of the attraction. 0.5 < eta: head-on, eq. 14 and 15
    # balance at a surface distance ln(eta / xi) = 0.69 m, not at contact.
    xi: float = 0.5
    # eta: repulsion gain. Eq. 11-12 (apf) and eq. 15 (iapf, where the paper
    # has no gain: eta = 1 is the paper's form).
    eta: float = 1.0
    # Attraction of the Improved APF: "eq14" (constant magnitude, the form the
    # paper uses) or "eq13" (conic outside a circle of radius d_goal, linear
    # inside it).
    attraction: str = "eq14"
    d_goal: float = 1.0  # [m] eq. 13's radius d
    # [m] eq. 11-12's influence distance d_max (apf): obstacles whose surface
    # is farther than this exert no force.
    d_max: float = 1.0
    # [m] optional cut-off for eq. 15 (iapf): None keeps the paper's
    # untruncated exponential.
    repulsion_cutoff: Optional[float] = None
    # [m] decay length of eq. 15. The paper's exponent is the bare surface
    # distance in metres: 1.0 is the paper's form.
    repulsion_length: float = 1.0
    # Force -> velocity command. "proportional": v = velocity_gain * F,
    # clipped to max_speed, so the robot slows where the forces cancel (the
    # behaviour the paper's 5.2 describes). "unit": v = max_speed * F / |F|.
    velocity_mode: str = "proportional"
    # [m/s per field unit]: with xi = 0.5 the robot cruises at 0.5 m/s
    # (the default max_speed) in the open.
    velocity_gain: float = 1.0


# --------------------------------------------------------------------------
# planner group: one schema per planner family
# --------------------------------------------------------------------------


@dataclass
class StuckConfig:
    """Local-minimum and oscillation detection (section 3.4.2)."""

    window: float = 2.0  # [s] history the detector looks at
    # [m] local minimum: displacement over the window below this. 0.2 m in
    # 2 s is 20% of v_max = 0.5 m/s: the robot has all but stopped.
    min_displacement: float = 0.2
    # Oscillation: consecutive step displacements are anti-parallel when the
    # cosine of their angle is below -reversal_cos.
    reversal_cos: float = 0.9
    min_reversals: int = 2  # anti-parallel pairs in the window that mean "oscillating"
    min_step: float = 1e-4  # [m] shorter steps are standing still, not reversing


@dataclass
class VOConfig:
    """Velocity Obstacle parameters (section 2)."""

    # [s] cone truncation. inf: the paper's untruncated cones.
    horizon: float = float("inf")
    # [m] added to every inflated radius, so a velocity on a cone edge does
    # not graze the obstacle surface to within rounding error.
    margin: float = 0.02
    # [rad] MV wedge half-angle around the goal direction (2.3.2); 60 deg
    # lets the robot round an obstacle that blocks the goal line.
    half_angle: float = 1.0471975511965976
    widen_step: float = 0.2617993877991494  # [rad] 15 deg per widening of an empty wedge
    # Whether standing still counts as a safe velocity of the wedge. False: a
    # wedge whose only safe velocity is zero is widened instead, so a robot at
    # rest in front of a wide obstacle turns away rather than staying put.
    accept_stop: bool = False
    n_headings: int = 72  # RAV samples logged and used by the max-TTC fallback
    n_speeds: int = 6
    # Goal-aware truncation (IAPF-MVVO+, docs/ablation.md): a cone is cut
    # where a collision could only come after the robot has reached the goal,
    # where the episode ends and it stops. It frees the goal ray behind which
    # obstacles lie (TG's answer, MV's when as fast as the wedge's best).
    # False: the paper's cones, which block the way to a goal in front of an
    # obstacle.
    goal_truncation: bool = False
    # [s] a per-obstacle horizon: a moving obstacle that no velocity within
    # max_speed can reach within this time is left out (its cone truncated
    # here misses RV entirely); static obstacles and the moving ones within
    # reach keep the cone of ``horizon``. inf: every cone as ``horizon`` says
    # (the paper's). Leaving a static obstacle's cone untruncated keeps MV
    # from crawling towards walls, which a short global horizon makes it do.
    moving_horizon: float = float("inf")
    # [m] added to the radius of every moving obstacle a VO decision keeps,
    # on top of ``margin`` (IAPF-MVVO+'s rule 7): a disc that turns towards
    # the robot at speed u closes u^2 / (2 max_accel) while the robot
    # accelerates to its speed, 0.08 m for a 0.4 m/s agent and 1 m/s^2, and
    # MV's answer otherwise grazes the cones it turns past. 0: the paper's
    # cones.
    moving_margin: float = 0.0


@dataclass
class SAConfig:
    """Simulated Annealing escape (section 3.4, eq. 17-19)."""

    t0: float = 1.0  # initial temperature T_0 [cost units]
    alpha: float = 0.9  # cooling rate of eq. 19, T_i = alpha * T_{i-1}
    # C < epsilon ends the escape (eq. 17 at its ideal 0). 5% of a typical
    # |F_avg| of about 1 (xi = 1).
    epsilon: float = 0.05
    # [m] candidates are drawn uniformly in this disc. 1 m, about the size of
    # the obstacles of the paper-like layouts: smaller discs re-enter the same
    # trap basin more often (measured on two_static: 8/8 seeds reach the goal
    # with 1.0 m, median 61 s; with 0.5 m, median 90 s).
    candidate_radius: float = 1.0
    reach_tolerance: float = 0.05  # [m] the robot has reached its SA waypoint
    # [m] a candidate's straight segment must keep this clearance from every
    # obstacle. The robot reaches a waypoint still moving (up to
    # sqrt(2 a tol) = 0.32 m/s) and the acceleration limit carries it up to
    # v^2 / 2a = 0.05 m past it before it turns: 0.15 m covers that with room.
    clearance_margin: float = 0.15
    max_iterations: int = 60  # a bound on one escape: back to IAPF after this many
    grid_resolution: float = 0.1  # [m] spacing of the |F_avg| grid over the workspace


@dataclass
class HybridConfig:
    """When IAPF-MVVO returns from MVVO to IAPF (the paper's Fig. 8 is missing)."""

    min_dwell: float = 1.0  # [s] hysteresis: stay in MVVO at least this long
    # [m] and until the robot is this far from where it was trapped, and this
    # much closer to the goal than it was there: a robot that has only
    # side-stepped the trap would fall back into it under IAPF.
    leave_distance: float = 0.5
    # [s] IAPF -> MVVO also when IAPF's own command would hit an obstacle
    # within this time (IAPF ignores obstacle velocities); 0 disables it (the
    # paper's hybrid, which switches only when stuck). 1 s: at 0.5 m/s plus an
    # obstacle at 0.4 m/s that is 0.9 m of warning, several times the 0.125 m
    # the robot needs to brake.
    safety_horizon: float = 1.0


@dataclass
class PlusConfig:
    """IAPF-MVVO+'s own rules (research/planners/iapf_mvvo_plus.py), each
    switchable for the ablation (docs/ablation.md). Its VO rules are
    VOConfig.goal_truncation and VOConfig.moving_horizon."""

    # IAPF's force -> velocity map. "ttc": along the force at the speed whose
    # time to collision is ``speed_horizon`` (full speed when the way ahead is
    # clear for that long), wherever the force has a component towards the
    # goal (elsewhere the gains' map); "force": GainsConfig.velocity_mode,
    # the paper's proportional map, which crawls where the forces nearly
    # cancel.
    speed_rule: str = "ttc"
    # [s] 2 s: at 0.5 m/s full speed until an obstacle is 1 m ahead, eight
    # braking distances (0.125 m); then slower in proportion, so the robot
    # keeps 2 s from what is ahead and the stuck detector sees it stall.
    speed_horizon: float = 2.0
    # A progress detector in MVVO mode (the paper's runs only in IAPF mode):
    # when the distance to the goal has not shrunk by ``progress_distance``
    # over ``progress_window``, the next step of ``escalation`` is taken.
    mvvo_stuck: bool = True
    # [s] and [m]: 5 s at 0.5 m/s is 2.5 m of travel; 0.25 m of it towards
    # the goal is what a robot rounding an obstacle of 1 m still makes.
    progress_window: float = 5.0
    progress_distance: float = 0.25
    # The escalation, one step per detection, the last one kept: "widen"
    # doubles MV's wedge (up to pi: the whole RV), "tg" drives TG (straight
    # at the goal or its max-time-to-collision fallback), "iapf" goes back
    # to the field (whose repulsion spreads a crowd) with the collision-risk
    # switch guarding it. The escalation lasts until the robot leaves MVVO.
    escalation: list[str] = field(default_factory=lambda: ["widen", "iapf"])
    # Evasion: when MV finds no safe velocity within one step's reach (its
    # max-time-to-collision or stop fallback: RV is a lens of radius
    # max_accel * dt = 0.05 m/s), head for a velocity of the whole speed disc
    # instead, chosen by the path the acceleration limit drives on the way to
    # it: the latest first contact, then the most progress towards the goal;
    # kept while that path stays clear, until MV's own answer has a clear
    # path too. The one-step fallback picks the best of nearly equal
    # velocities and crawls while discs close in; a velocity safe to hold
    # can still be unsafe to accelerate to.
    evade: bool = True
    # [s] ... once that best velocity would collide within this time: 4 s
    # turns a crowd's squeeze into a change of course while the robot still
    # has 2 m of travel to make it. Among circle_crossing's design seeds with
    # 8 agents (with the 8 s safety horizon and a 2 s moving horizon), 3 s
    # left 1 collision of 100, 4 s and 5 s none.
    evade_horizon: float = 4.0
    # [s] how far ahead the path test looks: beyond the trigger. With 3 s the
    # robot took paths clear just long enough for a crossing's discs to
    # close in around it (collisions among the design seeds of
    # circle_crossing); 6 s and 10 s did equally well there.
    evade_lookahead: float = 6.0
    # Switch-back without chatter: every MVVO -> IAPF switch followed within
    # ``chatter_window`` [s] by a switch back to MVVO doubles the next
    # minimum dwell (HybridConfig.min_dwell), up to ``max_dwell`` [s]; a
    # stay in IAPF longer than the window resets it. False: the fixed dwell.
    backoff: bool = True
    chatter_window: float = 3.0
    max_dwell: float = 8.0


@dataclass
class DWAConfig:
    """Dynamic Window Approach, holonomic variant (research/planners/baselines/dwa.py)."""

    # [s] how long each candidate velocity is held in its rollout: the time
    # it must keep clear of every moving disc to be admissible, and the span
    # of the clearance term. (Against static discs Fox et al.'s braking rule
    # applies: clear for dt + |v| / (2 max_accel).) 2 s: at 0.5 m/s a 1 m
    # look-ahead, and the 0.8 m an obstacle at 0.4 m/s covers, several
    # braking distances (0.125 m). Measured on 40 seeds each of crossing,
    # crowd and random_clutter: 1, 2 and 3 s give the same outcomes within
    # one episode per family.
    horizon: float = 2.0
    # Window samples: the polar grid of the VO planners' RV samples, centred
    # on the current velocity, plus the current and the zero velocity.
    # 36 x 5 = 180 candidates: a 10 deg heading resolution.
    n_headings: int = 36
    n_speeds: int = 5
    # Objective weights (Fox et al.'s alpha, beta, gamma), each term in
    # [-1, 1] or [0, 1]; their ratio 2 : 0.2 : 0.2 is Fox et al.'s, heading
    # first. (w_clearance 0.2 or 0.5, w_speed 0 or 0.2 measured the same on
    # the families, within one episode of 40.)
    w_heading: float = 1.0
    w_clearance: float = 0.1
    w_speed: float = 0.1
    # [m] clearance beyond this scores no better: farther obstacles should not
    # push the robot off its course. 1 m, the size of the paper-like discs.
    clearance_cap: float = 1.0
    # [m] added to every inflated radius, as VOConfig.margin: a rollout that
    # grazes an obstacle within rounding error counts as contact.
    margin: float = 0.02
    # No admissible velocity (only with moving obstacles, or in contact):
    # "max_ttc" takes the window velocity with the latest first contact;
    # "stop" brakes to the velocity closest to zero (Fox et al.'s literal
    # reading: in their static world braking is always admissible). A robot
    # that stops in front of a moving obstacle is hit anyway, so max_ttc.
    # (The families measured the same with both.)
    fallback: str = "max_ttc"


@dataclass
class ORCAConfig:
    """Optimal Reciprocal Collision Avoidance through RVO2 (research/planners/baselines/orca.py)."""

    # [m] agents (moving discs; every disc with static_obstacles "agents")
    # farther than this are ignored. 5 m: the robot's 0.5 m/s plus an
    # obstacle's 0.4 m/s close 4.5 m within time_horizon.
    neighbor_dist: float = 5.0
    # The nearest this many agents within neighbor_dist constrain the robot.
    # RVO2's usual 10. With static_obstacles "agents" a wall's discs (0.05 m
    # apart) fill the slots and crowd out a moving disc: measured, corridor
    # family seed 17 collides that way.
    max_neighbors: int = 10
    # [s] ORCA's tau for agents: velocities that keep clear of every agent for
    # this long are allowed. 5 s, as in RVO2's examples (5-15 s). Measured on
    # 60 seeds each of the crossing and crowd families: 2 s reaches 117/120
    # (one collision), 5 s 118/120 (none), 10 s 118/120 (one collision).
    time_horizon: float = 5.0
    # [s] tau for RVO2's polygon obstacles (the static discs with
    # static_obstacles "polygons"). Shorter than time_horizon: a static
    # obstacle cannot come at the robot, so it may run close along it. 1 s at
    # 0.5 m/s: 0.5 m. (2 s measured the same on the families.)
    time_horizon_obst: float = 1.0
    # [m] added to the robot's radius in RVO2, as VOConfig.margin: RVO2
    # computes in single precision, and the loop's acceleration limit lets
    # the executed velocity lag ORCA's.
    margin: float = 0.02
    # ORCA assumes every agent takes half of the avoidance; our obstacles do
    # not react. False: the robot takes all of it (the obstacles' velocities
    # are mirrored, see the planner's docstring). True: RVO2's reciprocal
    # half, ORCA as published.
    reciprocal: bool = False
    # Static discs as RVO2 "polygons": one convex polygon per disc or wall,
    # RVO2's own one-sided treatment of static obstacles, with
    # time_horizon_obst; or as "agents" that keep their zero velocity (every
    # disc an agent). Polygons, measured: oscillation is reached (agents:
    # stuck head-on in front of the disc), no collision in the corridor
    # family (agents: one in 20), and a wall costs nothing per step (agents:
    # narrow_corridor 170-230 us per step instead of 35).
    static_obstacles: str = "polygons"
    polygon_sides: int = 16  # sides of the polygon circumscribing a disc: 2% larger than the disc
    # [m] The simulator holds only the polygons within RVO2's obstacle range
    # (time_horizon_obst * max_speed + radius + margin, 0.72 m by default)
    # plus this of the robot, and is rebuilt with a new choice when the robot
    # has moved this far. RVO2 builds its obstacle tree in time quadratic in
    # the edges (14.7 s for 1000 discs of 16 edges), so with every polygon a
    # scene of many static discs could not even be set up. Measured on a walk
    # through the bench's scene of 1000 static discs (600 steps of 2.5 cm),
    # mean step 42 us at 0.5 m (rebuilds included), 68 at 0.25, 47 at 1, 91
    # at 3; every polygon: 34 us after a 13.9 s reset. The commands equal
    # those with every polygon up to RVO2's rounding (7e-8 m/s).
    # null: every polygon, in one tree built once.
    polygon_slack: Optional[float] = 0.5


@dataclass
class PlannerConfig:
    name: str = MISSING


@dataclass
class APFPlannerConfig(PlannerConfig):
    name: str = "apf"


@dataclass
class IAPFPlannerConfig(PlannerConfig):
    name: str = "iapf"


@dataclass
class VOPlannerConfig(PlannerConfig):
    name: str = "vo_mv"  # or "vo_tg"
    vo: VOConfig = field(default_factory=VOConfig)


@dataclass
class IAPFSAPlannerConfig(PlannerConfig):
    name: str = "iapf_sa"
    stuck: StuckConfig = field(default_factory=StuckConfig)
    sa: SAConfig = field(default_factory=SAConfig)


@dataclass
class IAPFMVVOPlannerConfig(PlannerConfig):
    name: str = "iapf_mvvo"
    stuck: StuckConfig = field(default_factory=StuckConfig)
    vo: VOConfig = field(default_factory=VOConfig)
    hybrid: HybridConfig = field(default_factory=HybridConfig)


@dataclass
class IAPFMVVOPlusPlannerConfig(IAPFMVVOPlannerConfig):
    name: str = "iapf_mvvo_plus"
    plus: PlusConfig = field(default_factory=PlusConfig)


@dataclass
class DWAPlannerConfig(PlannerConfig):
    name: str = "dwa"
    dwa: DWAConfig = field(default_factory=DWAConfig)


@dataclass
class ORCAPlannerConfig(PlannerConfig):
    name: str = "orca"
    orca: ORCAConfig = field(default_factory=ORCAConfig)


PLANNER_SCHEMAS: dict[str, type[PlannerConfig]] = {
    "apf": APFPlannerConfig,
    "iapf": IAPFPlannerConfig,
    "vo": VOPlannerConfig,
    "iapf_sa": IAPFSAPlannerConfig,
    "iapf_mvvo": IAPFMVVOPlannerConfig,
    "iapf_mvvo_plus": IAPFMVVOPlusPlannerConfig,
    "dwa": DWAPlannerConfig,
    "orca": ORCAPlannerConfig,
}

# --------------------------------------------------------------------------
# simulation, logging, root
# --------------------------------------------------------------------------


@dataclass
class SimConfig:
    dt: float = 0.05  # [s] control period; 0.05 s moves 2.5 cm per step at 0.5 m/s
    # "stuck" ends an episode of a planner with no escape (apf, iapf, vo_*)
    # when its best distance to the goal has not improved by `stuck_progress`
    # within `stuck_window`.
    # [s] 10 s: at 0.5 m/s long enough to round a 4 m wall, whose detour first
    # takes the robot away from the goal, without being called stuck.
    stuck_window: float = 10.0
    stuck_progress: float = 0.05  # [m]
    max_steps: int = 1_000_000  # hard bound on max_time / dt
    # [edges] budget of the exact shortest-path bound's tangent graph (about
    # 0.8 GB at 1e6): past it the run has no bound (null ratios) and says so
    # before the episode. Only scenes of thousands of discs in view of one
    # another reach it; the default keeps a run within a laptop's memory.
    path_bound_max_edges: int = 1_000_000


@dataclass
class KinematicsConfig:
    """The robot's motion model, ``robot.*`` (research/world/kinematics.py):
    the planner's desired velocity is limited to RV (holonomic) or tracked by
    a heading controller (unicycle, diff_drive). The scene's
    scenario.robot.max_speed and scenario.robot.max_accel are the linear
    limits of every model (a differential drive's per wheel); these are the
    rest."""

    # holonomic (the paper's first-order disc), unicycle (commands v, omega)
    # or diff_drive (commands the two wheel speeds)
    kinematics: str = "holonomic"
    # [m/s] unicycle: the slowest forward speed; 0 (no reversing) because the
    # heading tracker never reverses and a disc robot turns on the spot instead
    v_min: float = 0.0
    # [rad/s] unicycle: the yaw-rate limit; 2 rad/s is an indoor robot of our
    # size (TurtleBot3 Burger 2.84, Waffle 1.82 rad/s)
    omega_max: float = 2.0
    # [rad/s^2] unicycle: the yaw-acceleration limit; k_heading * omega_max,
    # so a saturated turn settles without overshoot from the rate limit
    alpha_max: float = 4.0
    # [m] diff_drive: the distance between the wheels; 0.3 m fits inside the
    # default 0.4 m wide robot (omega_max = 2 max_speed / wheel_base = 3.3 rad/s)
    wheel_base: float = 0.3
    # [1/s] the heading tracker's gain (omega = k e): a 0.5 s time constant,
    # a robot length at 0.5 m/s, and k dt <= 1 (no overshoot) up to dt = 0.5 s
    k_heading: float = 2.0


@dataclass
class SensingConfig:
    """What the robot perceives of the obstacles (research/world/sensing.py);
    every default is perfect sensing: the paper's robot, and today's runs
    bit for bit. The planners see only what is perceived; the collision
    check and the metrics use the truth."""

    range: float = math.inf  # [m] to the nearest surface point; inf: the whole workspace, as in the paper
    fov: float = 2.0 * math.pi  # [rad] full angle, centred on the heading; 2 pi: all around (a lidar)
    position_std: float = 0.0  # [m] Gaussian noise per axis on each measured centre; 0: exact positions
    # "exact": the true velocity, as the paper; "finite_difference" or
    # "kalman": estimated from the noisy measured centres
    velocity: str = "exact"
    latency: int = 0  # [steps] from measurement to planner; 0: no delay
    dropout: float = 0.0  # [probability per obstacle per step] a lost measurement; 0: none lost
    # [m/s^2] the Kalman filter's white acceleration std. Bar-Shalom's rule
    # (sec. 6.3) is 0.5 a_M <= std <= a_M for an obstacle of largest
    # acceleration a_M; 0.5 is its low end for a_M = 1 m/s^2, the robot's own
    # default max_accel (an obstacle as agile as the robot). The scenarios'
    # obstacles keep a constant velocity, for which any std > 0 is
    # conservative: lower it for less velocity noise, at the price of a
    # longer lag behind an obstacle that turns.
    accel_std: float = 0.5
    # [(m/s)^2] the Kalman filter's velocity variance at the first
    # measurement (its velocity starts at zero): 0.25 is a std of 0.5 m/s, the
    # robot's max_speed, above the families' obstacle speeds (0.1-0.4 m/s),
    # so a true velocity starts within one std of the guess.
    initial_velocity_variance: float = 0.25

    @property
    def is_perfect(self) -> bool:
        """True when the planner gets the truth: unlimited range, all-round
        view, no noise, exact velocities, no latency, no dropout (the Kalman
        parameters then have no effect)."""
        return (
            self.range == math.inf
            and self.fov == 2.0 * math.pi
            and self.position_std == 0.0
            and self.velocity == "exact"
            and self.latency == 0
            and self.dropout == 0.0
        )


@dataclass
class SocialForceConfig:
    """The social force model of the ``social_force`` obstacles
    (research/world/agents.py): Helbing and Molnar, "Social force model for
    pedestrian dynamics", Phys. Rev. E 51 (1995), with circular agents (the
    repulsion depends on the surface gap b, as in Helbing, Farkas and Vicsek
    2000). Accelerations per unit mass [m/s^2]."""

    tau: float = 0.5  # [s] relaxation time of the desired velocity (Helbing-Molnar 1995)
    # [m/s^2] repulsion from another disc (agent, robot, obstacle) at contact,
    # A exp(-b / B): Helbing-Molnar's V0 / sigma = 2.1 / 0.3
    agent_strength: float = 7.0
    agent_range: float = 0.3  # [m] B: Helbing-Molnar's sigma
    # [m/s^2] repulsion from a wall disc at contact: Helbing-Molnar's U0 / R = 10 / 0.2
    wall_strength: float = 50.0
    wall_range: float = 0.2  # [m] Helbing-Molnar's R
    # [rad] half-angle of the field of view around the desired direction;
    # a disc outside it pushes with weight `behind_weight` (Helbing-Molnar:
    # 2 phi = 200 degrees, c = 0.5)
    view_half_angle: float = 1.7453292519943295
    behind_weight: float = 0.5
    # [m] discs farther than this (surface gap) are ignored: exp(-3 / 0.3)
    # leaves 5e-5 of the contact repulsion
    cutoff: float = 3.0


@dataclass
class AgentORCAConfig:
    """The ``orca`` obstacles' RVO2 parameters (research/world/agents.py):
    CrowdNav's ORCA humans (Chen et al. 2019, crowd_sim/envs/policy/orca.py)."""

    neighbor_dist: float = 10.0  # [m] how far an agent looks for neighbours
    max_neighbors: int = 10  # [count] neighbours an agent avoids at once
    # [s] horizon of every constraint: static discs are RVO2 agents at rest
    # (no RVO2 polygons), so RVO2's time_horizon_obst has nothing to act on
    time_horizon: float = 5.0


@dataclass
class AgentsConfig:
    """How the obstacles with a ``behaviour`` move (``agents.*``)."""

    social_force: SocialForceConfig = field(default_factory=SocialForceConfig)
    orca: AgentORCAConfig = field(default_factory=AgentORCAConfig)
    # [m] an agent is at its goal within this distance: it stops there (or
    # turns back, with loop: true); a tenth of CrowdNav's 0.3 m human radius
    goal_tolerance: float = 0.05


@dataclass
class LogConfig:
    enabled: bool = True
    filename: str = "episode.rrd"
    # Steps buffered before a batch of columns is sent: bounds memory on long
    # episodes while keeping the per-step cost of logging low.
    chunk_steps: int = 2000


@dataclass
class MetricsConfig:
    """Parameters of the per-episode metrics that their formulas leave open
    (research/episode/metrics.py; docs/metrics.md). Recorded in the log's run
    properties, so that metrics recomputed from a log use the same values."""

    # [m/s] a step slower than this is stopped: it counts in time_stopped and
    # has no heading (curvature_mean and heading_change skip it). 0.02: 4% of
    # the default max_speed; below max_accel * dt = 0.05 m/s, the speed of one
    # step of full acceleration from rest, so a robot that starts or brakes at
    # full acceleration moves from its first step (a threshold of exactly
    # 0.05 would leave that step to rounding); ten times the stuck detector's
    # min_step (1e-4 m per 0.05 s step = 0.002 m/s), standing still.
    stopped_speed: float = 0.02
    # [m] surface-to-surface distance to a moving obstacle below which the
    # time counts as discomfort_time: CrowdNav's discomfort_dist (Chen et al.
    # 2019, "Crowd-Robot Interaction"), whose robot and humans (0.3 m) are of
    # our robot's size (0.2 m).
    discomfort_distance: float = 0.2


@dataclass
class RunConfig:
    scenario: ScenarioConfig = MISSING
    # When set (family=NAME), the scenario is drawn from this family with the
    # run's seed and `scenario` is not used.
    family: Optional[FamilyConfig] = None
    planner: Any = MISSING
    gains: GainsConfig = MISSING
    sim: SimConfig = field(default_factory=SimConfig)
    log: LogConfig = field(default_factory=LogConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    # the robot's motion model (robot.kinematics) and its limits beyond the
    # scene's robot (scenario.robot: start, radius, max_speed, max_accel)
    robot: KinematicsConfig = field(default_factory=KinematicsConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    # how the obstacles with a behaviour (orca, social_force) move
    agents: AgentsConfig = field(default_factory=AgentsConfig)
    seed: int = 0
    # Where the run writes episode.rrd and metrics.json. None: Hydra's job
    # output directory.
    output_dir: Optional[str] = None
    # A run directory that already holds results is refused unless this is
    # true; then its old results are removed before the run starts (never
    # old and new side by side).
    overwrite: bool = False


def to_yaml(obj: Any) -> str:
    """``OmegaConf.to_yaml(OmegaConf.structured(obj))`` for an instance of
    one of this module's config dataclasses, the same text, without building
    OmegaConf's node tree: 1.4 ms against 7 ms for a family's scenario
    (``tests/commands/test_config.py`` compares the two on every scenario and
    family). Values are converted as OmegaConf converts
    them to the field's type (an int in a float field is written 1.0)."""
    import yaml

    class Dumper(yaml.Dumper):
        """Quotes the strings OmegaConf quotes, so that they read back as strings."""

    def represent_str(dumper: yaml.Dumper, data: str) -> yaml.ScalarNode:
        try:
            float(data)
            quoted = True
        except ValueError:
            quoted = data in _YAML_BOOLS
        return dumper.represent_scalar("tag:yaml.org,2002:str", data, style="'" if quoted else None)

    Dumper.add_representer(str, represent_str)
    return yaml.dump(_plain(obj, type(obj)), default_flow_style=False, allow_unicode=True, sort_keys=False,
                     Dumper=Dumper)


# YAML 1.1's spellings of booleans (y, yes, on, true and their negations, in
# lower, Title or UPPER case): a string spelled so is quoted.
_YAML_BOOLS = frozenset(
    case(w) for w in ("y", "yes", "n", "no", "true", "false", "on", "off") for case in (str.lower, str.title, str.upper)
)


def _plain(value: Any, hint: Any) -> Any:
    """``value`` as the plain container OmegaConf makes of a ``hint``-typed field."""
    import typing

    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is typing.Union and type(None) in args:  # Optional[X]
        if value is None:
            return None
        (hint,) = [a for a in args if a is not type(None)]
        origin, args = typing.get_origin(hint), typing.get_args(hint)
    if value == MISSING:
        return MISSING
    if is_dataclass(hint):
        hints = typing.get_type_hints(hint)
        return {f.name: _plain(getattr(value, f.name), hints[f.name]) for f in fields(hint)}
    if origin is list:
        return [_plain(v, args[0]) for v in value]
    if hint in (float, int, bool, str):
        return hint(value)
    if hint is Any:
        return value
    raise TypeError(f"to_yaml: no conversion for a field of type {hint!r}")


def register_configs() -> None:
    """Register every schema in Hydra's ConfigStore (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=RunConfig)
    cs.store(group="scenario", name="base_scenario", node=ScenarioConfig)
    cs.store(group="gains", name="base_gains", node=GainsConfig)
    cs.store(group="family", name="base_family", node=FamilyConfig)
    for name, schema in PLANNER_SCHEMAS.items():
        cs.store(group="planner", name=f"base_{name}", node=schema)
    if not OmegaConf.has_resolver("run_tag"):
        OmegaConf.register_new_resolver("run_tag", run_tag)
        OmegaConf.register_new_resolver("path_part", path_part)


def path_part(name: Any) -> str:
    """``name`` as one safe path component: itself when it is one, else a
    short hash. Run directories are named through it, so that a name the run
    then refuses (``scenario.name=../x``) cannot place Hydra's files outside."""
    import hashlib

    text = str(name)
    if SAFE_NAME.fullmatch(text) and ".." not in text:
        return text
    return "name_" + hashlib.sha1(text.encode()).hexdigest()[:12]


def run_tag(overrides: str) -> str:
    """The path part that tells apart the runs of one sweep cell: "" when
    the job has no overrides beyond those its path already names (Hydra's
    ``hydra.job.override_dirname`` with them excluded), else "/" and those
    overrides (``/gains.xi=0.5``), or a short hash of them where they would
    not make a safe, short file name. Experiments append it to their subdir,
    so that a sweep over a key the path leaves out cannot put two jobs in one
    directory."""
    import hashlib

    if not overrides:
        return ""
    if SAFE_NAME.fullmatch(overrides) and ".." not in overrides and len(overrides) <= 96:
        return "/" + overrides
    return "/overrides_" + hashlib.sha1(overrides.encode()).hexdigest()[:12]


def _check_finite(obj: Any, prefix: str) -> None:
    """Every float anywhere in a config dataclass is finite, except the VO
    horizons, where +inf is the paper's untruncated cone."""
    for f in fields(obj):
        value, name = getattr(obj, f.name), f"{prefix}.{f.name}"
        if is_dataclass(value):
            _check_finite(value, name)
        elif isinstance(value, float) and not math.isfinite(value):
            if not (f.name in ("horizon", "moving_horizon") and value == math.inf):
                raise ConfigError(f"{name} must be a finite number, got {value}")


def _check_positive(value: float | int, name: str) -> None:
    if not value > 0:
        raise ConfigError(f"{name} must be > 0, got {value}")


MAX_SEED = 2**63 - 1  # the log's properties store the seed as an int64


def validate_run_config(cfg: RunConfig) -> None:
    """Checks of the non-scenario groups (the scenario is checked by
    research.world.scenario.build_scenario, which also expands it)."""
    if not 0 <= cfg.seed <= MAX_SEED:
        raise ConfigError(f"seed must be an integer from 0 to 2**63 - 1 (numpy's generator takes no negative seed, "
                          f"the log stores it as int64), got {cfg.seed}")
    check_path_name(cfg.log.filename, "log.filename")
    check_path_name(cfg.scenario.name if cfg.family is None else cfg.family.name,
                    "scenario.name" if cfg.family is None else "family.name")
    _check_finite(cfg.gains, "gains")
    _check_finite(cfg.sim, "sim")
    _check_finite(cfg.planner, "planner")
    _check_positive(cfg.sim.dt, "sim.dt")
    _check_positive(cfg.sim.stuck_window, "sim.stuck_window")
    _check_positive(cfg.sim.max_steps, "sim.max_steps")
    _check_positive(cfg.sim.path_bound_max_edges, "sim.path_bound_max_edges")
    _check_positive(cfg.log.chunk_steps, "log.chunk_steps")
    _check_finite(cfg.metrics, "metrics")
    _check_positive(cfg.metrics.stopped_speed, "metrics.stopped_speed")
    if not cfg.metrics.discomfort_distance >= 0:
        raise ConfigError(f"metrics.discomfort_distance must be >= 0, got {cfg.metrics.discomfort_distance}")
    if cfg.gains.attraction not in ("eq13", "eq14"):
        raise ConfigError(f"gains.attraction must be 'eq13' or 'eq14', got {cfg.gains.attraction!r}")
    if cfg.gains.velocity_mode not in ("proportional", "unit"):
        raise ConfigError(f"gains.velocity_mode must be 'proportional' or 'unit', got {cfg.gains.velocity_mode!r}")
    for name in ("xi", "eta", "velocity_gain"):
        if getattr(cfg.gains, name) < 0:
            raise ConfigError(f"gains.{name} must be >= 0, got {getattr(cfg.gains, name)}")
    for name in ("d_goal", "d_max", "repulsion_length"):
        _check_positive(getattr(cfg.gains, name), f"gains.{name}")
    vo = getattr(cfg.planner, "vo", None)
    if vo is not None:
        _check_positive(vo.horizon, "planner.vo.horizon")
        _check_positive(vo.moving_horizon, "planner.vo.moving_horizon")
        if not vo.moving_margin >= 0:
            raise ConfigError(f"planner.vo.moving_margin must be >= 0, got {vo.moving_margin}")
    plus = getattr(cfg.planner, "plus", None)
    if plus is not None:
        check_plus(plus)


SPEED_RULES = ("ttc", "force")
ESCALATION_STEPS = ("widen", "tg", "iapf")


def check_plus(plus: PlusConfig) -> None:
    """IAPF-MVVO+'s rules: known names, positive times and distances."""
    if plus.speed_rule not in SPEED_RULES:
        raise ConfigError(f"planner.plus.speed_rule must be one of {', '.join(SPEED_RULES)}, got {plus.speed_rule!r}")
    for step in plus.escalation:
        if step not in ESCALATION_STEPS:
            raise ConfigError(f"planner.plus.escalation steps must be among {', '.join(ESCALATION_STEPS)}, "
                              f"got {step!r}")
    for name in ("speed_horizon", "progress_window", "progress_distance", "chatter_window", "max_dwell",
                 "evade_horizon", "evade_lookahead"):
        _check_positive(getattr(plus, name), f"planner.plus.{name}")


def unknown_keys(node: Any, path: str = "") -> list[str]:
    """Keys of a composed config that no schema field names (a misspelled
    ``+sim.dtt=0.01`` adds one: Hydra's ``+`` passes the struct flag)."""
    out = []
    if isinstance(node, DictConfig):
        schema = OmegaConf.get_type(node)
        names = {f.name for f in fields(schema)} if is_dataclass(schema) else None
        for key in node.keys():
            if names is not None and key not in names:
                out.append(f"{path}{key}")
            elif not OmegaConf.is_missing(node, key):
                out.extend(unknown_keys(node[key], f"{path}{key}."))
    elif OmegaConf.is_list(node):
        for i, child in enumerate(node):
            out.extend(unknown_keys(child, f"{path[:-1]}[{i}]."))
    return out


# A name that becomes part of a path (the run directory, the log file): one
# path component that stays inside its directory.
SAFE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+=,-]{0,127}")


def check_path_name(value: str, key: str) -> None:
    if not SAFE_NAME.fullmatch(value) or ".." in value:
        raise ConfigError(f"{key} must be a file name of letters, digits and _ . + = , - (at most 128, no '..'), "
                          f"got {value!r}")


def to_run_config(cfg: DictConfig) -> RunConfig:
    """Turn a composed Hydra config into typed dataclasses, once."""
    unknown = unknown_keys(cfg)
    if unknown:
        raise ConfigError(f"unknown config key {unknown[0]}: no schema field has that name "
                          f"(python -m research.run --cfg job prints the composed config)")
    from omegaconf.errors import OmegaConfBaseException

    try:
        obj = OmegaConf.to_object(cfg)
    except OmegaConfBaseException as err:  # a missing value, a value of the wrong type
        from omegaconf.errors import MissingMandatoryValue

        if isinstance(err, MissingMandatoryValue) and getattr(err, "full_key", None):
            group = str(err.full_key).split(".")[0]
            raise ConfigError(f"{err.full_key} has no value: the {group} config sets none and the schema has no "
                              f"default (an empty or incomplete {group} file?)") from None
        raise ConfigError(str(err).strip().splitlines()[0]) from None
    if not isinstance(obj, RunConfig):
        raise ConfigError(f"the composed config is a {type(obj).__name__}, not a RunConfig")
    if not isinstance(obj.planner, PlannerConfig):
        raise ConfigError(
            "planner config has no schema: a planner YAML must start with "
            "'defaults: [base_<family>]' (one of "
            + ", ".join(f"base_{n}" for n in PLANNER_SCHEMAS)
            + ")"
        )
    validate_run_config(obj)
    return obj


# --------------------------------------------------------------------------
# Bad input refused before the run: one line
# --------------------------------------------------------------------------

# research.run's cli sets HYDRA_FULL_ERROR=1 to receive Hydra's errors as
# exceptions, and keeps what the user had set here, for its children too
USER_FULL_ERROR = "RESEARCH_USER_HYDRA_FULL_ERROR"


def full_error() -> bool:
    """Whether the user asked for tracebacks (HYDRA_FULL_ERROR=1) instead of
    one-line errors."""
    return os.environ.get(USER_FULL_ERROR, os.environ.get("HYDRA_FULL_ERROR", "")) == "1"


# OmegaConf's detail lines, which repeat what the message's first lines say
_DETAIL = ("full_key:", "object_type=", "reference_type=")


def one_line(err: BaseException) -> str | None:
    """The one line a command prints for a bad input refused before its
    task runs: a config file that is not YAML (a syntax error, a duplicate
    key, a binary file), an override Hydra refuses (a key no schema field
    names, a value of the wrong type, a group option that does not exist),
    a launcher setting its plugin refuses. It names the file or the key, the
    value and what is wrong. None for any other error (a bug: its traceback
    stays)."""
    import yaml
    from hydra.errors import HydraException, OverrideParseException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

    if isinstance(err, ConfigError):
        return str(err)
    if isinstance(err, yaml.MarkedYAMLError):
        mark = err.problem_mark or err.context_mark
        where = f"{mark.name}, line {mark.line + 1}, column {mark.column + 1}" if mark else "a config file"
        return f"{where}: not valid YAML: " + " ".join(filter(None, (err.context, err.problem)))
    if isinstance(err, yaml.YAMLError):
        return f"a config file is not valid YAML: {_flat(str(err))}"
    if isinstance(err, UnicodeDecodeError):
        return (f"{_file_being_read(err) or 'a config file'} is not text (byte {err.start}: {err.reason}); "
                f"config files are UTF-8 YAML")
    if isinstance(err, AssertionError) and (null := _null_under_override(err)) is not None:
        line, node, rest = null
        hint = f"; select one first ({node}=NAME)" if "." not in node else ""
        return f"override {line}: {node} is null, so it has no key {rest}{hint}"
    if isinstance(err, OverrideParseException):
        return f"override {err.override} is not valid override syntax: {_flat(str(err))}"
    if isinstance(err, (HydraException, OmegaConfBaseException)):
        cause = err.__cause__
        if isinstance(cause, (ConfigKeyError, ConfigAttributeError)) and getattr(cause, "full_key", None):
            return (f"unknown config key {cause.full_key}: no schema field has that name "
                    f"(python -m research.run --cfg job prints the composed config)")
        text = _flat(str(err))
        if isinstance(cause, OmegaConfBaseException) and _flat(str(cause)) not in text:
            text += ": " + _flat(str(cause))
        return text
    return None


def _flat(text: str) -> str:
    """A multi-line library message as one line: list items (tab-indented)
    joined by commas, OmegaConf's detail lines and Hydra's search path dropped."""
    out: list[str] = []
    listing = False
    for line in text.splitlines():
        item = line.strip()
        if item.startswith("Config search path"):
            break
        if not item or item.startswith(_DETAIL):
            continue
        if line.startswith("\t") and out:
            out[-1] += (", " if listing else " ") + item
            listing = True
        else:
            out.append(item)
            listing = False
    return " ".join(p if p.endswith((".", ":")) or p is out[-1] else p + ";" for p in out)


def _null_under_override(err: BaseException) -> tuple[str, str, str] | None:
    """When ``err`` is OmegaConf refusing to set a key under a null node (an
    override ``family.n_agents=8`` with no family selected: OmegaConf asserts
    instead of raising a config error), the override's text, the null node's
    key and the rest of the key; None otherwise. Both come from the frame of
    Hydra's override loop that ``err`` passed through, which holds the
    override and the config."""
    from omegaconf import OmegaConf

    tb = err.__traceback__
    while tb is not None:
        frame = tb.tb_frame.f_locals
        override, cfg = frame.get("override"), frame.get("cfg")
        key = getattr(override, "key_or_group", None)
        if isinstance(key, str) and OmegaConf.is_config(cfg):
            parts = key.split(".")
            for n in range(1, len(parts)):
                node = ".".join(parts[:n])
                if OmegaConf.select(cfg, node, default="missing") is None:
                    return str(override.input_line), node, ".".join(parts[n:])
        tb = tb.tb_next
    return None


def _file_being_read(err: BaseException) -> str | None:
    """The name of the innermost open file among the frames ``err`` passed
    through (a decoding error does not name its file)."""
    import io

    tb, name = err.__traceback__, None
    while tb is not None:
        for value in tb.tb_frame.f_locals.values():
            if isinstance(value, io.TextIOWrapper) and isinstance(getattr(value, "name", None), str):
                name = value.name
        tb = tb.tb_next
    return name
