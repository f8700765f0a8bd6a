"""Tests of research.maths.velocity_obstacles (paper section 2, Eq. 1-4, TG, MV).

Every answer is checked against an oracle written here, not against other
production code: closed forms on hand-built scenes (one disc: the cone's
half-angle asin(R / d)), a forward simulation of the relative motion, the
textbook quadratic for the time to collision, and brute force over dense
samples of RV (no sampled velocity is both safe and faster, in MV's wedge or
on TG's ray, than what was chosen). Then the invariants (the choice is in RV,
never inside a VO when a safe velocity exists) and degenerate inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from research.maths import velocity_obstacles as vo

EMPTY2 = np.zeros((0, 2))
EMPTY1 = np.zeros(0)
WIDEN = math.pi / 12


@dataclass(frozen=True)
class Scene:
    """A robot at ``position`` of radius ``robot_radius`` among discs."""

    position: np.ndarray
    robot_radius: float
    centers: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray
    horizon: float = math.inf
    margin: float = 0.0

    @property
    def inflated(self) -> np.ndarray:
        return self.radii + self.robot_radius + self.margin

    @property
    def discs(self):
        return self.position, self.robot_radius, self.centers, self.radii, self.velocities


def scene(position, robot_radius, centers, radii, velocities, horizon=math.inf, margin=0.0) -> Scene:
    return Scene(np.asarray(position, float), float(robot_radius), np.asarray(centers, float).reshape(-1, 2),
                 np.asarray(radii, float).reshape(-1), np.asarray(velocities, float).reshape(-1, 2), horizon, margin)


@dataclass(frozen=True)
class Choice:
    velocity: np.ndarray
    fallback: str
    half_angle_used: float

    @property
    def speed(self) -> float:
        return float(np.hypot(*self.velocity))


def mv(s: Scene, goal, v_current, max_speed, max_accel, dt, *, half_angle, widen_step=WIDEN, accept_stop=True,
       n_headings=72, n_speeds=8) -> Choice:
    v, fallback, used = vo.max_velocity(
        s.position, goal, v_current, max_speed, max_accel, dt, s.robot_radius, s.centers, s.radii, s.velocities,
        horizon=s.horizon, margin=s.margin, half_angle=half_angle, widen_step=widen_step, accept_stop=accept_stop,
        n_headings=n_headings, n_speeds=n_speeds)
    return Choice(v, fallback, used)


def tg(s: Scene, goal, v_current, max_speed, max_accel, dt, *, n_headings=72, n_speeds=8) -> Choice:
    v, fallback, used = vo.to_goal(
        s.position, goal, v_current, max_speed, max_accel, dt, s.robot_radius, s.centers, s.radii, s.velocities,
        horizon=s.horizon, margin=s.margin, n_headings=n_headings, n_speeds=n_speeds)
    return Choice(v, fallback, used)


def union(s: Scene, v) -> np.ndarray:
    """The module's Eq. 3 test of each velocity of v (K, 2)."""
    return np.array([vo.in_union(x, *s.discs, s.margin, s.horizon) for x in np.atleast_2d(v)], dtype=bool)


def ttc(s: Scene, v) -> np.ndarray:
    return np.array([vo.time_to_collision(x, *s.discs, s.margin) for x in np.atleast_2d(v)])


# ---------------------------------------------------------------------------
# Oracles
# ---------------------------------------------------------------------------


def oracle_times(s: Scene, v, grow: float = 0.0) -> np.ndarray:
    """Time of entry into each disc (K, N) [s] by the textbook quadratic
    |x0 + t w|^2 = R^2, t = (-b - sqrt(b^2 - a c)) / a, with the inside
    convention (0 when inside and moving deeper, else inf). ``grow`` [m] is
    added to every inflated radius."""
    v = np.atleast_2d(np.asarray(v, float))
    x0 = s.position - s.centers
    w = v[:, None, :] - s.velocities[None, :, :]
    radius = s.inflated + grow
    a = np.sum(w * w, axis=-1)
    b = np.sum(x0[None] * w, axis=-1)
    c = np.sum(x0 * x0, axis=-1)[None] - radius[None] ** 2
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    outside = np.where((a > 0) & (disc > 0) & (b < 0), t, np.inf)
    return np.where(c <= 0.0, np.where(b < 0.0, 0.0, np.inf), outside)


def oracle_union(s: Scene, v, grow: float = 0.0) -> np.ndarray:
    """(K,) velocity in some VO_i (Eq. 3), by the oracle times."""
    return np.any(oracle_times(s, v, grow) < s.horizon, axis=1) if s.centers.shape[0] else np.zeros(len(v), bool)


def oracle_safe(s: Scene, v) -> np.ndarray:
    """Safe beyond doubt: outside every disc grown by 1e-6."""
    return ~oracle_union(s, v, 1e-6)


def in_rv(v, v_current, max_speed, reach, tol=1e-9) -> np.ndarray:
    v = np.atleast_2d(v)
    return (np.hypot(*v.T) <= max_speed + tol) & (np.hypot(*(v - np.asarray(v_current)).T) <= reach + tol)


def angle_to(v, direction) -> np.ndarray:
    v = np.atleast_2d(v)
    cross = direction[0] * v[:, 1] - direction[1] * v[:, 0]
    return np.where(np.all(v == 0.0, axis=1), 0.0, np.arctan2(np.abs(cross), v @ direction))


def rv_grid(v_current, max_speed, reach, n=201) -> np.ndarray:
    """A dense square grid over RV (Eq. 4), and the zero velocity when in RV."""
    radius = min(reach, max_speed)
    centre = np.asarray(v_current) if reach <= max_speed else np.zeros(2)
    axis = np.linspace(-radius, radius, n)
    gx, gy = np.meshgrid(axis, axis)
    pts = np.concatenate([centre + np.stack([gx.ravel(), gy.ravel()], axis=1), [[0.0, 0.0]]])
    return pts[in_rv(pts, v_current, max_speed, reach, tol=0.0)]


def random_scene(rng, n, *, moving, horizon, allow_inside=False) -> Scene:
    position = rng.uniform(-1.0, 1.0, 2)
    centers = position + rng.uniform(-3.0, 3.0, (n, 2))
    radii = rng.uniform(0.1, 0.6, n)
    if not allow_inside:
        d = np.hypot(*(centers - position).T)
        radii = np.minimum(radii, np.maximum(d - 0.2 - 0.05, 0.01))
    velocities = rng.normal(0.0, 0.6, (n, 2)) if moving else np.zeros((n, 2))
    return scene(position, 0.2, centers, radii, velocities, horizon)


def random_limits(rng):
    max_speed = rng.uniform(0.5, 1.5)
    v_current = rng.uniform(-1.0, 1.0, 2)
    v_current *= min(1.0, max_speed / max(np.hypot(*v_current), 1e-12)) * rng.uniform(0.0, 1.0)
    return v_current, max_speed, rng.uniform(0.5, 4.0), 0.1 * rng.uniform(0.5, 3.0)


def scene_cases(seed: int, count: int):
    """Scenes in which obstacles matter: most discs near the goal line ahead
    of the robot, RV wide (max_accel * dt up to 2.4 m/s), a third truncated."""
    rng = np.random.default_rng(seed)
    for k in range(count):
        horizon = math.inf if k % 3 else float(rng.uniform(0.5, 3.0))
        position = rng.uniform(-1.0, 1.0, 2)
        goal = position + rng.uniform(-5.0, 5.0, 2)
        ghat = (goal - position) / np.hypot(*(goal - position))
        n = int(rng.integers(1, 7))
        ahead = position + rng.uniform(0.8, 3.0, (n, 1)) * ghat + rng.normal(0.0, 0.6, (n, 1)) * [-ghat[1], ghat[0]]
        centers = np.where(rng.random((n, 1)) < 0.6, ahead, position + rng.uniform(-3.0, 3.0, (n, 2)))
        d = np.hypot(*(centers - position).T)
        radii = np.minimum(rng.uniform(0.1, 0.5, n), np.maximum(d - 0.25, 0.01))
        velocities = rng.normal(0.0, 0.5, (n, 2)) if k % 2 else np.zeros((n, 2))
        max_speed = rng.uniform(0.5, 1.5)
        v_current = rng.uniform(-1.0, 1.0, 2)
        v_current *= min(1.0, max_speed / max(np.hypot(*v_current), 1e-12)) * rng.uniform(0.0, 1.0)
        max_accel, dt = rng.uniform(1.0, 8.0), 0.1 * rng.uniform(1.0, 3.0)
        yield scene(position, 0.2, centers, radii, velocities, horizon), goal, v_current, max_speed, max_accel, dt


def test_the_oracle_can_tell_inside_from_outside():
    # Disc of R = 1 at distance 2 on +x: the cone's edges are at +-30 deg.
    s = scene([0.0, 0.0], 0.3, [[2.0, 0.0]], [0.6], [[0.0, 0.0]], margin=0.1)
    np.testing.assert_array_equal(oracle_union(s, [[1.0, 0.5], [1.0, 0.6]]), [True, False])
    np.testing.assert_allclose(oracle_times(s, [[1.0, 0.0]]), [[1.0]])


# ---------------------------------------------------------------------------
# Hand-computed cones, union, time to collision (Eq. 1-3)
# ---------------------------------------------------------------------------


def static_disc(horizon=math.inf) -> Scene:
    """Robot at the origin, one static disc on +x at distance 2, R = 1
    (obstacle 0.6 + robot 0.3 + margin 0.1)."""
    return scene([0.0, 0.0], 0.3, [[2.0, 0.0]], [0.6], [[0.0, 0.0]], horizon, margin=0.1)


@pytest.mark.parametrize("d, r_sum", [(2.0, 1.0), (5.0, 0.7), (1.1, 1.0)])
def test_cone_edges_are_at_asin_of_radius_over_distance(d, r_sum):
    angle = 0.7
    c = d * np.array([math.cos(angle), math.sin(angle)])
    u = np.array([0.3, -0.2])
    apex, left, right = vo.cone_edges([0.0, 0.0], r_sum - 0.4, [c], [0.3], [u], 0.1)
    half = math.asin(r_sum / d)
    np.testing.assert_allclose(apex, [u])
    np.testing.assert_allclose(left, [[math.cos(angle + half), math.sin(angle + half)]], atol=1e-12)
    np.testing.assert_allclose(right, [[math.cos(angle - half), math.sin(angle - half)]], atol=1e-12)


def test_static_disc_union_and_time_to_collision_by_hand():
    s = static_disc()
    # The edges have slope tan(30 deg) = 0.5774: (1, 0.5) is inside, (1, 0.6) outside.
    v = np.array([[1.0, 0.0], [1.0, 0.5], [1.0, 0.6], [1.0, -0.6], [-1.0, 0.0], [0.0, 0.0]])
    np.testing.assert_array_equal(union(s, v), [True, True, False, False, False, False])
    # Surface at x = 1: reached after 1 s at 1 m/s, 0.5 s at 2 m/s.
    np.testing.assert_allclose(ttc(s, [[1.0, 0.0], [2.0, 0.0], [1.0, 0.6], [-1.0, 0.0]]), [1.0, 0.5, np.inf, np.inf])


def test_grazing_is_safe():
    # Disc at (1, 1), R = 1, touches both axes: moving along +x grazes it at (1, 0).
    s = scene([0.0, 0.0], 0.0, [[1.0, 1.0]], [1.0], [[0.0, 0.0]])
    np.testing.assert_array_equal(union(s, [[1.0, 0.0], [0.0, 1.0], [1.0, 1e-3], [1.0, -1e-3]]),
                                  [False, False, True, False])
    assert np.isinf(ttc(s, [[1.0, 0.0]])[0])


def test_moving_obstacle_translates_the_cone():
    u = np.array([0.3, 1.0])
    moving = scene([0.0, 0.0], 0.3, [[2.0, 0.0]], [0.6], [u], margin=0.1)
    # (1.3, 1) - u = (1, 0): straight at the disc. (1, 0) - u = (0.7, -1): 55 deg off.
    np.testing.assert_array_equal(union(moving, [[1.3, 1.0], [1.0, 0.0]]), [True, False])
    v = np.random.default_rng(1).uniform(-2.0, 2.0, (300, 2))
    np.testing.assert_array_equal(union(moving, v), union(static_disc(), v - u))


def test_horizon_truncates_the_cone():
    s = static_disc(horizon=0.5)
    # Collision at t = 1 / s for speed s along +x: inside iff 1 / s < 0.5.
    np.testing.assert_array_equal(union(s, [[1.0, 0.0], [1.99, 0.0], [2.01, 0.0], [3.0, 0.0]]),
                                  [False, False, True, True])
    # The time to collision ignores the horizon.
    np.testing.assert_allclose(ttc(s, [[1.0, 0.0]]), [1.0])


def test_robot_inside_may_only_leave():
    # Robot 0.5 from the centre of a disc of inflated radius 1: a half-plane.
    s = scene([0.0, 0.0], 0.5, [[0.5, 0.0]], [0.5], [[0.0, 0.0]])
    _, left, right = vo.cone_edges(*s.discs, 0.0)
    np.testing.assert_allclose([left[0], right[0]], [[0.0, 1.0], [0.0, -1.0]], atol=1e-12)
    v = np.array([[1.0, 0.0], [0.1, 5.0], [0.0, 1.0], [-1.0, 0.3], [0.0, 0.0]])
    np.testing.assert_array_equal(union(s, v), [True, True, False, False, False])
    np.testing.assert_allclose(ttc(s, v), [0.0, 0.0, np.inf, np.inf, np.inf])


def simulated_distances(s: Scene, v: np.ndarray, n_steps: int = 4000) -> np.ndarray:
    """Min over a fine time grid of |(p - c_i) + t (v - u_i)|, t in (0, T],
    T = horizon or, for inf, past twice the time of closest approach (after
    which the distance only grows). (K, N)."""
    x0 = (s.position - s.centers)[None]
    w = v[:, None, :] - s.velocities[None]
    speed = np.hypot(w[..., 0], w[..., 1])
    d = np.hypot(*(s.centers - s.position).T)
    t_end = np.full(speed.shape, s.horizon) if math.isfinite(s.horizon) else 2.0 * (d[None] + 1.0) / np.maximum(
        speed, 1e-9)
    t = t_end[..., None] * np.linspace(0.0, 1.0, n_steps + 1)[1:]
    pos = x0[..., None, :] + t[..., None] * w[..., None, :]
    return np.hypot(pos[..., 0], pos[..., 1]).min(axis=-1)


@pytest.mark.parametrize("horizon", [math.inf, 1.5])
@pytest.mark.parametrize("moving", [False, True])
def test_union_matches_forward_simulation(horizon, moving):
    rng = np.random.default_rng(20 + int(moving) + (0 if math.isinf(horizon) else 10))
    checked = 0
    for _ in range(10):
        s = random_scene(rng, 4, moving=moving, horizon=horizon)
        v = rng.uniform(-2.0, 2.0, (60, 2))
        dmin = simulated_distances(s, v)
        hit = dmin < s.inflated[None]
        clear = np.all(np.abs(dmin - s.inflated[None]) > 2e-3, axis=1)
        np.testing.assert_array_equal(union(s, v[clear]), hit[clear].any(axis=1))
        checked += int(clear.sum())
    assert checked > 400


def test_union_inside_matches_a_short_step():
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(10):
        # A disc of inflated radius 1.3 whose centre is within 1.2 of the robot.
        position, angle = rng.uniform(-1.0, 1.0, 2), rng.uniform(0.0, 2 * np.pi)
        centre = position + rng.uniform(0.05, 1.2) * np.array([math.cos(angle), math.sin(angle)])
        s = scene(position, 1.0, [centre], [0.3], [rng.normal(0.0, 0.6, 2)])
        v = rng.uniform(-2.0, 2.0, (80, 2))
        # Inside: "deeper" iff the distance to the centre drops over a short step.
        x0, w = s.position - s.centers[0], v - s.velocities[0]
        d0, d1 = np.hypot(*x0), np.hypot(*(x0 + 1e-4 * w).T)
        clear = np.abs(d1 - d0) > 1e-7
        np.testing.assert_array_equal(union(s, v[clear]), (d1 < d0)[clear])
        checked += int(clear.sum())
    assert checked > 200


@pytest.mark.parametrize("horizon", [math.inf, 1.0])
def test_time_to_collision_is_the_textbook_root_and_entry_times_agree(horizon):
    rng = np.random.default_rng(3)
    for _ in range(5):
        s = random_scene(rng, 4, moving=True, horizon=horizon, allow_inside=True)
        v = rng.uniform(-2.0, 2.0, (50, 2))
        expected = oracle_times(s, v)
        np.testing.assert_allclose(ttc(s, v), expected.min(axis=1), rtol=1e-9, atol=1e-12)
        # The grid form, from the products DWA has at hand.
        x0 = s.position - s.centers
        w = v[:, None, :] - s.velocities[None]
        a = np.sum(w * w, axis=-1)
        b = np.sum(x0[None] * w, axis=-1)
        cross = x0[None, :, 0] * w[..., 1] - x0[None, :, 1] * w[..., 0]
        gap = np.sum(x0 * x0, axis=1) - s.inflated ** 2
        np.testing.assert_allclose(vo.entry_times(a, b, cross, gap, s.inflated), expected, rtol=1e-9, atol=1e-12)
        # Just before the time all discs are clear, just after one is entered.
        for k in range(v.shape[0]):
            t = ttc(s, v[k])[0]
            if 0.0 < t < math.inf:
                before = x0 + (t * (1 - 1e-6)) * (v[k] - s.velocities)
                after = x0 + (t * (1 + 1e-6) + 1e-9) * (v[k] - s.velocities)
                assert np.all(np.hypot(*before.T) >= s.inflated - 1e-9)
                assert np.any(np.hypot(*after.T) < s.inflated)


def test_input_arrays_are_not_modified():
    s = static_disc()
    arrays = (s.position, s.centers, s.radii, s.velocities)
    copies = [a.copy() for a in arrays]
    v_current = np.array([0.2, 0.1])
    mv(s, np.array([4.0, 0.0]), v_current, 1.0, 1.0, 0.5, half_angle=1.0)
    tg(s, np.array([4.0, 0.0]), v_current, 1.0, 1.0, 0.5)
    vo.picture(s.position, v_current, 1.0, 1.0, 0.5, *s.discs[1:], horizon=1.0, margin=0.1, n_headings=8, n_speeds=2)
    for a, b in zip(arrays, copies):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(v_current, [0.2, 0.1])


# ---------------------------------------------------------------------------
# RV samples and the picture (Eq. 4)
# ---------------------------------------------------------------------------


def test_rv_samples_cover_rv_and_include_current_and_zero():
    v_current = np.array([0.3, 0.1])
    samples = vo.reachable_velocity_samples(v_current, 1.0, 2.0, 0.25, n_headings=36, n_speeds=5)
    assert samples.shape == (36 * 5 + 3, 2)
    np.testing.assert_array_equal(samples[0], v_current)  # q0 first
    assert in_rv(samples, v_current, 1.0, 0.5, tol=1e-12).all()
    assert np.any(np.all(samples == 0.0, axis=1))
    # The outer ring reaches the RV boundary in every heading, from inside.
    outer = samples[1: 1 + 36 * 5].reshape(36, 5, 2)[:, -1]
    slack = np.minimum(1.0 - np.hypot(*outer.T), 0.5 - np.hypot(*(outer - v_current).T))
    assert np.all(slack < 1e-9) and np.all(slack >= 0.0)
    headings = np.arctan2(*(outer - v_current).T[::-1])
    np.testing.assert_allclose(np.mod(headings, 2 * np.pi), 2 * np.pi * np.arange(36) / 36, atol=1e-9)


def test_rv_samples_of_an_empty_rv_are_the_hardest_brake():
    np.testing.assert_allclose(vo.reachable_velocity_samples([0.0, 3.0], 1.0, 1.0, 0.5, n_headings=8, n_speeds=2),
                               [[0.0, 2.5]])


@pytest.mark.parametrize("n, moving, horizon", [(0, False, math.inf), (3, True, math.inf), (40, False, math.inf),
                                                (40, True, 2.0)])
def test_picture_is_the_cones_and_the_rv_samples_outside_the_union(n, moving, horizon):
    rng = np.random.default_rng(n)
    s = random_scene(rng, n, moving=moving, horizon=horizon)
    v_current = np.array([0.3, -0.2])
    apex, left, right, rav = vo.picture(s.position, v_current, 1.0, 2.0, 0.2, *s.discs[1:], horizon=horizon,
                                        margin=0.0, n_headings=36, n_speeds=4)
    np.testing.assert_allclose(apex, s.velocities)
    for got, want in zip((apex, left, right), vo.cone_edges(*s.discs, 0.0)):
        np.testing.assert_array_equal(got, want)
    samples = vo.reachable_velocity_samples(v_current, 1.0, 2.0, 0.2, n_headings=36, n_speeds=4)
    clear = oracle_union(s, samples, 1e-6) == oracle_union(s, samples, -1e-6)
    kept = np.array([np.any(np.all(rav == x, axis=1)) for x in samples])
    np.testing.assert_array_equal(kept[clear], ~oracle_union(s, samples)[clear])
    assert clear.mean() > 0.9


# ---------------------------------------------------------------------------
# TG (section 2.3.1): the ray scan against a dense scan of the goal ray
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("case", list(scene_cases(100, 30)))
def test_to_goal_is_the_fastest_safe_velocity_on_the_goal_ray(case):
    s, goal, v_current, max_speed, max_accel, dt = case
    choice = tg(s, goal, v_current, max_speed, max_accel, dt)
    reach = max_accel * dt
    assert in_rv(choice.velocity, v_current, max_speed, reach)[0]
    ghat = (goal - s.position) / np.hypot(*(goal - s.position))
    speeds = np.linspace(0.0, max_speed, 20001)
    ray = speeds[:, None] * ghat
    ok = in_rv(ray, v_current, max_speed, reach, tol=0.0) & oracle_safe(s, ray)
    if ok.any():
        assert choice.fallback == "none"
        best = speeds[ok].max()
        assert best - 1e-8 <= choice.speed <= best + (speeds[1] - speeds[0]) + 1e-9
    if choice.fallback == "none":
        np.testing.assert_allclose(choice.velocity, choice.speed * ghat, atol=1e-12)
        assert not oracle_union(s, choice.velocity[None], -1e-9)[0]


def test_to_goal_with_a_blocked_ray_falls_back_to_a_safe_velocity():
    # A static disc straight ahead blocks the goal ray; s = 0 is not reachable
    # (|v - v_current| <= 0.2), so the ray holds no RAV velocity, but the
    # cone (half-angle asin(0.4 / 1.5) = 15.5 deg) leaves part of RV free.
    s = scene([0.0, 0.0], 0.2, [[1.5, 0.0]], [0.2], [[0.0, 0.0]])
    choice = tg(s, [4.0, 0.0], [0.5, 0.0], 1.0, 1.0, 0.2)
    assert choice.fallback == "max_ttc"
    assert not oracle_union(s, choice.velocity[None], -1e-9)[0]
    assert in_rv(choice.velocity, [0.5, 0.0], 1.0, 0.2)[0]


# ---------------------------------------------------------------------------
# MV (section 2.3.2): the exact optimum against dense sampling of RV
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("case", list(scene_cases(200, 30)))
def test_max_velocity_is_the_fastest_safe_velocity_in_the_wedge(case):
    s, goal, v_current, max_speed, max_accel, dt = case
    half_angle, reach = 0.7, max_accel * dt
    choice = mv(s, goal, v_current, max_speed, max_accel, dt, half_angle=half_angle)
    ghat = (goal - s.position) / np.hypot(*(goal - s.position))
    pts = rv_grid(v_current, max_speed, reach)
    wedge = angle_to(pts, ghat) <= half_angle
    safe = oracle_safe(s, pts)
    assert in_rv(choice.velocity, v_current, max_speed, reach)[0]
    if (safe & wedge).any():
        assert choice.fallback == "none" and choice.half_angle_used == half_angle
        assert choice.speed >= np.hypot(*pts[safe & wedge].T).max() - 1e-8
        assert angle_to(choice.velocity, ghat)[0] <= half_angle + 1e-9
    if safe.any():
        assert not oracle_union(s, choice.velocity[None], -1e-9)[0]
        assert choice.fallback in ("none", "widened")


@pytest.mark.parametrize("moving", [False, True])
def test_max_velocity_in_crowds_matches_brute_force(moving):
    rng = np.random.default_rng(400 + int(moving))
    for _ in range(3):
        centers = rng.uniform(-12.0, 12.0, (150, 2))
        centers = centers[np.hypot(*centers.T) > 1.0]
        velocities = rng.normal(0.0, 0.3, centers.shape) if moving else np.zeros(centers.shape)
        s = scene([0.0, 0.0], 0.2, centers, rng.uniform(0.05, 0.3, centers.shape[0]), velocities)
        goal = rng.uniform(-5.0, 5.0, 2)
        v_current, reach = rng.uniform(-0.3, 0.3, 2), 1.0
        ghat = goal / np.hypot(*goal)
        pts = rv_grid(v_current, 1.0, reach, 151)
        safe = oracle_safe(s, pts)
        for half_angle in (0.5, np.pi):
            choice = mv(s, goal, v_current, 1.0, 4.0, 0.25, half_angle=half_angle)
            assert in_rv(choice.velocity, v_current, 1.0, reach)[0]
            ok = safe & (angle_to(pts, ghat) <= half_angle)
            if ok.any():
                assert choice.fallback == "none"
                assert choice.speed >= np.hypot(*pts[ok].T).max() - 1e-8
            if safe.any():
                assert not oracle_union(s, choice.velocity[None], -1e-9)[0]


def test_max_velocity_tie_goes_to_the_smallest_angle():
    # Nothing in the way and RV is the disc |v| <= 1: every velocity of speed
    # 1 in the wedge is fastest; the goal direction wins.
    empty = scene([0.0, 0.0], 0.2, EMPTY2, EMPTY1, EMPTY2)
    for angle in np.linspace(-np.pi, np.pi, 41):
        ghat = np.array([math.cos(angle), math.sin(angle)])
        np.testing.assert_allclose(mv(empty, 3.0 * ghat, [0.0, 0.0], 1.0, 10.0, 1.0, half_angle=1.0).velocity, ghat,
                                   atol=1e-8)


def test_max_velocity_symmetric_tie_goes_to_the_left():
    # A disc centred on the goal line: both cone edges at full speed are
    # equally fast and equally far from the goal; the left one (+y) wins.
    s = scene([0.0, 0.0], 0.3, [[2.0, 0.0]], [0.6], [[0.0, 0.0]], margin=0.1)
    choice = mv(s, [4.0, 0.0], [0.0, 0.0], 1.0, 10.0, 1.0, half_angle=1.0)
    np.testing.assert_allclose(choice.velocity, [math.cos(math.pi / 6), math.sin(math.pi / 6)], atol=1e-8)


def test_max_velocity_optimum_at_a_crossing_of_two_cones():
    # Two moving discs whose cones cross at X = (0.5, 0) on the goal line:
    # beyond X the union covers the whole wedge, so the optimum is X itself.
    h = math.sqrt(3.0) / 2
    s = scene([0.0, 0.0], 0.0, [[2 * h, 1.0], [2 * h, -1.0]], [1.0, 1.0], [[0.0, -h], [0.0, h]])
    choice = mv(s, [4.0, 0.0], [0.0, 0.0], 1.0, 10.0, 1.0, half_angle=0.2)
    assert choice.fallback == "none"
    np.testing.assert_allclose(choice.velocity, [0.5, 0.0], atol=1e-8)
    # TG sees the same crossing on its ray.
    np.testing.assert_allclose(tg(s, [4.0, 0.0], [0.0, 0.0], 1.0, 10.0, 1.0).velocity, [0.5, 0.0], atol=1e-8)


@pytest.mark.parametrize("n_behind", [0, 30])
def test_max_velocity_goes_around_a_blocking_disc(n_behind):
    # Disc on the goal line: MV takes the cone's edge at full speed, at 30 deg
    # (the wedge edge at 57 deg is as fast but farther from the goal).
    angles = np.linspace(2.2, 4.0, n_behind)
    centers = np.concatenate([[[2.0, 0.0]], 5.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)])
    s = scene([0.0, 0.0], 0.3, centers, np.concatenate([[0.6], np.full(n_behind, 0.1)]), np.zeros_like(centers),
              margin=0.1)
    choice = mv(s, [4.0, 0.0], [0.0, 0.0], 1.0, 10.0, 1.0, half_angle=1.0)
    assert choice.fallback == "none"
    assert choice.speed == pytest.approx(1.0, abs=1e-8)
    assert abs(math.atan2(choice.velocity[1], choice.velocity[0])) == pytest.approx(math.pi / 6, abs=1e-6)


def test_max_velocity_widens_a_blocked_wedge():
    # Cone half-angle 60 deg around +x covers a 20 deg wedge. RV, the disc of
    # radius 0.3 around (0, 0.5), excludes the stop: the wedge must widen to
    # 60 deg before it holds a RAV velocity.
    s = scene([0.0, 0.0], 0.0, [[2.0, 0.0]], [math.sqrt(3.0)], [[0.0, 0.0]])
    choice = mv(s, [4.0, 0.0], [0.0, 0.5], 1.0, 3.0, 0.1, half_angle=math.radians(20), widen_step=0.1)
    assert choice.fallback == "widened"
    a = choice.half_angle_used
    assert math.radians(60) <= a < math.radians(60) + 0.1 + 1e-12
    # RAV in the wedge is directions 60 deg..a; the RV boundary
    # |s e - (0, 0.5)| = 0.3 is farthest at the wedge edge.
    speed = 0.5 * math.sin(a) + math.sqrt(0.09 - (0.5 * math.cos(a)) ** 2)
    assert choice.speed == pytest.approx(speed, abs=1e-8)
    assert math.atan2(choice.velocity[1], choice.velocity[0]) == pytest.approx(a, abs=1e-8)


def test_max_velocity_stop_is_a_candidate_unless_refused():
    # At rest in front of the same wide cone the stop is the only RAV velocity
    # of the 20 deg wedge; refusing it widens to the cone edge at full speed.
    s = scene([0.0, 0.0], 0.0, [[2.0, 0.0]], [math.sqrt(3.0)], [[0.0, 0.0]])
    args = (s, [4.0, 0.0], [0.0, 0.0], 1.0, 10.0, 1.0)
    stop = mv(*args, half_angle=math.radians(20))
    assert stop.fallback == "none" and stop.speed == 0.0
    moving = mv(*args, half_angle=math.radians(20), widen_step=0.1, accept_stop=False)
    assert moving.fallback == "widened" and moving.speed == pytest.approx(1.0, abs=1e-8)
    assert not oracle_union(s, moving.velocity[None], -1e-9)[0]


def test_empty_rav_maximises_the_time_to_collision():
    # Discs converging on the robot from all sides: every reachable velocity is in the union.
    angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    centers = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    s = scene([0.0, 0.0], 0.2, centers, np.full(12, 0.3), -0.5 * centers)
    v_current, reach = np.array([0.1, 0.0]), 0.3
    dense = rv_grid(v_current, 1.0, reach, 61)
    assert oracle_union(s, dense).all()
    best_sampled = oracle_times(s, vo.reachable_velocity_samples(v_current, 1.0, reach, 1.0, n_headings=72,
                                                                 n_speeds=8)).min(axis=1).max()
    for choice in (mv(s, [4.0, 0.0], v_current, 1.0, reach, 1.0, half_angle=0.5),
                   tg(s, [4.0, 0.0], v_current, 1.0, reach, 1.0)):
        assert choice.fallback == "max_ttc"
        assert in_rv(choice.velocity, v_current, 1.0, reach)[0]
        assert oracle_times(s, choice.velocity).min() >= best_sampled - 1e-12


# ---------------------------------------------------------------------------
# The safety invariant
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_choice_is_in_rv_and_safe_whenever_a_safe_velocity_exists(seed):
    rng = np.random.default_rng(1000 + seed)
    for _ in range(8):
        horizon = float(rng.choice([math.inf, 1.0, 3.0]))
        s = random_scene(rng, int(rng.integers(1, 12)), moving=bool(rng.integers(2)), horizon=horizon)
        goal = s.position + rng.uniform(-5.0, 5.0, 2)
        v_current, max_speed, max_accel, dt = random_limits(rng)
        reach = max_accel * dt
        dense = vo.reachable_velocity_samples(v_current, max_speed, max_accel, dt, n_headings=180, n_speeds=25)
        safe_exists = oracle_safe(s, dense).any()
        for choice in (tg(s, goal, v_current, max_speed, max_accel, dt),
                       mv(s, goal, v_current, max_speed, max_accel, dt, half_angle=0.4)):
            assert in_rv(choice.velocity, v_current, max_speed, reach)[0]
            if safe_exists:
                assert not oracle_union(s, choice.velocity[None], -1e-9)[0]
                assert choice.fallback != "stop"


# ---------------------------------------------------------------------------
# Degenerate inputs
# ---------------------------------------------------------------------------


def both(s, goal, v_current, max_speed, max_accel, dt):
    return tg(s, goal, v_current, max_speed, max_accel, dt), mv(s, goal, v_current, max_speed, max_accel, dt,
                                                                half_angle=0.5)


def assert_finite_in_rv(choices, v_current, max_speed, reach):
    for choice in choices:
        assert choice.velocity.shape == (2,) and np.all(np.isfinite(choice.velocity))
        assert choice.fallback in vo.FALLBACKS
        assert in_rv(choice.velocity, np.asarray(v_current, float), max_speed, reach)[0]


def test_no_obstacles():
    empty = scene([0.0, 0.0], 0.2, EMPTY2, EMPTY1, EMPTY2)
    assert all(a.shape == (0, 2) for a in vo.cone_edges(*empty.discs, 0.0))
    assert not union(empty, np.ones((3, 2))).any()
    assert np.all(np.isinf(ttc(empty, np.ones((3, 2)))))
    t, m = both(empty, [2.0, 0.0], [0.5, 0.0], 1.0, 1.0, 1.0)
    np.testing.assert_allclose(t.velocity, [1.0, 0.0])
    np.testing.assert_allclose(m.velocity, [1.0, 0.0], atol=1e-8)
    assert t.fallback == m.fallback == "none"


def test_robot_at_goal():
    s = static_disc()
    for v_current in ([0.0, 0.0], [0.0, 0.4]):
        assert_finite_in_rv(both(s, [0.0, 0.0], v_current, 1.0, 1.0, 1.0), v_current, 1.0, 1.0)
    # The goal direction is undefined: +x at rest, else along v_current.
    empty = scene([0.0, 0.0], 0.2, EMPTY2, EMPTY1, EMPTY2)
    np.testing.assert_allclose(tg(empty, [0.0, 0.0], [0.0, 0.0], 1.0, 1.0, 1.0).velocity, [1.0, 0.0])
    choice = tg(s, [0.0, 0.0], [0.0, 0.4], 1.0, 1.0, 1.0)
    assert choice.fallback == "none"
    np.testing.assert_allclose(choice.velocity / choice.speed, [0.0, 1.0])


def test_coincident_obstacles_and_zero_relative_velocity():
    u = np.array([0.4, 0.0])
    s = scene([0.0, 0.0], 0.2, [[2.0, 0.0], [2.0, 0.0]], [0.5, 0.5], [u, u])
    # The robot moving with the obstacles never meets them.
    assert not union(s, u)[0] and np.isinf(ttc(s, u)[0])
    choices = both(s, [4.0, 0.0], u, 1.0, 1.0, 0.5)
    assert_finite_in_rv(choices, u, 1.0, 0.5)
    for choice in choices:
        assert not oracle_union(s, choice.velocity[None], -1e-9)[0]


def test_robot_touching_and_centred_on_an_obstacle():
    touching = scene([0.0, 0.0], 0.5, [[1.0, 0.0]], [0.5], [[0.0, 0.0]])
    np.testing.assert_array_equal(union(touching, [[0.1, 0.0], [0.0, 0.1]]), [True, False])
    choices = both(touching, [3.0, 0.0], [0.0, 0.0], 1.0, 1.0, 0.5)
    assert_finite_in_rv(choices, [0.0, 0.0], 1.0, 0.5)
    for choice in choices:
        assert choice.velocity[0] <= 1e-9  # not deeper
    centred = scene([0.0, 0.0], 0.5, [[0.0, 0.0]], [0.5], [[0.0, 0.0]])
    assert not union(centred, np.random.default_rng(0).normal(size=(50, 2))).any()
    assert_finite_in_rv(both(centred, [3.0, 0.0], [0.0, 0.0], 1.0, 1.0, 0.5), [0.0, 0.0], 1.0, 0.5)


def test_large_reach_small_reach_and_overspeed():
    s = static_disc()
    # max_accel * dt = 5 > 2 * max_speed: RV is the whole speed disc.
    assert_finite_in_rv(both(s, [4.0, 0.0], [0.2, -0.3], 1.0, 50.0, 0.1), [0.2, -0.3], 1.0, 5.0)
    assert mv(s, [4.0, 0.0], [0.2, -0.3], 1.0, 50.0, 0.1, half_angle=1.0).speed == pytest.approx(1.0, abs=1e-8)
    # dt = 0: RV is v_current alone.
    for choice in both(s, [4.0, 0.0], [0.0, 0.5], 1.0, 1.0, 0.0):
        np.testing.assert_allclose(choice.velocity, [0.0, 0.5], atol=1e-9)
    # max_speed = 0: the robot can only stop.
    for choice in both(s, [4.0, 0.0], [0.1, 0.0], 0.0, 1.0, 1.0):
        np.testing.assert_allclose(choice.velocity, [0.0, 0.0], atol=1e-9)
    # Faster than max_speed + reach: RV is empty, brake as hard as allowed.
    for choice in both(s, [4.0, 0.0], [0.0, 3.0], 1.0, 1.0, 0.5):
        assert choice.fallback == "stop"
        np.testing.assert_allclose(choice.velocity, [0.0, 2.5])


@pytest.mark.parametrize("changes", [
    {"radii": [0.5, 0.5]}, {"horizon": 0.0}, {"half_angle": -0.1}, {"widen_step": 0.0}, {"n_headings": 0},
    {"position": [0.0, 0.0, 0.0]},
])
def test_bad_inputs_raise(changes):
    kwargs = dict(position=[0.0, 0.0], goal=[4.0, 0.0], v_current=[0.0, 0.0], max_speed=1.0, max_accel=1.0, dt=0.1,
                  robot_radius=0.2, centers=[[1.0, 0.0]], radii=[0.5], velocities=[[0.0, 0.0]], horizon=math.inf,
                  margin=0.0, half_angle=0.5, widen_step=0.1, accept_stop=True, n_headings=8, n_speeds=2)
    kwargs.update(changes)
    with pytest.raises(ValueError):
        vo.max_velocity(**kwargs)


# ---------------------------------------------------------------------------
# Property: never NaN, always in RV, one compiled signature per kernel
# ---------------------------------------------------------------------------

coord = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    obstacles=st.lists(st.tuples(coord, coord, st.floats(0.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
                       max_size=5),
    goal=st.tuples(coord, coord),
    v_current=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
    max_speed=st.floats(0.0, 2.0),
    max_accel=st.floats(0.0, 10.0),
    dt=st.floats(0.0, 1.0),
    horizon=st.one_of(st.just(math.inf), st.floats(0.1, 5.0)),
    half_angle=st.floats(0.0, math.pi),
)
def test_property_finite_and_reachable(obstacles, goal, v_current, max_speed, max_accel, dt, horizon, half_angle):
    data = np.array(obstacles, dtype=float).reshape(-1, 5)
    s = scene([0.0, 0.0], 0.2, data[:, :2], data[:, 2], data[:, 3:], horizon)
    v_current = np.array(v_current)
    speed = np.hypot(*v_current)
    if speed > max_speed:
        v_current = v_current * (max_speed / speed)
    for choice in (tg(s, goal, v_current, max_speed, max_accel, dt),
                   mv(s, goal, v_current, max_speed, max_accel, dt, half_angle=half_angle)):
        assert np.all(np.isfinite(choice.velocity)) and math.isfinite(choice.half_angle_used)
        assert in_rv(choice.velocity, v_current, max_speed, max_accel * dt)[0]


def test_entry_points_take_lists_ints_and_views_without_a_second_compilation():
    # int-valued and non-contiguous arguments are converted before the kernel:
    # a second signature would cost a second compilation.
    centers = np.array([[2.0, 0.0, 9.0], [0.0, 2.0, 9.0]])[:, :2]
    vo.max_velocity([0, 0], [4, 0], [0, 0], 1, 1, 1, 0, centers, [1, 1], [[0, 0], [0, 0]], horizon=math.inf,
                    margin=0, half_angle=1, widen_step=1, accept_stop=True, n_headings=8, n_speeds=2)
    vo.to_goal([0, 0], [4, 0], [0, 0], 1, 1, 1, 0, centers, [1, 1], [[0, 0], [0, 0]], horizon=math.inf, margin=0,
               n_headings=8, n_speeds=2)
    for kernel in (vo._max_velocity, vo._to_goal):
        assert len(kernel.signatures) == 1, kernel.signatures


def test_each_typed_helper_is_compiled_for_its_own_signature_alone():
    """The helpers called with constant arguments are compiled for their
    signature on first use, and a caller compiled after converts to it: no
    specialisation per literal value appears."""
    vo.warm_up()  # every entry point, each caller compiled or loaded
    assert len(vo._TYPED) == 7 and not vo._PENDING
    for dispatcher, signature in vo._TYPED:
        assert len(dispatcher.signatures) == 1, (dispatcher.py_func.__name__, dispatcher.signatures)
    # a call from Python with a C-contiguous array converts rather than compiles
    assert vo._argsort(np.array([3.0, 1.0, 2.0]), True).tolist() == [1, 2, 0]
    assert len(vo._argsort.signatures) == 1
