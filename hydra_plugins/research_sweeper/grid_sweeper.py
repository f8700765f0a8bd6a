"""``hydra/sweeper=grid``: the cartesian product of the sweep's values, as
Hydra's basic sweeper launches it, checked up front on fewer jobs.

Before launching a batch, a sweeper composes job configs in the launching
process (``Sweeper.validate_batch_is_legal``) so that a bad override stops
the sweep before anything runs; each job composes its config again where it
runs. Hydra's basic sweeper composes every job of the batch, and one
composition of our configs costs about a tenth of a second: for the 800-job
benchmark that is over a minute of one core before the first job starts.
This sweeper composes only a few jobs in which every value of the sweep
appears (``research.sweep.grid.covering_jobs``: as many as the longest axis
has values, 20 for the benchmark), so a bad key or value still stops the
sweep with Hydra's own message before any job runs; a combination of
values each valid alone that fails to compose fails in its job, and the
sweep goes on as with any failed job.
``check: all`` composes every job, as the basic sweeper does.

The rest is the basic sweeper's behaviour: jobs in the same order, the
sweep's config saved as ``multirun.yaml``, batches of ``max_batch_size``
jobs (null: one batch), a failed job raising once its batch is done.

Before the first job starts it writes ``plan.json`` into the sweep dir
(research.sweep.progress.write_plan): every job's number and overrides, so
that ``research.aggregate`` and ``research.summary`` can name the jobs that
never started. A job's directory is known only once its config is composed
where it runs; each run names its job in its own ``job.json``.
"""

# no ``from __future__ import annotations``: Hydra's plugin scan executes this
# module before it is in sys.modules, where dataclasses look up string annotations
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from hydra.core.config_store import ConfigStore
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.plugins import Plugins
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf

from research.sweep.grid import covering_jobs, grid
from research.sweep.progress import write_plan

log = logging.getLogger(__name__)

CHECKS = ("cover", "all")


@dataclass
class GridSweeperConf:
    _target_: str = "hydra_plugins.research_sweeper.grid_sweeper.GridSweeper"
    # Jobs per batch handed to the launcher [count]; null: the whole sweep.
    max_batch_size: Optional[int] = None
    # The sweep's values, as the basic sweeper's params (the command line's win).
    params: Dict[str, str] = field(default_factory=dict)
    # Which jobs are composed up front: "cover" a few in which every value
    # appears, "all" every job (as Hydra's basic sweeper does).
    check: str = "cover"


ConfigStore.instance().store(group="hydra/sweeper", name="grid", node=GridSweeperConf, provider="research_sweeper")


class GridSweeper(Sweeper):
    def __init__(self, max_batch_size: Optional[int] = None, params: Optional[Dict[str, str]] = None,
                 check: str = "cover") -> None:
        if max_batch_size is not None and (isinstance(max_batch_size, bool) or not isinstance(max_batch_size, int)
                                           or max_batch_size < 1):
            raise ValueError(f"hydra.sweeper.max_batch_size must be a positive number of jobs or null, "
                             f"got {max_batch_size!r}")
        if check not in CHECKS:
            raise ValueError(f"hydra.sweeper.check must be one of {CHECKS}, got {check!r}")
        self.max_batch_size = max_batch_size
        self.params = dict(params or {})
        self.check = check
        self.hydra_context: Optional[HydraContext] = None
        self.config: Optional[DictConfig] = None
        self.launcher = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        self.hydra_context = hydra_context
        self.config = config
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config)

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        checked = batch if self.check == "all" else covering_jobs(batch)
        tic = time.perf_counter()
        super().validate_batch_is_legal(checked)
        log.info(f"Composed the configs of {len(checked)} of the {len(batch)} jobs up front "
                 f"(hydra.sweeper.check={self.check}) in {time.perf_counter() - tic:.1f} s")

    def sweep(self, arguments: List[str]) -> Any:
        assert self.config is not None and self.launcher is not None and self.hydra_context is not None
        lines = [f"{key}={value}" for key, value in self.params.items()] + list(arguments)
        jobs = grid(lines, OverridesParser.create(config_loader=self.hydra_context.config_loader))
        size = self.max_batch_size or max(1, len(jobs))
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / "multirun.yaml")
        write_plan(sweep_dir, jobs)

        returns = []
        for start in range(0, len(jobs), size):
            batch = jobs[start:start + size]
            self.validate_batch_is_legal(batch)
            results = self.launcher.launch(batch, initial_job_idx=start)
            for r in results:
                _ = r.return_value  # raises the error of a failed job, as the basic sweeper does
            returns.append(results)
        return returns
