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
the regular polygons circumscribing its discs, added once when the
simulator is built: RVO2's own one-sided treatment of static obstacles,
with ``time_horizon_obst``, whatever ``reciprocal`` says. The hull is exact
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

State. The simulator is kept across steps, in the planner state, not in
the planner: building one (add_agent per disc, the static polygons) costs
0.5 ms at two_static and 26 ms at narrow_corridor (the hulls of its 308
wall discs), against 23 and 30 us for a step that only updates it. This
departs from "the state holds no mutable object but the generator": the
simulator is a workspace whose every input to the robot's choice (its
position, velocity and preferred velocity; the agents' positions and
velocities; the polygons, fixed) is overwritten from the observation each
step, so the command is a function of the observation alone. It is rebuilt
when the number of obstacles or the set of static ones changes (never
within one scenario, whose obstacles are fixed).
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


@dataclass(frozen=True)
class ORCAState:
    """sim: the pyrvo.RVOSimulator workspace (see the module docstring).
    origin (2,) [m]: the simulator's origin (the robot's start). agents (M,)
    int: the obstacles that are RVO2 agents 1..M, in this order. static (N,)
    bool and static_centers: what the simulator was built for."""

    sim: Any
    origin: np.ndarray
    agents: np.ndarray
    static: np.ndarray
    static_centers: np.ndarray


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

    def reset(self, obs: Observation, rng: np.random.Generator) -> ORCAState:
        cfg = self.cfg
        static = ~np.any(obs.obstacle_velocities != 0.0, axis=1)
        origin = np.array(obs.position, dtype=float)
        tau, step = self._horizon_and_step(obs.dt)
        sim = self.rvo.RVOSimulator()
        sim.set_time_step(step)
        sim.add_agent((0.0, 0.0), cfg.neighbor_dist, cfg.max_neighbors, tau, cfg.time_horizon_obst,
                      obs.radius + cfg.margin, obs.max_speed, (0.0, 0.0))
        as_agent = ~static if cfg.static_obstacles == "polygons" else np.ones_like(static)
        agents = np.flatnonzero(as_agent)
        for i in agents:
            # max_neighbors 0, max_speed 0: it reacts to nobody and computes nothing
            c = obs.obstacle_centers[i] - origin
            sim.add_agent((float(c[0]), float(c[1])), cfg.neighbor_dist, 0, tau, cfg.time_horizon_obst,
                          float(obs.obstacle_radii[i]), 0.0, (0.0, 0.0))
        if cfg.static_obstacles == "polygons" and static.any():
            for poly in static_polygons(obs.obstacle_centers[static] - origin, obs.obstacle_radii[static],
                                        obs.obstacle_groups[static], cfg.polygon_sides):
                sim.add_obstacle([(float(x), float(y)) for x, y in poly])
            sim.process_obstacles()
        return ORCAState(sim, origin, agents, static, obs.obstacle_centers[static].copy())

    def _fits(self, obs: Observation, state: ORCAState) -> bool:
        static = ~np.any(obs.obstacle_velocities != 0.0, axis=1)
        if static.shape != state.static.shape or not np.array_equal(static, state.static):
            return False
        # polygons are fixed in the simulator: they must not have moved
        return self.cfg.static_obstacles != "polygons" or np.array_equal(obs.obstacle_centers[static], state.static_centers)

    def step(self, obs: Observation, state: ORCAState):
        if not self._fits(obs, state):
            state = self.reset(obs, None)
        sim, origin = state.sim, state.origin
        v = np.asarray(obs.velocity, dtype=float)
        p = obs.position - origin
        sim.set_agent_position(0, (float(p[0]), float(p[1])))
        sim.set_agent_velocity(0, (float(v[0]), float(v[1])))
        pref = preferred_velocity(obs.position, obs.goal, obs.max_speed, obs.max_accel, obs.dt)
        sim.set_agent_pref_velocity(0, (float(pref[0]), float(pref[1])))
        centers = obs.obstacle_centers[state.agents] - origin
        told = obs.obstacle_velocities[state.agents]
        if not self.cfg.reciprocal:
            told = 2.0 * told - v  # the one-sided constraint (module docstring)
        for j, (c, u) in enumerate(zip(centers.tolist(), told.tolist()), start=1):
            sim.set_agent_position(j, c)
            sim.set_agent_velocity(j, u)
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
