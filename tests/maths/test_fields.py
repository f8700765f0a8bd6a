"""Potential-field forces (eq. 10-15) and the velocity command, against
independent oracles: values computed by hand for one and two discs, central
finite differences of the potentials whose negative gradients the equations
are, the nearest disc of a wall found by brute force, and the time to
collision found by stepping along the straight path."""

import math

import numpy as np
import pytest

from research.config import GainsConfig
from research.maths.potential_fields import (
    MIN_DISTANCE, apf_forces, force_to_velocity, iapf_forces,
)
from research.planners.apf import field_and_collision, field_step
from research.planners.base import Observation

P = np.array([[1.0, 2.0]])
G = np.array([4.0, 6.0])  # |p - g| = 5, direction to the goal (0.6, 0.8)
NO_DISCS = (np.zeros((0, 2)), np.zeros(0))
FAR_GOAL = np.array([1e6, 0.0])


def iapf(points, goal, centers, radii, robot_radius=0.2, groups=None, **gains):
    return iapf_forces(np.atleast_2d(points), goal, centers, radii, robot_radius, GainsConfig(**gains), groups)


def apf(points, goal, centers, radii, robot_radius=0.2, groups=None, **gains):
    return apf_forces(np.atleast_2d(points), goal, centers, radii, robot_radius, GainsConfig(**gains), groups)


# --------------------------------------------------------------------------
# values by hand
# --------------------------------------------------------------------------


def test_eq10_quadratic_attraction():
    att, rep = apf(P, G, *NO_DISCS, xi=0.5)
    np.testing.assert_allclose(att, [[1.5, 2.0]])
    assert np.all(rep == 0.0)


def test_eq14_constant_attraction_points_to_goal_with_magnitude_xi():
    np.testing.assert_allclose(iapf(P, G, *NO_DISCS, xi=0.5)[0], [[0.3, 0.4]])
    np.testing.assert_array_equal(np.abs(iapf(G, G, *NO_DISCS, xi=0.5)[0]), [[0.0, 0.0]])  # zero at the goal


def test_eq13_conic_outside_linear_inside():
    def att(p):
        return iapf(p, G, *NO_DISCS, xi=0.5, attraction="eq13", d_goal=2.0)[0]

    np.testing.assert_allclose(att(P), [[0.6, 0.8]])  # xi * d along the unit vector
    np.testing.assert_allclose(att(np.array([3.4, 5.2])), [[0.3, 0.4]])  # 1 m from the goal: -xi (p - g)
    on_circle = G - 2.0 * np.array([0.6, 0.8])
    np.testing.assert_allclose(att(on_circle), att(on_circle - 1e-9), atol=1e-8)  # continuous


def test_eq15_exponential_repulsion_of_one_disc():
    c, r = np.array([[0.0, 0.0]]), np.array([0.5])
    p = np.array([2.0, 0.0])  # surface distance 2 - 0.5 - 0.2 = 1.3
    np.testing.assert_allclose(iapf(p, FAR_GOAL, c, r)[1], [[math.exp(-1.3), 0.0]])
    np.testing.assert_allclose(iapf(p, FAR_GOAL, c, r, eta=2.0, repulsion_length=0.5)[1], [[2 * math.exp(-2.6), 0.0]])
    assert np.all(iapf(p, FAR_GOAL, c, r, repulsion_cutoff=1.0)[1] == 0.0)
    np.testing.assert_allclose(iapf(p, FAR_GOAL, c, r, repulsion_cutoff=1.5)[1], [[math.exp(-1.3), 0.0]])


def test_eq12_khatib_repulsion_inside_and_outside_influence():
    c, r = np.array([[0.0, 0.0]]), np.array([0.5])
    near = np.array([0.0, 1.2])  # d = 0.5: 0.1 * (1/0.5 - 1/1) / 0.25 = 0.4, pointing away (+y)
    np.testing.assert_allclose(apf(near, FAR_GOAL, c, r, eta=0.1, d_max=1.0)[1], [[0.0, 0.4]])
    far = np.array([2.0, 0.0])  # d = 1.3 > d_max
    assert np.all(apf(far, FAR_GOAL, c, r, eta=0.1, d_max=1.0)[1] == 0.0)
    touching = np.array([0.0, 0.7])  # d = 0: clamped at MIN_DISTANCE
    m = MIN_DISTANCE
    np.testing.assert_allclose(apf(touching, FAR_GOAL, c, r, eta=0.1, d_max=1.0)[1], [[0.0, 0.1 * (1 / m - 1) / m**2]])


def test_two_discs_add_their_pushes():
    # discs at (1, 0) and (0, 1), r = 0.3; the robot (r = 0.2) at the origin is
    # 0.5 from both surfaces: each pushes exp(-0.5) away from itself
    c, r = np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([0.3, 0.3])
    e = math.exp(-0.5)
    np.testing.assert_allclose(iapf(np.zeros(2), FAR_GOAL, c, r)[1], [[-e, -e]])
    k = 0.05 * (1 / 0.5 - 1 / 1.0) / 0.25  # eq. 12 at d = 0.5, d_max = 1
    np.testing.assert_allclose(apf(np.zeros(2), FAR_GOAL, c, r, eta=0.05, d_max=1.0)[1], [[-k, -k]])
    # a symmetric pair cancels
    pair = np.array([[1.0, 0.0], [-1.0, 0.0]])
    np.testing.assert_allclose(iapf(np.zeros(2), FAR_GOAL, pair, r)[1], [[0.0, 0.0]], atol=1e-15)
    np.testing.assert_allclose(apf(np.zeros(2), FAR_GOAL, pair, r, eta=0.1)[1], [[0.0, 0.0]], atol=1e-15)


def test_a_disc_centred_on_the_point_pushes_nowhere():
    f = iapf(np.zeros(2), FAR_GOAL, np.zeros((1, 2)), np.array([0.1]))[1]
    assert np.all(np.isfinite(f)) and np.all(f == 0.0)


# --------------------------------------------------------------------------
# forces are the negative gradients of their potentials
# --------------------------------------------------------------------------

RNG = np.random.default_rng(7)
CENTERS = np.array([[0.0, 0.0], [2.0, 0.5], [-1.0, 1.5]])
RADII = np.array([0.4, 0.3, 0.5])
ROBOT = 0.2


def surface(p):
    return np.hypot(*(p - CENTERS).T) - RADII - ROBOT


def potential(law, p, goal, g):
    """The potentials by their textbook formulas, summed over the discs."""
    x = np.hypot(*(p - goal))
    d = surface(p)
    if law == "apf":
        att = 0.5 * g.xi * x**2  # eq. 9, corrected to the squared distance
        rep = np.where(d <= g.d_max, 0.5 * g.eta * (1 / d - 1 / g.d_max) ** 2, 0.0)  # eq. 11
    else:
        if g.attraction == "eq14":
            att = g.xi * x
        else:  # eq. 13's potential: quadratic inside d_goal, conic outside, C1 on the circle
            att = 0.5 * g.xi * x**2 if x <= g.d_goal else g.xi * g.d_goal * x - 0.5 * g.xi * g.d_goal**2
        rep = g.eta * g.repulsion_length * np.exp(-d / g.repulsion_length)  # eq. 15's
    return att, float(np.sum(rep))


def numerical_forces(law, p, goal, g, h=1e-6):
    grad = np.zeros((2, 2))
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        grad[:, k] = (np.array(potential(law, p + e, goal, g)) - np.array(potential(law, p - e, goal, g))) / (2 * h)
    return -grad[0], -grad[1]


def sample_points(n, keep):
    pts = []
    while len(pts) < n:
        p = RNG.uniform(-2.5, 3.5, 2)
        if keep(p):
            pts.append(p)
    return pts


@pytest.mark.parametrize("gains", [
    GainsConfig(xi=0.5, eta=1.0),
    GainsConfig(xi=0.3, eta=0.7, repulsion_length=0.4),
    GainsConfig(xi=0.3, eta=0.5, attraction="eq13", d_goal=1.5),
], ids=["eq14+eq15", "eq14+eq15_short", "eq13+eq15"])
def test_iapf_forces_are_minus_the_gradient_of_their_potential(gains):
    goal = np.array([3.0, 3.0])
    far_from_kinks = lambda p: surface(p).min() > 0.05 and abs(np.hypot(*(p - goal)) - gains.d_goal) > 1e-3
    assert_minus_gradient("iapf", iapf_forces, goal, gains, far_from_kinks, rep_atol=1e-8)


def test_apf_forces_are_minus_the_gradient_of_their_potential():
    gains = GainsConfig(xi=0.1, eta=0.05, d_max=1.0)
    goal = np.array([3.0, 3.0])
    # away from contact (the clamp) and from the d = d_max rim (the kink)
    smooth = lambda p: surface(p).min() > 0.05 and np.abs(surface(p) - gains.d_max).min() > 1e-3
    assert_minus_gradient("apf", apf_forces, goal, gains, smooth, rep_atol=1e-7)


def assert_minus_gradient(name, forces, goal, gains, keep, rep_atol):
    """The forces at 20 sampled points where ``keep`` holds equal the central
    differences of the potentials (``numerical_forces``)."""
    for p in sample_points(20, keep):
        att, rep = forces(p[None, :], goal, CENTERS, RADII, ROBOT, gains)
        n_att, n_rep = numerical_forces(name, p, goal, gains)
        np.testing.assert_allclose(att[0], n_att, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(rep[0], n_rep, rtol=1e-6, atol=rep_atol)


def test_the_cut_off_drops_only_the_discs_beyond_it():
    gains = GainsConfig(repulsion_cutoff=0.8)
    p = np.array([0.3, 0.9])
    d = surface(p)
    assert (d <= 0.8).any() and (d > 0.8).any()
    near = d <= 0.8
    expected = iapf_forces(p[None, :], FAR_GOAL, CENTERS[near], RADII[near], ROBOT, GainsConfig())[1]
    np.testing.assert_allclose(iapf_forces(p[None, :], FAR_GOAL, CENTERS, RADII, ROBOT, gains)[1], expected)


# --------------------------------------------------------------------------
# a wall repels once, as its nearest disc
# --------------------------------------------------------------------------


def test_a_wall_of_many_discs_repels_as_its_nearest_disc():
    rng = np.random.default_rng(3)
    xs = np.linspace(-3.0, 3.0, 61)  # one wall along y = 0, cut into 61 discs
    wall = np.column_stack([xs, np.zeros_like(xs)])
    post = np.array([[0.5, 2.0]])  # and a second obstacle, alone in its group
    centers = np.vstack([wall, post])
    radii = np.full(centers.shape[0], 0.1)
    groups = np.r_[np.zeros(xs.size, dtype=np.int64), 1]
    for law in (iapf, apf):
        for _ in range(10):
            p = rng.uniform([-2.0, 0.4], [2.0, 0.9])  # within d_max of several discs
            nearest = int(np.argmin(np.hypot(*(p - wall).T)))  # brute force
            alone = np.vstack([wall[nearest], post])
            want = law(p, FAR_GOAL, alone, radii[:2], eta=0.05)[1]
            got = law(p, FAR_GOAL, centers, radii, groups=groups, eta=0.05)[1]
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
            ungrouped = law(p, FAR_GOAL, centers, radii, eta=0.05)[1]
            assert np.hypot(*ungrouped[0]) > 2 * np.hypot(*got[0])  # every disc pushing would be much more


def test_equally_near_discs_of_one_wall_repel_once_the_first():
    c = np.array([[-0.5, 0.0], [0.5, 0.0]])  # the point (0, 1) is equally near both
    r = np.array([0.1, 0.1])
    got = iapf(np.array([0.0, 1.0]), FAR_GOAL, c, r, groups=np.array([0, 0]))[1]
    np.testing.assert_allclose(got, iapf(np.array([0.0, 1.0]), FAR_GOAL, c[:1], r[:1])[1], rtol=0, atol=0)


def test_a_scenario_wall_repels_once_however_finely_it_is_cut_into_discs():
    from research.config import GoalConfig, RobotConfig, ScenarioConfig, WallConfig
    from research.world.scenario import build_scenario

    def wall_force(spacing):
        sc = build_scenario(
            ScenarioConfig(
                name="w", robot=RobotConfig(start=[0.0, 1.0]), goal=GoalConfig(position=[0.0, 3.0]),
                walls=[WallConfig(start=[-5.0, 0.0], end=[5.0, 0.0], radius=0.1)], wall_disc_spacing=spacing,
            )
        )
        f = iapf(np.array([0.0, 1.0]), FAR_GOAL, sc.obstacle_centers, sc.obstacle_radii, groups=sc.obstacle_groups)[1]
        return sc.n_obstacles, f[0]

    n_coarse, coarse = wall_force(1.0)
    n_fine, fine = wall_force(0.25)
    assert n_fine > 3 * n_coarse
    # the nearest disc is right below the robot: surface distance 1 - 0.1 - 0.2
    np.testing.assert_allclose(coarse, [0.0, math.exp(-0.7)], atol=1e-12)
    np.testing.assert_allclose(fine, coarse, atol=1e-12)


# --------------------------------------------------------------------------
# the velocity command and its limit
# --------------------------------------------------------------------------


def test_force_to_velocity_by_hand():
    g = GainsConfig(velocity_mode="proportional", velocity_gain=1.0)
    np.testing.assert_allclose(force_to_velocity(np.array([0.3, 0.0]), 0.5, g), [0.3, 0.0])
    np.testing.assert_allclose(force_to_velocity(np.array([3.0, 4.0]), 0.5, g), [0.3, 0.4])  # clipped
    u = GainsConfig(velocity_mode="unit")
    np.testing.assert_allclose(force_to_velocity(np.array([0.03, 0.04]), 0.5, u), [0.3, 0.4])
    np.testing.assert_array_equal(force_to_velocity(np.zeros(2), 0.5, u), [0.0, 0.0])
    with pytest.raises(ValueError, match="velocity_mode"):
        force_to_velocity(np.ones(2), 0.5, GainsConfig(velocity_mode="bogus"))


@pytest.mark.parametrize("mode", ["proportional", "unit"])
def test_the_command_is_never_faster_than_max_speed_and_follows_the_force(mode):
    rng = np.random.default_rng(11)
    for _ in range(500):
        force = rng.normal(size=2) * 10.0 ** rng.uniform(-4, 3)
        max_speed, gain = rng.uniform(0.1, 3.0), rng.uniform(0.1, 5.0)
        v = force_to_velocity(force, max_speed, GainsConfig(velocity_mode=mode, velocity_gain=gain))
        speed = math.hypot(*v)
        assert speed <= max_speed * (1 + 1e-15)
        assert abs(v[0] * force[1] - v[1] * force[0]) <= 1e-12 * speed * math.hypot(*force)  # parallel
        assert v @ force > 0.0  # and along it, not against it
        if mode == "unit":
            assert speed == pytest.approx(max_speed, rel=1e-15)
        elif gain * math.hypot(*force) <= max_speed:
            np.testing.assert_array_equal(v, gain * force)  # below the limit: exactly gain * F


def test_wrong_gains_are_refused():
    with pytest.raises(ValueError, match="attraction"):
        iapf(P, G, *NO_DISCS, attraction="eq99")


# --------------------------------------------------------------------------
# the robot's step: the same field as the grid, and the collision time
# --------------------------------------------------------------------------


def observation(position, centers, radii, velocities, groups=None, max_speed=1.0):
    n = centers.shape[0]
    return Observation(
        time=0.0, dt=0.05, position=np.asarray(position, float), velocity=np.zeros(2), radius=ROBOT,
        max_speed=max_speed, max_accel=2.0, goal=np.array([3.0, 3.0]), goal_tolerance=0.1,
        obstacle_centers=centers, obstacle_radii=radii, obstacle_velocities=velocities,
        obstacle_groups=np.arange(n) if groups is None else groups, bounds=np.array([-5.0, -5.0, 5.0, 5.0]),
    )


@pytest.mark.parametrize("gains", [GainsConfig(), GainsConfig(attraction="eq13", velocity_mode="unit")])
def test_the_step_at_the_robot_is_the_grid_field_at_that_point(gains):
    obs = observation([0.4, -0.9], CENTERS, RADII, np.zeros_like(CENTERS))
    command, forces = field_step(obs, gains)
    att, rep = iapf_forces(obs.position[None, :], obs.goal, CENTERS, RADII, ROBOT, gains)
    np.testing.assert_array_equal(forces.attractive, att[0])
    np.testing.assert_array_equal(forces.repulsive, rep[0])
    np.testing.assert_array_equal(command, force_to_velocity(att[0] + rep[0], obs.max_speed, gains))


def brute_force_collision_time(obs, v, margin, dt=1e-4, t_max=20.0):
    t = np.arange(0.0, t_max, dt)
    robot = obs.position + t[:, None] * v
    for k in range(t.size):
        centers = obs.obstacle_centers + t[k] * obs.obstacle_velocities
        if np.any(np.hypot(*(robot[k] - centers).T) <= obs.obstacle_radii + obs.radius + margin):
            return t[k]
    return math.inf


def test_field_and_collision_gives_the_commands_collision_time():
    centers = np.array([[1.5, 1.2], [0.5, 3.0], [-2.0, -2.0]])
    radii = np.array([0.3, 0.4, 0.3])
    velocities = np.array([[-0.2, -0.1], [0.0, -0.5], [0.0, 0.0]])
    obs = observation([0.0, 0.0], centers, radii, velocities)
    gains = GainsConfig()
    command, forces, ttc = field_and_collision(obs, gains, 0.02)
    step_command, step_forces = field_step(obs, gains)
    np.testing.assert_array_equal(command, step_command)
    np.testing.assert_array_equal(forces.total, step_forces.total)
    expected = brute_force_collision_time(obs, command, 0.02)
    assert math.isfinite(expected)
    assert ttc == pytest.approx(expected, abs=2e-4)
    away = observation([0.0, 0.0], centers[2:], radii[2:], velocities[2:])  # the goal is away from the one disc
    assert field_and_collision(away, gains, 0.02)[2] == math.inf
