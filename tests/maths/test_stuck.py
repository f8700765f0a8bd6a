"""The stuck detector (section 3.4.2) on constructed trajectories."""

import numpy as np

from research.config import StuckConfig
from research.maths.stuck import LOCAL_MINIMUM, OSCILLATION, StuckDetector, count_reversals

DT = 0.05


def feed(positions, cfg=StuckConfig()):
    det = StuckDetector(cfg, DT)
    state = det.reset(positions[0])
    reasons = []
    for p in positions[1:]:
        state, reason = det.update(state, p)
        reasons.append(reason)
    return reasons


def test_fires_on_a_constructed_local_minimum_only_after_a_full_window():
    reasons = feed(np.zeros((100, 2)))
    window = StuckDetector(StuckConfig(), DT).window_steps  # 40 steps = 2 s
    assert reasons[: window - 1] == [None] * (window - 1)
    assert reasons[window - 1] == LOCAL_MINIMUM


def test_fires_on_a_constructed_oscillation():
    x = 0.02 * np.array([(-1) ** k for k in range(100)])
    reasons = feed(np.column_stack([x, np.zeros_like(x)]))
    assert OSCILLATION in reasons and LOCAL_MINIMUM not in reasons


def test_oscillation_through_zero_velocity_counts_each_reversal_once():
    # out, back, out again, stopping at each end (steps of length 0 are skipped)
    path = [0, 1, 2, 2, 1, 0, 0, 1, 2]
    pos = np.column_stack([np.array(path, float) * 0.1, np.zeros(len(path))])
    assert count_reversals(pos, reversal_cos=0.9, min_step=1e-4) == 2


def test_does_not_fire_on_a_free_run_or_a_turn():
    t = np.arange(400) * DT
    straight = np.column_stack([0.5 * t, np.zeros_like(t)])
    assert set(feed(straight)) == {None}
    circle = np.column_stack([2 * np.cos(0.25 * t), 2 * np.sin(0.25 * t)])  # 0.5 m/s on a 2 m circle
    assert set(feed(circle)) == {None}


def test_fires_when_the_robot_only_slows_down():
    # 0.05 m/s for 2 s is 0.1 m < 0.2 m: the "slows so much" of the paper's 5.2
    t = np.arange(100) * DT
    slow = np.column_stack([0.05 * t, np.zeros_like(t)])
    assert LOCAL_MINIMUM in feed(slow)
