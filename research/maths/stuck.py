"""Local-minimum and oscillation detection (section 3.4.2), shared by both hybrids.

- Local minimum: "the distance between the robot's previous and current
  positions is close to zero". Over one step that is noise-prone, so the test
  here is over a window: the displacement over the last ``window`` seconds is
  below ``min_displacement``. A robot that has only slowed down a lot (the
  paper's 5.2, near the moving obstacle) is caught by the same test.
- Oscillation: "the velocity vectors required to reach the previous and current
  positions are parallel and point in opposite directions". Consecutive moving
  steps (longer than ``min_step``) whose directions have cosine below
  ``-reversal_cos`` count as one reversal; ``min_reversals`` of them within the
  window mean oscillation.

The detector only judges a full window of history gathered since its last
reset, so it never fires in the first ``window`` seconds after a reset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from research.config import StuckConfig

LOCAL_MINIMUM = "local_minimum"
OSCILLATION = "oscillation"


def is_local_minimum(positions: np.ndarray, min_displacement: float) -> bool:
    """positions (W+1, 2) [m], oldest first: |p_last - p_first| < min_displacement."""
    return bool(np.hypot(*(positions[-1] - positions[0])) < min_displacement)


def count_reversals(positions: np.ndarray, reversal_cos: float, min_step: float) -> int:
    """Anti-parallel consecutive moving steps in positions (W+1, 2).

    Steps shorter than ``min_step`` [m] are standing still and are skipped, so a
    reversal that passes through zero velocity (as it does under an
    acceleration limit) is still counted once."""
    steps = np.diff(positions, axis=0)
    length = np.hypot(steps[:, 0], steps[:, 1])
    moving = steps[length > min_step] / length[length > min_step, None]
    if moving.shape[0] < 2:
        return 0
    cos = np.sum(moving[1:] * moving[:-1], axis=1)
    return int(np.count_nonzero(cos < -reversal_cos))


@dataclass(frozen=True)
class StuckState:
    history: np.ndarray  # (<= W+1, 2) recent positions, oldest first


@dataclass(frozen=True)
class StuckDetector:
    cfg: StuckConfig
    dt: float  # [s]

    @property
    def window_steps(self) -> int:
        return max(2, int(round(self.cfg.window / self.dt)))

    def reset(self, position: np.ndarray) -> StuckState:
        return StuckState(history=np.asarray(position, dtype=float)[None, :])

    def update(self, state: StuckState, position: np.ndarray) -> tuple[StuckState, str | None]:
        """Append a position; return the new state and LOCAL_MINIMUM,
        OSCILLATION or None."""
        n = self.window_steps + 1
        history = np.vstack([state.history[-(n - 1):], position])
        new = StuckState(history=history)
        if history.shape[0] < n:
            return new, None
        if count_reversals(history, self.cfg.reversal_cos, self.cfg.min_step) >= self.cfg.min_reversals:
            return new, OSCILLATION
        if is_local_minimum(history, self.cfg.min_displacement):
            return new, LOCAL_MINIMUM
        return new, None
