"""The one interface every planner implements.

A planner object holds only its fixed gains and limits. Evolving state goes in
and out explicitly, one control step being a call

    step(observation, state) -> (command, state, diagnostics)

The diagnostics (forces, cones, temperature, mode) are returned, never logged
by the planner: the simulation loop hands them to a logging sink if it has one.
The only mutable objects a planner may hold in its state are the run's seeded
``np.random.Generator`` (stochastic planners draw from it and nothing else)
and a workspace every input of which is overwritten from the observation at
each step (``orca`` keeps its RVO2 simulator so; see research/planners/baselines/orca.py),
so that a step is still a function of the observation and the state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Callable, ClassVar, Protocol

import numpy as np


@dataclass(frozen=True)
class Observation:
    """What the robot knows at one instant (section 2: positions and
    velocities of every object are known).

    position, velocity, goal: (2,) [m], [m/s], [m]. obstacle_centers (N, 2)
    [m], obstacle_radii (N,) [m], obstacle_velocities (N, 2) [m/s].
    obstacle_groups (N,) int: discs with the same group form one obstacle (a
    wall); groups are contiguous runs. bounds: workspace (xmin, ymin, xmax,
    ymax) [m].
    """

    time: float  # [s]
    dt: float  # [s] control period
    position: np.ndarray
    velocity: np.ndarray
    radius: float  # [m]
    max_speed: float  # [m/s]
    max_accel: float  # [m/s^2]
    goal: np.ndarray
    goal_tolerance: float  # [m]
    obstacle_centers: np.ndarray
    obstacle_radii: np.ndarray
    obstacle_velocities: np.ndarray
    obstacle_groups: np.ndarray
    bounds: np.ndarray


@dataclass(frozen=True)
class Forces:
    """Eq. 8: F = F_att + F_rep at the robot, each (2,) [field units]."""

    attractive: np.ndarray
    repulsive: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.attractive + self.repulsive


Picture = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # apex, left, right, rav


@dataclass(frozen=True)
class VODiagnostics:
    """The velocity-space picture of one MVVO / VO step.

    apex (M, 2), left (M, 2), right (M, 2): each cone drawn as its apex and
    the unit directions of its two edges [m/s]. rav (K, 2): sampled reachable
    avoidance velocities (eq. 4). wedge: goal direction angle and half-angle
    [rad] actually used. chosen (2,) [m/s]. fallback: "none", "widened",
    "max_ttc", "stop" or "goal_ray" (freed by goal-aware truncation).

    The four arrays are drawn by ``picture`` on first access, once: building
    the cones and testing the RAV samples costs more than the compiled MV
    decision itself, and an unlogged run never reads them. ``of`` takes
    arrays already at hand.
    """

    picture: Callable[[], Picture] = field(repr=False)
    goal_angle: float
    half_angle: float
    chosen: np.ndarray
    fallback: str
    rules: dict[str, float] = field(default_factory=dict)  # the VO rules' inputs (VOConfig's options), logged

    @classmethod
    def of(cls, apex, left, right, rav, goal_angle: float, half_angle: float, chosen, fallback: str) -> VODiagnostics:
        arrays = (apex, left, right, rav)
        return cls(lambda: arrays, goal_angle, half_angle, chosen, fallback)

    @cached_property
    def _drawn(self) -> Picture:
        return self.picture()

    @property
    def apex(self) -> np.ndarray:
        return self._drawn[0]

    @property
    def left(self) -> np.ndarray:
        return self._drawn[1]

    @property
    def right(self) -> np.ndarray:
        return self._drawn[2]

    @property
    def rav(self) -> np.ndarray:
        return self._drawn[3]


@dataclass(frozen=True)
class SADiagnostics:
    """One step of the Simulated Annealing escape (eq. 17-19)."""

    temperature: float  # T_i
    cost: float  # C of the current SA point (eq. 17)
    candidate: np.ndarray  # (2,) [m] the point drawn this iteration (NaN when none was drawn)
    candidate_cost: float  # NaN when none was drawn
    accepted: bool  # the candidate became the next waypoint
    waypoint: np.ndarray  # (2,) [m] where the robot is heading


@dataclass(frozen=True)
class Diagnostics:
    """What a planner computed in one step, for the log and for analysis.

    mode: the planner's current mode (one of its ``modes``). event: the reason
    of a mode switch that happened in this step ("local_minimum",
    "oscillation", "escaped", ...), None otherwise.
    """

    mode: str
    command: np.ndarray  # (2,) [m/s] the velocity the planner asked for
    forces: Forces | None = None
    vo: VODiagnostics | None = None
    sa: SADiagnostics | None = None
    event: str | None = None
    # named scalars of a planner's own rules (IAPF-MVVO+'s speed rule and
    # escalation), logged as series/rules/<name>; with ``vo.rules``
    rules: dict[str, float] = field(default_factory=dict)


class Planner(Protocol):
    """A reactive planner: fixed parameters in the object, state passed through."""

    name: ClassVar[str]
    # Mode names; the index of a mode is the value of the logged mode series.
    modes: ClassVar[tuple[str, ...]]
    # True when the planner has its own way out of a trap; the loop then does
    # not end its episode as "stuck" (it runs until reached, collision or timeout).
    can_escape: ClassVar[bool]

    def reset(self, obs: Observation, rng: np.random.Generator) -> Any:
        """The planner state before the first step."""
        ...

    def step(self, obs: Observation, state: Any) -> tuple[np.ndarray, Any, Diagnostics]:
        """One control step: the commanded velocity (2,) [m/s], the next state,
        and the diagnostics of this step."""
        ...
