"""The oracles of tests/oracles.py against hand-computed cases, so that the
tests that lean on them can fail for the right reason."""

import math

import numpy as np

from tests import oracles


def one_disc(horizon=None, velocity=(0.0, 0.0)):
    # robot radius 0.2 at the origin, a disc of radius 0.8 at (4, 0): R = 1
    return oracles.velocity_obstacles([0.0, 0.0], 0.2, [[4.0, 0.0]], [0.8], [velocity], horizon=horizon)


def test_head_on_entry_time_and_a_velocity_that_misses():
    d = one_disc()
    assert oracles.entry_time([1.5, 0.0], d) == 2.0  # (4 - 1) / 1.5
    assert oracles.entry_time([0.0, 1.0], d) == math.inf
    assert oracles.entry_time([-1.0, 0.0], d) == math.inf


def test_the_cone_edge_is_at_asin_r_over_d():
    half = math.asin(1.0 / 4.0)
    d = one_disc()
    inside = [math.cos(half - 1e-6), math.sin(half - 1e-6)]
    outside = [math.cos(half + 1e-6), math.sin(half + 1e-6)]
    assert oracles.in_union(np.array([inside, outside]), d).tolist() == [True, False]


def test_a_truncated_cone_and_a_moving_disc():
    assert oracles.in_union([[1.0, 0.0]], one_disc(horizon=2.0)).tolist() == [False]  # enters at 3 s
    assert oracles.in_union([[1.0, 0.0]], one_disc(horizon=3.5)).tolist() == [True]
    # the disc comes at 1 m/s: standing still, contact after 3 s
    assert oracles.entry_time([0.0, 0.0], one_disc(velocity=(-1.0, 0.0))) == 3.0


def test_touching_only_moving_deeper_collides():
    d = oracles.velocity_obstacles([0.0, 0.0], 0.2, [[1.0, 0.0]], [0.8], [[0.0, 0.0]])
    assert oracles.time_to_collision([[0.1, 0.0], [-0.1, 0.0], [0.0, 0.1]], d).tolist() == [0.0, math.inf, math.inf]


def test_rv_samples_fill_the_lens_and_stay_in_it():
    v, vmax, reach = np.array([0.4, 0.0]), 0.5, 0.2
    s = oracles.reachable_velocity_samples(v, vmax, 1.0, reach)
    assert np.all(np.hypot(*s.T) <= vmax + 1e-12)
    assert np.all(np.hypot(*(s - v).T) <= reach * (1 + 1e-12))
    assert len(s) > 5000 and np.isclose(np.hypot(*s.T).max(), vmax)
