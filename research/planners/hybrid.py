"""IAPF-MVVO (section 4): Improved APF by default, Maximum-Velocity VO when trapped.

The paper switches to MVVO when the robot is "trapped" (the stuck detector of
section 3.4.2 fires: local minimum or oscillation). Its flowchart (Fig. 8),
and with it the way back, is missing; the rule here (documented in
HybridConfig) is: return to IAPF ("escaped") once all of
1. the robot has been in MVVO at least ``min_dwell`` seconds,
2. it is at least ``leave_distance`` from the point where it was trapped,
3. it is at least ``leave_distance`` closer to the goal than it was there (a
   robot that has only side-stepped the trap would fall back into it), and
4. the goal direction is safe again: the full-speed velocity straight at the
   goal lies outside every velocity obstacle (eq. 3),
hold. 1-3 are the hysteresis that keeps the mode from chattering at the
trap; 4 means IAPF's attraction now points along a free line.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from research import velocity_obstacle as vo
from research.config import GainsConfig, HybridConfig, StuckConfig, VOConfig
from research.geometry import unit
from research.planners.apf import field_step
from research.planners.base import Diagnostics, Observation
from research.planners.velocity_obstacle import choose_velocity, observation_cones
from research.stuck import StuckDetector, StuckState

ESCAPED = "escaped"


def goal_direction_is_safe(obs: Observation, cfg: VOConfig) -> bool:
    """The velocity max_speed * unit(p_G - p_R) is outside the VO union (eq. 3)."""
    v = obs.max_speed * unit(obs.goal - obs.position)
    return not bool(vo.in_union(v[None, :], observation_cones(obs, cfg))[0])


@dataclass(frozen=True)
class HybridState:
    mode: str
    stuck: StuckState
    trapped_at: np.ndarray | None  # (2,) [m] where MVVO was engaged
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

    def _iapf(self, obs: Observation, state: HybridState, event: str | None):
        command, forces = field_step(obs, self.gains)
        return command, state, Diagnostics("iapf", command, forces=forces, event=event)

    def _mvvo(self, obs: Observation, state: HybridState, event: str | None):
        command, picture = choose_velocity(obs, self.vo_cfg, "mv")
        return command, state, Diagnostics("mvvo", command, vo=picture, event=event)

    def step(self, obs: Observation, state: HybridState):
        detector = StuckDetector(self.stuck_cfg, obs.dt)
        if state.mode == "iapf":
            stuck, reason = detector.update(state.stuck, obs.position)
            if reason is None:
                return self._iapf(obs, replace(state, stuck=stuck), None)
            distance = float(np.hypot(*(obs.goal - obs.position)))
            trapped = HybridState("mvvo", stuck, obs.position, obs.time, distance)
            return self._mvvo(obs, trapped, reason)
        leave = self.hybrid.leave_distance
        left = (
            obs.time - state.mvvo_since >= self.hybrid.min_dwell
            and np.hypot(*(obs.position - state.trapped_at)) >= leave
            and np.hypot(*(obs.goal - obs.position)) <= state.trapped_distance - leave
            and goal_direction_is_safe(obs, self.vo_cfg)
        )
        if left:
            return self._iapf(obs, HybridState("iapf", detector.reset(obs.position), None, 0.0), ESCAPED)
        return self._mvvo(obs, state, None)
