"""IAPF with a Simulated Annealing escape (section 3.4, eq. 17-19).

References: S. Kirkpatrick et al., "Optimization by simulated annealing",
Science 1983; the paper, section 3.4.2.

The robot follows the Improved APF until the stuck detector fires. It then
anneals: from its current point p_{i-1} it draws a candidate p_i uniformly in a
disc of ``candidate_radius``, and moves to it if the candidate is better by
the cost of eq. 17, or with the probability of eq. 18 if worse; each
iteration cools the temperature by eq. 19. One iteration is run each time the
robot reaches its current SA waypoint, so the robot physically walks the
annealing chain. The escape ends ("escaped") when the cost of the point
reached falls below epsilon, or ("sa_budget") after ``max_iterations``.

Choices the paper leaves open (documented in SAConfig):
- |F_avg| of eq. 17 is the mean |F| over a square grid of spacing
  ``grid_resolution`` covering the workspace bounds, excluding grid points
  inside an (inflated) obstacle, with the obstacles where they are at t = 0.
- Candidates whose straight segment from the robot comes closer than
  ``clearance_margin`` to an obstacle are infeasible: rejected without the
  eq. 18 draw.
- The temperature restarts at T_0 for every escape.
All randomness comes from the run's generator, held in the planner state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from research.config import GainsConfig, SAConfig, StuckConfig
from research.maths.potential_fields import iapf_forces
from research.maths.stuck import StuckDetector, StuckState
from research.planners.apf import field_step
from research.planners.base import Diagnostics, Observation, SADiagnostics
from research.world.geometry import norm, swept_clearance

ESCAPED = "escaped"
SA_BUDGET = "sa_budget"


def force_magnitude(points, goal, centers, radii, robot_radius, gains: GainsConfig, groups=None) -> np.ndarray:
    """|F(p)| of the Improved APF (eq. 8 with eq. 13/14 and 15): (P, 2) -> (P,)."""
    att, rep = iapf_forces(points, goal, centers, radii, robot_radius, gains, groups)
    return norm(att + rep)


def workspace_grid(bounds: np.ndarray, resolution: float) -> np.ndarray:
    """Grid points (P, 2) of spacing ``resolution`` [m] over (xmin, ymin, xmax, ymax)."""
    xs = np.arange(bounds[0], bounds[2] + 0.5 * resolution, resolution)
    ys = np.arange(bounds[1], bounds[3] + 0.5 * resolution, resolution)
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def mean_force_magnitude(
    bounds, resolution, goal, centers, radii, robot_radius, gains: GainsConfig, groups=None, batch: int = 4096
) -> float:
    """|F_avg| of eq. 17: mean |F| over the free points of the workspace grid."""
    grid = workspace_grid(bounds, resolution)
    if centers.shape[0]:
        free = np.ones(grid.shape[0], dtype=bool)
        for lo in range(0, grid.shape[0], batch):
            chunk = grid[lo:lo + batch]
            d = norm(chunk[:, None, :] - centers[None, :, :]) - radii[None, :] - robot_radius
            free[lo:lo + batch] = np.all(d > 0.0, axis=1)
        grid = grid[free]
    total = 0.0
    for lo in range(0, grid.shape[0], batch):
        chunk = grid[lo:lo + batch]
        total += float(np.sum(force_magnitude(chunk, goal, centers, radii, robot_radius, gains, groups)))
    return total / max(1, grid.shape[0])


def annealing_cost(force_magnitudes: np.ndarray, f_avg: float) -> np.ndarray:
    """Eq. 17: C(p) = | |F_avg| - |F(p)| |."""
    return np.abs(f_avg - force_magnitudes)


def acceptance_probability(cost_new: float, cost_old: float, temperature: float) -> float:
    """Eq. 18: P = 1 / (1 + exp((C(p_i) - C(p_{i-1})) / T)) for a worse candidate
    (0 < P <= 1/2); a candidate that is not worse is always accepted (P = 1)."""
    delta = cost_new - cost_old
    if delta <= 0.0:
        return 1.0
    if temperature <= 0.0:
        return 0.0
    z = delta / temperature
    return 0.0 if z > 700.0 else 1.0 / (1.0 + math.exp(z))


def cool(temperature: float, alpha: float) -> float:
    """Eq. 19: T_i = alpha * T_{i-1}."""
    return alpha * temperature


def draw_in_disc(rng: np.random.Generator, center: np.ndarray, radius: float) -> np.ndarray:
    """A point uniform in the disc (area-uniform: r = R sqrt(u))."""
    r = radius * math.sqrt(rng.random())
    a = 2.0 * math.pi * rng.random()
    return center + r * np.array([math.cos(a), math.sin(a)])


def segment_is_free(p: np.ndarray, q: np.ndarray, centers, radii, robot_radius: float, margin: float = 0.0) -> bool:
    """The straight move p -> q keeps the robot disc more than ``margin`` [m]
    off every obstacle disc."""
    if centers.shape[0] == 0:
        return True
    clear = swept_clearance(p - centers, np.broadcast_to(q - p, centers.shape), 1.0, radii + robot_radius)
    return bool(np.all(clear > margin))


def seek(position: np.ndarray, target: np.ndarray, max_speed: float, max_accel: float, dt: float) -> np.ndarray:
    """Velocity towards a target: max_speed, capped by the speed from which the
    robot can still brake to a stop on the remaining distance, sqrt(2 a d),
    and by the speed that arrives within one step, d / dt. Without the braking
    cap the robot overshoots the waypoint by up to v^2 / 2a."""
    offset = target - position
    dist = float(np.hypot(*offset))
    if dist == 0.0:
        return np.zeros(2)
    speed = min(max_speed, dist / dt, math.sqrt(2.0 * max_accel * dist))
    return offset * (speed / dist)


@dataclass(frozen=True)
class AnnealState:
    temperature: float
    point: np.ndarray  # (2,) p_{i-1}, the last accepted point
    cost: float  # C(p_{i-1})
    waypoint: np.ndarray  # (2,) where the robot is walking
    iterations: int


@dataclass(frozen=True)
class IAPFSAState:
    mode: str
    stuck: StuckState
    anneal: AnnealState | None
    f_avg: float
    rng: np.random.Generator


@dataclass(frozen=True)
class IAPFSA:
    """Improved APF with a Simulated Annealing escape (section 3.4)."""

    gains: GainsConfig
    stuck_cfg: StuckConfig
    sa: SAConfig
    name: ClassVar[str] = "iapf_sa"
    modes: ClassVar[tuple[str, ...]] = ("iapf", "sa")
    can_escape: ClassVar[bool] = True

    def reset(self, obs: Observation, rng: np.random.Generator) -> IAPFSAState:
        f_avg = mean_force_magnitude(
            obs.bounds, self.sa.grid_resolution, obs.goal, obs.obstacle_centers,
            obs.obstacle_radii, obs.radius, self.gains, obs.obstacle_groups,
        )
        detector = StuckDetector(self.stuck_cfg, obs.dt)
        return IAPFSAState("iapf", detector.reset(obs.position), None, f_avg, rng)

    def _cost(self, obs: Observation, points: np.ndarray, f_avg: float) -> np.ndarray:
        mags = force_magnitude(
            points, obs.goal, obs.obstacle_centers, obs.obstacle_radii, obs.radius, self.gains, obs.obstacle_groups
        )
        return annealing_cost(mags, f_avg)

    def step(self, obs: Observation, state: IAPFSAState):
        detector = StuckDetector(self.stuck_cfg, obs.dt)
        if state.mode == "iapf":
            stuck, reason = detector.update(state.stuck, obs.position)
            if reason is None:
                command, forces = field_step(obs, self.gains)
                return command, replace(state, stuck=stuck), Diagnostics("iapf", command, forces=forces)
            cost = float(self._cost(obs, obs.position[None, :], state.f_avg)[0])
            anneal = AnnealState(self.sa.t0, obs.position, cost, obs.position, 0)
            return self._anneal(obs, replace(state, mode="sa", stuck=stuck, anneal=anneal), event=reason)
        return self._anneal(obs, state, event=None)

    def _anneal(self, obs: Observation, state: IAPFSAState, event: str | None):
        a = state.anneal
        candidate, candidate_cost, accepted = np.full(2, np.nan), math.nan, False
        if np.hypot(*(obs.position - a.waypoint)) <= self.sa.reach_tolerance:
            point = obs.position
            escaped = a.iterations > 0 and a.cost < self.sa.epsilon
            if escaped or a.iterations >= self.sa.max_iterations:
                return self._leave(obs, state, ESCAPED if escaped else SA_BUDGET)
            candidate = draw_in_disc(state.rng, point, self.sa.candidate_radius)
            feasible = segment_is_free(
                point, candidate, obs.obstacle_centers, obs.obstacle_radii, obs.radius, self.sa.clearance_margin
            )
            if feasible:
                candidate_cost = float(self._cost(obs, candidate[None, :], state.f_avg)[0])
                p_accept = acceptance_probability(candidate_cost, a.cost, a.temperature)
                accepted = p_accept >= 1.0 or state.rng.random() < p_accept
            if accepted:
                a = AnnealState(cool(a.temperature, self.sa.alpha), candidate, candidate_cost, candidate, a.iterations + 1)
            else:
                a = replace(a, temperature=cool(a.temperature, self.sa.alpha), point=point, iterations=a.iterations + 1)
        command = seek(obs.position, a.waypoint, obs.max_speed, obs.max_accel, obs.dt)
        diag = Diagnostics(
            "sa",
            command,
            sa=SADiagnostics(a.temperature, a.cost, candidate, candidate_cost, accepted, a.waypoint),
            event=event,
        )
        return command, replace(state, mode="sa", anneal=a), diag

    def _leave(self, obs: Observation, state: IAPFSAState, reason: str):
        detector = StuckDetector(self.stuck_cfg, obs.dt)
        fresh = replace(state, mode="iapf", anneal=None, stuck=detector.reset(obs.position))
        command, forces = field_step(obs, self.gains)
        return command, fresh, Diagnostics("iapf", command, forces=forces, event=reason)
