"""Tests of research.maths.vo_numpy (paper section 2, Eq. 1-4, TG, MV).

Hand-computed cones, agreement of the closed-form membership with a forward
simulation of the relative motion, TG and MV against brute force over dense
grids, the safety invariant, degenerate inputs and a hypothesis property.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from research.maths import vo_numpy as vo

EMPTY2 = np.zeros((0, 2))
EMPTY1 = np.zeros(0)


def static_disc_cones(horizon: float = np.inf) -> vo.Cones:
    """Robot at the origin, one static disc on +x at distance 2, R = 1
    (obstacle 0.6 + robot 0.3 + margin 0.1)."""
    return vo.velocity_obstacles([0.0, 0.0], 0.3, [[2.0, 0.0]], [0.6], [[0.0, 0.0]], horizon=horizon, margin=0.1)


def in_rv(v: np.ndarray, v_current: np.ndarray, max_speed: float, reach: float, tol: float = 1e-9) -> np.ndarray:
    v = np.atleast_2d(v)
    return (np.hypot(*v.T) <= max_speed + tol) & (np.hypot(*(v - v_current).T) <= reach + tol)


def angle_to(v: np.ndarray, direction: np.ndarray) -> np.ndarray:
    v = np.atleast_2d(v)
    cross = direction[0] * v[:, 1] - direction[1] * v[:, 0]
    # The zero velocity belongs to every wedge (atan2(0, -0.0) would be pi).
    return np.where(np.all(v == 0.0, axis=1), 0.0, np.arctan2(np.abs(cross), v @ direction))


def random_scene(rng: np.random.Generator, n: int, *, moving: bool, horizon: float, allow_inside: bool = False):
    """A robot near the origin among n discs within 3 m, kept outside them
    unless ``allow_inside``. Returns (position (2,), cones)."""
    position = rng.uniform(-1.0, 1.0, 2)
    robot_radius = 0.2
    centers = position + rng.uniform(-3.0, 3.0, (n, 2))
    radii = rng.uniform(0.1, 0.6, n)
    if not allow_inside:
        d = np.hypot(*(centers - position).T)
        radii = np.minimum(radii, np.maximum(d - robot_radius - 0.05, 0.01))
    velocities = rng.normal(0.0, 0.6, (n, 2)) if moving else np.zeros((n, 2))
    cones = vo.velocity_obstacles(position, robot_radius, centers, radii, velocities, horizon=horizon)
    return position, cones


def random_limits(rng: np.random.Generator):
    max_speed = rng.uniform(0.5, 1.5)
    v_current = rng.uniform(-1.0, 1.0, 2)
    v_current *= min(1.0, max_speed / max(np.hypot(*v_current), 1e-12)) * rng.uniform(0.0, 1.0)
    max_accel, dt = rng.uniform(0.5, 4.0), 0.1 * rng.uniform(0.5, 3.0)
    return v_current, max_speed, max_accel, dt


# ---------------------------------------------------------------------------
# Hand-computed cones (Eq. 1-2)
# ---------------------------------------------------------------------------


def test_static_disc_cone_by_hand():
    cones = static_disc_cones()
    assert cones.n == 1
    np.testing.assert_allclose(cones.half_angle, [math.pi / 6])  # asin(1/2)
    np.testing.assert_allclose(cones.axis, [[1.0, 0.0]])
    np.testing.assert_allclose(cones.distance, [2.0])
    np.testing.assert_allclose(cones.radius, [1.0])
    np.testing.assert_allclose(cones.apex, [[0.0, 0.0]])
    # The edges have slope tan(30 deg) = 0.5774: (1, 0.5) is inside, (1, 0.6) outside.
    v = np.array([[1.0, 0.0], [1.0, 0.5], [1.0, 0.6], [1.0, -0.6], [-1.0, 0.0], [0.0, 0.0]])
    np.testing.assert_array_equal(vo.in_velocity_obstacles(v, cones)[:, 0], [True, True, False, False, False, False])
    np.testing.assert_array_equal(vo.in_union(v, cones), [True, True, False, False, False, False])
    edges = cones.edges(2.0)
    assert edges.shape == (1, 2, 2, 2)
    np.testing.assert_allclose(edges[0, 0], [[0.0, 0.0], [math.sqrt(3.0), 1.0]])
    np.testing.assert_allclose(edges[0, 1], [[0.0, 0.0], [math.sqrt(3.0), -1.0]])


def test_time_to_collision_by_hand():
    cones = static_disc_cones()
    v = np.array([[1.0, 0.0], [2.0, 0.0], [1.0, 0.6], [-1.0, 0.0]])
    # Surface at x = 1: reached after 1 s at 1 m/s, 0.5 s at 2 m/s.
    np.testing.assert_allclose(vo.time_to_collision(v, cones), [1.0, 0.5, np.inf, np.inf])


def test_grazing_is_safe():
    # Disc at (1, 1), R = 1, touches both axes: moving along +x grazes it at (1, 0).
    cones = vo.velocity_obstacles([0.0, 0.0], 0.0, [[1.0, 1.0]], [1.0], [[0.0, 0.0]])
    v = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1e-3], [1.0, -1e-3]])
    np.testing.assert_array_equal(vo.in_union(v, cones), [False, False, True, False])
    assert np.isinf(vo.time_to_collision(v[:1], cones)[0])


def test_moving_obstacle_translates_the_cone():
    u = np.array([0.3, 1.0])
    moving = vo.velocity_obstacles([0.0, 0.0], 0.3, [[2.0, 0.0]], [0.6], [u], margin=0.1)
    static = static_disc_cones()
    np.testing.assert_allclose(moving.apex, [u])
    # (1, 1) - u = (0.7, 0): straight at the disc. (1, 0) - u = (0.7, -1): 55 deg off.
    np.testing.assert_array_equal(vo.in_union(np.array([[1.3, 1.0], [1.0, 0.0]]), moving), [True, False])
    v = np.random.default_rng(1).uniform(-2.0, 2.0, (500, 2))
    np.testing.assert_array_equal(vo.in_union(v, moving), vo.in_union(v - u, static))
    np.testing.assert_allclose(moving.edges()[..., :], static.edges() + u)


def test_horizon_truncates_the_cone():
    cones = static_disc_cones(horizon=0.5)
    # Collision at t = 1 / s for speed s along +x: inside iff 1 / s < 0.5.
    v = np.array([[1.0, 0.0], [1.99, 0.0], [2.01, 0.0], [3.0, 0.0]])
    np.testing.assert_array_equal(vo.in_union(v, cones), [False, False, True, True])
    centres, radii = cones.truncation_circles()
    np.testing.assert_allclose(centres, [[4.0, 0.0]])
    np.testing.assert_allclose(radii, [2.0])
    # Edges start where they touch that circle: sqrt(d^2 - R^2) / horizon = 2 sqrt(3).
    np.testing.assert_allclose(np.hypot(*cones.edges()[0, 0, 0]), 2.0 * math.sqrt(3.0))
    # Time to collision ignores the horizon.
    np.testing.assert_allclose(vo.time_to_collision(v[:1], cones), [1.0])


def test_robot_inside_may_only_leave():
    # Robot 0.5 from the centre of a disc of inflated radius 1.
    cones = vo.velocity_obstacles([0.0, 0.0], 0.5, [[0.5, 0.0]], [0.5], [[0.0, 0.0]])
    assert cones.inside[0]
    assert cones.half_angle[0] == pytest.approx(math.pi / 2)
    v = np.array([[1.0, 0.0], [0.1, 5.0], [0.0, 1.0], [-1.0, 0.3], [0.0, 0.0]])
    np.testing.assert_array_equal(vo.in_union(v, cones), [True, True, False, False, False])
    np.testing.assert_allclose(vo.time_to_collision(v, cones), [0.0, 0.0, np.inf, np.inf, np.inf])


def test_input_arrays_are_not_modified():
    position, centers, radii, velocities = np.zeros(2), np.array([[2.0, 0.0]]), np.array([0.6]), np.zeros((1, 2))
    copies = [a.copy() for a in (position, centers, radii, velocities)]
    cones = vo.velocity_obstacles(position, 0.3, centers, radii, velocities)
    v_current = np.array([0.2, 0.1])
    vo.max_velocity(position, np.array([4.0, 0.0]), v_current, 1.0, 1.0, 0.5, cones, half_angle=1.0)
    vo.to_goal(position, np.array([4.0, 0.0]), v_current, 1.0, 1.0, 0.5, cones)
    for a, b in zip((position, centers, radii, velocities), copies):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(v_current, [0.2, 0.1])


# ---------------------------------------------------------------------------
# Closed form against forward simulation
# ---------------------------------------------------------------------------


def simulated_distances(cones: vo.Cones, v: np.ndarray, n_steps: int = 4000):
    """Min over a fine time grid of |(p - c_i) + t (v - u_i)|, t in (0, T],
    T = horizon or, for inf, 2 (d + 1) / |w|, past twice the time of closest
    approach (after which the distance only grows). Returns (K, N)."""
    x0 = -cones.relative_position[None, :, :]
    w = v[:, None, :] - cones.apex[None, :, :]
    speed = np.hypot(w[..., 0], w[..., 1])
    if np.isfinite(cones.horizon):
        t_end = np.full(speed.shape, cones.horizon)
    else:
        t_end = 2.0 * (cones.distance[None, :] + 1.0) / np.maximum(speed, 1e-9)
    frac = np.linspace(0.0, 1.0, n_steps + 1)[1:]
    t = t_end[..., None] * frac
    pos = x0[..., None, :] + t[..., None] * w[..., None, :]
    return np.hypot(pos[..., 0], pos[..., 1]).min(axis=-1)


@pytest.mark.parametrize("horizon", [np.inf, 1.5])
@pytest.mark.parametrize("moving", [False, True])
def test_membership_matches_forward_simulation(horizon, moving):
    rng = np.random.default_rng(20 + int(moving) + (0 if np.isinf(horizon) else 10))
    checked = 0
    for _ in range(12):
        _, cones = random_scene(rng, 4, moving=moving, horizon=horizon)
        v = rng.uniform(-2.0, 2.0, (60, 2))
        closed = vo.in_velocity_obstacles(v, cones)
        dmin = simulated_distances(cones, v)
        clear = np.abs(dmin - cones.radius[None, :]) > 2e-3
        np.testing.assert_array_equal(closed[clear], (dmin < cones.radius[None, :])[clear])
        checked += int(clear.sum())
    assert checked > 2000


def test_membership_inside_matches_forward_simulation():
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(10):
        position, cones = random_scene(rng, 5, moving=True, horizon=np.inf, allow_inside=True)
        cones = vo.velocity_obstacles(position, 1.0, position + cones.relative_position, cones.radius, cones.apex)
        inside = cones.inside
        v = rng.uniform(-2.0, 2.0, (80, 2))
        closed = vo.in_velocity_obstacles(v, cones)[:, inside]
        # Inside: "deeper" iff the distance to the centre drops over a short step.
        x0 = -cones.relative_position[inside]
        w = v[:, None, :] - cones.apex[inside][None]
        step = 1e-4
        d0 = np.hypot(*x0.T)[None]
        d1 = np.hypot(*(x0[None] + step * w).transpose(2, 0, 1))
        clear = np.abs(d1 - d0) > 1e-7
        np.testing.assert_array_equal(closed[clear], (d1 < d0)[clear])
        checked += int(clear.sum())
    assert checked > 500


def test_time_to_collision_matches_simulation():
    rng = np.random.default_rng(3)
    _, cones = random_scene(rng, 3, moving=True, horizon=np.inf)
    v = rng.uniform(-2.0, 2.0, (40, 2))
    ttc = vo.time_to_collision(v, cones)
    for k in range(v.shape[0]):
        if np.isinf(ttc[k]):
            continue
        # Just before ttc all discs are clear, just after one is entered.
        x_before = -cones.relative_position + (ttc[k] * (1 - 1e-6)) * (v[k] - cones.apex)
        x_after = -cones.relative_position + (ttc[k] * (1 + 1e-6) + 1e-9) * (v[k] - cones.apex)
        assert np.all(np.hypot(*x_before.T) >= cones.radius - 1e-9)
        assert np.any(np.hypot(*x_after.T) < cones.radius)


# ---------------------------------------------------------------------------
# TG (section 2.3.1) against brute force on the goal ray
# ---------------------------------------------------------------------------


def scene_cases(seed: int, count: int):
    """Random scenes in which obstacles matter: most discs lie near the goal
    line ahead of the robot, RV is wide (max_accel * dt up to 2.4 m/s)."""
    rng = np.random.default_rng(seed)
    for k in range(count):
        moving = k % 2 == 1
        horizon = np.inf if k % 3 else rng.uniform(0.5, 3.0)
        position = rng.uniform(-1.0, 1.0, 2)
        goal = position + rng.uniform(-5.0, 5.0, 2)
        ghat = (goal - position) / np.hypot(*(goal - position))
        n = int(rng.integers(1, 7))
        ahead = position + rng.uniform(0.8, 3.0, (n, 1)) * ghat + rng.normal(0.0, 0.6, (n, 1)) * [-ghat[1], ghat[0]]
        centers = np.where(rng.random((n, 1)) < 0.6, ahead, position + rng.uniform(-3.0, 3.0, (n, 2)))
        d = np.hypot(*(centers - position).T)
        radii = np.minimum(rng.uniform(0.1, 0.5, n), np.maximum(d - 0.25, 0.01))
        velocities = rng.normal(0.0, 0.5, (n, 2)) if moving else np.zeros((n, 2))
        cones = vo.velocity_obstacles(position, 0.2, centers, radii, velocities, horizon=horizon)
        max_speed = rng.uniform(0.5, 1.5)
        v_current = rng.uniform(-1.0, 1.0, 2)
        v_current *= min(1.0, max_speed / max(np.hypot(*v_current), 1e-12)) * rng.uniform(0.0, 1.0)
        max_accel, dt = rng.uniform(1.0, 8.0), 0.1 * rng.uniform(1.0, 3.0)
        yield position, goal, v_current, max_speed, max_accel, dt, cones


@pytest.mark.parametrize("case", list(scene_cases(100, 40)))
def test_to_goal_is_fastest_safe_velocity_on_goal_ray(case):
    position, goal, v_current, max_speed, max_accel, dt, cones = case
    choice = vo.to_goal(position, goal, v_current, max_speed, max_accel, dt, cones)
    assert choice.strategy == "tg"
    ghat = (goal - position) / np.hypot(*(goal - position))
    s = np.linspace(0.0, max_speed, 20001)
    v = s[:, None] * ghat
    ok = in_rv(v, v_current, max_speed, max_accel * dt, tol=0.0) & ~vo.in_union(v, cones)
    assert in_rv(choice.velocity, v_current, max_speed, max_accel * dt)[0]
    if choice.fallback == "none" or vo.rav_samples(rv_grid(v_current, max_speed, max_accel * dt)[0], cones).size:
        assert not vo.in_union(choice.velocity[None], cones)[0]
    if ok.any():
        assert choice.fallback == "none"
        ds = s[1] - s[0]
        best = s[ok].max()
        assert choice.speed >= best - 1e-8
        assert choice.speed <= best + ds + 1e-9
        np.testing.assert_allclose(choice.velocity, choice.speed * ghat, atol=1e-12)
    elif choice.fallback == "none":
        # An admissible sliver narrower than the grid: it must be on the ray.
        np.testing.assert_allclose(choice.velocity, choice.speed * ghat, atol=1e-12)


def test_to_goal_blocked_ray_falls_through():
    # A static disc straight ahead blocks the whole goal ray beyond s = 0; its
    # cone (half-angle asin(0.4 / 1.5) = 15.5 deg) leaves part of RV (23.6 deg
    # seen from the origin) free.
    cones = vo.velocity_obstacles([0.0, 0.0], 0.2, [[1.5, 0.0]], [0.2], [[0.0, 0.0]])
    choice = vo.to_goal([0.0, 0.0], [4.0, 0.0], [0.5, 0.0], 1.0, 1.0, 0.2, cones)
    # s = 0 is not reachable (|v - v_current| <= 0.2), so the ray holds no RAV velocity.
    assert choice.fallback == "max_ttc"
    assert not vo.in_union(choice.velocity[None], cones)[0]
    assert in_rv(choice.velocity, np.array([0.5, 0.0]), 1.0, 0.2)[0]


# ---------------------------------------------------------------------------
# MV (section 2.3.2) against brute force over the wedge
# ---------------------------------------------------------------------------


def rv_grid(v_current: np.ndarray, max_speed: float, reach: float, n: int = 301) -> tuple[np.ndarray, float]:
    radius = min(reach, max_speed)
    centre = v_current if reach <= max_speed else np.zeros(2)
    axis = np.linspace(-radius, radius, n)
    gx, gy = np.meshgrid(axis, axis)
    pts = centre + np.stack([gx.ravel(), gy.ravel()], axis=1)
    return pts[in_rv(pts, v_current, max_speed, reach, tol=0.0)], axis[1] - axis[0]


@pytest.mark.parametrize("case", list(scene_cases(200, 40)))
def test_max_velocity_is_fastest_safe_velocity_in_wedge(case):
    position, goal, v_current, max_speed, max_accel, dt, cones = case
    half_angle = 0.7
    reach = max_accel * dt
    choice = vo.max_velocity(position, goal, v_current, max_speed, max_accel, dt, cones, half_angle=half_angle)
    assert choice.strategy == "mv"
    ghat = (goal - position) / np.hypot(*(goal - position))
    pts, _ = rv_grid(v_current, max_speed, reach)
    pts = np.concatenate([pts, [[0.0, 0.0]]])
    pts = pts[in_rv(pts, v_current, max_speed, reach, tol=0.0)]
    wedge = angle_to(pts, ghat) <= half_angle
    safe = ~vo.in_union(pts, cones)
    assert in_rv(choice.velocity, v_current, max_speed, reach)[0]
    if (safe & wedge).any():
        assert choice.fallback == "none"
        assert choice.half_angle_used == half_angle
        best = np.hypot(*pts[safe & wedge].T).max()
        assert choice.speed >= best - 1e-8
        assert angle_to(choice.velocity, ghat)[0] <= half_angle + 1e-9
    if safe.any():
        assert not vo.in_union(choice.velocity[None], cones)[0]
        assert choice.fallback in ("none", "widened")


@pytest.mark.parametrize("moving", [False, True])
def test_max_velocity_in_crowds_matches_brute_force(moving):
    # Enough cones for the static-arc and covering prefilters to take part.
    rng = np.random.default_rng(400 + int(moving))
    for _ in range(4):
        position = np.zeros(2)
        centers = rng.uniform(-12.0, 12.0, (150, 2))
        centers = centers[np.hypot(*centers.T) > 1.0]
        velocities = rng.normal(0.0, 0.3, centers.shape) if moving else np.zeros(centers.shape)
        cones = vo.velocity_obstacles(position, 0.2, centers, rng.uniform(0.05, 0.3, centers.shape[0]), velocities)
        goal = rng.uniform(-5.0, 5.0, 2)
        max_speed, max_accel, dt = 1.0, 4.0, 0.25
        v_current = rng.uniform(-0.3, 0.3, 2)
        reach = max_accel * dt
        ghat = (goal - position) / np.hypot(*(goal - position))
        pts, _ = rv_grid(v_current, max_speed, reach, 201)
        safe = ~vo.in_union(pts, cones)
        for half_angle in (0.5, np.pi):
            choice = vo.max_velocity(position, goal, v_current, max_speed, max_accel, dt, cones, half_angle=half_angle)
            assert in_rv(choice.velocity, v_current, max_speed, reach)[0]
            ok = safe & (angle_to(pts, ghat) <= half_angle)
            if ok.any():
                assert choice.fallback == "none"
                assert choice.speed >= np.hypot(*pts[ok].T).max() - 1e-8
            if safe.any():
                assert not vo.in_union(choice.velocity[None], cones)[0]


def test_max_velocity_tie_goes_to_smallest_angle():
    # Nothing in the way and RV is the disc |v| <= 1 around v_current = 0:
    # every velocity of speed 1 in the wedge is fastest; the goal direction
    # wins, whatever rounding does to the speeds of the wedge-edge corners.
    empty = vo.velocity_obstacles([0.0, 0.0], 0.2, EMPTY2, EMPTY1, EMPTY2)
    for angle in np.linspace(-np.pi, np.pi, 41):
        ghat = np.array([math.cos(angle), math.sin(angle)])
        choice = vo.max_velocity([0.0, 0.0], 3.0 * ghat, [0.0, 0.0], 1.0, 10.0, 1.0, empty, half_angle=1.0)
        np.testing.assert_allclose(choice.velocity, ghat, atol=1e-8)


def test_max_velocity_optimum_at_a_crossing_of_two_cones():
    # Two moving discs whose cones cross at X = (0.5, 0) on the goal line: VO_A
    # holds directions 0..60 deg from apex (0, -0.866), VO_B -60..0 deg from
    # (0, 0.866). Beyond X the union covers the whole wedge; the wedge edges
    # are free only up to |v| = 0.457, so the optimum is the crossing itself.
    h = math.sqrt(3.0) / 2
    cones = vo.velocity_obstacles(
        [0.0, 0.0], 0.0, [[2 * h, 1.0], [2 * h, -1.0]], [1.0, 1.0], [[0.0, -h], [0.0, h]]
    )
    choice = vo.max_velocity([0.0, 0.0], [4.0, 0.0], [0.0, 0.0], 1.0, 10.0, 1.0, cones, half_angle=0.2)
    assert choice.fallback == "none"
    np.testing.assert_allclose(choice.velocity, [0.5, 0.0], atol=1e-8)
    assert not vo.in_union(choice.velocity[None], cones)[0]
    # TG sees the same crossing on its ray.
    tg = vo.to_goal([0.0, 0.0], [4.0, 0.0], [0.0, 0.0], 1.0, 10.0, 1.0, cones)
    np.testing.assert_allclose(tg.velocity, [0.5, 0.0], atol=1e-8)


@pytest.mark.parametrize("n_behind", [0, 30])
def test_max_velocity_goes_around_a_blocking_disc(n_behind):
    # Disc on the goal line: MV takes the fastest edge of the cone, speed
    # max_speed, at 30 deg (the wedge edge at 57 deg is as fast but farther
    # from the goal). Discs behind the robot switch on the static-arc prefilter.
    angles = np.linspace(2.2, 4.0, n_behind)
    behind = 5.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    centers = np.concatenate([[[2.0, 0.0]], behind])
    radii = np.concatenate([[0.6], np.full(n_behind, 0.1)])
    cones = vo.velocity_obstacles([0.0, 0.0], 0.3, centers, radii, np.zeros_like(centers), margin=0.1)
    choice = vo.max_velocity([0.0, 0.0], [4.0, 0.0], [0.0, 0.0], 1.0, 10.0, 1.0, cones, half_angle=1.0)
    assert choice.fallback == "none"
    assert choice.speed == pytest.approx(1.0, abs=1e-8)
    assert abs(math.atan2(choice.velocity[1], choice.velocity[0])) == pytest.approx(math.pi / 6, abs=1e-6)
    assert not vo.in_union(choice.velocity[None], cones)[0]


def test_max_velocity_widens_a_blocked_wedge():
    # Cone half-angle 60 deg around +x covers a 20 deg wedge. RV, the disc of
    # radius 0.3 around (0, 0.5), spans directions 53..127 deg and excludes the
    # stop: the wedge must widen to 60 deg before it holds a RAV velocity.
    cones = vo.velocity_obstacles([0.0, 0.0], 0.0, [[2.0, 0.0]], [math.sqrt(3.0)], [[0.0, 0.0]])
    choice = vo.max_velocity(
        [0.0, 0.0], [4.0, 0.0], [0.0, 0.5], 1.0, 3.0, 0.1, cones, half_angle=math.radians(20), widen_step=0.1
    )
    assert choice.fallback == "widened"
    assert math.radians(60) <= choice.half_angle_used < math.radians(60) + 0.1 + 1e-12
    assert not vo.in_union(choice.velocity[None], cones)[0]
    # RAV in the wedge is directions 60 deg..half_angle_used; the RV boundary
    # |s e - (0, 0.5)| = 0.3 is farthest at the wedge edge.
    a = choice.half_angle_used
    s = 0.5 * math.sin(a) + math.sqrt(0.09 - (0.5 * math.cos(a)) ** 2)
    assert choice.speed == pytest.approx(s, abs=1e-8)
    assert math.atan2(choice.velocity[1], choice.velocity[0]) == pytest.approx(a, abs=1e-8)


def test_max_velocity_stop_is_a_candidate_unless_refused():
    # At rest in front of the same wide cone the stop is the only RAV velocity
    # of the 20 deg wedge; refusing it widens to the cone edge at full speed.
    cones = vo.velocity_obstacles([0.0, 0.0], 0.0, [[2.0, 0.0]], [math.sqrt(3.0)], [[0.0, 0.0]])
    args = ([0.0, 0.0], [4.0, 0.0], [0.0, 0.0], 1.0, 10.0, 1.0, cones)
    stop = vo.max_velocity(*args, half_angle=math.radians(20))
    assert stop.fallback == "none" and stop.speed == 0.0
    moving = vo.max_velocity(*args, half_angle=math.radians(20), widen_step=0.1, accept_stop=False)
    assert moving.fallback == "widened"
    assert moving.speed == pytest.approx(1.0, abs=1e-8)
    assert not vo.in_union(moving.velocity[None], cones)[0]
    # The same in every goal direction (the zero vector has no angle of its own).
    for angle in np.linspace(-np.pi, np.pi, 9):
        ghat = np.array([math.cos(angle), math.sin(angle)])
        turned = vo.velocity_obstacles([0.0, 0.0], 0.0, [2.0 * ghat], [math.sqrt(3.0)], [[0.0, 0.0]])
        stop = vo.max_velocity([0.0, 0.0], 4.0 * ghat, [0.0, 0.0], 1.0, 10.0, 1.0, turned, half_angle=0.3)
        assert stop.fallback == "none" and stop.speed == 0.0


def test_empty_rav_maximises_time_to_collision():
    # Surrounded by moving discs converging on the robot: every reachable velocity is in the union.
    angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    centers = 1.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    cones = vo.velocity_obstacles([0.0, 0.0], 0.2, centers, np.full(12, 0.3), -0.5 * centers)
    v_current, reach = np.array([0.1, 0.0]), 0.3
    samples = vo.reachable_velocity_samples(v_current, 1.0, reach, 1.0, n_headings=90, n_speeds=10)
    assert vo.in_union(samples, cones).all()
    for choice in (
        vo.max_velocity([0.0, 0.0], [4.0, 0.0], v_current, 1.0, reach, 1.0, cones, half_angle=0.5),
        vo.to_goal([0.0, 0.0], [4.0, 0.0], v_current, 1.0, reach, 1.0, cones),
    ):
        assert choice.fallback == "max_ttc"
        assert np.all(np.isfinite(choice.velocity))
        assert in_rv(choice.velocity, v_current, 1.0, reach)[0]
        ttc = vo.time_to_collision(choice.velocity[None], cones)[0]
        default = vo.reachable_velocity_samples(v_current, 1.0, reach, 1.0)
        assert ttc >= vo.time_to_collision(default, cones).max() - 1e-12


# ---------------------------------------------------------------------------
# Safety invariant
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_choice_is_safe_whenever_rav_is_not_empty(seed):
    rng = np.random.default_rng(1000 + seed)
    for _ in range(8):
        horizon = rng.choice([np.inf, 1.0, 3.0])
        position, cones = random_scene(rng, int(rng.integers(1, 12)), moving=bool(rng.integers(2)), horizon=horizon)
        goal = position + rng.uniform(-5.0, 5.0, 2)
        v_current, max_speed, max_accel, dt = random_limits(rng)
        reach = max_accel * dt
        dense = vo.reachable_velocity_samples(v_current, max_speed, max_accel, dt, n_headings=180, n_speeds=25)
        rav_exists = vo.rav_samples(dense, cones).shape[0] > 0
        choices = [
            vo.to_goal(position, goal, v_current, max_speed, max_accel, dt, cones),
            vo.max_velocity(position, goal, v_current, max_speed, max_accel, dt, cones, half_angle=0.4),
        ]
        for choice in choices:
            assert np.hypot(*choice.velocity) <= max_speed + 1e-9
            assert np.hypot(*(choice.velocity - v_current)) <= reach + 1e-9
            assert choice.speed == pytest.approx(np.hypot(*choice.velocity))
            if rav_exists:
                assert not vo.in_union(choice.velocity[None], cones)[0]
                assert choice.fallback != "stop"


def test_rv_samples_cover_rv_and_include_current_and_zero():
    v_current = np.array([0.3, 0.1])
    samples = vo.reachable_velocity_samples(v_current, 1.0, 2.0, 0.25, n_headings=36, n_speeds=5)
    assert samples.shape[0] == 36 * 5 + 3
    assert in_rv(samples, v_current, 1.0, 0.5, tol=1e-12).all()
    assert np.any(np.all(samples == v_current, axis=1))
    assert np.any(np.all(samples == 0.0, axis=1))
    # The outer ring reaches the RV boundary in every heading.
    outer = samples[1 : 1 + 36 * 5].reshape(36, 5, 2)[:, -1]
    slack = np.minimum(1.0 - np.hypot(*outer.T), 0.5 - np.hypot(*(outer - v_current).T))
    assert np.all(slack < 1e-9) and np.all(slack >= 0.0)


# ---------------------------------------------------------------------------
# Degenerate inputs
# ---------------------------------------------------------------------------


def both(position, goal, v_current, max_speed, max_accel, dt, cones):
    return (
        vo.to_goal(position, goal, v_current, max_speed, max_accel, dt, cones),
        vo.max_velocity(position, goal, v_current, max_speed, max_accel, dt, cones, half_angle=0.5),
    )


def assert_finite_in_rv(choices, v_current, max_speed, reach):
    for choice in choices:
        assert choice.velocity.shape == (2,)
        assert np.all(np.isfinite(choice.velocity)) and np.isfinite(choice.speed)
        assert choice.fallback in ("none", "widened", "max_ttc", "stop")
        assert in_rv(choice.velocity, np.asarray(v_current, float), max_speed, reach)[0]


def test_no_obstacles():
    cones = vo.velocity_obstacles([0.0, 0.0], 0.2, EMPTY2, EMPTY1, EMPTY2)
    assert cones.apex.shape == (0, 2) and cones.half_angle.shape == (0,)
    assert vo.in_velocity_obstacles(np.ones((3, 2)), cones).shape == (3, 0)
    assert not vo.in_union(np.ones((3, 2)), cones).any()
    assert np.all(np.isinf(vo.time_to_collision(np.ones((3, 2)), cones)))
    tg, mv = both([0.0, 0.0], [2.0, 0.0], [0.5, 0.0], 1.0, 1.0, 1.0, cones)
    np.testing.assert_allclose(tg.velocity, [1.0, 0.0])
    np.testing.assert_allclose(mv.velocity, [1.0, 0.0], atol=1e-8)
    assert tg.fallback == mv.fallback == "none"


def test_robot_at_goal():
    cones = static_disc_cones()
    for v_current in ([0.0, 0.0], [0.0, 0.4]):
        choices = both([0.0, 0.0], [0.0, 0.0], v_current, 1.0, 1.0, 1.0, cones)
        assert_finite_in_rv(choices, v_current, 1.0, 1.0)
    # The goal direction is undefined: +x at rest, else along v_current.
    empty = vo.velocity_obstacles([0.0, 0.0], 0.2, EMPTY2, EMPTY1, EMPTY2)
    tg = vo.to_goal([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], 1.0, 1.0, 1.0, empty)
    np.testing.assert_allclose(tg.velocity, [1.0, 0.0])
    tg = vo.to_goal([0.0, 0.0], [0.0, 0.0], [0.0, 0.4], 1.0, 1.0, 1.0, cones)
    assert tg.fallback == "none"
    np.testing.assert_allclose(tg.velocity / tg.speed, [0.0, 1.0])


def test_coincident_obstacles_and_zero_relative_velocity():
    u = np.array([0.4, 0.0])
    cones = vo.velocity_obstacles([0.0, 0.0], 0.2, [[2.0, 0.0], [2.0, 0.0]], [0.5, 0.5], [u, u])
    # The robot moving with the obstacles never meets them.
    assert not vo.in_union(u[None], cones)[0]
    assert np.isinf(vo.time_to_collision(u[None], cones)[0])
    choices = both([0.0, 0.0], [4.0, 0.0], u, 1.0, 1.0, 0.5, cones)
    assert_finite_in_rv(choices, u, 1.0, 0.5)
    for choice in choices:
        assert not vo.in_union(choice.velocity[None], cones)[0]


def test_robot_touching_and_centred_on_an_obstacle():
    touching = vo.velocity_obstacles([0.0, 0.0], 0.5, [[1.0, 0.0]], [0.5], [[0.0, 0.0]])
    assert touching.inside[0]
    assert vo.in_union(np.array([[0.1, 0.0]]), touching)[0]
    assert not vo.in_union(np.array([[0.0, 0.1]]), touching)[0]
    choices = both([0.0, 0.0], [3.0, 0.0], [0.0, 0.0], 1.0, 1.0, 0.5, touching)
    assert_finite_in_rv(choices, [0.0, 0.0], 1.0, 0.5)
    for choice in choices:
        assert choice.velocity[0] <= 1e-9  # not deeper
    centred = vo.velocity_obstacles([0.0, 0.0], 0.5, [[0.0, 0.0]], [0.5], [[0.0, 0.0]])
    assert not vo.in_union(np.random.default_rng(0).normal(size=(50, 2)), centred).any()
    assert_finite_in_rv(both([0.0, 0.0], [3.0, 0.0], [0.0, 0.0], 1.0, 1.0, 0.5, centred), [0.0, 0.0], 1.0, 0.5)


def test_large_reach_small_reach_and_overspeed():
    cones = static_disc_cones()
    # max_accel * dt = 5 > 2 * max_speed: RV is the whole speed disc.
    choices = both([0.0, 0.0], [4.0, 0.0], [0.2, -0.3], 1.0, 50.0, 0.1, cones)
    assert_finite_in_rv(choices, [0.2, -0.3], 1.0, 5.0)
    wide = vo.max_velocity([0.0, 0.0], [4.0, 0.0], [0.2, -0.3], 1.0, 50.0, 0.1, cones, half_angle=1.0)
    assert wide.speed == pytest.approx(1.0, abs=1e-8)
    # dt = 0: RV is v_current alone.
    choices = both([0.0, 0.0], [4.0, 0.0], [0.0, 0.5], 1.0, 1.0, 0.0, cones)
    for choice in choices:
        np.testing.assert_allclose(choice.velocity, [0.0, 0.5], atol=1e-9)
    # max_speed = 0: the robot can only stop.
    choices = both([0.0, 0.0], [4.0, 0.0], [0.1, 0.0], 0.0, 1.0, 1.0, cones)
    for choice in choices:
        np.testing.assert_allclose(choice.velocity, [0.0, 0.0], atol=1e-9)
    # Faster than max_speed + reach: RV is empty, brake as hard as allowed.
    for choice in both([0.0, 0.0], [4.0, 0.0], [0.0, 3.0], 1.0, 1.0, 0.5, cones):
        assert choice.fallback == "stop"
        np.testing.assert_allclose(choice.velocity, [0.0, 2.5])


def test_invalid_inputs_raise():
    with pytest.raises(ValueError):
        vo.velocity_obstacles([0.0, 0.0], 0.2, [[1.0, 0.0]], [0.5, 0.5], [[0.0, 0.0]])
    with pytest.raises(ValueError):
        vo.velocity_obstacles([0.0, 0.0], 0.2, [[1.0, 0.0]], [0.5], [[0.0, 0.0]], horizon=0.0)
    with pytest.raises(ValueError):
        vo.velocity_obstacles([0.0, np.nan], 0.2, [[1.0, 0.0]], [0.5], [[0.0, 0.0]])


# ---------------------------------------------------------------------------
# Property: never NaN, always in RV
# ---------------------------------------------------------------------------

coord = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    obstacles=st.lists(
        st.tuples(coord, coord, st.floats(0.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), max_size=5
    ),
    goal=st.tuples(coord, coord),
    v_current=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
    max_speed=st.floats(0.0, 2.0),
    max_accel=st.floats(0.0, 10.0),
    dt=st.floats(0.0, 1.0),
    horizon=st.one_of(st.just(np.inf), st.floats(0.1, 5.0)),
    half_angle=st.floats(0.0, math.pi),
)
def test_property_finite_and_reachable(obstacles, goal, v_current, max_speed, max_accel, dt, horizon, half_angle):
    data = np.array(obstacles, dtype=float).reshape(-1, 5)
    cones = vo.velocity_obstacles([0.0, 0.0], 0.2, data[:, :2], data[:, 2], data[:, 3:], horizon=horizon)
    v_current = np.array(v_current)
    speed = np.hypot(*v_current)
    if speed > max_speed:
        v_current = v_current * (max_speed / speed)
    reach = max_accel * dt
    for choice in (
        vo.to_goal([0.0, 0.0], goal, v_current, max_speed, max_accel, dt, cones),
        vo.max_velocity([0.0, 0.0], goal, v_current, max_speed, max_accel, dt, cones, half_angle=half_angle),
    ):
        assert np.all(np.isfinite(choice.velocity))
        assert np.isfinite(choice.half_angle_used)
        assert in_rv(choice.velocity, v_current, max_speed, reach)[0]
