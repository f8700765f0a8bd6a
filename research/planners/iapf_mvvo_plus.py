"""IAPF-MVVO+: the paper's hybrid (section 4) with a rule for each of its
measured weaknesses, each switchable (docs/ablation.md).

It keeps the structure of research.planners.iapf_mvvo: the Improved APF by
default, MVVO when trapped (the stuck detector of section 3.4.2) or when the
field's command would collide (``HybridConfig.safety_horizon``), back to IAPF
by the same escape test. The rules, each off in the paper's hybrid:

1. Goal-aware truncation (``VOConfig.goal_truncation``): a cone is cut where
   a collision could only come after the robot has reached the goal, where
   it stops. MV and TG may then drive straight at a goal in front of an
   obstacle; the collision-risk switch and the escape test ignore such
   collisions too (research.planners.vo).
2. A per-obstacle horizon (``VOConfig.moving_horizon``): moving obstacles out
   of reach within it are left out; static ones keep their untruncated cone.
3. A speed rule (``PlusConfig.speed_rule = "ttc"``): along IAPF's force, the
   speed whose time to collision is ``speed_horizon``, instead of a speed
   proportional to the force, which crawls where the forces nearly cancel.
   A force with no component towards the goal keeps the proportional map:
   full speed backwards out of a trap's mouth would carry the robot away
   from it before the stuck detector could fire.
4. A progress detector in MVVO mode (``PlusConfig.mvvo_stuck``) with an
   escalation: widen the wedge, drive TG, or hand the robot back to the
   field.
5. A switch-back without chatter (``PlusConfig.backoff``): the minimum dwell
   in MVVO doubles after each escape that MVVO had to take back soon.
6. Evasion (``PlusConfig.evade``): when no velocity within one step's reach
   is safe (MV's max-time-to-collision or stop fallback), the robot heads
   for a velocity of the whole speed disc instead, chosen by the path the
   acceleration limit drives on the way to it (``ramp_contact``): the
   latest first contact, then the most progress towards the goal.
7. A margin for moving discs (``VOConfig.moving_margin``): every moving disc
   a VO decision keeps is that much larger (research.planners.vo.for_decision),
   so MV's answer, on a cone's edge, does not graze a disc that may turn.

Every rule's inputs are returned in the diagnostics' ``rules`` (logged as
series/rules/<name>) and every escalation is an event.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from research.config import GainsConfig, HybridConfig, PlusConfig, StuckConfig, VOConfig
from research.maths import velocity_obstacles as vo
from research.maths.stuck import StuckDetector, StuckState
from research.planners.apf import field_step
from research.planners.base import Diagnostics, Forces, Observation
from research.planners.iapf_mvvo import COLLISION_RISK, ESCAPED, goal_velocity
from research.planners.vo import choose_velocity, collides_before_goal, goal_entry_time, for_decision
from research.world.dynamics import integrate, limit_velocity

NO_PROGRESS = "no_progress"
NOTHING_SAFE = ("max_ttc", "stop")  # MV's fallbacks when no velocity within one step's reach is safe (rule 6)


@dataclass(frozen=True)
class PlusState:
    mode: str
    stuck: StuckState  # the IAPF-mode detector
    trapped_at: np.ndarray | None  # (2,) [m] where a trap engaged MVVO; None after a collision risk
    trapped_distance: float  # [m] to the goal there
    mvvo_since: float  # [s]
    dwell: float  # [s] the minimum stay of this MVVO stay (rule 5)
    escaped_at: float  # [s] the last MVVO -> IAPF switch (-inf: none)
    progress: tuple[tuple[float, float], ...] = ()  # MVVO: (time [s], distance to goal [m]), oldest first
    level: int = 0  # escalation steps taken in this MVVO stay
    evading: np.ndarray | None = None  # (2,) [m/s] rule 6's target while the robot heads for it


def speed_by_ttc(obs: Observation, force: np.ndarray, cfg: VOConfig, horizon: float
                 ) -> tuple[np.ndarray, float]:
    """Rule 3: the command along ``force`` (2,) at the speed [m/s] that keeps
    ``horizon`` [s] of time to collision: max_speed * min(1, ttc / horizon),
    ttc being the time to collision at full speed along the force (inf when
    it would reach the goal first, with goal-aware truncation). Against static
    obstacles the command's own time to collision is then exactly
    ``horizon`` whenever it is below full speed. Returns (command, ttc)."""
    norm = math.hypot(float(force[0]), float(force[1]))
    if norm == 0.0:
        return np.zeros(2), math.inf
    full = obs.max_speed * force / norm
    ttc = vo.time_to_collision(full, obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                               obs.obstacle_velocities, cfg.margin)
    if cfg.goal_truncation and ttc >= goal_entry_time(full, obs):
        ttc = math.inf
    return full * min(1.0, ttc / horizon), ttc


def ramp_contact(obs: Observation, targets: np.ndarray, horizon: float, margin: float) -> np.ndarray:
    """Rule 6's test: for each target velocity (C, 2) [m/s], the first
    contact [s] of the path the loop drives while the robot is commanded to
    it, inf when none comes within ``horizon`` [s].

    The path is the loop's own (research.world.dynamics): from obs.velocity,
    each step's velocity is the target limited to RV around the last one
    (``limit_velocity``), and the position integrates it over the step. Every
    obstacle keeps its velocity. Within each step the relative motion is a
    straight line, whose entry into the disc of radius r_i + r + ``margin``
    [m] is VO's collision time (``vo.entry_times``): the first step whose
    entry comes within the step gives the contact. Only the discs that some
    path within max_speed can touch within ``horizon`` (``vo.reach_times``:
    every such path stays within max_speed * t of the start) are tested, one
    step at a time, so a crowded scene costs the discs nearby, not all."""
    targets = np.asarray(targets, dtype=float).reshape(-1, 2)
    first = np.full(targets.shape[0], math.inf)
    steps = math.ceil(horizon / obs.dt - 1e-9)
    if obs.obstacle_centers.shape[0] == 0 or steps <= 0:
        return first
    near = vo.reach_times(obs.position, obs.max_speed, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                          obs.obstacle_velocities, margin) < horizon
    if not near.any():
        return first
    centers, velocities = obs.obstacle_centers[near], obs.obstacle_velocities[near]
    radius = np.broadcast_to(obs.obstacle_radii[near] + obs.radius + margin, (targets.shape[0], len(centers)))
    position = np.broadcast_to(obs.position, targets.shape)
    velocity = np.broadcast_to(obs.velocity, targets.shape)
    for k in range(steps):
        velocity = limit_velocity(targets, velocity, obs.max_speed, obs.max_accel, obs.dt)
        x0 = position[:, None, :] - (centers + velocities * (k * obs.dt))[None, :, :]  # (C, N, 2) at t_k
        w = velocity[:, None, :] - velocities[None, :, :]
        a = w[..., 0] ** 2 + w[..., 1] ** 2
        b = x0[..., 0] * w[..., 0] + x0[..., 1] * w[..., 1]
        cross = x0[..., 0] * w[..., 1] - x0[..., 1] * w[..., 0]
        gap = x0[..., 0] ** 2 + x0[..., 1] ** 2 - radius * radius
        entry = vo.entry_times(a.reshape(1, -1), b.reshape(1, -1), cross.reshape(1, -1), gap.reshape(-1),
                               radius.reshape(-1)).reshape(a.shape).min(axis=1)
        first = np.where((entry < obs.dt) & np.isinf(first), k * obs.dt + entry, first)
        position = integrate(position, velocity, obs.dt)
    return np.where(first < horizon, first, math.inf)


@dataclass(frozen=True)
class IAPFMVVOPlus:
    gains: GainsConfig
    stuck_cfg: StuckConfig
    vo_cfg: VOConfig
    hybrid: HybridConfig
    plus: PlusConfig
    name: ClassVar[str] = "iapf_mvvo_plus"
    modes: ClassVar[tuple[str, ...]] = ("iapf", "mvvo")
    can_escape: ClassVar[bool] = True

    def reset(self, obs: Observation, rng: np.random.Generator) -> PlusState:
        return PlusState("iapf", StuckDetector(self.stuck_cfg, obs.dt).reset(obs.position), None, math.inf, 0.0,
                         self.hybrid.min_dwell, -math.inf)

    # -- IAPF mode ---------------------------------------------------------

    def _iapf(self, obs: Observation) -> tuple[np.ndarray, Forces, dict[str, float]]:
        """IAPF's command: the force of eq. 8 (eq. 14 + 15) and the speed
        rule (rule 3) or the gains' force -> velocity map."""
        command, forces = field_step(obs, self.gains)
        if self.plus.speed_rule == "force" or float(np.dot(forces.total, obs.goal - obs.position)) <= 0.0:
            # a force with no component towards the goal pushes the robot back
            # (a trap's mouth): the gains' map, which slows it where the forces
            # cancel, so that the stuck detector hands it to MVVO from near rest
            return command, forces, {}
        command, ttc = speed_by_ttc(obs, forces.total, self.vo_cfg, self.plus.speed_horizon)
        return command, forces, {"speed_ttc": ttc, "speed": math.hypot(*command.tolist())}

    def _risky(self, command: np.ndarray, obs: Observation) -> bool:
        horizon = self.hybrid.safety_horizon
        return horizon > 0.0 and collides_before_goal(command, obs, self.vo_cfg, horizon)

    def _goal_direction_is_safe(self, obs: Observation) -> bool:
        """The escape's test 3: full speed straight at the goal enters no
        cone (of the obstacles within reach; cut at the goal, rule 1)."""
        return not collides_before_goal(goal_velocity(obs), for_decision(obs, self.vo_cfg)[0], self.vo_cfg)

    def _enter_mvvo(self, obs: Observation, state: PlusState, stuck: StuckState, trapped: bool, event: str):
        distance = float(np.hypot(*(obs.goal - obs.position)))
        dwell = self.hybrid.min_dwell
        if self.plus.backoff and obs.time - state.escaped_at < self.plus.chatter_window:
            dwell = min(2.0 * state.dwell, self.plus.max_dwell)
        new = PlusState("mvvo", stuck, obs.position if trapped else None, distance if trapped else math.inf,
                        obs.time, dwell, state.escaped_at, ((obs.time, distance),), 0)
        return self._mvvo(obs, new, event)

    # -- MVVO mode ---------------------------------------------------------

    def _step_of(self, level: int) -> str | None:
        steps = self.plus.escalation
        return None if level == 0 or not steps else steps[min(level, len(steps)) - 1]

    def _mvvo(self, obs: Observation, state: PlusState, event: str | None):
        step = self._step_of(state.level)
        rules = {"escalation": float(state.level), "dwell": state.dwell}
        if step == "tg":
            command, picture = choose_velocity(obs, self.vo_cfg, "tg")
        else:
            widen = sum(1 for s in self.plus.escalation[:state.level] if s == "widen")
            half = min(math.pi, self.vo_cfg.half_angle * 2.0 ** widen)
            command, picture = choose_velocity(obs, self.vo_cfg, "mv", half)
        if self.plus.evade and state.evading is not None:
            # rule 6 under way: keep heading for the target while its path
            # stays clear, until MV finds a velocity whose own path is clear
            # too (MV alone decides as if discs out of reach within
            # VOConfig.moving_horizon kept away, and two robots that both
            # decide afresh each step swap between their answers)
            lookahead, margin = self.plus.evade_lookahead, self.vo_cfg.margin
            target = state.evading
            settled = picture.fallback not in NOTHING_SAFE and \
                math.isinf(ramp_contact(obs, command[None, :], lookahead, margin)[0])
            if not settled and math.isinf(ramp_contact(obs, target[None, :], lookahead, margin)[0]):
                rules.update(evade=1.0, evade_contact=math.inf)
                return target, state, Diagnostics("mvvo", target, vo=replace(picture, chosen=target), event=event,
                                                  rules=rules)
            state = replace(state, evading=None)
        if self.plus.evade and picture.fallback in NOTHING_SAFE:
            # rule 6: no safe velocity within one step's reach. While the best
            # of them still keeps evade_horizon from a collision, keep it;
            # after that head for a velocity of the whole speed disc
            ttc = vo.time_to_collision(command, obs.position, obs.radius, obs.obstacle_centers,
                                       obs.obstacle_radii, obs.obstacle_velocities, self.vo_cfg.margin)
            rules["fallback_ttc"] = ttc
            if ttc < self.plus.evade_horizon:
                command, picture, contact = self._evade(obs, command)
                rules["evade"] = 1.0
                rules["evade_contact"] = contact
                if math.isinf(contact):
                    state = replace(state, evading=command)
        return command, state, Diagnostics("mvvo", command, vo=picture, event=event, rules=rules)

    def _evade(self, obs: Observation, fallback: np.ndarray):
        """Rule 6: the target velocity of the speed disc whose path, as the
        acceleration limit drives it (``ramp_contact``), makes its first
        contact latest (inf beyond evade_lookahead), then makes the most
        progress towards the goal. The candidates: MV's answer over the whole
        disc (as if every velocity were reachable), the one-step fallback,
        and the disc's polar grid of VOConfig's sample counts. Returns the
        command, the picture of MV over the disc and the chosen path's
        contact time [s]."""
        cfg = self.vo_cfg
        disc = replace(obs, velocity=np.zeros(2), max_accel=obs.max_speed / obs.dt)
        answer, picture = choose_velocity(disc, cfg, "mv", math.pi)
        grid = vo.reachable_velocity_samples(np.zeros(2), obs.max_speed, disc.max_accel, obs.dt,
                                             n_headings=cfg.n_headings, n_speeds=cfg.n_speeds)
        targets = np.vstack([answer, fallback, grid])
        contact = ramp_contact(obs, targets, self.plus.evade_lookahead, cfg.margin)
        to_goal = obs.goal - obs.position
        progress = targets @ (to_goal / max(float(np.hypot(*to_goal)), 1e-12))
        best = int(np.lexsort((-progress, -contact))[0])  # latest contact, then most progress; ties: the first
        command = targets[best]
        return command, replace(picture, chosen=command), float(contact[best])

    def _progress(self, obs: Observation, state: PlusState) -> tuple[PlusState, bool]:
        """Rule 4: record the distance to the goal; True when over the last
        ``progress_window`` it shrank by less than ``progress_distance``."""
        distance = float(np.hypot(*(obs.goal - obs.position)))
        window = self.plus.progress_window
        history = tuple(x for x in state.progress if x[0] >= obs.time - window - 0.5 * obs.dt)
        history = history + ((obs.time, distance),)
        full = obs.time - history[0][0] >= window - 0.5 * obs.dt
        if full and history[0][1] - distance < self.plus.progress_distance:
            return replace(state, progress=((obs.time, distance),), level=state.level + 1), True
        return replace(state, progress=history), False

    def step(self, obs: Observation, state: PlusState):
        detector = StuckDetector(self.stuck_cfg, obs.dt)
        command, forces, rules = self._iapf(obs)
        risky = self._risky(command, obs)

        if state.mode == "iapf":
            stuck, reason = detector.update(state.stuck, obs.position)
            if reason is not None:
                return self._enter_mvvo(obs, state, stuck, True, reason)
            if risky:
                return self._enter_mvvo(obs, state, stuck, False, COLLISION_RISK)
            return command, replace(state, stuck=stuck), Diagnostics("iapf", command, forces=forces, rules=rules)

        event = None
        if self.plus.mvvo_stuck:
            state, stalled = self._progress(obs, state)
            if stalled:
                step = self._step_of(state.level)
                event = f"{NO_PROGRESS}, {step}"
                if step == "iapf" and not risky:
                    back = PlusState("iapf", detector.reset(obs.position), None, math.inf, 0.0, state.dwell,
                                     obs.time)
                    return command, back, Diagnostics("iapf", command, forces=forces, event=event, rules=rules)

        leave = self.hybrid.leave_distance
        past_trap = state.trapped_at is None or (
            np.hypot(*(obs.position - state.trapped_at)) >= leave
            and np.hypot(*(obs.goal - obs.position)) <= state.trapped_distance - leave
        )
        if (
            obs.time - state.mvvo_since >= state.dwell
            and not risky
            and past_trap
            and self._goal_direction_is_safe(obs)
        ):
            back = PlusState("iapf", detector.reset(obs.position), None, math.inf, 0.0, state.dwell, obs.time)
            return command, back, Diagnostics("iapf", command, forces=forces, event=ESCAPED, rules=rules)
        return self._mvvo(obs, state, event)
