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
1 and 4 are the hysteresis that keeps the mode from chattering. Test 3 and
MVVO itself are research.maths.velocity_obstacles' (through
research.planners.vo); IAPF's force (eq. 13/14 + 15) and test 2, the time to
collision of its command, are one compiled call
(research.planners.apf.field_and_collision).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from research.config import GainsConfig, HybridConfig, StuckConfig, VOConfig
from research.maths.stuck import StuckDetector, StuckState
from research.planners.apf import field_and_collision
from research.planners.base import Diagnostics, Forces, Observation
from research.planners.vo import choose_velocity, in_union
from research.world.geometry import unit

ESCAPED = "escaped"
COLLISION_RISK = "collision_risk"


def goal_velocity(obs: Observation) -> np.ndarray:
    """max_speed * unit(p_G - p_R) (2,) [m/s]: full speed straight at the goal."""
    return obs.max_speed * unit(obs.goal - obs.position)


def goal_direction_is_safe(obs: Observation, cfg: VOConfig) -> bool:
    """The goal velocity is outside the VO union (eq. 3)."""
    return not in_union(goal_velocity(obs), obs, cfg)


def iapf_command(obs: Observation, gains: GainsConfig, cfg: VOConfig, horizon: float
                 ) -> tuple[np.ndarray, Forces, bool]:
    """IAPF's command and forces (eq. 8) and whether holding the command would
    hit an obstacle within ``horizon`` [s], in one compiled call."""
    command, forces, ttc = field_and_collision(obs, gains, cfg.margin)
    return command, forces, horizon > 0.0 and ttc < horizon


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

    def reset(self, obs: Observation, rng: np.random.Generator) -> HybridState:
        return HybridState("iapf", StuckDetector(self.stuck_cfg, obs.dt).reset(obs.position), None, 0.0)

    def _mvvo(self, obs: Observation, state: HybridState, event: str | None):
        command, picture = choose_velocity(obs, self.vo_cfg, "mv")
        return command, state, Diagnostics("mvvo", command, vo=picture, event=event)

    def step(self, obs: Observation, state: HybridState):
        detector = StuckDetector(self.stuck_cfg, obs.dt)
        command, forces, risky = iapf_command(obs, self.gains, self.vo_cfg, self.hybrid.safety_horizon)

        if state.mode == "iapf":
            stuck, reason = detector.update(state.stuck, obs.position)
            if reason is not None:
                distance = float(np.hypot(*(obs.goal - obs.position)))
                return self._mvvo(obs, HybridState("mvvo", stuck, obs.position, obs.time, distance), reason)
            if risky:
                return self._mvvo(obs, HybridState("mvvo", stuck, None, obs.time), COLLISION_RISK)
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
            and goal_direction_is_safe(obs, self.vo_cfg)
        ):
            back = HybridState("iapf", detector.reset(obs.position), None, 0.0)
            return command, back, Diagnostics("iapf", command, forces=forces, event=ESCAPED)
        return self._mvvo(obs, state, None)
