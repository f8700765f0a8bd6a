"""IAPF-MVVO+'s velocity-space rules against hand computation and brute force:
the goal-aware ray (``fastest_to_goal``) and the reach times behind the
per-obstacle horizon (``reach_times``)."""

import math

import numpy as np
import pytest

from research.maths import velocity_obstacles as vo

ROBOT = 0.2
MARGIN = 0.02


def hits_before(p, v, centers, radii, velocities, until, samples=20001):
    """Brute force: holding v from p, is any inflated disc entered at a
    sampled time in (0, until)? Dense time sampling, no root finding."""
    if until <= 0.0:
        return False
    top = until if math.isfinite(until) else 200.0
    t = np.linspace(0.0, top, samples)[1:-1]
    for c, r, u in zip(centers, radii, velocities):
        rel = (p - c)[None, :] + t[:, None] * (v - u)[None, :]
        if np.any(np.hypot(rel[:, 0], rel[:, 1]) < r + ROBOT + MARGIN - 1e-9):
            return True
    return False


def test_an_obstacle_just_beyond_the_goal_does_not_block_the_way_to_it():
    # goal at 2 m, tolerance 0.1: the robot stops after 1.9 m; the inflated
    # disc (0.5 + 0.2 + 0.02 = 0.72) centred at 3 m begins at 2.28 m
    p, g, v = np.zeros(2), np.array([2.0, 0.0]), np.array([0.5, 0.0])
    c, r, u = np.array([[3.0, 0.0]]), np.array([0.5]), np.zeros((1, 2))
    s = vo.fastest_to_goal(p, g, v, 0.5, 1.0, 0.05, ROBOT, c, r, u, margin=MARGIN, tolerance=0.1)
    assert s == pytest.approx(0.5)
    # the paper's cone blocks the whole goal ray: TG falls back
    _, fallback, _ = vo.to_goal(p, g, v, 0.5, 1.0, 0.05, ROBOT, c, r, u, horizon=math.inf, margin=MARGIN,
                                n_headings=72, n_speeds=6)
    assert fallback != "none"
    # centred at 2.5 m the disc begins at 1.78 m, before the stop: blocked at every speed
    c2 = np.array([[2.5, 0.0]])
    assert vo.fastest_to_goal(p, g, v, 0.5, 1.0, 0.05, ROBOT, c2, r, u, margin=MARGIN, tolerance=0.1) is None


def test_a_crossing_disc_blocks_the_speeds_that_meet_it_before_the_goal():
    # a disc crossing the goal ray at x = 2 upwards at 0.25 m/s from y = -2:
    # the robot at speed s is at x = 2 at t = 2 / s, when the disc's centre
    # is at y = -2 + 0.5 / s: s = 0.25 meets it head on. With every speed up
    # to 0.3 m/s reachable, 0.3 still meets it (closest 0.26 m < 0.52 m), so
    # the answer is the speed that lets it pass first, below 0.25.
    p, g = np.zeros(2), np.array([4.0, 0.0])
    c, r, u = np.array([[2.0, -2.0]]), np.array([0.3]), np.array([[0.0, 0.25]])
    s = vo.fastest_to_goal(p, g, np.zeros(2), 0.3, 10.0, 0.1, ROBOT, c, r, u, margin=MARGIN, tolerance=0.1)
    assert s is not None and 0.0 < s < 0.25
    assert not hits_before(p, np.array([s, 0.0]), c, r, u, 3.9 / s)
    assert hits_before(p, np.array([s + 0.005, 0.0]), c, r, u, 3.9 / (s + 0.005))
    assert hits_before(p, np.array([0.3, 0.0]), c, r, u, 3.9 / 0.3)
    # with 0.5 m/s reachable the robot passes in front of it at full speed
    fast = vo.fastest_to_goal(p, g, np.zeros(2), 0.5, 10.0, 0.1, ROBOT, c, r, u, margin=MARGIN, tolerance=0.1)
    assert fast == pytest.approx(0.5)


def test_a_slower_disc_ahead_is_caught_only_after_the_goal_below_a_speed_by_hand():
    # a disc 1 m ahead on the goal ray (inflated 0.52 m) moving on at
    # 0.2 m/s: at speed s > 0.2 the robot touches it at t = 0.48 / (s - 0.2)
    # and arrives (after 1.9 m) at t = 1.9 / s; the first is the later for
    # s <= 0.38 / 1.42, where the contact falls exactly on the arrival point
    p, g = np.zeros(2), np.array([2.0, 0.0])
    c, r, u = np.array([[1.0, 0.0]]), np.array([0.3]), np.array([[0.2, 0.0]])
    s = vo.fastest_to_goal(p, g, np.zeros(2), 0.5, 10.0, 0.1, ROBOT, c, r, u, margin=MARGIN, tolerance=0.1)
    assert s == pytest.approx(0.38 / 1.42, abs=1e-9)


@pytest.mark.parametrize("seed", range(24))
def test_fastest_to_goal_agrees_with_brute_force_over_the_speeds_of_the_ray(seed):
    rng = np.random.default_rng(seed)
    p = np.zeros(2)
    angle = rng.uniform(-math.pi, math.pi)
    g = rng.uniform(1.0, 4.0) * np.array([math.cos(angle), math.sin(angle)])
    v = rng.uniform(-0.3, 0.3, 2)
    n = int(rng.integers(1, 6))
    centers = g[None, :] * rng.uniform(0.2, 1.6, (n, 1)) + rng.normal(0.0, 0.8, (n, 2))
    radii = rng.uniform(0.1, 0.5, n)
    velocities = rng.normal(0.0, 0.3, (n, 2)) * (rng.random((n, 1)) < 0.6)
    far = np.hypot(*(centers - p).T) > radii + ROBOT + MARGIN + 0.05
    centers, radii, velocities = centers[far], radii[far], velocities[far]
    horizon = math.inf if seed % 3 else 3.0
    vmax, accel, dt, tol = 0.5, 1.0, 0.2, 0.1
    s = vo.fastest_to_goal(p, g, v, vmax, accel, dt, ROBOT, centers, radii, velocities, margin=MARGIN,
                           tolerance=tol, horizon=horizon)
    ghat = g / np.hypot(*g)
    travel = np.hypot(*g) - tol
    # RV's interval of speeds on the ray, and a fine grid over it
    speeds = np.linspace(0.0, vmax, 1001)
    speeds = speeds[np.hypot(*(speeds[:, None] * ghat[None, :] - v).T) <= accel * dt]
    free = [x for x in speeds
            if not hits_before(p, x * ghat, centers, radii, velocities,
                               min(horizon, travel / x) if x > 0 else horizon, samples=4001)]
    if s is None:
        assert not free or max(free) == 0.0 or all(x < 1e-3 for x in free), (seed, free[-3:])
        return
    assert not hits_before(p, s * ghat, centers, radii, velocities,
                           min(horizon, travel / s) if s > 0 else horizon), seed
    assert all(x <= s + 1e-3 for x in free), (seed, s, max(free))


def test_reach_times_by_hand():
    p = np.zeros(2)
    c = np.array([[3.0, 0.0], [3.0, 0.0], [3.0, 0.0], [0.5, 0.0]])
    r = np.full(4, 1.0 - ROBOT - MARGIN)  # inflated radius 1
    u = np.array([[0.0, 0.0], [0.25, 0.0], [0.5, 0.0], [0.0, 0.0]])
    t = vo.reach_times(p, 0.5, ROBOT, c, r, u, MARGIN)
    # gap 2 m: at 0.5 m/s 4 s; running away at 0.25 m/s: 8 s; as fast as the robot: never; touching: 0
    assert t == pytest.approx([4.0, 8.0, math.inf, 0.0])


@pytest.mark.parametrize("seed", range(6))
def test_reach_times_is_the_earliest_contact_of_any_velocity_in_the_speed_disc(seed):
    rng = np.random.default_rng(100 + seed)
    p = np.zeros(2)
    c = rng.uniform(-4.0, 4.0, (5, 2))
    r = rng.uniform(0.1, 0.4, 5)
    u = rng.normal(0.0, 0.35, (5, 2))
    vmax = 0.5
    t = vo.reach_times(p, vmax, ROBOT, c, r, u, MARGIN)
    # brute force: every velocity of a polar grid of the disc, held from p;
    # the first time each disc is entered, from that velocity's own quadratic
    ang = np.linspace(0.0, 2 * math.pi, 720, endpoint=False)
    grid = np.concatenate([sp * np.column_stack([np.cos(ang), np.sin(ang)]) for sp in np.linspace(0, vmax, 26)])
    for i in range(5):
        d0, e = c[i] - p, u[i][None, :] - grid  # the disc's place relative to the robot: d0 + e t
        reach = r[i] + ROBOT + MARGIN
        a, b, k = (e * e).sum(axis=1), 2.0 * (e @ d0), d0 @ d0 - reach ** 2
        disc = b * b - 4.0 * a * k
        with np.errstate(invalid="ignore", divide="ignore"):
            root = (-b - np.sqrt(disc)) / (2.0 * a)
        entry = np.where((a > 0) & (disc >= 0) & (root >= 0), root, math.inf)
        first = 0.0 if k <= 0 else entry.min()
        assert t[i] <= first + 1e-9, (seed, i)  # nothing reaches it earlier
        if t[i] < 60.0:  # and the grid's best nearly does (a slower chase needs finer angles than 0.5 deg)
            assert first <= 1.02 * t[i] + 0.05, (seed, i, t[i], first)
