"""The robot model: RV limits and the swept collision check."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from research.world.dynamics import limit_velocity
from research.world.geometry import swept_clearance

finite = st.floats(-10, 10, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(cx=finite, cy=finite, vx=st.floats(-1, 1), vy=st.floats(-1, 1), vmax=st.floats(0.05, 2), amax=st.floats(0.01, 5))
def test_limit_velocity_respects_both_bounds(cx, cy, vx, vy, vmax, amax):
    v_prev = np.array([vx, vy])
    speed = np.hypot(vx, vy)
    if speed > vmax:
        v_prev = v_prev * (vmax / speed)
    dt = 0.05
    v = limit_velocity(np.array([cx, cy]), v_prev, vmax, amax, dt)
    assert np.hypot(*v) <= vmax + 1e-12
    assert np.hypot(*(v - v_prev)) <= amax * dt + 1e-12


def test_limit_velocity_of_many_commands_is_each_command_limited_alone():
    rng = np.random.default_rng(0)
    commands, v_prev = rng.uniform(-1, 1, (50, 2)), rng.uniform(-0.3, 0.3, (50, 2))
    rows = limit_velocity(commands, v_prev, 0.5, 1.0, 0.1)
    assert rows.shape == (50, 2)
    for command, prev, row in zip(commands, v_prev, rows):
        assert np.array_equal(limit_velocity(command, prev, 0.5, 1.0, 0.1), row)
    # clipped by hand: a change of (1, 0) against 0.1 m/s a step, then the 0.5 m/s disc
    np.testing.assert_allclose(limit_velocity(np.array([[1.0, 0.4], [0.9, 0.49]]), np.array([[0.0, 0.4], [0.0, 0.49]]),
                                              0.5, 1.0, 0.1), [[0.1, 0.4], [0.1 * 0.5 / np.hypot(0.1, 0.49), 0.49 * 0.5 / np.hypot(0.1, 0.49)]])


def test_limit_velocity_passes_a_reachable_command_unchanged():
    v = limit_velocity(np.array([0.3, 0.1]), np.array([0.3, 0.05]), 0.5, 1.0, 0.1)
    np.testing.assert_allclose(v, [0.3, 0.1])


def test_swept_clearance_catches_a_pass_through_that_end_points_miss():
    # A thin obstacle (radius 0.05) at the origin; the robot (radius 0.05)
    # jumps from x = -1 to x = +1 in one step: both ends are clear.
    rel_start = np.array([[-1.0, 0.0]])
    rel_velocity = np.array([[20.0, 0.0]])
    combined = np.array([0.1])
    assert np.hypot(*rel_start[0]) - combined[0] > 0 and np.hypot(*(rel_start[0] + rel_velocity[0] * 0.1)) - 0.1 > 0
    np.testing.assert_allclose(swept_clearance(rel_start, rel_velocity, 0.1, combined), [-0.1])


def test_swept_clearance_hand_values():
    # closest approach at the perpendicular foot: start (-1, 0.5), moving +x.
    got = swept_clearance(np.array([[-1.0, 0.5], [1.0, 0.0]]), np.array([[10.0, 0.0], [1.0, 0.0]]), 1.0, np.array([0.2, 0.5]))
    np.testing.assert_allclose(got, [0.3, 0.5])  # second moves away: its start is closest
    # zero relative velocity: the current distance
    np.testing.assert_allclose(swept_clearance(np.array([[3.0, 4.0]]), np.zeros((1, 2)), 1.0, np.array([1.0])), [4.0])
