"""A sweep's grid of jobs from its override strings, through Hydra's public
override parser.

``python -m research.run -m planner=iapf,vo_mv seed='range(0,3)'`` sweeps the
cartesian product of the values of every key, in the order Hydra's basic
sweeper gives (the last key varies fastest; a key given twice keeps its last
value, at its first place): ``grid`` lists those jobs, each a list of
``key=value`` strings. ``hydra/sweeper=grid``
(hydra_plugins/research_sweeper) launches them; ``sweep_size`` counts them
for the progress line; ``covering_jobs`` picks the jobs the sweeper composes
up front.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import DictConfig


def grid(lines: Sequence[str], parser: OverridesParser | None = None) -> list[list[str]]:
    """Every job of the sweep of ``lines`` (override strings, sweeps such as
    ``a=1,2`` or ``b=range(0,3)`` among them), each a list of ``key=value``."""
    parsed = (parser or OverridesParser.create()).parse_overrides(list(lines))
    axes: dict[str, list[str]] = {}
    for override in parsed:
        key = override.get_key_element()
        if not override.is_sweep_override():
            axes[key] = [f"{key}={override.get_value_element_as_str()}"]
        elif override.is_discrete_sweep():
            axes[key] = [f"{key}={value}" for value in override.sweep_string_iterator()]
        else:
            raise HydraException(f"hydra/sweeper=grid sweeps lists, ranges and choices only, not the "
                                 f"{override.value_type.name} of {override.input_line!r} (a search space "
                                 f"is an optimising sweeper's: hydra/sweeper=optuna)")
    return [list(job) for job in itertools.product(*axes.values())]


def sweep_lines(config: DictConfig) -> list[str]:
    """The sweep's override strings: the sweeper's ``params``, then the
    command line's (which win)."""
    sweeper = config.hydra.get("sweeper") or {}
    params = [f"{key}={value}" for key, value in (sweeper.get("params") or {}).items()]
    return params + list(config.hydra.overrides.task)


def sweep_size(config: DictConfig) -> int | None:
    """The number of jobs the sweep will launch: its grid's (the basic
    sweeper's and ours), or the sweeper's ``n_trials`` (Optuna). None when it
    cannot be told (an override only the full config loader parses)."""
    sweeper = config.hydra.get("sweeper") or {}
    if sweeper.get("n_trials") is not None:
        return int(sweeper.n_trials)
    try:
        return len(grid(sweep_lines(config)))
    except Exception:  # noqa: BLE001  the sweep itself reports a bad override
        return None


def covering_jobs(batch: Sequence[Sequence[str]]) -> list[Sequence[str]]:
    """A few jobs of ``batch`` in which every override of the batch appears,
    in the batch's order: picked greedily, each the job with the most
    overrides not yet picked (the first such job on a tie). For a grid of
    keys with n_1 ... n_k values that is max(n_i) jobs, each value of every
    key in one, where one job per new value would be 1 + sum(n_i - 1)."""
    uncovered = {o for overrides in batch for o in overrides}
    chosen = {0} if batch else set()
    uncovered.difference_update(batch[0] if batch else ())
    while uncovered:
        best = max(range(len(batch)), key=lambda i: (len(uncovered.intersection(batch[i])), -i))
        chosen.add(best)
        uncovered.difference_update(batch[best])
    return [batch[i] for i in sorted(chosen)]
