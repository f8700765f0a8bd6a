"""Hydra's up-front check of a sweep, on a covering subset of its jobs.

Before launching a batch, Hydra's basic sweeper (the one ``-m`` uses) composes
the config of every job in the launching process (``Sweeper.validate_batch_is_legal``), to fail early on
a bad override; each job then composes its config again where it runs. With
our configs a composition costs about 0.1 s, so the check alone is serial
work of 0.1 s a job before the first job starts: 80 s for the 800-job
benchmark, and a third of a short sweep's launching process.

``install()`` replaces the check by the same check on the jobs that bring an
override not seen in an earlier job of the batch (``covering_jobs``). Every
override value of the sweep is composed at least once, so a bad key or a
bad value still stops the sweep before anything runs, with Hydra's own
message; what is no longer composed up front are combinations of values each
valid alone (one of those fails in its job, and the sweep goes on, as any
failed job does). A grid of k keys with n_1 ... n_k values checks at most
1 + sum(n_i - 1) jobs instead of their product. ``RESEARCH_SWEEP_CHECK=all``
keeps Hydra's check of every job.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

from hydra.plugins.sweeper import Sweeper

_HYDRA_CHECK = Sweeper.validate_batch_is_legal


def covering_jobs(batch: Sequence[Sequence[str]]) -> list[Sequence[str]]:
    """The jobs of ``batch`` (each a list of override strings) that bring an
    override no earlier job had, in order; the first job always."""
    seen: set[str] = set()
    chosen = []
    for overrides in batch:
        new = [o for o in overrides if o not in seen]
        if new or not chosen:
            chosen.append(overrides)
            seen.update(new)
    return chosen


def _validate_covering(self: Sweeper, batch: Sequence[Sequence[str]]) -> None:
    _HYDRA_CHECK(self, covering_jobs(batch))


def install() -> None:
    """Make Hydra's sweepers check a batch on ``covering_jobs`` (idempotent;
    the basic sweeper is the one that checks). ``RESEARCH_SWEEP_CHECK=all``
    in the environment keeps Hydra's check of every job."""
    if os.environ.get("RESEARCH_SWEEP_CHECK") == "all":
        Sweeper.validate_batch_is_legal = _HYDRA_CHECK  # type: ignore[method-assign]
        return
    Sweeper.validate_batch_is_legal = _validate_covering  # type: ignore[method-assign]
