"""The potential-field planners: Khatib's traditional APF (section 3.2) and
the Improved APF (section 3.3), following the force of eq. 8 built by
research.maths.potential_fields."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, ClassVar

import numpy as np

from research.config import GainsConfig
from research.maths.potential_fields import apf_forces, field_step
from research.planners.backend import use_numba
from research.planners.base import Diagnostics, Forces, Observation


@dataclass(frozen=True)
class APF:
    """Traditional APF (section 3.2): follow eq. 8's force, built from eq. 10
    and eq. 12. Stateless; no escape from local minima."""

    gains: GainsConfig
    name: ClassVar[str] = "apf"
    modes: ClassVar[tuple[str, ...]] = ("apf",)
    can_escape: ClassVar[bool] = False

    def reset(self, obs: Observation, rng: np.random.Generator) -> None:
        return None

    def step(self, obs: Observation, state: None) -> tuple[np.ndarray, None, Diagnostics]:
        command, forces = field_step(obs, self.gains, apf_forces)
        return command, None, Diagnostics("apf", command, forces=forces)


@dataclass(frozen=True)
class IAPF:
    """Improved APF (section 3.3): eq. 13 or 14 attraction, eq. 15 repulsion.
    Bounded attraction removes the gravity imbalance of eq. 10; local minima
    remain. Stateless; no escape. ``backend`` (planner.backend): "numpy" runs
    ``field_step``, "numba" research.maths.fields_kernel's (the same formulas
    compiled, forces within a few ulps), "auto" numba when installed."""

    gains: GainsConfig
    backend: str = "auto"
    name: ClassVar[str] = "iapf"
    modes: ClassVar[tuple[str, ...]] = ("iapf",)
    can_escape: ClassVar[bool] = False

    def __post_init__(self) -> None:
        self._field_step  # a wrong backend, or numba missing, stops before the episode

    @cached_property
    def _field_step(self) -> Callable[[Observation, GainsConfig], tuple[np.ndarray, Forces]]:
        if not use_numba(self.backend, "planner.backend"):
            return field_step
        from research.maths import fields_kernel as apf_compiled

        return apf_compiled.field_step

    def reset(self, obs: Observation, rng: np.random.Generator) -> None:
        return None

    def step(self, obs: Observation, state: None) -> tuple[np.ndarray, None, Diagnostics]:
        command, forces = self._field_step(obs, self.gains)
        return command, None, Diagnostics("iapf", command, forces=forces)
