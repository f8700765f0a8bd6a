"""The potential-field planners: Khatib's traditional APF (section 3.2) and
the Improved APF (section 3.3), following the force of eq. 8 built by
research.maths.potential_fields; and that force and command at the robot of
an observation, which IAPF-SA and IAPF-MVVO follow in their IAPF mode."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, ClassVar

import numpy as np

from research.config import GainsConfig
from research.maths.potential_fields import (
    FieldLaw, apf_law, disc_arrays, field_command, field_command_ttc, iapf_law, velocity_law,
)
from research.planners.base import Diagnostics, Forces, Observation


def field_step(
    obs: Observation, gains: GainsConfig, law_of: Callable[[GainsConfig], FieldLaw] = iapf_law
) -> tuple[np.ndarray, Forces]:
    """The forces at the robot (eq. 8) of the field ``law_of(gains)`` (the
    Improved APF by default) and the velocity command [m/s] they give, in
    one compiled call."""
    c, r, g = disc_arrays(obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_groups)
    unit, gain = velocity_law(gains)
    p, q = obs.position, obs.goal
    ax, ay, rx, ry, vx, vy = field_command(float(p[0]), float(p[1]), float(q[0]), float(q[1]), c, r, g,
                                           float(obs.radius), float(obs.max_speed), unit, gain, *law_of(gains))
    return np.array([vx, vy]), Forces(attractive=np.array([ax, ay]), repulsive=np.array([rx, ry]))


def field_and_collision(obs: Observation, gains: GainsConfig, margin: float) -> tuple[np.ndarray, Forces, float]:
    """``field_step`` of the Improved APF and the time [s] to collision of its
    command (the horizon ignored, VO inflation ``margin`` [m]; inf if
    never), in one compiled call: what IAPF-MVVO asks at every step."""
    c, r, g = disc_arrays(obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_groups)
    u = np.ascontiguousarray(obs.obstacle_velocities, dtype=np.float64).reshape(-1, 2)
    if u.shape[0] != c.shape[0]:
        raise ValueError(f"obstacle velocities {u.shape} and centers {c.shape} disagree")
    unit, gain = velocity_law(gains)
    p, q = obs.position, obs.goal
    ax, ay, rx, ry, vx, vy, ttc = field_command_ttc(
        float(p[0]), float(p[1]), float(q[0]), float(q[1]), c, r, g, u, float(obs.radius), float(obs.max_speed),
        unit, gain, float(margin), *iapf_law(gains),
    )
    return np.array([vx, vy]), Forces(attractive=np.array([ax, ay]), repulsive=np.array([rx, ry])), ttc


@dataclass(frozen=True)
class APF:
    """Traditional APF (section 3.2): follow eq. 8's force, built from eq. 10
    and eq. 12. Stateless; no escape from local minima."""

    gains: GainsConfig
    name: ClassVar[str] = "apf"
    modes: ClassVar[tuple[str, ...]] = ("apf",)
    can_escape: ClassVar[bool] = False

    def reset(self, obs: Observation, rng: np.random.Generator) -> None:
        return None

    def step(self, obs: Observation, state: None) -> tuple[np.ndarray, None, Diagnostics]:
        command, forces = field_step(obs, self.gains, apf_law)
        return command, None, Diagnostics("apf", command, forces=forces)


@dataclass(frozen=True)
class IAPF:
    """Improved APF (section 3.3): eq. 13 or 14 attraction, eq. 15 repulsion.
    Bounded attraction removes the gravity imbalance of eq. 10; local minima
    remain. Stateless; no escape."""

    gains: GainsConfig
    name: ClassVar[str] = "iapf"
    modes: ClassVar[tuple[str, ...]] = ("iapf",)
    can_escape: ClassVar[bool] = False

    def __post_init__(self) -> None:
        iapf_law(self.gains)  # a wrong gains.attraction or velocity_mode stops before the episode
        velocity_law(self.gains)

    def reset(self, obs: Observation, rng: np.random.Generator) -> None:
        return None

    def step(self, obs: Observation, state: None) -> tuple[np.ndarray, None, Diagnostics]:
        command, forces = field_step(obs, self.gains)
        return command, None, Diagnostics("iapf", command, forces=forces)
