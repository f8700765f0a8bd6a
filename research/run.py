"""The Hydra entry point: ``python -m research.run [overrides]``.

A thin ``@hydra.main`` that turns the composed config into typed objects once
and calls ``run``, a plain function tests can call directly. Each run directory
is self-contained: config.yaml, episode.rrd, metrics.json.
"""

from __future__ import annotations

import logging
import os
import re
import shlex
import sys
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from research.config import ConfigError, RunConfig, register_configs, to_run_config, to_yaml

# The planners, the simulation and the metrics are imported where they are
# used: a sweep's launching process only composes configs (its workers import
# them in ``warm_up``, in parallel), and ``--help`` or a config error answers
# without them.
register_configs()
log = logging.getLogger(__name__)


def warn_about(scenario) -> None:
    """Allowed but worth a word: VO's guarantee assumes the robot can outrun."""
    speeds = np.hypot(*scenario.obstacle_velocities.T) if scenario.n_obstacles else np.zeros(0)
    fast = np.flatnonzero(speeds > scenario.max_speed)
    if fast.size:
        log.warning(
            "obstacle(s) %s move faster than the robot's max_speed %.3g m/s (up to %.3g m/s): "
            "VO safety is not guaranteed", fast.tolist(), scenario.max_speed, float(speeds.max()),
        )


def run(cfg: RunConfig, out_dir: Path, config_yaml: str) -> dict:
    """Simulate one episode, write its log and metrics into ``out_dir``, and
    return the metrics. Nothing is written that looks like a result unless the
    episode finished: files are written under temporary names and renamed."""
    from research.episode.metrics import episode_metrics, path_bound, write_json_atomic, write_text_atomic
    from research.episode.simulate import check_time_step, simulate, step_count
    from research.planners import build_planner
    from research.world.scenario import build_scenario

    if cfg.family is not None:
        from research.world.families import generate

        scenario_cfg = generate(cfg.family, cfg.seed)
    else:
        scenario_cfg = cfg.scenario
    scenario = build_scenario(scenario_cfg)
    planner = build_planner(cfg.planner, cfg.gains)
    # refuse an impossible step count or a tunnelling dt before writing anything
    step_count(scenario, cfg.sim)
    check_time_step(scenario, cfg.sim)
    warn_about(scenario)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(cfg.seed)
    bound = path_bound(scenario)
    if bound.length is None:
        log.warning("%s: no physical-limit bound (%s); path_length_ratio and time_ratio will be null",
                    scenario.name, bound.reason)

    recorder = None
    try:
        if cfg.log.enabled:
            from research.log.writer import Recorder

            # inside the try: an interrupt right after the log file appears
            # still removes it (the Recorder cleans up if it is interrupted
            # while it starts the file)
            recorder = Recorder.for_run(
                out_dir / cfg.log.filename,
                scenario=scenario,
                planner=planner,
                seed=cfg.seed,
                dt=cfg.sim.dt,
                config_yaml=config_yaml,
                scenario_yaml=to_yaml(scenario_cfg),
                chunk_steps=cfg.log.chunk_steps,
                bound=bound,
            )
        episode = simulate(scenario, planner, cfg.sim, rng, seed=cfg.seed, sink=recorder)
    except BaseException:
        if recorder is not None:
            recorder.abort()
        raise
    if episode.collision is not None:
        log.warning("%s/%s seed %d: %s", planner.name, scenario.name, cfg.seed, episode.collision[2])
    metrics = episode_metrics(episode, bound, scenario.max_speed)
    write_text_atomic(out_dir / "config.yaml", config_yaml)
    write_json_atomic(out_dir / "metrics.json", metrics)
    return metrics


# The compiled kernels (numba, ``cache=True``) live in research/maths; a fresh
# checkout compiles them once, for tens of seconds, and says so first.
MATHS = Path(__file__).resolve().parent / "maths"
COMPILE_S_PER_KERNEL = 1.5  # [s] what numba takes for one of ours, about, on one core


def numba_cache_dirs(source: Path) -> list[Path]:
    """Where numba keeps the cache of the kernels of ``source``: under
    NUMBA_CACHE_DIR when set, else the ``__pycache__`` next to it (or, when
    that is not writable, the user's cache directory)."""
    import hashlib

    tail = f"{source.parent.name}_{hashlib.sha1(str(source.parent).encode()).hexdigest()}"
    if os.environ.get("NUMBA_CACHE_DIR"):
        return [Path(os.environ["NUMBA_CACHE_DIR"]) / tail]
    return [source.parent / "__pycache__", Path.home() / ".cache" / "numba" / tail]


CACHED = re.compile(r"\bcache\s*=\s*True")
DEF_LINE = re.compile(r"def (\w+)")


def cached_kernels(source: Path) -> list[str]:
    """The index file names numba gives the cached kernels of ``source``:
    ``<module>.<function>-<first line>.py<version>.nbi`` for every top-level
    function decorated with a ``cache=True`` call (``@njit(cache=True)``).
    Read line by line: a parse of the module would cost more than loading
    its cache."""
    version = f"py{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}"
    names, first, cached = [], None, False
    for number, line in enumerate(source.read_text().splitlines(), start=1):
        if line.startswith("@") or (first is not None and line.startswith((" ", "\t", ")"))):
            first = first or number  # a decorated function's code starts at its first decorator
            cached = cached or bool(CACHED.search(line))  # on the decorator's line or one it continues on
        elif (match := DEF_LINE.match(line)) and first is not None:
            if cached:
                names.append(f"{source.stem}.{match[1]}-{first}.{version}.nbi")
            first, cached = None, False
        else:
            first, cached = None, False  # not a function after all
    return names


def uncompiled_kernels() -> dict[str, int]:
    """Module name -> how many of its cached kernels numba will compile, for
    the modules of research/maths whose kernels are mostly without a fresh
    index (none, or one older than the source, which numba discards): a
    fresh checkout, an edited module, a warm-up interrupted early. A few
    kernels without one in a module otherwise cached are ones the module's
    warm-up does not call (a test's reference, say): compiled, if ever, when
    first used."""
    todo = {}
    for source in sorted(MATHS.glob("*.py")):
        names = cached_kernels(source)
        stamp = source.stat().st_mtime
        dirs = numba_cache_dirs(source)
        missing = [n for n in names if not any((d / n).is_file() and (d / n).stat().st_mtime >= stamp for d in dirs)]
        if missing and 2 * len(missing) > len(names):
            todo[f"research.maths.{source.stem}"] = len(missing)
    return todo


# kernels found compiled in this process: a sweep's later jobs skip the check
# (a plain dict, not functools.cache: joblib and Ray pickle ``main`` by value
# with what it refers to, and a cache wrapper would be looked up by name)
_COMPILED: dict[str, bool] = {}


def compile_kernels() -> None:
    """Compile the kernels numba has not cached yet, saying so first (a
    fresh checkout takes tens of seconds); nothing when all are cached.
    Processes that start together (a sweep's workers) take turns through a
    lock: the first compiles, the others then load its cache."""
    import fcntl
    import hashlib
    import importlib
    import tempfile

    if _COMPILED or not uncompiled_kernels():
        _COMPILED["all"] = True
        return
    lock = Path(tempfile.gettempdir()) / f"research-numba-{hashlib.sha1(str(MATHS).encode()).hexdigest()[:12]}.lock"
    with open(lock, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        todo = uncompiled_kernels()  # another process may have compiled them meanwhile
        if not todo:
            return
        n = sum(todo.values())
        print(f"compiling {n} numba kernel(s) of {', '.join(todo)} once (about {round(n * COMPILE_S_PER_KERNEL)} s; "
              f"later runs load them from the cache)", file=sys.stderr, flush=True)
        for name in todo:
            module = importlib.import_module(name)
            if hasattr(module, "warm_up"):
                module.warm_up()
    _COMPILED["all"] = True


def warm_up() -> None:
    """Load what a job would otherwise load in its first episode: rerun
    (``research.log.writer``) and the numba-compiled planner code from its
    on-disk cache (compiled first on a fresh checkout: ``compile_kernels``).
    ``hydra/launcher=local`` names it as the launcher's ``warm_up``: each
    worker runs it as it starts, while the launching process still checks
    the sweep's configs."""
    import importlib

    compile_kernels()  # first: importing the kernels' modules compiles some of them (typed signatures)
    import research.episode.metrics  # noqa: F401  (what ``run`` imports)
    import research.episode.simulate  # noqa: F401
    import research.log.writer  # noqa: F401  (imports rerun)
    import research.planners  # noqa: F401
    import research.world.families  # noqa: F401
    import research.world.scenario  # noqa: F401

    for source in sorted(MATHS.glob("*.py")):
        if cached_kernels(source):
            module = importlib.import_module(f"research.maths.{source.stem}")
            if hasattr(module, "warm_up"):
                module.warm_up()


def summary_line(m: dict) -> str:
    t = f"{m['time_to_goal']:.2f} s" if m["time_to_goal"] is not None else f"(ran {m['sim_time']:.2f} s)"
    clear = "n/a" if m["min_clearance"] is None else f"{m['min_clearance']:.3f} m"
    ratio = "" if m.get("path_length_ratio") is None else f" ({m['path_length_ratio']:.2f} x the shortest)"
    return (
        f"{m['planner']} on {m['scenario']} (seed {m['seed']}): {m['outcome']}, time {t}, "
        f"path {m['path_length']:.2f} m{ratio}, min clearance {clear}, mode switches {m['mode_switches']}"
    )


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    out_dir = Path(cfg.output_dir) if cfg.output_dir else Path(HydraConfig.get().runtime.output_dir)
    # output_dir is where, not what: leave it out of the logged config so the
    # same config and seed give the same log wherever it is written
    logged = cfg.copy()
    logged.output_dir = None
    try:
        typed = to_run_config(cfg)
        compile_kernels()
        metrics = run(typed, out_dir, OmegaConf.to_yaml(logged, resolve=True))
    except ConfigError as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1" or HydraConfig.get().mode == RunMode.MULTIRUN:
            # in a sweep, a failed job is Hydra's to record (the sweep goes
            # on, the progress callback and the aggregation name it)
            raise
        # bad input: one line naming the field, no traceback, nothing written
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    print(summary_line(metrics))
    if typed.log.enabled:
        log = out_dir / typed.log.filename
        viewer = Path(sys.executable).parent / "rerun"  # the viewer installed next to this Python
        viewer_cmd = shlex.quote(os.path.relpath(viewer)) if viewer.exists() else "rerun"
        print(f"log: {log}\nopen it with: {viewer_cmd} {shlex.quote(os.path.relpath(log))}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
