"""Optimal Reciprocal Collision Avoidance (ORCA) through RVO2: a baseline.

Reference: J. van den Berg, S. J. Guy, M. Lin and D. Manocha, "Reciprocal
n-body collision avoidance", Robotics Research (ISRR 2009), Springer 2011;
the RVO2 library (gamma.cs.unc.edu/RVO2) through its ``pyrvo`` bindings, an
optional extra (``pip install -e ".[orca]"``), imported only when an ORCA
planner is built.

Each step the robot is RVO2's agent 0, with radius r_R + margin, the robot's
max_speed and a preferred velocity towards the goal (``preferred_velocity``).
Each moving obstacle disc (each disc, with ``static_obstacles: agents``) is
another agent, at its current position with its radius and velocity. Of
another agent, RVO2 reads only its position, radius and current velocity
when it builds the robot's constraints; the agent's own new velocity, made
from its preferred velocity, is discarded. So the obstacle agents are added
with max_neighbors 0 and max_speed 0 (they ignore everyone and compute
nothing, as our obstacles do) and each step sets their position and
velocity: no preferred velocity is needed to make them keep it. One
``do_step`` gives agent 0's new velocity, the command.

Reciprocity. ORCA lets each of two agents take half of the avoidance: the
robot's half-plane for agent j passes through v + u_j / 2, u_j being the
smallest change of the relative velocity v - v_j that leaves the velocity
obstacle VO_j^tau. Our obstacles take none of it. Plain ORCA
(``reciprocal: true``) then only halves the robot's distance to the VO
boundary each step, from inside the VO as well. By default the robot takes
all of it: the velocity obstacle scales with tau, VO^(tau/2) = 2 VO^tau, so
telling RVO2 that obstacle j moves at 2 v_j - v (the relative velocity is
doubled) with half the time horizon (and half the time step, which plays the
horizon's role for agents already in contact) makes RVO2's u exactly 2 u_j,
and its half-plane passes through v + u_j: the one-sided VO constraint, in
RVO2's own linear program (tests/test_baselines.py checks the factor 2). The
mirrored velocities exist only inside the simulator.

Static obstacles. ``polygons`` (default): each static obstacle (a disc, or a
wall's chain of discs) becomes one convex RVO2 polygon, the convex hull of
the regular polygons circumscribing its discs: RVO2's own one-sided
treatment of static obstacles, with ``time_horizon_obst``, whatever
``reciprocal`` says. The hull is exact
for a single disc and a straight wall (up to the polygon's
1 / cos(pi / sides) excess) and conservative for any other group.
``agents``: a static disc is an agent with zero velocity (mirrored as
above); a wall's many discs then fill the robot's ``max_neighbors`` slots
(ORCAConfig gives the measured comparison).

Not modelled: the acceleration limit (RVO2's agents change velocity
instantly; the loop limits the command to RV, so the executed velocity can
lag ORCA's choice, and ORCA's guarantee holds for its choice only), and
RVO2's single precision beyond taking positions relative to the robot's
start.

Which obstacles RVO2 sees. RVO2 builds the robot's agent constraints from
the max_neighbors agents nearest to it within neighbor_dist, and its
polygon constraints from the edges within time_horizon_obst * max_speed +
radius; nothing farther changes the command. Each step the planner hands
RVO2 only the obstacle agents within neighbor_dist, at most max_neighbors +
EXTRA_CANDIDATES of the nearest (one vectorised distance test over the N
discs), in a fixed set of agent slots (unused ones parked far away), and
RVO2 picks the neighbours among them with its own single-precision
distances as it would among all. The simulator holds the polygons within
that range plus ``polygon_slack`` of the robot, and is rebuilt with a new
choice when the robot has moved ``polygon_slack`` (the hulls are computed
once). RVO2's per-step work is then bounded whatever N is, where giving it
every disc costs a Python call per disc and its O(N log N) agent tree each
step (1.6 ms at N = 1000), and its O(E^2) obstacle tree once (14.7 s for
1000 static discs). The commands equal those of a simulator given every
obstacle: exactly for the agents, and up to RVO2's rounding (7e-8 m/s, its
obstacle tree splits edges differently) for the polygons
(tests/test_baselines.py compares them).

State. The simulator is kept across steps, in the planner state, not in
the planner: building one costs 0.7 ms at two_static and 30 ms at
narrow_corridor (the hulls of its 308 wall discs, in Python), against 25-37
us for a step that only updates it (medians over an episode). This departs from "the state holds no
mutable object but the generator": the simulator is a workspace whose every
input to the robot's choice (its position, velocity and preferred velocity;
the candidate agents' positions and velocities; the polygons in range, fixed)
is overwritten from the observation each step, so the command is a function
of the observation alone (up to the rounding above). It is rebuilt when the
number of obstacles or the set of static ones changes (never within one
scenario, whose obstacles are fixed), and when the robot leaves its polygons'
region.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Any, ClassVar

import numpy as np

from research.config import ConfigError, ORCAConfig
from research.planners.base import Diagnostics, Observation

INSTALL_HINT = 'planner=orca needs the optional extra: pip install -e ".[orca]"'
STATIC_OBSTACLES = ("agents", "polygons")


def import_rvo() -> ModuleType:
    """The pyrvo module, or a ConfigError saying how to install it."""
    try:
        import pyrvo
    except ImportError as err:
        raise ConfigError(INSTALL_HINT) from err
    return pyrvo


def preferred_velocity(position: np.ndarray, goal: np.ndarray, max_speed: float, max_accel: float, dt: float) -> np.ndarray:
    """Towards the goal at the fastest speed from which the robot can still
    brake to rest at it, sqrt(2 a d), and that does not overshoot it within one
    step, d / dt; at most max_speed: (2,) [m/s]. In the open this is max_speed,
    so the robot loses no time to the rule; 0 at the goal."""
    to_goal = goal - position
    d = math.hypot(to_goal[0], to_goal[1])
    if d == 0.0:
        return np.zeros(2)
    speed = min(max_speed, math.sqrt(2.0 * max_accel * d), d / dt)
    return to_goal * (speed / d)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of (P, 2) points, counter-clockwise, without repeated
    or collinear vertices: (H, 2) (Andrew's monotone chain)."""
    pts = np.unique(np.asarray(points, dtype=float), axis=0)  # sorted by x, then y
    if len(pts) < 3:
        return pts

    def half(seq):
        chain: list[np.ndarray] = []
        for q in seq:
            while len(chain) >= 2:
                a, b = chain[-2], chain[-1]
                if (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) > 0.0:
                    break
                chain.pop()
            chain.append(q)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def static_polygons(centers: np.ndarray, radii: np.ndarray, groups: np.ndarray, sides: int) -> list[np.ndarray]:
    """One counter-clockwise convex polygon (H, 2) [m] per obstacle group: the
    hull of the regular ``sides``-gons circumscribing its discs."""
    theta = 2.0 * np.pi * np.arange(sides) / sides
    ring = np.column_stack([np.cos(theta), np.sin(theta)]) / math.cos(math.pi / sides)
    vertices = centers[:, None, :] + radii[:, None, None] * ring[None, :, :]  # (N, sides, 2)
    return [convex_hull(vertices[groups == g].reshape(-1, 2)) for g in np.unique(groups)]


def static_discs(velocities: np.ndarray) -> np.ndarray:
    """(N,) bool: the discs of (N, 2) velocities that do not move (a NaN
    velocity moves)."""
    return (velocities[:, 0] == 0.0) & (velocities[:, 1] == 0.0)


def check_config(cfg: ORCAConfig) -> None:
    """Values RVO2 cannot run with, as ConfigErrors naming the field."""
    for name in ("neighbor_dist", "time_horizon", "time_horizon_obst"):
        value = getattr(cfg, name)
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError(f"planner.orca.{name} must be a finite number > 0, got {value}")
    if cfg.max_neighbors < 0:
        raise ConfigError(f"planner.orca.max_neighbors must be >= 0, got {cfg.max_neighbors}")
    if cfg.margin < 0.0:
        raise ConfigError(f"planner.orca.margin must be >= 0, got {cfg.margin}")
    if cfg.static_obstacles not in STATIC_OBSTACLES:
        raise ConfigError(
            f"planner.orca.static_obstacles must be one of {', '.join(STATIC_OBSTACLES)}, got {cfg.static_obstacles!r}"
        )
    if cfg.polygon_sides < 3:
        raise ConfigError(f"planner.orca.polygon_sides must be >= 3, got {cfg.polygon_sides}")
    if cfg.polygon_slack is not None and not (math.isfinite(cfg.polygon_slack) and cfg.polygon_slack > 0.0):
        raise ConfigError(f"planner.orca.polygon_slack must be a finite number > 0 or null, got {cfg.polygon_slack}")


# The robot's agent neighbours are RVO2's choice among these many candidates
# more than max_neighbors (module docstring, "Which obstacles RVO2 sees"):
# the float64 ranking here and RVO2's float32 ranking can only swap discs
# whose distances agree to float32's resolution (8e-6 m at 67 m from the
# origin, half the side of the bench's largest scene); it would take 5 discs
# that close to the max_neighbors-th distance to miss one of RVO2's picks.
EXTRA_CANDIDATES = 4
REACH_SLACK = 1e-3  # [m] candidates reach this beyond neighbor_dist (RVO2's float32 distances)
PARKED = (1.0e7, 1.0e7)  # [m] where an unused agent slot waits: out of every range
# Static obstacles of at most this many polygon edges in all are held in one
# obstacle tree, built once (14 ms for 32 discs of 16 edges, measured): the
# choice by polygon_slack bounds the tree's quadratic build in large scenes,
# and only costs rebuilds in small ones.
ALL_POLYGON_EDGES = 512


@dataclass(frozen=True)
class StaticHulls:
    """The static obstacles as RVO2 polygons, computed once per scenario:
    hulls (G,) of (H, 2) [m] (relative to the simulator's origin), their
    bounding circles, centers (G, 2) [m] and radii (G,) [m], and the number
    of their edges."""

    hulls: list
    centers: np.ndarray
    radii: np.ndarray
    edges: int  # of all the hulls

    @classmethod
    def of(cls, centers: np.ndarray, radii: np.ndarray, groups: np.ndarray, sides: int) -> "StaticHulls":
        hulls = static_polygons(centers, radii, groups, sides)
        if not hulls:
            return cls([], np.zeros((0, 2)), np.zeros(0), 0)
        mid = np.array([0.5 * (h.min(axis=0) + h.max(axis=0)) for h in hulls])
        reach = np.array([np.max(np.hypot(*(h - m).T)) for h, m in zip(hulls, mid)])
        return cls(hulls, mid, reach, sum(len(h) for h in hulls))

    def near(self, point: np.ndarray, distance: float) -> np.ndarray:
        """Indices of the hulls whose bounding circle comes within
        ``distance`` [m] of ``point`` (relative to the origin)."""
        gap = np.hypot(*(self.centers - point).T) - self.radii
        return np.flatnonzero(gap < distance)


@dataclass(frozen=True)
class ORCAState:
    """sim: the pyrvo.RVOSimulator workspace (see the module docstring):
    agent 0 the robot, agents 1..``slots`` the obstacle slots.
    origin (2,) [m]: the simulator's origin (the robot's start). agents (M,)
    int: the obstacles that may be RVO2 agents. static (N,) bool,
    static_centers and hulls: what the simulator was built for; built_at
    (2,) [m]: the robot's position (relative to the origin) when its
    polygons were chosen; slots: the obstacle in each of the simulator's
    obstacle slots 1, 2, ... (-1: none, the slot waits at PARKED; a slot
    is added when more candidates than ever are near)."""

    sim: Any
    origin: np.ndarray
    agents: np.ndarray
    static: np.ndarray
    static_centers: np.ndarray
    hulls: StaticHulls | None
    built_at: np.ndarray
    slots: list


@dataclass(frozen=True)
class ORCA:
    """ORCA (RVO2) as a planner: fixed parameters here, the simulator in the state."""

    cfg: ORCAConfig
    rvo: ModuleType  # the pyrvo module
    name: ClassVar[str] = "orca"
    modes: ClassVar[tuple[str, ...]] = ("orca",)
    can_escape: ClassVar[bool] = False

    def __post_init__(self) -> None:
        check_config(self.cfg)

    def _horizon_and_step(self, dt: float) -> tuple[float, float]:
        """RVO2's agent time horizon and time step (halved for the one-sided
        constraint, module docstring)."""
        if self.cfg.reciprocal:
            return self.cfg.time_horizon, dt
        return 0.5 * self.cfg.time_horizon, 0.5 * dt

    def obstacle_range(self, obs: Observation) -> float:
        """RVO2's range for polygon edges [m]: time_horizon_obst * max_speed
        + radius (Agent::computeNeighbors); an edge farther than this from
        the robot makes no constraint."""
        return self.cfg.time_horizon_obst * obs.max_speed + obs.radius + self.cfg.margin

    def reset(self, obs: Observation, rng: np.random.Generator) -> ORCAState:
        cfg = self.cfg
        static = static_discs(obs.obstacle_velocities)
        origin = np.array(obs.position, dtype=float)
        as_agent = ~static if cfg.static_obstacles == "polygons" else np.ones_like(static)
        hulls = None
        if cfg.static_obstacles == "polygons" and static.any():
            hulls = StaticHulls.of(obs.obstacle_centers[static] - origin, obs.obstacle_radii[static],
                                   obs.obstacle_groups[static], cfg.polygon_sides)
        return self._build(obs, origin, np.flatnonzero(as_agent), static, hulls)

    def _build(self, obs: Observation, origin: np.ndarray, agents: np.ndarray, static: np.ndarray,
               hulls: StaticHulls | None) -> ORCAState:
        """A simulator with the robot as agent 0, no obstacle slot yet, and
        the polygons within reach of the robot (``polygon_slack``; all of
        them in a small scene, ALL_POLYGON_EDGES)."""
        cfg = self.cfg
        tau, step = self._horizon_and_step(obs.dt)
        sim = self.rvo.RVOSimulator()
        sim.set_time_step(step)
        sim.add_agent((0.0, 0.0), cfg.neighbor_dist, cfg.max_neighbors, tau, cfg.time_horizon_obst,
                      obs.radius + cfg.margin, obs.max_speed, (0.0, 0.0))
        at = obs.position - origin
        if hulls is not None:
            chosen = hulls.near(at, self.obstacle_range(obs) + cfg.polygon_slack) if self._local(hulls) \
                else np.arange(len(hulls.hulls))
            for g in chosen:
                sim.add_obstacle([(float(x), float(y)) for x, y in hulls.hulls[g]])
            sim.process_obstacles()
        return ORCAState(sim, origin, agents, static, obs.obstacle_centers[static].copy(), hulls, at, [])

    def _local(self, hulls: StaticHulls) -> bool:
        """Whether the simulator holds the polygons near the robot only
        (polygon_slack), or all of them (few edges, or polygon_slack null)."""
        return self.cfg.polygon_slack is not None and hulls.edges > ALL_POLYGON_EDGES

    def _fits(self, obs: Observation, state: ORCAState) -> bool:
        """The simulator was built for these obstacles: the same static set,
        the polygons' discs where they were (at N = 10000 this check was
        240 us of a 260 us step, with a row-wise np.any and a boolean index;
        now 27-33 us)."""
        static = static_discs(obs.obstacle_velocities)
        if static.shape != state.static.shape or not np.array_equal(static, state.static):
            return False
        if self.cfg.static_obstacles != "polygons":
            return True
        # polygons are fixed in the simulator: they must not have moved
        centers = obs.obstacle_centers
        if state.static_centers.shape[0] == 0:  # no static disc
            return True
        if state.static_centers.shape == centers.shape:  # every disc static: no gather
            return np.array_equal(centers, state.static_centers)
        return np.array_equal(centers[static], state.static_centers)

    def candidates(self, obs: Observation, state: ORCAState) -> np.ndarray:
        """The obstacle agents RVO2 is given this step: those within
        neighbor_dist (+ REACH_SLACK) of the robot, at most the
        max_neighbors + EXTRA_CANDIDATES nearest; RVO2 picks the robot's
        neighbours among them as it would among all (module docstring)."""
        m = self.cfg.max_neighbors
        if m == 0 or state.agents.size == 0:
            return state.agents[:0]
        k = m + EXTRA_CANDIDATES
        if state.agents.size <= k:
            return state.agents  # all of them: RVO2's own range test is the whole filter
        centers = obs.obstacle_centers
        if state.agents.size != centers.shape[0]:  # else every disc: no gather
            centers = centers[state.agents]
        px, py = obs.position.tolist()
        dx, dy = centers[:, 0] - px, centers[:, 1] - py  # by column: (N, 2) - (2,) is 3x slower
        d2 = dx * dx + dy * dy
        near = np.flatnonzero(d2 < (self.cfg.neighbor_dist + REACH_SLACK) ** 2)
        if near.size > k:
            near = np.sort(near[np.argpartition(d2[near], k - 1)[:k]])  # sorted: slots keep their discs
        return state.agents[near]

    def _fill_slots(self, sim, state: ORCAState, near: np.ndarray, centers: list, velocities: list,
                    obs: Observation) -> None:
        """Obstacle ``near[j]`` into slot j + 1 (position, velocity, and its
        radius when the slot held another obstacle); the slots no longer in
        use to PARKED. Slots are added as needed."""
        held = state.slots  # held[j]: the obstacle in slot j + 1, -1 parked
        if near.size > len(held):
            tau, _ = self._horizon_and_step(obs.dt)
            for _ in range(near.size - len(held)):
                # max_neighbors 0, max_speed 0: it reacts to nobody and computes nothing
                sim.add_agent(PARKED, self.cfg.neighbor_dist, 0, tau, self.cfg.time_horizon_obst, 0.1, 0.0, (0.0, 0.0))
                held.append(-1)
        for j, (i, c, u) in enumerate(zip(near.tolist(), centers, velocities)):
            sim.set_agent_position(j + 1, c)
            sim.set_agent_velocity(j + 1, u)
            if held[j] != i:
                sim.set_agent_radius(j + 1, float(obs.obstacle_radii[i]))
                held[j] = i
        for j in range(near.size, len(held)):
            if held[j] != -1:
                sim.set_agent_position(j + 1, PARKED)
                held[j] = -1

    def step(self, obs: Observation, state: ORCAState):
        cfg = self.cfg
        if not self._fits(obs, state):
            state = self.reset(obs, None)
        elif state.hulls is not None and self._local(state.hulls) and \
                math.dist(obs.position - state.origin, state.built_at) > cfg.polygon_slack:
            # the robot left the region whose polygons the simulator holds
            state = self._build(obs, state.origin, state.agents, state.static, state.hulls)
        sim, origin = state.sim, state.origin
        v = np.asarray(obs.velocity, dtype=float)
        p = obs.position - origin
        sim.set_agent_position(0, (float(p[0]), float(p[1])))
        sim.set_agent_velocity(0, (float(v[0]), float(v[1])))
        pref = preferred_velocity(obs.position, obs.goal, obs.max_speed, obs.max_accel, obs.dt)
        sim.set_agent_pref_velocity(0, (float(pref[0]), float(pref[1])))
        near = self.candidates(obs, state)
        centers = obs.obstacle_centers[near] - origin
        told = obs.obstacle_velocities[near]
        if not cfg.reciprocal:
            told = 2.0 * told - v  # the one-sided constraint (module docstring)
        self._fill_slots(sim, state, near, centers.tolist(), told.tolist(), obs)
        sim.do_step()
        command = np.array(sim.get_agent_velocity(0).to_tuple(), dtype=float)
        if not np.all(np.isfinite(command)):
            # RVO2 divides by a zero length when the robot's centre sits on a
            # disc's centre with no relative motion: stop
            command = np.zeros(2)
        speed = float(np.hypot(command[0], command[1]))
        if speed > obs.max_speed:  # single precision can round above max_speed
            command *= obs.max_speed / speed
        return command, state, Diagnostics("orca", command)


def build_orca(cfg: ORCAConfig) -> ORCA:
    """The ORCA planner; pyrvo is imported here, not when the registry is."""
    check_config(cfg)
    return ORCA(cfg, import_rvo())
