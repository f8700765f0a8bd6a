"""IAPF-MVVO (section 4): Improved APF by default, Maximum-Velocity VO when trapped.

The paper switches to MVVO when the robot is "trapped" (the stuck detector of
section 3.4.2 fires: local minimum or oscillation). Its flowchart (Fig. 8),
and with it the way back, is missing; the rules here are documented in
HybridConfig.

IAPF -> MVVO when
- the stuck detector fires ("local_minimum" or "oscillation"): the paper's
  switch; or
- IAPF's own velocity command would hit an obstacle (moving ones included)
  within ``safety_horizon`` seconds ("collision_risk"). This one is ours: the
  potential field ignores obstacle velocities and steered into a disc moving
  towards the robot in our crossing scenes. ``safety_horizon = 0`` switches
  it off and leaves the paper's hybrid.

MVVO -> IAPF ("escaped") once all of
1. the robot has been in MVVO at least ``min_dwell`` seconds,
2. IAPF's command is safe again (no collision within ``safety_horizon``),
3. the goal direction is safe: the full-speed velocity straight at the goal
   lies outside every velocity obstacle (eq. 3), and
4. after a trap: the robot is at least ``leave_distance`` from the point where
   it was trapped and that much closer to the goal than it was there (a robot
   that has only side-stepped the trap would fall back into it).
1 and 4 are the hysteresis that keeps the mode from chattering. Tests 2 and
3, MVVO itself and IAPF's force (eq. 13/14 + 15) run on the backend
``VOConfig.backend`` names (``UnionTests``; research.maths.fields_kernel for the
force and its collision check on numba, one call). The ``iapf`` planner
picks its field's backend with its own ``planner.backend``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from types import ModuleType
from typing import ClassVar

import numpy as np

from research.maths import vo_numpy as vo
from research.config import GainsConfig, HybridConfig, StuckConfig, VOConfig
from research.world.geometry import unit
from research.maths.potential_fields import field_step
from research.planners.base import Diagnostics, Forces, Observation
from research.planners.vo import choose_velocity, compiled_backend, observation_cones
from research.maths.stuck import StuckDetector, StuckState

ESCAPED = "escaped"
COLLISION_RISK = "collision_risk"


def goal_velocity(obs: Observation) -> np.ndarray:
    """max_speed * unit(p_G - p_R) (2,) [m/s]: full speed straight at the goal."""
    return obs.max_speed * unit(obs.goal - obs.position)


def goal_direction_is_safe(obs: Observation, cones: "vo.Cones") -> bool:
    """The goal velocity is outside the VO union (eq. 3)."""
    return not bool(vo.in_union(goal_velocity(obs)[None, :], cones)[0])


def collides_within(command: np.ndarray, cones: "vo.Cones", horizon: float) -> bool:
    """Holding ``command`` would enter an inflated obstacle within ``horizon`` [s]."""
    if horizon <= 0.0 or cones.n == 0:
        return False
    return bool(vo.time_to_collision(command[None, :], cones)[0] < horizon)


@dataclass(frozen=True)
class UnionTests:
    """The switching rules' questions about one observation's VO union, on
    the backend of ``cfg``. ``compiled``: research.maths.velocity_obstacles, which answers
    from the raw obstacle arrays and builds no cones; None: the reference,
    whose cones are built on first need and shared with the MV decision."""

    obs: Observation
    cfg: VOConfig
    compiled: ModuleType | None

    @cached_property
    def cones(self) -> "vo.Cones | None":
        """The reference's cones; None with the compiled backend (MV then
        draws its own picture, when read)."""
        return observation_cones(self.obs, self.cfg) if self.compiled is None else None

    def iapf_command(self, gains: GainsConfig, horizon: float) -> tuple[np.ndarray, Forces, bool]:
        """IAPF's command and forces (eq. 8) and whether holding the command
        would hit an obstacle within ``horizon`` [s]; compiled, one call."""
        if self.compiled is None:
            command, forces = field_step(self.obs, gains)
            return command, forces, horizon > 0.0 and collides_within(command, self.cones, horizon)
        from research.maths import fields_kernel as apf_compiled

        command, forces, ttc = apf_compiled.field_and_collision(self.obs, gains, self.cfg.margin)
        return command, forces, horizon > 0.0 and ttc < horizon

    def goal_direction_is_safe(self) -> bool:
        """The goal velocity is outside the VO union (eq. 3)."""
        if self.compiled is None:
            return goal_direction_is_safe(self.obs, self.cones)
        o = self.obs
        return not self.compiled.in_union(goal_velocity(o), o.position, o.radius, o.obstacle_centers, o.obstacle_radii,
                                          o.obstacle_velocities, self.cfg.margin, self.cfg.horizon)


@dataclass(frozen=True)
class HybridState:
    mode: str
    stuck: StuckState
    trapped_at: np.ndarray | None  # (2,) [m] where MVVO was engaged by a trap; None after a collision risk
    mvvo_since: float  # [s]
    trapped_distance: float = float("inf")  # [m] distance to the goal where it was trapped


@dataclass(frozen=True)
class IAPFMVVO:
    gains: GainsConfig
    stuck_cfg: StuckConfig
    vo_cfg: VOConfig
    hybrid: HybridConfig
    name: ClassVar[str] = "iapf_mvvo"
    modes: ClassVar[tuple[str, ...]] = ("iapf", "mvvo")
    can_escape: ClassVar[bool] = True

    def __post_init__(self) -> None:
        compiled_backend(self.vo_cfg)  # a wrong backend, or numba missing, stops before the episode

    def reset(self, obs: Observation, rng: np.random.Generator) -> HybridState:
        return HybridState("iapf", StuckDetector(self.stuck_cfg, obs.dt).reset(obs.position), None, 0.0)

    def _mvvo(self, obs: Observation, state: HybridState, event: str | None, union: UnionTests):
        command, picture = choose_velocity(obs, self.vo_cfg, "mv", union.cones)
        return command, state, Diagnostics("mvvo", command, vo=picture, event=event)

    def step(self, obs: Observation, state: HybridState):
        detector = StuckDetector(self.stuck_cfg, obs.dt)
        union = UnionTests(obs, self.vo_cfg, compiled_backend(self.vo_cfg))
        command, forces, risky = union.iapf_command(self.gains, self.hybrid.safety_horizon)

        if state.mode == "iapf":
            stuck, reason = detector.update(state.stuck, obs.position)
            if reason is not None:
                distance = float(np.hypot(*(obs.goal - obs.position)))
                return self._mvvo(obs, HybridState("mvvo", stuck, obs.position, obs.time, distance), reason, union)
            if risky:
                return self._mvvo(obs, HybridState("mvvo", stuck, None, obs.time), COLLISION_RISK, union)
            return command, replace(state, stuck=stuck), Diagnostics("iapf", command, forces=forces)

        leave = self.hybrid.leave_distance
        past_trap = state.trapped_at is None or (
            np.hypot(*(obs.position - state.trapped_at)) >= leave
            and np.hypot(*(obs.goal - obs.position)) <= state.trapped_distance - leave
        )
        if (
            obs.time - state.mvvo_since >= self.hybrid.min_dwell
            and not risky
            and past_trap
            and union.goal_direction_is_safe()
        ):
            back = HybridState("iapf", detector.reset(obs.position), None, 0.0)
            return command, back, Diagnostics("iapf", command, forces=forces, event=ESCAPED)
        return self._mvvo(obs, state, None, union)
