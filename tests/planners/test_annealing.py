"""Simulated Annealing (eq. 17-19): kernels by hand, the planner reproducible."""

import math

import numpy as np
import pytest

from research.config import GainsConfig, SAConfig, SimConfig, StuckConfig
from research.planners.iapf_sa import (
    IAPFSA, acceptance_probability, annealing_cost, cool, draw_in_disc, mean_force_magnitude, segment_is_free,
)
from research.world.scenario import build_scenario
from research.episode.simulate import simulate
from tests.conftest import compose_run


def test_eq18_acceptance_probability():
    assert acceptance_probability(0.2, 0.1, 0.1) == pytest.approx(1.0 / (1.0 + math.e))
    assert acceptance_probability(0.1, 0.2, 0.1) == 1.0  # better: always
    assert acceptance_probability(0.3, 0.1, 0.0) == 0.0
    assert acceptance_probability(1e9, 0.0, 1e-9) == 0.0  # no overflow
    for d in (1e-9, 0.01, 0.5, 3.0):
        assert 0.0 < acceptance_probability(d, 0.0, 1.0) <= 0.5


def test_eq19_cooling_and_eq17_cost():
    assert cool(2.0, 0.9) == pytest.approx(1.8)
    np.testing.assert_allclose(annealing_cost(np.array([0.4, 1.3, 1.0]), 1.0), [0.6, 0.3, 0.0])


def test_mean_force_over_an_empty_workspace_is_xi():
    # eq. 14 alone has magnitude xi everywhere but at the goal, which is off this grid
    f = mean_force_magnitude(
        np.array([0.0, 0.0, 1.0, 1.0]), 0.5, np.array([0.25, 0.25]), np.zeros((0, 2)), np.zeros(0), 0.2, GainsConfig(xi=0.7)
    )
    assert f == pytest.approx(0.7)


def test_mean_force_excludes_points_inside_obstacles():
    gains = GainsConfig(xi=0.0, eta=1.0)  # repulsion only
    c, r = np.array([[0.0, 0.0]]), np.array([0.6])
    bounds = np.array([-1.0, -1.0, 1.0, 1.0])
    f = mean_force_magnitude(bounds, 1.0, np.zeros(2), c, r, 0.2, gains)
    # free grid points: the 4 corners (distance sqrt 2) and the 4 edge midpoints (distance 1)
    expected = (4 * math.exp(-(math.sqrt(2) - 0.8)) + 4 * math.exp(-(1.0 - 0.8))) / 8
    assert f == pytest.approx(expected)


def test_candidates_are_uniform_in_the_disc_and_seeded():
    a = [draw_in_disc(np.random.default_rng(3), np.array([1.0, 2.0]), 0.5) for _ in range(2)]
    np.testing.assert_array_equal(a[0], a[1])
    rng = np.random.default_rng(0)
    pts = np.array([draw_in_disc(rng, np.zeros(2), 1.0) for _ in range(4000)])
    r = np.hypot(*pts.T)
    assert r.max() <= 1.0
    assert np.mean(r < math.sqrt(0.5)) == pytest.approx(0.5, abs=0.03)  # area-uniform


def test_segment_feasibility():
    c, r = np.array([[1.0, 0.0]]), np.array([0.3])
    assert not segment_is_free(np.zeros(2), np.array([2.0, 0.0]), c, r, 0.1)
    assert segment_is_free(np.zeros(2), np.array([2.0, 1.0]), c, r, 0.1)


def run_sa(seed):
    _, cfg = compose_run(["scenario=two_static", "planner=iapf_sa", f"seed={seed}"])
    planner = IAPFSA(cfg.gains, cfg.planner.stuck, cfg.planner.sa)
    return simulate(build_scenario(cfg.scenario), planner, cfg.sim, np.random.default_rng(seed), seed=seed)


def test_iapf_sa_is_reproducible_with_a_fixed_seed_and_varies_across_seeds():
    a, b, c = run_sa(1), run_sa(1), run_sa(2)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert a.events == b.events
    assert a.positions.shape != c.positions.shape or not np.array_equal(a.positions, c.positions)


@pytest.mark.parametrize("seed", range(4))
def test_iapf_sa_does_not_collide_in_a_tight_u(seed):
    """Regression: the robot reaches SA waypoints still moving; without the
    candidate clearance margin it was carried into a wall (seed 1 hit one at 3.8 s)."""
    walls = "[{start:[1.0,-1.0],end:[1.0,1.0]},{start:[1.0,1.0],end:[-1.0,1.0]},{start:[1.0,-1.0],end:[-1.0,-1.0]}]"
    _, cfg = compose_run(["scenario=u_trap", "planner=iapf_sa", f"seed={seed}", f"scenario.walls={walls}",
                          "scenario.robot.start=[0.0,0.0]", "scenario.max_time=25"])
    planner = IAPFSA(cfg.gains, cfg.planner.stuck, cfg.planner.sa)
    ep = simulate(build_scenario(cfg.scenario), planner, cfg.sim, np.random.default_rng(seed), seed=seed)
    assert ep.outcome != "collision" and ep.clearance.min() > 0.0
    assert any(mode == "sa" for _, mode, _ in ep.events)  # it did anneal in there
