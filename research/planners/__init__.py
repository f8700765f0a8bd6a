"""Planner registry: name -> builder from the typed configs.

Every planner implements ``research.planners.base.Planner``. Add a planner by
writing its module and one entry here, plus ``conf/planner/<name>.yaml`` and
``conf/gains/<name>.yaml``.
"""

from __future__ import annotations

from typing import Callable

from research.config import (
    APFPlannerConfig, DWAPlannerConfig, GainsConfig, IAPFMVVOPlannerConfig, IAPFMVVOPlusPlannerConfig, IAPFPlannerConfig,
    IAPFSAPlannerConfig, ORCAPlannerConfig, PlannerConfig, VOPlannerConfig,
)
from research.planners.iapf_sa import IAPFSA
from research.planners.apf import APF, IAPF
from research.planners.base import Planner
from research.planners.baselines.dwa import DWA
from research.planners.iapf_mvvo import IAPFMVVO
from research.planners.iapf_mvvo_plus import IAPFMVVOPlus
from research.planners.baselines.orca import build_orca
from research.planners.vo import VOPlanner

Builder = Callable[[PlannerConfig, GainsConfig], Planner]

REGISTRY: dict[str, tuple[type[PlannerConfig], Builder]] = {
    "apf": (APFPlannerConfig, lambda p, g: APF(g)),
    "iapf": (IAPFPlannerConfig, lambda p, g: IAPF(g)),
    "vo_tg": (VOPlannerConfig, lambda p, g: VOPlanner(p.vo, "tg")),
    "vo_mv": (VOPlannerConfig, lambda p, g: VOPlanner(p.vo, "mv")),
    "iapf_sa": (IAPFSAPlannerConfig, lambda p, g: IAPFSA(g, p.stuck, p.sa)),
    "iapf_mvvo": (IAPFMVVOPlannerConfig, lambda p, g: IAPFMVVO(g, p.stuck, p.vo, p.hybrid)),
    "iapf_mvvo_plus": (IAPFMVVOPlusPlannerConfig, lambda p, g: IAPFMVVOPlus(g, p.stuck, p.vo, p.hybrid, p.plus)),
    "dwa": (DWAPlannerConfig, lambda p, g: DWA(p.dwa)),
    # imports the optional pyrvo only here: a ConfigError saying how to install it when missing
    "orca": (ORCAPlannerConfig, lambda p, g: build_orca(p.orca)),
}


def build_planner(planner: PlannerConfig, gains: GainsConfig) -> Planner:
    """The planner named by ``planner.name``, checked against its schema."""
    if planner.name not in REGISTRY:
        raise ValueError(f"unknown planner {planner.name!r}; known: {', '.join(sorted(REGISTRY))}")
    schema, build = REGISTRY[planner.name]
    if not isinstance(planner, schema):
        raise TypeError(
            f"planner {planner.name!r} needs a {schema.__name__} config, got {type(planner).__name__}"
        )
    return build(planner, gains)
