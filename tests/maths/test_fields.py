"""Potential-field forces against hand-computed values, one test per equation."""

import math

import numpy as np
import pytest

from research.config import GainsConfig

    attraction_conic, attraction_constant, attraction_quadratic, force_to_velocity,
    repulsion_exponential, repulsion_khatib,
)

P = np.array([[1.0, 2.0]])
G = np.array([4.0, 6.0])  # |p - g| = 5, direction to the goal (0.6, 0.8)


def test_eq10_quadratic_attraction():
    np.testing.assert_allclose(attraction_quadratic(P, G, xi=0.5), [[1.5, 2.0]])


def test_eq14_constant_attraction_points_to_goal_with_magnitude_xi():
    np.testing.assert_allclose(attraction_constant(P, G, xi=0.5), [[0.3, 0.4]])
    np.testing.assert_allclose(attraction_constant(G[None, :], G, xi=0.5), [[0.0, 0.0]])


def test_eq13_conic_outside_linear_inside():
    np.testing.assert_allclose(attraction_conic(P, G, xi=0.5, d=2.0), [[0.6, 0.8]])  # xi*d along the unit
    inside = np.array([[3.4, 5.2]])  # 1 m from the goal
    np.testing.assert_allclose(attraction_conic(inside, G, xi=0.5, d=2.0), [[0.3, 0.4]])
    # continuous at the circle |p - g| = d
    at = G - 2.0 * np.array([[0.6, 0.8]])
    np.testing.assert_allclose(attraction_conic(at, G, 0.5, 2.0), attraction_conic(at - 1e-9, G, 0.5, 2.0), atol=1e-8)


def test_eq15_exponential_repulsion():
    c, r = np.array([[0.0, 0.0]]), np.array([0.5])
    p = np.array([[2.0, 0.0]])  # surface distance 2 - 0.5 - 0.2 = 1.3
    np.testing.assert_allclose(repulsion_exponential(p, c, r, 0.2), [[math.exp(-1.3), 0.0]])
    np.testing.assert_allclose(repulsion_exponential(p, c, r, 0.2, eta=2.0, length=0.5), [[2 * math.exp(-2.6), 0.0]])
    assert np.all(repulsion_exponential(p, c, r, 0.2, cutoff=1.0) == 0.0)
    np.testing.assert_allclose(repulsion_exponential(p, c, r, 0.2, cutoff=1.5), [[math.exp(-1.3), 0.0]])


def test_eq12_khatib_repulsion_inside_and_outside_influence():
    c, r = np.array([[0.0, 0.0]]), np.array([0.5])
    near = np.array([[0.0, 1.2]])  # d = 0.5: 0.1 * (1/0.5 - 1/1) / 0.25 = 0.4, pointing away (+y)
    np.testing.assert_allclose(repulsion_khatib(near, c, r, 0.2, eta=0.1, d_max=1.0), [[0.0, 0.4]])
    far = np.array([[2.0, 0.0]])  # d = 1.3 > d_max
    np.testing.assert_allclose(repulsion_khatib(far, c, r, 0.2, eta=0.1, d_max=1.0), [[0.0, 0.0]])


def test_repulsions_of_a_symmetric_pair_cancel():
    c = np.array([[1.0, 0.0], [-1.0, 0.0]])
    r = np.array([0.3, 0.3])
    origin = np.zeros((1, 2))
    np.testing.assert_allclose(repulsion_exponential(origin, c, r, 0.1), [[0.0, 0.0]], atol=1e-15)
    np.testing.assert_allclose(repulsion_khatib(origin, c, r, 0.1, 0.1, 1.0), [[0.0, 0.0]], atol=1e-15)


def test_force_to_velocity_modes():
    g = GainsConfig(velocity_mode="proportional", velocity_gain=1.0)
    np.testing.assert_allclose(force_to_velocity(np.array([0.3, 0.0]), 0.5, g), [0.3, 0.0])
    np.testing.assert_allclose(force_to_velocity(np.array([3.0, 4.0]), 0.5, g), [0.3, 0.4])  # clipped
    u = GainsConfig(velocity_mode="unit")
    np.testing.assert_allclose(force_to_velocity(np.array([0.03, 0.04]), 0.5, u), [0.3, 0.4])
    np.testing.assert_allclose(force_to_velocity(np.zeros(2), 0.5, u), [0.0, 0.0])
    with pytest.raises(ValueError, match="velocity_mode"):
        force_to_velocity(np.ones(2), 0.5, GainsConfig(velocity_mode="bogus"))


def test_a_wall_repels_once_however_finely_it_is_cut_into_discs():
    from research.config import GoalConfig, RobotConfig, ScenarioConfig, WallConfig
    from research.world.scenario import build_scenario

    def wall_force(spacing):
        sc = build_scenario(
            ScenarioConfig(
                name="w", robot=RobotConfig(start=[0.0, 1.0]), goal=GoalConfig(position=[0.0, 3.0]),
                walls=[WallConfig(start=[-5.0, 0.0], end=[5.0, 0.0], radius=0.1)], wall_disc_spacing=spacing,
            )
        )
        f = repulsion_exponential(np.array([[0.0, 1.0]]), sc.obstacle_centers, sc.obstacle_radii, 0.2,
                                  groups=sc.obstacle_groups)
        return sc.n_obstacles, f[0]

    n_coarse, coarse = wall_force(1.0)
    n_fine, fine = wall_force(0.25)
    assert n_fine > 3 * n_coarse
    # the nearest disc is right below the robot: surface distance 1 - 0.1 - 0.2
    np.testing.assert_allclose(coarse, [0.0, math.exp(-0.7)], atol=1e-12)
    np.testing.assert_allclose(fine, coarse, atol=1e-12)


def test_nearest_in_group_breaks_ties_to_the_first_disc():
    from research.maths.potential_fields import nearest_in_group

    d = np.array([[1.0, 1.0, 2.0, 0.5, 0.5]])
    mask = nearest_in_group(d, np.array([0, 0, 0, 1, 2]))
    np.testing.assert_array_equal(mask, [[True, False, False, True, True]])
    assert nearest_in_group(d, np.arange(5)) is None
